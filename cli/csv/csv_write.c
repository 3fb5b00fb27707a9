/* SPDX-License-Identifier: MIT */
/* The run's CSV, its columns generated from csv/columns.h. Numbers are printed
 * as "%.9g" in the C locale would print them (format_g9, byte-identical and
 * faster; the CLI never switches LC_NUMERIC), so the decimal point is '.'
 * whatever the user's locale. */
#include "csv/csv_write.h"

#include <stdio.h>
#include <string.h>

#include "csv/columns.h"
#include "csv/numfmt.h"
#include "util/message.h"

/* The header, "t,x,y,...": the body's names, then each wheel's. */
#define CSV_BODY_HEADER_(name, field, index, unit) "," #name
#define CSV_WHEEL_HEADER_(name, header, field, unit) "," header
#define CSV_WHEEL_NUMBER_(name, header, field, unit) , i

/* wheels < 0: the ball's CSV. */
static void write_header(FILE *file, int wheels)
{
    if (wheels < 0) {
        fputs(CSV_TIME_NAME ",x,y,vx,vy,spin,state\n", file);
        return;
    }
    fputs(CSV_TIME_NAME CSV_BODY_COLUMNS(CSV_BODY_HEADER_), file);
    for (int i = 1; i <= wheels; i++)
        fprintf(file, CSV_WHEEL_COLUMNS(CSV_WHEEL_HEADER_) CSV_WHEEL_COLUMNS(CSV_WHEEL_NUMBER_));
    fputc('\n', file);
}

int csv_open(csv_writer *w, const char *dir, const char *name, int wheels, char *err, size_t err_size)
{
    char path[sizeof w->final_path];
    int length = snprintf(path, sizeof path, "%s/%s.csv", dir, name);
    if (length < 0 || (size_t)length >= sizeof path) {
        set_error(err, err_size, "%.200s...: path too long", path);
        return -1;
    }
    return csv_open_path(w, path, wheels, err, err_size);
}

int csv_ball_open(csv_writer *w, const char *dir, const char *name, char *err, size_t err_size)
{
    return csv_open(w, dir, name, -1, err, err_size); /* (wheels < 0: the ball's header) */
}

int csv_open_path(csv_writer *w, const char *path, int wheels, char *err, size_t err_size)
{
    memset(w, 0, sizeof *w);
    w->wheels = wheels;
    if (snprintf(w->final_path, sizeof w->final_path, "%s", path) >= (int)sizeof w->final_path) {
        set_error(err, err_size, "%.200s...: path too long", path);
        return -1;
    }
    if (atomic_open(&w->out, w->final_path, err, err_size) != 0)
        return -1;
    setvbuf(w->out.file, w->buffer, _IOFBF, sizeof w->buffer);
    write_header(w->out.file, wheels);
    return 0;
}

/* One row's values, in the header's order. */
#define CSV_BODY_VALUE_(name, field, index, unit) v[n++] = omni_to_double(out->field[index]);
#define CSV_WHEEL_VALUE_(name, header, field, unit) v[n++] = omni_to_double(out->field[i]);

int csv_row(csv_writer *w, double t, const omni_outputs *out)
{
    double v[CSV_BODY_COUNT + CSV_WHEEL_COUNT * OMNI_MAX_WHEELS];
    size_t n = 0;
    v[n++] = t;
    CSV_BODY_COLUMNS(CSV_BODY_VALUE_)
    for (int i = 0; i < w->wheels; i++) {
        CSV_WHEEL_COLUMNS(CSV_WHEEL_VALUE_)
    }
    char line[sizeof v / sizeof v[0] * FORMAT_G9_MAX + 1];
    fwrite(line, 1, format_g9_row(line, v, n), w->out.file);
    return ferror(w->out.file) ? -1 : 0;
}

const char *csv_ball_state(int phase)
{
    static const char *const states[] = {"resting", "sliding", "rolling", "held"};
    return phase >= 0 && phase <= OMNI_BALL_HELD ? states[phase] : "resting";
}

int csv_ball_row(csv_writer *w, double t, const omni_ball_state *ball)
{
    const double v[] = {t, omni_to_double(ball->pos[0]), omni_to_double(ball->pos[1]), omni_to_double(ball->vel[0]),
                        omni_to_double(ball->vel[1]), omni_to_double(omni_ball_spin(ball))};
    char line[sizeof v / sizeof v[0] * FORMAT_G9_MAX + 16];
    size_t n = format_g9_row(line, v, sizeof v / sizeof v[0]);
    const char *state = csv_ball_state(ball->phase);
    line[n - 1] = ','; /* the numbers' '\n', then the state's */
    fwrite(line, 1, n, w->out.file);
    fputs(state, w->out.file);
    fputc('\n', w->out.file);
    return ferror(w->out.file) ? -1 : 0;
}

int csv_commit(csv_writer *w, char *err, size_t err_size)
{
    return atomic_commit(&w->out, err, err_size);
}

void csv_discard(csv_writer *w)
{
    atomic_discard(&w->out);
}

int csv_commit_all(csv_writer *w, int count, char *err, size_t err_size)
{
    for (int k = 0; k < count; k++)
        if (csv_commit(&w[k], err, err_size) != 0) {
            for (int i = 0; i < k; i++)
                remove(w[i].final_path);
            for (int i = k + 1; i < count; i++)
                csv_discard(&w[i]);
            return -1;
        }
    return 0;
}

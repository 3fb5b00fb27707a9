/* The run's CSV. Numbers are printed as "%.9g" in the C locale would print them
 * (format_g9, byte-identical and faster; the CLI never switches LC_NUMERIC), so the
 * decimal point is '.' whatever the user's locale. */
#include "output.h"

#include <errno.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "numfmt.h"

int csv_open(csv_writer *w, const char *dir, const char *name, int wheels, char *err, size_t err_size)
{
    memset(w, 0, sizeof *w);
    w->wheels = wheels;
    snprintf(w->final_path, sizeof w->final_path, "%s/%s.csv", dir, name);
    snprintf(w->temp_path, sizeof w->temp_path, "%s/.%s.csv.%ld.tmp", dir, name, (long)getpid());
    w->file = fopen(w->temp_path, "w");
    if (w->file == NULL) {
        snprintf(err, err_size, "%s: cannot create: %s", w->final_path, strerror(errno));
        return -1;
    }
    setvbuf(w->file, w->buffer, _IOFBF, sizeof w->buffer);
    fputs("t,x,y,heading,vx,vy,omega", w->file);
    for (int i = 1; i <= wheels; i++)
        fprintf(w->file, ",w%d,w%d_set,slip%d,force%d,normal%d,current%d,voltage%d", i, i, i, i, i, i, i);
    fputc('\n', w->file);
    return 0;
}

void csv_row(csv_writer *w, double t, const omni_outputs *out)
{
    double v[7 + 7 * OMNI_MAX_WHEELS];
    size_t n = 0;
    v[n++] = t;
    for (int j = 0; j < 3; j++)
        v[n++] = omni_to_double(out->pose[j]);
    for (int j = 0; j < 3; j++)
        v[n++] = omni_to_double(out->vel[j]);
    for (int i = 0; i < w->wheels; i++) {
        v[n++] = omni_to_double(out->wheel[i]);
        v[n++] = omni_to_double(out->wheel_set[i]);
        v[n++] = omni_to_double(out->slip[i]);
        v[n++] = omni_to_double(out->force[i]);
        v[n++] = omni_to_double(out->normal[i]);
        v[n++] = omni_to_double(out->current[i]);
        v[n++] = omni_to_double(out->voltage[i]);
    }
    char line[sizeof v / sizeof v[0] * FORMAT_G9_MAX + 1];
    fwrite(line, 1, format_g9_row(line, v, n), w->file);
}

int csv_commit(csv_writer *w, char *err, size_t err_size)
{
    int failed = ferror(w->file);
    if (fclose(w->file) != 0)
        failed = 1;
    w->file = NULL;
    if (failed) {
        snprintf(err, err_size, "%s: write error: %s", w->final_path, strerror(errno));
        unlink(w->temp_path);
        return -1;
    }
    if (rename(w->temp_path, w->final_path) != 0) {
        snprintf(err, err_size, "%s: cannot rename into place: %s", w->final_path, strerror(errno));
        unlink(w->temp_path);
        return -1;
    }
    return 0;
}

void csv_discard(csv_writer *w)
{
    if (w->file != NULL)
        fclose(w->file);
    w->file = NULL;
    unlink(w->temp_path);
}

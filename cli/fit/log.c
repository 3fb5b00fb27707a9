/* SPDX-License-Identifier: MIT */
/* Reading the log of a fit (log.h). */
#include "fit/log.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "csv/csv_read.h"
#include "util/message.h"
#include "util/parse.h"

#define STEP_TOLERANCE 1e-9 /* s: a time within this of a step is that step's (as the schedule's) */

/* ---- columns ----------------------------------------------------------------- */

static const struct {
    const char *name;
    int signal;
    const char *unit;
} body_columns[] = {
    {"x", FIT_X, "m"},       {"y", FIT_Y, "m"},       {"heading", FIT_HEADING, "rad"},
    {"vx", FIT_VX, "m/s"},   {"vy", FIT_VY, "m/s"},   {"omega", FIT_OMEGA, "rad/s"},
};

static const struct {
    const char *prefix, *suffix;
    int signal;
    const char *unit;
} wheel_columns[] = {
    {"w", "_set", FIT_W_SET, "rad/s"}, {"w", "", FIT_W, "rad/s"},       {"slip", "", FIT_SLIP, "m/s"},
    {"force", "", FIT_FORCE, "N"},     {"normal", "", FIT_NORMAL, "N"}, {"current", "", FIT_CURRENT, "A"},
    {"voltage", "", FIT_VOLTAGE, "V"},
};

static const char *const local_command_names[3] = {"cmd_vx", "cmd_vy", "cmd_omega"};

/* name = PREFIX N SUFFIX with N a wheel number 1..99; returns N, or 0. */
static int wheel_of(const char *name, const char *prefix, const char *suffix)
{
    size_t lp = strlen(prefix), ls = strlen(suffix), len = strlen(name);
    if (len <= lp + ls || strncmp(name, prefix, lp) != 0 || strcmp(name + len - ls, suffix) != 0)
        return 0;
    int n = 0;
    for (size_t k = lp; k < len - ls; k++) {
        if (name[k] < '0' || name[k] > '9' || (k == lp && name[k] == '0') || n > 9)
            return 0;
        n = 10 * n + (name[k] - '0');
    }
    return n;
}

int fit_log_column(const fit_log *log, const char *name)
{
    for (size_t c = 0; c < log->column_count; c++)
        if (strcmp(log->columns[c].name, name) == 0)
            return (int)c;
    return -1;
}

/* Adds a measured column; returns its index, or -1 when there are too many. */
static int add_column(fit_log *log, const char *name, int signal, int wheel, const char *unit,
                      double resolution)
{
    if (log->column_count >= FIT_MAX_COLUMNS)
        return -1;
    fit_column *c = &log->columns[log->column_count];
    memset(c, 0, sizeof *c);
    snprintf(c->name, sizeof c->name, "%s", name);
    c->signal = signal;
    c->wheel = wheel;
    c->unit = unit;
    c->resolution = resolution;
    return (int)log->column_count++;
}

void fit_log_free(fit_log *log)
{
    free(log->samples);
    free(log->commands);
    free(log->events);
    log->samples = NULL;
    log->commands = NULL;
    log->events = NULL;
    log->sample_count = log->command_count = log->event_count = 0;
}

static int grow(void **array, size_t *capacity, size_t count, size_t size)
{
    if (count < *capacity)
        return 0;
    size_t next = *capacity == 0 ? 1024 : 2 * *capacity;
    void *grown = realloc(*array, next * size);
    if (grown == NULL)
        return -1;
    *array = grown;
    *capacity = next;
    return 0;
}

/* A log's end a fit can simulate to, in steps of dt: each fit runs it a hundred times or so. */
#define FIT_MAX_STEPS 1e8

static int countable(double t, double dt)
{
    return t / dt <= FIT_MAX_STEPS;
}

/* Logs whose first time is above this are stamped with a wall clock (seconds since 1970, as
 * candump -l and many loggers write): their times count from the first. */
#define EPOCH_STAMP 1e6

static uint64_t step_at(double t, double dt)
{
    return (uint64_t)floor(t / dt + 0.5);
}

/* ---- CSV logs ---------------------------------------------------------------- */

typedef struct {
    int role;  /* 0 ignored, 1 measured (column), 2 command (slot) */
    int index; /* column, or command slot */
} csv_role;

static int command_kind_of(fit_log *log, int kind, int voltage_commands, const char *name, const char *path,
                           char *err, size_t err_size)
{
    if (kind != FIT_COMMAND_VOLTAGE && voltage_commands) {
        set_error(err, err_size, "%s:1: column '%s': a set-point, and the scenario's controller.type = none drives "
                                 "by voltages (voltage{i} columns)", path, name);
        return -1;
    }
    if (log->command_kind != FIT_COMMAND_NONE && log->command_kind != kind) {
        set_error(err, err_size, "%s:1: column '%s' is a command of another kind than '%s' (a log's commands "
                                 "are all velocities, all wheel set-points or all voltages)",
                  path, name, log->command_names[0][0] ? log->command_names[0] : "?");
        return -1;
    }
    log->command_kind = kind;
    return 0;
}

static int classify(fit_log *log, const csv_table *table, const scenario *sc, const char *const *ignore,
                    size_t ignore_count, csv_role *roles, char *err, size_t err_size)
{
    const char *path = log->path;
    const int wheels = sc->params.wheel_count;
    const int voltage_commands = sc->params.controller_type == OMNI_CONTROLLER_NONE;
    for (size_t i = 0; i < table->column_count; i++) {
        const char *name = table->names[i];
        roles[i] = (csv_role){0, 0};
        int skip = strcmp(name, "t") == 0;
        for (size_t k = 0; k < ignore_count && !skip; k++)
            skip = strcmp(name, ignore[k]) == 0;
        if (skip)
            continue;
        for (int k = 0; k < 3; k++)
            if (strcmp(name, local_command_names[k]) == 0) {
                if (command_kind_of(log, FIT_COMMAND_LOCAL, voltage_commands, name, path, err, err_size) != 0)
                    return -1;
                snprintf(log->command_names[k], FIT_NAME_MAX, "%s", name);
                roles[i] = (csv_role){2, k};
            }
        if (roles[i].role != 0)
            continue;
        for (size_t k = 0; k < sizeof body_columns / sizeof body_columns[0]; k++)
            if (strcmp(name, body_columns[k].name) == 0)
                roles[i] = (csv_role){1, add_column(log, name, body_columns[k].signal, 0, body_columns[k].unit, 0.0)};
        for (size_t k = 0; k < sizeof wheel_columns / sizeof wheel_columns[0] && roles[i].role == 0; k++) {
            int n = wheel_of(name, wheel_columns[k].prefix, wheel_columns[k].suffix);
            if (n == 0)
                continue;
            if (n > wheels) {
                set_error(err, err_size, "%s:1: column '%s': the scenario's robot has %d wheels", path, name,
                          wheels);
                return -1;
            }
            int signal = wheel_columns[k].signal;
            if (signal == FIT_W_SET || (signal == FIT_VOLTAGE && voltage_commands)) {
                int kind = signal == FIT_W_SET ? FIT_COMMAND_WHEELS : FIT_COMMAND_VOLTAGE;
                if (command_kind_of(log, kind, voltage_commands, name, path, err, err_size) != 0)
                    return -1;
                snprintf(log->command_names[n - 1], FIT_NAME_MAX, "%s", name);
                roles[i] = (csv_role){2, n - 1};
            } else {
                roles[i] = (csv_role){1, add_column(log, name, signal, n - 1, wheel_columns[k].unit, 0.0)};
            }
        }
        if (roles[i].role == 0) {
            set_error(err, err_size,
                      "%s:1: unknown column '%s' (a log holds t and omnisim's CSV columns, or cmd_vx, "
                      "cmd_vy, cmd_omega; --ignore %s skips it)",
                      path, name, name);
            return -1;
        }
        if (roles[i].role == 1 && roles[i].index < 0) {
            set_error(err, err_size, "%s:1: more than %d measured columns", path, FIT_MAX_COLUMNS);
            return -1;
        }
    }
    return 0;
}

static int read_csv_log(fit_log *log, const scenario *sc, const char *const *ignore, size_t ignore_count,
                        char *err, size_t err_size)
{
    csv_table table;
    if (csv_read_with(log->path, &table, CSV_MISSING_ALLOWED | CSV_TIME_INCREASING, err, err_size) != 0)
        return -1;
    int rc = -1;
    csv_role *roles = calloc(table.column_count, sizeof *roles);
    size_t sample_capacity = 0, command_capacity = 0;
    const double dt = scenario_step_seconds(&sc->params);
    long tc = csv_column(&table, "t");
    if (roles == NULL) {
        set_error(err, err_size, "%s: out of memory", log->path);
        goto done;
    }
    if (tc < 0) {
        set_error(err, err_size, "%s:1: no column 't' (the time of each row, s)", log->path);
        goto done;
    }
    if (classify(log, &table, sc, ignore, ignore_count, roles, err, err_size) != 0)
        goto done;
    /* wall-clock times: from the first row on */
    const double origin = csv_value(&table, 0, (size_t)tc) > EPOCH_STAMP ? csv_value(&table, 0, (size_t)tc) : 0.0;
    for (size_t r = 0; r < table.row_count && origin > 0.0; r++)
        table.values[r * table.column_count + (size_t)tc] -= origin;
    if (csv_value(&table, 0, (size_t)tc) < 0.0) {
        set_error(err, err_size, "%s:%ld: t = %.9g: the simulation starts at 0", log->path, table.lines[0],
                  csv_value(&table, 0, (size_t)tc));
        goto done;
    }
    const double last_t = csv_value(&table, table.row_count - 1, (size_t)tc);
    if (!countable(last_t, dt)) {
        set_error(err, err_size, "%s:%ld: t = %.9g s: more than %.0e steps of %g s (fit a shorter log)", log->path,
                  table.lines[table.row_count - 1], last_t, FIT_MAX_STEPS, dt);
        goto done;
    }
    double held[OMNI_MAX_WHEELS] = {0};
    for (size_t r = 0; r < table.row_count; r++) {
        const double t = csv_value(&table, r, (size_t)tc);
        int commanded = 0;
        for (size_t i = 0; i < table.column_count; i++) {
            const double v = csv_value(&table, r, i);
            if (roles[i].role == 0 || isnan(v))
                continue;
            if (roles[i].role == 2) {
                held[roles[i].index] = v;
                commanded = 1;
                continue;
            }
            if (grow((void **)&log->samples, &sample_capacity, log->sample_count, sizeof *log->samples) != 0)
                goto oom;
            log->samples[log->sample_count++] = (fit_sample){t, step_at(t, dt), roles[i].index, v};
            log->columns[roles[i].index].count++;
        }
        if (commanded) {
            if (grow((void **)&log->commands, &command_capacity, log->command_count, sizeof *log->commands) != 0)
                goto oom;
            fit_command *c = &log->commands[log->command_count++];
            c->t = t;
            memcpy(c->value, held, sizeof held);
        }
    }
    log->t_end = csv_value(&table, table.row_count - 1, (size_t)tc);
    rc = 0;
    goto done;
oom:
    set_error(err, err_size, "%s: out of memory", log->path);
done:
    free(roles);
    csv_free(&table);
    return rc;
}

/* ---- candump logs ------------------------------------------------------------ */

/* "(SECONDS.MICROSECONDS) IFACE ID#DATA" (or ID#R, ID#R8 for a remote frame), as candump -l
 * and serve --log write it. Returns 0, or -1 with the reason in why. */
static int parse_candump_line(const char *line, double *stamp, omni_can_frame *f, const char **why)
{
    memset(f, 0, sizeof *f);
    const char *p = line;
    double seconds = 0.0, fraction = 0.0, unit = 1.0;
    int digits = 0, decimals = 0;
    if (*p++ != '(') {
        *why = "expected (SECONDS.MICROSECONDS) IFACE ID#DATA";
        return -1;
    }
    for (; *p >= '0' && *p <= '9' && digits < 12; p++, digits++)
        seconds = 10.0 * seconds + (*p - '0');
    if (*p == '.')
        for (p++; *p >= '0' && *p <= '9' && decimals < 9; p++, decimals++)
            fraction += (unit *= 0.1) * (*p - '0');
    if (digits == 0 || *p != ')') {
        *why = "expected (SECONDS.MICROSECONDS) IFACE ID#DATA";
        return -1;
    }
    *stamp = seconds + fraction;
    p++;
    if (*p != ' ' && *p != '\t') {
        *why = "expected a blank after the time stamp";
        return -1;
    }
    while (*p == ' ' || *p == '\t')
        p++;
    while (*p != '\0' && *p != ' ' && *p != '\t')
        p++; /* the interface */
    while (*p == ' ' || *p == '\t')
        p++;
    uint32_t id = 0;
    int id_digits = 0;
    for (; hex_digit(*p) >= 0 && id_digits < 9; p++, id_digits++)
        id = id * 16u + (uint32_t)hex_digit(*p);
    if (*p != '#' || (id_digits != 3 && id_digits != 8) || (id_digits == 3 && id > 0x7FFu) || id > 0x1FFFFFFFu) {
        *why = "expected an identifier of 3 or 8 hex digits and '#'";
        return -1;
    }
    f->id = id;
    f->flags = id_digits == 8 ? OMNI_CAN_FLAG_EXT : 0u;
    p++;
    if (*p == '#') {
        *why = "a CAN FD frame (##): the omnisim profile is classic CAN";
        return -1;
    }
    if (*p == 'R' || *p == 'r') {
        f->flags |= OMNI_CAN_FLAG_RTR;
        p++;
        if (*p >= '0' && *p <= '8')
            f->dlc = (uint8_t)(*p++ - '0');
    } else {
        while (hex_digit(p[0]) >= 0 && hex_digit(p[1]) >= 0) {
            if (f->dlc == 8) {
                *why = "more than 8 data bytes";
                return -1;
            }
            f->data[f->dlc++] = (uint8_t)(hex_digit(p[0]) * 16 + hex_digit(p[1]));
            p += 2;
        }
    }
    while (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n')
        p++;
    if (*p != '\0') {
        *why = "unexpected text after the data (an odd number of hex digits?)";
        return -1;
    }
    return 0;
}

/* A signal whose raw count is at its integer's limit: the value saturated (omni_can_pack), and
 * the log says only that it was at least that. */
static int saturated(const omni_can_signal_info *sig, const omni_can_frame *f)
{
    uint32_t raw = 0;
    const int bytes = sig->bits / 8, first = sig->start / 8;
    for (int b = bytes - 1; b >= 0; b--)
        raw = raw << 8 | f->data[first + b];
    const uint32_t top = sig->bits >= 32 ? 0xFFFFFFFFu : (1u << sig->bits) - 1u;
    if (!sig->is_signed)
        return raw == top;
    const uint32_t sign = 1u << (sig->bits - 1);
    return raw == sign - 1u || raw == sign; /* the largest, the smallest */
}

/* The columns a telemetry message carries, and the samples of one frame. */
static int telemetry_samples(fit_log *log, int msg, const omni_can_frame *f, int wheels, double t, uint64_t step,
                             size_t *capacity)
{
    static const char *const body_names[2][3] = {{"x", "y", "heading"}, {"vx", "vy", "omega"}};
    static const int body_signals[2][3] = {{FIT_X, FIT_Y, FIT_HEADING}, {FIT_VX, FIT_VY, FIT_OMEGA}};
    const omni_can_msg_info *info = &omni_can_msgs[msg];
    omni_real raw[OMNI_CAN_MAX_SIGNALS];
    omni_can_unpack(msg, f, raw);
    int count = 0;
    for (int k = 0; k < info->signal_count; k++) {
        char name[FIT_NAME_MAX];
        int signal, wheel = 0;
        const char *unit = info->signal[k].unit;
        if (msg == OMNI_CAN_POSE || msg == OMNI_CAN_TWIST) {
            int row = msg == OMNI_CAN_TWIST;
            snprintf(name, sizeof name, "%s", body_names[row][k]);
            signal = body_signals[row][k];
        } else if (msg == OMNI_CAN_STATUS) {
            continue;
        } else {
            if (k >= wheels)
                continue;
            static const char *const prefix[] = {"w", "current", "voltage", "slip"};
            static const int signals[] = {FIT_W_MEASURED, FIT_CURRENT, FIT_VOLTAGE, FIT_SLIP};
            int which = msg == OMNI_CAN_WHEEL_SPEED ? 0 : msg == OMNI_CAN_MOTOR_CURRENT ? 1
                                                     : msg == OMNI_CAN_MOTOR_VOLTAGE  ? 2 : 3;
            snprintf(name, sizeof name, "%s%d", prefix[which], k + 1);
            signal = signals[which];
            wheel = k;
        }
        if (saturated(&info->signal[k], f)) {
            log->saturated++;
            continue;
        }
        int c = fit_log_column(log, name);
        if (c < 0)
            c = add_column(log, name, signal, wheel, unit, omni_to_double(info->signal[k].scale));
        if (c < 0 || grow((void **)&log->samples, capacity, log->sample_count, sizeof *log->samples) != 0)
            return -1;
        log->samples[log->sample_count++] = (fit_sample){t, step, c, omni_to_double(raw[k])};
        log->columns[c].count++;
        count++;
    }
    return count;
}

static int read_candump_log(fit_log *log, FILE *file, const scenario *sc, char *err, size_t err_size)
{
    const double dt = scenario_step_seconds(&sc->params);
    const int wheels = sc->params.wheel_count;
    log->node = (unsigned)sc->can_node;
    char *line = NULL;
    size_t line_size = 0, event_capacity = 0, sample_capacity = 0;
    long number = 0;
    double origin = -1.0, last = 0.0;
    int rc = 0;
    ssize_t length;
    while (rc == 0 && (length = getline(&line, &line_size, file)) >= 0) {
        number++;
        if (strlen(line) != (size_t)length) {
            set_error(err, err_size, "%s:%ld: NUL byte: not a text file", log->path, number);
            rc = -1;
            break;
        }
        const char *p = line;
        while (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n')
            p++;
        if (*p == '\0')
            continue;
        double stamp;
        omni_can_frame f;
        const char *why;
        if (parse_candump_line(p, &stamp, &f, &why) != 0) {
            set_error(err, err_size, "%s:%ld: %s", log->path, number, why);
            rc = -1;
            break;
        }
        /* serve --log stamps simulated time; candump -l on a real bus, the time since 1970 */
        if (origin < 0.0)
            origin = stamp > EPOCH_STAMP ? stamp : 0.0;
        const double t = stamp - origin;
        if (t < last) {
            set_error(err, err_size, "%s:%ld: time goes backwards (%.6f after %.6f)", log->path, number, t, last);
            rc = -1;
            break;
        }
        if (!countable(t, dt)) {
            set_error(err, err_size, "%s:%ld: t = %.6f s: more than %.0e steps of %g s (fit a shorter log)", log->path,
                      number, t, FIT_MAX_STEPS, dt);
            rc = -1;
            break;
        }
        last = t;
        int msg = (f.flags & OMNI_CAN_FLAG_EXT) ? -1 : omni_can_msg_of_id(f.id, log->node);
        int telemetry = msg >= OMNI_CAN_TELEMETRY_FIRST && !(f.flags & OMNI_CAN_FLAG_RTR);
        if (telemetry && f.dlc != omni_can_msgs[msg].length) {
            set_error(err, err_size, "%s:%ld: %s with %u bytes (the profile's has %u)", log->path, number,
                      omni_can_msgs[msg].name, (unsigned)f.dlc, (unsigned)omni_can_msgs[msg].length);
            rc = -1;
            break;
        }
        if (grow((void **)&log->events, &event_capacity, log->event_count, sizeof *log->events) != 0) {
            set_error(err, err_size, "%s: out of memory", log->path);
            rc = -1;
            break;
        }
        fit_event *e = &log->events[log->event_count++];
        *e = (fit_event){step_at(t, dt), !telemetry, f, log->sample_count, 0};
        if (telemetry) {
            e->samples = telemetry_samples(log, msg, &f, wheels, t, e->step, &sample_capacity);
            if (e->samples < 0) {
                set_error(err, err_size, "%s:%ld: out of memory or more than %d columns", log->path, number,
                          FIT_MAX_COLUMNS);
                rc = -1;
            }
        }
        log->t_end = t;
    }
    if (rc == 0 && ferror(file)) {
        set_error(err, err_size, "%s:%ld: read error", log->path, number);
        rc = -1;
    }
    if (rc == 0 && log->sample_count == 0) {
        set_error(err, err_size, "%s:%ld: no telemetry of node %u (--set can.node=N for another node)", log->path,
                  number, log->node);
        rc = -1;
    }
    free(line);
    return rc;
}

int fit_log_read(fit_log *log, const char *path, const scenario *sc, const char *const *ignore,
                 size_t ignore_count, char *err, size_t err_size)
{
    memset(log, 0, sizeof *log);
    snprintf(log->path, sizeof log->path, "%s", path);
    FILE *file = fopen(path, "r");
    struct stat st;
    if (file == NULL || fstat(fileno(file), &st) != 0 || !S_ISREG(st.st_mode)) {
        /* the log is read twice (its kind, then its lines): a pipe would be read once */
        set_error(err, err_size, "%s: %s", path, file == NULL ? strerror(errno) : "not a regular file");
        if (file != NULL)
            fclose(file);
        return -1;
    }
    int first = ' ';
    while (first == ' ' || first == '\t' || first == '\n' || first == '\r')
        first = getc(file);
    if (first == 0xEF && getc(file) == 0xBB && getc(file) == 0xBF) /* a byte-order mark */
        first = getc(file);
    int rc;
    if (first == '(') {
        rewind(file);
        log->kind = FIT_LOG_CANDUMP;
        rc = read_candump_log(log, file, sc, err, err_size);
        fclose(file);
    } else {
        fclose(file);
        log->kind = FIT_LOG_CSV;
        rc = read_csv_log(log, sc, ignore, ignore_count, err, err_size);
    }
    if (rc == 0 && log->sample_count == 0) {
        set_error(err, err_size, "%s: no measured samples (only t, commands or ignored columns)", path);
        rc = -1;
    }
    if (rc != 0) {
        fit_log_free(log);
        return -1;
    }
    const double dt = scenario_step_seconds(&sc->params);
    log->steps = (uint64_t)fmax(0.0, ceil(log->t_end / dt - STEP_TOLERANCE / dt));
    if (log->kind == FIT_LOG_CANDUMP && log->event_count > 0)
        log->steps = log->events[log->event_count - 1].step;
    return 0;
}

/* ---- noise ------------------------------------------------------------------- */

static int compare_doubles(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

void fit_log_estimate_sigmas(fit_log *log)
{
    double *scatter = malloc((log->sample_count + 1) * sizeof *scatter);
    for (size_t c = 0; c < log->column_count; c++) {
        fit_column *col = &log->columns[c];
        if (col->sigma_given)
            continue;
        /* the column's samples in time order: three at a time */
        double t[3] = {0}, y[3] = {0}, largest = 0.0;
        size_t seen = 0, count = 0;
        for (size_t i = 0; i < log->sample_count; i++) {
            const fit_sample *s = &log->samples[i];
            if (s->column != (int)c)
                continue;
            largest = fmax(largest, fabs(s->value));
            t[0] = t[1], y[0] = y[1];
            t[1] = t[2], y[1] = y[2];
            t[2] = s->t, y[2] = s->value;
            if (++seen < 3 || !(t[2] > t[0]) || scatter == NULL)
                continue;
            const double a = (t[2] - t[1]) / (t[2] - t[0]), b = 1.0 - a; /* weights of y0 and y2 */
            const double e = (y[1] - (a * y[0] + b * y[2])) / sqrt(1.0 + a * a + b * b);
            scatter[count++] = fabs(e);
        }
        double sigma = 0.0;
        if (count > 0) {
            qsort(scatter, count, sizeof *scatter, compare_doubles);
            const double median = count % 2 ? scatter[count / 2] : 0.5 * (scatter[count / 2 - 1] + scatter[count / 2]);
            sigma = 1.4826 * median; /* the median of |N(0, s)| is s / 1.4826 */
        }
        const double floor_value = fmax(fmax(1e-6 * largest, col->resolution / sqrt(12.0)), 1e-12);
        col->sigma = fmax(sigma, floor_value);
    }
    free(scatter);
}

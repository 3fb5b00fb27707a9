/* `omnisim sweep` and `omnisim merge` (docs/sweep.md).
 *
 * A study is a list of points, each a set of "section.key=value" overrides of the scenario,
 * numbered 0..R-1: a full grid of the --vary lists (the last --vary varies fastest), or R
 * samples (uniform random or Latin hypercube) from their ranges. Every point is checked with
 * scenario_load before anything runs. Worker processes (-j) run the points and send one CSV
 * row each back to the parent, which appends it to a journal (DIR/NAME-sweep.journal, the
 * resume state) and, at the end, writes the rows in run order to DIR/NAME-sweep.csv via a
 * temporary file. --shard K/N keeps the runs r with r mod N = K - 1 and writes
 * NAME-sweep-K-of-N.csv instead; `omnisim merge` joins those. */
#define _XOPEN_SOURCE 700

#include "sweep.h"

#include <ctype.h>
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>
#if defined(__GLIBC__)
#endif

#include <omnisim/metrics.h>

#include "commands.h"
#include "numfmt.h"
#include "output.h"
#include "scenario/scenario.h"

#define SWEEP_MAX_SETS 256     /* --set options */
#define SWEEP_MAX_KEYS 16      /* --vary options */
#define SWEEP_MAX_RUNS 1000000 /* points of one study */
#define SWEEP_MAX_JOBS 256
#define SWEEP_KEY_MAX 128
#define SWEEP_VALUE_MAX 512
#define SWEEP_ROW_MAX 8192
#define SWEEP_ERR_MAX 8192
#define SWEEP_BEST_DEFAULT 5

enum { SAMPLE_GRID = 0, SAMPLE_RANDOM = 1, SAMPLE_LHS = 2 };

typedef struct {
    char key[SWEEP_KEY_MAX]; /* section.key, as --set takes it */
    int range;               /* START:STOP[:COUNT] rather than a list */
    double start, stop;
    long count;              /* grid values of a range (0: none given) */
    char **values;           /* the list's values, or a range's grid values, as strings */
    size_t value_count;
    uint32_t *perm;          /* Latin hypercube: the stratum of each run */
} vary_spec;

typedef struct {
    const char *path;
    const char *sets[SWEEP_MAX_SETS];
    size_t set_count;
    vary_spec vary[SWEEP_MAX_KEYS];
    int vary_count;
    int sample;
    long runs;           /* points of the study */
    uint64_t seed;
    int jobs;
    long shard_k, shard_n; /* 1-based; 0, 0 without --shard */
    const char *dir;
    int keep_runs;
    const char *objective;
    long best;
    int no_plots;
    int progress;
    /* from the base scenario */
    char name[256];
    int frame, wheels, axes;
    int plots;
    uint64_t base_hash; /* of the program, the scenario's bytes, the --set options and the header */
    /* columns */
    char header[SWEEP_ROW_MAX];
} study;

static double wall_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static const char sweep_usage[] =
    "usage: omnisim sweep SCENARIO.ini --vary KEY=V1,V2,...|KEY=START:STOP:COUNT ...\n"
    "                     [--sample random|lhs --runs N [--seed S]] [--set KEY=VALUE]...\n"
    "                     [-j JOBS] [--shard K/N] [-o DIR] [--keep-runs]\n"
    "                     [--objective METRIC [--best N]] [--no-plots]\n"
    "       omnisim merge DIR... [-o DIR] [--objective METRIC [--best N]] [--no-plots]\n";

static int bad(const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 1, 2)))
#endif
    ;
static int bad(const char *fmt, ...)
{
    va_list ap;
    fputs("omnisim: ", stderr);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
    return EXIT_BAD_INPUT;
}

/* ---- hashing and random numbers ------------------------------------------- */

static uint64_t fnv1a(uint64_t h, const void *data, size_t size)
{
    const unsigned char *p = data;
    for (size_t k = 0; k < size; k++) {
        h ^= p[k];
        h *= 0x100000001b3ull;
    }
    return h;
}

static uint64_t fnv1a_str(uint64_t h, const char *s)
{
    return fnv1a(h, s, strlen(s) + 1); /* the NUL separates strings */
}

/* The idx-th output of the splitmix64 sequence started at seed. */
static uint64_t splitmix_at(uint64_t seed, uint64_t idx)
{
    uint64_t z = seed + (idx + 1) * 0x9e3779b97f4a7c15ull;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

/* Uniform in [0, 1), 53 bits. */
static double unit_of(uint64_t x)
{
    return (double)(x >> 11) * (1.0 / 9007199254740992.0);
}

/* ---- the points ------------------------------------------------------------ */

static int parse_double(const char *text, double *out)
{
    char *end;
    errno = 0;
    double v = strtod(text, &end);
    if (end == text || errno == ERANGE || !isfinite(v))
        return 0;
    while (isspace((unsigned char)*end))
        end++;
    if (*end != '\0')
        return 0;
    *out = v;
    return 1;
}

static int parse_long(const char *text, long lo, long hi, long *out)
{
    char *end;
    errno = 0;
    long v = strtol(text, &end, 10);
    if (end == text || *end != '\0' || errno == ERANGE || v < lo || v > hi)
        return 0;
    *out = v;
    return 1;
}

/* A computed value as the string the scenario gets: 15 significant digits, so that 0.1:0.5:5
 * gives 0.1, 0.2, 0.3, 0.4, 0.5. */
static void format_value(char *buf, size_t size, double v)
{
    snprintf(buf, size, "%.15g", v);
    if (strcmp(buf, "-0") == 0)
        snprintf(buf, size, "0");
}

static char *dup_string(const char *s)
{
    size_t n = strlen(s) + 1;
    char *d = malloc(n);
    if (d != NULL)
        memcpy(d, s, n);
    return d;
}

/* KEY=V1,V2,... or KEY=START:STOP[:COUNT] into v. */
static int parse_vary(const char *arg, vary_spec *v)
{
    const char *eq = strchr(arg, '=');
    if (eq == NULL || eq == arg)
        return bad("--vary %s: expected KEY=V1,V2,... or KEY=START:STOP:COUNT", arg);
    size_t klen = (size_t)(eq - arg);
    if (klen >= sizeof v->key)
        return bad("--vary %s: key too long", arg);
    memcpy(v->key, arg, klen);
    v->key[klen] = '\0';
    if (strchr(v->key, '.') == NULL)
        return bad("--vary %s: expected SECTION.KEY=... (e.g. controller.kp=0.1,0.2)", arg);
    const char *rhs = eq + 1;
    if (*rhs == '\0')
        return bad("--vary %s: no values", arg);
    if (strchr(rhs, ':') != NULL && strchr(rhs, ',') == NULL) {
        char copy[SWEEP_VALUE_MAX];
        if (strlen(rhs) >= sizeof copy)
            return bad("--vary %s: range too long", arg);
        snprintf(copy, sizeof copy, "%s", rhs);
        char *parts[4];
        int n = 0;
        for (char *p = copy; n < 4;) {
            parts[n++] = p;
            char *c = strchr(p, ':');
            if (c == NULL)
                break;
            *c = '\0';
            p = c + 1;
        }
        if (n < 2 || n > 3 || !parse_double(parts[0], &v->start) || !parse_double(parts[1], &v->stop))
            return bad("--vary %s: bad range: expected START:STOP:COUNT with numbers", arg);
        v->range = 1;
        v->count = 0;
        if (n == 3 && !parse_long(parts[2], 1, SWEEP_MAX_RUNS, &v->count))
            return bad("--vary %s: bad range: COUNT must be a whole number from 1 to %d", arg, SWEEP_MAX_RUNS);
        return 0;
    }
    /* A list: split on commas, trim blanks. */
    size_t cap = 1;
    for (const char *p = rhs; *p; p++)
        cap += *p == ',';
    v->values = calloc(cap, sizeof *v->values);
    if (v->values == NULL)
        return bad("out of memory");
    const char *p = rhs;
    for (;;) {
        const char *c = strchr(p, ',');
        size_t len = c != NULL ? (size_t)(c - p) : strlen(p);
        while (len > 0 && isspace((unsigned char)*p))
            p++, len--;
        while (len > 0 && isspace((unsigned char)p[len - 1]))
            len--;
        if (len == 0)
            return bad("--vary %s: empty value in the list", arg);
        if (len >= SWEEP_VALUE_MAX)
            return bad("--vary %s: value too long", arg);
        char *s = malloc(len + 1);
        if (s == NULL)
            return bad("out of memory");
        memcpy(s, p, len);
        s[len] = '\0';
        v->values[v->value_count++] = s;
        if (c == NULL)
            break;
        p = c + 1;
    }
    return 0;
}

/* Expands ranges into grid values (grid mode) and fixes the number of runs. */
static int expand(study *st)
{
    if (st->sample == SAMPLE_GRID) {
        double runs = 1.0;
        for (int j = 0; j < st->vary_count; j++) {
            vary_spec *v = &st->vary[j];
            if (v->range) {
                if (v->count == 0)
                    return bad("--vary %s=%.17g:%.17g: a grid needs START:STOP:COUNT (or use --sample)", v->key,
                               v->start, v->stop);
                v->values = calloc((size_t)v->count, sizeof *v->values);
                if (v->values == NULL)
                    return bad("out of memory");
                for (long i = 0; i < v->count; i++) {
                    double f = v->count == 1 ? 0.0 : (double)i / (double)(v->count - 1);
                    double x = i == v->count - 1 && v->count > 1 ? v->stop : v->start + (v->stop - v->start) * f;
                    char buf[64];
                    format_value(buf, sizeof buf, x);
                    if ((v->values[i] = dup_string(buf)) == NULL)
                        return bad("out of memory");
                }
                v->value_count = (size_t)v->count;
            }
            runs *= (double)v->value_count;
        }
        if (runs > SWEEP_MAX_RUNS)
            return bad("the grid has %.0f points; at most %d", runs, SWEEP_MAX_RUNS);
        st->runs = (long)runs;
        return 0;
    }
    if (st->runs < 1)
        return bad("--sample needs --runs N (N >= 1)");
    for (int j = 0; j < st->vary_count; j++) {
        vary_spec *v = &st->vary[j];
        if (v->range && v->count != 0)
            return bad("--vary %s: with --sample give START:STOP (the COUNT is --runs)", v->key);
        if (st->sample == SAMPLE_LHS) {
            v->perm = malloc((size_t)st->runs * sizeof *v->perm);
            if (v->perm == NULL)
                return bad("out of memory");
            for (long i = 0; i < st->runs; i++)
                v->perm[i] = (uint32_t)i;
            /* Fisher-Yates with a stream of its own per key. */
            uint64_t seed = splitmix_at(st->seed ^ 0x4c48534c48534c48ull, (uint64_t)j);
            for (long i = st->runs - 1; i > 0; i--) {
                uint64_t r = splitmix_at(seed, (uint64_t)i) % (uint64_t)(i + 1);
                uint32_t t = v->perm[i];
                v->perm[i] = v->perm[r];
                v->perm[r] = t;
            }
        }
    }
    return 0;
}

/* The value of key j at point run, as a string. */
static void point_value(const study *st, long run, int j, char *buf, size_t size)
{
    const vary_spec *v = &st->vary[j];
    if (st->sample == SAMPLE_GRID) {
        long stride = 1;
        for (int k = st->vary_count - 1; k > j; k--)
            stride *= (long)st->vary[k].value_count;
        size_t idx = (size_t)((run / stride) % (long)v->value_count);
        snprintf(buf, size, "%s", v->values[idx]);
        return;
    }
    double u = unit_of(splitmix_at(st->seed, (uint64_t)run * SWEEP_MAX_KEYS + (uint64_t)j));
    if (st->sample == SAMPLE_LHS)
        u = ((double)v->perm[run] + u) / (double)st->runs;
    if (v->range) {
        format_value(buf, size, v->start + (v->stop - v->start) * u);
    } else {
        size_t idx = (size_t)(u * (double)v->value_count);
        if (idx >= v->value_count)
            idx = v->value_count - 1;
        snprintf(buf, size, "%s", v->values[idx]);
    }
}

/* The --set strings of a point (fixed sets first); storage holds the "key=value" texts. */
typedef struct {
    const char *sets[SWEEP_MAX_SETS + SWEEP_MAX_KEYS];
    size_t count;
    char value[SWEEP_MAX_KEYS][SWEEP_VALUE_MAX];
    char text[SWEEP_MAX_KEYS][SWEEP_KEY_MAX + SWEEP_VALUE_MAX + 2];
} point_sets;

static void point_build(const study *st, long run, point_sets *ps)
{
    ps->count = 0;
    for (size_t k = 0; k < st->set_count; k++)
        ps->sets[ps->count++] = st->sets[k];
    for (int j = 0; j < st->vary_count; j++) {
        point_value(st, run, j, ps->value[j], sizeof ps->value[j]);
        size_t klen = strlen(st->vary[j].key), vlen = strlen(ps->value[j]); /* both fit: see the sizes */
        memcpy(ps->text[j], st->vary[j].key, klen);
        ps->text[j][klen] = '=';
        memcpy(ps->text[j] + klen + 1, ps->value[j], vlen + 1);
        ps->sets[ps->count++] = ps->text[j];
    }
}

static int in_shard(const study *st, long run)
{
    return st->shard_n == 0 || run % st->shard_n == st->shard_k - 1;
}

/* ---- columns and rows ------------------------------------------------------ */

static const char *axis_name(const study *st, int j, char *buf, size_t size)
{
    static const char *const local[3] = {"vx", "vy", "omega"};
    if (st->frame == OMNI_FRAME_WHEELS)
        snprintf(buf, size, "w%d", j + 1);
    else
        snprintf(buf, size, "%s", local[j]);
    return buf;
}

/* The metric columns, from the lists of include/omnisim/metrics.h: for each axis its
 * per-axis metrics (NAME_AXIS), for each wheel its per-wheel ones (NAMEWHEEL, from 1), then
 * the scalars (NAME). */
typedef struct {
    const char *name;
    int is_signed; /* the sign carries meaning: the best is the smallest magnitude */
} metric_kind;

#define SWEEP_METRIC_KIND(name, unit, is_signed) {#name, is_signed},
static const metric_kind per_axis[] = {OMNI_METRICS_PER_AXIS(SWEEP_METRIC_KIND)};
static const metric_kind per_wheel[] = {OMNI_METRICS_PER_WHEEL(SWEEP_METRIC_KIND)};
static const metric_kind scalars[] = {OMNI_METRICS_SCALARS(SWEEP_METRIC_KIND)};
#undef SWEEP_METRIC_KIND
#define SWEEP_COUNT(table) ((int)(sizeof table / sizeof table[0]))
#define SWEEP_MAX_METRICS (SWEEP_COUNT(per_axis) * OMNI_MAX_WHEELS + SWEEP_COUNT(per_wheel) * OMNI_MAX_WHEELS + \
                           SWEEP_COUNT(scalars))

static int metric_count(int axes, int wheels)
{
    return SWEEP_COUNT(per_axis) * axes + SWEEP_COUNT(per_wheel) * wheels + SWEEP_COUNT(scalars);
}

/* Metric column names, in order, into names (each up to 64 bytes); returns how many. */
static int metric_names(const study *st, char names[][64])
{
    int n = 0;
    for (int j = 0; j < st->axes; j++) {
        char axis[16];
        axis_name(st, j, axis, sizeof axis);
        for (int k = 0; k < SWEEP_COUNT(per_axis); k++)
            snprintf(names[n++], 64, "%s_%s", per_axis[k].name, axis);
    }
    for (int i = 0; i < st->wheels; i++)
        for (int k = 0; k < SWEEP_COUNT(per_wheel); k++)
            snprintf(names[n++], 64, "%s%d", per_wheel[k].name, i + 1);
    for (int k = 0; k < SWEEP_COUNT(scalars); k++)
        snprintf(names[n++], 64, "%s", scalars[k].name);
    return n;
}

/* Metrics in column order. */
static int metric_values(const omni_metrics *r, double *v)
{
    int n = 0;
#define SWEEP_ARRAY_VALUE(name, unit, is_signed) v[n++] = omni_to_double(r->name[k]);
#define SWEEP_SCALAR_VALUE(name, unit, is_signed) v[n++] = omni_to_double(r->name);
    for (int k = 0; k < r->axes; k++) {
        OMNI_METRICS_PER_AXIS(SWEEP_ARRAY_VALUE)
    }
    for (int k = 0; k < r->wheels; k++) {
        OMNI_METRICS_PER_WHEEL(SWEEP_ARRAY_VALUE)
    }
    OMNI_METRICS_SCALARS(SWEEP_SCALAR_VALUE)
#undef SWEEP_ARRAY_VALUE
#undef SWEEP_SCALAR_VALUE
    return n;
}

/* Whether column name is a metric whose sign carries meaning. */
static int signed_metric(const char *name)
{
    for (int k = 0; k < SWEEP_COUNT(per_axis); k++) {
        size_t len = strlen(per_axis[k].name);
        if (per_axis[k].is_signed && strncmp(name, per_axis[k].name, len) == 0 && name[len] == '_')
            return 1;
    }
    for (int k = 0; k < SWEEP_COUNT(per_wheel); k++) {
        size_t len = strlen(per_wheel[k].name);
        if (per_wheel[k].is_signed && strncmp(name, per_wheel[k].name, len) == 0 &&
            isdigit((unsigned char)name[len]))
            return 1;
    }
    for (int k = 0; k < SWEEP_COUNT(scalars); k++)
        if (scalars[k].is_signed && strcmp(name, scalars[k].name) == 0)
            return 1;
    return 0;
}

static void build_header(study *st)
{
    char names[SWEEP_MAX_METRICS][64];
    int n = metric_names(st, names);
    size_t used = (size_t)snprintf(st->header, sizeof st->header, "run");
    for (int j = 0; j < st->vary_count; j++)
        used += (size_t)snprintf(st->header + used, sizeof st->header - used, ",%s", st->vary[j].key);
    for (int k = 0; k < n; k++)
        used += (size_t)snprintf(st->header + used, sizeof st->header - used, ",%s", names[k]);
    snprintf(st->header + used, sizeof st->header - used, ",error");
}

/* Appends text to a row, dropping what a CSV field or a journal line cannot hold. */
static size_t append_clean(char *row, size_t used, size_t size, const char *text)
{
    for (; *text != '\0' && used + 1 < size; text++) {
        char c = *text;
        row[used++] = c == ',' ? ';' : (c == '\n' || c == '\r' || c == '\t' || c == '"') ? ' ' : c;
    }
    row[used] = '\0';
    return used;
}

static void format_row(const study *st, long run, const point_sets *ps, const omni_metrics *r,
                       const char *error, char *row, size_t size)
{
    size_t used = (size_t)snprintf(row, size, "%ld", run);
    for (int j = 0; j < st->vary_count; j++) {
        row[used++] = ',';
        used = append_clean(row, used, size, ps->value[j]);
    }
    int n = metric_count(st->axes, st->wheels);
    double v[SWEEP_MAX_METRICS];
    if (r != NULL)
        metric_values(r, v);
    for (int k = 0; k < n; k++) {
        char num[FORMAT_G9_MAX];
        if (r == NULL || isnan(v[k]))
            snprintf(num, sizeof num, "nan");
        else
            format_g9(num, v[k]);
        used += (size_t)snprintf(row + used, size - used, ",%s", num);
    }
    row[used++] = ',';
    row[used] = '\0';
    append_clean(row, used, size, error != NULL ? error : "");
}

/* ---- one run ---------------------------------------------------------------- */

typedef struct {
    scenario *sc;
    omni_model model;
    char runs_dir[4200];
    int digits;
} worker_ctx;

/* Runs point run and formats its row. */
static void run_point(const study *st, worker_ctx *w, long run, char *row, size_t size)
{
    point_sets ps;
    char err[SWEEP_ERR_MAX];
    point_build(st, run, &ps);
    if (scenario_load(w->sc, st->path, ps.sets, ps.count, err, sizeof err) != 0) {
        format_row(st, run, &ps, NULL, err, row, size);
        return;
    }
    const scenario *sc = w->sc;
    omni_model *m = &w->model;
    omni_error perr;
    if (omni_model_init(m, &sc->params, &perr) != OMNI_OK) {
        snprintf(err, sizeof err, "%s.%s %s", perr.section, perr.key, perr.message);
        format_row(st, run, &ps, NULL, err, row, size);
        return;
    }
    csv_writer *csv = NULL;
    static csv_writer writer; /* worker process only: large, one at a time */
    if (st->keep_runs) {
        char name[300];
        snprintf(name, sizeof name, "%s-%0*ld", st->name, w->digits, run);
        if (csv_open(&writer, w->runs_dir, name, m->n, err, sizeof err) != 0) {
            format_row(st, run, &ps, NULL, err, row, size);
            return;
        }
        csv = &writer;
    }
    const uint64_t every = (uint64_t)(sc->output_interval / scenario_step_seconds(&m->p) + 0.5);
    omni_outputs out = {0};
    omni_metrics_acc acc;
    omni_metrics_init(&acc, m, omni_from_double(sc->duration));
    scenario_run sr;
    scenario_run_start(&sr, sc, m);
    for (;;) {
        int rc = scenario_run_sample(&sr, &out);
        if (rc == OMNI_ERR_INPUT) {
            if (csv != NULL)
                csv_discard(csv);
            snprintf(err, sizeof err, "inputs rejected at t = %.6g s", sr.t);
            format_row(st, run, &ps, NULL, err, row, size);
            return;
        }
        omni_metrics_step(&acc, m, &sr.in, &out);
        if (csv != NULL && (sr.k % every == 0 || sr.last))
            csv_row(csv, sr.t, &out);
        if (sr.last)
            break;
        if (rc != OMNI_OK) {
            if (csv != NULL)
                csv_discard(csv);
            snprintf(err, sizeof err, "diverged at t = %.6g s", sr.t);
            format_row(st, run, &ps, NULL, err, row, size);
            return;
        }
    }
    if (csv != NULL && csv_commit(csv, err, sizeof err) != 0) {
        format_row(st, run, &ps, NULL, err, row, size);
        return;
    }
    omni_metrics r;
    omni_metrics_finish(&acc, m, &sr.s, &r);
    format_row(st, run, &ps, &r, NULL, row, size);
}

/* ---- workers ---------------------------------------------------------------- */

typedef struct {
    pid_t pid;
    int task_fd;   /* parent writes "RUN\n" */
    int result_fd; /* worker writes "RUN\tROW\n" */
    long inflight[2];
    int inflight_count;
    char buf[2 * SWEEP_ROW_MAX + 64];
    size_t used;
} worker;

static void worker_main(const study *st, int task_fd, int result_fd)
{
    worker_ctx w;
    memset(&w, 0, sizeof w);
    w.sc = malloc(sizeof *w.sc);
    if (w.sc == NULL)
        _exit(3);
    snprintf(w.runs_dir, sizeof w.runs_dir, "%s/runs", st->dir);
    char digits[32];
    w.digits = snprintf(digits, sizeof digits, "%ld", st->runs > 1 ? st->runs - 1 : 1);
    char in[64];
    size_t have = 0;
    static char msg[SWEEP_ROW_MAX + 64];
    for (;;) {
        char *nl = memchr(in, '\n', have);
        if (nl == NULL) {
            if (have == sizeof in)
                _exit(3);
            ssize_t n = read(task_fd, in + have, sizeof in - have);
            if (n < 0 && errno == EINTR)
                continue;
            if (n <= 0)
                break;
            have += (size_t)n;
            continue;
        }
        *nl = '\0';
        long run = strtol(in, NULL, 10);
        size_t consumed = (size_t)(nl - in) + 1;
        memmove(in, in + consumed, have - consumed);
        have -= consumed;
        int len = snprintf(msg, sizeof msg, "%ld\t", run);
        run_point(st, &w, run, msg + len, sizeof msg - (size_t)len - 1);
        size_t total = strlen(msg);
        msg[total++] = '\n';
        if (write_all(result_fd, msg, total) != 0)
            break;
    }
    free(w.sc);
    _exit(0);
}

static int spawn(const study *st, worker *ws, int index, int count)
{
    int task[2], result[2];
    if (pipe(task) != 0)
        return -1;
    if (pipe(result) != 0) {
        close(task[0]);
        close(task[1]);
        return -1;
    }
    fflush(stdout);
    fflush(stderr);
    pid_t pid = fork();
    if (pid < 0) {
        close(task[0]);
        close(task[1]);
        close(result[0]);
        close(result[1]);
        return -1;
    }
    if (pid == 0) {
        for (int k = 0; k < count; k++)
            if (k != index && ws[k].pid > 0) {
                close(ws[k].task_fd);
                close(ws[k].result_fd);
            }
        close(task[1]);
        close(result[0]);
        signal(SIGPIPE, SIG_DFL);
        worker_main(st, task[0], result[1]);
    }
    close(task[0]);
    close(result[1]);
    worker *w = &ws[index];
    w->pid = pid;
    w->task_fd = task[1];
    w->result_fd = result[0];
    w->inflight_count = 0;
    w->used = 0;
    return 0;
}

static int send_task(worker *w, long run)
{
    char line[32];
    int len = snprintf(line, sizeof line, "%ld\n", run);
    if (write_all(w->task_fd, line, (size_t)len) != 0)
        return -1;
    w->inflight[w->inflight_count++] = run;
    return 0;
}

/* ---- journal ------------------------------------------------------------------ */

static uint64_t point_hash(const study *st, const point_sets *ps)
{
    uint64_t h = st->base_hash;
    for (int j = 0; j < st->vary_count; j++)
        h = fnv1a_str(h, ps->text[j]);
    return h;
}

/* The file's bytes into the hash (0 on success). */
static int hash_file(const char *path, uint64_t *h)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL)
        return -1;
    char buf[8192];
    size_t n;
    while ((n = fread(buf, 1, sizeof buf, f)) > 0)
        *h = fnv1a(*h, buf, n);
    int failed = ferror(f);
    fclose(f);
    return failed ? -1 : 0;
}

static void output_stem(const study *st, char *buf, size_t size)
{
    if (st->shard_n > 0)
        snprintf(buf, size, "%s/%s-sweep-%ld-of-%ld", st->dir, st->name, st->shard_k, st->shard_n);
    else
        snprintf(buf, size, "%s/%s-sweep", st->dir, st->name);
}

/* Reads the journal: rows of this shard's runs whose point is unchanged go into rows[].
 * A missing journal is an empty one. Returns 0, or -1 when out of memory. */
static int journal_read(const study *st, const char *path, char **rows, long *loaded)
{
    *loaded = 0;
    FILE *f = fopen(path, "r");
    char *line = malloc(SWEEP_ROW_MAX + 64);
    if (line == NULL) {
        if (f != NULL)
            fclose(f);
        return -1;
    }
    while (f != NULL && fgets(line, SWEEP_ROW_MAX + 64, f) != NULL) {
        size_t len = strlen(line);
        if (len == 0 || line[len - 1] != '\n')
            continue; /* cut short by a crash */
        line[len - 1] = '\0';
        char *tab1 = strchr(line, '\t');
        char *tab2 = tab1 != NULL ? strchr(tab1 + 1, '\t') : NULL;
        if (tab2 == NULL)
            continue;
        *tab1 = *tab2 = '\0';
        long run;
        if (!parse_long(line, 0, st->runs - 1, &run) || !in_shard(st, run) || rows[run] != NULL)
            continue;
        point_sets ps;
        point_build(st, run, &ps);
        char want[32];
        snprintf(want, sizeof want, "%016llx", (unsigned long long)point_hash(st, &ps));
        if (strcmp(tab1 + 1, want) != 0)
            continue;
        char prefix[32];
        int plen = snprintf(prefix, sizeof prefix, "%ld,", run);
        if (strncmp(tab2 + 1, prefix, (size_t)plen) != 0)
            continue;
        if ((rows[run] = dup_string(tab2 + 1)) == NULL) {
            fclose(f);
            free(line);
            return -1;
        }
        (*loaded)++;
    }
    if (f != NULL)
        fclose(f);
    free(line);
    return 0;
}

/* Rewrites the journal with the rows kept (via a temporary file) and returns it open for
 * appending, or -1. */
static int journal_rewrite(const study *st, const char *path, char *const *rows)
{
    char temp[4400];
    snprintf(temp, sizeof temp, "%s.%ld.tmp", path, (long)getpid());
    FILE *out = fopen(temp, "w");
    if (out == NULL)
        return -1;
    for (long run = 0; run < st->runs; run++) {
        if (rows[run] == NULL)
            continue;
        point_sets ps;
        point_build(st, run, &ps);
        fprintf(out, "%ld\t%016llx\t%s\n", run, (unsigned long long)point_hash(st, &ps), rows[run]);
    }
    if (fclose(out) != 0 || rename(temp, path) != 0) {
        unlink(temp);
        return -1;
    }
    return open(path, O_WRONLY | O_APPEND);
}

/* ---- results: the CSV, the best runs, the plot ----------------------------- */

/* Writes header and rows (NULL entries skipped) to path via a temporary file. */
static int write_csv(const char *path, const char *header, char *const *rows, long count, char *err,
                     size_t err_size)
{
    char temp[4400];
    snprintf(temp, sizeof temp, "%s.%ld.tmp", path, (long)getpid());
    FILE *f = fopen(temp, "w");
    if (f == NULL) {
        snprintf(err, err_size, "%s: cannot create: %s", path, strerror(errno));
        return -1;
    }
    fprintf(f, "%s\n", header);
    for (long k = 0; k < count; k++)
        if (rows[k] != NULL)
            fprintf(f, "%s\n", rows[k]);
    int failed = ferror(f);
    if (fclose(f) != 0 || failed) {
        snprintf(err, err_size, "%s: write error: %s", path, strerror(errno));
        unlink(temp);
        return -1;
    }
    if (rename(temp, path) != 0) {
        snprintf(err, err_size, "%s: cannot rename into place: %s", path, strerror(errno));
        unlink(temp);
        return -1;
    }
    return 0;
}

/* Field `column` (0-based) of a CSV row into buf. */
static int row_field(const char *row, size_t column, char *buf, size_t size)
{
    const char *p = row;
    for (size_t k = 0; k < column; k++) {
        p = strchr(p, ',');
        if (p == NULL)
            return -1;
        p++;
    }
    size_t len = strcspn(p, ",");
    if (len >= size)
        len = size - 1;
    memcpy(buf, p, len);
    buf[len] = '\0';
    return 0;
}

static long header_column(const char *header, const char *name)
{
    long k = 0;
    for (const char *p = header;; k++) {
        size_t len = strcspn(p, ",");
        if (len == strlen(name) && strncmp(p, name, len) == 0)
            return k;
        if (p[len] == '\0')
            return -1;
        p += len + 1;
    }
}

static size_t header_count(const char *header)
{
    size_t n = 1;
    for (const char *p = header; *p; p++)
        n += *p == ',';
    return n;
}

typedef struct {
    long index;
    double score;
} ranked;

static int compare_ranked(const void *a, const void *b)
{
    const ranked *x = a, *y = b;
    if (x->score < y->score)
        return -1;
    if (x->score > y->score)
        return 1;
    return x->index < y->index ? -1 : (x->index > y->index);
}

/* Names of the varied keys: header columns 1 .. keys. */
static int key_count_of(const char *header)
{
    char first[64]; /* the first metric column, in either frame */
    snprintf(first, sizeof first, "%s_vx", per_axis[0].name);
    long c = header_column(header, first);
    if (c < 0) {
        snprintf(first, sizeof first, "%s_w1", per_axis[0].name);
        c = header_column(header, first);
    }
    return c < 1 ? 0 : (int)c - 1;
}

static void print_best(const char *header, char *const *rows, long count, const char *objective, long best)
{
    long col = header_column(header, objective);
    size_t err_col = header_count(header) - 1;
    int keys = key_count_of(header);
    ranked *list = malloc((size_t)(count > 0 ? count : 1) * sizeof *list);
    if (list == NULL)
        return;
    long n = 0;
    for (long k = 0; k < count; k++) {
        char field[SWEEP_VALUE_MAX];
        double v;
        if (rows[k] == NULL || row_field(rows[k], err_col, field, sizeof field) != 0 || field[0] != '\0')
            continue;
        if (row_field(rows[k], (size_t)col, field, sizeof field) != 0 || !parse_double(field, &v))
            continue;
        list[n].index = k;
        list[n].score = signed_metric(objective) ? fabs(v) : v;
        n++;
    }
    qsort(list, (size_t)n, sizeof *list, compare_ranked);
    printf("  best by %s%s:%s\n", objective, signed_metric(objective) ? " (smallest magnitude)" : " (smallest)",
           n == 0 ? " no run has a value" : "");
    for (long r = 0; r < n && r < best; r++) {
        const char *row = rows[list[r].index];
        char field[SWEEP_VALUE_MAX], name[SWEEP_KEY_MAX];
        row_field(row, 0, field, sizeof field);
        printf("    run %s:", field);
        for (int j = 1; j <= keys; j++) {
            row_field(header, (size_t)j, name, sizeof name);
            row_field(row, (size_t)j, field, sizeof field);
            printf(" %s=%s", name, field);
        }
        row_field(row, (size_t)col, field, sizeof field);
        printf("  %s=%s\n", objective, field);
    }
    free(list);
}

/* Distinct numeric values of column col, sorted; returns how many (0 if one is not a number). */
static int compare_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : (x > y);
}

static long distinct_values(char *const *rows, long count, long col, double *out)
{
    long n = 0;
    for (long k = 0; k < count; k++) {
        char field[SWEEP_VALUE_MAX];
        double v;
        if (rows[k] == NULL)
            continue;
        if (row_field(rows[k], (size_t)col, field, sizeof field) != 0 || !parse_double(field, &v))
            return 0;
        out[n++] = v;
    }
    qsort(out, (size_t)n, sizeof *out, compare_double);
    long d = 0;
    for (long k = 0; k < n; k++)
        if (d == 0 || out[k] > out[d - 1])
            out[d++] = out[k];
    return d;
}

/* Evenly spaced to a part in a million of the span. */
static int evenly_spaced(const double *v, long n)
{
    if (n < 2)
        return 0;
    double step = (v[n - 1] - v[0]) / (double)(n - 1);
    for (long k = 1; k < n; k++)
        if (fabs(v[k] - v[k - 1] - step) > 1e-6 * (v[n - 1] - v[0]))
            return 0;
    return 1;
}

static void write_quoted(FILE *f, const char *text)
{
    fputc('\'', f);
    for (; *text; text++) {
        if (*text == '\'')
            fputc('\'', f);
        fputc(*text, f);
    }
    fputc('\'', f);
}

/* Runs gnuplot on script in dir; 0 done, 1 no gnuplot, -1 it failed. */
static int run_gnuplot(const char *dir, const char *script)
{
    fflush(stdout);
    fflush(stderr);
    pid_t pid = fork();
    if (pid < 0)
        return -1;
    if (pid == 0) {
        int null_fd = open("/dev/null", O_RDWR);
        if (null_fd >= 0) {
            dup2(null_fd, STDIN_FILENO);
            dup2(null_fd, STDOUT_FILENO);
        }
        if (chdir(dir) == 0) {
            char *const argv[] = {(char *)"gnuplot", (char *)script, NULL};
            execvp("gnuplot", argv);
        }
        _exit(127);
    }
    int status;
    while (waitpid(pid, &status, 0) < 0)
        if (errno != EINTR)
            return -1;
    if (WIFEXITED(status) && WEXITSTATUS(status) == 127)
        return 1;
    return WIFEXITED(status) && WEXITSTATUS(status) == 0 ? 0 : -1;
}

/* DIR/STEM.gp and DIR/STEM.png: the objective over one varied key (a line) or two (a heat map). */
static int plot_objective(const char *dir, const char *stem, const char *header, char *const *rows, long count,
                          const char *objective)
{
    int keys = key_count_of(header);
    if (keys < 1 || keys > 2) {
        fprintf(stderr, "omnisim: notice: no plot of %s: it needs one or two varied keys, the study has %d\n",
                objective, keys);
        return 0;
    }
    double *xs = malloc((size_t)(count > 0 ? count : 1) * sizeof *xs);
    double *ys = malloc((size_t)(count > 0 ? count : 1) * sizeof *ys);
    if (xs == NULL || ys == NULL)
        return free(xs), free(ys), -1;
    long nx = distinct_values(rows, count, 1, xs), ny = keys == 2 ? distinct_values(rows, count, 2, ys) : 1;
    int image = keys == 2 && evenly_spaced(xs, nx) && evenly_spaced(ys, ny) && nx * ny == count;
    free(xs);
    free(ys);
    if (nx == 0 || ny == 0) {
        fprintf(stderr, "omnisim: notice: no plot of %s: a varied key is not numeric\n", objective);
        return 0;
    }
    char k1[SWEEP_KEY_MAX], k2[SWEEP_KEY_MAX] = "";
    row_field(header, 1, k1, sizeof k1);
    if (keys == 2)
        row_field(header, 2, k2, sizeof k2);

    char gp_name[600], png_name[600], tmp_png[700], csv_name[600], path[5000];
    snprintf(gp_name, sizeof gp_name, "%s.gp", stem);
    snprintf(png_name, sizeof png_name, "%s.png", stem);
    snprintf(tmp_png, sizeof tmp_png, ".%s.png.%ld.tmp", stem, (long)getpid());
    snprintf(csv_name, sizeof csv_name, "%s.csv", stem);
    snprintf(path, sizeof path, "%s/%s", dir, gp_name);
    FILE *f = fopen(path, "w");
    if (f == NULL)
        return fprintf(stderr, "omnisim: %s: cannot create: %s\n", path, strerror(errno)), -1;
    fprintf(f, "# omnisim sweep: %s over %s%s%s, drawn from the sweep's CSV.\n"
               "# Draw it again in this folder with:  gnuplot %s\n"
               "# Another metric:  gnuplot -e \"metric='energy'\" %s\n\n",
            objective, k1, keys == 2 ? " and " : "", k2, gp_name, gp_name);
    fputs("if (!exists(\"datafile\")) datafile = ", f);
    write_quoted(f, csv_name);
    fputs("\nif (!exists(\"outfile\")) outfile = ", f);
    write_quoted(f, png_name);
    fputs("\nif (!exists(\"metric\")) metric = ", f);
    write_quoted(f, objective);
    fputs("\nkey1 = ", f);
    write_quoted(f, k1);
    if (keys == 2) {
        fputs("\nkey2 = ", f);
        write_quoted(f, k2);
    }
    fputs("\n\nset encoding utf8\n"
          "set terminal pngcairo size 1200,900 enhanced font 'DejaVu Sans,14'\n"
          "set output outfile\n"
          "set datafile separator comma\n"
          "set datafile missing 'nan'\n"
          "set title metric.' over '.key1",
          f);
    fputs(keys == 2 ? ".' and '.key2 noenhanced\n" : " noenhanced\n", f);
    fputs("set xlabel key1 noenhanced\n", f);
    if (keys == 1) {
        fputs("set ylabel metric noenhanced\n"
              "set grid\n"
              "plot datafile using key1:metric smooth unique with linespoints lw 2 pt 7 notitle\n",
              f);
    } else {
        fputs("set ylabel key2 noenhanced\n"
              "set cblabel metric noenhanced\n"
              "set palette defined (0 '#440154', 1 '#3b528b', 2 '#21918c', 3 '#5ec962', 4 '#fde725')\n",
              f);
        if (image)
            fputs("set autoscale xfix\nset autoscale yfix\n"
                  "plot datafile using key1:key2:metric with image notitle, \\\n"
                  "     datafile using key1:key2:(sprintf('%.3g', column(metric))) with labels "
                  "font ',9' tc rgb 'white' notitle\n",
                  f);
        else
            fputs("set grid\n"
                  "plot datafile using key1:key2:metric with points pt 5 ps 2.5 lc palette notitle\n",
                  f);
    }
    fputs("set output\n", f);
    if (fclose(f) != 0)
        return fprintf(stderr, "omnisim: %s: write error\n", path), -1;

    /* Draw into a temporary picture, renamed into place when gnuplot succeeded. */
    char script[1400];
    snprintf(script, sizeof script, "%s", gp_name);
    char cmd_file[5000];
    snprintf(cmd_file, sizeof cmd_file, "%s/.%s.%ld.run.gp", dir, stem, (long)getpid());
    FILE *c = fopen(cmd_file, "w");
    if (c == NULL)
        return -1;
    fputs("outfile = ", c);
    write_quoted(c, tmp_png);
    fputs("\nload ", c);
    write_quoted(c, script);
    fputc('\n', c);
    fclose(c);
    char cmd_name[1400];
    snprintf(cmd_name, sizeof cmd_name, ".%s.%ld.run.gp", stem, (long)getpid());
    int rc = run_gnuplot(dir, cmd_name);
    unlink(cmd_file);
    char tmp_path[5000], png_path[5000];
    snprintf(tmp_path, sizeof tmp_path, "%s/%s", dir, tmp_png);
    snprintf(png_path, sizeof png_path, "%s/%s", dir, png_name);
    if (rc == 1) {
        unlink(tmp_path);
        fprintf(stderr, "omnisim: notice: gnuplot is not installed; %s is written, the picture is not\n", path);
        return 0;
    }
    if (rc != 0 || rename(tmp_path, png_path) != 0) {
        unlink(tmp_path);
        return fprintf(stderr, "omnisim: gnuplot could not draw %s\n", png_path), -1;
    }
    printf("  wrote %s\n", png_path);
    return 0;
}

/* ---- omnisim sweep --------------------------------------------------------- */

static int parse_args(study *st, int argc, char **argv)
{
    const char *sample = NULL, *runs = NULL, *seed = NULL, *jobs = NULL, *shard = NULL, *best = NULL;
    st->dir = "out";
    st->best = SWEEP_BEST_DEFAULT;
    for (int k = 1; k < argc; k++) {
        const char *a = argv[k];
        const char *value = NULL;
        static const char *const with_value[] = {"--vary", "--set", "--sample", "--runs", "--seed", "-j",
                                                 "--jobs", "--shard", "-o", "--objective", "--best", NULL};
        int takes = 0;
        for (int t = 0; with_value[t] != NULL; t++) {
            size_t len = strlen(with_value[t]);
            if (strcmp(a, with_value[t]) == 0) {
                if (k + 1 >= argc)
                    return bad("%s needs a value\n%s", a, sweep_usage);
                value = argv[++k];
                takes = 1;
            } else if (strncmp(a, with_value[t], len) == 0 && a[len] == '=' && a[1] == '-') {
                value = a + len + 1;
                takes = 1;
            } else if (strcmp(with_value[t], "-j") == 0 && strncmp(a, "-j", 2) == 0 && isdigit((unsigned char)a[2])) {
                value = a + 2;
                takes = 1;
            }
            if (takes) {
                a = with_value[t];
                break;
            }
        }
        if (!takes) {
            if (strcmp(a, "--keep-runs") == 0)
                st->keep_runs = 1;
            else if (strcmp(a, "--no-plots") == 0)
                st->no_plots = 1;
            else if (strcmp(a, "--progress") == 0)
                st->progress = 1;
            else if (a[0] == '-' && a[1] != '\0')
                return bad("unknown option '%s'\n%s", a, sweep_usage);
            else if (st->path == NULL)
                st->path = a;
            else
                return bad("more than one scenario ('%s')\n%s", a, sweep_usage);
            continue;
        }
        if (strcmp(a, "--vary") == 0) {
            if (st->vary_count == SWEEP_MAX_KEYS)
                return bad("more than %d --vary options", SWEEP_MAX_KEYS);
            if (parse_vary(value, &st->vary[st->vary_count]) != 0)
                return EXIT_BAD_INPUT;
            for (int j = 0; j < st->vary_count; j++)
                if (strcmp(st->vary[j].key, st->vary[st->vary_count].key) == 0)
                    return bad("--vary %s is given twice", st->vary[j].key);
            st->vary_count++;
        } else if (strcmp(a, "--set") == 0) {
            if (st->set_count == SWEEP_MAX_SETS)
                return bad("more than %d --set options", SWEEP_MAX_SETS);
            st->sets[st->set_count++] = value;
        } else if (strcmp(a, "--sample") == 0) {
            sample = value;
        } else if (strcmp(a, "--runs") == 0) {
            runs = value;
        } else if (strcmp(a, "--seed") == 0) {
            seed = value;
        } else if (strcmp(a, "-j") == 0 || strcmp(a, "--jobs") == 0) {
            jobs = value;
        } else if (strcmp(a, "--shard") == 0) {
            shard = value;
        } else if (strcmp(a, "-o") == 0) {
            st->dir = value;
        } else if (strcmp(a, "--objective") == 0) {
            st->objective = value;
        } else if (strcmp(a, "--best") == 0) {
            best = value;
        }
    }
    if (st->path == NULL)
        return bad("sweep needs a scenario file\n%s", sweep_usage);
    if (st->vary_count == 0)
        return bad("sweep needs at least one --vary KEY=...\n%s", sweep_usage);
    if (sample == NULL || strcmp(sample, "grid") == 0)
        st->sample = SAMPLE_GRID;
    else if (strcmp(sample, "random") == 0)
        st->sample = SAMPLE_RANDOM;
    else if (strcmp(sample, "lhs") == 0)
        st->sample = SAMPLE_LHS;
    else
        return bad("--sample %s: must be random or lhs", sample);
    if (runs != NULL) {
        if (st->sample == SAMPLE_GRID)
            return bad("--runs needs --sample random|lhs (a grid has as many runs as points)");
        if (!parse_long(runs, 1, SWEEP_MAX_RUNS, &st->runs))
            return bad("--runs %s: must be a whole number from 1 to %d", runs, SWEEP_MAX_RUNS);
    }
    st->seed = 1;
    if (seed != NULL) {
        long s;
        if (st->sample == SAMPLE_GRID)
            return bad("--seed needs --sample random|lhs");
        if (!parse_long(seed, 0, 2147483647L, &s))
            return bad("--seed %s: must be a whole number from 0 to 2147483647", seed);
        st->seed = (uint64_t)s;
    }
    long ncpu = sysconf(_SC_NPROCESSORS_ONLN);
    st->jobs = ncpu > 0 ? (int)(ncpu < SWEEP_MAX_JOBS ? ncpu : SWEEP_MAX_JOBS) : 1;
    if (jobs != NULL) {
        long j;
        if (!parse_long(jobs, 1, SWEEP_MAX_JOBS, &j))
            return bad("-j %s: must be a whole number from 1 to %d", jobs, SWEEP_MAX_JOBS);
        st->jobs = (int)j;
    }
    if (shard != NULL) {
        char *slash = strchr(shard, '/');
        char kpart[32];
        if (slash == NULL || (size_t)(slash - shard) >= sizeof kpart)
            return bad("--shard %s: expected K/N (1 <= K <= N)", shard);
        memcpy(kpart, shard, (size_t)(slash - shard));
        kpart[slash - shard] = '\0';
        if (!parse_long(kpart, 1, SWEEP_MAX_RUNS, &st->shard_k) ||
            !parse_long(slash + 1, 1, SWEEP_MAX_RUNS, &st->shard_n) || st->shard_k > st->shard_n)
            return bad("--shard %s: expected K/N with 1 <= K <= N (K counts from 1)", shard);
    }
    if (best != NULL) {
        if (!parse_long(best, 1, SWEEP_MAX_RUNS, &st->best))
            return bad("--best %s: must be a whole number >= 1", best);
        if (st->objective == NULL)
            return bad("--best needs --objective METRIC");
    }
    return 0;
}

/* Every point of this shard through scenario_load, as `omnisim run --set` would take it. */
static int validate(study *st, scenario *sc, char *const *done)
{
    char err[SWEEP_ERR_MAX];
    /* Each list value alone first: the message then names the one bad value. */
    {
        for (int j = 0; j < st->vary_count; j++) {
            const vary_spec *v = &st->vary[j];
            char text[SWEEP_KEY_MAX + SWEEP_VALUE_MAX + 2];
            size_t checks = v->range && st->sample != SAMPLE_GRID ? 2 : v->value_count;
            for (size_t i = 0; i < checks; i++) {
                const char *sets[SWEEP_MAX_SETS + 1];
                for (size_t k = 0; k < st->set_count; k++)
                    sets[k] = st->sets[k];
                char value[64];
                if (v->range && st->sample != SAMPLE_GRID)
                    format_value(value, sizeof value, i == 0 ? v->start : v->stop);
                snprintf(text, sizeof text, "%s=%s", v->key,
                         v->range && st->sample != SAMPLE_GRID ? value : v->values[i]);
                sets[st->set_count] = text;
                if (scenario_load(sc, st->path, sets, st->set_count + 1, err, sizeof err) != 0) {
                    if (strncmp(err, "--set ", 6) == 0)
                        fprintf(stderr, "%s\n", err);
                    else
                        fprintf(stderr, "%s (with --set %s)\n", err, text);
                    return EXIT_BAD_INPUT;
                }
            }
        }
    }
    for (long run = 0; run < st->runs; run++) {
        if (!in_shard(st, run) || done[run] != NULL)
            continue;
        point_sets ps;
        point_build(st, run, &ps);
        if (scenario_load(sc, st->path, ps.sets, ps.count, err, sizeof err) != 0) {
            fprintf(stderr, "%s (run %ld:", err, run);
            for (int j = 0; j < st->vary_count; j++)
                fprintf(stderr, " --set %s", ps.text[j]);
            fputs(")\n", stderr);
            return EXIT_BAD_INPUT;
        }
        if (sc->params.wheel_count != st->wheels ||
            (sc->command_frame == OMNI_FRAME_WHEELS) != (st->frame == OMNI_FRAME_WHEELS))
            return bad("run %ld: every point of a sweep must keep the scenario's wheel count and command frame",
                       run);
    }
    return 0;
}

static void free_study(study *st)
{
    for (int j = 0; j < st->vary_count; j++) {
        for (size_t i = 0; i < st->vary[j].value_count; i++)
            free(st->vary[j].values[i]);
        free(st->vary[j].values);
        free(st->vary[j].perm);
    }
}

static int sweep_main(study *st, scenario *sc)
{
    char err[SWEEP_ERR_MAX];
    if (scenario_load(sc, st->path, st->sets, st->set_count, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        return EXIT_BAD_INPUT;
    }
    snprintf(st->name, sizeof st->name, "%s", sc->name);
    st->wheels = sc->params.wheel_count;
    st->frame = sc->command_frame == OMNI_FRAME_WHEELS ? OMNI_FRAME_WHEELS : OMNI_FRAME_LOCAL;
    st->axes = st->frame == OMNI_FRAME_WHEELS ? st->wheels : 3;
    st->plots = sc->plots && !st->no_plots;
    if (expand(st) != 0)
        return EXIT_BAD_INPUT;
    build_header(st);
    if (st->objective != NULL) {
        long c = header_column(st->header, st->objective);
        if (c <= st->vary_count || (size_t)c + 1 >= header_count(st->header))
            return bad("--objective %s: not a metric; the metrics are the columns after the varied keys in:\n  %s",
                       st->objective, st->header);
    }
    st->base_hash = fnv1a_str(0xcbf29ce484222325ull, "omnisim " OMNISIM_VERSION " " OMNI_NUM_NAME);
    st->base_hash = fnv1a_str(st->base_hash, st->header);
    if (hash_file(st->path, &st->base_hash) != 0)
        return bad("%s: cannot read: %s", st->path, strerror(errno));
    for (size_t k = 0; k < st->set_count; k++)
        st->base_hash = fnv1a_str(st->base_hash, st->sets[k]);

    char stem[4200], journal_path[4300], csv_path[4300];
    output_stem(st, stem, sizeof stem);
    snprintf(journal_path, sizeof journal_path, "%s.journal", stem);
    snprintf(csv_path, sizeof csv_path, "%s.csv", stem);
    char **rows = calloc((size_t)st->runs, sizeof *rows);
    if (rows == NULL)
        return bad("out of memory");
    int status = 0;
    long loaded = 0, failed = 0, done_count = 0, todo = 0;
    int journal_fd = -1;
    worker *ws = NULL;

    /* The journal's runs first: they passed the checks when they ran. Then every other point
     * of this shard is checked before anything runs, and only then the journal rewritten. */
    if (journal_read(st, journal_path, rows, &loaded) != 0) {
        status = bad("out of memory");
        goto done;
    }
    status = validate(st, sc, rows);
    if (status != 0)
        goto done;
    if (make_dirs(st->dir) != 0) {
        status = bad("%s: cannot create the output folder: %s", st->dir, strerror(errno));
        goto done;
    }
    journal_fd = journal_rewrite(st, journal_path, rows);
    if (journal_fd < 0) {
        status = bad("%s: cannot write the journal: %s", journal_path, strerror(errno));
        goto done;
    }
    if (st->keep_runs) {
        char runs_dir[4300];
        snprintf(runs_dir, sizeof runs_dir, "%s/runs", st->dir);
        if (make_dirs(runs_dir) != 0) {
            status = bad("%s: cannot create: %s", runs_dir, strerror(errno));
            goto done;
        }
    }

    long *queue = malloc((size_t)st->runs * sizeof *queue);
    if (queue == NULL) {
        status = bad("out of memory");
        goto done;
    }
    for (long run = 0; run < st->runs; run++)
        if (in_shard(st, run) && rows[run] == NULL)
            queue[todo++] = run;
    long next = 0;
    int jobs = st->jobs < todo ? st->jobs : (int)todo;
    double started = wall_seconds(), last_report = started;
    ws = calloc((size_t)(jobs > 0 ? jobs : 1), sizeof *ws);
    if (ws == NULL) {
        free(queue);
        status = bad("out of memory");
        goto done;
    }
    signal(SIGPIPE, SIG_IGN);
    for (int k = 0; k < jobs; k++) {
        if (spawn(st, ws, k, jobs) != 0) {
            fprintf(stderr, "omnisim: cannot start a worker process: %s\n", strerror(errno));
            status = EXIT_SIM_FAILED;
            break;
        }
    }
    /* Two runs in flight per worker (one to work on, one queued), dealt round the workers. */
    for (int q = 0; q < 2; q++)
        for (int k = 0; k < jobs && next < todo; k++)
            if (ws[k].pid > 0 && send_task(&ws[k], queue[next]) == 0)
                next++;
    int alive = 0;
    for (int k = 0; k < jobs; k++)
        alive += ws[k].pid > 0;
    struct pollfd *fds = calloc((size_t)(jobs > 0 ? jobs : 1), sizeof *fds);
    while (alive > 0 && fds != NULL) {
        for (int k = 0; k < jobs; k++) /* no more work: an idle worker sees EOF and exits */
            if (ws[k].pid > 0 && ws[k].task_fd >= 0 && ws[k].inflight_count == 0 && next >= todo) {
                close(ws[k].task_fd);
                ws[k].task_fd = -1;
            }
        for (int k = 0; k < jobs; k++) {
            fds[k].fd = ws[k].pid > 0 ? ws[k].result_fd : -1;
            fds[k].events = POLLIN;
            fds[k].revents = 0;
        }
        if (poll(fds, (nfds_t)jobs, 1000) < 0) {
            if (errno == EINTR)
                continue;
            break;
        }
        for (int k = 0; k < jobs; k++) {
            worker *w = &ws[k];
            if (w->pid <= 0 || !(fds[k].revents & (POLLIN | POLLHUP | POLLERR)))
                continue;
            ssize_t n = read(w->result_fd, w->buf + w->used, sizeof w->buf - w->used);
            if (n < 0 && errno == EINTR)
                continue;
            if (n > 0) {
                w->used += (size_t)n;
                char *nl;
                while ((nl = memchr(w->buf, '\n', w->used)) != NULL) {
                    *nl = '\0';
                    char *tab = strchr(w->buf, '\t');
                    long run = strtol(w->buf, NULL, 10);
                    if (tab != NULL && w->inflight_count > 0 && w->inflight[0] == run) {
                        rows[run] = dup_string(tab + 1);
                        point_sets ps;
                        point_build(st, run, &ps);
                        char line[SWEEP_ROW_MAX + 64];
                        int len = snprintf(line, sizeof line, "%ld\t%016llx\t%s\n", run,
                                           (unsigned long long)point_hash(st, &ps), tab + 1);
                        if (len > 0 && (size_t)len < sizeof line)
                            write_all(journal_fd, line, (size_t)len);
                        done_count++;
                        w->inflight[0] = w->inflight[1];
                        w->inflight_count--;
                        if (next < todo && send_task(w, queue[next]) == 0)
                            next++;
                    }
                    size_t consumed = (size_t)(nl - w->buf) + 1;
                    memmove(w->buf, w->buf + consumed, w->used - consumed);
                    w->used -= consumed;
                }
                continue;
            }
            /* The worker is gone: reap it; a run it died in is a row with that error. */
            close(w->result_fd);
            if (w->task_fd >= 0)
                close(w->task_fd);
            int wstatus = 0;
            waitpid(w->pid, &wstatus, 0);
            w->pid = 0;
            alive--;
            if (w->inflight_count > 0) {
                long run = w->inflight[0];
                point_sets ps;
                char row[SWEEP_ROW_MAX], why[128];
                point_build(st, run, &ps);
                if (WIFSIGNALED(wstatus))
                    snprintf(why, sizeof why, "the worker died from signal %d in this run", WTERMSIG(wstatus));
                else
                    snprintf(why, sizeof why, "the worker exited with status %d in this run",
                             WIFEXITED(wstatus) ? WEXITSTATUS(wstatus) : -1);
                format_row(st, run, &ps, NULL, why, row, sizeof row);
                rows[run] = dup_string(row); /* not journaled: a rerun tries it again */
                done_count++;
                if (w->inflight_count > 1)
                    queue[--next] = w->inflight[1]; /* hand it out again */
                w->inflight_count = 0;
            }
            if (next < todo) {
                if (spawn(st, ws, k, jobs) == 0) {
                    alive++;
                    for (int q = 0; q < 2 && next < todo; q++)
                        if (send_task(w, queue[next]) == 0)
                            next++;
                } else {
                    fprintf(stderr, "omnisim: cannot restart a worker process: %s\n", strerror(errno));
                    status = EXIT_SIM_FAILED;
                }
            }
        }
        double now = wall_seconds();
        if (st->progress && now - last_report >= 2.0) {
            fprintf(stderr, "omnisim: sweep %s: %ld of %ld runs\n", st->name, done_count, todo);
            last_report = now;
        }
    }
    free(fds);
    double elapsed = wall_seconds() - started;
    free(queue);
    if (done_count < todo && status == 0) {
        fprintf(stderr, "omnisim: %ld of %ld runs did not finish; rerun the same command to resume\n",
                todo - done_count, todo);
        status = EXIT_SIM_FAILED;
        goto done;
    }
    if (status != 0)
        goto done;

    if (write_csv(csv_path, st->header, rows, st->runs, err, sizeof err) != 0) {
        fprintf(stderr, "omnisim: %s\n", err);
        status = EXIT_SIM_FAILED;
        goto done;
    }
    size_t err_col = header_count(st->header) - 1;
    long total = 0;
    for (long run = 0; run < st->runs; run++) {
        char field[8];
        if (rows[run] == NULL)
            continue;
        total++;
        if (row_field(rows[run], err_col, field, sizeof field) == 0 && field[0] != '\0')
            failed++;
    }
    printf("%s: %ld runs", st->name, total);
    if (st->shard_n > 0)
        printf(" (shard %ld of %ld of a study of %ld)", st->shard_k, st->shard_n, st->runs);
    printf("; ran %ld in %.3f s on %d job%s (%.0f runs/s), %ld from the journal, %ld failed\n", done_count,
           elapsed, jobs, jobs == 1 ? "" : "s", elapsed > 0.0 ? (double)done_count / elapsed : 0.0, loaded, failed);
    printf("  wrote %s\n", csv_path);
    if (st->objective != NULL) {
        print_best(st->header, rows, st->runs, st->objective, st->best);
        if (st->plots && st->shard_n == 0) {
            const char *slash = strrchr(stem, '/');
            if (plot_objective(st->dir, slash != NULL ? slash + 1 : stem, st->header, rows, st->runs,
                               st->objective) != 0)
                status = EXIT_SIM_FAILED;
        }
    }
done:
    if (journal_fd >= 0)
        close(journal_fd);
    if (ws != NULL) {
        for (int k = 0; k < st->jobs && k < (int)todo; k++)
            if (ws[k].pid > 0) {
                kill(ws[k].pid, SIGTERM);
                waitpid(ws[k].pid, NULL, 0);
            }
        free(ws);
    }
    for (long run = 0; run < st->runs; run++)
        free(rows[run]);
    free(rows);
    return status;
}

int cmd_sweep(int argc, char **argv)
{
    study *st = calloc(1, sizeof *st);
    scenario *sc = malloc(sizeof *sc);
    if (st == NULL || sc == NULL)
        return free(st), free(sc), fprintf(stderr, "omnisim: out of memory\n"), EXIT_SIM_FAILED;
    int status = parse_args(st, argc, argv);
    if (status == 0)
        status = sweep_main(st, sc);
    free_study(st);
    free(st);
    free(sc);
    return status;
}

/* ---- omnisim merge ---------------------------------------------------------- */

typedef struct {
    char name[256];
    long k, n;
    char path[4400];
} shard_file;

/* NAME-sweep-K-of-N.csv -> its parts. */
static int parse_shard_name(const char *file, shard_file *s)
{
    size_t len = strlen(file);
    if (len < 4 || strcmp(file + len - 4, ".csv") != 0)
        return 0;
    const char *of = NULL;
    for (const char *p = strstr(file, "-of-"); p != NULL; p = strstr(p + 1, "-of-"))
        of = p;
    if (of == NULL)
        return 0;
    char num[32];
    size_t nlen = (size_t)(file + len - 4 - (of + 4));
    if (nlen == 0 || nlen >= sizeof num)
        return 0;
    memcpy(num, of + 4, nlen);
    num[nlen] = '\0';
    if (!parse_long(num, 1, SWEEP_MAX_RUNS, &s->n))
        return 0;
    const char *dash = of;
    while (dash > file && isdigit((unsigned char)dash[-1]))
        dash--;
    if (dash == of || (size_t)(dash - file) < 7 || strncmp(dash - 7, "-sweep-", 7) != 0)
        return 0;
    size_t klen = (size_t)(of - dash);
    if (klen >= sizeof num)
        return 0;
    memcpy(num, dash, klen);
    num[klen] = '\0';
    if (!parse_long(num, 1, s->n, &s->k))
        return 0;
    size_t name_len = (size_t)(dash - 7 - file);
    if (name_len == 0 || name_len >= sizeof s->name)
        return 0;
    memcpy(s->name, file, name_len);
    s->name[name_len] = '\0';
    return 1;
}

static int compare_shards(const void *a, const void *b)
{
    const shard_file *x = a, *y = b;
    int c = strcmp(x->name, y->name);
    return c != 0 ? c : (x->k < y->k ? -1 : (x->k > y->k));
}

/* Reads a CSV into header and a growing array of row strings. */
static int read_rows(const char *path, char *header, size_t header_size, char ***rows, long *count, long *cap)
{
    FILE *f = fopen(path, "r");
    if (f == NULL)
        return bad("%s: cannot open: %s", path, strerror(errno));
    char *line = malloc(SWEEP_ROW_MAX + 64);
    if (line == NULL)
        return fclose(f), bad("out of memory");
    int status = 0, first = 1;
    long lineno = 0;
    while (fgets(line, SWEEP_ROW_MAX + 64, f) != NULL) {
        lineno++;
        size_t len = strlen(line);
        if (len == 0 || line[len - 1] != '\n') {
            status = bad("%s:%ld: line cut short or too long", path, lineno);
            break;
        }
        line[len - 1] = '\0';
        if (first) {
            snprintf(header, header_size, "%s", line);
            first = 0;
            continue;
        }
        if (*count == *cap) {
            long ncap = *cap ? 2 * *cap : 1024;
            char **grown = realloc(*rows, (size_t)ncap * sizeof *grown);
            if (grown == NULL) {
                status = bad("out of memory");
                break;
            }
            *rows = grown;
            *cap = ncap;
        }
        if (((*rows)[*count] = dup_string(line)) == NULL) {
            status = bad("out of memory");
            break;
        }
        (*count)++;
    }
    if (status == 0 && first)
        status = bad("%s: empty (no header)", path);
    free(line);
    fclose(f);
    return status;
}

static int compare_rows(const void *a, const void *b)
{
    long x = strtol(*(char *const *)a, NULL, 10), y = strtol(*(char *const *)b, NULL, 10);
    return x < y ? -1 : (x > y);
}

static int merge_group(const shard_file *group, size_t count, const char *out_dir, const char *objective, long best,
                       int plots)
{
    const char *name = group[0].name;
    long n = group[0].n;
    for (size_t k = 0; k < count; k++)
        if (group[k].n != n)
            return bad("%s: shards of different splits (%s and %s)", name, group[0].path, group[k].path);
    for (size_t k = 1; k < count; k++)
        if (group[k].k == group[k - 1].k)
            return bad("%s: shard %ld of %ld found twice (%s and %s)", name, group[k].k, n, group[k - 1].path,
                       group[k].path);
    if ((long)count != n) {
        char missing[1024] = "";
        size_t used = 0;
        for (long want = 1, k = 0; want <= n && used + 24 < sizeof missing; want++) {
            if ((size_t)k < count && group[k].k == want) {
                k++;
                continue;
            }
            used += (size_t)snprintf(missing + used, sizeof missing - used, "%s%ld", used ? ", " : "", want);
        }
        return bad("%s: shards %s of %ld missing (not finished, or in a folder not named)", name, missing, n);
    }
    char header[SWEEP_ROW_MAX], first_header[SWEEP_ROW_MAX];
    char **rows = NULL;
    long row_count = 0, cap = 0;
    int status = 0;
    for (size_t k = 0; k < count && status == 0; k++) {
        long before = row_count;
        status = read_rows(group[k].path, header, sizeof header, &rows, &row_count, &cap);
        if (status != 0)
            break;
        if (k == 0)
            snprintf(first_header, sizeof first_header, "%s", header);
        else if (strcmp(header, first_header) != 0)
            status = bad("%s: its columns differ from %s's: not the same study", group[k].path, group[0].path);
        for (long r = before; r < row_count && status == 0; r++) {
            long run = strtol(rows[r], NULL, 10);
            if (run % n != group[k].k - 1)
                status = bad("%s: run %ld does not belong to shard %ld of %ld", group[k].path, run, group[k].k, n);
        }
    }
    if (status == 0) {
        qsort(rows, (size_t)row_count, sizeof *rows, compare_rows);
        for (long r = 0; r < row_count && status == 0; r++)
            if (strtol(rows[r], NULL, 10) != r)
                status = bad("%s: the shards do not hold runs 0 to %ld exactly once (run %ld)", name, row_count - 1, r);
    }
    if (status == 0) {
        char path[4400], err[SWEEP_ERR_MAX];
        snprintf(path, sizeof path, "%s/%s-sweep.csv", out_dir, name);
        if (make_dirs(out_dir) != 0) {
            status = bad("%s: cannot create the output folder: %s", out_dir, strerror(errno));
        } else if (write_csv(path, first_header, rows, row_count, err, sizeof err) != 0) {
            fprintf(stderr, "omnisim: %s\n", err);
            status = EXIT_SIM_FAILED;
        } else {
            printf("%s: %ld runs from %ld shards\n  wrote %s\n", name, row_count, n, path);
            if (objective != NULL) {
                long c = header_column(first_header, objective);
                if (c <= key_count_of(first_header) || (size_t)c + 1 >= header_count(first_header)) {
                    status = bad("--objective %s: not a metric of %s", objective, path);
                } else {
                    print_best(first_header, rows, row_count, objective, best);
                    char stem[300];
                    snprintf(stem, sizeof stem, "%s-sweep", name);
                    if (plots && plot_objective(out_dir, stem, first_header, rows, row_count, objective) != 0)
                        status = EXIT_SIM_FAILED;
                }
            }
        }
    }
    for (long r = 0; r < row_count; r++)
        free(rows[r]);
    free(rows);
    return status;
}

int cmd_merge(int argc, char **argv)
{
    const char *dirs[256], *out_dir = NULL, *objective = NULL;
    size_t dir_count = 0;
    long best = SWEEP_BEST_DEFAULT;
    int plots = 1;
    for (int k = 1; k < argc; k++) {
        const char *a = argv[k];
        if (strcmp(a, "-o") == 0 || strcmp(a, "--objective") == 0 || strcmp(a, "--best") == 0) {
            if (k + 1 >= argc)
                return bad("%s needs a value\n%s", a, sweep_usage);
            const char *v = argv[++k];
            if (a[1] == 'o')
                out_dir = v;
            else if (a[2] == 'o')
                objective = v;
            else if (!parse_long(v, 1, SWEEP_MAX_RUNS, &best))
                return bad("--best %s: must be a whole number >= 1", v);
        } else if (strcmp(a, "--no-plots") == 0) {
            plots = 0;
        } else if (a[0] == '-' && a[1] != '\0') {
            return bad("unknown option '%s'\n%s", a, sweep_usage);
        } else if (dir_count == sizeof dirs / sizeof dirs[0]) {
            return bad("more than %zu folders", sizeof dirs / sizeof dirs[0]);
        } else {
            dirs[dir_count++] = a;
        }
    }
    if (dir_count == 0)
        return bad("merge needs the folders of the shards\n%s", sweep_usage);
    if (out_dir == NULL)
        out_dir = dirs[0];
    shard_file *files = NULL;
    size_t count = 0, cap = 0;
    int status = 0;
    for (size_t d = 0; d < dir_count && status == 0; d++) {
        DIR *dir = opendir(dirs[d]);
        if (dir == NULL) {
            status = bad("%s: cannot open: %s", dirs[d], strerror(errno));
            break;
        }
        for (struct dirent *e; (e = readdir(dir)) != NULL;) {
            shard_file s;
            if (e->d_name[0] == '.' || !parse_shard_name(e->d_name, &s))
                continue;
            if (count == cap) {
                size_t ncap = cap ? 2 * cap : 64;
                shard_file *grown = realloc(files, ncap * sizeof *grown);
                if (grown == NULL) {
                    status = bad("out of memory");
                    break;
                }
                files = grown;
                cap = ncap;
            }
            snprintf(s.path, sizeof s.path, "%s/%s", dirs[d], e->d_name);
            files[count++] = s;
        }
        closedir(dir);
    }
    if (status == 0 && count == 0)
        status = bad("no shard outputs (NAME-sweep-K-of-N.csv) in the folders given");
    if (status == 0) {
        qsort(files, count, sizeof *files, compare_shards);
        for (size_t start = 0; start < count && status == 0;) {
            size_t end = start + 1;
            while (end < count && strcmp(files[end].name, files[start].name) == 0)
                end++;
            status = merge_group(files + start, end - start, out_dir, objective, best, plots);
            start = end;
        }
    }
    free(files);
    return status;
}

/* SPDX-License-Identifier: MIT */
/* `omnisim fit` (fit.h, docs/fit.md): the command line. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fit/fit.h"
#include "fit/log.h"
#include "fit/pool.h"
#include "fit/report.h"
#include "fit/simulate.h"
#include "fit/solve.h"
#include "plot/plot.h"
#include "util/files.h"
#include "util/message.h"
#include "util/options.h"
#include "util/parse.h"
#include "util/status.h"

#define MAX_SETS 64
#define MAX_LISTED 64
#define MAX_STARTS 4096

static const char fit_usage[] =
    "usage: omnisim fit SCENARIO.ini --data LOG.csv|LOG.log --free KEY[=LO:HI][,KEY...] [--set K=V]...\n"
    "                   [--weight COLUMN=SIGMA]... [--ignore COLUMN]... [--starts N] [-j N] [-o DIR] [--no-plots]\n"
    "Finds the values of the free parameters that make the scenario's simulation reproduce the log,\n"
    "with their standard errors and 95 % intervals, and writes DIR/NAME-fit.csv, the fitted scenario\n"
    "DIR/NAME-fit.ini and DIR/NAME-fit.png (measured against simulated); DIR defaults to out.\n"
    "  --data LOG              a CSV with t and any of omnisim's columns (empty cells: missing), or a\n"
    "                          candump log of the omnisim CAN profile (serve --log, candump -l)\n"
    "  --free KEY[=LO:HI],...  the parameters to fit, as --set names them; bounds default to the key's range\n"
    "  --set SECTION.KEY=VALUE overrides a scenario key, as if written in the file\n"
    "  --weight COLUMN=SIGMA   a column's noise (its unit); otherwise estimated from the data\n"
    "  --ignore COLUMN         a column of the log that is not omnisim's, skipped\n"
    "  --starts N              N more starts from Latin-hypercube points within the bounds\n"
    "  -j, --jobs N            simulations in parallel (worker processes; default 1)\n"
    "  -o, --output DIR        the output folder (created if missing)\n"
    "  --no-plots              no NAME-fit.png\n";

enum { OPT_DATA = 1, OPT_FREE, OPT_SET, OPT_WEIGHT, OPT_IGNORE, OPT_STARTS, OPT_JOBS, OPT_OUTPUT, OPT_NO_PLOTS };

static const cli_option fit_options_table[] = {
    {"--data", NULL, OPT_DATA, 1},       {"--free", NULL, OPT_FREE, 1},         {"--set", NULL, OPT_SET, 1},
    {"--weight", NULL, OPT_WEIGHT, 1},   {"--ignore", NULL, OPT_IGNORE, 1},     {"--starts", NULL, OPT_STARTS, 1},
    {"--jobs", "-j", OPT_JOBS, 1},       {"--output", "-o", OPT_OUTPUT, 1},     {"--no-plots", NULL, OPT_NO_PLOTS, 0},
    {NULL, NULL, 0, 0},
};

typedef struct {
    const char *path, *data, *dir;
    const char *sets[MAX_SETS];
    size_t set_count;
    const char *frees[MAX_LISTED];
    size_t free_count;
    const char *weights[MAX_LISTED];
    size_t weight_count;
    const char *ignores[MAX_LISTED];
    size_t ignore_count;
    long starts, jobs;
    int no_plots;
} fit_args;

static int add_listed(option_reader *r, const char **list, size_t *count, const char *value, const char *what)
{
    if (*count == MAX_LISTED)
        return option_usage_error(r, "more than %d %s options", MAX_LISTED, what);
    list[(*count)++] = value;
    return -1;
}

/* Returns -1 when the arguments are good, else the exit status. */
static int parse_args(fit_args *a, int argc, char **argv)
{
    option_reader r;
    option_reader_init(&r, argc, argv, argv[0], fit_usage);
    memset(a, 0, sizeof *a);
    a->dir = "out";
    a->jobs = 1;
    const char *val;
    int id, rc = -1;
    for (;;) {
        if (option_attached_number(&r, "-j", &val))
            id = OPT_JOBS;
        else if ((id = option_next(&r, fit_options_table, &val)) == OPTION_END)
            break;
        if (id == OPTION_HELP)
            return EXIT_DONE;
        if (id == OPTION_ERROR)
            return EXIT_BAD_INPUT;
        switch (id) {
        case OPT_DATA: a->data = val; break;
        case OPT_OUTPUT: a->dir = val; break;
        case OPT_NO_PLOTS: a->no_plots = 1; break;
        case OPT_FREE: rc = add_listed(&r, a->frees, &a->free_count, val, "--free"); break;
        case OPT_WEIGHT: rc = add_listed(&r, a->weights, &a->weight_count, val, "--weight"); break;
        case OPT_IGNORE: rc = add_listed(&r, a->ignores, &a->ignore_count, val, "--ignore"); break;
        case OPT_SET:
            if (a->set_count == MAX_SETS)
                return option_usage_error(&r, "more than %d --set options", MAX_SETS);
            a->sets[a->set_count++] = val;
            break;
        case OPT_STARTS:
            if (parse_long(val, 0, MAX_STARTS, &a->starts) != 0)
                return option_usage_error(&r, "--starts %s: expected a whole number from 0 to %d", val, MAX_STARTS);
            break;
        case OPT_JOBS:
            if (parse_long(val, 1, FIT_MAX_JOBS, &a->jobs) != 0)
                return option_usage_error(&r, "-j %s: expected a whole number from 1 to %d", val, FIT_MAX_JOBS);
            break;
        default:
            if (a->path != NULL)
                return option_usage_error(&r, "more than one scenario ('%s')", val);
            a->path = val;
        }
        if (rc != -1)
            return rc;
    }
    if (a->path == NULL)
        return option_usage_error(&r, "fit needs a scenario file");
    if (a->data == NULL)
        return option_usage_error(&r, "fit needs a log (--data LOG.csv or LOG.log)");
    if (a->free_count == 0)
        return option_usage_error(&r, "fit needs the parameters to fit (--free KEY,...)");
    return -1;
}

/* The table's entry of a --free key (SECTION.KEY, or wheel.N.KEY with *wheel = N - 1). */
static const omni_param_info *free_key_info(const char *key, int *wheel)
{
    char section[FIT_NAME_MAX];
    const char *dot = strrchr(key, '.');
    *wheel = -1;
    if (dot == NULL || (size_t)(dot - key) >= sizeof section)
        return NULL;
    snprintf(section, sizeof section, "%.*s", (int)(dot - key), key);
    const char *name = dot + 1;
    long n;
    if (strncmp(section, "wheel.", 6) == 0) {
        if (parse_long(section + 6, 1, OMNI_MAX_WHEELS, &n) != 0)
            return NULL;
        *wheel = (int)n - 1;
        for (size_t k = 0; k < omni_param_count; k++)
            if (omni_param_table[k].scope != OMNI_SCOPE_GLOBAL && strcmp(omni_param_table[k].key, name) == 0)
                return &omni_param_table[k];
        return NULL;
    }
    const omni_param_info *info = omni_param_find(section, name);
    return info != NULL && info->scope == OMNI_SCOPE_WHEEL_ONLY ? NULL : info;
}

/* One --free item, KEY or KEY=LO:HI, into f. Returns -1 if good, else the exit status. */
static int parse_free(fit_problem *pb, const scenario *sc, const char *item, fit_free *f)
{
    memset(f, 0, sizeof *f);
    const char *eq = strchr(item, '=');
    size_t len = eq != NULL ? (size_t)(eq - item) : strlen(item);
    if (len == 0 || len >= sizeof f->key)
        return usage_error("--free '%s': expected KEY or KEY=LO:HI", item);
    snprintf(f->key, sizeof f->key, "%.*s", (int)len, item);
    f->info = free_key_info(f->key, &f->wheel);
    if (f->info == NULL)
        return usage_error("--free %s: not a numeric parameter of the model (omnisim check lists them; a per-wheel "
                           "key is wheel.N.KEY)", f->key);
    if (f->info->kind != OMNI_PARAM_REAL)
        return usage_error("--free %s: %s", f->key,
                           f->info->kind == OMNI_PARAM_INT ? "a whole number, not fitted" : "not a number");
    if (f->wheel >= sc->params.wheel_count)
        return usage_error("--free %s: the robot has %d wheels", f->key, sc->params.wheel_count);
    if (strcmp(f->key, "sim.dt") == 0 || strcmp(f->key, "controller.period") == 0)
        return usage_error("--free %s: the step and the controller's period set the grid the log is compared on: "
                           "not fitted", f->key);
    if (f->info->scope != OMNI_SCOPE_GLOBAL && f->wheel < 0)
        for (int i = 1; i < sc->params.wheel_count; i++)
            if (omni_param_get(f->info, &sc->params, i) < omni_param_get(f->info, &sc->params, 0) ||
                omni_param_get(f->info, &sc->params, i) > omni_param_get(f->info, &sc->params, 0))
                return usage_error("--free %s: the wheels have different values of it (a [wheel.N] section sets "
                                   "its own): free wheel.N.%s for each", f->key, f->info->key);
    f->lo = f->info->min;
    f->hi = f->info->max;
    if (eq != NULL) {
        char lo[64], hi[64];
        const char *colon = strchr(eq + 1, ':');
        if (colon == NULL || (size_t)(colon - eq - 1) >= sizeof lo || strlen(colon + 1) >= sizeof hi)
            return usage_error("--free %s: expected KEY=LO:HI", item);
        snprintf(lo, sizeof lo, "%.*s", (int)(colon - eq - 1), eq + 1);
        snprintf(hi, sizeof hi, "%s", colon + 1);
        if (parse_real(lo, &f->lo) != 0 || parse_real(hi, &f->hi) != 0 || !(f->lo < f->hi))
            return usage_error("--free %s: LO and HI must be numbers with LO < HI", item);
        if (f->lo < f->info->min || omni_param_range_error(f->info, f->hi) != NULL)
            return usage_error("--free %s: the bounds must lie within the key's range, %g to %g %s", item,
                               f->info->min, f->info->max, f->info->unit);
        f->bounds_given = 1;
    }
    /* a range open at its minimum is evaluated just inside it */
    f->eval_lo = f->lo;
    if ((f->info->range_flags & OMNI_RANGE_MIN_OPEN) && f->lo <= f->info->min)
        f->eval_lo = f->info->min + 1e-9 * (f->hi - f->info->min);
    f->start = omni_param_get(f->info, &sc->params, f->wheel < 0 ? 0 : f->wheel);
    const double margin = 1e-6 * (f->hi - f->eval_lo); /* the transform is flat at a bound */
    if (f->start < f->eval_lo + margin || f->start > f->hi - margin) {
        double moved = fmin(fmax(f->start, f->eval_lo + margin), f->hi - margin);
        fprintf(stderr, "omnisim: notice: --free %s: the start %g is %s its bounds (%g to %g); starting at %g\n",
                f->key, f->start, f->start < f->eval_lo || f->start > f->hi ? "outside" : "at", f->lo, f->hi, moved);
        f->start = moved;
    }
    for (size_t k = 0; k < pb->free_count; k++)
        if (strcmp(pb->free[k].key, f->key) == 0)
            return usage_error("--free %s: given twice", f->key);
    return -1;
}

/* Every --free option (comma-separated lists) into pb. */
static int parse_frees(fit_problem *pb, const scenario *sc, const fit_args *a)
{
    for (size_t k = 0; k < a->free_count; k++) {
        char list[1024];
        if (strlen(a->frees[k]) >= sizeof list)
            return usage_error("--free: a list longer than %zu characters", sizeof list - 1);
        snprintf(list, sizeof list, "%s", a->frees[k]);
        for (char *save = NULL, *item = strtok_r(list, ",", &save); item != NULL; item = strtok_r(NULL, ",", &save)) {
            if (pb->free_count == FIT_MAX_FREE)
                return usage_error("--free: more than %d parameters", FIT_MAX_FREE);
            int rc = parse_free(pb, sc, item, &pb->free[pb->free_count]);
            if (rc != -1)
                return rc;
            pb->free_count++;
        }
    }
    return -1;
}

static int apply_weights(fit_problem *pb, const fit_args *a)
{
    for (size_t k = 0; k < a->weight_count; k++) {
        const char *eq = strchr(a->weights[k], '=');
        char name[FIT_NAME_MAX];
        double sigma;
        if (eq == NULL || (size_t)(eq - a->weights[k]) >= sizeof name || parse_real(eq + 1, &sigma) != 0 ||
            !(sigma > 0.0))
            return usage_error("--weight %s: expected COLUMN=SIGMA with SIGMA > 0", a->weights[k]);
        snprintf(name, sizeof name, "%.*s", (int)(eq - a->weights[k]), a->weights[k]);
        int c = fit_log_column(&pb->log, name);
        if (c < 0)
            return usage_error("--weight %s: the log %s has no measured column '%s'", a->weights[k], pb->log.path,
                               name);
        if (pb->log.columns[c].sigma_given)
            return usage_error("--weight %s: column '%s' has a --weight already", a->weights[k], name);
        pb->log.columns[c].sigma = sigma;
        pb->log.columns[c].sigma_given = 1;
    }
    return -1;
}

/* The outputs; returns the exit status. */
static int write_outputs(const fit_problem *pb, const fit_result *res, const scenario *sc, const fit_args *a)
{
    char err[CLI_PATH_MAX + 600], path[CLI_PATH_MAX], file[300];
    if (make_dirs(a->dir) != 0)
        return fail(EXIT_SIM_FAILED, "%s: cannot create the folder: %s", a->dir, strerror(errno));
    snprintf(file, sizeof file, "%s-fit.csv", sc->name);
    if (path_join(path, sizeof path, a->dir, file) != 0 || fit_write_table(pb, res, path, err, sizeof err) != 0)
        return fail(EXIT_SIM_FAILED, "%s", err);
    snprintf(file, sizeof file, "%s-fit.ini", sc->name);
    if (path_join(path, sizeof path, a->dir, file) != 0 || fit_write_scenario(pb, res, path, err, sizeof err) != 0)
        return fail(EXIT_SIM_FAILED, "%s", err);
    if (!a->no_plots) {
        int rc = fit_write_plot(pb, res, a->dir, sc->name, err, sizeof err);
        if (rc == PLOT_UNAVAILABLE)
            fprintf(stderr, "omnisim: notice: %s\n", err);
        else if (rc != PLOT_OK)
            return fail(EXIT_SIM_FAILED, "%s", err);
    }
    printf("\nwrote %s/%s-fit.csv, %s-fit.ini", a->dir, sc->name, sc->name);
    if (!a->no_plots)
        printf(", %s-fit.png", sc->name);
    putchar('\n');
    return EXIT_DONE;
}

static int fit_main(fit_problem *pb, scenario *sc, const fit_args *a)
{
    char err[FIT_ERR_MAX + CLI_PATH_MAX];
    pb->scenario_text = read_whole(a->path, (size_t)1 << 26, &pb->scenario_size);
    if (pb->scenario_text == NULL)
        return fail(EXIT_BAD_INPUT, "%s: cannot read: %s", a->path, strerror(errno));
    pb->scenario_path = a->path;
    if (scenario_load_text(sc, a->path, pb->scenario_text, pb->scenario_size, a->sets, a->set_count, err,
                           sizeof err) != 0)
        return fail(EXIT_BAD_INPUT, "%s", err);
    pb->dt = scenario_step_seconds(&sc->params);
    pb->duration = sc->duration;
    pb->wheels = sc->params.wheel_count;
    int rc = parse_frees(pb, sc, a);
    if (rc != -1)
        return rc;
    /* a --set of a free key gives its start value (sc has it); the simulations set it themselves */
    static const char *kept[MAX_SETS];
    size_t kept_count = 0;
    for (size_t k = 0; k < a->set_count; k++) {
        int free_key = 0;
        const char *eq = strchr(a->sets[k], '=');
        size_t len = eq != NULL ? (size_t)(eq - a->sets[k]) : strlen(a->sets[k]);
        while (len > 0 && (a->sets[k][len - 1] == ' ' || a->sets[k][len - 1] == '\t'))
            len--; /* "key = value", as the loader reads it */
        for (size_t j = 0; j < pb->free_count; j++)
            free_key |= strlen(pb->free[j].key) == len && strncmp(a->sets[k], pb->free[j].key, len) == 0;
        if (!free_key)
            kept[kept_count++] = a->sets[k];
    }
    pb->sets = kept;
    pb->set_count = kept_count;
    if (fit_log_read(&pb->log, a->data, sc, a->ignores, a->ignore_count, err, sizeof err) != 0)
        return fail(EXIT_BAD_INPUT, "%s", err);
    if ((rc = apply_weights(pb, a)) != -1)
        return rc;
    if (pb->log.sample_count <= pb->free_count)
        return fail(EXIT_BAD_INPUT, "%s: %zu samples, not more than the %zu free parameters", pb->log.path,
                    pb->log.sample_count, pb->free_count);
    fit_log_estimate_sigmas(&pb->log);

    fit_sim fs;
    if (fit_sim_init(&fs, pb) != 0)
        return fail(EXIT_SIM_FAILED, "out of memory");
    /* every start value through the loader first, so that a refused one is a usage error */
    for (size_t k = 0; k < pb->free_count; k++) {
        char set[FIT_NAME_MAX + 40];
        fit_set_string(pb, k, pb->free[k].start, set, sizeof set);
        const char *with[MAX_SETS + 1];
        memcpy(with, pb->sets, pb->set_count * sizeof *with);
        with[pb->set_count] = set;
        if (scenario_load_text(fs.sc, a->path, pb->scenario_text, pb->scenario_size, with, pb->set_count + 1, err,
                               sizeof err) != 0) {
            fit_sim_free(&fs);
            return fail(EXIT_BAD_INPUT, "--free %s: %s", pb->free[k].key, err);
        }
    }
    fit_pool pool;
    if (fit_pool_start(&pool, (int)a->jobs, &fs, err, sizeof err) != 0) {
        fit_pool_stop(&pool);
        fit_sim_free(&fs);
        return fail(EXIT_SIM_FAILED, "%s", err);
    }
    fit_options opt = {(int)a->starts, isatty(STDERR_FILENO)};
    fit_result res;
    rc = fit_solve(pb, &pool, &opt, &res, err, sizeof err);
    fit_pool_stop(&pool);
    fit_sim_free(&fs);
    if (rc != 0)
        return fail(EXIT_SIM_FAILED, "fit: %s", err);
    fit_print(pb, &res, stdout);
    fflush(stdout);
    fit_print_warnings(pb, &res, stderr);
    rc = write_outputs(pb, &res, sc, a);
    fit_result_free(&res);
    return rc;
}

int cmd_fit(int argc, char **argv)
{
    fit_args a;
    int rc = parse_args(&a, argc, argv);
    if (rc != -1)
        return rc;
    fit_problem *pb = calloc(1, sizeof *pb);
    scenario *sc = malloc(sizeof *sc);
    if (pb == NULL || sc == NULL) {
        free(pb), free(sc);
        return fail(EXIT_SIM_FAILED, "out of memory");
    }
    rc = fit_main(pb, sc, &a);
    fit_log_free(&pb->log);
    free(pb->scenario_text);
    free(pb);
    free(sc);
    return rc;
}

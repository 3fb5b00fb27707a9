/* SPDX-License-Identifier: MIT */
/* `omnisim sweep` (docs/sweep.md): the options read into a study, the study prepared (the
 * base scenario, the points, the columns, the journal), its runs handed to the worker pool,
 * and the results reported. The parts live beside this file; study.h says how they fit. */
#include "sweep/sweep.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "scenario/scenario.h"
#include "sweep/columns.h"
#include "sweep/journal.h"
#include "sweep/points.h"
#include "sweep/pool.h"
#include "sweep/report.h"
#include "sweep/study.h"
#include "util/files.h"
#include "util/message.h"
#include "util/options.h"
#include "util/parse.h"
#include "util/status.h"

#define SWEEP_HELP (-1) /* the usage was asked for and printed: exit 0 */

/* ---- the options -------------------------------------------------------------------------- */

enum {
    OPT_VARY = 1,
    OPT_SET,
    OPT_SAMPLE,
    OPT_RUNS,
    OPT_SEED,
    OPT_JOBS,
    OPT_SHARD,
    OPT_OUT,
    OPT_OBJECTIVE,
    OPT_BEST,
    OPT_KEEP_RUNS,
    OPT_NO_PLOTS,
    OPT_PROGRESS
};

static const cli_option sweep_options[] = {
    {"--vary", NULL, OPT_VARY, 1},           {"--set", NULL, OPT_SET, 1},
    {"--sample", NULL, OPT_SAMPLE, 1},       {"--runs", NULL, OPT_RUNS, 1},
    {"--seed", NULL, OPT_SEED, 1},           {"--jobs", "-j", OPT_JOBS, 1},
    {"--shard", NULL, OPT_SHARD, 1},         {"-o", NULL, OPT_OUT, 1},
    {"--objective", NULL, OPT_OBJECTIVE, 1}, {"--best", NULL, OPT_BEST, 1},
    {"--keep-runs", NULL, OPT_KEEP_RUNS, 0}, {"--no-plots", NULL, OPT_NO_PLOTS, 0},
    {"--progress", NULL, OPT_PROGRESS, 0},   {NULL, NULL, 0, 0},
};

/* The options that are checked once all are read, as given. */
typedef struct {
    const char *sample, *runs, *seed, *jobs, *shard, *best;
} raw_options;

/* One --vary option into the study. */
static int add_vary(study *st, const char *value)
{
    if (st->vary_count == SWEEP_MAX_KEYS)
        return usage_error("more than %d --vary options", SWEEP_MAX_KEYS);
    vary_spec *v = &st->vary[st->vary_count];
    int status = points_parse_vary(value, v);
    for (int j = 0; j < st->vary_count && status == 0; j++)
        if (strcmp(st->vary[j].key, v->key) == 0)
            status = usage_error("--vary %s is given twice", v->key);
    if (status != 0) {
        vary_spec_free(v); /* refused: not counted, so study_free would miss it */
        return status;
    }
    st->vary_count++;
    return 0;
}

/* One option (or the scenario) into st or raw. */
static int take_option(study *st, raw_options *raw, int id, const char *value)
{
    switch (id) {
    case OPTION_POSITIONAL:
        if (st->path != NULL)
            return usage_error("more than one scenario ('%s')\n%s", value, sweep_usage);
        st->path = value;
        return 0;
    case OPT_VARY: return add_vary(st, value);
    case OPT_SET:
        if (st->set_count == SWEEP_MAX_SETS)
            return usage_error("more than %d --set options", SWEEP_MAX_SETS);
        st->sets[st->set_count++] = value;
        return 0;
    case OPT_SAMPLE: raw->sample = value; return 0;
    case OPT_RUNS: raw->runs = value; return 0;
    case OPT_SEED: raw->seed = value; return 0;
    case OPT_JOBS: raw->jobs = value; return 0;
    case OPT_SHARD: raw->shard = value; return 0;
    case OPT_OUT: st->dir = value; return 0;
    case OPT_OBJECTIVE: st->objective = value; return 0;
    case OPT_BEST: raw->best = value; return 0;
    case OPT_KEEP_RUNS: st->keep_runs = 1; return 0;
    case OPT_NO_PLOTS: st->no_plots = 1; return 0;
    case OPT_PROGRESS: st->progress = 1; return 0;
    default: return EXIT_BAD_INPUT;
    }
}

static int read_options(study *st, raw_options *raw, int argc, char **argv)
{
    option_reader r;
    option_reader_init(&r, argc, argv, "sweep", sweep_usage);
    for (;;) {
        const char *value;
        int id = option_attached_number(&r, "-j", &value) ? OPT_JOBS : option_next(&r, sweep_options, &value);
        if (id == OPTION_END)
            return 0;
        if (id == OPTION_HELP)
            return SWEEP_HELP;
        if (id == OPTION_ERROR)
            return EXIT_BAD_INPUT;
        int status = take_option(st, raw, id, value);
        if (status != 0)
            return status;
    }
}

/* --sample, --runs and --seed. */
static int check_sampling(study *st, const raw_options *raw)
{
    if (raw->sample == NULL || strcmp(raw->sample, "grid") == 0)
        st->sample = SAMPLE_GRID;
    else if (strcmp(raw->sample, "random") == 0)
        st->sample = SAMPLE_RANDOM;
    else if (strcmp(raw->sample, "lhs") == 0)
        st->sample = SAMPLE_LHS;
    else
        return usage_error("--sample %s: must be random or lhs", raw->sample);
    if (raw->runs != NULL) {
        if (st->sample == SAMPLE_GRID)
            return usage_error("--runs needs --sample random|lhs (a grid has as many runs as points)");
        if (parse_long(raw->runs, 1, SWEEP_MAX_RUNS, &st->runs) != 0)
            return usage_error("--runs %s: must be a whole number from 1 to %d", raw->runs, SWEEP_MAX_RUNS);
    }
    st->seed = 1;
    if (raw->seed != NULL) {
        long s;
        if (st->sample == SAMPLE_GRID)
            return usage_error("--seed needs --sample random|lhs");
        if (parse_long(raw->seed, 0, 2147483647L, &s) != 0)
            return usage_error("--seed %s: must be a whole number from 0 to 2147483647", raw->seed);
        st->seed = (uint64_t)s;
    }
    return 0;
}

/* -j (default: the processors online), --shard and --best. */
static int check_jobs_and_shard(study *st, const raw_options *raw)
{
    long ncpu = sysconf(_SC_NPROCESSORS_ONLN);
    st->jobs = ncpu > 0 ? (int)(ncpu < SWEEP_MAX_JOBS ? ncpu : SWEEP_MAX_JOBS) : 1;
    if (raw->jobs != NULL) {
        long j;
        if (parse_long(raw->jobs, 1, SWEEP_MAX_JOBS, &j) != 0)
            return usage_error("-j %s: must be a whole number from 1 to %d", raw->jobs, SWEEP_MAX_JOBS);
        st->jobs = (int)j;
    }
    const char *shard = raw->shard;
    if (shard != NULL) {
        const char *slash = strchr(shard, '/');
        char kpart[32];
        if (slash == NULL || (size_t)(slash - shard) >= sizeof kpart)
            return usage_error("--shard %s: expected K/N (1 <= K <= N)", shard);
        memcpy(kpart, shard, (size_t)(slash - shard));
        kpart[slash - shard] = '\0';
        if (parse_long(kpart, 1, SWEEP_MAX_RUNS, &st->shard_k) != 0 ||
            parse_long(slash + 1, 1, SWEEP_MAX_RUNS, &st->shard_n) != 0 || st->shard_k > st->shard_n)
            return usage_error("--shard %s: expected K/N with 1 <= K <= N (K counts from 1)", shard);
    }
    if (raw->best != NULL) {
        if (parse_long(raw->best, 1, SWEEP_MAX_RUNS, &st->best) != 0)
            return usage_error("--best %s: must be a whole number >= 1", raw->best);
        if (st->objective == NULL)
            return usage_error("--best needs --objective METRIC");
    }
    return 0;
}

static int parse_args(study *st, int argc, char **argv)
{
    raw_options raw = {NULL, NULL, NULL, NULL, NULL, NULL};
    st->dir = "out";
    st->best = SWEEP_BEST_DEFAULT;
    int status = read_options(st, &raw, argc, argv);
    if (status != 0)
        return status;
    if (st->path == NULL)
        return usage_error("sweep needs a scenario file\n%s", sweep_usage);
    if (st->vary_count == 0)
        return usage_error("sweep needs at least one --vary KEY=...\n%s", sweep_usage);
    status = check_sampling(st, &raw);
    return status != 0 ? status : check_jobs_and_shard(st, &raw);
}

/* ---- the study -------------------------------------------------------------------------- */

/* The base scenario (with the --set options) read, the points expanded, the columns and
 * the objective checked, the journal's base hash. */
static int prepare(study *st, scenario *sc)
{
    char err[SWEEP_ERR_MAX];
    st->source = scenario_source_read(st->path, err, sizeof err);
    if (st->source == NULL || scenario_source_load(sc, st->source, st->sets, st->set_count, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        return EXIT_BAD_INPUT;
    }
    snprintf(st->name, sizeof st->name, "%s", sc->name);
    st->wheels = sc->params.wheel_count;
    st->frame = sc->command_frame == OMNI_FRAME_WHEELS ? OMNI_FRAME_WHEELS : OMNI_FRAME_LOCAL;
    st->axes = st->frame == OMNI_FRAME_WHEELS ? st->wheels : 3;
    st->plots = sc->plots && !st->no_plots;
    int status = points_expand(st);
    if (status != 0)
        return status;
    columns_header(st);
    if (st->objective != NULL) {
        long c = columns_index(st->header, st->objective);
        if (c <= st->vary_count || (size_t)c + 1 >= columns_count(st->header))
            return usage_error("--objective %s: not a metric; the metrics are the columns after the varied "
                               "keys in:\n  %s",
                               st->objective, st->header);
    }
    if (journal_base_hash(st) != 0)
        return usage_error("%s: cannot read: %s", st->path, strerror(errno));
    return 0;
}

/* The journal's runs first (they passed the checks when they ran), then every other point
 * of this shard checked before anything runs, and only then the output folders made and the
 * journal rewritten; *journal_fd is then open for appending. */
static int open_outputs(study *st, scenario *sc, const char *journal_path, char **rows, long *loaded,
                        int *journal_fd)
{
    if (journal_read(st, journal_path, rows, loaded) != 0)
        return fail(EXIT_SIM_FAILED, "out of memory");
    int status = points_validate(st, sc, rows);
    if (status != 0)
        return status;
    if (make_dirs(st->dir) != 0)
        return fail(EXIT_SIM_FAILED, "%s: cannot create the output folder: %s", st->dir, strerror(errno));
    *journal_fd = journal_rewrite(st, journal_path, rows);
    if (*journal_fd < 0)
        return fail(EXIT_SIM_FAILED, "%s: cannot write the journal: %s", journal_path, strerror(errno));
    if (st->keep_runs) {
        char runs_dir[4300];
        snprintf(runs_dir, sizeof runs_dir, "%s/runs", st->dir);
        if (make_dirs(runs_dir) != 0)
            return fail(EXIT_SIM_FAILED, "%s: cannot create: %s", runs_dir, strerror(errno));
    }
    return 0;
}

/* The CSV, the summary line, and with --objective the best runs and the plot. */
static int finish(const study *st, char *const *rows, const char *stem, const pool_summary *sum, long loaded)
{
    char csv_path[4300], err[SWEEP_ERR_MAX];
    snprintf(csv_path, sizeof csv_path, "%s.csv", stem);
    if (report_write_csv(csv_path, st->header, rows, st->runs, err, sizeof err) != 0)
        return fail(EXIT_SIM_FAILED, "%s", err);
    size_t err_col = columns_count(st->header) - 1;
    long total = 0, failed = 0;
    for (long run = 0; run < st->runs; run++) {
        char field[8];
        if (rows[run] == NULL)
            continue;
        total++;
        if (columns_field(rows[run], err_col, field, sizeof field) == 0 && field[0] != '\0')
            failed++;
    }
    printf("%s: %ld runs", st->name, total);
    if (st->shard_n > 0)
        printf(" (shard %ld of %ld of a study of %ld)", st->shard_k, st->shard_n, st->runs);
    printf("; ran %ld in %.3f s on %d job%s (%.0f runs/s), %ld from the journal, %ld failed\n", sum->done,
           sum->elapsed, sum->jobs, sum->jobs == 1 ? "" : "s",
           sum->elapsed > 0.0 ? (double)sum->done / sum->elapsed : 0.0, loaded, failed);
    printf("  wrote %s\n", csv_path);
    if (st->objective == NULL)
        return 0;
    report_best(st->header, rows, st->runs, st->objective, st->best);
    if (st->plots && st->shard_n == 0 &&
        report_plot(st->dir, path_base(stem), st->header, rows, st->runs, st->objective) != 0)
        return EXIT_SIM_FAILED;
    return 0;
}

static int sweep_main(study *st, scenario *sc)
{
    int status = prepare(st, sc);
    if (status != 0)
        return status;
    char stem[4200], journal_path[4300];
    study_output_stem(st, stem, sizeof stem);
    snprintf(journal_path, sizeof journal_path, "%s.journal", stem);
    char **rows = calloc((size_t)st->runs, sizeof *rows);
    if (rows == NULL)
        return fail(EXIT_SIM_FAILED, "out of memory");
    long loaded = 0;
    int journal_fd = -1;
    pool_summary sum = {0, 0, 0, 0.0, 0};
    status = open_outputs(st, sc, journal_path, rows, &loaded, &journal_fd);
    if (status == 0)
        status = pool_run(st, rows, journal_fd, journal_path, &sum);
    if (status == 0 && sum.done < sum.todo)
        status = fail(EXIT_SIM_FAILED, "%ld of %ld runs did not finish; rerun the same command to resume",
                      sum.todo - sum.done, sum.todo);
    if (status == 0)
        status = finish(st, rows, stem, &sum, loaded);
    if (status == 0 && sum.journal_failed)
        status = EXIT_SIM_FAILED; /* the CSV is whole; the journal, and so a resume, is not */
    if (journal_fd >= 0)
        close(journal_fd);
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
        return free(st), free(sc), fail(EXIT_SIM_FAILED, "out of memory");
    int status = parse_args(st, argc, argv);
    if (status == 0)
        status = sweep_main(st, sc);
    study_free(st);
    free(st);
    free(sc);
    return status == SWEEP_HELP ? EXIT_DONE : status;
}

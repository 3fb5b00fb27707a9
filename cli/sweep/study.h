/* SPDX-License-Identifier: MIT */
/* The study of `omnisim sweep` (docs/sweep.md): its limits, the varied keys, the options
 * and what the base scenario fixes for every point. Shared by every file of cli/sweep/.
 *
 * A study is a list of points, each a set of "section.key=value" overrides of the scenario,
 * numbered 0..R-1: a full grid of the --vary lists (the last --vary varies fastest), or R
 * samples (uniform random or Latin hypercube) from their ranges (points.h). Worker processes
 * run the points and send one CSV row each back to the parent (pool.h, run_point.h), which
 * appends it to a journal, the resume state (journal.h), and at the end writes the rows in
 * run order (report.h). --shard K/N keeps the runs r with r mod N = K - 1 and writes
 * NAME-sweep-K-of-N.csv instead; `omnisim merge` joins those (cmd_merge.c). */
#ifndef OMNISIM_CLI_SWEEP_STUDY_H
#define OMNISIM_CLI_SWEEP_STUDY_H

#include <stddef.h>
#include <stdint.h>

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

/* One --vary option. */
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
    scenario_source *source; /* the file at path, read once (prepare), for every point's load */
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

/* The usage of `omnisim sweep` and `omnisim merge`. */
extern const char sweep_usage[];
extern const char merge_usage[];

/* Whether run belongs to this shard (every run without --shard). */
int study_in_shard(const study *st, long run);

/* DIR/NAME-sweep or DIR/NAME-sweep-K-of-N: the outputs' path without its extension. */
void study_output_stem(const study *st, char *buf, size_t size);

/* Frees the values and the permutation of one --vary option (and forgets them). */
void vary_spec_free(vary_spec *v);

/* Frees the values and permutations of the --vary options. */
void study_free(study *st);

#endif

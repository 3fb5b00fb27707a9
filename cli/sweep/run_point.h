/* SPDX-License-Identifier: MIT */
/* Running points of a sweep in a worker process: each point's scenario loaded with its
 * --set strings, the models run to the end together in one omni_batch (each lane its own
 * point, every lane's numbers those of a run alone), the metrics accumulator fed at every
 * step (and with --keep-runs each run's CSV written), and each point's row formatted. */
#ifndef OMNISIM_CLI_SWEEP_RUN_POINT_H
#define OMNISIM_CLI_SWEEP_RUN_POINT_H

#include <stddef.h>

#include <omnisim/batch.h>
#include <omnisim/omnisim.h>

#include "scenario/scenario.h"
#include "sweep/study.h"

/* Points run together: a batch's lanes. */
#define POINTS_AT_ONCE OMNI_BATCH_LANES

/* What a worker keeps from one batch of points to the next. */
typedef struct {
    scenario *sc[POINTS_AT_ONCE];
    omni_model model[POINTS_AT_ONCE];
    char runs_dir[4200]; /* DIR/runs, for --keep-runs */
    int digits;          /* of the largest run number, for the runs' file names */
} point_runner;

/* Returns 0, or -1 when out of memory. */
int point_runner_init(point_runner *w, const study *st);

void point_runner_free(point_runner *w);

/* Runs points runs[0..count) (count <= POINTS_AT_ONCE) and formats the row of runs[p]
 * into rows + p * row_size: its metrics, or nan and the reason it failed (a scenario
 * error, inputs rejected, diverged, its CSV not written). */
void run_points(const study *st, point_runner *w, const long *runs, int count, char *rows, size_t row_size);

#endif

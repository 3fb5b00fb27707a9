/* SPDX-License-Identifier: MIT */
/* Running one point of a sweep in a worker process: the scenario loaded with the point's
 * --set strings, the model run to the end with the metrics accumulator fed at every step
 * (and with --keep-runs the run's CSV written), and the point's row formatted. */
#ifndef OMNISIM_CLI_SWEEP_RUN_POINT_H
#define OMNISIM_CLI_SWEEP_RUN_POINT_H

#include <stddef.h>

#include <omnisim/omnisim.h>

#include "scenario/scenario.h"
#include "sweep/study.h"

/* What a worker keeps from one point to the next. */
typedef struct {
    scenario *sc;
    omni_model model;
    char runs_dir[4200]; /* DIR/runs, for --keep-runs */
    int digits;          /* of the largest run number, for the runs' file names */
} point_runner;

/* Returns 0, or -1 when out of memory. */
int point_runner_init(point_runner *w, const study *st);

void point_runner_free(point_runner *w);

/* Runs point run and formats its row into row: its metrics, or nan and the reason it failed
 * (a scenario error, inputs rejected, diverged, its CSV not written). */
void run_point(const study *st, point_runner *w, long run, char *row, size_t size);

#endif

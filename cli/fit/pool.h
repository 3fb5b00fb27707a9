/* SPDX-License-Identifier: MIT */
/* The simulations of a fit on -j worker processes: forked once the scenario and the log are
 * read, each fed parameter vectors on a pipe and answering with the residuals (or why the
 * simulation failed). A simulation's result does not depend on where it ran, so a fit's result
 * does not depend on -j. */
#ifndef OMNISIM_CLI_FIT_POOL_H
#define OMNISIM_CLI_FIT_POOL_H

#include <sys/types.h>

#include "fit/simulate.h"

#define FIT_MAX_JOBS 64

typedef struct {
    int jobs;       /* worker processes; 0: every simulation runs in this process */
    pid_t pid[FIT_MAX_JOBS];
    int to[FIT_MAX_JOBS], from[FIT_MAX_JOBS];
    fit_sim *fs;    /* this process's, also the workers' (copied by fork) */
    size_t n, m;    /* parameters per point, residuals per result */
} fit_pool;

/* Starts jobs workers (none for jobs <= 1). Returns 0, or -1 with the reason in err. */
int fit_pool_start(fit_pool *pool, int jobs, fit_sim *fs, char *err, size_t err_size);

/* Simulates count points (count * n parameters) into results (count * m residuals); failed[k]
 * is set, with the reason in why[k], for a simulation that failed. Returns 0, or -1 with the
 * reason in err when a worker died. */
int fit_pool_eval(fit_pool *pool, size_t count, const double *points, double *results, int *failed,
                  char (*why)[FIT_ERR_MAX], char *err, size_t err_size);

/* Ends the workers and waits for them. */
void fit_pool_stop(fit_pool *pool);

#endif

/* SPDX-License-Identifier: MIT */
/* One simulation of a fit: the scenario with the free parameters at given values, run in-process
 * through the library over the log's time, and the residuals at the logged samples,
 * (simulated - logged) / sigma in the log's sample order. */
#ifndef OMNISIM_CLI_FIT_SIMULATE_H
#define OMNISIM_CLI_FIT_SIMULATE_H

#include "fit/fit.h"

/* What one process keeps from one simulation to the next. */
typedef struct {
    const fit_problem *pb;
    scenario *sc;
    omni_model model;
    long runs; /* simulations made */
} fit_sim;

/* Returns 0, or -1 when out of memory. */
int fit_sim_init(fit_sim *fs, const fit_problem *pb);
void fit_sim_free(fit_sim *fs);

/* The --set string of free parameter k at value into buf ("friction.mu_max=0.31"), with the
 * digits that give value back exactly. */
void fit_set_string(const fit_problem *pb, size_t k, double value, char *buf, size_t size);

/* Simulates with the free parameters at p[] (the problem's order, file units) and writes the
 * sample_count residuals into r. Returns 0; -1 with the reason in err when the scenario refuses a
 * value or the model diverges. */
int fit_sim_residuals(fit_sim *fs, const double *p, double *r, char *err, size_t err_size);

/* Heading residuals are wrapped to (-pi, pi]: a log's heading may be wrapped (CAN) or not. */
double fit_residual(const fit_column *c, double simulated, double logged);

#endif

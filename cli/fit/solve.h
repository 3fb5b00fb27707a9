/* SPDX-License-Identifier: MIT */
/* The least-squares fit: MINPACK's Levenberg-Marquardt (lmder) on the residuals, with a
 * finite-difference Jacobian whose simulations run on the pool; bounds by a sine transform;
 * restarts from Latin-hypercube points; then the errors from the Jacobian at the solution. */
#ifndef OMNISIM_CLI_FIT_SOLVE_H
#define OMNISIM_CLI_FIT_SOLVE_H

#include "fit/pool.h"

#define FIT_FD_STEP 1e-2  /* finite-difference step, in units of a parameter's scale */
#define FIT_RANK_TOL 1e-10 /* a Jacobian column below this (relative, scaled) is not determined */

enum fit_flag {
    FIT_FLAG_UNDETERMINED = 0x1, /* the Jacobian is singular in it */
    FIT_FLAG_WIDE = 0x2,         /* its 95 % interval is wider than its range */
    FIT_FLAG_LOOSE = 0x4,        /* its standard error exceeds its value */
    FIT_FLAG_AT_BOUND = 0x8      /* at (or within a part in 10^4 of the range of) a bound */
};

typedef struct {
    int starts;        /* --starts: Latin-hypercube restarts besides the scenario's values */
    int verbose;       /* print a line per iteration (on a terminal) */
} fit_options;

typedef struct {
    size_t n, m;
    double start[FIT_MAX_FREE];     /* the scenario's values */
    double value[FIT_MAX_FREE];     /* the fitted values */
    double std_error[FIT_MAX_FREE]; /* INFINITY where not determined */
    double ci_low[FIT_MAX_FREE], ci_high[FIT_MAX_FREE];
    double correlation[FIT_MAX_FREE * FIT_MAX_FREE]; /* row-major; NAN where not determined */
    unsigned flags[FIT_MAX_FREE];   /* enum fit_flag */
    double *r_start, *r_fit;        /* residuals (m) at the start and at the fit */
    double cost_start, cost;        /* sums of squared residuals */
    double chi2_dof;                /* cost / (m - n) */
    int sigma_scaled;               /* the errors are scaled by chi2_dof (some sigma estimated) */
    int rank;
    int best_start;                 /* 0: from the scenario's values; k: the k-th restart */
    int info;                       /* lmder's, of the best start */
    long iterations;                /* of the best start */
    long simulations;               /* all of them, the workers' included */
    double t_quantile;              /* Student's t at 97.5 % for m - n degrees of freedom */
} fit_result;

/* Fits; returns 0, or -1 with the reason in err (a simulation failed where it must not: at the
 * start, in a Jacobian, or a worker died). The result's arrays are malloc'ed (fit_result_free). */
int fit_solve(const fit_problem *pb, fit_pool *pool, const fit_options *opt, fit_result *res, char *err,
              size_t err_size);

void fit_result_free(fit_result *res);

/* The step scale of a free parameter (solve.c says why). */
double fit_scale(const fit_free *f);

#endif

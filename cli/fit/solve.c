/* SPDX-License-Identifier: MIT */
/* The least-squares fit (solve.h).
 *
 * MINPACK has no bounds, so it works on u with p = lo + (hi - lo) (1 + sin u) / 2, the transform
 * MINUIT and lmfit use: every u is a p within the bounds. The Jacobian is taken in p (forward
 * differences, each a whole simulation, run on the pool) and carried to u by dp/du.
 *
 * A parameter's scale is its start value (a thousandth of its range if it starts at 0), at most
 * its range. Its finite-difference step is FIT_FD_STEP of that, central: large against the
 * simulation's own graininess (the encoder's counts, the controller's anti-windup switching,
 * the substep control), and central so that the curvature over that step costs only its second
 * order. lmder's first trust region lets each parameter move by about its scale. */
#include "fit/solve.h"

#include <cminpack.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "util/message.h"
#include "util/random.h"

#define LHS_SEED 0x6f6d6e6966697421ull

double fit_scale(const fit_free *f)
{
    const double range = f->hi - f->eval_lo;
    return fmin(range, fabs(f->start) > 0.0 ? fabs(f->start) : 1e-3 * range);
}

static double p_of_u(const fit_free *f, double u)
{
    double p = f->eval_lo + (f->hi - f->eval_lo) * 0.5 * (1.0 + sin(u));
    return fmin(fmax(p, f->eval_lo), f->hi);
}

static double u_of_p(const fit_free *f, double p)
{
    double z = 2.0 * (p - f->eval_lo) / (f->hi - f->eval_lo) - 1.0;
    return asin(fmin(fmax(z, -1.0), 1.0));
}

static double dp_du(const fit_free *f, double u)
{
    return (f->hi - f->eval_lo) * 0.5 * cos(u);
}

/* Student's t quantile at 97.5 % for dof degrees of freedom: the table to 30, then the
 * Cornish-Fisher expansion about the normal's 1.959964 (within 1e-5 there). */
static double t975(double dof)
{
    static const double table[31] = {(double)INFINITY, 12.7062, 4.3027, 3.1824, 2.7764, 2.5706, 2.4469, 2.3646,
                                     2.3060, 2.2622, 2.2281, 2.2010, 2.1788, 2.1604, 2.1448, 2.1314, 2.1199, 2.1098,
                                     2.1009, 2.0930, 2.0860, 2.0796, 2.0739, 2.0687, 2.0639, 2.0595, 2.0555, 2.0518,
                                     2.0484, 2.0452, 2.0423};
    const double z = 1.959963984540054, z3 = z * z * z, z5 = z3 * z * z, z7 = z5 * z * z;
    if (dof < 1.0)
        return (double)INFINITY;
    if (dof <= 30.0)
        return table[(int)dof];
    return z + (z3 + z) / (4.0 * dof) + (5.0 * z5 + 16.0 * z3 + 3.0 * z) / (96.0 * dof * dof) +
           (3.0 * z7 + 19.0 * z5 + 17.0 * z3 - 15.0 * z) / (384.0 * dof * dof * dof);
}

static double sum_squares(const double *r, size_t m)
{
    double s = 0.0;
    for (size_t i = 0; i < m; i++)
        s += r[i] * r[i];
    return s;
}

typedef struct {
    const fit_problem *pb;
    fit_pool *pool;
    const fit_options *opt;
    size_t n, m;
    double origin[FIT_MAX_FREE]; /* the transform's angle of the run's start: lmder's u is from it */
    double origin_p[FIT_MAX_FREE]; /* the run's start itself (at u = 0, exactly: no sin(asin()) rounding) */
    double *r0;           /* residuals at u0, the last point evaluated in this process */
    double u0[FIT_MAX_FREE];
    int have_r0;
    double *points;       /* n points for a Jacobian */
    double *results;      /* n * m residuals */
    int failed[2 * FIT_MAX_FREE];
    char why[2 * FIT_MAX_FREE][FIT_ERR_MAX];
    double h[FIT_MAX_FREE];
    double penalty;       /* a residual for a point whose simulation failed */
    long simulations;
    long iterations;
    double last_p[FIT_MAX_FREE]; /* the parameters at the iteration before */
    int fatal;
    char err[FIT_ERR_MAX];
} lm_context;

static void params_of(const lm_context *c, const double *u, double *p)
{
    for (size_t k = 0; k < c->n; k++)
        p[k] = !(u[k] < 0.0) && !(u[k] > 0.0) ? c->origin_p[k] : p_of_u(&c->pb->free[k], c->origin[k] + u[k]);
}

/* The Jacobian in p at p0 (residuals r0 there) into jac (m x n, column-major): central
 * differences, two simulations per parameter on the pool; one-sided where a step would leave the
 * bounds. */
static int jacobian_p(lm_context *c, const double *p0, const double *r0, double *jac)
{
    const size_t n = c->n, m = c->m;
    double lo[FIT_MAX_FREE], hi[FIT_MAX_FREE];
    size_t count = 0;
    for (size_t k = 0; k < n; k++) {
        const fit_free *f = &c->pb->free[k];
        hi[k] = p0[k] + c->h[k] <= f->hi ? p0[k] + c->h[k] : p0[k];
        lo[k] = p0[k] - c->h[k] >= f->eval_lo ? p0[k] - c->h[k] : p0[k];
        if (!(hi[k] > lo[k])) /* a range narrower than the step: across it */
            lo[k] = f->eval_lo, hi[k] = f->hi;
        for (int side = 0; side < 2; side++) {
            memcpy(c->points + count * n, p0, n * sizeof *p0);
            c->points[count * n + k] = side == 0 ? lo[k] : hi[k];
            count++;
        }
    }
    if (fit_pool_eval(c->pool, count, c->points, c->results, c->failed, c->why, c->err, sizeof c->err) != 0)
        return -1;
    for (size_t k = 0; k < n; k++) {
        for (int side = 0; side < 2; side++)
            if (c->failed[2 * k + (size_t)side]) {
                set_error(c->err, sizeof c->err, "the simulation with %s = %.9g (for the Jacobian) failed: %s",
                          c->pb->free[k].key, side == 0 ? lo[k] : hi[k], c->why[2 * k + (size_t)side]);
                return -1;
            }
        /* a side at p0 itself was simulated again: its residuals are r0's */
        const double *below = c->results + 2 * k * m, *above = c->results + (2 * k + 1) * m;
        for (size_t i = 0; i < m; i++)
            jac[k * m + i] = (above[i] - below[i]) / (hi[k] - lo[k]);
    }
    c->simulations += (long)count;
    (void)r0;
    return 0;
}

static int evaluate(lm_context *c, const double *u, double *r)
{
    double p[FIT_MAX_FREE];
    params_of(c, u, p);
    char why[FIT_ERR_MAX];
    c->simulations++;
    if (fit_sim_residuals(c->pool->fs, p, r, why, sizeof why) != 0) {
        for (size_t i = 0; i < c->m; i++) /* worse than any point that runs: LM steps back */
            r[i] = c->penalty;
        return -1;
    }
    memcpy(c->u0, u, c->n * sizeof *u);
    memcpy(c->r0, r, c->m * sizeof *r);
    c->have_r0 = 1;
    return 0;
}

static int lm_callback(void *context, int m, int n, const double *u, double *fvec, double *fjac, int ldfjac,
                       int iflag)
{
    lm_context *c = context;
    (void)m;
    if (iflag == 0) {
        c->iterations++;
        double p[FIT_MAX_FREE], step = 0.0;
        params_of(c, u, p);
        for (int k = 0; k < n && c->iterations > 1; k++) /* the largest move, in scales */
            step = fmax(step, fabs(p[k] - c->last_p[k]) / fit_scale(&c->pb->free[k]));
        memcpy(c->last_p, p, (size_t)n * sizeof *p);
        if (c->opt->verbose) {
            fprintf(stderr, "  iteration %ld: cost %.6g, step %.3g,", c->iterations, sum_squares(fvec, c->m), step);
            for (int k = 0; k < n; k++)
                fprintf(stderr, " %s %.6g", c->pb->free[k].key, p[k]);
            fputc('\n', stderr);
        }
        return 0;
    }
    if (iflag == 1) {
        evaluate(c, u, fvec);
        return 0;
    }
    if (!c->have_r0 || memcmp(c->u0, u, (size_t)n * sizeof *u) != 0) {
        double *r = malloc(c->m * sizeof *r);
        int bad = r == NULL || evaluate(c, u, r) != 0;
        free(r);
        if (bad) {
            set_error(c->err, sizeof c->err, "the simulation at a Jacobian's point failed");
            c->fatal = 1;
            return -1;
        }
    }
    double p[FIT_MAX_FREE];
    params_of(c, u, p);
    double *jac = malloc(c->m * c->n * sizeof *jac);
    if (jac == NULL || jacobian_p(c, p, c->r0, jac) != 0) {
        if (jac == NULL)
            set_error(c->err, sizeof c->err, "out of memory");
        free(jac);
        c->fatal = 1;
        return -1;
    }
    for (int k = 0; k < n; k++) {
        const double d = dp_du(&c->pb->free[k], c->origin[k] + u[k]);
        for (size_t i = 0; i < c->m; i++)
            fjac[(size_t)k * (size_t)ldfjac + i] = jac[(size_t)k * c->m + i] * d;
    }
    free(jac);
    return 0;
}

/* One Levenberg-Marquardt run from p (in place); returns lmder's info, or -1 (c->err). */
static int run_lm(lm_context *c, double *p, double *cost)
{
    const int n = (int)c->n, m = (int)c->m;
    double u[FIT_MAX_FREE], diag[FIT_MAX_FREE], qtf[FIT_MAX_FREE], wa1[FIT_MAX_FREE], wa2[FIT_MAX_FREE],
        wa3[FIT_MAX_FREE];
    int ipvt[FIT_MAX_FREE], nfev = 0, njev = 0;
    /* lmder's variables start at 0 (so that its first trust region is `factor` itself), scaled by
     * diag so that a step of 1 moves a parameter by its scale */
    for (int k = 0; k < n; k++) {
        const fit_free *f = &c->pb->free[k];
        c->origin[k] = u_of_p(f, p[k]);
        c->origin_p[k] = p[k];
        u[k] = 0.0;
        diag[k] = fmax(dp_du(f, c->origin[k]) / fit_scale(f), 1e-12);
    }
    double *fvec = malloc(c->m * sizeof *fvec), *fjac = malloc(c->m * c->n * sizeof *fjac),
           *wa4 = malloc(c->m * sizeof *wa4);
    if (fvec == NULL || fjac == NULL || wa4 == NULL) {
        free(fvec), free(fjac), free(wa4);
        set_error(c->err, sizeof c->err, "out of memory");
        return -1;
    }
    c->iterations = 0;
    c->fatal = 0;
    c->have_r0 = 0;
    int info = lmder(lm_callback, c, m, n, u, fvec, fjac, m, 1e-8, 1e-8, 0.0, 100 * (n + 1), diag, 2, 1.0, 1,
                     &nfev, &njev, ipvt, qtf, wa1, wa2, wa3, wa4);
    params_of(c, u, p);
    *cost = sum_squares(fvec, c->m);
    free(fvec), free(fjac), free(wa4);
    return c->fatal ? -1 : info;
}

/* The k-th of count Latin-hypercube points within the bounds (a stratum per point and
 * parameter, the strata of each parameter shuffled on their own). */
static void lhs_point(const fit_problem *pb, int k, int count, double *p)
{
    for (size_t j = 0; j < pb->free_count; j++) {
        /* the stratum of point k: a Fisher-Yates shuffle of 0..count-1 by parameter j's seed */
        int strata[4096];
        for (int i = 0; i < count; i++)
            strata[i] = i;
        const uint64_t seed = splitmix_at(LHS_SEED, j);
        for (int i = count - 1; i > 0; i--) {
            int r = (int)(splitmix_at(seed, (uint64_t)i) % (uint64_t)(i + 1));
            int t = strata[i];
            strata[i] = strata[r];
            strata[r] = t;
        }
        const double v = (strata[k] + unit_of(splitmix_at(seed ^ 0x5555u, (uint64_t)k))) / count;
        const fit_free *f = &pb->free[j];
        const double range = f->hi - f->eval_lo;
        p[j] = fmin(fmax(f->eval_lo + v * range, f->eval_lo + 1e-6 * range), f->hi - 1e-6 * range);
    }
}

/* The errors from the Jacobian at the solution: (J^T J)^-1, by MINPACK's pivoted QR (qrfac)
 * and covar, in the parameters' scales so that the rank test does not depend on units. */
static int errors_at(lm_context *c, fit_result *res)
{
    const size_t n = c->n, m = c->m;
    const fit_problem *pb = c->pb;
    double *jac = malloc(m * n * sizeof *jac);
    double scale[FIT_MAX_FREE], rdiag[FIT_MAX_FREE], acnorm[FIT_MAX_FREE], wa[FIT_MAX_FREE];
    int ipvt[FIT_MAX_FREE];
    if (jac == NULL) {
        set_error(c->err, sizeof c->err, "out of memory");
        return -1;
    }
    if (jacobian_p(c, res->value, res->r_fit, jac) != 0) {
        free(jac);
        return -1;
    }
    for (size_t k = 0; k < n; k++) {
        scale[k] = fit_scale(&pb->free[k]);
        for (size_t i = 0; i < m; i++)
            jac[k * m + i] *= scale[k];
    }
    qrfac((int)m, (int)n, jac, (int)m, 1, ipvt, (int)n, rdiag, acnorm, wa);
    const int one_based = 1; /* cminpack keeps Fortran's pivot numbering */
    res->rank = 0;
    for (size_t k = 0; k < n; k++)
        if (fabs(rdiag[k]) > FIT_RANK_TOL * fabs(rdiag[0]) && fabs(rdiag[0]) > 0.0)
            res->rank++;
    for (size_t k = (size_t)res->rank; k < n; k++)
        res->flags[ipvt[k] - one_based] |= FIT_FLAG_UNDETERMINED;
    for (size_t k = 0; k < n; k++) /* qrfac keeps R's diagonal apart; covar wants it in place */
        jac[k * m + k] = rdiag[k];
    covar((int)n, jac, (int)m, ipvt, FIT_RANK_TOL, wa);
    const double dof = (double)m - (double)res->rank;
    res->chi2_dof = dof > 0 ? res->cost / dof : (double)NAN;
    const double s2 = res->sigma_scaled ? res->chi2_dof : 1.0;
    res->t_quantile = t975(dof);
    double cov[FIT_MAX_FREE * FIT_MAX_FREE];
    for (size_t i = 0; i < n; i++)
        for (size_t j = 0; j < n; j++) {
            const size_t a = i < j ? i : j, b = i < j ? j : i; /* covar fills the upper triangle */
            cov[i * n + j] = jac[b * m + a] * scale[i] * scale[j] * s2;
        }
    for (size_t k = 0; k < n; k++) {
        const fit_free *f = &pb->free[k];
        const double range = f->hi - f->lo;
        if (res->flags[k] & FIT_FLAG_UNDETERMINED) {
            res->std_error[k] = (double)INFINITY;
            res->ci_low[k] = -(double)INFINITY;
            res->ci_high[k] = (double)INFINITY;
        } else {
            res->std_error[k] = sqrt(fmax(cov[k * n + k], 0.0));
            res->ci_low[k] = res->value[k] - res->t_quantile * res->std_error[k];
            res->ci_high[k] = res->value[k] + res->t_quantile * res->std_error[k];
            if (res->ci_high[k] - res->ci_low[k] > range)
                res->flags[k] |= FIT_FLAG_WIDE;
            else if (res->std_error[k] > fabs(res->value[k]))
                res->flags[k] |= FIT_FLAG_LOOSE;
        }
        const double near = 1e-6 * range + 1e-3 * fit_scale(f); /* the transform only nears a bound */
        if (res->value[k] - f->lo <= near || f->hi - res->value[k] <= near)
            res->flags[k] |= FIT_FLAG_AT_BOUND;
    }
    for (size_t i = 0; i < n; i++)
        for (size_t j = 0; j < n; j++) {
            const int lost = (res->flags[i] | res->flags[j]) & FIT_FLAG_UNDETERMINED;
            const double d = sqrt(cov[i * n + i] * cov[j * n + j]);
            res->correlation[i * n + j] = lost || !(d > 0.0) ? (double)NAN : cov[i * n + j] / d;
        }
    free(jac);
    return 0;
}

int fit_solve(const fit_problem *pb, fit_pool *pool, const fit_options *opt, fit_result *res, char *err,
              size_t err_size)
{
    memset(res, 0, sizeof *res);
    const size_t n = pb->free_count, m = pb->log.sample_count;
    res->n = n;
    res->m = m;
    lm_context c;
    memset(&c, 0, sizeof c);
    c.pb = pb;
    c.pool = pool;
    c.opt = opt;
    c.n = n;
    c.m = m;
    c.r0 = malloc(m * sizeof *c.r0);
    c.points = malloc(2 * n * n * sizeof *c.points);
    c.results = malloc(2 * n * m * sizeof *c.results);
    res->r_start = malloc(m * sizeof *res->r_start);
    res->r_fit = malloc(m * sizeof *res->r_fit);
    if (c.r0 == NULL || c.points == NULL || c.results == NULL || res->r_start == NULL || res->r_fit == NULL) {
        set_error(err, err_size, "out of memory");
        goto fail;
    }
    for (size_t k = 0; k < n; k++) {
        res->start[k] = pb->free[k].start;
        c.h[k] = FIT_FD_STEP * fit_scale(&pb->free[k]);
    }
    res->sigma_scaled = 0;
    for (size_t k = 0; k < pb->log.column_count; k++)
        res->sigma_scaled |= !pb->log.columns[k].sigma_given;

    char why[FIT_ERR_MAX];
    c.simulations++;
    if (fit_sim_residuals(pool->fs, res->start, res->r_start, why, sizeof why) != 0) {
        set_error(err, err_size, "the simulation with the scenario's values failed: %s", why);
        goto fail;
    }
    res->cost_start = sum_squares(res->r_start, m);
    c.penalty = 1e3 * (1.0 + sqrt(res->cost_start / (double)m));

    double best_cost = (double)INFINITY;
    for (int s = 0; s <= opt->starts; s++) {
        double p[FIT_MAX_FREE], cost;
        if (s == 0)
            memcpy(p, res->start, n * sizeof *p);
        else
            lhs_point(pb, s - 1, opt->starts, p);
        int info = run_lm(&c, p, &cost);
        if (info < 0) {
            set_error(err, err_size, "%s", c.err);
            goto fail;
        }
        if (opt->starts > 0)
            printf("start %d of %d: cost %.6g after %ld iterations\n", s, opt->starts, cost, c.iterations);
        if (cost < best_cost) {
            best_cost = cost;
            memcpy(res->value, p, n * sizeof *p);
            res->best_start = s;
            res->info = info;
            res->iterations = c.iterations;
        }
    }
    c.simulations++;
    if (fit_sim_residuals(pool->fs, res->value, res->r_fit, why, sizeof why) != 0) {
        set_error(err, err_size, "the simulation with the fitted values failed: %s", why);
        goto fail;
    }
    res->cost = sum_squares(res->r_fit, m);
    if (errors_at(&c, res) != 0) {
        set_error(err, err_size, "%s", c.err);
        goto fail;
    }
    res->simulations = c.simulations;
    free(c.r0), free(c.points), free(c.results);
    return 0;
fail:
    free(c.r0), free(c.points), free(c.results);
    fit_result_free(res);
    return -1;
}

void fit_result_free(fit_result *res)
{
    free(res->r_start);
    free(res->r_fit);
    res->r_start = res->r_fit = NULL;
}

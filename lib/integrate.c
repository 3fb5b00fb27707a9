/* SPDX-License-Identifier: MIT */
/* The two integrators over the state vector y, and the structured solve of W.
 *
 * default: ROS2 (Verwer et al. 1999), a two-stage Rosenbrock W-method:
 *     W = I - gamma h J,  gamma = 1 - 1/sqrt(2) or 1 + 1/sqrt(2) (below)
 *     W k1 = f(y_n)
 *     W k2 = f(y_n + h k1) - 2 k1
 *     y_n+1 = y_n + h (3/2 k1 + 1/2 k2)
 * second order for any W (so the Jacobian may be approximate: loads frozen,
 * limits piecewise) and L-stable with the exact one, so the stiff slip and
 * armature modes are damped, not amplified, at a 1 ms step. Each substep
 * takes the gamma that suits its stiffest mode (integrate.h: the small one,
 * with a 34th of the local error, while h lambda is within 1 + sqrt(2);
 * the large one, whose stability function stays positive, beyond).
 *
 * Each 1 ms step is taken in substeps chosen by two criteria: the embedded
 * first-order error estimate (filtered through W^-1, Shampine, so that the
 * damped stiff modes do not count), and the change of each friction curve's
 * chord slope mu(s)/s across the substep: where a wheel passes the curve's
 * knee between sliding and grip, the linearisation in W stops describing the
 * force and the substep shrinks. Elsewhere one substep per step is the rule
 * (1.01 on paper_fig5). The substep sequence depends only on the state, so
 * runs stay deterministic. Only the velocity block (body velocity, wheel
 * speeds, currents) carries a Jacobian; for the other rows (pose, shaft
 * angles, energies) W = I and the scheme is Heun's.
 *
 * Since any W keeps the order, the factored W lives in the state and is
 * factored again only when it has drifted from the Jacobian (w_still_serves);
 * the step is a kernel over the model's shape, instantiated for the common
 * three-wheel robot (omni_integrate_ros2).
 *
 * rk4: the classic explicit Runge-Kutta scheme, for reference runs at small
 * steps; it is unstable once h exceeds about 2.8 slip time constants. */
#include <omnisim/model.h>

#include "dynamics.h"
#include "integrate.h"

/* (The real-time profile, OMNI_RT32, has the 32-bit kernel only: of this file it keeps the heading's trig.) */
#if !defined(OMNI_RT32)

/* Inverts a 3x3 matrix by cofactors; returns 0 if it is singular. */
static int invert3(const omni_real a[3][3], omni_real inv[3][3])
{
    omni_real c00 = OMNI_MUL(a[1][1], a[2][2]) - OMNI_MUL(a[1][2], a[2][1]);
    omni_real c01 = OMNI_MUL(a[1][2], a[2][0]) - OMNI_MUL(a[1][0], a[2][2]);
    omni_real c02 = OMNI_MUL(a[1][0], a[2][1]) - OMNI_MUL(a[1][1], a[2][0]);
    omni_real det = OMNI_MUL(a[0][0], c00) + OMNI_MUL(a[0][1], c01) + OMNI_MUL(a[0][2], c02);
    if (!(omni_fabs(det) > OMNI_R(0.0)) || !omni_isfinite(det))
        return 0;
    omni_real r = OMNI_DIV(OMNI_R(1.0), det);
    inv[0][0] = OMNI_MUL(c00, r);
    inv[1][0] = OMNI_MUL(c01, r);
    inv[2][0] = OMNI_MUL(c02, r);
    inv[0][1] = OMNI_MUL(OMNI_MUL(a[0][2], a[2][1]) - OMNI_MUL(a[0][1], a[2][2]), r);
    inv[1][1] = OMNI_MUL(OMNI_MUL(a[0][0], a[2][2]) - OMNI_MUL(a[0][2], a[2][0]), r);
    inv[2][1] = OMNI_MUL(OMNI_MUL(a[0][1], a[2][0]) - OMNI_MUL(a[0][0], a[2][1]), r);
    inv[0][2] = OMNI_MUL(OMNI_MUL(a[0][1], a[1][2]) - OMNI_MUL(a[0][2], a[1][1]), r);
    inv[1][2] = OMNI_MUL(OMNI_MUL(a[0][2], a[1][0]) - OMNI_MUL(a[0][0], a[1][2]), r);
    inv[2][2] = OMNI_MUL(OMNI_MUL(a[0][0], a[1][1]) - OMNI_MUL(a[0][1], a[1][0]), r);
    return 1;
}

int omni_w_factor(const omni_model *restrict m, const omni_jacobian *restrict jac, omni_real g,
                  omni_w_factors *restrict f)
{
    const int n = m->n;
    omni_real schur[3][3];
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++)
            schur[a][b] = (a == b ? OMNI_R(1.0) : OMNI_R(0.0)) - OMNI_MUL(g, jac->body[a][b]);
    for (int i = 0; i < n; i++) {
        /* The wheel's own block of W: [1 - g ww, -g wi; -g iw, 1 - g ii] (1 - g ii = 1
         * without inductance, where wi = iw = ii = 0). */
        omni_real d00 = OMNI_R(1.0) - OMNI_MUL(g, jac->ww[i]), d01 = OMNI_MUL(-g, jac->wi[i]);
        omni_real d10 = OMNI_MUL(-g, jac->iw[i]), d11 = OMNI_R(1.0) - OMNI_MUL(g, jac->ii[i]);
        omni_real det = OMNI_MUL(d00, d11) - OMNI_MUL(d01, d10);
        if (!(omni_fabs(det) > OMNI_R(0.0)))
            return 0;
        f->d_inv[i][0][0] = OMNI_DIV(d11, det);
        f->d_inv[i][0][1] = OMNI_DIV(-d01, det);
        f->d_inv[i][1][0] = OMNI_DIV(-d10, det);
        f->d_inv[i][1][1] = OMNI_DIV(d00, det);
        for (int a = 0; a < 3; a++) {
            f->b[a][i] = OMNI_MUL(-g, jac->body_wheel[a][i]);
            f->c[i][a] = OMNI_MUL(-g, jac->wheel_body[i][a]);
        }
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++)
                schur[a][b] -= OMNI_MUL(OMNI_MUL(f->b[a][i], f->d_inv[i][0][0]), f->c[i][b]);
    }
    return invert3((const omni_real(*)[3])schur, f->s_inv);
}

OMNI_KERNEL void w_solve_kernel(const omni_w_factors *restrict f, omni_real *restrict z, omni_shape shape)
{
    const int n = shape.n, inductive = shape.inductive;
    omni_real tw[OMNI_MAX_WHEELS], ti[OMNI_MAX_WHEELS], rb[3] = {z[0], z[1], z[2]};
    for (int i = 0; i < n; i++) {
        omni_real rw = z[3 + i];
        if (inductive) {
            omni_real ri = z[3 + n + i];
            tw[i] = OMNI_MUL(f->d_inv[i][0][0], rw) + OMNI_MUL(f->d_inv[i][0][1], ri);
            ti[i] = OMNI_MUL(f->d_inv[i][1][0], rw) + OMNI_MUL(f->d_inv[i][1][1], ri);
        } else { /* a 1x1 block: (x * 0 cannot be folded away, so not written) */
            tw[i] = OMNI_MUL(f->d_inv[i][0][0], rw);
            ti[i] = OMNI_R(0.0);
        }
        for (int a = 0; a < 3; a++)
            rb[a] -= OMNI_MUL(f->b[a][i], tw[i]);
    }
    for (int a = 0; a < 3; a++)
        z[a] = OMNI_MUL(f->s_inv[a][0], rb[0]) + OMNI_MUL(f->s_inv[a][1], rb[1]) + OMNI_MUL(f->s_inv[a][2], rb[2]);
    for (int i = 0; i < n; i++) {
        omni_real cy = OMNI_MUL(f->c[i][0], z[0]) + OMNI_MUL(f->c[i][1], z[1]) + OMNI_MUL(f->c[i][2], z[2]);
        z[3 + i] = tw[i] - OMNI_MUL(f->d_inv[i][0][0], cy);
        if (inductive)
            z[3 + n + i] = ti[i] - OMNI_MUL(f->d_inv[i][1][0], cy);
    }
}

void omni_w_solve(const omni_model *restrict m, const omni_w_factors *restrict f, omni_real *restrict z)
{
    w_solve_kernel(f, z, omni_shape_of(m));
}


#endif /* !OMNI_RT32 */
/* Heading's cosine and sine carried across stages and steps: cos and sin of
 * theta + delta from those of theta, by the angle sum with a series for the
 * small angle a substep turns (|delta| < 0.005, 5 rad/s at 1 ms: truncation
 * below 2e-20), by libm otherwise. Rounding adds an ulp or so per step to
 * the angle (the length is held at 1): after a million steps the heading's
 * pair is off by about 1e-13 in double, 1e-4 in float, both far below what
 * the float build's own rounding does to the pose. */
OMNI_KERNEL omni_heading_trig trig_of(omni_real theta)
{
    omni_heading_trig t = {theta, omni_cos(theta), omni_sin(theta)};
    return t;
}

OMNI_KERNEL omni_heading_trig trig_turned(omni_heading_trig t, omni_real theta_new, omni_real delta)
{
    if (!(omni_fabs(delta) < OMNI_R(0.005)))
        return trig_of(theta_new);
    const omni_real d2 = OMNI_MUL(delta, delta);
    const omni_real sd = delta - OMNI_MUL(OMNI_MUL(delta, d2), OMNI_R(1.0 / 6.0) - OMNI_MUL(d2, OMNI_R(1.0 / 120.0)));
    const omni_real cd =
        OMNI_R(1.0) - OMNI_MUL(d2, OMNI_R(0.5) - OMNI_MUL(d2, OMNI_R(1.0 / 24.0) - OMNI_MUL(d2, OMNI_R(1.0 / 720.0))));
    omni_real c = OMNI_MUL(t.c, cd) - OMNI_MUL(t.s, sd), sn = OMNI_MUL(t.s, cd) + OMNI_MUL(t.c, sd);
    /* Back to unit length (one Newton step): rounding in a steady turn has
     * one sign and would otherwise shrink the pair, in float by 1e-2 over
     * 1000 s. */
    const omni_real f = OMNI_R(1.5) - OMNI_MUL(OMNI_R(0.5), OMNI_MUL(c, c) + OMNI_MUL(sn, sn));
    omni_heading_trig r = {theta_new, OMNI_MUL(c, f), OMNI_MUL(sn, f)};
    return r;
}

omni_heading_trig omni_state_trig(const omni_state *s)
{
    const omni_heading_trig *t = &s->trig;
    if (omni_fabs(t->heading - s->pose[2]) <= OMNI_R(0.0) && OMNI_MUL(t->c, t->c) + OMNI_MUL(t->s, t->s) > OMNI_R(0.5))
        return *t;
    return trig_of(s->pose[2]);
}


#if !defined(OMNI_RT32)
/* Whether the cached W still serves at g = gamma h with the signals aux at
 * the substep's start: the same g, the same effective drive mode of every
 * wheel (drives: omni_drive_key) and driver regime, and no wheel's entry of
 * W, 1 - g dF/ds (r^2/J + |dir|^2 / mass), moved by more than ROS2_W_DRIFT of
 * itself; nor the rotating frame's terms by more than that of 1. */
OMNI_KERNEL int w_still_serves(const omni_model *m, const omni_w_cache *c, omni_real g, const omni_eval *aux,
                               const omni_real *v, uint32_t drives, omni_shape shape)
{
    if (!(omni_fabs(c->g - g) <= OMNI_MUL(OMNI_R(1e-12), g)) || c->drives != drives ||
        c->model_key != m->jacobian_key)
        return 0;
    for (int a = 0; a < 3; a++)
        if (omni_fabs(v[a] - c->vel[a]) > c->vel_drift)
            return 0;
    for (int i = 0; i < shape.n; i++) {
        const omni_real D = OMNI_MUL(-aux->dmu[i], aux->normal[i]);
        if (omni_fabs(D - c->stiffness[i]) > c->stiffness_drift[i])
            return 0;
        if (omni_fabs(aux->du_dw[i] - c->du_dw[i]) > OMNI_R(0.0))
            return 0;
    }
    return 1;
}

void omni_w_refactor(const omni_model *m, omni_w_cache *c, omni_real g, const omni_real *y, const omni_inputs *in,
                     uint32_t drives, const omni_eval *aux)
{
    omni_jacobian jac;
    omni_jacobian_eval(m, y, in, aux, &jac);
    c->invertible = omni_w_factor(m, &jac, g, &c->w);
    c->factorizations++;
    c->g = g;
    c->model_key = m->jacobian_key;
    c->drives = drives;
    for (int a = 0; a < 3; a++)
        c->vel[a] = y[Y_VEL + a];
    c->vel_drift = OMNI_DIV(ROS2_W_DRIFT, g);
    for (int i = 0; i < m->n; i++) {
        /* the drift that moves the wheel's entry of W by ROS2_W_DRIFT of itself */
        const omni_real D = OMNI_MUL(-aux->dmu[i], aux->normal[i]), sigma = m->wd[i].w_weight;
        c->stiffness[i] = D;
        c->stiffness_drift[i] = OMNI_DIV(
            OMNI_MUL(ROS2_W_DRIFT, OMNI_R(1.0) + OMNI_MUL(OMNI_MUL(g, omni_fabs(D)), sigma)), OMNI_MUL(g, sigma));
        c->du_dw[i] = aux->du_dw[i];
    }
}

/* The error of a substep from y with stages k1 and k2 (the non-skipped
 * rows, skip_from to skip_to left out): y_ros2 - (y_n + h k1) = h (k1 + k2)
 * / 2 on the velocity block (half: 1/2, scaled at the small gamma by
 * ROS2_SMALL_ESTIMATE_SCALE), filtered through W^-1 (Shampine): the embedded
 * first-order solution is not L-stable, and unfiltered its stiff components
 * would force tiny substeps where the solution itself is smooth. Returns
 * the largest of the scaled errors |e| / (atol + rtol |y|): independent
 * quotients and a running maximum, no data-dependent branch. *poison
 * gathers the quotients and, where saturation can hide, the stages. */
OMNI_KERNEL omni_real ros2_error_norm(const omni_real *restrict y, const omni_real *restrict k1,
                                      const omni_real *restrict k2, omni_real h, omni_real half,
                                      const omni_w_factors *restrict w, int invertible, int skip_from, int skip_to,
                                      omni_shape shape, omni_real *poison)
{
    const int n = shape.n, size = Y_SIZE(n), d = shape.inductive ? 3 + 2 * n : 3 + n;
    const int block_end = Y_VEL + d;
    omni_real err[Z_MAX];
    for (int k = 0; k < d; k++) /* (the currents' rows unscaled: see ros2_try) */
        err[k] = OMNI_MUL(OMNI_MUL(h, k < 3 + n ? half : OMNI_R(0.5)), k1[Y_VEL + k] + k2[Y_VEL + k]);
    if (invertible)
        w_solve_kernel(w, err, shape);

    omni_real norm = OMNI_R(0.0);
    if (OMNI_SATURATING) /* a stage that saturated, even where k1 and k2 cancel */
        for (int k = 0; k < size; k++)
            if (k < skip_from || k >= skip_to)
                *poison = omni_poison(omni_poison(*poison, k1[k]), k2[k]);
    for (int k = Y_VEL; k < block_end; k++) {
        omni_real tol = k < Y_WHEEL ? ROS2_ATOL_BODY : (k < Y_CURRENT(n) ? ROS2_ATOL_WHEEL : ROS2_ATOL_CURRENT);
        omni_real r = OMNI_DIV(omni_fabs(err[k - Y_VEL]), tol + OMNI_MUL(ROS2_RTOL, omni_fabs(y[k])));
        norm = r > norm ? r : norm;
        *poison = omni_poison(*poison, r);
    }
    return norm;
}

/* The knee criterion of a substep from y by incr, with the signals aux at
 * its start and aux2 at its second stage. The linearisation holds while the
 * friction curve's chord slope mu(s)/s does not change much across the step:
 * crossing the knee between grip and sliding it changes by orders of
 * magnitude, and there the step must shrink (the error estimate, filtered,
 * does not see it). The chord of every curve goes as 1 / (|s| + knee) to
 * within a small factor, which needs no transcendental: the criterion is
 * (hi / lo - 1) / (ratio - 1). Returns the largest of norm and each
 * wheel's criterion; *poison gathers those. */
OMNI_KERNEL omni_real knee_change(const omni_model *restrict m, const omni_real *restrict y,
                                  const omni_real *restrict incr, const omni_eval *restrict aux,
                                  const omni_eval *restrict aux2, omni_real norm, omni_real *poison, int n)
{
    const omni_real *v = &y[Y_VEL], *dv = &incr[Y_VEL];
    const omni_real v1[3] = {v[0] + dv[0], v[1] + dv[1], v[2] + dv[2]};
    for (int i = 0; i < n; i++) {
        omni_real s1 = slip_velocity(m, i, v1, y[Y_WHEEL + i] + incr[Y_WHEEL + i]);
        omni_real a0 = omni_fabs(aux->slip[i]) + m->knee_slip, a1 = omni_fabs(s1) + m->knee_slip;
        omni_real hi = a0 > a1 ? a0 : a1, lo = a0 > a1 ? a1 : a0;
        omni_real change = OMNI_DIV(hi - lo, OMNI_MUL(lo, ROS2_CHORD_RATIO - OMNI_R(1.0)));
        change = aux2->normal[i] > OMNI_R(0.0) ? change : OMNI_R(0.0);
        norm = change > norm ? change : norm;
        *poison = omni_poison(*poison, change);
    }
    return norm;
}

/* One ROS2 step of size h from y (whose heading's trig is t): incr becomes
 * the second-order solution's increment; returns the scaled norm of its
 * difference to the embedded first-order one (<= 1 is within tolerance). */
OMNI_KERNEL omni_real ros2_try(const omni_model *restrict m, const omni_real *restrict y, omni_heading_trig t,
                               omni_real *restrict incr, const omni_real *restrict u, const omni_inputs *restrict in,
                               omni_real h, omni_w_cache *restrict cache, omni_eval *restrict first, omni_shape shape)
{
    const int n = shape.n, size = Y_SIZE(n), d = shape.inductive ? 3 + 2 * n : 3 + n;
    const int block_end = Y_VEL + d; /* the rows with a Jacobian: [Y_VEL, block_end) */
    omni_real k1[Y_MAX], k2[Y_MAX], y2[Y_MAX];
    omni_eval own, aux2;
    omni_eval *aux = first != NULL ? first : &own; /* the caller's, when it wants them */

    rhs_kernel(m, y, t.c, t.s, u, in, k1, aux, NULL, shape);
    /* the gamma of this substep, from the stiffest mode at its start */
    omni_real rate = shape.inductive ? OMNI_MUL(m->p.resistance, m->inv_inductance) : OMNI_R(0.0);
    for (int i = 0; i < n; i++) {
        const omni_real r = ros2_wheel_rate(aux->dmu[i], aux->normal[i], m->wd[i].w_weight);
        rate = r > rate ? r : rate;
    }
    const omni_real stiffest = OMNI_MUL(h, rate);
    const int small = ros2_small_gamma(stiffest, h, cache->g);
    const omni_real g = OMNI_MUL(small ? ROS2_GAMMA_SMALL : ROS2_GAMMA_LARGE, h);
    /* The estimate's factor 1/2, scaled at the small gamma, except on the
     * armature currents: after each controller tick their transient carries
     * the copper loss, which the energy rows integrate from the stages, and
     * the energy account needs it resolved as at the large gamma
     * (validation case 8 with inductance: 0.14 J of 129 J off with the
     * currents scaled too, 0.01 J without). */
    const omni_real half = ros2_estimate_half(small);
    const uint32_t drives = omni_drive_key(in, n);
    if (!w_still_serves(m, cache, g, aux, &y[Y_VEL], drives, shape))
        omni_w_refactor(m, cache, g, y, in, drives, aux);
    /* W is I minus a small multiple of a Jacobian with a non-positive
     * dominant part; a singular W means h is absurd for the model. */
    const int invertible = cache->invertible;
    const omni_w_factors *w = &cache->w;
    if (invertible)
        w_solve_kernel(w, &k1[Y_VEL], shape);

    /* The second evaluation reads only the velocity block of y2 (and its
     * heading, through the trig): the other rows are not formed. Without
     * inductance the current rows are 0 and stay so: skipped below. */
    const int skip_from = shape.inductive ? size : block_end, skip_to = shape.inductive ? size : Y_ANGLE(n);
    y2[Y_POSE + 2] = y[Y_POSE + 2] + OMNI_MUL(h, k1[Y_POSE + 2]);
    for (int k = Y_VEL; k < block_end; k++)
        y2[k] = y[k] + OMNI_MUL(h, k1[k]);
    /* (turned by the difference of the stored headings, exact in floating
     * point, so that the pair follows the heading as rounded, not the sum of
     * the increments) */
    omni_heading_trig t2 = trig_turned(t, y2[Y_POSE + 2], y2[Y_POSE + 2] - y[Y_POSE + 2]);
    rhs_kernel(m, y2, t2.c, t2.s, u, in, k2, &aux2, aux, shape);
    for (int k = Y_VEL; k < block_end; k++)
        k2[k] -= OMNI_MUL(OMNI_R(2.0), k1[k]);
    if (invertible)
        w_solve_kernel(w, &k2[Y_VEL], shape);

    /* The increment h (3/2 k1 + 1/2 k2); where W = I (pose, shaft angles,
     * energies, which were left as f(y2)) that is Heun's h/2 (k1 + f(y2)). */
    for (int k = 0; k < Y_VEL; k++)
        incr[k] = OMNI_MUL(OMNI_MUL(h, OMNI_R(0.5)), k1[k] + k2[k]);
    for (int k = Y_VEL; k < block_end; k++)
        incr[k] = OMNI_MUL(h, OMNI_MUL(OMNI_R(1.5), k1[k]) + OMNI_MUL(OMNI_R(0.5), k2[k]));
    for (int k = block_end; k < skip_from; k++)
        incr[k] = OMNI_MUL(OMNI_MUL(h, OMNI_R(0.5)), k1[k] + k2[k]);
    for (int k = skip_from; k < skip_to; k++)
        incr[k] = OMNI_R(0.0);
    for (int k = skip_to; k < size; k++)
        incr[k] = OMNI_MUL(OMNI_MUL(h, OMNI_R(0.5)), k1[k] + k2[k]);

    omni_real poison = OMNI_R(0.0);
    omni_real norm = ros2_error_norm(y, k1, k2, h, half, w, invertible, skip_from, skip_to, shape, &poison);
    norm = knee_change(m, y, incr, aux, &aux2, norm, &poison, n);
    /* (a NaN anywhere: NaN; a singular W: 1e30, so the substep shrinks) */
    if (omni_poisoned(poison))
        return OMNI_NAN;
    return invertible ? norm : OMNI_R(1e30);
}

OMNI_KERNEL int ros2_kernel(const omni_model *m, omni_real *y, const omni_real *u, const omni_inputs *in, omni_real dt,
                            omni_real *h_next, omni_w_cache *cache, omni_eval *first, omni_heading_trig *trig,
                            uint64_t *nonfinite, omni_shape shape)
{
    const int size = Y_SIZE(shape.n);
    const omni_real h_min = OMNI_MUL(dt, ROS2_MIN_FRACTION);
    omni_real done = OMNI_R(0.0), h = *h_next > OMNI_R(0.0) && *h_next < dt ? *h_next : dt;
    omni_real incr[Y_MAX];
    omni_heading_trig t = *trig;
    int substeps = 0, retry = 0;
    while (done < dt) {
        int last = done + (retry ? h : OMNI_MUL(h, ROS2_STRETCH)) >= OMNI_MUL(dt, OMNI_R(1.0) - OMNI_R(1e-9));
        if (last)
            h = dt - done;
        omni_real err = ros2_try(m, y, t, incr, u, in, h, cache, substeps == 0 ? first : NULL, shape);
        /* NaN: reject and shrink, and at h_min give up (the first test is for
         * fixed point, whose NaN is a negative number) */
        const int broken = !(err >= OMNI_R(0.0) && err <= OMNI_R(1e30));
        if (broken) {
            err = OMNI_R(1e30);
            (*nonfinite)++;
        }
        /* (the last substep, dt - done, may exceed h_min by a rounding) */
        retry = !(err <= OMNI_R(1.0) || h <= OMNI_MUL(h_min, OMNI_R(1.0) + OMNI_R(1e-6)));
        if (!retry) {
            const omni_real heading_before = y[Y_POSE + 2];
            for (int k = 0; k < size; k++)
                y[k] += incr[k];
            t = trig_turned(t, y[Y_POSE + 2], y[Y_POSE + 2] - heading_before);
            done = last ? dt : done + h;
            substeps++;
            if (broken)
                break; /* the caller's check of the state ends the run */
        }
        /* The usual controller for an order-1 estimate: h ~ err^-1/2. */
        omni_real factor = err > OMNI_R(1e-8) ? OMNI_DIV(OMNI_R(0.9), omni_sqrt(err)) : OMNI_R(4.0);
        factor = omni_clamp(factor, OMNI_R(0.2), OMNI_R(4.0));
        omni_real proposal = OMNI_MUL(h, factor);
        if (!last || err > OMNI_R(1.0))
            h = proposal;
        else
            *h_next = proposal;
        if (h < h_min)
            h = h_min;
    }
    if (*h_next > dt)
        *h_next = dt;
    *trig = t;
    return substeps;
}

int omni_integrate_ros2(const omni_model *m, omni_real *y, const omni_real *u, const omni_inputs *in,
                        omni_real dt, omni_real *h_next, omni_w_cache *cache, omni_eval *first,
                        omni_heading_trig *trig, uint64_t *nonfinite)
{
    /* The paper's robot and most others get their own instantiation, with
     * the shape as constants: three wheels, quasi-static armature, the atan
     * curve (about 15 % fewer instructions per step; the same numbers). */
    int substeps = 0;
#if defined(OMNI_NUM_FIXED)
    /* the fixed-point build's 32-bit kernel, for the substeps within its
     * formats; the rest of the step, if any, below */
    if (omni_q_takes(m) && dt == m->p.dt) {
        omni_real rest;
        substeps = omni_integrate_ros2_q(m, y, u, in, h_next, cache, first, trig, &rest);
        if (!(rest > OMNI_R(0.0)))
            return substeps;
        dt = rest;
        first = substeps == 0 ? first : NULL;
    }
#endif
    const omni_shape shape = omni_shape_of(m);
    if (shape.n == 3 && !shape.inductive && shape.atan_curve) {
        const omni_shape common = {3, 0, 1};
        return substeps + ros2_kernel(m, y, u, in, dt, h_next, cache, first, trig, nonfinite, common);
    }
    return substeps + ros2_kernel(m, y, u, in, dt, h_next, cache, first, trig, nonfinite, shape);
}

int omni_integrate_rk4(const omni_model *m, omni_real *y, const omni_real *u, const omni_inputs *in,
                       omni_real h, omni_eval *first)
{
    omni_real bad = OMNI_R(0.0);
    const int size = Y_SIZE(m->n);
    omni_real k[Y_MAX], acc[Y_MAX], tmp[Y_MAX];
    omni_eval aux;
    static const omni_real stage_weight[4] = {OMNI_R(1.0), OMNI_R(2.0), OMNI_R(2.0), OMNI_R(1.0)};
    static const omni_real stage_step[4] = {OMNI_R(0.5), OMNI_R(0.5), OMNI_R(1.0), OMNI_R(0.0)};

    omni_rhs(m, y, u, in, k, &aux, NULL);
    if (first != NULL)
        *first = aux;
    for (int s = 0;; s++) {
        for (int j = 0; j < size; j++) {
            acc[j] = (s == 0 ? OMNI_R(0.0) : acc[j]) + OMNI_MUL(stage_weight[s], k[j]);
            tmp[j] = y[j] + OMNI_MUL(OMNI_MUL(stage_step[s], h), k[j]);
        }
        if (OMNI_SATURATING) /* a saturated stage, even where the stages' sum cancels it */
            for (int j = 0; j < size; j++)
                bad = omni_poison(bad, k[j]);
        if (s == 3)
            break;
        omni_rhs(m, tmp, u, in, k, &aux, NULL);
    }
    for (int j = 0; j < size; j++)
        y[j] += OMNI_MUL(OMNI_DIV(h, OMNI_R(6.0)), acc[j]);
    return omni_poisoned(bad);
}
#endif /* !OMNI_RT32 */

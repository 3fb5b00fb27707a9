/* SPDX-License-Identifier: MIT */
/* The integrators and the structured solve of W (integrate.c; over a batch's
 * lanes, integrate_lanes.c); not part of the API. */
#ifndef OMNISIM_LIB_INTEGRATE_H
#define OMNISIM_LIB_INTEGRATE_H

#include <omnisim/batch.h>

#include "rhs.h"

/* Error tolerance per substep of the default integrator, on the velocity block. */
#define ROS2_ATOL_BODY OMNI_R(3e-4)    /* m/s, rad/s */
#define ROS2_ATOL_WHEEL OMNI_R(3e-2)   /* rad/s */
#define ROS2_ATOL_CURRENT OMNI_R(3e-2) /* A */
#define ROS2_RTOL OMNI_R(3e-3)
#define ROS2_CHORD_RATIO OMNI_R(2.0)  /* largest change of a friction chord slope per substep */
#define ROS2_MIN_FRACTION OMNI_R(1.0 / 4096.0) /* smallest substep, of dt */
/* Relative change of a wheel's stiffness gamma h dF/ds, in its diagonal
 * entry of W, beyond which W is factored again (w_still_serves). */
#define ROS2_W_DRIFT OMNI_R(0.02)
/* A substep that would leave less than a tenth of itself of the step is
 * stretched to the step's end: a proposal just below the rest (the
 * controller aims at 0.81 of the tolerance, and asks for 0.95 dt after a
 * substep near it) would otherwise cost a whole substep for a sliver. Never
 * on a retry, whose proposal is below 0.9 of the rejected substep. */
#define ROS2_STRETCH OMNI_R(1.1)

/* ROS2's two gammas, the roots of gamma^2 - 2 gamma + 1/2 = 0 that make it
 * L-stable, and which a substep takes (ros2_gamma_small):
 * - 1 + 1/sqrt(2): its stability function R(z) is positive for every
 *   z <= 0 (Verwer's choice), so a stiff mode decays without changing sign;
 * - 1 - 1/sqrt(2): its local error constant is a 34th of the other's (the
 *   z^3 term of R - exp: 0.040 against 1.38), and where a wheel passes
 *   through grip, at h times its slip rate of order 1, R is the closer to
 *   exp; but past z = -(1 + sqrt(2)) its R turns negative, and a stiff mode
 *   would flip sign from substep to substep.
 * A substep takes the small gamma while the stiffest mode's h lambda stays
 * within 1 + sqrt(2) (back from the large one below 2, so that W is not
 * factored again at every step of a wheel near the bound). */
#define ROS2_GAMMA_LARGE OMNI_R(1.7071067811865475)
#define ROS2_GAMMA_SMALL OMNI_R(0.29289321881345254)
#define ROS2_SMALL_UP_TO OMNI_R(2.4142135623730951)
#define ROS2_SMALL_FROM OMNI_R(2.0)
/* The error estimate at the small gamma, scaled by gamma_small / gamma_large
 * = 3 - 2 sqrt(2): the embedded solution's difference, (1/2 - gamma) z^2 +
 * ..., is that much smaller a multiple of the step's own local error at the
 * large gamma, so scaled it stands in the same ratio to the local error at
 * both, and the tolerances mean what they meant. */
#define ROS2_SMALL_ESTIMATE_SCALE OMNI_R(0.17157287525381)

/* Whether a substep of size h takes the small gamma, stiffest being its
 * largest h lambda (each wheel's h |dF/ds| w_weight, and with inductance h
 * R/L) and cached_g the gamma h the cached W was factored at (0.29 or 1.71
 * times its substep: below h, it was the small one). */
static inline int ros2_small_gamma(omni_real stiffest, omni_real h, omni_real cached_g)
{
    return stiffest < (cached_g < h ? ROS2_SMALL_UP_TO : ROS2_SMALL_FROM);
}

/* A wheel's slip rate |dF/ds| w_weight from its slope dmu and load (-dmu
 * N, as w_still_serves has it), and the error estimate's factor 1/2 at the
 * gamma taken: one expression for the scalar step and the lanes, which must
 * round alike. */
static inline omni_real ros2_wheel_rate(omni_real dmu, omni_real normal, omni_real w_weight)
{
    return OMNI_MUL(omni_fabs(OMNI_MUL(-dmu, normal)), w_weight);
}
static inline omni_real ros2_estimate_half(int small)
{
    return small ? OMNI_MUL(OMNI_R(0.5), ROS2_SMALL_ESTIMATE_SCALE) : OMNI_R(0.5);
}

/* Integrates y over one step: ROS2 in error-controlled substeps (h_next: the
 * substep to try first, updated; returns the substeps taken), or RK4 in one.
 * *first gets the signals of the evaluation at the step's start; *trig
 * holds cos and sin of y's heading, on return of the new y's; *nonfinite
 * counts the substeps rejected for a non-finite error estimate. */
int omni_integrate_ros2(const omni_model *m, omni_real *y, const omni_real *u, const omni_inputs *in,
                        omni_real dt, omni_real *h_next, omni_w_cache *cache, omni_eval *first,
                        omni_heading_trig *trig, uint64_t *nonfinite);

/* The real-time profile (OMNI_RT32, docs/mcu.md) has the 32-bit kernel's
 * model only: the branches of the others compile away. */
#if defined(OMNI_RT32)
#define OMNI_KERNEL32_ONLY 1
#else
#define OMNI_KERNEL32_ONLY 0
#endif

#if defined(OMNI_NUM_FIXED)
/* The fixed-point build's 32-bit kernel (integrate_q.c): its constants,
 * derived with the model; whether it takes m's steps (in every drive mode); and
 * omni_integrate_ros2 by it (m's dt): the substeps it took, and in *rest the
 * time left of the step, 0 unless a value left the kernel's formats (the
 * Q31.32 kernel then takes the rest from y and *trig as they are). */
void omni_q_model_init(omni_model *m);
/* Whether the kernel takes m's steps (omni_q_model.usable); where it does
 * not, *why (if not NULL) names the first parameter that keeps it out, and
 * by_loads says the curve's slope is too steep for the loads. */
typedef struct {
    const char *section, *key;
    int wheel; /* 1-based, 0: not a wheel's */
    int by_loads;
} omni_q_misfit;
int omni_q_fits(const omni_model *m, omni_q_misfit *why);
int omni_q_takes(const omni_model *m);
/* The controller's tick by the kernel, where it takes it (a PID without
 * derivative, no ramp, the local frame, every driver in speed mode):
 * returns 0 and leaves s alone otherwise. */
int omni_q_control(const omni_model *m, omni_state *s, const omni_inputs *in);
int omni_integrate_ros2_q(const omni_model *m, omni_real *y, const omni_real *u, const omni_inputs *in,
                          omni_real *h_next, omni_w_cache *cache, omni_eval *first, omni_heading_trig *trig,
                          omni_real *rest);
/* The signals of the kernel's first evaluation of a step from y (what the
 * step reports: omni_observe when the kernel takes the step). */
void omni_rhs_q_signals(const omni_model *m, const omni_real *y, const omni_real *u, const omni_inputs *in,
                        omni_heading_trig t, omni_eval *aux);
#endif

/* cos and sin of s->pose[2]: the ones the last step carried while they
 * belong to it, libm's otherwise. */
omni_heading_trig omni_state_trig(const omni_state *s);
/* One classic RK4 step; nonzero if a stage was not finite where the state
 * may not show it (fixed point: saturated terms of opposite sign cancel). */
int omni_integrate_rk4(const omni_model *m, omni_real *y, const omni_real *u, const omni_inputs *in,
                       omni_real h, omni_eval *first);

/* W = I - g J factored by its structure (omni_w_factors, in model.h): the
 * wheels' own blocks (1x1, or 2x2 with the armature current) are inverted and
 * eliminated, leaving a 3x3 Schur complement for the body. O(n) instead of the
 * O(n^3) of a dense LU. */

/* Returns 0 if W is singular (then f is unusable). */
int omni_w_factor(const omni_model *restrict m, const omni_jacobian *restrict jac, omni_real g,
                  omni_w_factors *restrict f);
/* W factored anew at g = gamma h for y with the signals aux there, and what it
 * was factored for recorded in c (integrate.c). */
void omni_w_refactor(const omni_model *m, omni_w_cache *c, omni_real g, const omni_real *y, const omni_inputs *in,
                     uint32_t drives, const omni_eval *aux);

/* Solves W z = r in place; z is the velocity block (vx, vy, omega, w_1..n, I_1..n). */
void omni_w_solve(const omni_model *restrict m, const omni_w_factors *restrict f, omni_real *restrict z);

/* The signals of an evaluation lane by lane, in the batch's shape (three
 * wheels; the loads are the step's, given to the kernel; dU/dw is 0). */
typedef struct {
    omni_lanes slip[3], mu[3], dmu[3], curve_angle[3], force[3], roller[3], current[3], voltage[3], accel[3];
    omni_lanes power;
    omni_lane_int flags[OMNI_BATCH_LANES];
} omni_lane_eval;

/* Lane l's signals of an evaluation, and its wheel loads normal, as the
 * scalar step's omni_eval (dU/dw 0: the batch's shape). */
static inline void omni_lanes_eval_of(const omni_lane_eval *restrict aux, const omni_lanes *restrict normal,
                                      int l, omni_eval *restrict aux_l)
{
    for (int i = 0; i < 3; i++) {
        aux_l->slip[i] = aux->slip[i][l];
        aux_l->mu[i] = aux->mu[i][l];
        aux_l->dmu[i] = aux->dmu[i][l];
        aux_l->curve_angle[i] = aux->curve_angle[i][l];
        aux_l->force[i] = aux->force[i][l];
        aux_l->roller[i] = aux->roller[i][l];
        aux_l->normal[i] = normal[i][l];
        aux_l->current[i] = aux->current[i][l];
        aux_l->voltage[i] = aux->voltage[i][l];
        aux_l->du_dw[i] = OMNI_R(0.0);
        aux_l->accel[i] = aux->accel[i][l];
    }
    aux_l->power = aux->power[l];
    aux_l->flags = (unsigned)aux->flags[l];
}

/* The batch's lane kernel (integrate_lanes.c): in floating point, and not in
 * a motor controller's build (OMNI_NO_LANES, the Cortex-M images: the batch
 * is for hosts), where every lane of a batch takes the scalar step. */
#if !OMNI_SATURATING && !defined(OMNI_NO_LANES)
#define OMNI_LANE_KERNEL 1
#else
#define OMNI_LANE_KERNEL 0
#endif

/* The batch's rows of y: Y_SIZE(3), lane by lane. */
#define LANE_ROWS Y_SIZE(3)

/* omni_integrate_ros2 for each lane l in active, in step with the others: y
 * (LANE_ROWS rows), the held voltages u, the external force and torque ext
 * and the wheel loads normal lane by lane; the substep to try first in
 * h_next, updated; W in w as omni_lanes_w_gather gives it from the lanes'
 * caches (s[l]->w_cache), W factored anew into both; the rejected-substep
 * count into s[l]; *first the signals at the step's start; the heading's cos
 * and sin in hc and hs, on return the new y's; substeps[l] the substeps
 * taken. Each lane's numbers are omni_integrate_ros2's. */
void omni_integrate_ros2_lanes(const omni_batch *restrict b, omni_lanes *restrict y, omni_lanes *restrict u,
                               omni_lanes *restrict ext, const omni_lanes *restrict normal,
                               const omni_inputs *const *in, omni_state *const *s,
                               unsigned active, omni_lane_eval *restrict first, omni_lanes hc, omni_lanes hs,
                               omni_lanes h_next, omni_batch_w *restrict w, int *substeps);

/* W of the lanes in active from their caches (s[l]->w_cache), with whether
 * each cache was factored for in[l]'s drives and lane l's model. */
void omni_lanes_w_gather(omni_batch_w *restrict w, const omni_batch *b, omni_state *const *s,
                         const omni_inputs *const *in, unsigned active);

/* Lane l of W from from into to. */
void omni_lanes_w_copy(omni_batch_w *restrict to, const omni_batch_w *restrict from, int l);

/* control_tick of the held lanes at once, each as its own controller ticks
 * (a PID, every wheel in speed mode, the local frame): the set-points
 * setpoint[j][l], bit l of ticking set where lane l's controller ticks at
 * this step. */
void omni_lanes_control(const omni_batch *restrict b, omni_batch_state *restrict h,
                        const omni_lanes *restrict setpoint, unsigned ticking);

/* A held step's start (held_step): the rows y0 but the shaft angles, and
 * the heading's cos and sin (c0, s0), kept in case a lane's step turns out
 * absurd, and the shaft angles zeroed, as pack has them. */
void omni_lanes_begin(omni_batch_state *restrict h, omni_lanes *restrict y0, omni_lanes c0, omni_lanes s0);

/* The held lanes' signals at the step's start into sig, lane l's where
 * lanes has it (the others' are the scalar step's): the rows y0, the first
 * evaluation's slips and currents, the time of h->step. */
void omni_lanes_signals(const omni_batch *restrict b, const omni_batch_state *restrict h, unsigned lanes,
                        const omni_lanes *restrict y0, const omni_lane_eval *restrict first,
                        omni_batch_signals *restrict sig);

/* unpack's encoders over the lanes in lanes: the phases gained from the
 * shaft angles y[Y_ANGLE(3) + i], whole counts into enc_count. (A mask, not
 * an array of yes/no: a vector load of what scalar code has just stored
 * waits for the stores.) */
void omni_lanes_encoders(const omni_batch *restrict b, omni_batch_state *restrict h, unsigned lanes);

/* sane() of every lane's y at once: bit l set where lane l's rows are all
 * finite and within their limits (absurd_row). */
unsigned omni_lanes_sane(const omni_lanes *restrict y);

#endif

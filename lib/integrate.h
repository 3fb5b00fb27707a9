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

/* Integrates y over one step: ROS2 in error-controlled substeps (h_next: the
 * substep to try first, updated; returns the substeps taken), or RK4 in one.
 * *first gets the signals of the evaluation at the step's start; *trig
 * holds cos and sin of y's heading, on return of the new y's; *nonfinite
 * counts the substeps rejected for a non-finite error estimate. */
int omni_integrate_ros2(const omni_model *m, omni_real *y, const omni_real *u, const omni_inputs *in,
                        omni_real dt, omni_real *h_next, omni_w_cache *cache, omni_eval *first,
                        omni_heading_trig *trig, uint64_t *nonfinite);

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
 * wheels; the loads are the static ones, dU/dw is 0). */
typedef struct {
    omni_lanes slip[3], mu[3], dmu[3], curve_angle[3], force[3], roller[3], current[3], voltage[3], accel[3];
    omni_lanes power;
    unsigned flags[OMNI_BATCH_LANES];
} omni_lane_eval;

/* The batch's rows of y: Y_SIZE(3), lane by lane. */
#define LANE_ROWS Y_SIZE(3)

/* omni_integrate_ros2 for each lane l in active, in step with the others: y
 * (LANE_ROWS rows), the held voltages u and the external force and torque
 * ext lane by lane; the substep, W and the rejected-substep count from and
 * into s[l]; *first the signals at the step's start; the heading's cos and
 * sin in hc and hs, on return the new y's; substeps[l] the substeps taken.
 * Each lane's numbers are omni_integrate_ros2's. */
void omni_integrate_ros2_lanes(const omni_batch *restrict b, omni_lanes *restrict y, omni_lanes *restrict u,
                               omni_lanes *restrict ext, const omni_inputs *const *in, omni_state *const *s,
                               unsigned active, omni_lane_eval *restrict first, omni_lanes hc, omni_lanes hs,
                               int *substeps);

#endif

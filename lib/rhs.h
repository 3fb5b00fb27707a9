/* SPDX-License-Identifier: MIT */
/* The right-hand side dy/dt = f(y) as functions (dynamics.c; its stages are
 * in dynamics.h) and the velocity block's Jacobian (jacobian.c); not part of
 * the API. */
#ifndef OMNISIM_LIB_RHS_H
#define OMNISIM_LIB_RHS_H

#include "state_vector.h"

/* The velocity block's Jacobian, by its structure: the body couples to every
 * wheel speed, a wheel to the body and to its own current, and nothing else. */
typedef struct {
    omni_real body[3][3];                    /* d(body rates) / d(vx, vy, omega) */
    omni_real body_wheel[3][OMNI_MAX_WHEELS]; /* d(body rates) / d w_i */
    omni_real wheel_body[OMNI_MAX_WHEELS][3]; /* d(dw_i/dt) / d(vx, vy, omega) */
    omni_real ww[OMNI_MAX_WHEELS];           /* d(dw_i/dt) / d w_i */
    omni_real wi[OMNI_MAX_WHEELS];           /* d(dw_i/dt) / d I_i (inductive armature) */
    omni_real iw[OMNI_MAX_WHEELS];           /* d(dI_i/dt) / d w_i */
    omni_real ii[OMNI_MAX_WHEELS];           /* d(dI_i/dt) / d I_i */
} omni_jacobian;

/* dy = f(y) with the held voltages u and the inputs' forces; fills aux, and
 * the velocity block's Jacobian if jac is not NULL. */
void omni_rhs(const omni_model *restrict m, const omni_real *restrict y, const omni_real *restrict u,
              const omni_inputs *restrict in, omni_real *restrict dy, omni_eval *restrict aux,
              omni_jacobian *restrict jac);

/* The same with cos and sin of y's heading given (the integrator carries
 * them from stage to stage instead of calling libm at each), and, if anchor
 * is not NULL, the signals of a nearby evaluation, from which the atan
 * curve's angles follow by the addition formula. */
void omni_rhs_rotated(const omni_model *restrict m, const omni_real *restrict y, omni_real cos_h, omni_real sin_h,
                      const omni_real *restrict u, const omni_inputs *restrict in, omni_real *restrict dy,
                      omni_eval *restrict aux, omni_jacobian *restrict jac, const omni_eval *restrict anchor);

/* The velocity block's Jacobian at y from the signals rhs computed there. */
void omni_jacobian_eval(const omni_model *restrict m, const omni_real *restrict y, const omni_inputs *restrict in,
                        const omni_eval *restrict aux, omni_jacobian *restrict jac);

/* The Jacobian as a dense row-major matrix of omni_block_size squared (for tests). */
void omni_jacobian_dense(const omni_model *m, const omni_jacobian *jac, omni_real *dense);

#endif

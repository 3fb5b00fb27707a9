/* SPDX-License-Identifier: MIT */
/* The continuous model's exported instantiation: the general rhs_kernel
 * (its stages, by docs/model.md's sections, are in dynamics.h) as
 * omni_rhs_rotated and omni_rhs. */
#include <omnisim/model.h>

#include "dynamics.h"

void omni_rhs_rotated(const omni_model *restrict m, const omni_real *restrict y, omni_real cos_h, omni_real sin_h,
                      const omni_real *restrict u, const omni_inputs *restrict in, omni_real *restrict dy,
                      omni_eval *restrict aux, omni_jacobian *restrict jac, const omni_eval *restrict anchor)
{
    rhs_kernel(m, y, cos_h, sin_h, u, in, dy, aux, anchor, omni_shape_of(m));
    if (jac != NULL)
        omni_jacobian_eval(m, y, in, aux, jac);
}

void omni_rhs(const omni_model *restrict m, const omni_real *restrict y, const omni_real *restrict u,
              const omni_inputs *restrict in, omni_real *restrict dy, omni_eval *restrict aux,
              omni_jacobian *restrict jac)
{
    const omni_real heading = y[Y_POSE + 2];
    omni_rhs_rotated(m, y, omni_cos(heading), omni_sin(heading), u, in, dy, aux, jac, NULL);
}

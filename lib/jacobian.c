/* SPDX-License-Identifier: MIT */
/* The velocity block's Jacobian of the continuous model (the block is the
 * stiff part: body velocity, wheel speeds, armature currents), from the
 * signals an evaluation of the right-hand side left, and its dense form for
 * the tests. */
#include <omnisim/model.h>

#include "rhs.h"

void omni_jacobian_eval(const omni_model *restrict m, const omni_real *restrict y, const omni_inputs *restrict in,
                        const omni_eval *restrict aux, omni_jacobian *restrict jac)
{
    const omni_params *p = &m->p;
    const int n = m->n;
    const int inductive = p->inductance > OMNI_R(0.0);
    const omni_real v[3] = {y[Y_VEL], y[Y_VEL + 1], y[Y_VEL + 2]};
    const omni_real R = p->resistance, emf_k = m->emf_per_wheel;

    /* Jacobian of the velocity block z = (vx, vy, omega, w_1..n[, I_1..n]),
     * loads frozen (a W-method keeps its order with an inexact Jacobian): the
     * rollers' constant part, the rotating frame's terms (dvx/dt += omega vy,
     * dvy/dt -= omega vx), and each wheel's contribution per unit dF/ds. */
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++)
            jac->body[a][b] = a < 2 && b < 2 ? m->jac_roller[a][b] : OMNI_R(0.0);
    jac->body[0][1] += v[2];
    jac->body[0][2] += v[1];
    jac->body[1][0] -= v[2];
    jac->body[1][2] -= v[0];
    for (int i = 0; i < n; i++) {
        const omni_wheel_derived *d = &m->wd[i];
        const omni_real D = OMNI_MUL(-aux->dmu[i], aux->normal[i]); /* dF/ds <= 0 */
        for (int a = 0; a < 3; a++) {
            for (int b = 0; b < 3; b++)
                jac->body[a][b] += OMNI_MUL(D, d->jb[a][b]);
            jac->body_wheel[a][i] = OMNI_MUL(D, d->jbw[a]);
            jac->wheel_body[i][a] = OMNI_MUL(D, d->jwb[a]);
        }
        /* The wheel's own entries; without inductance the current follows
         * the voltage, I = (U - emf) / R, and folds into d(dw/dt)/dw. dU is
         * d(U - emf)/dw: 0 with open terminals (off) and wherever the driver
         * moves U with the back-EMF (a current loop or limit that acts),
         * -emf_k where U is held (the controller's voltage, the supply). */
        const omni_real dU = omni_drive_of(in, i) != OMNI_DRIVE_OFF ? aux->du_dw[i] - emf_k : OMNI_R(0.0);
        const omni_real ww = OMNI_MUL(D, d->jww) - d->dw_dw;
        if (inductive) {
            jac->ww[i] = ww;
            jac->wi[i] = d->dw_di;
            jac->iw[i] = OMNI_MUL(dU, m->inv_inductance);
            jac->ii[i] = OMNI_MUL(-R, m->inv_inductance);
        } else {
            jac->ww[i] = ww + OMNI_MUL(OMNI_MUL(d->dw_di, dU), m->inv_resistance);
            jac->wi[i] = jac->iw[i] = jac->ii[i] = OMNI_R(0.0);
        }
    }
}

void omni_jacobian_dense(const omni_model *m, const omni_jacobian *jac, omni_real *dense)
{
    const int n = m->n, d = omni_block_size(m);
    for (int k = 0; k < d * d; k++)
        dense[k] = OMNI_R(0.0);
    for (int a = 0; a < 3; a++) {
        for (int b = 0; b < 3; b++)
            dense[a * d + b] = jac->body[a][b];
        for (int i = 0; i < n; i++)
            dense[a * d + 3 + i] = jac->body_wheel[a][i];
    }
    for (int i = 0; i < n; i++) {
        for (int b = 0; b < 3; b++)
            dense[(3 + i) * d + b] = jac->wheel_body[i][b];
        dense[(3 + i) * d + 3 + i] = jac->ww[i];
        if (d > 3 + n) {
            dense[(3 + i) * d + 3 + n + i] = jac->wi[i];
            dense[(3 + n + i) * d + 3 + i] = jac->iw[i];
            dense[(3 + n + i) * d + 3 + n + i] = jac->ii[i];
        }
    }
}

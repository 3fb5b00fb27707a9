/* SPDX-License-Identifier: MIT */
/* Contact and friction (docs/model.md, "Contact and friction"): the ground
 * speed of a wheel's contact point, its slip, and the friction curves mu(s),
 * each defined once here for the right-hand side (dynamics.h), the default
 * integrator's knee criterion (integrate.c), the kinematics and
 * omni_friction (model.c) and the controller's set-points (step.c). Not part
 * of the API. */
#ifndef OMNISIM_LIB_CONTACT_H
#define OMNISIM_LIB_CONTACT_H

#include <omnisim/model.h>

#include "kernel.h"

/* The inputs press an extra load on the wheels (omni_inputs.load): a
 * comparison, not a float equality. */
OMNI_INLINE int has_extra_load(const omni_inputs *in)
{
    const omni_real *l = in->load;
    return l[0] < OMNI_R(0.0) || l[0] > OMNI_R(0.0) || l[1] < OMNI_R(0.0) || l[1] > OMNI_R(0.0) ||
           l[2] < OMNI_R(0.0) || l[2] > OMNI_R(0.0);
}

/* Wheel i's load with the inputs' extra load (omni_inputs.load) on the
 * static one; 0 where the extra load would lift the wheel. */
OMNI_INLINE omni_real extra_loaded(const omni_model *m, const omni_inputs *in, int i)
{
    const omni_real *load = in->load;
    const omni_real normal = m->load_static[i] + OMNI_MUL(m->load_share[i], load[0]) -
                             OMNI_MUL(m->load_transfer[0][i], load[1]) - OMNI_MUL(m->load_transfer[1][i], load[2]);
    return normal < OMNI_R(0.0) ? OMNI_R(0.0) : normal;
}

/* ---- kinematics of the contact point ---------------------------------------- */

/* Ground speed of the contact point along the wheel (m/s):
 * v_t = -sin(alpha) vx + cos(alpha) vy + L omega = dir . v. */
OMNI_INLINE omni_real ground_speed(const omni_wheel_derived *d, const omni_real v[3])
{
    return OMNI_MUL(d->dir[0], v[0]) + OMNI_MUL(d->dir[1], v[1]) + OMNI_MUL(d->dir[2], v[2]);
}

/* Slip velocity s = v_t - r w (m/s) of wheel i at body velocity v, turning
 * at w (paper eq. 5); s < 0: the wheel spins faster than the ground moves,
 * it drives. */
OMNI_INLINE omni_real slip_velocity(const omni_model *m, int i, const omni_real v[3], omni_real w)
{
    return ground_speed(&m->wd[i], v) - OMNI_MUL(m->p.wheel[i].radius, w);
}

/* The wheel speed that rolls without slip at body velocity v: v_t / r
 * (inverse kinematics, rad/s). */
OMNI_INLINE omni_real rolling_wheel_speed(const omni_wheel_derived *d, const omni_real v[3])
{
    return OMNI_MUL(ground_speed(d, v), d->inv_radius);
}

/* ---- friction curves mu(s), odd in s, |mu| <= mu_max; *slope = d mu / d s ---- */

/* The atan curve's factor c = mu_max 2 / pi (omni_wheel_derived.fric_c). */
OMNI_INLINE omni_real friction_atan_factor(omni_real mu_max)
{
    return OMNI_MUL(mu_max, OMNI_DIV(OMNI_R(2.0), OMNI_PI));
}

/* atan(z) for |z| < ATAN_SERIES_LIMIT by its series through z^11: the first
 * term left out, z^13 / 13, is below 1e-18 there. (One copy for the scalar
 * step and the batch's lanes, so that both give the same bits.) */
#define ATAN_SERIES_LIMIT OMNI_R(0.05)
OMNI_INLINE omni_real atan_series(omni_real z)
{
    const omni_real z2 = OMNI_MUL(z, z);
    const omni_real tail =
        OMNI_R(1.0 / 5.0) -
        OMNI_MUL(z2, OMNI_R(1.0 / 7.0) - OMNI_MUL(z2, OMNI_R(1.0 / 9.0) - OMNI_MUL(z2, OMNI_R(1.0 / 11.0))));
    return z - OMNI_MUL(OMNI_MUL(z, z2), OMNI_R(1.0 / 3.0) - OMNI_MUL(z2, tail));
}

/* The atan curve (the default): mu = c atan(k s), from ks = k s and
 * angle = atan(ks) (the caller has it: from omni_atan, or in the right-hand side
 * from a nearby evaluation's by dynamics.h's atan_near). */
OMNI_INLINE omni_real friction_atan(omni_real c, omni_real k, omni_real ks, omni_real angle, omni_real *slope)
{
    const omni_real mu = OMNI_MUL(c, angle);
    *slope = OMNI_DIV(OMNI_MUL(c, k), OMNI_R(1.0) + OMNI_MUL(ks, ks));
    return mu;
}

/* The linear curve: mu = mu_max clamp(s / knee, -1, 1). */
static inline omni_real friction_linear(omni_real mu_max, omni_real knee, omni_real s, omni_real *slope)
{
    const omni_real x = OMNI_DIV(s, knee);
    if (x > OMNI_R(1.0) || x < OMNI_R(-1.0)) {
        *slope = OMNI_R(0.0);
        return x > OMNI_R(0.0) ? mu_max : -mu_max;
    }
    *slope = OMNI_DIV(mu_max, knee);
    return OMNI_MUL(mu_max, x);
}

/* The table curve: piecewise linear through p's (slip, mu) points for s >= 0,
 * mirrored for s < 0, scaled so that its peak (table_peak) is mu_max. */
static inline omni_real friction_table(const omni_params *p, omni_real table_peak, omni_real mu_max, omni_real s,
                                       omni_real *slope)
{
    const omni_real a = omni_fabs(s), scale = OMNI_DIV(mu_max, table_peak);
    const int last = p->table_count - 1;
    int k = 1;
    omni_real mu, dmu;
    while (k < last && a > p->table_slip[k])
        k++;
    if (a >= p->table_slip[last]) {
        mu = p->table_mu[last];
        dmu = OMNI_R(0.0);
    } else {
        omni_real ds = p->table_slip[k] - p->table_slip[k - 1];
        dmu = OMNI_DIV(p->table_mu[k] - p->table_mu[k - 1], ds);
        mu = p->table_mu[k - 1] + OMNI_MUL(dmu, a - p->table_slip[k - 1]);
    }
    *slope = OMNI_MUL(dmu, scale);
    return OMNI_MUL(mu, s < OMNI_R(0.0) ? -scale : scale);
}

#endif

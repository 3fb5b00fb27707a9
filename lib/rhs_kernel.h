/* The right-hand side as an inline kernel over a model shape, so that the
 * integrator can instantiate it for the common robot with the shape's
 * numbers as constants (loops unrolled, branches gone) besides the general
 * one; dynamics.c exports the general one as omni_rhs_rotated. */
#ifndef OMNISIM_LIB_RHS_KERNEL_H
#define OMNISIM_LIB_RHS_KERNEL_H

#include "rhs.h"

/* Normal forces in load mode "dynamic": the loads depend on the body's
 * acceleration and the acceleration on the loads' traction, a linear 2x2
 * problem once the friction coefficients are known. Solved exactly; then a
 * wheel that would pull the floor is clamped to 0 and the others scaled so
 * that they still carry the weight. */
static void dynamic_loads(const omni_model *m, const omni_real *mu, omni_real rest_x, omni_real rest_y,
                          omni_real *normal)
{
    const omni_params *p = &m->p;
    const int n = m->n;
    const omni_real mh = OMNI_MUL(p->mass, p->cog_height);
    /* m a = sum_i c_i N_i + rest, N = N0 + mh (T_x a_x + T_y a_y); c_i the force per unit load. */
    omni_real a00 = p->mass, a01 = OMNI_R(0.0), a10 = OMNI_R(0.0), a11 = p->mass;
    omni_real b0 = rest_x, b1 = rest_y;
    for (int i = 0; i < n; i++) {
        omni_real cx = OMNI_MUL(mu[i], m->sin_a[i]);  /* -mu (-sin) */
        omni_real cy = OMNI_MUL(-mu[i], m->cos_a[i]); /* -mu cos */
        a00 -= OMNI_MUL(OMNI_MUL(cx, mh), m->load_transfer[0][i]);
        a01 -= OMNI_MUL(OMNI_MUL(cx, mh), m->load_transfer[1][i]);
        a10 -= OMNI_MUL(OMNI_MUL(cy, mh), m->load_transfer[0][i]);
        a11 -= OMNI_MUL(OMNI_MUL(cy, mh), m->load_transfer[1][i]);
        b0 += OMNI_MUL(cx, m->load_static[i]);
        b1 += OMNI_MUL(cy, m->load_static[i]);
    }
    omni_real det = OMNI_MUL(a00, a11) - OMNI_MUL(a01, a10);
    omni_real ax = OMNI_R(0.0), ay = OMNI_R(0.0);
    if (omni_fabs(det) > OMNI_MUL(OMNI_MUL(OMNI_R(1e-9), p->mass), p->mass)) {
        ax = OMNI_DIV(OMNI_MUL(b0, a11) - OMNI_MUL(a01, b1), det);
        ay = OMNI_DIV(OMNI_MUL(a00, b1) - OMNI_MUL(a10, b0), det);
    }
    omni_real weight = OMNI_MUL(p->mass, p->gravity), total = OMNI_R(0.0);
    int clamped = 0;
    for (int i = 0; i < n; i++) {
        normal[i] = m->load_static[i] +
                    OMNI_MUL(mh, OMNI_MUL(m->load_transfer[0][i], ax) + OMNI_MUL(m->load_transfer[1][i], ay));
        if (normal[i] < OMNI_R(0.0)) {
            normal[i] = OMNI_R(0.0);
            clamped = 1;
        }
        total += normal[i];
    }
    if (clamped && total > OMNI_R(0.0))
        for (int i = 0; i < n; i++)
            normal[i] = OMNI_MUL(normal[i], OMNI_DIV(weight, total));
}

/* atan(x) from a0 = atan(x0) for x0 near x: a0 + atan(z) with
 * z = (x - x0) / (1 + x x0), by its series to z^11 for |z| < 0.05
 * (truncation below 1e-17); libm's atan otherwise. */
static omni_real atan_near(omni_real x, omni_real x0, omni_real a0)
{
    const omni_real p = OMNI_R(1.0) + OMNI_MUL(x, x0);
    if (p > OMNI_R(0.5)) {
        const omni_real z = OMNI_DIV(x - x0, p);
        if (omni_fabs(z) < OMNI_R(0.05)) {
            const omni_real z2 = OMNI_MUL(z, z);
            const omni_real tail =
                OMNI_R(1.0 / 5.0) -
                OMNI_MUL(z2, OMNI_R(1.0 / 7.0) - OMNI_MUL(z2, OMNI_R(1.0 / 9.0) - OMNI_MUL(z2, OMNI_R(1.0 / 11.0))));
            return a0 + (z - OMNI_MUL(OMNI_MUL(z, z2), OMNI_R(1.0 / 3.0) - OMNI_MUL(z2, tail)));
        }
    }
    return omni_atan(x);
}

OMNI_KERNEL void rhs_kernel(const omni_model *restrict m, const omni_real *restrict y, omni_real cos_h, omni_real sin_h,
                            const omni_real *restrict u, const omni_inputs *restrict in, omni_real *restrict dy,
                            omni_eval *restrict aux, const omni_eval *restrict anchor, omni_shape shape)
{
    const omni_params *p = &m->p;
    const int n = shape.n, inductive = shape.inductive, atan_curve = shape.atan_curve;
    const omni_real v[3] = {y[Y_VEL], y[Y_VEL + 1], y[Y_VEL + 2]};
    const omni_real R = p->resistance, c_roll = p->roller_damping, k = p->friction_k;
    unsigned flags = 0u;

    /* Slip and friction coefficient; the loads may depend on them. */
    omni_real Q[3] = {in->force[0], in->force[1], in->torque}, p_slip = OMNI_R(0.0);
    for (int i = 0; i < n; i++) {
        const omni_wheel_derived *d = &m->wd[i];
        const omni_real s = OMNI_MUL(d->dir[0], v[0]) + OMNI_MUL(d->dir[1], v[1]) + OMNI_MUL(d->dir[2], v[2]) -
                            OMNI_MUL(p->wheel[i].radius, y[Y_WHEEL + i]);
        omni_real mu, dmu;
        if (atan_curve) { /* the default curve, inline */
            const omni_real ks = OMNI_MUL(k, s);
            const omni_real angle = anchor != NULL ? atan_near(ks, OMNI_MUL(k, anchor->slip[i]), anchor->curve_angle[i])
                                                   : omni_atan(ks);
            aux->curve_angle[i] = angle;
            mu = OMNI_MUL(d->fric_c, angle);
            dmu = OMNI_DIV(OMNI_MUL(d->fric_c, k), OMNI_R(1.0) + OMNI_MUL(ks, ks));
        } else {
            mu = omni_friction(m, p->wheel[i].mu_max, s, &dmu);
        }
        aux->slip[i] = s;
        aux->mu[i] = mu;
        aux->dmu[i] = dmu;
        if (omni_fabs(mu) >= d->slipping_mu && d->slipping_mu > OMNI_R(0.0))
            flags |= OMNI_FLAG_SLIPPING;
        const omni_real v_r = OMNI_MUL(d->roll[0], v[0]) + OMNI_MUL(d->roll[1], v[1]), roller = OMNI_MUL(-c_roll, v_r);
        aux->roller[i] = roller;
        Q[0] += OMNI_MUL(roller, d->roll[0]);
        Q[1] += OMNI_MUL(roller, d->roll[1]);
        p_slip -= OMNI_MUL(roller, v_r);
    }
    if (p->load_mode == OMNI_LOAD_DYNAMIC)
        dynamic_loads(m, aux->mu, Q[0], Q[1], aux->normal);
    else
        for (int i = 0; i < n; i++)
            aux->normal[i] = m->load_static[i];

    omni_real p_elec = OMNI_R(0.0), p_copper = OMNI_R(0.0), p_gear = OMNI_R(0.0), p_bearing = OMNI_R(0.0);
    const omni_real emf_k = m->emf_per_wheel;
    for (int i = 0; i < n; i++) {
        const omni_wheel_derived *d = &m->wd[i];
        const omni_real F = OMNI_MUL(-aux->mu[i], aux->normal[i]);
        aux->force[i] = F;
        Q[0] += OMNI_MUL(F, d->dir[0]);
        Q[1] += OMNI_MUL(F, d->dir[1]);
        Q[2] += OMNI_MUL(F, d->dir[2]);
        p_slip -= OMNI_MUL(F, aux->slip[i]);

        /* The driver: supply limit, then current limit by lowering U. */
        const omni_real wheel = y[Y_WHEEL + i], emf = OMNI_MUL(emf_k, wheel);
        omni_real U = omni_clamp(u[i], -p->supply, p->supply), du_dw = OMNI_R(0.0), I;
        if (!in->enabled) {
            U = emf; /* open terminals */
            I = inductive ? y[Y_CURRENT(n) + i] : OMNI_R(0.0);
            du_dw = emf_k;
        } else {
            if (p->current_limit > OMNI_R(0.0)) {
                omni_real lo = emf - OMNI_MUL(R, p->current_limit), hi = emf + OMNI_MUL(R, p->current_limit);
                if (U < lo || U > hi) {
                    U = U < lo ? lo : hi;
                    du_dw = emf_k;
                    flags |= OMNI_FLAG_CURRENT_LIMITED;
                }
                if (U > p->supply || U < -p->supply) {
                    U = omni_clamp(U, -p->supply, p->supply);
                    du_dw = OMNI_R(0.0);
                }
            }
            I = inductive ? y[Y_CURRENT(n) + i] : OMNI_MUL(U - emf, m->inv_resistance);
        }
        aux->voltage[i] = U;
        aux->current[i] = I;
        aux->du_dw[i] = du_dw;

        dy[Y_WHEEL + i] = OMNI_MUL(d->dw_di, I) - OMNI_MUL(d->dw_df, F) - OMNI_MUL(d->dw_dw, wheel);
        if (inductive)
            dy[Y_CURRENT(n) + i] = OMNI_MUL((in->enabled ? U - emf : OMNI_R(0.0)) - OMNI_MUL(R, I), m->inv_inductance);
        else
            dy[Y_CURRENT(n) + i] = OMNI_R(0.0);
        dy[Y_ANGLE(n) + i] = OMNI_MUL(p->gear_ratio, wheel);

        p_elec += OMNI_MUL(U, I);
        p_copper += OMNI_MUL(OMNI_MUL(R, I), I);
        p_gear += OMNI_MUL(OMNI_MUL(m->gear_loss_per_amp_speed, I), wheel);
        p_bearing += OMNI_MUL(OMNI_MUL(p->wheel[i].damping, wheel), wheel);
    }

    aux->accel[0] = OMNI_MUL(Q[0], m->inv_mass);
    aux->accel[1] = OMNI_MUL(Q[1], m->inv_mass);
    aux->accel[2] = OMNI_MUL(Q[2], m->inv_inertia);
    dy[Y_POSE] = OMNI_MUL(v[0], cos_h) - OMNI_MUL(v[1], sin_h);
    dy[Y_POSE + 1] = OMNI_MUL(v[0], sin_h) + OMNI_MUL(v[1], cos_h);
    dy[Y_POSE + 2] = v[2];
    dy[Y_VEL] = aux->accel[0] + OMNI_MUL(v[2], v[1]);
    dy[Y_VEL + 1] = aux->accel[1] - OMNI_MUL(v[2], v[0]);
    dy[Y_VEL + 2] = aux->accel[2];

    omni_real *e = &dy[Y_ENERGY(n)];
    e[0] = p_elec;
    e[1] = p_copper;
    e[2] = p_gear;
    e[3] = p_bearing;
    e[4] = p_slip;
    e[5] = OMNI_MUL(in->force[0], v[0]) + OMNI_MUL(in->force[1], v[1]) + OMNI_MUL(in->torque, v[2]);
    aux->power = p_elec;
    aux->flags = flags;

}


#endif

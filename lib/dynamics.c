/* The continuous dynamics: slip, traction, loads, drive train, rigid body. */
#include <omnisim/model.h>

#include "internal.h"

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
    const omni_real mh = p->mass * p->cog_height;
    /* m a = sum_i c_i N_i + rest, N = N0 + mh (T_x a_x + T_y a_y); c_i the force per unit load. */
    omni_real a00 = p->mass, a01 = OMNI_R(0.0), a10 = OMNI_R(0.0), a11 = p->mass;
    omni_real b0 = rest_x, b1 = rest_y;
    for (int i = 0; i < n; i++) {
        omni_real cx = mu[i] * m->sin_a[i];  /* -mu (-sin) */
        omni_real cy = -mu[i] * m->cos_a[i]; /* -mu cos */
        a00 -= cx * mh * m->load_transfer[0][i];
        a01 -= cx * mh * m->load_transfer[1][i];
        a10 -= cy * mh * m->load_transfer[0][i];
        a11 -= cy * mh * m->load_transfer[1][i];
        b0 += cx * m->load_static[i];
        b1 += cy * m->load_static[i];
    }
    omni_real det = a00 * a11 - a01 * a10;
    omni_real ax = OMNI_R(0.0), ay = OMNI_R(0.0);
    if (omni_fabs(det) > OMNI_R(1e-9) * p->mass * p->mass) {
        ax = (b0 * a11 - a01 * b1) / det;
        ay = (a00 * b1 - a10 * b0) / det;
    }
    omni_real weight = p->mass * p->gravity, total = OMNI_R(0.0);
    int clamped = 0;
    for (int i = 0; i < n; i++) {
        normal[i] = m->load_static[i] + mh * (m->load_transfer[0][i] * ax + m->load_transfer[1][i] * ay);
        if (normal[i] < OMNI_R(0.0)) {
            normal[i] = OMNI_R(0.0);
            clamped = 1;
        }
        total += normal[i];
    }
    if (clamped && total > OMNI_R(0.0))
        for (int i = 0; i < n; i++)
            normal[i] *= weight / total;
}

void omni_rhs(const omni_model *restrict m, const omni_real *restrict y, const omni_real *restrict u,
              const omni_inputs *restrict in, omni_real *restrict dy, omni_eval *restrict aux,
              omni_jacobian *restrict jac)
{
    const omni_params *p = &m->p;
    const int n = m->n;
    const int inductive = p->inductance > OMNI_R(0.0);
    const int atan_curve = p->friction_model == OMNI_FRICTION_ATAN;
    const omni_real vx = y[Y_VEL], vy = y[Y_VEL + 1], om = y[Y_VEL + 2];
    const omni_real R = p->resistance, inv_R = OMNI_R(1.0) / R, c_roll = p->roller_damping;
    const omni_real k = p->friction_k, atan_scale = OMNI_R(2.0) / OMNI_PI;
    unsigned flags = 0u;

    /* Slip and friction coefficient; the loads may depend on them. */
    omni_real fx = in->force[0], fy = in->force[1], tz = in->torque, p_slip = OMNI_R(0.0);
    for (int i = 0; i < n; i++) {
        const omni_wheel_params *w = &p->wheel[i];
        const omni_real s = -m->sin_a[i] * vx + m->cos_a[i] * vy + w->distance * om - w->radius * y[Y_WHEEL + i];
        omni_real mu, dmu;
        if (atan_curve) { /* the default curve, inline */
            const omni_real ks = k * s, c = w->mu_max * atan_scale;
            mu = c * omni_atan(ks);
            dmu = c * k / (OMNI_R(1.0) + ks * ks);
        } else {
            mu = omni_friction(m, w->mu_max, s, &dmu);
        }
        aux->slip[i] = s;
        aux->mu[i] = mu;
        aux->dmu[i] = dmu;
        if (omni_fabs(mu) >= OMNI_R(0.9) * w->mu_max && w->mu_max > OMNI_R(0.0))
            flags |= OMNI_FLAG_SLIPPING;
        const omni_real v_r = m->cos_a[i] * vx + m->sin_a[i] * vy, roller = -c_roll * v_r;
        aux->roller[i] = roller;
        fx += roller * m->cos_a[i];
        fy += roller * m->sin_a[i];
        p_slip -= roller * v_r;
    }
    if (p->load_mode == OMNI_LOAD_DYNAMIC)
        dynamic_loads(m, aux->mu, fx, fy, aux->normal);
    else
        for (int i = 0; i < n; i++)
            aux->normal[i] = m->load_static[i];

    omni_real p_elec = OMNI_R(0.0), p_copper = OMNI_R(0.0), p_gear = OMNI_R(0.0), p_bearing = OMNI_R(0.0);
    const omni_real emf_k = m->emf_per_wheel;
    for (int i = 0; i < n; i++) {
        const omni_wheel_params *w = &p->wheel[i];
        const omni_real F = -aux->mu[i] * aux->normal[i];
        aux->force[i] = F;
        fx -= F * m->sin_a[i];
        fy += F * m->cos_a[i];
        tz += w->distance * F;
        p_slip -= F * aux->slip[i];

        /* The driver: supply limit, then current limit by lowering U. */
        const omni_real wheel = y[Y_WHEEL + i], emf = emf_k * wheel;
        omni_real U = omni_clamp(u[i], -p->supply, p->supply), du_dw = OMNI_R(0.0), I;
        if (!in->enabled) {
            U = emf; /* open terminals */
            I = inductive ? y[Y_CURRENT(n) + i] : OMNI_R(0.0);
            du_dw = emf_k;
        } else {
            if (p->current_limit > OMNI_R(0.0)) {
                omni_real lo = emf - R * p->current_limit, hi = emf + R * p->current_limit;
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
            I = inductive ? y[Y_CURRENT(n) + i] : (U - emf) * inv_R;
        }
        aux->voltage[i] = U;
        aux->current[i] = I;
        aux->du_dw[i] = du_dw;

        const omni_real tau_m = p->kt * I, w_m = p->gear_ratio * wheel;
        dy[Y_WHEEL + i] = (m->torque_per_amp * I - w->radius * F - w->damping * wheel) * m->inv_j[i];
        if (inductive)
            dy[Y_CURRENT(n) + i] = in->enabled ? (U - emf - R * I) / p->inductance : -R * I / p->inductance;
        else
            dy[Y_CURRENT(n) + i] = OMNI_R(0.0);
        dy[Y_ANGLE(n) + i] = w_m;

        p_elec += U * I;
        p_copper += R * I * I;
        p_gear += (OMNI_R(1.0) - p->gear_efficiency) * tau_m * w_m;
        p_bearing += w->damping * wheel * wheel;
    }

    const omni_real heading = y[Y_POSE + 2];
    const omni_real ch = omni_cos(heading), sh = omni_sin(heading);
    aux->accel[0] = fx * m->inv_mass;
    aux->accel[1] = fy * m->inv_mass;
    aux->accel[2] = tz * m->inv_inertia;
    dy[Y_POSE] = vx * ch - vy * sh;
    dy[Y_POSE + 1] = vx * sh + vy * ch;
    dy[Y_POSE + 2] = om;
    dy[Y_VEL] = aux->accel[0] + om * vy;
    dy[Y_VEL + 1] = aux->accel[1] - om * vx;
    dy[Y_VEL + 2] = aux->accel[2];

    omni_real *e = &dy[Y_ENERGY(n)];
    e[0] = p_elec;
    e[1] = p_copper;
    e[2] = p_gear;
    e[3] = p_bearing;
    e[4] = p_slip;
    e[5] = in->force[0] * vx + in->force[1] * vy + in->torque * om;
    aux->power = p_elec;
    aux->flags = flags;

    if (jac == NULL)
        return;

    /* Jacobian of the velocity block z = (vx, vy, omega, w_1..n[, I_1..n]),
     * loads frozen (a W-method keeps its order with an inexact Jacobian). */
    const omni_real inv_m = m->inv_mass, G = p->gear_ratio;
    const omni_real scale[3] = {inv_m, inv_m, m->inv_inertia};
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++)
            jac->body[a][b] = OMNI_R(0.0);
    for (int i = 0; i < n; i++) {
        const omni_wheel_params *w = &p->wheel[i];
        const omni_real e_t[3] = {-m->sin_a[i], m->cos_a[i], w->distance};
        const omni_real D = -aux->dmu[i] * aux->normal[i]; /* dF/ds <= 0 */
        /* Body rows: d(Q_body)/dv = D e_t e_t^T - c g g^T; d/dw_i = -r D e_t. */
        for (int a = 0; a < 3; a++) {
            for (int b = 0; b < 3; b++)
                jac->body[a][b] += D * e_t[a] * e_t[b] * scale[a];
            jac->body_wheel[a][i] = -w->radius * D * e_t[a] * scale[a];
        }
        /* Wheel row: J dw/dt = eta G kt I - r F - b w. */
        const omni_real inv_j = m->inv_j[i];
        for (int b = 0; b < 3; b++)
            jac->wheel_body[i][b] = -w->radius * D * e_t[b] * inv_j;
        const omni_real dtorque = p->gear_efficiency * G * p->kt;
        const omni_real dU = in->enabled ? aux->du_dw[i] - p->ke * G : OMNI_R(0.0);
        const omni_real ww = (w->radius * w->radius * D - w->damping) * inv_j;
        if (inductive) {
            jac->ww[i] = ww;
            jac->wi[i] = dtorque * inv_j;
            jac->iw[i] = dU / p->inductance;
            jac->ii[i] = -R / p->inductance;
        } else {
            jac->ww[i] = ww + dtorque * dU / R * inv_j;
            jac->wi[i] = jac->iw[i] = jac->ii[i] = OMNI_R(0.0);
        }
    }
    /* The rollers, and the rotating frame's terms: dvx/dt += omega vy, dvy/dt -= omega vx. */
    for (int i = 0; i < n; i++) {
        const omni_real g_r[2] = {m->cos_a[i], m->sin_a[i]};
        for (int a = 0; a < 2; a++)
            for (int b = 0; b < 2; b++)
                jac->body[a][b] -= c_roll * g_r[a] * g_r[b] * inv_m;
    }
    jac->body[0][1] += om;
    jac->body[0][2] += vy;
    jac->body[1][0] -= om;
    jac->body[1][2] -= vx;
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

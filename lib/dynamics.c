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

void omni_rhs(const omni_model *m, const omni_real *y, const omni_real *u, const omni_inputs *in,
              omni_real *dy, omni_eval *aux, omni_real *jac)
{
    const omni_params *p = &m->p;
    const int n = m->n;
    const int inductive = p->inductance > OMNI_R(0.0);
    const omni_real vx = y[Y_VEL], vy = y[Y_VEL + 1], om = y[Y_VEL + 2];
    const omni_real G = p->gear_ratio, R = p->resistance;
    const omni_real c_roll = p->roller_damping;
    unsigned flags = 0u;

    /* Slip and friction coefficient; the loads may depend on them. */
    for (int i = 0; i < n; i++) {
        omni_real vt = -m->sin_a[i] * vx + m->cos_a[i] * vy + p->wheel[i].distance * om;
        aux->slip[i] = vt - p->wheel[i].radius * y[Y_WHEEL + i];
        aux->mu[i] = omni_friction(m, p->wheel[i].mu_max, aux->slip[i], &aux->dmu[i]);
        aux->roller[i] = -c_roll * (m->cos_a[i] * vx + m->sin_a[i] * vy);
        if (omni_fabs(aux->mu[i]) >= OMNI_R(0.9) * p->wheel[i].mu_max && p->wheel[i].mu_max > OMNI_R(0.0))
            flags |= OMNI_FLAG_SLIPPING;
    }

    omni_real rest_x = in->force[0], rest_y = in->force[1];
    for (int i = 0; i < n; i++) {
        rest_x += aux->roller[i] * m->cos_a[i];
        rest_y += aux->roller[i] * m->sin_a[i];
    }
    if (p->load_mode == OMNI_LOAD_DYNAMIC)
        dynamic_loads(m, aux->mu, rest_x, rest_y, aux->normal);
    else
        for (int i = 0; i < n; i++)
            aux->normal[i] = m->load_static[i];

    omni_real fx = rest_x, fy = rest_y, tz = in->torque;
    omni_real p_elec = OMNI_R(0.0), p_copper = OMNI_R(0.0), p_gear = OMNI_R(0.0);
    omni_real p_bearing = OMNI_R(0.0), p_slip = OMNI_R(0.0);
    for (int i = 0; i < n; i++) {
        const omni_wheel_params *w = &p->wheel[i];
        omni_real F = -aux->mu[i] * aux->normal[i];
        aux->force[i] = F;
        fx += -F * m->sin_a[i];
        fy += F * m->cos_a[i];
        tz += w->distance * F;

        /* The driver: supply limit, then current limit by lowering U. */
        omni_real wheel = y[Y_WHEEL + i];
        omni_real emf = p->ke * G * wheel;
        omni_real U = omni_clamp(u[i], -p->supply, p->supply), du_dw = OMNI_R(0.0), I;
        if (!in->enabled) {
            U = emf; /* open terminals */
            I = inductive ? y[Y_CURRENT(n) + i] : OMNI_R(0.0);
            du_dw = p->ke * G;
        } else {
            if (p->current_limit > OMNI_R(0.0)) {
                omni_real lo = emf - R * p->current_limit, hi = emf + R * p->current_limit;
                if (U < lo || U > hi) {
                    U = U < lo ? lo : hi;
                    du_dw = p->ke * G;
                    flags |= OMNI_FLAG_CURRENT_LIMITED;
                }
                if (U > p->supply || U < -p->supply) {
                    U = omni_clamp(U, -p->supply, p->supply);
                    du_dw = OMNI_R(0.0);
                }
            }
            I = inductive ? y[Y_CURRENT(n) + i] : (U - emf) / R;
        }
        aux->voltage[i] = U;
        aux->current[i] = I;
        aux->du_dw[i] = du_dw;

        omni_real tau_m = p->kt * I, w_m = G * wheel;
        dy[Y_WHEEL + i] = (p->gear_efficiency * G * tau_m - w->radius * F - w->damping * wheel) / m->j_eff[i];
        if (inductive)
            dy[Y_CURRENT(n) + i] = in->enabled ? (U - emf - R * I) / p->inductance : -R * I / p->inductance;
        else
            dy[Y_CURRENT(n) + i] = OMNI_R(0.0);
        dy[Y_ANGLE(n) + i] = w_m;

        p_elec += U * I;
        p_copper += R * I * I;
        p_gear += (OMNI_R(1.0) - p->gear_efficiency) * tau_m * w_m;
        p_bearing += w->damping * wheel * wheel;
        p_slip += -F * aux->slip[i] - aux->roller[i] * (m->cos_a[i] * vx + m->sin_a[i] * vy);
    }

    const omni_real heading = y[Y_POSE + 2];
    const omni_real ch = omni_cos(heading), sh = omni_sin(heading);
    aux->accel[0] = fx / p->mass;
    aux->accel[1] = fy / p->mass;
    aux->accel[2] = tz / p->inertia;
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
    const int d = omni_block_size(m);
    for (int k = 0; k < d * d; k++)
        jac[k] = OMNI_R(0.0);
    const omni_real inv_m = OMNI_R(1.0) / p->mass, inv_I = OMNI_R(1.0) / p->inertia;
    for (int i = 0; i < n; i++) {
        const omni_wheel_params *w = &p->wheel[i];
        omni_real e_t[3] = {-m->sin_a[i], m->cos_a[i], w->distance};
        omni_real g_r[2] = {m->cos_a[i], m->sin_a[i]};
        /* dF/ds by the chord mu(s)/s, not the tangent: at or above the knee the
         * tangent is flat and a step would cross the steep grip region and
         * overshoot to the other side; the chord keeps F(s) -> 0 as s -> 0
         * implicit. Any W keeps ROS2 second order. */
        omni_real s_i = aux->slip[i];
        omni_real chord = omni_fabs(s_i) > OMNI_R(1e-9) ? aux->mu[i] / s_i : aux->dmu[i];
        omni_real D = -(chord > aux->dmu[i] ? chord : aux->dmu[i]) * aux->normal[i]; /* <= 0 */
        omni_real scale[3] = {inv_m, inv_m, inv_I};
        /* Body rows: d(Q_body)/dv = D e_t e_t^T - c g g^T; d/dw_i = -r D e_t. */
        for (int a = 0; a < 3; a++) {
            for (int b = 0; b < 3; b++) {
                omni_real v = D * e_t[a] * e_t[b];
                if (a < 2 && b < 2)
                    v -= c_roll * g_r[a] * g_r[b];
                jac[a * d + b] += v * scale[a];
            }
            jac[a * d + 3 + i] += -w->radius * D * e_t[a] * scale[a];
        }
        /* Wheel row: J dw/dt = eta G kt I - r F - b w. */
        omni_real inv_j = OMNI_R(1.0) / m->j_eff[i];
        int row = (3 + i) * d;
        for (int b = 0; b < 3; b++)
            jac[row + b] = -w->radius * D * e_t[b] * inv_j;
        omni_real dtorque = p->gear_efficiency * G * p->kt;
        omni_real dI_dw = in->enabled ? (aux->du_dw[i] - p->ke * G) / R : OMNI_R(0.0);
        if (inductive) {
            jac[row + 3 + i] = (w->radius * w->radius * D - w->damping) * inv_j;
            jac[row + 3 + n + i] = dtorque * inv_j;
            int irow = (3 + n + i) * d;
            jac[irow + 3 + i] = in->enabled ? (aux->du_dw[i] - p->ke * G) / p->inductance : OMNI_R(0.0);
            jac[irow + 3 + n + i] = -R / p->inductance;
        } else {
            jac[row + 3 + i] = (w->radius * w->radius * D - w->damping + dtorque * dI_dw) * inv_j;
        }
    }
    /* The rotating frame's terms: dvx/dt += omega vy, dvy/dt -= omega vx. */
    jac[0 * d + 1] += om;
    jac[0 * d + 2] += vy;
    jac[1 * d + 0] -= om;
    jac[1 * d + 2] -= vx;
}

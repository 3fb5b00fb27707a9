/* SPDX-License-Identifier: MIT */
/* The continuous model, dy/dt = f(y) for the state vector y of
 * state_vector.h, stage by stage; each stage is named after the section of
 * docs/model.md that states its equations:
 *
 *   contact_friction  "Contact and friction": slip, friction curve (the
 *                     curves and the slip formula themselves: contact.h),
 *                     roller force
 *   wheel_loads       "Wheel loads": given or cog (static loads, derived
 *                     once by model.c's static_loads), or dynamic (with the
 *                     load transfer of dynamic_loads)
 *   traction_force    "Contact and friction": F_i = -mu(s_i) N_i, on the body
 *   drive_train       "Drive train": driver modes and limits, armature,
 *                     gearbox, the wheel's J dw/dt
 *   rigid_body        "Rigid body": accelerations in the rotating frame L,
 *                     pose rates in W
 *   energy_rates      "Energy" (validation case 8): the powers integrated
 *                     into omni_energy
 *
 * rhs_kernel chains them. It is an inline kernel over a model shape, so
 * that the integrator (integrate.c) instantiates it for the common robot
 * with the shape's numbers as constants (loops unrolled, branches gone)
 * besides the general one, which dynamics.c exports as omni_rhs_rotated.
 * Its Jacobian is in jacobian.c. */
#ifndef OMNISIM_LIB_DYNAMICS_H
#define OMNISIM_LIB_DYNAMICS_H

#include "contact.h"
#include "rhs.h"

/* The powers of the energy balance, summed over the wheels (W). */
typedef struct {
    omni_real electrical; /* sum U I */
    omni_real copper;     /* sum R I^2 */
    omni_real gear;       /* sum (1 - eta) tau_m w_m */
    omni_real bearing;    /* sum b w^2 */
    omni_real slip;       /* sum -F s, and the rollers' losses */
} power_sums;

/* The wheel loads without load transfer: the static ones plus the share of
 * the inputs' extra load (omni_inputs.load), the robot's own weight plus
 * that load's into *weight. A wheel the extra load would lift carries 0. */
static void base_loads(const omni_model *m, const omni_inputs *in, omni_real *normal, omni_real *weight, int n)
{
    const omni_real *load = in->load;
    *weight = OMNI_MUL(m->p.mass, m->p.gravity);
    if (!has_extra_load(in)) {
        for (int i = 0; i < n; i++)
            normal[i] = m->load_static[i];
        return;
    }
    *weight += load[0];
    for (int i = 0; i < n; i++)
        normal[i] = extra_loaded(m, in, i);
}

/* Wheel loads in load mode "dynamic" ("Wheel loads"): the loads depend on
 * the body's acceleration and the acceleration on the loads' traction, a
 * linear 2x2 problem once the friction coefficients are known. Solved
 * exactly; then a wheel that would pull the floor is clamped to 0 and the
 * others scaled so that they still carry the weight. */
static void dynamic_loads(const omni_model *m, const omni_inputs *in, const omni_real *mu, omni_real rest_x,
                          omni_real rest_y, omni_real *normal)
{
    const omni_params *p = &m->p;
    const int n = m->n;
    const omni_real mh = OMNI_MUL(p->mass, p->cog_height);
    omni_real base[OMNI_MAX_WHEELS], weight;
    base_loads(m, in, base, &weight, n);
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
        b0 += OMNI_MUL(cx, base[i]);
        b1 += OMNI_MUL(cy, base[i]);
    }
    omni_real det = OMNI_MUL(a00, a11) - OMNI_MUL(a01, a10);
    omni_real ax = OMNI_R(0.0), ay = OMNI_R(0.0);
    if (omni_fabs(det) > OMNI_MUL(OMNI_MUL(OMNI_R(1e-9), p->mass), p->mass)) {
        ax = OMNI_DIV(OMNI_MUL(b0, a11) - OMNI_MUL(a01, b1), det);
        ay = OMNI_DIV(OMNI_MUL(a00, b1) - OMNI_MUL(a10, b0), det);
    }
    omni_real total = OMNI_R(0.0);
    int clamped = 0;
    for (int i = 0; i < n; i++) {
        normal[i] = base[i] +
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
 * z = (x - x0) / (1 + x x0), by its series (atan_series) for |z| below
 * ATAN_SERIES_LIMIT; omni_atan otherwise. */
static omni_real atan_near(omni_real x, omni_real x0, omni_real a0)
{
    const omni_real p = OMNI_R(1.0) + OMNI_MUL(x, x0);
    if (p > OMNI_R(0.5)) {
        const omni_real z = OMNI_DIV(x - x0, p);
        if (omni_fabs(z) < ATAN_SERIES_LIMIT)
            return a0 + atan_series(z);
    }
    return omni_atan(x);
}

/* Contact and friction, wheel i at body velocity
 * v and the wheel speed in y: the slip, the friction coefficient and its
 * slope, and the roller force -c_roll v_r along e_r, which is added to the
 * body force Q and to the slip power. The atan curve (slope factor k) is
 * evaluated here, from the anchor's angle when there is one; the other
 * curves through omni_friction (one copy of them, out of line). Sets
 * OMNI_FLAG_SLIPPING in *flags when |mu| is near mu_max. (k and c_roll from
 * the caller, read once per evaluation.) */
OMNI_KERNEL void contact_friction(const omni_model *restrict m, int i, const omni_real v[3],
                                  const omni_real *restrict y, const omni_eval *restrict anchor, int atan_curve, omni_eval *restrict aux,
                                  omni_real k, omni_real c_roll, omni_real Q[3], omni_real *p_slip,
                                  unsigned *flags)
{
    const omni_params *p = &m->p;
    const omni_wheel_derived *d = &m->wd[i];
    const omni_real s = slip_velocity(m, i, v, y[Y_WHEEL + i]);
    omni_real mu, dmu;
    if (atan_curve) {
        const omni_real ks = OMNI_MUL(k, s);
        const omni_real angle =
            anchor != NULL ? atan_near(ks, OMNI_MUL(k, anchor->slip[i]), anchor->curve_angle[i]) : omni_atan(ks);
        aux->curve_angle[i] = angle;
        mu = friction_atan(d->fric_c, k, ks, angle, &dmu);
    } else {
        mu = omni_friction(m, p->wheel[i].mu_max, s, &dmu);
    }
    aux->slip[i] = s;
    aux->mu[i] = mu;
    aux->dmu[i] = dmu;
    if (omni_fabs(mu) >= d->slipping_mu && d->slipping_mu > OMNI_R(0.0))
        *flags |= OMNI_FLAG_SLIPPING;
    const omni_real v_r = OMNI_MUL(d->roll[0], v[0]) + OMNI_MUL(d->roll[1], v[1]);
    const omni_real roller = OMNI_MUL(-c_roll, v_r);
    aux->roller[i] = roller;
    Q[0] += OMNI_MUL(roller, d->roll[0]);
    Q[1] += OMNI_MUL(roller, d->roll[1]);
    *p_slip -= OMNI_MUL(roller, v_r);
}

/* Wheel loads ("Wheel loads"): the static ones of load modes given and
 * cog as the model's set-up derived them, with the inputs' extra load, or
 * in mode dynamic those with the load transfer of the acceleration that the
 * force Q (all but traction) and the traction at the friction coefficients
 * aux->mu give. */
OMNI_KERNEL void wheel_loads(const omni_model *restrict m, const omni_inputs *restrict in, const omni_real Q[3],
                             omni_eval *restrict aux, int n)
{
    if (m->p.load_mode == OMNI_LOAD_DYNAMIC) {
        dynamic_loads(m, in, aux->mu, Q[0], Q[1], aux->normal);
    } else {
        omni_real weight;
        base_loads(m, in, aux->normal, &weight, n);
    }
}

/* Traction ("Contact and friction"), wheel i: F = -mu N along the wheel, added to the
 * body force Q and to the slip power -F s. Returns F. */
OMNI_KERNEL omni_real traction_force(const omni_model *restrict m, int i, omni_eval *restrict aux, omni_real Q[3],
                                     omni_real *p_slip)
{
    const omni_wheel_derived *d = &m->wd[i];
    const omni_real F = OMNI_MUL(-aux->mu[i], aux->normal[i]);
    aux->force[i] = F;
    Q[0] += OMNI_MUL(F, d->dir[0]);
    Q[1] += OMNI_MUL(F, d->dir[1]);
    Q[2] += OMNI_MUL(F, d->dir[2]);
    *p_slip -= OMNI_MUL(F, aux->slip[i]);
    return F;
}

/* Drive train, wheel i with held voltage u[i] and
 * traction F, its driver in the wheel's effective mode (omni_drive_of).
 * Speed mode: the held voltage, then the supply limit, then the current
 * limit, which lowers U. Off: the terminals are open and U is the back-EMF.
 * Current mode: an ideal current loop, U = k_e G w + R_a I_set with I_set
 * clamped to the current limit, then to the supply. The armature: with
 * inductance the current is a state, L_a dI/dt = U - k_e G w - R_a I (open
 * terminals: the left-hand side's U - k_e G w is 0); without, it follows U,
 * I = (U - k_e G w) / R_a, which in current mode is I_set itself while the
 * supply allows it. The gearbox and the wheel: J dw/dt = eta G k_t I - r F
 * - b w; the motor shaft turns at G w. Then the wheel's powers. (R = R_a and
 * emf_k = k_e G from the caller, read once per evaluation.) */
OMNI_KERNEL void drive_train(const omni_model *restrict m, int i, const omni_real *restrict y,
                             const omni_real *restrict u, const omni_inputs *restrict in, omni_real F, omni_real R,
                             omni_real emf_k, omni_shape shape, omni_eval *restrict aux, omni_real *restrict dy,
                             power_sums *pw, unsigned *flags)
{
    const omni_params *p = &m->p;
    const omni_wheel_derived *d = &m->wd[i];
    const int n = shape.n, mode = omni_drive_of(in, i);
    const omni_real wheel = y[Y_WHEEL + i], emf = OMNI_MUL(emf_k, wheel);
    /* over_emf: U - k_e G w, what drives the armature current */
    omni_real U, over_emf, du_dw = OMNI_R(0.0), I;
    if (mode == OMNI_DRIVE_OFF) {
        U = emf; /* open terminals */
        over_emf = OMNI_R(0.0);
        I = shape.inductive ? y[Y_CURRENT(n) + i] : OMNI_R(0.0);
        du_dw = emf_k;
    } else if (mode == OMNI_DRIVE_CURRENT) {
        omni_real I_set = in->current_set[i];
        if (p->current_limit > OMNI_R(0.0) && (I_set > p->current_limit || I_set < -p->current_limit)) {
            I_set = omni_clamp(I_set, -p->current_limit, p->current_limit);
            *flags |= OMNI_FLAG_CURRENT_LIMITED;
        }
        over_emf = OMNI_MUL(R, I_set);
        U = emf + over_emf;
        du_dw = emf_k;
        int saturated = U > p->supply || U < -p->supply;
        if (saturated) {
            U = omni_clamp(U, -p->supply, p->supply);
            over_emf = U - emf;
            du_dw = OMNI_R(0.0);
            *flags |= OMNI_FLAG_SATURATED;
        }
        I = shape.inductive ? y[Y_CURRENT(n) + i] : (saturated ? OMNI_MUL(over_emf, m->inv_resistance) : I_set);
    } else {
        U = omni_clamp(u[i], -p->supply, p->supply);
        if (p->current_limit > OMNI_R(0.0)) {
            omni_real lo = emf - OMNI_MUL(R, p->current_limit), hi = emf + OMNI_MUL(R, p->current_limit);
            if (U < lo || U > hi) {
                U = U < lo ? lo : hi;
                du_dw = emf_k;
                *flags |= OMNI_FLAG_CURRENT_LIMITED;
            }
            if (U > p->supply || U < -p->supply) {
                U = omni_clamp(U, -p->supply, p->supply);
                du_dw = OMNI_R(0.0);
            }
        }
        over_emf = U - emf;
        I = shape.inductive ? y[Y_CURRENT(n) + i] : OMNI_MUL(over_emf, m->inv_resistance);
    }
    aux->voltage[i] = U;
    aux->current[i] = I;
    aux->du_dw[i] = du_dw; /* d U / d w of the driver's mode and the limit that acts */

    dy[Y_WHEEL + i] = OMNI_MUL(d->dw_di, I) - OMNI_MUL(d->dw_df, F) - OMNI_MUL(d->dw_dw, wheel);
    if (shape.inductive)
        dy[Y_CURRENT(n) + i] = OMNI_MUL(over_emf - OMNI_MUL(R, I), m->inv_inductance);
    else
        dy[Y_CURRENT(n) + i] = OMNI_R(0.0);
    dy[Y_ANGLE(n) + i] = OMNI_MUL(p->gear_ratio, wheel);

    pw->electrical += OMNI_MUL(U, I);
    pw->copper += OMNI_MUL(OMNI_MUL(R, I), I);
    pw->gear += OMNI_MUL(OMNI_MUL(m->gear_loss_per_amp_speed, I), wheel);
    pw->bearing += OMNI_MUL(OMNI_MUL(p->wheel[i].damping, wheel), wheel);
}

/* Rigid body ("Rigid body"): the accelerations Q / m, Q / I, the velocity
 * rates in the rotating frame L (with the omega x v terms), and the pose
 * rates in W from the heading's cos_h and sin_h. */
OMNI_KERNEL void rigid_body(const omni_model *restrict m, const omni_real v[3], omni_real cos_h, omni_real sin_h,
                            const omni_real Q[3], omni_eval *restrict aux, omni_real *restrict dy)
{
    aux->accel[0] = OMNI_MUL(Q[0], m->inv_mass);
    aux->accel[1] = OMNI_MUL(Q[1], m->inv_mass);
    aux->accel[2] = OMNI_MUL(Q[2], m->inv_inertia);
    dy[Y_POSE] = OMNI_MUL(v[0], cos_h) - OMNI_MUL(v[1], sin_h);
    dy[Y_POSE + 1] = OMNI_MUL(v[0], sin_h) + OMNI_MUL(v[1], cos_h);
    dy[Y_POSE + 2] = v[2];
    dy[Y_VEL] = aux->accel[0] + OMNI_MUL(v[2], v[1]);
    dy[Y_VEL + 1] = aux->accel[1] - OMNI_MUL(v[2], v[0]);
    dy[Y_VEL + 2] = aux->accel[2];
}

/* Energy (validation case 8): the rates of the six omni_energy fields, in
 * order, into e; the last is the external force's and torque's power. */
OMNI_KERNEL void energy_rates(const power_sums *pw, const omni_inputs *restrict in, const omni_real v[3],
                              omni_real *restrict e)
{
    e[E_electrical] = pw->electrical;
    e[E_copper] = pw->copper;
    e[E_gear] = pw->gear;
    e[E_bearing] = pw->bearing;
    e[E_slip] = pw->slip;
    e[E_external] = OMNI_MUL(in->force[0], v[0]) + OMNI_MUL(in->force[1], v[1]) + OMNI_MUL(in->torque, v[2]);
}

/* dy = f(y) at the heading's cos_h and sin_h with the held voltages u, and
 * the signals in aux; anchor: a nearby evaluation's signals, or NULL
 * (omni_rhs_rotated). The body force Q starts as the external one and
 * gathers the rollers' and the wheels' forces, in that order. */
OMNI_KERNEL void rhs_kernel(const omni_model *restrict m, const omni_real *restrict y, omni_real cos_h, omni_real sin_h,
                            const omni_real *restrict u, const omni_inputs *restrict in, omni_real *restrict dy,
                            omni_eval *restrict aux, const omni_eval *restrict anchor, omni_shape shape)
{
    const int n = shape.n;
    const omni_real v[3] = {y[Y_VEL], y[Y_VEL + 1], y[Y_VEL + 2]};
    const omni_real R = m->p.resistance, c_roll = m->p.roller_damping, k = m->p.friction_k;
    omni_real Q[3] = {in->force[0], in->force[1], in->torque};
    power_sums pw = {OMNI_R(0.0), OMNI_R(0.0), OMNI_R(0.0), OMNI_R(0.0), OMNI_R(0.0)};
    unsigned flags = 0u;

    for (int i = 0; i < n; i++)
        contact_friction(m, i, v, y, anchor, shape.atan_curve, aux, k, c_roll, Q, &pw.slip, &flags);
    wheel_loads(m, in, Q, aux, n); /* (may depend on the friction coefficients) */
    const omni_real emf_k = m->emf_per_wheel;
    for (int i = 0; i < n; i++) {
        const omni_real F = traction_force(m, i, aux, Q, &pw.slip);
        drive_train(m, i, y, u, in, F, R, emf_k, shape, aux, dy, &pw, &flags);
    }
    rigid_body(m, v, cos_h, sin_h, Q, aux, dy);
    energy_rates(&pw, in, v, &dy[Y_ENERGY(n)]);
    aux->power = pw.electrical;
    aux->flags = flags;
}

#endif

/* SPDX-License-Identifier: MIT */
/* The fixed-point build's default integrator for the common robot in 32-bit
 * formats (docs/numeric.md, "The 32-bit kernel"): ROS2 as integrate.c has it,
 * with the right-hand side, the W solve, the error estimate, the substep
 * control and W's factoring in int32 values of the formats of qformat.h, and
 * the controller's usual PID tick, so that a Cortex-M0+ steps the model
 * without 64-bit arithmetic in its hot path. The state stays Q31.32: each
 * substep's increments are formed as Q31.32 products and added to it, so
 * that the pose and the energies accumulate at Q31.32's resolution.
 *
 * It takes the steps of a model of three wheels, the atan curve, a
 * quasi-static armature and static loads (omni_q_model.usable), in every
 * drive mode; integrate.c's kernel takes the others, and the rest of any
 * step in which a value leaves its format. */
#include <omnisim/model.h>

#if defined(OMNI_NUM_FIXED)

#include "contact.h"
#include "integrate.h"
#include "qformat.h"

/* ---- the model's constants ---------------------------------------------------- */

void omni_q_model_init(omni_model *m)
{
    omni_q_model *q = &m->q;
    const omni_params *p = &m->p;
    omni_q_model zero = {0};
    *q = zero;
    for (int i = 0; i < 3 && i < m->n; i++) {
        const omni_wheel_derived *d = &m->wd[i];
        for (int a = 0; a < 3; a++)
            q->dir[i][a] = qc_of(d->dir[a]);
        q->roll[i][0] = qc_of(d->roll[0]);
        q->roll[i][1] = qc_of(d->roll[1]);
        q->radius[i] = qc_of(p->wheel[i].radius);
        q->fric_c[i] = qc_of(d->fric_c);
        q->fric_ck[i] = qc_of(OMNI_MUL(d->fric_c, p->friction_k));
        q->dw_di[i] = qc_of(d->dw_di);
        q->dw_df[i] = qc_of(d->dw_df);
        q->dw_dw[i] = qc_of(d->dw_dw);
        q->damping[i] = qc_of(p->wheel[i].damping);
        q->w_weight[i] = qc_of(d->w_weight);
        for (int a = 0; a < 3; a++) {
            for (int b = 0; b < 3; b++)
                q->jb[i][a][b] = qc_of(d->jb[a][b]);
            q->jbw[i][a] = qc_of(d->jbw[a]);
            q->jwb[i][a] = qc_of(d->jwb[a]);
        }
        q->jww[i] = qc_of(d->jww);
        q->emf_damping[i] = qc_of(OMNI_MUL(OMNI_MUL(d->dw_di, m->emf_per_wheel), m->inv_resistance));
        /* |mu| >= 0.9 mu_max where the atan curve's angle is 0.9 pi / 2 or more */
        q->slipping_angle[i] = d->slipping_mu > OMNI_R(0.0) ? (int32_t)(0.45 * 3.14159265358979323846 * (1 << QF_ANG))
                                                           : Q_INF;
    }
    for (int a = 0; a < 2; a++)
        for (int b = 0; b < 2; b++)
            q->jac_roller[a][b] = qc_of(m->jac_roller[a][b]);
    q->c_roll = qc_of(p->roller_damping);
    q->emf_k = qc_of(m->emf_per_wheel);
    q->inv_resistance = qc_of(m->inv_resistance);
    q->inv_mass = qc_of(m->inv_mass);
    q->inv_inertia = qc_of(m->inv_inertia);
    q->gear_ratio = qc_of(p->gear_ratio);
    q->gear_loss = qc_of(m->gear_loss_per_amp_speed);
    q->knee_slip = q_from_q32(m->knee_slip, QF_V);
    q->supply = q_from_q32(p->supply, QF_U);
    q->limit_drop = p->current_limit > OMNI_R(0.0) ? q_from_q32(OMNI_MUL(p->resistance, p->current_limit), QF_U) : 0;
    q->current_limit = p->current_limit > OMNI_R(0.0) ? q_from_q32(p->current_limit, QF_I) : 0; /* (QF_I) */
    q->resistance = qc_of(p->resistance);
    q->dt = q_from_q32(p->dt, QF_H);
    for (int i = 0; i < 3 && i < m->n; i++) {
        q->load_static[i] = q_from_q32(m->load_static[i], QF_N);
        q->cn_static[i] = q_mulc(q->load_static[i], QF_N, q->fric_c[i], QF_CN);
    }
    for (int i = 0; i < 3 && i < m->n; i++)
        for (int a = 0; a < 3; a++)
            q->set_gain[i][a] = qc_of(OMNI_MUL(OMNI_MUL(p->gear_ratio, m->wd[i].dir[a]), m->wd[i].inv_radius));
    q->counts_gain = qc_of(m->counts_to_speed);
    q->kp = qc_of(p->kp);
    q->ki_period = qc_of(OMNI_MUL(p->ki, p->period));
    q->pid = p->controller_type == OMNI_CONTROLLER_PID && !(p->kd > OMNI_R(0.0)) && !(p->accel_limit > OMNI_R(0.0));
    q->usable = omni_q_fits(m, NULL);
}

/* The kernel's shape, and the ranges its formats hold, in the order a
 * refusal names them (model.c's real-time profile): the supply, the current
 * limit and R times it, k, the static loads, d mu / d s and dF / ds, and a
 * dt whose gamma h stays within QF_H (0.125 s). */
int omni_q_fits(const omni_model *m, omni_q_misfit *why)
{
    const omni_params *p = &m->p;
    const omni_q_model *q = &m->q;
    omni_q_misfit miss = {NULL, NULL, 0, 0};
    if (m->n != 3)
        miss.section = "robot", miss.key = "wheels";
    else if (p->friction_model != OMNI_FRICTION_ATAN)
        miss.section = "friction", miss.key = "model";
    else if (p->inductance > OMNI_R(0.0))
        miss.section = "motor", miss.key = "inductance";
    else if (p->load_mode == OMNI_LOAD_DYNAMIC)
        miss.section = "load", miss.key = "mode";
    else if (p->dt > OMNI_R(0.05))
        miss.section = "sim", miss.key = "dt";
    else if (!(p->supply < OMNI_R(500.0)))
        miss.section = "motor", miss.key = "supply";
    else if (!(p->current_limit < OMNI_R(1000.0)) || !q_finite(q->limit_drop)) /* (QF_I: 1024 A; QF_U) */
        miss.section = "motor", miss.key = "current_limit";
    else if (!(q->knee_slip >= 2048 && q_finite(q->knee_slip))) /* (k up to 2048 s/m) */
        miss.section = "friction", miss.key = "k";
    for (int i = 0; i < 3 && miss.section == NULL; i++) { /* the loads, d mu / d s and dF / ds: QF_N, QF_DMU, QF_D */
        const omni_real slope = OMNI_MUL(m->wd[i].fric_c, p->friction_k);
        if (!(m->load_static[i] < OMNI_R(500.0))) { /* (given, or the mass's in load mode cog) */
            miss.section = p->load_mode == OMNI_LOAD_GIVEN ? "wheel" : "robot";
            miss.key = p->load_mode == OMNI_LOAD_GIVEN ? "normal" : "mass";
            miss.wheel = p->load_mode == OMNI_LOAD_GIVEN ? i + 1 : 0;
        } else if (!(slope < OMNI_R(4000.0) && OMNI_MUL(slope, m->load_static[i]) < OMNI_R(2.5e5))) {
            miss.section = "friction", miss.key = "k", miss.by_loads = 1;
        }
    }
    if (why != NULL)
        *why = miss;
    return miss.section == NULL;
}

/* ---- the step ------------------------------------------------------------------ */

/* What the kernel holds constant over a step: the inputs in its formats. */
typedef struct {
    int32_t u[3];      /* speed mode: the held voltage, clamped to the supply, QF_U;
                          current mode: the set current, QF_I */
    uint32_t modes;    /* each wheel's effective drive mode (omni_drive_key) */
    int32_t normal[3]; /* loads: QF_N */
    int32_t force[3];  /* external force and torque: QF_N */
    int32_t pushed;    /* some of them is not 0 */
    int32_t cn[3];     /* each wheel's curve factor times its load, c N: QF_CN */
} q_step;

/* The signals of an evaluation (omni_eval's, in the kernel's formats). */
typedef struct {
    int32_t slip[3], dmu[3], angle[3], force[3], roller[3], current[3], voltage[3], accel[3];
    int32_t power;
    unsigned flags;
    unsigned limited; /* bit i: wheel i's current limit acts (dU/dw = k_e G) */
} q_eval;

/* Rows of the kernel's derivative, each in its format: the pose rates QF_V,
 * the body's accelerations QF_AB, the wheels' QF_AW, the shaft angles' rates
 * QF_AW, the powers QF_P (the currents' rows are 0 without inductance). */
#define QY_SIZE Y_SIZE(3)

/* 1 / (1 + (k s)^2) = knee^2 / (knee^2 + s^2) (knee = 1/k) with
 * QF_SLOPE fraction bits, the atan curve's slope over its peak's: both
 * squares exact in 64 bits, scaled together into 28 bits for one 32-bit
 * ratio. (16 bits: the slope sets W, the gamma and when W is factored again,
 * which any near value serves.) */
#define QF_SLOPE 16
static uint32_t atan_slope(int32_t slip, int32_t knee)
{
    if (!q_finite(slip))
        return 0u;
    const uint64_t k2 = q_mul28((uint32_t)knee, (uint32_t)knee), den = k2 + q_mul28(q_mag(slip), q_mag(slip));
    const uint32_t hi = (uint32_t)(den >> 32);
    const int excess = q_bit_length64(den) - 28;
    if (excess <= 0)
        return q_ratio((uint32_t)k2, (uint32_t)den, QF_SLOPE);
    /* (>> excess in 32-bit halves: excess < 32, the results below 2^28) */
    const uint32_t d = (hi << (32 - excess)) | ((uint32_t)den >> excess);
    const uint32_t n = ((uint32_t)(k2 >> 32) << (32 - excess)) | ((uint32_t)k2 >> excess);
    return d == 0u ? 0u : q_ratio(n, d, QF_SLOPE);
}

/* contact.h's slip_velocity of wheel i: dir . v - r w (QF_V), at the body
 * velocity v (QF_V) and the wheel's speed w (QF_W) */
static int32_t slip_q(const omni_q_model *q, int i, const int32_t v[3], int32_t w)
{
    return q_mulc(v[0], QF_V, q->dir[i][0], QF_V) + q_mulc(v[1], QF_V, q->dir[i][1], QF_V) +
           q_mulc(v[2], QF_V, q->dir[i][2], QF_V) - q_mulc(w, QF_W, q->radius[i], QF_V);
}

/* The velocity block of a Q31.32 y in the kernel's formats. */
static void speeds_q(const omni_real *y, int32_t v[3], int32_t w[3])
{
    for (int a = 0; a < 3; a++) {
        v[a] = q_from_q32(y[Y_VEL + a], QF_V);
        w[a] = q_from_q32(y[Y_WHEEL + a], QF_W);
    }
}

/* Wheel i's drive train at the back-EMF emf (dynamics.h's drive_train
 * without inductance): its terminal voltage *U and current *I; bit i of
 * *limited where U moves with the back-EMF (dU/dw = k_e G), and the flags of
 * the limits that act. */
static void drive_q(const omni_q_model *q, const q_step *st, int i, int32_t emf, int32_t *U_out, int32_t *I_out,
                    unsigned *limited, unsigned *flags)
{
    const unsigned mode = (st->modes >> (2 * i)) & 3u;
    int32_t U = st->u[i], I;
    if (mode == OMNI_DRIVE_OFF) { /* open terminals */
        U = emf;
        I = 0;
        *limited |= 1u << i;
    } else if (mode == OMNI_DRIVE_CURRENT) { /* the driver's loop: the set current within the limit,
                                                U within the supply */
        I = st->u[i];
        if (q->current_limit > 0 && (I > q->current_limit || I < -q->current_limit)) {
            I = I > 0 ? q->current_limit : -q->current_limit;
            *flags |= OMNI_FLAG_CURRENT_LIMITED;
        }
        U = emf + q_mulc(I, QF_I, q->resistance, QF_U);
        *limited |= 1u << i;
        if (U > q->supply || U < -q->supply) {
            U = U > q->supply ? q->supply : -q->supply;
            I = q_mulc(U - emf, QF_U, q->inv_resistance, QF_I);
            *limited &= ~(1u << i);
            *flags |= OMNI_FLAG_SATURATED;
        }
    } else { /* speed: the held voltage within the supply, the current limit, the supply again */
        if (q->limit_drop > 0) {
            const int32_t lo = emf - q->limit_drop, hi = emf + q->limit_drop;
            if (U < lo || U > hi) {
                U = U < lo ? lo : hi;
                *limited |= 1u << i;
                *flags |= OMNI_FLAG_CURRENT_LIMITED;
            }
            if (U > q->supply || U < -q->supply) {
                U = U > q->supply ? q->supply : -q->supply;
                *limited &= ~(1u << i);
            }
        }
        I = q_mulc(U - emf, QF_U, q->inv_resistance, QF_I);
    }
    *U_out = U;
    *I_out = I;
}

/* dy = f(y) at body velocity v (QF_V) and wheel speeds w (QF_W), the heading's cos
 * and sin (QF_T); dynamics.h's rhs_kernel for the kernel's shape. The slopes d mu / d s only where slope is set (the
 * first evaluation of a substep: W and the gamma read those). */
static void rhs_q(const omni_model *m, const q_step *st, const int32_t v[3], const int32_t w[3], int32_t c,
                  int32_t s, int32_t *dy, q_eval *aux, int slope)
{
    const omni_q_model *q = &m->q;
    int32_t Q[3] = {st->force[0], st->force[1], st->force[2]};
    int32_t p_slip = 0, elec = 0, copper = 0, gear = 0, bearing = 0;
    unsigned flags = 0u, limited = 0u;
    for (int i = 0; i < 3; i++) {
        const int32_t slip = slip_q(q, i, v, w[i]);
        /* atan(k s) as the angle of (s, 1/k): no product rounds the slip */
        const int32_t angle = q_atan2(slip, q->knee_slip);
        aux->slip[i] = slip;
        aux->angle[i] = angle;
        aux->dmu[i] = slope ? q_mulc((int32_t)atan_slope(slip, q->knee_slip), QF_SLOPE, q->fric_ck[i], QF_DMU) : 0;
        if (q_mag(angle) >= (uint32_t)q->slipping_angle[i])
            flags |= OMNI_FLAG_SLIPPING;
        aux->roller[i] = 0;
        if (q->c_roll.m != 0) { /* (the rollers' resistance, 0 by default) */
            const int32_t v_r = q_mulc(v[0], QF_V, q->roll[i][0], QF_V) + q_mulc(v[1], QF_V, q->roll[i][1], QF_V);
            const int32_t roller = -q_mulc(v_r, QF_V, q->c_roll, QF_N);
            aux->roller[i] = roller;
            Q[0] += q_mulc(roller, QF_N, q->roll[i][0], QF_N);
            Q[1] += q_mulc(roller, QF_N, q->roll[i][1], QF_N);
            p_slip -= q_mul(roller, v_r, QF_N + QF_V - QF_P);
        }
    }
    for (int i = 0; i < 3; i++) {
        /* traction */
        const int32_t F = -q_mul(aux->angle[i], st->cn[i], QF_ANG + QF_CN - QF_N); /* -mu N = -c atan(k s) N */
        aux->force[i] = F;
        for (int a = 0; a < 3; a++)
            Q[a] += q_mulc(F, QF_N, q->dir[i][a], QF_N);
        p_slip -= q_mul(F, aux->slip[i], QF_N + QF_V - QF_P);
        const int32_t emf = q_mulc(w[i], QF_W, q->emf_k, QF_U);
        int32_t U, I;
        drive_q(q, st, i, emf, &U, &I, &limited, &flags);
        aux->voltage[i] = U;
        aux->current[i] = I;
        /* (the bearings' friction, 0 by default, only where there is one) */
        const int32_t bearing_torque = q->damping[i].m != 0 ? q_mulc(w[i], QF_W, q->damping[i], QF_N) : 0;
        dy[Y_WHEEL + i] = q_mulc(I, QF_I, q->dw_di[i], QF_AW) - q_mulc(F, QF_N, q->dw_df[i], QF_AW) -
                          (bearing_torque != 0 ? q_mulc(w[i], QF_W, q->dw_dw[i], QF_AW) : 0);
        dy[Y_CURRENT(3) + i] = 0;
        dy[Y_ANGLE(3) + i] = q_mulc(w[i], QF_W, q->gear_ratio, QF_AW);
        elec += q_mul(U, I, QF_U + QF_I - QF_P);
        copper += q_mul(U - emf, I, QF_U + QF_I - QF_P); /* (R I^2: I = (U - emf) / R) */
        gear += q_mul(q_mulc(I, QF_I, q->gear_loss, QF_U), w[i], QF_U + QF_W - QF_P);
        bearing += bearing_torque != 0 ? q_mul(bearing_torque, w[i], QF_N + QF_W - QF_P) : 0;
    }
    /* rigid body */
    aux->accel[0] = q_mulc(Q[0], QF_N, q->inv_mass, QF_AB);
    aux->accel[1] = q_mulc(Q[1], QF_N, q->inv_mass, QF_AB);
    aux->accel[2] = q_mulc(Q[2], QF_N, q->inv_inertia, QF_AB);
    dy[Y_POSE] = q_mul(v[0], c, QF_T) - q_mul(v[1], s, QF_T);
    dy[Y_POSE + 1] = q_mul(v[0], s, QF_T) + q_mul(v[1], c, QF_T);
    dy[Y_POSE + 2] = v[2];
    dy[Y_VEL] = aux->accel[0] + q_mul(v[2], v[1], QF_V + QF_V - QF_AB);
    dy[Y_VEL + 1] = aux->accel[1] - q_mul(v[2], v[0], QF_V + QF_V - QF_AB);
    dy[Y_VEL + 2] = aux->accel[2];
    /* energy */
    int32_t *e = &dy[Y_ENERGY(3)];
    e[E_electrical] = elec;
    e[E_copper] = copper;
    e[E_gear] = gear;
    e[E_bearing] = bearing;
    e[E_slip] = p_slip;
    e[E_external] = st->pushed ? q_mul(st->force[0], v[0], QF_N + QF_V - QF_P) +
                                     q_mul(st->force[1], v[1], QF_N + QF_V - QF_P) +
                                     q_mul(st->force[2], v[2], QF_N + QF_V - QF_P)
                               : 0;
    aux->power = elec;
    aux->flags = flags;
    aux->limited = limited;
}

/* A row of W's factors (mantissas m with fraction bits f) times x: each
 * product rounded on its own (fewer instructions on a Cortex-M0+ than an
 * exact sum in 64 bits). */
static inline int32_t q_row_product(const int32_t *m, int32_t f, const int32_t *x)
{
    return q_mul(x[0], m[0], f) + q_mul(x[1], m[1], f) + q_mul(x[2], m[2], f);
}

/* W z = r solved in place on the velocity block z (vx, vy, omega, w_1..3),
 * the wheels' rows with QF_WHEEL_OFFSET fraction bits fewer than the body's
 * (the stages, the error): integrate.c's w_solve_kernel with each wheel's inverse
 * block multiplied into its row and column of the factors (bd, cd), so that
 * no intermediate is larger than the solution (with a stiff wheel, c z alone
 * would be some 100 times its part of it). */
static void w_solve_q(const omni_w_q *w, int32_t *z)
{
    for (int k = 0; k < 6; k++) /* (a sum of stages may lie beyond +-Q_INF: every sum below fits) */
        z[k] = z[k] > Q_INF ? Q_INF : (z[k] < -Q_INF ? -Q_INF : z[k]);
    int32_t rb[3];
    for (int a = 0; a < 3; a++)
        rb[a] = z[a] - q_row_product(w->bd[a], w->bd_f[a], &z[3]);
    for (int i = 0; i < 3; i++)
        z[3 + i] = q_fac(z[3 + i], w->d_inv[i]);
    for (int a = 0; a < 3; a++)
        z[a] = q_row_product(w->s_inv[a], w->s_inv_f[a], rb);
    for (int i = 0; i < 3; i++) {
        z[3 + i] -= q_row_product(w->cd[i], w->cd_f[i], z);
        z[3 + i] = z[3 + i] > Q_INF ? Q_INF : (z[3 + i] < -Q_INF ? -Q_INF : z[3 + i]); /* (2 z fits) */
    }
}

/* A row of values with one exponent: that of its largest (the others lose
 * the bits below its resolution, which the row's sum would lose anyway). */
static void qc_row(const omni_qc *in, int32_t *m, int32_t *f)
{
    int32_t common = 0;
    int any = 0;
    for (int k = 0; k < 3; k++)
        if (in[k].m != 0 && (!any || in[k].f < common)) {
            common = in[k].f;
            any = 1;
        }
    *f = common;
    for (int k = 0; k < 3; k++) {
        const int d = in[k].f - common;
        const uint32_t a = q_mag(in[k].m);
        const uint32_t r = in[k].m == 0 || d > 31 ? 0u : (d == 0 ? a : (a + (1u << (d - 1))) >> d);
        m[k] = in[k].m < 0 ? -(int32_t)r : (int32_t)r;
    }
}

/* The kernel's factors from omni_qc ones (b and c already times the wheels'
 * inverse blocks): with the offset of the wheels' rows, blocked by row. */
static void w_store(omni_w_q *w, omni_qc s_inv[3][3], omni_qc bd[3][3], omni_qc cd[3][3], const omni_qc d_inv[3])
{
    for (int a = 0; a < 3; a++)
        for (int k = 0; k < 3; k++) {
            /* (body rows from wheel values, wheel rows from body values: their formats' offset) */
            bd[a][k].f -= QF_WHEEL_OFFSET;
            cd[a][k].f += QF_WHEEL_OFFSET;
        }
    for (int a = 0; a < 3; a++) {
        qc_row(s_inv[a], w->s_inv[a], &w->s_inv_f[a]);
        qc_row(bd[a], w->bd[a], &w->bd_f[a]);
        qc_row(cd[a], w->cd[a], &w->cd_f[a]);
        w->d_inv[a] = d_inv[a];
    }
}

#if !defined(OMNI_RT32)
/* The kernel's part of the cache, from the rest of it (after a factoring). */
static void w_convert(omni_w_cache *c)
{
    omni_w_q *q = &c->q;
    omni_qc s_inv[3][3], bd[3][3], cd[3][3], d_inv[3];
    for (int a = 0; a < 3; a++)
        d_inv[a] = qc_of(c->w.d_inv[a][0][0]);
    for (int a = 0; a < 3; a++) {
        for (int k = 0; k < 3; k++) {
            s_inv[a][k] = qc_of(c->w.s_inv[a][k]);
            bd[a][k] = qc_mul(qc_of(c->w.b[a][k]), d_inv[k]);
            cd[a][k] = qc_mul(qc_of(c->w.c[a][k]), d_inv[a]);
        }
        q->vel[a] = q_from_q32(c->vel[a], QF_V);
        q->stiffness[a] = q_from_q32(c->stiffness[a], QF_D);
        q->stiffness_drift[a] = q_from_q32(c->stiffness_drift[a], QF_D);
    }
    w_store(q, s_inv, bd, cd, d_inv);
    q->vel_drift = q_from_q32(c->vel_drift, QF_V);
    q->g = q_from_q32(c->g, QF_H);
    q->limited = 0u;
    for (int i = 0; i < 3; i++)
        q->limited |= (uint32_t)(c->du_dw[i] != 0) << i;
    q->factorization = c->factorizations;
    q->drives = c->drives;
    q->model_key = c->model_key;
    q->invertible = c->invertible;
}
#endif

/* integrate.c's w_still_serves, on the kernel's values. */
static int w_still_serves_q(const omni_model *m, const omni_w_cache *c, int32_t g, const q_eval *aux,
                            const int32_t *v, const int32_t *D, uint32_t drives)
{
    const omni_w_q *q = &c->q;
    if (q->factorization != c->factorizations || q->g != g || c->g != q_to_q32(g, QF_H) || q->drives != drives ||
        q->model_key != m->jacobian_key || q->limited != aux->limited)
        return 0;
    for (int a = 0; a < 3; a++)
        if (q_mag(v[a] - q->vel[a]) > (uint32_t)q->vel_drift)
            return 0;
    for (int i = 0; i < 3; i++)
        if (q_mag(D[i] - q->stiffness[i]) > (uint32_t)q->stiffness_drift[i])
            return 0;
    return 1;
}

/* The signals of an evaluation as omni_eval has them (the step's outputs,
 * and the Jacobian's input when W is factored). */
static void eval_to_real(const omni_model *m, const q_eval *a, const int32_t *normal, omni_eval *out)
{
    for (int i = 0; i < 3; i++) {
        out->slip[i] = q_to_q32(a->slip[i], QF_V);
        out->mu[i] = q_to_q32(q_mulc(a->angle[i], QF_ANG, m->q.fric_c[i], QF_MU), QF_MU);
        out->dmu[i] = q_to_q32(a->dmu[i], QF_DMU);
        out->curve_angle[i] = q_to_q32(a->angle[i], QF_ANG);
        out->force[i] = q_to_q32(a->force[i], QF_N);
        out->roller[i] = q_to_q32(a->roller[i], QF_N);
        out->normal[i] = q_to_q32(normal[i], QF_N);
        out->current[i] = q_to_q32(a->current[i], QF_I);
        out->voltage[i] = q_to_q32(a->voltage[i], QF_U);
        out->du_dw[i] = (a->limited >> i) & 1u ? m->emf_per_wheel : OMNI_R(0.0);
        out->accel[i] = q_to_q32(a->accel[i], QF_AB);
    }
    for (int i = 3; i < OMNI_MAX_WHEELS; i++) {
        out->slip[i] = out->mu[i] = out->dmu[i] = out->curve_angle[i] = out->force[i] = OMNI_R(0.0);
        out->roller[i] = out->normal[i] = out->current[i] = out->voltage[i] = out->du_dw[i] = OMNI_R(0.0);
    }
    out->power = q_to_q32(a->power, QF_P);
    out->flags = a->flags;
}

/* integrate.c's invert3 on omni_qc; returns 0 if the matrix is singular. */
OMNI_OWN_FRAME static int invert3_q(omni_qc a[3][3], omni_qc inv[3][3])
{
    omni_qc cof[3][3];
    for (int r = 0; r < 3; r++)
        for (int k = 0; k < 3; k++) { /* the cofactor of a[k][r], for inv[r][k] */
            const int r1 = (k + 1) % 3, r2 = (k + 2) % 3, c1 = (r + 1) % 3, c2 = (r + 2) % 3;
            cof[r][k] = qc_sub(qc_mul(a[r1][c1], a[r2][c2]), qc_mul(a[r1][c2], a[r2][c1]));
        }
    const omni_qc det = qc_add(qc_add(qc_mul(a[0][0], cof[0][0]), qc_mul(a[0][1], cof[1][0])),
                               qc_mul(a[0][2], cof[2][0]));
    if (det.m == 0)
        return 0;
    const omni_qc r = qc_recip(det);
    for (int i = 0; i < 3; i++)
        for (int k = 0; k < 3; k++)
            inv[i][k] = qc_mul(cof[i][k], r);
    return 1;
}

/* W factored anew at g (QF_H) for the velocity v (QF_V) and the signals aux
 * (the slopes D = dF/ds, QF_D, and the drivers' limits): integrate.c's
 * omni_jacobian_eval, omni_w_factor and omni_w_refactor for the kernel's
 * shape, on omni_qc, into the kernel's part of the cache (omni_w_q). */
static void w_refactor_q(const omni_model *m, omni_w_cache *c, int32_t g, const int32_t *v, const int32_t *D,
                         uint32_t drives, const q_eval *aux)
{
    const omni_q_model *q = &m->q;
    omni_w_q *w = &c->q;
    const omni_qc one = {1 << 25, 25}, minus_g = qc_neg(qc_of_q(g, QF_H));
    /* The body's part of W, I - g J_body, without the wheels: the rollers'
     * constant part and the rotating frame's terms. */
    omni_qc schur[3][3];
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++)
            schur[a][b] = a < 2 && b < 2 ? qc_mul(minus_g, q->jac_roller[a][b]) : qc_of_q(0, 0);
    schur[0][1] = qc_sub(schur[0][1], qc_mul(qc_of_q(g, QF_H), qc_of_q(v[2], QF_V)));
    schur[0][2] = qc_sub(schur[0][2], qc_mul(qc_of_q(g, QF_H), qc_of_q(v[1], QF_V)));
    schur[1][0] = qc_add(schur[1][0], qc_mul(qc_of_q(g, QF_H), qc_of_q(v[2], QF_V)));
    schur[1][2] = qc_add(schur[1][2], qc_mul(qc_of_q(g, QF_H), qc_of_q(v[0], QF_V)));
    for (int a = 0; a < 3; a++)
        schur[a][a] = qc_add(schur[a][a], one);
    int invertible = 1;
    omni_qc bd[3][3], cd[3][3], d_invs[3];
    for (int i = 0; i < 3; i++) {
        /* the wheel's own entry: dF/ds r^2/J - b/J, and the back-EMF's damping where U is held */
        const omni_qc dq = qc_of_q(D[i], QF_D), gD = qc_mul(qc_neg(minus_g), dq);
        omni_qc ww = qc_sub(qc_mul(dq, q->jww[i]), q->dw_dw[i]);
        if (!((aux->limited >> i) & 1u))
            ww = qc_sub(ww, q->emf_damping[i]);
        const omni_qc d00 = qc_add(one, qc_mul(minus_g, ww));
        invertible &= d00.m != 0;
        const omni_qc d_inv = qc_recip(d00), beta = qc_neg(qc_mul(gD, d_inv));
        d_invs[i] = d_inv;
        /* W's body rows in the wheel's column, -g D jbw, and its row in the
         * body's columns, -g D jwb, both times the wheel's inverse block */
        for (int a = 0; a < 3; a++) {
            bd[a][i] = qc_mul(beta, q->jbw[i][a]);
            cd[i][a] = qc_mul(beta, q->jwb[i][a]);
        }
        /* The wheel's share of the Schur complement, -g D jb - b d_inv c: both are
         * multiples of jb (jbw_a jwb_b = jww jb_ab, model.c's constants), so
         * -alpha jb with alpha = g D (1 + g D jww d_inv). */
        const omni_qc alpha = qc_mul(gD, qc_add(one, qc_mul(qc_mul(gD, q->jww[i]), d_inv)));
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++)
                schur[a][b] = qc_sub(schur[a][b], qc_mul(alpha, q->jb[i][a][b]));
    }
    omni_qc s_inv[3][3];
    invertible &= invert3_q(schur, s_inv);
    w_store(w, s_inv, bd, cd, d_invs);
    /* what it was factored for, and how far each may drift (integrate.c's
     * omni_w_refactor); the rest of the cache marked as no model's */
    const omni_qc gq = qc_neg(minus_g), drift = qc_of(ROS2_W_DRIFT);
    c->invertible = w->invertible = invertible;
    c->factorizations++;
    w->factorization = c->factorizations;
    c->g = q_to_q32(g, QF_H);
    w->g = g;
    c->model_key = ~m->jacobian_key;
    w->model_key = m->jacobian_key;
    c->drives = w->drives = drives;
    for (int a = 0; a < 3; a++)
        w->vel[a] = v[a];
    w->vel_drift = qc_to_q(qc_mul(drift, qc_recip(gq)), QF_V);
    w->limited = aux->limited;
    for (int i = 0; i < 3; i++) {
        const omni_qc g_sigma = qc_mul(gq, q->w_weight[i]), D_abs = qc_of_q((int32_t)q_mag(D[i]), QF_D);
        const omni_qc allowed = qc_mul(qc_mul(drift, qc_add(one, qc_mul(g_sigma, D_abs))), qc_recip(g_sigma));
        w->stiffness[i] = D[i];
        w->stiffness_drift[i] = qc_to_q(allowed, QF_D);
    }
}

/* The heading's cos and sin (QF_T) turned by delta (QF_ANG): integrate.c's
 * trig_turned, by the series for a small turn, from the Q31.32 sine and
 * cosine of the new heading otherwise. */
typedef struct {
    int32_t c, s;
} q_trig;

static q_trig trig_turned_q(q_trig t, int32_t delta, omni_real heading_new, int unit)
{
    q_trig r;
    if (!(q_mag(delta) < (uint32_t)(0.005 * (1 << QF_ANG)))) {
        omni_real sine, cosine;
        omni_q32_sincos(heading_new, &sine, &cosine);
        r.c = q_from_q32(cosine, QF_T);
        r.s = q_from_q32(sine, QF_T);
        return r;
    }
    const int32_t one = (int32_t)1 << QF_ONE;
    /* sin d = d - d^3 / 6, cos d = 1 - d^2 / 2 for |d| < 0.005: the next
     * terms, d^5 / 120 and d^4 / 24, are below 3e-11 */
    const int32_t d2 = q_mul(delta, delta, QF_ANG + QF_ANG - QF_ONE);
    const int32_t sd = delta - q_mul(q_mul(delta, d2, QF_ONE), 11184811, QF_ONE);
    const int32_t cd = one - (d2 >> 1);
    const int32_t c = q_mul(t.c, cd, QF_ONE) - q_mul(t.s, sd, QF_ANG);
    const int32_t s = q_mul(t.s, cd, QF_ONE) + q_mul(t.c, sd, QF_ANG);
    r.c = c;
    r.s = s;
    if (!unit) /* (a stage's: used once) */
        return r;
    /* back to unit length */
    const int32_t f = one + (one >> 1) - ((q_mul(c, c, QF_T + QF_T - QF_ONE) + q_mul(s, s, QF_T + QF_T - QF_ONE)) >> 1);
    r.c = q_mul(c, f, QF_ONE);
    r.s = q_mul(s, f, QF_ONE);
    return r;
}

/* A scaled error num / den, compared without dividing. */
typedef struct {
    uint32_t num, den;
} q_ratio_pair;

/* the larger of two ratios (den > 0) */
static q_ratio_pair ratio_max(q_ratio_pair a, uint32_t num, uint32_t den)
{
    if (q_mul28(num, a.den) > q_mul28(a.num, den)) {
        a.num = num;
        a.den = den;
    }
    return a;
}

/* The outcome of a substep's try. */
typedef struct {
    q_ratio_pair err; /* the scaled error norm, num / den */
    int broken;       /* a value was not finite */
    int invertible;   /* W was invertible */
} q_try;

/* integrate.h's gammas and thresholds in QF_ONE */
#define Q_ONE_OF(x) ((int32_t)((x) * (1 << QF_ONE) + 0.5))
#define Q_GAMMA_SMALL Q_ONE_OF(0.29289321881345254)
#define Q_GAMMA_LARGE Q_ONE_OF(1.7071067811865475)
#define Q_SMALL_UP_TO Q_ONE_OF(2.4142135623730951)
#define Q_SMALL_FROM Q_ONE_OF(2.0)
#define Q_HALF_SMALL Q_ONE_OF(0.5 * 0.17157287525381)
#define Q_STRETCH Q_ONE_OF(1.1)

/* Error tolerances in the kernel's formats (integrate.h's ROS2_ATOL_*, ROS2_RTOL) */
#define Q_ATOL_BODY ((int32_t)(3e-4 * (1 << QF_V) + 0.5))
#define Q_ATOL_WHEEL ((int32_t)(3e-2 * (1 << QF_EW) + 0.5))
#define Q_RTOL ((int32_t)(3e-3 * (1 << QF_ONE) + 0.5))

/* The scaled error of a substep from the velocity block v, w with stages
 * k1 and k2 (W solved) and its increment incr, the signals aux at its start
 * (integrate.c's ros2_error_norm and knee_change): the largest of the
 * velocity block's |e| / (atol + rtol |y|), e = h half (k1 + k2) filtered
 * through W^-1, and each wheel's change of the curve's chord slope,
 * (hi / lo - 1) / (2 - 1). *broken is set where a value is not finite. */
static q_ratio_pair substep_error(const omni_model *m, const q_step *st, const q_eval *aux, const int32_t *v,
                                  const int32_t *w, const int32_t *k1, const int32_t *k2, const omni_real *incr,
                                  int32_t h, int32_t half, const omni_w_q *W, int *broken)
{
    const omni_q_model *q = &m->q;
    int32_t z[6];
    const int32_t hh = q_mul(h, half, QF_ONE);
    for (int k = 0; k < 6; k++)
        z[k] = q_mul(hh, k1[Y_VEL + k] + k2[Y_VEL + k], k < 3 ? QF_H + QF_AB - QF_V : QF_H + QF_AW - QF_EW);
    if (W->invertible)
        w_solve_q(W, z);
    q_ratio_pair norm = {0u, 1u};
    int bad = 0;
    for (int k = 0; k < 6; k++) {
        const int32_t tol = k < 3 ? Q_ATOL_BODY + q_mul(Q_RTOL, (int32_t)q_mag(v[k]), QF_ONE)
                                  : Q_ATOL_WHEEL + q_mul(Q_RTOL, (int32_t)q_mag(w[k - 3]), QF_ONE + QF_W - QF_EW);
        bad |= !q_finite(z[k]) | !q_finite(tol);
        norm = ratio_max(norm, q_mag(z[k]), (uint32_t)tol);
    }
    int32_t v1[3];
    for (int a = 0; a < 3; a++)
        v1[a] = v[a] + q_from_q32(incr[Y_VEL + a], QF_V);
    for (int i = 0; i < 3; i++) {
        const int32_t s1 = slip_q(q, i, v1, w[i] + q_from_q32(incr[Y_WHEEL + i], QF_W));
        const uint32_t a0 = q_mag(aux->slip[i]) + (uint32_t)q->knee_slip, a1 = q_mag(s1) + (uint32_t)q->knee_slip;
        const uint32_t hi = a0 > a1 ? a0 : a1, lo = a0 > a1 ? a1 : a0;
        bad |= hi >= (uint32_t)Q_LIMIT;
        if (st->normal[i] > 0 && lo > 0u)
            norm = ratio_max(norm, hi - lo, lo);
    }
    *broken = bad;
    return norm;
}

/* One ROS2 substep of h (QF_H) from y (Q31.32, whose heading's trig is t):
 * incr gets the second-order solution's increment (Q31.32); the return, the
 * scaled error (integrate.c's ros2_try); aux, the signals of its first
 * evaluation. */
static q_try ros2_try_q(const omni_model *m, const omni_real *y, q_trig t, omni_real *incr, const q_step *st,
                        const omni_inputs *in, int32_t h, omni_w_cache *cache, q_eval *aux)
{
    const omni_q_model *q = &m->q;
    int32_t k1[QY_SIZE], k2[QY_SIZE], D[3];
    q_eval aux2;
    q_try out;
    int32_t v[3], w[3];
    speeds_q(y, v, w);
    rhs_q(m, st, v, w, t.c, t.s, k1, aux, 1);
    /* the gamma, from the stiffest mode at the substep's start: h |dF/ds| w_weight */
    int32_t stiffest = 0;
    for (int i = 0; i < 3; i++) {
        D[i] = -q_mul(aux->dmu[i], st->normal[i], QF_DMU + QF_N - QF_D);
        const int32_t r = q_mulc(q_mul(h, (int32_t)q_mag(D[i]), QF_H + QF_D - QF_ONE), QF_ONE, q->w_weight[i], QF_ONE);
        stiffest = r > stiffest ? r : stiffest;
    }
    const int small = stiffest < (cache->q.g < h ? Q_SMALL_UP_TO : Q_SMALL_FROM);
    const int32_t g = q_mul(small ? Q_GAMMA_SMALL : Q_GAMMA_LARGE, h, QF_ONE);
    const int32_t half = small ? Q_HALF_SMALL : ((int32_t)1 << QF_ONE) / 2;
    const uint32_t drives = omni_drive_key(in, 3);
    if (!w_still_serves_q(m, cache, g, aux, v, D, drives))
        w_refactor_q(m, cache, g, v, D, drives, aux);
    const omni_w_q *W = &cache->q;
    const int invertible = W->invertible;
    if (invertible)
        w_solve_q(W, &k1[Y_VEL]);

    /* the second evaluation, at y + h k1 (its velocity block and heading) */
    int32_t v2[3], w2[3];
    for (int a = 0; a < 3; a++) {
        v2[a] = v[a] + q_mul(h, k1[Y_VEL + a], QF_H + QF_AB - QF_V);
        w2[a] = w[a] + q_mul(h, k1[Y_WHEEL + a], QF_H + QF_AW - QF_W);
    }
    const int32_t turn = q_mul(h, k1[Y_POSE + 2], QF_H + QF_V - QF_ANG);
    const q_trig t2 = trig_turned_q(t, turn, y[Y_POSE + 2] + q_to_q32(turn, QF_ANG), 0);
    rhs_q(m, st, v2, w2, t2.c, t2.s, k2, &aux2, 0);
    for (int k = Y_VEL; k < Y_VEL + 6; k++)
        k2[k] -= 2 * k1[k];
    if (invertible)
        w_solve_q(W, &k2[Y_VEL]);

    /* a stage that saturated, even where k1 and k2 cancel: the step is not
     * the kernel's (and every sum below fits once both are finite) */
    uint32_t seen = 0u;
    for (int k = 0; k < QY_SIZE; k++)
        seen |= q_mag(k1[k]) | q_mag(k2[k]);
    if (seen >= (uint32_t)Q_LIMIT) { /* (Q_LIMIT a power of two) */
        out.err.num = out.err.den = 1u;
        out.broken = 1;
        out.invertible = invertible;
        return out;
    }

    /* the increments, in Q31.32: h (3/2 k1 + 1/2 k2) on the velocity block,
     * Heun's h/2 (k1 + k2) elsewhere (the currents' rows stay 0) */
    for (int k = 0; k < Y_VEL; k++)
        incr[k] = q_mul_wide(k1[k] + k2[k], h, QF_H + QF_V + 1 - OMNI_Q32_FRAC);
    for (int k = Y_VEL; k < Y_VEL + 6; k++)
        incr[k] = q_mul_wide(3 * k1[k] + k2[k], h, (k < Y_WHEEL ? QF_H + QF_AB : QF_H + QF_AW) + 1 - OMNI_Q32_FRAC);
    for (int k = Y_CURRENT(3); k < Y_ANGLE(3); k++)
        incr[k] = OMNI_R(0.0);
    for (int k = Y_ANGLE(3); k < Y_ENERGY(3); k++)
        incr[k] = q_mul_wide(k1[k] + k2[k], h, QF_H + QF_AW + 1 - OMNI_Q32_FRAC);
    for (int k = Y_ENERGY(3); k < QY_SIZE; k++)
        incr[k] = q_mul_wide(k1[k] + k2[k], h, QF_H + QF_P + 1 - OMNI_Q32_FRAC);

    out.err = substep_error(m, st, aux, v, w, k1, k2, incr, h, half, W, &out.broken);
    out.invertible = invertible;
    return out;
}

/* The substep's factor from its error (num / den): 0.9 / sqrt(err) within
 * [0.2, 4] (4 below an error of 1e-8), in QF_ONE. */
static int32_t step_factor(q_ratio_pair e)
{
    const int32_t lo = (int32_t)(0.2 * (1 << QF_ONE)), hi = (int32_t)(4.0 * (1 << QF_ONE));
    /* 0.9 / sqrt(err) >= 4 where den / num >= (4 / 0.9)^2 = 19.75; <= 0.2 where it is <= 0.0494 */
    if (q_mul28(e.den, 81u) >= q_mul28(e.num, 1600u))
        return hi;
    if (q_mul28(e.den, 2025u) <= q_mul28(e.num, 100u))
        return lo;
    const int32_t x = (int32_t)q_ratio(e.den, e.num, 22); /* den / num, Q22: below 19.75 */
    const int32_t f = q_mul(q_sqrt(x), (int32_t)(0.9 * (1 << QF_ONE) + 0.5), 11); /* sqrt: Q11 */
    return f < lo ? lo : (f > hi ? hi : f);
}

/* The inputs of a step in the kernel's formats. */
static void step_inputs(const omni_model *m, const omni_real *u, const omni_inputs *in, q_step *st)
{
    const omni_q_model *q = &m->q;
    const int loaded = has_extra_load(in); /* (dynamics.h's base_loads) */
    st->modes = omni_drive_key(in, 3);
    for (int i = 0; i < 3; i++) {
        const int32_t ui = q_from_q32(u[i], QF_U);
        st->u[i] = omni_drive_of(in, i) == OMNI_DRIVE_CURRENT ? q_from_q32(in->current_set[i], QF_I)
                   : ui > q->supply                          ? q->supply
                   : ui < -q->supply                         ? -q->supply
                                                             : ui;
        st->normal[i] = loaded ? q_from_q32(extra_loaded(m, in, i), QF_N) : q->load_static[i];
        st->cn[i] = loaded ? q_mulc(st->normal[i], QF_N, q->fric_c[i], QF_CN) : q->cn_static[i];
    }
    st->pushed = in->force[0] != 0 || in->force[1] != 0 || in->torque != 0;
    st->force[0] = st->pushed ? q_from_q32(in->force[0], QF_N) : 0;
    st->force[1] = st->pushed ? q_from_q32(in->force[1], QF_N) : 0;
    st->force[2] = st->pushed ? q_from_q32(in->torque, QF_N) : 0;
}

void omni_rhs_q_signals(const omni_model *m, const omni_real *y, const omni_real *u, const omni_inputs *in,
                        omni_heading_trig t, omni_eval *aux)
{
    q_step st;
    step_inputs(m, u, in, &st);
    int32_t dy[QY_SIZE], v[3], w[3];
    speeds_q(y, v, w);
    q_eval signals;
    rhs_q(m, &st, v, w, q_from_q32(t.c, QF_T), q_from_q32(t.s, QF_T), dy, &signals, 1);
    eval_to_real(m, &signals, st.normal, aux);
}

int omni_q_control(const omni_model *m, omni_state *s, const omni_inputs *in)
{
    const omni_q_model *q = &m->q;
    if (!q->pid || in->frame != OMNI_FRAME_LOCAL || s->command_frame != OMNI_FRAME_LOCAL || !m->q.usable ||
        omni_drive_key(in, 3) != 0u) /* (0: every driver in speed mode) */
        return 0;
    /* step.c's control_tick for a PID without derivative, the local frame
     * and no ramp, every driver in speed mode: the set-point as it is, the
     * motor set speed G v_t / r, the measured speed, the PID with its
     * clamping anti-windup */
    int32_t command[3];
    for (int j = 0; j < 3; j++) {
        s->command[j] = in->setpoint[j];
        command[j] = q_from_q32(in->setpoint[j], QF_V);
    }
    unsigned flags = OMNI_FLAG_ENABLED;
    for (int i = 0; i < 3; i++) {
        const int32_t set = q_mulc(command[0], QF_V, q->set_gain[i][0], QF_AW) +
                            q_mulc(command[1], QF_V, q->set_gain[i][1], QF_AW) +
                            q_mulc(command[2], QF_V, q->set_gain[i][2], QF_AW);
        int32_t meas;
        if (m->p.cpr > 0) {
            const int32_t counts = (int32_t)(s->enc_count[i] - s->enc_prev[i]);
            meas = q_mulc(counts, 0, q->counts_gain, QF_AW);
            s->enc_prev[i] = s->enc_count[i];
        } else {
            meas = q_mulc(q_from_q32(s->wheel[i], QF_W), QF_W, q->gear_ratio, QF_AW);
        }
        s->motor_set[i] = q_to_q32(set, QF_AW);
        s->motor_meas[i] = q_to_q32(meas, QF_AW);
        const int32_t e = set - meas, step_i = q_mulc(e, QF_AW, q->ki_period, QF_U);
        const int32_t u = q_mulc(e, QF_AW, q->kp, QF_U) + q_from_q32(s->integral[i], QF_U) + step_i +
                          q_from_q32(s->deriv[i], QF_U);
        if (u <= q->supply && u >= -q->supply && q_finite(u)) {
            s->integral[i] += q_to_q32(step_i, QF_U);
            s->voltage_cmd[i] = q_to_q32(u, QF_U);
        } else {
            s->voltage_cmd[i] = u > 0 ? m->p.supply : -m->p.supply;
            flags |= OMNI_FLAG_SATURATED;
        }
    }
    s->flags = flags;
    s->ticked = 1;
    return 1;
}

int omni_q_takes(const omni_model *m)
{
    return m->q.usable;
}

int omni_integrate_ros2_q(const omni_model *m, omni_real *y, const omni_real *u, const omni_inputs *in,
                          omni_real *h_next, omni_w_cache *cache, omni_eval *first, omni_heading_trig *trig,
                          omni_real *rest)
{
    const omni_q_model *q = &m->q;
    q_step st;
    step_inputs(m, u, in, &st);
#if !defined(OMNI_RT32) /* (the real-time profile's W is the kernel's alone) */
    if (cache->q.factorization != cache->factorizations)
        w_convert(cache);
#endif
    const int32_t dt = q->dt, h_min = dt >> 12; /* ROS2_MIN_FRACTION */
    int32_t done = 0, h = dt;
    if (*h_next > OMNI_R(0.0)) {
        const int32_t proposed = q_from_q32(*h_next, QF_H);
        h = proposed < dt ? proposed : dt;
    }
    omni_real incr[QY_SIZE];
    q_trig t = {q_from_q32(trig->c, QF_T), q_from_q32(trig->s, QF_T)};
    int substeps = 0, retry = 0;
    while (done < dt) {
        const int last = done + (retry ? h : q_mul(h, Q_STRETCH, QF_ONE)) >= dt;
        if (last)
            h = dt - done;
        q_eval aux;
        const q_try r = ros2_try_q(m, y, t, incr, &st, in, h, cache, &aux);
        if (substeps == 0 && first != NULL)
            eval_to_real(m, &aux, st.normal, first);
        if (r.broken) /* a value beyond the formats: the rest of the step is not the kernel's */
            break;
        q_ratio_pair err = r.err;
        if (!r.invertible) { /* 1e30: shrink */
            err.num = 1u;
            err.den = 0u;
        }
        const int within = err.den != 0u && err.num <= err.den;
        retry = !(within || h <= h_min);
        if (!retry) {
            const int32_t turn = q_from_q32(incr[Y_POSE + 2], QF_ANG);
            for (int k = 0; k < QY_SIZE; k++)
                y[k] += incr[k];
            t = trig_turned_q(t, turn, y[Y_POSE + 2], 1);
            done = last ? dt : done + h;
            substeps++;
        }
        const int32_t factor = err.den == 0u ? (int32_t)(0.2 * (1 << QF_ONE)) : step_factor(err);
        const int32_t proposal = q_mul(h, factor, QF_ONE);
        if (!last || !within)
            h = proposal;
        else
            *h_next = q_to_q32(proposal, QF_H);
        if (h < h_min)
            h = h_min;
    }
    if (*h_next > m->p.dt)
        *h_next = m->p.dt;
    trig->heading = y[Y_POSE + 2];
    trig->c = q_to_q32(t.c, QF_T);
    trig->s = q_to_q32(t.s, QF_T);
    *rest = done < dt ? m->p.dt - q_to_q32(done, QF_H) : OMNI_R(0.0); /* (the whole dt where none is done) */
    return substeps;
}

#else
typedef int omni_integrate_q_unused; /* (ISO C: a translation unit declares something) */
#endif

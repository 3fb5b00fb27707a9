/* SPDX-License-Identifier: MIT */
/* Reset, the discrete controller tick, the step, and the observed signals. */
#include <omnisim/model.h>

#include <string.h>

#include "contact.h"
#include "inputs.h"
#include "integrate.h"

#define ABSURD_CONTROL OMNI_R(1e9) /* the controller's set-points, measures and terms */

/* splitmix32-style hash: the seed's encoder phases, no global state. */
static uint32_t mix(uint32_t x)
{
    x += 0x9E3779B9u;
    x = (x ^ (x >> 16)) * 0x85EBCA6Bu;
    x = (x ^ (x >> 13)) * 0xC2B2AE35u;
    return x ^ (x >> 16);
}

void omni_reset(const omni_model *m, omni_state *s)
{
    omni_state zero = {0};
    *s = zero;
    s->command_frame = OMNI_FRAME_LOCAL;
    for (int i = 0; i < m->n; i++) {
        if (m->p.seed != 0u)
            s->enc_phase[i] =
                OMNI_MUL(omni_from_int(mix(m->p.seed * 8u + (uint32_t)i) >> 8), OMNI_R(5.9604644775390625e-8));
    }
}

void omni_inputs_init(const omni_model *m, omni_inputs *in)
{
    omni_inputs zero = {0};
    (void)m;
    *in = zero;
    in->frame = OMNI_FRAME_LOCAL;
    in->enabled = 1;
}

/* x is finite and below a bound: false for NaN too. Comparisons rather than
 * a running sum, so the checks have no dependency chain. */
static int bounded(omni_real x, omni_real bound)
{
    return omni_fabs(x) <= bound;
}


/* The inputs fit the model: a known frame, a known drive mode of every wheel
 * (whether or not the drivers are enabled), finite numbers. */
/* omni_inputs_fit for count wheels' inputs (instantiated for three: the
 * held lanes check theirs at every step) */
OMNI_KERNEL int inputs_fit(const omni_inputs *in, const int count)
{
    if (in->frame != OMNI_FRAME_LOCAL && in->frame != OMNI_FRAME_WHEELS)
        return 0;
    /* Poison accumulators, not a branch per value (the branch on them is
     * predicted): four, so that the additions do not wait on each other. */
    omni_real loads = omni_poison(omni_poison(omni_poison(OMNI_R(0.0), in->force[0]), in->force[1]), in->torque);
    loads = omni_poison(omni_poison(omni_poison(loads, in->load[0]), in->load[1]), in->load[2]);
    omni_real set = OMNI_R(0.0), volts = OMNI_R(0.0), amps = OMNI_R(0.0);
    int unknown_drive = 0;
    for (int i = 0; i < count; i++) {
        set = omni_poison(set, in->setpoint[i]);
        volts = omni_poison(volts, in->voltage[i]);
        amps = omni_poison(amps, in->current_set[i]);
        unknown_drive |= in->drive[i] > OMNI_DRIVE_CURRENT;
    }
    return !(omni_poisoned(loads) | omni_poisoned(set) | omni_poisoned(volts) | omni_poisoned(amps)) && !unknown_drive;
}

int omni_inputs_fit(const omni_model *m, const omni_inputs *in)
{
    return inputs_fit(in, m->n > 3 ? m->n : 3);
}

/* Converts the ramped set-point to another frame, so a frame switch does not jump. */
static void convert_command(const omni_model *m, omni_state *s, int frame)
{
    omni_real out[OMNI_MAX_WHEELS] = {OMNI_R(0)};
    if (frame == OMNI_FRAME_WHEELS)
        omni_inverse_kinematics(m, s->command, out);
    else
        omni_forward_kinematics(m, s->command, out);
    for (int i = 0; i < OMNI_MAX_WHEELS; i++)
        s->command[i] = out[i];
    s->command_frame = frame;
}

OMNI_KERNEL void ramp_command(const omni_model *m, omni_state *s, const omni_inputs *in, const int n)
{
    const int count = in->frame == OMNI_FRAME_LOCAL ? 3 : n;
    if (s->command_frame != in->frame)
        convert_command(m, s, in->frame);
    if (!(m->p.accel_limit > OMNI_R(0.0))) {
        for (int j = 0; j < count; j++)
            s->command[j] = in->setpoint[j];
        return;
    }
    omni_real delta[OMNI_MAX_WHEELS], largest = OMNI_R(0.0);
    for (int j = 0; j < count; j++) {
        delta[j] = in->setpoint[j] - s->command[j];
        if (omni_fabs(delta[j]) > largest)
            largest = omni_fabs(delta[j]);
    }
    /* Every component arrives together, so a ramped move keeps its direction. */
    omni_real allowed = OMNI_MUL(m->p.accel_limit, m->p.period);
    int limited = m->p.accel_limit > OMNI_R(0.0) && largest > allowed;
    for (int j = 0; j < count; j++)
        s->command[j] = limited ? s->command[j] + OMNI_MUL(delta[j], OMNI_DIV(allowed, largest)) : in->setpoint[j];
}

/* The tick for n wheels (instantiated for three in omni_control). */
OMNI_KERNEL void control_tick(const omni_model *m, omni_state *s, const omni_inputs *in, const int n)
{
    const omni_params *p = &m->p;
    ramp_command(m, s, in, n);
    omni_real wheel_set[OMNI_MAX_WHEELS];
    for (int i = 0; i < n; i++)
        wheel_set[i] = in->frame == OMNI_FRAME_LOCAL ? rolling_wheel_speed(&m->wd[i], s->command) : s->command[i];

    const omni_real Tc = p->period;
    unsigned flags = 0u;
    for (int i = 0; i < n; i++) {
        const int mode = omni_drive_of(in, i);
        if (mode != OMNI_DRIVE_OFF)
            flags |= OMNI_FLAG_ENABLED;
        s->motor_set[i] = OMNI_MUL(p->gear_ratio, wheel_set[i]);

        /* 1. Measure. */
        omni_real meas;
        if (p->cpr > 0) {
            int32_t counts = (int32_t)(s->enc_count[i] - s->enc_prev[i]);
            meas = OMNI_MUL(omni_from_int(counts), m->counts_to_speed);
            s->enc_prev[i] = s->enc_count[i];
        } else {
            meas = OMNI_MUL(p->gear_ratio, s->wheel[i]);
        }
        omni_real previous = s->ticked ? s->motor_meas[i] : meas;
        s->motor_meas[i] = meas;

        /* 2.-4. Error, controller, output held until the next tick; a wheel
         * that is off or in current mode has no use for it, and its PID
         * starts afresh when the wheel is back in speed mode. */
        omni_real u;
        if (mode != OMNI_DRIVE_SPEED) {
            u = OMNI_R(0.0);
            s->integral[i] = OMNI_R(0.0);
            s->deriv[i] = OMNI_R(0.0);
        } else if (p->controller_type == OMNI_CONTROLLER_PID) {
            omni_real e = s->motor_set[i] - meas;
            if (p->kd > OMNI_R(0.0))
                s->deriv[i] =
                    OMNI_MUL(OMNI_MUL(p->kd_filter, s->deriv[i]) - OMNI_MUL(p->kd, meas - previous), m->inv_kd_filter);
            omni_real step_i = OMNI_MUL(OMNI_MUL(p->ki, Tc), e);
            u = OMNI_MUL(p->kp, e) + s->integral[i] + step_i + s->deriv[i];
            if (u <= p->supply && u >= -p->supply) {
                s->integral[i] += step_i;
            } else {
                u = omni_clamp(u, -p->supply, p->supply);
                flags |= OMNI_FLAG_SATURATED;
            }
        } else if (p->controller_type == OMNI_CONTROLLER_OPEN_LOOP) {
            u = OMNI_MUL(p->ke, s->motor_set[i]);
            if (u > p->supply || u < -p->supply) {
                u = omni_clamp(u, -p->supply, p->supply);
                flags |= OMNI_FLAG_SATURATED;
            }
        } else {
            u = in->voltage[i];
            if (u > p->supply || u < -p->supply)
                flags |= OMNI_FLAG_SATURATED;
        }
        s->voltage_cmd[i] = u;
    }
    s->flags = flags;
    s->ticked = 1;
}

int omni_control(const omni_model *m, omni_state *s, const omni_inputs *in)
{
    if (!omni_inputs_fit(m, in))
        return OMNI_ERR_INPUT;
    omni_control_fitted(m, s, in);
    return OMNI_OK;
}

void omni_control_fitted(const omni_model *m, omni_state *s, const omni_inputs *in)
{
    /* (a 64-bit modulo costs tens of cycles: only when ticks are sparse) */
    if (m->steps_per_tick > 1 && s->step % (uint64_t)m->steps_per_tick != 0u)
        return;
#if defined(OMNI_NUM_FIXED)
    if (omni_q_control(m, s, in)) /* (the fixed-point build's 32-bit tick) */
        return;
#endif
    if (m->n == 3)
        control_tick(m, s, in, 3);
    else
        control_tick(m, s, in, m->n);
}

/* pack, sane, unpack and fill_outputs take the wheel count n as a parameter
 * so that the step can be instantiated for three wheels (advance_kernel). */
OMNI_KERNEL void pack_strided(const omni_state *s, omni_real *y, const int n, const int stride)
{
    for (int k = 0; k < 3; k++) {
        y[(Y_POSE + k) * stride] = s->pose[k];
        y[(Y_VEL + k) * stride] = s->vel[k];
    }
    for (int i = 0; i < n; i++) {
        y[(Y_WHEEL + i) * stride] = s->wheel[i];
        y[(Y_CURRENT(n) + i) * stride] = s->current[i];
        y[(Y_ANGLE(n) + i) * stride] = OMNI_R(0.0);
    }
    omni_real *e = &y[Y_ENERGY(n) * stride];
#define PACK_ENERGY(name) e[E_##name * stride] = s->energy.name;
    OMNI_ENERGY_FIELDS(PACK_ENERGY)
#undef PACK_ENERGY
}

OMNI_KERNEL int sane(const omni_real *y, const int n)
{
    int ok = bounded(y[Y_POSE], ABSURD_DISTANCE) & bounded(y[Y_POSE + 1], ABSURD_DISTANCE) &
             bounded(y[Y_POSE + 2], ABSURD_HEADING) & bounded(y[Y_VEL], ABSURD_SPEED) &
             bounded(y[Y_VEL + 1], ABSURD_SPEED) & bounded(y[Y_VEL + 2], ABSURD_SPIN);
    for (int i = 0; i < n; i++)
        ok &= bounded(y[Y_WHEEL + i], ABSURD_SPIN) & bounded(y[Y_CURRENT(n) + i], ABSURD_CURRENT) &
              bounded(y[Y_ANGLE(n) + i], ABSURD_SPIN);
    for (int k = Y_ENERGY(n); k < Y_SIZE(n); k++)
        ok &= bounded(y[k], ABSURD_ENERGY);
    return ok;
}

OMNI_KERNEL void unpack_strided(const omni_model *m, omni_state *s, const omni_real *y, const int n, const int stride)
{
    for (int k = 0; k < 3; k++) {
        s->pose[k] = y[(Y_POSE + k) * stride];
        s->vel[k] = y[(Y_VEL + k) * stride];
    }
    const omni_real counts_per_rad = m->counts_per_rad;
    for (int i = 0; i < n; i++) {
        s->wheel[i] = y[(Y_WHEEL + i) * stride];
        s->current[i] = m->p.inductance > OMNI_R(0.0) ? y[(Y_CURRENT(n) + i) * stride] : OMNI_R(0.0);
        if (m->p.cpr > 0) {
            omni_real phase = s->enc_phase[i] + OMNI_MUL(y[(Y_ANGLE(n) + i) * stride], counts_per_rad);
            /* floor(phase) by truncation: |phase| is a step's counts, small */
            int64_t whole = (int64_t)omni_to_int(phase);
            whole -= omni_from_int(whole) > phase;
            s->enc_count[i] += (uint32_t)whole;
            s->enc_phase[i] = phase - omni_from_int(whole);
        }
    }
    const omni_real *e = &y[Y_ENERGY(n) * stride];
#define UNPACK_ENERGY(name) s->energy.name = e[E_##name * stride];
    OMNI_ENERGY_FIELDS(UNPACK_ENERGY)
#undef UNPACK_ENERGY
}

/* pack and unpack of y as the scalar step holds it, row after row (the
 * batch's lanes hold each row's values OMNI_BATCH_LANES apart) */
OMNI_INLINE void pack(const omni_state *s, omni_real *y, const int n)
{
    pack_strided(s, y, n, 1);
}

OMNI_INLINE void unpack(const omni_model *m, omni_state *s, const omni_real *y, const int n)
{
    unpack_strided(m, s, y, n, 1);
}

/* The wheels' outputs beyond n as 0: every field written (a struct copy of
 * zeros, rep movs, costs as much as the rest). */
OMNI_INLINE void outputs_zero_beyond(omni_outputs *out, const int n)
{
    for (int i = n; i < OMNI_MAX_WHEELS; i++)
        out->wheel[i] = out->slip[i] = out->mu[i] = out->force[i] = out->roller_force[i] = out->normal[i] =
            out->current[i] = out->voltage[i] = out->torque[i] = out->wheel_set[i] = out->wheel_meas[i] =
                OMNI_R(0.0);
}

/* The outputs at s's time from the signals of an evaluation there. */
OMNI_KERNEL void fill_outputs(const omni_model *m, const omni_state *s, const omni_eval *aux, omni_outputs *out,
                              const int n)
{
    out->t = omni_time(m, s);
    for (int k = 0; k < 3; k++) {
        out->pose[k] = s->pose[k];
        out->vel[k] = s->vel[k];
        out->accel[k] = aux->accel[k];
    }
    const omni_real inv_gear = m->inv_gear_ratio;
    for (int i = 0; i < n; i++) {
        out->wheel[i] = s->wheel[i];
        out->slip[i] = aux->slip[i];
        out->mu[i] = aux->mu[i];
        out->force[i] = aux->force[i];
        out->roller_force[i] = aux->roller[i];
        out->normal[i] = aux->normal[i];
        out->current[i] = aux->current[i];
        out->voltage[i] = aux->voltage[i];
        out->torque[i] = OMNI_MUL(m->p.kt, aux->current[i]);
        out->wheel_set[i] = OMNI_MUL(s->motor_set[i], inv_gear);
        out->wheel_meas[i] = OMNI_MUL(s->motor_meas[i], inv_gear);
    }
    outputs_zero_beyond(out, n);
    out->power = aux->power;
    out->flags = (s->flags & (OMNI_FLAG_ENABLED | OMNI_FLAG_SATURATED)) | aux->flags;
}

/* check: the inputs are checked here (0: the caller has, omni_inputs_fit);
 * out: the outputs at the step's start, from the signals in *first (both
 * NULL for a step that reports none) */
OMNI_KERNEL int advance_kernel(const omni_model *m, omni_state *s, const omni_inputs *in, omni_outputs *out,
                               omni_eval *first, const int n, const int check)
{
    omni_real y[Y_MAX];
    if (check && !omni_inputs_fit(m, in))
        return OMNI_ERR_INPUT;
    pack(s, y, n);
    omni_heading_trig trig = {OMNI_R(0.0), OMNI_R(0.0), OMNI_R(0.0)}; /* none (RK4 keeps none) */
    int broken = 0;
#if defined(OMNI_RT32)
    /* the 32-bit kernel alone: a step beyond its formats is not taken */
    omni_real rest;
    trig = omni_state_trig(s);
    s->substeps += (uint64_t)omni_integrate_ros2_q(m, y, s->voltage_cmd, in, &s->substep, &s->w_cache, first, &trig,
                                                   &rest);
    broken = rest > OMNI_R(0.0);
#else
    if (m->p.integrator == OMNI_INTEGRATOR_RK4) {
        broken = omni_integrate_rk4(m, y, s->voltage_cmd, in, m->p.dt, first);
    } else {
        trig = omni_state_trig(s);
        s->substeps += (uint64_t)omni_integrate_ros2(m, y, s->voltage_cmd, in, m->p.dt, &s->substep, &s->w_cache,
                                                     first, &trig, &s->nonfinite_substeps);
    }
#endif
    if (out != NULL)
        fill_outputs(m, s, first, out, n);
    if (broken || !sane(y, n))
        return OMNI_ERR_DIVERGED;
    unpack(m, s, y, n);
    s->trig = trig;
    s->step++;
    return OMNI_OK;
}

/* (one instantiation for both: the check is a branch, not a second copy of the step) */
static int advance_n(const omni_model *m, omni_state *s, const omni_inputs *in, omni_outputs *out, omni_eval *first,
                     int check)
{
    return m->n == 3 ? advance_kernel(m, s, in, out, first, 3, check)
                     : advance_kernel(m, s, in, out, first, m->n, check);
}

#if defined(OMNI_RT32)
/* The real-time profile reports a step's start by omni_observe, whose
 * signals are the kernel's first evaluation's: one evaluation more, and
 * the step's stack (docs/mcu.md) without them. */
static int advance(const omni_model *m, omni_state *s, const omni_inputs *in, omni_outputs *out, int check)
{
    if (out == NULL)
        return advance_n(m, s, in, NULL, NULL, check);
    if (check && !omni_inputs_fit(m, in))
        return OMNI_ERR_INPUT;
    omni_observe(m, s, in, out);
    return advance_n(m, s, in, NULL, NULL, 0);
}
#else
/* The signals of the step's start on a frame of their own, which a step that
 * reports none does not take. */
OMNI_OWN_FRAME static int advance_reported(const omni_model *m, omni_state *s, const omni_inputs *in,
                                           omni_outputs *out, int check)
{
    omni_eval first;
    return advance_n(m, s, in, out, &first, check);
}

static int advance(const omni_model *m, omni_state *s, const omni_inputs *in, omni_outputs *out, int check)
{
    return out != NULL ? advance_reported(m, s, in, out, check) : advance_n(m, s, in, NULL, NULL, check);
}
#endif

int omni_advance_observed(const omni_model *m, omni_state *s, const omni_inputs *in, omni_outputs *out)
{
    return advance(m, s, in, out, 1);
}

int omni_advance(const omni_model *m, omni_state *s, const omni_inputs *in)
{
    return omni_advance_observed(m, s, in, NULL);
}

static int all_finite(const omni_real *v, size_t count)
{
    int ok = 1;
    for (size_t k = 0; k < count; k++)
        ok &= omni_isfinite(v[k]);
    return ok;
}

int omni_state_check(const omni_model *m, const omni_state *s)
{
    const int n = m->n;
    omni_real y[Y_MAX];
    pack(s, y, n);
    int ok = sane(y, n) && (s->command_frame == OMNI_FRAME_LOCAL || s->command_frame == OMNI_FRAME_WHEELS);
    for (int i = 0; i < OMNI_MAX_WHEELS; i++) {
        ok &= bounded(s->command[i], ABSURD_CONTROL) & bounded(s->motor_set[i], ABSURD_CONTROL) &
              bounded(s->motor_meas[i], ABSURD_CONTROL) & bounded(s->integral[i], ABSURD_CONTROL) &
              bounded(s->deriv[i], ABSURD_CONTROL) & bounded(s->voltage_cmd[i], m->p.supply);
        ok &= s->enc_phase[i] >= OMNI_R(0.0) && s->enc_phase[i] < OMNI_R(1.0);
    }
    const omni_w_cache *w = &s->w_cache;
    ok &= all_finite(&w->w.s_inv[0][0], 9) & all_finite(&w->w.b[0][0], 3 * OMNI_MAX_WHEELS) &
          all_finite(&w->w.c[0][0], 3 * OMNI_MAX_WHEELS) & all_finite(&w->w.d_inv[0][0][0], 4 * OMNI_MAX_WHEELS) &
          all_finite(w->stiffness, OMNI_MAX_WHEELS) & all_finite(w->stiffness_drift, OMNI_MAX_WHEELS) &
          all_finite(w->du_dw, OMNI_MAX_WHEELS) & all_finite(w->vel, 3) & omni_isfinite(w->vel_drift);
    ok &= w->g >= OMNI_R(0.0) && w->g <= OMNI_MUL(OMNI_R(2.0), m->p.dt); /* gamma h (ROS2_GAMMA < 2) */
    ok &= s->substep >= OMNI_R(0.0) && s->substep <= m->p.dt;
    ok &= bounded(s->trig.heading, ABSURD_HEADING) & bounded(s->trig.c, OMNI_R(1.0)) &
          bounded(s->trig.s, OMNI_R(1.0));
    return ok ? OMNI_OK : OMNI_ERR_DIVERGED;
}

int omni_step(const omni_model *m, omni_state *s, const omni_inputs *in)
{
    if (!omni_inputs_fit(m, in)) /* (once: omni_control and omni_advance would each check) */
        return OMNI_ERR_INPUT;
    omni_control_fitted(m, s, in);
    return advance(m, s, in, NULL, 0);
}

int omni_run_period(const omni_model *m, omni_state *s, const omni_inputs *in)
{
    for (int k = 0; k < m->steps_per_tick; k++) {
        int rc = omni_step(m, s, in);
        if (rc != OMNI_OK)
            return rc;
    }
    return OMNI_OK;
}

uint32_t omni_encoder_count(const omni_state *s, int wheel)
{
    return s->enc_count[wheel];
}

#if defined(OMNI_NUM_FIXED) && !defined(OMNI_RT32)
/* The signals are finite numbers (the 32-bit kernel's, converted: a value
 * beyond its format comes out infinite). */
static int signals_finite(const omni_eval *a, int n)
{
    int ok = omni_isfinite(a->power) && all_finite(a->accel, 3);
    for (int i = 0; i < n; i++)
        ok &= omni_isfinite(a->slip[i]) & omni_isfinite(a->force[i]) & omni_isfinite(a->current[i]) &
              omni_isfinite(a->voltage[i]);
    return ok;
}
#endif

void omni_observe(const omni_model *m, const omni_state *s, const omni_inputs *in, omni_outputs *out)
{
    omni_real y[Y_MAX];
    omni_eval aux;
    pack(s, y, m->n);
#if defined(OMNI_RT32)
    omni_rhs_q_signals(m, y, s->voltage_cmd, in, omni_state_trig(s), &aux);
#else
    omni_real dy[Y_MAX];
    if (m->p.integrator == OMNI_INTEGRATOR_RK4) {
        omni_rhs(m, y, s->voltage_cmd, in, dy, &aux, NULL);
    } else { /* the heading's trig as the next step will take it */
        omni_heading_trig t = omni_state_trig(s);
        int taken = 0;
#if defined(OMNI_NUM_FIXED)
        if (omni_q_takes(m)) { /* the signals its 32-bit kernel would report, within its formats */
            omni_rhs_q_signals(m, y, s->voltage_cmd, in, t, &aux);
            taken = signals_finite(&aux, m->n);
        }
#endif
        if (!taken) /* (beyond them, the step is the Q31.32 kernel's) */
            omni_rhs_rotated(m, y, t.c, t.s, s->voltage_cmd, in, dy, &aux, NULL, NULL);
    }
#endif
    fill_outputs(m, s, &aux, out, m->n);
}

#if !defined(OMNI_RT32) /* (the batch is for studies on a host) */

/* ---- the batch (omnisim/batch.h) ------------------------------------------------ */

/* The models whose step the batch's kernel takes: the shape it is written
 * for (integrate_lanes.c), in floating point (the fixed-point step saturates, and
 * gains nothing from lanes). */
static int batch_shape(const omni_model *m)
{
    const omni_params *p = &m->p;
    return OMNI_LANE_KERNEL && m->n == 3 && !(p->inductance > OMNI_R(0.0)) &&
           p->friction_model == OMNI_FRICTION_ATAN && p->integrator == OMNI_INTEGRATOR_DEFAULT &&
           p->load_mode != OMNI_LOAD_DYNAMIC && !(p->current_limit > OMNI_R(0.0));
}

int omni_batch_init(omni_batch *b, const omni_model *const *models, int count)
{
    if (count < 1 || count > OMNI_BATCH_LANES)
        return OMNI_ERR_PARAM;
    /* Every field is written below (not *b = a zero batch: a const one of its
     * size would be as large again as the step's code on a small MCU). */
    b->count = count;
    b->together = 0u;
    b->controlled = 0u;
    int together = 0;
    for (int l = 0; l < OMNI_BATCH_LANES; l++) {
        /* lanes beyond count get lane 0's constants: finite numbers to compute on */
        const omni_model *m = models[l < count ? l : 0];
        const omni_params *p = &m->p;
        b->model[l] = l < count ? m : NULL;
        if (l < count && batch_shape(m)) {
            b->together |= 1u << l;
            together++;
        }
        for (int i = 0; i < 3; i++) {
            const omni_wheel_derived *d = &m->wd[i];
            for (int a = 0; a < 3; a++)
                b->dir[i][a][l] = d->dir[a];
            b->roll[i][0][l] = d->roll[0];
            b->roll[i][1][l] = d->roll[1];
            b->radius[i][l] = p->wheel[i].radius;
            b->fric_c[i][l] = d->fric_c;
            b->slipping_mu[i][l] = d->slipping_mu;
            b->dw_di[i][l] = d->dw_di;
            b->dw_df[i][l] = d->dw_df;
            b->dw_dw[i][l] = d->dw_dw;
            b->damping[i][l] = p->wheel[i].damping;
            b->normal[i][l] = m->load_static[i];
            for (int a = 0; a < 3; a++) {
                for (int c = 0; c < 3; c++)
                    b->jb[i][a][c][l] = d->jb[a][c];
                b->jbw[i][a][l] = d->jbw[a];
                b->jwb[i][a][l] = d->jwb[a];
            }
            b->jww[i][l] = d->jww;
            b->w_weight[i][l] = d->w_weight;
        }
        for (int a = 0; a < 2; a++)
            for (int c = 0; c < 2; c++)
                b->jac_roller[a][c][l] = m->jac_roller[a][c];
        b->friction_k[l] = p->friction_k;
        b->roller_damping[l] = p->roller_damping;
        b->resistance[l] = p->resistance;
        b->inv_resistance[l] = m->inv_resistance;
        b->supply[l] = p->supply;
        b->emf_k[l] = m->emf_per_wheel;
        b->gear_ratio[l] = p->gear_ratio;
        b->gear_loss[l] = m->gear_loss_per_amp_speed;
        b->inv_mass[l] = m->inv_mass;
        b->inv_inertia[l] = m->inv_inertia;
        b->knee_slip[l] = m->knee_slip;
        b->dt[l] = p->dt;
        if (l < count && batch_shape(m) && p->controller_type == OMNI_CONTROLLER_PID)
            b->controlled |= 1u << l;
        b->steps_per_tick[l] = m->steps_per_tick;
        for (int i = 0; i < 3; i++)
            b->inv_radius[i][l] = m->wd[i].inv_radius;
        b->kp[l] = p->kp;
        b->ki[l] = p->ki;
        b->kd[l] = p->kd;
        b->kd_filter[l] = p->kd_filter;
        b->inv_kd_filter[l] = m->inv_kd_filter;
        b->period[l] = p->period;
        b->accel_limit[l] = p->accel_limit;
        b->counts_to_speed[l] = m->counts_to_speed;
        b->counts_per_rad[l] = m->counts_per_rad;
        b->encoder[l] = p->cpr > 0;
    }
    return together;
}


/* The inputs the batch's kernel takes: every wheel driven in speed mode and
 * (check) finite. */
static int batch_inputs(const omni_model *m, const omni_inputs *in, const int check)
{
    int speed = in->enabled;
    for (int i = 0; i < 3; i++)
        speed &= omni_drive_of(in, i) == OMNI_DRIVE_SPEED;
    return speed && (!check || omni_inputs_fit(m, in));
}

#if OMNI_LANE_KERNEL
/* The lanes' external force and torque and their wheel loads from their
 * inputs (as base_loads has them: dynamics.h); lanes not in lanes: none,
 * and the static loads. */
static void lane_loads(const omni_batch *b, const omni_inputs *const *in, unsigned lanes, omni_lanes ext[3],
                       omni_lanes normal[3])
{
    for (int l = 0; l < OMNI_BATCH_LANES; l++) {
        if (!(lanes & (1u << l))) {
            for (int k = 0; k < 3; k++) {
                ext[k][l] = OMNI_R(0.0);
                normal[k][l] = b->normal[k][l];
            }
            continue;
        }
        ext[0][l] = in[l]->force[0];
        ext[1][l] = in[l]->force[1];
        ext[2][l] = in[l]->torque;
        const int loaded = has_extra_load(in[l]);
        for (int i = 0; i < 3; i++)
            normal[i][l] = loaded ? extra_loaded(b->model[l], in[l], i) : b->normal[i][l];
    }
}
#endif

OMNI_KERNEL void batch_advance(const omni_batch *b, omni_state *const *s, const omni_inputs *const *in,
                               omni_outputs *out, int *rc, unsigned active, const int check)
{
    unsigned lanes = 0u;
    for (int l = 0; l < b->count; l++) {
        if (!(active & (1u << l)))
            continue;
        if ((b->together & (1u << l)) && batch_inputs(b->model[l], in[l], check))
            lanes |= 1u << l;
        else
            rc[l] = advance(b->model[l], s[l], in[l], out != NULL ? &out[l] : NULL, check);
    }
    if (lanes != 0u && (lanes & (lanes - 1u)) == 0u) { /* one lane: the scalar step is the cheaper */
        int l = 0;
        while (!(lanes & (1u << l)))
            l++;
        rc[l] = advance(b->model[l], s[l], in[l], out != NULL ? &out[l] : NULL, check);
        return;
    }
    if (lanes == 0u)
        return;
#if OMNI_LANE_KERNEL

    omni_lanes y[LANE_ROWS], u[3], ext[3], normal[3], hc, hs, h_next;
    omni_lane_eval first;
    omni_batch_w w;
    int substeps[OMNI_BATCH_LANES];
    for (int l = 0; l < OMNI_BATCH_LANES; l++) {
        if (!(lanes & (1u << l))) { /* an idle lane: finite numbers to compute on */
            for (int k = 0; k < LANE_ROWS; k++)
                y[k][l] = OMNI_R(0.0);
            for (int k = 0; k < 3; k++)
                u[k][l] = OMNI_R(0.0);
            hc[l] = OMNI_R(1.0);
            hs[l] = OMNI_R(0.0);
            h_next[l] = b->dt[l];
            continue;
        }
        const omni_state *st = s[l];
        pack_strided(st, &y[0][l], 3, OMNI_BATCH_LANES);
        for (int i = 0; i < 3; i++)
            u[i][l] = st->voltage_cmd[i];
        const omni_heading_trig t = omni_state_trig(st);
        hc[l] = t.c;
        hs[l] = t.s;
        h_next[l] = st->substep;
    }
    lane_loads(b, in, lanes, ext, normal);
    omni_lanes_w_gather(&w, b, s, in, lanes);
    omni_integrate_ros2_lanes(b, y, u, ext, (const omni_lanes *)normal, in, s, lanes, &first, hc, hs, h_next, &w,
                              substeps);
    const unsigned sane = omni_lanes_sane((const omni_lanes *)y);
    for (int l = 0; l < OMNI_BATCH_LANES; l++) {
        if (!(lanes & (1u << l)))
            continue;
        const omni_model *m = b->model[l];
        omni_state *st = s[l];
        st->substeps += (uint64_t)substeps[l];
        st->substep = h_next[l];
        if (out != NULL) {
            omni_eval f;
            omni_lanes_eval_of(&first, (const omni_lanes *)normal, l, &f);
            fill_outputs(m, st, &f, &out[l], 3);
        }
        if (!(sane & (1u << l))) {
            rc[l] = OMNI_ERR_DIVERGED;
            continue;
        }
        unpack_strided(m, st, &y[0][l], 3, OMNI_BATCH_LANES);
        st->trig.heading = y[Y_POSE + 2][l];
        st->trig.c = hc[l];
        st->trig.s = hs[l];
        st->step++;
        rc[l] = OMNI_OK;
    }
#endif
}

void omni_batch_advance_observed(const omni_batch *b, omni_state *const *s, const omni_inputs *const *in,
                                 omni_outputs *out, int *rc, unsigned active)
{
    batch_advance(b, s, in, out, rc, active, 1);
}

void omni_batch_step_observed(const omni_batch *b, omni_state *const *s, const omni_inputs *const *in,
                              omni_outputs *out, int *rc, unsigned active)
{
    unsigned fit = 0u;
    for (int l = 0; l < b->count; l++) {
        if (!(active & (1u << l)))
            continue;
        if (omni_inputs_fit(b->model[l], in[l])) {
            omni_control_fitted(b->model[l], s[l], in[l]);
            fit |= 1u << l;
        } else {
            rc[l] = OMNI_ERR_INPUT;
        }
    }
    batch_advance(b, s, in, out, rc, fit, 0);
}

void omni_batch_advance_fitted(const omni_batch *b, omni_state *const *s, const omni_inputs *const *in,
                               omni_outputs *out, int *rc, unsigned active)
{
    batch_advance(b, s, in, out, rc, active, 0);
}

/* ---- held lanes (omni_batch_state) ------------------------------------------ */

/* Lane l's signals from its outputs. */
static void signals_of(omni_batch_signals *sig, int l, const omni_outputs *out)
{
    sig->t[l] = out->t;
    for (int k = 0; k < 3; k++) {
        sig->pose[k][l] = out->pose[k];
        sig->vel[k][l] = out->vel[k];
    }
    for (int i = 0; i < OMNI_MAX_WHEELS; i++) {
        sig->wheel[i][l] = out->wheel[i];
        sig->slip[i][l] = out->slip[i];
        sig->current[i][l] = out->current[i];
    }
}

#if OMNI_LANE_KERNEL
typedef char rows_are_the_kernels[OMNI_BATCH_ROWS == LANE_ROWS ? 1 : -1];

static void hold_lane(omni_batch_state *h, const omni_state *st, int l)
{
    pack_strided(st, &h->y[0][l], 3, OMNI_BATCH_LANES);
    const omni_heading_trig t = omni_state_trig(st);
    h->trig_c[l] = t.c;
    h->trig_s[l] = t.s;
    h->trig_held[l] = st->trig;
    h->moved[l] = 0;
    h->substep[l] = st->substep;
    for (int i = 0; i < 3; i++) {
        h->enc_phase[i][l] = st->enc_phase[i];
        h->enc_count[i][l] = st->enc_count[i];
        h->enc_prev[i][l] = st->enc_prev[i];
        h->command[i][l] = st->command[i];
        h->motor_set[i][l] = st->motor_set[i];
        h->motor_meas[i][l] = st->motor_meas[i];
        h->integral[i][l] = st->integral[i];
        h->deriv[i][l] = st->deriv[i];
        h->voltage_cmd[i][l] = st->voltage_cmd[i];
    }
    h->flags[l] = st->flags;
    h->ticked[l] = st->ticked;
    h->step[l] = st->step;
    h->substeps[l] = st->substeps;
    h->held |= 1u << l;
}

static void release_lane(omni_batch_state *h, omni_state *st, int l)
{
    for (int k = 0; k < 3; k++) {
        st->pose[k] = h->y[Y_POSE + k][l];
        st->vel[k] = h->y[Y_VEL + k][l];
    }
    for (int i = 0; i < 3; i++) {
        st->wheel[i] = h->y[Y_WHEEL + i][l];
        st->current[i] = h->y[Y_CURRENT(3) + i][l]; /* (0 after a step: held_step) */
        st->enc_phase[i] = h->enc_phase[i][l];
        st->enc_count[i] = h->enc_count[i][l];
        st->enc_prev[i] = h->enc_prev[i][l];
        st->command[i] = h->command[i][l];
        st->motor_set[i] = h->motor_set[i][l];
        st->motor_meas[i] = h->motor_meas[i][l];
        st->integral[i] = h->integral[i][l];
        st->deriv[i] = h->deriv[i][l];
        st->voltage_cmd[i] = h->voltage_cmd[i][l];
    }
    const omni_real *e = &h->y[Y_ENERGY(3)][l];
#define RELEASE_ENERGY(name) st->energy.name = e[E_##name * OMNI_BATCH_LANES];
    OMNI_ENERGY_FIELDS(RELEASE_ENERGY)
#undef RELEASE_ENERGY
    if (h->moved[l]) {
        st->trig.heading = h->y[Y_POSE + 2][l];
        st->trig.c = h->trig_c[l];
        st->trig.s = h->trig_s[l];
    } else {
        st->trig = h->trig_held[l];
    }
    st->substep = h->substep[l];
    st->flags = h->flags[l];
    st->ticked = (int)h->ticked[l];
    st->step = h->step[l];
    st->substeps = h->substeps[l];
    h->held &= ~(1u << l);
}

/* Holds the lanes of lanes, their W gathered from their caches. */
static void hold_lanes(const omni_batch *b, omni_batch_state *h, omni_state *const *s, unsigned lanes)
{
    if (lanes == 0u)
        return;
    omni_inputs speed; /* every wheel in speed mode, as at every held step (held_takes) */
    omni_inputs_init(b->model[0], &speed);
    for (int i = 0; i < OMNI_MAX_WHEELS; i++)
        speed.drive[i] = OMNI_DRIVE_SPEED;
    const omni_inputs *in[OMNI_BATCH_LANES];
    for (int l = 0; l < OMNI_BATCH_LANES; l++)
        in[l] = &speed;
    omni_batch_w w;
    omni_lanes_w_gather(&w, b, s, in, lanes);
    for (int l = 0; l < OMNI_BATCH_LANES; l++) {
        if (!(lanes & (1u << l)))
            continue;
        hold_lane(h, s[l], l);
        omni_lanes_w_copy(&h->w, &w, l);
    }
}

/* The outputs at the step's start of held lane l, from its rows then (y0),
 * its controller's tick and the kernel's first evaluation: fill_outputs of
 * the fields of the state it reads (only with --keep-runs in a sweep). */
static void held_outputs(const omni_model *m, const omni_batch_state *h, int l, const omni_lanes *y0,
                         const omni_lane_eval *first, const omni_lanes *normal, omni_outputs *out)
{
    omni_state at;
    at.step = h->step[l];
    for (int k = 0; k < 3; k++) {
        at.pose[k] = y0[Y_POSE + k][l];
        at.vel[k] = y0[Y_VEL + k][l];
    }
    for (int i = 0; i < 3; i++) {
        at.wheel[i] = y0[Y_WHEEL + i][l];
        at.motor_set[i] = h->motor_set[i][l];
        at.motor_meas[i] = h->motor_meas[i][l];
    }
    at.flags = h->flags[l];
    omni_eval f;
    omni_lanes_eval_of(first, normal, l, &f);
    fill_outputs(m, &at, &f, out, 3);
}

/* omni_control then the step of the held lanes in lanes, in h. */
static void held_step(const omni_batch *b, omni_batch_state *h, omni_state *const *s, const omni_inputs *const *in,
                      omni_outputs *out, omni_batch_signals *sig, int *rc, unsigned lanes)
{
    omni_lanes setpoint[3], ext[3], normal[3], y0[LANE_ROWS], c0, s0;
    unsigned ticking = 0u, ok = 0u;
    omni_lane_eval first;
    int substeps[OMNI_BATCH_LANES];
    for (int l = 0; l < OMNI_BATCH_LANES; l++) {
        const int on = (lanes >> l) & 1u;
        const int every = b->steps_per_tick[l];
        /* (a 64-bit modulo costs tens of cycles: only when ticks are sparse) */
        ticking |= (unsigned)(on && (every <= 1 || h->step[l] % (uint64_t)every == 0u)) << l;
        for (int j = 0; j < 3; j++)
            setpoint[j][l] = on ? in[l]->setpoint[j] : OMNI_R(0.0);
    }
    /* (W's same_model needs no check here: a held step's wheels are all in
     * speed mode, which hold_lanes gathered W for, and the kernel keeps it) */
    /* (the loads between: the vector loads of what the loop above stored lane
     * by lane would otherwise wait for the stores) */
    lane_loads(b, in, lanes, ext, normal);
    omni_lanes_control(b, h, (const omni_lanes *)setpoint, ticking);
    omni_lanes_begin(h, y0, c0, s0);
    omni_integrate_ros2_lanes(b, h->y, h->voltage_cmd, ext, (const omni_lanes *)normal, in, s, lanes, &first,
                              h->trig_c, h->trig_s, h->substep, &h->w, substeps);
    const unsigned sane = omni_lanes_sane((const omni_lanes *)h->y);
    if (sig != NULL)
        omni_lanes_signals(b, h, lanes, (const omni_lanes *)y0, &first, sig);
    for (int l = 0; l < OMNI_BATCH_LANES; l++) {
        if (!(lanes & (1u << l)))
            continue;
        h->substeps[l] += (uint64_t)substeps[l];
        if (out != NULL)
            held_outputs(b->model[l], h, l, (const omni_lanes *)y0, &first, (const omni_lanes *)normal, &out[l]);
        if (!(sane & (1u << l))) { /* the state as it was, as the scalar step leaves it */
            for (int k = 0; k < LANE_ROWS; k++)
                h->y[k][l] = k >= Y_ANGLE(3) && k < Y_ENERGY(3) ? OMNI_R(0.0) : y0[k][l];
            h->trig_c[l] = c0[l];
            h->trig_s[l] = s0[l];
            rc[l] = OMNI_ERR_DIVERGED;
            continue;
        }
        ok |= 1u << l;
        for (int i = 0; i < 3; i++) /* (no inductance in the batch's shape: as unpack) */
            h->y[Y_CURRENT(3) + i][l] = OMNI_R(0.0);
        h->step[l]++;
        h->moved[l] = 1;
        rc[l] = OMNI_OK;
    }
    omni_lanes_encoders(b, h, ok);
}

/* Whether a fitting input steps held lane l in the batch's layout. */
static int held_takes(const omni_batch *b, const omni_state *st, const omni_inputs *in, int l)
{
    return (b->controlled & (1u << l)) && in->frame == OMNI_FRAME_LOCAL && st->command_frame == OMNI_FRAME_LOCAL &&
           batch_inputs(b->model[l], in, 0);
}
#endif

void omni_batch_hold(const omni_batch *b, omni_batch_state *h, omni_state *const *s, unsigned lanes)
{
#if OMNI_LANE_KERNEL
    if (h->held == 0u) { /* every lane finite for the kernel to compute on, held or not */
        memset(h, 0, sizeof *h);
        for (int l = 0; l < OMNI_BATCH_LANES; l++)
            h->trig_c[l] = OMNI_R(1.0);
    }
    lanes &= b->controlled & ~h->held & ((1u << b->count) - 1u);
    hold_lanes(b, h, s, lanes);
#else
    (void)b;
    (void)s;
    (void)lanes;
    h->held = 0u;
#endif
}

void omni_batch_release(const omni_batch *b, omni_batch_state *h, omni_state *const *s, unsigned lanes)
{
    (void)b;
#if OMNI_LANE_KERNEL
    for (int l = 0; l < OMNI_BATCH_LANES; l++)
        if (lanes & h->held & (1u << l))
            release_lane(h, s[l], l);
    h->parked &= ~lanes;
#else
    (void)s;
    (void)lanes;
    h->held = 0u;
#endif
}

void omni_batch_step_held(const omni_batch *b, omni_batch_state *h, omni_state *const *s,
                          const omni_inputs *const *in, omni_outputs *out, omni_batch_signals *sig, int *rc,
                          unsigned active)
{
#if OMNI_LANE_KERNEL
    unsigned lanes = 0u, rehold = 0u;
    for (int l = 0; l < b->count; l++) {
        if (!(active & (1u << l)))
            continue;
        const omni_model *m = b->model[l];
        if (!(m->n == 3 ? inputs_fit(in[l], 3) : omni_inputs_fit(m, in[l]))) {
            rc[l] = OMNI_ERR_INPUT;
            continue;
        }
        const unsigned bit = 1u << l;
        if ((h->held | h->parked) & bit && held_takes(b, s[l], in[l], l)) {
            if (!(h->held & bit))
                rehold |= bit; /* (parked by an earlier step: held again) */
            lanes |= bit;
            continue;
        }
        if (h->held & bit) { /* released to step alone, and parked to be held again */
            release_lane(h, s[l], l);
            h->parked |= bit;
        }
        omni_control_fitted(m, s[l], in[l]);
        omni_outputs mine;
        omni_outputs *o = out != NULL ? &out[l] : sig != NULL ? &mine : NULL;
        rc[l] = advance(m, s[l], in[l], o, 0);
        if (sig != NULL)
            signals_of(sig, l, o);
    }
    hold_lanes(b, h, s, rehold);
    h->parked &= ~rehold;
    if (lanes != 0u)
        held_step(b, h, s, in, out, sig, rc, lanes);
#else
    (void)h;
    omni_outputs mine[OMNI_BATCH_LANES];
    omni_outputs *o = out != NULL ? out : sig != NULL ? mine : NULL;
    omni_batch_step_observed(b, s, in, o, rc, active);
    for (int l = 0; l < b->count && sig != NULL; l++)
        if ((active & (1u << l)) && rc[l] != OMNI_ERR_INPUT)
            signals_of(sig, l, &o[l]);
#endif
}

#endif /* !OMNI_RT32 */

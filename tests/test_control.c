/* SPDX-License-Identifier: MIT */
/* The discrete controller: encoder, PID with anti-windup, ramp, open loop, none, coast;
 * the per-wheel drive modes (speed, off, current). */
#include <string.h>

#include "suites.h"
#include "test_util.h"

START_TEST(first_tick_pid_output)
{
    omni_params p;
    omni_model m;
    omni_default_params(&p, 3);
    omni_state s;
    omni_inputs in;
    start_at_rest(&m, &p, &s, &in);
    in.frame = OMNI_FRAME_WHEELS;
    in.setpoint[0] = OMNI_R(1.0); /* rad/s at the wheel: 12 rad/s at the motor */
    omni_control(&m, &s, &in);
    /* e = 12, u = kp e + ki T e = 1.2 + 0.12, inside the supply: integrator takes ki T e. */
    ck_assert_near(omni_to_double(s.voltage_cmd[0]), 0.1 * 12 + 10.0 * 1e-3 * 12, TOL(1e-12, 1e-6));
    ck_assert_near(omni_to_double(s.integral[0]), 10.0 * 1e-3 * 12, TOL(1e-12, 1e-7));
    ck_assert_near(omni_to_double(s.voltage_cmd[1]), 0.0, 0.0);
}
END_TEST

START_TEST(saturated_pid_does_not_wind_up)
{
    omni_params p;
    omni_model m;
    omni_default_params(&p, 3);
    omni_state s;
    omni_inputs in;
    start_at_rest(&m, &p, &s, &in);
    in.frame = OMNI_FRAME_WHEELS;
    in.setpoint[0] = OMNI_R(1000.0);
    omni_control(&m, &s, &in);
    ck_assert_near(omni_to_double(s.voltage_cmd[0]), 24.0, 0.0);
    ck_assert_near(omni_to_double(s.integral[0]), 0.0, 0.0);
    ck_assert_uint_ne(s.flags & OMNI_FLAG_SATURATED, 0);
}
END_TEST

START_TEST(encoder_measures_whole_counts)
{
    omni_params p;
    omni_model m;
    omni_default_params(&p, 3);
    p.wheel[0].normal = p.wheel[1].normal = p.wheel[2].normal = OMNI_R(0.0); /* in the air */
    p.controller_type = OMNI_CONTROLLER_NONE;
    omni_state s;
    omni_inputs in;
    start_at_rest(&m, &p, &s, &in);
    in.voltage[0] = OMNI_R(12.0);
    for (int k = 0; k < 200; k++)
        omni_step(&m, &s, &in);
    omni_control(&m, &s, &in);
    /* The measured speed is a whole number of counts per period. */
    double per_count = 2.0 * TEST_PI / (2000.0 * 1e-3);
    double n = omni_to_double(s.motor_meas[0]) / per_count;
    ck_assert_near(n, round(n), TOL(1e-9, 1e-4));
    ck_assert_near(omni_to_double(s.motor_meas[0]), 12.0 * omni_to_double(s.wheel[0]), per_count + 1.0);
}
END_TEST

START_TEST(encoder_counter_wraps)
{
    omni_params p;
    omni_model m;
    omni_default_params(&p, 3);
    p.wheel[0].normal = OMNI_R(0.0);
    p.controller_type = OMNI_CONTROLLER_NONE;
    omni_state s;
    omni_inputs in;
    start_at_rest(&m, &p, &s, &in);
    in.voltage[0] = OMNI_R(12.0);
    for (int k = 0; k < 100; k++)
        omni_step(&m, &s, &in);
    double reference = omni_to_double(s.motor_meas[0]);
    /* Move the counter just below the wrap: the measured speed is unchanged. */
    omni_state wrapped = s;
    uint32_t shift = 0xFFFFFFF0u - s.enc_count[0];
    wrapped.enc_count[0] += shift;
    wrapped.enc_prev[0] += shift;
    omni_state plain = s;
    for (int k = 0; k < 40; k++) {
        omni_step(&m, &wrapped, &in);
        omni_step(&m, &plain, &in);
    }
    ck_assert_uint_lt(wrapped.enc_count[0], 0x100000u); /* it did wrap */
    ck_assert_near(omni_to_double(wrapped.motor_meas[0]), omni_to_double(plain.motor_meas[0]), 0.0);
    ck_assert_msg(reference > 0.0, "motor turns");
}
END_TEST

START_TEST(ramp_keeps_direction)
{
    omni_params p;
    omni_model m;
    omni_default_params(&p, 3);
    p.accel_limit = OMNI_R(2.0);
    omni_state s;
    omni_inputs in;
    start_at_rest(&m, &p, &s, &in);
    in.setpoint[0] = OMNI_R(1.0);
    in.setpoint[1] = OMNI_R(0.5);
    for (int k = 0; k < 100; k++) /* 0.1 s: 0.2 m/s on the largest component */
        omni_step(&m, &s, &in);
    omni_control(&m, &s, &in);
    ck_assert_near(omni_to_double(s.command[0]), 2.0 * 0.101, TOL(1e-9, 1e-6));
    ck_assert_near(omni_to_double(s.command[1]), 0.5 * omni_to_double(s.command[0]), TOL(1e-12, 1e-7));
    for (int k = 0; k < 1000; k++)
        omni_step(&m, &s, &in);
    ck_assert_near(omni_to_double(s.command[0]), 1.0, 0.0);
    ck_assert_near(omni_to_double(s.command[1]), 0.5, 0.0);
}
END_TEST

START_TEST(open_loop_feeds_back_emf)
{
    omni_params p;
    omni_model m;
    omni_default_params(&p, 3);
    p.controller_type = OMNI_CONTROLLER_OPEN_LOOP;
    omni_state s;
    omni_inputs in;
    start_at_rest(&m, &p, &s, &in);
    in.frame = OMNI_FRAME_WHEELS;
    in.setpoint[2] = OMNI_R(20.0);
    omni_control(&m, &s, &in);
    ck_assert_near(omni_to_double(s.voltage_cmd[2]), 0.0302 * 12 * 20.0, TOL(1e-12, 1e-5));
}
END_TEST

START_TEST(disabled_drive_coasts)
{
    omni_params p;
    omni_model m;
    paper_params(&p);
    make_model(&m, &p);
    run_result r;
    ck_assert_int_eq(run_constant(&m, 1.0, 0, 0, 1.5, 10, &r), OMNI_OK);
    omni_inputs in;
    omni_inputs_init(&m, &in);
    in.setpoint[0] = OMNI_R(1.0);
    in.enabled = 0;
    omni_outputs out;
    for (int k = 0; k < 200; k++)
        omni_step(&m, &r.s, &in);
    omni_control(&m, &r.s, &in);
    omni_observe(&m, &r.s, &in, &out);
    ck_assert_uint_eq(out.flags & OMNI_FLAG_ENABLED, 0);
    for (int i = 0; i < 3; i++) {
        ck_assert_near(omni_to_double(out.current[i]), 0.0, 0.0);
        ck_assert_near(omni_to_double(out.power), 0.0, 1e-12);
    }
    ck_assert_msg(r.s.vel[0] > OMNI_R(0.9), "a coasting robot rolls on (vx %g)", omni_to_double(r.s.vel[0]));
}
END_TEST

/* Every numeric field of omni_inputs, one at a time, NaN or infinite: refused
 * by each entry point, the state untouched (in every build: in fixed point
 * the check's flags are combined differently from float's NaN sums). */
START_TEST(non_finite_input_is_refused)
{
    omni_params p;
    omni_model m;
    omni_default_params(&p, 3);
    omni_state s, before;
    omni_inputs good;
    start_at_rest(&m, &p, &s, &good);
    good.setpoint[0] = OMNI_R(0.5);
    for (int k = 0; k < 20; k++)
        ck_assert_int_eq(omni_step(&m, &s, &good), OMNI_OK);
    enum { FIELDS = 6 + 3 * 3 };
    for (int f = 0; f < 2 * FIELDS; f++) {
        omni_inputs in = good;
        const omni_real bad = omni_from_double(f < FIELDS ? (double)NAN : -(double)INFINITY);
        const int field = f % FIELDS, wheel = (field - 6) % 3;
        if (field < 2)
            in.force[field] = bad;
        else if (field == 2)
            in.torque = bad;
        else if (field < 6)
            in.load[field - 3] = bad;
        else if (field < 9)
            in.setpoint[wheel] = bad;
        else if (field < 12)
            in.voltage[wheel] = bad;
        else
            in.current_set[wheel] = bad;
        before = s;
        ck_assert_msg(omni_step(&m, &s, &in) == OMNI_ERR_INPUT, "field %d (%s) not refused by omni_step", field,
                      f < FIELDS ? "NaN" : "-inf");
        ck_assert_int_eq(omni_control(&m, &s, &in), OMNI_ERR_INPUT);
        ck_assert_int_eq(omni_advance(&m, &s, &in), OMNI_ERR_INPUT);
        ck_assert_int_eq(memcmp(&before, &s, sizeof s), 0);
    }
    ck_assert_int_eq(omni_step(&m, &s, &good), OMNI_OK);
}
END_TEST

/* ---- per-wheel drive modes ------------------------------------------------- */

/* Default robot with every wheel in the air (no traction, b = 0): a wheel's
 * speed then answers to its motor torque alone, J dw/dt = eta G k_t I. */
static void air_params(omni_params *p, double inductance)
{
    omni_default_params(p, 3);
    for (int i = 0; i < 3; i++)
        p->wheel[i].normal = OMNI_R(0.0);
    p->inductance = omni_from_double(inductance);
}

/* omni_control, omni_observe, omni_advance: the signals at the step's start. */
static void step_observed(const omni_model *m, omni_state *s, const omni_inputs *in, omni_outputs *out)
{
    ck_assert_int_eq(omni_control(m, s, in), OMNI_OK);
    omni_observe(m, s, in, out);
    ck_assert_int_eq(omni_advance(m, s, in), OMNI_OK);
}

START_TEST(off_wheel_coasts_while_the_others_drive)
{
    /* The paper's robot at 1 m/s, then wheel 1 off: no current, no torque,
     * and it keeps rolling with the ground while the other two keep driving:
     * its slip stays below 3 mm/s (measured 1.3 mm/s, while the robot
     * settles; its ground speed is 0.87 m/s, which a braked wheel would
     * slip by). */
    omni_params p;
    omni_model m;
    paper_params(&p);
    make_model(&m, &p);
    run_result r;
    ck_assert_int_eq(run_constant(&m, 1.0, 0, 0, 1.5, 10, &r), OMNI_OK);
    omni_inputs in;
    omni_inputs_init(&m, &in);
    in.setpoint[0] = OMNI_R(1.0);
    in.drive[0] = OMNI_DRIVE_OFF;
    omni_outputs out;
    double worst_slip = 0.0;
    for (int k = 0; k < 500; k++) {
        step_observed(&m, &r.s, &in, &out);
        ck_assert_near(omni_to_double(out.current[0]), 0.0, 0.0);
        ck_assert_near(omni_to_double(out.torque[0]), 0.0, 0.0);
        ck_assert_near(omni_to_double(r.s.voltage_cmd[0]), 0.0, 0.0);
        ck_assert_uint_ne(out.flags & OMNI_FLAG_ENABLED, 0); /* the others are driven */
        ck_assert_msg(out.current[1] != OMNI_R(0.0), "wheel 2 is still driven");
        if (fabs(omni_to_double(out.slip[0])) > worst_slip)
            worst_slip = fabs(omni_to_double(out.slip[0]));
    }
    /* rolling: r w within a slip of the ground speed along the wheel */
    double v_t = -sin(TEST_PI / 3) * omni_to_double(r.s.vel[0]) + cos(TEST_PI / 3) * omni_to_double(r.s.vel[1]) +
                 omni_to_double(p.wheel[0].distance) * omni_to_double(r.s.vel[2]);
    ck_assert_msg(fabs(v_t) > 0.5, "the robot still moves (ground speed at wheel 1: %g m/s)", v_t);
    ck_assert_near(omni_to_double(r.s.wheel[0]) * omni_to_double(p.wheel[0].radius), v_t, 3e-3);
    ck_assert_msg(worst_slip < 3e-3, "the coasting wheel slips by %g m/s", worst_slip);
}
END_TEST

START_TEST(off_wheel_in_the_air_keeps_its_speed)
{
    /* Spun up to 20 rad/s and then switched off, a wheel in the air keeps its
     * speed (no bearing friction, no traction): it coasts, it is not braked.
     * With inductance its current decays with L_a/R_a = 0.27 ms. */
    for (int inductive = 0; inductive < 2; inductive++) {
        omni_params p;
        omni_model m;
        air_params(&p, inductive ? 8.2e-5 : 0.0);
        omni_state s;
        omni_inputs in;
        omni_outputs out;
        start_at_rest(&m, &p, &s, &in);
        in.frame = OMNI_FRAME_WHEELS;
        for (int i = 0; i < 3; i++)
            in.setpoint[i] = OMNI_R(20.0);
        for (int k = 0; k < 500; k++)
            step_observed(&m, &s, &in, &out);
        in.drive[0] = OMNI_DRIVE_OFF;
        for (int k = 0; k < 20; k++) /* 20 ms: 73 time constants */
            step_observed(&m, &s, &in, &out);
        const double w_off = omni_to_double(s.wheel[0]);
        for (int k = 0; k < 1000; k++) {
            step_observed(&m, &s, &in, &out);
            ck_assert_near(omni_to_double(out.current[0]), 0.0, inductive ? TOL3(1e-12, 1e-9, 1e-8) : 0.0);
        }
        ck_assert_near(w_off, 20.0, 0.5);
        ck_assert_near(omni_to_double(s.wheel[0]), w_off, inductive ? TOL3(1e-9, 1e-4, 1e-6) : 0.0);
        ck_assert_near(omni_to_double(s.wheel[1]), 20.0, 0.5); /* still under its controller */
    }
}
END_TEST

START_TEST(current_mode_holds_its_set_point)
{
    /* Wheel 1 in current mode at 2 A in the air: I = 2 A (exactly without
     * inductance; with it, after the L_a/R_a = 0.27 ms rise, to 1e-9 A), torque k_t I,
     * the wheel accelerating at eta G k_t I / J = 237 rad/s^2, and
     * U = k_e G w + R_a I. Until the back-EMF leaves no room in the supply:
     * then U = 24 V, OMNI_FLAG_SATURATED, I = (24 - k_e G w) / R_a, and the
     * wheel ends at the no-load speed 24 / (k_e G) = 66.2 rad/s. */
    for (int inductive = 0; inductive < 2; inductive++) {
        omni_params p;
        omni_model m;
        const double La = inductive ? 8.2e-5 : 0.0;
        air_params(&p, La);
        omni_state s;
        omni_inputs in;
        omni_outputs out;
        start_at_rest(&m, &p, &s, &in);
        in.drive[0] = OMNI_DRIVE_CURRENT;
        in.current_set[0] = OMNI_R(2.0);
        const double kt = 0.0302, ke = 0.0302, R = 0.299, G = 12.0, J = 4e-4 + 144.0 * 1.42e-5;
        const double accel = 0.8 * G * kt * 2.0 / J, tau = La / R;
        double worst = 0.0;
        for (int k = 0; k < 150; k++) {
            step_observed(&m, &s, &in, &out);
            if (k >= 20) { /* 20 ms: 73 electrical time constants (the integrator
                              damps the rise by 0.19 a step: 1e-14 left) */
                double off = fabs(omni_to_double(out.current[0]) - 2.0);
                worst = off > worst ? off : worst;
            }
            ck_assert_near(omni_to_double(out.torque[0]), kt * omni_to_double(out.current[0]), TOL(1e-15, 1e-7));
            ck_assert_near(omni_to_double(out.voltage[0]), ke * G * omni_to_double(out.wheel[0]) + R * 2.0,
                           TOL(1e-12, 1e-5));
            ck_assert_uint_eq(out.flags & (OMNI_FLAG_SATURATED | OMNI_FLAG_CURRENT_LIMITED), 0);
        }
        const double t = 0.150;
        const double w_expected = accel * (t - tau);
        ck_assert_near(worst, 0.0, inductive ? TOL3(1e-9, 1e-5, 1e-6) : 0.0);
        ck_assert_near(omni_to_double(s.wheel[0]), w_expected, TOL(1e-9, 1e-4) * w_expected);
        ck_assert_near(omni_to_double(s.wheel[1]), 0.0, 0.5); /* the others held at 0 by their PIDs */

        /* the supply: about 0.27 s in, and on to the no-load speed */
        for (int k = 150; k < 1500; k++)
            step_observed(&m, &s, &in, &out);
        ck_assert_near(omni_to_double(out.voltage[0]), 24.0, 0.0);
        ck_assert_uint_ne(out.flags & OMNI_FLAG_SATURATED, 0);
        /* (fixed: the 32-bit kernel's voltages resolve 7.6e-6 V, QF_U, and at
         * the no-load speed the current is the difference of two of them over
         * R = 0.3 ohm: 2.5e-5 A a count) */
        ck_assert_near(omni_to_double(out.current[0]), (24.0 - ke * G * omni_to_double(out.wheel[0])) / R,
                       TOL3(1e-9, 1e-4, 5e-5));
        ck_assert_near(omni_to_double(out.wheel[0]), 24.0 / (ke * G), 1e-6 * 66.2);
    }
}
END_TEST

START_TEST(current_limit_clamps_the_current_set_point)
{
    /* With motor.current_limit 1.5 A, a set-point beyond it is clamped (and
     * OMNI_FLAG_CURRENT_LIMITED says so); one within it is not touched. */
    for (int inductive = 0; inductive < 2; inductive++) {
        omni_params p;
        omni_model m;
        air_params(&p, inductive ? 8.2e-5 : 0.0);
        p.current_limit = OMNI_R(1.5);
        const double set[3] = {2.0, -2.0, 1.0}, expected[3] = {1.5, -1.5, 1.0};
        for (int c = 0; c < 3; c++) {
            omni_state s;
            omni_inputs in;
            omni_outputs out;
            start_at_rest(&m, &p, &s, &in);
            in.drive[1] = OMNI_DRIVE_CURRENT;
            in.current_set[1] = omni_from_double(set[c]);
            for (int k = 0; k < 20; k++)
                step_observed(&m, &s, &in, &out);
            ck_assert_near(omni_to_double(out.current[1]), expected[c], inductive ? TOL3(1e-9, 1e-5, 1e-6) : 0.0);
            ck_assert_uint_eq(out.flags & OMNI_FLAG_CURRENT_LIMITED, c < 2 ? OMNI_FLAG_CURRENT_LIMITED : 0u);
        }
    }
}
END_TEST

/* Switches wheel 1, spinning in the air, out of speed mode into mode (off or
 * current) for 300 ms and back: while out, its PID neither runs nor keeps any
 * state; back, it starts from a zero integrator and derivative, so its first
 * output is Kp e + Ki T_c e + the derivative of that one tick. */
static void pid_starts_clean_after(int mode)
{
    omni_params p;
    omni_model m;
    air_params(&p, 0.0);
    p.kd = OMNI_R(1e-4);
    omni_state s;
    omni_inputs in;
    omni_outputs out;
    start_at_rest(&m, &p, &s, &in);
    in.frame = OMNI_FRAME_WHEELS;
    in.setpoint[0] = OMNI_R(20.0);
    in.setpoint[1] = OMNI_R(10.0);
    for (int k = 0; k < 300; k++)
        step_observed(&m, &s, &in, &out);
    ck_assert_msg(s.integral[0] != OMNI_R(0.0), "the integrator holds the voltage that keeps 20 rad/s");
    in.drive[0] = (unsigned char)mode;
    in.current_set[0] = OMNI_R(0.3); /* (current mode) the wheel runs away from its set speed */
    for (int k = 0; k < 300; k++) {
        step_observed(&m, &s, &in, &out);
        ck_assert_near(omni_to_double(s.integral[0]), 0.0, 0.0);
        ck_assert_near(omni_to_double(s.deriv[0]), 0.0, 0.0);
        ck_assert_near(omni_to_double(s.voltage_cmd[0]), 0.0, 0.0);
        ck_assert_msg(s.integral[1] != OMNI_R(0.0), "wheel 2's controller runs on");
    }
    in.drive[0] = OMNI_DRIVE_SPEED;
    const double previous = omni_to_double(s.motor_meas[0]);
    ck_assert_int_eq(omni_control(&m, &s, &in), OMNI_OK);
    const double e = omni_to_double(s.motor_set[0]) - omni_to_double(s.motor_meas[0]);
    const double kp = 0.1, ki = 10.0, Tc = 1e-3, kd = 1e-4, Tf = 0.002;
    const double deriv = -kd * (omni_to_double(s.motor_meas[0]) - previous) / (Tf + Tc);
    ck_assert_near(omni_to_double(s.integral[0]), ki * Tc * e, TOL(1e-12, 1e-5));
    ck_assert_near(omni_to_double(s.deriv[0]), deriv, TOL(1e-12, 1e-5));
    ck_assert_near(omni_to_double(s.voltage_cmd[0]), kp * e + ki * Tc * e + deriv, TOL(1e-12, 1e-5));
    ck_assert_int_eq(omni_advance(&m, &s, &in), OMNI_OK);
    /* and the wheel settles on its set speed again */
    for (int k = 0; k < 500; k++)
        step_observed(&m, &s, &in, &out);
    ck_assert_near(omni_to_double(s.wheel[0]), 20.0, 0.3);
}

START_TEST(switching_out_of_speed_mode_and_back_does_not_wind_up)
{
    pid_starts_clean_after(OMNI_DRIVE_CURRENT);
    pid_starts_clean_after(OMNI_DRIVE_OFF);
}
END_TEST

START_TEST(enabled_flag_follows_the_driven_wheels)
{
    /* OMNI_FLAG_ENABLED: some wheel is not off. enabled = 0 turns every
     * driver off, also one in current mode. */
    omni_params p;
    omni_model m;
    omni_default_params(&p, 3);
    omni_state s;
    omni_inputs in;
    omni_outputs out;
    start_at_rest(&m, &p, &s, &in);
    in.drive[0] = in.drive[1] = in.drive[2] = OMNI_DRIVE_OFF;
    step_observed(&m, &s, &in, &out);
    ck_assert_uint_eq(out.flags & OMNI_FLAG_ENABLED, 0);
    in.drive[2] = OMNI_DRIVE_CURRENT;
    in.current_set[2] = OMNI_R(3.0);
    step_observed(&m, &s, &in, &out);
    ck_assert_uint_ne(out.flags & OMNI_FLAG_ENABLED, 0);
    ck_assert_near(omni_to_double(out.current[2]), 3.0, 0.0);
    in.enabled = 0;
    step_observed(&m, &s, &in, &out);
    ck_assert_uint_eq(out.flags & OMNI_FLAG_ENABLED, 0);
    ck_assert_near(omni_to_double(out.current[2]), 0.0, 0.0);
    ck_assert_near(omni_to_double(out.power), 0.0, 0.0);
}
END_TEST

START_TEST(bad_drive_inputs_are_refused)
{
    /* A non-finite current set-point or an unknown drive mode: OMNI_ERR_INPUT
     * from each entry point, the state untouched (also with the drivers
     * disabled, where neither would be used). */
    omni_params p;
    omni_model m;
    omni_default_params(&p, 3);
    omni_state s, before;
    omni_inputs good;
    start_at_rest(&m, &p, &s, &good);
    good.setpoint[0] = OMNI_R(0.5);
    for (int k = 0; k < 50; k++)
        ck_assert_int_eq(omni_step(&m, &s, &good), OMNI_OK);
    for (int c = 0; c < 8; c++) {
        omni_inputs in = good;
        in.enabled = c >= 4 ? 0 : 1;
        switch (c % 4) {
        case 0:
            in.drive[2] = OMNI_DRIVE_CURRENT;
            in.current_set[2] = omni_from_double((double)NAN);
            break;
        case 1:
            in.current_set[0] = omni_from_double((double)INFINITY); /* refused even in speed mode */
            break;
        case 2:
            in.drive[1] = OMNI_DRIVE_CURRENT + 1;
            break;
        default:
            in.drive[0] = 255;
            break;
        }
        before = s;
        ck_assert_int_eq(omni_step(&m, &s, &in), OMNI_ERR_INPUT);
        ck_assert_int_eq(omni_control(&m, &s, &in), OMNI_ERR_INPUT);
        ck_assert_int_eq(omni_advance(&m, &s, &in), OMNI_ERR_INPUT);
        ck_assert_int_eq(memcmp(&before, &s, sizeof s), 0);
    }
    ck_assert_int_eq(omni_step(&m, &s, &good), OMNI_OK);
}
END_TEST

Suite *suite_control(void)
{
    Suite *s = suite_create("control");
    TCase *tc = tcase_create("pid");
    tcase_add_test(tc, first_tick_pid_output);
    tcase_add_test(tc, saturated_pid_does_not_wind_up);
    tcase_add_test(tc, open_loop_feeds_back_emf);
    tcase_add_test(tc, disabled_drive_coasts);
    tcase_add_test(tc, non_finite_input_is_refused);
    suite_add_tcase(s, tc);
    tc = tcase_create("encoder");
    tcase_add_test(tc, encoder_measures_whole_counts);
    tcase_add_test(tc, encoder_counter_wraps);
    suite_add_tcase(s, tc);
    tc = tcase_create("setpoint");
    tcase_add_test(tc, ramp_keeps_direction);
    suite_add_tcase(s, tc);
    tc = tcase_create("drive_modes");
    tcase_add_test(tc, off_wheel_coasts_while_the_others_drive);
    tcase_add_test(tc, off_wheel_in_the_air_keeps_its_speed);
    tcase_add_test(tc, current_mode_holds_its_set_point);
    tcase_add_test(tc, current_limit_clamps_the_current_set_point);
    tcase_add_test(tc, switching_out_of_speed_mode_and_back_does_not_wind_up);
    tcase_add_test(tc, enabled_flag_follows_the_driven_wheels);
    tcase_add_test(tc, bad_drive_inputs_are_refused);
    suite_add_tcase(s, tc);
    return s;
}

/* SPDX-License-Identifier: MIT */
/* The discrete controller: encoder, PID with anti-windup, ramp, open loop, none, coast. */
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

START_TEST(non_finite_input_is_refused)
{
    omni_params p;
    omni_model m;
    omni_default_params(&p, 3);
    omni_state s, before;
    omni_inputs in;
    start_at_rest(&m, &p, &s, &in);
    in.setpoint[1] = omni_from_double((double)NAN);
    before = s;
    ck_assert_int_eq(omni_step(&m, &s, &in), OMNI_ERR_INPUT);
    ck_assert_int_eq(memcmp(&before, &s, sizeof s), 0);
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
    return s;
}

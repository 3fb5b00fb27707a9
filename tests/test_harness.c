/* SPDX-License-Identifier: MIT */
/* The firmware test harness: tests/harness/firmware.c, an integer PI speed
 * loop with a current limit behind a HAL, run against the library's plant
 * (controller type "none": the firmware writes the terminal voltages). */
#include <stdlib.h>
#include <string.h>

#include "harness/firmware.h"
#include "suites.h"
#include "test_util.h"

/* Gains equal to the library's default PID (kp 0.1 V s/rad, ki 10 V/rad on
 * motor speed) in the firmware's units: one count/s is 2 pi / 2000 rad/s and
 * one duty step 24 V / 32767. The current limit's constants: foldback 0.15 V
 * per A of excess per tick (half the excess corrected per tick through the
 * 0.299 ohm armature), back-EMF k_e = 0.0302 V s/rad (0.1295 duty per count/s),
 * resistance 0.4082 duty per mA. */
static const fw_config default_config = {110, 11, 0, 52, 8490, 26754};

/* The board: the plant behind the HAL. */
typedef struct {
    const omni_model *m;
    omni_state *s;
    omni_inputs *in;
    omni_outputs out; /* at the last tick, as the ADC sampled it */
} board;

static uint16_t board_encoder(void *ctx, int channel)
{
    const board *b = ctx;
    return (uint16_t)omni_encoder_count(b->s, channel); /* a 16-bit timer */
}

static int32_t board_current(void *ctx, int channel)
{
    const board *b = ctx;
    return (int32_t)lround(omni_to_double(b->out.current[channel]) * 1000.0);
}

static void board_pwm(void *ctx, int channel, int16_t duty)
{
    board *b = ctx;
    b->in->voltage[channel] = omni_from_double(((double)duty * omni_to_double(b->m->p.supply) / FW_DUTY_MAX));
}

/* Motor-side rad/s to counts/s of the board's encoder. */
static int32_t counts_per_s(const omni_model *m, double motor_rad_s)
{
    return (int32_t)lround(motor_rad_s * m->p.cpr / (2.0 * TEST_PI));
}

typedef void (*step_hook)(const omni_model *m, const omni_state *s, const omni_outputs *out, void *arg);

/* Runs ticks firmware periods; hook (may be NULL) sees every simulation step. */
static void run(board *b, fw_state *fw, int ticks, step_hook hook, void *arg)
{
    for (int t = 0; t < ticks; t++) {
        omni_observe(b->m, b->s, b->in, &b->out);
        fw_tick(fw);
        for (int k = 0; k < b->m->steps_per_tick; k++) {
            ck_assert_int_eq(omni_step(b->m, b->s, b->in), OMNI_OK);
            if (hook != NULL) {
                omni_outputs o;
                omni_observe(b->m, b->s, b->in, &o);
                hook(b->m, b->s, &o, arg);
            }
        }
    }
}

static void setup_board(board *b, omni_model *m, omni_state *s, omni_inputs *in, const omni_params *p)
{
    make_model(m, p);
    omni_reset(m, s);
    omni_inputs_init(m, in);
    memset(b, 0, sizeof *b);
    b->m = m;
    b->s = s;
    b->in = in;
}

static fw_hal hal_of(board *b)
{
    fw_hal hal = {board_encoder, board_current, board_pwm, b};
    return hal;
}

/* Step response, wheels in the air: motor 1 from rest to 300 rad/s.
 * Spec: 10-90 % rise within 20 ms, overshoot under 2 %, and from 150 ms on
 * within 1 % of the set speed (the encoder's resolution at 1 kHz is 1000
 * counts/s, 3.1 rad/s, so that is the firmware's measurement, averaged). */
START_TEST(step_response_within_spec)
{
    omni_params p;
    omni_default_params(&p, 3);
    for (int i = 0; i < 3; i++)
        p.wheel[i].normal = OMNI_R(0.0);
    p.controller_type = OMNI_CONTROLLER_NONE;
    omni_model m;
    omni_state s;
    omni_inputs in;
    board b;
    setup_board(&b, &m, &s, &in, &p);
    fw_state fw;
    fw_hal hal = hal_of(&b);
    fw_init(&fw, &hal, &default_config, 3);
    const double target = 300.0;
    fw_set_speed(&fw, 0, counts_per_s(&m, target));
    double t10 = -1, t90 = -1, peak = 0, sum = 0;
    int late = 0;
    for (int t = 0; t < 300; t++) {
        run(&b, &fw, 1, NULL, NULL);
        double w = omni_to_double(OMNI_MUL(p.gear_ratio, s.wheel[0])), time = (t + 1) * 1e-3;
        if (t10 < 0 && w >= 0.1 * target)
            t10 = time;
        if (t90 < 0 && w >= 0.9 * target)
            t90 = time;
        peak = fmax(peak, w);
        if (time >= 0.15) {
            sum += w;
            late++;
            ck_assert_msg(fabs(w - target) <= 0.01 * target + 3.2, "t %.3f s: %.2f rad/s", time, w);
        }
    }
    ck_assert_msg(t10 >= 0 && t90 >= 0 && t90 - t10 <= 0.020, "rise %g s to %g s", t10, t90);
    ck_assert_msg(peak <= 1.02 * target, "overshoot: peak %.2f rad/s", peak);
    ck_assert_near(sum / late, target, 0.01 * target);
    ck_assert_int_eq(fw.ch[1].duty, 0); /* the others were not asked to move */
}
END_TEST

typedef struct {
    double limit, worst, max_slip;
    double t;
    int samples;
} limit_watch;

static void watch_current(const omni_model *m, const omni_state *s, const omni_outputs *out, void *arg)
{
    limit_watch *w = arg;
    (void)s;
    w->t += omni_to_double(m->p.dt);
    if (w->t < 0.010) /* the first ticks, before the foldback has built up */
        return;
    for (int i = 0; i < m->n; i++) {
        w->worst = fmax(w->worst, fabs(omni_to_double(out->current[i])));
        w->max_slip = fmax(w->max_slip, fabs(omni_to_double(out->slip[i])));
    }
    w->samples++;
}

/* The paper's robot commanded to 2 m/s from rest: wheels 1 and 2 spin up
 * against their traction and slip hard. With an 8 A limit (holding the
 * traction alone takes 2.6 A) the spin-up is current limited for tens of
 * ticks, and the current stays within 8 A + 10 % at every 0.1 ms (the plant is
 * stepped at 0.1 ms, ten steps per tick) after the first 10 ms. The margin is
 * the window's error: the speed it is computed from is resolved to 1000
 * counts/s at 1 kHz, 0.095 V of back-EMF, 0.32 A. */
START_TEST(current_limit_respected_while_slipping)
{
    omni_params p;
    paper_params(&p);
    p.controller_type = OMNI_CONTROLLER_NONE;
    p.dt = OMNI_R(1e-4);
    omni_model m;
    omni_state s;
    omni_inputs in;
    board b;
    setup_board(&b, &m, &s, &in, &p);
    fw_config cfg = default_config;
    cfg.current_limit_ma = 8000;
    fw_state fw;
    fw_hal hal = hal_of(&b);
    fw_init(&fw, &hal, &cfg, 3);
    omni_real body[3] = {OMNI_R(2.0), OMNI_R(0.0), OMNI_R(0.0)}, wheel[OMNI_MAX_WHEELS];
    omni_inverse_kinematics(&m, body, wheel);
    for (int i = 0; i < 3; i++)
        fw_set_speed(&fw, i, counts_per_s(&m, omni_to_double(OMNI_MUL(wheel[i], p.gear_ratio))));
    limit_watch w = {8.0, 0, 0, 0, 0};
    run(&b, &fw, 1000, watch_current, &w);
    ck_assert_msg(w.max_slip > 0.3, "the wheels should slip (largest slip %g m/s)", w.max_slip);
    ck_assert_msg(fw.limit_events > 20, "the limit acted in %u ticks only", fw.limit_events);
    ck_assert_msg(w.worst <= 1.1 * w.limit, "current reached %.2f A (limit %.1f A)", w.worst, w.limit);
    ck_assert_msg(s.vel[0] > OMNI_R(1.0), "the robot still accelerates (vx %g m/s after 1 s)",
                  omni_to_double(s.vel[0]));
}
END_TEST

/* The plant's 32-bit counter (and so the firmware's 16-bit view) placed just
 * below its wrap: the firmware's outputs are the same, tick for tick. */
START_TEST(encoder_wrap_around_is_handled)
{
    omni_params p;
    omni_default_params(&p, 3);
    for (int i = 0; i < 3; i++)
        p.wheel[i].normal = OMNI_R(0.0);
    p.controller_type = OMNI_CONTROLLER_NONE;
    omni_model m;
    omni_state s[2];
    omni_inputs in[2];
    board b[2];
    fw_state fw[2];
    fw_hal hal[2];
    for (int k = 0; k < 2; k++) {
        setup_board(&b[k], &m, &s[k], &in[k], &p);
        if (k == 1)
            for (int i = 0; i < 3; i++)
                s[k].enc_count[i] = s[k].enc_prev[i] = 0xFFFFFF00u - 1000u * (uint32_t)i;
        hal[k] = hal_of(&b[k]);
        fw_init(&fw[k], &hal[k], &default_config, 3);
        fw_set_speed(&fw[k], 0, counts_per_s(&m, 400.0));
        fw_set_speed(&fw[k], 1, counts_per_s(&m, -250.0)); /* backwards through the wrap */
        fw_set_speed(&fw[k], 2, counts_per_s(&m, 30.0));
    }
    uint32_t first = omni_encoder_count(&s[1], 0);
    for (int t = 0; t < 400; t++) {
        run(&b[0], &fw[0], 1, NULL, NULL);
        run(&b[1], &fw[1], 1, NULL, NULL);
        for (int i = 0; i < 3; i++) {
            ck_assert_int_eq(fw[0].ch[i].duty, fw[1].ch[i].duty);
            ck_assert_int_eq(fw[0].ch[i].meas_cps, fw[1].ch[i].meas_cps);
        }
    }
    ck_assert_msg(omni_encoder_count(&s[1], 0) < first, "counter 1 should have wrapped past 2^32");
    ck_assert_msg(omni_encoder_count(&s[0], 1) > 0x80000000u, "counter 2 should have wrapped below 0");
    ck_assert_near(omni_to_double(OMNI_MUL(p.gear_ratio, s[1].wheel[0])), 400.0, 0.02 * 400.0);
}
END_TEST

/* Wheel 3 off the ground (normal force 0) while the robot turns on the spot:
 * the lifted wheel still follows its set speed and has no traction; its
 * current averages to zero (under 0.1 A) and stays under 1 A: the encoder's
 * resolution at 1 kHz (1000 counts/s) dithers the measured speed by one step,
 * which kp turns into +-0.16 V, +-0.5 A; the controller neither saturates nor
 * winds up. */
START_TEST(lifted_wheel_stays_under_control)
{
    omni_params p;
    paper_params(&p);
    p.wheel[2].normal = OMNI_R(0.0);
    p.wheel[0].normal = p.wheel[1].normal = omni_from_double(0.5 * omni_to_double(p.mass) * omni_to_double(p.gravity));
    p.controller_type = OMNI_CONTROLLER_NONE;
    omni_model m;
    omni_state s;
    omni_inputs in;
    board b;
    setup_board(&b, &m, &s, &in, &p);
    fw_state fw;
    fw_hal hal = hal_of(&b);
    fw_init(&fw, &hal, &default_config, 3);
    omni_real body[3] = {OMNI_R(0.0), OMNI_R(0.0), OMNI_R(2.0)}, wheel[OMNI_MAX_WHEELS];
    omni_inverse_kinematics(&m, body, wheel);
    for (int i = 0; i < 3; i++)
        fw_set_speed(&fw, i, counts_per_s(&m, omni_to_double(OMNI_MUL(wheel[i], p.gear_ratio))));
    run(&b, &fw, 500, NULL, NULL);
    double set = omni_to_double(wheel[2]), mean = 0.0;
    for (int t = 0; t < 200; t++) {
        run(&b, &fw, 1, NULL, NULL);
        ck_assert_near(omni_to_double(s.wheel[2]), set, 0.02 * fabs(set) + 0.3);
        mean += omni_to_double(b.out.current[2]) / 200.0;
        ck_assert_msg(fabs(omni_to_double(b.out.current[2])) < 1.0, "lifted wheel draws %g A",
                      omni_to_double(b.out.current[2]));
        ck_assert_msg(abs(fw.ch[2].duty) < FW_DUTY_MAX, "lifted wheel's output saturated");
        ck_assert_near(omni_to_double(b.out.force[2]), 0.0, 0.0); /* no traction in the air */
    }
    ck_assert_msg(fabs(mean) < 0.1, "lifted wheel's mean current %g A", mean);
    ck_assert_msg(abs(fw.ch[2].integral_q8) < (FW_DUTY_MAX << 8) / 2, "integrator wound up");
}
END_TEST

Suite *suite_harness(void)
{
    Suite *s = suite_create("harness");
    TCase *tc = tcase_create("firmware");
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, step_response_within_spec);
    tcase_add_test(tc, current_limit_respected_while_slipping);
    tcase_add_test(tc, encoder_wrap_around_is_handled);
    tcase_add_test(tc, lifted_wheel_stays_under_control);
    suite_add_tcase(s, tc);
    return s;
}

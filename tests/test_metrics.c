/* SPDX-License-Identifier: MIT */
/* Metrics of a run (include/omnisim/metrics.h): trajectories with known answers, fed sample by
 * sample, and a real PID run checked against its own recorded trajectory. */
#include <stdlib.h>
#include <string.h>

#include <omnisim/metrics.h>

#include "suites.h"
#include "test_util.h"

#define DT 0.001

/* Feeds a synthetic trajectory: set-point sp(t) on vx, response vx = y(t), pose as given. */
typedef double (*signal_fn)(double t);

static void feed(const omni_model *m, omni_metrics_acc *acc, omni_state *s, long k, double vx, const double sp[3],
                 const double pose[3])
{
    omni_inputs in;
    omni_outputs out;
    omni_inputs_init(m, &in);
    memset(&out, 0, sizeof out);
    s->step = (uint64_t)k;
    s->vel[0] = omni_from_double(vx);
    for (int j = 0; j < 3; j++) {
        in.setpoint[j] = omni_from_double(sp[j]);
        s->pose[j] = omni_from_double(pose[j]);
    }
    out.t = omni_time(m, s);
    for (int j = 0; j < 3; j++) {
        out.pose[j] = s->pose[j];
        out.vel[j] = s->vel[j];
    }
    omni_metrics_step(acc, m, &in, &out);
}

static void synthetic_model(omni_model *m, omni_state *s)
{
    omni_params p;
    paper_params(&p);
    p.dt = omni_from_double(DT);
    make_model(m, &p);
    omni_reset(m, s);
}

static const double TAU = 0.1;

START_TEST(first_order_rise_and_settling)
{
    /* y = 1 - exp(-t/tau) after a unit step at 0, then a step down to 0 at 0.5 s:
     * rise time tau ln 9 on both; settling (2 %) tau ln 50 on the first (the worst). */
    omni_model m;
    omni_state s;
    omni_metrics_acc acc;
    omni_metrics r;
    synthetic_model(&m, &s);
    const double duration = 1.0, zero[3] = {0, 0, 0};
    omni_metrics_init(&acc, &m, omni_from_double(duration));
    double y_at_half = 1.0 - exp(-0.5 / TAU), window_sum = 0.0;
    int window_n = 0;
    for (long k = 0; k <= 1000; k++) {
        double t = (double)k * DT;
        double sp = t < 0.5 - 1e-9 ? 1.0 : 0.0;
        double y = t < 0.5 - 1e-9 ? 1.0 - exp(-t / TAU) : y_at_half * exp(-(t - 0.5) / TAU);
        double spv[3] = {sp, 0, 0};
        feed(&m, &acc, &s, k, y, spv, zero);
        if (t >= 0.9 * duration - 0.5 * DT) {
            window_sum += sp - y;
            window_n++;
        }
    }
    omni_metrics_finish(&acc, &m, &s, &r);
    ck_assert_int_eq(r.axes, 3);
    ck_assert_near(omni_to_double(r.rise_time[0]), TAU * log(9.0), 2e-5);
    ck_assert_near(omni_to_double(r.settling_time[0]), TAU * log(50.0), 2e-5);
    ck_assert_near(omni_to_double(r.overshoot[0]), 0.0, 1e-12);
    ck_assert_near(omni_to_double(r.steady_state_error[0]), window_sum / window_n, TOL(1e-12, 1e-6));
    ck_assert_int_eq(window_n, 101);
    /* vy and omega were never stepped */
    ck_assert(isnan(omni_to_double(r.rise_time[1])) && isnan(omni_to_double(r.settling_time[2])) &&
              isnan(omni_to_double(r.overshoot[1])));
    ck_assert_near(omni_to_double(r.steady_state_error[1]), 0.0, 1e-15);
}
END_TEST

START_TEST(first_order_that_never_reaches_the_band)
{
    /* The same response cut at 0.3 s: 90 % reached (0.23 s), the 2 % band not (0.39 s). */
    omni_model m;
    omni_state s;
    omni_metrics_acc acc;
    omni_metrics r;
    synthetic_model(&m, &s);
    const double zero[3] = {0, 0, 0}, sp[3] = {2.0, 0, 0};
    omni_metrics_init(&acc, &m, OMNI_R(0.3));
    for (long k = 0; k <= 300; k++)
        feed(&m, &acc, &s, k, 2.0 * (1.0 - exp(-(double)k * DT / TAU)), sp, zero);
    omni_metrics_finish(&acc, &m, &s, &r);
    ck_assert_near(omni_to_double(r.rise_time[0]), TAU * log(9.0), 2e-5);
    ck_assert(isnan(omni_to_double(r.settling_time[0])));
}
END_TEST

START_TEST(second_order_overshoot)
{
    /* Underdamped unit step response, zeta 0.3, wn 20 rad/s, step of 1.5 m/s:
     * overshoot 100 exp(-zeta pi / sqrt(1 - zeta^2)) %; settling where the envelope of the
     * samples last leaves the 2 % band (found here by brute force on a fine grid). */
    const double zeta = 0.3, wn = 20.0, wd = wn * sqrt(1.0 - zeta * zeta), size = 1.5;
    omni_model m;
    omni_state s;
    omni_metrics_acc acc;
    omni_metrics r;
    synthetic_model(&m, &s);
    const double zero[3] = {0, 0, 0}, sp[3] = {size, 0, 0};
    omni_metrics_init(&acc, &m, OMNI_R(2.0));
#define STEP2(t)                                                                                                       \
    (size * (1.0 - exp(-zeta * wn * (t)) * (cos(wd * (t)) + zeta / sqrt(1.0 - zeta * zeta) * sin(wd * (t)))))
    for (long k = 0; k <= 2000; k++)
        feed(&m, &acc, &s, k, STEP2((double)k * DT), sp, zero);
    omni_metrics_finish(&acc, &m, &s, &r);
    ck_assert_near(omni_to_double(r.overshoot[0]), 100.0 * exp(-zeta * TEST_PI / sqrt(1.0 - zeta * zeta)), 0.01);
    double last_out = 0.0, t10 = -1, t90 = -1;
    for (double t = 0.0; t <= 2.0; t += 1e-6) {
        double y = STEP2(t);
        if (fabs(y - size) > 0.02 * size)
            last_out = t;
        if (t10 < 0 && y >= 0.1 * size)
            t10 = t;
        if (t90 < 0 && y >= 0.9 * size)
            t90 = t;
    }
    ck_assert_near(omni_to_double(r.settling_time[0]), last_out, 1e-4);
    ck_assert_near(omni_to_double(r.rise_time[0]), t90 - t10, 1e-4);
#undef STEP2
}
END_TEST

START_TEST(path_error_and_heading_drift_against_the_command)
{
    /* Commanded (1 m/s, 0, 1 rad/s) for 1 s: the reference pose runs along a unit circle,
     * (sin t, 1 - cos t); the robot stays at the origin. Largest distance at t = 1:
     * 2 sin(1/2); heading drift 0 - 1 rad. */
    omni_model m;
    omni_state s;
    omni_metrics_acc acc;
    omni_metrics r;
    synthetic_model(&m, &s);
    const double zero[3] = {0, 0, 0}, sp[3] = {1.0, 0, 1.0};
    omni_metrics_init(&acc, &m, OMNI_R(1.0));
    for (long k = 0; k <= 1000; k++)
        feed(&m, &acc, &s, k, 0.0, sp, zero);
    omni_metrics_finish(&acc, &m, &s, &r);
    ck_assert_near(omni_to_double(r.path_error), 2.0 * sin(0.5), TOL(1e-12, 1e-6));
    ck_assert_near(omni_to_double(r.heading_drift), -1.0, TOL(1e-12, 1e-6));

    /* A robot that follows the circle exactly has no path error. */
    omni_metrics_init(&acc, &m, OMNI_R(1.0));
    for (long k = 0; k <= 1000; k++) {
        double t = (double)k * DT, pose[3] = {sin(t), 1.0 - cos(t), t};
        feed(&m, &acc, &s, k, 1.0, sp, pose);
    }
    omni_metrics_finish(&acc, &m, &s, &r);
    ck_assert_near(omni_to_double(r.path_error), 0.0, TOL(1e-12, 1e-6));
    ck_assert_near(omni_to_double(r.heading_drift), 0.0, TOL(1e-12, 1e-6));
}
END_TEST

START_TEST(overshooting_pid_on_a_lifted_robot)
{
    /* All wheels in the air (N = 0): each wheel is a motor and an inertia under a PI loop
     * tuned to overshoot. Commanded 40 rad/s on wheel 1, -20 on wheel 2 in the wheels frame.
     * The metrics must agree with the recorded trajectory. */
    omni_params p;
    paper_params(&p);
    for (int i = 0; i < 3; i++)
        p.wheel[i].normal = OMNI_R(0.0);
    p.kp = OMNI_R(0.02);
    p.ki = OMNI_R(20.0);
    omni_model m;
    make_model(&m, &p);
    const long steps = 1500;
    double *w1 = malloc((size_t)(steps + 1) * sizeof *w1);
    ck_assert_ptr_nonnull(w1);
    omni_state s;
    omni_inputs in;
    omni_outputs out;
    omni_metrics_acc acc;
    omni_metrics r;
    omni_reset(&m, &s);
    omni_inputs_init(&m, &in);
    in.frame = OMNI_FRAME_WHEELS;
    in.setpoint[0] = OMNI_R(40.0);
    in.setpoint[1] = OMNI_R(-20.0);
    omni_metrics_init(&acc, &m, omni_from_double((double)steps * omni_to_double(p.dt)));
    double peak_current = 0.0, peak_slip[3] = {0, 0, 0};
    for (long k = 0;; k++) {
        omni_control(&m, &s, &in);
        omni_observe(&m, &s, &in, &out);
        omni_metrics_step(&acc, &m, &in, &out);
        w1[k] = omni_to_double(s.wheel[0]);
        for (int i = 0; i < 3; i++) {
            peak_current = fmax(peak_current, fabs(omni_to_double(out.current[i])));
            peak_slip[i] = fmax(peak_slip[i], fabs(omni_to_double(out.slip[i])));
        }
        if (k == steps)
            break;
        ck_assert_int_eq(omni_advance(&m, &s, &in), OMNI_OK);
    }
    omni_metrics_finish(&acc, &m, &s, &r);
    ck_assert_int_eq(r.frame, OMNI_FRAME_WHEELS);
    ck_assert_int_eq(r.axes, 3);
    double peak = 0.0;
    for (long k = 0; k <= steps; k++)
        peak = fmax(peak, w1[k]);
    ck_assert_msg(peak > 40.0 * 1.05, "the loop overshoots (peak %g rad/s)", peak);
    ck_assert_near(omni_to_double(r.overshoot[0]), 100.0 * (peak - 40.0) / 40.0, TOL(1e-9, 1e-4));
    /* settled: inside the 2 % band from the settling time on, outside just before */
    long settle_k = (long)ceil(omni_to_double(OMNI_DIV(r.settling_time[0], p.dt)) - 1e-9);
    for (long k = settle_k; k <= steps; k++)
        ck_assert_msg(fabs(w1[k] - 40.0) <= 0.8, "outside the band at t = %g", (double)k * omni_to_double(p.dt));
    ck_assert_msg(fabs(w1[settle_k - 1] - 40.0) > 0.8, "settling time %g is late", omni_to_double(r.settling_time[0]));
    ck_assert(r.rise_time[0] > OMNI_R(0.0) && r.rise_time[0] < r.settling_time[0]);
    ck_assert(isnan(omni_to_double(r.rise_time[2]))); /* wheel 3 not commanded */
    ck_assert_near(omni_to_double(r.energy), omni_to_double(s.energy.electrical), 0.0);
    ck_assert(r.energy > OMNI_R(0.0));
    ck_assert_near(omni_to_double(r.peak_current), peak_current, 0.0);
    for (int i = 0; i < 3; i++)
        ck_assert_near(omni_to_double(r.peak_slip[i]), peak_slip[i], 0.0);
    free(w1);
}
END_TEST

START_TEST(paper_fig5_metrics)
{
    /* The paper's experiment: vx reaches 2 m/s after about 1.41 s of sliding (docs/model.md, validation case 4);
     * the robot yaws to about -0.27 rad, and the commanded path (straight ahead) is lost. */
    omni_params p;
    paper_params(&p);
    omni_model m;
    make_model(&m, &p);
    omni_state s;
    omni_inputs in;
    omni_outputs out;
    omni_metrics_acc acc;
    omni_metrics r;
    omni_reset(&m, &s);
    omni_inputs_init(&m, &in);
    in.setpoint[0] = OMNI_R(2.0);
    omni_metrics_init(&acc, &m, OMNI_R(3.0));
    for (long k = 0;; k++) {
        omni_control(&m, &s, &in);
        omni_observe(&m, &s, &in, &out);
        omni_metrics_step(&acc, &m, &in, &out);
        if (k == 3000)
            break;
        ck_assert_int_eq(omni_advance(&m, &s, &in), OMNI_OK);
    }
    omni_metrics_finish(&acc, &m, &s, &r);
    ck_assert(r.rise_time[0] > OMNI_R(0.8 * 1.41) && r.rise_time[0] < OMNI_R(1.41));
    ck_assert(r.settling_time[0] > OMNI_R(1.3) && r.settling_time[0] < OMNI_R(2.0));
    ck_assert(fabs(omni_to_double(r.steady_state_error[0])) < 0.02);
    ck_assert_near(omni_to_double(r.heading_drift), omni_to_double(s.pose[2]),
                   TOL(1e-12, 1e-6)); /* commanded omega 0 */
    ck_assert(r.path_error > OMNI_R(1.0));
    ck_assert(r.peak_slip[0] > OMNI_R(1.0) && r.peak_slip[1] > OMNI_R(1.0) && r.peak_slip[2] < OMNI_R(0.1));
}
END_TEST

/* The inputs of lane l at step k for the lanes' metrics: set-point steps up
 * and down on every axis, turning commands (the reference's cos and sin),
 * lanes 5 to 7 in the wheels frame, lane 3 sitting some steps out, lane 4
 * switching frames (those samples ignored). */
static void lanes_inputs(int l, long k, omni_inputs *in)
{
    const long phase = k / 300 + l;
    in->frame = l >= 5 || (l == 4 && k >= 900 && k < 1000) ? OMNI_FRAME_WHEELS : OMNI_FRAME_LOCAL;
    if (in->frame == OMNI_FRAME_LOCAL) {
        in->setpoint[0] = omni_from_double(phase % 3 == 0 ? 1.2 : -0.4);
        in->setpoint[1] = omni_from_double(phase % 2 == 0 ? 0.5 : 0.0);
        in->setpoint[2] = omni_from_double(l % 2 == 0 ? 0.8 * (double)(phase % 3 - 1) : 0.0);
    } else {
        for (int i = 0; i < 3; i++)
            in->setpoint[i] = omni_from_double((double)((phase + i) % 4) * 6.0 - 8.0);
    }
}

/* The lanes' accumulator (metrics.h) against eight omni_metrics_acc fed the
 * same samples: the same metrics, bit for bit, the last sample fed to the
 * accumulator it gives, and a lane of four wheels left to its own. */
START_TEST(lanes_equal_their_accumulators)
{
    enum { LANES = OMNI_BATCH_LANES };
    static omni_model models[LANES];
    static omni_state states[LANES];
    static omni_inputs in[LANES];
    static omni_metrics_acc alone[LANES], from_lanes;
    static omni_metrics_lanes ml;
    const omni_model *mp[LANES];
    const omni_inputs *ip[LANES];
    omni_real duration[LANES];
    for (int l = 0; l < LANES; l++) {
        omni_params p;
        paper_params(&p);
        if (l == 2)
            omni_default_params(&p, 4);
        p.mass = omni_from_double(12.0 + (double)l);
        make_model(&models[l], &p);
        mp[l] = &models[l];
        ip[l] = &in[l];
        omni_reset(&models[l], &states[l]);
        omni_inputs_init(&models[l], &in[l]);
        duration[l] = omni_from_double(2.0 + 0.1 * (double)l);
        omni_metrics_init(&alone[l], &models[l], duration[l]);
    }
    const unsigned taken = omni_metrics_lanes_init(&ml, mp, duration, 0xFFu);
    ck_assert_uint_eq(taken, 0xFBu); /* not lane 2's four wheels */
    const long steps = 2400;
    for (long k = 0; k < steps; k++) {
        static omni_batch_signals sig; /* (lanes not fed keep what they held) */
        unsigned fed = 0u;
        for (int l = 0; l < LANES; l++) {
            lanes_inputs(l, k, &in[l]);
            omni_outputs out;
            ck_assert_int_eq(omni_control(&models[l], &states[l], &in[l]), OMNI_OK);
            ck_assert_int_eq(omni_advance_observed(&models[l], &states[l], &in[l], &out), OMNI_OK);
            if (l == 3 && k % 5 == 1)
                continue;
            omni_metrics_step(&alone[l], &models[l], &in[l], &out);
            fed |= 1u << l;
            sig.t[l] = out.t;
            for (int a = 0; a < 3; a++) {
                sig.pose[a][l] = out.pose[a];
                sig.vel[a][l] = out.vel[a];
            }
            for (int i = 0; i < OMNI_MAX_WHEELS; i++) {
                sig.wheel[i][l] = out.wheel[i];
                sig.slip[i][l] = out.slip[i];
                sig.current[i][l] = out.current[i];
            }
        }
        omni_metrics_lanes_step(&ml, mp, ip, &sig, fed & taken);
    }
    int crossed = 0;
    for (int l = 0; l < LANES; l++) {
        if (!(taken & (1u << l)))
            continue;
        omni_metrics_lanes_acc(&ml, l, &from_lanes);
        ck_assert_msg(memcmp(&from_lanes, &alone[l], sizeof alone[l]) == 0, "lane %d: the accumulators differ", l);
        /* a last sample, fed to both one by one */
        omni_outputs out;
        omni_observe(&models[l], &states[l], &in[l], &out);
        omni_metrics_step(&from_lanes, &models[l], &in[l], &out);
        omni_metrics_step(&alone[l], &models[l], &in[l], &out);
        omni_metrics r_lanes, r_alone;
        omni_metrics_finish(&from_lanes, &models[l], &states[l], &r_lanes);
        omni_metrics_finish(&alone[l], &models[l], &states[l], &r_alone);
        ck_assert_msg(memcmp(&r_lanes, &r_alone, sizeof r_alone) == 0, "lane %d: the metrics differ", l);
        for (int j = 0; j < 3; j++)
            crossed += alone[l].steps[j] > 0 && alone[l].seg[j].t_low > alone[l].seg[j].t_step;
    }
    ck_assert_int_gt(crossed, 4); /* levels crossed between samples, not only at steps */
}
END_TEST

Suite *suite_metrics(void)
{
    Suite *s = suite_create("metrics");
    TCase *tc = tcase_create("known answers");
    tcase_add_test(tc, first_order_rise_and_settling);
    tcase_add_test(tc, first_order_that_never_reaches_the_band);
    tcase_add_test(tc, second_order_overshoot);
    tcase_add_test(tc, path_error_and_heading_drift_against_the_command);
    suite_add_tcase(s, tc);
    tc = tcase_create("model runs");
    tcase_add_test(tc, overshooting_pid_on_a_lifted_robot);
    tcase_add_test(tc, paper_fig5_metrics);
    tcase_add_test(tc, lanes_equal_their_accumulators);
    suite_add_tcase(s, tc);
    return s;
}

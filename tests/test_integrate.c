/* SPDX-License-Identifier: MIT */
/* The integrators: RK4's order, the default integrator against converged RK4,
 * stability at k = 1000, convergence under step halving, the reuse of W, and
 * the observation taken from the step's first evaluation. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "scenario/scenario.h"
#include "suites.h"
#include "test_util.h"

typedef struct {
    double pose[3], vel[3];
} final_state;

static final_state run_paper(int integrator, double dt, double k, int cpr, double duration)
{
    omni_params p;
    omni_model m;
    paper_params(&p);
    p.integrator = integrator;
    p.dt = omni_from_double(dt);
    p.friction_k = omni_from_double(k);
    p.cpr = cpr;
    make_model(&m, &p);
    run_result r;
    ck_assert_int_eq(run_constant(&m, 2.0, 0.0, 0.0, duration, 10.0, &r), OMNI_OK);
    final_state f;
    for (int j = 0; j < 3; j++) {
        f.pose[j] = omni_to_double(r.s.pose[j]);
        f.vel[j] = omni_to_double(r.s.vel[j]);
    }
    return f;
}

static double distance(const final_state *a, const final_state *b)
{
    double worst = 0.0;
    for (int j = 0; j < 3; j++) {
        worst = fmax(worst, fabs(a->pose[j] - b->pose[j]));
        worst = fmax(worst, fabs(a->vel[j] - b->vel[j]));
    }
    return worst;
}

/* Step of the converged RK4 reference: 1e-5 s in double. In float a reference
 * of 300 000 steps drowns in its own rounding (each pose increment of 2e-5 m is
 * rounded to an ulp of 4.8e-7 m), so there it is 1e-4 s, still converged for
 * k <= 1000 s/m to well below float accuracy. */
#define REF_DT TOL(1e-5, 1e-4)

START_TEST(rk4_is_fourth_order)
{
    /* Ideal encoder (no quantisation), a soft curve (k = 20 s/m) so that the
     * steps are in RK4's asymptotic range, and 0.2 s of the start. */
    final_state ref = run_paper(OMNI_INTEGRATOR_RK4, 1e-3 / 64, 20.0, 0, 0.2);
    final_state a = run_paper(OMNI_INTEGRATOR_RK4, 1e-3 / 2, 20.0, 0, 0.2);
    final_state b = run_paper(OMNI_INTEGRATOR_RK4, 1e-3 / 4, 20.0, 0, 0.2);
    double e1 = distance(&a, &ref), e2 = distance(&b, &ref);
#if defined(OMNI_NUM_FLOAT) || defined(OMNI_NUM_FIXED)
    /* In float, rounding (about 5e-6 here) is larger than RK4's truncation error
     * at these steps, so the order cannot show: check that both runs agree with
     * the reference to float accuracy instead (the double build checks the order).
     * In fixed point likewise: 12 800 reference steps of 2.3e-10 rounding each,
     * and dt / 64 itself rounded by 2e-6 relative. */
    ck_assert_msg(e1 < 3e-5 && e2 < 3e-5, "float/fixed: errors %.3g, %.3g", e1, e2);
    return;
#endif
    double order = log2(e1 / e2);
    /* Measured 4.75 here: 4 plus the spread of the pre-asymptotic range; below
     * h/8 a floor of ~1e-7 from the controller's discrete decisions shows. */
    ck_assert_msg(order > 3.5 && order < 5.0, "observed order %.2f (errors %.3g, %.3g)", order, e1, e2);
}
END_TEST

START_TEST(default_matches_converged_rk4)
{
    /* The benchmark's targets are 1 mm, 1e-3 rad and 1e-3 m/s. With an ideal
     * encoder the default integrator is well inside them (measured 3e-6 m). */
    final_state ref = run_paper(OMNI_INTEGRATOR_RK4, REF_DT, 100.0, 0, 3.0);
    final_state def = run_paper(OMNI_INTEGRATOR_DEFAULT, 1e-3, 100.0, 0, 3.0);
    /* Float: both runs carry their rounding, measured 1.2e-4. */
    ck_assert_msg(distance(&def, &ref) < TOL(1e-4, 5e-4), "ideal encoder: off by %g", distance(&def, &ref));
    /* With the quantising encoder of the scenario, a difference far below a
     * count still moves some counts to the neighbouring tick, and each such
     * flip kicks the controller by one count (3.1 rad/s at the motor): the
     * trajectories then separate by up to about 1 mm (measured 0.999 mm). */
    ref = run_paper(OMNI_INTEGRATOR_RK4, REF_DT, 100.0, 2000, 3.0);
    def = run_paper(OMNI_INTEGRATOR_DEFAULT, 1e-3, 100.0, 2000, 3.0);
    ck_assert_msg(distance(&def, &ref) < 2e-3, "2000-count encoder: off by %g", distance(&def, &ref));
}
END_TEST

START_TEST(default_is_stable_and_accurate_with_stiff_slip)
{
    /* k = 1000 s/m: the slip mode's time constant is ~0.1 ms, a tenth of the step. */
    final_state ref = run_paper(OMNI_INTEGRATOR_RK4, REF_DT, 1000.0, 2000, 3.0);
    final_state def = run_paper(OMNI_INTEGRATOR_DEFAULT, 1e-3, 1000.0, 2000, 3.0);
    ck_assert_msg(distance(&def, &ref) < 2e-3, "off by %g", distance(&def, &ref));
}
END_TEST

START_TEST(rk4_at_1ms_fails_where_the_default_does_not)
{
    /* Why the default integrator exists. With stiff slip (k = 1000 s/m) explicit
     * RK4 at 1 ms is unstable in the grip region; the friction curve's
     * saturation bounds the chatter, but the trajectory is wrong. With the
     * armature inductance on (L/R = 0.27 ms) it diverges outright. */
    final_state ref = run_paper(OMNI_INTEGRATOR_RK4, REF_DT, 1000.0, 2000, 3.0);
    final_state rk4 = run_paper(OMNI_INTEGRATOR_RK4, 1e-3, 1000.0, 2000, 3.0);
    ck_assert_msg(distance(&rk4, &ref) > 1e-2, "RK4 at 1 ms is off by only %g", distance(&rk4, &ref));
    omni_params p;
    omni_model m;
    paper_params(&p);
    p.integrator = OMNI_INTEGRATOR_RK4;
    p.inductance = OMNI_R(8.2e-5);
    make_model(&m, &p);
    run_result r;
    /* (9 ms in double, 4 ms in fixed point, where a stage saturates) */
    ck_assert_int_eq(run_constant(&m, 2.0, 0.0, 0.0, 1.0, 10.0, &r), OMNI_ERR_DIVERGED);
    p.integrator = OMNI_INTEGRATOR_DEFAULT;
    make_model(&m, &p);
    ck_assert_int_eq(run_constant(&m, 2.0, 0.0, 0.0, 1.0, 10.0, &r), OMNI_OK);
}
END_TEST

START_TEST(halving_the_step_converges)
{
    final_state a = run_paper(OMNI_INTEGRATOR_DEFAULT, 1e-3, 100.0, 2000, 3.0);
    final_state b = run_paper(OMNI_INTEGRATOR_DEFAULT, 5e-4, 100.0, 2000, 3.0);
    ck_assert_msg(distance(&a, &b) < 1e-3, "halving dt changed the final state by %g", distance(&a, &b));
}
END_TEST

/* The paper's run on the command of run_constant, with W factored afresh at
 * every step when fresh_w (the cache emptied), or kept while it serves. */
static final_state run_paper_w(int fresh_w, int cpr, long *factorisations)
{
    omni_params p;
    omni_model m;
    omni_state s;
    omni_inputs in;
    paper_params(&p);
    p.cpr = cpr;
    start_at_rest(&m, &p, &s, &in);
    in.setpoint[0] = OMNI_R(2.0);
    for (int k = 0; k < 3000; k++) {
        if (fresh_w)
            s.w_cache.g = OMNI_R(0.0);
        ck_assert_int_eq(omni_step(&m, &s, &in), OMNI_OK);
    }
    *factorisations = (long)s.w_cache.factorizations;
    final_state f;
    for (int j = 0; j < 3; j++) {
        f.pose[j] = omni_to_double(s.pose[j]);
        f.vel[j] = omni_to_double(s.vel[j]);
    }
    return f;
}

START_TEST(keeping_w_changes_the_run_by_far_less_than_its_error)
{
    /* A W-method is second order with any W; the default keeps W while each
     * wheel's entry moves by less than 2 % and factors it again otherwise.
     * With an ideal encoder (no count flips) the run must match the one with
     * W factored at every step far inside the integrator's own error against
     * converged RK4 (measured 1e-5 m), while factoring much less often. */
    long kept, fresh;
    final_state a = run_paper_w(0, 0, &kept), b = run_paper_w(1, 0, &fresh);
    ck_assert_msg(distance(&a, &b) < TOL(5e-6, 1e-4), "keeping W moved the run by %g", distance(&a, &b));
    ck_assert_msg(fresh >= 3000, "W factored only %ld times with the cache emptied at every step", fresh);
    ck_assert_msg(kept < fresh / 2, "W factored %ld times of 3000", kept);
}
END_TEST

START_TEST(w_is_factored_again_for_another_model)
{
    /* A state moved to a model with other constants (here the armature
     * resistance, which the Jacobian's wheel rows hold) must not keep the
     * old model's W. */
    omni_params p;
    omni_model a, b;
    omni_state s;
    omni_inputs in;
    paper_params(&p);
    start_at_rest(&a, &p, &s, &in);
    p.resistance = OMNI_MUL(p.resistance, OMNI_R(0.5));
    make_model(&b, &p);
    ck_assert_uint_ne(a.jacobian_key, b.jacobian_key);
    /* nor one whose constants differ in sign only: a wheel turned half round
     * (its slip direction's x and y, and so its rows' entries, negated) */
    omni_params q;
    omni_model mirrored;
    paper_params(&q);
    q.wheel[0].angle += OMNI_PI;
    make_model(&mirrored, &q);
    ck_assert_uint_ne(a.jacobian_key, mirrored.jacobian_key);
    in.setpoint[0] = OMNI_R(1.0);
    for (int k = 0; k < 2000; k++)
        ck_assert_int_eq(omni_step(&a, &s, &in), OMNI_OK);
    /* steady by now (the set speed is reached after about 0.8 s): W is kept */
    uint32_t before = s.w_cache.factorizations;
    ck_assert_int_eq(omni_step(&a, &s, &in), OMNI_OK);
    ck_assert_uint_eq(s.w_cache.factorizations, before);
    ck_assert_int_eq(omni_step(&b, &s, &in), OMNI_OK);
    ck_assert_uint_eq(s.w_cache.factorizations, before + 1);
}
END_TEST

START_TEST(w_is_factored_again_when_a_drive_changes_mode)
{
    /* The cached W is keyed on each wheel's effective drive mode: switching
     * the idling wheel 3 of a steady run from speed to off, from off to
     * current mode and back to speed factors W again each time, even where
     * the driver's dU/dw is the same in both modes (off and an unclamped
     * current loop both move U with the back-EMF); disabling every driver
     * does too. Between the switches, W is kept. */
    omni_params p;
    omni_model m;
    omni_state s;
    omni_inputs in;
    paper_params(&p);
    p.cpr = 0; /* no encoder chatter: a steady run is steady */
    start_at_rest(&m, &p, &s, &in);
    in.setpoint[0] = OMNI_R(1.0);
    for (int k = 0; k < 2000; k++)
        ck_assert_int_eq(omni_step(&m, &s, &in), OMNI_OK);
    const int modes[4] = {OMNI_DRIVE_OFF, OMNI_DRIVE_CURRENT, OMNI_DRIVE_SPEED, -1};
    for (int c = 0; c < 4; c++) {
        uint32_t before = s.w_cache.factorizations;
        ck_assert_int_eq(omni_step(&m, &s, &in), OMNI_OK);
        ck_assert_uint_eq(s.w_cache.factorizations, before);
        if (modes[c] < 0)
            in.enabled = 0;
        else
            in.drive[2] = (unsigned char)modes[c];
        ck_assert_int_eq(omni_step(&m, &s, &in), OMNI_OK);
        ck_assert_msg(s.w_cache.factorizations == before + 1, "switch %d: W factored %u times, not once", c,
                      (unsigned)(s.w_cache.factorizations - before));
        for (int k = 0; k < 20; k++) /* settle again */
            ck_assert_int_eq(omni_step(&m, &s, &in), OMNI_OK);
    }
}
END_TEST

START_TEST(carried_heading_trig_keeps_unit_length_in_a_long_turn)
{
    /* The step turns the heading's cos and sin from step to step; in a
     * steady turn their rounding has one sign and, uncorrected, shrank the
     * pair (and with it every world-frame velocity) by 7.5e-3 in 300 s in
     * float. 300 s at 0.3 rad/s, ideal encoder. */
    omni_params p;
    omni_model m;
    omni_state s;
    omni_inputs in;
    paper_params(&p);
    p.cpr = 0;
    start_at_rest(&m, &p, &s, &in);
    in.setpoint[0] = OMNI_R(1.0);
    in.setpoint[2] = OMNI_R(0.3);
    for (int k = 0; k < 300000; k++)
        ck_assert_int_eq(omni_step(&m, &s, &in), OMNI_OK);
    double c = omni_to_double(s.trig.c), sn = omni_to_double(s.trig.s), heading = omni_to_double(s.pose[2]);
    ck_assert_msg(fabs(c * c + sn * sn - 1.0) < TOL(1e-12, 1e-6), "|(cos, sin)|^2 - 1 = %g", c * c + sn * sn - 1.0);
    ck_assert_near(c, cos(heading), TOL(1e-9, 1e-3));
    ck_assert_near(sn, sin(heading), TOL(1e-9, 1e-3));
}
END_TEST

/* omega, the wheel speeds and the slips every 1 ms of a scenario run with the
 * given integrator and step, into the arrays (one entry a millisecond). */
static void sample_scenario(const scenario *sc, int integrator, double dt, double *omega, double (*wheel)[3],
                            double (*slip)[3])
{
    omni_params p = sc->params;
    p.integrator = integrator;
    p.dt = omni_from_double(dt);
    omni_model m;
    make_model(&m, &p);
    omni_state s;
    omni_inputs in;
    omni_reset(&m, &s);
    omni_inputs_init(&m, &in);
    const long every = lround(1e-3 / dt), steps = lround(sc->duration / dt);
    double next_event = -INFINITY;
    for (long k = 0;; k++) {
        const double t = (double)k * dt;
        if (t + 1e-9 >= next_event) { /* as omnisim run does */
            scenario_inputs_at(sc, t, &in);
            next_event = scenario_next_event(sc, t);
        }
        ck_assert_int_eq(omni_control(&m, &s, &in), OMNI_OK);
        if (k % every == 0) {
            omni_outputs out;
            omni_observe(&m, &s, &in, &out);
            const long row = k / every;
            omega[row] = omni_to_double(s.vel[2]);
            for (int i = 0; i < 3; i++) {
                wheel[row][i] = omni_to_double(s.wheel[i]);
                slip[row][i] = omni_to_double(out.slip[i]);
            }
        }
        if (k == steps)
            return;
        ck_assert_int_eq(omni_advance(&m, &s, &in), OMNI_OK);
    }
}

START_TEST(hard_stop_within_the_targets)
{
    /* scenarios/hard_stop.ini does what its comment says (in the converged
     * reference, for 0.3 s after the stop: wheel 2 slides above 1 m/s and
     * wheel 3 above 0.5 m/s while wheel 1 passes through grip; the robot
     * spins up to 2.8 rad/s until wheel 3 catches the floor at about 4.93 s),
     * and the default integrator at the scenario's 1 ms stays within 1e-3
     * rad/s and 2e-2 rad/s on a wheel of the reference throughout (measured
     * 2.6e-4 and 6.1e-3; float 3.2e-4 against its reference at 1e-4 s,
     * Q31.32 2.9e-4; with ROS2's large gamma at every substep it was 3.3e-3
     * and 1.9e-2). */
    char path[4096], err[4096];
    snprintf(path, sizeof path, "%s/scenarios/hard_stop.ini", source_root());
    scenario *sc = malloc(sizeof *sc);
    ck_assert_ptr_nonnull(sc);
    ck_assert_msg(scenario_load(sc, path, NULL, 0, err, sizeof err) == 0, "%s", err);
    const long rows = lround(sc->duration / 1e-3) + 1;
    double *omega = malloc(2 * (size_t)rows * sizeof *omega);
    double(*wheel)[3] = malloc(2 * (size_t)rows * sizeof *wheel), (*slip)[3] = malloc(2 * (size_t)rows * sizeof *slip);
    ck_assert(omega != NULL && wheel != NULL && slip != NULL);
    sample_scenario(sc, OMNI_INTEGRATOR_RK4, REF_DT, omega, wheel, slip);
    sample_scenario(sc, OMNI_INTEGRATOR_DEFAULT, 1e-3, omega + rows, wheel + rows, slip + rows);

    double worst_omega = 0.0, worst_wheel = 0.0, peak = 0.0, peak_t = 0.0, slide2 = 1e9, slide3 = 1e9;
    int through_grip = 0;
    for (long k = 0; k < rows; k++) {
        worst_omega = fmax(worst_omega, fabs(omega[rows + k] - omega[k]));
        for (int i = 0; i < 3; i++)
            worst_wheel = fmax(worst_wheel, fabs(wheel[rows + k][i] - wheel[k][i]));
        const double t = 1e-3 * (double)k;
        if (t > 4.5 && omega[k] > peak) {
            peak = omega[k];
            peak_t = t;
        }
        if (t >= 4.51 && t <= 4.8) {
            slide2 = fmin(slide2, fabs(slip[k][1]));
            slide3 = fmin(slide3, fabs(slip[k][2]));
        }
        through_grip |= t > 4.5 && t < 4.6 && k > 0 && slip[k - 1][0] < 0.0 && slip[k][0] >= 0.0;
    }
    ck_assert_msg(slide2 > 1.0 && slide3 > 0.5, "after the stop wheels 2 and 3 slide at %.3f and %.3f m/s", slide2,
                  slide3);
    ck_assert_msg(through_grip, "wheel 1's slip does not pass through 0 after the stop");
    ck_assert_msg(fabs(peak - 2.8) < 0.1 && fabs(peak_t - 4.94) < 0.02, "omega peaks at %.3f rad/s at %.3f s", peak,
                  peak_t);
    fprintf(stderr, "hard stop at 1 ms: omega %.3g rad/s, wheel %.3g rad/s\n", worst_omega, worst_wheel);
    ck_assert_msg(worst_omega <= 1e-3, "omega within %.3g rad/s of the reference", worst_omega);
    ck_assert_msg(worst_wheel <= 2e-2, "a wheel within %.3g rad/s of the reference", worst_wheel);
    free(omega);
    free(wheel);
    free(slip);
    free(sc);
}
END_TEST

START_TEST(non_finite_state_ends_the_step_as_diverged)
{
    /* A NaN in the state makes every error estimate NaN: the default
     * integrator must give up at its smallest substep (not loop), and both
     * integrators report divergence and keep the state as it was. */
    for (int integrator = 0; integrator < 2; integrator++) {
        omni_params p;
        omni_model m;
        omni_state s;
        omni_inputs in;
        paper_params(&p);
        p.integrator = integrator == 0 ? OMNI_INTEGRATOR_DEFAULT : OMNI_INTEGRATOR_RK4;
        start_at_rest(&m, &p, &s, &in);
        in.setpoint[0] = OMNI_R(1.0);
        for (int k = 0; k < 100; k++)
            ck_assert_int_eq(omni_step(&m, &s, &in), OMNI_OK);
        s.wheel[1] = omni_from_double((double)NAN);
        omni_state before = s;
        ck_assert_int_eq(omni_control(&m, &s, &in), OMNI_OK);
        before = s;
        ck_assert_int_eq(omni_advance(&m, &s, &in), OMNI_ERR_DIVERGED);
        /* the physical state as it was (the integrator's W cache may have moved) */
        int same = memcmp(before.pose, s.pose, sizeof s.pose) == 0 && memcmp(before.vel, s.vel, sizeof s.vel) == 0 &&
                   memcmp(before.enc_count, s.enc_count, sizeof s.enc_count) == 0 &&
                   memcmp(&before.energy, &s.energy, sizeof s.energy) == 0 && before.step == s.step &&
                   s.wheel[0] == before.wheel[0] && isnan(omni_to_double(s.wheel[1])) && s.wheel[2] == before.wheel[2];
        ck_assert_msg(same, "integrator %d changed the state it rejected", integrator);
        /* the default integrator counts the substeps it rejected for it (none before) */
        ck_assert_msg(integrator == 0 ? s.nonfinite_substeps > 0 : s.nonfinite_substeps == 0,
                      "integrator %d: %llu substeps counted non-finite", integrator,
                      (unsigned long long)s.nonfinite_substeps);
        ck_assert(before.nonfinite_substeps == 0);
    }
}
END_TEST

START_TEST(advance_observed_matches_observe_then_advance)
{
    /* The same outputs, bit for bit, as omni_observe before omni_advance, and
     * the same states after, for both integrators and with the inductance on. */
    for (int variant = 0; variant < 3; variant++) {
        omni_params p;
        omni_model m;
        omni_state a, b;
        omni_inputs in;
        paper_params(&p);
        p.integrator = variant == 1 ? OMNI_INTEGRATOR_RK4 : OMNI_INTEGRATOR_DEFAULT;
        p.inductance = omni_from_double(variant == 2 ? 8.2e-5 : 0.0);
        start_at_rest(&m, &p, &a, &in);
        b = a;
        in.setpoint[0] = OMNI_R(1.5);
        in.setpoint[2] = OMNI_R(2.0);
        for (int k = 0; k < 600; k++) {
            omni_outputs oa, ob;
            memset(&oa, 0, sizeof oa);
            memset(&ob, 0, sizeof ob);
            ck_assert_int_eq(omni_control(&m, &a, &in), OMNI_OK);
            ck_assert_int_eq(omni_control(&m, &b, &in), OMNI_OK);
            omni_observe(&m, &a, &in, &oa);
            ck_assert_int_eq(omni_advance(&m, &a, &in), OMNI_OK);
            ck_assert_int_eq(omni_advance_observed(&m, &b, &in, &ob), OMNI_OK);
            ck_assert_msg(memcmp(&oa, &ob, sizeof oa) == 0, "variant %d step %d: outputs differ", variant, k);
            ck_assert_msg(memcmp(a.pose, b.pose, sizeof a.pose) == 0 && memcmp(a.vel, b.vel, sizeof a.vel) == 0 &&
                              memcmp(a.wheel, b.wheel, sizeof a.wheel) == 0,
                          "variant %d step %d: states differ", variant, k);
        }
    }
}
END_TEST

#if defined(OMNI_NUM_FIXED)
/* The fixed-point build's 32-bit kernel (lib/integrate_q.c) takes the paper
 * robot's steps: W is factored by it (its part of the cache is current), and
 * its run stays within 1e-4 m and 1e-4 m/s of the Q31.32 kernel's, which
 * takes every step once omni_q_model.usable is cleared. */
START_TEST(the_32_bit_kernel_takes_the_common_robots_steps)
{
    omni_params p;
    omni_model m;
    omni_state a, b;
    omni_inputs in;
    paper_params(&p);
    start_at_rest(&m, &p, &a, &in);
    ck_assert_int_eq(m.q.usable, 1);
    in.setpoint[0] = OMNI_R(2.0);
    omni_model reference = m;
    reference.q.usable = 0;
    omni_reset(&reference, &b);
    for (int k = 0; k < 3000; k++) {
        ck_assert_int_eq(omni_step(&m, &a, &in), OMNI_OK);
        ck_assert_int_eq(omni_step(&reference, &b, &in), OMNI_OK);
    }
    ck_assert_uint_eq(a.w_cache.q.factorization, a.w_cache.factorizations);
    ck_assert_int_ne(a.w_cache.q.g, 0);
    ck_assert_uint_ne(b.w_cache.q.factorization, b.w_cache.factorizations); /* (never converted) */
    for (int j = 0; j < 3; j++) {
        ck_assert_near(omni_to_double(a.pose[j]), omni_to_double(b.pose[j]), 1e-4);
        ck_assert_near(omni_to_double(a.vel[j]), omni_to_double(b.vel[j]), 1e-4);
    }
    /* they are different arithmetic: the runs are not the same bits */
    ck_assert(a.pose[0] != b.pose[0] || a.pose[1] != b.pose[1]);
}
END_TEST

/* A step with a value beyond the kernel's formats (a wheel at 200 rad/s, its
 * format holds 128) is the Q31.32 kernel's, from the same state: the very
 * step that kernel takes. */
START_TEST(a_step_beyond_the_kernels_formats_is_the_q31_32_kernels)
{
    omni_params p;
    omni_model m;
    omni_state a, b;
    omni_inputs in;
    paper_params(&p);
    p.cpr = 0;
    start_at_rest(&m, &p, &a, &in);
    omni_model reference = m;
    reference.q.usable = 0;
    a.wheel[0] = OMNI_R(200.0);
    b = a;
    ck_assert_int_eq(omni_step(&m, &a, &in), OMNI_OK);
    ck_assert_int_eq(omni_step(&reference, &b, &in), OMNI_OK);
    ck_assert(memcmp(a.pose, b.pose, sizeof a.pose) == 0 && memcmp(a.vel, b.vel, sizeof a.vel) == 0);
    ck_assert(memcmp(a.wheel, b.wheel, sizeof a.wheel) == 0 && memcmp(&a.energy, &b.energy, sizeof a.energy) == 0);
    ck_assert_uint_eq(a.substeps, b.substeps);
}
END_TEST

/* The kernel's drive train in each mode against dynamics.h's drive_train
 * (omni_observe of the same state with omni_q_model.usable cleared): random
 * wheel speeds, body velocities and modes (speed with held voltages, off,
 * current mode with set currents inside and beyond the current limit and the
 * supply, enabled = 0), a current limit or none. The same flags and limits
 * acting; voltages within 2e-5 V and currents within 1e-4 A (the kernel's
 * QF_U and QF_I resolve 7.6e-6, and a current is a voltage over 0.3 ohm),
 * the power within 0.02 W (QF_P: 2e-3 W). */
START_TEST(the_32_bit_kernels_drive_modes_are_drive_trains)
{
    omni_params p;
    paper_params(&p);
    uint32_t rng = 12345u;
    int modes_seen[3] = {0, 0, 0}, limited = 0, saturated = 0, factored_once = 0;
    for (int trial = 0; trial < 4000; trial++) {
        p.current_limit = trial % 2 ? OMNI_R(8.0) : OMNI_R(0.0);
        omni_model m;
        omni_state s;
        omni_inputs in;
        start_at_rest(&m, &p, &s, &in);
        omni_model reference = m;
        reference.q.usable = 0;
        for (int j = 0; j < 3; j++)
            s.vel[j] = omni_from_double(((double)((rng = rng * 1664525u + 1013904223u) >> 8) / 16777216.0 - 0.5) *
                                        (j < 2 ? 4.0 : 6.0));
        for (int i = 0; i < 3; i++) {
            const double u = (double)((rng = rng * 1664525u + 1013904223u) >> 8) / 16777216.0;
            s.wheel[i] = omni_from_double((u - 0.5) * 120.0);
            in.drive[i] = (unsigned char)((rng = rng * 1664525u + 1013904223u) >> 30) % 3u;
            in.current_set[i] = omni_from_double((u - 0.3) * 60.0);
            s.voltage_cmd[i] = omni_from_double((0.7 - u) * 40.0);
        }
        in.enabled = trial % 7 != 0;
        omni_outputs a, b;
        omni_observe(&m, &s, &in, &a);
        omni_observe(&reference, &s, &in, &b);
        ck_assert_msg(a.flags == b.flags, "trial %d: flags 0x%x against drive_train's 0x%x", trial, a.flags, b.flags);
        for (int i = 0; i < 3; i++) {
            ck_assert_msg(fabs(omni_to_double(a.voltage[i]) - omni_to_double(b.voltage[i])) <= 2e-5,
                          "trial %d wheel %d (mode %d): %.7f V against %.7f V", trial, i, in.drive[i],
                          omni_to_double(a.voltage[i]), omni_to_double(b.voltage[i]));
            ck_assert_msg(fabs(omni_to_double(a.current[i]) - omni_to_double(b.current[i])) <= 1e-4,
                          "trial %d wheel %d (mode %d): %.7f A against %.7f A", trial, i, in.drive[i],
                          omni_to_double(a.current[i]), omni_to_double(b.current[i]));
            modes_seen[in.enabled ? in.drive[i] : OMNI_DRIVE_OFF]++;
        }
        ck_assert_msg(fabs(omni_to_double(a.power) - omni_to_double(b.power)) <= 0.02, "trial %d: %.4f W against %.4f W",
                      trial, omni_to_double(a.power), omni_to_double(b.power));
        limited += (b.flags & OMNI_FLAG_CURRENT_LIMITED) != 0;
        saturated += (b.flags & OMNI_FLAG_SATURATED) != 0;
        /* and where U moves with the back-EMF (the wheel's dU/dw, which
         * shapes W): the kernel's limited bits against drive_train's du_dw,
         * both recorded by a step's one factoring of W from the same start */
        omni_state sa = s, sb = s;
        if (omni_advance(&m, &sa, &in) == OMNI_OK && omni_advance(&reference, &sb, &in) == OMNI_OK &&
            sa.w_cache.factorizations == 1u && sb.w_cache.factorizations == 1u &&
            sa.w_cache.q.factorization == 1u) {
            for (int i = 0; i < 3; i++)
                ck_assert_msg(((sa.w_cache.q.limited >> i) & 1u) == (sb.w_cache.du_dw[i] != 0),
                              "trial %d wheel %d (mode %d): the kernel's dU/dw is %s drive_train's", trial, i,
                              in.enabled ? in.drive[i] : OMNI_DRIVE_OFF,
                              (sa.w_cache.q.limited >> i) & 1u ? "k_e G, not" : "0, not");
            factored_once++;
        }
    }
    ck_assert_msg(factored_once > 1000, "%d trials factored W once", factored_once);
    /* (the draws reach every mode and both limits) */
    ck_assert(modes_seen[0] > 1000 && modes_seen[1] > 1000 && modes_seen[2] > 1000);
    ck_assert(limited > 100 && saturated > 100);
}
END_TEST
#endif

Suite *suite_integrate(void)
{
    Suite *s = suite_create("integrate");
    TCase *tc = tcase_create("accuracy");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, rk4_is_fourth_order);
    tcase_add_test(tc, default_matches_converged_rk4);
    tcase_add_test(tc, default_is_stable_and_accurate_with_stiff_slip);
    tcase_add_test(tc, rk4_at_1ms_fails_where_the_default_does_not);
    tcase_add_test(tc, halving_the_step_converges);
    tcase_add_test(tc, keeping_w_changes_the_run_by_far_less_than_its_error);
    tcase_add_test(tc, advance_observed_matches_observe_then_advance);
    tcase_add_test(tc, non_finite_state_ends_the_step_as_diverged);
    tcase_add_test(tc, w_is_factored_again_for_another_model);
    tcase_add_test(tc, w_is_factored_again_when_a_drive_changes_mode);
    tcase_add_test(tc, carried_heading_trig_keeps_unit_length_in_a_long_turn);
    tcase_add_test(tc, hard_stop_within_the_targets);
#if defined(OMNI_NUM_FIXED)
    tcase_add_test(tc, the_32_bit_kernel_takes_the_common_robots_steps);
    tcase_add_test(tc, a_step_beyond_the_kernels_formats_is_the_q31_32_kernels);
    tcase_add_test(tc, the_32_bit_kernels_drive_modes_are_drive_trains);
#endif
    suite_add_tcase(s, tc);
    return s;
}

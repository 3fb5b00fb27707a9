/* SPDX-License-Identifier: MIT */
/* The validation cases of docs/model.md, each with its tolerance. */
#include <string.h>

#include "suites.h"
#include "test_util.h"

/* 1. A wheel in the air, 24 V: w_m = w0 (1 - exp(-t/tau)), tolerance 0.2 % of w0. */
START_TEST(case1_free_wheel_step_response)
{
    omni_params p;
    omni_model m;
    omni_default_params(&p, 3);
    for (int i = 0; i < 3; i++)
        p.wheel[i].normal = OMNI_R(0.0);
    p.controller_type = OMNI_CONTROLLER_NONE;
    p.dt = OMNI_R(1e-4);
    make_model(&m, &p);
    double w0 = 24.0 / omni_to_double(p.ke);
    double G = omni_to_double(p.gear_ratio);
    double J = omni_to_double(p.wheel[0].inertia) + G * G * omni_to_double(p.rotor_inertia);
    double tau = J * omni_to_double(p.resistance) /
                 (omni_to_double(p.gear_efficiency) * G * G * omni_to_double(p.kt) * omni_to_double(p.ke));
    ck_assert_near(w0, 794.7, 0.05);
    omni_state s;
    omni_inputs in;
    omni_reset(&m, &s);
    omni_inputs_init(&m, &in);
    for (int i = 0; i < 3; i++)
        in.voltage[i] = OMNI_R(24.0);
    for (int k = 0; k <= 500; k++) {
        double t = k * 1e-4;
        double expect = w0 * (1.0 - exp(-t / tau));
        ck_assert_near(omni_to_double(OMNI_MUL(p.gear_ratio, s.wheel[0])), expect, 2e-3 * w0);
        ck_assert_near(omni_to_double(s.wheel[1]), omni_to_double(s.wheel[0]), 0.0);
        omni_step(&m, &s, &in);
    }
}
END_TEST

/* 2. High friction: no slip; body velocity = forward kinematics of the wheel speeds to 1e-6. */
START_TEST(case2_no_slip_limit)
{
    omni_params p;
    omni_model m;
    paper_params(&p);
    for (int i = 0; i < 3; i++)
        p.wheel[i].mu_max = OMNI_R(5.0);
    p.friction_k = OMNI_R(1000.0);
    p.cpr = 0;
    make_model(&m, &p);
    run_result r;
    /* Straight motion: a turning robot needs centripetal traction, hence slip. */
    ck_assert_int_eq(run_constant(&m, 1.0, 0.5, 0.0, 2.0, 10.0, &r), OMNI_OK);
    omni_real odo[3];
    omni_forward_kinematics(&m, r.s.wheel, odo);
    /* (the fixed-point build's 32-bit kernel resolves velocities and slips to
     * 9.5e-7 m/s, QF_V: at k = 1000 the slip settles within a few counts) */
    for (int k = 0; k < 3; k++)
        ck_assert_near(omni_to_double(r.s.vel[k]), omni_to_double(odo[k]), TOL3(1e-6, 1e-6, 5e-6));
    for (int i = 0; i < 3; i++)
        ck_assert_near(omni_to_double(r.out.slip[i]), 0.0, TOL3(1e-6, 1e-6, 5e-6));
}
END_TEST

/* 3. Equal loads, wheels spinning hard: a_x = mu g / sqrt(3) = 1.416 m/s^2, vy = omega = 0. */
START_TEST(case3_friction_limited_acceleration)
{
    omni_params p;
    omni_model m;
    omni_default_params(&p, 3);
    p.friction_model = OMNI_FRICTION_LINEAR; /* reaches mu_max exactly once slipping */
    p.friction_knee = OMNI_R(0.01);
    p.cpr = 0; /* a quantising encoder breaks the mirror symmetry slightly (case 5) */
    make_model(&m, &p);
    run_result r;
    ck_assert_int_eq(run_constant(&m, 3.0, 0.0, 0.0, 1.0, 10.0, &r), OMNI_OK);
    double a = omni_to_double(OMNI_MUL(p.wheel[0].mu_max, p.gravity)) / sqrt(3.0);
    ck_assert_near(a, 1.416, 5e-4);
    ck_assert_near(omni_to_double(r.out.accel[0]), a, 1e-9 + 1e-6 * a);
    ck_assert_near(omni_to_double(r.s.vel[0]), a * 1.0, 0.01 * a); /* minus the few ms of spin-up */
    /* Float: sin(300 deg) is not exactly -sin(60 deg) in float, so the robot drifts by rounding. */
    ck_assert_near(omni_to_double(r.s.vel[1]), 0.0, TOL(1e-12, 1e-5));
    ck_assert_near(omni_to_double(r.s.vel[2]), 0.0, TOL(1e-12, 1e-5));
}
END_TEST

/* 4. The paper's experiment. */
START_TEST(case4_paper_experiment)
{
    omni_params p;
    omni_model m;
    paper_params(&p);
    omni_state s;
    omni_inputs in;
    omni_outputs out;
    start_at_rest(&m, &p, &s, &in);
    in.setpoint[0] = OMNI_R(2.0);
    double peak_accel = 0, t_reach = -1, max_slip_gap = 0, max_heading = 0;
    for (int k = 0; k <= 3000; k++) {
        omni_control(&m, &s, &in);
        omni_observe(&m, &s, &in, &out);
        double t = k * 1e-3;
        if (t > 0.05 && t < 0.8) { /* sliding, |s| > 0.6 m/s: |F| = mu N (atan: within 1 %) */
            ck_assert_near(fabs(omni_to_double(out.force[0])), 15.11, 0.01 * 15.11);
            ck_assert_near(fabs(omni_to_double(out.force[1])), 12.66, 0.01 * 12.66);
            max_slip_gap =
                fmax(max_slip_gap, fabs(fabs(omni_to_double(out.slip[0])) - fabs(omni_to_double(out.slip[1]))));
        }
        peak_accel = fmax(peak_accel, omni_to_double(out.accel[0]));
        if (t_reach < 0 && omni_to_double(s.vel[0]) >= 2.0 * 0.99)
            t_reach = t;
        max_heading = fmax(max_heading, fabs(omni_to_double(s.pose[2])));
        if (k < 3000)
            ck_assert_int_eq(omni_advance(&m, &s, &in), OMNI_OK);
    }
    ck_assert_msg(peak_accel <= 1.416 + 1e-3, "a_x peaked at %g", peak_accel);
    ck_assert_msg(t_reach >= 1.41 * 0.99, "reached 2 m/s at %g s", t_reach);
    ck_assert_msg(max_slip_gap > 0.05, "slips of wheels 1 and 2 should differ (by %g)", max_slip_gap);
    ck_assert_msg(max_heading > 0.1 && fabs(omni_to_double(s.pose[1])) > 0.1, "the robot should curve");
    ck_assert_near(omni_to_double(s.vel[0]), 2.0, 0.02);
    ck_assert_near(omni_to_double(s.vel[1]), 0.0, 0.02);
    ck_assert_near(omni_to_double(s.vel[2]), 0.0, 0.02);
}
END_TEST

static void run_loads(double n1, double n2, int cpr, run_result *r)
{
    omni_params p;
    omni_model m;
    paper_params(&p);
    p.wheel[0].normal = omni_from_double(n1);
    p.wheel[1].normal = omni_from_double(n2);
    p.cpr = cpr;
    make_model(&m, &p);
    ck_assert_int_eq(run_constant(&m, 2.0, 0.0, 0.0, 3.0, 10.0, r), OMNI_OK);
}

/* 5. Mirror symmetry. Exact to rounding with an ideal encoder; a quantising
 * encoder (floor of a signed count) is not mirror-symmetric itself, so with it
 * the tolerance is 1 mm. */
START_TEST(case5_mirror_symmetry)
{
    run_result a, b;
    run_loads(55.0, 55.0, 0, &a);
    /* Float: the layout itself is mirror-symmetric only to float rounding (see case 3). */
    ck_assert_near(omni_to_double(a.s.pose[2]), 0.0, TOL(1e-12, 1e-4));
    ck_assert_near(omni_to_double(a.s.pose[1]), 0.0, TOL(1e-12, 1e-4));
    run_loads(60.43, 50.63, 0, &a);
    run_loads(50.63, 60.43, 0, &b);
    ck_assert_near(omni_to_double(a.s.pose[0]), omni_to_double(b.s.pose[0]), TOL(1e-9, 1e-4));
    ck_assert_near(omni_to_double(a.s.pose[1]), omni_to_double(-b.s.pose[1]), TOL(1e-9, 1e-4));
    ck_assert_near(omni_to_double(a.s.pose[2]), omni_to_double(-b.s.pose[2]), TOL(1e-9, 1e-4));
    run_loads(60.43, 50.63, 2000, &a);
    run_loads(50.63, 60.43, 2000, &b);
    ck_assert_near(omni_to_double(a.s.pose[1]), omni_to_double(-b.s.pose[1]), 1e-3);
    ck_assert_near(omni_to_double(a.s.pose[2]), omni_to_double(-b.s.pose[2]), 1e-3);
}
END_TEST

/* 7. Determinism: two runs give identical states, bit for bit. */
START_TEST(case7_determinism)
{
    run_result a, b;
    run_loads(60.43, 50.63, 2000, &a);
    run_loads(60.43, 50.63, 2000, &b);
    ck_assert_int_eq(memcmp(&a.s, &b.s, sizeof a.s), 0);
}
END_TEST

/* Per-wheel drive modes for an energy run: drive[0] for the first second,
 * drive[1] for the second; current set-points of the current-mode wheels;
 * whether some current loop must have met the supply. */
typedef struct {
    unsigned char drive[2][3];
    double current_set[3]; /* A */
    int at_supply;
} energy_drives;

/* 8. Energy: electrical = copper + gear + bearing + slip + change of kinetic
 * energy (+ the inductor's), to integration accuracy: 1e-6 of the electrical
 * energy with RK4 at 0.1 ms, 1e-3 with the default integrator at 1 ms. In
 * float the RK4 runs add 20 000 to 200 000 increments to sums of about 100 J
 * (an ulp of 7.6e-6 J), so there the RK4 tolerance is 1e-4. drives: NULL for
 * every wheel in speed mode. */
static void energy_case(int integrator, double dt, double inductance, double tol, const energy_drives *drives)
{
    omni_params p;
    omni_model m;
    paper_params(&p);
    p.integrator = integrator;
    p.dt = omni_from_double(dt);
    p.inductance = omni_from_double(inductance);
    p.roller_damping = OMNI_R(1.5);
    for (int i = 0; i < 3; i++)
        p.wheel[i].damping = OMNI_R(2e-3);
    omni_state s;
    omni_inputs in;
    start_at_rest(&m, &p, &s, &in);
    in.setpoint[0] = OMNI_R(2.0);
    in.setpoint[2] = OMNI_R(1.0);
    long steps = lround(2.0 / dt);
    int at_supply = 0;
    omni_outputs out;
    for (long k = 0; k < steps; k++) {
        if (drives != NULL)
            for (int i = 0; i < 3; i++) {
                in.drive[i] = drives->drive[2 * k >= steps][i];
                in.current_set[i] = omni_from_double(drives->current_set[i]);
            }
        ck_assert_int_eq(omni_control(&m, &s, &in), OMNI_OK);
        ck_assert_int_eq(omni_advance_observed(&m, &s, &in, &out), OMNI_OK);
        for (int i = 0; i < 3; i++)
            if (in.drive[i] == OMNI_DRIVE_CURRENT && omni_fabs(out.voltage[i]) >= p.supply)
                at_supply = 1;
    }
    if (drives != NULL)
        ck_assert_int_eq(at_supply, drives->at_supply);
    double vx = omni_to_double(s.vel[0]), vy = omni_to_double(s.vel[1]), wz = omni_to_double(s.vel[2]);
    double ke = 0.5 * omni_to_double(p.mass) * (vx * vx + vy * vy) + 0.5 * omni_to_double(p.inertia) * wz * wz;
    for (int i = 0; i < 3; i++)
        {
        double w = omni_to_double(s.wheel[i]), c = omni_to_double(s.current[i]);
        ke += 0.5 * omni_to_double(m.j_eff[i]) * w * w + 0.5 * omni_to_double(p.inductance) * c * c;
    }
    const omni_energy *e = &s.energy;
    double losses = omni_to_double(e->copper + e->gear + e->bearing + e->slip);
    ck_assert_msg(e->bearing > 0 && e->slip > 0 && e->copper > 0, "every loss should be exercised");
    const double electrical = omni_to_double(e->electrical);
    ck_assert_msg(fabs(electrical - losses - ke) <= tol * electrical,
                  "integrator %d: in %.9g J, losses %.9g J, kinetic %.9g J: imbalance %.3g J", integrator, electrical,
                  losses, ke, electrical - losses - ke);
}

START_TEST(case8_energy_balance)
{
    energy_case(OMNI_INTEGRATOR_RK4, 1e-4, 0.0, TOL(1e-6, 1e-4), NULL);
    energy_case(OMNI_INTEGRATOR_RK4, 1e-5, 8.2e-5, TOL(1e-6, 1e-4), NULL);
    energy_case(OMNI_INTEGRATOR_DEFAULT, 1e-3, 0.0, 1e-3, NULL);
    energy_case(OMNI_INTEGRATOR_DEFAULT, 1e-3, 8.2e-5, 1e-3, NULL);
}
END_TEST

/* The same balance with the wheels' drivers in the other modes: a current
 * loop within the supply and one against it, wheels switched off mid-run
 * (with inductance their current then decays through the balance's copper
 * term), back-driven wheels. Measured: 3e-10 with RK4; with the default
 * integrator up to 6e-4 (mixed, with inductance: the remaining controllers'
 * encoder chatter kicks the inductive currents at every tick, each kick a
 * 0.27 ms transient within a 1 ms step; 7e-5 with an ideal encoder). In
 * float the inductive RK4 run takes steps of 0.1 ms: at 0.01 ms its 200 000
 * increments to a sum of 230 J, nearly equal in the long phase at the
 * supply, all round the same way (2e-3 of the sum measured, N ulp / 2 =
 * 7e-3 of it at worst); at 0.1 ms RK4 itself is within 3e-6 of the balance. */
START_TEST(case8_energy_balance_in_each_drive_mode)
{
    static const energy_drives mixed = {
        {{OMNI_DRIVE_SPEED, OMNI_DRIVE_SPEED, OMNI_DRIVE_CURRENT}, {OMNI_DRIVE_OFF, OMNI_DRIVE_SPEED, OMNI_DRIVE_CURRENT}},
        {0.0, 0.0, 1.5},
        0};
    static const energy_drives hard = {
        {{OMNI_DRIVE_CURRENT, OMNI_DRIVE_CURRENT, OMNI_DRIVE_SPEED}, {OMNI_DRIVE_CURRENT, OMNI_DRIVE_OFF, OMNI_DRIVE_OFF}},
        {40.0, -30.0, 0.0},
        1};
    const energy_drives *cases[2] = {&mixed, &hard};
    for (int c = 0; c < 2; c++) {
        energy_case(OMNI_INTEGRATOR_RK4, 1e-4, 0.0, TOL(1e-6, 1e-4), cases[c]);
        energy_case(OMNI_INTEGRATOR_RK4, TOL(1e-5, 1e-4), 8.2e-5, TOL(1e-6, 1e-4), cases[c]);
        energy_case(OMNI_INTEGRATOR_DEFAULT, 1e-3, 0.0, 1e-3, cases[c]);
        energy_case(OMNI_INTEGRATOR_DEFAULT, 1e-3, 8.2e-5, 1e-3, cases[c]);
    }
}
END_TEST

Suite *suite_validation(void)
{
    Suite *s = suite_create("validation");
    TCase *tc = tcase_create("cases");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, case1_free_wheel_step_response);
    tcase_add_test(tc, case2_no_slip_limit);
    tcase_add_test(tc, case3_friction_limited_acceleration);
    tcase_add_test(tc, case4_paper_experiment);
    tcase_add_test(tc, case5_mirror_symmetry);
    tcase_add_test(tc, case7_determinism);
    tcase_add_test(tc, case8_energy_balance);
    tcase_add_test(tc, case8_energy_balance_in_each_drive_mode);
    suite_add_tcase(s, tc);
    return s;
}

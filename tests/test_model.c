/* SPDX-License-Identifier: MIT */
/* Normal forces, the continuous dynamics and its Jacobian, energy. */
#include <math.h>
#include <string.h>

#include "../lib/integrate.h"
#include "suites.h"
#include "test_util.h"

START_TEST(time_and_encoder_within_the_number_range)
{
    /* The time is step dt however many steps (fixed point: not through a
     * real step count, whose range ends at 2^27 steps, 37 h at 1 kHz). */
    omni_params p;
    omni_model m;
    omni_state s;
    omni_default_params(&p, 3);
    make_model(&m, &p);
    omni_reset(&m, &s);
    s.step = (uint64_t)1 << 30;
    ck_assert_near(omni_to_double(omni_time(&m, &s)), 1073741.824, TOL3(1e-6, 0.1, 0.1));
    /* An encoder resolution whose derived constants do not fit the build's
     * numbers is refused, not run with an infinite counts-per-radian. */
    p.cpr = 200000000u;
    omni_error err;
#if defined(OMNI_NUM_FIXED)
    ck_assert_int_eq(omni_model_init(&m, &p, &err), OMNI_ERR_PARAM);
    ck_assert_str_eq(err.key, "cpr");
#else
    ck_assert_int_eq(omni_model_init(&m, &p, &err), OMNI_OK);
#endif
}
END_TEST

START_TEST(cog_loads_balance_weight_and_moment)
{
    for (int n = 3; n <= 4; n++) {
        omni_params p;
        omni_model m;
        omni_default_params(&p, n);
        p.load_mode = OMNI_LOAD_COG;
        p.cog_x = OMNI_R(0.03);
        p.cog_y = OMNI_R(-0.02);
        make_model(&m, &p);
        double sum = 0, mx = 0, my = 0, w = omni_to_double(OMNI_MUL(p.mass, p.gravity));
        for (int i = 0; i < n; i++) {
            sum += omni_to_double(m.load_static[i]);
            mx +=
                omni_to_double(OMNI_MUL(m.load_static[i], p.wheel[i].distance)) * cos(omni_to_double(p.wheel[i].angle));
            my +=
                omni_to_double(OMNI_MUL(m.load_static[i], p.wheel[i].distance)) * sin(omni_to_double(p.wheel[i].angle));
        }
        ck_assert_near(sum, w, TOL(1e-9, 1e-4));
        ck_assert_near(mx, w * 0.03, TOL(1e-9, 1e-5));
        ck_assert_near(my, w * -0.02, TOL(1e-9, 1e-5));
    }
}
END_TEST

/* Evaluates the dynamics at a state with the given body velocity, wheel slips and voltages. */
static void evaluate(const omni_model *m, const double vel[3], const double slip[3], const double u[3],
                     const omni_inputs *in, omni_real *y, omni_real *dy, omni_eval *aux, omni_jacobian *jac)
{
    for (int k = 0; k < Y_MAX; k++)
        y[k] = OMNI_R(0.0);
    omni_real body[3] = {omni_from_double(vel[0]), omni_from_double(vel[1]), omni_from_double(vel[2])},
              w[OMNI_MAX_WHEELS];
    omni_inverse_kinematics(m, body, w);
    for (int k = 0; k < 3; k++)
        y[Y_VEL + k] = omni_from_double(vel[k]);
    for (int i = 0; i < m->n; i++)
        y[Y_WHEEL + i] = omni_from_double(omni_to_double(w[i]) - slip[i] / omni_to_double(m->p.wheel[i].radius));
    omni_real volts[OMNI_MAX_WHEELS] = {omni_from_double(u[0]), omni_from_double(u[1]), omni_from_double(u[2])};
    omni_rhs(m, y, volts, in, dy, aux, jac);
}

/* omni_inputs.load: a vertical load Fz at (x, y) and a horizontal force at
 * height z are shared among the wheels as the robot's own weight is: the
 * loads sum to m g + Fz and balance the moments; in load mode dynamic too. */
START_TEST(extra_load_is_shared_like_the_weight)
{
    for (int mode = OMNI_LOAD_COG; mode <= OMNI_LOAD_DYNAMIC; mode++) {
        omni_params p;
        omni_model m;
        omni_default_params(&p, 3);
        p.load_mode = mode;
        p.cog_height = OMNI_R(0.1);
        make_model(&m, &p);
        omni_inputs in;
        omni_inputs_init(&m, &in);
        omni_real y[Y_MAX], dy[Y_MAX];
        omni_eval plain, loaded;
        const double rest[3] = {0.0, 0.0, 0.0}, no_slip[3] = {0.0, 0.0, 0.0}, no_volts[3] = {0.0, 0.0, 0.0};
        evaluate(&m, rest, no_slip, no_volts, &in, y, dy, &plain, NULL);
        const double fz = 5.0, px = 0.15, py = -0.04, fx = -3.0, z = 0.11;
        in.load[0] = omni_from_double(fz);
        in.load[1] = omni_from_double(fz * px - fx * z);
        in.load[2] = omni_from_double(fz * py);
        evaluate(&m, rest, no_slip, no_volts, &in, y, dy, &loaded, NULL);
        double sum = 0, mx = 0, my = 0;
        for (int i = 0; i < 3; i++) {
            const double dn = omni_to_double(loaded.normal[i]) - omni_to_double(plain.normal[i]);
            const double a = omni_to_double(p.wheel[i].angle), r = omni_to_double(p.wheel[i].distance);
            sum += dn;
            mx += dn * r * cos(a);
            my += dn * r * sin(a);
        }
        ck_assert_near(sum, fz, TOL(1e-9, 1e-4));
        ck_assert_near(mx, fz * px - fx * z, TOL(1e-9, 1e-4));
        ck_assert_near(my, fz * py, TOL(1e-9, 1e-4));
        /* the front wheels (60 and 300 degrees) carry the load at the front */
        ck_assert(omni_to_double(loaded.normal[0]) > omni_to_double(plain.normal[0]));
        ck_assert(omni_to_double(loaded.normal[2]) < omni_to_double(plain.normal[2]));
    }
}
END_TEST

START_TEST(dynamic_loads_shift_backwards_when_accelerating)
{
    omni_params p;
    omni_model m;
    paper_params(&p);
    p.load_mode = OMNI_LOAD_DYNAMIC;
    p.cog_height = OMNI_R(0.3);
    make_model(&m, &p);
    omni_inputs in;
    omni_inputs_init(&m, &in);
    omni_real y[Y_MAX], dy[Y_MAX];
    omni_eval aux;
    /* Wheels 1 and 2 spinning forward hard: the robot accelerates along +x. */
    double vel[3] = {0.5, 0, 0}, slip[3] = {1.0, -1.0, 0.0}, u[3] = {0, 0, 0};
    evaluate(&m, vel, slip, u, &in, y, dy, &aux, NULL);
    ck_assert_msg(aux.accel[0] > OMNI_R(1.0), "accel %g", omni_to_double(aux.accel[0]));
    double sum = omni_to_double(aux.normal[0] + aux.normal[1] + aux.normal[2]);
    ck_assert_near(sum, omni_to_double(OMNI_MUL(p.mass, p.gravity)), TOL(1e-9, 1e-4));
    ck_assert_msg(aux.normal[2] > m.load_static[2], "the rear wheel gains load: %g vs %g",
                  omni_to_double(aux.normal[2]), omni_to_double(m.load_static[2]));
    /* Consistency: the moment of the loads equals m g p_cg - m h a. */
    double mx = 0;
    for (int i = 0; i < 3; i++)
        mx += omni_to_double(OMNI_MUL(aux.normal[i], p.wheel[i].distance)) * cos(omni_to_double(p.wheel[i].angle));
    ck_assert_near(mx, -omni_to_double(p.mass) * omni_to_double(p.cog_height) * omni_to_double(aux.accel[0]),
                   TOL(1e-9, 1e-5));
}
END_TEST

START_TEST(lifted_wheel_keeps_total_load)
{
    omni_params p;
    omni_model m;
    paper_params(&p);
    p.load_mode = OMNI_LOAD_DYNAMIC;
    p.cog_height = OMNI_R(3.0); /* absurdly high: braking lifts the rear wheel */
    make_model(&m, &p);
    omni_inputs in;
    omni_inputs_init(&m, &in);
    in.force[0] = OMNI_R(-300.0); /* a hard push backwards */
    omni_real y[Y_MAX], dy[Y_MAX];
    omni_eval aux;
    double vel[3] = {1.0, 0, 0}, slip[3] = {0, 0, 0}, u[3] = {0, 0, 0};
    evaluate(&m, vel, slip, u, &in, y, dy, &aux, NULL);
    double sum = 0;
    for (int i = 0; i < 3; i++) {
        ck_assert_msg(aux.normal[i] >= OMNI_R(0.0), "wheel %d pulls the floor", i + 1);
        sum += omni_to_double(aux.normal[i]);
    }
    ck_assert_near(omni_to_double(aux.normal[0] + aux.normal[1]), sum, TOL(1e-9, 1e-4)); /* wheel 3 is in the air */
    ck_assert_near(sum, omni_to_double(OMNI_MUL(p.mass, p.gravity)), TOL(1e-9, 1e-4));
}
END_TEST

/* The drive regimes the Jacobian is checked in, one set of inputs each, and
 * the limit flags the evaluation must report (so that the regime is the one
 * named: at the held voltages 5, -3, 2 V and the state of the test the
 * wheels' back-EMFs are -5.4, 9.6 and -1.2 V, R_a I_max is 0.3 V). */
typedef struct {
    const char *name;
    int enabled;
    unsigned char drive[3];
    double current_set[3]; /* A */
    double current_limit;  /* A */
    unsigned flags;        /* OMNI_FLAG_SATURATED, OMNI_FLAG_CURRENT_LIMITED */
} drive_case;

static const drive_case drive_cases[] = {
    {"speed", 1, {OMNI_DRIVE_SPEED, OMNI_DRIVE_SPEED, OMNI_DRIVE_SPEED}, {0, 0, 0}, 0.0, 0u},
    {"off, current, speed", 1, {OMNI_DRIVE_OFF, OMNI_DRIVE_CURRENT, OMNI_DRIVE_SPEED}, {0, 3, 0}, 0.0, 0u},
    {"current at the supply, current, off", 1, {OMNI_DRIVE_CURRENT, OMNI_DRIVE_CURRENT, OMNI_DRIVE_OFF},
     {500, -2, 0}, 0.0, OMNI_FLAG_SATURATED},
    {"speed and current at the current limit", 1, {OMNI_DRIVE_SPEED, OMNI_DRIVE_SPEED, OMNI_DRIVE_CURRENT},
     {0, 0, 3}, 1.0, OMNI_FLAG_CURRENT_LIMITED},
    {"disabled", 0, {OMNI_DRIVE_CURRENT, OMNI_DRIVE_SPEED, OMNI_DRIVE_CURRENT}, {1, 0, 1}, 0.0, 0u},
};

static void set_drive_case(const drive_case *c, omni_inputs *in)
{
    in->enabled = c->enabled;
    for (int i = 0; i < 3; i++) {
        in->drive[i] = c->drive[i];
        in->current_set[i] = omni_from_double(c->current_set[i]);
    }
}

START_TEST(jacobian_matches_finite_differences)
{
    const int cases = (int)(sizeof drive_cases / sizeof drive_cases[0]);
    for (int run = 0; run < 2 * cases; run++) {
        const int inductive = run / cases;
        const drive_case *dc = &drive_cases[run % cases];
        omni_params p;
        omni_model m;
        paper_params(&p);
        p.inductance = omni_from_double(inductive ? 8.2e-5 : 0.0);
        p.roller_damping = OMNI_R(2.0);
        p.wheel[0].damping = OMNI_R(0.01);
        p.current_limit = omni_from_double(dc->current_limit);
        make_model(&m, &p);
        omni_inputs in;
        omni_inputs_init(&m, &in);
        set_drive_case(dc, &in);
        omni_real y[Y_MAX], dy[Y_MAX], dy2[Y_MAX], jac[Z_MAX * Z_MAX];
        omni_jacobian structured;
        omni_eval aux;
        /* Small slips: there the chord slope the integrator uses equals the tangent.
         * In float a one-sided difference cannot resolve these sums of large,
         * cancelling terms: there the slips are a few cm/s (smaller slopes) and
         * the difference is central, over a wider step. With inductance the
         * currents are set to values on both sides of what the drivers aim at. */
        double vel[3] = {1.2, 0.3, 0.7}, slip[3] = {TOL(1e-6, 2e-2), TOL(-2e-6, -3e-2), TOL(3e-6, 4e-2)};
        double u[3] = {5, -3, 2};
        const omni_real volts[OMNI_MAX_WHEELS] = {OMNI_R(5), OMNI_R(-3), OMNI_R(2)};
        evaluate(&m, vel, slip, u, &in, y, dy, &aux, NULL);
        if (inductive) {
            y[Y_CURRENT(3)] = OMNI_R(4.0);
            y[Y_CURRENT(3) + 1] = OMNI_R(-1.0);
            y[Y_CURRENT(3) + 2] = OMNI_R(0.5);
        }
        omni_rhs(&m, y, volts, &in, dy, &aux, &structured);
        ck_assert_msg((aux.flags & (OMNI_FLAG_SATURATED | OMNI_FLAG_CURRENT_LIMITED)) == dc->flags,
                      "%s: the limits that act are %#x, not %#x", dc->name, aux.flags, dc->flags);
        omni_jacobian_dense(&m, &structured, jac);
        const int d = omni_block_size(&m);
        for (int c = 0; c < d; c++) {
            omni_real yy[Y_MAX], base[Y_MAX];
            for (int k = 0; k < Y_MAX; k++) {
                yy[k] = y[k];
                base[k] = dy[k];
            }
            double h = TOL(1e-7, 1e-3);
            yy[Y_VEL + c] += omni_from_double(h);
            omni_rhs(&m, yy, volts, &in, dy2, &aux, NULL);
#if defined(OMNI_NUM_FLOAT) || defined(OMNI_NUM_FIXED)
            yy[Y_VEL + c] = y[Y_VEL + c] - omni_from_double(h);
            omni_rhs(&m, yy, volts, &in, base, &aux, NULL);
            h = 2.0 * h;
#endif
            for (int r = 0; r < d; r++) {
                double fd = omni_to_double(dy2[Y_VEL + r] - base[Y_VEL + r]) / h;
                ck_assert_msg(fabs(fd - omni_to_double(jac[r * d + c])) <= TOL(2e-3, 1e-2) * (1.0 + fabs(fd)),
                              "%s, La %d: d f%d / d z%d = %g, finite difference %g", dc->name, inductive, r, c,
                              omni_to_double(jac[r * d + c]), fd);
            }
        }
    }
}
END_TEST

START_TEST(structured_solve_matches_dense)
{
    for (int inductive = 0; inductive < 2; inductive++) {
        omni_params p;
        omni_model m;
        paper_params(&p);
        p.inductance = omni_from_double(inductive ? 8.2e-5 : 0.0);
        make_model(&m, &p);
        omni_inputs in;
        omni_inputs_init(&m, &in);
        omni_real y[Y_MAX], dy[Y_MAX], dense[Z_MAX * Z_MAX];
        omni_jacobian jac;
        omni_eval aux;
        double vel[3] = {0.8, -0.2, 1.1}, slip[3] = {0.3, -0.01, 0.002}, u[3] = {12, -3, 2};
        evaluate(&m, vel, slip, u, &in, y, dy, &aux, &jac);
        omni_jacobian_dense(&m, &jac, dense);
        const int d = omni_block_size(&m);
        const double g = 1.7e-3;
        omni_w_factors f;
        ck_assert_int_eq(omni_w_factor(&m, &jac, omni_from_double(g), &f), 1);
        omni_real z[Z_MAX], r[Z_MAX];
        for (int k = 0; k < d; k++)
            z[k] = r[k] = omni_from_double(sin(1.0 + k));
        omni_w_solve(&m, &f, z);
        for (int a = 0; a < d; a++) { /* (I - g J) z == r */
            double sum = omni_to_double(z[a]);
            for (int b = 0; b < d; b++)
                sum -= g * omni_to_double(dense[a * d + b]) * omni_to_double(z[b]);
            ck_assert_near(sum, omni_to_double(r[a]), TOL(1e-9, 5e-5) * (1.0 + fabs(omni_to_double(r[a]))));
        }
    }
}
END_TEST

/* A value inside its range whose reciprocal is not a number of the build (a
 * resistance of 1e-310 ohm, through an FMU's setter that has no strtod to
 * refuse the subnormal) is refused by name, not run with infinite currents.
 * (The float and fixed builds hold it as 0: refused by its range then.) */
START_TEST(tiny_values_with_infinite_reciprocals_are_refused)
{
    const struct {
        const char *section, *key;
        int wheel;
    } cases[] = {{"motor", "resistance", 0}, {"robot", "mass", 0},  {"robot", "inertia", 0},
                 {"gear", "ratio", 0},       {"friction", "k", 0}, {"wheel", "radius", 2}};
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        omni_params p;
        omni_model m;
        omni_error err = {0};
        omni_default_params(&p, 3);
        const omni_param_info *info = omni_param_find(cases[k].section, cases[k].key);
        ck_assert_ptr_nonnull(info);
        const char *why = omni_param_set(info, &p, cases[k].wheel > 0 ? cases[k].wheel - 1 : 0, 1e-310);
        if (why == NULL)
            ck_assert_int_eq(omni_model_init(&m, &p, &err), OMNI_ERR_PARAM);
        ck_assert_msg(why != NULL || strcmp(err.key, cases[k].key) == 0, "%s.%s = 1e-310: refused for %s.%s",
                      cases[k].section, cases[k].key, err.section, err.key);
#if !defined(OMNI_NUM_FLOAT) && !defined(OMNI_NUM_FIXED)
        ck_assert_msg(why == NULL && strstr(err.message, "reciprocal") != NULL, "%s.%s: %s", cases[k].section,
                      cases[k].key, why != NULL ? why : err.message);
#endif
    }
}
END_TEST

/* omni_state_check: what the steps reach passes, a state no step reaches does not. */
START_TEST(state_check_refuses_states_no_step_reaches)
{
    omni_params p;
    omni_model m;
    omni_state s, bad;
    omni_inputs in;
    paper_params(&p);
    start_at_rest(&m, &p, &s, &in);
    ck_assert_int_eq(omni_state_check(&m, &s), OMNI_OK);
    in.setpoint[0] = OMNI_R(2.0);
    for (int k = 0; k < 1500; k++) {
        ck_assert_int_eq(omni_step(&m, &s, &in), OMNI_OK);
        ck_assert_msg(omni_state_check(&m, &s) == OMNI_OK, "the state after step %d is refused", k + 1);
    }
    bad = s;
    bad.vel[0] = OMNI_R(5e3);
    ck_assert_int_eq(omni_state_check(&m, &bad), OMNI_ERR_DIVERGED);
    bad = s;
    bad.enc_phase[1] = OMNI_R(1.5);
    ck_assert_int_eq(omni_state_check(&m, &bad), OMNI_ERR_DIVERGED);
    bad = s;
    bad.voltage_cmd[2] = OMNI_MUL(OMNI_R(2.0), p.supply);
    ck_assert_int_eq(omni_state_check(&m, &bad), OMNI_ERR_DIVERGED);
    bad = s;
    bad.substep = OMNI_MUL(OMNI_R(2.0), p.dt);
    ck_assert_int_eq(omni_state_check(&m, &bad), OMNI_ERR_DIVERGED);
    bad = s;
    bad.command_frame = 7;
    ck_assert_int_eq(omni_state_check(&m, &bad), OMNI_ERR_DIVERGED);
#if !defined(OMNI_NUM_FIXED)
    bad = s;
    bad.w_cache.w.s_inv[1][2] = (omni_real)NAN;
    ck_assert_int_eq(omni_state_check(&m, &bad), OMNI_ERR_DIVERGED);
    bad = s;
    bad.integral[0] = (omni_real)INFINITY;
    ck_assert_int_eq(omni_state_check(&m, &bad), OMNI_ERR_DIVERGED);
#endif
}
END_TEST

Suite *suite_model(void)
{
    Suite *s = suite_create("model");
    TCase *tc = tcase_create("loads");
    tcase_add_test(tc, cog_loads_balance_weight_and_moment);
    tcase_add_test(tc, extra_load_is_shared_like_the_weight);
    tcase_add_test(tc, time_and_encoder_within_the_number_range);
    tcase_add_test(tc, dynamic_loads_shift_backwards_when_accelerating);
    tcase_add_test(tc, lifted_wheel_keeps_total_load);
    tcase_add_test(tc, tiny_values_with_infinite_reciprocals_are_refused);
    tcase_add_test(tc, state_check_refuses_states_no_step_reaches);
    suite_add_tcase(s, tc);
    tc = tcase_create("dynamics");
    tcase_add_test(tc, jacobian_matches_finite_differences);
    tcase_add_test(tc, structured_solve_matches_dense);
    suite_add_tcase(s, tc);
    return s;
}

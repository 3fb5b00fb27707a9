/* The integrators: RK4's order, the default integrator against converged RK4,
 * stability at k = 1000, convergence under step halving. */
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
    p.dt = dt;
    p.friction_k = k;
    p.cpr = cpr;
    make_model(&m, &p);
    run_result r;
    ck_assert_int_eq(run_constant(&m, 2.0, 0.0, 0.0, duration, 10.0, &r), OMNI_OK);
    final_state f;
    for (int j = 0; j < 3; j++) {
        f.pose[j] = r.s.pose[j];
        f.vel[j] = r.s.vel[j];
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
#if defined(OMNI_NUM_FLOAT)
    /* In float, rounding (about 5e-6 here) is larger than RK4's truncation error
     * at these steps, so the order cannot show: check that both runs agree with
     * the reference to float accuracy instead (the double build checks the order). */
    ck_assert_msg(e1 < 3e-5 && e2 < 3e-5, "float: errors %.3g, %.3g", e1, e2);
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
    p.inductance = 8.2e-5;
    make_model(&m, &p);
    run_result r;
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
    suite_add_tcase(s, tc);
    return s;
}

/* SPDX-License-Identifier: MIT */
/* The friction curves: odd, bounded by mu_max, slopes as stated. */
#include "suites.h"
#include "test_util.h"

static void model_with(omni_model *m, int curve)
{
    omni_params p;
    omni_default_params(&p, 3);
    p.friction_model = curve;
    p.friction_knee = OMNI_R(0.02);
    make_model(m, &p);
}

START_TEST(curves_are_odd_bounded_and_slopes_match)
{
    for (int curve = 0; curve < 3; curve++) {
        omni_model m;
        model_with(&m, curve);
        for (double s = -2.0; s <= 2.0; s += 0.00137) {
            omni_real slope, slope_neg;
            double mu = omni_to_double(omni_friction(&m, OMNI_R(0.3), omni_from_double(s), &slope));
            double mu_neg = omni_to_double(omni_friction(&m, OMNI_R(0.3), omni_from_double(-s), &slope_neg));
            ck_assert_near(mu, -mu_neg, TOL(1e-15, 1e-7));
            ck_assert_msg(fabs(mu) <= 0.3 + TOL(1e-15, 1e-7), "curve %d: |mu(%g)| = %g > mu_max", curve, s, mu);
            ck_assert_msg(mu * s >= 0.0, "curve %d: mu(%g) has the wrong sign", curve, s);
            ck_assert_near(omni_to_double(slope), omni_to_double(slope_neg), 1e-12);
            /* The slope against a central difference, away from the table's and knee's kinks.
             * In float the difference needs a wider h: rounding 3e-8 / h against the
             * truncation h^2 / 6 times the third derivative, both about 3e-4 at h = 1e-4. */
            double h = TOL(1e-7, 1e-4), a = fabs(s), window = fmax(1e-5, 2.0 * h);
            int near_kink = fabs(a - 0.02) < window || fabs(a - 0.1) < window || a < window;
            if (!near_kink) {
                double up = omni_to_double(omni_friction(&m, OMNI_R(0.3), omni_from_double(s + h), NULL));
                double down = omni_to_double(omni_friction(&m, OMNI_R(0.3), omni_from_double(s - h), NULL));
                double fd = (up - down) / (2 * h);
                ck_assert_msg(fabs(fd - omni_to_double(slope)) <= TOL(1e-5, 2e-3) * (1.0 + fabs(fd)),
                              "curve %d: slope at %g: %g vs %g", curve, s, omni_to_double(slope), fd);
            }
        }
    }
}
END_TEST

START_TEST(atan_values)
{
    omni_model m;
    model_with(&m, OMNI_FRICTION_ATAN);
    /* mu = mu_max (2/pi) atan(k s), k = 100 s/m. */
    ck_assert_near(omni_to_double(omni_friction(&m, OMNI_R(0.25), OMNI_R(0.01), NULL)),
                   0.25 * 2.0 / TEST_PI * atan(1.0), TOL(1e-15, 1e-7));
    ck_assert_near(omni_to_double(omni_friction(&m, OMNI_R(0.25), OMNI_R(1e6), NULL)), 0.25, 1e-7);
    omni_real slope;
    omni_friction(&m, OMNI_R(0.25), OMNI_R(0.0), &slope);
    ck_assert_near(omni_to_double(slope), 0.25 * 2.0 / TEST_PI * 100.0, TOL(1e-12, 1e-5));
}
END_TEST

START_TEST(linear_saturates_at_the_knee)
{
    omni_model m;
    model_with(&m, OMNI_FRICTION_LINEAR);
    ck_assert_near(omni_to_double(omni_friction(&m, OMNI_R(0.25), OMNI_R(0.01), NULL)), 0.125, TOL(1e-15, 1e-7));
    ck_assert_near(omni_to_double(omni_friction(&m, OMNI_R(0.25), OMNI_R(0.02), NULL)), 0.25, TOL(1e-15, 1e-7));
    ck_assert_near(omni_to_double(omni_friction(&m, OMNI_R(0.25), OMNI_R(0.5), NULL)), 0.25, TOL(1e-15, 1e-7));
}
END_TEST

START_TEST(table_interpolates_and_scales)
{
    omni_model m;
    model_with(&m, OMNI_FRICTION_TABLE); /* default table 0:0, 0.02:0.2, 0.1:0.25 */
    ck_assert_near(omni_to_double(omni_friction(&m, OMNI_R(0.25), OMNI_R(0.01), NULL)), 0.1, TOL(1e-15, 1e-7));
    ck_assert_near(omni_to_double(omni_friction(&m, OMNI_R(0.25), OMNI_R(0.06), NULL)), 0.225, TOL(1e-15, 1e-7));
    ck_assert_near(omni_to_double(omni_friction(&m, OMNI_R(0.25), OMNI_R(3.0), NULL)), 0.25, TOL(1e-15, 1e-7));
    /* A worn wheel with mu_max 0.125 has the same shape at half the height. */
    ck_assert_near(omni_to_double(omni_friction(&m, OMNI_R(0.125), OMNI_R(0.01), NULL)), 0.05, TOL(1e-15, 1e-7));
    ck_assert_near(omni_to_double(omni_friction(&m, OMNI_R(0.25), OMNI_R(-0.06), NULL)), -0.225, TOL(1e-15, 1e-7));
}
END_TEST

Suite *suite_friction(void)
{
    Suite *s = suite_create("friction");
    TCase *tc = tcase_create("curves");
    tcase_add_test(tc, curves_are_odd_bounded_and_slopes_match);
    tcase_add_test(tc, atan_values);
    tcase_add_test(tc, linear_saturates_at_the_knee);
    tcase_add_test(tc, table_interpolates_and_scales);
    suite_add_tcase(s, tc);
    return s;
}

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

#if !defined(OMNI_NUM_FIXED)
/* omnisim's own arctangent (scalar.h), which the step and the batch's lanes
 * use instead of libm's: within 2 units in the last place of the correctly
 * rounded value in double (0.95 measured), 3 in float (2.83 over every
 * float), long double's atanl as the reference, over a dense sweep
 * of |x| up to 60 and a logarithmic one from 1e-20 to 1e20, odd, and right
 * at the ends: atan(+-inf) = +-pi/2, NaN stays NaN. */
START_TEST(own_atan_within_its_ulps)
{
    double worst = 0.0, worst_x = 0.0;
    long points = 0;
    for (int pass = 0; pass < 2; pass++)
        for (double u = -60.0; u < 60.0; u += pass == 0 ? 7.3e-4 : 2.9e-3) {
            const double x = pass == 0 ? u : pow(10.0, u / 3.0); /* (pass 1: 1e-20 to 1e20) */
            const omni_real got = omni_atan((omni_real)x);
            const long double ref = atanl((long double)(omni_real)x);
            const omni_real rounded = (omni_real)ref;
            const double ulp = (double)(TOL(nextafter, nextafterf)(omni_fabs(rounded), (omni_real)INFINITY) -
                                        omni_fabs(rounded));
            const double ulps = fabs((double)((long double)got - ref)) / ulp;
            if (ulps > worst) {
                worst = ulps;
                worst_x = x;
            }
            ck_assert_msg(omni_atan(-(omni_real)x) == -got, "atan is not odd at %.17g", x);
            points++;
        }
    ck_assert_msg(worst <= TOL(2.0, 3.0), "own atan: %.3f ulp at x = %.17g (of %ld points)", worst, worst_x, points);
    ck_assert_near((double)omni_atan((omni_real)INFINITY), TEST_PI / 2.0, TOL(1e-16, 1e-7));
    ck_assert_near((double)omni_atan(-(omni_real)INFINITY), -TEST_PI / 2.0, TOL(1e-16, 1e-7));
    ck_assert(isnan(omni_atan((omni_real)NAN)));
}
END_TEST
#endif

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
#if !defined(OMNI_NUM_FIXED)
    tcase_add_test(tc, own_atan_within_its_ulps);
#endif
    tcase_add_test(tc, linear_saturates_at_the_knee);
    tcase_add_test(tc, table_interpolates_and_scales);
    suite_add_tcase(s, tc);
    return s;
}

/* SPDX-License-Identifier: MIT */
/* The fixed-point primitives of include/omnisim/fixed.h against double. */
#include <omnisim/fixed.h>

#include "suites.h"
#include "test_util.h"

static double val(omni_q q, int frac) { return ldexp((double)q, -frac); }

static uint64_t rng = 0x2545F4914F6CDD1Dull;
static int32_t random_q(void)
{
    xorshift64(&rng);
    return (int32_t)(uint32_t)(rng >> 17) >> (int)(rng % 24u); /* spread over magnitudes */
}

START_TEST(products_round_to_nearest)
{
    static const int formats[][3] = {{16, 16, 16}, {24, 24, 24}, {24, 20, 24},
                                     {12, 12, 30}, {30, 30, 30}, {28, 24, 20}};
    for (size_t f = 0; f < sizeof formats / sizeof formats[0]; f++) {
        int fa = formats[f][0], fb = formats[f][1], fc = formats[f][2];
        for (int k = 0; k < 20000; k++) {
            omni_q a = random_q(), b = random_q();
            uint32_t overflows = 0;
            omni_q c = omni_q_mul(a, fa, b, fb, fc, &overflows);
            /* |a b| < 2^62: exact in x86's 64-bit long double mantissa */
            double exact = (double)roundl(ldexpl((long double)a * (long double)b, fc - fa - fb));
            if (fabs(exact) > OMNI_Q_MAX) {
                ck_assert_int_eq(overflows, 1);
                ck_assert_int_eq(c, exact > 0 ? OMNI_Q_MAX : -OMNI_Q_MAX);
            } else {
                ck_assert_int_eq(overflows, 0);
                ck_assert_msg((double)c == exact, "Q%d x Q%d -> Q%d: %d * %d = %d, expected %.0f", fa, fb, fc, a, b,
                              c, exact);
            }
        }
    }
}
END_TEST

START_TEST(quotients_round_to_nearest)
{
    static const int formats[][3] = {{16, 16, 16}, {24, 24, 24}, {20, 24, 30}, {30, 12, 12}, {12, 30, 20},
                                     {0, 31, 31}, {31, 0, 0}};
    for (size_t f = 0; f < sizeof formats / sizeof formats[0]; f++) {
        int fa = formats[f][0], fb = formats[f][1], fc = formats[f][2];
        for (int k = 0; k < 20000; k++) {
            omni_q a = random_q(), b = random_q();
            if (b == 0)
                continue;
            uint32_t overflows = 0;
            omni_q c = omni_q_div(a, fa, b, fb, fc, &overflows);
            long double q = ldexpl((long double)a / (long double)b, fc - fa + fb);
            if (fabsl(q) >= (long double)OMNI_Q_MAX + 0.5L) {
                ck_assert_msg(overflows == 1, "%d / %d (Q%d/Q%d -> Q%d) = %d, expected %.3Lf to saturate", a, b, fa, fb,
                              fc, c, q);
                continue;
            }
            ck_assert_int_eq(overflows, 0);
            /* Within half a count (the long double quotient is itself rounded). */
            ck_assert_msg(fabsl((long double)c - q) <= 0.5L + 1e-15L * fabsl(q),
                          "%d / %d (Q%d/Q%d -> Q%d) = %d, expected %.3Lf", a, b, fa, fb, fc, c, q);
        }
    }
}
END_TEST

START_TEST(saturation_is_counted)
{
    uint32_t overflows = 0;
    ck_assert_int_eq(omni_q_add(OMNI_Q_MAX, 1, &overflows), OMNI_Q_MAX);
    ck_assert_int_eq(omni_q_sub(-OMNI_Q_MAX, 5, &overflows), -OMNI_Q_MAX);
    ck_assert_int_eq(omni_q_mul(1 << 30, 16, 1 << 30, 16, 16, &overflows), OMNI_Q_MAX);
    ck_assert_int_eq(omni_q_div(1, 0, 0, 0, 0, &overflows), OMNI_Q_MAX);
    ck_assert_int_eq(omni_q_div(0, 0, 0, 0, 0, &overflows), 0);
    ck_assert_int_eq(omni_q_convert(1 << 20, 10, 30, &overflows), OMNI_Q_MAX);
    ck_assert_int_eq(omni_q_sqrt(-4, 0, 0, &overflows), 0);
    ck_assert_uint_eq(overflows, 7);
    /* and nothing else counts */
    overflows = 0;
    ck_assert_int_eq(omni_q_add(OMNI_Q_MAX - 1, 1, &overflows), OMNI_Q_MAX);
    ck_assert_int_eq(omni_q_convert(-3, 2, 0, &overflows), -1); /* -0.75 rounds to -1 */
    ck_assert_int_eq(omni_q_convert(-2, 2, 0, &overflows), -1); /* -0.5: ties away from zero */
    ck_assert_uint_eq(overflows, 0);
}
END_TEST

/* atan2 within 2e-9 rad (half a Q3.28 count is 1.9e-9) over all quadrants and
 * 20 binary orders of magnitude. */
START_TEST(atan2_within_1e7_rad)
{
    double worst = 0.0;
    for (int e = 0; e <= 20; e++) {
        double r = ldexp(1.0, 10 + e); /* radius in counts: 2^10 .. 2^30 */
        for (int k = 0; k < 3600; k++) {
            double phi = -TEST_PI + (k + 0.5) * (2.0 * TEST_PI / 3600.0);
            omni_q x = (omni_q)lround(r * cos(phi)), y = (omni_q)lround(r * sin(phi));
            double got = val(omni_q_atan2(y, x), OMNI_Q_ANGLE_FRAC), want = atan2((double)y, (double)x);
            worst = fmax(worst, fabs(got - want));
        }
    }
    ck_assert_msg(worst <= 2e-9, "atan2 off by %.3g rad", worst);
    ck_assert_int_eq(omni_q_atan2(0, -5), OMNI_Q_PI);
    ck_assert_int_eq(omni_q_atan2(7, 0), OMNI_Q_HALF_PI);
    ck_assert_int_eq(omni_q_atan2(0, 0), 0);
    /* The friction curve's use: atan(k s) as atan2(k s, 1) with k s in Q7.24. */
    for (double ks = -100.0; ks <= 100.0; ks += 0.0137) {
        omni_q q = (omni_q)lround(ldexp(ks, 24));
        double got = val(omni_q_atan2(q, 1 << 24), OMNI_Q_ANGLE_FRAC);
        ck_assert_msg(fabs(got - atan(val(q, 24))) <= 2e-9, "atan(%g) = %.12g", ks, got);
    }
}
END_TEST

/* sin and cos within 5e-10 plus half an output count (4.7e-10), -8 .. 8 rad. */
START_TEST(sincos_within_a_count)
{
    double worst = 0.0;
    for (int k = -200000; k <= 200000; k++) {
        omni_q a = (omni_q)lround(ldexp(k * 3.9e-5, OMNI_Q_ANGLE_FRAC));
        omni_q s, c;
        omni_q_sincos(a, &s, &c);
        double phi = val(a, OMNI_Q_ANGLE_FRAC);
        worst = fmax(worst, fmax(fabs(val(s, 30) - sin(phi)), fabs(val(c, 30) - cos(phi))));
    }
    ck_assert_msg(worst <= 5e-10 + ldexp(0.5, -30), "sin/cos off by %.3g", worst);
}
END_TEST

START_TEST(sqrt_rounds_to_nearest)
{
    uint32_t overflows = 0;
    for (int k = 0; k < 20000; k++) {
        omni_q a = random_q();
        a = a < 0 ? -a : a;
        omni_q r = omni_q_sqrt(a, 16, 16, &overflows);
        long double want = roundl(sqrtl(ldexpl((long double)a, 16)));
        ck_assert_msg((long double)r == want, "sqrt of %d (Q16) = %d, expected %.0Lf", a, r, want);
    }
    ck_assert_int_eq(omni_q_sqrt(4 << 24, 24, 24, &overflows), 2 << 24);
    ck_assert_uint_eq(overflows, 0);
}
END_TEST

Suite *suite_fixed(void)
{
    Suite *s = suite_create("fixed");
    TCase *tc = tcase_create("arithmetic");
    tcase_add_test(tc, products_round_to_nearest);
    tcase_add_test(tc, quotients_round_to_nearest);
    tcase_add_test(tc, saturation_is_counted);
    suite_add_tcase(s, tc);
    tc = tcase_create("functions");
    tcase_add_test(tc, atan2_within_1e7_rad);
    tcase_add_test(tc, sincos_within_a_count);
    tcase_add_test(tc, sqrt_rounds_to_nearest);
    suite_add_tcase(s, tc);
    return s;
}

/* SPDX-License-Identifier: MIT */
/* The Q31.32 arithmetic of include/omnisim/q32.h (the fixed-point build's
 * number type), in every build: products and quotients against the exact
 * 128-bit results, the functions against double, saturation and the
 * non-finite values. */
#include <omnisim/q32.h>

#include "suites.h"
#include "test_util.h"

__extension__ typedef __int128 wide; /* the exact reference (GCC and Clang) */

static uint64_t rng = 0x9E3779B97F4A7C15ull;
static uint64_t next(void) { return xorshift64(&rng); }

/* A finite value of random sign spread over magnitudes 2^-32 .. 2^max_bits. */
static int64_t random_value(int max_bits)
{
    uint64_t r = next();
    int64_t v = (int64_t)(r >> (64 - 32 - max_bits)) >> (int)(next() % (uint64_t)(32 + max_bits));
    return (r & 1u) ? -v : v;
}

/* n / d rounded to nearest, ties away from zero, exactly. */
static wide round_div(wide n, wide d)
{
    int negative = (n < 0) != (d < 0);
    wide un = n < 0 ? -n : n, ud = d < 0 ? -d : d;
    wide q = (2 * un + ud) / (2 * ud);
    return negative ? -q : q;
}

static double val(int64_t x) { return omni_q32_to_double(x); }

START_TEST(products_are_the_rounded_exact_products)
{
    for (int k = 0; k < 200000; k++) {
        int64_t a = random_value(13), b = random_value(13);
        wide exact = round_div((wide)a * b, (wide)1 << 32);
        int64_t got = omni_q32_mul(a, b);
        if (exact > -OMNI_Q32_LIMIT && exact < OMNI_Q32_LIMIT)
            ck_assert_msg(got == (int64_t)exact, "%lld * %lld = %lld, expected %lld", (long long)a, (long long)b,
                          (long long)got, (long long)exact);
        else
            ck_assert_msg(got == (exact < 0 ? -OMNI_Q32_INF : OMNI_Q32_INF), "%lld * %lld saturates", (long long)a,
                          (long long)b);
    }
    ck_assert(omni_q32_mul(OMNI_Q32_ONE / 2, 3) == 2);  /* 1.5 counts: ties away from zero */
    ck_assert(omni_q32_mul(OMNI_Q32_ONE / 2, -3) == -2);
}
END_TEST

START_TEST(quotients_are_the_rounded_exact_quotients)
{
    for (int k = 0; k < 200000; k++) {
        int64_t a = random_value(20), b = random_value(12);
        if (b == 0)
            continue;
        wide exact = round_div((wide)a * ((wide)1 << 32), b);
        int64_t got = omni_q32_div(a, b);
        if (exact > -OMNI_Q32_LIMIT && exact < OMNI_Q32_LIMIT)
            ck_assert_msg(got == (int64_t)exact, "%lld / %lld = %lld, expected %lld", (long long)a, (long long)b,
                          (long long)got, (long long)exact);
        else
            ck_assert_msg(!omni_q32_isfinite(got), "%lld / %lld saturates", (long long)a, (long long)b);
    }
    /* divisors above 2^32 (values above 1) take the bit-by-bit long division */
    ck_assert(omni_q32_div(OMNI_Q32_CONST(10.0), OMNI_Q32_CONST(4.0)) == OMNI_Q32_CONST(2.5));
    ck_assert(omni_q32_div(OMNI_Q32_CONST(1.0), OMNI_Q32_CONST(3.0)) == 1431655765); /* 2^32 / 3 rounded */
}
END_TEST

START_TEST(saturation_stands_for_infinity)
{
    const int64_t inf = OMNI_Q32_INF, big = OMNI_Q32_CONST(1e5);
    ck_assert(omni_q32_isfinite(OMNI_Q32_MAX) && !omni_q32_isfinite(OMNI_Q32_LIMIT));
    ck_assert(omni_q32_mul(big, big) == inf);         /* 1e10 is beyond 2^27 */
    ck_assert(omni_q32_mul(big, -big) == -inf);
    ck_assert(omni_q32_mul(inf, OMNI_Q32_CONST(1e-6)) == inf); /* sticky: not 2^28 * 1e-6 */
    ck_assert(!omni_q32_isfinite(omni_q32_mul(-inf, 0))); /* inf * 0: not finite */
    ck_assert(omni_q32_div(OMNI_Q32_ONE, 0) == inf);
    ck_assert(omni_q32_div(-OMNI_Q32_ONE, 0) == -inf);
    ck_assert(omni_q32_div(0, 0) == inf);
    ck_assert(omni_q32_div(OMNI_Q32_ONE, inf) == 0);
    ck_assert(omni_q32_div(inf, OMNI_Q32_ONE) == inf);
    ck_assert(!omni_q32_isfinite(inf - OMNI_Q32_MAX)); /* inf plus anything finite stays infinite */
    ck_assert(omni_q32_from_int(134217727) == (int64_t)134217727 * OMNI_Q32_ONE);
    ck_assert(omni_q32_from_int(134217728) == inf && omni_q32_from_int(-134217728) == -inf);
    ck_assert(OMNI_Q32_CONST(1e30) == OMNI_Q32_MAX && OMNI_Q32_CONST(-1e30) == -OMNI_Q32_MAX);
    ck_assert(omni_q32_from_double(1e9) == inf && omni_q32_from_double((double)NAN) == OMNI_Q32_NAN);
    ck_assert(isnan(val(OMNI_Q32_NAN)) && isinf(val(inf)) && val(-inf) < 0.0);
    ck_assert(omni_q32_isnan(OMNI_Q32_NAN + OMNI_Q32_CONST(1e6)) && !omni_q32_isnan(-inf));
    /* 7 infinite terms do not wrap around */
    int64_t sum = 0;
    for (int k = 0; k < 7; k++)
        sum += -inf;
    ck_assert(sum < -OMNI_Q32_LIMIT);
}
END_TEST

START_TEST(conversions_truncate_and_floor)
{
    ck_assert(omni_q32_to_int(OMNI_Q32_CONST(2.75)) == 2);
    ck_assert(omni_q32_to_int(OMNI_Q32_CONST(-2.75)) == -2); /* toward zero, as C's cast */
    ck_assert(omni_q32_floor(OMNI_Q32_CONST(-2.25)) == OMNI_Q32_CONST(-3.0));
    ck_assert(omni_q32_floor(OMNI_Q32_CONST(2.25)) == OMNI_Q32_CONST(2.0));
    ck_assert(omni_q32_fabs(OMNI_Q32_CONST(-0.5)) == OMNI_Q32_CONST(0.5));
    ck_assert(OMNI_Q32_CONST(0.001) == 4294967); /* 0.001 * 2^32 = 4294967.296 */
    ck_assert(omni_q32_from_double(-0.001) == -4294967);
    ck_assert_double_eq_tol(val(OMNI_Q32_CONST(60.43)), 60.43, 1.2e-10);
}
END_TEST

START_TEST(sqrt_is_correctly_rounded)
{
    for (int k = 0; k < 100000; k++) {
        int64_t x = random_value(26);
        x = x < 0 ? -x : x;
        wide n = (wide)x << 32, r = 0;
        /* the exact rounded root by bisection on 128 bits */
        wide lo = 0, hi = (wide)1 << 50;
        while (lo < hi) {
            wide mid = (lo + hi + 1) / 2;
            if (mid * mid <= n)
                lo = mid;
            else
                hi = mid - 1;
        }
        r = lo + (n - lo * lo > lo); /* n >= (r + 1/2)^2 */
        ck_assert_msg(omni_q32_sqrt(x) == (int64_t)r, "sqrt of %lld", (long long)x);
    }
    ck_assert(omni_q32_sqrt(OMNI_Q32_CONST(4.0)) == OMNI_Q32_CONST(2.0));
    ck_assert(omni_q32_sqrt(-1) == OMNI_Q32_NAN);
    ck_assert(omni_q32_sqrt(OMNI_Q32_INF) == OMNI_Q32_INF);
}
END_TEST

START_TEST(atan_within_5e_9_rad)
{
    /* The friction curve's atan(k s): k s from grip (1e-6) to full slide (1e4). */
    double worst = 0.0;
    for (int k = 0; k < 20000; k++) {
        double x = (k % 2 ? -1.0 : 1.0) * pow(10.0, -6.0 + 10.0 * (double)k / 20000.0);
        int64_t q = omni_q32_from_double(x);
        worst = fmax(worst, fabs(val(omni_q32_atan(q)) - atan(val(q))));
    }
    /* measured 3.5e-9: half a Q3.28 count of the CORDIC, and the operands
     * shifted into 30 bits */
    ck_assert_msg(worst < 5e-9, "atan off by %.3g rad", worst);
    ck_assert(omni_q32_atan(0) == 0);
    ck_assert_double_eq_tol(val(omni_q32_atan(OMNI_Q32_INF)), TEST_PI / 2, 1e-8); /* atan(2^28) */
    ck_assert_double_eq_tol(val(omni_q32_atan2(-OMNI_Q32_ONE, -OMNI_Q32_ONE)), -0.75 * TEST_PI, 5e-9);
}
END_TEST

START_TEST(sin_cos_within_5e_9)
{
    /* Headings over many turns: the reduction by whole turns of 2 pi. */
    double worst = 0.0;
    for (int k = -20000; k <= 20000; k++) {
        int64_t q = omni_q32_from_double(k * 0.005123);
        int64_t s, c;
        omni_q32_sincos(q, &s, &c);
        double a = val(q);
        worst = fmax(worst, fmax(fabs(val(s) - sin(a)), fabs(val(c) - cos(a))));
    }
    /* measured 2.5e-9: the angle rounded to Q3.28 (1.9e-9), the result to Q1.30 (4.7e-10) */
    ck_assert_msg(worst < 5e-9, "sin/cos off by %.3g", worst);
    int64_t s, c;
    omni_q32_sincos(OMNI_Q32_INF, &s, &c);
    ck_assert(omni_q32_isnan(s) && omni_q32_isnan(c));
}
END_TEST

START_TEST(can_counts_are_exact_for_whole_reciprocal_scales)
{
    const int64_t ms = OMNI_Q32_CONST(0.001), cm = OMNI_Q32_CONST(0.01);
    ck_assert(omni_q32_per_unit(ms) == 1000 && omni_q32_per_unit(cm) == 100 && omni_q32_per_unit(OMNI_Q32_ONE) == 1);
    ck_assert(omni_q32_per_unit(OMNI_Q32_CONST(0.3)) == 0);
    ck_assert(omni_q32_of_counts(2000, ms) == OMNI_Q32_CONST(2.0)); /* not 2000 * 0.000999999931 */
    ck_assert(omni_q32_counts(OMNI_Q32_CONST(1.5), ms) == 1500);
    ck_assert(omni_q32_counts(OMNI_Q32_CONST(-0.0015), ms) == -2); /* ties away from zero */
    for (int k = 0; k < 100000; k++) {
        int64_t count = (int64_t)(next() >> 32) - (k % 2 ? 0 : (int64_t)1 << 31); /* 32-bit counts */
        int64_t v = omni_q32_of_counts(count, ms);
        ck_assert(v == (int64_t)round_div((wide)count * ((wide)1 << 32), 1000));
        ck_assert_msg(omni_q32_counts(v, ms) == count, "count %lld", (long long)count);
    }
    ck_assert(omni_q32_counts(OMNI_Q32_INF, ms) == INT64_MAX);
    ck_assert(omni_q32_counts(OMNI_Q32_CONST(1.0), OMNI_Q32_CONST(0.3)) == 3); /* not whole: the ratio */
}
END_TEST

Suite *suite_q32(void)
{
    Suite *s = suite_create("q32");
    TCase *tc = tcase_create("arithmetic");
    tcase_add_test(tc, products_are_the_rounded_exact_products);
    tcase_add_test(tc, quotients_are_the_rounded_exact_quotients);
    tcase_add_test(tc, saturation_stands_for_infinity);
    tcase_add_test(tc, conversions_truncate_and_floor);
    suite_add_tcase(s, tc);
    tc = tcase_create("functions");
    tcase_add_test(tc, sqrt_is_correctly_rounded);
    tcase_add_test(tc, atan_within_5e_9_rad);
    tcase_add_test(tc, sin_cos_within_5e_9);
    tcase_add_test(tc, can_counts_are_exact_for_whole_reciprocal_scales);
    suite_add_tcase(s, tc);
    return s;
}

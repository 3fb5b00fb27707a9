/* SPDX-License-Identifier: MIT */
/* The 32-bit arithmetic of the fixed-point build's kernel (lib/qformat.h),
 * in every build: products, ratios and roots against the exact
 * results, the CORDIC arctangent against double, the values with their own
 * exponent (omni_qc) against double, saturation and the Q31.32 conversions. */
#include <math.h>

#include "../lib/qformat.h"
#include "suites.h"
#include "test_util.h"

static uint64_t rng = 0x2545F4914F6CDD1Dull;

/* A finite value of random sign below 2^bits (and mostly well below it). */
static int32_t random_q(int bits)
{
    const uint64_t r = xorshift64(&rng);
    const int32_t v = (int32_t)((r >> 8) & ((1u << bits) - 1u)) >> (int)(xorshift64(&rng) % (uint64_t)bits);
    return (r & 1u) ? -v : v;
}

/* round(p / 2^shift), ties away from zero, saturated to +-Q_INF from Q_LIMIT on. */
static int32_t expected_rounded(int64_t p, int shift)
{
    const int negative = p < 0;
    uint64_t m = negative ? 0u - (uint64_t)p : (uint64_t)p;
    if (shift > 0)
        m = (m + ((uint64_t)1 << (shift - 1))) >> shift;
    const int32_t v = m >= (uint64_t)Q_LIMIT ? Q_INF : (int32_t)m;
    return negative ? -v : v;
}

START_TEST(products_are_the_rounded_exact_products)
{
    for (int k = 0; k < 200000; k++) {
        const int32_t a = random_q(27), b = random_q(27);
        const int shift = (int)(xorshift64(&rng) % 56u);
        const int32_t got = q_mul(a, b, shift), want = expected_rounded((int64_t)a * b, shift);
        ck_assert_msg(got == want, "%d * %d >> %d = %d, expected %d", a, b, shift, got, want);
    }
    ck_assert_int_eq(q_mul(3, 1, 1), 2); /* 1.5: ties away from zero */
    ck_assert_int_eq(q_mul(-3, 1, 1), -2);
    ck_assert_int_eq(q_mul(Q_LIMIT - 1, 2, 0), Q_INF); /* saturation, not a wrap */
    ck_assert_int_eq(q_mul(Q_INF, 0, 10), Q_INF);       /* infinities are sticky */
    ck_assert_int_eq(q_mul(-Q_INF, 1, 40), -Q_INF);
    ck_assert_int_eq(q_mul(5, 7, -2), 140); /* a negative shift multiplies */
}
END_TEST

START_TEST(ratios_and_roots_are_exact_to_the_last_bit)
{
    for (int k = 0; k < 100000; k++) {
        const uint32_t den = 1u + (uint32_t)(xorshift64(&rng) % ((uint64_t)Q_LIMIT - 1u));
        const uint32_t num = (uint32_t)(xorshift64(&rng) % (uint64_t)Q_LIMIT);
        const int frac = (int)(xorshift64(&rng) % 27u);
        const uint64_t scaled = (uint64_t)num << frac;
        uint64_t want = (2u * scaled + den) / (2u * (uint64_t)den); /* round(num 2^frac / den) */
        if (want >= (uint64_t)Q_LIMIT)
            want = (uint64_t)Q_LIMIT;
        ck_assert_msg(q_ratio(num, den, frac) == (uint32_t)want, "%u / %u (%d bits)", num, den, frac);
        const int32_t x = (int32_t)(xorshift64(&rng) % 0x7FFFFFFFull);
        const int32_t root = q_sqrt(x);
        /* the nearest integer to sqrt(x): (r - 1/2)^2 <= x < (r + 1/2)^2 */
        ck_assert_msg((int64_t)root * root - root < x && (int64_t)root * root + root >= x, "sqrt(%d) = %d", x, root);
    }
    ck_assert_int_eq(q_sqrt(0), 0);
    ck_assert_int_eq(q_sqrt(-4), 0);
}
END_TEST

START_TEST(the_cordic_arctangent_is_within_3e_8_rad)
{
    double worst = 0.0;
    for (int k = 0; k < 20000; k++) {
        const int32_t x = 1 + (int32_t)(xorshift64(&rng) % (uint64_t)Q_LIMIT) / (1 << (k % 20));
        const int32_t y = random_q(28);
        const double got = q_atan2(y, x) / (double)(1 << QF_ANG), want = atan2((double)y, (double)x);
        worst = fmax(worst, fabs(got - want));
    }
    ck_assert_msg(worst < 3e-8, "atan2 off by %g rad", worst);
    ck_assert_int_eq(q_atan2(0, 5), 0);
}
END_TEST

static double qc_value(omni_qc c)
{
    return ldexp((double)c.m, -c.f);
}

START_TEST(values_with_their_own_exponent_keep_25_bits)
{
    for (int k = 0; k < 50000; k++) {
        const omni_qc a = qc_norm(random_q(30), (int)(xorshift64(&rng) % 40u)),
                      b = qc_norm(random_q(30), (int)(xorshift64(&rng) % 40u));
        const double va = qc_value(a), vb = qc_value(b);
        ck_assert(a.m == 0 || (q_mag(a.m) >= (1u << 25) && q_mag(a.m) < (1u << 26)));
        ck_assert_msg(fabs(qc_value(qc_mul(a, b)) - va * vb) <= 6e-8 * fabs(va * vb), "%g * %g", va, vb);
        /* a sum is exact to its larger term's resolution, with four guard bits */
        ck_assert_msg(fabs(qc_value(qc_add(a, b)) - (va + vb)) <= 6e-8 * fmax(fabs(va), fabs(vb)), "%g + %g", va, vb);
        if (a.m != 0)
            ck_assert_msg(fabs(qc_value(qc_recip(a)) - 1.0 / va) <= 6e-8 / fabs(va), "1 / %g", va);
    }
}
END_TEST

START_TEST(conversions_from_q31_32_round_and_saturate)
{
    ck_assert_int_eq(q_from_q32(OMNI_Q32_CONST(1.5), 20), 3 << 19);
    ck_assert_int_eq(q_from_q32(OMNI_Q32_CONST(-1.5), 20), -(3 << 19));
    ck_assert_int_eq(q_from_q32(OMNI_Q32_CONST(200.0), 20), Q_INF); /* beyond +-128 */
    ck_assert_int_eq(q_from_q32(OMNI_Q32_INF, 20), Q_INF);
    ck_assert_int_eq(q_from_q32(-OMNI_Q32_INF, 20), -Q_INF);
    ck_assert(q_to_q32(3 << 19, 20) == OMNI_Q32_CONST(1.5));
    ck_assert(q_to_q32(Q_INF, 20) == OMNI_Q32_INF);
    for (int k = 0; k < 10000; k++) {
        const int32_t v = random_q(27);
        ck_assert_int_eq(q_from_q32(q_to_q32(v, 22), 22), v);
    }
}
END_TEST

Suite *suite_qformat(void)
{
    Suite *s = suite_create("qformat");
    TCase *tc = tcase_create("qformat");
    tcase_add_test(tc, products_are_the_rounded_exact_products);
    tcase_add_test(tc, ratios_and_roots_are_exact_to_the_last_bit);
    tcase_add_test(tc, the_cordic_arctangent_is_within_3e_8_rad);
    tcase_add_test(tc, values_with_their_own_exponent_keep_25_bits);
    tcase_add_test(tc, conversions_from_q31_32_round_and_saturate);
    suite_add_tcase(s, tc);
    return s;
}

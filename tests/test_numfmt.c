/* SPDX-License-Identifier: MIT */
/* format_g9 against the C library's own snprintf("%.9g"), byte for byte. */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "csv/numfmt.h"
#include "suites.h"

/* xorshift64*, fixed seed per test: the same values on every run. */
static uint64_t rng_state;

static void rng_seed(uint64_t seed)
{
    rng_state = seed != 0 ? seed : 1;
}

static uint64_t rng_next(void)
{
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return rng_state * UINT64_C(2685821657736338717);
}

/* Uniform in [0, n). */
static uint64_t rng_below(uint64_t n)
{
    return rng_next() % n;
}

static double from_bits(uint64_t bits)
{
    double x;
    memcpy(&x, &bits, sizeof x);
    return x;
}

static uint64_t checked, failed;
static double first_x;
static char first_want[64], first_got[64];
static size_t first_len;

static void reset(void)
{
    checked = failed = 0;
}

static void check(double x)
{
    char want[64], got[64];
    memset(got, 0x55, sizeof got);
    int wl = snprintf(want, sizeof want, "%.9g", x);
    size_t gl = format_g9(got, x);
    checked++;
    int bad = wl < 0 || gl != (size_t)wl || gl >= FORMAT_G9_MAX || memcmp(want, got, gl + 1) != 0;
    for (size_t i = FORMAT_G9_MAX; i < sizeof got; i++)
        bad |= (unsigned char)got[i] != 0x55;
    if (bad && failed++ == 0) {
        first_x = x;
        first_len = gl;
        snprintf(first_want, sizeof first_want, "%s", want);
        got[sizeof got - 1] = '\0';
        got[gl < sizeof got - 1 ? gl : sizeof got - 1] = '\0';
        snprintf(first_got, sizeof first_got, "%s", got);
    }
}

/* x and its neighbours up to ulps steps away on both sides. */
static void check_around(double x, int ulps)
{
    check(x);
    double up = x, down = x;
    for (int i = 0; i < ulps; i++) {
        up = nextafter(up, HUGE_VAL);
        down = nextafter(down, -HUGE_VAL);
        check(up);
        check(down);
    }
}

static void check_both_signs(double x)
{
    check(x);
    check(-x);
}

#define REPORT()                                                                                                 \
    ck_assert_msg(failed == 0,                                                                                   \
                  "%llu of %llu differ; first: x = %a (%.17g): snprintf \"%s\", format_g9 \"%s\" (length %zu)", \
                  (unsigned long long)failed, (unsigned long long)checked, first_x, first_x, first_want,      \
                  first_got, first_len)

START_TEST(random_bit_patterns)
{
    reset();
    rng_seed(0x9e3779b97f4a7c15u);
    for (int i = 0; i < 400000; i++)
        check(from_bits(rng_next())); /* every binade, subnormals, a few inf and nan */
    REPORT();
}
END_TEST

START_TEST(random_magnitudes_1e_30_to_1e30)
{
    reset();
    rng_seed(12345);
    for (int i = 0; i < 600000; i++) {
        double m = 1.0 + (double)(rng_next() >> 12) * 0x1p-52; /* 53 random bits */
        int b = (int)rng_below(201) - 100;                      /* 2^-100 .. 2^100 */
        double x = ldexp(m, b);
        check(rng_next() & 1 ? -x : x);
    }
    REPORT();
}
END_TEST

START_TEST(every_binade)
{
    reset();
    rng_seed(777);
    for (int b = -1074; b <= 1023; b++) {
        double p = ldexp(1.0, b);
        check_around(p, 2);
        check_both_signs(p);
        for (int i = 0; i < 40; i++) {
            double m = 1.0 + (double)(rng_next() >> 12) * 0x1p-52;
            double x = b >= -1022 ? ldexp(m, b) : ldexp(floor(ldexp(m, 52 + b + 1074)), -1074);
            check_both_signs(x);
        }
    }
    check_both_signs(DBL_MAX);
    check_both_signs(DBL_MIN);
    check_both_signs(nextafter(0.0, 1.0));
    check_both_signs(nextafter(DBL_MIN, 0.0));
    check_around(DBL_MAX, 20);
    REPORT();
}
END_TEST

START_TEST(floats_widened)
{
    reset();
    rng_seed(4242);
    for (int i = 0; i < 300000; i++) {
        uint32_t bits = (uint32_t)(rng_next() >> 32);
        float f;
        memcpy(&f, &bits, sizeof f);
        check((double)f);
    }
    REPORT();
}
END_TEST

START_TEST(integers)
{
    reset();
    rng_seed(99);
    for (int i = -100000; i <= 100000; i++)
        check((double)i);
    uint64_t pow10_u64[20];
    pow10_u64[0] = 1;
    for (int k = 1; k < 20; k++)
        pow10_u64[k] = pow10_u64[k - 1] * 10u;
    for (int i = 0; i < 300000; i++) {
        int digits = 1 + (int)rng_below(19);
        uint64_t v = pow10_u64[digits - 1] + rng_below(pow10_u64[digits] - pow10_u64[digits - 1]);
        check_both_signs((double)v);
    }
    /* Round numbers: 9 significant digits then zeros, and 10^k + small. */
    for (int i = 0; i < 50000; i++) {
        uint64_t v = 100000000u + rng_below(900000000u);
        int z = (int)rng_below(11);
        check((double)(v * pow10_u64[z]));
        check((double)(v / pow10_u64[1 + rng_below(8)]));
    }
    REPORT();
}
END_TEST

START_TEST(near_powers_of_ten)
{
    reset();
    char text[64];
    for (int k = -325; k <= 308; k++) {
        snprintf(text, sizeof text, "1e%d", k);
        check_around(strtod(text, NULL), 40);
        /* Where 9 digits carry into the next power: 9.999999995e(k-1) and 9.99999999e(k-1). */
        snprintf(text, sizeof text, "9.999999995e%d", k - 1);
        check_around(strtod(text, NULL), 40);
        snprintf(text, sizeof text, "9.99999999e%d", k - 1);
        check_around(strtod(text, NULL), 8);
        snprintf(text, sizeof text, "1.000000005e%d", k);
        check_around(strtod(text, NULL), 8);
    }
    /* The switches between fixed and scientific notation. */
    static const double edges[] = {1e-5,       1e-4,         9.9999999e-5, 9.99999995e-5, 9.999999949e-5,
                                   9.99999996e-5, 99999999.0, 999999999.0,  999999999.4,   999999999.5,
                                   999999999.6,   1e9,        1e9 + 1,      123456789.0,   0.000123456789};
    for (size_t i = 0; i < sizeof edges / sizeof edges[0]; i++) {
        check_around(edges[i], 4);
        check_around(-edges[i], 4);
    }
    REPORT();
}
END_TEST

/* Decimal strings with exactly 9 and 10 significant digits, the 10-digit ones
 * ending in 5 (ties in decimal, near-ties once rounded to binary), with their
 * neighbouring doubles. */
START_TEST(nine_and_ten_digits)
{
    reset();
    rng_seed(2024);
    char text[64];
    for (int i = 0; i < 40000; i++) {
        int e = i % 4 == 0 ? (int)rng_below(630) - 322 : (int)rng_below(61) - 30;
        unsigned long nine = 100000000ul + (unsigned long)rng_below(900000000u);
        snprintf(text, sizeof text, "%lue%d", nine, e - 8);
        check_around(strtod(text, NULL), 1);
        unsigned long ten = 100000000ul + (unsigned long)rng_below(900000000u);
        snprintf(text, sizeof text, "%lu5e%d", ten, e - 9);
        check_around(strtod(text, NULL), 2);
    }
    check_both_signs(0.1234567885);
    check_both_signs(0.1234567895);
    check_both_signs(1.234567885);
    check_both_signs(2.5e-9);
    REPORT();
}
END_TEST

/* Values exactly halfway between two 9-digit results: glibc rounds them to even. */
START_TEST(exact_ties)
{
    reset();
    rng_seed(31337);
    for (int i = 0; i < 40000; i++) {
        /* 10-digit integers ending in 5, times 10^j while exact. */
        uint64_t m = (100000000u + rng_below(900000000u)) * 10u + 5u;
        for (uint64_t v = m; v < (UINT64_C(1) << 53); v *= 10u)
            check_both_signs((double)v);
        /* n + odd / 2^j with 10 - j integer digits: 10 digits ending in 5. */
        int j = 1 + (int)rng_below(9);
        uint64_t lo = 1, hi;
        for (int d = 1; d < 10 - j; d++)
            lo *= 10u;
        hi = lo * 10u;
        if (j == 9) {
            lo = 1;
            hi = 10;
        }
        uint64_t n = lo + rng_below(hi - lo);
        uint64_t odd = 2u * rng_below(UINT64_C(1) << (j - 1)) + 1u;
        check_both_signs(ldexp((double)n, 0) + ldexp((double)odd, -j));
    }
    /* Small dyadic rationals: every sort of digit count, some ties. */
    for (uint32_t m = 1; m < 20000; m += 2)
        for (int j = 1; j <= 45; j += 2)
            check(ldexp((double)m, -j));
    REPORT();
}
END_TEST

START_TEST(specials)
{
    reset();
    check(0.0);
    check(-0.0);
    check(HUGE_VAL);
    check(-HUGE_VAL);
    check((double)NAN);
    check(-(double)NAN);
    check_both_signs(1.0);
    check_both_signs(0.1);
    check_both_signs(DBL_EPSILON);
    check_both_signs(3.14159265358979323846);
    REPORT();
    char buf[FORMAT_G9_MAX];
    ck_assert_uint_eq(format_g9(buf, -0.0), 2);
    ck_assert_str_eq(buf, "-0");
    ck_assert_uint_eq(format_g9(buf, 0.0), 1);
    ck_assert_str_eq(buf, "0");
    ck_assert_uint_eq(format_g9(buf, -1.5e-300), 9);
    ck_assert_str_eq(buf, "-1.5e-300");
}
END_TEST

START_TEST(rows)
{
    rng_seed(5);
    double v[49];
    char want[49 * 40], got[49 * FORMAT_G9_MAX + 1];
    for (int r = 0; r < 2000; r++) {
        size_t n = 1 + (size_t)rng_below(49);
        size_t wl = 0;
        for (size_t i = 0; i < n; i++) {
            v[i] = rng_next() & 1 ? ldexp((double)(int64_t)rng_next(), (int)rng_below(120) - 100)
                                  : from_bits(rng_next());
            wl += (size_t)snprintf(want + wl, sizeof want - wl, i + 1 < n ? "%.9g," : "%.9g\n", v[i]);
        }
        memset(got, 0x55, sizeof got);
        size_t gl = format_g9_row(got, v, n);
        ck_assert_uint_eq(gl, wl);
        ck_assert_msg(memcmp(got, want, wl) == 0, "row %d differs: %.*s vs %.*s", r, (int)gl, got, (int)wl, want);
    }
}
END_TEST

Suite *suite_numfmt(void)
{
    Suite *s = suite_create("numfmt");
    TCase *random = tcase_create("random");
    tcase_set_timeout(random, 60);
    tcase_add_test(random, random_bit_patterns);
    tcase_add_test(random, random_magnitudes_1e_30_to_1e30);
    tcase_add_test(random, floats_widened);
    tcase_add_test(random, rows);
    suite_add_tcase(s, random);
    TCase *edges = tcase_create("edges");
    tcase_set_timeout(edges, 60);
    tcase_add_test(edges, every_binade);
    tcase_add_test(edges, integers);
    tcase_add_test(edges, near_powers_of_ten);
    tcase_add_test(edges, specials);
    suite_add_tcase(s, edges);
    TCase *ties = tcase_create("ties");
    tcase_set_timeout(ties, 60);
    tcase_add_test(ties, nine_and_ten_digits);
    tcase_add_test(ties, exact_ties);
    suite_add_tcase(s, ties);
    return s;
}

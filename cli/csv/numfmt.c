/* SPDX-License-Identifier: MIT */
/* Fast "%.9g" for the CSV writer.
 *
 * glibc prints the exact binary value of x rounded to 9 significant digits
 * (ties to even in the default rounding mode). Here, for a finite nonzero x with
 * 2^b <= |x| < 2^(b+1), e = floor(b log10 2) (so 10^8 <= |x| 10^(8-e) < 2e9) and
 * y = |x| * 10^(8-e), or / 10^(e-8), is computed in the x87 80-bit long double
 * (64-bit significand, unit roundoff u = 2^-64) with at most four correctly
 * rounded steps (10^k is exact for k <= 27; beyond, a correctly rounded constant
 * times an exact one; then the multiply or divide; then /10 if y >= 1e9), so
 * |y - exact| <= 4.001 u * 2e9 < 5e-10. The integer r nearest to y is found
 * with ties to even; if |y - r| < 0.5 - MARGIN (MARGIN = 1e-6), no half-integer
 * lies between y and the exact value, so r is the exact value correctly rounded,
 * the 9 digits glibc prints. Everything else goes to snprintf itself: ties and
 * near-ties, inf and nan, and every number where long double is not the 80-bit
 * type.
 *
 * Assumed, as everywhere in the CLI: the C locale (the CLI never calls
 * setlocale, so the decimal point is always '.'), the default rounding mode
 * (it never calls fesetround) and the x87 default of full 64-bit precision
 * (as on Linux x86-64).
 */
#include "csv/numfmt.h"

#include <float.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#define MARGIN 1e-6L

static size_t fallback(char *buf, double x)
{
    int len = snprintf(buf, FORMAT_G9_MAX, "%.9g", x);
    return len < 0 ? 0 : (size_t)len;
}

#if defined(LDBL_MANT_DIG) && LDBL_MANT_DIG == 64 && defined(LDBL_MAX_EXP) && LDBL_MAX_EXP == 16384

/* 10^0 .. 10^27: all exact in a 64-bit significand (5^27 < 2^64). */
static const long double pow10_small[28] = {
    1e0L,  1e1L,  1e2L,  1e3L,  1e4L,  1e5L,  1e6L,  1e7L,  1e8L,  1e9L,  1e10L, 1e11L, 1e12L, 1e13L,
    1e14L, 1e15L, 1e16L, 1e17L, 1e18L, 1e19L, 1e20L, 1e21L, 1e22L, 1e23L, 1e24L, 1e25L, 1e26L, 1e27L,
};

/* 10^(27 q), q = 0 .. 12, rounded to long double by the compiler (GCC and Clang
 * round decimal literals correctly; the margin would even absorb constants
 * thousands of ulps off: 1e-6 / 2e9 is about 9000 u). */
static const long double pow10_big[13] = {
    1e0L,   1e27L,  1e54L,  1e81L,  1e108L, 1e135L, 1e162L,
    1e189L, 1e216L, 1e243L, 1e270L, 1e297L, 1e324L,
};

/* 10^k for 0 <= k <= 350: exact up to 27, else two roundings at most. */
static long double pow10_ld(int k)
{
    if (k <= 27)
        return pow10_small[k];
    return pow10_big[k / 27] * pow10_small[k % 27];
}

/* floor(log10(2^b)) for |b| <= 1128: 78913 / 2^18 approximates log10(2) closely
 * enough over that range (checked against exact arithmetic for every b), and
 * b log10(2) is never an integer for b != 0. */
static int floor_log10_pow2(int b)
{
    if (b >= 0)
        return (b * 78913) >> 18;
    return -(((-b) * 78913) >> 18) - 1;
}

static const char digit_pairs[201] = "00010203040506070809101112131415161718192021222324"
                                     "25262728293031323334353637383940414243444546474849"
                                     "50515253545556575859606162636465666768697071727374"
                                     "75767778798081828384858687888990919293949596979899";

/* Writes n (9 digits, 10^8 <= n < 10^9) times 10^(e-8) as "%.9g" does: trailing zeros
 * dropped, exponent form below 1e-4 and from 1e9 on. Returns the end. */
static char *write_digits(char *p, uint32_t n, int e)
{
    char dig[9];
    uint32_t lo = n % 100000000u;
    dig[0] = (char)('0' + n / 100000000u);
    for (int i = 7; i > 0; i -= 2) {
        uint32_t pair = lo % 100u;
        lo /= 100u;
        dig[i] = digit_pairs[2 * pair];
        dig[i + 1] = digit_pairs[2 * pair + 1];
    }
    int nd = 9;
    while (nd > 1 && dig[nd - 1] == '0')
        nd--;

    if (e < -4 || e >= 9) {
        *p++ = dig[0];
        if (nd > 1) {
            *p++ = '.';
            memcpy(p, dig + 1, (size_t)(nd - 1));
            p += nd - 1;
        }
        *p++ = 'e';
        *p++ = e < 0 ? '-' : '+';
        unsigned ue = (unsigned)(e < 0 ? -e : e);
        if (ue >= 100) {
            *p++ = (char)('0' + ue / 100);
            ue %= 100;
        }
        *p++ = digit_pairs[2 * ue];
        *p++ = digit_pairs[2 * ue + 1];
    } else if (e >= 0) {
        memcpy(p, dig, (size_t)(e + 1));
        p += e + 1;
        if (nd > e + 1) {
            *p++ = '.';
            memcpy(p, dig + e + 1, (size_t)(nd - e - 1));
            p += nd - e - 1;
        }
    } else {
        *p++ = '0';
        *p++ = '.';
        for (int i = -1; i > e; i--)
            *p++ = '0';
        memcpy(p, dig, (size_t)nd);
        p += nd;
    }
    return p;
}

size_t format_g9(char *buf, double x)
{
    uint64_t bits;
    memcpy(&bits, &x, sizeof bits);
    int negative = (int)(bits >> 63);
    int biased = (int)((bits >> 52) & 0x7ff);
    uint64_t mantissa = bits & ((UINT64_C(1) << 52) - 1);
    char *p = buf;
    if (biased == 0x7ff)
        return fallback(buf, x); /* inf, nan */
    if (negative)
        *p++ = '-';
    if (biased == 0 && mantissa == 0) {
        *p++ = '0';
        *p = '\0';
        return (size_t)(p - buf);
    }

    /* 2^b <= |x| < 2^(b+1) */
    int b = biased - 1023;
    if (biased == 0) { /* subnormal */
        b = -1023;
        while ((mantissa & (UINT64_C(1) << 52)) == 0) {
            mantissa <<= 1;
            b--;
        }
        b++;
    }
    int e = floor_log10_pow2(b); /* decimal exponent of |x|, or one less */
    long double ax = (long double)(negative ? -x : x);
    int k = 8 - e;
    long double y = k >= 0 ? ax * pow10_ld(k) : ax / pow10_ld(-k); /* in [1e8, 2e9) up to rounding */
    if (y >= 1e9L) {
        y /= 10.0L;
        e++;
    }
    /* Rounds to an integer, ties to even: 2^63 + y has a unit ulp. */
    long double r = (y + 0x1p63L) - 0x1p63L;
    long double d = y - r; /* exact */
    if (d > 0.5L - MARGIN || d < -0.5L + MARGIN)
        return fallback(buf, x);
    uint32_t n = (uint32_t)(double)r;
    if (n == 1000000000u) {
        n = 100000000u;
        e++;
    }
    if (n < 100000000u || n > 999999999u)
        return fallback(buf, x); /* not reached */

    p = write_digits(p, n, e);
    *p = '\0';
    return (size_t)(p - buf);
}

#else

size_t format_g9(char *buf, double x)
{
    return fallback(buf, x);
}

#endif

size_t format_g9_row(char *buf, const double *v, size_t n)
{
    char *p = buf;
    for (size_t i = 0; i < n; i++) {
        p += format_g9(p, v[i]);
        *p++ = i + 1 < n ? ',' : '\n';
    }
    return (size_t)(p - buf);
}

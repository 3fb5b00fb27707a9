/* SPDX-License-Identifier: MIT */
/*
 * Q31.32 arithmetic: the number type of the fixed-point build (make NUM=fixed,
 * docs/numeric.md). Integer only, header only, no state; usable in every build.
 *
 * A value is an int64_t x standing for x / 2^32: resolution 2.3e-10,
 * finite range +-2^27 (1.3e8). One format for every quantity of the model: its widest range (the
 * Jacobian's wheel rows, 1.8e5 at k = 1000) and its finest resolution (the
 * grip region's slips, the rotor inertia 1.4e-5) both fit.
 *
 * Saturation stands in for float's infinities. A value is finite below
 * 2^27 (1.3e8) in magnitude. A product, quotient or conversion whose result
 * reaches that, or that has a non-finite operand, returns +-OMNI_Q32_INF
 * (2^28): infinities are sticky through products, and through sums with
 * finite values (INF plus anything finite stays beyond the limit), so a
 * run that blows up reaches the state as non-finite values and the step
 * reports OMNI_ERR_DIVERGED, as a float overflow would, instead of being
 * held at the limit. Unlike float's, +INF and -INF cancel in a sum: the
 * integrators check their stages for that (OMNI_SATURATING, scalar.h).
 * |x| <= 2^60 leaves 3 bits of headroom: sums of up to 7 infinite terms
 * (OMNI_Q32_NAN counts as two) cannot wrap (signed overflow would be
 * undefined behaviour; the sanitizer build checks that it never happens).
 * Division by zero returns +-OMNI_Q32_INF (0/0: +INF), a finite value over
 * an infinite one 0. OMNI_Q32_NAN is a marker for results, not an
 * arithmetic NaN: a product with it is +-INF.
 *
 * Products and quotients are formed exactly from 32-bit halves (no 128-bit
 * type needed, so the Cortex-M0+ build computes bit for bit what the host
 * does) and rounded to nearest, ties away from zero.
 */
#ifndef OMNISIM_Q32_H
#define OMNISIM_Q32_H

#include <math.h>
#include <stdint.h>

#include <omnisim/fixed.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The longer routines are kept out of line: on a Cortex-M0+ each product
 * is some 40 instructions, and the model has some 600 of them. Each
 * translation unit has its own copy of them, unless OMNI_Q32_EXTERN is
 * defined: then they are external functions, defined once by the library
 * (lib/q32.c, lib/q32_counts.c), which saves a small target's flash a copy
 * per file. */
#if defined(OMNI_Q32_EXTERN)
#define OMNI_Q32_OUTLINE
#elif defined(__GNUC__)
#define OMNI_Q32_OUTLINE static __attribute__((noinline, unused))
#else
#define OMNI_Q32_OUTLINE static inline
#endif
#if defined(__GNUC__)
#define OMNI_Q32_INLINE static inline __attribute__((always_inline))
#else
#define OMNI_Q32_INLINE static inline
#endif

OMNI_Q32_OUTLINE int64_t omni_q32_mul(int64_t a, int64_t b);
OMNI_Q32_OUTLINE int64_t omni_q32_div(int64_t a, int64_t b);
OMNI_Q32_OUTLINE int64_t omni_q32_counts(int64_t value, int64_t scale);
OMNI_Q32_OUTLINE int64_t omni_q32_of_counts(int64_t count, int64_t scale);
OMNI_Q32_OUTLINE int64_t omni_q32_sqrt(int64_t x);
OMNI_Q32_OUTLINE int64_t omni_q32_atan2(int64_t y, int64_t x);
OMNI_Q32_OUTLINE void omni_q32_sincos(int64_t angle, int64_t *sine, int64_t *cosine);

#define OMNI_Q32_FRAC 32
#define OMNI_Q32_ONE ((int64_t)1 << 32)
#define OMNI_Q32_LIMIT ((int64_t)1 << 59) /* finite below: 2^27 */
#define OMNI_Q32_INF ((int64_t)1 << 60)   /* saturation: +-2^28 */
#define OMNI_Q32_NAN (-((int64_t)1 << 61)) /* "not a number": -2 INF */
#define OMNI_Q32_PI INT64_C(13493037705)   /* pi */
#define OMNI_Q32_TWO_PI INT64_C(26986075409)
#define OMNI_Q32_INV_TWO_PI INT64_C(683565276) /* 1 / (2 pi) */

#define OMNI_Q32_MAX (OMNI_Q32_LIMIT - 1) /* the largest finite value */

/* A decimal constant (a constant expression when x is one); beyond the range
 * the largest finite value, so that a bound such as 1e30 stays a bound. */
#define OMNI_Q32_CONST(x)                                                                                  \
    ((x) >= 134217728.0 ? OMNI_Q32_MAX                                                                     \
                        : ((x) <= -134217728.0 ? -OMNI_Q32_MAX                                             \
                                               : (int64_t)((x) * 4294967296.0 + ((x) < 0 ? -0.5 : 0.5))))

static inline int omni_q32_isfinite(int64_t x)
{
    return x > -OMNI_Q32_LIMIT && x < OMNI_Q32_LIMIT;
}

static inline uint64_t omni_q32_magnitude(int64_t x)
{
    return x < 0 ? 0u - (uint64_t)x : (uint64_t)x;
}

/* A magnitude with a sign; from the limit on, infinite. */
static inline int64_t omni_q32_signed(uint64_t magnitude, int negative)
{
    int64_t v = magnitude >= (uint64_t)OMNI_Q32_LIMIT ? OMNI_Q32_INF : (int64_t)magnitude;
    return negative ? -v : v;
}

/* The 64-bit product of two 32-bit numbers. A Cortex-M0+ (Thumb-1) has only
 * a 32 x 32 -> 32-bit multiply, and a 64-bit product would be libgcc's
 * general 64 x 64 one: from four 16 x 16-bit products it is some 20
 * instructions. The same exact product either way. */
OMNI_Q32_INLINE uint64_t omni_q32_mul32(uint32_t a, uint32_t b) /* (a call at -Os otherwise) */
{
#if defined(__ARM_ARCH_ISA_THUMB) && __ARM_ARCH_ISA_THUMB == 1 && defined(__GNUC__)
    /* written out: at -Os GCC spills half of the C version's temporaries
     * (divided syntax: GCC passes inline assembly so on Thumb-1) */
    uint32_t lo, t1, t2, carry;
    __asm__("uxth %[t1], %[a]\n\t"
            "lsr %[a], %[a], #16\n\t"
            "uxth %[t2], %[b]\n\t"
            "lsr %[b], %[b], #16\n\t"
            "mov %[lo], %[t1]\n\t"
            "mul %[lo], %[t2]\n\t" /* al bl */
            "mul %[t1], %[b]\n\t"  /* al bh */
            "mul %[t2], %[a]\n\t"  /* ah bl */
            "mul %[a], %[b]\n\t"   /* ah bh */
            "mov %[carry], #0\n\t"
            "add %[t1], %[t1], %[t2]\n\t" /* the middle sum, and its carry */
            "adc %[carry], %[carry]\n\t"
            "lsl %[carry], %[carry], #16\n\t"
            "add %[a], %[a], %[carry]\n\t"
            "lsl %[t2], %[t1], #16\n\t"
            "lsr %[t1], %[t1], #16\n\t"
            "add %[lo], %[lo], %[t2]\n\t"
            "adc %[a], %[t1]"
            : [lo] "=&l"(lo), [t1] "=&l"(t1), [t2] "=&l"(t2), [carry] "=&l"(carry), [a] "+l"(a), [b] "+l"(b)
            :
            : "cc");
    return ((uint64_t)a << 32) | lo;
#else
    return (uint64_t)a * b;
#endif
}

/* NaN, and sums with it (it lies 2 INF below zero; -INF and sums of a few
 * finite values with it stay above -1.5 INF). */
static inline int omni_q32_isnan(int64_t x)
{
    return x <= OMNI_Q32_NAN + OMNI_Q32_INF / 2;
}

/* n x, saturated: for integers beyond the range of a value (a 32-bit CAN
 * signal's count times its scale). */
static inline int64_t omni_q32_mul_int(int64_t x, int64_t n)
{
    const uint64_t ux = omni_q32_magnitude(x), un = omni_q32_magnitude(n);
    const int negative = (x < 0) != (n < 0);
    if (!omni_q32_isfinite(x) || (ux != 0 && un > (uint64_t)(OMNI_Q32_LIMIT - 1) / ux))
        return omni_q32_signed((uint64_t)OMNI_Q32_INF, negative);
    return omni_q32_signed(ux * un, negative);
}

/* The integer nearest a / b (ties away from zero), beyond the range of a
 * value: the quotient of two Q31.32 values is the ratio of their integers. */
static inline int64_t omni_q32_round_ratio(int64_t a, int64_t b)
{
    const uint64_t ua = omni_q32_magnitude(a), ub = omni_q32_magnitude(b);
    const int negative = (a < 0) != (b < 0);
    if (ub == 0)
        return ua == 0 ? 0 : (a < 0 ? -INT64_MAX : INT64_MAX);
    const uint64_t r = ua % ub, q = ua / ub + (r >= ub - r);
    const int64_t v = q > (uint64_t)INT64_MAX ? INT64_MAX : (int64_t)q;
    return negative ? -v : v;
}

/* 1 / scale when that is a whole number (the CAN table's 0.001, 0.01, 1),
 * else 0. */
static inline int64_t omni_q32_per_unit(int64_t scale)
{
    if (scale <= 0 || scale > OMNI_Q32_ONE)
        return 0;
    const int64_t n = omni_q32_round_ratio(OMNI_Q32_ONE, scale);
    if (n >= ((int64_t)1 << 27))
        return 0;
    return omni_q32_div(OMNI_Q32_ONE, n * OMNI_Q32_ONE) == scale ? n : 0;
}

static inline int64_t omni_q32_from_int(int64_t n)
{
    const int64_t limit = (int64_t)1 << 27;
    return n >= limit ? OMNI_Q32_INF : (n <= -limit ? -OMNI_Q32_INF : n * OMNI_Q32_ONE);
}

/* Truncation toward zero, as C's conversion of a float to an integer. */
static inline int64_t omni_q32_to_int(int64_t x)
{
    return x < 0 ? -(int64_t)(omni_q32_magnitude(x) >> 32) : x >> 32;
}

/* Two's complement (as every target of this library): clearing the fraction
 * bits rounds toward minus infinity. */
static inline int64_t omni_q32_floor(int64_t x)
{
    return (int64_t)((uint64_t)x & ~(uint64_t)0xFFFFFFFFu);
}

static inline int64_t omni_q32_fabs(int64_t x)
{
    return x < 0 ? -x : x;
}

static inline int64_t omni_q32_atan(int64_t x)
{
    return omni_q32_atan2(x, OMNI_Q32_ONE);
}

static inline int64_t omni_q32_sin(int64_t angle)
{
    int64_t s, c;
    omni_q32_sincos(angle, &s, &c);
    return s;
}

static inline int64_t omni_q32_cos(int64_t angle)
{
    int64_t s, c;
    omni_q32_sincos(angle, &s, &c);
    return c;
}

/* Conversions for the boundary (file values, printing): floating point. */
static inline int64_t omni_q32_from_double(double d)
{
    if (isnan(d))
        return OMNI_Q32_NAN;
    if (d >= 134217728.0)
        return OMNI_Q32_INF;
    if (d <= -134217728.0)
        return -OMNI_Q32_INF;
    return (int64_t)(d * 4294967296.0 + (d < 0 ? -0.5 : 0.5));
}

static inline double omni_q32_to_double(int64_t x)
{
    if (omni_q32_isnan(x))
        return (double)NAN;
    if (!omni_q32_isfinite(x))
        return x > 0 ? (double)INFINITY : -(double)INFINITY;
    return (double)x / 4294967296.0;
}

/* ---- the out-of-line routines (with OMNI_Q32_EXTERN, in lib/q32.c only) ---- */
#if !defined(OMNI_Q32_EXTERN) || defined(OMNI_Q32_DEFINE)

OMNI_Q32_OUTLINE int64_t omni_q32_mul(int64_t a, int64_t b)
{
    const int negative = (a < 0) != (b < 0);
    if (!omni_q32_isfinite(a) || !omni_q32_isfinite(b))
        return negative ? -OMNI_Q32_INF : OMNI_Q32_INF;
    const uint64_t ua = omni_q32_magnitude(a), ub = omni_q32_magnitude(b);
    const uint32_t a1 = (uint32_t)(ua >> 32), a0 = (uint32_t)ua, b1 = (uint32_t)(ub >> 32), b0 = (uint32_t)ub;
    /* (ua ub + 2^31) >> 32 = p11 2^32 + p10 + p01 + ((p00 + 2^31) >> 32); the
     * partial products of whole parts are skipped when those are 0 (values
     * below 1: the M0+ pays some 20 instructions for each) */
    uint64_t high = 0;
    if (a1 != 0) {
        const uint64_t p11 = omni_q32_mul32(a1, b1), p10 = omni_q32_mul32(a1, b0);
        if (p11 >= ((uint64_t)1 << 27) || p10 >= (uint64_t)OMNI_Q32_LIMIT)
            return negative ? -OMNI_Q32_INF : OMNI_Q32_INF;
        high = (p11 << 32) + p10;
    }
    if (b1 != 0) {
        const uint64_t p01 = omni_q32_mul32(a0, b1);
        if (p01 >= (uint64_t)OMNI_Q32_LIMIT)
            return negative ? -OMNI_Q32_INF : OMNI_Q32_INF;
        high += p01;
    }
    return omni_q32_signed(high + ((omni_q32_mul32(a0, b0) + 0x80000000u) >> 32), negative);
}

OMNI_Q32_OUTLINE int64_t omni_q32_div(int64_t a, int64_t b)
{
    const uint64_t ua = omni_q32_magnitude(a), ub = omni_q32_magnitude(b);
    const int negative = (a < 0) != (b < 0);
    if (ub == 0 || !omni_q32_isfinite(a))
        return (ub == 0 ? a < 0 : negative) ? -OMNI_Q32_INF : OMNI_Q32_INF;
    if (!omni_q32_isfinite(b))
        return 0;
    const uint64_t whole = ua / ub;
    if (whole >= ((uint64_t)1 << 27))
        return omni_q32_signed((uint64_t)OMNI_Q32_INF, negative);
    uint64_t r = ua % ub, frac;
    if (ub <= ((uint64_t)1 << 32)) { /* r << 32 fits: one division */
        frac = (r << 32) / ub;
        r = (r << 32) % ub;
    } else { /* long division, a bit at a time (r < ub <= 2^63: 2 r fits) */
        frac = 0;
        for (int i = 0; i < 32; i++) {
            r <<= 1;
            frac <<= 1;
            if (r >= ub) {
                r -= ub;
                frac |= 1u;
            }
        }
    }
    frac += r >= ub - r; /* round to nearest, ties away from zero: 2 r >= ub */
    return omni_q32_signed((whole << 32) + frac, negative);
}

/* sqrt, rounded to nearest: the integer root of x 2^32, digit by digit
 * (48 steps of 2 bits over 96 bits). A negative x gives OMNI_Q32_NAN. */
OMNI_Q32_OUTLINE int64_t omni_q32_sqrt(int64_t x)
{
    if (x < 0)
        return OMNI_Q32_NAN;
    if (!omni_q32_isfinite(x))
        return x;
    const uint64_t n = (uint64_t)x;
    uint64_t root = 0, rem = 0;
    for (int pair = 47; pair >= 0; pair--) {
        const uint64_t bits = pair >= 16 ? (n >> (2 * pair - 32)) & 3u : 0u;
        rem = (rem << 2) | bits;
        const uint64_t trial = (root << 2) | 1u;
        root <<= 1;
        if (rem >= trial) {
            rem -= trial;
            root |= 1u;
        }
    }
    return (int64_t)(root + (rem > root));
}

/* atan2(y, x) by omni_q_atan2 (CORDIC, fixed.h): both scaled by one shift
 * into 30 bits, the angle returned in Q3.28 and widened (error below 5e-9 rad,
 * tests/test_q32.c). */
OMNI_Q32_OUTLINE int64_t omni_q32_atan2(int64_t y, int64_t x)
{
    const uint64_t uy = omni_q32_magnitude(y), ux = omni_q32_magnitude(x);
    uint64_t big = uy > ux ? uy : ux;
    int shift = 0;
    while ((big >> shift) >= ((uint64_t)1 << 30))
        shift++;
    const int64_t sy = (int64_t)(uy >> shift), sx = (int64_t)(ux >> shift);
    return (int64_t)omni_q_atan2((omni_q)(y < 0 ? -sy : sy), (omni_q)(x < 0 ? -sx : sx)) * 16;
}

/* sin and cos: the angle reduced by whole turns to [-pi, pi], rounded to
 * Q3.28 for omni_q_sincos (CORDIC), the Q1.30 results widened (error below
 * 5e-9). A non-finite angle gives NaN. */
OMNI_Q32_OUTLINE void omni_q32_sincos(int64_t angle, int64_t *sine, int64_t *cosine)
{
    if (!omni_q32_isfinite(angle)) {
        *sine = *cosine = OMNI_Q32_NAN;
        return;
    }
    const int64_t turns = omni_q32_to_int(omni_q32_mul(angle, OMNI_Q32_INV_TWO_PI) +
                                          (angle < 0 ? -OMNI_Q32_ONE / 2 : OMNI_Q32_ONE / 2));
    const int64_t reduced = angle - turns * OMNI_Q32_TWO_PI; /* |turns| < 2^26: no overflow */
    const uint64_t mag = (omni_q32_magnitude(reduced) + 8u) >> 4;
    omni_q s, c;
    omni_q_sincos((omni_q)(reduced < 0 ? -(int64_t)mag : (int64_t)mag), &s, &c);
    *sine = (int64_t)s * 4;
    *cosine = (int64_t)c * 4;
}

#endif

/* (the CAN signals' conversions: lib/q32_counts.c, which the real-time
 * profile, without CAN, leaves out) */
#if !defined(OMNI_Q32_EXTERN) || defined(OMNI_Q32_DEFINE_COUNTS)

/* A value in counts of scale, to the nearest count (ties away from zero):
 * with a whole 1 / scale exactly, value * (1 / scale) from 32-bit halves,
 * so that 2^32 counts of 1 ms come out to the count. Infinities saturate;
 * the caller handles NaN. */
OMNI_Q32_OUTLINE int64_t omni_q32_counts(int64_t value, int64_t scale)
{
    const int64_t per_unit = omni_q32_per_unit(scale);
    if (!omni_q32_isfinite(value))
        return value < 0 ? -INT64_MAX : INT64_MAX;
    if (per_unit == 0)
        return omni_q32_round_ratio(value, scale);
    const uint64_t u = omni_q32_magnitude(value), n = (uint64_t)per_unit;
    const uint64_t counts = (u >> 32) * n + (((u & 0xFFFFFFFFu) * n + 0x80000000u) >> 32);
    return value < 0 ? -(int64_t)counts : (int64_t)counts;
}

/* The value of a count of scale, rounded: count / (1 / scale) exactly when
 * that is whole, so that 2000 counts of 0.001 are 2 and not 1.99999986. */
OMNI_Q32_OUTLINE int64_t omni_q32_of_counts(int64_t count, int64_t scale)
{
    const int64_t per_unit = omni_q32_per_unit(scale);
    if (per_unit == 0)
        return omni_q32_mul_int(scale, count);
    const uint64_t c = omni_q32_magnitude(count), n = (uint64_t)per_unit;
    const uint64_t whole = c / n, rest = c % n;
    if (whole >= ((uint64_t)1 << 27))
        return count < 0 ? -OMNI_Q32_INF : OMNI_Q32_INF;
    const uint64_t frac = ((rest << 32) + n / 2) / n; /* rest < n <= 2^32 */
    return omni_q32_signed((whole << 32) + frac, count < 0);
}

#endif

#ifdef __cplusplus
}
#endif

#endif

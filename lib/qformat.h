/* SPDX-License-Identifier: MIT */
/* 32-bit fixed-point arithmetic for the fixed-point build's hot path
 * (integrate_q.c, docs/numeric.md "The 32-bit kernel"); not part of the API,
 * header only (tests/test_qformat.c checks it in every build).
 *
 * A value is an int32_t with a number of fraction bits that the code states
 * at every operation: its format. Variables have formats chosen per quantity
 * (QF_* below, from the ranges in docs/numeric.md); a model constant carries
 * its own (omni_qc: as many fraction bits as its value leaves room for,
 * chosen when the model is built).
 *
 * A value is finite below Q_LIMIT (2^27) in magnitude. A product, ratio or
 * conversion whose result reaches it, or that has a non-finite operand,
 * gives +-Q_INF (2^28): sticky through products, and a sum of up to seven
 * infinite terms still fits an int32_t, so the kernel's sums (seven terms at
 * most) never wrap. Every operation rounds to nearest, ties away from zero,
 * and is exact before rounding, so that every target computes the same bits:
 * on a Cortex-M0+, whose only multiply is 32 x 32 -> 32, a product is built
 * from four 16 x 16-bit products, and no operation divides 64-bit numbers.
 */
#ifndef OMNISIM_LIB_QFORMAT_H
#define OMNISIM_LIB_QFORMAT_H

#include <omnisim/q32.h>

#include <stdint.h>

#include "kernel.h"

/* The longer routines out of line on a target that optimises for size
 * (each caller's copy would cost more than the call). */
#if defined(__GNUC__)
#define QF_OUTLINE static __attribute__((noinline, unused))
#define QF_UNUSED __attribute__((unused))
#else
#define QF_OUTLINE static
#define QF_UNUSED
#endif

#define Q_LIMIT ((int32_t)1 << 27)
#define Q_INF ((int32_t)1 << 28)

/* Fraction bits of the kernel's quantities (the finite range is 2^27 over
 * 2^bits): */
#define QF_V 22   /* body velocities, slips, the error estimate: m/s, rad/s, +-32 */
#define QF_W 20   /* wheel speeds: rad/s, +-128 */
#define QF_H 30   /* substep, gamma h: s, +-0.125 */
#define QF_ANG 26 /* the curve's angle atan(k s), headings turned in a substep: rad, +-2 */
#define QF_MU 23  /* friction coefficients: +-16 */
#define QF_DMU 15 /* d mu / d s: s/m, +-4096 */
#define QF_N 17   /* loads and forces: N, +-1024 */
#define QF_CN 15  /* the curve's factor times a load, c N: N, +-4096 */
#define QF_AB 20  /* the body's accelerations: m/s^2, rad/s^2, +-128 */
#define QF_AW 12  /* the wheels' accelerations, motor shaft speeds: +-32768 */
#define QF_EW 14  /* the error estimate's wheel rows: rad/s, +-8192 */
/* The W solve's vectors (the stages, the error) hold the wheels' rows with
 * this many fraction bits fewer than the body's: QF_AB - QF_AW, QF_V - QF_EW. */
#define QF_WHEEL_OFFSET 8
#define QF_U 17   /* voltages: V, +-1024 */
#define QF_I 17   /* currents: A, +-1024 */
#define QF_P 9    /* powers: W, +-262144 */
#define QF_T 26   /* cos and sin of the heading */
#define QF_D 9    /* dF/ds: N s/m, +-262144 */
#define QF_ONE 26 /* dimensionless factors: +-2 */

static inline uint32_t q_mag(int32_t x)
{
    return x < 0 ? 0u - (uint32_t)x : (uint32_t)x;
}

static inline int q_finite(int32_t x)
{
    return x > -Q_LIMIT && x < Q_LIMIT;
}

/* A magnitude with a sign, infinite from Q_LIMIT on. */
static inline int32_t q_signed(uint32_t magnitude, int negative)
{
    const int32_t v = magnitude >= (uint32_t)Q_LIMIT ? Q_INF : (int32_t)magnitude;
    return negative ? -v : v;
}

/* The exact product of two magnitudes, one below 2^30 and the other at most
 * 2^28, as its low word (the high one in *hi): from four 16 x 16-bit
 * products, whose middle sum then stays below 2^31 and cannot carry. On a
 * Thumb-1 core (Cortex-M0+: only a 32 x 32 -> 32 multiply) in 14
 * instructions, written out (at -Os GCC spills half of them); elsewhere the
 * same sum in C (the same bits). */
OMNI_INLINE uint32_t q_product(uint32_t a, uint32_t b, uint32_t *hi)
{
#if defined(__ARM_ARCH_ISA_THUMB) && __ARM_ARCH_ISA_THUMB == 1 && defined(__GNUC__)
    uint32_t lo, t1, t2;
    /* (GCC passes inline assembly in divided syntax on Thumb-1) */
    __asm__("uxth %[t1], %[a]\n\t"
            "lsr %[a], %[a], #16\n\t"
            "uxth %[t2], %[b]\n\t"
            "lsr %[b], %[b], #16\n\t"
            "mov %[lo], %[t1]\n\t"
            "mul %[lo], %[t2]\n\t" /* al bl */
            "mul %[t1], %[b]\n\t"  /* al bh */
            "mul %[t2], %[a]\n\t"  /* ah bl */
            "mul %[a], %[b]\n\t"   /* ah bh */
            "add %[t1], %[t1], %[t2]\n\t"
            "lsl %[t2], %[t1], #16\n\t"
            "lsr %[t1], %[t1], #16\n\t"
            "add %[lo], %[lo], %[t2]\n\t"
            "adc %[a], %[t1]"
            : [lo] "=&l"(lo), [t1] "=&l"(t1), [t2] "=&l"(t2), [a] "+l"(a), [b] "+l"(b)
            :
            : "cc");
    *hi = a;
    return lo;
#else
    const uint32_t al = a & 0xFFFFu, ah = a >> 16, bl = b & 0xFFFFu, bh = b >> 16;
    const uint32_t ll = al * bl, mid = al * bh + ah * bl;
    const uint32_t lo = ll + (mid << 16);
    *hi = ah * bh + (mid >> 16) + (lo < ll);
    return lo;
#endif
}

/* round(a b / 2^shift) for magnitudes a, b <= 2^28 and 0 <= shift < 64,
 * saturated at Q_LIMIT. In 32-bit halves throughout, on every target: a
 * Cortex-M0+ has only a 32 x 32 -> 32 multiply (the product is built from
 * four 16 x 16-bit ones; with 28-bit factors their middle sum cannot carry)
 * and no 64-bit shift but libgcc's. */
OMNI_INLINE uint32_t q_mul_mag(uint32_t a, uint32_t b, int shift)
{
    uint32_t hi, lo = q_product(a, b, &hi), r;
    if (shift <= 0) {
        r = hi != 0u ? (uint32_t)Q_LIMIT : lo;
    } else if (shift < 32) {
        const uint32_t half = 1u << (shift - 1), sum = lo + half;
        hi += sum < lo;
        r = (hi >> shift) != 0u ? (uint32_t)Q_LIMIT : (hi << (32 - shift)) | (sum >> shift);
    } else {
        if (shift == 32)
            hi += lo >= 0x80000000u;
        else
            hi += 1u << (shift - 33);
        r = shift < 64 ? hi >> (shift - 32) : 0u;
    }
    return r >= (uint32_t)Q_LIMIT ? (uint32_t)Q_LIMIT : r;
}

/* The exact 64-bit product of two magnitudes, one below 2^30 and the other
 * below 2^28 (the middle sum stays below 2^31): the increments' products,
 * and comparisons of ratios. */
OMNI_INLINE uint64_t q_mul28(uint32_t a, uint32_t b)
{
    uint32_t hi;
    const uint32_t lo = q_product(a, b, &hi);
    return ((uint64_t)hi << 32) | lo;
}

/* a b / 2^shift to a Q31.32 omni_real (0 < shift < 32) for a finite b and
 * |a| below 2^30 (a sum of up to four values within +-Q_INF: the stages'
 * combination in an increment added to the state); beyond, Q31.32's
 * infinity. */
OMNI_INLINE int64_t q_mul_wide(int32_t a, int32_t b, int shift)
{
    const int negative = (a < 0) != (b < 0);
    if (q_mag(a) >= (1u << 30) || !q_finite(b))
        return negative ? -OMNI_Q32_INF : OMNI_Q32_INF;
    const uint64_t p = (q_mul28(q_mag(a), q_mag(b)) + ((uint64_t)1 << (shift - 1))) >> shift;
    return negative ? -(int64_t)p : (int64_t)p;
}

/* a b / 2^shift: a product of a value with fa fraction bits and one with fb
 * to fa + fb - shift. A negative shift multiplies by 2^-shift. */
QF_OUTLINE int32_t q_mul(int32_t a, int32_t b, int shift)
{
    const uint32_t ua = q_mag(a), ub = q_mag(b);
    /* all ones where the product is negative */
    const uint32_t sign = 0u - (((uint32_t)a ^ (uint32_t)b) >> 31);
    if ((ua | ub) >= (uint32_t)Q_LIMIT) /* (Q_LIMIT a power of two) */
        return (int32_t)(((uint32_t)Q_INF ^ sign) - sign);
    uint32_t r;
#if defined(__ARM_ARCH_ISA_THUMB) && __ARM_ARCH_ISA_THUMB == 1 && defined(__GNUC__)
    if (shift >= 1 && shift <= 31) {
        /* q_mul_mag's usual case written out for Thumb-1 (GCC's -Os code for
         * it is some 20 instructions longer): the product, plus half a
         * count, shifted right in 32-bit halves; what is left of the high
         * half says whether it overflows. */
        uint32_t hi = ua, m = ub, lo, t1, t2;
        __asm__("uxth %[t1], %[hi]\n\t"
                "lsr %[hi], %[hi], #16\n\t"
                "uxth %[t2], %[m]\n\t"
                "lsr %[m], %[m], #16\n\t"
                "mov %[lo], %[t1]\n\t"
                "mul %[lo], %[t2]\n\t"
                "mul %[t1], %[m]\n\t"
                "mul %[t2], %[hi]\n\t"
                "mul %[hi], %[m]\n\t"
                "add %[t1], %[t1], %[t2]\n\t"
                "lsl %[t2], %[t1], #16\n\t"
                "lsr %[t1], %[t1], #16\n\t"
                "add %[lo], %[lo], %[t2]\n\t"
                "adc %[hi], %[t1]\n\t"
                "sub %[t1], %[sh], #1\n\t"
                "mov %[t2], #1\n\t"
                "lsl %[t2], %[t1]\n\t"
                "mov %[t1], #0\n\t"
                "add %[lo], %[lo], %[t2]\n\t"
                "adc %[hi], %[t1]\n\t"
                "mov %[t1], %[hi]\n\t"
                "lsr %[t1], %[sh]\n\t"
                "lsr %[lo], %[sh]\n\t"
                "mov %[t2], #32\n\t"
                "sub %[t2], %[t2], %[sh]\n\t"
                "lsl %[hi], %[t2]\n\t"
                "orr %[lo], %[hi]\n\t"
                "lsr %[t2], %[lo], #27\n\t" /* the result's bits from Q_LIMIT on */
                "orr %[t1], %[t2]"
                : [lo] "=&l"(lo), [t1] "=&l"(t1), [t2] "=&l"(t2), [hi] "+l"(hi), [m] "+l"(m)
                : [sh] "l"(shift)
                : "cc");
        r = t1 != 0u ? (uint32_t)Q_INF : lo;
        return (int32_t)((r ^ sign) - sign);
    }
#endif
    if (shift < 0) { /* (a constant beyond 2^26: its product shifted up) */
        const uint32_t p = q_mul_mag(ua, ub, 0);
        r = p >= ((uint32_t)Q_LIMIT >> -shift) ? (uint32_t)Q_LIMIT : p << -shift;
    } else {
        r = q_mul_mag(ua, ub, shift);
    }
    return q_signed(r, sign != 0u);
}

/* num / den with frac fraction bits for 0 <= num < 2^28 and 0 < den < 2^28
 * (magnitudes), saturated: the integer part by a 32-bit division, the rest a
 * bit at a time. */
QF_OUTLINE uint32_t q_ratio(uint32_t num, uint32_t den, int frac)
{
    /* (a 32-bit division, a library call on a Cortex-M0+, only where the
     * whole part is more than 1: the slopes' ratios are at most 1) */
    const uint32_t whole = num < den ? 0u : (num - den < den ? 1u : num / den);
    if (whole >= ((uint32_t)Q_LIMIT >> frac))
        return (uint32_t)Q_LIMIT;
    uint32_t r = num - whole * den, q = whole;
    for (int k = 0; k < frac; k++) { /* r < den < 2^28: 2 r fits */
        r <<= 1;
        q <<= 1;
        if (r >= den) {
            r -= den;
            q |= 1u;
        }
    }
    q += r >= den - r; /* round to nearest: 2 r >= den */
    return q >= (uint32_t)Q_LIMIT ? (uint32_t)Q_LIMIT : q;
}

/* The integer nearest sqrt(x) (0 for x <= 0): with 2 f fraction bits in x,
 * f in the root. */
QF_OUTLINE int32_t q_sqrt(int32_t x)
{
    if (x <= 0)
        return 0;
    uint32_t n = (uint32_t)x, root = 0u, bit = 1u << 30;
    while (bit > n)
        bit >>= 2;
    while (bit != 0u) { /* digit by digit */
        if (n >= root + bit) {
            n -= root + bit;
            root = (root >> 1) + bit;
        } else {
            root >>= 1;
        }
        bit >>= 2;
    }
    return (int32_t)(root + (n > root)); /* rounded: (r + 1/2)^2 = r^2 + r + 1/4 */
}

/* A Q31.32 value (q32.h) to f fraction bits (0 <= f <= 32; rounded,
 * saturated, a non-finite one infinite), and back. */
QF_OUTLINE int32_t q_from_q32(int64_t x, int f)
{
    if (!omni_q32_isfinite(x))
        return x < 0 ? -Q_INF : Q_INF;
    /* |x| < 2^59 in 32-bit halves, shifted right by 32 - f (0 < f <= 32), rounded */
    const uint64_t m = omni_q32_magnitude(x);
    const uint32_t hi = (uint32_t)(m >> 32), lo = (uint32_t)m;
    const int shift = OMNI_Q32_FRAC - f;
    uint32_t r;
    if (shift == 0) {
        r = hi != 0u ? (uint32_t)Q_LIMIT : lo;
    } else {
        const uint32_t sum = lo + (1u << (shift - 1)), top = hi + (sum < lo);
        r = (top >> shift) != 0u ? (uint32_t)Q_LIMIT : (top << (32 - shift)) | (sum >> shift);
    }
    return q_signed(r >= (uint32_t)Q_LIMIT ? (uint32_t)Q_LIMIT : r, x < 0);
}

QF_OUTLINE int64_t q_to_q32(int32_t x, int f)
{
    if (!q_finite(x))
        return x < 0 ? -OMNI_Q32_INF : OMNI_Q32_INF;
    /* |x| 2^(32 - f) from 32-bit halves (0 <= f <= 32): no libgcc shift */
    const uint32_t a = q_mag(x), shift = (uint32_t)(OMNI_Q32_FRAC - f);
    const uint32_t hi = shift == 0u ? 0u : a >> (32u - shift), lo = a << shift;
    const uint64_t m = ((uint64_t)hi << 32) | lo;
    return x < 0 ? -(int64_t)m : (int64_t)m;
}

/* The bit length of a (0 for 0): a Cortex-M0+ has no count-leading-zeros. */
OMNI_INLINE int q_bit_length(uint32_t a)
{
    int n = 0;
    if (a >= (1u << 16)) {
        n += 16;
        a >>= 16;
    }
    if (a >= (1u << 8)) {
        n += 8;
        a >>= 8;
    }
    if (a >= (1u << 4)) {
        n += 4;
        a >>= 4;
    }
    if (a >= (1u << 2)) {
        n += 2;
        a >>= 2;
    }
    if (a >= 2u) {
        n += 1;
        a >>= 1;
    }
    return n + (int)a;
}

/* The bit length of a 64-bit a, from its halves' */
OMNI_INLINE int q_bit_length64(uint64_t a)
{
    const uint32_t hi = (uint32_t)(a >> 32);
    return hi != 0u ? 32 + q_bit_length(hi) : q_bit_length((uint32_t)a);
}

/* A Q31.32 value as an omni_qc, m / 2^f with 2^25 <= |m| < 2^26 (0 as 0). */
QF_OUTLINE omni_qc qc_of(int64_t x)
{
    omni_qc c = {0, 0};
    const uint64_t m = omni_q32_magnitude(x);
    if (m == 0u)
        return c;
    c.f = 58 - q_bit_length64(m); /* |x| 2^(f - 32) in [2^25, 2^26) */
    const int shift = OMNI_Q32_FRAC - c.f;
    const uint64_t v = shift > 0 ? (m + ((uint64_t)1 << (shift - 1))) >> shift : m << -shift;
    c.m = x < 0 ? -(int32_t)v : (int32_t)v;
    return c;
}

/* Arithmetic on omni_qc, each value with its own exponent (W's factoring):
 * 25 significant bits and more, the exponent unbounded. */


/* m / 2^f (|m| < 2^31) with its magnitude brought into [2^25, 2^26). */
QF_OUTLINE omni_qc qc_norm(int32_t m, int f)
{
    omni_qc c = {0, 0};
    uint32_t a = q_mag(m);
    if (a == 0u)
        return c;
    const int shift = q_bit_length(a) - 26;
    if (shift > 0) {
        a = (a + (1u << (shift - 1))) >> shift;
        f -= shift;
        if (a >= (1u << 26)) { /* (rounded up to the next power) */
            a >>= 1;
            f--;
        }
    } else {
        a <<= -shift;
        f -= shift;
    }
    c.m = m < 0 ? -(int32_t)a : (int32_t)a;
    c.f = f;
    return c;
}

QF_OUTLINE omni_qc qc_mul(omni_qc x, omni_qc y)
{
    if (x.m == 0 || y.m == 0) {
        const omni_qc zero = {0, 0};
        return zero;
    }
    /* of normalised values in [2^25, 2^27): one step to normalise */
    uint32_t p = (uint32_t)q_mul((int32_t)q_mag(x.m), (int32_t)q_mag(y.m), 25); /* (finite: below 2^27) */
    int f = x.f + y.f - 25;
    if (p >= (1u << 26)) {
        p = (p + 1u) >> 1;
        f--;
    }
    if (p < (1u << 25) || p >= (1u << 26)) /* (not normalised, or rounded up to 2^26) */
        return qc_norm((x.m < 0) != (y.m < 0) ? -(int32_t)p : (int32_t)p, f);
    omni_qc c = {(x.m < 0) != (y.m < 0) ? -(int32_t)p : (int32_t)p, f};
    return c;
}

/* x + y, with four guard bits in the alignment */
QF_OUTLINE omni_qc qc_add(omni_qc x, omni_qc y)
{
    if (x.m == 0)
        return y;
    if (y.m == 0)
        return x;
    if (x.f > y.f) { /* x the larger */
        const omni_qc t = x;
        x = y;
        y = t;
    }
    const int d = y.f - x.f;
    const int32_t xs = x.m * 16, ys = d > 30 ? 0 : (y.m < 0 ? -(int32_t)((q_mag(y.m) * 16u) >> d)
                                                            : (int32_t)((q_mag(y.m) * 16u) >> d));
    return qc_norm(xs + ys, x.f + 4);
}

static inline omni_qc qc_neg(omni_qc x)
{
    x.m = -x.m;
    return x;
}

QF_OUTLINE omni_qc qc_sub(omni_qc x, omni_qc y)
{
    return qc_add(x, qc_neg(y));
}

/* 1 / x; 1 / 0 gives 0 (the callers check for it) */
QF_OUTLINE omni_qc qc_recip(omni_qc x)
{
    if (x.m == 0)
        return x;
    const int32_t r = (int32_t)q_ratio(1u << 25, q_mag(x.m), 26); /* 2^51 / |m|: (2^25, 2^26] */
    return qc_norm(x.m < 0 ? -r : r, 51 - x.f);
}

QF_OUTLINE omni_qc qc_of_q(int32_t x, int f)
{
    return qc_norm(x, f);
}

/* x with f fraction bits, rounded, saturated */
QF_OUTLINE int32_t qc_to_q(omni_qc x, int f)
{
    const int shift = x.f - f;
    const uint32_t a = q_mag(x.m);
    uint32_t r;
    if (shift >= 0)
        r = shift > 31 ? 0u : (shift == 0 ? a : (a + (1u << (shift - 1))) >> shift);
    else
        r = -shift > 5 ? (uint32_t)Q_LIMIT : a << -shift; /* (a < 2^26) */
    return q_signed(r, x.m < 0);
}

QF_OUTLINE int64_t qc_to_q32(omni_qc x)
{
    /* m 2^(32 - f), in 64 bits: |m| < 2^26 */
    const int shift = OMNI_Q32_FRAC - x.f;
    const uint64_t a = q_mag(x.m);
    uint64_t r;
    if (shift >= 0)
        r = shift > 33 ? (uint64_t)OMNI_Q32_INF : a << shift;
    else
        r = -shift > 40 ? 0u : (a + ((uint64_t)1 << (-shift - 1))) >> -shift;
    if (r >= (uint64_t)OMNI_Q32_LIMIT)
        r = (uint64_t)OMNI_Q32_INF;
    return x.m < 0 ? -(int64_t)r : (int64_t)r;
}

/* x rounded toward zero by 2^i (CORDIC; on magnitudes: a right shift of a
 * negative value is implementation-defined in C99). */
OMNI_INLINE int32_t q_shr(int32_t x, int i)
{
    return x < 0 ? -(int32_t)(q_mag(x) >> i) : x >> i;
}

/* atan(2^-i) with 3 more fraction bits than QF_ANG, i = 0..28: the table's
 * roundings then add up to below one output count. */
#define Q_CORDIC_STEPS 29
static const int32_t q_cordic_angle[Q_CORDIC_STEPS] QF_UNUSED = {
    421657428, 248918915, 131521918, 66762579, 33510843, 16771758, 8387925, 4194219, 2097141, 1048575, 524288, 262144, 131072, 65536, 32768, 16384, 8192, 4096, 2048, 1024, 512, 256, 128, 64, 32, 16, 8, 4, 2};

/* atan(y / x) for x > 0 (both in any one format), with QF_ANG fraction bits:
 * a CORDIC of 29 steps in 32 bits, the vector first scaled to [2^28, 2^29)
 * (error below 3e-8 rad, tests/test_qformat.c). */
QF_OUTLINE int32_t q_atan2(int32_t y, int32_t x)
{
    /* both scaled together until the larger is in [2^28, 2^29) (x > 0) */
    uint32_t big = q_mag(y) > (uint32_t)x ? q_mag(y) : (uint32_t)x;
    if (big == 0u)
        return 0;
    while (big >= (1u << 29)) {
        x = q_shr(x, 1);
        y = q_shr(y, 1);
        big >>= 1;
    }
    while (big < (1u << 28)) {
        x *= 2;
        y *= 2;
        big <<= 1;
    }
    int32_t z = 0; /* (x grows by the CORDIC gain, 1.65, times sqrt 2: below 2^30) */
    for (int i = 0; i < Q_CORDIC_STEPS; i++) {
        /* rotating towards y = 0 from either side adds |y| 2^-i to x (y's
         * part rounded toward zero); x stays positive */
        const int32_t dy = x >> i;
        x += (int32_t)(q_mag(y) >> i);
        if (y > 0) {
            y -= dy;
            z += q_cordic_angle[i];
        } else {
            y += dy;
            z -= q_cordic_angle[i];
        }
    }
    return z < 0 ? -(int32_t)((q_mag(z) + 4u) >> 3) : (int32_t)(((uint32_t)z + 4u) >> 3);
}

/* variable x (fx fraction bits) times constant c, to fo fraction bits */
static inline int32_t q_mulc(int32_t x, int fx, omni_qc c, int fo)
{
    return q_mul(x, c.m, fx + c.f - fo);
}

/* a value times a factor of W */
static inline int32_t q_fac(int32_t z, omni_qc c)
{
    return q_mul(z, c.m, c.f);
}

#endif

/* SPDX-License-Identifier: MIT */
/*
 * Fixed-point arithmetic in int32 Q formats (docs/numeric.md): integer only,
 * header only, no state, usable in every build. The fixed-point build's
 * number type is Q31.32 (q32.h), which takes its atan and sin/cos from the
 * CORDIC routines here; the int32 formats are for a 32-bit hot path.
 *
 * A value is an int32_t (omni_q) with a number of fraction bits that the
 * caller states in every call (Q7.24 has 24): x = q / 2^frac.
 *
 * Every helper rounds to nearest (ties away from zero) and saturates to
 * +-INT32_MAX (symmetric, so that negation never overflows). A saturation,
 * and a division by zero, adds one to *overflows, the caller's counter:
 * results are never wrapped silently, and the library keeps no counter of its
 * own. Intermediates are 64 bits: one 32 x 32 -> 64-bit multiply per product.
 *
 * Transcendentals by CORDIC (adds, shifts and a 40-entry table, 64-bit
 * internally): omni_q_atan2 and omni_q_sincos are correct to half an output
 * count (tests/test_fixed.c checks both against double over grids).
 */
#ifndef OMNISIM_FIXED_H
#define OMNISIM_FIXED_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef int32_t omni_q;

/* A value with its own exponent, m / 2^f: the constants and W's factors of
 * the fixed-point build's 32-bit kernel (lib/integrate_q.c, docs/numeric.md),
 * with as many fraction bits f as leave |m| in [2^25, 2^26) (0 is {0, 0}). */
typedef struct {
    int32_t m, f;
} omni_qc;

#define OMNI_Q_MAX INT32_MAX
#define OMNI_Q_ANGLE_FRAC 28 /* angles: Q3.28 rad, +-8 rad */
#define OMNI_Q_UNIT_FRAC 30  /* sin, cos: Q1.30 */

/* A 64-bit value saturated to +-OMNI_Q_MAX, counting a saturation. */
static inline omni_q omni_q_sat(int64_t v, uint32_t *overflows)
{
    if (v > OMNI_Q_MAX || v < -OMNI_Q_MAX) {
        ++*overflows;
        return v > 0 ? OMNI_Q_MAX : -OMNI_Q_MAX;
    }
    return (omni_q)v;
}

/* v / 2^shift rounded to nearest, ties away from zero; 0 <= shift <= 62 and
 * |v| < 2^63. (On magnitudes: a right shift of a negative value is
 * implementation-defined in C99.) */
static inline int64_t omni_q_round_shift(int64_t v, int shift)
{
    if (shift <= 0)
        return v;
    uint64_t m = v < 0 ? (uint64_t)0 - (uint64_t)v : (uint64_t)v;
    m = (m + ((uint64_t)1 << (shift - 1))) >> shift;
    return v < 0 ? -(int64_t)m : (int64_t)m;
}

/* v * 2^shift (shift >= 0), saturated to the int32 range, counting. */
static inline omni_q omni_q_scale_up(int64_t v, int shift, uint32_t *overflows)
{
    int64_t limit = (int64_t)OMNI_Q_MAX >> shift;
    if (v > limit || v < -limit)
        return omni_q_sat(v > 0 ? INT64_MAX : -INT64_MAX, overflows);
    return (omni_q)(v * ((int64_t)1 << shift));
}

/* a (fa fraction bits) converted to fc fraction bits. */
static inline omni_q omni_q_convert(omni_q a, int fa, int fc, uint32_t *overflows)
{
    return fa >= fc ? (omni_q)omni_q_round_shift(a, fa - fc) : omni_q_scale_up(a, fc - fa, overflows);
}

static inline omni_q omni_q_add(omni_q a, omni_q b, uint32_t *overflows)
{
    return omni_q_sat((int64_t)a + b, overflows);
}

static inline omni_q omni_q_sub(omni_q a, omni_q b, uint32_t *overflows)
{
    return omni_q_sat((int64_t)a - b, overflows);
}

/* a (fa fraction bits) times b (fb) to fc fraction bits; 0 <= fa, fb, fc <= 31. */
static inline omni_q omni_q_mul(omni_q a, int fa, omni_q b, int fb, int fc, uint32_t *overflows)
{
    int64_t p = (int64_t)a * b; /* |p| < 2^62 */
    int shift = fa + fb - fc;
    return shift >= 0 ? omni_q_sat(omni_q_round_shift(p, shift), overflows) : omni_q_scale_up(p, -shift, overflows);
}

/* a (fa fraction bits) divided by b (fb) to fc fraction bits; needs
 * -31 <= fc - fa + fb <= 62. Division by zero counts as an overflow and gives
 * +-OMNI_Q_MAX (0 for 0 / 0). */
static inline omni_q omni_q_div(omni_q a, int fa, omni_q b, int fb, int fc, uint32_t *overflows)
{
    if (b == 0) {
        ++*overflows;
        return a > 0 ? OMNI_Q_MAX : (a < 0 ? -OMNI_Q_MAX : 0);
    }
    int shift = fc - fa + fb; /* the quotient is a 2^shift / b */
    uint64_t ma = a < 0 ? (uint64_t)0 - (uint64_t)(int64_t)a : (uint64_t)a;
    uint64_t mb = b < 0 ? (uint64_t)0 - (uint64_t)(int64_t)b : (uint64_t)b;
    uint64_t q, r, d = mb;
    if (shift >= 0) {
        int first = shift < 32 ? shift : 32, rest = shift - first;
        uint64_t n = ma << first; /* < 2^63 */
        q = n / mb;
        r = n % mb;
        if (rest > 0) { /* long division by the remaining bits: r < 2^31, so r << rest < 2^61 */
            if (q > ((uint64_t)OMNI_Q_MAX >> rest)) {
                q = (uint64_t)OMNI_Q_MAX + 1u;
                r = 0u;
            } else {
                uint64_t n2 = r << rest;
                q = (q << rest) + n2 / mb;
                r = n2 % mb;
            }
        }
    } else {
        d = mb << -shift; /* < 2^62 */
        q = ma / d;
        r = ma % d;
    }
    if (2u * r >= d) /* round to nearest, ties away from zero */
        q++;
    int64_t v = q > (uint64_t)OMNI_Q_MAX ? (int64_t)OMNI_Q_MAX + 1 : (int64_t)q;
    return omni_q_sat((a < 0) != (b < 0) ? -v : v, overflows);
}

/* v / 2^i rounded towards zero, for CORDIC (on magnitudes, see above). */
static inline int64_t omni_q_cordic_shift(int64_t v, int i)
{
    return v < 0 ? -((-v) >> i) : v >> i;
}

/* atan(2^-i) in Q7.56, i = 0..39: the angle is carried in 64 bits with 28
 * more fraction bits than the Q3.28 interface, so the table's rounding and the
 * last step's residual (atan(2^-39) = 1.8e-12) stay far below one output count. */
#define OMNI_Q_CORDIC_STEPS 40
#define OMNI_Q_CORDIC_TABLE                                                                               \
    {56593902016227522LL, 33409331186036030LL, 17652573055549883LL, 8960721713639278LL,                   \
     4497749271019253LL,  2251067235130761LL,  1125808294293075LL,  562938500594601LL,                    \
     281473545067998LL,   140737309398767LL,   70368721808055LL,    35184369292630LL,                     \
     17592185694891LL,    8796092978517LL,     4398046505643LL,     2199023254869LL,                      \
     1099511627691LL,     549755813877LL,      274877906943LL,      137438953472LL,                       \
     68719476736LL,       34359738368LL,       17179869184LL,       8589934592LL,                         \
     4294967296LL,        2147483648LL,        1073741824LL,        536870912LL,                          \
     268435456LL,         134217728LL,         67108864LL,          33554432LL,                           \
     16777216LL,          8388608LL,           4194304LL,           2097152LL,                            \
     1048576LL,           524288LL,            262144LL,            131072LL}
#define OMNI_Q_PI 843314857      /* pi, Q3.28 */
#define OMNI_Q_HALF_PI 421657428 /* pi / 2, Q3.28 */
#define OMNI_Q_PI_56 226375608064910089LL      /* pi, Q7.56 */
#define OMNI_Q_HALF_PI_56 113187804032455044LL /* pi / 2, Q7.56 */
#define OMNI_Q_TWO_PI_56 452751216129820178LL  /* 2 pi, Q7.56 */
#define OMNI_Q_CORDIC_GAIN 700114967507363238LL /* prod 1/sqrt(1 + 2^-2i) over the steps, Q60 */
/* (one table for both directions: a file that uses both keeps one copy) */
static const int64_t omni_q_cordic_table[OMNI_Q_CORDIC_STEPS] = OMNI_Q_CORDIC_TABLE;

/* atan2(y, x) in Q3.28 rad, (-pi, pi]; x and y in any one format. atan2(0, 0) = 0. */
static inline omni_q omni_q_atan2(omni_q y, omni_q x)
{
    const int64_t *const table = omni_q_cordic_table;
    if (y == 0)
        return x >= 0 ? 0 : OMNI_Q_PI;
    if (x == 0)
        return y > 0 ? OMNI_Q_HALF_PI : -OMNI_Q_HALF_PI;
    int64_t vx = x, vy = y, z = 0;
    if (vx < 0) { /* rotate by pi into the right half plane */
        z = vy >= 0 ? OMNI_Q_PI_56 : -OMNI_Q_PI_56;
        vx = -vx;
        vy = -vy;
    }
    /* Normalise to about 2^56 so that the shifts keep their precision (the
     * iterations grow the vector by at most 1.65 sqrt 2: below 2^59). */
    while ((vx < 0 ? -vx : vx) < ((int64_t)1 << 56) && (vy < 0 ? -vy : vy) < ((int64_t)1 << 56)) {
        vx *= 2;
        vy *= 2;
    }
    for (int i = 0; i < OMNI_Q_CORDIC_STEPS; i++) {
        int64_t dx = omni_q_cordic_shift(vy, i), dy = omni_q_cordic_shift(vx, i);
        if (vy > 0) {
            vx += dx;
            vy -= dy;
            z += table[i];
        } else {
            vx -= dx;
            vy += dy;
            z -= table[i];
        }
    }
    if (z > OMNI_Q_PI_56)
        z -= OMNI_Q_TWO_PI_56;
    if (z <= -OMNI_Q_PI_56)
        z += OMNI_Q_TWO_PI_56;
    return (omni_q)omni_q_round_shift(z, 28);
}

/* sin and cos of an angle in Q3.28 rad (any value: +-8 rad), in Q1.30. */
static inline void omni_q_sincos(omni_q angle, omni_q *sine, omni_q *cosine)
{
    const int64_t *const table = omni_q_cordic_table;
    int64_t a = (int64_t)angle * ((int64_t)1 << 28); /* Q7.56 */
    while (a > OMNI_Q_PI_56)
        a -= OMNI_Q_TWO_PI_56;
    while (a < -OMNI_Q_PI_56)
        a += OMNI_Q_TWO_PI_56;
    int flip = 0; /* reflect into [-pi/2, pi/2]: sin keeps its value, cos changes sign */
    if (a > OMNI_Q_HALF_PI_56) {
        a = OMNI_Q_PI_56 - a;
        flip = 1;
    } else if (a < -OMNI_Q_HALF_PI_56) {
        a = -OMNI_Q_PI_56 - a;
        flip = 1;
    }
    int64_t x = OMNI_Q_CORDIC_GAIN, y = 0, z = a; /* x, y in Q60 */
    for (int i = 0; i < OMNI_Q_CORDIC_STEPS; i++) {
        int64_t dx = omni_q_cordic_shift(y, i), dy = omni_q_cordic_shift(x, i);
        if (z >= 0) {
            x -= dx;
            y += dy;
            z -= table[i];
        } else {
            x += dx;
            y -= dy;
            z += table[i];
        }
    }
    int64_t c = omni_q_round_shift(x, 30), s = omni_q_round_shift(y, 30);
    *sine = (omni_q)(s > (1 << 30) ? (1 << 30) : (s < -(1 << 30) ? -(1 << 30) : s));
    c = flip ? -c : c;
    *cosine = (omni_q)(c > (1 << 30) ? (1 << 30) : (c < -(1 << 30) ? -(1 << 30) : c));
}

/* sqrt(a) for a >= 0 with fa fraction bits, to fc fraction bits, rounded to
 * nearest; needs 0 <= 2 fc - fa <= 32. A negative a counts as an overflow and
 * gives 0. */
static inline omni_q omni_q_sqrt(omni_q a, int fa, int fc, uint32_t *overflows)
{
    if (a < 0) {
        ++*overflows;
        return 0;
    }
    uint64_t n = (uint64_t)a << (2 * fc - fa), r = 0, bit = (uint64_t)1 << 62;
    while (bit > n)
        bit >>= 2;
    while (bit != 0) { /* digit by digit: r = floor(sqrt(n)) */
        if (n >= r + bit) {
            n -= r + bit;
            r = (r >> 1) + bit;
        } else {
            r >>= 1;
        }
        bit >>= 2;
    }
    if (n > r) /* the remainder n - r^2 exceeds r: round up ((r + 1/2)^2 = r^2 + r + 1/4) */
        r++;
    return omni_q_sat((int64_t)r, overflows);
}

#ifdef __cplusplus
}
#endif

#endif

/* SPDX-License-Identifier: MIT */
/*
 * omnisim scalar type: one switch selects the arithmetic of the whole model.
 *
 * Build with -DOMNI_NUM_FLOAT for single precision or -DOMNI_NUM_FIXED for
 * Q31.32 fixed point; double is the default (make NUM=float|fixed selects
 * them; docs/numeric.md).
 * The model never writes a bare floating literal, product, quotient, int/real
 * conversion or libm call: literals go through OMNI_R(), products and
 * quotients through OMNI_MUL() and OMNI_DIV(), conversions through
 * omni_from_int() and friends, functions through the omni_* names below, so
 * that a different number type changes this header and nothing else.
 *
 * Public function names are remapped per number type and layout version
 * (omni_step becomes omni_step_d4 or omni_step_f4), so a header and a library
 * of different builds, or of versions whose structs differ, fail to link
 * instead of running wrongly.
 */
#ifndef OMNISIM_SCALAR_H
#define OMNISIM_SCALAR_H

#include <math.h>
#include <stdint.h>

/* Bumped whenever a public struct's layout or a public function's
 * parameters change: it is part of every exported name. */
#define OMNI_ABI_VERSION 9
/* (the type letter is pasted at once, so that no macro named d or f can
 * change it; the version goes through one level, to be expanded first) */
#define OMNI_ABI_CAT(name, version) OMNI_ABI_CAT_(name, version)
#define OMNI_ABI_CAT_(name, version) name##version

#if defined(OMNI_RT32) && !defined(OMNI_NUM_FIXED)
#error "OMNI_RT32 is a profile of the fixed-point build: define OMNI_NUM_FIXED too"
#endif

#if defined(OMNI_NUM_FIXED)

/* Q31.32 in an int64_t (include/omnisim/q32.h). Sums, differences, negation
 * and comparisons are the integer ones; products, quotients and conversions
 * go through the macros below, which in the floating builds are the plain
 * operators (and give bit-identical results). */
#include <omnisim/q32.h>
typedef int64_t omni_real;
#define OMNI_R(x) OMNI_Q32_CONST(x)
#define OMNI_NUM_NAME "fixed"
#if defined(OMNI_RT32)
/* The real-time profile of the fixed build (docs/mcu.md): three wheels, the
 * 32-bit kernel only; its own names, as its structs are smaller. */
#define OMNI_ABI(name) OMNI_ABI_CAT(name##_r, OMNI_ABI_VERSION)
#else
#define OMNI_ABI(name) OMNI_ABI_CAT(name##_x, OMNI_ABI_VERSION)
#endif
#define OMNI_MUL(a, b) omni_q32_mul((a), (b))
#define OMNI_DIV(a, b) omni_q32_div((a), (b))
#define omni_from_int(n) omni_q32_from_int((int64_t)(n))
#define omni_to_int(x) omni_q32_to_int(x)
#define omni_from_double(d) omni_q32_from_double(d)
#define omni_to_double(x) omni_q32_to_double(x)
#define omni_sqrt omni_q32_sqrt
#define omni_sin omni_q32_sin
#define omni_cos omni_q32_cos
#define omni_atan omni_q32_atan
#define omni_atan2 omni_q32_atan2
#define omni_fabs omni_q32_fabs
#define omni_floor omni_q32_floor
#define omni_isfinite(x) omni_q32_isfinite(x)
#define OMNI_NAN ((omni_real)OMNI_Q32_NAN)
#define OMNI_EPS ((omni_real)1)
#define omni_isnan(x) omni_q32_isnan(x)
#define omni_mul_int(x, n) omni_q32_mul_int((x), (int64_t)(n))
#define omni_counts(value, scale) omni_q32_counts((value), (scale))
#define omni_of_counts(count, scale) omni_q32_of_counts((count), (scale))
#define omni_poison(acc, x) ((acc) | (omni_real)!omni_q32_isfinite(x))
/* Saturated values of opposite sign cancel in a sum (INF - INF is 0 where
 * float's is NaN): where that can hide a blow-up, the code checks the terms
 * too, under if (OMNI_SATURATING), which the floating builds compile away. */
#define OMNI_SATURATING 1
#define omni_poisoned(acc) ((acc) != 0)

#elif defined(OMNI_NUM_FLOAT)

typedef float omni_real;
#define OMNI_R(x) ((float)(x))
#define OMNI_NUM_NAME "float"
#define OMNI_ABI(name) OMNI_ABI_CAT(name##_f, OMNI_ABI_VERSION)
#define omni_sqrt sqrtf
#define omni_sin sinf
#define omni_cos cosf
#define omni_atan omni_atan_float
#define omni_atan2 atan2f
#define omni_fabs fabsf
#define omni_floor floorf
#define omni_exp expf
#define OMNI_EPS OMNI_R(1.1920929e-7)
#define OMNI_FLOATING_OPS

#else

typedef double omni_real;
#define OMNI_R(x) ((double)(x))
#define OMNI_NUM_NAME "double"
#define OMNI_ABI(name) OMNI_ABI_CAT(name##_d, OMNI_ABI_VERSION)
#define omni_sqrt sqrt
#define omni_sin sin
#define omni_cos cos
#define omni_atan omni_atan_double
#define omni_atan2 atan2
#define omni_fabs fabs
#define omni_floor floor
#define omni_exp exp
#define OMNI_EPS OMNI_R(2.220446049250313e-16)
#define OMNI_FLOATING_OPS

#endif

#ifdef OMNI_FLOATING_OPS
#undef OMNI_FLOATING_OPS
#define OMNI_MUL(a, b) ((a) * (b))
#define OMNI_DIV(a, b) ((a) / (b))
#define omni_from_int(n) ((omni_real)(n))
#define omni_to_int(x) ((int64_t)(x))
#define omni_from_double(d) ((omni_real)(d))
#define omni_to_double(x) ((double)(x))
#define omni_isfinite(x) isfinite(x) /* C99's type-generic isfinite */
#define OMNI_NAN ((omni_real)NAN)
#define omni_isnan(x) isnan(x)
#define omni_mul_int(x, n) ((omni_real)(n) * (x))
#define omni_counts(value, scale) omni_float_round_ratio((value), (scale))
#define omni_of_counts(count, scale) ((omni_real)(count) * (scale))
#define omni_poison(acc, x) ((acc) + (x) * OMNI_R(0.0))
#define omni_poisoned(acc) (!isfinite(acc))
#define OMNI_SATURATING 0
#endif

/* omnisim's own arctangent for the floating types, instead of libm's: the
 * same bits on every platform and libm (glibc's atan has changed its last
 * bits between releases; newlib's atanf on the MCU is not the host's), and
 * written without branches, so that the batch's lanes (batch.h) evaluate it
 * a vector at a time with the very operations of the scalar step. Cephes'
 * reduction and rational approximation (S. L. Moshier, the Cephes Math
 * Library: atan.c and atanf.c): |x| reduced to at most tan(pi/8) or 0.66 by
 * atan x = pi/4 + atan((x-1)/(x+1)) or pi/2 - atan(1/x). Against the
 * correctly rounded value: under 1 ulp in double, under 3 in float (2.83
 * over every float; tests/test_friction.c). */
#if defined(OMNI_NUM_FLOAT)
static inline float omni_atan_float(float x)
{
    const float ax = fabsf(x);
    const int big = ax > 2.414213562373095f, mid = ax > 0.4142135623730950f;
    const float below = ax - 1.0f, above = ax + 1.0f; /* (both computed: selects, not branches) */
    const float num = big ? -1.0f : (mid ? below : ax), den = big ? ax : (mid ? above : 1.0f);
    const float t = num / den, z = t * t;
    const float base = big ? 1.5707963267948966f : (mid ? 0.7853981633974483f : 0.0f);
    const float y = base + ((((8.05374449538e-2f * z - 1.38776856032e-1f) * z + 1.99777106478e-1f) * z -
                             3.33329491539e-1f) * z * t + t);
    return copysignf(y, x);
}
#elif !defined(OMNI_NUM_FIXED)
static inline double omni_atan_double(double x)
{
    const double ax = fabs(x);
    const int big = ax > 2.41421356237309504880, mid = ax > 0.66;
    const double below = ax - 1.0, above = ax + 1.0; /* (both computed: selects, not branches) */
    const double num = big ? -1.0 : (mid ? below : ax), den = big ? ax : (mid ? above : 1.0);
    const double t = num / den, z = t * t;
    const double base = big ? 1.57079632679489661923 : (mid ? 0.78539816339744830962 : 0.0);
    /* the part of pi/2 and pi/4 beyond double's */
    const double more = big ? 6.123233995736765886130e-17 : (mid ? 3.061616997868382943065e-17 : 0.0);
    const double p = (((-8.750608600031904122785e-1 * z - 1.615753718733365076637e1) * z -
                       7.500855792314704667340e1) * z - 1.228866684490136173410e2) * z - 6.485021904942025371773e1;
    const double q = ((((z + 2.485846490142306297962e1) * z + 1.650270098316988542046e2) * z +
                       4.328810604912902668951e2) * z + 4.853903996359136964868e2) * z + 1.945506571482613964425e2;
    const double y = base + ((t * (z * p / q) + t) + more);
    return copysign(y, x);
}
#endif

/* Branch-free "is any of these not finite": acc = omni_poison(acc, x) over
 * the values from acc = 0, then omni_poisoned(acc). (In floating point a sum
 * of x * 0, NaN if some x is NaN or infinite; in fixed point a flag.) */

#define OMNI_PI OMNI_R(3.14159265358979323846)

static inline omni_real omni_clamp(omni_real x, omni_real lo, omni_real hi)
{
    return x < lo ? lo : (x > hi ? hi : x);
}

static inline omni_real omni_sq(omni_real x) { return OMNI_MUL(x, x); }

#if !defined(OMNI_NUM_FIXED)
/* The integer nearest a / b (ties away from zero), saturated at +-2^62
 * (infinities too); a NaN quotient gives 0. */
static inline int64_t omni_float_round_ratio(omni_real a, omni_real b)
{
    const omni_real limit = OMNI_R(4611686018427387904.0); /* 2^62 */
    omni_real x = a / b;
    if (!(x > -limit && x < limit))
        return x > OMNI_R(0) ? (int64_t)1 << 62 : (x < OMNI_R(0) ? -((int64_t)1 << 62) : 0);
    x = x < OMNI_R(0) ? -omni_floor(OMNI_R(0.5) - x) : omni_floor(x + OMNI_R(0.5));
    return (int64_t)x;
}
#endif

#endif

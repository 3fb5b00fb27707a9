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
#define OMNI_ABI_VERSION 5
/* (the type letter is pasted at once, so that no macro named d or f can
 * change it; the version goes through one level, to be expanded first) */
#define OMNI_ABI_CAT(name, version) OMNI_ABI_CAT_(name, version)
#define OMNI_ABI_CAT_(name, version) name##version

#if defined(OMNI_NUM_FIXED)

/* Q31.32 in an int64_t (include/omnisim/q32.h). Sums, differences, negation
 * and comparisons are the integer ones; products, quotients and conversions
 * go through the macros below, which in the floating builds are the plain
 * operators (and give bit-identical results). */
#include <omnisim/q32.h>
typedef int64_t omni_real;
#define OMNI_R(x) OMNI_Q32_CONST(x)
#define OMNI_NUM_NAME "fixed"
#define OMNI_ABI(name) OMNI_ABI_CAT(name##_x, OMNI_ABI_VERSION)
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
#define omni_atan atanf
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
#define omni_atan atan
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

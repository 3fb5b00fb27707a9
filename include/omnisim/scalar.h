/*
 * omnisim scalar type: one switch selects the arithmetic of the whole model.
 *
 * Build with -DOMNI_NUM_FLOAT for single precision; double is the default
 * (make NUM=float selects it; docs/numeric.md). OMNI_NUM_FIXED is reserved for
 * the fixed-point build, which is not done: defining it is an error.
 * The model never writes a bare floating literal or libm call: literals go
 * through OMNI_R() and functions through the omni_* names below, so that a
 * different number type changes this header and nothing else.
 *
 * Public function names are remapped per number type and layout version
 * (omni_step becomes omni_step_d2 or omni_step_f2), so a header and a library
 * of different builds, or of versions whose structs differ, fail to link
 * instead of running wrongly.
 */
#ifndef OMNISIM_SCALAR_H
#define OMNISIM_SCALAR_H

#include <math.h>

/* Bumped whenever a public struct's layout or a public function's
 * parameters change: it is part of every exported name. */
#define OMNI_ABI_VERSION 2
/* (the type letter is pasted at once, so that no macro named d or f can
 * change it; the version goes through one level, to be expanded first) */
#define OMNI_ABI_CAT(name, version) OMNI_ABI_CAT_(name, version)
#define OMNI_ABI_CAT_(name, version) name##version

#if defined(OMNI_NUM_FIXED)

#error "OMNI_NUM_FIXED: the fixed-point build is not done yet (docs/numeric.md)"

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

#endif

#define OMNI_PI OMNI_R(3.14159265358979323846)

/* True for finite values (C99's type-generic isfinite for the float types). */
#define omni_isfinite(x) isfinite(x)

static inline omni_real omni_clamp(omni_real x, omni_real lo, omni_real hi)
{
    return x < lo ? lo : (x > hi ? hi : x);
}

static inline omni_real omni_sq(omni_real x) { return x * x; }

#endif

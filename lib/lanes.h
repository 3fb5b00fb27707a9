/* SPDX-License-Identifier: MIT */
/* Loops over a batch's lanes (omnisim/batch.h) written for the compiler to
 * vectorise (integrate_lanes.c, metrics_lanes.c); not part of the API. */
#ifndef OMNISIM_LIB_LANES_H
#define OMNISIM_LIB_LANES_H

#include <omnisim/batch.h>

/* LANES: a statement over every lane, for the compiler to vectorise;
 * EACH_LANE: work lane by lane (libm, a lane's own decisions). */
#define EACH_LANE(l) for (int l = 0; l < OMNI_BATCH_LANES; l++)
#if defined(__GNUC__) && !defined(__clang__)
/* (GCC unrolls a loop of four before it would vectorise it, unless told; clang
 * vectorises the plain loop, and warns where a loop it was told of cannot be) */
#define LANES(l) _Pragma("omp simd") EACH_LANE(l)
/* a loop over the wheels inside a lane's body: unrolled, so that the body is
 * straight-line code to vectorise */
#define WHEELS(i) _Pragma("GCC unroll 3") for (int i = 0; i < 3; i++)
#define AXES(a) _Pragma("GCC unroll 3") for (int a = 0; a < 3; a++)
/* rows from..to-1 of y inside a lane's body, likewise: GCC does not vectorise
 * a loop over the lanes nested in one over the rows (a "complicated access
 * pattern"), but does the lanes' loop with the rows unrolled inside */
#define ROWS(k, from, to) _Pragma("GCC unroll 24") for (int k = (from); k < (to); k++)
#else
#define LANES(l) EACH_LANE(l)
#define WHEELS(i) for (int i = 0; i < 3; i++)
#define AXES(a) for (int a = 0; a < 3; a++)
#define ROWS(k, from, to) for (int k = (from); k < (to); k++)
#endif

#endif

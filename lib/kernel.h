/* SPDX-License-Identifier: MIT */
/* How the library's hot paths are inlined; not part of the API. */
#ifndef OMNISIM_LIB_KERNEL_H
#define OMNISIM_LIB_KERNEL_H

/* A kernel: always inlined where the compiler allows it, so that each
 * instantiation gets its own code; left to the compiler when optimising for
 * size. */
#if defined(__GNUC__) && !defined(__OPTIMIZE_SIZE__)
#define OMNI_KERNEL static inline __attribute__((always_inline))
#else
#define OMNI_KERNEL static inline
#endif

/* A few operations written once for several places (a slip, a curve):
 * always inlined, also when optimising for size, where each use is about as
 * large as a call to it. */
#if defined(__GNUC__)
#define OMNI_INLINE static inline __attribute__((always_inline))
#else
#define OMNI_INLINE static inline
#endif

/* The batch's kernel (integrate_lanes.c), built for the baseline and, on x86-64,
 * for AVX2 (four doubles a vector) and x86-64-v4 (AVX-512: the eight lanes in
 * one vector) too, the processor's chosen when the program starts. All round
 * alike: no fused multiply-adds (-ffp-contract=off, which is also ISO C mode's
 * default; the avx2 target has none), the same IEEE operations in the same
 * order.
 * GCC only: with clang 14 a caller in another file is left with an undefined
 * reference to the function's plain name. */
#if defined(__x86_64__) && defined(__ELF__) && defined(__GNUC__) && !defined(__clang__) && \
    defined(__OPTIMIZE__) && !defined(__OPTIMIZE_SIZE__) && defined(__has_attribute)
#if __has_attribute(target_clones)
#define OMNI_LANE_TARGETS __attribute__((target_clones("arch=x86-64-v4", "avx2", "default")))
#endif
#endif
#ifndef OMNI_LANE_TARGETS
#define OMNI_LANE_TARGETS
#endif

#endif

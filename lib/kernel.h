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

/* A function on a frame of its own: kept out of its callers, so that its
 * locals are not added to theirs on the step's deepest path (the real-time
 * profile's 2 KB stack, docs/mcu.md). */
#if defined(__GNUC__)
#define OMNI_OWN_FRAME __attribute__((noinline))
#else
#define OMNI_OWN_FRAME
#endif

/* The batch's kernel (integrate_lanes.c), built for the baseline and, on x86-64,
 * for AVX2 (four doubles a vector) and x86-64-v4 (AVX-512: the eight lanes in
 * one vector) too, the processor's chosen when the program starts. All round
 * alike: the same IEEE operations in the same order, and no fused
 * multiply-adds. The baseline and avx2 targets have none; x86-64-v4 has them,
 * so it is built only where contraction is off: in ISO C mode (-std=c99, whose
 * default -ffp-contract=off the Makefile also states) without -ffast-math. A
 * build that asks for -ffp-contract=fast in ISO mode is on its own.
 * GCC only: with clang 14 a caller in another file is left with an undefined
 * reference to the function's plain name; x86-64-v4 as a clone from GCC 12 on.
 * OMNI_LANE_ISA pins the kernel to one of them (0 the baseline, 1 AVX2, 2
 * x86-64-v4), so that each is tested against the scalar step on a processor
 * that would choose another (make test-lanes). */
#if defined(OMNI_LANE_ISA)
#if OMNI_LANE_ISA == 2
#define OMNI_LANE_TARGETS __attribute__((target("arch=x86-64-v4")))
#elif OMNI_LANE_ISA == 1
#define OMNI_LANE_TARGETS __attribute__((target("avx2")))
#endif
#elif defined(__x86_64__) && defined(__ELF__) && defined(__GNUC__) && !defined(__clang__) && \
    defined(__OPTIMIZE__) && !defined(__OPTIMIZE_SIZE__) && defined(__has_attribute)
#if __has_attribute(target_clones)
#if __GNUC__ >= 12 && defined(__STRICT_ANSI__) && !defined(__FAST_MATH__)
#define OMNI_LANE_TARGETS __attribute__((target_clones("arch=x86-64-v4", "avx2", "default")))
#else
#define OMNI_LANE_TARGETS __attribute__((target_clones("avx2", "default")))
#endif
#endif
#endif
#ifndef OMNI_LANE_TARGETS
#define OMNI_LANE_TARGETS
#endif

#endif

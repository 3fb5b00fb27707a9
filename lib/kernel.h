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

#endif

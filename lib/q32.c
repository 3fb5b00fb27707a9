/* SPDX-License-Identifier: MIT */
/*
 * The one definition of q32.h's out-of-line routines where OMNI_Q32_EXTERN
 * is defined (the Cortex-M0+ images, docs/mcu.md); elsewhere every file has
 * its own copy and this one is empty.
 */
#define OMNI_Q32_DEFINE
#include <omnisim/q32.h>

#if !defined(OMNI_Q32_EXTERN)
typedef int omni_q32_unused; /* (ISO C: a translation unit declares something) */
#endif

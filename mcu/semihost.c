/* SPDX-License-Identifier: MIT */
/* ARM semihosting through BKPT 0xAB (the M-profile trap). */
#include "semihost.h"

static uintptr_t semihost_call(uintptr_t op, uintptr_t arg)
{
    register uintptr_t r0 __asm("r0") = op;
    register uintptr_t r1 __asm("r1") = arg;
    __asm volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

void semihost_write(const char *text)
{
    (void)semihost_call(0x04u, (uintptr_t)text); /* SYS_WRITE0 */
}

void semihost_exit(int status)
{
    /* SYS_EXIT with ADP_Stopped_ApplicationExit (0x20026) exits 0; with
     * ADP_Stopped_RunTimeErrorUnknown (0x20023) qemu exits 1. */
    for (;;)
        (void)semihost_call(0x18u, status == 0 ? 0x20026u : 0x20023u);
}

/* SPDX-License-Identifier: MIT */
/*
 * Startup code of the test firmware images (Cortex-M0+ and Cortex-M4F): the
 * vector table, the reset handler (copies .data, zeroes .bss, enables the FPU
 * when the image uses it, calls main, reports its result through
 * semihosting), and a fault handler that reports a failure.
 */
#include <stdint.h>

#include "semihost.h"

extern uint32_t __data_load__[], __data_start__[], __data_end__[], __bss_start__[], __bss_end__[];
extern uint32_t __stack_top__[];

int main(void);
void reset_handler(void);
void fault_handler(void);

void reset_handler(void)
{
    const uint32_t *src = __data_load__;
    for (uint32_t *dst = __data_start__; dst < __data_end__;)
        *dst++ = *src++;
    for (uint32_t *dst = __bss_start__; dst < __bss_end__;)
        *dst++ = 0u;
    /* Paint the free stack, for the high-water mark (stack_high_water()). */
    uintptr_t sp;
    __asm volatile("mov %0, sp" : "=r"(sp));
    for (uint32_t *dst = __bss_end__; (uintptr_t)dst < sp - 64u;)
        *dst++ = STACK_PAINT;
#if defined(__ARM_FP)
    /* CPACR: full access to coprocessors 10 and 11 (the FPU). */
    *(volatile uint32_t *)0xE000ED88u |= 0xFu << 20;
    __asm volatile("dsb\n\tisb" ::: "memory");
#endif
    semihost_exit(main());
}

uint32_t stack_high_water(void)
{
    const uint32_t *p = __bss_end__;
    while (p < __stack_top__ && *p == STACK_PAINT)
        p++;
    return (uint32_t)((uintptr_t)__stack_top__ - (uintptr_t)p);
}

void fault_handler(void)
{
    semihost_write("FAIL: fault\n");
    semihost_exit(1);
}

/* Initial stack pointer, reset, NMI, HardFault; the rest of the 16 system
 * vectors go to the fault handler too (the images enable no interrupt). */
__attribute__((section(".vectors"), used)) static void (*const vectors[16])(void) = {
    (void (*)(void))(uintptr_t)__stack_top__,
    reset_handler,
    fault_handler, fault_handler, fault_handler, fault_handler, fault_handler, 0, 0, 0, 0,
    fault_handler, fault_handler, 0, fault_handler, fault_handler,
};

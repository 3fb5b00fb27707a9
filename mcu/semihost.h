/* SPDX-License-Identifier: MIT */
/* ARM semihosting, the few calls the test firmware needs (qemu: -semihosting-config enable=on). */
#ifndef OMNISIM_MCU_SEMIHOST_H
#define OMNISIM_MCU_SEMIHOST_H

#include <stdint.h>

/* Writes a NUL-terminated string to the host's console (SYS_WRITE0). */
void semihost_write(const char *text);

/* Ends the program (SYS_EXIT): status 0 is success, anything else failure. */
void semihost_exit(int status) __attribute__((noreturn));

/* The startup code paints the free stack with this word; stack_high_water()
 * returns the bytes of stack used so far (from the top of RAM). */
#define STACK_PAINT 0x5AA5C33Cu
uint32_t stack_high_water(void);

#endif

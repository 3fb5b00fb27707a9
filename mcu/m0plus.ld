/* SPDX-License-Identifier: MIT */
/* microbit (nRF51822, Cortex-M0) as qemu models it: 256 KiB flash at 0x0,
 * 16 KiB RAM at 0x20000000. The images are built for the M0+ (the same
 * instruction set: qemu 7.2 has no M0+ model). */
MEMORY
{
    FLASH (rx) : ORIGIN = 0x00000000, LENGTH = 256K
    RAM (rwx)  : ORIGIN = 0x20000000, LENGTH = 16K
}
STACK_RESERVE = 4K;
INCLUDE sections.ld

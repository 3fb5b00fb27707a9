/* SPDX-License-Identifier: MIT */
/* mps2-an386 (Cortex-M4F) as qemu models it: code from 0x0, SRAM at 0x20000000. */
MEMORY
{
    FLASH (rx) : ORIGIN = 0x00000000, LENGTH = 4M
    RAM (rwx)  : ORIGIN = 0x20000000, LENGTH = 4M
}
STACK_RESERVE = 16K;
INCLUDE sections.ld

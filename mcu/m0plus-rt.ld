/* SPDX-License-Identifier: MIT */
/* The real-time profile's image (docs/mcu.md): the same part as m0plus. */
INCLUDE m0plus.ld

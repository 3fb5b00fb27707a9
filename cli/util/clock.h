/* SPDX-License-Identifier: MIT */
/* The wall clock of the CLI (CLOCK_MONOTONIC): the library has none. */
#ifndef OMNISIM_CLI_UTIL_CLOCK_H
#define OMNISIM_CLI_UTIL_CLOCK_H

#include <stdint.h>

/* ns since an arbitrary start; never goes back. */
int64_t monotonic_ns(void);

/* The same in seconds. */
double monotonic_seconds(void);

#endif

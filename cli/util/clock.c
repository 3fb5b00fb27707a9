/* SPDX-License-Identifier: MIT */
/* The wall clock (clock.h). */
#include "util/clock.h"

#include <time.h>

int64_t monotonic_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

double monotonic_seconds(void)
{
    return 1e-9 * (double)monotonic_ns();
}

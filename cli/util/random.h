/* SPDX-License-Identifier: MIT */
/* Counter-based random numbers for the samples of sweep and fit: the idx-th number of a
 * seed's sequence is computed directly, so that a point does not depend on which worker, shard
 * or order drew it. */
#ifndef OMNISIM_CLI_UTIL_RANDOM_H
#define OMNISIM_CLI_UTIL_RANDOM_H

#include <stdint.h>

/* The idx-th output of the splitmix64 sequence started at seed. */
static inline uint64_t splitmix_at(uint64_t seed, uint64_t idx)
{
    uint64_t z = seed + (idx + 1) * 0x9e3779b97f4a7c15ull;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

/* Uniform in [0, 1), 53 bits. */
static inline double unit_of(uint64_t x)
{
    return (double)(x >> 11) * (1.0 / 9007199254740992.0);
}

#endif

/* SPDX-License-Identifier: MIT */
/* The points of a sweep: the --vary options read, expanded into a grid or drawn as samples
 * (uniform random or Latin hypercube, from --seed), each point as its --set strings, and
 * every point checked through the scenario loader before anything runs. */
#ifndef OMNISIM_CLI_SWEEP_POINTS_H
#define OMNISIM_CLI_SWEEP_POINTS_H

#include <stddef.h>

#include "scenario/scenario.h"
#include "sweep/study.h"

/* The --set strings of a point (fixed sets first); storage holds the "key=value" texts. */
typedef struct {
    const char *sets[SWEEP_MAX_SETS + SWEEP_MAX_KEYS];
    size_t count;
    char value[SWEEP_MAX_KEYS][SWEEP_VALUE_MAX];
    char text[SWEEP_MAX_KEYS][SWEEP_KEY_MAX + SWEEP_VALUE_MAX + 2];
} point_sets;

/* KEY=V1,V2,... or KEY=START:STOP[:COUNT] into v. Returns 0, or the exit status after the
 * message (EXIT_BAD_INPUT; EXIT_SIM_FAILED when out of memory). */
int points_parse_vary(const char *arg, vary_spec *v);

/* Expands ranges into grid values (grid mode), draws the Latin hypercube's strata, and fixes
 * st->runs. Returns 0, or the exit status after the message (EXIT_BAD_INPUT; EXIT_SIM_FAILED when
 * out of memory). */
int points_expand(study *st);

/* The --set strings of point run. */
void point_build(const study *st, long run, point_sets *ps);

/* Every point of this shard without a row in done[] through scenario_load (into sc), as
 * `omnisim run --set` would take it; each list value alone first, so that the message names
 * the one bad value. Returns 0, or EXIT_BAD_INPUT after the message. */
int points_validate(const study *st, scenario *sc, char *const *done);

#endif

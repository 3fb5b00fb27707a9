/* SPDX-License-Identifier: MIT */
/* What the benchmark programs share: loading the scenario they are given. */
#ifndef OMNISIM_BENCH_SCENARIO_H
#define OMNISIM_BENCH_SCENARIO_H

#include "scenario/scenario.h"

/* The scenario at path (allocated: it is large), or exits with status 2
 * after printing why it could not be loaded. */
scenario *bench_scenario_load(const char *path);

#endif

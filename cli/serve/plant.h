/* SPDX-License-Identifier: MIT */
/* The simulated robot behind the bus: the scenario's model, its state and
 * inputs, as `omnisim serve` steps it. */
#ifndef OMNISIM_CLI_SERVE_PLANT_H
#define OMNISIM_CLI_SERVE_PLANT_H

#include <omnisim/omnisim.h>

#include "scenario/scenario.h"

typedef struct {
    const scenario *sc;
    omni_model m;
    omni_state s;
    omni_inputs in;
    omni_inputs ext;  /* scratch for the [external] schedule */
    omni_outputs out; /* omni_observe() at the last telemetry or request */
    double dt;        /* s, scenario_step_seconds() */
} serve_plant;

/* The simulated time of the state in microseconds, the stamp of its frames. */
static inline uint64_t serve_plant_stamp_us(const serve_plant *p)
{
    return (uint64_t)((double)p->s.step * p->dt * 1e6 + 0.5);
}

#endif

/* SPDX-License-Identifier: MIT */
/* The simulated robot behind the bus: the scenario's model, its state and
 * inputs, as `omnisim serve` steps it; in a team, robot k's (the session
 * puts its state and inputs into the team's for each team step and takes
 * the state back, serve/session.h), with its dribbler and kicker commands. */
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
    /* a team's robot: its profile's commands for the team's next step */
    int team_robot;        /* 0-based; -1 alone (no dribbler, no kicker) */
    const scenario_schedule *schedule; /* a team's robot's lines: its [external] applies
                                          (its [command], [dribble], [kick]: CAN's instead) */
    unsigned char dribble; /* 1: the dribbler is on */
    omni_real kick;        /* N s, a kick for the next step (taken then); 0 none */
    unsigned team_flags;   /* OMNI_CAN_STATUS_HOLDING, _RECHARGING after the last step */
    char label[24];        /* "robotK " in a team's summary lines, "" alone */
} serve_plant;

/* The simulated time of the state in microseconds, the stamp of its frames. */
static inline uint64_t serve_plant_stamp_us(const serve_plant *p)
{
    return (uint64_t)((double)p->s.step * p->dt * 1e6 + 0.5);
}

#endif

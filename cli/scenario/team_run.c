/* SPDX-License-Identifier: MIT */
/* A team's run sample by sample: each robot's schedule into the team's inputs,
 * and the team's step (omni_team_step), as scenario_run does for one robot. */
#include <math.h>
#include <string.h>

#include "scenario/scenario.h"

void team_run_start(team_run *r, const team_scenario *ts, const omni_team_model *tm)
{
    r->ts = ts;
    r->tm = tm;
    omni_team_reset(tm, &r->s);
    omni_team_inputs_init(tm, &r->in);
    r->dt = scenario_step_seconds(&ts->team.robot[0].model);
    r->steps = (uint64_t)(ts->sc.duration / r->dt + 0.5);
    r->k = 0;
    r->t = 0.0;
    r->last = 0;
    r->next = 0;
    r->culprit = 0;
    for (int k = 0; k < OMNI_TEAM_MAX_ROBOTS; k++) {
        r->next_event[k] = -(double)INFINITY;
        r->kicks_done[k] = 0;
    }
}

/* Robot k's inputs at r->t: its command and external lines when they change,
 * its dribbler as the latest [dribble] line says (off before the first), and
 * the impulse of a kick line that falls on this step (each fires once). */
static void robot_inputs(team_run *r, int k)
{
    const scenario_schedule *sch = &r->ts->schedule[k];
    if (r->t + 1e-9 >= r->next_event[k]) {
        schedule_inputs_at(sch, r->t, &r->in.robot[k]);
        r->next_event[k] = schedule_next_event(sch, r->t);
    }
    size_t d = schedule_count_at(sch->dribble, sch->dribble_count, r->t);
    r->in.dribble[k] = (unsigned char)(d > 0 && sch->dribble[d - 1].value[0] > 0.5);
    size_t kicks = schedule_count_at(sch->kick, sch->kick_count, r->t);
    r->in.kick[k] = kicks > r->kicks_done[k] ? omni_from_double(sch->kick[kicks - 1].value[0]) : OMNI_R(0.0);
    r->kicks_done[k] = kicks;
}

int team_run_sample(team_run *r, omni_team_outputs *out)
{
    r->k = r->next++;
    r->t = (double)r->k * r->dt;
    r->last = r->k >= r->steps;
    for (int k = 0; k < r->ts->robots; k++)
        robot_inputs(r, k);
    if (r->last) {
        /* the signals at t, as a step from t gives them, the state left at t */
        omni_team_state scratch = r->s;
        int rc = omni_team_step(r->tm, &scratch, &r->in, out, &r->culprit);
        return rc == OMNI_ERR_INPUT ? rc : OMNI_OK;
    }
    return omni_team_step(r->tm, &r->s, &r->in, out, &r->culprit);
}

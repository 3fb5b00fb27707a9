/* SPDX-License-Identifier: MIT */
/* Scenario files: INI into model parameters, a command schedule and run options. */
#ifndef OMNISIM_CLI_SCENARIO_H
#define OMNISIM_CLI_SCENARIO_H

#include <stddef.h>
#include <stdio.h>

#include <omnisim/omnisim.h>
#include <omnisim/team.h>

#define SCENARIO_MAX_EVENTS 4096
#define SCENARIO_MAX_STEPS 1e15 /* at most, any time of a scenario over sim.dt (exact in a double) */
#define SCENARIO_MAX_VALUE 1e6  /* at most, the magnitude of a [command] or [external] value */
#define SCENARIO_FRAME_VOLTAGE 2 /* [command] frame = voltage: terminal volts per wheel */

typedef struct {
    double t;                             /* s */
    double value[OMNI_MAX_WHEELS];        /* set-point, voltages, or (fx, fy, tau) */
    int line;                             /* where it was written, for messages */
} scenario_event;

typedef struct {
    char path[4096];       /* as given */
    char name[256];        /* base name without .ini: the output files' stem */

    omni_params params;    /* resolved model parameters */
    double duration;       /* s, [sim] duration (required) */

    int command_frame;     /* OMNI_FRAME_LOCAL, OMNI_FRAME_WHEELS or SCENARIO_FRAME_VOLTAGE */
    size_t command_count;  /* events in command[] */
    size_t external_count; /* events in external[] */

    double output_interval; /* s, CSV row period (a multiple of sim.dt) */
    int plots;              /* [output] plots: write NAME.png and NAME.gp */
    int field;              /* [output] field: write NAME-field.png */

    int can_node;           /* [can] node 0..15 */
    double can_period;      /* s, telemetry period */
    char can_bus[64];       /* bus name served over TCP */
    double can_timeout;     /* s, command watchdog; 0 = off */

    /* Last, and only [0, count) ever written or read, so that loading does
     * not clear half a megabyte (a sweep loads once per run). */
    scenario_event command[SCENARIO_MAX_EVENTS];  /* sorted by time */
    scenario_event external[SCENARIO_MAX_EVENTS]; /* sorted by time; value = fx, fy, tau */
} scenario;

/* Loads path, then applies each "section.key=value" of sets[] as if written in
 * the file. On error returns -1 with "FILE:LINE: message" (or "--set ...: message")
 * in err. The scenario is large: allocate it, do not put it on the stack. */
int scenario_load(scenario *sc, const char *path, const char *const *sets, size_t set_count,
                  char *err, size_t err_size);

/* scenario_load from the file's text, read before (path names it in messages): a process
 * that loads the same scenario many times with other --set values (fit) reads the file once. */
int scenario_load_text(scenario *sc, const char *path, const char *text, size_t size, const char *const *sets,
                       size_t set_count, char *err, size_t err_size);

/* A scenario file read once, for a process that loads it many times with
 * other --set strings (sweep's points): scenario_source_load(sc, src, sets,
 * n) does what scenario_load(sc, path, sets, n) does for the file as it was
 * when src was read, without reading and parsing it again. Read returns
 * NULL with the reason in err, as scenario_load gives it, if the file cannot
 * be read or parsed. */
typedef struct scenario_source scenario_source;
scenario_source *scenario_source_read(const char *path, char *err, size_t err_size);
int scenario_source_load(scenario *sc, const scenario_source *src, const char *const *sets, size_t set_count,
                         char *err, size_t err_size);
void scenario_source_free(scenario_source *src);

/* Fills in with what the schedule commands at time t (the latest command and
 * external force at or before t); in must have been set up by omni_inputs_init. */
void scenario_inputs_at(const scenario *sc, double t, omni_inputs *in);

/* The lines one robot follows: a scenario's [command] and [external], or in a
 * team a robot's own [robot.K.command], ... or the file's (team.h below). The
 * lists are not the schedule's: they point into a scenario or a team_scenario. */
typedef struct {
    int command_frame; /* as scenario.command_frame */
    int wheels;        /* the robot's wheel count: values of a wheels or voltage line */
    const scenario_event *command, *external, *dribble, *kick; /* sorted by time */
    size_t command_count, external_count, dribble_count, kick_count;
} scenario_schedule;

/* A scenario's own [command] and [external] as a schedule (no dribble, no kicks). */
void scenario_schedule_of(const scenario *sc, scenario_schedule *out);

/* scenario_inputs_at and scenario_next_event of a schedule (its command and
 * external lines; the dribble and kick lines are team_run's). */
void schedule_inputs_at(const scenario_schedule *sch, double t, omni_inputs *in);
double schedule_next_event(const scenario_schedule *sch, double t);

/* The number of a list's events at or before t (to a nanosecond, as every
 * schedule counts them): the latest is list[n - 1] when n > 0. */
size_t schedule_count_at(const scenario_event *list, size_t count, double t);

/* The time of the first command or external-force event after t (as
 * scenario_inputs_at counts them: to a nanosecond), or INFINITY: the inputs
 * at t' differ from those at t only if t' + 1e-9 >= that time, so a loop
 * needs to call scenario_inputs_at only then. */
double scenario_next_event(const scenario *sc, double t);

/* A run of a scenario sample by sample, as omnisim run and sweep drive it:
 * at each sample t = k dt the schedule's inputs, the controller tick and the
 * step to the next sample, with the signals at t. */
typedef struct {
    const scenario *sc;
    const omni_model *m;
    omni_state s;        /* after a sample: the state at the next sample */
    omni_inputs in;
    uint64_t k;          /* index of the sample last produced */
    uint64_t steps;      /* index of the last sample: duration / dt */
    double t;            /* s, time of the sample last produced */
    double dt;           /* s, scenario_step_seconds() */
    int last;            /* the sample last produced was the final one */
    uint64_t next;       /* index of the sample to produce */
    double next_event;   /* s, when the schedule next changes */
} scenario_run;

void scenario_run_start(scenario_run *r, const scenario *sc, const omni_model *m);

/* The simulation step in seconds as the scenario file gave it. The float and
 * fixed-point models hold dt rounded to their resolution (0.001 becomes
 * 0.00100000005 or 0.00099999993), and counting steps or printing times with
 * that would end a 3 s run at 2.99999979 s or a step late: the CLI counts and
 * prints with the decimal, which the rounded value recovers. */
double scenario_step_seconds(const omni_params *p);

/* The steps between two CSV rows: output.interval over the model's step, as
 * scenario_step_seconds() gives it. */
uint64_t scenario_output_every(const scenario *sc, const omni_model *m);

/* Produces the next sample into *out (the state at t is in it). Returns
 * OMNI_OK; OMNI_ERR_INPUT if the model rejects the schedule's inputs (then
 * out is not filled); OMNI_ERR_DIVERGED if the step from t failed (out holds
 * the sample at t, r->s the last good state). After the final sample
 * (r->last) no step is taken and r->s is the state at t. */
int scenario_run_sample(scenario_run *r, omni_outputs *out);

/* The first half of scenario_run_sample, for a caller that takes the step
 * itself (several runs in one omni_batch): the next sample's time and inputs
 * and the controller tick. Returns OMNI_OK, or OMNI_ERR_INPUT as
 * scenario_run_sample does. Then, as scenario_run_sample: after the final
 * sample (r->last) omni_observe, otherwise the step with its signals. */
int scenario_run_tick(scenario_run *r);

/* scenario_run_tick without the controller tick (the next sample's time and
 * inputs only), for a caller that ticks it with the step
 * (omni_batch_step_held). Inline: a sweep calls it for every lane at every
 * step, and the inputs change only at the schedule's events. */
void scenario_run_inputs(scenario_run *r);
static inline void scenario_run_schedule(scenario_run *r)
{
    r->k = r->next++;
    r->t = (double)r->k * r->dt;
    r->last = r->k >= r->steps;
    if (r->t + 1e-9 >= r->next_event) /* the schedule changes only at its events */
        scenario_run_inputs(r);
}

/* Writes every resolved parameter with its unit, one "section.key = value unit" a line. */
void scenario_print(const scenario *sc, FILE *stream);

/* ---- teams: several robots and a ball (docs/team.md) -----------------------
 *
 * A file with a [team] section is a team scenario: robot K (1-based) is the
 * file's robot ([robot], [wheel], [motor], ...) unless [robot.K] and
 * [robot.K.wheel.N] say otherwise, and follows the file's [command],
 * [external], [dribble] and [kick] unless it has a section [robot.K.command],
 * ... of its own (then those lines only, even none). */

/* A list of TIME = ... lines: a scenario's array (fixed: SCENARIO_MAX_EVENTS
 * long), or a team's, malloc'ed and grown as the lines come (to as many). */
typedef struct {
    scenario_event *event;
    size_t count, capacity;
    int fixed;
} scenario_list;

enum scenario_list_kind {
    SCHEDULE_COMMAND = 0,  /* [command]: TIME = V1 V2 ... in the frame */
    SCHEDULE_EXTERNAL = 1, /* [external]: TIME = FX FY TAU */
    SCHEDULE_DRIBBLE = 2,  /* [dribble]: TIME = on|off (value[0] 1 or 0) */
    SCHEDULE_KICK = 3,     /* [kick]: TIME = IMPULSE, N s > 0, TIME a whole multiple of sim.dt */
    SCHEDULE_KINDS = 4
};

typedef struct {
    /* The file: [sim], [output], [can], the file's robot with its [command] and
     * [external]. Without [team] this is the whole scenario, as scenario_load gives it. */
    scenario sc;
    int robots;              /* [team] robots; 0: the file has no [team] */
    omni_team_params team;   /* every robot's parameters, the ball, the field */
    scenario_schedule schedule[OMNI_TEAM_MAX_ROBOTS]; /* what robot k (0-based) follows */
    int own[OMNI_TEAM_MAX_ROBOTS][SCHEDULE_KINDS];    /* 1: robot k has a section of its own for the kind */
    /* The lists (malloc'ed): [0] the file's [dribble] and [kick] ([command] and
     * [external] are in sc), [k + 1] robot k's own sections. */
    scenario_list list[OMNI_TEAM_MAX_ROBOTS + 1][SCHEDULE_KINDS];
} team_scenario;

/* Loads path with its --set strings as scenario_load does: a file without
 * [team] into ts->sc exactly as scenario_load would (ts->robots = 0), a team
 * into all of *ts. scenario_load itself refuses a team (for the commands that
 * take one robot). Call team_scenario_free after every load, whatever it
 * returned. Large (ts->sc): allocate it. */
int team_scenario_load(team_scenario *ts, const char *path, const char *const *sets, size_t set_count, char *err,
                       size_t err_size);

/* Frees the lists of a loaded team scenario (ts itself is the caller's). */
void team_scenario_free(team_scenario *ts);

/* Writes a team's parameters for `omnisim check`: what scenario_print writes
 * of the file, then the team's sections, then each robot's keys where they
 * differ between robots or from the file's, and each robot's own lines. */
void team_scenario_print(const team_scenario *ts, FILE *stream);

/* A team run sample by sample, as scenario_run is for one robot: at each
 * sample t = k dt every robot's inputs from what it follows, its dribbler
 * from the latest [dribble] line, the kicks whose time is t, and the team's
 * step to the next sample with the signals at t. */
typedef struct {
    const team_scenario *ts;
    const omni_team_model *tm;
    omni_team_state s;     /* after a sample: the state at the next sample */
    omni_team_inputs in;
    uint64_t k, steps, next; /* as scenario_run's */
    double t, dt;
    int last;
    double next_event[OMNI_TEAM_MAX_ROBOTS]; /* s, when robot k's command or external lines next change */
    size_t kicks_done[OMNI_TEAM_MAX_ROBOTS]; /* robot k's kick lines fired so far */
    int culprit;           /* 0-based robot of the last error */
} team_run;

void team_run_start(team_run *r, const team_scenario *ts, const omni_team_model *tm);

/* Produces the next sample into *out (each robot's signals and the ball at
 * t). Returns OMNI_OK; OMNI_ERR_INPUT if robot r->culprit rejects its inputs
 * (out not filled); OMNI_ERR_DIVERGED if the step from t failed (out holds the
 * sample at t, r->s the last good state). After the final sample (r->last)
 * r->s is the state at t: its signals come from a step of a copy. */
int team_run_sample(team_run *r, omni_team_outputs *out);

#endif

/* SPDX-License-Identifier: MIT */
/* One `omnisim serve` run: a plant, a profile and a transport, driven by one
 * of three clocks in one ppoll() loop on one thread; or a team's robots, each
 * a plant with its own profile on a bus of its own (robot k on the
 * transport's bus k), stepped together by omni_team_step.
 *
 * At the start the profile's start (boot-up frames). Per model step: the
 * profile's before_step (watchdog, set-points), omni_control(),
 * omni_advance(), the profile's after_step (telemetry when due); a step that
 * fails ends the run after the profile's failed. Frames that arrive are
 * applied at once to the inputs, so the next controller tick uses them; in
 * lockstep a Sync frame runs the steps it asks for, and then (in every clock)
 * the profile's after_sync answers it. The profile's bus time (profile.h) is
 * the simulated time in lockstep, the wall clock since the start otherwise.
 * With --csv a step whose start is due for a row takes its signals from
 * omni_advance_observed(), as `omnisim run` does, and the end state gets its
 * row after the loop. With --http the same samples go to the live view's feed
 * (view/feed.h), which never makes the loop wait.
 *
 * A team: per model step every robot's profile's before_step, then one
 * omni_team_step for all (each robot's controller tick and step, the
 * dribblers, kicks, the ball and contacts), then every profile's after_step.
 * Between steps each plant holds its robot's state and inputs, as it would
 * alone (its profile reads and changes them there); the step takes them into
 * the team's state and inputs and gives the states back. A Sync on any bus
 * runs the team's steps in lockstep (one clock for all), and is answered by
 * that bus's profile. A team's --csv DIR writes the files `omnisim run -o
 * DIR` writes, each robot's rows and the ball's from the team step's outputs;
 * --http takes one robot: a team refuses it. */
#ifndef OMNISIM_CLI_SERVE_SESSION_H
#define OMNISIM_CLI_SERVE_SESSION_H

#include <poll.h>
#include <signal.h>
#include <stdint.h>

#include <omnisim/team.h>

#include "serve/candump_log.h"
#include "serve/plant.h"
#include "serve/profile.h"
#include "serve/record.h"
#include "serve/transport.h"
#include "view/feed.h"

enum { SERVE_CLOCK_REALTIME = 0, SERVE_CLOCK_FAST = 1, SERVE_CLOCK_LOCKSTEP = 2 };
extern const char *const serve_clock_names[3];

#define SERVE_LATE_BINS_US 20000 /* lateness histogram: 1 us bins up to 20 ms */

typedef struct serve_session serve_session;

/* A robot's end of the session: the context its profile emits through. */
typedef struct {
    serve_session *x;
    int k; /* 0-based: its plant, its profile, its bus */
} serve_robot;

/* The team behind the buses. */
typedef struct {
    omni_team_model m;
    omni_team_state s;   /* the ball and the kickers; the robots' states between steps are the plants' */
    omni_team_inputs in; /* the last step's */
    omni_team_outputs out;
    uint64_t kicks[OMNI_TEAM_MAX_ROBOTS][4]; /* per robot, steps by enum omni_kick_result */
    int culprit;         /* 0-based robot of a failed step */
} serve_team;

struct serve_session {
    int robots;                                  /* 1 alone; a team's count */
    serve_team *team;                            /* NULL: one robot, stepped as it always was */
    serve_plant plant[OMNI_TEAM_MAX_ROBOTS];     /* [0] alone */
    serve_profile profile[OMNI_TEAM_MAX_ROBOTS];
    serve_robot robot[OMNI_TEAM_MAX_ROBOTS];
    const char *bus_name[OMNI_TEAM_MAX_ROBOTS];  /* robot k's bus or interface, as --log names it */
    char bus_text[OMNI_TEAM_MAX_ROBOTS][64];     /* a team's names, split from a list or made */
    serve_transport transport;
    candump_log log;
    serve_record record; /* --csv */
    view_feed *feed;     /* --http: the live view's samples, or NULL */
    uint64_t feed_every; /* model steps between two samples (output.interval, as --csv's rows) */
    int clock;
    double speed;
    int64_t start_ns; /* CLOCK_MONOTONIC when the run started: bus time 0 outside lockstep */
    uint64_t end_step;
    int has_end;
    int failed;  /* omni_* error code that stopped the run, 0 if none */
    int done;    /* --duration reached */
    int lost;    /* the transport stopped working (transport ops lost) */
    struct pollfd *fds;
    sigset_t run_mask; /* the mask during ppoll: SIGINT/SIGTERM deliverable */
    volatile sig_atomic_t *stop_signal;

    /* realtime statistics */
    uint64_t ticks, overruns, resyncs;
    int rt_priority; /* enum serve_priority */
    int64_t late_max_ns;
    uint32_t late_hist[SERVE_LATE_BINS_US + 1]; /* the last bin for >= 20 ms */
};

enum serve_priority {
    SERVE_PRIORITY_NORMAL = 0,
    SERVE_PRIORITY_FIFO = 1,        /* SCHED_FIFO granted (realtime clock) */
    SERVE_PRIORITY_FIFO_DROPPED = 2 /* granted, then given up: the loop fell behind */
};

/* Runs the session's clock until the duration, a signal or a failure, then
 * gives clients a short while to take what is still queued; with --csv, then
 * writes the row of the state it stopped at (the caller commits the file). */
void serve_session_run(serve_session *x);

/* The p-quantile of the realtime tick lateness, us. */
double serve_session_late_percentile_us(const serve_session *x, double p);

#endif

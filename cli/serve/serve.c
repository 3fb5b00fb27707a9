/* SPDX-License-Identifier: MIT */
/*
 * `omnisim serve`: the simulation as a node on a CAN bus, over TCP (the
 * socketcand rawmode subset) or a SocketCAN interface, in soft real time,
 * as fast as possible, or in lockstep with Sync frames (docs/serve.md).
 * This file reads the options and puts the session together: the plant
 * (serve/plant.h), the profile (serve/profile.h), the transport
 * (serve/transport.h) and the clock (serve/session.c).
 */
#include "serve/serve.h"

#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <omnisim/canopen.h>
#include <omnisim/omnisim.h>

#include "scenario/scenario.h"
#include "serve/can_dbc.h"
#include "serve/can_eds.h"
#include "serve/session.h"
#include "util/clock.h"
#include "util/files.h"
#include "util/message.h"
#include "util/options.h"
#include "util/parse.h"
#include "util/status.h"
#include "view/http.h"
#include "view/json.h"

#if defined(__linux__)
#include <sched.h>
#include <sys/prctl.h>
#endif

#define MAX_SETS 256

static const char serve_usage[] =
    "usage: omnisim serve SCENARIO.ini (--tcp [HOST:]PORT | --can IFACE[,IFACE...])\n"
    "           [--profile omnisim|cia402] [--clock realtime|fast|lockstep] [--speed X]\n"
    "           [--node N] [--period S] [--timeout S] [--bus NAME[,NAME...]] [--duration S]\n"
    "           [--log FILE] [--csv FILE] [--set SECTION.KEY=VALUE]... [--max-clients N]\n"
    "           [--queue BYTES] [--open-timeout S] [--message-timeout S]\n"
    "           [--http [HOST:]PORT] [--max-viewers N]\n"
    "       omnisim serve --dbc [--node N]\n"
    "       omnisim serve --eds [--node N]\n"
    "Serves the simulated robot as a CAN node (docs/serve.md), or each wheel as a\n"
    "CiA 402 drive, node N + i - 1 for wheel i (--profile cia402, docs/cia402.md).\n"
    "A team scenario's robot K is on bus can{K-1} over TCP (--bus NAME,... names\n"
    "them) or on the K-th of --can IFACE,IFACE,..., each with that node and profile;\n"
    "a team's --csv DIR writes the files `omnisim run -o DIR` writes.\n"
    "Set-points come from CAN; runs until SIGINT/SIGTERM or --duration S of\n"
    "simulated time. --log FILE records the bus; --csv FILE the simulated truth as\n"
    "`omnisim run` writes its CSV, put in place when the server stops normally.\n"
    "--http serves the live view to a browser (docs/view.md): the field, the robot,\n"
    "its path and strip charts, at most --max-viewers N (default 8) at once.\n"
    "--dbc and --eds write the profiles' DBC and EDS files.\n";

typedef struct {
    const char *scenario_path, *tcp_spec, *iface, *log_path, *csv_path, *bus, *http_spec;
    const char *sets[MAX_SETS];
    size_t set_count;
    long node_id, max_clients, queue_bytes, max_viewers;
    double speed, period, timeout, duration, open_timeout, message_timeout;
    int clock, profile, want_dbc, want_eds;
} serve_options;

enum { PROFILE_OMNISIM = 0, PROFILE_CIA402 = 1 };
static const char *const profile_names[2] = {"omnisim", "cia402"};

enum {
    OPT_DBC = 1, OPT_EDS, OPT_PROFILE, OPT_TCP, OPT_CAN, OPT_CLOCK, OPT_SPEED, OPT_NODE, OPT_PERIOD, OPT_TIMEOUT,
    OPT_DURATION, OPT_BUS, OPT_LOG, OPT_SET, OPT_MAX_CLIENTS, OPT_QUEUE,
    OPT_OPEN_TIMEOUT, OPT_MESSAGE_TIMEOUT, OPT_CSV, OPT_HTTP, OPT_MAX_VIEWERS
};

static const cli_option serve_option_table[] = {
    {"--dbc", NULL, OPT_DBC, 0},
    {"--eds", NULL, OPT_EDS, 0},
    {"--profile", NULL, OPT_PROFILE, 1},
    {"--tcp", NULL, OPT_TCP, 1},
    {"--can", NULL, OPT_CAN, 1},
    {"--clock", NULL, OPT_CLOCK, 1},
    {"--speed", NULL, OPT_SPEED, 1},
    {"--node", NULL, OPT_NODE, 1},
    {"--period", NULL, OPT_PERIOD, 1},
    {"--timeout", NULL, OPT_TIMEOUT, 1},
    {"--duration", NULL, OPT_DURATION, 1},
    {"--bus", NULL, OPT_BUS, 1},
    {"--log", NULL, OPT_LOG, 1},
    {"--csv", NULL, OPT_CSV, 1},
    {"--set", NULL, OPT_SET, 1},
    {"--max-clients", NULL, OPT_MAX_CLIENTS, 1},
    {"--queue", NULL, OPT_QUEUE, 1},
    {"--open-timeout", NULL, OPT_OPEN_TIMEOUT, 1},
    {"--message-timeout", NULL, OPT_MESSAGE_TIMEOUT, 1},
    {"--http", NULL, OPT_HTTP, 1},
    {"--max-viewers", NULL, OPT_MAX_VIEWERS, 1},
    {NULL, NULL, 0, 0},
};

/* A time limit in seconds: 0 (none) to a day. */
static int parse_limit(const char *val, double *out)
{
    return parse_real(val, out) != 0 || !(*out >= 0.0 && *out <= 86400.0) ? -1 : 0;
}

/* The index of name in names[0..n), or -1. */
static int name_index(const char *name, const char *const *names, int n)
{
    for (int k = 0; k < n; k++)
        if (strcmp(name, names[k]) == 0)
            return k;
    return -1;
}

/* One option's value into o; 0, or -1 when it is out of its range. */
static int take_option(serve_options *o, int id, const char *val)
{
    switch (id) {
    case OPT_DBC: o->want_dbc = 1; return 0;
    case OPT_EDS: o->want_eds = 1; return 0;
    case OPT_PROFILE: return (o->profile = name_index(val, profile_names, 2)) < 0 ? -1 : 0;
    case OPT_TCP: o->tcp_spec = val; return 0;
    case OPT_CAN: o->iface = val; return 0;
    case OPT_LOG: o->log_path = val; return 0;
    case OPT_CSV: o->csv_path = val; return 0;
    case OPT_CLOCK: return (o->clock = name_index(val, serve_clock_names, 3)) < 0 ? -1 : 0;
    case OPT_SPEED: return parse_real(val, &o->speed) != 0 || !(o->speed > 0.0) || o->speed > 1e6 ? -1 : 0;
    case OPT_NODE: return parse_long(val, 0, (long)OMNI_CO_NODE_MAX, &o->node_id); /* per profile: node_range() */
    case OPT_PERIOD: return parse_real(val, &o->period) != 0 || !(o->period > 0.0) ? -1 : 0;
    case OPT_TIMEOUT: return parse_real(val, &o->timeout) != 0 || o->timeout < 0.0 ? -1 : 0;
    case OPT_DURATION: return parse_real(val, &o->duration) != 0 || !(o->duration > 0.0) ? -1 : 0;
    case OPT_BUS:
        o->bus = val;
        return *val == '\0' || strlen(val) >= 64 || strpbrk(val, " <>\t\r\n") != NULL ? -1 : 0;
    case OPT_MAX_CLIENTS: return parse_long(val, 1, 1024, &o->max_clients);
    case OPT_QUEUE: return parse_long(val, 1024, 64L << 20, &o->queue_bytes);
    case OPT_OPEN_TIMEOUT: return parse_limit(val, &o->open_timeout);
    case OPT_MESSAGE_TIMEOUT: return parse_limit(val, &o->message_timeout);
    case OPT_HTTP: o->http_spec = val; return 0;
    case OPT_MAX_VIEWERS: return parse_long(val, 1, 256, &o->max_viewers);
    default: return -1;
    }
}

/* Returns -1 when the options are good, else the exit status. */
static int parse_options(serve_options *o, int argc, char **argv)
{
    *o = (serve_options){.node_id = -1, .max_clients = 32, .queue_bytes = 65536, .max_viewers = VIEW_MAX_VIEWERS_DEFAULT,
                         .speed = 1.0,
                         .period = -1.0, .timeout = -1.0, .duration = -1.0,
                         .open_timeout = 10.0, .message_timeout = 5.0,
                         .clock = SERVE_CLOCK_REALTIME};
    option_reader r;
    option_reader_init(&r, argc, argv, "serve", serve_usage);
    const char *val;
    int id;
    while ((id = option_next(&r, serve_option_table, &val)) != OPTION_END) {
        if (id == OPTION_HELP)
            return EXIT_DONE;
        if (id == OPTION_ERROR)
            return EXIT_BAD_INPUT;
        if (id == OPTION_POSITIONAL) {
            if (o->scenario_path != NULL)
                return option_usage_error(&r, "serve: one scenario only (%s)", val);
            o->scenario_path = val;
        } else if (id == OPT_SET) {
            if (o->set_count == MAX_SETS)
                return option_usage_error(&r, "serve: more than %d --set options", MAX_SETS);
            o->sets[o->set_count++] = val;
        } else if (take_option(o, id, val) != 0) {
            return option_usage_error(&r, "serve: %s %s: bad value",
                                      option_name(serve_option_table, id), val);
        }
    }
    if (o->want_dbc && o->want_eds)
        return option_usage_error(&r, "serve: --dbc or --eds, not both");
    if (!o->want_dbc && !o->want_eds &&
        (o->scenario_path == NULL || (o->tcp_spec == NULL) == (o->iface == NULL)))
        return option_usage_error(&r, "serve: a scenario and exactly one of --tcp or --can are needed");
    /* --node as far as it is known without the scenario: the omnisim profile's
     * 0..15 (its DBC too), a CANopen node id 1..127 (its EDS too) */
    int omnisim = o->want_dbc || (!o->want_eds && o->profile == PROFILE_OMNISIM);
    long lo = omnisim ? 0 : 1, hi = omnisim ? (long)OMNI_CAN_NODE_MAX : (long)OMNI_CO_NODE_MAX;
    if (o->node_id >= 0 && (o->node_id < lo || o->node_id > hi))
        return option_usage_error(&r, "serve: --node %ld: bad value (%ld to %ld for the %s %s)",
                                  o->node_id, lo, hi, omnisim ? "omnisim" : "cia402",
                                  o->want_dbc ? "DBC" : o->want_eds ? "EDS" : "profile");
    return -1;
}

static volatile sig_atomic_t stop_signal = 0;

static void on_signal(int sig) { stop_signal = sig; }

/* SIGINT/SIGTERM are blocked except inside ppoll(), so none is lost between
 * the check of stop_signal and the wait; *run_mask is the mask for ppoll. */
static void catch_signals(sigset_t *blocked, sigset_t *run_mask)
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    signal(SIGPIPE, SIG_IGN);
    sigemptyset(blocked);
    sigaddset(blocked, SIGINT);
    sigaddset(blocked, SIGTERM);
    sigprocmask(SIG_BLOCK, blocked, run_mask);
    sigdelset(run_mask, SIGINT);
    sigdelset(run_mask, SIGTERM);
}

/* The realtime clock wakes within 1 ns, not 50 us, and takes a real-time
 * priority where the system grants one (root, or an rtprio limit): the loop
 * sleeps most of each tick, so it cannot starve others, and it is then woken
 * ahead of ordinary work. Without it, ordinary priority. */
static int realtime_scheduling(void)
{
#if defined(__linux__) && defined(PR_SET_TIMERSLACK)
    prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);
#endif
#if defined(__linux__)
    struct sched_param priority = {.sched_priority = 10};
    return sched_setscheduler(0, SCHED_FIFO, &priority) == 0;
#else
    return 0;
#endif
}

static void warn_no_controller(const serve_options *o)
{
    if (o->profile == PROFILE_OMNISIM)
        fprintf(stderr, "omnisim serve: warning: controller.type = none: CAN set-points have "
                        "no effect (terminal voltages stay 0)\n");
    else
        fprintf(stderr, "omnisim serve: warning: controller.type = none: the drives' velocity "
                        "modes (PV, CSV) have no effect\n");
}

/* A team: its model, its initial state, robot k's plant as it would be
 * alone (the team's model k, state and inputs). Returns 0 or the exit status. */
static int open_team(serve_session *x, const team_scenario *ts, const serve_options *o)
{
    if (o->http_spec != NULL)
        return fail(EXIT_BAD_INPUT, "serve: %s: a team of %d robots: --http takes one robot", o->scenario_path,
                    ts->robots);
    serve_team *team = calloc(1, sizeof *team);
    if (team == NULL)
        return fail(EXIT_BAD_INPUT, "serve: out of memory");
    x->team = team;
    omni_team_error e;
    if (omni_team_init(&team->m, &ts->team, &e) != OMNI_OK) /* team_scenario_load checked it */
        return fail(EXIT_BAD_INPUT, "serve: %s: robot %d: [%s] %s: %s", o->scenario_path, e.robot,
                    e.error.section != NULL ? e.error.section : "?", e.error.key != NULL ? e.error.key : "?",
                    e.error.message != NULL ? e.error.message : "bad parameter");
    omni_team_reset(&team->m, &team->s);
    omni_team_inputs_init(&team->m, &team->in);
    x->robots = ts->robots;
    int warned = 0;
    for (int k = 0; k < ts->robots; k++) {
        serve_plant *p = &x->plant[k];
        p->sc = &ts->sc;
        p->m = team->m.model[k];
        p->dt = scenario_step_seconds(&p->m.p);
        p->s = team->s.robot[k];
        p->in = team->in.robot[k];
        omni_inputs_init(&p->m, &p->ext);
        p->team_robot = k;
        p->schedule = &ts->schedule[k];
        snprintf(p->label, sizeof p->label, "robot%d ", k + 1);
        if (p->m.p.controller_type == OMNI_CONTROLLER_NONE && !warned) {
            warn_no_controller(o);
            warned = 1;
        }
    }
    return 0;
}

/* The scenario, the model and its initial state (a team's: open_team).
 * Returns 0 or the exit status. */
static int open_plant(serve_session *x, team_scenario *ts, const serve_options *o)
{
    char err[1024];
    if (team_scenario_load(ts, o->scenario_path, o->sets, o->set_count, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        return EXIT_BAD_INPUT;
    }
    if (ts->robots > 0)
        return open_team(x, ts, o);
    serve_plant *p = &x->plant[0];
    const scenario *sc = &ts->sc;
    omni_error e;
    if (omni_model_init(&p->m, &sc->params, &e) != OMNI_OK) {
        fprintf(stderr, "%s: [%s] %s: %s\n", o->scenario_path, e.section != NULL ? e.section : "?",
                e.key != NULL ? e.key : "?", e.message != NULL ? e.message : "bad parameter");
        return EXIT_BAD_INPUT;
    }
    p->sc = sc;
    p->dt = scenario_step_seconds(&p->m.p);
    p->team_robot = -1;
    omni_reset(&p->m, &p->s);
    omni_inputs_init(&p->m, &p->in);
    omni_inputs_init(&p->m, &p->ext);
    if (sc->params.controller_type == OMNI_CONTROLLER_NONE)
        warn_no_controller(o);
    return 0;
}

/* Splits a comma-separated list into x->bus_text. Returns the count, or -1
 * with a message when it has more than OMNI_TEAM_MAX_ROBOTS names or an
 * empty or too long one. */
static int split_names(serve_session *x, const char *option, const char *list)
{
    int n = 0;
    for (const char *p = list;; n++) {
        const char *end = strchr(p, ',');
        size_t len = end != NULL ? (size_t)(end - p) : strlen(p);
        if (n == OMNI_TEAM_MAX_ROBOTS || len == 0 || len >= sizeof x->bus_text[0])
            return fail(-1, "serve: %s %s: 1 to %d names of 1 to %d characters, comma-separated",
                        option, list, OMNI_TEAM_MAX_ROBOTS, (int)sizeof x->bus_text[0] - 1);
        memcpy(x->bus_text[n], p, len);
        x->bus_text[n][len] = '\0';
        if (end == NULL)
            return n + 1;
        p = end + 1;
    }
}

/* A team's buses: robot k's name in x->bus_name[k], from --can's list
 * (interfaces), --bus's (TCP) or can0, can1, ... ([can] bus names one
 * robot's bus: a team does not use it). Returns 0 or the exit status. */
static int team_buses(serve_session *x, const serve_options *o)
{
    const char *option = o->iface != NULL ? "--can" : "--bus", *list = o->iface != NULL ? o->iface : o->bus;
    int n = x->robots;
    if (list == NULL)
        for (int k = 0; k < n; k++)
            snprintf(x->bus_text[k], sizeof x->bus_text[k], "can%d", k);
    else if ((n = split_names(x, option, list)) < 0)
        return EXIT_BAD_INPUT;
    if (n != x->robots)
        return fail(EXIT_BAD_INPUT, "serve: %s %s: %d %s for a team of %d robots: one per robot, robot K's the K-th",
                    option, list, n, o->iface != NULL ? (n == 1 ? "interface" : "interfaces") : (n == 1 ? "bus" : "buses"),
                    x->robots);
    for (int k = 0; k < n; k++)
        x->bus_name[k] = x->bus_text[k];
    return 0;
}

/* The profile, the transport and the log around the plant. Returns 0 or the exit status. */
static int open_bus(serve_session *x, const serve_options *o)
{
    const scenario *sc = x->plant[0].sc;
    char err[1024];
    unsigned node = o->node_id >= 0 ? (unsigned)o->node_id : (unsigned)sc->can_node;
    double period = o->period > 0.0 ? o->period : sc->can_period;
    double timeout = o->timeout >= 0.0 ? o->timeout : sc->can_timeout;
    for (int k = 0; k < x->robots; k++) {
        int rc = o->profile == PROFILE_CIA402
                     ? serve_profile_cia402(&x->profile[k], &x->plant[k], node, period, timeout, err, sizeof err)
                     : serve_profile_omnisim(&x->profile[k], &x->plant[k], node, period, timeout, err, sizeof err);
        if (rc != 0)
            return fprintf(stderr, "omnisim serve: %s\n", err), EXIT_BAD_INPUT;
    }
    if (x->team != NULL) {
        int status = team_buses(x, o);
        if (status != 0)
            return status;
    } else if (o->iface != NULL && strchr(o->iface, ',') != NULL) {
        return fail(EXIT_BAD_INPUT, "serve: --can %s: a list of interfaces is for a team scenario; %s "
                    "has one robot", o->iface, o->scenario_path);
    } else {
        x->bus_name[0] = o->iface != NULL ? o->iface
                         : o->bus != NULL ? o->bus
                         : sc->can_bus[0] != '\0' ? sc->can_bus
                                                   : "can0";
    }
    tcp_limits lim = {(int)o->max_clients, (size_t)o->queue_bytes,
                      (int64_t)(o->open_timeout * 1e9), (int64_t)(o->message_timeout * 1e9)};
    int rc = o->tcp_spec != NULL
                 ? serve_transport_tcp(&x->transport, o->tcp_spec, x->bus_name, x->robots, &lim, err, sizeof err)
                 : serve_transport_socketcan(&x->transport, x->bus_name, x->robots, err, sizeof err);
    if (rc != 0)
        return fprintf(stderr, "omnisim serve: %s\n", err), EXIT_BAD_INPUT;
    x->fds = calloc(x->transport.ops->max_fds(x->transport.impl), sizeof *x->fds);
    if (x->fds == NULL)
        return fputs("omnisim serve: out of memory\n", stderr), EXIT_BAD_INPUT;
    if (o->log_path != NULL && candump_log_open(&x->log, o->log_path, x->bus_name[0], err, sizeof err) != 0)
        return fprintf(stderr, "omnisim serve: --log %s\n", err), EXIT_BAD_INPUT;
    return 0;
}

static void print_summary(const serve_session *x, int64_t wall_ns)
{
    const serve_plant *p = &x->plant[0];
    const char *why = x->failed ? "the simulation failed"
                      : x->lost ? "the interface is gone"
                      : x->done ? "duration reached"
                      : stop_signal == SIGTERM ? "SIGTERM"
                      : stop_signal == SIGINT  ? "SIGINT"
                                               : "stopped";
    fprintf(stderr, "omnisim serve: stopped (%s) at t=%.6f s (simulated) after %.3f s (wall)\n",
            why, (double)p->s.step * p->dt, (double)wall_ns / 1e9);
    for (int k = 0; k < x->robots; k++) {
        p = &x->plant[k];
        fprintf(stderr,
                "omnisim serve: %sfinal x=%.9g y=%.9g heading=%.9g vx=%.9g vy=%.9g omega=%.9g\n",
                p->label, omni_to_double(p->s.pose[0]), omni_to_double(p->s.pose[1]),
                omni_to_double(p->s.pose[2]), omni_to_double(p->s.vel[0]), omni_to_double(p->s.vel[1]),
                omni_to_double(p->s.vel[2]));
        x->profile[k].ops->print_stats(x->profile[k].impl, stderr);
        if (x->team != NULL) {
            const uint64_t *kicks = x->team->kicks[k];
            fprintf(stderr, "omnisim serve: %skicker kicked=%llu no_ball=%llu charging=%llu\n", p->label,
                    (unsigned long long)kicks[OMNI_KICK_BALL], (unsigned long long)kicks[OMNI_KICK_NO_BALL],
                    (unsigned long long)kicks[OMNI_KICK_CHARGING]);
        }
    }
    if (x->team != NULL && x->team->m.p.ball) {
        static const char *const phases[4] = {"resting", "sliding", "rolling", "held"};
        const omni_ball_state *b = &x->team->s.ball;
        fprintf(stderr, "omnisim serve: ball x=%.9g y=%.9g vx=%.9g vy=%.9g phase=%s holder=%d\n",
                omni_to_double(b->pos[0]), omni_to_double(b->pos[1]), omni_to_double(b->vel[0]),
                omni_to_double(b->vel[1]), b->phase >= 0 && b->phase < 4 ? phases[b->phase] : "?",
                b->holder + 1);
    }
    x->transport.ops->print_stats(x->transport.impl, stderr);
    if (x->clock == SERVE_CLOCK_REALTIME)
        fprintf(stderr,
                "omnisim serve: realtime speed=%g ticks=%llu overruns=%llu resyncs=%llu "
                "late_p50_us=%.0f late_p99_us=%.0f late_max_us=%.1f priority=%s\n",
                x->speed, (unsigned long long)x->ticks, (unsigned long long)x->overruns,
                (unsigned long long)x->resyncs, serve_session_late_percentile_us(x, 0.50),
                serve_session_late_percentile_us(x, 0.99), (double)x->late_max_ns / 1e3,
                x->rt_priority == SERVE_PRIORITY_FIFO           ? "fifo"
                : x->rt_priority == SERVE_PRIORITY_FIFO_DROPPED ? "fifo-dropped"
                                                                : "normal");
    if (x->log.opened)
        fprintf(stderr, "omnisim serve: log lines=%llu%s\n", (unsigned long long)x->log.lines,
                x->log.failed ? " (stopped by a failed write)" : "");
    if (x->failed && x->team != NULL)
        fprintf(stderr, "omnisim serve: the simulation failed: robot %d: %s\n", x->team->culprit + 1,
                x->failed == OMNI_ERR_DIVERGED ? "the state diverged" : "bad input");
    else if (x->failed)
        fprintf(stderr, "omnisim serve: the simulation failed: %s\n",
                x->failed == OMNI_ERR_DIVERGED ? "the state diverged" : "bad input");
}

/* --csv FILE (a team's --csv DIR): the temporary files, before the server
 * starts. Returns 0 or the exit status. */
static int open_record(serve_session *x, const serve_options *o)
{
    char err[CLI_PATH_MAX + 128];
    if (o->csv_path == NULL)
        return 0;
    int rc = x->team != NULL ? serve_record_open_team(&x->record, o->csv_path, x->plant[0].sc->name, x->plant,
                                                      x->robots, x->team->m.p.ball, err, sizeof err)
                             : serve_record_open(&x->record, o->csv_path, &x->plant[0], err, sizeof err);
    if (rc != 0)
        return fprintf(stderr, "omnisim serve: --csv %s\n", err), EXIT_SIM_FAILED;
    return 0;
}

/* --csv FILE at the end: in place if the session ended normally, else removed
 * (as `omnisim run` leaves no CSV when it fails). Returns the exit status. */
static int close_record(serve_session *x, int status)
{
    serve_record *r = &x->record;
    if (!r->open)
        return status;
    if (status != EXIT_DONE) {
        serve_record_discard(r);
        for (int k = 0; k < r->files; k++)
            fprintf(stderr, "omnisim serve: --csv %s: not written (the session failed)\n",
                    r->csv[k].final_path);
        return status;
    }
    if (serve_record_commit(r) != 0)
        return EXIT_SIM_FAILED;
    for (int k = 0; k < r->files; k++)
        fprintf(stderr, "omnisim serve: wrote %s (%llu rows)\n", r->csv[k].final_path,
                (unsigned long long)r->rows);
    return status;
}

/* --http: the live view's server, on threads made here, after SIGINT and SIGTERM are blocked
 * (so that they reach the loop's ppoll) and before the loop takes a real-time priority (so that
 * they do not inherit it). Returns the server, NULL without --http; *status is set on failure. */
static view_server *open_view(serve_session *x, const serve_options *o, view_feed *feed, char **info,
                              char **scenario_json, int *status)
{
    if (o->http_spec == NULL)
        return NULL;
    const scenario *sc = x->plant[0].sc;
    char err[1024];
    plot_geometry geometry;
    view_geometry_of(&geometry, &sc->params);
    *info = view_info_json("live", serve_clock_names[x->clock], sc->name, "", x->speed, &geometry, 1.0);
    *scenario_json = view_scenario_json(sc);
    if (*info == NULL || *scenario_json == NULL || view_feed_init(feed, x->plant[0].m.n) != 0) {
        *status = fail(EXIT_SIM_FAILED, "omnisim serve: --http: out of memory");
        return NULL;
    }
    /* a page that opens late gets the last 12 s of samples (its charts show 10) */
    const uint64_t every = scenario_output_every(sc, &x->plant[0].m);
    const uint64_t history = (uint64_t)(12.0 / ((double)every * x->plant[0].dt)) + 1;
    view_config cfg = {"--http", o->http_spec, (int)o->max_viewers, *info, *scenario_json, NULL, 0, feed, history};
    view_server *v = view_server_start(&cfg, err, sizeof err);
    if (v == NULL) {
        view_feed_destroy(feed);
        *status = fail(EXIT_BAD_INPUT, "serve: %s", err);
        return NULL;
    }
    x->feed = feed;
    x->feed_every = every;
    char where[160];
    view_server_address(v, where, sizeof where);
    fprintf(stderr, "omnisim serve: live view on http://%s/\n", where);
    return v;
}

static void close_view(serve_session *x, view_server *v)
{
    if (v == NULL)
        return;
    view_feed_end(x->feed); /* the streams send what is left and end */
    view_stats st;
    view_server_stop(v, &st);
    fprintf(stderr, "omnisim serve: http requests=%llu viewers=%llu refused=%llu samples_sent=%llu skipped=%llu\n",
            (unsigned long long)st.requests, (unsigned long long)st.viewers, (unsigned long long)st.refused,
            (unsigned long long)st.samples, (unsigned long long)st.skipped);
    view_feed_destroy(x->feed);
    x->feed = NULL;
}

/* Runs the opened session to its end; returns the exit status. */
static int serve_until_stopped(serve_session *x, const serve_options *o)
{
    sigset_t blocked;
    catch_signals(&blocked, &x->run_mask);
    int status = EXIT_DONE;
    char *info = NULL, *scenario_json = NULL;
    view_feed *feed = calloc(1, sizeof *feed);
    view_server *view = feed != NULL ? open_view(x, o, feed, &info, &scenario_json, &status)
                                     : (status = fail(EXIT_SIM_FAILED, "omnisim serve: out of memory"), NULL);
    if (status != EXIT_DONE) {
        free(info), free(scenario_json), free(feed);
        sigprocmask(SIG_UNBLOCK, &blocked, NULL);
        return status;
    }
    if (x->clock == SERVE_CLOCK_REALTIME)
        x->rt_priority = realtime_scheduling() ? SERVE_PRIORITY_FIFO : SERVE_PRIORITY_NORMAL;
    char where[256], who[128];
    x->transport.ops->describe(x->transport.impl, where, sizeof where);
    x->profile[0].ops->describe(x->profile[0].impl, who, sizeof who);
    if (x->team != NULL)
        fprintf(stderr, "omnisim serve: %s team of %d robots, each %s, clock %s\n", where, x->robots, who,
                serve_clock_names[x->clock]);
    else
        fprintf(stderr, "omnisim serve: %s %s clock %s\n", where, who, serve_clock_names[x->clock]);
    fflush(stderr);

    int64_t start = monotonic_ns();
    serve_session_run(x);
    int log_failed = candump_log_close(&x->log) != 0; /* its last lines written before they are counted */
    print_summary(x, monotonic_ns() - start);
    close_view(x, view);
    free(info), free(scenario_json), free(feed);
    status = x->failed || x->lost || log_failed ? EXIT_SIM_FAILED : EXIT_DONE;
    status = close_record(x, status);
    sigprocmask(SIG_UNBLOCK, &blocked, NULL);
    return status;
}

int cmd_serve(int argc, char **argv)
{
    serve_options o;
    int status = parse_options(&o, argc, argv);
    if (status >= 0)
        return status;
    if (o.want_dbc) {
        can_dbc_write(stdout, o.node_id < 0 ? 1u : (unsigned)o.node_id);
        return fflush(stdout) == 0 ? EXIT_DONE : EXIT_BAD_INPUT;
    }
    if (o.want_eds) {
        can_eds_write(stdout, o.node_id < 0 ? 0u : (unsigned)o.node_id);
        return fflush(stdout) == 0 ? EXIT_DONE : EXIT_BAD_INPUT;
    }
    serve_session *x = calloc(1, sizeof *x);
    team_scenario *ts = calloc(1, sizeof *ts);
    if (x == NULL || ts == NULL) {
        free(x);
        free(ts);
        fputs("omnisim serve: out of memory\n", stderr);
        return EXIT_BAD_INPUT;
    }
    x->robots = 1;
    x->clock = o.clock;
    x->speed = o.speed;
    x->stop_signal = &stop_signal;
    status = open_plant(x, ts, &o);
    if (status == 0 && o.duration > 0.0 && !(o.duration / x->plant[0].dt <= SCENARIO_MAX_STEPS))
        status = fail(EXIT_BAD_INPUT, "serve: --duration %g s over sim.dt = %g s is more than %g steps",
                      o.duration, x->plant[0].dt, SCENARIO_MAX_STEPS);
    if (status == 0 && o.duration > 0.0) {
        x->has_end = 1;
        x->end_step = (uint64_t)ceil(o.duration / x->plant[0].dt - 1e-9);
    }
    if (status == 0)
        status = open_record(x, &o);
    if (status == 0)
        status = open_bus(x, &o);
    if (status == 0)
        status = serve_until_stopped(x, &o);
    candump_log_close(&x->log);
    serve_record_discard(&x->record);
    serve_transport_close(&x->transport);
    for (int k = 0; k < x->robots; k++)
        serve_profile_close(&x->profile[k]);
    free(x->fds);
    free(x->team);
    free(x);
    team_scenario_free(ts);
    free(ts);
    return status;
}

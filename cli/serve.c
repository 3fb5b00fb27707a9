/*
 * `omnisim serve`: the simulation as a node on a CAN bus, over TCP (the
 * socketcand rawmode subset) or a SocketCAN interface, in soft real time,
 * as fast as possible, or in lockstep with Sync frames.
 *
 * One thread, one ppoll() loop. Per model step: the watchdog, omni_control(),
 * omni_advance(); at each can.period, omni_observe() and the telemetry burst.
 * Frames that arrive are applied at once to the inputs, so the next
 * controller tick uses them.
 */
#define _GNU_SOURCE /* ppoll */
#include <errno.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <omnisim/omnisim.h>
#include <omnisim/can.h>

#include "scenario.h"
#include "serve.h"
#include "serve_io.h"

#if defined(__linux__)
#include <sched.h>
#include <sys/prctl.h>
#endif

enum { CLOCK_REALTIME_SIM = 0, CLOCK_FAST = 1, CLOCK_LOCKSTEP = 2 };
static const char *const clock_names[] = {"realtime", "fast", "lockstep"};

#define MAX_SETS 256
#define HIST_US 20000            /* lateness histogram: 1 us bins up to 20 ms */
#define RESYNC_NS 200000000      /* realtime: more than 200 ms behind re-anchors the clock */
#define MIN_TICK_WALL_S 0.0005   /* realtime: a tick is at least 0.5 ms of wall time */
#define DRAIN_NS 200000000       /* at the end, up to 200 ms to send what is queued */

static volatile sig_atomic_t stop_signal = 0;

static void on_signal(int sig) { stop_signal = sig; }

typedef struct {
    scenario *sc;
    omni_model m;
    omni_state s;
    omni_inputs in;
    omni_inputs ext; /* scratch for the [external] schedule */
    omni_outputs out;
    omni_can_node node;
    int clock;
    double speed;
    tcp_server *tcp;
    socketcan *can;
    candump_log log;
    uint64_t end_step;
    int has_end;
    int failed;  /* omni_* error code that stopped the run, 0 if none */
    int done;    /* --duration reached */
    uint64_t frames_out;
    struct pollfd *fds;
    size_t nfds_max;
    sigset_t run_mask; /* the mask during ppoll: SIGINT/SIGTERM deliverable */

    /* realtime statistics */
    uint64_t ticks, overruns, resyncs;
    int rt_priority; /* SCHED_FIFO granted */
    double dt;       /* s, scenario_step_seconds() */
    int64_t late_max_ns;
    uint32_t *hist; /* HIST_US + 1 bins, the last for >= 20 ms */
} serve_ctx;

static uint64_t stamp_us(const serve_ctx *x)
{
    return (uint64_t)((double)x->s.step * x->dt * 1e6 + 0.5);
}

static void emit(serve_ctx *x, const omni_can_frame *f, int except)
{
    uint64_t us = stamp_us(x);
    x->frames_out++;
    candump_log_frame(&x->log, f, us);
    if (x->tcp != NULL)
        tcp_server_send(x->tcp, f, us, except);
    if (x->can != NULL)
        socketcan_send(x->can, f);
}

static void send_telemetry(serve_ctx *x, int msg)
{
    omni_can_frame f;
    omni_can_node_telemetry(&x->node, &x->m, &x->s, &x->out, msg, &f);
    emit(x, &f, -1);
}

static void telemetry_burst(serve_ctx *x)
{
    omni_observe(&x->m, &x->s, &x->in, &x->out);
    for (int msg = OMNI_CAN_TELEMETRY_FIRST; msg < OMNI_CAN_MSG_COUNT; msg++)
        send_telemetry(x, msg);
}

static void run_steps(serve_ctx *x, uint64_t n)
{
    for (uint64_t i = 0; i < n && x->failed == 0 && !x->done; i++) {
        if (x->has_end && x->s.step >= x->end_step) {
            x->done = 1;
            break;
        }
        if (x->sc->external_count > 0) {
            scenario_inputs_at(x->sc, (double)x->s.step * x->dt, &x->ext);
            x->in.force[0] = x->ext.force[0];
            x->in.force[1] = x->ext.force[1];
            x->in.torque = x->ext.torque;
        }
        omni_can_node_update(&x->node, &x->m, &x->s, &x->in);
        int rc = omni_control(&x->m, &x->s, &x->in);
        if (rc == OMNI_OK)
            rc = omni_advance(&x->m, &x->s, &x->in);
        if (rc != OMNI_OK) {
            x->failed = rc;
            break;
        }
        if (omni_can_node_due(&x->node, &x->s))
            telemetry_burst(x);
    }
    if (x->has_end && x->s.step >= x->end_step)
        x->done = 1;
}

static void on_frame(void *ctx, const omni_can_frame *f, int source)
{
    serve_ctx *x = ctx;
    candump_log_frame(&x->log, f, stamp_us(x));
    if (x->tcp != NULL)
        tcp_server_send(x->tcp, f, stamp_us(x), source); /* the other nodes on the bus */
    omni_can_rx rx;
    int kind = omni_can_node_receive(&x->node, &x->m, &x->s, &x->in, f, &rx);
    if (kind == OMNI_CAN_RX_REQUEST) {
        omni_observe(&x->m, &x->s, &x->in, &x->out);
        send_telemetry(x, rx.request);
    } else if (kind == OMNI_CAN_RX_SYNC && x->clock == CLOCK_LOCKSTEP) {
        run_steps(x, x->node.period_steps);
    }
}

/* Waits for I/O up to timeout_ns (< 0: no limit) and handles it. */
static void poll_io(serve_ctx *x, int64_t timeout_ns)
{
    int64_t now = serve_now_ns();
    size_t n = 0;
    if (x->tcp != NULL) {
        n = tcp_server_pollfds(x->tcp, x->fds, now);
        int64_t wake = tcp_server_next_wake(x->tcp);
        if (wake >= 0) {
            int64_t until = wake > now ? wake - now : 0;
            if (timeout_ns < 0 || until < timeout_ns)
                timeout_ns = until;
        }
    }
    if (x->can != NULL) {
        x->fds[n].fd = socketcan_fd(x->can);
        x->fds[n].events = POLLIN;
        x->fds[n].revents = 0;
        n++;
    }
    struct timespec ts, *tsp = NULL;
    if (timeout_ns >= 0) {
        ts.tv_sec = (time_t)(timeout_ns / 1000000000);
        ts.tv_nsec = (long)(timeout_ns % 1000000000);
        tsp = &ts;
    }
    int r = ppoll(x->fds, (nfds_t)n, tsp, &x->run_mask);
    if (r <= 0)
        return;
    now = serve_now_ns();
    if (x->tcp != NULL) {
        size_t nt = x->can != NULL ? n - 1 : n;
        tcp_server_handle(x->tcp, x->fds, nt, now, on_frame, x);
        tcp_server_flush(x->tcp, now);
    }
    if (x->can != NULL)
        socketcan_handle(x->can, x->fds[n - 1].revents, on_frame, x);
}

static void flush_io(serve_ctx *x)
{
    if (x->tcp != NULL)
        tcp_server_flush(x->tcp, serve_now_ns());
}

static int64_t wall_of_step(const serve_ctx *x, uint64_t step)
{
    return (int64_t)((double)step * x->dt / x->speed * 1e9);
}

static void record_lateness(serve_ctx *x, int64_t late)
{
    if (late < 0)
        late = 0;
    if (late > x->late_max_ns)
        x->late_max_ns = late;
    int64_t us = late / 1000;
    x->hist[us < HIST_US ? us : HIST_US]++;
    x->ticks++;
}

static double percentile_us(const serve_ctx *x, double p)
{
    if (x->ticks == 0)
        return 0.0;
    uint64_t want = (uint64_t)ceil(p * (double)x->ticks);
    uint64_t acc = 0;
    for (int i = 0; i <= HIST_US; i++) {
        acc += x->hist[i];
        if (acc >= want)
            return i < HIST_US ? (double)i : (double)x->late_max_ns / 1e3;
    }
    return (double)x->late_max_ns / 1e3;
}

static void loop_realtime(serve_ctx *x)
{
    double dt = x->dt;
    uint64_t batch = (uint64_t)floor(MIN_TICK_WALL_S * x->speed / dt);
    if (batch < 1)
        batch = 1;
    int64_t tick_ns = wall_of_step(x, batch);
    int64_t t0 = serve_now_ns() - wall_of_step(x, x->s.step);
    while (!stop_signal && x->failed == 0 && !x->done) {
        int64_t deadline = t0 + wall_of_step(x, x->s.step + batch);
        int64_t now = serve_now_ns();
        while (now < deadline && !stop_signal) {
            poll_io(x, deadline - now);
            now = serve_now_ns();
        }
        if (stop_signal)
            break;
        int64_t late = now - deadline;
        record_lateness(x, late);
        if (late > tick_ns)
            x->overruns++;
        if (late > RESYNC_NS) {
            x->resyncs++;
            t0 += late;
        }
        run_steps(x, batch);
        flush_io(x);
    }
}

static void loop_fast(serve_ctx *x)
{
    uint64_t batch = x->m.steps_per_tick > 0 ? (uint64_t)x->m.steps_per_tick : 1u;
    while (!stop_signal && x->failed == 0 && !x->done) {
        poll_io(x, 0);
        run_steps(x, batch);
        flush_io(x);
    }
}

static void loop_lockstep(serve_ctx *x)
{
    while (!stop_signal && x->failed == 0 && !x->done)
        poll_io(x, -1);
}

/* Gives clients a short while to take what is still queued for them. */
static void drain(serve_ctx *x)
{
    if (x->tcp == NULL)
        return;
    int64_t end = serve_now_ns() + DRAIN_NS;
    for (;;) {
        int64_t now = serve_now_ns();
        tcp_server_flush(x->tcp, now);
        if (!tcp_server_pending(x->tcp) || now >= end)
            break;
        size_t n = tcp_server_pollfds(x->tcp, x->fds, now);
        for (size_t i = 0; i < n; i++)
            x->fds[i].events &= (short)~POLLIN;
        int64_t left = end - now;
        struct timespec ts = {(time_t)(left / 1000000000), (long)(left % 1000000000)};
        if (ppoll(x->fds, (nfds_t)n, &ts, &x->run_mask) < 0 && errno != EINTR)
            break;
        tcp_server_handle(x->tcp, x->fds, n, serve_now_ns(), on_frame, x);
    }
}

static void usage(FILE *out)
{
    fputs("usage: omnisim serve SCENARIO.ini (--tcp [HOST:]PORT | --can IFACE)\n"
          "           [--clock realtime|fast|lockstep] [--speed X] [--node N] [--period S]\n"
          "           [--timeout S] [--bus NAME] [--duration S] [--log FILE]\n"
          "           [--set SECTION.KEY=VALUE]... [--max-clients N] [--queue BYTES]\n"
          "       omnisim serve --dbc [--node N]\n"
          "Serves the simulated robot as a CAN node (docs/serve.md). Set-points come from\n"
          "CAN; runs until SIGINT/SIGTERM or --duration S of simulated time.\n",
          out);
}

static int parse_double(const char *s, double *v)
{
    char *end = NULL;
    errno = 0;
    *v = strtod(s, &end);
    return end != s && *end == '\0' && errno == 0 && isfinite(*v) ? 0 : -1;
}

static int parse_long(const char *s, long lo, long hi, long *v)
{
    char *end = NULL;
    errno = 0;
    *v = strtol(s, &end, 10);
    return end != s && *end == '\0' && errno == 0 && *v >= lo && *v <= hi ? 0 : -1;
}

static void print_summary(serve_ctx *x, int64_t wall_ns)
{
    const char *why = x->failed ? "the simulation failed"
                      : x->done ? "duration reached"
                      : stop_signal == SIGTERM ? "SIGTERM"
                      : stop_signal == SIGINT  ? "SIGINT"
                                               : "stopped";
    fprintf(stderr, "omnisim serve: stopped (%s) at t=%.6f s (simulated) after %.3f s (wall)\n",
            why, (double)x->s.step * x->dt, (double)wall_ns / 1e9);
    fprintf(stderr,
            "omnisim serve: final x=%.9g y=%.9g heading=%.9g vx=%.9g vy=%.9g omega=%.9g\n",
            omni_to_double(x->s.pose[0]), omni_to_double(x->s.pose[1]), omni_to_double(x->s.pose[2]),
            omni_to_double(x->s.vel[0]), omni_to_double(x->s.vel[1]), omni_to_double(x->s.vel[2]));
    const omni_can_node *n = &x->node;
    fprintf(stderr,
            "omnisim serve: can frames_in=%lu commands=%lu drive_controls=%lu requests=%lu "
            "syncs=%lu foreign=%lu rx_errors=%lu unknown_id=%lu wrong_length=%lu extended=%lu "
            "bad_value=%lu watchdog_trips=%lu frames_out=%llu\n",
            (unsigned long)n->rx_frames, (unsigned long)n->commands,
            (unsigned long)n->drive_controls, (unsigned long)n->requests,
            (unsigned long)n->syncs, (unsigned long)n->foreign, (unsigned long)n->rx_errors,
            (unsigned long)n->err_unknown, (unsigned long)n->err_length,
            (unsigned long)n->err_extended, (unsigned long)n->err_value,
            (unsigned long)n->watchdog_trips, (unsigned long long)x->frames_out);
    if (x->tcp != NULL) {
        const tcp_stats *t = tcp_server_stats(x->tcp);
        fprintf(stderr,
                "omnisim serve: tcp accepted=%llu refused=%llu max_concurrent=%llu "
                "frames_in=%llu garbage_bytes=%llu overlong=%llu unknown_commands=%llu "
                "bad_frames=%llu not_open=%llu bad_bus=%llu closed_mid_message=%llu "
                "queued=%llu dropped=%llu\n",
                (unsigned long long)t->accepted, (unsigned long long)t->refused,
                (unsigned long long)t->max_concurrent, (unsigned long long)t->frames_in,
                (unsigned long long)t->garbage_bytes, (unsigned long long)t->overlong,
                (unsigned long long)t->unknown_commands, (unsigned long long)t->bad_frames,
                (unsigned long long)t->not_open, (unsigned long long)t->bad_bus,
                (unsigned long long)t->closed_mid_message,
                (unsigned long long)t->frames_queued, (unsigned long long)t->dropped);
    }
    if (x->can != NULL) {
        const socketcan_stats *c = socketcan_get_stats(x->can);
        fprintf(stderr,
                "omnisim serve: socketcan frames_in=%llu rtr_in=%llu frames_out=%llu "
                "dropped=%llu read_errors=%llu ignored=%llu\n",
                (unsigned long long)c->frames_in, (unsigned long long)c->rtr_in,
                (unsigned long long)c->frames_out, (unsigned long long)c->dropped,
                (unsigned long long)c->read_errors, (unsigned long long)c->ignored);
    }
    if (x->clock == CLOCK_REALTIME_SIM)
        fprintf(stderr,
                "omnisim serve: realtime speed=%g ticks=%llu overruns=%llu resyncs=%llu "
                "late_p50_us=%.0f late_p99_us=%.0f late_max_us=%.1f priority=%s\n",
                x->speed, (unsigned long long)x->ticks, (unsigned long long)x->overruns,
                (unsigned long long)x->resyncs, percentile_us(x, 0.50), percentile_us(x, 0.99),
                (double)x->late_max_ns / 1e3, x->rt_priority ? "fifo" : "normal");
    if (x->log.f != NULL)
        fprintf(stderr, "omnisim serve: log lines=%llu\n", (unsigned long long)x->log.lines);
    if (x->failed)
        fprintf(stderr, "omnisim serve: the simulation failed: %s\n",
                x->failed == OMNI_ERR_DIVERGED ? "the state diverged" : "bad input");
}

int cmd_serve(int argc, char **argv)
{
    const char *path = NULL, *tcp_spec = NULL, *iface = NULL, *log_path = NULL;
    const char *bus = NULL;
    const char *sets[MAX_SETS];
    size_t set_count = 0;
    long node_id = -1, max_clients = 32, queue_bytes = 65536;
    double speed = 1.0, period = -1.0, timeout = -1.0, duration = -1.0;
    int clock = CLOCK_REALTIME_SIM, want_dbc = 0;

    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *val = NULL;
        char name[32];
        if (strncmp(a, "--", 2) == 0) {
            const char *eq = strchr(a, '=');
            size_t len = eq != NULL ? (size_t)(eq - a) : strlen(a);
            if (len >= sizeof name) {
                fprintf(stderr, "omnisim serve: unknown option %s\n", a);
                return 2;
            }
            memcpy(name, a, len);
            name[len] = '\0';
            int flag = strcmp(name, "--dbc") == 0 || strcmp(name, "--help") == 0;
            if (!flag) {
                if (eq != NULL)
                    val = eq + 1;
                else if (i + 1 < argc)
                    val = argv[++i];
                else {
                    fprintf(stderr, "omnisim serve: %s needs a value\n", name);
                    return 2;
                }
            }
        } else {
            if (path != NULL) {
                fprintf(stderr, "omnisim serve: one scenario only (%s)\n", a);
                return 2;
            }
            path = a;
            continue;
        }
        int bad = 0;
        long lv = 0;
        if (strcmp(name, "--help") == 0) {
            usage(stdout);
            return 0;
        } else if (strcmp(name, "--dbc") == 0) {
            want_dbc = 1;
        } else if (strcmp(name, "--tcp") == 0) {
            tcp_spec = val;
        } else if (strcmp(name, "--can") == 0) {
            iface = val;
        } else if (strcmp(name, "--clock") == 0) {
            bad = 1;
            for (int c = 0; c < 3; c++)
                if (strcmp(val, clock_names[c]) == 0) {
                    clock = c;
                    bad = 0;
                }
        } else if (strcmp(name, "--speed") == 0) {
            bad = parse_double(val, &speed) != 0 || !(speed > 0.0) || speed > 1e6;
        } else if (strcmp(name, "--node") == 0) {
            bad = parse_long(val, 0, (long)OMNI_CAN_NODE_MAX, &node_id) != 0;
        } else if (strcmp(name, "--period") == 0) {
            bad = parse_double(val, &period) != 0 || !(period > 0.0);
        } else if (strcmp(name, "--timeout") == 0) {
            bad = parse_double(val, &timeout) != 0 || timeout < 0.0;
        } else if (strcmp(name, "--duration") == 0) {
            bad = parse_double(val, &duration) != 0 || !(duration > 0.0);
        } else if (strcmp(name, "--bus") == 0) {
            bus = val;
            bad = *val == '\0' || strlen(val) >= 64 || strpbrk(val, " <>\t\r\n") != NULL;
        } else if (strcmp(name, "--log") == 0) {
            log_path = val;
        } else if (strcmp(name, "--set") == 0) {
            if (set_count == MAX_SETS) {
                fprintf(stderr, "omnisim serve: too many --set\n");
                return 2;
            }
            sets[set_count++] = val;
        } else if (strcmp(name, "--max-clients") == 0) {
            bad = parse_long(val, 1, 1024, &lv) != 0;
            max_clients = lv;
        } else if (strcmp(name, "--queue") == 0) {
            bad = parse_long(val, 1024, 64L << 20, &lv) != 0;
            queue_bytes = lv;
        } else {
            fprintf(stderr, "omnisim serve: unknown option %s\n", name);
            usage(stderr);
            return 2;
        }
        if (bad) {
            fprintf(stderr, "omnisim serve: %s %s: bad value\n", name, val != NULL ? val : "");
            return 2;
        }
    }

    if (want_dbc) {
        can_dbc_write(stdout, node_id < 0 ? 1u : (unsigned)node_id);
        return fflush(stdout) == 0 ? 0 : 2;
    }
    if (path == NULL || (tcp_spec == NULL) == (iface == NULL)) {
        fputs("omnisim serve: a scenario and exactly one of --tcp or --can are needed\n", stderr);
        usage(stderr);
        return 2;
    }

    serve_ctx *x = calloc(1, sizeof *x);
    scenario *sc = calloc(1, sizeof *sc);
    uint32_t *hist = calloc(HIST_US + 1, sizeof *hist);
    if (x == NULL || sc == NULL || hist == NULL) {
        fputs("omnisim serve: out of memory\n", stderr);
        free(x);
        free(sc);
        free(hist);
        return 2;
    }
    x->sc = sc;
    x->hist = hist;
    int status = 2;
    char err[1024];
    if (scenario_load(sc, path, sets, set_count, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        goto out;
    }
    omni_error e;
    if (omni_model_init(&x->m, &sc->params, &e) != OMNI_OK) {
        fprintf(stderr, "%s: [%s] %s: %s\n", path, e.section != NULL ? e.section : "?",
                e.key != NULL ? e.key : "?", e.message != NULL ? e.message : "bad parameter");
        goto out;
    }
    x->dt = scenario_step_seconds(&x->m.p);
    omni_reset(&x->m, &x->s);
    omni_inputs_init(&x->m, &x->in);
    omni_inputs_init(&x->m, &x->ext);
    if (sc->params.controller_type == OMNI_CONTROLLER_NONE)
        fprintf(stderr, "omnisim serve: warning: controller.type = none: CAN set-points have "
                        "no effect (terminal voltages stay 0)\n");
    unsigned node = node_id >= 0 ? (unsigned)node_id : (unsigned)sc->can_node;
    double per = period > 0.0 ? period : sc->can_period;
    double tmo = timeout >= 0.0 ? timeout : sc->can_timeout;
    if (omni_can_node_init(&x->node, &x->m, node, omni_from_double(per), omni_from_double(tmo)) != OMNI_OK) {
        fprintf(stderr, "omnisim serve: bad [can] settings (node %u, period %g s, timeout %g s)\n",
                node, per, tmo);
        goto out;
    }
    x->clock = clock;
    x->speed = speed;
    if (duration > 0.0) {
        x->has_end = 1;
        x->end_step = (uint64_t)ceil(duration / x->dt - 1e-9);
    }
    const char *bus_name = bus != NULL ? bus : (sc->can_bus[0] != '\0' ? sc->can_bus : "can0");

    if (tcp_spec != NULL) {
        x->tcp = tcp_server_open(tcp_spec, bus_name, (int)max_clients, (size_t)queue_bytes, err,
                                 sizeof err);
        if (x->tcp == NULL) {
            fprintf(stderr, "omnisim serve: %s\n", err);
            goto out;
        }
        x->nfds_max = tcp_server_max_fds(x->tcp);
    } else {
        x->can = socketcan_open(iface, err, sizeof err);
        if (x->can == NULL) {
            fprintf(stderr, "omnisim serve: %s\n", err);
            goto out;
        }
        x->nfds_max = 1;
    }
    x->fds = calloc(x->nfds_max + 1, sizeof *x->fds);
    if (x->fds == NULL) {
        fputs("omnisim serve: out of memory\n", stderr);
        goto out;
    }
    if (log_path != NULL &&
        candump_log_open(&x->log, log_path, iface != NULL ? iface : bus_name, err, sizeof err) != 0) {
        fprintf(stderr, "omnisim serve: --log %s\n", err);
        goto out;
    }

    /* SIGINT/SIGTERM are blocked except inside ppoll(), so none is lost between
     * the check of stop_signal and the wait. */
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    signal(SIGPIPE, SIG_IGN);
    sigset_t block;
    sigemptyset(&block);
    sigaddset(&block, SIGINT);
    sigaddset(&block, SIGTERM);
    sigprocmask(SIG_BLOCK, &block, &x->run_mask);
    sigdelset(&x->run_mask, SIGINT);
    sigdelset(&x->run_mask, SIGTERM);
#if defined(__linux__) && defined(PR_SET_TIMERSLACK)
    if (clock == CLOCK_REALTIME_SIM)
        prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL); /* wake within 1 ns, not 50 us */
#endif
    /* A real-time priority where the system grants one (root, or an rtprio
     * limit): the loop sleeps most of each tick, so it cannot starve others,
     * and it is then woken ahead of ordinary work. Without it, ordinary priority. */
    if (clock == CLOCK_REALTIME_SIM) {
        struct sched_param priority = {.sched_priority = 10};
        x->rt_priority = sched_setscheduler(0, SCHED_FIFO, &priority) == 0;
    }

    if (x->tcp != NULL)
        fprintf(stderr, "omnisim serve: listening on tcp %s bus %s node %u clock %s\n",
                tcp_server_address(x->tcp), bus_name, node, clock_names[clock]);
    else
        fprintf(stderr, "omnisim serve: on SocketCAN %s node %u clock %s\n", iface, node,
                clock_names[clock]);
    fflush(stderr);

    int64_t start = serve_now_ns();
    if (clock == CLOCK_REALTIME_SIM)
        loop_realtime(x);
    else if (clock == CLOCK_FAST)
        loop_fast(x);
    else
        loop_lockstep(x);
    drain(x);
    print_summary(x, serve_now_ns() - start);
    status = x->failed ? 1 : 0;
    if (candump_log_close(&x->log) != 0) {
        fprintf(stderr, "omnisim serve: --log %s: write failed\n", log_path);
        status = status ? status : 1;
    }
    sigprocmask(SIG_UNBLOCK, &block, NULL);

out:
    candump_log_close(&x->log);
    tcp_server_close(x->tcp);
    socketcan_close(x->can);
    free(x->fds);
    free(x->hist);
    free(x);
    free(sc);
    return status;
}

/* SPDX-License-Identifier: MIT */
/* The clocks and the event loop of `omnisim serve` (session.h). */
#define _GNU_SOURCE /* ppoll */
#include "serve/session.h"

#include <errno.h>
#include <math.h>
#include <sched.h>
#include <stdio.h>
#include <time.h>

#include "util/clock.h"

const char *const serve_clock_names[3] = {"realtime", "fast", "lockstep"};

#define RESYNC_NS 200000000    /* realtime: more than 200 ms behind re-anchors the clock */
#define MIN_TICK_WALL_S 0.0005 /* realtime: a tick is at least 0.5 ms of wall time */
#define DRAIN_NS 200000000     /* at the end, up to 200 ms to send what is queued */
/* realtime: a resync under SCHED_FIFO after the first second (whose ticks
 * may be late: start-up), or a second in which most ticks overran, means
 * that the loop cannot keep up and would take every cycle of its CPU from
 * the other programs, the client under test among them: it gives the
 * priority up */
#define FIFO_WARM_UP_NS 1000000000
#define FIFO_WINDOW_NS 1000000000

static int stopped(const serve_session *x)
{
    return *x->stop_signal != 0;
}

static int running(serve_session *x)
{
    const serve_transport_ops *t = x->transport.ops;
    if (t->lost != NULL && t->lost(x->transport.impl))
        x->lost = 1;
    return !stopped(x) && x->failed == 0 && !x->done && !x->lost;
}

/* The bus time the profile's timers run on (profile.h): the simulated time
 * in lockstep, so that the same frames in give the same frames out; else the
 * wall clock since the session started. */
static uint64_t bus_now_us(const serve_session *x)
{
    if (x->clock == SERVE_CLOCK_LOCKSTEP)
        return serve_plant_stamp_us(&x->plant[0]);
    int64_t ns = monotonic_ns() - x->start_ns;
    return ns > 0 ? (uint64_t)ns / 1000u : 0u;
}

/* A sample for the live view. */
static void publish(serve_session *x, double t, const omni_outputs *out)
{
    view_sample sample;
    view_sample_of(&sample, t, out, x->plant[0].m.n);
    view_feed_publish(x->feed, &sample);
}

/* A profile's frames: to the log and its robot's bus. */
static void emit(void *ctx, const omni_can_frame *f)
{
    serve_robot *r = ctx;
    serve_session *x = r->x;
    uint64_t us = serve_plant_stamp_us(&x->plant[r->k]);
    candump_log_frame_on(&x->log, x->bus_name[r->k], f, us);
    x->transport.ops->send(x->transport.impl, r->k, f, us, -1);
}

/* What comes before a step from the state at time t: the [external] forces,
 * the profile's before_step, the controller tick. Returns an omni_* code. */
static int begin_step(serve_session *x, double t)
{
    serve_plant *p = &x->plant[0];
    if (p->sc->external_count > 0) {
        scenario_inputs_at(p->sc, t, &p->ext);
        p->in.force[0] = p->ext.force[0];
        p->in.force[1] = p->ext.force[1];
        p->in.torque = p->ext.torque;
    }
    x->profile[0].ops->before_step(x->profile[0].impl, p, bus_now_us(x));
    return omni_control(&p->m, &p->s, &p->in);
}

/* Every profile's failed: their last words go out before the session stops. */
static void tell_failed(serve_session *x)
{
    for (int k = 0; k < x->robots; k++) {
        const serve_profile_ops *ops = x->profile[k].ops;
        if (ops->failed != NULL)
            ops->failed(x->profile[k].impl, &x->plant[k], bus_now_us(x), emit, &x->robot[k]);
    }
}

/* One team step: the plants' states and inputs into the team's, the step,
 * the states back; each robot's dribbler and kick from its plant (a kick is
 * taken once). Returns an omni_* code. */
static int team_step(serve_session *x)
{
    serve_team *tm = x->team;
    for (int k = 0; k < x->robots; k++) {
        serve_plant *p = &x->plant[k];
        tm->s.robot[k] = p->s;
        tm->in.robot[k] = p->in;
        tm->in.dribble[k] = p->dribble;
        tm->in.kick[k] = p->kick;
        p->kick = OMNI_R(0);
    }
    int rc = omni_team_step(&tm->m, &tm->s, &tm->in, &tm->out, &tm->culprit);
    for (int k = 0; k < x->robots; k++) {
        serve_plant *p = &x->plant[k];
        p->s = tm->s.robot[k];
        p->team_flags = (tm->s.ball.holder == k ? OMNI_CAN_STATUS_HOLDING : 0u) |
                        (tm->s.kick_ready[k] > tm->s.step ? OMNI_CAN_STATUS_RECHARGING : 0u);
        if (rc != OMNI_ERR_INPUT && tm->out.kick[k] < 4)
            tm->kicks[k][tm->out.kick[k]]++;
    }
    return rc;
}

/* Robot k's [external] forces at t (its own lines, or the file's). */
static void team_external(serve_plant *p, double t)
{
    const scenario_schedule *sch = p->schedule;
    if (sch == NULL || sch->external_count == 0)
        return;
    schedule_inputs_at(sch, t, &p->ext);
    p->in.force[0] = p->ext.force[0];
    p->in.force[1] = p->ext.force[1];
    p->in.torque = p->ext.torque;
}

static void run_team_steps(serve_session *x, uint64_t n)
{
    for (uint64_t i = 0; i < n && x->failed == 0 && !x->done; i++) {
        if (x->has_end && x->plant[0].s.step >= x->end_step) {
            x->done = 1;
            break;
        }
        const double t = (double)x->plant[0].s.step * x->plant[0].dt;
        for (int k = 0; k < x->robots; k++) {
            team_external(&x->plant[k], t);
            x->profile[k].ops->before_step(x->profile[k].impl, &x->plant[k], bus_now_us(x));
        }
        const uint64_t step = x->plant[0].s.step;
        int rc = team_step(x);
        if (rc == OMNI_OK && serve_record_due(&x->record, step))
            serve_record_team_row(&x->record, t, &x->team->out);
        if (rc != OMNI_OK) {
            x->failed = rc;
            tell_failed(x);
            break;
        }
        for (int k = 0; k < x->robots; k++)
            x->profile[k].ops->after_step(x->profile[k].impl, &x->plant[k], bus_now_us(x), emit,
                                          &x->robot[k]);
    }
    if (x->has_end && x->plant[0].s.step >= x->end_step)
        x->done = 1;
}

static void run_steps(serve_session *x, uint64_t n)
{
    if (x->team != NULL) {
        run_team_steps(x, n);
        return;
    }
    serve_plant *p = &x->plant[0];
    for (uint64_t i = 0; i < n && x->failed == 0 && !x->done; i++) {
        if (x->has_end && p->s.step >= x->end_step) {
            x->done = 1;
            break;
        }
        const double t = (double)p->s.step * p->dt;
        int rc = begin_step(x, t);
        const int to_feed = x->feed != NULL && p->s.step % x->feed_every == 0;
        if (rc == OMNI_OK && (serve_record_due(&x->record, p->s.step) || to_feed)) {
            omni_outputs out;
            const uint64_t step = p->s.step;
            rc = omni_advance_observed(&p->m, &p->s, &p->in, &out);
            if (serve_record_due(&x->record, step))
                serve_record_row(&x->record, t, &out);
            if (to_feed)
                publish(x, t, &out);
        } else if (rc == OMNI_OK) {
            rc = omni_advance(&p->m, &p->s, &p->in);
        }
        if (rc != OMNI_OK) {
            x->failed = rc;
            tell_failed(x);
            break;
        }
        x->profile[0].ops->after_step(x->profile[0].impl, p, bus_now_us(x), emit, &x->robot[0]);
    }
    if (x->has_end && p->s.step >= x->end_step)
        x->done = 1;
}

/* A frame from bus k: logged, relayed to the bus's other peers, given to
 * robot k's profile. A Sync: in lockstep the steps it asks for (the whole
 * team's), then (in every clock) the profile's answer to it. */
static void on_frame(void *ctx, const omni_can_frame *f, int bus, int source)
{
    serve_session *x = ctx;
    if (bus < 0 || bus >= x->robots)
        return;
    const int k = bus;
    uint64_t us = serve_plant_stamp_us(&x->plant[k]);
    candump_log_frame_on(&x->log, x->bus_name[k], f, us);
    if (x->transport.ops->relay != NULL)
        x->transport.ops->relay(x->transport.impl, bus, f, us, source);
    const serve_profile_ops *ops = x->profile[k].ops;
    uint64_t steps = ops->receive(x->profile[k].impl, &x->plant[k], f, bus_now_us(x), emit, &x->robot[k]);
    if (steps == 0)
        return;
    if (x->clock == SERVE_CLOCK_LOCKSTEP) {
        run_steps(x, steps);
        if (x->feed != NULL) /* idle until the next Sync: the live view gets what it has */
            view_feed_flush(x->feed);
    }
    if (ops->after_sync != NULL && x->failed == 0)
        ops->after_sync(x->profile[k].impl, &x->plant[k], bus_now_us(x), emit, &x->robot[k]);
}

static struct timespec timespec_of(int64_t ns)
{
    struct timespec ts = {(time_t)(ns / 1000000000), (long)(ns % 1000000000)};
    return ts;
}

/* Waits for I/O up to timeout_ns (< 0: no limit) and handles it. */
static void poll_io(serve_session *x, int64_t timeout_ns)
{
    const serve_transport_ops *t = x->transport.ops;
    int64_t now = monotonic_ns(), wake = -1;
    size_t n = t->pollfds(x->transport.impl, x->fds, now, &wake);
    if (wake >= 0) {
        int64_t until = wake > now ? wake - now : 0;
        if (timeout_ns < 0 || until < timeout_ns)
            timeout_ns = until;
    }
    struct timespec ts = timespec_of(timeout_ns >= 0 ? timeout_ns : 0);
    if (ppoll(x->fds, (nfds_t)n, timeout_ns >= 0 ? &ts : NULL, &x->run_mask) <= 0)
        return;
    t->handle(x->transport.impl, x->fds, n, monotonic_ns(), on_frame, x);
}

static void flush_io(serve_session *x)
{
    if (x->transport.ops->flush != NULL)
        x->transport.ops->flush(x->transport.impl, monotonic_ns());
}

static int64_t wall_of_step(const serve_session *x, uint64_t step)
{
    return (int64_t)((double)step * x->plant[0].dt / x->speed * 1e9);
}

static void record_lateness(serve_session *x, int64_t late)
{
    if (late < 0)
        late = 0;
    if (late > x->late_max_ns)
        x->late_max_ns = late;
    int64_t us = late / 1000;
    x->late_hist[us < SERVE_LATE_BINS_US ? us : SERVE_LATE_BINS_US]++;
    x->ticks++;
}

double serve_session_late_percentile_us(const serve_session *x, double p)
{
    if (x->ticks == 0)
        return 0.0;
    uint64_t want = (uint64_t)ceil(p * (double)x->ticks);
    uint64_t acc = 0;
    for (int i = 0; i <= SERVE_LATE_BINS_US; i++) {
        acc += x->late_hist[i];
        if (acc >= want)
            return i < SERVE_LATE_BINS_US ? (double)i : (double)x->late_max_ns / 1e3;
    }
    return (double)x->late_max_ns / 1e3;
}

static void give_up_fifo(serve_session *x, int64_t late)
{
#if defined(__linux__)
    struct sched_param normal = {.sched_priority = 0};
    if (sched_setscheduler(0, SCHED_OTHER, &normal) != 0)
        return;
#endif
    x->rt_priority = SERVE_PRIORITY_FIFO_DROPPED;
    fprintf(stderr,
            "omnisim serve: realtime: %.1f ms behind the clock at t=%.3f s (simulated): the "
            "real-time priority (SCHED_FIFO) is given up, not to starve this machine's other "
            "programs\n",
            (double)late / 1e6, (double)x->plant[0].s.step * x->plant[0].dt);
}

/* Absolute deadlines on CLOCK_MONOTONIC; a batch of steps per tick of at
 * least MIN_TICK_WALL_S; far behind, the clock is re-anchored. */
static void loop_realtime(serve_session *x)
{
    uint64_t batch = (uint64_t)floor(MIN_TICK_WALL_S * x->speed / x->plant[0].dt);
    if (batch < 1)
        batch = 1;
    int64_t tick_ns = wall_of_step(x, batch);
    int64_t start = monotonic_ns(), window_start = start;
    uint64_t window_ticks = 0, window_overruns = 0;
    int64_t t0 = start - wall_of_step(x, x->plant[0].s.step);
    while (running(x)) {
        int64_t deadline = t0 + wall_of_step(x, x->plant[0].s.step + batch);
        int64_t now = monotonic_ns();
        if (now >= deadline)
            poll_io(x, 0); /* late, the bus is still read: once per tick */
        while (now < deadline && !stopped(x)) {
            poll_io(x, deadline - now);
            now = monotonic_ns();
        }
        if (stopped(x))
            break;
        int64_t late = now - deadline;
        record_lateness(x, late);
        if (late > tick_ns) {
            x->overruns++;
            window_overruns++;
        }
        window_ticks++;
        if (now - window_start >= FIFO_WINDOW_NS) {
            /* most ticks of a second late: behind for good */
            if (x->rt_priority == SERVE_PRIORITY_FIFO && now - start > FIFO_WARM_UP_NS &&
                2 * window_overruns > window_ticks)
                give_up_fifo(x, late);
            window_start = now;
            window_ticks = window_overruns = 0;
        }
        if (late > RESYNC_NS) {
            if (x->rt_priority == SERVE_PRIORITY_FIFO && now - start > FIFO_WARM_UP_NS)
                give_up_fifo(x, late);
            x->resyncs++;
            t0 += late;
        }
        run_steps(x, batch);
        flush_io(x);
    }
}

static void loop_fast(serve_session *x)
{
    const omni_model *m = &x->plant[0].m;
    uint64_t batch = m->steps_per_tick > 0 ? (uint64_t)m->steps_per_tick : 1u;
    while (running(x)) {
        poll_io(x, 0);
        run_steps(x, batch);
        flush_io(x);
    }
}

static void loop_lockstep(serve_session *x)
{
    while (running(x))
        poll_io(x, -1);
}

/* Gives clients a short while to take what is still queued for them. */
static void drain(serve_session *x)
{
    const serve_transport_ops *t = x->transport.ops;
    if (t->pending == NULL)
        return;
    int64_t end = monotonic_ns() + DRAIN_NS;
    for (;;) {
        int64_t now = monotonic_ns();
        t->flush(x->transport.impl, now);
        if (!t->pending(x->transport.impl) || now >= end)
            break;
        int64_t wake;
        size_t n = t->pollfds(x->transport.impl, x->fds, now, &wake);
        for (size_t i = 0; i < n; i++)
            x->fds[i].events &= (short)~POLLIN;
        struct timespec ts = timespec_of(end - now);
        if (ppoll(x->fds, (nfds_t)n, &ts, &x->run_mask) < 0 && errno != EINTR)
            break;
        t->handle(x->transport.impl, x->fds, n, monotonic_ns(), on_frame, x);
    }
}

/* A team's rows of the state it stopped at, as `omnisim run` writes its
 * last: the signals of a step from it, taken on a copy. */
static void record_last_team_rows(serve_session *x)
{
    serve_team *tm = x->team;
    const double t = (double)x->plant[0].s.step * x->plant[0].dt;
    omni_team_state scratch = tm->s;
    for (int k = 0; k < x->robots; k++) {
        serve_plant *p = &x->plant[k];
        team_external(p, t);
        x->profile[k].ops->before_step(x->profile[k].impl, p, bus_now_us(x));
        scratch.robot[k] = p->s;
        tm->in.robot[k] = p->in;
        tm->in.dribble[k] = p->dribble;
        tm->in.kick[k] = OMNI_R(0);
    }
    int rc = omni_team_step(&tm->m, &scratch, &tm->in, &tm->out, &tm->culprit);
    if (rc == OMNI_ERR_INPUT) {
        x->failed = rc;
        return;
    }
    serve_record_team_row(&x->record, t, &tm->out);
}

/* The row of the state the session stopped at, as `omnisim run` writes its
 * last: the controller tick at that time, then the signals. */
static void record_last_row(serve_session *x)
{
    if (x->team != NULL) {
        record_last_team_rows(x);
        return;
    }
    serve_plant *p = &x->plant[0];
    const double t = (double)p->s.step * p->dt;
    int rc = begin_step(x, t);
    if (rc != OMNI_OK) {
        x->failed = rc;
        return;
    }
    omni_outputs out;
    omni_observe(&p->m, &p->s, &p->in, &out);
    serve_record_row(&x->record, t, &out);
    if (x->feed != NULL)
        publish(x, t, &out);
}

void serve_session_run(serve_session *x)
{
    x->start_ns = monotonic_ns();
    for (int k = 0; k < x->robots; k++)
        x->robot[k] = (serve_robot){x, k};
    for (int k = 0; k < x->robots; k++)
        if (x->profile[k].ops->start != NULL) {
            x->profile[k].ops->start(x->profile[k].impl, &x->plant[k], bus_now_us(x), emit, &x->robot[k]);
            flush_io(x);
        }
    if (x->clock == SERVE_CLOCK_REALTIME)
        loop_realtime(x);
    else if (x->clock == SERVE_CLOCK_FAST)
        loop_fast(x);
    else
        loop_lockstep(x);
    drain(x);
    if ((x->record.open || x->feed != NULL) && x->failed == 0)
        record_last_row(x);
}

/* SPDX-License-Identifier: MIT */
/* The CAN profiles of `omnisim serve`: what the simulated node says and
 * understands on the bus. A profile takes frames in, sends frames out, and
 * is ticked around every model step; the transport and the clock are not its
 * business. Two: omnisim's own (omnisim.dbc, lib/can.c) and CiA 402 drives,
 * one CANopen node per wheel (omnisim.eds, lib/canopen.c).
 *
 * Every hook that needs a time gets now_us, the bus time in microseconds, on
 * the clock the session chooses: the wall clock (CLOCK_MONOTONIC since serve
 * started) in the realtime and fast clocks, the simulated time of the state
 * (serve_plant_stamp_us) in lockstep, so that a lockstep run is a function of
 * the frames in alone. A profile keeps its timers (heartbeats, timeouts,
 * event timers) on it; the stamps of the frames it emits are the session's.
 *
 * The order: start once; then, as they come, receive for each frame and
 * before_step / model step / after_step for each step; after a frame that
 * asks for steps (a Sync), after_sync: in lockstep once those steps have run,
 * in the other clocks at once. When a step fails (the state diverged),
 * failed, and the session then stops. */
#ifndef OMNISIM_CLI_SERVE_PROFILE_H
#define OMNISIM_CLI_SERVE_PROFILE_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include <omnisim/can.h>

#include "serve/plant.h"

/* Puts a frame of the node's on the bus. */
typedef void (*serve_emit_fn)(void *ctx, const omni_can_frame *f);

typedef struct {
    const char *name; /* as --profile names it */
    /* When serving starts, before the first frame or step (boot-up frames).
     * May be NULL. */
    void (*start)(void *impl, serve_plant *p, uint64_t now_us, serve_emit_fn emit, void *ctx);
    /* A frame from the bus: may change the plant's inputs and emit replies.
     * Returns the number of model steps a synchronisation frame asks for (the
     * lockstep clock runs them), 0 for any other frame. */
    uint64_t (*receive)(void *impl, serve_plant *p, const omni_can_frame *f, uint64_t now_us,
                        serve_emit_fn emit, void *ctx);
    /* Before each model step (command watchdogs, set-points in effect). */
    void (*before_step)(void *impl, serve_plant *p, uint64_t now_us);
    /* After each model step: the periodic frames that are due. */
    void (*after_step)(void *impl, serve_plant *p, uint64_t now_us, serve_emit_fn emit, void *ctx);
    /* After a synchronisation frame and, in lockstep, the steps it asked
     * for: what answers it (synchronous PDOs). May be NULL. */
    void (*after_sync)(void *impl, serve_plant *p, uint64_t now_us, serve_emit_fn emit, void *ctx);
    /* A model step failed (the state diverged); the session stops after it
     * and still sends what was emitted. May be NULL. */
    void (*failed)(void *impl, serve_plant *p, uint64_t now_us, serve_emit_fn emit, void *ctx);
    /* The counters, "omnisim serve: can key=value ..." lines. */
    void (*print_stats)(const void *impl, FILE *out);
    /* The profile and its node numbers for the start-up line
     * ("profile omnisim node 1"). */
    void (*describe)(const void *impl, char *buf, size_t size);
    void (*close)(void *impl);
} serve_profile_ops;

typedef struct {
    const serve_profile_ops *ops;
    void *impl;
} serve_profile;

/* omnisim's own profile (omnisim.dbc) for node, telemetry every period s,
 * commands held for timeout s. Returns 0, or -1 with a message in err. */
int serve_profile_omnisim(serve_profile *pr, const serve_plant *p, unsigned node, double period,
                          double timeout, char *err, size_t err_size);

/* CiA 402 drives (docs/cia402.md): wheel i of the plant is the CANopen node
 * first_node + i - 1 (all of them 1..127); a Sync asks for period s of steps;
 * no Sync for timeout s in a cyclic synchronous mode faults a drive (0: no
 * watchdog). Sets the plant's inputs to the wheel frame. Returns 0, or -1
 * with a message in err. */
int serve_profile_cia402(serve_profile *pr, serve_plant *p, unsigned first_node, double period,
                         double timeout, char *err, size_t err_size);

static inline void serve_profile_close(serve_profile *pr)
{
    if (pr->ops != NULL)
        pr->ops->close(pr->impl);
    pr->ops = NULL;
    pr->impl = NULL;
}

#endif

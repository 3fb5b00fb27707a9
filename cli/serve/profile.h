/* SPDX-License-Identifier: MIT */
/* The CAN profiles of `omnisim serve`: what the simulated node says and
 * understands on the bus. A profile takes frames in, sends frames out, and
 * is ticked around every model step; the transport and the clock are not its
 * business. Today: omnisim's own profile (omnisim.dbc, lib/can.c). */
#ifndef OMNISIM_CLI_SERVE_PROFILE_H
#define OMNISIM_CLI_SERVE_PROFILE_H

#include <stdint.h>
#include <stdio.h>

#include <omnisim/can.h>

#include "serve/plant.h"

/* Puts a frame of the node's on the bus. */
typedef void (*serve_emit_fn)(void *ctx, const omni_can_frame *f);

typedef struct {
    const char *name; /* as --profile names it */
    /* A frame from the bus: may change the plant's inputs and emit replies.
     * Returns the number of model steps a synchronisation frame asks for (the
     * lockstep clock runs them), 0 for any other frame. */
    uint64_t (*receive)(void *impl, serve_plant *p, const omni_can_frame *f, serve_emit_fn emit,
                        void *ctx);
    /* Before each model step (command watchdogs, set-points in effect). */
    void (*before_step)(void *impl, serve_plant *p);
    /* After each model step: the periodic frames that are due. */
    void (*after_step)(void *impl, serve_plant *p, serve_emit_fn emit, void *ctx);
    /* The counters, "omnisim serve: can key=value ..." lines. */
    void (*print_stats)(const void *impl, FILE *out);
    /* The node number, for the start-up line. */
    unsigned (*node)(const void *impl);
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

static inline void serve_profile_close(serve_profile *pr)
{
    if (pr->ops != NULL)
        pr->ops->close(pr->impl);
    pr->ops = NULL;
    pr->impl = NULL;
}

#endif

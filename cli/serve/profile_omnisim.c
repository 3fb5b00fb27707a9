/* SPDX-License-Identifier: MIT */
/* omnisim's own CAN profile (omnisim.dbc): the node of lib/can.c behind the
 * serve profile interface. Commands change the set-points at once; Sync asks
 * for one can.period of steps; telemetry goes out every can.period. A team's
 * robot also takes DribblerCmd and KickCmd, and its Status flags say whether
 * it holds the ball and whether its kicker recharges. */
#include <stdlib.h>

#include "serve/profile.h"
#include "util/message.h"

typedef struct {
    omni_can_node node;
    uint64_t frames_out;
    uint64_t dribbler_cmds, kick_cmds; /* a team's robot's */
    uint64_t team_only;                /* those sent to a robot served alone: no effect */
    int team;                          /* the plant is a team's robot */
    char label[24];                    /* the plant's */
} omnisim_profile;

static void send_telemetry(omnisim_profile *op, serve_plant *p, int msg, serve_emit_fn emit,
                           void *ctx)
{
    omni_can_frame f;
    omni_outputs flagged;
    const omni_outputs *out = &p->out;
    if (msg == OMNI_CAN_STATUS && p->team_flags != 0) {
        flagged = p->out;
        flagged.flags |= p->team_flags;
        out = &flagged;
    }
    omni_can_node_telemetry(&op->node, &p->m, &p->s, out, msg, &f);
    op->frames_out++;
    emit(ctx, &f);
}

/* The node counts model steps, not bus time: now_us is not needed. */
static uint64_t omnisim_receive(void *impl, serve_plant *p, const omni_can_frame *f,
                                uint64_t now_us, serve_emit_fn emit, void *ctx)
{
    (void)now_us;
    omnisim_profile *op = impl;
    omni_can_rx rx;
    int kind = omni_can_node_receive(&op->node, &p->m, &p->s, &p->in, f, &rx);
    if (kind == OMNI_CAN_RX_REQUEST) {
        omni_observe(&p->m, &p->s, &p->in, &p->out);
        send_telemetry(op, p, rx.request, emit, ctx);
    } else if ((kind == OMNI_CAN_RX_DRIBBLER || kind == OMNI_CAN_RX_KICK) && p->team_robot < 0) {
        op->team_only++;
    } else if (kind == OMNI_CAN_RX_DRIBBLER) {
        p->dribble = (unsigned char)rx.command;
        op->dribbler_cmds++;
    } else if (kind == OMNI_CAN_RX_KICK) {
        p->kick = rx.value[0];
        op->kick_cmds++;
    }
    return kind == OMNI_CAN_RX_SYNC ? (uint64_t)op->node.period_steps : 0u;
}

static void omnisim_before_step(void *impl, serve_plant *p, uint64_t now_us)
{
    (void)now_us;
    omnisim_profile *op = impl;
    omni_can_node_update(&op->node, &p->m, &p->s, &p->in);
}

static void omnisim_after_step(void *impl, serve_plant *p, uint64_t now_us, serve_emit_fn emit,
                               void *ctx)
{
    (void)now_us;
    omnisim_profile *op = impl;
    if (!omni_can_node_due(&op->node, &p->s))
        return;
    omni_observe(&p->m, &p->s, &p->in, &p->out);
    for (int msg = OMNI_CAN_TELEMETRY_FIRST; msg < OMNI_CAN_TELEMETRY_FIRST + OMNI_CAN_TELEMETRY_COUNT; msg++)
        send_telemetry(op, p, msg, emit, ctx);
}

static void omnisim_print_stats(const void *impl, FILE *out)
{
    const omnisim_profile *op = impl;
    const omni_can_node *n = &op->node;
    fprintf(out,
            "omnisim serve: %scan frames_in=%lu commands=%lu drive_controls=%lu requests=%lu "
            "syncs=%lu foreign=%lu rx_errors=%lu unknown_id=%lu wrong_length=%lu extended=%lu "
            "bad_value=%lu watchdog_trips=%lu frames_out=%llu",
            op->label, (unsigned long)n->rx_frames, (unsigned long)n->commands,
            (unsigned long)n->drive_controls, (unsigned long)n->requests,
            (unsigned long)n->syncs, (unsigned long)n->foreign, (unsigned long)n->rx_errors,
            (unsigned long)n->err_unknown, (unsigned long)n->err_length,
            (unsigned long)n->err_extended, (unsigned long)n->err_value,
            (unsigned long)n->watchdog_trips, (unsigned long long)op->frames_out);
    if (op->team)
        fprintf(out, " dribbler_cmds=%llu kick_cmds=%llu", (unsigned long long)op->dribbler_cmds,
                (unsigned long long)op->kick_cmds);
    else if (op->team_only > 0) /* only then: the line of a robot alone is what it always was */
        fprintf(out, " team_only=%llu", (unsigned long long)op->team_only);
    fputc('\n', out);
}

static void omnisim_describe(const void *impl, char *buf, size_t size)
{
    snprintf(buf, size, "profile omnisim node %u", ((const omnisim_profile *)impl)->node.node);
}

static void omnisim_close(void *impl) { free(impl); }

static const serve_profile_ops omnisim_ops = {
    .name = "omnisim",
    .start = NULL,
    .receive = omnisim_receive,
    .before_step = omnisim_before_step,
    .after_step = omnisim_after_step,
    .after_sync = NULL, /* its telemetry follows the steps (after_step) */
    .failed = NULL,
    .print_stats = omnisim_print_stats,
    .describe = omnisim_describe,
    .close = omnisim_close,
};

int serve_profile_omnisim(serve_profile *pr, const serve_plant *p, unsigned node, double period,
                          double timeout, char *err, size_t err_size)
{
    pr->ops = NULL;
    omnisim_profile *op = calloc(1, sizeof *op);
    if (op == NULL) {
        set_error(err, err_size, "out of memory");
        return -1;
    }
    if (omni_can_node_init(&op->node, &p->m, node, omni_from_double(period),
                           omni_from_double(timeout)) != OMNI_OK) {
        set_error(err, err_size, "bad [can] settings (node %u, period %g s, timeout %g s)", node,
                  period, timeout);
        free(op);
        return -1;
    }
    op->team = p->team_robot >= 0;
    snprintf(op->label, sizeof op->label, "%s", p->label);
    pr->ops = &omnisim_ops;
    pr->impl = op;
    return 0;
}

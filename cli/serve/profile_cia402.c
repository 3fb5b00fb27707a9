/* SPDX-License-Identifier: MIT */
/* CiA 402 drives (docs/cia402.md): one omni_co_drive of lib/canopen.c per
 * wheel behind the serve profile interface, called in the library's order
 * (include/omnisim/canopen.h): per step the drives' inputs, the model step,
 * the drives' observations and ticks; every frame from the bus to every
 * drive; after a SYNC (in lockstep, after its can.period of steps) the
 * synchronous TPDOs. The drives hear the bus, not each other. */
#include <math.h>
#include <stdlib.h>

#include <omnisim/canopen.h>

#include "serve/profile.h"
#include "util/message.h"

typedef struct {
    int count;               /* drives, one per wheel */
    unsigned first_node;     /* wheel i (0-based) is node first_node + i */
    uint64_t period_steps;   /* what a SYNC asks for */
    omni_co_drive drive[OMNI_MAX_WHEELS];
    /* frames from the bus: all, for no drive, malformed for some drive */
    uint64_t frames_in, foreign, rx_errors;
    uint64_t frames_out;
    char label[24];          /* the plant's */
} cia402_profile;

/* Calls one drive's hook with an empty tx, then puts what it sent on the bus. */
#define DRIVE_SEND(cp, emit, ctx, call)                                                            \
    do {                                                                                           \
        omni_co_tx tx_;                                                                            \
        tx_.count = 0;                                                                             \
        call;                                                                                      \
        send_all(cp, &tx_, emit, ctx);                                                             \
    } while (0)

static void send_all(cia402_profile *cp, const omni_co_tx *tx, serve_emit_fn emit, void *ctx)
{
    for (int i = 0; i < tx->count && i < OMNI_CO_TX_MAX; i++) {
        cp->frames_out++;
        emit(ctx, &tx->frame[i]);
    }
}

static void cia402_start(void *impl, serve_plant *p, uint64_t now_us, serve_emit_fn emit, void *ctx)
{
    cia402_profile *cp = impl;
    (void)p;
    for (int i = 0; i < cp->count; i++)
        DRIVE_SEND(cp, emit, ctx, omni_co_drive_boot(&cp->drive[i], now_us, &tx_));
}

/* A SYNC for the clock: a data frame of 0 or 1 byte on a drive's SYNC COB-ID
 * (0x1005). Simulated time runs on the bus's SYNCs whatever the drives' NMT
 * states (a STOPPED drive ignores them, the plant does not). */
static int is_sync(const cia402_profile *cp, const omni_can_frame *f)
{
    if ((f->flags & (OMNI_CAN_FLAG_EXT | OMNI_CAN_FLAG_RTR)) != 0 || f->dlc > 1)
        return 0;
    for (int i = 0; i < cp->count; i++)
        if ((f->id & 0x7FFu) == (cp->drive[i].cob_sync & 0x7FFu))
            return 1;
    return 0;
}

static uint64_t cia402_receive(void *impl, serve_plant *p, const omni_can_frame *f, uint64_t now_us,
                               serve_emit_fn emit, void *ctx)
{
    cia402_profile *cp = impl;
    (void)p;
    int claimed = 0, error = 0, sync = is_sync(cp, f); /* (before a write to 0x1005 moves it) */
    for (int i = 0; i < cp->count; i++) {
        int kind = OMNI_CO_RX_NONE;
        DRIVE_SEND(cp, emit, ctx, kind = omni_co_drive_receive(&cp->drive[i], f, now_us, &tx_));
        claimed |= kind != OMNI_CO_RX_NONE;
        error |= kind == OMNI_CO_RX_ERROR;
    }
    cp->frames_in++;
    cp->foreign += !claimed;
    cp->rx_errors += error != 0;
    return sync ? cp->period_steps : 0u;
}

static void cia402_before_step(void *impl, serve_plant *p, uint64_t now_us)
{
    cia402_profile *cp = impl;
    (void)now_us;
    p->in.frame = OMNI_FRAME_WHEELS;
    for (int i = 0; i < cp->count; i++)
        omni_co_drive_inputs(&cp->drive[i], &p->in);
    /* a team's robot: the first drive's 0x2100 is its dribbler, a kick
     * written to its 0x2101 fires at this step once (0x2101 reads 0 after) */
    omni_co_drive *first = &cp->drive[0];
    if (p->team_robot >= 0) {
        p->dribble = first->dribbler_on;
        if (first->kick_impulse > 0) {
            p->kick = omni_from_double((double)first->kick_impulse * 1e-3);
            first->kick_impulse = 0;
        }
    }
}

static void cia402_after_step(void *impl, serve_plant *p, uint64_t now_us, serve_emit_fn emit,
                              void *ctx)
{
    cia402_profile *cp = impl;
    omni_observe(&p->m, &p->s, &p->in, &p->out);
    for (int i = 0; i < cp->count; i++) {
        omni_co_drive_observe(&cp->drive[i], &p->s, &p->out);
        DRIVE_SEND(cp, emit, ctx, omni_co_drive_tick(&cp->drive[i], now_us, &tx_));
    }
}

static void cia402_after_sync(void *impl, serve_plant *p, uint64_t now_us, serve_emit_fn emit,
                              void *ctx)
{
    cia402_profile *cp = impl;
    (void)p;
    (void)now_us;
    for (int i = 0; i < cp->count; i++)
        DRIVE_SEND(cp, emit, ctx, omni_co_drive_sync_tpdos(&cp->drive[i], &tx_));
}

static void cia402_failed(void *impl, serve_plant *p, uint64_t now_us, serve_emit_fn emit, void *ctx)
{
    cia402_profile *cp = impl;
    (void)p;
    (void)now_us;
    for (int i = 0; i < cp->count; i++)
        DRIVE_SEND(cp, emit, ctx,
                   omni_co_drive_fault(&cp->drive[i], (uint16_t)OMNI_CO_EMCY_SOFTWARE, &tx_));
}

static const char *nmt_name(int nmt)
{
    switch (nmt) {
    case OMNI_CO_NMT_INITIALISING: return "INITIALISING";
    case OMNI_CO_NMT_STOPPED: return "STOPPED";
    case OMNI_CO_NMT_OPERATIONAL: return "OPERATIONAL";
    case OMNI_CO_NMT_PRE_OPERATIONAL: return "PRE-OPERATIONAL";
    default: return "?";
    }
}

static void cia402_print_stats(const void *impl, FILE *out)
{
    const cia402_profile *cp = impl;
    unsigned long nmt = 0, sdo = 0, aborts = 0, rpdos = 0, syncs = 0, hb = 0, length = 0,
                  value = 0, emcys = 0, faults = 0;
    for (int i = 0; i < cp->count; i++) {
        const omni_co_drive *d = &cp->drive[i];
        nmt += d->nmt_commands;
        sdo += d->sdo_requests;
        aborts += d->sdo_aborts;
        rpdos += d->rpdos;
        syncs += d->syncs;
        hb += d->heartbeats_in;
        length += d->err_length;
        value += d->err_value;
        emcys += d->emcys;
        faults += d->faults;
    }
    /* the bus's counts, then the drives' summed (an NMT to all counts once per drive) */
    fprintf(out,
            "omnisim serve: %scan frames_in=%llu foreign=%llu rx_errors=%llu nmt_commands=%lu "
            "sdo_requests=%lu sdo_aborts=%lu rpdos=%lu syncs=%lu heartbeats_in=%lu "
            "wrong_length=%lu bad_value=%lu emcys=%lu faults=%lu frames_out=%llu\n",
            cp->label, (unsigned long long)cp->frames_in, (unsigned long long)cp->foreign,
            (unsigned long long)cp->rx_errors, nmt, sdo, aborts, rpdos, syncs, hb, length, value,
            emcys, faults, (unsigned long long)cp->frames_out);
    for (int i = 0; i < cp->count; i++) {
        const omni_co_drive *d = &cp->drive[i];
        fprintf(out,
                "omnisim serve: %snode %u wheel=%d nmt=%s state=\"%s\" statusword=0x%04X mode=%d "
                "nmt_commands=%lu sdo_requests=%lu sdo_aborts=%lu rpdos=%lu syncs=%lu "
                "heartbeats_in=%lu wrong_length=%lu bad_value=%lu emcys=%lu faults=%lu "
                "frames_out=%lu\n",
                cp->label, (unsigned)d->node_id, d->wheel + 1, nmt_name(d->nmt), omni_co_state_name(d->state),
                (unsigned)d->statusword, (int)d->mode_display, (unsigned long)d->nmt_commands,
                (unsigned long)d->sdo_requests, (unsigned long)d->sdo_aborts,
                (unsigned long)d->rpdos, (unsigned long)d->syncs, (unsigned long)d->heartbeats_in,
                (unsigned long)d->err_length, (unsigned long)d->err_value,
                (unsigned long)d->emcys, (unsigned long)d->faults, (unsigned long)d->tx_frames);
    }
}

static void cia402_describe(const void *impl, char *buf, size_t size)
{
    const cia402_profile *cp = impl;
    snprintf(buf, size, "profile cia402 nodes %u-%u", cp->first_node,
             cp->first_node + (unsigned)cp->count - 1u);
}

static void cia402_close(void *impl) { free(impl); }

static const serve_profile_ops cia402_ops = {
    .name = "cia402",
    .start = cia402_start,
    .receive = cia402_receive,
    .before_step = cia402_before_step,
    .after_step = cia402_after_step,
    .after_sync = cia402_after_sync,
    .failed = cia402_failed,
    .print_stats = cia402_print_stats,
    .describe = cia402_describe,
    .close = cia402_close,
};

int serve_profile_cia402(serve_profile *pr, serve_plant *p, unsigned first_node, double period,
                         double timeout, char *err, size_t err_size)
{
    pr->ops = NULL;
    int n = p->m.p.wheel_count;
    if (first_node < 1u || first_node + (unsigned)n - 1u > OMNI_CO_NODE_MAX) {
        set_error(err, err_size,
                  "--profile cia402: node %u: the %d wheels' nodes %u to %u must lie in 1 to %u "
                  "(--node or can.node)",
                  first_node, n, first_node, first_node + (unsigned)n - 1u, OMNI_CO_NODE_MAX);
        return -1;
    }
    double steps = floor(period / p->dt + 0.5);
    if (!(period > 0.0) || !(steps <= 1e15) || !(timeout >= 0.0) || !(timeout * 1e6 <= 1e18)) {
        set_error(err, err_size, "bad [can] settings (period %g s, timeout %g s)", period, timeout);
        return -1;
    }
    cia402_profile *cp = calloc(1, sizeof *cp);
    if (cp == NULL) {
        set_error(err, err_size, "out of memory");
        return -1;
    }
    cp->count = n;
    cp->first_node = first_node;
    snprintf(cp->label, sizeof cp->label, "%s", p->label);
    cp->period_steps = steps < 1.0 ? 1u : (uint64_t)steps;
    for (int i = 0; i < n; i++) {
        omni_co_config cfg = {first_node + (unsigned)i, i, (uint64_t)(timeout * 1e6 + 0.5)};
        if (omni_co_drive_init(&cp->drive[i], &p->m, &cfg) != OMNI_OK) {
            set_error(err, err_size, "--profile cia402: the drive of wheel %d (node %u) refused "
                                     "the model's settings", i + 1, cfg.node_id);
            free(cp);
            return -1;
        }
    }
    p->in.frame = OMNI_FRAME_WHEELS;
    for (int i = 0; i < OMNI_MAX_WHEELS; i++)
        p->in.setpoint[i] = OMNI_R(0);
    pr->ops = &cia402_ops;
    pr->impl = cp;
    return 0;
}

/* SPDX-License-Identifier: MIT */
/* The CANopen drive (lib/canopen.c): the object table, NMT, the SDO server,
 * PDOs, SYNC, heartbeat, EMCY and the CiA 402 state machine, frame by frame,
 * and the drive on the model (velocity and torque modes). */
#include <stdio.h>
#include <string.h>

#include <omnisim/omnisim.h>
#include <omnisim/canopen.h>

#include "suites.h"
#include "test_util.h"

#define NODE 5u

typedef struct {
    omni_model m;
    omni_state s;
    omni_inputs in;
    omni_outputs out;
    omni_co_drive d;
    omni_co_tx tx;
    uint64_t now_us;
} bench;

static void bench_init(bench *b, int wheel)
{
    omni_params p;
    omni_default_params(&p, 3);
    omni_error e;
    ck_assert_int_eq(omni_model_init(&b->m, &p, &e), OMNI_OK);
    omni_reset(&b->m, &b->s);
    omni_inputs_init(&b->m, &b->in);
    b->in.frame = OMNI_FRAME_WHEELS;
    memset(&b->out, 0, sizeof b->out);
    omni_co_config cfg = {NODE, wheel, 0};
    ck_assert_int_eq(omni_co_drive_init(&b->d, &b->m, &cfg), OMNI_OK);
    b->now_us = 0;
    b->tx.count = 0;
    omni_co_drive_boot(&b->d, 0, &b->tx);
}

static omni_can_frame frame(uint32_t id, int dlc, const uint8_t *data)
{
    omni_can_frame f;
    memset(&f, 0, sizeof f);
    f.id = id;
    f.dlc = (uint8_t)dlc;
    if (dlc > 0)
        memcpy(f.data, data, (size_t)dlc);
    return f;
}

/* Gives the drive a frame; returns the kind, the replies in b->tx. */
static int send_frame(bench *b, uint32_t id, int dlc, const uint8_t *data)
{
    omni_can_frame f = frame(id, dlc, data);
    b->tx.count = 0;
    return omni_co_drive_receive(&b->d, &f, b->now_us, &b->tx);
}

/* The reply to an SDO request, checked to be one frame on 0x580 + id. */
static const uint8_t *sdo(bench *b, const uint8_t request[8])
{
    ck_assert_int_eq(send_frame(b, 0x600 + NODE, 8, request), OMNI_CO_RX_SDO);
    ck_assert_int_eq(b->tx.count, 1);
    ck_assert_uint_eq(b->tx.frame[0].id, 0x580 + NODE);
    ck_assert_int_eq(b->tx.frame[0].dlc, 8);
    return b->tx.frame[0].data;
}

static uint32_t le32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

/* An expedited upload; returns the value, or fails on an abort. */
static uint32_t upload(bench *b, uint16_t index, uint8_t sub)
{
    uint8_t r[8] = {0x40, (uint8_t)index, (uint8_t)(index >> 8), sub, 0, 0, 0, 0};
    const uint8_t *a = sdo(b, r);
    ck_assert_msg((a[0] & 0xF3) == 0x43, "0x%04X:%u: answer 0x%02X, abort 0x%08X", index, sub,
                  a[0], le32(a + 4));
    int n = 4 - ((a[0] >> 2) & 3);
    uint32_t v = 0;
    for (int i = n - 1; i >= 0; i--)
        v = v << 8 | a[4 + i];
    return v;
}

/* An expedited download of n bytes; returns 0 or the abort code. */
static uint32_t download(bench *b, uint16_t index, uint8_t sub, uint32_t value, int n)
{
    uint8_t r[8] = {(uint8_t)(0x23 | (4 - n) << 2), (uint8_t)index, (uint8_t)(index >> 8), sub,
                    (uint8_t)value, (uint8_t)(value >> 8), (uint8_t)(value >> 16),
                    (uint8_t)(value >> 24)};
    const uint8_t *a = sdo(b, r);
    if (a[0] == 0x80)
        return le32(a + 4);
    ck_assert_uint_eq(a[0], 0x60);
    ck_assert_int_eq(a[1] | a[2] << 8, index);
    return 0;
}

static void nmt(bench *b, uint8_t command, uint8_t node)
{
    uint8_t d[2] = {command, node};
    send_frame(b, 0, 2, d);
}

static void controlword(bench *b, uint16_t cw)
{
    ck_assert_uint_eq(download(b, 0x6040, 0, cw, 2), 0);
}

static int state_of(const bench *b)
{
    return b->d.state;
}

/* Steps in t seconds. */
static int steps_in(const bench *b, double t)
{
    return (int)(t / omni_to_double(b->m.p.dt) + 0.5);
}

/* Runs the drive and the model for n steps, as the serve loop does. */
static void run_steps(bench *b, int n)
{
    for (int i = 0; i < n; i++) {
        omni_co_drive_inputs(&b->d, &b->in);
        ck_assert_int_eq(omni_control(&b->m, &b->s, &b->in), OMNI_OK);
        ck_assert_int_eq(omni_advance(&b->m, &b->s, &b->in), OMNI_OK);
        omni_observe(&b->m, &b->s, &b->in, &b->out);
        omni_co_drive_observe(&b->d, &b->s, &b->out);
        b->now_us += (uint64_t)(omni_to_double(b->m.p.dt) * 1e6 + 0.5);
        b->tx.count = 0;
        omni_co_drive_tick(&b->d, b->now_us, &b->tx);
    }
}

static void enable(bench *b)
{
    controlword(b, 0x06);
    ck_assert_int_eq(state_of(b), OMNI_CO_READY_TO_SWITCH_ON);
    controlword(b, 0x07);
    ck_assert_int_eq(state_of(b), OMNI_CO_SWITCHED_ON);
    controlword(b, 0x0F);
    ck_assert_int_eq(state_of(b), OMNI_CO_OPERATION_ENABLED);
}

START_TEST(test_table)
{
    int count = omni_co_object_count();
    ck_assert_int_gt(count, 40);
    for (int k = 0; k < count; k++) {
        const omni_co_object *o = omni_co_object_at(k);
        if (k > 0) {
            const omni_co_object *p = omni_co_object_at(k - 1);
            ck_assert_msg(p->index < o->index || (p->index == o->index && p->sub < o->sub),
                          "entry %d (0x%04X:%u) out of order", k, o->index, o->sub);
        }
        ck_assert_ptr_nonnull(o->name);
        if (o->type == OMNI_CO_VISIBLE_STRING)
            ck_assert_ptr_nonnull(o->text);
        else if (!o->from_model) /* (those come from the scenario) */
            ck_assert_msg(o->default_value >= o->low && o->default_value <= o->high,
                          "0x%04X:%u: default outside its range", o->index, o->sub);
        int exists = 0;
        ck_assert_ptr_eq(omni_co_object_find(o->index, o->sub, &exists), o);
        ck_assert(exists);
        /* sub 0 of an array or record is its highest sub-index */
        if (o->object != OMNI_CO_VAR && o->sub == 0)
            ck_assert_int_eq(o->type, OMNI_CO_UNSIGNED8);
    }
    int exists = 1;
    ck_assert_ptr_null(omni_co_object_find(0x2000, 0, &exists));
    ck_assert(!exists);
    ck_assert_ptr_null(omni_co_object_find(0x1018, 9, &exists));
    ck_assert(exists);
    ck_assert_ptr_null(omni_co_object_at(count));
}
END_TEST

START_TEST(test_boot)
{
    bench b;
    bench_init(&b, 0);
    ck_assert_int_eq(b.tx.count, 1);
    ck_assert_uint_eq(b.tx.frame[0].id, 0x700 + NODE);
    ck_assert_int_eq(b.tx.frame[0].dlc, 1);
    ck_assert_uint_eq(b.tx.frame[0].data[0], 0);
    ck_assert_int_eq(b.d.nmt, OMNI_CO_NMT_PRE_OPERATIONAL);
    ck_assert_int_eq(state_of(&b), OMNI_CO_SWITCH_ON_DISABLED);
    ck_assert_uint_eq(upload(&b, 0x6041, 0), 0x0240);
    ck_assert_uint_eq(upload(&b, 0x1000, 0), 0x00020192);
    ck_assert_uint_eq(upload(&b, 0x1018, 4), NODE);
    ck_assert_uint_eq(upload(&b, 0x1014, 0), 0x80 + NODE);
    ck_assert_uint_eq(upload(&b, 0x1800, 1), 0x40000180u + NODE);
    ck_assert_uint_eq(upload(&b, 0x1A03, 2), 0x606C0020u);
    ck_assert_uint_eq(upload(&b, 0x6502, 0), 0x00000304u);
    ck_assert_uint_eq(upload(&b, 0x608F, 1), 2000); /* the default encoder.cpr */
    /* rated current: without a current limit, the stall current U / R in mA */
    ck_assert_uint_gt(upload(&b, 0x6075, 0), 0);
    /* the heartbeat after 0x1017 = 100 ms, saying PRE-OPERATIONAL */
    b.tx.count = 0;
    omni_co_drive_tick(&b.d, 99000, &b.tx);
    ck_assert_int_eq(b.tx.count, 0);
    omni_co_drive_tick(&b.d, 100000, &b.tx);
    ck_assert_int_eq(b.tx.count, 1);
    ck_assert_uint_eq(b.tx.frame[0].id, 0x700 + NODE);
    ck_assert_uint_eq(b.tx.frame[0].data[0], 0x7F);
}
END_TEST

START_TEST(test_sdo_segmented)
{
    bench b;
    bench_init(&b, 0);
    const omni_co_object *name = omni_co_object_find(0x1008, 0, NULL);
    const size_t length = strlen(name->text);
    ck_assert_uint_gt(length, 4);
    uint8_t r[8] = {0x40, 0x08, 0x10, 0};
    const uint8_t *a = sdo(&b, r);
    ck_assert_uint_eq(a[0], 0x41);
    ck_assert_uint_eq(le32(a + 4), length);
    char text[128] = {0};
    size_t got = 0;
    for (int toggle = 0, last = 0; !last; toggle ^= 1) {
        uint8_t seg[8] = {(uint8_t)(0x60 | toggle << 4)};
        a = sdo(&b, seg);
        ck_assert_uint_eq(a[0] >> 5, 0);
        ck_assert_uint_eq((a[0] >> 4) & 1, (unsigned)toggle);
        size_t n = 7u - ((a[0] >> 1) & 7u);
        memcpy(text + got, a + 1, n);
        got += n;
        last = a[0] & 1;
        ck_assert_uint_le(got, length);
    }
    ck_assert_str_eq(text, name->text);
    /* a segmented download of a 4-byte value */
    uint8_t init[8] = {0x21, 0x83, 0x60, 0, 4, 0, 0, 0};
    ck_assert_uint_eq(sdo(&b, init)[0], 0x60);
    uint8_t seg[8] = {0x00 | (3 << 1) | 1, 0x10, 0x27, 0, 0};
    ck_assert_uint_eq(sdo(&b, seg)[0], 0x20);
    ck_assert_uint_eq(upload(&b, 0x6083, 0), 10000);
    uint8_t init2[8] = {0x21, 0x83, 0x60, 0, 4, 0, 0, 0};
    sdo(&b, init2);
    uint8_t seg2[8] = {0x00 | (3 << 1) | 1, 0x20, 0x4E, 0, 0};
    ck_assert_uint_eq(sdo(&b, seg2)[0], 0x20);
    ck_assert_uint_eq(upload(&b, 0x6083, 0), 20000);
}
END_TEST

static uint32_t abort_of(bench *b, const uint8_t request[8])
{
    const uint8_t *a = sdo(b, request);
    ck_assert_uint_eq(a[0], 0x80);
    return le32(a + 4);
}

START_TEST(test_sdo_aborts)
{
    bench b;
    bench_init(&b, 0);
    uint8_t missing[8] = {0x40, 0x00, 0x20, 0};
    ck_assert_uint_eq(abort_of(&b, missing), OMNI_CO_ABORT_NO_OBJECT);
    uint8_t no_sub[8] = {0x40, 0x18, 0x10, 9};
    ck_assert_uint_eq(abort_of(&b, no_sub), OMNI_CO_ABORT_NO_SUB);
    ck_assert_uint_eq(download(&b, 0x6041, 0, 0, 2), OMNI_CO_ABORT_READ_ONLY);
    ck_assert_uint_eq(download(&b, 0x1000, 0, 0, 4), OMNI_CO_ABORT_READ_ONLY);
    ck_assert_uint_eq(download(&b, 0x6040, 0, 6, 4), OMNI_CO_ABORT_LENGTH);
    ck_assert_uint_eq(download(&b, 0x6060, 0, 7, 1), OMNI_CO_ABORT_RANGE);
    ck_assert_uint_eq(download(&b, 0x605A, 0, 3, 2), OMNI_CO_ABORT_RANGE);
    ck_assert_uint_eq(download(&b, 0x6083, 0, 0, 4), OMNI_CO_ABORT_RANGE);
    uint8_t block[8] = {0xC0, 0x08, 0x10, 0};
    ck_assert_uint_eq(abort_of(&b, block), OMNI_CO_ABORT_COMMAND);
    uint8_t garbage[8] = {0xE0, 0x00, 0x10, 0};
    ck_assert_uint_eq(abort_of(&b, garbage), OMNI_CO_ABORT_COMMAND);
    uint8_t stray_segment[8] = {0x60};
    ck_assert_uint_eq(abort_of(&b, stray_segment), OMNI_CO_ABORT_COMMAND);
    uint8_t up[8] = {0x40, 0x08, 0x10, 0};
    sdo(&b, up);
    uint8_t wrong_toggle[8] = {0x70};
    ck_assert_uint_eq(abort_of(&b, wrong_toggle), OMNI_CO_ABORT_TOGGLE);
    /* a short SDO frame is counted and not answered */
    uint32_t before = b.d.err_length;
    ck_assert_int_eq(send_frame(&b, 0x600 + NODE, 4, up), OMNI_CO_RX_ERROR);
    ck_assert_int_eq(b.tx.count, 0);
    ck_assert_uint_eq(b.d.err_length, before + 1);
    /* nothing of that changed the drive */
    ck_assert_int_eq(state_of(&b), OMNI_CO_SWITCH_ON_DISABLED);
    ck_assert_uint_eq(upload(&b, 0x6060, 0), OMNI_CO_MODE_PV);
    ck_assert_uint_eq(upload(&b, 0x6083, 0), 10000);
}
END_TEST

START_TEST(test_nmt)
{
    bench b;
    bench_init(&b, 0);
    nmt(&b, 0x01, NODE + 1); /* another node's */
    ck_assert_int_eq(b.d.nmt, OMNI_CO_NMT_PRE_OPERATIONAL);
    nmt(&b, 0x01, 0); /* all nodes */
    ck_assert_int_eq(b.d.nmt, OMNI_CO_NMT_OPERATIONAL);
    /* operational: the event-driven TPDOs go out at once, then every 10 ms */
    b.tx.count = 0;
    omni_co_drive_tick(&b.d, 1000, &b.tx);
    ck_assert_int_eq(b.tx.count, 4);
    ck_assert_uint_eq(b.tx.frame[0].id, 0x180 + NODE);
    ck_assert_int_eq(b.tx.frame[0].dlc, 2);
    ck_assert_uint_eq(b.tx.frame[3].id, 0x480 + NODE);
    ck_assert_int_eq(b.tx.frame[3].dlc, 6);
    b.tx.count = 0;
    omni_co_drive_tick(&b.d, 5000, &b.tx);
    ck_assert_int_eq(b.tx.count, 0); /* unchanged, and the timer has not run out */
    omni_co_drive_tick(&b.d, 11000, &b.tx);
    ck_assert_int_eq(b.tx.count, 4);
    /* stopped: no SDO answer, no PDO, the heartbeat says 0x04 */
    b.now_us = 20000;
    nmt(&b, 0x02, NODE);
    ck_assert_int_eq(b.d.nmt, OMNI_CO_NMT_STOPPED);
    uint8_t up[8] = {0x40, 0x00, 0x10, 0};
    ck_assert_int_eq(send_frame(&b, 0x600 + NODE, 8, up), OMNI_CO_RX_NONE);
    ck_assert_int_eq(b.tx.count, 0);
    b.tx.count = 0;
    omni_co_drive_tick(&b.d, 200000, &b.tx);
    ck_assert_int_eq(b.tx.count, 1);
    ck_assert_uint_eq(b.tx.frame[0].data[0], 0x04);
    nmt(&b, 0x80, NODE);
    ck_assert_int_eq(b.d.nmt, OMNI_CO_NMT_PRE_OPERATIONAL);
    /* reset node: boot-up again, the values back to their defaults */
    ck_assert_uint_eq(download(&b, 0x6083, 0, 1234, 4), 0);
    ck_assert_uint_eq(download(&b, 0x1017, 0, 250, 2), 0);
    nmt(&b, 0x81, NODE);
    ck_assert_int_eq(b.tx.count, 1);
    ck_assert_uint_eq(b.tx.frame[0].id, 0x700 + NODE);
    ck_assert_uint_eq(b.tx.frame[0].data[0], 0);
    ck_assert_uint_eq(upload(&b, 0x6083, 0), 10000);
    ck_assert_uint_eq(upload(&b, 0x1017, 0), 100);
    /* reset communication keeps the application's values */
    ck_assert_uint_eq(download(&b, 0x6083, 0, 1234, 4), 0);
    ck_assert_uint_eq(download(&b, 0x1017, 0, 250, 2), 0);
    nmt(&b, 0x82, 0);
    ck_assert_uint_eq(upload(&b, 0x6083, 0), 1234);
    ck_assert_uint_eq(upload(&b, 0x1017, 0), 100);
    /* a malformed NMT is counted and changes nothing */
    uint8_t start[3] = {0x01, NODE, 0};
    ck_assert_int_eq(send_frame(&b, 0, 3, start), OMNI_CO_RX_ERROR);
    ck_assert_int_eq(b.d.nmt, OMNI_CO_NMT_PRE_OPERATIONAL);
}
END_TEST

START_TEST(test_state_machine)
{
    bench b;
    bench_init(&b, 0);
    controlword(&b, 0x0F); /* enable from SWITCH ON DISABLED: not a transition */
    ck_assert_int_eq(state_of(&b), OMNI_CO_SWITCH_ON_DISABLED);
    enable(&b);
    ck_assert_uint_eq(upload(&b, 0x6041, 0) & 0x6F, 0x27);
    controlword(&b, 0x07); /* disable operation */
    ck_assert_int_eq(state_of(&b), OMNI_CO_SWITCHED_ON);
    controlword(&b, 0x06);
    ck_assert_int_eq(state_of(&b), OMNI_CO_READY_TO_SWITCH_ON);
    controlword(&b, 0x0F); /* 3 and 4 at once */
    ck_assert_int_eq(state_of(&b), OMNI_CO_OPERATION_ENABLED);
    controlword(&b, 0x00); /* disable voltage */
    ck_assert_int_eq(state_of(&b), OMNI_CO_SWITCH_ON_DISABLED);
    ck_assert_uint_eq(upload(&b, 0x6041, 0) & 0x4F, 0x40);
    /* quick stop with option 2: decelerates, then SWITCH ON DISABLED */
    ck_assert_uint_eq(download(&b, 0x60FF, 0, 2000, 4), 0);
    enable(&b);
    run_steps(&b, 400);
    ck_assert_int_gt(b.d.velocity_actual, 1500);
    controlword(&b, 0x02);
    ck_assert_int_eq(state_of(&b), OMNI_CO_QUICK_STOP_ACTIVE);
    ck_assert_uint_eq(upload(&b, 0x6041, 0) & 0x6F, 0x07);
    int steps = 0;
    while (state_of(&b) == OMNI_CO_QUICK_STOP_ACTIVE && steps < 2000) {
        run_steps(&b, 1);
        steps++;
    }
    ck_assert_int_eq(state_of(&b), OMNI_CO_SWITCH_ON_DISABLED);
    /* 2000 rpm at 50000 rpm/s is 40 ms of ramp, then the window */
    ck_assert_int_ge(steps, 40);
    ck_assert_int_lt(steps, 400);
    /* option 6 stays in QUICK STOP ACTIVE; enable operation comes back */
    ck_assert_uint_eq(download(&b, 0x605A, 0, 6, 2), 0);
    enable(&b);
    controlword(&b, 0x02);
    run_steps(&b, 300);
    ck_assert_int_eq(state_of(&b), OMNI_CO_QUICK_STOP_ACTIVE);
    ck_assert_uint_ne(upload(&b, 0x6041, 0) & 0x0400, 0); /* stopped: target reached */
    controlword(&b, 0x0F);
    ck_assert_int_eq(state_of(&b), OMNI_CO_OPERATION_ENABLED);
}
END_TEST

START_TEST(test_heartbeat_fault)
{
    bench b;
    bench_init(&b, 0);
    /* watch node 0x7F's heartbeat, 200 ms */
    ck_assert_uint_eq(download(&b, 0x1016, 1, 0x7Fu << 16 | 200u, 4), 0);
    enable(&b);
    uint8_t operational = 0x05;
    for (int ms = 0; ms <= 500; ms += 100) {
        b.now_us = (uint64_t)ms * 1000;
        ck_assert_int_eq(send_frame(&b, 0x77F, 1, &operational), OMNI_CO_RX_HEARTBEAT);
        run_steps(&b, 100);
    }
    ck_assert_int_eq(state_of(&b), OMNI_CO_OPERATION_ENABLED);
    /* the master falls silent: EMCY 0x8130, fault reaction, FAULT */
    int emcy = 0;
    for (int i = 0; i < 300 && !emcy; i++) {
        run_steps(&b, 1);
        for (int k = 0; k < b.tx.count; k++)
            if (b.tx.frame[k].id == 0x80 + NODE) {
                ck_assert_int_eq(b.tx.frame[k].dlc, 8);
                ck_assert_uint_eq(b.tx.frame[k].data[0], 0x30);
                ck_assert_uint_eq(b.tx.frame[k].data[1], 0x81);
                ck_assert_uint_eq(b.tx.frame[k].data[2], 0x11); /* generic + communication */
                emcy = 1;
            }
    }
    ck_assert(emcy);
    ck_assert_int_eq(state_of(&b), OMNI_CO_FAULT_REACTION_ACTIVE);
    run_steps(&b, 1);
    ck_assert_int_eq(state_of(&b), OMNI_CO_FAULT);
    ck_assert_uint_eq(upload(&b, 0x603F, 0), 0x8130);
    ck_assert_uint_eq(upload(&b, 0x1001, 0), 0x11);
    ck_assert_int_eq(b.in.drive[0], OMNI_DRIVE_OFF);
    /* fault reset on the rising edge of bit 7: EMCY 0000, SWITCH ON DISABLED */
    controlword(&b, 0x00);
    ck_assert_int_eq(state_of(&b), OMNI_CO_FAULT);
    uint8_t reset[8] = {0x2B, 0x40, 0x60, 0, 0x80, 0, 0, 0};
    ck_assert_int_eq(send_frame(&b, 0x600 + NODE, 8, reset), OMNI_CO_RX_SDO);
    ck_assert_int_eq(b.tx.count, 2); /* the EMCY, then the SDO answer */
    ck_assert_uint_eq(b.tx.frame[1].data[0], 0x60);
    ck_assert_uint_eq(b.tx.frame[0].id, 0x80 + NODE);
    ck_assert_uint_eq(b.tx.frame[0].data[0] | b.tx.frame[0].data[1], 0);
    ck_assert_int_eq(state_of(&b), OMNI_CO_SWITCH_ON_DISABLED);
    ck_assert_uint_eq(upload(&b, 0x603F, 0), 0);
    /* monitoring waits for the next heartbeat: no second fault meanwhile */
    run_steps(&b, 500);
    ck_assert_int_eq(state_of(&b), OMNI_CO_SWITCH_ON_DISABLED);
}
END_TEST

/* Sets up a PDO's mapping as CiA 301 says; returns the first abort. */
static uint32_t remap(bench *b, uint16_t comm, const uint32_t *entries, int n)
{
    uint32_t cob = upload(b, comm, 1), abort;
    if ((abort = download(b, comm, 1, cob | 0x80000000u, 4)) != 0)
        return abort;
    uint16_t map = (uint16_t)(comm + 0x200);
    if ((abort = download(b, map, 0, 0, 1)) != 0)
        return abort;
    for (int j = 0; j < n; j++)
        if ((abort = download(b, map, (uint8_t)(j + 1), entries[j], 4)) != 0)
            return abort;
    if ((abort = download(b, map, 0, (uint32_t)n, 1)) != 0)
        return abort;
    return download(b, comm, 1, cob & ~0x80000000u, 4);
}

START_TEST(test_pdo_mapping)
{
    bench b;
    bench_init(&b, 0);
    /* while the PDO is valid its mapping is not writable */
    ck_assert_uint_eq(download(&b, 0x1A03, 0, 0, 1), OMNI_CO_ABORT_STATE);
    ck_assert_uint_eq(download(&b, 0x1A03, 1, 0x60410010u, 4), OMNI_CO_ABORT_STATE);
    /* nor its COB-ID changed */
    ck_assert_uint_eq(download(&b, 0x1803, 1, 0x40000490u, 4), OMNI_CO_ABORT_RANGE);
    const uint32_t statusword_velocity_position[3] = {0x60410010u, 0x606C0020u, 0x60640020u};
    ck_assert_uint_eq(remap(&b, 0x1803, statusword_velocity_position, 3), OMNI_CO_ABORT_PDO_TOO_LONG);
    const uint32_t velocity_position[2] = {0x606C0020u, 0x60640020u};
    ck_assert_uint_eq(remap(&b, 0x1803, velocity_position, 2), 0);
    const uint32_t not_mappable[1] = {0x60830020u};
    ck_assert_uint_eq(remap(&b, 0x1802, not_mappable, 1), OMNI_CO_ABORT_NOT_MAPPABLE);
    const uint32_t wrong_direction[1] = {0x60410010u};
    ck_assert_uint_eq(remap(&b, 0x1400, wrong_direction, 1), OMNI_CO_ABORT_NOT_MAPPABLE);
    const uint32_t wrong_size[1] = {0x60400020u};
    ck_assert_uint_eq(remap(&b, 0x1400, wrong_size, 1), OMNI_CO_ABORT_NOT_MAPPABLE);
    ck_assert_uint_eq(download(&b, 0x1A02, 0, 9, 1), OMNI_CO_ABORT_RANGE);
    ck_assert_uint_eq(download(&b, 0x1802, 2, 250, 1), OMNI_CO_ABORT_RANGE);
    /* the remapped TPDO4 sends velocity and position, 8 bytes */
    ck_assert_uint_eq(download(&b, 0x1803, 1, 0x40000480u + NODE, 4), 0);
    ck_assert_uint_eq(download(&b, 0x60FF, 0, 1000, 4), 0);
    nmt(&b, 0x01, 0);
    enable(&b);
    run_steps(&b, 300);
    int seen = 0;
    for (int i = 0; i < 20 && !seen; i++) {
        run_steps(&b, 1);
        for (int k = 0; k < b.tx.count; k++)
            if (b.tx.frame[k].id == 0x480 + NODE) {
                ck_assert_int_eq(b.tx.frame[k].dlc, 8);
                ck_assert_int_eq((int32_t)le32(b.tx.frame[k].data), b.d.velocity_actual);
                ck_assert_int_eq((int32_t)le32(b.tx.frame[k].data + 4), b.d.position_actual);
                seen = 1;
            }
    }
    ck_assert(seen);
    ck_assert_int_gt(b.d.position_actual, 0);
}
END_TEST

/* A team's robot's dribbler (0x2100) and kick (0x2101): SDO-writable within
 * their ranges, mappable into an RPDO, cleared by a reset of the node and
 * kept by a reset of communication. */
START_TEST(test_dribbler_kicker_objects)
{
    bench b;
    bench_init(&b, 0);
    ck_assert_uint_eq(download(&b, 0x2100, 0, 1, 1), 0);
    ck_assert_uint_eq(b.d.dribbler_on, 1);
    ck_assert_uint_eq(download(&b, 0x2100, 0, 2, 1), OMNI_CO_ABORT_RANGE);
    ck_assert_uint_eq(download(&b, 0x2101, 0, 1500, 4), OMNI_CO_ABORT_LENGTH);
    ck_assert_uint_eq(download(&b, 0x2101, 0, 1500, 2), 0);
    ck_assert_uint_eq(upload(&b, 0x2101, 0), 1500);
    nmt(&b, 0x82, 0); /* reset communication */
    ck_assert_uint_eq(upload(&b, 0x2100, 0), 1);
    ck_assert_uint_eq(upload(&b, 0x2101, 0), 1500);
    const uint32_t dribble_kick[2] = {0x21000008u, 0x21010010u};
    ck_assert_uint_eq(remap(&b, 0x1400, dribble_kick, 2), 0);
    nmt(&b, 0x01, 0);
    const uint8_t pdo[3] = {0, 0xE8, 0x03}; /* off, 1000 mN s */
    ck_assert_int_eq(send_frame(&b, 0x200 + NODE, 3, pdo), OMNI_CO_RX_RPDO);
    ck_assert_uint_eq(b.d.dribbler_on, 0);
    ck_assert_uint_eq(b.d.kick_impulse, 1000);
    nmt(&b, 0x81, 0); /* reset node */
    ck_assert_uint_eq(upload(&b, 0x2100, 0), 0);
    ck_assert_uint_eq(upload(&b, 0x2101, 0), 0);
}
END_TEST

/* CiA 301's restricted CAN-IDs are refused for every configurable COB-ID
 * while it is to be valid (found by fuzzing: a TPDO could be put on 0x581,
 * the node's own SDO answers); a disabled PDO keeps any, as masters write
 * 0x80000000 to disable one; a TPDO may take a free CAN-ID such as the
 * EMCY's (0x80 + node), a configuration error the standard does not forbid. */
START_TEST(test_restricted_can_ids)
{
    bench b;
    bench_init(&b, 0);
    const uint32_t emcy = upload(&b, 0x1014, 0);
    const uint32_t restricted[] = {0x000u, 0x07Fu, 0x101u, 0x180u, 0x581u, 0x5FFu, 0x601u,
                                   0x67Fu, 0x6E0u, 0x6FFu, 0x701u, 0x77Fu, 0x780u, 0x7FFu};
    for (size_t i = 0; i < sizeof restricted / sizeof restricted[0]; i++) {
        uint32_t id = restricted[i];
        ck_assert_uint_eq(download(&b, 0x1803, 1, 0xC0000481u, 4), 0); /* disabled */
        ck_assert_uint_eq(download(&b, 0x1803, 1, 0x40000000u | id, 4), OMNI_CO_ABORT_RANGE);
        ck_assert_uint_eq(download(&b, 0x1403, 1, 0x80000501u, 4), 0);
        ck_assert_uint_eq(download(&b, 0x1403, 1, id, 4), OMNI_CO_ABORT_RANGE);
        ck_assert_uint_eq(download(&b, 0x1014, 0, id, 4), OMNI_CO_ABORT_RANGE);
        ck_assert_uint_eq(download(&b, 0x1005, 0, id, 4), OMNI_CO_ABORT_RANGE);
        ck_assert_uint_eq(download(&b, 0x1803, 1, 0x80000000u | id, 4), 0);
    }
    ck_assert_uint_eq(upload(&b, 0x1014, 0), emcy); /* unchanged by the refused writes */
    ck_assert_uint_eq(upload(&b, 0x1005, 0), 0x80u);
    ck_assert_uint_eq(download(&b, 0x1803, 1, 0x80000000u, 4), 0);
    ck_assert_uint_eq(download(&b, 0x1803, 1, 0x40000000u | emcy, 4), 0);
    ck_assert_uint_eq(download(&b, 0x1014, 0, 0x80000000u, 4), 0); /* an invalid EMCY */
    ck_assert_uint_eq(download(&b, 0x1014, 0, 0x000000FFu, 4), 0);
}
END_TEST

START_TEST(test_sync_and_rpdo)
{
    bench b;
    bench_init(&b, 0);
    /* TPDO1 on every SYNC, TPDO2 every second; RPDO4 (controlword, target
     * velocity) synchronous */
    ck_assert_uint_eq(download(&b, 0x1800, 2, 1, 1), 0);
    ck_assert_uint_eq(download(&b, 0x1801, 2, 2, 1), 0);
    ck_assert_uint_eq(download(&b, 0x1802, 1, 0x80000380u + NODE, 4), 0);
    ck_assert_uint_eq(download(&b, 0x1803, 1, 0x80000480u + NODE, 4), 0);
    ck_assert_uint_eq(download(&b, 0x1403, 2, 1, 1), 0);
    ck_assert_uint_eq(download(&b, 0x6060, 0, OMNI_CO_MODE_CSV, 1), 0);
    nmt(&b, 0x01, NODE);
    enable(&b);
    uint8_t rpdo[6] = {0x0F, 0x00, 0xE8, 0x03, 0, 0}; /* 1000 rpm */
    ck_assert_int_eq(send_frame(&b, 0x500 + NODE, 6, rpdo), OMNI_CO_RX_RPDO);
    ck_assert_int_eq(b.d.target_velocity, 0); /* waits for the SYNC */
    int counts[2] = {0, 0};
    for (int sync = 0; sync < 4; sync++) {
        ck_assert_int_eq(send_frame(&b, 0x080, 0, NULL), OMNI_CO_RX_SYNC);
        ck_assert_int_eq(b.d.target_velocity, 1000);
        b.tx.count = 0;
        omni_co_drive_sync_tpdos(&b.d, &b.tx);
        for (int k = 0; k < b.tx.count; k++) {
            if (b.tx.frame[k].id == 0x180 + NODE)
                counts[0]++;
            if (b.tx.frame[k].id == 0x280 + NODE)
                counts[1]++;
        }
    }
    ck_assert_int_eq(counts[0], 4);
    ck_assert_int_eq(counts[1], 2);
    /* a SYNC with a counter byte is one; with two bytes it is an error */
    uint8_t counter[2] = {7, 0};
    ck_assert_int_eq(send_frame(&b, 0x080, 1, counter), OMNI_CO_RX_SYNC);
    ck_assert_int_eq(send_frame(&b, 0x080, 2, counter), OMNI_CO_RX_ERROR);
    ck_assert_int_eq(b.tx.count, 1);
    ck_assert_uint_eq(b.tx.frame[0].id, 0x80 + NODE);
    ck_assert_uint_eq(b.tx.frame[0].data[0] | b.tx.frame[0].data[1] << 8, 0x8240);
    /* an RPDO shorter than its mapping: EMCY 0x8210, nothing applied */
    uint8_t short_rpdo[3] = {0x02, 0x00, 0x00};
    ck_assert_int_eq(send_frame(&b, 0x500 + NODE, 3, short_rpdo), OMNI_CO_RX_ERROR);
    ck_assert_uint_eq(b.tx.frame[0].data[0] | b.tx.frame[0].data[1] << 8, 0x8210);
    send_frame(&b, 0x080, 0, NULL);
    ck_assert_int_eq(state_of(&b), OMNI_CO_OPERATION_ENABLED);
    /* longer: used with its first bytes, EMCY 0x8220 */
    uint8_t long_rpdo[8] = {0x0F, 0x00, 0xD0, 0x07, 0, 0, 0xAA, 0xBB};
    ck_assert_int_eq(send_frame(&b, 0x500 + NODE, 8, long_rpdo), OMNI_CO_RX_RPDO);
    ck_assert_uint_eq(b.tx.frame[0].data[0] | b.tx.frame[0].data[1] << 8, 0x8220);
    send_frame(&b, 0x080, 0, NULL);
    ck_assert_int_eq(b.d.target_velocity, 2000);
    /* PDOs of other nodes and unknown COB-IDs are not ours */
    uint32_t foreign = b.d.foreign;
    ck_assert_int_eq(send_frame(&b, 0x500 + NODE + 1, 6, rpdo), OMNI_CO_RX_NONE);
    ck_assert_int_eq(send_frame(&b, 0x123, 8, long_rpdo), OMNI_CO_RX_NONE);
    ck_assert_uint_eq(b.d.foreign, foreign + 2);
    ck_assert_int_eq(b.d.target_velocity, 2000);
}
END_TEST

START_TEST(test_sync_timeout)
{
    bench b;
    bench_init(&b, 0);
    b.d.sync_timeout_us = 50000;
    ck_assert_uint_eq(download(&b, 0x6060, 0, OMNI_CO_MODE_CSV, 1), 0);
    enable(&b);
    for (int i = 0; i < 10; i++) {
        run_steps(&b, 20);
        send_frame(&b, 0x080, 0, NULL);
    }
    ck_assert_int_eq(state_of(&b), OMNI_CO_OPERATION_ENABLED);
    run_steps(&b, 60);
    ck_assert_int_eq(state_of(&b), OMNI_CO_FAULT);
    ck_assert_uint_eq(upload(&b, 0x603F, 0), OMNI_CO_EMCY_SYNC_TIMEOUT);
}
END_TEST

/* Profile velocity: the target ramped at 0x6083, followed by the scenario's
 * speed controller; the other wheels coast. */
START_TEST(test_profile_velocity)
{
    bench b;
    bench_init(&b, 1);
    ck_assert_uint_eq(download(&b, 0x60FF, 0, 3000, 4), 0);
    ck_assert_uint_eq(download(&b, 0x6083, 0, 6000, 4), 0);
    enable(&b);
    run_steps(&b, steps_in(&b, 0.25));
    /* half-way up the ramp: 250 ms at 6000 rpm/s is 1500 rpm */
    ck_assert_int_eq(upload(&b, 0x606B, 0), 1500);
    ck_assert_int_eq(b.in.drive[1], OMNI_DRIVE_SPEED);
    run_steps(&b, steps_in(&b, 0.75));
    int32_t v = (int32_t)upload(&b, 0x606C, 0);
    ck_assert_msg(v > 2950 && v < 3050, "velocity actual %d rpm, target 3000", v);
    ck_assert_uint_ne(upload(&b, 0x6041, 0) & 0x0400, 0);
    /* the wheel turns at 3000 rpm / gear ratio */
    double wheel = omni_to_double(b.s.wheel[1]) * omni_to_double(b.m.p.gear_ratio) * 60.0 /
                   (2.0 * 3.141592653589793);
    ck_assert_msg(wheel > 2950 && wheel < 3050, "motor at %g rpm", wheel);
    /* halt: decelerates to 0 at 0x6084, still OPERATION ENABLED */
    controlword(&b, 0x010F);
    run_steps(&b, steps_in(&b, 1.0));
    v = (int32_t)upload(&b, 0x606C, 0);
    ck_assert_msg(v > -30 && v < 30, "halted at %d rpm", v);
    ck_assert_int_eq(state_of(&b), OMNI_CO_OPERATION_ENABLED);
}
END_TEST

/* Cyclic synchronous torque: the per-mille target as the motor's torque. */
START_TEST(test_cyclic_torque)
{
    bench b;
    bench_init(&b, 0);
    const uint32_t rated_ma = upload(&b, 0x6075, 0), rated_mnm = upload(&b, 0x6076, 0);
    ck_assert_uint_eq(download(&b, 0x6060, 0, OMNI_CO_MODE_CST, 1), 0);
    ck_assert_uint_eq(download(&b, 0x6071, 0, 50, 2), 0); /* 5 % of the rated torque */
    enable(&b);
    run_steps(&b, 20);
    ck_assert_int_eq(b.in.drive[0], OMNI_DRIVE_CURRENT);
    double want = 0.05 * rated_mnm * 1e-3 / omni_to_double(b.m.p.kt);
    ck_assert_double_eq_tol(omni_to_double(b.in.current_set[0]), want, 1e-5 * want);
    int16_t torque = (int16_t)upload(&b, 0x6077, 0), current = (int16_t)upload(&b, 0x6078, 0);
    ck_assert_msg(torque >= 48 && torque <= 52, "torque actual %d per mille, want 50", torque);
    ck_assert_msg(current >= 48 && current <= 52, "current actual %d per mille", current);
    (void)rated_ma;
    /* max torque 0x6072 bounds the target */
    ck_assert_uint_eq(download(&b, 0x6072, 0, 20, 2), 0);
    run_steps(&b, 20);
    torque = (int16_t)upload(&b, 0x6077, 0);
    ck_assert_msg(torque >= 18 && torque <= 22, "torque actual %d per mille, limit 20", torque);
    /* disabled, the driver is off */
    controlword(&b, 0x06);
    run_steps(&b, 20);
    ck_assert_int_eq(b.in.drive[0], OMNI_DRIVE_OFF);
    ck_assert_int_eq((int16_t)upload(&b, 0x6078, 0), 0);
}
END_TEST

Suite *suite_canopen(void)
{
    Suite *s = suite_create("canopen");
    TCase *tc = tcase_create("protocol");
    tcase_add_test(tc, test_table);
    tcase_add_test(tc, test_boot);
    tcase_add_test(tc, test_dribbler_kicker_objects);
    tcase_add_test(tc, test_sdo_segmented);
    tcase_add_test(tc, test_sdo_aborts);
    tcase_add_test(tc, test_nmt);
    tcase_add_test(tc, test_state_machine);
    tcase_add_test(tc, test_heartbeat_fault);
    tcase_add_test(tc, test_pdo_mapping);
    tcase_add_test(tc, test_restricted_can_ids);
    tcase_add_test(tc, test_sync_and_rpdo);
    tcase_add_test(tc, test_sync_timeout);
    suite_add_tcase(s, tc);
    tc = tcase_create("drive");
    tcase_add_test(tc, test_profile_velocity);
    tcase_add_test(tc, test_cyclic_torque);
    suite_add_tcase(s, tc);
    return s;
}

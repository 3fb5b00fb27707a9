/* SPDX-License-Identifier: MIT */
/* The CAN profile codec and node (lib/can.c), and its agreement with omnisim.dbc. */
#include <math.h>
#include <sys/wait.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <omnisim/omnisim.h>
#include <omnisim/can.h>

#include "suites.h"
#include "test_util.h"

static uint64_t rng_state = 0x9E3779B97F4A7C15ull;

static uint64_t rng_next(void) { return xorshift64(&rng_state); }

static double rng_uniform(double lo, double hi)
{
    return lo + (hi - lo) * (double)(rng_next() >> 11) / 9007199254740992.0;
}


/* A signal scale as the decimal the table writes (a float holds 0.01 as
 * 0.00999999978, fixed point as 0.0100000000093: to 1e-9 it is 0.01). */
static double decimal_scale(omni_real scale)
{
    char text[32];
    snprintf(text, sizeof text, TOL3("%.7g", "%.7g", "%.9f"), omni_to_double(scale));
    return TOL(omni_to_double(scale), strtod(text, NULL));
}

static int16_t raw16(const omni_can_frame *f, int at)
{
    return (int16_t)(uint16_t)(f->data[at] | (f->data[at + 1] << 8));
}

START_TEST(test_ids)
{
    ck_assert_uint_eq(omni_can_id(OMNI_CAN_WHEEL_SPEED_CMD, 1), 0x111);
    ck_assert_uint_eq(omni_can_id(OMNI_CAN_VELOCITY_CMD, 1), 0x121);
    ck_assert_uint_eq(omni_can_id(OMNI_CAN_DRIVE_CONTROL, 1), 0x131);
    ck_assert_uint_eq(omni_can_id(OMNI_CAN_REQUEST, 1), 0x1F1);
    ck_assert_uint_eq(omni_can_id(OMNI_CAN_SYNC, 1), 0x080);
    ck_assert_uint_eq(omni_can_id(OMNI_CAN_SYNC, 7), 0x080);
    ck_assert_uint_eq(omni_can_id(OMNI_CAN_WHEEL_SPEED, 0), 0x140);
    ck_assert_uint_eq(omni_can_id(OMNI_CAN_MOTOR_CURRENT, 2), 0x152);
    ck_assert_uint_eq(omni_can_id(OMNI_CAN_MOTOR_VOLTAGE, 3), 0x163);
    ck_assert_uint_eq(omni_can_id(OMNI_CAN_POSE, 15), 0x17F);
    ck_assert_uint_eq(omni_can_id(OMNI_CAN_TWIST, 1), 0x181);
    ck_assert_uint_eq(omni_can_id(OMNI_CAN_WHEEL_SLIP, 1), 0x191);
    ck_assert_uint_eq(omni_can_id(OMNI_CAN_STATUS, 1), 0x1A1);
    ck_assert_uint_eq(omni_can_id(-1, 1), 0);
    ck_assert_uint_eq(omni_can_id(OMNI_CAN_MSG_COUNT, 1), 0);
    for (unsigned node = 0; node <= OMNI_CAN_NODE_MAX; node++)
        for (int msg = 0; msg < OMNI_CAN_MSG_COUNT; msg++)
            ck_assert_int_eq(omni_can_msg_of_id(omni_can_id(msg, node), node), msg);
    ck_assert_int_eq(omni_can_msg_of_id(0x122, 1), -1);
    ck_assert_int_eq(omni_can_msg_of_id(0x7FF, 1), -1);
    /* the names omnisim.dbc and docs/serve.md give */
    ck_assert_str_eq(omni_can_msgs[OMNI_CAN_VELOCITY_CMD].name, "VelocityCmd");
    ck_assert_str_eq(omni_can_msgs[OMNI_CAN_STATUS].signal[2].name, "RxErrors");
    ck_assert_int_eq(omni_can_msgs[OMNI_CAN_STATUS].length, 6);
    /* every entry of the table filled in, its signals within its length, and
     * the direction the enum's order promises (received first, then
     * telemetry, then the team's commands) */
    for (int msg = 0; msg < OMNI_CAN_MSG_COUNT; msg++) {
        const omni_can_msg_info *mi = &omni_can_msgs[msg];
        ck_assert_msg(mi->name != NULL && mi->comment != NULL, "message %d has no table entry", msg);
        ck_assert_int_eq(mi->to_sim, msg < OMNI_CAN_TELEMETRY_FIRST ||
                                         msg >= OMNI_CAN_TELEMETRY_FIRST + OMNI_CAN_TELEMETRY_COUNT);
        for (int k = 0; k < mi->signal_count; k++)
            ck_assert_int_le(mi->signal[k].start + mi->signal[k].bits, 8 * mi->length);
    }
}
END_TEST

START_TEST(test_pack_scaling)
{
    omni_can_frame f;
    omni_real v[4] = {OMNI_R(2.0), OMNI_R(-0.5), OMNI_R(0.1234), OMNI_R(0)};
    omni_can_pack(OMNI_CAN_VELOCITY_CMD, 1, v, &f);
    ck_assert_uint_eq(f.id, 0x121);
    ck_assert_uint_eq(f.dlc, 6);
    ck_assert_uint_eq(f.flags, 0);
    ck_assert_int_eq(raw16(&f, 0), 2000);
    ck_assert_int_eq(raw16(&f, 2), -500);
    ck_assert_int_eq(raw16(&f, 4), 123);
    ck_assert_uint_eq(f.data[6], 0);
    ck_assert_uint_eq(f.data[0], 0xD0); /* little-endian */
    ck_assert_uint_eq(f.data[1], 0x07);

    /* rounding to nearest, halves away from zero */
    omni_real r[4] = {OMNI_R(0.0126), OMNI_R(-0.0126), OMNI_R(0.004), OMNI_R(-0.004)};
    omni_can_pack(OMNI_CAN_WHEEL_SPEED_CMD, 1, r, &f);
    ck_assert_int_eq(raw16(&f, 0), 1);
    ck_assert_int_eq(raw16(&f, 2), -1);
    ck_assert_int_eq(raw16(&f, 4), 0);
    ck_assert_int_eq(raw16(&f, 6), 0);

    /* saturation, infinities and NaN */
    omni_real s[4] = {OMNI_R(1e6), OMNI_R(-1e6), omni_from_double(INFINITY), omni_from_double(NAN)};
    omni_can_pack(OMNI_CAN_WHEEL_SPEED, 1, s, &f);
    ck_assert_int_eq(raw16(&f, 0), 32767);
    ck_assert_int_eq(raw16(&f, 2), -32768);
    ck_assert_int_eq(raw16(&f, 4), 32767);
    ck_assert_int_eq(raw16(&f, 6), 0);
    omni_real st[3] = {OMNI_R(-5), OMNI_R(300), OMNI_R(1e12)};
    omni_can_pack(OMNI_CAN_STATUS, 1, st, &f);
    ck_assert_uint_eq(f.data[0] | f.data[1] | f.data[2] | f.data[3], 0);
    ck_assert_uint_eq(f.data[4], 255);
    ck_assert_uint_eq(f.data[5], 255);
    omni_real big[3] = {OMNI_R(1e12), OMNI_R(0), OMNI_R(0)};
    omni_can_pack(OMNI_CAN_STATUS, 1, big, &f);
    ck_assert_uint_eq(f.data[0] & f.data[1] & f.data[2] & f.data[3], 0xFF);
}
END_TEST

START_TEST(test_roundtrip_random)
{
    for (int k = 0; k < 20000; k++) {
        int msg = (int)(rng_next() % OMNI_CAN_MSG_COUNT);
        const omni_can_msg_info *info = &omni_can_msgs[msg];
        omni_real in[4] = {0, 0, 0, 0}, out[4] = {0, 0, 0, 0};
        for (int i = 0; i < info->signal_count; i++) {
            const omni_can_signal_info *sg = &info->signal[i];
            double hi = sg->is_signed ? ldexp(1.0, sg->bits - 1) - 1 : ldexp(1.0, sg->bits) - 1;
            double lo = sg->is_signed ? -ldexp(1.0, sg->bits - 1) : 0.0;
            in[i] = omni_from_double((rng_uniform(lo, hi) * omni_to_double(sg->scale)));
        }
        omni_can_frame f;
        omni_can_pack(msg, 3, in, &f);
        omni_can_unpack(msg, &f, out);
        /* Float: a 32-bit signal's value holds 24 bits, so its resolution is the float's. */
        for (int i = 0; i < info->signal_count; i++)
            ck_assert_double_le(fabs(omni_to_double(out[i] - in[i])),
                                0.5000001 * omni_to_double(info->signal[i].scale) +
                                    TOL(0.0, 1.2e-7 * fabs(omni_to_double(in[i]))));
        omni_can_frame g;
        omni_can_pack(msg, 3, out, &g);
        ck_assert_mem_eq(&f, &g, sizeof f);
    }
}
END_TEST

START_TEST(test_wrap)
{
    const double pi = 3.14159265358979323846;
    ck_assert_double_eq_tol(omni_to_double(omni_can_wrap_angle(OMNI_R(0.5))), 0.5, 1e-15);
    ck_assert_double_eq_tol(omni_to_double(omni_can_wrap_angle(omni_from_double(pi))), pi, TOL(1e-15, 1e-6));
    ck_assert_double_eq_tol(omni_to_double(omni_can_wrap_angle(omni_from_double(-pi))), pi, TOL(1e-15, 1e-6));
    ck_assert_double_eq_tol(omni_to_double(omni_can_wrap_angle(omni_from_double(3 * pi))), pi, TOL(1e-12, 1e-6));
    ck_assert_double_eq_tol(omni_to_double(omni_can_wrap_angle(OMNI_R(4.0))), 4.0 - 2 * pi, TOL(1e-12, 1e-6));
    ck_assert_double_eq_tol(omni_to_double(omni_can_wrap_angle(OMNI_R(-4.0))), 2 * pi - 4.0, TOL(1e-12, 1e-6));
    for (int k = 0; k < 10000; k++) {
        double a = rng_uniform(-1000.0, 1000.0);
        double w = omni_to_double(omni_can_wrap_angle(omni_from_double(a)));
        ck_assert(w > -pi && w <= pi);
        double turns = (a - w) / (2 * pi);
        ck_assert_double_eq_tol(turns, floor(turns + 0.5), TOL(1e-9, 1e-4));
    }
}
END_TEST

static void fake_model(omni_model *m, int wheels)
{
    omni_params p;
    omni_default_params(&p, wheels);
    omni_error e;
    ck_assert_int_eq(omni_model_init(m, &p, &e), OMNI_OK);
}

START_TEST(test_telemetry)
{
    omni_model m;
    fake_model(&m, 3);
    omni_state s;
    omni_reset(&m, &s);
    omni_outputs o;
    memset(&o, 0, sizeof o);
    s.pose[0] = OMNI_R(1.2345);
    s.pose[1] = OMNI_R(-40.0);               /* saturates */
    s.pose[2] = OMNI_MUL(OMNI_R(2.0), OMNI_PI) + OMNI_R(0.5); /* wraps */
    s.vel[0] = OMNI_R(2.0);
    s.vel[2] = OMNI_R(-0.25);
    for (int i = 0; i < OMNI_MAX_WHEELS; i++) {
        o.wheel_meas[i] = omni_from_int(10 * (i + 1));
        o.current[i] = OMNI_R(1.5);
        o.voltage[i] = OMNI_R(-24);
        o.slip[i] = OMNI_R(0.002);
    }
    o.flags = OMNI_FLAG_ENABLED | OMNI_FLAG_SLIPPING;
    omni_can_frame f;
    omni_can_telemetry(&m, &s, &o, OMNI_CAN_WHEEL_SPEED, 1, 0, &f);
    ck_assert_uint_eq(f.id, 0x141);
    ck_assert_uint_eq(f.dlc, 8);
    ck_assert_int_eq(raw16(&f, 0), 1000);
    ck_assert_int_eq(raw16(&f, 4), 3000);
    ck_assert_int_eq(raw16(&f, 6), 0); /* three wheels: Wheel4 is 0 */
    omni_can_telemetry(&m, &s, &o, OMNI_CAN_MOTOR_VOLTAGE, 1, 0, &f);
    ck_assert_int_eq(raw16(&f, 0), -24000);
    omni_can_telemetry(&m, &s, &o, OMNI_CAN_POSE, 1, 0, &f);
    ck_assert_uint_eq(f.id, 0x171);
    ck_assert_int_eq(raw16(&f, 0), 1235);
    ck_assert_int_eq(raw16(&f, 2), -32768);
    ck_assert_int_eq(raw16(&f, 4), 5000);
    s.pose[2] = -OMNI_PI + OMNI_R(1e-6); /* rounds to -31416: sent as +pi */
    omni_can_telemetry(&m, &s, &o, OMNI_CAN_POSE, 1, 0, &f);
    ck_assert_int_eq(raw16(&f, 4), 31416);
    omni_can_telemetry(&m, &s, &o, OMNI_CAN_TWIST, 1, 0, &f);
    ck_assert_int_eq(raw16(&f, 0), 2000);
    ck_assert_int_eq(raw16(&f, 4), -250);
    omni_can_telemetry(&m, &s, &o, OMNI_CAN_WHEEL_SLIP, 1, 0, &f);
    ck_assert_int_eq(raw16(&f, 2), 2);
    s.step = 12345; /* t = 12345 dt */
    omni_can_telemetry(&m, &s, &o, OMNI_CAN_STATUS, 1, 1000, &f);
    ck_assert_uint_eq(f.id, 0x1A1);
    ck_assert_uint_eq(f.dlc, 6);
    uint32_t ms = (uint32_t)f.data[0] | (uint32_t)f.data[1] << 8 | (uint32_t)f.data[2] << 16 |
                  (uint32_t)f.data[3] << 24;
    ck_assert_uint_eq(ms, (uint32_t)floor(12345.0 * omni_to_double(m.p.dt) * 1000.0 + 0.5));
    ck_assert_uint_eq(f.data[4], OMNI_FLAG_ENABLED | OMNI_FLAG_SLIPPING);
    ck_assert_uint_eq(f.data[5], 255); /* RxErrors saturates */
}
END_TEST

static omni_can_frame frame(uint32_t id, uint8_t dlc, uint8_t flags, const uint8_t *data)
{
    omni_can_frame f;
    memset(&f, 0, sizeof f);
    f.id = id;
    f.dlc = dlc;
    f.flags = flags;
    if (data != NULL)
        memcpy(f.data, data, dlc);
    return f;
}

START_TEST(test_decode)
{
    omni_can_rx rx;
    const uint8_t vel[8] = {0xD0, 0x07, 0x0C, 0xFE, 0x64, 0x00, 0, 0}; /* 2000, -500, 100 */
    omni_can_frame f = frame(0x121, 6, 0, vel);
    ck_assert_int_eq(omni_can_decode(&f, 1, &rx), OMNI_CAN_RX_VELOCITY_CMD);
    ck_assert_double_eq_tol(omni_to_double(rx.value[0]), 2.0, TOL(1e-12, 1e-6));
    ck_assert_double_eq_tol(omni_to_double(rx.value[1]), -0.5, TOL(1e-12, 1e-6));
    ck_assert_double_eq_tol(omni_to_double(rx.value[2]), 0.1, TOL(1e-12, 1e-6));
    ck_assert_int_eq(rx.msg, OMNI_CAN_VELOCITY_CMD);

    f = frame(0x121, 5, 0, vel);
    ck_assert_int_eq(omni_can_decode(&f, 1, &rx), OMNI_CAN_RX_ERR_LENGTH);
    f = frame(0x121, 8, 0, vel);
    ck_assert_int_eq(omni_can_decode(&f, 1, &rx), OMNI_CAN_RX_ERR_LENGTH);
    f = frame(0x121, 6, OMNI_CAN_FLAG_EXT, vel);
    ck_assert_int_eq(omni_can_decode(&f, 1, &rx), OMNI_CAN_RX_ERR_EXTENDED);
    f = frame(0x122, 6, 0, vel); /* node 2's command */
    ck_assert_int_eq(omni_can_decode(&f, 1, &rx), OMNI_CAN_RX_FOREIGN);
    f = frame(0x142, 8, 0, NULL); /* node 2's telemetry */
    ck_assert_int_eq(omni_can_decode(&f, 1, &rx), OMNI_CAN_RX_FOREIGN);
    f = frame(0x141, 8, 0, NULL); /* someone else sends our telemetry */
    ck_assert_int_eq(omni_can_decode(&f, 1, &rx), OMNI_CAN_RX_ERR_UNKNOWN);
    f = frame(0x555, 2, 0, NULL);
    ck_assert_int_eq(omni_can_decode(&f, 1, &rx), OMNI_CAN_RX_ERR_UNKNOWN);
    f = frame(0x800, 0, 0, NULL);
    ck_assert_int_eq(omni_can_decode(&f, 1, &rx), OMNI_CAN_RX_ERR_UNKNOWN);

    const uint8_t wheels[8] = {0x10, 0x27, 0xF0, 0xD8, 0, 0, 1, 0}; /* 10000, -10000, 0, 1 */
    f = frame(0x111, 8, 0, wheels);
    ck_assert_int_eq(omni_can_decode(&f, 1, &rx), OMNI_CAN_RX_WHEEL_SPEED_CMD);
    ck_assert_double_eq_tol(omni_to_double(rx.value[0]), 100.0, 1e-9);
    ck_assert_double_eq_tol(omni_to_double(rx.value[1]), -100.0, 1e-9);
    ck_assert_double_eq_tol(omni_to_double(rx.value[3]), 0.01, TOL(1e-12, 1e-6));

    const uint8_t cmd[1] = {2};
    f = frame(0x131, 1, 0, cmd);
    ck_assert_int_eq(omni_can_decode(&f, 1, &rx), OMNI_CAN_RX_DRIVE_CONTROL);
    ck_assert_uint_eq(rx.command, OMNI_CAN_DRIVE_RESET_POSE);
    const uint8_t cmd3[1] = {3};
    f = frame(0x131, 1, 0, cmd3);
    ck_assert_int_eq(omni_can_decode(&f, 1, &rx), OMNI_CAN_RX_ERR_VALUE);

    const uint8_t req[1] = {0x71};
    f = frame(0x1F1, 1, 0, req);
    ck_assert_int_eq(omni_can_decode(&f, 1, &rx), OMNI_CAN_RX_REQUEST);
    ck_assert_int_eq(rx.request, OMNI_CAN_POSE);
    const uint8_t req_bad[1] = {0x21}; /* a command, not telemetry */
    f = frame(0x1F1, 1, 0, req_bad);
    ck_assert_int_eq(omni_can_decode(&f, 1, &rx), OMNI_CAN_RX_ERR_VALUE);
    const uint8_t req_other[1] = {0x72}; /* node 2's Pose */
    f = frame(0x1F1, 1, 0, req_other);
    ck_assert_int_eq(omni_can_decode(&f, 1, &rx), OMNI_CAN_RX_ERR_VALUE);

    f = frame(0x1A1, 6, OMNI_CAN_FLAG_RTR, NULL);
    ck_assert_int_eq(omni_can_decode(&f, 1, &rx), OMNI_CAN_RX_REQUEST);
    ck_assert_int_eq(rx.request, OMNI_CAN_STATUS);
    f = frame(0x121, 0, OMNI_CAN_FLAG_RTR, NULL);
    ck_assert_int_eq(omni_can_decode(&f, 1, &rx), OMNI_CAN_RX_ERR_UNKNOWN);
    f = frame(0x1A2, 0, OMNI_CAN_FLAG_RTR, NULL);
    ck_assert_int_eq(omni_can_decode(&f, 1, &rx), OMNI_CAN_RX_FOREIGN);

    f = frame(0x080, 0, 0, NULL);
    ck_assert_int_eq(omni_can_decode(&f, 1, &rx), OMNI_CAN_RX_SYNC);
    f = frame(0x080, 1, 0, cmd);
    ck_assert_int_eq(omni_can_decode(&f, 9, &rx), OMNI_CAN_RX_SYNC);
    f = frame(0x080, 2, 0, NULL);
    ck_assert_int_eq(omni_can_decode(&f, 1, &rx), OMNI_CAN_RX_ERR_LENGTH);

    /* a team's dribbler and kicker */
    const uint8_t on[2] = {1, 0}, two[1] = {2};
    f = frame(0x1B1, 1, 0, on);
    ck_assert_int_eq(omni_can_decode(&f, 1, &rx), OMNI_CAN_RX_DRIBBLER);
    ck_assert_uint_eq(rx.command, 1);
    f = frame(0x1B1, 1, 0, two);
    ck_assert_int_eq(omni_can_decode(&f, 1, &rx), OMNI_CAN_RX_ERR_VALUE);
    f = frame(0x1B1, 2, 0, on);
    ck_assert_int_eq(omni_can_decode(&f, 1, &rx), OMNI_CAN_RX_ERR_LENGTH);
    f = frame(0x1B2, 1, 0, on);
    ck_assert_int_eq(omni_can_decode(&f, 1, &rx), OMNI_CAN_RX_FOREIGN);
    const uint8_t kick[2] = {0xDC, 0x05}, none[2] = {0, 0}; /* 1500 mN s */
    f = frame(0x1C1, 2, 0, kick);
    ck_assert_int_eq(omni_can_decode(&f, 1, &rx), OMNI_CAN_RX_KICK);
    ck_assert_double_eq_tol(omni_to_double(rx.value[0]), 1.5, TOL(1e-12, 1e-6));
    f = frame(0x1C1, 2, 0, none);
    ck_assert_int_eq(omni_can_decode(&f, 1, &rx), OMNI_CAN_RX_ERR_VALUE);
    f = frame(0x1C1, 0, OMNI_CAN_FLAG_RTR, NULL); /* a command: no RTR */
    ck_assert_int_eq(omni_can_decode(&f, 1, &rx), OMNI_CAN_RX_ERR_UNKNOWN);
    const uint8_t req_kick[1] = {0xC1}; /* a command, not telemetry */
    f = frame(0x1F1, 1, 0, req_kick);
    ck_assert_int_eq(omni_can_decode(&f, 1, &rx), OMNI_CAN_RX_ERR_VALUE);
}
END_TEST

START_TEST(test_decode_fuzz)
{
    /* every frame decodes to something, and set-points are finite */
    for (int k = 0; k < 200000; k++) {
        omni_can_frame f;
        uint64_t r = rng_next();
        f.id = (uint32_t)(r & 0x1FFFFFFF);
        if ((r >> 40) & 1)
            f.id &= 0x7FF;
        if ((r >> 41) & 1)
            f.id = 0x100 | (f.id & 0xFF);
        f.flags = (uint8_t)((r >> 42) & 3);
        f.dlc = (uint8_t)((r >> 44) % 9);
        uint64_t d = rng_next();
        memcpy(f.data, &d, 8);
        omni_can_rx rx;
        int kind = omni_can_decode(&f, (unsigned)(r >> 50) & 15u, &rx);
        ck_assert(kind >= OMNI_CAN_RX_ERR_VALUE && kind <= OMNI_CAN_RX_KICK);
        for (int i = 0; i < 4; i++)
            ck_assert(isfinite(omni_to_double(rx.value[i])));
    }
}
END_TEST

START_TEST(test_node)
{
    omni_model m;
    fake_model(&m, 3);
    omni_state s;
    omni_reset(&m, &s);
    omni_inputs in;
    omni_inputs_init(&m, &in);
    omni_can_node n;
    ck_assert_int_eq(omni_can_node_init(&n, &m, 16, OMNI_R(0.01), OMNI_R(0.5)), OMNI_ERR_PARAM);
    ck_assert_int_eq(omni_can_node_init(&n, &m, 1, OMNI_R(0), OMNI_R(0.5)), OMNI_ERR_PARAM);
    ck_assert_int_eq(omni_can_node_init(&n, &m, 1, OMNI_R(0.01), OMNI_R(-1)), OMNI_ERR_PARAM);
    ck_assert_int_eq(omni_can_node_init(&n, &m, 1, OMNI_R(0.01), OMNI_R(0.5)), OMNI_OK);
    /* the default dt, 1 ms: 10 and 500 steps (in fixed point 0.5 / dt is 500.00003) */
    ck_assert_uint_eq(n.period_steps, 10u);
    ck_assert_uint_eq(n.timeout_steps, 500u);

    omni_real v[3] = {OMNI_R(1.5), OMNI_R(0), OMNI_R(0.25)};
    omni_can_frame f;
    omni_can_pack(OMNI_CAN_VELOCITY_CMD, 1, v, &f);
    omni_can_rx rx;
    s.step = 100;
    ck_assert_int_eq(omni_can_node_receive(&n, &m, &s, &in, &f, &rx), OMNI_CAN_RX_VELOCITY_CMD);
    ck_assert_int_eq(in.frame, OMNI_FRAME_LOCAL);
    ck_assert_double_eq_tol(omni_to_double(in.setpoint[0]), 1.5, TOL(1e-12, 1e-6));
    ck_assert_double_eq_tol(omni_to_double(in.setpoint[2]), 0.25, TOL(1e-12, 1e-6));
    ck_assert_uint_eq(n.commands, 1);

    /* the watchdog: not yet, then once */
    s.step = 100 + n.timeout_steps - 1;
    ck_assert_int_eq(omni_can_node_update(&n, &m, &s, &in), 0);
    ck_assert_double_eq_tol(omni_to_double(in.setpoint[0]), 1.5, TOL(1e-12, 1e-6));
    s.step = 100 + n.timeout_steps;
    ck_assert_int_eq(omni_can_node_update(&n, &m, &s, &in), 1);
    ck_assert_double_eq_tol(omni_to_double(in.setpoint[0]), 0.0, 1e-300);
    ck_assert_double_eq_tol(omni_to_double(in.setpoint[2]), 0.0, 1e-300);
    s.step += 1000;
    ck_assert_int_eq(omni_can_node_update(&n, &m, &s, &in), 0);
    ck_assert_uint_eq(n.watchdog_trips, 1);

    /* wheel speeds, then drive control */
    omni_real w[4] = {OMNI_R(10), OMNI_R(-10), OMNI_R(5), OMNI_R(7)};
    omni_can_pack(OMNI_CAN_WHEEL_SPEED_CMD, 1, w, &f);
    ck_assert_int_eq(omni_can_node_receive(&n, &m, &s, &in, &f, &rx), OMNI_CAN_RX_WHEEL_SPEED_CMD);
    ck_assert_int_eq(in.frame, OMNI_FRAME_WHEELS);
    ck_assert_double_eq_tol(omni_to_double(in.setpoint[1]), -10.0, TOL(1e-12, 1e-6));
    ck_assert_double_eq_tol(omni_to_double(in.setpoint[3]), 7.0, TOL(1e-12, 1e-6));
    s.pose[0] = OMNI_R(3);
    s.pose[2] = OMNI_R(1);
    omni_real c[1] = {OMNI_R(2)};
    omni_can_pack(OMNI_CAN_DRIVE_CONTROL, 1, c, &f);
    omni_can_node_receive(&n, &m, &s, &in, &f, &rx);
    ck_assert_double_eq_tol(omni_to_double(s.pose[0]), 0.0, 1e-300);
    ck_assert_double_eq_tol(omni_to_double(s.pose[2]), 0.0, 1e-300);
    c[0] = OMNI_R(0);
    omni_can_pack(OMNI_CAN_DRIVE_CONTROL, 1, c, &f);
    omni_can_node_receive(&n, &m, &s, &in, &f, &rx);
    ck_assert_int_eq(in.enabled, 0);
    ck_assert_double_eq_tol(omni_to_double(in.setpoint[0]), 0.0, 1e-300);
    c[0] = OMNI_R(1);
    omni_can_pack(OMNI_CAN_DRIVE_CONTROL, 1, c, &f);
    omni_can_node_receive(&n, &m, &s, &in, &f, &rx);
    ck_assert_int_eq(in.enabled, 1);
    ck_assert_uint_eq(n.drive_controls, 3);

    /* errors are counted, foreign frames are not */
    f = frame(0x555, 1, 0, NULL);
    omni_can_node_receive(&n, &m, &s, &in, &f, &rx);
    f = frame(0x121, 2, 0, NULL);
    omni_can_node_receive(&n, &m, &s, &in, &f, &rx);
    f = frame(0x121, 6, OMNI_CAN_FLAG_EXT, NULL);
    omni_can_node_receive(&n, &m, &s, &in, &f, &rx);
    f = frame(0x125, 6, 0, NULL);
    omni_can_node_receive(&n, &m, &s, &in, &f, &rx);
    ck_assert_uint_eq(n.rx_errors, 3);
    ck_assert_uint_eq(n.err_unknown, 1);
    ck_assert_uint_eq(n.err_length, 1);
    ck_assert_uint_eq(n.err_extended, 1);
    ck_assert_uint_eq(n.foreign, 1);
    ck_assert_double_eq_tol(omni_to_double(in.setpoint[1]), 0.0, 1e-300); /* as disable left it */

    /* telemetry every period, not at t = 0 */
    s.step = 0;
    ck_assert_int_eq(omni_can_node_due(&n, &s), 0);
    s.step = n.period_steps;
    ck_assert_int_eq(omni_can_node_due(&n, &s), 1);
    s.step = n.period_steps + 1;
    ck_assert_int_eq(omni_can_node_due(&n, &s), 0);
    omni_outputs o;
    memset(&o, 0, sizeof o);
    omni_can_node_telemetry(&n, &m, &s, &o, OMNI_CAN_STATUS, &f);
    ck_assert_uint_eq(f.data[5], 3);

    /* watchdog off */
    ck_assert_int_eq(omni_can_node_init(&n, &m, 1, OMNI_R(0.01), OMNI_R(0)), OMNI_OK);
    omni_can_pack(OMNI_CAN_VELOCITY_CMD, 1, v, &f);
    s.step = 0;
    omni_can_node_receive(&n, &m, &s, &in, &f, &rx);
    s.step = 1000000;
    ck_assert_int_eq(omni_can_node_update(&n, &m, &s, &in), 0);
    ck_assert_double_eq_tol(omni_to_double(in.setpoint[0]), 1.5, TOL(1e-12, 1e-6));
}
END_TEST

/* Writes random frames of every message and checks them against omnisim.dbc
 * with each DBC library the python3 given finds. */
static void dbc_agreement(const char *python)
{
    const char *root = getenv("OMNISIM_ROOT");
    if (root == NULL)
        root = ".";
    char vec[] = "/tmp/omnisim-dbc-XXXXXX";
    int fd = mkstemp(vec);
    ck_assert_int_ge(fd, 0);
    FILE *out = fdopen(fd, "w");
    ck_assert_ptr_nonnull(out);
    for (int k = 0; k < 3000; k++) {
        int msg = k % OMNI_CAN_MSG_COUNT;
        const omni_can_msg_info *info = &omni_can_msgs[msg];
        omni_real in[4] = {0, 0, 0, 0}, got[4] = {0, 0, 0, 0};
        double exact[4] = {0, 0, 0, 0};
        for (int i = 0; i < info->signal_count; i++) {
            const omni_can_signal_info *sg = &info->signal[i];
            double hi = sg->is_signed ? ldexp(1.0, sg->bits - 1) - 1 : ldexp(1.0, sg->bits) - 1;
            double lo = sg->is_signed ? -ldexp(1.0, sg->bits - 1) : 0.0;
#if defined(OMNI_NUM_FLOAT) || defined(OMNI_NUM_FIXED)
            /* Float: whole counts within 2^20 (a float holds count * scale to far
             * less than half a count there), written below as the decimals they
             * stand for, count * 0.01 rather than its float 0.0099999998 * count.
             * Fixed point likewise: its scales are off by up to 1.2e-10, and
             * 2^32 counts of 0.001 would be off by half a second. */
            hi = fmin(hi, 1048576.0);
            lo = fmax(lo, -1048576.0);
#endif
            double raw = k % 7 == 0 ? (k % 2 ? hi : lo) : rng_uniform(lo, hi);
            raw = TOL(raw, floor(raw + 0.5));
            in[i] = omni_from_double((raw * omni_to_double(sg->scale)));
            exact[i] = raw * decimal_scale(sg->scale);
        }
        omni_can_frame f;
        omni_can_pack(msg, 1, in, &f);
        omni_can_unpack(msg, &f, got);
        fprintf(out, "%03X %u ", (unsigned)f.id, (unsigned)f.dlc);
        if (f.dlc == 0)
            fputc('-', out);
        for (unsigned i = 0; i < f.dlc; i++)
            fprintf(out, "%02X", f.data[i]);
        fputs(" |", out);
#if defined(OMNI_NUM_FLOAT) || defined(OMNI_NUM_FIXED)
        for (int i = 0; i < info->signal_count; i++)
            fprintf(out, " %.17g", exact[i]);
        fputs(" |", out);
        for (int i = 0; i < info->signal_count; i++) {
            double dec = decimal_scale(info->signal[i].scale);
            fprintf(out, " %.17g", floor(omni_to_double(got[i]) / dec + 0.5) * dec);
        }
#else
        (void)exact;
        for (int i = 0; i < info->signal_count; i++)
            fprintf(out, " %.17g", omni_to_double(in[i]));
        fputs(" |", out);
        for (int i = 0; i < info->signal_count; i++)
            fprintf(out, " %.17g", omni_to_double(got[i]));
#endif
        fputc('\n', out);
    }
    ck_assert_int_eq(fclose(out), 0);
    char cmd[8192];
    snprintf(cmd, sizeof cmd, "'%s' '%s/tests/python/dbc_check.py' '%s/omnisim.dbc' '%s'", python,
             root, root, vec);
    int rc = system(cmd);
    unlink(vec);
    ck_assert_int_ne(rc, -1);
    int code = WIFEXITED(rc) ? WEXITSTATUS(rc) : 1;
    if (code == 77)
        return; /* the script printed the SKIP reason */
    ck_assert_msg(code == 0, "omnisim.dbc and the codec disagree (exit %d)", code);
}

START_TEST(test_dbc_canmatrix)
{
    dbc_agreement("/usr/bin/python3");
}
END_TEST

START_TEST(test_dbc_cantools)
{
    const char *root = getenv("OMNISIM_ROOT");
    char cmd[4200], py[4200] = "";
    snprintf(cmd, sizeof cmd, "'%s/tests/python/venv.sh' '%s'", root != NULL ? root : ".",
             root != NULL ? root : ".");
    FILE *p = popen(cmd, "r");
    ck_assert_ptr_nonnull(p);
    if (fgets(py, sizeof py, p) == NULL)
        py[0] = '\0';
    int rc = pclose(p);
    py[strcspn(py, "\n")] = '\0';
    int code = WIFEXITED(rc) ? WEXITSTATUS(rc) : 1;
    if (code == 77) {
        printf("%s\n", py);
        skip_test("cantools: no PyPI venv (tests/python/venv.sh said why above)");
        return;
    }
    ck_assert_msg(code == 0, "tests/python/venv.sh failed (exit %d): %s", code, py);
    dbc_agreement(py);
}
END_TEST

Suite *suite_can(void)
{
    Suite *s = suite_create("can");
    TCase *tc = tcase_create("codec");
    tcase_add_test(tc, test_ids);
    tcase_add_test(tc, test_pack_scaling);
    tcase_add_test(tc, test_roundtrip_random);
    tcase_add_test(tc, test_wrap);
    tcase_add_test(tc, test_telemetry);
    tcase_add_test(tc, test_decode);
    tcase_add_test(tc, test_decode_fuzz);
    tcase_set_timeout(tc, 60);
    suite_add_tcase(s, tc);
    tc = tcase_create("node");
    tcase_add_test(tc, test_node);
    suite_add_tcase(s, tc);
    tc = tcase_create("dbc");
    tcase_add_test(tc, test_dbc_canmatrix);
    tcase_add_test(tc, test_dbc_cantools);
    tcase_set_timeout(tc, 400);
    suite_add_tcase(s, tc);
    return s;
}

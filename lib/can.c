/* SPDX-License-Identifier: MIT */
/* The default CAN profile: message table, codec and the simulator's node. */
#include <string.h>

#include "omnisim/can.h"

#define SIG16(name, unit, start, scale) {name, unit, start, 16, 1, OMNI_R(scale)}

/* Indexed by enum omni_can_msg: each entry names its message, so the table
 * cannot drift from the enum; signals past signal_count are left zero. */
const omni_can_msg_info omni_can_msgs[OMNI_CAN_MSG_COUNT] = {
    [OMNI_CAN_WHEEL_SPEED_CMD] = {
        .name = "WheelSpeedCmd", .base = 0x110, .per_node = 1, .to_sim = 1, .length = 8, .signal_count = 4,
        .signal = {SIG16("Wheel1", "rad/s", 0, 0.01), SIG16("Wheel2", "rad/s", 16, 0.01),
                   SIG16("Wheel3", "rad/s", 32, 0.01), SIG16("Wheel4", "rad/s", 48, 0.01)},
        .comment = "Wheel speed set-points (wheel side); unused wheels ignored"},
    [OMNI_CAN_VELOCITY_CMD] = {
        .name = "VelocityCmd", .base = 0x120, .per_node = 1, .to_sim = 1, .length = 6, .signal_count = 3,
        .signal = {SIG16("Vx", "m/s", 0, 0.001), SIG16("Vy", "m/s", 16, 0.001),
                   SIG16("Omega", "rad/s", 32, 0.001)},
        .comment = "Body velocity set-point in the robot frame (x forward, y left)"},
    [OMNI_CAN_DRIVE_CONTROL] = {
        .name = "DriveControl", .base = 0x130, .per_node = 1, .to_sim = 1, .length = 1, .signal_count = 1,
        .signal = {{"Command", "", 0, 8, 0, OMNI_R(1)}},
        .comment = "0 disable (coast), 1 enable, 2 reset pose"},
    [OMNI_CAN_REQUEST] = {
        .name = "Request", .base = 0x1F0, .per_node = 1, .to_sim = 1, .length = 1, .signal_count = 1,
        .signal = {{"Message", "", 0, 8, 0, OMNI_R(1)}},
        .comment = "Send the telemetry message whose ID has this low byte now"},
    [OMNI_CAN_SYNC] = {
        .name = "Sync", .base = 0x080, .per_node = 0, .to_sim = 1, .length = 0, .signal_count = 0,
        .comment = "Lockstep clock: each one advances the simulation by one telemetry period"},
    [OMNI_CAN_WHEEL_SPEED] = {
        .name = "WheelSpeed", .base = 0x140, .per_node = 1, .to_sim = 0, .length = 8, .signal_count = 4,
        .signal = {SIG16("Wheel1", "rad/s", 0, 0.01), SIG16("Wheel2", "rad/s", 16, 0.01),
                   SIG16("Wheel3", "rad/s", 32, 0.01), SIG16("Wheel4", "rad/s", 48, 0.01)},
        .comment = "Wheel speeds as the encoders measure them (wheel side)"},
    [OMNI_CAN_MOTOR_CURRENT] = {
        .name = "MotorCurrent", .base = 0x150, .per_node = 1, .to_sim = 0, .length = 8, .signal_count = 4,
        .signal = {SIG16("Motor1", "A", 0, 0.001), SIG16("Motor2", "A", 16, 0.001),
                   SIG16("Motor3", "A", 32, 0.001), SIG16("Motor4", "A", 48, 0.001)},
        .comment = "Armature currents"},
    [OMNI_CAN_MOTOR_VOLTAGE] = {
        .name = "MotorVoltage", .base = 0x160, .per_node = 1, .to_sim = 0, .length = 8, .signal_count = 4,
        .signal = {SIG16("Motor1", "V", 0, 0.001), SIG16("Motor2", "V", 16, 0.001),
                   SIG16("Motor3", "V", 32, 0.001), SIG16("Motor4", "V", 48, 0.001)},
        .comment = "Terminal voltages after the driver limits"},
    [OMNI_CAN_POSE] = {
        .name = "Pose", .base = 0x170, .per_node = 1, .to_sim = 0, .length = 6, .signal_count = 3,
        .signal = {SIG16("X", "m", 0, 0.001), SIG16("Y", "m", 16, 0.001),
                   SIG16("Heading", "rad", 32, 0.0001)},
        .comment = "Pose in the world frame; heading wrapped to (-pi, pi]"},
    [OMNI_CAN_TWIST] = {
        .name = "Twist", .base = 0x180, .per_node = 1, .to_sim = 0, .length = 6, .signal_count = 3,
        .signal = {SIG16("Vx", "m/s", 0, 0.001), SIG16("Vy", "m/s", 16, 0.001),
                   SIG16("Omega", "rad/s", 32, 0.001)},
        .comment = "Body velocity in the robot frame"},
    [OMNI_CAN_WHEEL_SLIP] = {
        .name = "WheelSlip", .base = 0x190, .per_node = 1, .to_sim = 0, .length = 8, .signal_count = 4,
        .signal = {SIG16("Wheel1", "m/s", 0, 0.001), SIG16("Wheel2", "m/s", 16, 0.001),
                   SIG16("Wheel3", "m/s", 32, 0.001), SIG16("Wheel4", "m/s", 48, 0.001)},
        .comment = "Slip velocity of each wheel: ground speed minus rim speed"},
    [OMNI_CAN_STATUS] = {
        .name = "Status", .base = 0x1A0, .per_node = 1, .to_sim = 0, .length = 6, .signal_count = 3,
        .signal = {{"SimTime", "s", 0, 32, 0, OMNI_R(0.001)}, {"Flags", "", 32, 8, 0, OMNI_R(1)},
                   {"RxErrors", "", 40, 8, 0, OMNI_R(1)}},
        .comment = "Flags: bit0 enabled, bit1 voltage saturated, bit2 slipping, bit3 current limited, "
                   "bit4 holding the ball, bit5 kicker recharging"},
    [OMNI_CAN_DRIBBLER_CMD] = {
        .name = "DribblerCmd", .base = 0x1B0, .per_node = 1, .to_sim = 1, .length = 1, .signal_count = 1,
        .signal = {{"On", "", 0, 8, 0, OMNI_R(1)}},
        .comment = "A team's robot: 0 dribbler off, 1 on"},
    [OMNI_CAN_KICK_CMD] = {
        .name = "KickCmd", .base = 0x1C0, .per_node = 1, .to_sim = 1, .length = 2, .signal_count = 1,
        .signal = {{"Impulse", "N s", 0, 16, 0, OMNI_R(0.001)}},
        .comment = "A team's robot: fire the kicker once with this impulse along the heading (> 0)"},
};

static int valid_msg(int msg) { return msg >= 0 && msg < OMNI_CAN_MSG_COUNT; }

uint32_t omni_can_id(int msg, unsigned node)
{
    if (!valid_msg(msg))
        return 0;
    const omni_can_msg_info *info = &omni_can_msgs[msg];
    return info->per_node ? (uint32_t)info->base + (node & 0xFu) : (uint32_t)info->base;
}

int omni_can_msg_of_id(uint32_t id, unsigned node)
{
    for (int msg = 0; msg < OMNI_CAN_MSG_COUNT; msg++)
        if (omni_can_id(msg, node) == id)
            return msg;
    return -1;
}

/* An ID of the profile's per-node messages for some node other than `node`. */
static int foreign_id(uint32_t id, unsigned node)
{
    if ((id & 0xFu) == (node & 0xFu))
        return 0;
    for (int msg = 0; msg < OMNI_CAN_MSG_COUNT; msg++)
        if (omni_can_msgs[msg].per_node && (id & ~(uint32_t)0xFu) == omni_can_msgs[msg].base)
            return 1;
    return 0;
}

static int64_t int_limit_lo(const omni_can_signal_info *sg)
{
    return sg->is_signed ? -((int64_t)1 << (sg->bits - 1)) : 0;
}

static int64_t int_limit_hi(const omni_can_signal_info *sg)
{
    return sg->is_signed ? ((int64_t)1 << (sg->bits - 1)) - 1 : ((int64_t)1 << sg->bits) - 1;
}

/* Physical value to a saturated raw integer. */
static int64_t to_raw(const omni_can_signal_info *sg, omni_real value)
{
    const int64_t lo = int_limit_lo(sg), hi = int_limit_hi(sg);
    if (omni_isnan(value))
        return 0;
    const int64_t raw = omni_counts(value, sg->scale); /* infinities: saturated */
    return raw < lo ? lo : (raw > hi ? hi : raw);
}

static void put_raw(uint8_t *data, const omni_can_signal_info *sg, int64_t raw)
{
    uint64_t u = (uint64_t)raw;
    unsigned first = sg->start / 8u;
    for (unsigned b = 0; b < sg->bits / 8u; b++)
        data[first + b] = (uint8_t)((u >> (8u * b)) & 0xFFu);
}

static int64_t get_raw(const uint8_t *data, const omni_can_signal_info *sg)
{
    uint64_t u = 0;
    unsigned first = sg->start / 8u;
    for (unsigned b = 0; b < sg->bits / 8u; b++)
        u |= (uint64_t)data[first + b] << (8u * b);
    if (sg->is_signed && (u >> (sg->bits - 1u)) != 0)
        return (int64_t)u - ((int64_t)1 << sg->bits);
    return (int64_t)u;
}

void omni_can_pack(int msg, unsigned node, const omni_real value[], omni_can_frame *f)
{
    memset(f, 0, sizeof *f);
    if (!valid_msg(msg))
        return;
    const omni_can_msg_info *info = &omni_can_msgs[msg];
    f->id = omni_can_id(msg, node);
    f->dlc = info->length;
    for (int i = 0; i < info->signal_count; i++)
        put_raw(f->data, &info->signal[i], to_raw(&info->signal[i], value[i]));
}

void omni_can_unpack(int msg, const omni_can_frame *f, omni_real value[])
{
    if (!valid_msg(msg))
        return;
    const omni_can_msg_info *info = &omni_can_msgs[msg];
    for (int i = 0; i < info->signal_count; i++)
        value[i] = omni_of_counts(get_raw(f->data, &info->signal[i]), info->signal[i].scale);
}

omni_real omni_can_wrap_angle(omni_real a)
{
    if (!omni_isfinite(a))
        return a;
    const omni_real two_pi = OMNI_MUL(OMNI_R(2), OMNI_PI);
    omni_real w = a + OMNI_MUL(two_pi, omni_floor(OMNI_DIV(OMNI_PI - a, two_pi)));
    /* guard the ends against rounding in the line above */
    if (w > OMNI_PI)
        w -= two_pi;
    if (!(w > -OMNI_PI))
        w += two_pi;
    return w;
}

void omni_can_telemetry(const omni_model *m, const omni_state *s, const omni_outputs *o,
                        int msg, unsigned node, uint32_t rx_errors, omni_can_frame *f)
{
    omni_real v[OMNI_CAN_MAX_SIGNALS] = {OMNI_R(0), OMNI_R(0), OMNI_R(0), OMNI_R(0)};
    int wheels = m->n < OMNI_CAN_WHEELS ? m->n : OMNI_CAN_WHEELS;
    const omni_real *per_wheel = NULL;

    switch (msg) {
    case OMNI_CAN_WHEEL_SPEED: per_wheel = o->wheel_meas; break;
    case OMNI_CAN_MOTOR_CURRENT: per_wheel = o->current; break;
    case OMNI_CAN_MOTOR_VOLTAGE: per_wheel = o->voltage; break;
    case OMNI_CAN_WHEEL_SLIP: per_wheel = o->slip; break;
    case OMNI_CAN_POSE:
        v[0] = s->pose[0];
        v[1] = s->pose[1];
        v[2] = omni_can_wrap_angle(s->pose[2]);
        break;
    case OMNI_CAN_TWIST:
        v[0] = s->vel[0];
        v[1] = s->vel[1];
        v[2] = s->vel[2];
        break;
    case OMNI_CAN_STATUS:
        v[0] = omni_time(m, s);
        v[1] = omni_from_int(o->flags & 0xFFu);
        v[2] = omni_from_int(rx_errors > 255u ? 255u : rx_errors);
        break;
    default:
        memset(f, 0, sizeof *f);
        return;
    }
    if (per_wheel != NULL)
        for (int i = 0; i < wheels; i++)
            v[i] = per_wheel[i];
    omni_can_pack(msg, node, v, f);
    if (msg == OMNI_CAN_POSE && f->data[4] == 0x48u && f->data[5] == 0x85u) {
        /* -31416 (-pi rounded) is +pi: keep the raw heading in (-31416, 31416] */
        f->data[4] = 0xB8u;
        f->data[5] = 0x7Au;
    }
}

/* The telemetry message whose ID for node has low byte `low`, or -1. */
static int telemetry_of_low_byte(unsigned low, unsigned node)
{
    for (int msg = OMNI_CAN_TELEMETRY_FIRST; msg < OMNI_CAN_TELEMETRY_FIRST + OMNI_CAN_TELEMETRY_COUNT; msg++)
        if ((omni_can_id(msg, node) & 0xFFu) == low)
            return msg;
    return -1;
}

int omni_can_decode(const omni_can_frame *f, unsigned node, omni_can_rx *rx)
{
    memset(rx, 0, sizeof *rx);
    rx->msg = -1;
    rx->request = -1;
    if (f->flags & OMNI_CAN_FLAG_EXT)
        return rx->kind = OMNI_CAN_RX_ERR_EXTENDED;
    if (f->id > 0x7FFu)
        return rx->kind = OMNI_CAN_RX_ERR_UNKNOWN;

    int msg = omni_can_msg_of_id(f->id, node);
    rx->msg = msg;
    if (msg < 0)
        return rx->kind = foreign_id(f->id, node) ? OMNI_CAN_RX_FOREIGN : OMNI_CAN_RX_ERR_UNKNOWN;
    const omni_can_msg_info *info = &omni_can_msgs[msg];

    if (f->flags & OMNI_CAN_FLAG_RTR) {
        if (info->to_sim)
            return rx->kind = OMNI_CAN_RX_ERR_UNKNOWN;
        rx->request = msg;
        return rx->kind = OMNI_CAN_RX_REQUEST;
    }
    if (!info->to_sim)
        return rx->kind = OMNI_CAN_RX_ERR_UNKNOWN;
    if (msg == OMNI_CAN_SYNC ? f->dlc > 1u : f->dlc != info->length)
        return rx->kind = OMNI_CAN_RX_ERR_LENGTH;

    switch (msg) {
    case OMNI_CAN_WHEEL_SPEED_CMD:
        omni_can_unpack(msg, f, rx->value);
        return rx->kind = OMNI_CAN_RX_WHEEL_SPEED_CMD;
    case OMNI_CAN_VELOCITY_CMD:
        omni_can_unpack(msg, f, rx->value);
        return rx->kind = OMNI_CAN_RX_VELOCITY_CMD;
    case OMNI_CAN_DRIVE_CONTROL:
        rx->command = f->data[0];
        if (rx->command > OMNI_CAN_DRIVE_RESET_POSE)
            return rx->kind = OMNI_CAN_RX_ERR_VALUE;
        return rx->kind = OMNI_CAN_RX_DRIVE_CONTROL;
    case OMNI_CAN_REQUEST:
        rx->request = telemetry_of_low_byte(f->data[0], node);
        if (rx->request < 0)
            return rx->kind = OMNI_CAN_RX_ERR_VALUE;
        return rx->kind = OMNI_CAN_RX_REQUEST;
    case OMNI_CAN_DRIBBLER_CMD:
        rx->command = f->data[0];
        return rx->kind = rx->command > 1u ? OMNI_CAN_RX_ERR_VALUE : OMNI_CAN_RX_DRIBBLER;
    case OMNI_CAN_KICK_CMD:
        omni_can_unpack(msg, f, rx->value);
        return rx->kind = f->data[0] == 0u && f->data[1] == 0u ? OMNI_CAN_RX_ERR_VALUE : OMNI_CAN_RX_KICK;
    default: /* OMNI_CAN_SYNC */
        return rx->kind = OMNI_CAN_RX_SYNC;
    }
}

/* ---- the node ------------------------------------------------------------- */

static void bump(uint32_t *c)
{
    if (*c != UINT32_MAX)
        (*c)++;
}

int omni_can_node_init(omni_can_node *n, const omni_model *m, unsigned node, omni_real period,
                       omni_real timeout)
{
    memset(n, 0, sizeof *n);
    omni_real dt = m->p.dt;
    if (node > OMNI_CAN_NODE_MAX || !omni_isfinite(period) || !omni_isfinite(timeout) ||
        !(period > OMNI_R(0)) || timeout < OMNI_R(0) || !(dt > OMNI_R(0)))
        return OMNI_ERR_PARAM;
    omni_real ps = omni_floor(OMNI_DIV(period, dt) + OMNI_R(0.5));
    /* whole steps, up: a quotient within 1e-6 relative of a whole number is
     * that number (fixed point holds dt = 0.001 as 0.00099999993, and 0.5 / dt
     * is 500.00003) */
    const omni_real q = OMNI_DIV(timeout, dt);
    omni_real ts = timeout > OMNI_R(0) ? -omni_floor(-q + OMNI_R(1e-9) + OMNI_MUL(OMNI_R(1e-6), q)) : OMNI_R(0);
    if (ps > OMNI_R(1e15) || ts > OMNI_R(1e15))
        return OMNI_ERR_PARAM;
    n->node = node;
    n->period_steps = ps < OMNI_R(1) ? 1u : (uint64_t)omni_to_int(ps);
    n->timeout_steps = timeout > OMNI_R(0) && ts < OMNI_R(1) ? 1u : (uint64_t)omni_to_int(ts);
    return OMNI_OK;
}

static void zero_setpoint(omni_inputs *in)
{
    for (int i = 0; i < OMNI_MAX_WHEELS; i++)
        in->setpoint[i] = OMNI_R(0);
}

int omni_can_node_receive(omni_can_node *n, const omni_model *m, omni_state *s, omni_inputs *in,
                          const omni_can_frame *f, omni_can_rx *rx)
{
    (void)m;
    bump(&n->rx_frames);
    int kind = omni_can_decode(f, n->node, rx);
    switch (kind) {
    case OMNI_CAN_RX_WHEEL_SPEED_CMD:
    case OMNI_CAN_RX_VELOCITY_CMD:
        in->frame = kind == OMNI_CAN_RX_WHEEL_SPEED_CMD ? OMNI_FRAME_WHEELS : OMNI_FRAME_LOCAL;
        zero_setpoint(in);
        for (int i = 0; i < omni_can_msgs[rx->msg].signal_count && i < OMNI_MAX_WHEELS; i++)
            in->setpoint[i] = rx->value[i];
        n->last_command_step = s->step;
        n->watchdog_armed = 1;
        bump(&n->commands);
        break;
    case OMNI_CAN_RX_DRIVE_CONTROL:
        if (rx->command == OMNI_CAN_DRIVE_DISABLE) {
            in->enabled = 0;
            zero_setpoint(in);
            n->watchdog_armed = 0;
        } else if (rx->command == OMNI_CAN_DRIVE_ENABLE) {
            in->enabled = 1;
        } else {
            s->pose[0] = s->pose[1] = s->pose[2] = OMNI_R(0);
        }
        bump(&n->drive_controls);
        break;
    case OMNI_CAN_RX_REQUEST: bump(&n->requests); break;
    case OMNI_CAN_RX_SYNC: bump(&n->syncs); break;
    case OMNI_CAN_RX_DRIBBLER: /* the caller's: a team's inputs */
    case OMNI_CAN_RX_KICK: break;
    case OMNI_CAN_RX_FOREIGN: bump(&n->foreign); break;
    case OMNI_CAN_RX_ERR_UNKNOWN: bump(&n->err_unknown); bump(&n->rx_errors); break;
    case OMNI_CAN_RX_ERR_LENGTH: bump(&n->err_length); bump(&n->rx_errors); break;
    case OMNI_CAN_RX_ERR_EXTENDED: bump(&n->err_extended); bump(&n->rx_errors); break;
    default: bump(&n->err_value); bump(&n->rx_errors); break;
    }
    return kind;
}

int omni_can_node_update(omni_can_node *n, const omni_model *m, const omni_state *s,
                         omni_inputs *in)
{
    (void)m;
    if (!n->watchdog_armed || n->timeout_steps == 0 ||
        s->step - n->last_command_step < n->timeout_steps)
        return 0;
    zero_setpoint(in);
    n->watchdog_armed = 0;
    bump(&n->watchdog_trips);
    return 1;
}

int omni_can_node_due(const omni_can_node *n, const omni_state *s)
{
    return s->step > 0 && s->step % n->period_steps == 0;
}

void omni_can_node_telemetry(const omni_can_node *n, const omni_model *m, const omni_state *s,
                             const omni_outputs *o, int msg, omni_can_frame *f)
{
    omni_can_telemetry(m, s, o, msg, n->node, n->rx_errors, f);
}

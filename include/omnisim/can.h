/* SPDX-License-Identifier: MIT */
/*
 * omnisim CAN profile: the default messages (omnisim.dbc, docs/serve.md) as a pure
 * codec, and the simulator's side of a CAN node (set-points in, watchdog,
 * error counting, which telemetry is due), for the CLI's `serve` and for a
 * microcontroller that speaks the same profile.
 *
 * Classic CAN, 11-bit identifiers, little-endian integers. A message's ID is
 * its base plus the node id n (0..15), except Sync (0x080, shared by all
 * nodes). The message table below is the one source of the profile: the
 * encoder, the decoder and the DBC file (`omnisim serve --dbc`) read it.
 *
 * Memory: nothing here allocates, keeps mutable static data, does I/O or
 * reads a clock. Every function is O(1) and reentrant.
 */
#ifndef OMNISIM_CAN_H
#define OMNISIM_CAN_H

#include <stdint.h>

#include "model.h"
#include "scalar.h"

#ifdef __cplusplus
extern "C" {
#endif

#define OMNI_CAN_NODE_MAX 15u     /* node ids are 0..15 */
#define OMNI_CAN_MAX_SIGNALS 4    /* signals per message at most */
#define OMNI_CAN_WHEELS 4         /* wheels a frame carries (wheels 5, 6 are not sent) */

/* omni_can_frame.flags */
#define OMNI_CAN_FLAG_EXT 0x01u /* 29-bit identifier */
#define OMNI_CAN_FLAG_RTR 0x02u /* remote transmission request (no data) */

/* One classic CAN frame. */
typedef struct {
    uint32_t id;     /* 11-bit, or 29-bit with OMNI_CAN_FLAG_EXT */
    uint8_t dlc;     /* 0..8: data bytes (requested length for RTR) */
    uint8_t flags;   /* OMNI_CAN_FLAG_* */
    uint8_t data[8]; /* bytes past dlc are zero in frames this codec makes */
} omni_can_frame;

/* The messages, in table order. Received by the simulator first, then the
 * telemetry in the order a periodic burst sends it, then the commands of a
 * team's dribbler and kicker (received; after the telemetry so that the
 * earlier values stay what they were). */
enum omni_can_msg {
    OMNI_CAN_WHEEL_SPEED_CMD = 0, /* 0x110+n: Wheel1..Wheel4, rad/s */
    OMNI_CAN_VELOCITY_CMD = 1,    /* 0x120+n: Vx, Vy (m/s), Omega (rad/s) in L */
    OMNI_CAN_DRIVE_CONTROL = 2,   /* 0x130+n: Command 0 disable, 1 enable, 2 reset pose */
    OMNI_CAN_REQUEST = 3,         /* 0x1F0+n: Message = low byte of a telemetry ID */
    OMNI_CAN_SYNC = 4,            /* 0x080: lockstep clock tick */
    OMNI_CAN_WHEEL_SPEED = 5,     /* 0x140+n: Wheel1..Wheel4, rad/s, as measured */
    OMNI_CAN_MOTOR_CURRENT = 6,   /* 0x150+n: Motor1..Motor4, A */
    OMNI_CAN_MOTOR_VOLTAGE = 7,   /* 0x160+n: Motor1..Motor4, V */
    OMNI_CAN_POSE = 8,            /* 0x170+n: X, Y (m), Heading (rad, (-pi, pi]) */
    OMNI_CAN_TWIST = 9,           /* 0x180+n: Vx, Vy (m/s), Omega (rad/s) */
    OMNI_CAN_WHEEL_SLIP = 10,     /* 0x190+n: Wheel1..Wheel4, m/s */
    OMNI_CAN_STATUS = 11,         /* 0x1A0+n: SimTime (s), Flags, RxErrors */
    OMNI_CAN_DRIBBLER_CMD = 12,   /* 0x1B0+n: On (0 off, 1 on) */
    OMNI_CAN_KICK_CMD = 13,       /* 0x1C0+n: Impulse (N s, > 0): fire the kicker once */
    OMNI_CAN_MSG_COUNT = 14
};
#define OMNI_CAN_TELEMETRY_FIRST OMNI_CAN_WHEEL_SPEED
#define OMNI_CAN_TELEMETRY_COUNT 7

/* Status.Flags bits past the model's OMNI_FLAG_* (bits 0..3): a team's robot's. */
#define OMNI_CAN_STATUS_HOLDING 0x10u    /* its dribbler holds the ball */
#define OMNI_CAN_STATUS_RECHARGING 0x20u /* its kicker fired and cannot fire again yet */

/* DriveControl.Command values. */
#define OMNI_CAN_DRIVE_DISABLE 0u
#define OMNI_CAN_DRIVE_ENABLE 1u
#define OMNI_CAN_DRIVE_RESET_POSE 2u

/* One signal: an integer of `bits` bits at bit `start` (little-endian, byte
 * aligned in this profile); physical value = raw * scale. */
typedef struct {
    const char *name;  /* as in the DBC: "Vx", "Wheel1" */
    const char *unit;  /* "m/s", "" for none */
    uint8_t start;     /* first bit, little-endian numbering */
    uint8_t bits;      /* 8, 16 or 32 */
    uint8_t is_signed; /* two's complement */
    omni_real scale;   /* physical unit per count */
} omni_can_signal_info;

typedef struct {
    const char *name;        /* as in the DBC: "VelocityCmd" */
    uint16_t base;           /* ID for node 0 (Sync: the ID) */
    uint8_t per_node;        /* 1: ID = base + node; 0: one ID for all nodes */
    uint8_t to_sim;          /* 1: received by the simulator; 0: telemetry it sends */
    uint8_t length;          /* DLC */
    uint8_t signal_count;
    omni_can_signal_info signal[OMNI_CAN_MAX_SIGNALS];
    const char *comment;     /* one line, for the DBC */
} omni_can_msg_info;

/* The profile: OMNI_CAN_MSG_COUNT entries indexed by enum omni_can_msg. */
#define omni_can_msgs OMNI_ABI(omni_can_msgs)
extern const omni_can_msg_info omni_can_msgs[OMNI_CAN_MSG_COUNT];

/* The 11-bit ID of message msg for node; 0 for a bad msg index. */
#define omni_can_id OMNI_ABI(omni_can_id)
uint32_t omni_can_id(int msg, unsigned node);

/* The message an 11-bit ID means for node, or -1 if none. */
#define omni_can_msg_of_id OMNI_ABI(omni_can_msg_of_id)
int omni_can_msg_of_id(uint32_t id, unsigned node);

/* Packs value[0..signal_count-1] (physical units) into a data frame of
 * message msg for node: raw = value / scale rounded to nearest (halves away
 * from zero), saturated at the integer's limits; NaN packs as 0. */
#define omni_can_pack OMNI_ABI(omni_can_pack)
void omni_can_pack(int msg, unsigned node, const omni_real value[], omni_can_frame *f);

/* Unpacks the signals of message msg from f->data (which must hold the
 * message's length) into value[0..signal_count-1], physical units. */
#define omni_can_unpack OMNI_ABI(omni_can_unpack)
void omni_can_unpack(int msg, const omni_can_frame *f, omni_real value[]);

/* Heading wrapped to (-pi, pi]. */
#define omni_can_wrap_angle OMNI_ABI(omni_can_wrap_angle)
omni_real omni_can_wrap_angle(omni_real a);

/* Fills f with telemetry message msg (OMNI_CAN_TELEMETRY_FIRST..) for node,
 * from a state and the outputs omni_observe() gave for it. rx_errors goes
 * into Status (saturated at 255). Wheels past the model's count read 0. */
#define omni_can_telemetry OMNI_ABI(omni_can_telemetry)
void omni_can_telemetry(const omni_model *m, const omni_state *s, const omni_outputs *o,
                        int msg, unsigned node, uint32_t rx_errors, omni_can_frame *f);

/* ---- decoding received frames ------------------------------------------- */

enum omni_can_rx_kind {
    OMNI_CAN_RX_WHEEL_SPEED_CMD = 1, /* value[0..3]: wheel speeds, rad/s */
    OMNI_CAN_RX_VELOCITY_CMD = 2,    /* value[0..2]: vx, vy, omega */
    OMNI_CAN_RX_DRIVE_CONTROL = 3,   /* command: OMNI_CAN_DRIVE_* */
    OMNI_CAN_RX_REQUEST = 4,         /* request: telemetry msg index (a Request or an RTR) */
    OMNI_CAN_RX_SYNC = 5,
    OMNI_CAN_RX_DRIBBLER = 6,        /* command: 0 off, 1 on */
    OMNI_CAN_RX_KICK = 7,            /* value[0]: the kick's impulse, N s */
    OMNI_CAN_RX_FOREIGN = 0,         /* not for this node: a command to another node of the
                                        profile, or another node's telemetry; not an error */
    OMNI_CAN_RX_ERR_UNKNOWN = -1,    /* unknown 11-bit ID (also RTR of a non-telemetry ID,
                                        and this node's own telemetry IDs sent by someone else) */
    OMNI_CAN_RX_ERR_LENGTH = -2,     /* known ID, wrong DLC */
    OMNI_CAN_RX_ERR_EXTENDED = -3,   /* 29-bit ID: the profile has none */
    OMNI_CAN_RX_ERR_VALUE = -4       /* known ID and length, value out of its range
                                        (Command > 2, Request for no telemetry message,
                                        On > 1, Impulse 0) */
};

typedef struct {
    int kind;                            /* enum omni_can_rx_kind */
    int msg;                             /* enum omni_can_msg of the ID, -1 if none */
    omni_real value[OMNI_CAN_MAX_SIGNALS]; /* set-points, physical units */
    unsigned command;                    /* DriveControl.Command, DribblerCmd.On */
    int request;                         /* telemetry msg index to send now */
} omni_can_rx;

/* Decodes a received frame for node into *rx; returns rx->kind. Sync is
 * accepted with DLC 0 or 1 (a CANopen SYNC counter byte); other messages
 * need exactly their length. RTR frames with a telemetry ID of node are
 * requests; any other RTR is OMNI_CAN_RX_ERR_UNKNOWN. */
#define omni_can_decode OMNI_ABI(omni_can_decode)
int omni_can_decode(const omni_can_frame *f, unsigned node, omni_can_rx *rx);

/* ---- the simulator's CAN node ---------------------------------------------
 *
 * What a motor controller board does with the profile: applies set-points to
 * the model's inputs, counts bad frames, runs the command watchdog and says
 * when periodic telemetry is due. All times are simulated time (model
 * steps), so a lockstep run is deterministic.
 *
 * Use per model step k (state at t_k):
 *     for each frame received:  omni_can_node_receive(&node, &m, &s, &in, &f, &rx)
 *     omni_can_node_update(&node, &m, &s, &in);      // watchdog
 *     omni_control(); omni_observe(); omni_advance(); // state now at t_k+1
 *     if (omni_can_node_due(&node, &s)) { omni_observe(); send
 *         omni_can_node_telemetry() for each telemetry message }
 */

typedef struct {
    unsigned node;              /* 0..15 */
    uint64_t period_steps;      /* telemetry every this many model steps (>= 1) */
    uint64_t timeout_steps;     /* watchdog: zero set-point after this many steps
                                   without a set-point message; 0 = off */
    uint64_t last_command_step; /* step of the last set-point message */
    int watchdog_armed;         /* a set-point is held that the watchdog guards */

    /* counters, saturating at UINT32_MAX */
    uint32_t rx_frames;     /* every frame given to omni_can_node_receive */
    uint32_t rx_errors;     /* the sum of the four below (Status.RxErrors saturates at 255) */
    uint32_t err_unknown;
    uint32_t err_length;
    uint32_t err_extended;
    uint32_t err_value;
    uint32_t foreign;       /* frames for other nodes */
    uint32_t commands;      /* set-point messages applied */
    uint32_t drive_controls;
    uint32_t requests;      /* Request messages and RTR frames */
    uint32_t syncs;
    uint32_t watchdog_trips;
} omni_can_node;

/* Sets up a node: node id 0..15, telemetry period (s, rounded to a whole
 * number of model steps, at least one), watchdog timeout (s, 0 = off, else
 * rounded up to whole steps). Returns OMNI_OK or OMNI_ERR_PARAM (bad node id,
 * period or timeout non-finite or negative, period 0). */
#define omni_can_node_init OMNI_ABI(omni_can_node_init)
int omni_can_node_init(omni_can_node *n, const omni_model *m, unsigned node, omni_real period,
                       omni_real timeout);

/* Handles one received frame at the state's time: a set-point message sets
 * in->frame and in->setpoint (WheelSpeedCmd: wheels past the fourth get 0)
 * and feeds the watchdog; DriveControl disables (coast, set-point zeroed),
 * enables, or resets the pose in *s to the origin; Request, RTR and Sync are
 * only reported (the caller sends or steps), and so are DribblerCmd and
 * KickCmd (the caller holds the team's inputs). Bad frames are counted. Returns
 * the kind, with the details in *rx (rx may not be NULL). */
#define omni_can_node_receive OMNI_ABI(omni_can_node_receive)
int omni_can_node_receive(omni_can_node *n, const omni_model *m, omni_state *s, omni_inputs *in,
                          const omni_can_frame *f, omni_can_rx *rx);

/* The watchdog, before the step at the state's time: if no set-point message
 * came for timeout_steps, zeroes the set-point (same frame) and returns 1 (once
 * per silence); else 0. */
#define omni_can_node_update OMNI_ABI(omni_can_node_update)
int omni_can_node_update(omni_can_node *n, const omni_model *m, const omni_state *s,
                         omni_inputs *in);

/* 1 if periodic telemetry is due at the state's time (every period_steps,
 * not at t = 0). */
#define omni_can_node_due OMNI_ABI(omni_can_node_due)
int omni_can_node_due(const omni_can_node *n, const omni_state *s);

/* omni_can_telemetry for this node, with its RxErrors. */
#define omni_can_node_telemetry OMNI_ABI(omni_can_node_telemetry)
void omni_can_node_telemetry(const omni_can_node *n, const omni_model *m, const omni_state *s,
                             const omni_outputs *o, int msg, omni_can_frame *f);

#ifdef __cplusplus
}
#endif

#endif

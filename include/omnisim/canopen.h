/* SPDX-License-Identifier: MIT */
/*
 * CANopen servo drives: one simulated wheel as a CiA 301 node with the CiA 402
 * drive profile (docs/cia402.md), for `omnisim serve --profile cia402` and for
 * a firmware test harness that talks to the drives itself.
 *
 * One omni_co_drive per wheel, in caller-owned memory: its object dictionary
 * (the values, in an EPOS4's units: rpm at the motor shaft, rpm/s, encoder
 * increments, per mille of the rated torque and current), the NMT and CiA 402
 * states, the SDO server's transfer and the PDOs' bookkeeping. The object
 * table (omni_co_object_at) is the one source of the dictionary: the SDO
 * server, the PDO mapping checks and the EDS file read it.
 *
 * Time is the caller's: every call that needs it takes now_us, a monotonic
 * count of microseconds (the bus's clock, which the caller chooses). Frames
 * the drive sends go to a caller-owned omni_co_tx. Nothing here allocates,
 * keeps mutable static data, does I/O or reads a clock.
 *
 * The order of calls, per model step (the CLI's serve loop does this):
 *   omni_co_drive_inputs    the wheel's drive mode and set-point into omni_inputs
 *   omni_control, omni_advance
 *   omni_co_drive_observe   the actual values from the new state
 *   omni_co_drive_tick      heartbeats, timeouts, event-driven TPDOs
 * and for every frame from the bus omni_co_drive_receive; after a SYNC (and,
 * in lockstep, after the steps it asks for) omni_co_drive_sync_tpdos.
 */
#ifndef OMNISIM_CANOPEN_H
#define OMNISIM_CANOPEN_H

#include <stdint.h>

#include "can.h"
#include "model.h"
#include "scalar.h"

#ifdef __cplusplus
extern "C" {
#endif

#define OMNI_CO_NODE_MAX 127u   /* node ids are 1..127 */
#define OMNI_CO_PDOS 4          /* RPDOs and TPDOs, each */
#define OMNI_CO_PDO_ENTRIES 8   /* mapping entries per PDO */
#define OMNI_CO_TX_MAX 12       /* frames one call may send, at most */
#define OMNI_CO_SDO_BUFFER 64   /* bytes of the longest object */

/* NMT states, as the heartbeat reports them. */
enum omni_co_nmt {
    OMNI_CO_NMT_INITIALISING = 0x00,
    OMNI_CO_NMT_STOPPED = 0x04,
    OMNI_CO_NMT_OPERATIONAL = 0x05,
    OMNI_CO_NMT_PRE_OPERATIONAL = 0x7F
};

/* CiA 402 states of the drive (the statusword shows them). */
enum omni_co_state {
    OMNI_CO_NOT_READY_TO_SWITCH_ON = 0,
    OMNI_CO_SWITCH_ON_DISABLED,
    OMNI_CO_READY_TO_SWITCH_ON,
    OMNI_CO_SWITCHED_ON,
    OMNI_CO_OPERATION_ENABLED,
    OMNI_CO_QUICK_STOP_ACTIVE,
    OMNI_CO_FAULT_REACTION_ACTIVE,
    OMNI_CO_FAULT
};

/* Modes of operation (0x6060). */
#define OMNI_CO_MODE_PV 3   /* profile velocity */
#define OMNI_CO_MODE_CSV 9  /* cyclic synchronous velocity */
#define OMNI_CO_MODE_CST 10 /* cyclic synchronous torque */

/* Emergency error codes the drive sends (CiA 301, CiA 402). */
#define OMNI_CO_EMCY_RESET 0x0000u          /* error reset or no error */
#define OMNI_CO_EMCY_SOFTWARE 0x6100u       /* the simulation diverged */
#define OMNI_CO_EMCY_HEARTBEAT 0x8130u      /* the master's heartbeat was missed */
#define OMNI_CO_EMCY_PDO_LENGTH 0x8210u     /* an RPDO shorter than its mapping */
#define OMNI_CO_EMCY_PDO_TOO_LONG 0x8220u   /* an RPDO longer than its mapping */
#define OMNI_CO_EMCY_SYNC_LENGTH 0x8240u    /* a SYNC of more than one byte */
#define OMNI_CO_EMCY_SYNC_TIMEOUT 0x8250u   /* no SYNC (no cyclic set-point) for the timeout */

/* SDO abort codes (CiA 301). */
#define OMNI_CO_ABORT_TOGGLE 0x05030000u
#define OMNI_CO_ABORT_COMMAND 0x05040001u
#define OMNI_CO_ABORT_WRITE_ONLY 0x06010001u
#define OMNI_CO_ABORT_READ_ONLY 0x06010002u
#define OMNI_CO_ABORT_NO_OBJECT 0x06020000u
#define OMNI_CO_ABORT_NOT_MAPPABLE 0x06040041u
#define OMNI_CO_ABORT_PDO_TOO_LONG 0x06040042u
#define OMNI_CO_ABORT_LENGTH 0x06070010u
#define OMNI_CO_ABORT_NO_SUB 0x06090011u
#define OMNI_CO_ABORT_RANGE 0x06090030u
#define OMNI_CO_ABORT_GENERAL 0x08000000u
#define OMNI_CO_ABORT_STATE 0x08000022u

/* ---- the object dictionary, as a table --------------------------------- */

/* CANopen data types (CiA 301 codes). */
enum omni_co_type {
    OMNI_CO_INTEGER8 = 0x02,
    OMNI_CO_INTEGER16 = 0x03,
    OMNI_CO_INTEGER32 = 0x04,
    OMNI_CO_UNSIGNED8 = 0x05,
    OMNI_CO_UNSIGNED16 = 0x06,
    OMNI_CO_UNSIGNED32 = 0x07,
    OMNI_CO_VISIBLE_STRING = 0x09
};

enum omni_co_access { OMNI_CO_RO, OMNI_CO_RW, OMNI_CO_WO, OMNI_CO_CONST };

/* omni_co_object.pdo */
#define OMNI_CO_MAP_RPDO 0x01u
#define OMNI_CO_MAP_TPDO 0x02u

/* EDS object types. */
#define OMNI_CO_VAR 7
#define OMNI_CO_ARRAY 8
#define OMNI_CO_RECORD 9

/* One entry (an index and sub-index) of the dictionary. */
typedef struct {
    uint16_t index;
    uint8_t sub;
    uint8_t object;       /* OMNI_CO_VAR, _ARRAY or _RECORD: the kind of its index */
    uint8_t type;         /* enum omni_co_type */
    uint8_t access;       /* enum omni_co_access */
    uint8_t pdo;          /* OMNI_CO_MAP_* it may be mapped into */
    uint8_t node_relative;/* the default is $NODEID plus default_value */
    uint8_t from_model;   /* the default comes from the scenario (rated current and
                             torque, encoder increments): read it from a drive */
    const char *name;     /* the entry's name (for sub 0 of an array or record: the object's) */
    const char *unit;     /* "rpm", "ms", "" */
    int64_t low, high;    /* the range a write must lie in */
    int64_t default_value;/* what the drive starts with (for a node at $NODEID 0) */
    const char *text;     /* a VISIBLE_STRING's value, else NULL */
} omni_co_object;

/* The number of entries, and entry k (0-based, sorted by index and sub-index). */
#define omni_co_object_count OMNI_ABI(omni_co_object_count)
int omni_co_object_count(void);
#define omni_co_object_at OMNI_ABI(omni_co_object_at)
const omni_co_object *omni_co_object_at(int k);
/* The entry of index:sub, or NULL; *index_exists says whether the index is there. */
#define omni_co_object_find OMNI_ABI(omni_co_object_find)
const omni_co_object *omni_co_object_find(uint16_t index, uint8_t sub, int *index_exists);
/* Bytes of a value of the type (0 for a string). */
#define omni_co_type_size OMNI_ABI(omni_co_type_size)
int omni_co_type_size(int type);

/* ---- one drive ----------------------------------------------------------- */

typedef struct {
    uint32_t cob_id;    /* bit 31: not valid */
    uint8_t type;       /* transmission type */
    uint16_t inhibit;   /* 100 us (TPDO) */
    uint16_t event_ms;  /* event timer (TPDO) */
    uint8_t count;      /* mapping entries in use */
    uint32_t map[OMNI_CO_PDO_ENTRIES]; /* index << 16 | sub << 8 | bits */
} omni_co_pdo;

typedef struct {
    /* The dictionary's values (docs/cia402.md has the table). */
    uint32_t device_type;          /* 0x1000 */
    uint8_t error_register;        /* 0x1001 */
    uint32_t cob_sync;             /* 0x1005 */
    uint32_t cob_emcy;             /* 0x1014 */
    uint32_t hb_consumer;          /* 0x1016:01, node << 16 | ms */
    uint16_t hb_producer_ms;       /* 0x1017 */
    uint32_t vendor, product, revision, serial; /* 0x1018 */
    uint32_t sdo_rx_cob, sdo_tx_cob;            /* 0x1200 */
    omni_co_pdo rpdo[OMNI_CO_PDOS]; /* 0x1400.., 0x1600.. */
    omni_co_pdo tpdo[OMNI_CO_PDOS]; /* 0x1800.., 0x1A00.. */
    uint8_t dribbler_on;           /* 0x2100, a team's robot's dribbler: 0 off, 1 on */
    uint16_t kick_impulse;         /* 0x2101, mN s: a kick to fire (the caller takes it and
                                      sets it back to 0); 0 none */
    uint16_t error_code;           /* 0x603F */
    uint16_t controlword;          /* 0x6040 */
    uint16_t statusword;           /* 0x6041 */
    int16_t quick_stop_option;     /* 0x605A */
    int8_t mode;                   /* 0x6060 */
    int8_t mode_display;           /* 0x6061 */
    int32_t position_actual;       /* 0x6064, increments */
    int32_t velocity_demand;       /* 0x606B, rpm */
    int32_t velocity_actual;       /* 0x606C, rpm */
    uint16_t velocity_window;      /* 0x606D, rpm */
    uint16_t velocity_window_ms;   /* 0x606E */
    int16_t target_torque;         /* 0x6071, per mille of 0x6076 */
    uint16_t max_torque;           /* 0x6072, per mille of 0x6076 */
    uint32_t rated_current;        /* 0x6075, mA */
    uint32_t rated_torque;         /* 0x6076, mN m */
    int16_t torque_actual;         /* 0x6077, per mille */
    int16_t current_actual;        /* 0x6078, per mille */
    uint32_t max_profile_velocity; /* 0x607F, rpm */
    uint32_t profile_accel;        /* 0x6083, rpm/s */
    uint32_t profile_decel;        /* 0x6084, rpm/s */
    uint32_t quick_stop_decel;     /* 0x6085, rpm/s */
    uint32_t encoder_increments;   /* 0x608F:01, per motor revolution */
    uint32_t motor_revolutions;    /* 0x608F:02 */
    uint32_t velocity_unit;        /* 0x60A9 */
    int32_t target_velocity;       /* 0x60FF, rpm */
    uint32_t supported_modes;      /* 0x6502 */

    /* Which node and wheel, and the model's constants it converts with. */
    uint8_t node_id;
    int wheel;                  /* 0-based */
    omni_real gear_ratio;       /* motor turns per wheel turn */
    omni_real kt;               /* N m/A */
    omni_real dt;               /* s, one model step */
    omni_real supply;           /* V, the driver's limit */
    omni_real current_limit;    /* A, 0: none */
    uint32_t rated_current_default, rated_torque_default, increments_default;
    uint64_t sync_timeout_us;   /* no SYNC for this long in CSV/CST faults; 0: off */

    /* States. */
    uint8_t nmt;                /* enum omni_co_nmt */
    uint8_t state;              /* enum omni_co_state */
    uint8_t fault_pending;      /* fault reaction active: FAULT at the next step */
    uint8_t target_reached;     /* statusword bit 10 */
    uint8_t limit_active;       /* statusword bit 11 */
    omni_real demand;           /* rpm, the ramped velocity demand */
    uint64_t in_window_steps;   /* steps the velocity has been within the window */

    /* Time keeping, in the caller's microseconds. */
    uint64_t now_us;            /* of the last call that gave a time */
    uint64_t hb_next_us;        /* next heartbeat */
    uint64_t master_hb_us;      /* last heartbeat of the consumed node */
    int master_hb_seen;         /* monitoring: started by its first heartbeat */
    uint64_t last_sync_us;
    uint8_t sync_counter[OMNI_CO_PDOS]; /* SYNCs since each TPDO's last */

    /* RPDOs: a synchronous one's data wait for the next SYNC. */
    uint8_t rpdo_pending[OMNI_CO_PDOS];
    uint8_t rpdo_data[OMNI_CO_PDOS][8];
    /* TPDOs: what was sent last, and when. */
    uint8_t tpdo_sent[OMNI_CO_PDOS];
    uint8_t tpdo_last[OMNI_CO_PDOS][8];
    uint64_t tpdo_last_us[OMNI_CO_PDOS];

    /* The SDO server's segmented transfer. */
    struct {
        uint8_t active;         /* 0 none, 1 download, 2 upload */
        uint8_t toggle;
        uint16_t index;
        uint8_t sub;
        uint32_t size, offset;
        uint8_t buffer[OMNI_CO_SDO_BUFFER];
    } sdo;

    /* Counters. */
    uint32_t rx_frames, nmt_commands, sdo_requests, sdo_aborts, rpdos, syncs, heartbeats_in;
    uint32_t tx_frames, emcys, faults;
    uint32_t foreign;           /* frames for other nodes or nobody: not ours */
    uint32_t err_length;        /* our COB-IDs with a wrong length */
    uint32_t err_value;         /* RPDO values out of range, ignored */
} omni_co_drive;

/* Frames one call sends. */
typedef struct {
    int count;
    omni_can_frame frame[OMNI_CO_TX_MAX];
} omni_co_tx;

/* What a received frame was. */
enum omni_co_rx {
    OMNI_CO_RX_NONE = 0,    /* not for this drive (or ignored) */
    OMNI_CO_RX_NMT,
    OMNI_CO_RX_SYNC,
    OMNI_CO_RX_SDO,
    OMNI_CO_RX_RPDO,
    OMNI_CO_RX_HEARTBEAT,   /* of the node its consumer watches */
    OMNI_CO_RX_ERROR        /* ours, but malformed: counted */
};

/* Settings from the scenario. */
typedef struct {
    unsigned node_id;         /* 1..127 */
    int wheel;                /* 0-based, < m->n */
    uint64_t sync_timeout_us; /* 0: no SYNC watchdog */
} omni_co_config;

/* Sets the dictionary to its defaults for wheel cfg->wheel of m; the drive
 * is INITIALISING until omni_co_drive_boot. Returns OMNI_OK, or OMNI_ERR_PARAM
 * for a node id or wheel out of range. */
#define omni_co_drive_init OMNI_ABI(omni_co_drive_init)
int omni_co_drive_init(omni_co_drive *d, const omni_model *m, const omni_co_config *cfg);

/* Boot-up: the boot-up frame, PRE-OPERATIONAL, SWITCH ON DISABLED. */
#define omni_co_drive_boot OMNI_ABI(omni_co_drive_boot)
void omni_co_drive_boot(omni_co_drive *d, uint64_t now_us, omni_co_tx *tx);

/* A frame from the bus (frames the drive sent itself are not given back).
 * Replies (SDO, boot-up after a reset, EMCY) go to tx. Returns enum omni_co_rx. */
#define omni_co_drive_receive OMNI_ABI(omni_co_drive_receive)
int omni_co_drive_receive(omni_co_drive *d, const omni_can_frame *f, uint64_t now_us,
                          omni_co_tx *tx);

/* The synchronous TPDOs due at the SYNC just received. */
#define omni_co_drive_sync_tpdos OMNI_ABI(omni_co_drive_sync_tpdos)
void omni_co_drive_sync_tpdos(omni_co_drive *d, omni_co_tx *tx);

/* Before a model step: sets in->drive[], in->setpoint[] (wheel frame) and
 * in->current_set[] of the drive's wheel, and advances the profile ramp by
 * one step. in->frame must be OMNI_FRAME_WHEELS. */
#define omni_co_drive_inputs OMNI_ABI(omni_co_drive_inputs)
void omni_co_drive_inputs(omni_co_drive *d, omni_inputs *in);

/* After a model step: the actual values (position, velocity, torque,
 * current), target reached, the end of a quick stop or a fault reaction. */
#define omni_co_drive_observe OMNI_ABI(omni_co_drive_observe)
void omni_co_drive_observe(omni_co_drive *d, const omni_state *s, const omni_outputs *out);

/* Heartbeat producer and consumer, the SYNC watchdog, and the event-driven
 * TPDOs (on change, inhibit time, event timer). */
#define omni_co_drive_tick OMNI_ABI(omni_co_drive_tick)
void omni_co_drive_tick(omni_co_drive *d, uint64_t now_us, omni_co_tx *tx);

/* A fault from outside the protocol (the simulation diverged): fault
 * reaction, then FAULT, with its EMCY. */
#define omni_co_drive_fault OMNI_ABI(omni_co_drive_fault)
void omni_co_drive_fault(omni_co_drive *d, uint16_t code, omni_co_tx *tx);

/* The value of index:sub as an SDO upload gives it (little-endian, at most
 * OMNI_CO_SDO_BUFFER bytes, the length in *size). Returns 0 or the abort code. */
#define omni_co_drive_upload OMNI_ABI(omni_co_drive_upload)
uint32_t omni_co_drive_upload(const omni_co_drive *d, uint16_t index, uint8_t sub, uint8_t *buf,
                              int *size);

/* Writes index:sub as an SDO download would (same checks and effects; the
 * frames it causes, such as an EMCY after a fault reset, go to tx). Returns 0
 * or the abort code. */
#define omni_co_drive_download OMNI_ABI(omni_co_drive_download)
uint32_t omni_co_drive_download(omni_co_drive *d, uint16_t index, uint8_t sub, const uint8_t *buf,
                                int size, omni_co_tx *tx);

/* The state's name as python canopen spells it ("OPERATION ENABLED"). */
#define omni_co_state_name OMNI_ABI(omni_co_state_name)
const char *omni_co_state_name(int state);

#ifdef __cplusplus
}
#endif

#endif

/* SPDX-License-Identifier: MIT */
/* A wheel as a CANopen servo drive: the object table, NMT, the SDO server,
 * PDOs, SYNC, heartbeat, EMCY and the CiA 402 state machine (canopen.h). */
#include <stddef.h>
#include <string.h>

#include "omnisim/canopen.h"
#include "omnisim/omnisim.h"

#define RPM_PER_RAD_S OMNI_R(9.549296585513720)  /* 60 / (2 pi) */
#define RAD_S_PER_RPM OMNI_R(0.10471975511965977) /* 2 pi / 60 */

#define COB_INVALID 0x80000000u /* PDO, EMCY COB-ID: not valid */
#define COB_NO_RTR 0x40000000u  /* PDO COB-ID: no RTR allowed; SYNC: we would produce */
#define COB_EXTENDED 0x20000000u

/* Controlword bits and commands (CiA 402). */
#define CW_HALT 0x0100u
#define CW_FAULT_RESET 0x0080u

/* Statusword bits. */
#define SW_READY 0x0001u
#define SW_SWITCHED_ON 0x0002u
#define SW_OPERATION_ENABLED 0x0004u
#define SW_FAULT 0x0008u
#define SW_VOLTAGE_ENABLED 0x0010u
#define SW_QUICK_STOP 0x0020u /* 1: not in quick stop */
#define SW_SWITCH_ON_DISABLED 0x0040u
#define SW_REMOTE 0x0200u
#define SW_TARGET_REACHED 0x0400u
#define SW_INTERNAL_LIMIT 0x0800u
#define SW_FOLLOWS_COMMAND 0x1000u /* CSV, CST: the drive follows the set-point */

/* Error register bits (0x1001). */
#define ER_GENERIC 0x01u
#define ER_COMMUNICATION 0x10u

/* What a write does besides storing the value. */
enum hook {
    H_NONE = 0,
    H_CONTROLWORD,
    H_MODE,
    H_QUICK_STOP_OPTION,
    H_HB_PRODUCER,
    H_HB_CONSUMER,
    H_COB_SYNC,
    H_COB_EMCY,
    H_RPDO_COB,
    H_RPDO_TYPE,
    H_TPDO_COB,
    H_TPDO_TYPE,
    H_TPDO_INHIBIT,
    H_RMAP_COUNT,
    H_RMAP_ENTRY,
    H_TMAP_COUNT,
    H_TMAP_ENTRY
};

#define NO_STORE 0xFFFFu

typedef struct {
    omni_co_object o;
    uint16_t offset; /* of the value in omni_co_drive, NO_STORE for a constant */
    uint8_t hook;    /* enum hook */
    uint8_t pdo;     /* the PDO (0..3) of a PDO hook */
} entry;

#define OFF(field) ((uint16_t)offsetof(omni_co_drive, field))
#define U8_MAX_ 0xFF
#define U16_MAX_ 0xFFFF
#define U32_MAX_ 0xFFFFFFFFLL
#define I32_MIN_ (-2147483647LL - 1)
#define I32_MAX_ 2147483647LL

/* One entry: index, sub, object kind, name, type, access, PDO, unit, range,
 * default, then where it lives and what a write does. */
#define ENT(idx, sb, kind, nm, ty, acc, map, un, lo, hi, def, field, hk)                        \
    {{idx, sb, kind, OMNI_CO_##ty, OMNI_CO_##acc, map, 0, 0, nm, un, lo, hi, def, NULL},         \
     OFF(field), hk, 0}
#define VAR(idx, nm, ty, acc, map, un, lo, hi, def, field, hk)                                   \
    ENT(idx, 0, OMNI_CO_VAR, nm, ty, acc, map, un, lo, hi, def, field, hk)
#define CONST_VAR(idx, kind, sb, nm, ty, def)                                                    \
    {{idx, sb, kind, OMNI_CO_##ty, OMNI_CO_CONST, 0, 0, 0, nm, "", def, def, def, NULL},           \
     NO_STORE, H_NONE, 0}
#define STRING(idx, nm, txt)                                                                     \
    {{idx, 0, OMNI_CO_VAR, OMNI_CO_VISIBLE_STRING, OMNI_CO_CONST, 0, 0, 0, nm, "", 0, 0, 0, txt}, \
     NO_STORE, H_NONE, 0}
/* A COB-ID of $NODEID + base. */
#define NODE_COB(idx, sb, kind, nm, base, field, hk, k)                                          \
    {{idx, sb, kind, OMNI_CO_UNSIGNED32, OMNI_CO_RW, 0, 1, 0, nm, "", 0, U32_MAX_, base, NULL},  \
     OFF(field), hk, k}
#define NODE_COB_RO(idx, sb, kind, nm, base, field)                                              \
    {{idx, sb, kind, OMNI_CO_UNSIGNED32, OMNI_CO_RO, 0, 1, 0, nm, "", 0, U32_MAX_, base, NULL},  \
     OFF(field), H_NONE, 0}
#define MODEL_VAR(idx, sb, kind, nm, acc, un, field)                                             \
    {{idx, sb, kind, OMNI_CO_UNSIGNED32, OMNI_CO_##acc, 0, 0, 1, nm, un, acc##_LOW, U32_MAX_, 0,  \
      NULL},                                                                                     \
     OFF(field), H_NONE, 0}
#define RW_LOW 1 /* a rated current or torque of 0 would divide by zero */
#define RO_LOW 0

#define PDO_ENTRY(idx, sb, nm, ty, acc, lo, hi, def, field, hk, k)                               \
    {{idx, sb, OMNI_CO_RECORD, OMNI_CO_##ty, OMNI_CO_##acc, 0, 0, 0, nm, "", lo, hi, def, NULL},  \
     OFF(field), hk, k}

#define RPDO_COMM(k, number, cob)                                                                        \
    CONST_VAR(0x1400 + k, OMNI_CO_RECORD, 0, "RPDO " number " communication parameter", UNSIGNED8,  \
              2),                                                                                \
        NODE_COB(0x1400 + k, 1, OMNI_CO_RECORD, "COB-ID used by RPDO", cob, rpdo[k].cob_id,      \
                 H_RPDO_COB, k),                                                                 \
        PDO_ENTRY(0x1400 + k, 2, "Transmission type", UNSIGNED8, RW, 0, U8_MAX_, 255,            \
                  rpdo[k].type, H_RPDO_TYPE, k)
#define TPDO_COMM(k, number, cob)                                                                        \
    CONST_VAR(0x1800 + k, OMNI_CO_RECORD, 0, "TPDO " number " communication parameter", UNSIGNED8,  \
              5),                                                                                \
        NODE_COB(0x1800 + k, 1, OMNI_CO_RECORD, "COB-ID used by TPDO", cob, tpdo[k].cob_id,      \
                 H_TPDO_COB, k),                                                                 \
        PDO_ENTRY(0x1800 + k, 2, "Transmission type", UNSIGNED8, RW, 0, U8_MAX_, 255,            \
                  tpdo[k].type, H_TPDO_TYPE, k),                                                 \
        PDO_ENTRY(0x1800 + k, 3, "Inhibit time", UNSIGNED16, RW, 0, U16_MAX_, 0,                 \
                  tpdo[k].inhibit, H_TPDO_INHIBIT, k),                                           \
        PDO_ENTRY(0x1800 + k, 5, "Event timer", UNSIGNED16, RW, 0, U16_MAX_, 10,                 \
                  tpdo[k].event_ms, H_NONE, k)
#define MAP(idx, pdo, k, nm, entries, m1, m2, hc, he)                                              \
    PDO_ENTRY(idx, 0, nm, UNSIGNED8, RW, 0, OMNI_CO_PDO_ENTRIES, entries, pdo[k].count, hc, k),    \
        PDO_ENTRY(idx, 1, "Mapping entry 1", UNSIGNED32, RW, 0, U32_MAX_, m1, pdo[k].map[0], he, \
                  k),                                                                            \
        PDO_ENTRY(idx, 2, "Mapping entry 2", UNSIGNED32, RW, 0, U32_MAX_, m2, pdo[k].map[1], he, \
                  k),                                                                            \
        PDO_ENTRY(idx, 3, "Mapping entry 3", UNSIGNED32, RW, 0, U32_MAX_, 0, pdo[k].map[2], he,  \
                  k),                                                                            \
        PDO_ENTRY(idx, 4, "Mapping entry 4", UNSIGNED32, RW, 0, U32_MAX_, 0, pdo[k].map[3], he,  \
                  k),                                                                            \
        PDO_ENTRY(idx, 5, "Mapping entry 5", UNSIGNED32, RW, 0, U32_MAX_, 0, pdo[k].map[4], he,  \
                  k),                                                                            \
        PDO_ENTRY(idx, 6, "Mapping entry 6", UNSIGNED32, RW, 0, U32_MAX_, 0, pdo[k].map[5], he,  \
                  k),                                                                            \
        PDO_ENTRY(idx, 7, "Mapping entry 7", UNSIGNED32, RW, 0, U32_MAX_, 0, pdo[k].map[6], he,  \
                  k),                                                                            \
        PDO_ENTRY(idx, 8, "Mapping entry 8", UNSIGNED32, RW, 0, U32_MAX_, 0, pdo[k].map[7], he, k)
#define RMAP(k, number, entries, m1, m2)                                                                   \
    MAP(0x1600 + k, rpdo, k, "RPDO " number " mapping parameter", entries, m1, m2, H_RMAP_COUNT,       \
        H_RMAP_ENTRY)
#define TMAP(k, number, entries, m1, m2)                                                                   \
    MAP(0x1A00 + k, tpdo, k, "TPDO " number " mapping parameter", entries, m1, m2, H_TMAP_COUNT,       \
        H_TMAP_ENTRY)

#define M_CONTROLWORD 0x60400010u
#define M_STATUSWORD 0x60410010u
#define RX OMNI_CO_MAP_RPDO
#define TX OMNI_CO_MAP_TPDO

/* Sorted by index and sub-index (omni_co_object_find bisects; a test checks
 * the order). PDOs are 0..3 in the arrays, 1..4 in their names. */
static const entry table[] = {
    CONST_VAR(0x1000, OMNI_CO_VAR, 0, "Device type", UNSIGNED32, 0x00020192),
    VAR(0x1001, "Error register", UNSIGNED8, RO, TX, "", 0, U8_MAX_, 0, error_register, H_NONE),
    VAR(0x1005, "COB-ID SYNC", UNSIGNED32, RW, 0, "", 0, U32_MAX_, 0x80, cob_sync, H_COB_SYNC),
    STRING(0x1008, "Manufacturer device name", "omnisim wheel drive (simulated, CiA 402)"),
    STRING(0x1009, "Manufacturer hardware version", "simulated"),
    STRING(0x100A, "Manufacturer software version", "omnisim " OMNISIM_VERSION),
    NODE_COB(0x1014, 0, OMNI_CO_VAR, "COB-ID EMCY", 0x80, cob_emcy, H_COB_EMCY, 0),
    CONST_VAR(0x1016, OMNI_CO_ARRAY, 0, "Consumer heartbeat time", UNSIGNED8, 1),
    ENT(0x1016, 1, OMNI_CO_ARRAY, "Consumer heartbeat time 1", UNSIGNED32, RW, 0, "", 0,
        0x00FFFFFF, 0, hb_consumer, H_HB_CONSUMER),
    VAR(0x1017, "Producer heartbeat time", UNSIGNED16, RW, 0, "ms", 0, U16_MAX_, 100,
        hb_producer_ms, H_HB_PRODUCER),
    CONST_VAR(0x1018, OMNI_CO_RECORD, 0, "Identity object", UNSIGNED8, 4),
    ENT(0x1018, 1, OMNI_CO_RECORD, "Vendor-ID", UNSIGNED32, RO, 0, "", 0, U32_MAX_, 0, vendor,
        H_NONE),
    ENT(0x1018, 2, OMNI_CO_RECORD, "Product code", UNSIGNED32, RO, 0, "", 0, U32_MAX_,
        0x4F4D4E49, product, H_NONE),
    ENT(0x1018, 3, OMNI_CO_RECORD, "Revision number", UNSIGNED32, RO, 0, "", 0, U32_MAX_,
        OMNI_ABI_VERSION, revision, H_NONE),
    {{0x1018, 4, OMNI_CO_RECORD, OMNI_CO_UNSIGNED32, OMNI_CO_RO, 0, 1, 0, "Serial number", "", 0,
      U32_MAX_, 0, NULL},
     OFF(serial), H_NONE, 0},
    CONST_VAR(0x1200, OMNI_CO_RECORD, 0, "SDO server parameter", UNSIGNED8, 2),
    NODE_COB_RO(0x1200, 1, OMNI_CO_RECORD, "COB-ID client to server", 0x600, sdo_rx_cob),
    NODE_COB_RO(0x1200, 2, OMNI_CO_RECORD, "COB-ID server to client", 0x580, sdo_tx_cob),
    RPDO_COMM(0, "1", 0x200),
    RPDO_COMM(1, "2", 0x300),
    RPDO_COMM(2, "3", 0x400),
    RPDO_COMM(3, "4", 0x500),
    RMAP(0, "1", 1, M_CONTROLWORD, 0),
    RMAP(1, "2", 2, M_CONTROLWORD, 0x60600008u),
    RMAP(2, "3", 2, M_CONTROLWORD, 0x60710010u),
    RMAP(3, "4", 2, M_CONTROLWORD, 0x60FF0020u),
    TPDO_COMM(0, "1", COB_NO_RTR | 0x180),
    TPDO_COMM(1, "2", COB_NO_RTR | 0x280),
    TPDO_COMM(2, "3", COB_NO_RTR | 0x380),
    TPDO_COMM(3, "4", COB_NO_RTR | 0x480),
    TMAP(0, "1", 1, M_STATUSWORD, 0),
    TMAP(1, "2", 2, M_STATUSWORD, 0x60610008u),
    TMAP(2, "3", 2, M_STATUSWORD, 0x60640020u),
    TMAP(3, "4", 2, M_STATUSWORD, 0x606C0020u),
    /* manufacturer-specific: a team's robot's dribbler and kicker (the
     * first drive's act; serve takes a kick and sets 0x2101 back to 0) */
    VAR(0x2100, "Dribbler on", UNSIGNED8, RW, RX, "", 0, 1, 0, dribbler_on, H_NONE),
    VAR(0x2101, "Kick impulse", UNSIGNED16, RW, RX, "mN s", 0, U16_MAX_, 0, kick_impulse, H_NONE),
    VAR(0x603F, "Error code", UNSIGNED16, RO, TX, "", 0, U16_MAX_, 0, error_code, H_NONE),
    VAR(0x6040, "Controlword", UNSIGNED16, RW, RX, "", 0, U16_MAX_, 0, controlword,
        H_CONTROLWORD),
    VAR(0x6041, "Statusword", UNSIGNED16, RO, TX, "", 0, U16_MAX_, 0, statusword, H_NONE),
    VAR(0x605A, "Quick stop option code", INTEGER16, RW, 0, "", -32768, 32767, 2, quick_stop_option,
        H_QUICK_STOP_OPTION),
    VAR(0x6060, "Modes of operation", INTEGER8, RW, RX, "", -128, 127, OMNI_CO_MODE_PV, mode, H_MODE),
    VAR(0x6061, "Modes of operation display", INTEGER8, RO, TX, "", -128, 127, OMNI_CO_MODE_PV,
        mode_display, H_NONE),
    VAR(0x6064, "Position actual value", INTEGER32, RO, TX, "inc", I32_MIN_, I32_MAX_, 0, position_actual,
        H_NONE),
    VAR(0x606B, "Velocity demand value", INTEGER32, RO, TX, "rpm", I32_MIN_, I32_MAX_, 0, velocity_demand,
        H_NONE),
    VAR(0x606C, "Velocity actual value", INTEGER32, RO, TX, "rpm", I32_MIN_, I32_MAX_, 0, velocity_actual,
        H_NONE),
    VAR(0x606D, "Velocity window", UNSIGNED16, RW, 0, "rpm", 0, U16_MAX_, 20, velocity_window,
        H_NONE),
    VAR(0x606E, "Velocity window time", UNSIGNED16, RW, 0, "ms", 0, U16_MAX_, 0,
        velocity_window_ms, H_NONE),
    VAR(0x6071, "Target torque", INTEGER16, RW, RX, "per mille", -32768, 32767, 0, target_torque, H_NONE),
    VAR(0x6072, "Max torque", UNSIGNED16, RW, 0, "per mille", 0, U16_MAX_, 1000, max_torque,
        H_NONE),
    MODEL_VAR(0x6075, 0, OMNI_CO_VAR, "Motor rated current", RW, "mA", rated_current),
    MODEL_VAR(0x6076, 0, OMNI_CO_VAR, "Motor rated torque", RW, "mN m", rated_torque),
    VAR(0x6077, "Torque actual value", INTEGER16, RO, TX, "per mille", -32768, 32767, 0, torque_actual,
        H_NONE),
    VAR(0x6078, "Current actual value", INTEGER16, RO, TX, "per mille", -32768, 32767, 0, current_actual,
        H_NONE),
    VAR(0x607F, "Max profile velocity", UNSIGNED32, RW, 0, "rpm", 0, U32_MAX_, 25000,
        max_profile_velocity, H_NONE),
    VAR(0x6083, "Profile acceleration", UNSIGNED32, RW, 0, "rpm/s", 1, U32_MAX_, 10000,
        profile_accel, H_NONE),
    VAR(0x6084, "Profile deceleration", UNSIGNED32, RW, 0, "rpm/s", 1, U32_MAX_, 10000,
        profile_decel, H_NONE),
    VAR(0x6085, "Quick stop deceleration", UNSIGNED32, RW, 0, "rpm/s", 1, U32_MAX_, 50000,
        quick_stop_decel, H_NONE),
    CONST_VAR(0x608F, OMNI_CO_RECORD, 0, "Position encoder resolution", UNSIGNED8, 2),
    MODEL_VAR(0x608F, 1, OMNI_CO_RECORD, "Encoder increments", RO, "inc", encoder_increments),
    ENT(0x608F, 2, OMNI_CO_RECORD, "Motor revolutions", UNSIGNED32, RO, 0, "", 0, U32_MAX_, 1,
        motor_revolutions, H_NONE),
    VAR(0x60A9, "SI unit velocity", UNSIGNED32, RO, 0, "", 0, U32_MAX_, 0x00B44700,
        velocity_unit, H_NONE),
    VAR(0x60FF, "Target velocity", INTEGER32, RW, RX, "rpm", I32_MIN_, I32_MAX_, 0, target_velocity, H_NONE),
    VAR(0x6502, "Supported drive modes", UNSIGNED32, RO, 0, "", 0, U32_MAX_, 0x00000304,
        supported_modes, H_NONE),
};

#define TABLE_SIZE ((int)(sizeof table / sizeof table[0]))

int omni_co_object_count(void)
{
    return TABLE_SIZE;
}

const omni_co_object *omni_co_object_at(int k)
{
    return k >= 0 && k < TABLE_SIZE ? &table[k].o : NULL;
}

static long key_of(uint16_t index, uint8_t sub)
{
    return (long)index << 8 | sub;
}

static const entry *find(uint16_t index, uint8_t sub, int *index_exists)
{
    int lo = 0, hi = TABLE_SIZE;
    long key = key_of(index, sub);
    while (lo < hi) { /* the first entry at or past key */
        int mid = lo + (hi - lo) / 2;
        if (key_of(table[mid].o.index, table[mid].o.sub) < key)
            lo = mid + 1;
        else
            hi = mid;
    }
    if (index_exists != NULL)
        *index_exists = (lo < TABLE_SIZE && table[lo].o.index == index) ||
                        (lo > 0 && table[lo - 1].o.index == index);
    return lo < TABLE_SIZE && table[lo].o.index == index && table[lo].o.sub == sub ? &table[lo]
                                                                                   : NULL;
}

const omni_co_object *omni_co_object_find(uint16_t index, uint8_t sub, int *index_exists)
{
    const entry *e = find(index, sub, index_exists);
    return e != NULL ? &e->o : NULL;
}

int omni_co_type_size(int type)
{
    switch (type) {
    case OMNI_CO_INTEGER8:
    case OMNI_CO_UNSIGNED8:
        return 1;
    case OMNI_CO_INTEGER16:
    case OMNI_CO_UNSIGNED16:
        return 2;
    case OMNI_CO_INTEGER32:
    case OMNI_CO_UNSIGNED32:
        return 4;
    default:
        return 0;
    }
}

static int is_signed(int type)
{
    return type == OMNI_CO_INTEGER8 || type == OMNI_CO_INTEGER16 || type == OMNI_CO_INTEGER32;
}

/* ---- values -------------------------------------------------------------- */

static uint32_t get_le(const uint8_t *b, int n)
{
    uint32_t v = 0;
    for (int i = n - 1; i >= 0; i--)
        v = v << 8 | b[i];
    return v;
}

static void put_le(uint8_t *b, uint32_t v, int n)
{
    for (int i = 0; i < n; i++)
        b[i] = (uint8_t)(v >> (8 * i));
}

/* The stored value's bits, zero-extended. */
static uint32_t load(const omni_co_drive *d, const entry *e)
{
    if (e->offset == NO_STORE)
        return (uint32_t)e->o.default_value;
    const unsigned char *at = (const unsigned char *)d + e->offset;
    switch (omni_co_type_size(e->o.type)) {
    case 1: {
        uint8_t v;
        memcpy(&v, at, 1);
        return v;
    }
    case 2: {
        uint16_t v;
        memcpy(&v, at, 2);
        return v;
    }
    default: {
        uint32_t v;
        memcpy(&v, at, 4);
        return v;
    }
    }
}

static void store(omni_co_drive *d, const entry *e, uint32_t raw)
{
    unsigned char *at = (unsigned char *)d + e->offset;
    switch (omni_co_type_size(e->o.type)) {
    case 1: {
        uint8_t v = (uint8_t)raw;
        memcpy(at, &v, 1);
        break;
    }
    case 2: {
        uint16_t v = (uint16_t)raw;
        memcpy(at, &v, 2);
        break;
    }
    default:
        memcpy(at, &raw, 4);
        break;
    }
}

/* The raw bits of a value of the type as a number. */
static int64_t number_of(int type, uint32_t raw)
{
    if (!is_signed(type))
        return (int64_t)raw;
    int bits = 8 * omni_co_type_size(type);
    int64_t v = (int64_t)raw;
    if (bits < 32)
        v &= ((int64_t)1 << bits) - 1;
    if (v >= (int64_t)1 << (bits - 1))
        v -= (int64_t)1 << bits;
    return v;
}

static int64_t clamp64(int64_t v, int64_t lo, int64_t hi)
{
    return v < lo ? lo : v > hi ? hi : v;
}

/* omni_counts() clamped to what a field of the type holds. */
static int32_t counts_in(omni_real value, omni_real scale, int64_t lo, int64_t hi)
{
    if (!omni_isfinite(value))
        return 0;
    return (int32_t)clamp64(omni_counts(value, scale), lo, hi);
}

/* ---- frames -------------------------------------------------------------- */

static omni_can_frame *next_frame(omni_co_drive *d, omni_co_tx *tx, uint32_t id, uint8_t dlc)
{
    if (tx == NULL || tx->count >= OMNI_CO_TX_MAX)
        return NULL;
    omni_can_frame *f = &tx->frame[tx->count++];
    memset(f, 0, sizeof *f);
    f->id = id & 0x7FFu;
    f->dlc = dlc;
    d->tx_frames++;
    return f;
}

static void send_emcy(omni_co_drive *d, uint16_t code, omni_co_tx *tx)
{
    if ((d->cob_emcy & COB_INVALID) != 0 || d->nmt == OMNI_CO_NMT_STOPPED ||
        d->nmt == OMNI_CO_NMT_INITIALISING)
        return;
    omni_can_frame *f = next_frame(d, tx, d->cob_emcy, 8);
    if (f == NULL)
        return;
    put_le(f->data, code, 2);
    f->data[2] = d->error_register;
    d->emcys++;
}

/* ---- the CiA 402 state machine ------------------------------------------- */

static int mode_is_cyclic(int mode)
{
    return mode == OMNI_CO_MODE_CSV || mode == OMNI_CO_MODE_CST;
}

static void update_statusword(omni_co_drive *d)
{
    static const uint16_t bits[] = {
        [OMNI_CO_NOT_READY_TO_SWITCH_ON] = 0x0000,
        [OMNI_CO_SWITCH_ON_DISABLED] = SW_SWITCH_ON_DISABLED,
        [OMNI_CO_READY_TO_SWITCH_ON] = SW_QUICK_STOP | SW_VOLTAGE_ENABLED | SW_READY,
        [OMNI_CO_SWITCHED_ON] = SW_QUICK_STOP | SW_VOLTAGE_ENABLED | SW_READY | SW_SWITCHED_ON,
        [OMNI_CO_OPERATION_ENABLED] =
            SW_QUICK_STOP | SW_VOLTAGE_ENABLED | SW_READY | SW_SWITCHED_ON | SW_OPERATION_ENABLED,
        [OMNI_CO_QUICK_STOP_ACTIVE] =
            SW_VOLTAGE_ENABLED | SW_READY | SW_SWITCHED_ON | SW_OPERATION_ENABLED,
        [OMNI_CO_FAULT_REACTION_ACTIVE] =
            SW_VOLTAGE_ENABLED | SW_FAULT | SW_READY | SW_SWITCHED_ON | SW_OPERATION_ENABLED,
        [OMNI_CO_FAULT] = SW_FAULT,
    };
    uint16_t sw = (uint16_t)(bits[d->state] | SW_REMOTE);
    if (d->target_reached)
        sw |= SW_TARGET_REACHED;
    if (d->limit_active)
        sw |= SW_INTERNAL_LIMIT;
    if (d->state == OMNI_CO_OPERATION_ENABLED && mode_is_cyclic(d->mode_display))
        sw |= SW_FOLLOWS_COMMAND;
    d->statusword = sw;
}

static void enter_state(omni_co_drive *d, int state)
{
    if (state == OMNI_CO_OPERATION_ENABLED && d->state != OMNI_CO_OPERATION_ENABLED &&
        d->state != OMNI_CO_QUICK_STOP_ACTIVE) {
        d->demand = omni_from_int(d->velocity_actual); /* the ramp starts where the wheel is */
        d->last_sync_us = d->now_us;
    }
    if (state == OMNI_CO_QUICK_STOP_ACTIVE && d->mode_display == OMNI_CO_MODE_CST)
        d->demand = omni_from_int(d->velocity_actual);
    if (state != OMNI_CO_OPERATION_ENABLED && state != OMNI_CO_QUICK_STOP_ACTIVE)
        d->demand = OMNI_R(0);
    d->state = (uint8_t)state;
    d->in_window_steps = 0;
    d->target_reached = 0;
    update_statusword(d);
}

static void enter_fault(omni_co_drive *d, uint16_t code, omni_co_tx *tx)
{
    if (d->state == OMNI_CO_FAULT || d->state == OMNI_CO_FAULT_REACTION_ACTIVE)
        return;
    d->faults++;
    d->error_code = code;
    d->error_register |= ER_GENERIC;
    if ((code & 0xFF00u) == 0x8100u || (code & 0xFF00u) == 0x8200u)
        d->error_register |= ER_COMMUNICATION;
    enter_state(d, OMNI_CO_FAULT_REACTION_ACTIVE);
    d->fault_pending = 1;
    send_emcy(d, code, tx);
}

/* A quick stop ends in SWITCH ON DISABLED (options 0, 1, 2) or stays (5, 6). */
static int quick_stop_leaves(const omni_co_drive *d)
{
    return d->quick_stop_option <= 2;
}

static void controlword_written(omni_co_drive *d, uint16_t old, omni_co_tx *tx)
{
    const uint16_t cw = d->controlword;
    const int shutdown = (cw & 0x87u) == 0x06u, switch_on = (cw & 0x8Fu) == 0x07u,
              enable = (cw & 0x8Fu) == 0x0Fu, disable_voltage = (cw & 0x82u) == 0x00u,
              quick_stop = (cw & 0x86u) == 0x02u;
    switch (d->state) {
    case OMNI_CO_SWITCH_ON_DISABLED:
        if (shutdown)
            enter_state(d, OMNI_CO_READY_TO_SWITCH_ON);
        break;
    case OMNI_CO_READY_TO_SWITCH_ON:
        if (switch_on)
            enter_state(d, OMNI_CO_SWITCHED_ON);
        else if (enable) /* transitions 3 and 4 at once */
            enter_state(d, OMNI_CO_OPERATION_ENABLED);
        else if (disable_voltage || quick_stop)
            enter_state(d, OMNI_CO_SWITCH_ON_DISABLED);
        break;
    case OMNI_CO_SWITCHED_ON:
        if (enable)
            enter_state(d, OMNI_CO_OPERATION_ENABLED);
        else if (shutdown)
            enter_state(d, OMNI_CO_READY_TO_SWITCH_ON);
        else if (disable_voltage || quick_stop)
            enter_state(d, OMNI_CO_SWITCH_ON_DISABLED);
        break;
    case OMNI_CO_OPERATION_ENABLED:
        if (switch_on)
            enter_state(d, OMNI_CO_SWITCHED_ON);
        else if (shutdown)
            enter_state(d, OMNI_CO_READY_TO_SWITCH_ON);
        else if (disable_voltage)
            enter_state(d, OMNI_CO_SWITCH_ON_DISABLED);
        else if (quick_stop)
            enter_state(d, d->quick_stop_option == 0 ? OMNI_CO_SWITCH_ON_DISABLED
                                                     : OMNI_CO_QUICK_STOP_ACTIVE);
        break;
    case OMNI_CO_QUICK_STOP_ACTIVE:
        if (disable_voltage)
            enter_state(d, OMNI_CO_SWITCH_ON_DISABLED);
        else if (enable && !quick_stop_leaves(d))
            enter_state(d, OMNI_CO_OPERATION_ENABLED);
        break;
    case OMNI_CO_FAULT:
        if ((cw & CW_FAULT_RESET) != 0 && (old & CW_FAULT_RESET) == 0) {
            d->error_code = 0;
            d->error_register = 0;
            d->master_hb_seen = 0; /* the consumer waits for the next heartbeat */
            enter_state(d, OMNI_CO_SWITCH_ON_DISABLED);
            send_emcy(d, OMNI_CO_EMCY_RESET, tx);
        }
        break;
    default: /* not ready to switch on, fault reaction active: no command */
        break;
    }
    update_statusword(d);
}

/* ---- PDO mapping checks ---------------------------------------------------- */

/* 0, or the abort code for mapping `value` (index << 16 | sub << 8 | bits). */
static uint32_t check_mapping(uint32_t value, unsigned direction)
{
    if (value == 0u)
        return 0;
    const entry *e = find((uint16_t)(value >> 16), (uint8_t)(value >> 8), NULL);
    if (e == NULL || (e->o.pdo & direction) == 0u ||
        (value & 0xFFu) != (uint32_t)(8 * omni_co_type_size(e->o.type)))
        return OMNI_CO_ABORT_NOT_MAPPABLE;
    return 0;
}

static int mapped_bytes(const omni_co_pdo *p)
{
    int bits = 0;
    for (int j = 0; j < p->count && j < OMNI_CO_PDO_ENTRIES; j++)
        bits += (int)(p->map[j] & 0xFFu);
    return bits / 8;
}

static uint32_t check_map_count(const omni_co_pdo *p, uint32_t count, unsigned direction)
{
    if ((p->cob_id & COB_INVALID) == 0)
        return OMNI_CO_ABORT_STATE;
    if (count > OMNI_CO_PDO_ENTRIES)
        return OMNI_CO_ABORT_RANGE;
    int bits = 0;
    for (uint32_t j = 0; j < count; j++) {
        uint32_t abort = check_mapping(p->map[j], direction);
        if (abort == 0 && p->map[j] == 0u)
            abort = OMNI_CO_ABORT_NOT_MAPPABLE; /* an entry in use maps something */
        if (abort != 0)
            return abort;
        bits += (int)(p->map[j] & 0xFFu);
    }
    return bits > 64 ? OMNI_CO_ABORT_PDO_TOO_LONG : 0;
}

/* A COB-ID write: the ID may change only while the PDO is not valid. */
/* CiA 301's restricted CAN-IDs (NMT, the default SDOs, NMT error control and
 * the reserved ranges), which no configurable object may take. */
static int restricted_can_id(uint32_t id)
{
    return id <= 0x07Fu || (id >= 0x101u && id <= 0x180u) || (id >= 0x581u && id <= 0x5FFu) ||
           (id >= 0x601u && id <= 0x67Fu) || (id >= 0x6E0u && id <= 0x6FFu) ||
           (id >= 0x701u && id <= 0x77Fu) || id >= 0x780u;
}

static uint32_t check_pdo_cob(const omni_co_pdo *p, uint32_t value)
{
    if ((value & COB_EXTENDED) != 0 || (value & 0x1FFFF800u) != 0)
        return OMNI_CO_ABORT_RANGE; /* 11-bit identifiers only */
    int was_valid = (p->cob_id & COB_INVALID) == 0, stays_valid = (value & COB_INVALID) == 0;
    if (stays_valid && restricted_can_id(value & 0x7FFu))
        return OMNI_CO_ABORT_RANGE; /* (a disabled PDO may keep any, 0x80000000 among them) */
    if (was_valid && stays_valid && ((p->cob_id ^ value) & 0x7FFu) != 0)
        return OMNI_CO_ABORT_RANGE;
    return 0;
}

/* ---- writes ---------------------------------------------------------------- */

static void set_defaults(omni_co_drive *d, int communication_only);

/* Checks and stores raw into e, with its effects. Returns 0 or the abort code. */
static uint32_t write_entry(omni_co_drive *d, const entry *e, uint32_t raw, omni_co_tx *tx)
{
    const int64_t v = number_of(e->o.type, raw);
    if (v < e->o.low || v > e->o.high)
        return OMNI_CO_ABORT_RANGE;
    omni_co_pdo *rp = &d->rpdo[e->pdo], *tp = &d->tpdo[e->pdo];
    uint32_t abort = 0;
    switch (e->hook) {
    case H_MODE:
        if (v != OMNI_CO_MODE_PV && v != OMNI_CO_MODE_CSV && v != OMNI_CO_MODE_CST)
            return OMNI_CO_ABORT_RANGE;
        break;
    case H_QUICK_STOP_OPTION:
        if (v != 0 && v != 1 && v != 2 && v != 5 && v != 6)
            return OMNI_CO_ABORT_RANGE;
        break;
    case H_COB_SYNC:
        if ((raw & (COB_NO_RTR | COB_EXTENDED | 0x1FFFF800u)) != 0 || restricted_can_id(raw & 0x7FFu))
            return OMNI_CO_ABORT_RANGE; /* a consumer of 11-bit SYNC only */
        break;
    case H_COB_EMCY:
        if ((raw & (COB_NO_RTR | COB_EXTENDED | 0x1FFFF800u)) != 0 ||
            ((raw & COB_INVALID) == 0 && restricted_can_id(raw & 0x7FFu)))
            return OMNI_CO_ABORT_RANGE;
        break;
    case H_RPDO_COB:
        abort = check_pdo_cob(rp, raw & ~COB_NO_RTR);
        break;
    case H_TPDO_COB:
        abort = check_pdo_cob(tp, raw & ~COB_NO_RTR);
        break;
    case H_RPDO_TYPE:
    case H_TPDO_TYPE:
        if (v > 240 && v < 254)
            return OMNI_CO_ABORT_RANGE;
        break;
    case H_TPDO_INHIBIT:
        if ((tp->cob_id & COB_INVALID) == 0)
            return OMNI_CO_ABORT_STATE;
        break;
    case H_RMAP_COUNT:
        abort = check_map_count(rp, raw, OMNI_CO_MAP_RPDO);
        break;
    case H_TMAP_COUNT:
        abort = check_map_count(tp, raw, OMNI_CO_MAP_TPDO);
        break;
    case H_RMAP_ENTRY:
        if ((rp->cob_id & COB_INVALID) == 0 || rp->count != 0)
            return OMNI_CO_ABORT_STATE;
        abort = check_mapping(raw, OMNI_CO_MAP_RPDO);
        break;
    case H_TMAP_ENTRY:
        if ((tp->cob_id & COB_INVALID) == 0 || tp->count != 0)
            return OMNI_CO_ABORT_STATE;
        abort = check_mapping(raw, OMNI_CO_MAP_TPDO);
        break;
    default:
        break;
    }
    if (abort != 0)
        return abort;
    const uint16_t old_cw = d->controlword;
    const int was_cyclic = mode_is_cyclic(d->mode);
    store(d, e, raw);
    switch (e->hook) {
    case H_CONTROLWORD:
        controlword_written(d, old_cw, tx);
        break;
    case H_MODE:
        d->mode_display = d->mode;
        if (!was_cyclic && mode_is_cyclic(d->mode))
            d->last_sync_us = d->now_us;
        d->target_reached = 0;
        d->in_window_steps = 0;
        update_statusword(d);
        break;
    case H_HB_PRODUCER:
        d->hb_next_us = d->now_us + (uint64_t)d->hb_producer_ms * 1000u;
        break;
    case H_HB_CONSUMER:
        d->master_hb_seen = 0;
        break;
    case H_TPDO_COB:
    case H_TPDO_TYPE:
        d->tpdo_sent[e->pdo] = 0;
        d->sync_counter[e->pdo] = 0;
        break;
    case H_RPDO_COB:
    case H_RPDO_TYPE:
        d->rpdo_pending[e->pdo] = 0;
        break;
    default:
        break;
    }
    return 0;
}

/* A write as an SDO download makes it: the entry must exist, be writable,
 * and the data have its length. */
static uint32_t download(omni_co_drive *d, uint16_t index, uint8_t sub, const uint8_t *buf,
                         int size, omni_co_tx *tx)
{
    int index_exists;
    const entry *e = find(index, sub, &index_exists);
    if (e == NULL)
        return index_exists ? OMNI_CO_ABORT_NO_SUB : OMNI_CO_ABORT_NO_OBJECT;
    if (e->o.access == OMNI_CO_RO || e->o.access == OMNI_CO_CONST)
        return OMNI_CO_ABORT_READ_ONLY;
    if (size != omni_co_type_size(e->o.type))
        return OMNI_CO_ABORT_LENGTH;
    return write_entry(d, e, get_le(buf, size), tx);
}

uint32_t omni_co_drive_download(omni_co_drive *d, uint16_t index, uint8_t sub, const uint8_t *buf,
                                int size, omni_co_tx *tx)
{
    return download(d, index, sub, buf, size, tx);
}

uint32_t omni_co_drive_upload(const omni_co_drive *d, uint16_t index, uint8_t sub, uint8_t *buf,
                              int *size)
{
    int index_exists;
    const entry *e = find(index, sub, &index_exists);
    *size = 0;
    if (e == NULL)
        return index_exists ? OMNI_CO_ABORT_NO_SUB : OMNI_CO_ABORT_NO_OBJECT;
    if (e->o.access == OMNI_CO_WO)
        return OMNI_CO_ABORT_WRITE_ONLY;
    if (e->o.type == OMNI_CO_VISIBLE_STRING) {
        size_t n = strlen(e->o.text);
        if (n > OMNI_CO_SDO_BUFFER)
            n = OMNI_CO_SDO_BUFFER;
        memcpy(buf, e->o.text, n);
        *size = (int)n;
        return 0;
    }
    *size = omni_co_type_size(e->o.type);
    put_le(buf, load(d, e), *size);
    return 0;
}

/* ---- defaults, boot, NMT --------------------------------------------------- */

static void set_defaults(omni_co_drive *d, int communication_only)
{
    for (int k = 0; k < TABLE_SIZE; k++) {
        const entry *e = &table[k];
        /* reset communication: the writable communication objects (the
         * error register and other read-only values keep what they say) */
        if (e->offset == NO_STORE ||
            (communication_only && (e->o.index >= 0x2000 || e->o.access != OMNI_CO_RW)))
            continue;
        int64_t v = e->o.default_value;
        if (e->o.node_relative)
            v += d->node_id;
        store(d, e, (uint32_t)v);
    }
    if (communication_only)
        return;
    d->rated_current = d->rated_current_default;
    d->rated_torque = d->rated_torque_default;
    d->encoder_increments = d->increments_default;
    d->serial = d->node_id;
}

int omni_co_drive_init(omni_co_drive *d, const omni_model *m, const omni_co_config *cfg)
{
    memset(d, 0, sizeof *d);
    if (cfg->node_id < 1u || cfg->node_id > OMNI_CO_NODE_MAX || cfg->wheel < 0 ||
        cfg->wheel >= m->n || !(m->p.kt > OMNI_R(0)) || !(m->p.gear_ratio > OMNI_R(0)))
        return OMNI_ERR_PARAM;
    const omni_params *p = &m->p;
    d->node_id = (uint8_t)cfg->node_id;
    d->wheel = cfg->wheel;
    d->gear_ratio = p->gear_ratio;
    d->kt = p->kt;
    d->dt = p->dt;
    d->supply = p->supply;
    d->current_limit = p->current_limit;
    d->sync_timeout_us = cfg->sync_timeout_us;
    /* Rated current: the driver's limit, or without one the stall current. */
    omni_real rated = p->current_limit > OMNI_R(0) ? p->current_limit
                                                   : OMNI_DIV(p->supply, p->resistance);
    d->rated_current_default = (uint32_t)clamp64(omni_counts(rated, OMNI_R(0.001)), 1, 0x7FFFFFFF);
    d->rated_torque_default =
        (uint32_t)clamp64(omni_counts(OMNI_MUL(p->kt, rated), OMNI_R(0.001)), 1, 0x7FFFFFFF);
    d->increments_default = p->cpr > 0 ? (uint32_t)p->cpr : 0u;
    set_defaults(d, 0);
    d->nmt = OMNI_CO_NMT_INITIALISING;
    d->state = OMNI_CO_NOT_READY_TO_SWITCH_ON;
    update_statusword(d);
    return OMNI_OK;
}

static void boot(omni_co_drive *d, omni_co_tx *tx)
{
    memset(&d->sdo, 0, sizeof d->sdo);
    memset(d->rpdo_pending, 0, sizeof d->rpdo_pending);
    memset(d->tpdo_sent, 0, sizeof d->tpdo_sent);
    memset(d->sync_counter, 0, sizeof d->sync_counter);
    d->master_hb_seen = 0;
    d->nmt = OMNI_CO_NMT_PRE_OPERATIONAL;
    d->hb_next_us = d->now_us + (uint64_t)d->hb_producer_ms * 1000u;
    omni_can_frame *f = next_frame(d, tx, 0x700u + d->node_id, 1);
    if (f != NULL)
        f->data[0] = OMNI_CO_NMT_INITIALISING;
}

void omni_co_drive_boot(omni_co_drive *d, uint64_t now_us, omni_co_tx *tx)
{
    d->now_us = now_us;
    boot(d, tx);
    if (d->state == OMNI_CO_NOT_READY_TO_SWITCH_ON)
        enter_state(d, OMNI_CO_SWITCH_ON_DISABLED); /* transition 1, after the self-test */
}

static void nmt_command(omni_co_drive *d, uint8_t command, omni_co_tx *tx)
{
    switch (command) {
    case 0x01: /* start */
        if (d->nmt != OMNI_CO_NMT_OPERATIONAL) {
            memset(d->tpdo_sent, 0, sizeof d->tpdo_sent); /* event TPDOs go out at once */
            memset(d->sync_counter, 0, sizeof d->sync_counter);
        }
        d->nmt = OMNI_CO_NMT_OPERATIONAL;
        break;
    case 0x02: /* stop */
        d->nmt = OMNI_CO_NMT_STOPPED;
        memset(&d->sdo, 0, sizeof d->sdo);
        break;
    case 0x80: /* enter pre-operational */
        d->nmt = OMNI_CO_NMT_PRE_OPERATIONAL;
        break;
    case 0x81: /* reset node: every value to its default, the drive off */
        set_defaults(d, 0);
        d->state = OMNI_CO_NOT_READY_TO_SWITCH_ON;
        enter_state(d, OMNI_CO_SWITCH_ON_DISABLED);
        d->fault_pending = 0;
        boot(d, tx);
        break;
    case 0x82: /* reset communication */
        set_defaults(d, 1);
        boot(d, tx);
        break;
    default:
        d->err_value++;
        break;
    }
}

/* ---- SDO server ------------------------------------------------------------ */

static void sdo_reply(omni_co_drive *d, omni_co_tx *tx, const uint8_t data[8])
{
    omni_can_frame *f = next_frame(d, tx, d->sdo_tx_cob, 8);
    if (f != NULL)
        memcpy(f->data, data, 8);
}

static void sdo_abort(omni_co_drive *d, omni_co_tx *tx, uint16_t index, uint8_t sub,
                      uint32_t code)
{
    uint8_t b[8] = {0x80, (uint8_t)index, (uint8_t)(index >> 8), sub, 0, 0, 0, 0};
    put_le(b + 4, code, 4);
    d->sdo_aborts++;
    d->sdo.active = 0;
    sdo_reply(d, tx, b);
}

static void sdo_request(omni_co_drive *d, const uint8_t *r, omni_co_tx *tx)
{
    const uint8_t cs = r[0] >> 5;
    const uint16_t index = (uint16_t)(r[1] | r[2] << 8);
    const uint8_t sub = r[3];
    uint8_t b[8] = {0};
    switch (cs) {
    case 1: { /* initiate download */
        d->sdo.active = 0;
        const int expedited = (r[0] & 0x02u) != 0, sized = (r[0] & 0x01u) != 0;
        int index_exists;
        const entry *e = find(index, sub, &index_exists);
        uint32_t abort = 0;
        if (e == NULL)
            abort = index_exists ? OMNI_CO_ABORT_NO_SUB : OMNI_CO_ABORT_NO_OBJECT;
        else if (e->o.access == OMNI_CO_RO || e->o.access == OMNI_CO_CONST)
            abort = OMNI_CO_ABORT_READ_ONLY;
        if (abort == 0 && expedited) {
            int size = sized ? 4 - ((r[0] >> 2) & 3) : omni_co_type_size(e->o.type);
            abort = download(d, index, sub, r + 4, size, tx);
        } else if (abort == 0) {
            uint32_t size = sized ? get_le(r + 4, 4) : 0u;
            if (sized && size != (uint32_t)omni_co_type_size(e->o.type))
                abort = OMNI_CO_ABORT_LENGTH;
            else {
                d->sdo.active = 1;
                d->sdo.toggle = 0;
                d->sdo.index = index;
                d->sdo.sub = sub;
                d->sdo.size = sized ? size : 0xFFFFFFFFu;
                d->sdo.offset = 0;
            }
        }
        if (abort != 0) {
            sdo_abort(d, tx, index, sub, abort);
            return;
        }
        b[0] = 0x60;
        memcpy(b + 1, r + 1, 3);
        sdo_reply(d, tx, b);
        return;
    }
    case 0: { /* download segment */
        if (d->sdo.active != 1) {
            sdo_abort(d, tx, 0, 0, OMNI_CO_ABORT_COMMAND);
            return;
        }
        const uint8_t toggle = (r[0] >> 4) & 1u, last = r[0] & 1u;
        const uint32_t n = 7u - ((r[0] >> 1) & 7u);
        if (toggle != d->sdo.toggle) {
            sdo_abort(d, tx, d->sdo.index, d->sdo.sub, OMNI_CO_ABORT_TOGGLE);
            return;
        }
        if (d->sdo.offset + n > OMNI_CO_SDO_BUFFER || d->sdo.offset + n > d->sdo.size) {
            sdo_abort(d, tx, d->sdo.index, d->sdo.sub, OMNI_CO_ABORT_LENGTH);
            return;
        }
        memcpy(d->sdo.buffer + d->sdo.offset, r + 1, n);
        d->sdo.offset += n;
        d->sdo.toggle ^= 1u;
        if (last) {
            d->sdo.active = 0;
            if (d->sdo.size != 0xFFFFFFFFu && d->sdo.offset != d->sdo.size) {
                sdo_abort(d, tx, d->sdo.index, d->sdo.sub, OMNI_CO_ABORT_LENGTH);
                return;
            }
            uint32_t abort = download(d, d->sdo.index, d->sdo.sub, d->sdo.buffer,
                                      (int)d->sdo.offset, tx);
            if (abort != 0) {
                sdo_abort(d, tx, d->sdo.index, d->sdo.sub, abort);
                return;
            }
        }
        b[0] = (uint8_t)(0x20u | (unsigned)toggle << 4);
        sdo_reply(d, tx, b);
        return;
    }
    case 2: { /* initiate upload */
        d->sdo.active = 0;
        uint8_t value[OMNI_CO_SDO_BUFFER];
        int size;
        uint32_t abort = omni_co_drive_upload(d, index, sub, value, &size);
        if (abort != 0) {
            sdo_abort(d, tx, index, sub, abort);
            return;
        }
        memcpy(b + 1, r + 1, 3);
        if (size <= 4) {
            b[0] = (uint8_t)(0x43u | (unsigned)(4 - size) << 2);
            memcpy(b + 4, value, (size_t)size);
        } else {
            b[0] = 0x41;
            put_le(b + 4, (uint32_t)size, 4);
            d->sdo.active = 2;
            d->sdo.toggle = 0;
            d->sdo.index = index;
            d->sdo.sub = sub;
            d->sdo.size = (uint32_t)size;
            d->sdo.offset = 0;
            memcpy(d->sdo.buffer, value, (size_t)size);
        }
        sdo_reply(d, tx, b);
        return;
    }
    case 3: { /* upload segment */
        if (d->sdo.active != 2) {
            sdo_abort(d, tx, 0, 0, OMNI_CO_ABORT_COMMAND);
            return;
        }
        const uint8_t toggle = (r[0] >> 4) & 1u;
        if (toggle != d->sdo.toggle) {
            sdo_abort(d, tx, d->sdo.index, d->sdo.sub, OMNI_CO_ABORT_TOGGLE);
            return;
        }
        uint32_t n = d->sdo.size - d->sdo.offset;
        if (n > 7u)
            n = 7u;
        const int last = d->sdo.offset + n == d->sdo.size;
        b[0] = (uint8_t)((unsigned)toggle << 4 | (7u - n) << 1 | (last ? 1u : 0u));
        memcpy(b + 1, d->sdo.buffer + d->sdo.offset, n);
        d->sdo.offset += n;
        d->sdo.toggle ^= 1u;
        if (last)
            d->sdo.active = 0;
        sdo_reply(d, tx, b);
        return;
    }
    case 4: /* the client aborts: no answer */
        d->sdo.active = 0;
        return;
    default: /* block transfer (5, 6) and 7: not supported */
        sdo_abort(d, tx, index, sub, OMNI_CO_ABORT_COMMAND);
        return;
    }
}

/* ---- PDOs ------------------------------------------------------------------- */

/* Writes the mapped values of an RPDO's data. */
static void apply_rpdo(omni_co_drive *d, const omni_co_pdo *p, const uint8_t *data,
                       omni_co_tx *tx)
{
    int at = 0;
    for (int j = 0; j < p->count && j < OMNI_CO_PDO_ENTRIES; j++) {
        const entry *e = find((uint16_t)(p->map[j] >> 16), (uint8_t)(p->map[j] >> 8), NULL);
        const int n = (int)(p->map[j] & 0xFFu) / 8;
        if (e != NULL && at + n <= 8 && write_entry(d, e, get_le(data + at, n), tx) != 0)
            d->err_value++;
        at += n;
    }
}

static int tpdo_payload(const omni_co_drive *d, const omni_co_pdo *p, uint8_t out[8])
{
    int at = 0;
    memset(out, 0, 8);
    for (int j = 0; j < p->count && j < OMNI_CO_PDO_ENTRIES; j++) {
        const entry *e = find((uint16_t)(p->map[j] >> 16), (uint8_t)(p->map[j] >> 8), NULL);
        const int n = (int)(p->map[j] & 0xFFu) / 8;
        if (e != NULL && at + n <= 8)
            put_le(out + at, load(d, e), n);
        at += n;
    }
    return at;
}

static void send_tpdo(omni_co_drive *d, int k, const uint8_t *payload, int n, omni_co_tx *tx)
{
    omni_can_frame *f = next_frame(d, tx, d->tpdo[k].cob_id, (uint8_t)n);
    if (f == NULL)
        return;
    memcpy(f->data, payload, (size_t)n);
    memcpy(d->tpdo_last[k], payload, 8);
    d->tpdo_sent[k] = 1;
    d->tpdo_last_us[k] = d->now_us;
}

static int tpdo_valid(const omni_co_pdo *p)
{
    return (p->cob_id & COB_INVALID) == 0 && p->count > 0;
}

void omni_co_drive_sync_tpdos(omni_co_drive *d, omni_co_tx *tx)
{
    if (d->nmt != OMNI_CO_NMT_OPERATIONAL)
        return;
    for (int k = 0; k < OMNI_CO_PDOS; k++) {
        const omni_co_pdo *p = &d->tpdo[k];
        if (!tpdo_valid(p) || p->type > 240)
            continue;
        uint8_t payload[8];
        int n = tpdo_payload(d, p, payload);
        if (p->type == 0) { /* acyclic synchronous: at a SYNC, if it changed */
            if (!d->tpdo_sent[k] || memcmp(payload, d->tpdo_last[k], 8) != 0)
                send_tpdo(d, k, payload, n, tx);
            continue;
        }
        if (++d->sync_counter[k] >= p->type) {
            d->sync_counter[k] = 0;
            send_tpdo(d, k, payload, n, tx);
        }
    }
}

/* ---- receive ---------------------------------------------------------------- */

static int receive_rpdo(omni_co_drive *d, int k, const omni_can_frame *f, omni_co_tx *tx)
{
    const omni_co_pdo *p = &d->rpdo[k];
    const int n = mapped_bytes(p);
    if (f->dlc < n) {
        d->err_length++;
        send_emcy(d, OMNI_CO_EMCY_PDO_LENGTH, tx);
        return OMNI_CO_RX_ERROR;
    }
    if (f->dlc > n) /* processed with its first bytes, and reported */
        send_emcy(d, OMNI_CO_EMCY_PDO_TOO_LONG, tx);
    d->rpdos++;
    if (p->type <= 240) { /* synchronous: at the next SYNC */
        memcpy(d->rpdo_data[k], f->data, 8);
        d->rpdo_pending[k] = 1;
    } else {
        apply_rpdo(d, p, f->data, tx);
    }
    return OMNI_CO_RX_RPDO;
}

int omni_co_drive_receive(omni_co_drive *d, const omni_can_frame *f, uint64_t now_us,
                          omni_co_tx *tx)
{
    d->now_us = now_us;
    d->rx_frames++;
    if ((f->flags & OMNI_CAN_FLAG_EXT) != 0 || d->nmt == OMNI_CO_NMT_INITIALISING) {
        d->foreign++;
        return OMNI_CO_RX_NONE;
    }
    const uint32_t id = f->id & 0x7FFu;
    const int rtr = (f->flags & OMNI_CAN_FLAG_RTR) != 0;
    if (id == 0u && !rtr) { /* NMT */
        if (f->dlc != 2) {
            d->err_length++;
            return OMNI_CO_RX_ERROR;
        }
        if (f->data[1] != 0u && f->data[1] != d->node_id) {
            d->foreign++;
            return OMNI_CO_RX_NONE;
        }
        d->nmt_commands++;
        nmt_command(d, f->data[0], tx);
        return OMNI_CO_RX_NMT;
    }
    /* The heartbeat consumer watches in every state, STOPPED too. */
    const uint32_t watched = (d->hb_consumer >> 16) & 0xFFu;
    if (watched != 0u && (d->hb_consumer & 0xFFFFu) != 0u && id == 0x700u + watched && !rtr) {
        if (f->dlc != 1) {
            d->err_length++;
            return OMNI_CO_RX_ERROR;
        }
        d->heartbeats_in++;
        d->master_hb_us = now_us;
        d->master_hb_seen = 1;
        return OMNI_CO_RX_HEARTBEAT;
    }
    /* A SYNC is reported in every state (the lockstep clock runs on it); it
     * acts on PDOs only in OPERATIONAL. */
    if (id == (d->cob_sync & 0x7FFu) && !rtr) {
        if (f->dlc > 1) {
            d->err_length++;
            send_emcy(d, OMNI_CO_EMCY_SYNC_LENGTH, tx); /* (not in STOPPED) */
            return OMNI_CO_RX_ERROR;
        }
        d->syncs++;
        d->last_sync_us = now_us;
        if (d->nmt == OMNI_CO_NMT_OPERATIONAL)
            for (int k = 0; k < OMNI_CO_PDOS; k++)
                if (d->rpdo_pending[k]) {
                    d->rpdo_pending[k] = 0;
                    apply_rpdo(d, &d->rpdo[k], d->rpdo_data[k], tx);
                }
        return OMNI_CO_RX_SYNC;
    }
    if (d->nmt == OMNI_CO_NMT_STOPPED) { /* only NMT in STOPPED */
        d->foreign++;
        return OMNI_CO_RX_NONE;
    }
    if (id == (d->sdo_rx_cob & 0x7FFu) && !rtr) {
        if (f->dlc != 8) {
            d->err_length++;
            return OMNI_CO_RX_ERROR;
        }
        d->sdo_requests++;
        sdo_request(d, f->data, tx);
        return OMNI_CO_RX_SDO;
    }
    if (d->nmt == OMNI_CO_NMT_OPERATIONAL && !rtr)
        for (int k = 0; k < OMNI_CO_PDOS; k++) {
            const omni_co_pdo *p = &d->rpdo[k];
            if ((p->cob_id & COB_INVALID) == 0 && id == (p->cob_id & 0x7FFu))
                return receive_rpdo(d, k, f, tx);
        }
    d->foreign++;
    return OMNI_CO_RX_NONE;
}

/* ---- the drive around the model step ----------------------------------------- */

/* rpm toward target at most rate * dt. */
static omni_real ramp(omni_real from, omni_real to, omni_real rate, omni_real dt)
{
    omni_real step = OMNI_MUL(rate, dt);
    if (to > from + step)
        return from + step;
    if (to < from - step)
        return from - step;
    return to;
}

void omni_co_drive_inputs(omni_co_drive *d, omni_inputs *in)
{
    const int w = d->wheel;
    in->drive[w] = OMNI_DRIVE_OFF;
    in->setpoint[w] = OMNI_R(0);
    in->current_set[w] = OMNI_R(0);
    omni_real max_v = omni_from_int(d->max_profile_velocity > 0x7FFFFFFFu
                                        ? 0x7FFFFFFF
                                        : (int32_t)d->max_profile_velocity);
    if (d->state == OMNI_CO_OPERATION_ENABLED) {
        omni_real target = omni_clamp(omni_from_int(d->target_velocity), -max_v, max_v);
        if (d->mode_display == OMNI_CO_MODE_CST) {
            omni_real torque_pm = omni_from_int(d->target_torque);
            omni_real limit = omni_from_int(d->max_torque);
            torque_pm = omni_clamp(torque_pm, -limit, limit);
            /* per mille of the rated torque (mN m) to N m, then I = T / kt */
            omni_real torque = OMNI_DIV(OMNI_MUL(torque_pm, omni_from_int(d->rated_torque)),
                                        omni_from_int(1000000));
            in->drive[w] = OMNI_DRIVE_CURRENT;
            in->current_set[w] = OMNI_DIV(torque, d->kt);
            d->demand = omni_from_int(d->velocity_actual);
        } else {
            if (d->mode_display == OMNI_CO_MODE_PV) {
                if ((d->controlword & CW_HALT) != 0)
                    target = OMNI_R(0);
                /* away from zero at the acceleration, toward it at the deceleration */
                int speeding_up = omni_fabs(target) > omni_fabs(d->demand) &&
                                  !(target > OMNI_R(0) && d->demand < OMNI_R(0)) &&
                                  !(target < OMNI_R(0) && d->demand > OMNI_R(0));
                omni_real rate = omni_from_int(speeding_up ? d->profile_accel : d->profile_decel);
                d->demand = ramp(d->demand, target, rate, d->dt);
            } else {
                d->demand = target;
            }
            in->drive[w] = OMNI_DRIVE_SPEED;
        }
    } else if (d->state == OMNI_CO_QUICK_STOP_ACTIVE) {
        uint32_t rate = d->quick_stop_option == 1 || d->quick_stop_option == 5
                            ? d->profile_decel
                            : d->quick_stop_decel;
        d->demand = ramp(d->demand, OMNI_R(0), omni_from_int(rate), d->dt);
        in->drive[w] = OMNI_DRIVE_SPEED;
    }
    if (in->drive[w] == OMNI_DRIVE_SPEED)
        in->setpoint[w] = OMNI_DIV(OMNI_MUL(d->demand, RAD_S_PER_RPM), d->gear_ratio);
    d->velocity_demand = counts_in(d->demand, OMNI_R(1), -2147483647, 2147483647);
}

void omni_co_drive_observe(omni_co_drive *d, const omni_state *s, const omni_outputs *out)
{
    const int w = d->wheel;
    d->position_actual = (int32_t)omni_encoder_count(s, w);
    d->velocity_actual = counts_in(s->motor_meas[w], RAD_S_PER_RPM, -2147483647, 2147483647);
    /* per mille of the rated values (mN m, mA) */
    const omni_real per_mille = omni_from_int(1000000);
    d->torque_actual = (int16_t)counts_in(
        out->torque[w], OMNI_DIV(omni_from_int(d->rated_torque), per_mille), -32768, 32767);
    d->current_actual = (int16_t)counts_in(
        out->current[w], OMNI_DIV(omni_from_int(d->rated_current), per_mille), -32768, 32767);
    const omni_real u = omni_fabs(out->voltage[w]);
    d->limit_active = (uint8_t)(u >= OMNI_MUL(d->supply, OMNI_R(0.999)) ||
                                (d->current_limit > OMNI_R(0) &&
                                 omni_fabs(out->current[w]) >=
                                     OMNI_MUL(d->current_limit, OMNI_R(0.999))));
    if (d->state == OMNI_CO_FAULT_REACTION_ACTIVE && d->fault_pending) {
        d->fault_pending = 0;
        enter_state(d, OMNI_CO_FAULT);
    }
    const int64_t window = d->velocity_window;
    int in_window = 0;
    if (d->state == OMNI_CO_OPERATION_ENABLED && d->mode_display == OMNI_CO_MODE_PV) {
        int64_t target = (d->controlword & CW_HALT) != 0 ? 0 : d->target_velocity;
        if (target > (int64_t)d->max_profile_velocity)
            target = (int64_t)d->max_profile_velocity;
        if (target < -(int64_t)d->max_profile_velocity)
            target = -(int64_t)d->max_profile_velocity;
        int64_t error = (int64_t)d->velocity_actual - target;
        in_window = error <= window && error >= -window;
    } else if (d->state == OMNI_CO_QUICK_STOP_ACTIVE) {
        in_window = !(omni_fabs(d->demand) > OMNI_R(0)) && d->velocity_actual <= window &&
                    d->velocity_actual >= -window;
        if (in_window && quick_stop_leaves(d))
            enter_state(d, OMNI_CO_SWITCH_ON_DISABLED);
    }
    d->in_window_steps = in_window ? d->in_window_steps + 1u : 0u;
    /* within the window for the window time (0x606E, ms) */
    omni_real held = OMNI_MUL(omni_from_int(d->in_window_steps), d->dt);
    d->target_reached = (uint8_t)(in_window && d->state != OMNI_CO_SWITCH_ON_DISABLED &&
                                  OMNI_MUL(held, OMNI_R(1000)) >=
                                      omni_from_int(d->velocity_window_ms));
    update_statusword(d);
}

void omni_co_drive_tick(omni_co_drive *d, uint64_t now_us, omni_co_tx *tx)
{
    d->now_us = now_us;
    if (d->nmt == OMNI_CO_NMT_INITIALISING)
        return;
    if (d->hb_producer_ms > 0 && now_us >= d->hb_next_us) {
        omni_can_frame *f = next_frame(d, tx, 0x700u + d->node_id, 1);
        if (f != NULL)
            f->data[0] = d->nmt;
        const uint64_t period = (uint64_t)d->hb_producer_ms * 1000u;
        d->hb_next_us += period;
        if (d->hb_next_us <= now_us) /* far behind: from now on */
            d->hb_next_us = now_us + period;
    }
    const uint64_t consumer_us = (uint64_t)(d->hb_consumer & 0xFFFFu) * 1000u;
    if (d->master_hb_seen && consumer_us > 0 && now_us - d->master_hb_us > consumer_us) {
        d->master_hb_seen = 0;
        enter_fault(d, OMNI_CO_EMCY_HEARTBEAT, tx);
    }
    if (d->sync_timeout_us > 0 && d->state == OMNI_CO_OPERATION_ENABLED &&
        mode_is_cyclic(d->mode_display) && now_us - d->last_sync_us > d->sync_timeout_us)
        enter_fault(d, OMNI_CO_EMCY_SYNC_TIMEOUT, tx);
    if (d->nmt != OMNI_CO_NMT_OPERATIONAL)
        return;
    for (int k = 0; k < OMNI_CO_PDOS; k++) {
        const omni_co_pdo *p = &d->tpdo[k];
        if (!tpdo_valid(p) || p->type < 254)
            continue;
        uint8_t payload[8];
        int n = tpdo_payload(d, p, payload);
        const uint64_t since = now_us - d->tpdo_last_us[k];
        const int changed = !d->tpdo_sent[k] || memcmp(payload, d->tpdo_last[k], 8) != 0;
        const int inhibit_over = !d->tpdo_sent[k] || since >= (uint64_t)p->inhibit * 100u;
        const int timer_due = p->event_ms > 0 && since >= (uint64_t)p->event_ms * 1000u;
        if ((changed && inhibit_over) || timer_due)
            send_tpdo(d, k, payload, n, tx);
    }
}

void omni_co_drive_fault(omni_co_drive *d, uint16_t code, omni_co_tx *tx)
{
    enter_fault(d, code, tx);
}

const char *omni_co_state_name(int state)
{
    static const char *const names[] = {
        [OMNI_CO_NOT_READY_TO_SWITCH_ON] = "NOT READY TO SWITCH ON",
        [OMNI_CO_SWITCH_ON_DISABLED] = "SWITCH ON DISABLED",
        [OMNI_CO_READY_TO_SWITCH_ON] = "READY TO SWITCH ON",
        [OMNI_CO_SWITCHED_ON] = "SWITCHED ON",
        [OMNI_CO_OPERATION_ENABLED] = "OPERATION ENABLED",
        [OMNI_CO_QUICK_STOP_ACTIVE] = "QUICK STOP ACTIVE",
        [OMNI_CO_FAULT_REACTION_ACTIVE] = "FAULT REACTION ACTIVE",
        [OMNI_CO_FAULT] = "FAULT",
    };
    return state >= 0 && state <= OMNI_CO_FAULT ? names[state] : "UNKNOWN";
}

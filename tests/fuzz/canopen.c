/* SPDX-License-Identifier: MIT */
/* The CANopen drive: after a first byte that picks the node id and the wheel,
 * frames of 14 bytes (2 bytes of milliseconds to wait first, ID as 2 bytes
 * little-endian, flags, DLC, 8 data bytes), each given to the drive on a
 * model that steps, observes and ticks the wait before it. Checks what the
 * drive sends and that its states stay what CiA 301 and 402 allow. */
#include <stdlib.h>
#include <string.h>

#include <omnisim/canopen.h>
#include <omnisim/model.h>

#include "fuzz_util.h"

#define FRAME_BYTES 14

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    return 0;
}

static void check_sent(const omni_co_drive *d, const omni_co_tx *tx)
{
    if (tx->count < 0 || tx->count > OMNI_CO_TX_MAX)
        abort();
    for (int k = 0; k < tx->count; k++) {
        const omni_can_frame *f = &tx->frame[k];
        if (f->dlc > 8 || f->id > 0x7FFu || f->flags != 0)
            abort();
        if (f->id == 0x580u + d->node_id && f->dlc != 8)
            abort(); /* an SDO answer is 8 bytes */
        int tpdo = 0; /* (a TPDO may take the EMCY's CAN-ID: CiA 301 allows it) */
        for (int p = 0; p < OMNI_CO_PDOS; p++)
            tpdo |= (d->tpdo[p].cob_id & 0x800007FFu) == f->id;
        if (f->id == (d->cob_emcy & 0x7FFu) && !tpdo && f->dlc != 8)
            abort(); /* so is an EMCY */
        if (f->id <= 0x7Fu || (f->id >= 0x101u && f->id <= 0x180u) || f->id >= 0x780u ||
            (f->id >= 0x6E0u && f->id <= 0x6FFu) || (f->id >= 0x601u && f->id <= 0x67Fu))
            abort(); /* CiA 301's restricted CAN-IDs, which the drive never sends on */
    }
    if (d->state > OMNI_CO_FAULT)
        abort();
    if (d->nmt != OMNI_CO_NMT_PRE_OPERATIONAL && d->nmt != OMNI_CO_NMT_OPERATIONAL &&
        d->nmt != OMNI_CO_NMT_STOPPED)
        abort();
    if (d->sdo.offset > OMNI_CO_SDO_BUFFER)
        abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1 || size > 48 * FRAME_BYTES)
        return 0;
    omni_params p;
    omni_default_params(&p, 3);
    omni_model m;
    omni_error e;
    if (omni_model_init(&m, &p, &e) != OMNI_OK)
        abort(); /* the defaults are valid */
    omni_state s;
    omni_reset(&m, &s);
    omni_inputs in;
    omni_inputs_init(&m, &in);
    in.frame = OMNI_FRAME_WHEELS;
    omni_outputs out;
    memset(&out, 0, sizeof out);
    omni_co_config cfg = {1u + (data[0] & 0x3Fu), (data[0] >> 6) % 3, (data[0] & 0x40u) ? 50000u : 0u};
    omni_co_drive d;
    if (omni_co_drive_init(&d, &m, &cfg) != OMNI_OK)
        abort();
    omni_co_tx tx = {0};
    uint64_t now = 0;
    omni_co_drive_boot(&d, now, &tx);
    check_sent(&d, &tx);
    for (size_t off = 1; off + FRAME_BYTES <= size; off += FRAME_BYTES) {
        const uint8_t *b = data + off;
        /* the wait: at most 7 steps of 1 ms per frame (a step costs more
         * than the frame: the protocol, not the model, is fuzzed here),
         * then up to 8 s more without steps */
        unsigned wait = (unsigned)(b[0] | b[1] << 8);
        for (unsigned i = 0; i < (wait & 0x7u); i++) {
            omni_co_drive_inputs(&d, &in);
            if (omni_control(&m, &s, &in) != OMNI_OK || omni_advance(&m, &s, &in) != OMNI_OK) {
                tx.count = 0;
                omni_co_drive_fault(&d, OMNI_CO_EMCY_SOFTWARE, &tx);
                check_sent(&d, &tx);
                break;
            }
            omni_observe(&m, &s, &in, &out);
            omni_co_drive_observe(&d, &s, &out);
            now += 1000u;
            tx.count = 0;
            omni_co_drive_tick(&d, now, &tx);
            check_sent(&d, &tx);
        }
        now += (wait >> 3) * 1000u; /* and time without steps */
        omni_can_frame f;
        memset(&f, 0, sizeof f);
        f.id = (uint32_t)b[2] | (uint32_t)b[3] << 8;
        f.flags = b[4] & (OMNI_CAN_FLAG_EXT | OMNI_CAN_FLAG_RTR);
        f.dlc = b[5] > 8 ? 8 : b[5];
        memcpy(f.data, b + 6, 8);
        tx.count = 0;
        int kind = omni_co_drive_receive(&d, &f, now, &tx);
        if (kind < OMNI_CO_RX_NONE || kind > OMNI_CO_RX_ERROR)
            abort();
        check_sent(&d, &tx);
        if (kind == OMNI_CO_RX_SYNC) {
            tx.count = 0;
            omni_co_drive_sync_tpdos(&d, &tx);
            check_sent(&d, &tx);
        }
        /* the set-points the drive gives the model are finite */
        omni_co_drive_inputs(&d, &in);
        if (!omni_isfinite(in.setpoint[cfg.wheel]) || !omni_isfinite(in.current_set[cfg.wheel]))
            abort();
        /* only OPERATION ENABLED and QUICK STOP ACTIVE drive the wheel */
        if (in.drive[cfg.wheel] != OMNI_DRIVE_OFF && d.state != OMNI_CO_OPERATION_ENABLED &&
            d.state != OMNI_CO_QUICK_STOP_ACTIVE)
            abort();
    }
    return 0;
}

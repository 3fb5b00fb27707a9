/* SPDX-License-Identifier: MIT */
/* The CAN codec and node: the input as frames of 14 bytes (ID as 4 bytes
 * little-endian, flags, DLC, 8 data bytes) after a first byte that picks the
 * node id, watchdog and wheel count, each decoded, then given to the node on a
 * model that steps and sends its telemetry after every fourth frame (a step
 * costs ten times the rest: stepping less often makes the campaign ten times
 * longer in frames for the same time). */
#include <stdlib.h>
#include <string.h>

#include <omnisim/can.h>
#include <omnisim/model.h>

#include "fuzz_util.h"

#define FRAME_BYTES 14

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1 || size > 64 * FRAME_BYTES)
        return 0;
    unsigned node = data[0] & 0xFu;
    int wheels = 3 + (data[0] >> 4) % 4;
    omni_params p;
    omni_default_params(&p, wheels);
    omni_model m;
    omni_error e;
    if (omni_model_init(&m, &p, &e) != OMNI_OK)
        abort(); /* the defaults are valid */
    omni_state s;
    omni_reset(&m, &s);
    omni_inputs in;
    omni_inputs_init(&m, &in);
    omni_can_node n;
    omni_real timeout = (data[0] & 0x40u) ? OMNI_R(0) : OMNI_R(0.05);
    if (omni_can_node_init(&n, &m, node, OMNI_R(0.01), timeout) != OMNI_OK)
        abort();
    omni_outputs out;
    memset(&out, 0, sizeof out);
    for (size_t off = 1; off + FRAME_BYTES <= size; off += FRAME_BYTES) {
        const uint8_t *b = data + off;
        omni_can_frame f;
        memset(&f, 0, sizeof f);
        f.id = (uint32_t)b[0] | (uint32_t)b[1] << 8 | (uint32_t)b[2] << 16 | (uint32_t)b[3] << 24;
        f.flags = b[4];
        f.dlc = b[5];
        memcpy(f.data, b + 6, 8);
        omni_can_rx rx;
        int kind = omni_can_decode(&f, node, &rx);
        int kind2 = omni_can_node_receive(&n, &m, &s, &in, &f, &rx);
        if (kind != kind2)
            abort(); /* the node decodes as the codec does */
        for (int w = 0; w < wheels; w++)
            if (!omni_isfinite(in.setpoint[w]))
                abort();
        omni_can_node_update(&n, &m, &s, &in);
        if ((off / FRAME_BYTES) % 4 != 0)
            continue;
        omni_step(&m, &s, &in);
        omni_observe(&m, &s, &in, &out);
        if (omni_can_node_due(&n, &s))
            for (int msg = OMNI_CAN_TELEMETRY_FIRST;
                 msg < OMNI_CAN_TELEMETRY_FIRST + OMNI_CAN_TELEMETRY_COUNT; msg++) {
                omni_can_frame t;
                omni_can_node_telemetry(&n, &m, &s, &out, msg, &t);
                if (t.dlc > 8)
                    abort();
            }
    }
    return 0;
}

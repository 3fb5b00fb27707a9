/* SPDX-License-Identifier: MIT */
/* The socketcand text protocol's frames (rawmode): "< send ID DLC B0 ... >"
 * from a client, "< frame ID SECONDS.MICROSECONDS DATA >" to it. */
#ifndef OMNISIM_CLI_SERVE_SOCKETCAND_H
#define OMNISIM_CLI_SERVE_SOCKETCAND_H

#include <stddef.h>
#include <stdint.h>

#include <omnisim/can.h>

/* Room for the longest "< frame ... >" message. */
#define SOCKETCAND_FRAME_MAX 80

/* The tokens of a "send ID DLC B0 ..." message into a frame: ID in hex (8
 * digits or above 0x7FF: extended; SavvyCAN's bit 31 ignored), DLC 0 to 8
 * in decimal, one hex byte a token. Returns 0, or -1 when it is not that. */
int socketcand_parse_send(char **tok, int ntok, omni_can_frame *f);

/* "< frame ID SECONDS.MICROSECONDS DATA >" for a frame at stamp_us; returns
 * its length (no NUL), or 0 when it does not fit in size. */
size_t socketcand_format_frame(char *out, size_t size, const omni_can_frame *f, uint64_t stamp_us);

#endif

/* SPDX-License-Identifier: MIT */
/* Recording the bus in candump's log format (`serve --log`), the form
 * can-utils' canplayer and log2asc read. */
#ifndef OMNISIM_CLI_SERVE_CANDUMP_LOG_H
#define OMNISIM_CLI_SERVE_CANDUMP_LOG_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include <omnisim/can.h>

typedef struct {
    FILE *f;
    char iface[64];
    uint64_t lines;
} candump_log;

/* Opens path for writing (truncates). Returns 0, or -1 with a message in err. */
int candump_log_open(candump_log *log, const char *path, const char *iface, char *err,
                     size_t err_size);
/* One line: "(SECONDS.MICROSECONDS) IFACE ID#DATA", stamp in microseconds.
 * Does nothing when the log is not open. */
void candump_log_frame(candump_log *log, const omni_can_frame *f, uint64_t stamp_us);
/* Formats "ID#DATA" (candump's compact form) into buf (at least 32 bytes). */
void candump_format(char *buf, size_t size, const omni_can_frame *f);
/* Flushes and closes; returns 0, or -1 if a write failed. */
int candump_log_close(candump_log *log);

#endif

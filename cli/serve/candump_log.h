/* SPDX-License-Identifier: MIT */
/* Recording the bus in candump's log format (`serve --log`), the form
 * can-utils' canplayer and log2asc read. */
#ifndef OMNISIM_CLI_SERVE_CANDUMP_LOG_H
#define OMNISIM_CLI_SERVE_CANDUMP_LOG_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include <omnisim/can.h>

/* The lines are gathered in buf and written whole, a bufferful at a time: a line counts
 * once it has been written. The first failed write stops the log, with a message at once, and
 * cuts the file back to the lines written before it (a regular file), so that the file
 * holds exactly the lines counted. */
typedef struct {
    int fd;             /* -1: stopped by a failed write, or closed */
    int opened;         /* --log was given (a zeroed log is not open) */
    int failed;         /* a write failed (the log stopped there) */
    char path[1024];
    char iface[64];
    uint64_t lines;     /* lines written to the file */
    uint64_t pending;   /* lines in buf */
    uint64_t bytes;     /* bytes of the lines written */
    size_t used;
    char buf[16384];
} candump_log;

/* Opens path for writing (truncates). Returns 0, or -1 with a message in err. */
int candump_log_open(candump_log *log, const char *path, const char *iface, char *err,
                     size_t err_size);
/* One line: "(SECONDS.MICROSECONDS) IFACE ID#DATA", stamp in microseconds.
 * Does nothing when the log is not open (or stopped). */
void candump_log_frame(candump_log *log, const omni_can_frame *f, uint64_t stamp_us);
/* The same line with another interface's name (a team's buses in one log). */
void candump_log_frame_on(candump_log *log, const char *iface, const omni_can_frame *f, uint64_t stamp_us);
/* Formats "ID#DATA" (candump's compact form) into buf (at least 32 bytes). */
void candump_format(char *buf, size_t size, const omni_can_frame *f);
/* Writes what is gathered and closes; returns 0, or -1 if a write failed (now or before:
 * the message is printed when it happens). Safe to call again. */
int candump_log_close(candump_log *log);

#endif

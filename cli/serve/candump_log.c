/* SPDX-License-Identifier: MIT */
/* Recording frames in candump's log format (candump_log.h). */
#include <errno.h>
#include <fcntl.h>
#include <string.h>
#include <unistd.h>

#include "serve/candump_log.h"
#include "util/files.h"

int candump_log_open(candump_log *log, const char *path, const char *iface, char *err,
                     size_t err_size)
{
    log->fd = -1;
    log->opened = log->failed = 0;
    log->lines = log->pending = log->bytes = 0;
    log->used = 0;
    snprintf(log->path, sizeof log->path, "%s", path);
    log->fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0666);
    if (log->fd < 0) {
        snprintf(err, err_size, "%s: %s", path, strerror(errno));
        return -1;
    }
    log->opened = 1;
    snprintf(log->iface, sizeof log->iface, "%s", iface);
    return 0;
}

/* Writes buf; on failure stops the log with the message. Returns 0 or -1. */
static int log_flush(candump_log *log)
{
    if (!log->opened || log->fd < 0 || log->used == 0)
        return log->failed ? -1 : 0;
    if (write_all(log->fd, log->buf, log->used) != 0) {
        int saved = errno;
        /* no line cut short: the file holds the lines counted (a device such as /dev/full is
         * not cut: nothing was written to it) */
        int cut = ftruncate(log->fd, (off_t)log->bytes);
        (void)cut;
        fprintf(stderr, "omnisim serve: --log %s: write failed: %s; logging stopped after %llu lines\n",
                log->path, strerror(saved), (unsigned long long)log->lines);
        close(log->fd);
        log->fd = -1;
        log->failed = 1;
        log->used = 0;
        log->pending = 0;
        return -1;
    }
    log->lines += log->pending;
    log->bytes += log->used;
    log->pending = 0;
    log->used = 0;
    return 0;
}

void candump_format(char *buf, size_t size, const omni_can_frame *f)
{
    static const char hex[] = "0123456789ABCDEF";
    int n = (f->flags & OMNI_CAN_FLAG_EXT) ? snprintf(buf, size, "%08X#", (unsigned)f->id)
                                           : snprintf(buf, size, "%03X#", (unsigned)f->id);
    if (n < 0 || (size_t)n >= size)
        return;
    size_t at = (size_t)n;
    if (f->flags & OMNI_CAN_FLAG_RTR) {
        if (at + 3 <= size) {
            buf[at++] = 'R';
            if (f->dlc > 0 && f->dlc <= 8)
                buf[at++] = (char)('0' + f->dlc);
            buf[at] = '\0';
        }
        return;
    }
    unsigned dlc = f->dlc > 8 ? 8u : f->dlc;
    for (unsigned i = 0; i < dlc && at + 3 <= size; i++) {
        buf[at++] = hex[f->data[i] >> 4];
        buf[at++] = hex[f->data[i] & 0xFu];
    }
    buf[at] = '\0';
}

void candump_log_frame(candump_log *log, const omni_can_frame *f, uint64_t stamp_us)
{
    candump_log_frame_on(log, log->iface, f, stamp_us);
}

void candump_log_frame_on(candump_log *log, const char *iface, const omni_can_frame *f, uint64_t stamp_us)
{
    if (!log->opened || log->fd < 0) /* a zeroed log is not open */
        return;
    char text[40];
    candump_format(text, sizeof text, f);
    char line[160];
    int n = snprintf(line, sizeof line, "(%llu.%06llu) %s %s\n", (unsigned long long)(stamp_us / 1000000u),
                     (unsigned long long)(stamp_us % 1000000u), iface, text);
    if (n <= 0 || (size_t)n >= sizeof line)
        return;
    if (log->used + (size_t)n > sizeof log->buf && log_flush(log) != 0)
        return;
    memcpy(log->buf + log->used, line, (size_t)n);
    log->used += (size_t)n;
    log->pending++;
}

int candump_log_close(candump_log *log)
{
    if (!log->opened)
        return 0;
    int bad = log_flush(log) != 0;
    if (log->fd >= 0 && close(log->fd) != 0 && !bad) {
        fprintf(stderr, "omnisim serve: --log %s: write failed: %s\n", log->path, strerror(errno));
        log->failed = bad = 1;
    }
    log->fd = -1;
    return bad || log->failed ? -1 : 0;
}

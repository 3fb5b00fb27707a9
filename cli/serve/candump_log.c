/* SPDX-License-Identifier: MIT */
/* Recording frames in candump's log format (candump_log.h). */
#include <errno.h>
#include <string.h>

#include "serve/candump_log.h"

int candump_log_open(candump_log *log, const char *path, const char *iface, char *err,
                     size_t err_size)
{
    memset(log, 0, sizeof *log);
    log->f = fopen(path, "w");
    if (log->f == NULL) {
        snprintf(err, err_size, "%s: %s", path, strerror(errno));
        return -1;
    }
    snprintf(log->iface, sizeof log->iface, "%s", iface);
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
    if (log->f == NULL)
        return;
    char text[40];
    candump_format(text, sizeof text, f);
    fprintf(log->f, "(%llu.%06llu) %s %s\n", (unsigned long long)(stamp_us / 1000000u),
            (unsigned long long)(stamp_us % 1000000u), log->iface, text);
    log->lines++;
}

int candump_log_close(candump_log *log)
{
    if (log->f == NULL)
        return 0;
    int bad = ferror(log->f);
    if (fclose(log->f) != 0)
        bad = 1;
    log->f = NULL;
    return bad ? -1 : 0;
}

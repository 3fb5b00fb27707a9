/* SPDX-License-Identifier: MIT */
/* The socketcand text protocol's frames (socketcand.h). */
#include "serve/socketcand.h"

#include <stdio.h>
#include <string.h>

#include "util/parse.h"

/* Parses 1..maxdigits hex digits; -1 if not that. */
static long parse_hex(const char *s, size_t maxdigits)
{
    size_t len = strlen(s);
    if (len == 0 || len > maxdigits)
        return -1;
    long v = 0;
    for (size_t i = 0; i < len; i++) {
        int d = hex_digit(s[i]);
        if (d < 0)
            return -1;
        v = v * 16 + d;
    }
    return v;
}

/* "send ID DLC B0 ..." tokens into a frame; 0 on success. */
int socketcand_parse_send(char **tok, int ntok, omni_can_frame *f)
{
    memset(f, 0, sizeof *f);
    if (ntok < 3)
        return -1;
    long id = parse_hex(tok[1], 8);
    if (id < 0)
        return -1;
    if (strlen(tok[1]) == 8 || id > 0x7FF) {
        f->flags |= OMNI_CAN_FLAG_EXT;
        id &= 0x1FFFFFFFL; /* SavvyCAN sets bit 31 for extended IDs */
    }
    f->id = (uint32_t)id;
    const char *d = tok[2];
    if (d[0] < '0' || d[0] > '9' || (d[1] != '\0' && (d[1] < '0' || d[1] > '9' || d[2] != '\0')))
        return -1;
    int dlc = d[1] == '\0' ? d[0] - '0' : (d[0] - '0') * 10 + (d[1] - '0');
    if (dlc > 8 || ntok != 3 + dlc)
        return -1;
    f->dlc = (uint8_t)dlc;
    for (int i = 0; i < dlc; i++) {
        long b = parse_hex(tok[3 + i], 2);
        if (b < 0)
            return -1;
        f->data[i] = (uint8_t)b;
    }
    return 0;
}


size_t socketcand_format_frame(char *out, size_t size, const omni_can_frame *f, uint64_t stamp_us)
{
    static const char hex[] = "0123456789ABCDEF";
    int n = (f->flags & OMNI_CAN_FLAG_EXT)
                ? snprintf(out, size, "< frame %08X %llu.%06llu ", (unsigned)f->id,
                           (unsigned long long)(stamp_us / 1000000u),
                           (unsigned long long)(stamp_us % 1000000u))
                : snprintf(out, size, "< frame %03X %llu.%06llu ", (unsigned)f->id,
                           (unsigned long long)(stamp_us / 1000000u),
                           (unsigned long long)(stamp_us % 1000000u));
    if (n < 0 || (size_t)n + 20 > size)
        return 0;
    size_t len = (size_t)n;
    unsigned dlc = f->dlc > 8 ? 8u : f->dlc;
    if (f->flags & OMNI_CAN_FLAG_RTR)
        dlc = 0;
    for (unsigned i = 0; i < dlc; i++) {
        out[len++] = hex[f->data[i] >> 4];
        out[len++] = hex[f->data[i] & 0xFu];
    }
    out[len++] = ' ';
    out[len++] = '>';
    return len;
}

/* SPDX-License-Identifier: MIT */
/* The socketcand "send" parser: the input split into tokens at blanks, as the
 * TCP server splits a message; every accepted frame formatted back. */
#include <stdlib.h>
#include <string.h>

#include "fuzz_util.h"
#include "serve/socketcand.h"

#define MAX_TOKENS 16

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size > 4096)
        return 0;
    char text[4097];
    memcpy(text, data, size);
    text[size] = '\0';
    char *tok[MAX_TOKENS];
    int ntok = 0;
    for (char *p = text; ntok < MAX_TOKENS;) {
        while (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n')
            *p++ = '\0';
        if (*p == '\0')
            break;
        tok[ntok++] = p;
        while (*p != '\0' && *p != ' ' && *p != '\t' && *p != '\r' && *p != '\n')
            p++;
    }
    omni_can_frame f;
    if (socketcand_parse_send(tok, ntok, &f) != 0)
        return 0;
    if (f.dlc > 8)
        abort();
    char out[SOCKETCAND_FRAME_MAX];
    size_t len = socketcand_format_frame(out, sizeof out, &f, UINT64_C(18446744073709551615));
    if (len < 12 || len > sizeof out || memcmp(out, "< frame ", 8) != 0 || out[len - 1] != '>')
        abort(); /* every frame it accepts can be sent back */
    return 0;
}

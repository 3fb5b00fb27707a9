/* SPDX-License-Identifier: MIT */
/* The scenario loader with --set: the input up to a line "--set" is the
 * scenario file; each line after it is one --set argument. */
#include <stdlib.h>
#include <string.h>

#include "fuzz_util.h"
#include "scenario/scenario.h"

#define MAX_SETS 16

static scenario *sc;

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    sc = malloc(sizeof *sc);
    return sc != NULL ? 0 : 1;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static const char marker[] = "\n--set\n";
    size_t file_size = size;
    for (size_t i = 0; i + sizeof marker - 1 <= size; i++)
        if (memcmp(data + i, marker, sizeof marker - 1) == 0) {
            file_size = i + 1;
            break;
        }
    const char *path = fuzz_scratch("scenario");
    if (fuzz_write_file(path, data, file_size) != 0)
        return 0;

    /* the --set lines, NUL-terminated copies */
    char *text = NULL;
    const char *sets[MAX_SETS];
    size_t set_count = 0;
    if (file_size < size) {
        size_t rest = size - file_size - (sizeof marker - 2);
        text = malloc(rest + 1);
        if (text == NULL)
            return 0;
        memcpy(text, data + file_size + sizeof marker - 2, rest);
        text[rest] = '\0';
        char *p = text;
        while (set_count < MAX_SETS && *p != '\0') {
            sets[set_count++] = p;
            char *nl = strchr(p, '\n');
            if (nl == NULL)
                break;
            *nl = '\0';
            p = nl + 1;
        }
    }
    char err[1024];
    err[0] = '\0';
    if (scenario_load(sc, path, sets, set_count, err, sizeof err) != 0 && err[0] == '\0')
        abort(); /* a refusal always says why */
    free(text);
    return 0;
}

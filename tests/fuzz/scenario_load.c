/* SPDX-License-Identifier: MIT */
/* The scenario loader with --set: the input up to a line "--set" is the
 * scenario file; each line after it is one --set argument. A scenario it
 * accepts then runs as omnisim run starts it: the model built, the run
 * started, its first samples (what the loader admits must run). */
#include <stdlib.h>
#include <string.h>

#include <omnisim/model.h>

#include "fuzz_util.h"
#include "scenario/scenario.h"

#define MAX_SETS 16
#define MAX_SAMPLES 20

static scenario *sc;
static omni_model model;
static scenario_run run;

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
    int loaded = scenario_load(sc, path, sets, set_count, err, sizeof err);
    free(text);
    if (loaded != 0) {
        if (err[0] == '\0')
            abort(); /* a refusal always says why */
        return 0;
    }
    omni_error e;
    if (omni_model_init(&model, &sc->params, &e) != OMNI_OK)
        abort(); /* the loader checked the parameters */
    scenario_run_start(&run, sc, &model);
    omni_outputs out;
    for (int i = 0; i < MAX_SAMPLES && !run.last; i++)
        if (scenario_run_sample(&run, &out) != OMNI_OK)
            break; /* a run may diverge: omnisim run reports it */
    return 0;
}

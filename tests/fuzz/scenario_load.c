/* SPDX-License-Identifier: MIT */
/* The scenario loader with --set: the input up to a line "--set" is the
 * scenario file; each line after it is one --set argument. A scenario it
 * accepts then runs as omnisim run starts it: the model built (a team's by
 * omni_team_init), the run started, its first samples (what the loader admits
 * must run). */
#include <stdlib.h>
#include <string.h>

#include <omnisim/model.h>

#include "fuzz_util.h"
#include "scenario/scenario.h"

#define MAX_SETS 16
#define MAX_SAMPLES 20

static team_scenario *ts;
static omni_model model;
static scenario_run run;
static omni_team_model team_model;
static team_run team;
static omni_team_outputs team_out;

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    ts = malloc(sizeof *ts);
    return ts != NULL ? 0 : 1;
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
    int loaded = team_scenario_load(ts, path, sets, set_count, err, sizeof err);
    free(text);
    if (loaded != 0) {
        team_scenario_free(ts);
        if (err[0] == '\0')
            abort(); /* a refusal always says why */
        return 0;
    }
    if (ts->robots > 0) {
        if (omni_team_init(&team_model, &ts->team, NULL) != OMNI_OK)
            abort(); /* the loader checked the team */
        team_run_start(&team, ts, &team_model);
        for (int i = 0; i < MAX_SAMPLES && !team.last; i++)
            if (team_run_sample(&team, &team_out) != OMNI_OK)
                break;
        team_scenario_free(ts);
        return 0;
    }
    team_scenario_free(ts);
    const scenario *sc = &ts->sc;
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

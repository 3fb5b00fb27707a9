/* SPDX-License-Identifier: MIT */
/* The log of omnisim fit: the input as a file (a CSV, or a candump log when it starts with
 * '('), read for the paper robot, its noise estimated, and, when it is short, simulated. */
#include <math.h>
#include <stdlib.h>

#include "fit/log.h"
#include "fit/simulate.h"
#include "fuzz_util.h"

static const char scenario_text[] = "[sim]\nduration = 1\n[robot]\nmass = 17\n[wheel.1]\nnormal = 60\n"
                                    "[friction]\nmu_max = 0.25\n[encoder]\ncpr = 0\n[can]\ntimeout = 0.05\n"
                                    "[command]\n0 = 1 0 0\n";
static scenario *sc;
static fit_problem *pb;
static fit_sim fs;

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    char err[512];
    sc = malloc(sizeof *sc);
    pb = calloc(1, sizeof *pb);
    if (sc == NULL || pb == NULL ||
        scenario_load_text(sc, "fuzz.ini", scenario_text, sizeof scenario_text - 1, NULL, 0, err, sizeof err) != 0)
        abort();
    pb->scenario_path = "fuzz.ini";
    pb->scenario_text = (char *)(void *)(uintptr_t)scenario_text;
    pb->scenario_size = sizeof scenario_text - 1;
    pb->dt = scenario_step_seconds(&sc->params);
    pb->duration = sc->duration;
    pb->free_count = 1;
    snprintf(pb->free[0].key, sizeof pb->free[0].key, "friction.mu_max");
    pb->free[0].info = omni_param_find("friction", "mu_max");
    if (pb->free[0].info == NULL || fit_sim_init(&fs, pb) != 0)
        abort();
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const char *path = fuzz_scratch("fitlog");
    if (fuzz_write_file(path, data, size) != 0)
        return 0;
    static const char *const ignore[] = {"note"};
    char err[1024];
    err[0] = '\0';
    fit_log *log = &pb->log;
    if (fit_log_read(log, path, sc, ignore, 1, err, sizeof err) != 0) {
        if (err[0] == '\0' || log->samples != NULL || log->sample_count != 0 || log->events != NULL)
            abort(); /* a refusal says why and leaves the log empty */
        return 0;
    }
    if (log->sample_count == 0 || log->column_count == 0)
        abort();
    for (size_t i = 0; i < log->sample_count; i++) {
        const fit_sample *s = &log->samples[i];
        if (s->column < 0 || (size_t)s->column >= log->column_count || !isfinite(s->value) || !(s->t >= 0.0) ||
            s->t > log->t_end + 1e-9 || (i > 0 && s->t < log->samples[i - 1].t))
            abort(); /* in time order, finite, within the log */
    }
    fit_log_estimate_sigmas(log);
    for (size_t c = 0; c < log->column_count; c++)
        if (!(log->columns[c].sigma > 0.0) || !isfinite(log->columns[c].sigma))
            abort();
    if (log->steps <= 400) {
        double p = 0.3, *r = malloc(log->sample_count * sizeof *r);
        if (r != NULL && fit_sim_residuals(&fs, &p, r, err, sizeof err) == 0)
            for (size_t i = 0; i < log->sample_count; i++)
                if (isnan(r[i]))
                    abort(); /* every sample compared */
        free(r);
    }
    fit_log_free(log);
    return 0;
}

/* SPDX-License-Identifier: MIT */
/* Running one point of a sweep (run_point.h). */
#include "sweep/run_point.h"

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <omnisim/metrics.h>

#include "csv/csv_write.h"
#include "sweep/columns.h"
#include "sweep/points.h"

int point_runner_init(point_runner *w, const study *st)
{
    memset(w, 0, sizeof *w);
    w->sc = malloc(sizeof *w->sc);
    if (w->sc == NULL)
        return -1;
    snprintf(w->runs_dir, sizeof w->runs_dir, "%s/runs", st->dir);
    char digits[32];
    w->digits = snprintf(digits, sizeof digits, "%ld", st->runs > 1 ? st->runs - 1 : 1);
    return 0;
}

void point_runner_free(point_runner *w)
{
    free(w->sc);
    w->sc = NULL;
}

/* The scenario of the point loaded and its model made; 0, or -1 with the reason in err. */
static int load_point(const study *st, point_runner *w, const point_sets *ps, char *err, size_t err_size)
{
    if (scenario_load(w->sc, st->path, ps->sets, ps->count, err, err_size) != 0)
        return -1;
    omni_error perr;
    if (omni_model_init(&w->model, &w->sc->params, &perr) != OMNI_OK) {
        snprintf(err, err_size, "%s.%s %s", perr.section, perr.key, perr.message);
        return -1;
    }
    return 0;
}

void run_point(const study *st, point_runner *w, long run, char *row, size_t size)
{
    point_sets ps;
    char err[SWEEP_ERR_MAX];
    point_build(st, run, &ps);
    if (load_point(st, w, &ps, err, sizeof err) != 0) {
        columns_format_row(st, run, &ps, NULL, err, row, size);
        return;
    }
    const scenario *sc = w->sc;
    omni_model *m = &w->model;
    csv_writer *csv = NULL;
    static csv_writer writer; /* worker process only: large, one at a time */
    if (st->keep_runs) {
        char name[300];
        snprintf(name, sizeof name, "%s-%0*ld", st->name, w->digits, run);
        if (csv_open(&writer, w->runs_dir, name, m->n, err, sizeof err) != 0) {
            columns_format_row(st, run, &ps, NULL, err, row, size);
            return;
        }
        csv = &writer;
    }
    const uint64_t every = scenario_output_every(sc, m);
    omni_outputs out = {0};
    omni_metrics_acc acc;
    omni_metrics_init(&acc, m, omni_from_double(sc->duration));
    scenario_run sr;
    scenario_run_start(&sr, sc, m);
    for (;;) {
        int rc = scenario_run_sample(&sr, &out);
        if (rc == OMNI_ERR_INPUT) {
            snprintf(err, sizeof err, "inputs rejected at t = %.6g s", sr.t);
            break;
        }
        omni_metrics_step(&acc, m, &sr.in, &out);
        if (csv != NULL && (sr.k % every == 0 || sr.last))
            csv_row(csv, sr.t, &out);
        if (sr.last) {
            err[0] = '\0';
            break;
        }
        if (rc != OMNI_OK) {
            snprintf(err, sizeof err, "diverged at t = %.6g s", sr.t);
            break;
        }
    }
    if (err[0] != '\0') {
        if (csv != NULL)
            csv_discard(csv);
        columns_format_row(st, run, &ps, NULL, err, row, size);
        return;
    }
    if (csv != NULL && csv_commit(csv, err, sizeof err) != 0) {
        columns_format_row(st, run, &ps, NULL, err, row, size);
        return;
    }
    omni_metrics r;
    omni_metrics_finish(&acc, m, &sr.s, &r);
    columns_format_row(st, run, &ps, &r, NULL, row, size);
}

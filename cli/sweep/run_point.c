/* SPDX-License-Identifier: MIT */
/* Running points of a sweep (run_point.h). */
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
    for (int p = 0; p < POINTS_AT_ONCE; p++) {
        w->sc[p] = malloc(sizeof *w->sc[p]);
        if (w->sc[p] == NULL) {
            point_runner_free(w);
            return -1;
        }
    }
    snprintf(w->runs_dir, sizeof w->runs_dir, "%s/runs", st->dir);
    char digits[32];
    w->digits = snprintf(digits, sizeof digits, "%ld", st->runs > 1 ? st->runs - 1 : 1);
    return 0;
}

void point_runner_free(point_runner *w)
{
    for (int p = 0; p < POINTS_AT_ONCE; p++) {
        free(w->sc[p]);
        w->sc[p] = NULL;
    }
}

/* The scenario of the point loaded and its model made; 0, or -1 with the reason in err. */
static int load_point(const study *st, scenario *sc, omni_model *m, const point_sets *ps, char *err,
                      size_t err_size)
{
    if (scenario_source_load(sc, st->source, ps->sets, ps->count, err, err_size) != 0)
        return -1;
    omni_error perr;
    if (omni_model_init(m, &sc->params, &perr) != OMNI_OK) {
        snprintf(err, err_size, "%s.%s %s", perr.section, perr.key, perr.message);
        return -1;
    }
    return 0;
}

/* One point in the batch: its run, and what it ended with. */
typedef struct {
    long run;
    point_sets ps;
    scenario_run sr;
    omni_metrics_acc acc;
    csv_writer *csv; /* NULL without --keep-runs */
    uint64_t every;
    int going;
    char err[SWEEP_ERR_MAX];
} lane;

/* The sample just produced: into the metrics and the run's CSV. */
static void lane_record(lane *ln, const omni_model *m, const omni_outputs *out)
{
    omni_metrics_step(&ln->acc, m, &ln->sr.in, out);
    if (ln->csv != NULL && (ln->sr.k % ln->every == 0 || ln->sr.last))
        csv_row(ln->csv, ln->sr.t, out);
}

static void lane_row(const study *st, lane *ln, const omni_model *m, char *row, size_t size)
{
    if (ln->err[0] == '\0' && ln->csv != NULL && csv_commit(ln->csv, ln->err, sizeof ln->err) != 0) {
        columns_format_row(st, ln->run, &ln->ps, NULL, ln->err, row, size);
        return;
    }
    if (ln->err[0] != '\0') {
        if (ln->csv != NULL)
            csv_discard(ln->csv);
        columns_format_row(st, ln->run, &ln->ps, NULL, ln->err, row, size);
        return;
    }
    omni_metrics r;
    omni_metrics_finish(&ln->acc, m, &ln->sr.s, &r);
    columns_format_row(st, ln->run, &ln->ps, &r, NULL, row, size);
}

void run_points(const study *st, point_runner *w, const long *runs, int count, char *rows, size_t row_size)
{
    static lane lanes[POINTS_AT_ONCE];          /* worker process only: large */
    static csv_writer writers[POINTS_AT_ONCE];
    const omni_model *models[POINTS_AT_ONCE];
    omni_state *states[POINTS_AT_ONCE];
    const omni_inputs *inputs[POINTS_AT_ONCE];
    omni_metrics_acc *accs[POINTS_AT_ONCE];
    omni_real durations[POINTS_AT_ONCE];
    unsigned going = 0u;
    int loaded = 0;
    for (int p = 0; p < count; p++) {
        lane *ln = &lanes[p];
        ln->run = runs[p];
        ln->csv = NULL;
        ln->going = 0;
        point_build(st, ln->run, &ln->ps);
        models[p] = &w->model[p];
        if (load_point(st, w->sc[p], &w->model[p], &ln->ps, ln->err, sizeof ln->err) != 0)
            continue;
        loaded++;
        const omni_model *m = &w->model[p];
        if (st->keep_runs) {
            char name[300];
            snprintf(name, sizeof name, "%s-%0*ld", st->name, w->digits, ln->run);
            if (csv_open(&writers[p], w->runs_dir, name, m->n, ln->err, sizeof ln->err) != 0)
                continue;
            ln->csv = &writers[p];
        }
        ln->err[0] = '\0';
        ln->every = scenario_output_every(w->sc[p], m);
        durations[p] = omni_from_double(w->sc[p]->duration);
        omni_metrics_init(&ln->acc, m, durations[p]);
        accs[p] = &ln->acc;
        scenario_run_start(&ln->sr, w->sc[p], m);
        states[p] = &ln->sr.s;
        inputs[p] = &ln->sr.in;
        ln->going = 1;
        going |= 1u << p;
    }
    static omni_batch batch;          /* (7.7 kB, 6.5 kB, 1.6 kB and 4.4 kB) */
    static omni_batch_state held;
    static omni_batch_signals signals;
    static omni_metrics_lanes metrics; /* the lanes' metrics at once; the others' in their accumulators */
    held.held = 0u;
    unsigned in_lanes = 0u;
    if (loaded > 0) {
        int first = 0;
        while (!(going & (1u << first)))
            first++;
        for (int p = 0; p < count; p++) /* (a point that failed to load: a loaded one's model, not stepped) */
            if (!(going & (1u << p)))
                models[p] = models[first];
        omni_batch_init(&batch, models, count);
        omni_batch_hold(&batch, &held, states, going); /* (the lanes that step in the batch's layout) */
        in_lanes = omni_metrics_lanes_init(&metrics, models, durations, going);
    }
    while (going != 0u) {
        /* Each lane's next inputs; the last sample ticked and observed, the others tick with the step. */
        unsigned stepping = 0u;
        omni_outputs out[POINTS_AT_ONCE];
        int rc[POINTS_AT_ONCE];
        for (int p = 0; p < count; p++) {
            if (!(going & (1u << p)))
                continue;
            lane *ln = &lanes[p];
            scenario_run_schedule(&ln->sr);
            if (!ln->sr.last) {
                stepping |= 1u << p; /* (the controller ticks with the step) */
                continue;
            }
            omni_batch_release(&batch, &held, states, 1u << p);
            if (in_lanes & (1u << p)) /* (the last sample fed one by one) */
                omni_metrics_lanes_acc(&metrics, p, &ln->acc);
            in_lanes &= ~(1u << p);
            if (omni_control(&w->model[p], &ln->sr.s, &ln->sr.in) != OMNI_OK) {
                snprintf(ln->err, sizeof ln->err, "inputs rejected at t = %.6g s", ln->sr.t);
                going &= ~(1u << p);
            } else {
                omni_observe(&w->model[p], &ln->sr.s, &ln->sr.in, &out[p]);
                lane_record(ln, &w->model[p], &out[p]);
                going &= ~(1u << p);
            }
        }
        if (stepping == 0u)
            break;
        /* the metrics from the lanes' signals; whole outputs only for the runs' CSVs */
        omni_batch_step_held(&batch, &held, states, inputs, st->keep_runs ? out : NULL, &signals, rc, stepping);
        unsigned recorded = 0u;
        for (int p = 0; p < count; p++) {
            if (!(stepping & (1u << p)))
                continue;
            lane *ln = &lanes[p];
            if (rc[p] == OMNI_ERR_INPUT) {
                snprintf(ln->err, sizeof ln->err, "inputs rejected at t = %.6g s", ln->sr.t);
                going &= ~(1u << p);
                continue;
            }
            recorded |= 1u << p; /* the signals at t, also of a step that failed */
            if (ln->csv != NULL && (ln->sr.k % ln->every == 0 || ln->sr.last))
                csv_row(ln->csv, ln->sr.t, &out[p]);
            if (rc[p] != OMNI_OK) {
                snprintf(ln->err, sizeof ln->err, "diverged at t = %.6g s", ln->sr.t);
                going &= ~(1u << p);
            }
        }
        omni_metrics_lanes_step(&metrics, models, inputs, &signals, recorded & in_lanes);
        if (recorded & ~in_lanes)
            omni_metrics_step_lanes(accs, models, inputs, &signals, recorded & ~in_lanes);
    }
    for (int p = 0; p < count; p++)
        if (in_lanes & (1u << p))
            omni_metrics_lanes_acc(&metrics, p, &lanes[p].acc);
    if (loaded > 0)
        omni_batch_release(&batch, &held, states, held.held);
    for (int p = 0; p < count; p++)
        lane_row(st, &lanes[p], &w->model[p], rows + (size_t)p * row_size, row_size);
}

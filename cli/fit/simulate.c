/* SPDX-License-Identifier: MIT */
/* One simulation of a fit (simulate.h). */
#include "fit/simulate.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "util/message.h"

#define STEP_TOLERANCE 1e-9 /* s, as the schedule counts event times */
#define PI 3.14159265358979323846

int fit_sim_init(fit_sim *fs, const fit_problem *pb)
{
    memset(fs, 0, sizeof *fs);
    fs->pb = pb;
    fs->sc = malloc(sizeof *fs->sc);
    return fs->sc == NULL ? -1 : 0;
}

void fit_sim_free(fit_sim *fs)
{
    free(fs->sc);
    fs->sc = NULL;
}

void fit_set_string(const fit_problem *pb, size_t k, double value, char *buf, size_t size)
{
    for (int digits = 9; digits <= 17; digits++) {
        snprintf(buf, size, "%s=%.*g", pb->free[k].key, digits, value);
        const double back = strtod(strchr(buf, '=') + 1, NULL);
        if (!(back < value) && !(back > value))
            return;
    }
}

double fit_residual(const fit_column *c, double simulated, double logged)
{
    double d = simulated - logged;
    if (c->signal == FIT_HEADING) {
        d = remainder(d, 2.0 * PI);
        if (d <= -PI)
            d += 2.0 * PI;
    }
    return d / c->sigma;
}

/* The signal a column measures, from the outputs of a sample. */
static double signal_of(const fit_column *c, const omni_outputs *o)
{
    const int i = c->wheel;
    switch (c->signal) {
    case FIT_X: return omni_to_double(o->pose[0]);
    case FIT_Y: return omni_to_double(o->pose[1]);
    case FIT_HEADING: return omni_to_double(o->pose[2]);
    case FIT_VX: return omni_to_double(o->vel[0]);
    case FIT_VY: return omni_to_double(o->vel[1]);
    case FIT_OMEGA: return omni_to_double(o->vel[2]);
    case FIT_W: return omni_to_double(o->wheel[i]);
    case FIT_W_MEASURED: return omni_to_double(o->wheel_meas[i]);
    case FIT_W_SET: return omni_to_double(o->wheel_set[i]);
    case FIT_SLIP: return omni_to_double(o->slip[i]);
    case FIT_FORCE: return omni_to_double(o->force[i]);
    case FIT_NORMAL: return omni_to_double(o->normal[i]);
    case FIT_CURRENT: return omni_to_double(o->current[i]);
    default: return omni_to_double(o->voltage[i]);
    }
}

/* The log's commands up to the applied-th over the scenario's inputs: before the log's first, all
 * zero (the log's commands replace the scenario's). */
static void apply_command(const fit_log *log, size_t applied, int wheels, omni_inputs *in)
{
    static const fit_command none;
    const fit_command *cmd = applied > 0 ? &log->commands[applied - 1] : &none;
    in->frame = log->command_kind == FIT_COMMAND_LOCAL ? OMNI_FRAME_LOCAL : OMNI_FRAME_WHEELS;
    for (int i = 0; i < OMNI_MAX_WHEELS; i++) {
        const int used = log->command_kind == FIT_COMMAND_LOCAL ? i < 3 : i < wheels;
        const omni_real v = used ? omni_from_double(cmd->value[i]) : OMNI_R(0.0);
        in->setpoint[i] = log->command_kind == FIT_COMMAND_VOLTAGE ? OMNI_R(0.0) : v;
        in->voltage[i] = log->command_kind == FIT_COMMAND_VOLTAGE ? v : OMNI_R(0.0);
    }
}

/* A CSV log: the samples at time t are interpolated between the CSV rows (signals just after
 * the controller's tick) of the steps around t. */
static int run_csv(fit_sim *fs, double *r, char *err, size_t err_size)
{
    const fit_problem *pb = fs->pb;
    const fit_log *log = &pb->log;
    const scenario *sc = fs->sc;
    const omni_model *m = &fs->model;
    const double dt = pb->dt;
    omni_state s;
    omni_inputs in;
    omni_outputs out, before;
    omni_reset(m, &s);
    omni_inputs_init(m, &in);
    size_t next_sample = 0, next_command = 0;
    double next_event = -(double)INFINITY;
    for (uint64_t k = 0; k <= log->steps; k++) {
        const double t = (double)k * dt;
        int changed = 0;
        if (t + STEP_TOLERANCE >= next_event) {
            scenario_inputs_at(sc, t, &in);
            next_event = scenario_next_event(sc, t);
            changed = 1;
        }
        while (next_command < log->command_count && log->commands[next_command].t <= t + STEP_TOLERANCE) {
            next_command++;
            changed = 1;
        }
        if (changed && log->command_count > 0)
            apply_command(log, next_command, m->n, &in);
        if (omni_control(m, &s, &in) != OMNI_OK) {
            set_error(err, err_size, "inputs rejected at t = %.6g s", t);
            return -1;
        }
        int rc = k == log->steps ? (omni_observe(m, &s, &in, &out), OMNI_OK) : omni_advance_observed(m, &s, &in, &out);
        for (; next_sample < log->sample_count && log->samples[next_sample].t <= t + STEP_TOLERANCE; next_sample++) {
            const fit_sample *smp = &log->samples[next_sample];
            const fit_column *c = &log->columns[smp->column];
            double v = signal_of(c, &out);
            const double a = (t - smp->t) / dt; /* weight of the step before */
            if (a > STEP_TOLERANCE / dt && k > 0)
                v = a * signal_of(c, &before) + (1.0 - a) * v;
            r[next_sample] = fit_residual(c, v, smp->value);
        }
        if (rc != OMNI_OK) {
            set_error(err, err_size, "diverged at t = %.6g s", t);
            return -1;
        }
        before = out;
    }
    return 0;
}

/* A candump log: its received frames go to a CAN node as serve's omnisim profile gives them,
 * each before the step at its time; a telemetry frame is compared with the signals the node
 * would have sent there (not rounded to the frame's counts, so that the residuals stay smooth in
 * the parameters). */
static int run_candump(fit_sim *fs, double *r, char *err, size_t err_size)
{
    const fit_problem *pb = fs->pb;
    const fit_log *log = &pb->log;
    const scenario *sc = fs->sc;
    const omni_model *m = &fs->model;
    omni_state s;
    omni_inputs in, ext;
    omni_outputs out;
    omni_can_node node;
    omni_reset(m, &s);
    omni_inputs_init(m, &in);
    omni_inputs_init(m, &ext);
    if (omni_can_node_init(&node, m, log->node, omni_from_double(sc->can_period), omni_from_double(sc->can_timeout)) !=
        OMNI_OK) {
        set_error(err, err_size, "bad [can] settings (node %u, period %g s, timeout %g s)", log->node,
                  sc->can_period, sc->can_timeout);
        return -1;
    }
    size_t e = 0;
    for (uint64_t k = 0;; k++) {
        for (; e < log->event_count && log->events[e].step <= k; e++) {
            const fit_event *ev = &log->events[e];
            if (ev->received) {
                omni_can_rx rx;
                omni_can_node_receive(&node, m, &s, &in, &ev->frame, &rx);
                continue;
            }
            omni_observe(m, &s, &in, &out);
            for (int j = 0; j < ev->samples; j++) {
                const fit_sample *smp = &log->samples[ev->first_sample + (size_t)j];
                const fit_column *c = &log->columns[smp->column];
                r[ev->first_sample + (size_t)j] = fit_residual(c, signal_of(c, &out), smp->value);
            }
        }
        if (k >= log->steps)
            return 0;
        if (sc->external_count > 0) {
            scenario_inputs_at(sc, (double)k * pb->dt, &ext);
            in.force[0] = ext.force[0];
            in.force[1] = ext.force[1];
            in.torque = ext.torque;
        }
        omni_can_node_update(&node, m, &s, &in);
        if (omni_control(m, &s, &in) != OMNI_OK) {
            set_error(err, err_size, "inputs rejected at t = %.6g s", (double)k * pb->dt);
            return -1;
        }
        if (omni_advance(m, &s, &in) != OMNI_OK) {
            set_error(err, err_size, "diverged at t = %.6g s", (double)k * pb->dt);
            return -1;
        }
    }
}

int fit_sim_residuals(fit_sim *fs, const double *p, double *r, char *err, size_t err_size)
{
    const fit_problem *pb = fs->pb;
    const char *sets[64 + FIT_MAX_FREE];
    char text[FIT_MAX_FREE][FIT_NAME_MAX + 40];
    size_t count = 0;
    for (size_t k = 0; k < pb->set_count && count < 64; k++)
        sets[count++] = pb->sets[k];
    for (size_t k = 0; k < pb->free_count; k++) {
        fit_set_string(pb, k, p[k], text[k], sizeof text[k]);
        sets[count++] = text[k];
    }
    fs->runs++;
    char why[FIT_ERR_MAX];
    if (scenario_load_text(fs->sc, pb->scenario_path, pb->scenario_text, pb->scenario_size, sets, count, why,
                           sizeof why) != 0) {
        set_error(err, err_size, "%s", why);
        return -1;
    }
    omni_error perr;
    if (omni_model_init(&fs->model, &fs->sc->params, &perr) != OMNI_OK) {
        set_error(err, err_size, "%s.%s %s", perr.section, perr.key, perr.message);
        return -1;
    }
#if defined(OMNI_NUM_FIXED)
    /* A fit differentiates the run by its parameters: the 32-bit kernel's
     * rounding moves a run by some 1e-6 m in steps as a parameter changes
     * (docs/numeric.md), and the finite differences of a weakly determined
     * parameter would follow those steps. The Q31.32 kernel takes the fit's
     * runs, a smooth function of the parameters. */
    fs->model.q.usable = 0;
#endif
    return pb->log.kind == FIT_LOG_CANDUMP ? run_candump(fs, r, err, err_size) : run_csv(fs, r, err, err_size);
}

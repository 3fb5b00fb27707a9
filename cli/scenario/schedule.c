/* SPDX-License-Identifier: MIT */
/* The schedule of a scenario: [command] and [external] lines as they are
 * read, and as a run samples them. */
#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdlib.h>

#include "scenario/loader.h"

/* Parses up to max whitespace-separated numbers; returns how many, or -1. */
static int parse_list(const char *text, double *out, int max)
{
    int count = 0;
    const char *p = text;
    for (;;) {
        while (isspace((unsigned char)*p))
            p++;
        if (*p == '\0')
            return count;
        if (count == max)
            return -1;
        char *end;
        errno = 0;
        double v = strtod(p, &end);
        if (end == p || errno == ERANGE || !isfinite(v) || (*end != '\0' && !isspace((unsigned char)*end)))
            return -1;
        out[count++] = v;
        p = end;
    }
}

static int compare_events(const void *a, const void *b)
{
    const scenario_event *x = a, *y = b;
    return x->t < y->t ? -1 : (x->t > y->t ? 1 : x->line - y->line);
}

/* [command] TIME = V1 V2 ... and [external] TIME = FX FY TAU. */
int schedule_add(loader *ld, entry *e, scenario *sc, int external)
{
    e->used = 1;
    size_t *count = external ? &sc->external_count : &sc->command_count;
    scenario_event *list = external ? sc->external : sc->command;
    double t;
    if (!is_real(e->key, &t))
        return failf(ld, e, "[%s] '%s': expected TIME = values, and '%s' is not a time", e->section, e->key,
                     e->key);
    if (t < 0.0)
        return failf(ld, e, "[%s] time %s is negative", e->section, e->key);
    if (*count >= SCENARIO_MAX_EVENTS)
        return failf(ld, e, "[%s] has more than %d lines", e->section, SCENARIO_MAX_EVENTS);
    scenario_event *ev = &list[(*count)++];
    ev->t = t;
    ev->line = e->line;
    int got = parse_list(e->value, ev->value, OMNI_MAX_WHEELS);
    int want = external || sc->command_frame == OMNI_FRAME_LOCAL ? 3 : sc->params.wheel_count;
    if (got < 0)
        return failf(ld, e, "[%s] %s = '%s': values must be finite numbers separated by spaces", e->section,
                     e->key, e->value);
    if (got != want)
        return failf(ld, e, "[%s] %s: expected %d values (%s), got %d", e->section, e->key, want,
                     external ? "fx fy tau" :
                     sc->command_frame == OMNI_FRAME_LOCAL ? "vx vy omega" : "one per wheel", got);
    for (int k = 0; k < got; k++)
        if (!(fabs(ev->value[k]) <= SCENARIO_MAX_VALUE))
            return failf(ld, e, "[%s] %s: value %d = %g is out of range (at most %g in magnitude)", e->section,
                         e->key, k + 1, ev->value[k], SCENARIO_MAX_VALUE);
    return 0;
}

int schedule_sort(loader *ld, scenario *sc, int external)
{
    size_t count = external ? sc->external_count : sc->command_count;
    scenario_event *list = external ? sc->external : sc->command;
    qsort(list, count, sizeof *list, compare_events);
    for (size_t k = 1; k < count; k++)
        if (!(list[k].t > list[k - 1].t)) {
            entry probe = {{0}, {0}, {0}, list[k].line, NULL, 0};
            return failf(ld, &probe, "[%s] time %g is given twice (also on line %d)",
                         external ? "external" : "command", list[k].t, list[k - 1].line);
        }
    return 0;
}

static size_t latest_at(const scenario_event *list, size_t count, double t)
{
    /* The last event with time <= t (to a nanosecond: times are k * dt). */
    size_t lo = 0, hi = count;
    while (lo < hi) {
        size_t mid = (lo + hi) / 2;
        if (list[mid].t <= t + 1e-9)
            lo = mid + 1;
        else
            hi = mid;
    }
    return lo; /* number of events at or before t */
}

double scenario_next_event(const scenario *sc, double t)
{
    size_t c = latest_at(sc->command, sc->command_count, t);
    size_t e = latest_at(sc->external, sc->external_count, t);
    double next = (double)INFINITY;
    if (c < sc->command_count)
        next = sc->command[c].t;
    if (e < sc->external_count && sc->external[e].t < next)
        next = sc->external[e].t;
    return next;
}

double scenario_step_seconds(const omni_params *p)
{
#if defined(OMNI_NUM_FLOAT) || defined(OMNI_NUM_FIXED)
    char text[48]; /* 7 significant digits of a float; 9 decimals of 2^-32 s */
#if defined(OMNI_NUM_FLOAT)
    snprintf(text, sizeof text, "%.7g", omni_to_double(p->dt));
#else
    snprintf(text, sizeof text, "%.9f", omni_to_double(p->dt));
#endif
    const double decimal = strtod(text, NULL);
    return decimal > 0.0 ? decimal : omni_to_double(p->dt); /* (a dt of a few counts) */
#else
    return p->dt;
#endif
}

uint64_t scenario_output_every(const scenario *sc, const omni_model *m)
{
    return (uint64_t)(sc->output_interval / scenario_step_seconds(&m->p) + 0.5);
}

void scenario_run_start(scenario_run *r, const scenario *sc, const omni_model *m)
{
    r->sc = sc;
    r->m = m;
    omni_reset(m, &r->s);
    omni_inputs_init(m, &r->in);
    r->dt = scenario_step_seconds(&m->p);
    r->steps = (uint64_t)(sc->duration / r->dt + 0.5);
    r->k = 0;
    r->t = 0.0;
    r->last = 0;
    r->next = 0;
    r->next_event = -(double)INFINITY;
}

int scenario_run_tick(scenario_run *r)
{
    r->k = r->next++;
    r->t = (double)r->k * r->dt;
    r->last = r->k >= r->steps;
    if (r->t + 1e-9 >= r->next_event) { /* the schedule changes only at its events */
        scenario_inputs_at(r->sc, r->t, &r->in);
        r->next_event = scenario_next_event(r->sc, r->t);
    }
    /* (the loader admits finite numbers only) */
    return omni_control(r->m, &r->s, &r->in) != OMNI_OK ? OMNI_ERR_INPUT : OMNI_OK;
}

int scenario_run_sample(scenario_run *r, omni_outputs *out)
{
    if (scenario_run_tick(r) != OMNI_OK)
        return OMNI_ERR_INPUT;
    if (r->last) {
        omni_observe(r->m, &r->s, &r->in, out);
        return OMNI_OK;
    }
    /* the signals at t from the step's own first evaluation */
    return omni_advance_observed(r->m, &r->s, &r->in, out);
}

void scenario_inputs_at(const scenario *sc, double t, omni_inputs *in)
{
    size_t c = latest_at(sc->command, sc->command_count, t);
    size_t e = latest_at(sc->external, sc->external_count, t);
    const int n = sc->params.wheel_count;
    in->frame = sc->command_frame == OMNI_FRAME_WHEELS ? OMNI_FRAME_WHEELS : OMNI_FRAME_LOCAL;
    for (int i = 0; i < OMNI_MAX_WHEELS; i++) {
        double v = c > 0 && i < (sc->command_frame == OMNI_FRAME_LOCAL ? 3 : n) ? sc->command[c - 1].value[i] : 0.0;
        in->setpoint[i] = sc->command_frame == SCENARIO_FRAME_VOLTAGE ? OMNI_R(0.0) : omni_from_double(v);
        in->voltage[i] = sc->command_frame == SCENARIO_FRAME_VOLTAGE ? omni_from_double(v) : OMNI_R(0.0);
    }
    for (int k = 0; k < 2; k++)
        in->force[k] = e > 0 ? omni_from_double(sc->external[e - 1].value[k]) : OMNI_R(0.0);
    in->torque = e > 0 ? omni_from_double(sc->external[e - 1].value[2]) : OMNI_R(0.0);
}

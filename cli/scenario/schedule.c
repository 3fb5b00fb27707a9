/* SPDX-License-Identifier: MIT */
/* The schedule of a scenario: [command] and [external] lines (and a team's
 * [dribble] and [kick]) as they are read, and as a run samples them. */
#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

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

/* The values of a [dribble] line: on or off. */
static int parse_dribble(loader *ld, entry *e, scenario_event *ev)
{
    if (strcmp(e->value, "on") != 0 && strcmp(e->value, "off") != 0)
        return failf(ld, e, "[%s] %s = '%s': must be on or off", e->section, e->key, e->value);
    ev->value[0] = strcmp(e->value, "on") == 0 ? 1.0 : 0.0;
    return 0;
}

/* The values of a line of the other kinds: numbers, as many as the kind and frame take. */
static int parse_values(loader *ld, entry *e, scenario_event *ev, int kind, int frame, int wheels)
{
    int got = parse_list(e->value, ev->value, OMNI_MAX_WHEELS);
    int want = kind == SCHEDULE_KICK ? 1 : kind == SCHEDULE_EXTERNAL || frame == OMNI_FRAME_LOCAL ? 3 : wheels;
    if (got < 0)
        return failf(ld, e, "[%s] %s = '%s': values must be finite numbers separated by spaces", e->section,
                     e->key, e->value);
    if (got != want)
        return failf(ld, e, "[%s] %s: expected %d value%s (%s), got %d", e->section, e->key, want,
                     want == 1 ? "" : "s",
                     kind == SCHEDULE_KICK ? "the impulse, N s" : kind == SCHEDULE_EXTERNAL ? "fx fy tau" :
                     frame == OMNI_FRAME_LOCAL ? "vx vy omega" : "one per wheel", got);
    for (int k = 0; k < got; k++)
        if (!(fabs(ev->value[k]) <= SCENARIO_MAX_VALUE))
            return failf(ld, e, "[%s] %s: value %d = %g is out of range (at most %g in magnitude)", e->section,
                         e->key, k + 1, ev->value[k], SCENARIO_MAX_VALUE);
    if (kind == SCHEDULE_KICK && !(ev->value[0] > 0.0))
        return failf(ld, e, "[%s] %s = %s: a kick's impulse must be > 0 N s", e->section, e->key, e->value);
    return 0;
}

/* A new event at the end of list: a scenario's array holds SCENARIO_MAX_EVENTS, a
 * team's list grows to as many. NULL after failf. */
static scenario_event *new_event(loader *ld, entry *e, scenario_list *list)
{
    if (list->count >= SCENARIO_MAX_EVENTS) {
        failf(ld, e, "[%s] has more than %d lines", e->section, SCENARIO_MAX_EVENTS);
        return NULL;
    }
    if (list->count == list->capacity && !list->fixed) {
        size_t capacity = list->capacity ? 2 * list->capacity : 16;
        scenario_event *grown = realloc(list->event, capacity * sizeof *grown);
        if (grown == NULL) {
            failf(ld, e, "out of memory");
            return NULL;
        }
        list->event = grown;
        list->capacity = capacity;
    }
    return &list->event[list->count++];
}

int schedule_add(loader *ld, entry *e, scenario_list *list, int kind, int frame, int wheels)
{
    e->used = 1;
    double t;
    if (!is_real(e->key, &t))
        return failf(ld, e, "[%s] '%s': expected TIME = values, and '%s' is not a time", e->section, e->key,
                     e->key);
    if (t < 0.0)
        return failf(ld, e, "[%s] time %s is negative", e->section, e->key);
    scenario_event *ev = new_event(ld, e, list);
    if (ev == NULL)
        return -1;
    ev->t = t;
    ev->line = e->line;
    return kind == SCHEDULE_DRIBBLE ? parse_dribble(ld, e, ev) : parse_values(ld, e, ev, kind, frame, wheels);
}

int schedule_add_scenario(loader *ld, entry *e, scenario *sc, int external)
{
    scenario_list list = {external ? sc->external : sc->command, external ? sc->external_count : sc->command_count,
                          SCENARIO_MAX_EVENTS, 1};
    int rc = schedule_add(ld, e, &list, external ? SCHEDULE_EXTERNAL : SCHEDULE_COMMAND, sc->command_frame,
                          sc->params.wheel_count);
    *(external ? &sc->external_count : &sc->command_count) = list.count;
    return rc;
}

int schedule_sort(loader *ld, const char *section, scenario_event *list, size_t count)
{
    if (count > 1) /* (an empty team list has no array) */
        qsort(list, count, sizeof *list, compare_events);
    for (size_t k = 1; k < count; k++)
        if (!(list[k].t > list[k - 1].t)) {
            entry probe = {{0}, {0}, {0}, list[k].line, NULL, 0};
            return failf(ld, &probe, "[%s] time %g is given twice (also on line %d)", section, list[k].t,
                         list[k - 1].line);
        }
    return 0;
}

size_t schedule_count_at(const scenario_event *list, size_t count, double t)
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

void scenario_schedule_of(const scenario *sc, scenario_schedule *out)
{
    static const scenario_schedule none;
    *out = none;
    out->command_frame = sc->command_frame;
    out->wheels = sc->params.wheel_count;
    out->command = sc->command;
    out->command_count = sc->command_count;
    out->external = sc->external;
    out->external_count = sc->external_count;
}

double schedule_next_event(const scenario_schedule *sch, double t)
{
    size_t c = schedule_count_at(sch->command, sch->command_count, t);
    size_t e = schedule_count_at(sch->external, sch->external_count, t);
    double next = (double)INFINITY;
    if (c < sch->command_count)
        next = sch->command[c].t;
    if (e < sch->external_count && sch->external[e].t < next)
        next = sch->external[e].t;
    return next;
}

double scenario_next_event(const scenario *sc, double t)
{
    scenario_schedule sch;
    scenario_schedule_of(sc, &sch);
    return schedule_next_event(&sch, t);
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

void scenario_run_inputs(scenario_run *r)
{
    scenario_inputs_at(r->sc, r->t, &r->in);
    r->next_event = scenario_next_event(r->sc, r->t);
}

int scenario_run_tick(scenario_run *r)
{
    scenario_run_schedule(r);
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

void schedule_inputs_at(const scenario_schedule *sch, double t, omni_inputs *in)
{
    size_t c = schedule_count_at(sch->command, sch->command_count, t);
    size_t e = schedule_count_at(sch->external, sch->external_count, t);
    const int n = sch->wheels, frame = sch->command_frame;
    in->frame = frame == OMNI_FRAME_WHEELS ? OMNI_FRAME_WHEELS : OMNI_FRAME_LOCAL;
    for (int i = 0; i < OMNI_MAX_WHEELS; i++) {
        double v = c > 0 && i < (frame == OMNI_FRAME_LOCAL ? 3 : n) ? sch->command[c - 1].value[i] : 0.0;
        in->setpoint[i] = frame == SCENARIO_FRAME_VOLTAGE ? OMNI_R(0.0) : omni_from_double(v);
        in->voltage[i] = frame == SCENARIO_FRAME_VOLTAGE ? omni_from_double(v) : OMNI_R(0.0);
    }
    for (int k = 0; k < 2; k++)
        in->force[k] = e > 0 ? omni_from_double(sch->external[e - 1].value[k]) : OMNI_R(0.0);
    in->torque = e > 0 ? omni_from_double(sch->external[e - 1].value[2]) : OMNI_R(0.0);
}

void scenario_inputs_at(const scenario *sc, double t, omni_inputs *in)
{
    scenario_schedule sch;
    scenario_schedule_of(sc, &sch);
    schedule_inputs_at(&sch, t, in);
}

/* SPDX-License-Identifier: MIT */
/* Resolving a scenario's entries: the wheel count first (the layout's
 * defaults depend on it), then the library's parameter table (lib/params.c),
 * the CLI's keys and the schedule, then the cross-checks. */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include "scenario/loader.h"

void join_names(const char *const *names, char *buf, size_t size)
{
    buf[0] = '\0';
    for (size_t k = 0; names[k] != NULL; k++) {
        size_t len = strlen(buf);
        snprintf(buf + len, size - len, "%s%s", k ? ", " : "", names[k]);
    }
}

/* slip:mu, slip:mu, ...: every item given (an empty one is an error, not skipped). */
static int parse_table(loader *ld, entry *e, omni_params *p)
{
    int item;
    const char *why = omni_param_set_table(p, e->value, &item);
    return why == NULL ? 0 : failf(ld, e, "friction.table: item %d %s", item, why);
}

/* Sets one parameter of the library's table from an entry, range-checked by the table. */
static int apply_param(loader *ld, entry *e, const omni_param_info *info, omni_params *p, int wheel)
{
    e->used = 1;
    if (info->kind == OMNI_PARAM_TABLE)
        return parse_table(ld, e, p);
    if (info->kind == OMNI_PARAM_ENUM) {
        for (int k = 0; info->names[k] != NULL; k++)
            if (strcmp(e->value, info->names[k]) == 0)
                return omni_param_set(info, p, wheel < 0 ? 0 : wheel, (double)k) == NULL ? 0 : -1;
        char names[256];
        join_names(info->names, names, sizeof names);
        return failf(ld, e, "%s.%s = '%s': must be one of %s", info->section, info->key, e->value, names);
    }
    double v;
    if (!is_real(e->value, &v))
        return failf(ld, e, "%s: '%s' is not a finite number", e->key, e->value);
    const char *why = omni_param_set(info, p, wheel < 0 ? 0 : wheel, v);
    if (why != NULL && omni_param_range_error(info, v) != NULL)
        return failf(ld, e, "%s = %s: %s (range %g to %g %s)", e->key, e->value, why, info->min, info->max,
                     info->unit);
    if (why != NULL)
        return failf(ld, e, "%s = %s: %s", e->key, e->value, why);
    return 0;
}

/* [wheel.N] -> N (1-based), 0 if the section is not of that form. */
int wheel_section_number(const char *section)
{
    if (strncmp(section, "wheel.", 6) != 0)
        return 0;
    char *end;
    long n = strtol(section + 6, &end, 10);
    if (*end != '\0' || end == section + 6 || n < 1 || n > 1000)
        return -1;
    return (int)n;
}

static entry *entry_of(loader *ld, const char *section, const char *key, int wheel)
{
    char name[SECTION_SIZE];
    if (wheel > 0) {
        snprintf(name, sizeof name, "wheel.%d", wheel);
        entry *e = find(ld, name, key);
        if (e != NULL)
            return e;
    }
    return find(ld, section, key);
}

/* Is a multiple of dt, to a part in a million. */
static int whole_multiple(double value, double dt)
{
    double ratio = value / dt;
    return ratio >= 1.0 - 1e-6 && fabs(ratio - floor(ratio + 0.5)) <= 1e-6 * ratio;
}

/* robot.wheels, before anything else: the layout's defaults depend on it.
 * Returns the count, or -1. */
static int resolve_wheel_count(loader *ld)
{
    int wheels = 3;
    entry *we = find(ld, "robot", "wheels");
    if (we != NULL) {
        double v;
        we->used = 1;
        if (!is_real(we->value, &v) || floor(v) < v || floor(v) > v)
            return failf(ld, we, "wheels = '%s': must be a whole number", we->value);
        if (v < OMNI_MIN_WHEELS || v > OMNI_MAX_WHEELS)
            return failf(ld, we, "wheels = %s: omnisim supports %d to %d wheels", we->value, OMNI_MIN_WHEELS,
                         OMNI_MAX_WHEELS);
        wheels = (int)v;
    }
    return wheels;
}

/* Sections must be known, and wheel sections must name an existing wheel
 * (headers first: a section without keys reaches no handler). */
static int check_sections(loader *ld, int wheels)
{
    for (size_t k = 0; k < ld->section_count + ld->count; k++) {
        entry header = {{0}, {0}, {0}, 0, NULL, 0};
        entry *e = &header;
        if (k < ld->section_count) {
            snprintf(header.section, sizeof header.section, "%s", ld->sections[k]);
            header.line = ld->section_lines[k];
        } else {
            e = &ld->entries[k - ld->section_count];
        }
        int n = wheel_section_number(e->section);
        if (n < 0 || n > wheels)
            return failf(ld, e, "[%s]: the robot has wheels 1 to %d (robot.wheels)", e->section, wheels);
        if (n > 0 || strcmp(e->section, "wheel") == 0)
            continue;
        int known = 0;
        for (size_t t = 0; t < omni_param_count && !known; t++)
            known = strcmp(omni_param_table[t].section, e->section) == 0;
        known = known || scenario_keys_section(e->section);
        if (!known)
            return failf(ld, e, "unknown section [%s]", e->section);
    }

    return 0;
}

/* Global parameters (except robot.wheels), then per-wheel ones: the section
 * default ([wheel], [friction] mu_max), then [wheel.N]. */
static int apply_params(loader *ld, omni_params *p, int wheels)
{
    for (size_t t = 0; t < omni_param_count; t++) {
        const omni_param_info *info = &omni_param_table[t];
        if (info->scope != OMNI_SCOPE_GLOBAL || info->offset == offsetof(omni_params, wheel_count))
            continue;
        entry *e = find(ld, info->section, info->key);
        if (e != NULL && apply_param(ld, e, info, p, -1) != 0)
            return -1;
    }
    for (size_t t = 0; t < omni_param_count; t++) {
        const omni_param_info *info = &omni_param_table[t];
        if (info->scope == OMNI_SCOPE_GLOBAL)
            continue;
        for (int i = 1; i <= wheels; i++) {
            entry *e = info->scope == OMNI_SCOPE_WHEEL ? entry_of(ld, info->section, info->key, i) : NULL;
            char name[SECTION_SIZE];
            snprintf(name, sizeof name, "wheel.%d", i);
            if (info->scope == OMNI_SCOPE_WHEEL_ONLY)
                e = find(ld, name, info->key);
            if (e != NULL && apply_param(ld, e, info, p, i - 1) != 0)
                return -1;
        }
    }
    return 0;
}

/* Loads default to an even share of the weight, a table curve's peak to its own mu. */
static void default_loads(loader *ld, omni_params *p, int wheels)
{
    omni_real peak = OMNI_R(0.0);
    for (int k = 0; k < p->table_count; k++)
        peak = p->table_mu[k] > peak ? p->table_mu[k] : peak;
    for (int i = 1; i <= wheels; i++) {
        char name[SECTION_SIZE];
        snprintf(name, sizeof name, "wheel.%d", i);
        if (find(ld, name, "normal") == NULL)
            p->wheel[i - 1].normal = OMNI_DIV(OMNI_MUL(p->mass, p->gravity), omni_from_int(wheels));
        if (p->friction_model == OMNI_FRICTION_TABLE && entry_of(ld, "friction", "mu_max", i) == NULL)
            p->wheel[i - 1].mu_max = peak;
    }
}

/* The CLI's keys and the schedule; [command] lines need the frame, so it goes
 * first. Every entry must have been used by now. */
static int apply_cli_entries(loader *ld, scenario *sc)
{
    entry *frame = find(ld, "command", "frame");
    if (frame != NULL && scenario_keys_apply(ld, frame, sc) != 0)
        return -1;
    for (size_t k = 0; k < ld->count; k++) {
        entry *e = &ld->entries[k];
        if (e->used || wheel_section_number(e->section) != 0)
            continue;
        int rc;
        if (strcmp(e->section, "command") == 0 && strcmp(e->key, "accel_limit") != 0)
            rc = schedule_add(ld, e, sc, 0);
        else if (strcmp(e->section, "external") == 0)
            rc = schedule_add(ld, e, sc, 1);
        else
            rc = scenario_keys_apply(ld, e, sc);
        if (rc != 0)
            return -1;
    }
    for (size_t k = 0; k < ld->count; k++)
        if (!ld->entries[k].used)
            return failf(ld, &ld->entries[k], "unknown key '%s' in [%s]", ld->entries[k].key,
                         ld->entries[k].section);
    if (schedule_sort(ld, sc, 0) != 0 || schedule_sort(ld, sc, 1) != 0)
        return -1;

    return 0;
}

/* value / dt as a count of steps, for a key of the scenario (section.key,
 * its value in seconds): at most max, so that every count the CLI and the
 * library derive (samples, rows, controller ticks, CAN periods, timeouts)
 * fits its integer type, and a whole multiple of dt if whole. The message
 * names the key's entry, or sim.dt's if the key has its default (or, for
 * too many steps, if the key's own range bounds it: dt_first). Returns 0, or -1 after failf. */
static int check_steps(loader *ld, const char *section, const char *key, double value, double dt, int whole,
                       double max, int dt_first)
{
    entry *e = find(ld, section, key);
    entry *dt_entry = find(ld, "sim", "dt");
    entry *place = e != NULL ? e : dt_entry;
    if (!(value / dt <= max))
        return failf(ld, dt_first && dt_entry != NULL ? dt_entry : place, "%s.%s = %g s over sim.dt = %g s is more than %.0e steps", section, key, value,
                     dt, max);
    if (whole && !whole_multiple(value, dt))
        return failf(ld, place, "%s.%s = %g s must be a whole multiple of sim.dt = %g s", section, key, value,
                     dt);
    return 0;
}

/* Every count of steps derived from a time of the scenario. */
static int check_counts(loader *ld, const scenario *sc)
{
    const double dt = scenario_step_seconds(&sc->params);
    if (check_steps(ld, "sim", "duration", sc->duration, dt, 1, SCENARIO_MAX_STEPS, 1) != 0 ||
        check_steps(ld, "controller", "period", omni_to_double(sc->params.period), dt, 0, 1e6, 0) != 0 ||
        check_steps(ld, "output", "interval", sc->output_interval, dt, 1, SCENARIO_MAX_STEPS, 0) != 0 ||
        check_steps(ld, "can", "period", sc->can_period, dt, 0, SCENARIO_MAX_STEPS, 0) != 0 ||
        check_steps(ld, "can", "timeout", sc->can_timeout, dt, 0, SCENARIO_MAX_STEPS, 0) != 0)
        return -1;
    return 0;
}

/* The library's cross-checks, then the CLI's. */
static int cross_check(loader *ld, scenario *sc)
{
    omni_params *p = &sc->params;
    entry *frame = find(ld, "command", "frame");
    if (check_counts(ld, sc) != 0)
        return -1;
    omni_model *model = malloc(sizeof *model);
    if (model == NULL)
        return failf(ld, NULL, "out of memory");
    omni_error err = {0};
    int rc = omni_model_init(model, p, &err);
    free(model);
    if (rc != OMNI_OK) {
        entry *e = entry_of(ld, err.section, err.key, err.wheel);
        if (e == NULL && strcmp(err.section, "controller") == 0 && strcmp(err.key, "period") == 0)
            e = find(ld, "sim", "dt"); /* the default period, and the step given */
        if (err.wheel > 0)
            return failf(ld, e, "wheel %d %s: %s", err.wheel, err.key, err.message);
        return failf(ld, e, "%s.%s %s", err.section, err.key, err.message);
    }
    entry *ctl = find(ld, "controller", "type");
    if (p->controller_type == OMNI_CONTROLLER_NONE && sc->command_frame != SCENARIO_FRAME_VOLTAGE)
        return failf(ld, ctl, "controller.type = none needs [command] frame = voltage (terminal volts per wheel)");
    if (p->controller_type != OMNI_CONTROLLER_NONE && sc->command_frame == SCENARIO_FRAME_VOLTAGE)
        return failf(ld, frame, "[command] frame = voltage needs controller.type = none");
    return 0;
}

int resolve(loader *ld, scenario *sc)
{
    int wheels = resolve_wheel_count(ld);
    if (wheels < 0)
        return -1;
    omni_default_params(&sc->params, wheels);
    if (check_sections(ld, wheels) != 0 || apply_params(ld, &sc->params, wheels) != 0)
        return -1;
    default_loads(ld, &sc->params, wheels);
    if (apply_cli_entries(ld, sc) != 0)
        return -1;
    if (find(ld, "sim", "duration") == NULL)
        return failf(ld, NULL, "[sim] duration is required (the simulated time, s)");
    return cross_check(ld, sc);
}

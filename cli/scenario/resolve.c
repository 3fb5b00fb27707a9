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

static const char *set_model_param(const omni_param_info *info, void *target, int index, double value)
{
    return omni_param_set(info, target, index, value);
}

int apply_table_param(loader *ld, entry *e, const omni_param_info *info, param_setter set, void *target, int index)
{
    e->used = 1;
    if (info->kind == OMNI_PARAM_ENUM) {
        for (int k = 0; info->names[k] != NULL; k++)
            if (strcmp(e->value, info->names[k]) == 0)
                return set(info, target, index, (double)k) == NULL ? 0 : -1;
        char names[256];
        join_names(info->names, names, sizeof names);
        return failf(ld, e, "%s.%s = '%s': must be one of %s", info->section, info->key, e->value, names);
    }
    double v;
    if (!is_real(e->value, &v))
        return failf(ld, e, "%s: '%s' is not a finite number", e->key, e->value);
    const char *why = set(info, target, index, v);
    if (why != NULL && omni_param_range_error(info, v) != NULL)
        return failf(ld, e, "%s = %s: %s (range %g to %g %s)", e->key, e->value, why, info->min, info->max,
                     info->unit);
    if (why != NULL)
        return failf(ld, e, "%s = %s: %s", e->key, e->value, why);
    return 0;
}

/* Sets one parameter of the library's table from an entry, range-checked by the table. */
static int apply_param(loader *ld, entry *e, const omni_param_info *info, omni_params *p, int wheel)
{
    if (info->kind == OMNI_PARAM_TABLE)
        return e->used = 1, parse_table(ld, e, p);
    return apply_table_param(ld, e, info, set_model_param, p, wheel < 0 ? 0 : wheel);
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

/* Robot robot's wheel section (0: the file's [wheel.N]). */
static entry *wheel_entry(loader *ld, int robot, int wheel, const char *key)
{
    char name[SECTION_SIZE];
    entry *e = NULL;
    if (robot > 0) {
        snprintf(name, sizeof name, "robot.%d.wheel.%d", robot, wheel);
        e = find(ld, name, key);
    }
    if (e == NULL) {
        /* (named without snprintf: a load looks up every wheel's every key, and
         * a sweep loads every point twice) */
        static const char *const named[] = {"wheel.0", "wheel.1", "wheel.2", "wheel.3", "wheel.4", "wheel.5",
                                            "wheel.6", "wheel.7", "wheel.8", "wheel.9"};
        if (wheel >= 0 && wheel < (int)(sizeof named / sizeof named[0]))
            return find(ld, named[wheel], key);
        snprintf(name, sizeof name, "wheel.%d", wheel);
        e = find(ld, name, key);
    }
    return e;
}

entry *robot_entry(loader *ld, int robot, const char *section, const char *key, int wheel)
{
    entry *e = wheel > 0 ? wheel_entry(ld, robot, wheel, key) : NULL;
    char name[SECTION_SIZE];
    if (e == NULL && robot > 0 && robot_section_name(robot, section, name, sizeof name))
        e = find(ld, name, key);
    return e != NULL ? e : find(ld, section, key);
}

int whole_multiple(double value, double dt)
{
    double ratio = value / dt;
    return ratio >= 1.0 - 1e-6 && fabs(ratio - floor(ratio + 0.5)) <= 1e-6 * ratio;
}

/* robot.wheels (robot K's, 0: the file's), before anything else: the layout's
 * defaults depend on it. Returns the count, or -1. */
int resolve_wheel_count(loader *ld, int robot)
{
    int wheels = 3;
    entry *we = robot_entry(ld, robot, "robot", "wheels", 0);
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
            memcpy(header.section, ld->sections[k], sizeof header.section);
            header.line = ld->section_lines[k];
        } else {
            e = &ld->entries[k - ld->section_count];
        }
        int team = team_check_section(ld, e);
        if (team < 0)
            return -1;
        if (team > 0)
            continue;
        int n = wheel_section_number(e->section);
        if (n < 0 || n > wheels)
            return failf(ld, e, "[%s]: the robot has wheels 1 to %d (robot.wheels)", e->section, wheels);
        if (n > 0 || strcmp(e->section, "wheel") == 0)
            continue;
        int known = 0;
        for (size_t t = 0; t < omni_param_count && !known; t++) /* (a section's keys follow each other) */
            known = (t == 0 || omni_param_table[t].section != omni_param_table[t - 1].section) &&
                    strcmp(omni_param_table[t].section, e->section) == 0;
        known = known || scenario_keys_section(e->section);
        if (!known)
            return failf(ld, e, "unknown section [%s]", e->section);
    }

    return 0;
}

/* Global parameters (except robot.wheels), then per-wheel ones: the section
 * default ([wheel], [friction] mu_max), then [wheel.N]; for robot K of a team
 * [robot.K] and [robot.K.command] before the file's sections, [robot.K.wheel.N]
 * before [wheel.N]. */
int apply_params(loader *ld, omni_params *p, int wheels, int robot)
{
    for (size_t t = 0; t < omni_param_count; t++) {
        const omni_param_info *info = &omni_param_table[t];
        if (info->scope != OMNI_SCOPE_GLOBAL || info->offset == offsetof(omni_params, wheel_count))
            continue;
        entry *e = robot_entry(ld, robot, info->section, info->key, 0);
        if (e != NULL && apply_param(ld, e, info, p, -1) != 0)
            return -1;
    }
    for (size_t t = 0; t < omni_param_count; t++) {
        const omni_param_info *info = &omni_param_table[t];
        if (info->scope == OMNI_SCOPE_GLOBAL)
            continue;
        for (int i = 1; i <= wheels; i++) {
            entry *e = info->scope == OMNI_SCOPE_WHEEL ? robot_entry(ld, robot, info->section, info->key, i)
                                                       : wheel_entry(ld, robot, i, info->key);
            if (e != NULL && apply_param(ld, e, info, p, i - 1) != 0)
                return -1;
        }
    }
    return 0;
}

/* Loads default to an even share of the weight, a table curve's peak to its own mu. */
void default_loads(loader *ld, omni_params *p, int wheels, int robot)
{
    omni_real peak = OMNI_R(0.0);
    for (int k = 0; k < p->table_count; k++)
        peak = p->table_mu[k] > peak ? p->table_mu[k] : peak;
    for (int i = 1; i <= wheels; i++) {
        if (wheel_entry(ld, robot, i, "normal") == NULL)
            p->wheel[i - 1].normal = OMNI_DIV(OMNI_MUL(p->mass, p->gravity), omni_from_int(wheels));
        if (p->friction_model == OMNI_FRICTION_TABLE && robot_entry(ld, robot, "friction", "mu_max", i) == NULL)
            p->wheel[i - 1].mu_max = peak;
    }
}

int check_all_used(loader *ld)
{
    for (size_t k = 0; k < ld->count; k++) {
        const entry *e = &ld->entries[k];
        if (e->used)
            continue;
        if (!ld->team && omni_team_param_find(e->section, e->key) != NULL)
            return failf(ld, e, "'%s' in [%s] is a team key: it needs a [team] section (docs/team.md)", e->key,
                         e->section);
        return failf(ld, e, "unknown key '%s' in [%s]", e->key, e->section);
    }
    return 0;
}

/* The CLI's keys and the schedule; [command] lines need the frame, so it goes
 * first. Every entry must have been used by now, but a team's (team.c). */
static int apply_cli_entries(loader *ld, scenario *sc)
{
    entry *frame = find(ld, "command", "frame");
    if (frame != NULL && scenario_keys_apply(ld, frame, sc) != 0)
        return -1;
    for (size_t k = 0; k < ld->count; k++) {
        entry *e = &ld->entries[k];
        if (e->used || wheel_section_number(e->section) != 0 || team_entry(ld, e))
            continue;
        int rc;
        if (strcmp(e->section, "command") == 0 && strcmp(e->key, "accel_limit") != 0)
            rc = schedule_add_scenario(ld, e, sc, 0);
        else if (strcmp(e->section, "external") == 0)
            rc = schedule_add_scenario(ld, e, sc, 1);
        else
            rc = scenario_keys_apply(ld, e, sc);
        if (rc != 0)
            return -1;
    }
    if (!ld->team && check_all_used(ld) != 0)
        return -1;
    if (schedule_sort(ld, "command", sc->command, sc->command_count) != 0 ||
        schedule_sort(ld, "external", sc->external, sc->external_count) != 0)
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

/* The entry an omni_model_init error of robot robot names (0: the file's robot). */
entry *model_error_entry(loader *ld, int robot, const omni_error *err)
{
    entry *e = robot_entry(ld, robot, err->section, err->key, err->wheel);
    if (e == NULL && strcmp(err->section, "controller") == 0 && strcmp(err->key, "period") == 0)
        e = find(ld, "sim", "dt"); /* the default period, and the step given */
    return e;
}

int check_model(loader *ld, int robot, const omni_params *p, int command_frame)
{
    char who[32] = "";
    if (robot > 0)
        snprintf(who, sizeof who, "robot %d: ", robot);
    entry *frame = robot_entry(ld, robot, "command", "frame", 0);
    omni_model *model = malloc(sizeof *model);
    if (model == NULL)
        return failf(ld, NULL, "out of memory");
    omni_error err = {0};
    int rc = omni_model_init(model, p, &err);
    free(model);
    if (rc != OMNI_OK) {
        entry *e = model_error_entry(ld, robot, &err);
        if (err.wheel > 0)
            return failf(ld, e, "%swheel %d %s: %s", who, err.wheel, err.key, err.message);
        return failf(ld, e, "%s%s.%s %s", who, err.section, err.key, err.message);
    }
    entry *ctl = find(ld, "controller", "type");
    if (p->controller_type == OMNI_CONTROLLER_NONE && command_frame != SCENARIO_FRAME_VOLTAGE)
        return failf(ld, ctl, "%scontroller.type = none needs [command] frame = voltage (terminal volts per wheel)",
                     who);
    if (p->controller_type != OMNI_CONTROLLER_NONE && command_frame == SCENARIO_FRAME_VOLTAGE)
        return failf(ld, frame, "%s[command] frame = voltage needs controller.type = none", who);
    return 0;
}

/* The library's cross-checks, then the CLI's. */
static int cross_check(loader *ld, scenario *sc)
{
    if (check_counts(ld, sc) != 0)
        return -1;
    return check_model(ld, 0, &sc->params, sc->command_frame);
}

int resolve(loader *ld, scenario *sc)
{
    int wheels = resolve_wheel_count(ld, 0);
    if (wheels < 0)
        return -1;
    omni_default_params(&sc->params, wheels);
    if (check_sections(ld, wheels) != 0 || apply_params(ld, &sc->params, wheels, 0) != 0)
        return -1;
    default_loads(ld, &sc->params, wheels, 0);
    if (apply_cli_entries(ld, sc) != 0)
        return -1;
    if (find(ld, "sim", "duration") == NULL)
        return failf(ld, NULL, "[sim] duration is required (the simulated time, s)");
    /* (a team's robots are checked one by one: each may set what the file's does not) */
    return ld->team ? check_counts(ld, sc) : cross_check(ld, sc);
}

/* SPDX-License-Identifier: MIT */
/* The CLI's own scenario keys ([sim] duration, [command] frame, [output],
 * [can]): one table with their types, defaults, ranges and units, as
 * lib/params.c has for the model's parameters. [command] and [external]
 * TIME lines are the schedule's (schedule.c). */
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "scenario/loader.h"

enum key_kind {
    KEY_REAL,   /* double */
    KEY_WHOLE,  /* int, a whole number in [min, max] */
    KEY_BOOL,   /* int: yes/no, true/false, on/off, 1/0 */
    KEY_CHOICE, /* int: an index into names[] */
    KEY_NAME    /* char[64]: a bus name */
};

typedef struct {
    const char *section, *key, *unit;
    int kind;
    size_t offset;                  /* in scenario */
    double def, min, max;           /* min exclusive when min_open */
    int min_open;
    const char *range;              /* what the value must be, for messages */
    const char *const *names;       /* KEY_CHOICE */
    const char *name_def;           /* KEY_NAME */
} scenario_key_info;

/* Indexed as OMNI_FRAME_LOCAL, OMNI_FRAME_WHEELS, SCENARIO_FRAME_VOLTAGE. */
static const char *const frame_names[] = {"local", "wheels", "voltage", NULL};

#define SC(field) offsetof(scenario, field)

static const scenario_key_info scenario_keys[] = {
    {"sim", "duration", "s", KEY_REAL, SC(duration), (double)NAN, 0.0, 1e7, 1,
     "must be > 0 s (and at most 1e7 s)", NULL, NULL},
    {"command", "frame", "", KEY_CHOICE, SC(command_frame), OMNI_FRAME_LOCAL, 0, 0, 0,
     "must be one of local, wheels, voltage", frame_names, NULL},
    {"output", "interval", "s", KEY_REAL, SC(output_interval), 1e-3, 0.0, (double)INFINITY, 1,
     "must be a number > 0 s", NULL, NULL},
    {"output", "plots", "", KEY_BOOL, SC(plots), 1, 0, 1, 0, "must be yes or no", NULL, NULL},
    {"output", "field", "", KEY_BOOL, SC(field), 1, 0, 1, 0, "must be yes or no", NULL, NULL},
    {"can", "node", "", KEY_WHOLE, SC(can_node), 1, 0.0, 15.0, 0, "must be a whole number 0 to 15", NULL,
     NULL},
    {"can", "period", "s", KEY_REAL, SC(can_period), 0.01, 0.0, 10.0, 1,
     "must be > 0 s and at most 10 s", NULL, NULL},
    {"can", "bus", "", KEY_NAME, SC(can_bus), 0, 0, 0, 0,
     "must be a name of 1 to 63 characters without spaces or <>", NULL, "can0"},
    {"can", "timeout", "s", KEY_REAL, SC(can_timeout), 0.5, 0.0, 1e6, 0,
     "must be >= 0 s (0 turns the watchdog off)", NULL, NULL},
};

#define KEY_COUNT (sizeof scenario_keys / sizeof scenario_keys[0])

/* Sections with CLI keys or schedule lines. */
static const char *const cli_sections[] = {"sim", "command", "external", "output", "can", NULL};

static void *field_of(const scenario_key_info *k, scenario *sc)
{
    return (char *)sc + k->offset;
}

void scenario_keys_default(scenario *sc)
{
    for (size_t i = 0; i < KEY_COUNT; i++) {
        const scenario_key_info *k = &scenario_keys[i];
        void *field = field_of(k, sc);
        if (k->kind == KEY_REAL)
            *(double *)field = k->def;
        else if (k->kind == KEY_NAME)
            snprintf((char *)field, sizeof sc->can_bus, "%s", k->name_def);
        else
            *(int *)field = (int)k->def;
    }
}

int scenario_keys_section(const char *section)
{
    for (size_t t = 0; cli_sections[t] != NULL; t++)
        if (strcmp(cli_sections[t], section) == 0)
            return 1;
    return 0;
}

static int parse_bool(const char *text, int *out)
{
    static const char *const yes[] = {"yes", "true", "on", "1"}, *const no[] = {"no", "false", "off", "0"};
    for (size_t k = 0; k < 4; k++) {
        if (strcmp(text, yes[k]) == 0)
            return *out = 1, 1;
        if (strcmp(text, no[k]) == 0)
            return *out = 0, 1;
    }
    return 0;
}

static int in_range(const scenario_key_info *k, double v)
{
    return (k->min_open ? v > k->min : v >= k->min) && v <= k->max &&
           (k->kind != KEY_WHOLE || !(floor(v) < v));
}

static int apply_value(loader *ld, entry *e, const scenario_key_info *k, void *field)
{
    double v;
    switch (k->kind) {
    case KEY_BOOL:
        return parse_bool(e->value, (int *)field) ? 0 : failf(ld, e, "%s = '%s': %s", k->key, e->value, k->range);
    case KEY_CHOICE:
        for (int n = 0; k->names[n] != NULL; n++)
            if (strcmp(e->value, k->names[n]) == 0)
                return *(int *)field = n, 0;
        return failf(ld, e, "%s = '%s': %s", k->key, e->value, k->range);
    case KEY_NAME: {
        size_t len = strlen(e->value);
        if (len == 0 || len >= sizeof ((scenario *)NULL)->can_bus || strpbrk(e->value, " \t<>") != NULL)
            return failf(ld, e, "%s = '%s': %s", k->key, e->value, k->range);
        memcpy(field, e->value, len + 1); /* fits: checked above */
        return 0;
    }
    default:
        if (!is_real(e->value, &v))
            return failf(ld, e, "%s: '%s' is not a finite number", k->key, e->value);
        if (!in_range(k, v))
            return failf(ld, e, "%s = %s: %s", k->key, e->value, k->range);
        if (k->kind == KEY_WHOLE)
            *(int *)field = (int)v;
        else
            *(double *)field = v;
        return 0;
    }
}

static const scenario_key_info *key_info(const char *section, const char *key)
{
    for (size_t i = 0; i < KEY_COUNT; i++)
        if (strcmp(scenario_keys[i].section, section) == 0 && strcmp(scenario_keys[i].key, key) == 0)
            return &scenario_keys[i];
    return NULL;
}

int scenario_key_apply_as(loader *ld, entry *e, const char *section, void *field)
{
    const scenario_key_info *k = key_info(section, e->key);
    if (k == NULL)
        return failf(ld, e, "unknown key '%s' in [%s]", e->key, e->section);
    e->used = 1;
    return apply_value(ld, e, k, field);
}

int scenario_keys_apply(loader *ld, entry *e, scenario *sc)
{
    const scenario_key_info *k = key_info(e->section, e->key);
    return scenario_key_apply_as(ld, e, e->section, k != NULL ? field_of(k, sc) : NULL);
}

const char *scenario_frame_name(int frame)
{
    return frame_names[frame];
}

void scenario_keys_print(const scenario *sc, const char *section, FILE *out)
{
    for (size_t i = 0; i < KEY_COUNT; i++) {
        const scenario_key_info *k = &scenario_keys[i];
        if (strcmp(k->section, section) != 0)
            continue;
        const void *field = (const char *)sc + k->offset;
        fprintf(out, "%s.%s = ", k->section, k->key);
        if (k->kind == KEY_REAL)
            fprintf(out, "%.9g", *(const double *)field);
        else if (k->kind == KEY_WHOLE)
            fprintf(out, "%d", *(const int *)field);
        else if (k->kind == KEY_BOOL)
            fputs(*(const int *)field ? "yes" : "no", out);
        else if (k->kind == KEY_CHOICE)
            fputs(k->names[*(const int *)field], out);
        else
            fputs((const char *)field, out);
        fprintf(out, "%s%s\n", k->unit[0] != '\0' ? " " : "", k->unit);
    }
}

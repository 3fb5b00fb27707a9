/* Scenario files: inih reads the INI text; this module resolves it against the
 * library's parameter table and the CLI's own keys, with FILE:LINE errors. */
#include "scenario.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <sys/stat.h>

#include <ini.h>

#define MAX_ENTRIES 16384
#define SECTION_SIZE 64
#define KEY_SIZE 64
#define VALUE_SIZE 512

typedef struct {
    char section[SECTION_SIZE];
    char key[KEY_SIZE];
    char value[VALUE_SIZE];
    int line;        /* 0 for a --set */
    const char *set; /* the --set argument, if it came from one */
    int used;
} entry;

typedef struct {
    const char *path;
    FILE *file;
    int line;
    int overlong;
    entry *entries; /* grown as keys come: most files have a few dozen */
    size_t count, capacity;
    char sections[256][SECTION_SIZE]; /* every [section] header, even without keys */
    int section_lines[256];
    size_t section_count;
    char *err;
    size_t err_size;
    int failed;
} loader;

static void where(const loader *ld, const entry *e, char *buf, size_t size)
{
    if (e == NULL || (e->line == 0 && e->set == NULL))
        snprintf(buf, size, "%s", ld->path);
    else if (e->set != NULL)
        snprintf(buf, size, "--set %s", e->set);
    else
        snprintf(buf, size, "%s:%d", ld->path, e->line);
}

/* Records the first error only: later ones are usually its consequences. */
static int failf(loader *ld, const entry *e, const char *fmt, ...)
{
    if (ld->failed)
        return -1;
    char place[4200], msg[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    where(ld, e, place, sizeof place);
    for (char *c = msg; *c != '\0'; c++) /* a binary file must not garble the terminal */
        if ((unsigned char)*c < 0x20 || (unsigned char)*c >= 0x7f)
            *c = '?';
    snprintf(ld->err, ld->err_size, "%s: %s", place, msg);
    ld->failed = 1;
    return -1;
}

/* Line reader for inih: counts lines (inih's handler has no line number in
 * Debian's build), drops leading blanks (no continuation lines: an indented
 * line is an ordinary line) and '#' comments anywhere, and flags overlong lines. */
static char *read_line(char *str, int num, void *stream)
{
    loader *ld = stream;
    if (fgets(str, num, ld->file) == NULL)
        return NULL;
    ld->line++;
    size_t len = strlen(str);
    if (len == (size_t)num - 1 && str[len - 1] != '\n' && !feof(ld->file)) {
        int c;
        while ((c = fgetc(ld->file)) != EOF && c != '\n')
            ;
        if (!ld->overlong)
            ld->overlong = ld->line;
    }
    char *hash = strchr(str, '#');
    if (hash != NULL) {
        hash[0] = '\n';
        hash[1] = '\0';
    }
    size_t lead = strspn(str, " \t\r");
    if (lead > 0)
        memmove(str, str + lead, strlen(str + lead) + 1);
    char *close = str[0] == '[' ? strchr(str, ']') : NULL;
    if (close != NULL && ld->section_count < sizeof ld->sections / sizeof ld->sections[0]) {
        size_t name_len = (size_t)(close - str - 1);
        char *name = ld->sections[ld->section_count];
        snprintf(name, SECTION_SIZE, "%.*s", (int)(name_len < SECTION_SIZE ? name_len : SECTION_SIZE - 1), str + 1);
        /* inih strips blanks inside the brackets too */
        while (name[0] == ' ' || name[0] == '\t')
            memmove(name, name + 1, strlen(name));
        for (size_t n = strlen(name); n > 0 && (name[n - 1] == ' ' || name[n - 1] == '\t'); n--)
            name[n - 1] = '\0';
        ld->section_lines[ld->section_count++] = ld->line;
    }
    return str;
}

static entry *find(loader *ld, const char *section, const char *key)
{
    for (size_t k = 0; k < ld->count; k++)
        if (strcmp(ld->entries[k].section, section) == 0 && strcmp(ld->entries[k].key, key) == 0)
            return &ld->entries[k];
    return NULL;
}

static int add_entry(loader *ld, const char *section, const char *key, const char *value, int line,
                     const char *set)
{
    entry probe = {{0}, {0}, {0}, line, set, 0};
    if (strlen(section) >= SECTION_SIZE || strlen(key) >= KEY_SIZE || strlen(value) >= VALUE_SIZE)
        return failf(ld, &probe, "section, key or value too long");
    entry *old = find(ld, section, key);
    if (old != NULL) {
        if (set != NULL && old->set == NULL) { /* --set overrides the file */
            snprintf(old->value, sizeof old->value, "%s", value);
            old->line = 0;
            old->set = set;
            return 0;
        }
        if (old->set != NULL)
            return failf(ld, &probe, "%s.%s is set twice", section, key);
        return failf(ld, &probe, "duplicate key '%s' in [%s] (first on line %d)", key, section, old->line);
    }
    if (ld->count >= MAX_ENTRIES)
        return failf(ld, &probe, "too many keys (more than %d)", MAX_ENTRIES);
    if (ld->count == ld->capacity) {
        size_t capacity = ld->capacity ? 2 * ld->capacity : 64;
        entry *grown = realloc(ld->entries, capacity * sizeof *grown);
        if (grown == NULL)
            return failf(ld, &probe, "out of memory");
        ld->entries = grown;
        ld->capacity = capacity;
    }
    entry *e = &ld->entries[ld->count++];
    snprintf(e->section, sizeof e->section, "%s", section);
    snprintf(e->key, sizeof e->key, "%s", key);
    snprintf(e->value, sizeof e->value, "%s", value);
    e->line = line;
    e->set = set;
    e->used = 0;
    return 0;
}

static int on_key(void *user, const char *section, const char *name, const char *value)
{
    loader *ld = user;
    if (section[0] == '\0') {
        entry probe = {{0}, {0}, {0}, ld->line, NULL, 0};
        failf(ld, &probe, "key '%s' before any [section]", name);
        return 0;
    }
    return add_entry(ld, section, name, value, ld->line, NULL) == 0;
}

/* ---- value parsing -------------------------------------------------------- */

static int parse_real(const char *text, double *out)
{
    char *end;
    errno = 0;
    double v = strtod(text, &end);
    if (end == text || errno == ERANGE)
        return 0;
    while (isspace((unsigned char)*end))
        end++;
    if (*end != '\0' || !isfinite(v))
        return 0;
    *out = v;
    return 1;
}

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

static void join_names(const char *const *names, char *buf, size_t size)
{
    buf[0] = '\0';
    for (size_t k = 0; names[k] != NULL; k++) {
        size_t len = strlen(buf);
        snprintf(buf + len, size - len, "%s%s", k ? ", " : "", names[k]);
    }
}

static int parse_table(loader *ld, entry *e, omni_params *p)
{
    int count = 0;
    char copy[VALUE_SIZE];
    snprintf(copy, sizeof copy, "%s", e->value);
    for (char *save = NULL, *tok = strtok_r(copy, ",", &save); tok != NULL; tok = strtok_r(NULL, ",", &save)) {
        char *colon = strchr(tok, ':');
        double s, mu;
        if (colon == NULL)
            return failf(ld, e, "friction.table: '%s' is not slip:mu", tok);
        *colon = '\0';
        if (!parse_real(tok, &s) || !parse_real(colon + 1, &mu))
            return failf(ld, e, "friction.table: '%s:%s' is not two numbers", tok, colon + 1);
        if (count == OMNI_MAX_TABLE)
            return failf(ld, e, "friction.table: more than %d points", OMNI_MAX_TABLE);
        p->table_slip[count] = omni_from_double(s);
        p->table_mu[count] = omni_from_double(mu);
        count++;
    }
    p->table_count = count;
    return 0;
}

/* Sets one table parameter from an entry, range-checked. */
static int apply_param(loader *ld, entry *e, const omni_param_info *info, omni_params *p, int wheel)
{
    e->used = 1;
    void *field = omni_param_field(info, p, wheel < 0 ? 0 : wheel);
    if (info->kind == OMNI_PARAM_TABLE)
        return parse_table(ld, e, p);
    if (info->kind == OMNI_PARAM_ENUM) {
        for (int k = 0; info->names[k] != NULL; k++)
            if (strcmp(e->value, info->names[k]) == 0) {
                *(int *)field = k;
                return 0;
            }
        char names[256];
        join_names(info->names, names, sizeof names);
        return failf(ld, e, "%s.%s = '%s': must be one of %s", info->section, info->key, e->value, names);
    }
    double v;
    if (!parse_real(e->value, &v))
        return failf(ld, e, "%s: '%s' is not a finite number", e->key, e->value);
    const char *why = omni_param_range_error(info, v);
    if (why != NULL)
        return failf(ld, e, "%s = %s: %s (range %g to %g %s)", e->key, e->value, why, info->min, info->max,
                     info->unit);
    if (info->kind == OMNI_PARAM_INT) {
        if (floor(v) < v || floor(v) > v)
            return failf(ld, e, "%s = %s: must be a whole number", e->key, e->value);
        if (info->max > 2147483647.0)
            *(uint32_t *)field = (uint32_t)v;
        else if (info->size == sizeof(int32_t))
            *(int32_t *)field = (int32_t)v;
        else
            *(int *)field = (int)v;
        return 0;
    }
    *(omni_real *)field = omni_from_double(v * info->scale);
    return 0;
}

/* [wheel.N] -> N (1-based), 0 if the section is not of that form. */
static int wheel_section_number(const char *section)
{
    if (strncmp(section, "wheel.", 6) != 0)
        return 0;
    char *end;
    long n = strtol(section + 6, &end, 10);
    if (*end != '\0' || end == section + 6 || n < 1 || n > 1000)
        return -1;
    return (int)n;
}

/* ---- the CLI's own keys ---------------------------------------------------- */

static const char *const cli_sections[] = {"sim", "command", "external", "output", "can", NULL};

static int apply_cli_key(loader *ld, entry *e, scenario *sc)
{
    const char *s = e->section, *k = e->key;
    double v;
    e->used = 1;
    if (strcmp(s, "sim") == 0 && strcmp(k, "duration") == 0) {
        if (!parse_real(e->value, &v))
            return failf(ld, e, "duration: '%s' is not a finite number", e->value);
        if (!(v > 0.0) || v > 1e7)
            return failf(ld, e, "duration = %s: must be > 0 s (and at most 1e7 s)", e->value);
        sc->duration = v;
        return 0;
    }
    if (strcmp(s, "command") == 0 && strcmp(k, "frame") == 0) {
        if (strcmp(e->value, "local") == 0)
            sc->command_frame = OMNI_FRAME_LOCAL;
        else if (strcmp(e->value, "wheels") == 0)
            sc->command_frame = OMNI_FRAME_WHEELS;
        else if (strcmp(e->value, "voltage") == 0)
            sc->command_frame = SCENARIO_FRAME_VOLTAGE;
        else
            return failf(ld, e, "frame = '%s': must be one of local, wheels, voltage", e->value);
        return 0;
    }
    if (strcmp(s, "output") == 0 && strcmp(k, "interval") == 0) {
        if (!parse_real(e->value, &v) || !(v > 0.0))
            return failf(ld, e, "interval = %s: must be a number > 0 s", e->value);
        sc->output_interval = v;
        return 0;
    }
    if (strcmp(s, "output") == 0 && (strcmp(k, "plots") == 0 || strcmp(k, "field") == 0)) {
        if (!parse_bool(e->value, k[0] == 'p' ? &sc->plots : &sc->field))
            return failf(ld, e, "%s = '%s': must be yes or no", k, e->value);
        return 0;
    }
    if (strcmp(s, "can") == 0) {
        if (strcmp(k, "bus") == 0) {
            size_t len = strlen(e->value);
            if (len == 0 || len >= sizeof sc->can_bus || strpbrk(e->value, " \t<>") != NULL)
                return failf(ld, e, "bus = '%s': must be a name of 1 to %zu characters without spaces or <>",
                             e->value, sizeof sc->can_bus - 1);
            memcpy(sc->can_bus, e->value, len + 1); /* fits: checked above */
            return 0;
        }
        if (!parse_real(e->value, &v))
            return failf(ld, e, "%s: '%s' is not a finite number", k, e->value);
        if (strcmp(k, "node") == 0) {
            if (v < 0.0 || v > 15.0 || floor(v) < v)
                return failf(ld, e, "node = %s: must be a whole number 0 to 15", e->value);
            sc->can_node = (int)v;
            return 0;
        }
        if (strcmp(k, "period") == 0) {
            if (!(v > 0.0) || v > 10.0)
                return failf(ld, e, "period = %s: must be > 0 s and at most 10 s", e->value);
            sc->can_period = v;
            return 0;
        }
        if (strcmp(k, "timeout") == 0) {
            if (v < 0.0 || v > 1e6)
                return failf(ld, e, "timeout = %s: must be >= 0 s (0 turns the watchdog off)", e->value);
            sc->can_timeout = v;
            return 0;
        }
    }
    e->used = 0;
    return failf(ld, e, "unknown key '%s' in [%s]", k, s);
}

static int compare_events(const void *a, const void *b)
{
    const scenario_event *x = a, *y = b;
    return x->t < y->t ? -1 : (x->t > y->t ? 1 : x->line - y->line);
}

/* [command] TIME = V1 V2 ... and [external] TIME = FX FY TAU. */
static int apply_event(loader *ld, entry *e, scenario *sc, int external)
{
    e->used = 1;
    size_t *count = external ? &sc->external_count : &sc->command_count;
    scenario_event *list = external ? sc->external : sc->command;
    double t;
    if (!parse_real(e->key, &t))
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
    return 0;
}

static int sort_and_check_events(loader *ld, scenario *sc, int external)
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

/* ---- resolution ---------------------------------------------------------- */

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

static int resolve(loader *ld, scenario *sc)
{
    omni_params *p = &sc->params;

    /* The wheel count first: the defaults of the layout depend on it. */
    int wheels = 3;
    entry *we = find(ld, "robot", "wheels");
    if (we != NULL) {
        double v;
        we->used = 1;
        if (!parse_real(we->value, &v) || floor(v) < v || floor(v) > v)
            return failf(ld, we, "wheels = '%s': must be a whole number", we->value);
        if (v < OMNI_MIN_WHEELS || v > OMNI_MAX_WHEELS)
            return failf(ld, we, "wheels = %s: omnisim supports %d to %d wheels", we->value, OMNI_MIN_WHEELS,
                         OMNI_MAX_WHEELS);
        wheels = (int)v;
    }
    omni_default_params(p, wheels);

    /* Sections must be known, and wheel sections must name an existing wheel
     * (headers first: a section without keys reaches no handler). */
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
        for (size_t t = 0; cli_sections[t] != NULL && !known; t++)
            known = strcmp(cli_sections[t], e->section) == 0;
        if (!known)
            return failf(ld, e, "unknown section [%s]", e->section);
    }

    /* Global parameters (except robot.wheels), then per-wheel ones: the
     * section default ([wheel], [friction] mu_max), then [wheel.N]. */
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
    /* Loads default to an even share of the weight, a table curve's peak to its own mu. */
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

    /* The CLI's keys; [command] lines need the frame, so it goes first. */
    entry *frame = find(ld, "command", "frame");
    if (frame != NULL && apply_cli_key(ld, frame, sc) != 0)
        return -1;
    for (size_t k = 0; k < ld->count; k++) {
        entry *e = &ld->entries[k];
        if (e->used || wheel_section_number(e->section) != 0)
            continue;
        int rc;
        if (strcmp(e->section, "command") == 0 && strcmp(e->key, "accel_limit") != 0)
            rc = apply_event(ld, e, sc, 0);
        else if (strcmp(e->section, "external") == 0)
            rc = apply_event(ld, e, sc, 1);
        else
            rc = apply_cli_key(ld, e, sc);
        if (rc != 0)
            return -1;
    }
    for (size_t k = 0; k < ld->count; k++)
        if (!ld->entries[k].used)
            return failf(ld, &ld->entries[k], "unknown key '%s' in [%s]", ld->entries[k].key,
                         ld->entries[k].section);
    if (sort_and_check_events(ld, sc, 0) != 0 || sort_and_check_events(ld, sc, 1) != 0)
        return -1;

    if (find(ld, "sim", "duration") == NULL)
        return failf(ld, NULL, "[sim] duration is required (the simulated time, s)");

    /* Cross-checks: the library's, then the CLI's. */
    omni_model *model = malloc(sizeof *model);
    if (model == NULL)
        return failf(ld, NULL, "out of memory");
    omni_error err = {0};
    int rc = omni_model_init(model, p, &err);
    free(model);
    if (rc != OMNI_OK) {
        entry *e = entry_of(ld, err.section, err.key, err.wheel);
        if (err.wheel > 0)
            return failf(ld, e, "wheel %d %s: %s", err.wheel, err.key, err.message);
        return failf(ld, e, "%s.%s %s", err.section, err.key, err.message);
    }
    entry *ctl = find(ld, "controller", "type");
    if (p->controller_type == OMNI_CONTROLLER_NONE && sc->command_frame != SCENARIO_FRAME_VOLTAGE)
        return failf(ld, ctl, "controller.type = none needs [command] frame = voltage (terminal volts per wheel)");
    if (p->controller_type != OMNI_CONTROLLER_NONE && sc->command_frame == SCENARIO_FRAME_VOLTAGE)
        return failf(ld, frame, "[command] frame = voltage needs controller.type = none");
    if (!whole_multiple(sc->output_interval, scenario_step_seconds(p)))
        return failf(ld, find(ld, "output", "interval"), "output.interval must be a whole multiple of sim.dt");
    return 0;
}

/* "section.key=value" (wheel.2.normal=48, command.1.5=2 0 0) into its parts. */
static int split_set(const char *arg, char *section, char *key, const char **value)
{
    const char *eq = strchr(arg, '=');
    const char *dot = strchr(arg, '.');
    if (eq == NULL || dot == NULL || dot > eq || dot == arg)
        return 0;
    size_t slen = (size_t)(dot - arg);
    const char *key_start = dot + 1;
    if (slen == 5 && strncmp(arg, "wheel", 5) == 0 && isdigit((unsigned char)*key_start)) {
        const char *dot2 = strchr(key_start, '.');
        if (dot2 == NULL || dot2 > eq)
            return 0;
        slen = (size_t)(dot2 - arg);
        key_start = dot2 + 1;
    }
    size_t klen = (size_t)(eq - key_start);
    if (slen >= SECTION_SIZE || klen == 0 || klen >= KEY_SIZE)
        return 0;
    memcpy(section, arg, slen);
    section[slen] = '\0';
    memcpy(key, key_start, klen);
    key[klen] = '\0';
    /* Trim blanks around the key and value, as the INI parser does. */
    while (klen > 0 && isspace((unsigned char)key[klen - 1]))
        key[--klen] = '\0';
    *value = eq + 1;
    while (isspace((unsigned char)**value))
        (*value)++;
    return 1;
}

static void base_name(const char *path, char *name, size_t size)
{
    const char *slash = strrchr(path, '/');
    snprintf(name, size, "%s", slash != NULL ? slash + 1 : path);
    size_t len = strlen(name);
    if (len > 4 && strcmp(name + len - 4, ".ini") == 0)
        name[len - 4] = '\0';
}

int scenario_load(scenario *sc, const char *path, const char *const *sets, size_t set_count, char *err,
                  size_t err_size)
{
    static const loader empty;
    loader ld = empty;
    ld.path = path;
    ld.err = err;
    ld.err_size = err_size;
    err[0] = '\0';
    memset(sc, 0, offsetof(scenario, command));
    snprintf(sc->path, sizeof sc->path, "%s", path);
    base_name(path, sc->name, sizeof sc->name);
    sc->command_frame = OMNI_FRAME_LOCAL;
    sc->output_interval = 1e-3;
    sc->plots = 1;
    sc->field = 1;
    sc->can_node = 1;
    sc->can_period = 0.01;
    snprintf(sc->can_bus, sizeof sc->can_bus, "can0");
    sc->can_timeout = 0.5;

    struct stat st;
    ld.file = fopen(path, "r");
    if (ld.file == NULL || fstat(fileno(ld.file), &st) != 0 || !S_ISREG(st.st_mode)) {
        snprintf(err, err_size, "%s: cannot open: %s", path, ld.file == NULL ? strerror(errno) : "not a regular file");
        if (ld.file != NULL)
            fclose(ld.file);
        free(ld.entries);
        return -1;
    }
    int rc = ini_parse_stream(read_line, &ld, on_key, &ld);
    int read_error = ferror(ld.file);
    fclose(ld.file);
    if (!ld.failed && read_error)
        failf(&ld, NULL, "read error");
    if (!ld.failed && ld.overlong) {
        entry probe = {{0}, {0}, {0}, ld.overlong, NULL, 0};
        failf(&ld, &probe, "line too long (at most %d characters)", INI_MAX_LINE - 2);
    }
    if (!ld.failed && rc > 0) {
        entry probe = {{0}, {0}, {0}, rc, NULL, 0};
        failf(&ld, &probe, "syntax error: expected [section], key = value, or a comment");
    }
    for (size_t k = 0; k < set_count && !ld.failed; k++) {
        char section[SECTION_SIZE], key[KEY_SIZE];
        const char *value;
        entry probe = {{0}, {0}, {0}, 0, sets[k], 0};
        if (!split_set(sets[k], section, key, &value))
            failf(&ld, &probe, "expected SECTION.KEY=VALUE (e.g. wheel.2.normal=48)");
        else
            add_entry(&ld, section, key, value, 0, sets[k]);
    }
    if (!ld.failed)
        resolve(&ld, sc);
    free(ld.entries);
    return ld.failed ? -1 : 0;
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
    double next = INFINITY;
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
    r->next_event = -INFINITY;
}

int scenario_run_sample(scenario_run *r, omni_outputs *out)
{
    r->k = r->next++;
    r->t = (double)r->k * r->dt;
    r->last = r->k >= r->steps;
    if (r->t + 1e-9 >= r->next_event) { /* the schedule changes only at its events */
        scenario_inputs_at(r->sc, r->t, &r->in);
        r->next_event = scenario_next_event(r->sc, r->t);
    }
    if (omni_control(r->m, &r->s, &r->in) != OMNI_OK) /* the loader admits finite numbers only */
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

/* Significant digits of a parameter as `check` prints it: a float holds about
 * 7, and more would print its binary rounding (60.43 as 60.4300003). */
#if defined(OMNI_NUM_FLOAT)
#define PARAM_DIGITS 7
#else
#define PARAM_DIGITS 9
#endif

/* A real parameter in the file's unit. In fixed point, as the shortest
 * decimal that reads back to the same stored value (0.0302, not its Q31.32
 * neighbour 0.0301999999). */
static void print_real(FILE *out, omni_real v, double scale)
{
#if defined(OMNI_NUM_FIXED)
    char text[40];
    const double x = fabs(omni_to_double(v) / scale);
    for (int digits = x >= 1.0 ? 1 + (int)floor(log10(x)) : 1; digits <= 12; digits++) { /* 300, not 3e+02 */
        snprintf(text, sizeof text, "%.*g", digits, omni_to_double(v) / scale);
        if (omni_from_double(strtod(text, NULL) * scale) == v)
            break;
    }
    fputs(text, out);
#else
    fprintf(out, "%.*g", PARAM_DIGITS, omni_to_double(v) / scale);
#endif
}

static void print_value(FILE *out, const omni_param_info *info, const omni_params *p, int wheel)
{
    const void *field = omni_param_field(info, (omni_params *)p, wheel);
    if (info->kind == OMNI_PARAM_ENUM)
        fprintf(out, "%s", info->names[*(const int *)field]);
    else if (info->kind == OMNI_PARAM_TABLE)
        for (int k = 0; k < p->table_count; k++) {
            fputs(k ? ", " : "", out);
            print_real(out, p->table_slip[k], 1.0);
            fputc(':', out);
            print_real(out, p->table_mu[k], 1.0);
        }
    else if (info->kind == OMNI_PARAM_INT && info->max > 2147483647.0)
        fprintf(out, "%lu", (unsigned long)*(const uint32_t *)field);
    else if (info->kind == OMNI_PARAM_INT)
        fprintf(out, "%ld", (long)(info->size == sizeof(int32_t) ? *(const int32_t *)field : *(const int *)field));
    else
        print_real(out, *(const omni_real *)field, info->scale);
    if (info->unit[0] != '\0' && info->kind != OMNI_PARAM_ENUM)
        fprintf(out, " %s", info->unit);
    fputc('\n', out);
}

void scenario_print(const scenario *sc, FILE *out)
{
    const omni_params *p = &sc->params;
    static const char *const frames[] = {"local", "wheels", "voltage"};
    fprintf(out, "# %s: every resolved parameter, with its unit\n", sc->path);
    fprintf(out, "sim.duration = %.9g s\n", sc->duration);
    for (size_t t = 0; t < omni_param_count; t++) {
        const omni_param_info *info = &omni_param_table[t];
        if (info->scope != OMNI_SCOPE_GLOBAL)
            continue;
        fprintf(out, "%s.%s = ", info->section, info->key);
        print_value(out, info, p, 0);
    }
    omni_model *m = malloc(sizeof *m);
    int derived = m != NULL && omni_model_init(m, p, NULL) == OMNI_OK && p->load_mode != OMNI_LOAD_GIVEN;
    for (int i = 0; i < p->wheel_count; i++)
        for (size_t t = 0; t < omni_param_count; t++) {
            const omni_param_info *info = &omni_param_table[t];
            if (info->scope == OMNI_SCOPE_GLOBAL)
                continue;
            fprintf(out, "wheel.%d.%s = ", i + 1, info->key);
            if (derived && info->offset == offsetof(omni_wheel_params, normal))
                fprintf(out, "%.*g N (at rest, from load.mode = %s)\n", PARAM_DIGITS, omni_to_double(m->load_static[i]),
                        p->load_mode == OMNI_LOAD_COG ? "cog" : "dynamic");
            else
                print_value(out, info, p, i);
        }
    free(m);
    fprintf(out, "command.frame = %s\n", frames[sc->command_frame]);
    const char *unit = sc->command_frame == OMNI_FRAME_LOCAL ? "m/s m/s rad/s" :
                       sc->command_frame == OMNI_FRAME_WHEELS ? "rad/s each" : "V each";
    for (size_t k = 0; k < sc->command_count; k++) {
        fprintf(out, "command.%.9g =", sc->command[k].t);
        int count = sc->command_frame == OMNI_FRAME_LOCAL ? 3 : p->wheel_count;
        for (int i = 0; i < count; i++)
            fprintf(out, " %.9g", sc->command[k].value[i]);
        fprintf(out, " %s\n", unit);
    }
    for (size_t k = 0; k < sc->external_count; k++)
        fprintf(out, "external.%.9g = %.9g %.9g %.9g N N N.m\n", sc->external[k].t, sc->external[k].value[0],
                sc->external[k].value[1], sc->external[k].value[2]);
    fprintf(out, "output.interval = %.9g s\noutput.plots = %s\noutput.field = %s\n", sc->output_interval,
            sc->plots ? "yes" : "no", sc->field ? "yes" : "no");
    fprintf(out, "can.node = %d\ncan.period = %.9g s\ncan.bus = %s\ncan.timeout = %.9g s\n", sc->can_node,
            sc->can_period, sc->can_bus, sc->can_timeout);
}

/* SPDX-License-Identifier: MIT */
/* The FMU's variable list (variables.h). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <omnisim/omnisim.h>

#include "csv/columns.h"
#include "variables.h"

/* The parameters that may change between communication steps: the floor, the
 * loads, the gains, the supply and its limit. The others shape the state
 * (wheels, encoders, inductance, the step and the controller's period) or
 * only act at the start (the seed). */
static const char *const tunable[] = {
    "friction.k",   "friction.knee",      "friction.roller_damping", "friction.mu_max", "wheel.normal",
    "wheel.damping", "load.cog_x",        "load.cog_y",              "load.cog_height", "controller.kp",
    "controller.ki", "controller.kd",     "controller.kd_filter",    "motor.supply",    "motor.current_limit",
    "command.accel_limit", "sim.gravity", NULL};

static const char *const frame_items[] = {"local", "wheels", "voltage", NULL};

static int is_tunable(const omni_param_info *info)
{
    char name[64];
    snprintf(name, sizeof name, "%s.%s", info->section, info->key);
    for (size_t k = 0; tunable[k] != NULL; k++)
        if (strcmp(tunable[k], name) == 0)
            return 1;
    return 0;
}

/* Appends a variable (out may be NULL: counting only). */
static fmu_variable *add(fmu_variable *out, size_t *count)
{
    fmu_variable *v = out != NULL ? &out[*count] : NULL;
    (*count)++;
    if (v != NULL) {
        memset(v, 0, sizeof *v);
        v->wheel = -1;
        v->unit = "";
        v->min = v->max = (double)NAN;
    }
    return v;
}

static void add_param(fmu_variable *out, size_t *count, const omni_param_info *info, int wheel,
                      const omni_params *defaults)
{
    fmu_variable *v = add(out, count);
    if (v == NULL)
        return;
    v->kind = FMU_VAR_PARAM;
    v->param = info;
    v->wheel = wheel;
    if (wheel >= 0)
        snprintf(v->name, sizeof v->name, "wheel.%d.%s", wheel + 1, info->key);
    else
        snprintf(v->name, sizeof v->name, "%s.%s", info->section, info->key);
    v->unit = info->unit;
    v->tunable = is_tunable(info);
    if (wheel < 0 && info->scope != OMNI_SCOPE_GLOBAL)
        snprintf(v->description, sizeof v->description, "%s, of every wheel (wheel.N.%s: of one)", info->help,
                 info->key);
    else if (info->kind == OMNI_PARAM_REAL || info->unit[0] == '\0')
        snprintf(v->description, sizeof v->description, "%s", info->help);
    else
        snprintf(v->description, sizeof v->description, "%s [%s]", info->help, info->unit);
    switch (info->kind) {
    case OMNI_PARAM_TABLE:
        v->type = FMU_TYPE_STRING;
        return;
    case OMNI_PARAM_ENUM:
        v->type = FMU_TYPE_ENUM;
        v->items = info->names;
        v->start = omni_param_get(info, defaults, wheel < 0 ? 0 : wheel) + 1.0;
        return;
    case OMNI_PARAM_INT:
        v->type = FMU_TYPE_INTEGER;
        break;
    default:
        v->type = FMU_TYPE_REAL;
        break;
    }
    v->start = omni_param_get(info, defaults, wheel < 0 ? 0 : wheel);
    v->min = info->min;
    /* fmi2Integer is 32 bits: sim.seed's upper half is out of its reach */
    v->max = v->type == FMU_TYPE_INTEGER && info->max > 2147483647.0 ? 2147483647.0 : info->max;
}

/* Appends a Real input or output: name is a printf format of the 1-based
 * wheel for a wheel's (wheel >= 0). */
static fmu_variable *add_signal(fmu_variable *out, size_t *count, int kind, const char *name, int wheel,
                                const char *unit, const char *description)
{
    fmu_variable *v = add(out, count);
    if (v == NULL)
        return NULL;
    v->kind = kind;
    v->type = FMU_TYPE_REAL;
    v->wheel = wheel;
    if (wheel >= 0)
        snprintf(v->name, sizeof v->name, name, wheel + 1);
    else
        snprintf(v->name, sizeof v->name, "%s", name);
    v->unit = unit;
    snprintf(v->description, sizeof v->description, "%s", description);
    return v;
}

static void add_input(fmu_variable *out, size_t *count, int input, const char *name, const char *unit,
                      const char *description, int wheel)
{
    fmu_variable *v = add_signal(out, count, FMU_VAR_INPUT, name, wheel, unit, description);
    if (v != NULL)
        v->input = input;
}

static void add_output(fmu_variable *out, size_t *count, const char *name, int wheel, size_t offset,
                       const char *unit)
{
    fmu_variable *v = add_signal(out, count, FMU_VAR_OUTPUT, name, wheel, unit,
                                 wheel >= 0 ? "as the CSV's column (0 for a wheel the robot does not have)"
                                            : "as the CSV's column");
    if (v != NULL)
        v->offset = offset;
}

/* The list, or (out NULL) its length. */
static size_t list(fmu_variable *out)
{
    omni_params defaults;
    omni_default_params(&defaults, 3);
    size_t count = 0;

    for (size_t t = 0; t < omni_param_count; t++)
        if (omni_param_table[t].scope == OMNI_SCOPE_GLOBAL)
            add_param(out, &count, &omni_param_table[t], -1, &defaults);
    /* a section's value for every wheel, as [wheel] and [friction] mu_max give it
     * (before the wheels' own, which override it) */
    for (size_t t = 0; t < omni_param_count; t++)
        if (omni_param_table[t].scope == OMNI_SCOPE_WHEEL)
            add_param(out, &count, &omni_param_table[t], -1, &defaults);
    fmu_variable *frame = add(out, &count);
    if (frame != NULL) {
        snprintf(frame->name, sizeof frame->name, "command.frame");
        frame->kind = FMU_VAR_FRAME;
        frame->type = FMU_TYPE_ENUM;
        frame->items = frame_items;
        frame->start = FMU_FRAME_LOCAL + 1;
        snprintf(frame->description, sizeof frame->description, "%s",
                 "the set-point's inputs: local (setpoint.vx, vy, omega), wheels (setpoint.wN) or voltage "
                 "(setpoint.voltageN, with controller.type none)");
    }
    for (int i = 0; i < OMNI_MAX_WHEELS; i++)
        for (size_t t = 0; t < omni_param_count; t++)
            if (omni_param_table[t].scope != OMNI_SCOPE_GLOBAL)
                add_param(out, &count, &omni_param_table[t], i, &defaults);

    /* the inputs in enum fmu_input's order, one after another (the FMU reads them so) */
    add_input(out, &count, FMU_IN_VX, "setpoint.vx", "m/s", "set-point, forward (command.frame local)", -1);
    add_input(out, &count, FMU_IN_VY, "setpoint.vy", "m/s", "set-point, left (command.frame local)", -1);
    add_input(out, &count, FMU_IN_OMEGA, "setpoint.omega", "rad/s", "set-point, turn rate (command.frame local)",
              -1);
    for (int i = 0; i < OMNI_MAX_WHEELS; i++)
        add_input(out, &count, FMU_IN_WHEEL + i, "setpoint.w%d", "rad/s",
                  "wheel speed set-point (command.frame wheels)", i);
    for (int i = 0; i < OMNI_MAX_WHEELS; i++)
        add_input(out, &count, FMU_IN_VOLTAGE + i, "setpoint.voltage%d", "V",
                  "terminal voltage (controller.type none, command.frame voltage)", i);
    add_input(out, &count, FMU_IN_FX, "external.fx", "N", "external force on the body, forward", -1);
    add_input(out, &count, FMU_IN_FY, "external.fy", "N", "external force on the body, left", -1);
    add_input(out, &count, FMU_IN_TAU, "external.tau", "N m", "external torque about the vertical axis", -1);

#define FMU_BODY_OUTPUT(NAME, FIELD, INDEX, UNIT)                                                         \
    add_output(out, &count, #NAME, -1, offsetof(omni_outputs, FIELD) + (size_t)(INDEX) * sizeof(omni_real), \
               UNIT);
    CSV_BODY_COLUMNS(FMU_BODY_OUTPUT)
#undef FMU_BODY_OUTPUT
    for (int i = 0; i < OMNI_MAX_WHEELS; i++) {
#define FMU_WHEEL_OUTPUT(NAME, HEADER, FIELD, UNIT) \
    add_output(out, &count, HEADER, i, offsetof(omni_outputs, FIELD) + (size_t)i * sizeof(omni_real), UNIT);
        CSV_WHEEL_COLUMNS(FMU_WHEEL_OUTPUT)
#undef FMU_WHEEL_OUTPUT
    }
    return count;
}

size_t fmu_variable_count(void)
{
    return list(NULL);
}

void fmu_variables(fmu_variable *out)
{
    list(out);
}

static uint64_t fnv1a(uint64_t h, const char *text)
{
    for (; *text != '\0'; text++)
        h = (h ^ (unsigned char)*text) * 1099511628211u;
    return (h ^ 0xffu) * 1099511628211u; /* a separator: "ab","c" is not "a","bc" */
}

void fmu_guid(const fmu_variable *vars, size_t count, char guid[39])
{
    uint64_t a = 14695981039346656037u, b = 0x6f6d6e6973696d31u; /* two seeds: 128 bits */
    char text[160];
    for (size_t k = 0; k < count; k++) {
        uint64_t start; /* its bits, not its decimals: the same whatever the locale */
        memcpy(&start, &vars[k].start, sizeof start);
        snprintf(text, sizeof text, "%s|%d|%d|%d|%s|%016llx", vars[k].name, vars[k].kind, vars[k].type,
                 vars[k].tunable, vars[k].unit, (unsigned long long)start);
        a = fnv1a(a, text);
        b = fnv1a(b, text);
    }
    a = fnv1a(a, OMNISIM_VERSION);
    b = fnv1a(b, OMNISIM_VERSION);
    snprintf(guid, 39, "{%08x-%04x-%04x-%04x-%012llx}", (unsigned)(a >> 32), (unsigned)(a >> 16) & 0xffffu,
             (unsigned)a & 0xffffu, (unsigned)(b >> 48), (unsigned long long)(b & 0xffffffffffffull));
}

void fmu_format_real(double value, char text[32])
{
    for (int digits = 15; digits <= 17; digits++) {
        snprintf(text, 32, "%.*g", digits, value);
        double back = strtod(text, NULL);
        if (!(back < value) && !(back > value))
            return;
    }
}

void fmu_table_text(const omni_params *p, char *text)
{
    size_t used = 0;
    text[0] = '\0';
    for (int k = 0; k < p->table_count && used < FMU_TABLE_TEXT; k++) {
        char slip[32], mu[32];
        fmu_format_real(omni_to_double(p->table_slip[k]), slip);
        fmu_format_real(omni_to_double(p->table_mu[k]), mu);
        used += (size_t)snprintf(text + used, FMU_TABLE_TEXT - used, "%s%s:%s", k ? ", " : "", slip, mu);
    }
}

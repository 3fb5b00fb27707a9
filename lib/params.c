/* SPDX-License-Identifier: MIT */
/* The parameter table, defaults and the parameter check. */
#include <stddef.h>

#include <omnisim/params.h>

#include "param_check.h"

#define DEG (3.14159265358979323846 / 180.0)
#define WHEELS_TEXT(n) WHEELS_TEXT_(n)
#define WHEELS_TEXT_(n) #n

static const char *const integrator_names[] = {"default", "rk4", NULL};
static const char *const friction_names[] = {"atan", "linear", "table", NULL};
static const char *const load_names[] = {"given", "cog", "dynamic", NULL};
static const char *const controller_names[] = {"pid", "open_loop", "none", NULL};

#define P_OFF(field) offsetof(omni_params, field), sizeof(((omni_params *)0)->field)
#define W_OFF(field) offsetof(omni_wheel_params, field), sizeof(((omni_wheel_params *)0)->field)

/* The real-time profile's image has no use for the lines of help (the CLI's
 * `omnisim params`): they would be a quarter of its parameter table. */
#if defined(OMNI_RT32)
#define HELP(text) ""
#else
#define HELP(text) text
#endif

#define REAL(sec, key, unit, help, scope, off, def, lo, hi, fl) \
    {sec, key, unit, HELP(help), OMNI_PARAM_REAL, scope, off, def, lo, hi, fl, 1.0, NULL}
#define INT(sec, key, unit, help, off, def, lo, hi) \
    {sec, key, unit, HELP(help), OMNI_PARAM_INT, OMNI_SCOPE_GLOBAL, off, def, lo, hi, 0u, 1.0, NULL}
#define ENUM(sec, key, help, off, names) \
    {sec, key, "", HELP(help), OMNI_PARAM_ENUM, OMNI_SCOPE_GLOBAL, off, 0.0, 0.0, 0.0, 0u, 1.0, names}

#define G OMNI_SCOPE_GLOBAL
#define W OMNI_SCOPE_WHEEL
#define WO OMNI_SCOPE_WHEEL_ONLY
#define OPEN_MIN OMNI_RANGE_MIN_OPEN

const omni_param_info omni_param_table[] = {
    REAL("sim", "dt", "s", "integration step (controller.period is a multiple of it)", G, P_OFF(dt),
         1e-3, 0.0, 0.1, OPEN_MIN),
    ENUM("sim", "integrator", "default (2nd-order L-stable Rosenbrock) or rk4 (reference)",
         P_OFF(integrator), integrator_names),
    REAL("sim", "gravity", "m/s^2", "gravitational acceleration", G, P_OFF(gravity), 9.81, 0.0, 100.0, 0u),
    INT("sim", "seed", "", "initial encoder phases within a count (0: all at a count's start)",
        P_OFF(seed), 0.0, 0.0, 4294967295.0),

    REAL("robot", "mass", "kg", "mass of the robot", G, P_OFF(mass), 17.0, 0.0, 1e4, OPEN_MIN),
    REAL("robot", "inertia", "kg m^2", "yaw moment of inertia about the centre", G, P_OFF(inertia),
         0.227, 0.0, 1e4, OPEN_MIN),
    INT("robot", "wheels", "", "number of wheels", P_OFF(wheel_count), 3.0, OMNI_MIN_WHEELS,
        OMNI_MAX_WHEELS),

    {"wheel", "angle_deg", "deg", HELP("polar angle of the wheel, CCW from forward (default: layout)"),
     OMNI_PARAM_REAL, WO, W_OFF(angle), 0.0, -360.0, 360.0, 0u, DEG, NULL},
    REAL("wheel", "radius", "m", "wheel radius", W, W_OFF(radius), 0.05, 0.0, 1.0, OPEN_MIN),
    REAL("wheel", "distance", "m", "distance of the wheel's contact from the centre", W, W_OFF(distance),
         0.20, 0.0, 10.0, OPEN_MIN),
    REAL("wheel", "inertia", "kg m^2", "wheel inertia without the motor's rotor", W, W_OFF(inertia),
         4e-4, 0.0, 100.0, 0u),
    REAL("wheel", "damping", "N m s/rad", "bearing friction on the wheel", W, W_OFF(damping), 0.0, 0.0,
         100.0, 0u),
    REAL("wheel", "normal", "N", "normal force in load mode given (default: mass * gravity / wheels)",
         WO, W_OFF(normal), 0.0, 0.0, 1e6, 0u),
    REAL("friction", "mu_max", "", "peak friction coefficient (per wheel in [wheel.N])", W,
         W_OFF(mu_max), 0.25, 0.0, 10.0, 0u),

    ENUM("load", "mode", "given, cog (static equilibrium) or dynamic (with load transfer)",
         P_OFF(load_mode), load_names),
    REAL("load", "cog_x", "m", "centre of gravity, forward", G, P_OFF(cog_x), 0.0, -10.0, 10.0, 0u),
    REAL("load", "cog_y", "m", "centre of gravity, left", G, P_OFF(cog_y), 0.0, -10.0, 10.0, 0u),
    REAL("load", "cog_height", "m", "height of the centre of gravity (mode dynamic)", G,
         P_OFF(cog_height), 0.15, 0.0, 10.0, 0u),

    ENUM("friction", "model", "atan, linear or table", P_OFF(friction_model), friction_names),
    REAL("friction", "k", "s/m", "slope factor of the atan curve", G, P_OFF(friction_k), 100.0, 0.0, 1e6,
         OPEN_MIN),
    REAL("friction", "knee", "m/s", "slip at which the linear curve reaches mu_max", G,
         P_OFF(friction_knee), 0.02, 0.0, 100.0, OPEN_MIN),
    {"friction", "table", "m/s:1", HELP("slip:mu points of the table curve, first 0:0"),
     OMNI_PARAM_TABLE, G, P_OFF(table_count), 0.0, 0.0, 0.0, 0u, 1.0, NULL},
    REAL("friction", "roller_damping", "N s/m", "roller resistance along the wheel axis", G,
         P_OFF(roller_damping), 0.0, 0.0, 1e4, 0u),

    REAL("motor", "kt", "N m/A", "torque constant", G, P_OFF(kt), 0.0302, 0.0, 10.0, OPEN_MIN),
    REAL("motor", "ke", "V s/rad", "back-EMF constant", G, P_OFF(ke), 0.0302, 0.0, 10.0, OPEN_MIN),
    REAL("motor", "resistance", "ohm", "armature resistance", G, P_OFF(resistance), 0.299, 0.0, 1e3,
         OPEN_MIN),
    REAL("motor", "inductance", "H", "armature inductance (0: quasi-static current)", G,
         P_OFF(inductance), 0.0, 0.0, 1.0, 0u),
    REAL("motor", "rotor_inertia", "kg m^2", "rotor inertia (motor side)", G, P_OFF(rotor_inertia),
         1.42e-5, 0.0, 1.0, 0u),
    REAL("motor", "supply", "V", "supply voltage: |U| limit", G, P_OFF(supply), 24.0, 0.0, 1e4, OPEN_MIN),
    REAL("motor", "current_limit", "A", "driver current limit (0: none)", G, P_OFF(current_limit), 0.0,
         0.0, 1e4, 0u),

    REAL("gear", "ratio", "", "motor speed / wheel speed", G, P_OFF(gear_ratio), 12.0, 0.0, 1e4, OPEN_MIN),
    REAL("gear", "efficiency", "", "torque efficiency, both directions", G, P_OFF(gear_efficiency), 0.8,
         0.0, 1.0, OPEN_MIN),

    INT("encoder", "cpr", "counts/rev", "quadrature counts per motor revolution (0: ideal)",
        P_OFF(cpr), 2000.0, 0.0, 1e9),

    ENUM("controller", "type", "pid, open_loop (back-EMF feed-forward) or none (voltages given)",
         P_OFF(controller_type), controller_names),
    REAL("controller", "period", "s", "controller period T_c", G, P_OFF(period), 1e-3, 0.0, 1.0, OPEN_MIN),
    REAL("controller", "kp", "V s/rad", "proportional gain on motor speed error", G, P_OFF(kp), 0.1, 0.0,
         1e4, 0u),
    REAL("controller", "ki", "V/rad", "integral gain", G, P_OFF(ki), 10.0, 0.0, 1e6, 0u),
    REAL("controller", "kd", "V s^2/rad", "derivative gain (0: off)", G, P_OFF(kd), 0.0, 0.0, 1e3, 0u),
    REAL("controller", "kd_filter", "s", "derivative filter time constant", G, P_OFF(kd_filter), 0.002,
         0.0, 10.0, 0u),

    REAL("command", "accel_limit", "unit/s", "largest set-point change per second (0: none)", G,
         P_OFF(accel_limit), 0.0, 0.0, 1e6, 0u),
};

const size_t omni_param_count = sizeof omni_param_table / sizeof omni_param_table[0];

void *omni_param_field(const omni_param_info *info, omni_params *p, int wheel)
{
    if (info->scope == OMNI_SCOPE_GLOBAL)
        return (char *)p + info->offset;
    return (char *)&p->wheel[wheel] + info->offset;
}

const char *omni_param_range_error(const omni_param_info *info, double value)
{
    if (info->kind != OMNI_PARAM_REAL && info->kind != OMNI_PARAM_INT)
        return NULL;
    if (!(value >= info->min) || ((info->range_flags & OMNI_RANGE_MIN_OPEN) && !(value > info->min))) {
        if (info->min > 0.0 || info->min < 0.0)
            return (info->range_flags & OMNI_RANGE_MIN_OPEN) ? "is below its range (must be above the minimum)"
                                                            : "is below its minimum";
        return (info->range_flags & OMNI_RANGE_MIN_OPEN) ? "must be > 0" : "must be >= 0";
    }
    if (!(value <= info->max))
        return "is above its maximum";
    return NULL;
}

static const void *field_of(const omni_param_info *info, const omni_params *p, int wheel)
{
    if (info->scope == OMNI_SCOPE_GLOBAL)
        return (const char *)p + info->offset;
    return (const char *)&p->wheel[wheel] + info->offset;
}

static double stored_to_file(const omni_param_info *info, const void *field)
{
    if (info->kind == OMNI_PARAM_REAL)
        return omni_to_double(*(const omni_real *)field) / info->scale;
    if (info->size == sizeof(uint32_t) && info->max > 2147483647.0)
        return (double)*(const uint32_t *)field;
    if (info->size == sizeof(int32_t))
        return (double)*(const int32_t *)field;
    return (double)*(const int *)field;
}

static void set_from_file(const omni_param_info *info, void *field, double value)
{
    if (info->kind == OMNI_PARAM_REAL)
        *(omni_real *)field = omni_from_double(value * info->scale);
    else if (info->kind == OMNI_PARAM_INT && info->max > 2147483647.0)
        *(uint32_t *)field = (uint32_t)value;
    else if (info->kind == OMNI_PARAM_INT && info->size == sizeof(int32_t))
        *(int32_t *)field = (int32_t)value;
    else
        *(int *)field = (int)value;
}

void omni_default_params(omni_params *p, int wheel_count)
{
    if (wheel_count < OMNI_MIN_WHEELS)
        wheel_count = OMNI_MIN_WHEELS;
    if (wheel_count > OMNI_MAX_WHEELS)
        wheel_count = OMNI_MAX_WHEELS;
    for (size_t k = 0; k < omni_param_count; k++) {
        const omni_param_info *info = &omni_param_table[k];
        if (info->kind == OMNI_PARAM_TABLE)
            continue;
        int copies = info->scope == OMNI_SCOPE_GLOBAL ? 1 : OMNI_MAX_WHEELS;
        for (int i = 0; i < copies; i++)
            set_from_file(info, omni_param_field(info, p, i), info->def);
    }
    p->wheel_count = wheel_count;
    /* The default curve of the table model: the shape of the paper's Fig. 3. */
    p->table_count = 3;
    p->table_slip[0] = OMNI_R(0.0);
    p->table_mu[0] = OMNI_R(0.0);
    p->table_slip[1] = OMNI_R(0.02);
    p->table_mu[1] = OMNI_R(0.2);
    p->table_slip[2] = OMNI_R(0.1);
    p->table_mu[2] = OMNI_R(0.25);
    for (int i = 0; i < OMNI_MAX_WHEELS; i++) {
        p->wheel[i].angle = omni_default_wheel_angle(i, wheel_count);
        p->wheel[i].normal = OMNI_DIV(OMNI_MUL(p->mass, p->gravity), omni_from_int(wheel_count));
    }
}

omni_real omni_default_wheel_angle(int i, int n)
{
    /* Clockwise from 180/n degrees, wrapped to [0, 360): 60, 300, 180 for n = 3. */
    double deg = 180.0 / n - 360.0 / n * i;
    while (deg < 0.0)
        deg += 360.0;
    return omni_from_double(deg * DEG);
}

int omni_param_fail(omni_error *err, const char *section, const char *key, int wheel, const char *message)
{
    if (err != NULL) {
        err->message = message;
        err->section = section;
        err->key = key;
        err->wheel = wheel;
    }
    return OMNI_ERR_PARAM;
}

int omni_check_table_ranges(const omni_params *p, omni_error *err)
{
    if (p->wheel_count < OMNI_MIN_WHEELS || p->wheel_count > OMNI_MAX_WHEELS)
        return omni_param_fail(err, "robot", "wheels", 0, "must be between 3 and " WHEELS_TEXT(OMNI_MAX_WHEELS));
    for (size_t k = 0; k < omni_param_count; k++) {
        const omni_param_info *info = &omni_param_table[k];
        if (info->kind == OMNI_PARAM_TABLE)
            continue;
        int copies = info->scope == OMNI_SCOPE_GLOBAL ? 1 : p->wheel_count;
        for (int i = 0; i < copies; i++) {
            const void *field = field_of(info, p, i);
            if (info->kind == OMNI_PARAM_ENUM) {
                int v = *(const int *)field, count = 0;
                while (info->names[count] != NULL)
                    count++;
                if (v < 0 || v >= count)
                    return omni_param_fail(err, info->section, info->key, 0, "is not one of its names");
                continue;
            }
            double v = stored_to_file(info, field);
            const char *why = isfinite(v) ? omni_param_range_error(info, v) : "is not a finite number";
            if (why != NULL)
                return omni_param_fail(err, info->section, info->key, info->scope == OMNI_SCOPE_GLOBAL ? 0 : i + 1,
                                       why);
        }
    }
    return OMNI_OK;
}

static int same(const char *a, const char *b)
{
    while (*a != '\0' && *a == *b) {
        a++;
        b++;
    }
    return *a == *b;
}

const omni_param_info *omni_param_find(const char *section, const char *key)
{
    for (size_t k = 0; k < omni_param_count; k++) {
        const omni_param_info *info = &omni_param_table[k];
        if (same(info->key, key) && same(info->section, section))
            return info;
    }
    return NULL;
}

double omni_param_get(const omni_param_info *info, const omni_params *p, int wheel)
{
    return omni_param_load(info, field_of(info, p, wheel));
}

const char *omni_param_set(const omni_param_info *info, omni_params *p, int wheel, double value)
{
    return omni_param_store(info, omni_param_field(info, p, wheel), value);
}

double omni_param_load(const omni_param_info *info, const void *field)
{
    if (info->kind == OMNI_PARAM_TABLE)
        return (double)NAN;
    if (info->kind == OMNI_PARAM_ENUM)
        return (double)*(const int *)field;
    return stored_to_file(info, field);
}

const char *omni_param_store(const omni_param_info *info, void *field, double value)
{
    if (info->kind == OMNI_PARAM_TABLE)
        return "is a table, not a number";
    if (!isfinite(value))
        return "is not a finite number";
    if (info->kind == OMNI_PARAM_ENUM) {
        int count = 0;
        while (info->names[count] != NULL)
            count++;
        if (floor(value) < value || value < 0.0 || value >= (double)count)
            return "is not one of its names";
        *(int *)field = (int)value;
        return NULL;
    }
    const char *why = omni_param_range_error(info, value);
    if (why != NULL)
        return why;
    if (info->kind == OMNI_PARAM_INT && (floor(value) < value || floor(value) > value))
        return "must be a whole number";
    set_from_file(info, field, value);
    return NULL;
}

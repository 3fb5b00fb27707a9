/* SPDX-License-Identifier: MIT */
/*
 * omnisim as an FMI 2.0 co-simulation FMU (docs/fmu.md). One instance is one
 * robot: its parameters as the importer sets them (the rest as a scenario file
 * would leave them), the library's model and state, and the inputs. fmi2DoStep
 * runs the library's own step, sim.dt, as often as the communication step
 * holds; the outputs at a communication point are what omnisim run's CSV row
 * at that time holds, the controller's tick at that time included (taken on a
 * copy of the state, so that the next step's tick sees the inputs then set).
 * Every byte comes from the importer's allocateMemory; nothing is static but
 * constants, so any number of instances live side by side.
 */
#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L /* newlocale, uselocale: a build from sources/ with -std=c99 alone */
#endif
#include <locale.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include <omnisim/omnisim.h>

#include "fmi2/fmi2Functions.h"
#include "variables.h"

enum phase { PHASE_INSTANTIATED, PHASE_INITIALIZATION, PHASE_STEP, PHASE_TERMINATED, PHASE_ERROR };

static const char *const phase_names[] = {"instantiated", "initialization mode", "step mode", "terminated",
                                          "error"};

/* What a state snapshot holds besides the values (everything the future depends on). */
typedef struct {
    uint32_t magic;   /* SNAPSHOT_MAGIC: also tells a foreign byte order */
    uint32_t size;    /* of the whole snapshot, values and flags included */
    char guid[40];    /* of the FMU that took it */
    int phase;
    int ready;        /* params, and the model from them, and state hold a robot */
    double start_time;
    omni_params params;
    omni_state state;
    char table[FMU_TABLE_TEXT];
} snapshot_head;

#define SNAPSHOT_MAGIC 0x6f6d5331u /* "omS1" */

typedef struct {
    fmi2CallbackFunctions cb;
    char name[128];
    int logging;
    int phase;
    char guid[40];

    size_t count;          /* variables */
    fmu_variable *vars;    /* [count] */
    double *value;         /* [count]: parameters and inputs as set (an enumeration's item value) */
    unsigned char *derived; /* [count]: the value is the model's default, read back (not the importer's) */
    char table[FMU_TABLE_TEXT];       /* friction.table as set */
    char table_start[FMU_TABLE_TEXT]; /* and its start value */
    size_t frame_vr, wheels_vr;
    size_t inputs_vr;      /* the first input's: they follow in enum fmu_input's order */

    double start_time;
    int ready;             /* params, model and state hold a robot (from initialization on) */
    omni_params params;
    omni_model model;
    omni_state state;
    omni_inputs inputs;
    omni_outputs out;
    int out_valid;         /* out is the sample at the state's time with the inputs as set, */
    omni_state ticked;     /* and this the state after that time's controller tick */
} instance;

static void vsay(const instance *fmu, fmi2Status status, const char *category, const char *format, va_list ap)
{
    if (fmu == NULL || fmu->cb.logger == NULL || (status == fmi2OK && !fmu->logging))
        return;
    char text[768];
    vsnprintf(text, sizeof text, format, ap);
    /* the logger's message is a format: ours goes in as an argument */
    fmu->cb.logger(fmu->cb.componentEnvironment, fmu->name, status, category, "%s", text);
}

#if defined(__GNUC__)
#define PRINTF_LIKE __attribute__((format(printf, 2, 3)))
#else
#define PRINTF_LIKE
#endif

/* Logs an error; returns -1 (FAIL: fmi2Error). */
static int fail(const instance *fmu, const char *format, ...) PRINTF_LIKE;
static int fail(const instance *fmu, const char *format, ...)
{
    va_list ap;
    va_start(ap, format);
    vsay(fmu, fmi2Error, "logStatusError", format, ap);
    va_end(ap);
    return -1;
}

#define FAIL(...) (fail(__VA_ARGS__), fmi2Error)

/* A value that must be a whole number in [0, count): the number, or -1. */
static int as_index(double value, int count)
{
    return value >= 0.0 && value < (double)count && floor(value) >= value ? (int)value : -1;
}

static int in_phase(instance *fmu, const char *function, unsigned allowed)
{
    if (allowed & (1u << fmu->phase))
        return 1;
    fail(fmu, "%s is not allowed in %s", function, phase_names[fmu->phase]);
    return 0;
}

#define IN(p) (1u << (p))
#define SETUP (IN(PHASE_INSTANTIATED) | IN(PHASE_INITIALIZATION))
#define RUNNING (IN(PHASE_INITIALIZATION) | IN(PHASE_STEP) | IN(PHASE_TERMINATED) | IN(PHASE_ERROR))
#define ALL_PHASES (SETUP | RUNNING)

/* The instance behind a get or set call whose arrays are there (nvr of each)
 * in one of the phases allowed (setters check each variable's own); NULL
 * after the message if not. */
static instance *arrays_given(fmi2Component c, const char *function, size_t nvr, const void *vr,
                              const void *value, unsigned allowed)
{
    instance *fmu = c;
    if (fmu == NULL)
        return NULL;
    if (nvr > 0 && (vr == NULL || value == NULL)) {
        fail(fmu, "%s: no value references or no values", function);
        return NULL;
    }
    return in_phase(fmu, function, allowed) ? fmu : NULL;
}

static void *allocate(const instance *fmu, size_t count, size_t size)
{
    return fmu->cb.allocateMemory(count, size); /* zeroed, as calloc */
}

/* Numbers in C's notation whatever the host's locale: the friction table's
 * text is "0.02", not "0,02", in an importer that runs in German too. A C
 * locale of every category is glibc's own static object: nothing allocated. */
static locale_t use_c_numbers(void)
{
    locale_t c = newlocale(LC_ALL_MASK, "C", (locale_t)0);
    return c != (locale_t)0 ? uselocale(c) : (locale_t)0;
}

static void restore_numbers(locale_t old)
{
    if (old != (locale_t)0)
        freelocale(uselocale(old));
}

static void start_values(instance *fmu)
{
    for (size_t k = 0; k < fmu->count; k++) {
        fmu->value[k] = fmu->vars[k].start;
        fmu->derived[k] = 0;
    }
    memcpy(fmu->table, fmu->table_start, sizeof fmu->table);
    fmu->start_time = 0.0;
}

/* A parameter the importer moved from its start value. One that holds its
 * start value (written or not: importers write every start value, some
 * every value they read back) takes the default a scenario file without it
 * would give, which for the layout's angles, the loads and a table curve's
 * mu_max is derived from other parameters. */
static int moved(const instance *fmu, size_t k)
{
    if (fmu->derived[k])
        return 0;
    if (fmu->vars[k].type == FMU_TYPE_STRING)
        return strcmp(fmu->table, fmu->table_start) != 0;
    return fmu->value[k] < fmu->vars[k].start || fmu->value[k] > fmu->vars[k].start;
}

/* ---- from the values as set to a model ------------------------------------ */

static const char *item_name(const fmu_variable *v, int index)
{
    for (int k = 0; v->items[k] != NULL; k++)
        if (k == index)
            return v->items[k];
    return NULL;
}

/* Sets one parameter into *p; 0, or -1 after the message. */
static int apply_param(instance *fmu, const fmu_variable *v, double value, omni_params *p)
{
    const omni_param_info *info = v->param;
    if (info->kind == OMNI_PARAM_TABLE) {
        int item;
        const char *why = omni_param_set_table(p, fmu->table, &item);
        if (why != NULL)
            return fail(fmu, "friction.table = '%s': item %d %s", fmu->table, item, why);
        return 0;
    }
    double file_value = v->type == FMU_TYPE_ENUM ? value - 1.0 : value;
    if (v->type == FMU_TYPE_ENUM && item_name(v, as_index(file_value, 64)) == NULL)
        return fail(fmu, "%s = %g: not an item of its enumeration", v->name, value);
    const char *why = NULL;
    if (info->scope != OMNI_SCOPE_GLOBAL && v->wheel < 0) /* a section's value: every wheel's */
        for (int i = 0; i < p->wheel_count && why == NULL; i++)
            why = omni_param_set(info, p, i, file_value);
    else
        why = omni_param_set(info, p, v->wheel < 0 ? 0 : v->wheel, file_value);
    if (why != NULL) {
        if (v->type == FMU_TYPE_REAL || v->type == FMU_TYPE_INTEGER)
            return fail(fmu, "%s = %.17g: %s (range %g to %g%s%s)", v->name, value, why, v->min, v->max,
                        *v->unit ? " " : "", v->unit);
        return fail(fmu, "%s = %.17g: %s", v->name, value, why);
    }
    return 0;
}

static int build_params_c(instance *fmu, omni_params *p, omni_model *m)
{
    int wheels = as_index(fmu->value[fmu->wheels_vr], OMNI_MAX_WHEELS + 1);
    if (wheels < OMNI_MIN_WHEELS)
        return fail(fmu, "robot.wheels = %g: omnisim supports %d to %d wheels", fmu->value[fmu->wheels_vr],
                    OMNI_MIN_WHEELS, OMNI_MAX_WHEELS);
    memset(p, 0, sizeof *p); /* (no stray padding bytes in a serialised state) */
    omni_default_params(p, wheels);
    int normal_set[OMNI_MAX_WHEELS] = {0}, mu_set[OMNI_MAX_WHEELS] = {0};
    /* the list holds the global parameters and the sections' first, then each wheel's */
    for (size_t k = 0; k < fmu->count; k++) {
        const fmu_variable *v = &fmu->vars[k];
        if (v->kind != FMU_VAR_PARAM || k == fmu->wheels_vr || v->wheel >= wheels || !moved(fmu, k))
            continue;
        if (apply_param(fmu, v, fmu->value[k], p) != 0)
            return -1;
        for (int i = 0; i < wheels; i++) {
            if (v->wheel != i && !(v->wheel < 0 && v->param->scope != OMNI_SCOPE_GLOBAL))
                continue;
            normal_set[i] |= strcmp(v->param->key, "normal") == 0;
            mu_set[i] |= strcmp(v->param->key, "mu_max") == 0;
        }
    }
    omni_real peak = OMNI_R(0.0);
    for (int k = 0; k < p->table_count; k++)
        peak = p->table_mu[k] > peak ? p->table_mu[k] : peak;
    for (int i = 0; i < wheels; i++) {
        if (!normal_set[i])
            p->wheel[i].normal = OMNI_DIV(OMNI_MUL(p->mass, p->gravity), omni_from_int(wheels));
        if (!mu_set[i] && p->friction_model == OMNI_FRICTION_TABLE)
            p->wheel[i].mu_max = peak;
    }
    omni_error err = {0};
    if (omni_model_init(m, p, &err) != OMNI_OK) {
        if (err.wheel > 0)
            return fail(fmu, "wheel %d %s: %s", err.wheel, err.key, err.message);
        return fail(fmu, "%s.%s %s", err.section, err.key, err.message);
    }
    int frame = as_index(fmu->value[fmu->frame_vr] - 1.0, FMU_FRAME_VOLTAGE + 1);
    if (frame < 0)
        return fail(fmu, "command.frame = %g: not an item of its enumeration", fmu->value[fmu->frame_vr]);
    if (p->controller_type == OMNI_CONTROLLER_NONE && frame != FMU_FRAME_VOLTAGE)
        return fail(fmu, "controller.type = none needs command.frame = voltage (terminal volts per wheel)");
    if (p->controller_type != OMNI_CONTROLLER_NONE && frame == FMU_FRAME_VOLTAGE)
        return fail(fmu, "command.frame = voltage needs controller.type = none");
    return 0;
}

/* The parameters as a scenario file with the values moved would resolve
 * them: the defaults for robot.wheels, the values moved (a section's, then a
 * wheel's own), each other normal force an equal share of the weight and,
 * with the table model, each other mu_max the table's peak; then the
 * library's own check, as omnisim check does it. 0, or -1 after the message. */
static int build_params(instance *fmu, omni_params *p, omni_model *m)
{
    locale_t old = use_c_numbers();
    int rc = build_params_c(fmu, p, m);
    restore_numbers(old);
    return rc;
}

/* The values of the parameters the importer left as they start, as the model
 * took them: an unmoved normal force reads as the share of the weight it got. */
static void read_back_params(instance *fmu)
{
    for (size_t k = 0; k < fmu->count; k++) {
        const fmu_variable *v = &fmu->vars[k];
        if (v->kind != FMU_VAR_PARAM || v->param->kind == OMNI_PARAM_TABLE || v->wheel >= fmu->params.wheel_count ||
            (v->wheel < 0 && v->param->scope != OMNI_SCOPE_GLOBAL) || moved(fmu, k))
            continue;
        double value = omni_param_get(v->param, &fmu->params, v->wheel < 0 ? 0 : v->wheel);
        fmu->value[k] = v->type == FMU_TYPE_ENUM ? value + 1.0 : value;
        fmu->derived[k] = 1; /* a default still: it follows the parameters it comes from */
    }
}

/* The inputs as set, into the library's inputs. */
static void apply_inputs(instance *fmu)
{
    omni_inputs *in = &fmu->inputs;
    int frame = as_index(fmu->value[fmu->frame_vr] - 1.0, FMU_FRAME_VOLTAGE + 1); /* checked by build_params */
    const double *input = &fmu->value[fmu->inputs_vr];
    in->frame = frame == FMU_FRAME_WHEELS ? OMNI_FRAME_WHEELS : OMNI_FRAME_LOCAL;
    for (int i = 0; i < OMNI_MAX_WHEELS; i++) {
        double set = 0.0;
        if (frame == FMU_FRAME_LOCAL && i < 3)
            set = input[FMU_IN_VX + i];
        else if (frame == FMU_FRAME_WHEELS)
            set = input[FMU_IN_WHEEL + i];
        in->setpoint[i] = omni_from_double(set);
        in->voltage[i] = omni_from_double(frame == FMU_FRAME_VOLTAGE ? input[FMU_IN_VOLTAGE + i] : 0.0);
    }
    in->force[0] = omni_from_double(input[FMU_IN_FX]);
    in->force[1] = omni_from_double(input[FMU_IN_FY]);
    in->torque = omni_from_double(input[FMU_IN_TAU]);
}

/* The sample at the state's time: the controller's tick with the inputs as
 * set, on a copy, then the signals. */
static int sample(instance *fmu)
{
    if (fmu->out_valid)
        return 0;
    if (!fmu->ready)
        return fail(fmu, "no robot yet: the initialization has not run or failed");
    memcpy(&fmu->ticked, &fmu->state, sizeof fmu->ticked);
    apply_inputs(fmu);
    if (omni_control(&fmu->model, &fmu->ticked, &fmu->inputs) != OMNI_OK)
        return fail(fmu, "the inputs do not fit the model");
    omni_observe(&fmu->model, &fmu->ticked, &fmu->inputs, &fmu->out);
    fmu->out_valid = 1;
    return 0;
}

static double now(const instance *fmu)
{
    return fmu->start_time + (double)fmu->state.step * omni_to_double(fmu->model.p.dt);
}

/* The model from the values, the robot at rest at the origin. */
static int prepare(instance *fmu)
{
    fmu->ready = 0;
    fmu->out_valid = 0;
    if (build_params(fmu, &fmu->params, &fmu->model) != 0)
        return -1;
    omni_reset(&fmu->model, &fmu->state);
    omni_inputs_init(&fmu->model, &fmu->inputs);
    fmu->ready = 1;
    return 0;
}

/* ---- instance life --------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void)
{
    return fmi2TypesPlatform;
}

const char *fmi2GetVersion(void)
{
    return fmi2Version;
}

static void free_instance(instance *fmu)
{
    fmi2CallbackFreeMemory release = fmu->cb.freeMemory;
    release(fmu->vars);
    release(fmu->value);
    release(fmu->derived);
    release(fmu);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    (void)fmuResourceLocation;
    (void)visible;
    if (functions == NULL || functions->allocateMemory == NULL || functions->freeMemory == NULL)
        return NULL;
    instance *fmu = functions->allocateMemory(1, sizeof *fmu);
    if (fmu == NULL)
        return NULL;
    fmu->cb = *functions;
    snprintf(fmu->name, sizeof fmu->name, "%s", instanceName != NULL ? instanceName : "omnisim");
    fmu->logging = loggingOn;
    fmu->count = fmu_variable_count();
    fmu->vars = allocate(fmu, fmu->count, sizeof *fmu->vars);
    fmu->value = allocate(fmu, fmu->count, sizeof *fmu->value);
    fmu->derived = allocate(fmu, fmu->count, 1);
    if (fmu->vars == NULL || fmu->value == NULL || fmu->derived == NULL) {
        fail(fmu, "out of memory");
        free_instance(fmu);
        return NULL;
    }
    fmu_variables(fmu->vars);
    fmu_guid(fmu->vars, fmu->count, fmu->guid);
    if (fmuType != fmi2CoSimulation) {
        fail(fmu, "omnisim is a co-simulation FMU (no model exchange)");
        free_instance(fmu);
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, fmu->guid) != 0) {
        fail(fmu, "GUID %s is not this FMU's %s (a modelDescription.xml of another "
              "build?)", fmuGUID != NULL ? fmuGUID : "(none)", fmu->guid);
        free_instance(fmu);
        return NULL;
    }
    for (size_t k = 0; k < fmu->count; k++) {
        if (fmu->vars[k].kind == FMU_VAR_FRAME)
            fmu->frame_vr = k;
        if (fmu->vars[k].kind == FMU_VAR_INPUT && fmu->vars[k].input == 0)
            fmu->inputs_vr = k;
        if (fmu->vars[k].kind == FMU_VAR_PARAM && fmu->vars[k].param->scope == OMNI_SCOPE_GLOBAL &&
            fmu->vars[k].param->offset == offsetof(omni_params, wheel_count))
            fmu->wheels_vr = k;
    }
    omni_params defaults;
    omni_default_params(&defaults, 3);
    locale_t old = use_c_numbers();
    fmu_table_text(&defaults, fmu->table_start);
    restore_numbers(old);
    start_values(fmu);
    fmu->phase = PHASE_INSTANTIATED;
    return fmu;
}

void fmi2FreeInstance(fmi2Component c)
{
    if (c != NULL)
        free_instance(c);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    (void)nCategories;
    (void)categories;
    instance *fmu = c;
    if (fmu == NULL)
        return fmi2Error;
    fmu->logging = loggingOn;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    (void)toleranceDefined; /* a fixed-step model: the step is sim.dt */
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    instance *fmu = c;
    if (fmu == NULL)
        return fmi2Error;
    if (!in_phase(fmu, "fmi2SetupExperiment", IN(PHASE_INSTANTIATED)))
        return fmi2Error;
    if (!isfinite(startTime))
        return FAIL(fmu, "start time %g is not a finite number", startTime);
    fmu->start_time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    instance *fmu = c;
    if (fmu == NULL)
        return fmi2Error;
    if (!in_phase(fmu, "fmi2EnterInitializationMode", IN(PHASE_INSTANTIATED)))
        return fmi2Error;
    fmu->phase = PHASE_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    instance *fmu = c;
    if (fmu == NULL)
        return fmi2Error;
    if (!in_phase(fmu, "fmi2ExitInitializationMode", IN(PHASE_INITIALIZATION)))
        return fmi2Error;
    if (prepare(fmu) != 0) {
        fmu->phase = PHASE_ERROR;
        return fmi2Error;
    }
    read_back_params(fmu);
    fmu->phase = PHASE_STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    instance *fmu = c;
    if (fmu == NULL)
        return fmi2Error;
    if (!in_phase(fmu, "fmi2Terminate", IN(PHASE_STEP) | IN(PHASE_ERROR)))
        return fmi2Error;
    fmu->phase = PHASE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    instance *fmu = c;
    if (fmu == NULL)
        return fmi2Error;
    start_values(fmu);
    fmu->out_valid = 0;
    fmu->ready = 0;
    fmu->phase = PHASE_INSTANTIATED;
    return fmi2OK;
}

/* ---- get and set ----------------------------------------------------------- */

static const fmu_variable *variable(instance *fmu, fmi2ValueReference vr, int type, const char *function)
{
    if (vr >= fmu->count) {
        fail(fmu, "%s: no variable has value reference %u", function, vr);
        return NULL;
    }
    const fmu_variable *v = &fmu->vars[vr];
    if (v->type != type && !(type == FMU_TYPE_INTEGER && v->type == FMU_TYPE_ENUM)) {
        fail(fmu, "%s: %s is not of that type", function, v->name);
        return NULL;
    }
    return v;
}

static fmi2Status get_value(instance *fmu, fmi2ValueReference vr, int type, const char *function, double *out)
{
    const fmu_variable *v = variable(fmu, vr, type, function);
    if (v == NULL)
        return fmi2Error;
    if (v->kind != FMU_VAR_OUTPUT) {
        *out = fmu->value[vr];
        return fmi2OK;
    }
    if (fmu->phase == PHASE_INSTANTIATED)
        return FAIL(fmu, "%s: the outputs are there from initialization mode on", function);
    /* in initialization mode: the robot as the parameters set so far make it */
    if (fmu->phase == PHASE_INITIALIZATION && !fmu->out_valid && prepare(fmu) != 0)
        return fmi2Error;
    if (!fmu->ready)
        return FAIL(fmu, "%s: no outputs: the initialization failed", function);
    if (sample(fmu) != 0)
        return fmi2Error;
    *out = omni_to_double(*(const omni_real *)(const void *)((const char *)&fmu->out + v->offset));
    if (v->wheel >= fmu->model.n)
        *out = 0.0;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    instance *fmu = arrays_given(c, "fmi2GetReal", nvr, vr, value, SETUP | RUNNING);
    if (fmu == NULL)
        return fmi2Error;
    for (size_t k = 0; k < nvr; k++)
        if (get_value(fmu, vr[k], FMU_TYPE_REAL, "fmi2GetReal", &value[k]) != fmi2OK)
            return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    instance *fmu = arrays_given(c, "fmi2GetInteger", nvr, vr, value, SETUP | RUNNING);
    if (fmu == NULL)
        return fmi2Error;
    for (size_t k = 0; k < nvr; k++) {
        double v;
        if (get_value(fmu, vr[k], FMU_TYPE_INTEGER, "fmi2GetInteger", &v) != fmi2OK)
            return fmi2Error;
        value[k] = (fmi2Integer)v; /* set as an fmi2Integer, or a table value in its range */
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    instance *fmu = arrays_given(c, "fmi2GetBoolean", nvr, vr, value, ALL_PHASES);
    if (fmu == NULL)
        return fmi2Error;
    return nvr == 0 ? fmi2OK : FAIL(fmu, "fmi2GetBoolean: omnisim has no Boolean variable (vr %u)", vr[0]);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    instance *fmu = arrays_given(c, "fmi2GetString", nvr, vr, value, SETUP | RUNNING);
    if (fmu == NULL)
        return fmi2Error;
    for (size_t k = 0; k < nvr; k++) {
        if (variable(fmu, vr[k], FMU_TYPE_STRING, "fmi2GetString") == NULL)
            return fmi2Error;
        value[k] = fmu->table; /* the one String: valid until the next set */
    }
    return fmi2OK;
}

/* Which phases a variable may be set in. */
static unsigned settable(const fmu_variable *v)
{
    if (v->kind == FMU_VAR_OUTPUT)
        return 0;
    if (v->kind == FMU_VAR_INPUT || v->tunable)
        return SETUP | IN(PHASE_STEP);
    return SETUP;
}

/* A tunable parameter set while stepping: the model from the new values, the
 * state as it is (it refactors its W for the new constants); the defaults
 * that follow it (the loads, after sim.gravity) read back anew. Refused, the
 * value and what it was are as before. */
static fmi2Status retune(instance *fmu, size_t vr, double old, unsigned char old_derived)
{
    omni_params p;
    omni_model m;
    if (build_params(fmu, &p, &m) != 0) {
        fmu->value[vr] = old;
        fmu->derived[vr] = old_derived;
        return fmi2Error;
    }
    memcpy(&fmu->params, &p, sizeof p);
    fmu->model = m;
    fmu->out_valid = 0;
    read_back_params(fmu);
    return fmi2OK;
}

static fmi2Status set_value(instance *fmu, fmi2ValueReference vr, int type, const char *function, double value)
{
    const fmu_variable *v = variable(fmu, vr, type, function);
    if (v == NULL)
        return fmi2Error;
    if (!(settable(v) & IN(fmu->phase)))
        return FAIL(fmu, "%s: %s cannot be set in %s", function, v->name, phase_names[fmu->phase]);
    if (!isfinite(value))
        return FAIL(fmu, "%s: %s = %g is not a finite number", function, v->name, value);
    if (v->kind == FMU_VAR_INPUT && !(fabs(value) <= FMU_MAX_INPUT))
        return FAIL(fmu, "%s: %s = %g is out of range (at most %g in magnitude)", function, v->name, value,
                    FMU_MAX_INPUT);
    double old = fmu->value[vr];
    unsigned char old_derived = fmu->derived[vr];
    fmu->value[vr] = value;
    fmu->derived[vr] = 0;
    fmu->out_valid = 0;
    if (fmu->phase == PHASE_STEP && v->kind == FMU_VAR_PARAM)
        return retune(fmu, vr, old, old_derived);
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    instance *fmu = arrays_given(c, "fmi2SetReal", nvr, vr, value, ALL_PHASES);
    if (fmu == NULL)
        return fmi2Error;
    for (size_t k = 0; k < nvr; k++)
        if (set_value(fmu, vr[k], FMU_TYPE_REAL, "fmi2SetReal", value[k]) != fmi2OK)
            return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    instance *fmu = arrays_given(c, "fmi2SetInteger", nvr, vr, value, ALL_PHASES);
    if (fmu == NULL)
        return fmi2Error;
    for (size_t k = 0; k < nvr; k++)
        if (set_value(fmu, vr[k], FMU_TYPE_INTEGER, "fmi2SetInteger", (double)value[k]) != fmi2OK)
            return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    instance *fmu = arrays_given(c, "fmi2SetBoolean", nvr, vr, value, ALL_PHASES);
    if (fmu == NULL)
        return fmi2Error;
    return nvr == 0 ? fmi2OK : FAIL(fmu, "fmi2SetBoolean: omnisim has no Boolean variable (vr %u)", vr[0]);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    instance *fmu = arrays_given(c, "fmi2SetString", nvr, vr, value, ALL_PHASES);
    if (fmu == NULL)
        return fmi2Error;
    for (size_t k = 0; k < nvr; k++) {
        const fmu_variable *v = variable(fmu, vr[k], FMU_TYPE_STRING, "fmi2SetString");
        if (v == NULL)
            return fmi2Error;
        if (!(settable(v) & IN(fmu->phase)))
            return FAIL(fmu, "fmi2SetString: %s cannot be set in %s", v->name, phase_names[fmu->phase]);
        if (value[k] == NULL || strlen(value[k]) >= sizeof fmu->table)
            return FAIL(fmu, "fmi2SetString: %s is missing or longer than %u characters", v->name,
                        (unsigned)sizeof fmu->table - 1);
        snprintf(fmu->table, sizeof fmu->table, "%s", value[k]);
        fmu->out_valid = 0;
    }
    return fmi2OK;
}

/* ---- stepping -------------------------------------------------------------- */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    instance *fmu = c;
    if (fmu == NULL)
        return fmi2Error;
    if (!in_phase(fmu, "fmi2DoStep", IN(PHASE_STEP)))
        return fmi2Error;
    if (!fmu->ready)
        return FAIL(fmu, "fmi2DoStep: no robot (the FMU state set had none)");
    const double dt = omni_to_double(fmu->model.p.dt);
    const double t = now(fmu);
    /* The FMU counts its steps: its time is exact. An importer that adds up its
     * communication steps drifts from it by rounding, a millionth of a step
     * after hours; half a step away is another time. */
    if (!(fabs(currentCommunicationPoint - t) < 0.5 * dt))
        return FAIL(fmu, "fmi2DoStep: the communication point %.17g s is not the FMU's time %.17g s",
                    currentCommunicationPoint, t);
    const double ratio = communicationStepSize / dt;
    const double steps = floor(ratio + 0.5);
    if (!(steps >= 1.0) || !(fabs(ratio - steps) <= 1e-6) || steps > 1e12)
        return FAIL(fmu, "fmi2DoStep: the communication step %.17g s is not a multiple of sim.dt = %g s%s",
                    communicationStepSize, dt, communicationStepSize > 0.0 ? "" : " (it must be > 0)");
    /* outputs read since the last change: their tick is this step's first, done */
    const int ticked = fmu->out_valid;
    if (ticked)
        memcpy(&fmu->state, &fmu->ticked, sizeof fmu->state);
    else
        apply_inputs(fmu);
    fmu->out_valid = 0;
    for (uint64_t k = 0; k < (uint64_t)steps; k++) {
        int rc = k == 0 && ticked ? omni_advance(&fmu->model, &fmu->state, &fmu->inputs)
                                  : omni_step(&fmu->model, &fmu->state, &fmu->inputs);
        if (rc == OMNI_ERR_INPUT)
            return FAIL(fmu, "fmi2DoStep: at t = %.17g s the inputs do not fit the model", now(fmu));
        if (rc != OMNI_OK) {
            fmu->phase = PHASE_ERROR;
            return FAIL(fmu, "fmi2DoStep: the simulation diverged at t = %.17g s (state not finite or absurd; "
                        "%llu substeps rejected for non-finite values). Try a smaller sim.dt or check the "
                        "parameters.", now(fmu), (unsigned long long)fmu->state.nonfinite_substeps);
        }
    }
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    return FAIL((instance *)c, "fmi2CancelStep: fmi2DoStep never runs asynchronously");
}

static fmi2Status no_status(fmi2Component c, const char *function)
{
    return FAIL((instance *)c, "%s: fmi2DoStep never returns fmi2Pending, there is no status to ask", function);
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)s;
    (void)value;
    return no_status(c, "fmi2GetStatus");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    instance *fmu = c;
    if (fmu == NULL)
        return fmi2Error;
    if (value == NULL)
        return FAIL(fmu, "fmi2GetRealStatus: no place for the value given");
    if (s == fmi2LastSuccessfulTime && fmu->phase != PHASE_INSTANTIATED) {
        *value = now(fmu);
        return fmi2OK;
    }
    return no_status(c, "fmi2GetRealStatus");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)s;
    (void)value;
    return no_status(c, "fmi2GetIntegerStatus");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    if (c == NULL)
        return fmi2Error;
    if (value == NULL)
        return FAIL((instance *)c, "fmi2GetBooleanStatus: no place for the value given");
    if (s == fmi2Terminated) {
        *value = fmi2False; /* the robot never ends the simulation itself */
        return fmi2OK;
    }
    return no_status(c, "fmi2GetBooleanStatus");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)s;
    (void)value;
    return no_status(c, "fmi2GetStringStatus");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return FAIL((instance *)c, "fmi2SetRealInputDerivatives: omnisim does not interpolate inputs "
                               "(canInterpolateInputs is false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return FAIL((instance *)c, "fmi2GetRealOutputDerivatives: omnisim gives no output derivatives "
                               "(maxOutputDerivativeOrder is 0)");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    return FAIL((instance *)c, "fmi2GetDirectionalDerivative: not provided (providesDirectionalDerivative is "
                               "false)");
}

/* ---- FMU state --------------------------------------------------------------
 * A snapshot is one block: the head, then the values, then the derived flags.
 * Serialised, it is those bytes as they are (the magic refuses another
 * byte order, the GUID another FMU). */

static size_t snapshot_size(const instance *fmu)
{
    return sizeof(snapshot_head) + fmu->count * sizeof(double) + fmu->count;
}

static void take(const instance *fmu, unsigned char *block)
{
    snapshot_head head;
    memset(&head, 0, sizeof head);
    head.magic = SNAPSHOT_MAGIC;
    head.size = (uint32_t)snapshot_size(fmu);
    memcpy(head.guid, fmu->guid, sizeof head.guid);
    head.phase = fmu->phase;
    head.ready = fmu->ready;
    head.start_time = fmu->start_time;
    memcpy(&head.params, &fmu->params, sizeof head.params);
    memcpy(&head.state, &fmu->state, sizeof head.state);
    memcpy(head.table, fmu->table, sizeof head.table);
    memcpy(block, &head, sizeof head);
    memcpy(block + sizeof head, fmu->value, fmu->count * sizeof(double));
    memcpy(block + sizeof head + fmu->count * sizeof(double), fmu->derived, fmu->count);
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    instance *fmu = c;
    if (fmu == NULL)
        return fmi2Error;
    if (!in_phase(fmu, "fmi2GetFMUstate", SETUP | RUNNING))
        return fmi2Error;
    if (FMUstate == NULL)
        return FAIL(fmu, "fmi2GetFMUstate: no place for the state given");
    unsigned char *block = *FMUstate;
    if (block == NULL) {
        block = allocate(fmu, 1, snapshot_size(fmu));
        if (block == NULL)
            return FAIL(fmu, "fmi2GetFMUstate: out of memory");
    }
    take(fmu, block);
    *FMUstate = block;
    return fmi2OK;
}

/* A value a variable can hold: finite; an Integer's or an enumeration's whole
 * and an fmi2Integer; an input's within FMU_MAX_INPUT. */
static int holdable(const fmu_variable *v, double value)
{
    if (!isfinite(value))
        return 0;
    if (v->type == FMU_TYPE_INTEGER || v->type == FMU_TYPE_ENUM)
        return floor(value) >= value && value >= -2147483648.0 && value <= 2147483647.0;
    return v->kind != FMU_VAR_INPUT || fabs(value) <= FMU_MAX_INPUT;
}

/* A snapshot's bytes checked, as far as they can be: its size, magic, GUID,
 * phase, values, that its parameters make a model and that its robot is one
 * the model's steps accept. 0, or -1 after the message. */
static int check_snapshot(instance *fmu, const unsigned char *block, size_t size, snapshot_head *head,
                          omni_model *m)
{
    if (size != snapshot_size(fmu))
        return fail(fmu, "the FMU state is %zu bytes, not the %zu of this FMU's", size, snapshot_size(fmu));
    memcpy(head, block, sizeof *head);
    if (head->magic != SNAPSHOT_MAGIC || head->size != size || memcmp(head->guid, fmu->guid, sizeof head->guid) != 0)
        return fail(fmu, "the FMU state is not one of this FMU (another build, or another byte order)");
    int ok = head->phase >= PHASE_INSTANTIATED && head->phase <= PHASE_ERROR &&
             memchr(head->table, '\0', sizeof head->table) != NULL && (head->ready == 0 || head->ready == 1);
    for (size_t k = 0; k < fmu->count && ok; k++) {
        double v;
        memcpy(&v, block + sizeof *head + k * sizeof v, sizeof v);
        unsigned char derived = block[sizeof *head + fmu->count * sizeof v + k];
        ok = holdable(&fmu->vars[k], v) && derived <= 1;
    }
    if (!ok)
        return fail(fmu, "the FMU state is damaged (a phase, value or flag that none can have)");
    if (head->ready) {
        omni_error err = {0};
        if (omni_model_init(m, &head->params, &err) != OMNI_OK)
            return fail(fmu, "the FMU state's parameters are not valid: %s.%s %s", err.section, err.key,
                        err.message);
        if (omni_state_check(m, &head->state) != OMNI_OK)
            return fail(fmu, "the FMU state's robot is not one a step could reach (a number not finite or "
                        "absurd)");
    }
    return 0;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    instance *fmu = c;
    if (fmu == NULL)
        return fmi2Error;
    if (!in_phase(fmu, "fmi2SetFMUstate", SETUP | RUNNING))
        return fmi2Error;
    if (FMUstate == NULL)
        return FAIL(fmu, "fmi2SetFMUstate: no FMU state given");
    const unsigned char *block = FMUstate;
    snapshot_head head;
    omni_model m;
    if (check_snapshot(fmu, block, snapshot_size(fmu), &head, &m) != 0)
        return fmi2Error;
    fmu->phase = head.phase;
    fmu->ready = head.ready;
    fmu->start_time = head.start_time;
    memcpy(&fmu->params, &head.params, sizeof fmu->params);
    if (fmu->ready)
        fmu->model = m;
    memcpy(&fmu->state, &head.state, sizeof fmu->state);
    memcpy(fmu->table, head.table, sizeof fmu->table);
    memcpy(fmu->value, block + sizeof head, fmu->count * sizeof(double));
    memcpy(fmu->derived, block + sizeof head + fmu->count * sizeof(double), fmu->count);
    fmu->out_valid = 0;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    instance *fmu = c;
    if (fmu == NULL)
        return fmi2Error;
    if (FMUstate != NULL && *FMUstate != NULL) {
        fmu->cb.freeMemory(*FMUstate);
        *FMUstate = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    (void)FMUstate;
    instance *fmu = c;
    if (fmu == NULL)
        return fmi2Error;
    if (size == NULL)
        return FAIL(fmu, "fmi2SerializedFMUstateSize: no place for the size given");
    *size = snapshot_size(fmu);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size)
{
    instance *fmu = c;
    if (fmu == NULL)
        return fmi2Error;
    if (FMUstate == NULL || serializedState == NULL || size < snapshot_size(fmu))
        return FAIL(fmu, "fmi2SerializeFMUstate: %s",
                    FMUstate == NULL ? "no FMU state given" : serializedState == NULL ? "no buffer given" :
                                                                                        "the buffer is too small");
    memcpy(serializedState, FMUstate, snapshot_size(fmu));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    instance *fmu = c;
    if (fmu == NULL)
        return fmi2Error;
    if (serializedState == NULL || FMUstate == NULL)
        return FAIL(fmu, "fmi2DeSerializeFMUstate: no bytes or no place for the state given");
    *FMUstate = NULL;
    snapshot_head head;
    omni_model m;
    if (check_snapshot(fmu, (const unsigned char *)serializedState, size, &head, &m) != 0)
        return fmi2Error;
    unsigned char *block = allocate(fmu, 1, size);
    if (block == NULL)
        return FAIL(fmu, "fmi2DeSerializeFMUstate: out of memory");
    memcpy(block, serializedState, size);
    *FMUstate = block;
    return fmi2OK;
}

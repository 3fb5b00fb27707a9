/* SPDX-License-Identifier: MIT */
/*
 * The FMU's binary as an importer sees it: loaded with dlopen from the
 * unpacked FMU (OMNISIM_FMU, the Makefile's FMU_DIR), its value references read
 * from its modelDescription.xml, stepped against the library run in-process on
 * the same scenario. In the sanitizer builds the .so is built with ASan and
 * UBSan too, so that this host runs the FMU's own code under them. Tagged fmu:
 * the double builds only (FMI's Real is a double). FMPy drives the same FMU in
 * fmu_python (tests/python/fmu_check.py).
 */
#include <dlfcn.h>
#include <locale.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../fmu/fmi2/fmi2Functions.h"
#include "scenario/scenario.h"
#include "suites.h"
#include "test_util.h"

/* ---- the importer's side: callbacks that count, a log that keeps ---------- */

typedef struct {
    long live;         /* blocks allocated and not yet freed */
    long allocations;
    char log[8192];    /* every message, one a line */
} host_env;

static host_env env;

static void *count_alloc(size_t n, size_t size)
{
    void *p = calloc(n, size);
    if (p != NULL) {
        env.live++;
        env.allocations++;
    }
    return p;
}

static void count_free(void *p)
{
    if (p != NULL)
        env.live--;
    free(p);
}

static void keep_log(fmi2ComponentEnvironment e, fmi2String instance, fmi2Status status, fmi2String category,
                     fmi2String message, ...)
{
    (void)e;
    (void)instance;
    (void)status;
    (void)category;
    char text[1024];
    va_list ap;
    va_start(ap, message);
    vsnprintf(text, sizeof text, message, ap);
    va_end(ap);
    size_t used = strlen(env.log);
    snprintf(env.log + used, sizeof env.log - used, "%s\n", text);
}

static const fmi2CallbackFunctions callbacks = {keep_log, count_alloc, count_free, NULL, NULL};

/* ---- the FMU's functions, from dlopen ---------------------------------------- */

typedef struct {
    void *so;
    char guid[64];
    char *description; /* modelDescription.xml */
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter_init;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2TerminateTYPE *terminate;
    fmi2ResetTYPE *reset;
    fmi2GetRealTYPE *get_real;
    fmi2SetRealTYPE *set_real;
    fmi2SetIntegerTYPE *set_integer;
    fmi2GetStringTYPE *get_string;
    fmi2DoStepTYPE *do_step;
    fmi2GetFMUstateTYPE *get_state;
    fmi2SetFMUstateTYPE *set_state;
    fmi2FreeFMUstateTYPE *free_state;
    fmi2SerializedFMUstateSizeTYPE *state_size;
    fmi2SerializeFMUstateTYPE *serialize;
    fmi2DeSerializeFMUstateTYPE *deserialize;
} fmu_api;

static fmu_api api;
static char fmu_dir[4096];

static void *symbol(const char *name)
{
    void *f = dlsym(api.so, name);
    ck_assert_msg(f != NULL, "the FMU exports no %s", name);
    return f;
}

static void load_fmu(void)
{
    const char *dir = getenv("OMNISIM_FMU");
    ck_assert_msg(dir != NULL && dir[0] != '\0', "OMNISIM_FMU (the unpacked FMU, make fmu) is not set");
    snprintf(fmu_dir, sizeof fmu_dir, "%s", dir);
    char path[4200];
    snprintf(path, sizeof path, "%s/binaries/linux64/omnisim.so", dir);
    api.so = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    ck_assert_msg(api.so != NULL, "dlopen %s: %s", path, dlerror());
    api.description = read_file_in(dir, "modelDescription.xml");
    ck_assert_msg(api.description != NULL, "no modelDescription.xml in %s", dir);
    const char *g = strstr(api.description, "guid=\"");
    ck_assert(g != NULL);
    g += 6;
    size_t len = strcspn(g, "\"");
    ck_assert(len < sizeof api.guid);
    memcpy(api.guid, g, len);
    api.guid[len] = '\0';
    *(void **)&api.instantiate = symbol("fmi2Instantiate");
    *(void **)&api.free_instance = symbol("fmi2FreeInstance");
    *(void **)&api.setup = symbol("fmi2SetupExperiment");
    *(void **)&api.enter_init = symbol("fmi2EnterInitializationMode");
    *(void **)&api.exit_init = symbol("fmi2ExitInitializationMode");
    *(void **)&api.terminate = symbol("fmi2Terminate");
    *(void **)&api.reset = symbol("fmi2Reset");
    *(void **)&api.get_real = symbol("fmi2GetReal");
    *(void **)&api.set_real = symbol("fmi2SetReal");
    *(void **)&api.set_integer = symbol("fmi2SetInteger");
    *(void **)&api.get_string = symbol("fmi2GetString");
    *(void **)&api.do_step = symbol("fmi2DoStep");
    *(void **)&api.get_state = symbol("fmi2GetFMUstate");
    *(void **)&api.set_state = symbol("fmi2SetFMUstate");
    *(void **)&api.free_state = symbol("fmi2FreeFMUstate");
    *(void **)&api.state_size = symbol("fmi2SerializedFMUstateSize");
    *(void **)&api.serialize = symbol("fmi2SerializeFMUstate");
    *(void **)&api.deserialize = symbol("fmi2DeSerializeFMUstate");
    memset(&env, 0, sizeof env);
}

static void unload_fmu(void)
{
    free(api.description);
    if (api.so != NULL)
        dlclose(api.so);
    memset(&api, 0, sizeof api);
}

/* The value reference of a variable, from modelDescription.xml. */
static fmi2ValueReference vr_of(const char *name)
{
    char key[96];
    snprintf(key, sizeof key, "name=\"%s\" valueReference=\"", name);
    const char *at = strstr(api.description, key);
    ck_assert_msg(at != NULL, "modelDescription.xml has no variable %s", name);
    return (fmi2ValueReference)strtoul(at + strlen(key), NULL, 10);
}

static void set_real(fmi2Component c, const char *name, double value)
{
    fmi2ValueReference vr = vr_of(name);
    ck_assert_msg(api.set_real(c, &vr, 1, &value) == fmi2OK, "setting %s = %g: " MSG_TEXT, name, value, env.log);
}

static double get_real(fmi2Component c, const char *name)
{
    fmi2ValueReference vr = vr_of(name);
    double v = NAN;
    ck_assert_msg(api.get_real(c, &vr, 1, &v) == fmi2OK, "getting %s: " MSG_TEXT, name, env.log);
    return v;
}

static fmi2Component instantiate(const char *name)
{
    fmi2Component c = api.instantiate(name, fmi2CoSimulation, api.guid, "", &callbacks, fmi2False, fmi2False);
    ck_assert_msg(c != NULL, "fmi2Instantiate failed: " MSG_TEXT, env.log);
    return c;
}

/* The paper scenario's normal loads (its only parameters off the defaults), and a start. */
static fmi2Component start_paper(const char *name, double mass)
{
    fmi2Component c = instantiate(name);
    ck_assert(api.setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) == fmi2OK);
    const double normal[3] = {60.43, 50.63, 55.53};
    for (int i = 0; i < 3; i++) {
        char key[32];
        snprintf(key, sizeof key, "wheel.%d.normal", i + 1);
        set_real(c, key, normal[i]);
    }
    set_real(c, "robot.mass", mass);
    ck_assert(api.enter_init(c) == fmi2OK);
    set_real(c, "setpoint.vx", 2.0);
    ck_assert_msg(api.exit_init(c) == fmi2OK, MSG_TEXT, env.log);
    return c;
}

/* The outputs compared: the CSV's columns of three wheels. */
static const char *const outputs[] = {"x", "y", "heading", "vx", "vy", "omega", "w1", "w1_set", "slip1",
                                      "force1", "normal1", "current1", "voltage1", "w2", "w2_set", "current2",
                                      "w3", "w3_set", "voltage3"};
#define OUTPUTS (sizeof outputs / sizeof outputs[0])

static void read_outputs(fmi2Component c, double *out)
{
    static fmi2ValueReference vr[OUTPUTS];
    for (size_t k = 0; k < OUTPUTS; k++)
        vr[k] = vr_of(outputs[k]);
    ck_assert_msg(api.get_real(c, vr, OUTPUTS, out) == fmi2OK, MSG_TEXT, env.log);
}

/* The same columns of a library sample. */
static void sample_outputs(const omni_outputs *o, double *out)
{
    const omni_real v[OUTPUTS] = {o->pose[0],    o->pose[1],    o->pose[2],      o->vel[0],     o->vel[1],
                                  o->vel[2],     o->wheel[0],   o->wheel_set[0], o->slip[0],    o->force[0],
                                  o->normal[0],  o->current[0], o->voltage[0],   o->wheel[1],   o->wheel_set[1],
                                  o->current[1], o->wheel[2],   o->wheel_set[2], o->voltage[2]};
    for (size_t k = 0; k < OUTPUTS; k++)
        out[k] = omni_to_double(v[k]);
}

static void step(fmi2Component c, int k)
{
    ck_assert_msg(api.do_step(c, k * 0.001, 0.001, fmi2True) == fmi2OK, "step %d: " MSG_TEXT, k, env.log);
}

/* paper_fig5 through the .so against the library run in-process: every sample
 * the same double. */
START_TEST(fmu_runs_the_paper_scenario_as_the_library_does)
{
    load_fmu();
    scenario *sc = malloc(sizeof *sc);
    char path[4200], err[1024];
    snprintf(path, sizeof path, "%s/scenarios/paper_fig5.ini", source_root());
    ck_assert_msg(scenario_load(sc, path, NULL, 0, err, sizeof err) == 0, "%s", err);
    omni_model *m = malloc(sizeof *m);
    ck_assert(omni_model_init(m, &sc->params, NULL) == OMNI_OK);
    scenario_run run;
    scenario_run_start(&run, sc, m);

    fmi2Component c = start_paper("paper", 17.0);
    double want[OUTPUTS], got[OUTPUTS];
    long samples = 0;
    for (int k = 0;; k++) {
        omni_outputs o;
        ck_assert_int_eq(scenario_run_sample(&run, &o), OMNI_OK);
        sample_outputs(&o, want);
        read_outputs(c, got);
        for (size_t j = 0; j < OUTPUTS; j++)
            ck_assert_msg(memcmp(&want[j], &got[j], sizeof got[j]) == 0, "t = %.3f s, %s: FMU %.17g, library %.17g",
                          run.t, outputs[j], got[j], want[j]);
        samples++;
        if (run.last)
            break;
        step(c, k);
    }
    ck_assert_int_eq(samples, 3001);
    ck_assert(api.terminate(c) == fmi2OK);
    api.free_instance(c);
    ck_assert_msg(env.live == 0, "%ld blocks of the FMU's left after fmi2FreeInstance", env.live);
    ck_assert_msg(env.allocations > 0, "the FMU allocated nothing through the callbacks");
    free(m);
    free(sc);
    unload_fmu();
}
END_TEST

/* All memory through the callbacks: the binary calls no allocator of its own. */
START_TEST(fmu_allocates_only_through_the_callbacks)
{
    char cmd[8600];
    snprintf(cmd, sizeof cmd,
             "nm -D --undefined-only '%s/binaries/linux64/omnisim.so' | "
             "grep -wE 'malloc|calloc|realloc|free|aligned_alloc|posix_memalign|strdup|fopen|printf|fprintf' && exit 1; "
             "exit 0",
             getenv("OMNISIM_FMU") != NULL ? getenv("OMNISIM_FMU") : ".");
    ck_assert_msg(run_shell(cmd) == 0, "the FMU's binary calls an allocator or stdio of its own (listed above)");
}
END_TEST

/* Get, set and serialise the state; hostile bytes are refused, not run. */
START_TEST(fmu_state_round_trips_and_refuses_damaged_bytes)
{
    load_fmu();
    fmi2Component c = start_paper("state", 17.0);
    int k = 0;
    for (; k < 1000; k++)
        step(c, k);
    fmi2FMUstate state = NULL;
    ck_assert(api.get_state(c, &state) == fmi2OK);
    double first[OUTPUTS], again[OUTPUTS], through_bytes[OUTPUTS];
    for (int j = k; j < 2000; j++)
        step(c, j);
    read_outputs(c, first);
    ck_assert(api.set_state(c, state) == fmi2OK);
    for (int j = k; j < 2000; j++)
        step(c, j);
    read_outputs(c, again);
    ck_assert_msg(memcmp(first, again, sizeof first) == 0, "set back at 1 s, the run to 2 s differs");

    size_t size = 0;
    ck_assert(api.state_size(c, state, &size) == fmi2OK);
    ck_assert(size > sizeof(omni_state));
    fmi2Byte *bytes = malloc(size);
    ck_assert(api.serialize(c, state, bytes, size) == fmi2OK);
    ck_assert(api.free_state(c, &state) == fmi2OK && state == NULL);
    fmi2Component other = start_paper("other", 17.0);
    fmi2FMUstate restored = NULL;
    ck_assert_msg(api.deserialize(other, bytes, size, &restored) == fmi2OK, MSG_TEXT, env.log);
    ck_assert(api.set_state(other, restored) == fmi2OK);
    for (int j = k; j < 2000; j++)
        step(other, j);
    read_outputs(other, through_bytes);
    ck_assert_msg(memcmp(first, through_bytes, sizeof first) == 0, "through bytes, the run to 2 s differs");
    api.free_state(other, &restored);

    /* damaged: short, long, another magic, another GUID, garbage values, a
     * snapshot of random bytes: refused with a message, nothing run */
    fmi2Byte *bad = malloc(size + 8);
    const size_t guid_at = 8; /* after the magic and the size */
    for (int kind = 0; kind < 6; kind++) {
        memcpy(bad, bytes, size);
        size_t bad_size = size;
        uint64_t seed = 0x5eed0000u + (uint64_t)kind;
        switch (kind) {
        case 0: bad_size = size - 1; break;
        case 1: bad_size = size + 8; break;
        case 2: bad[0] ^= 0x20; break;
        case 3: bad[guid_at + 3] ^= 0x01; break;
        case 4: memset(bad + size - 64, 0xff, 64); break; /* flags, and values as NaN */
        default:
            for (size_t j = 0; j < size; j++)
                bad[j] = (fmi2Byte)(xorshift64(&seed) & 0xffu);
        }
        env.log[0] = '\0';
        fmi2FMUstate s = NULL;
        fmi2Status rc = api.deserialize(other, bad, bad_size, &s);
        if (rc == fmi2OK) { /* the flags' bytes are not checked: then it must still run */
            ck_assert_int_eq(kind, 4);
            ck_assert(api.set_state(other, s) == fmi2OK);
            api.free_state(other, &s);
            continue;
        }
        ck_assert_msg(s == NULL, "a refused state was handed out");
        ck_assert_msg(strstr(env.log, "FMU state") != NULL, "damage %d refused without a word: " MSG_TEXT, kind,
                      env.log);
    }
    free(bad);
    free(bytes);
    api.free_instance(c);
    api.free_instance(other);
    ck_assert_msg(env.live == 0, "%ld blocks left after freeing every instance and state", env.live);
    unload_fmu();
}
END_TEST

/* Two instances of other parameters, stepped in turns: each its own run. */
START_TEST(fmu_instances_are_independent)
{
    load_fmu();
    double alone[2][OUTPUTS], turns[2][OUTPUTS];
    const double mass[2] = {17.0, 25.0};
    for (int r = 0; r < 2; r++) {
        fmi2Component c = start_paper("alone", mass[r]);
        for (int k = 0; k < 1000; k++)
            step(c, k);
        read_outputs(c, alone[r]);
        api.free_instance(c);
    }
    ck_assert_msg(memcmp(alone[0], alone[1], sizeof alone[0]) != 0, "the two masses gave the same run");
    fmi2Component c[2] = {start_paper("a", mass[0]), start_paper("b", mass[1])};
    for (int k = 0; k < 1000; k++)
        for (int r = 0; r < 2; r++)
            step(c[r], k);
    for (int r = 0; r < 2; r++) {
        read_outputs(c[r], turns[r]);
        ck_assert_msg(memcmp(alone[r], turns[r], sizeof alone[r]) == 0, "instance %d in turns differs from alone", r);
        api.free_instance(c[r]);
    }
    ck_assert_int_eq(env.live, 0);
    unload_fmu();
}
END_TEST

/* A tunable parameter set while stepping: the library's model made anew from
 * it at that time, the state as it was. */
START_TEST(fmu_tunable_parameter_takes_effect_at_the_next_step)
{
    load_fmu();
    omni_params p;
    omni_default_params(&p, 3);
    p.wheel[0].normal = omni_from_double(60.43);
    p.wheel[1].normal = omni_from_double(50.63);
    p.wheel[2].normal = omni_from_double(55.53);
    omni_model m;
    omni_state s;
    omni_inputs in;
    ck_assert(omni_model_init(&m, &p, NULL) == OMNI_OK);
    omni_reset(&m, &s);
    omni_inputs_init(&m, &in);
    in.setpoint[0] = omni_from_double(2.0);
    fmi2Component c = start_paper("tune", 17.0);
    for (int k = 0; k < 2000; k++) {
        if (k == 500) {
            for (int i = 0; i < 3; i++) {
                char key[32];
                snprintf(key, sizeof key, "wheel.%d.mu_max", i + 1);
                set_real(c, key, 0.12);
                p.wheel[i].mu_max = omni_from_double(0.12);
            }
            set_real(c, "controller.kp", 0.3);
            p.kp = omni_from_double(0.3);
            ck_assert(omni_model_init(&m, &p, NULL) == OMNI_OK);
        }
        ck_assert_int_eq(omni_step(&m, &s, &in), OMNI_OK);
        step(c, k);
    }
    ck_assert_msg(get_real(c, "vx") == omni_to_double(s.vel[0]) && get_real(c, "x") == omni_to_double(s.pose[0]) &&
                      get_real(c, "w2") == omni_to_double(s.wheel[1]),
                  "retuned at 0.5 s: FMU vx %.17g, library %.17g", get_real(c, "vx"), omni_to_double(s.vel[0]));
    /* a fixed parameter is not for step mode */
    env.log[0] = '\0';
    fmi2ValueReference vr = vr_of("robot.mass");
    double mass = 20.0;
    ck_assert(api.set_real(c, &vr, 1, &mass) == fmi2Error);
    ck_assert_msg(strstr(env.log, "robot.mass cannot be set in step mode") != NULL, MSG_TEXT, env.log);
    /* nor a tunable one out of its range: refused, the old value kept */
    vr = vr_of("wheel.1.mu_max");
    double mu = -1.0;
    ck_assert(api.set_real(c, &vr, 1, &mu) == fmi2Error);
    ck_assert_msg(strstr(env.log, "wheel.1.mu_max = -1") != NULL, MSG_TEXT, env.log);
    ck_assert(get_real(c, "wheel.1.mu_max") == 0.12);
    step(c, 2000);
    api.free_instance(c);
    unload_fmu();
}
END_TEST

/* What an importer may get wrong, and a run that diverges: fmi2Error (or NULL)
 * and a message, never a crash. */
START_TEST(fmu_refuses_wrong_calls_with_a_message)
{
    load_fmu();
    ck_assert(api.instantiate("x", fmi2CoSimulation, "{not-this-one}", "", &callbacks, 0, 0) == NULL);
    ck_assert_msg(strstr(env.log, "GUID") != NULL, MSG_TEXT, env.log);
    ck_assert(api.instantiate("x", fmi2ModelExchange, api.guid, "", &callbacks, 0, 0) == NULL);
    ck_assert_msg(strstr(env.log, "co-simulation") != NULL, MSG_TEXT, env.log);
    ck_assert_int_eq(env.live, 0);

    /* no instance at all */
    ck_assert(api.do_step(NULL, 0.0, 0.001, fmi2True) == fmi2Error);
    ck_assert(api.exit_init(NULL) == fmi2Error);
    api.free_instance(NULL);

    fmi2Component c = instantiate("wrong");
    env.log[0] = '\0';
    ck_assert(api.do_step(c, 0.0, 0.001, fmi2True) == fmi2Error);
    ck_assert_msg(strstr(env.log, "fmi2DoStep is not allowed in instantiated") != NULL, MSG_TEXT, env.log);
    fmi2ValueReference vr = 100000;
    double v = 1.0;
    ck_assert(api.set_real(c, &vr, 1, &v) == fmi2Error);
    vr = vr_of("robot.wheels");
    ck_assert(api.set_real(c, &vr, 1, &v) == fmi2Error); /* an Integer */
    ck_assert_msg(strstr(env.log, "robot.wheels is not of that type") != NULL, MSG_TEXT, env.log);
    vr = vr_of("vx");
    ck_assert(api.set_real(c, &vr, 1, &v) == fmi2Error); /* an output */
    vr = vr_of("setpoint.vx");
    v = NAN;
    ck_assert(api.set_real(c, &vr, 1, &v) == fmi2Error);
    v = 1e300;
    ck_assert(api.set_real(c, &vr, 1, &v) == fmi2Error);
    ck_assert_msg(strstr(env.log, "out of range") != NULL, MSG_TEXT, env.log);

    /* the friction table as text, refused item by item */
    vr = vr_of("friction.table");
    fmi2SetStringTYPE *set_string;
    *(void **)&set_string = symbol("fmi2SetString");
    fmi2String table = "0:0, 0.05:x";
    ck_assert(set_string(c, &vr, 1, &table) == fmi2OK);
    fmi2ValueReference model = vr_of("friction.model");
    fmi2Integer item = 3; /* table */
    ck_assert(api.set_integer(c, &model, 1, &item) == fmi2OK);
    ck_assert(api.enter_init(c) == fmi2OK);
    env.log[0] = '\0';
    ck_assert(api.exit_init(c) == fmi2Error);
    ck_assert_msg(strstr(env.log, "friction.table = '0:0, 0.05:x': item 2 is not two numbers") != NULL, MSG_TEXT,
                  env.log);
    ck_assert(api.reset(c) == fmi2OK);

    /* a bad parameter: the library's message */
    set_real(c, "robot.mass", -5.0);
    ck_assert(api.enter_init(c) == fmi2OK);
    env.log[0] = '\0';
    ck_assert(api.exit_init(c) == fmi2Error);
    ck_assert_msg(strstr(env.log, "robot.mass = -5: must be > 0") != NULL, MSG_TEXT, env.log);
    ck_assert(api.reset(c) == fmi2OK);

    /* a run driven apart: fmi2Error, then no more steps until a reset */
    ck_assert(api.enter_init(c) == fmi2OK);
    ck_assert(api.exit_init(c) == fmi2OK);
    set_real(c, "external.fx", 1e6);
    set_real(c, "external.tau", 1e6);
    fmi2Status rc = fmi2OK;
    int k = 0;
    for (; k < 1000 && rc == fmi2OK; k++)
        rc = api.do_step(c, k * 0.001, 0.001, fmi2True);
    ck_assert_msg(rc == fmi2Error && strstr(env.log, "diverged") != NULL, "1e6 N for %d steps: " MSG_TEXT, k,
                  env.log);
    ck_assert(api.do_step(c, k * 0.001, 0.001, fmi2True) == fmi2Error);
    ck_assert(api.reset(c) == fmi2OK);
    ck_assert(api.enter_init(c) == fmi2OK);
    ck_assert(api.exit_init(c) == fmi2OK);
    step(c, 0);

    /* a communication point that is not the FMU's time (a rounding away is), a step not of sim.dt */
    ck_assert(api.do_step(c, 0.5, 0.001, fmi2True) == fmi2Error);
    ck_assert(api.do_step(c, 0.001 + 0.0006, 0.001, fmi2True) == fmi2Error);
    ck_assert(api.do_step(c, 0.001, 0.0, fmi2True) == fmi2Error);
    ck_assert_msg(strstr(env.log, "(it must be > 0)") != NULL, MSG_TEXT, env.log);
    ck_assert(api.do_step(c, 0.001 + 3e-7, 0.001, fmi2True) == fmi2OK);
    ck_assert(api.do_step(c, 0.002 - 3e-7, 0.001, fmi2True) == fmi2OK);
    ck_assert(api.get_real(c, NULL, 1, NULL) == fmi2Error);
    ck_assert(api.set_real(c, NULL, 2, NULL) == fmi2Error);
    ck_assert(api.get_state(c, NULL) == fmi2Error);
    ck_assert(api.state_size(c, NULL, NULL) == fmi2Error);
    fmi2FMUstate none = NULL;
    ck_assert(api.deserialize(c, NULL, 10, &none) == fmi2Error && none == NULL);
    ck_assert(api.do_step(c, 0.003, 0.0005, fmi2True) == fmi2Error);
    ck_assert_msg(strstr(env.log, "not a multiple of sim.dt") != NULL, MSG_TEXT, env.log);
    ck_assert(api.do_step(c, 0.003, 0.01, fmi2True) == fmi2OK);
    ck_assert(fabs(get_real(c, "vx")) < 1e-6); /* no set-point: at rest still */
    api.free_instance(c);
    ck_assert_int_eq(env.live, 0);
    unload_fmu();
}
END_TEST

/* Every start value written back, as importers that apply a whole parameter
 * dialog do, is as good as none: the defaults derived from other parameters
 * (the layout, the loads) still follow them. And a section's value reaches
 * every wheel whose own holds its start value. */
START_TEST(fmu_start_values_written_back_keep_the_derived_defaults)
{
    load_fmu();
    fmi2Component c = instantiate("dialog");
    fmi2GetIntegerTYPE *get_integer;
    *(void **)&get_integer = symbol("fmi2GetInteger");
    /* read every parameter, write it back */
    for (fmi2ValueReference vr = 0;; vr++) {
        char key[64];
        snprintf(key, sizeof key, "valueReference=\"%u\"", vr);
        const char *at = strstr(api.description, key);
        if (at == NULL)
            break;
        const char *end = strstr(at, "</ScalarVariable>");
        if (strstr(at, "causality=\"parameter\"") == NULL || strstr(at, "causality=\"parameter\"") > end)
            continue;
        const char *type = strstr(at, ">\n      <") + 9;
        if (strncmp(type, "Real", 4) == 0) {
            double v;
            ck_assert(api.get_real(c, &vr, 1, &v) == fmi2OK && api.set_real(c, &vr, 1, &v) == fmi2OK);
        } else if (strncmp(type, "String", 6) != 0) {
            fmi2Integer v;
            ck_assert(get_integer(c, &vr, 1, &v) == fmi2OK && api.set_integer(c, &vr, 1, &v) == fmi2OK);
        }
    }
    fmi2ValueReference wheels = vr_of("robot.wheels");
    fmi2Integer four = 4;
    ck_assert(api.set_integer(c, &wheels, 1, &four) == fmi2OK);
    set_real(c, "robot.mass", 30.0);
    set_real(c, "friction.mu_max", 0.3);
    set_real(c, "wheel.2.mu_max", 0.2);
    ck_assert(api.enter_init(c) == fmi2OK);
    ck_assert_msg(api.exit_init(c) == fmi2OK, MSG_TEXT, env.log);
    omni_params p;
    omni_default_params(&p, 4);
    for (int i = 0; i < 4; i++) {
        char key[40];
        snprintf(key, sizeof key, "wheel.%d.angle_deg", i + 1);
        ck_assert_msg(fabs(get_real(c, key) - omni_to_double(p.wheel[i].angle) * 180.0 / 3.14159265358979323846) < 1e-9,
                      "%s = %g, not the four-wheel layout's", key, get_real(c, key));
        snprintf(key, sizeof key, "wheel.%d.normal", i + 1);
        ck_assert_msg(fabs(get_real(c, key) - 30.0 * 9.81 / 4.0) < 1e-9, "%s = %g, not a quarter of 30 kg", key,
                      get_real(c, key));
        snprintf(key, sizeof key, "wheel.%d.mu_max", i + 1);
        ck_assert_msg(fabs(get_real(c, key) - (i == 1 ? 0.2 : 0.3)) < 1e-12, "%s = %g", key, get_real(c, key));
    }
    /* the loads follow sim.gravity when it is retuned; a refused value leaves all as it was */
    set_real(c, "sim.gravity", 5.0);
    ck_assert(fabs(get_real(c, "wheel.1.normal") - 30.0 * 5.0 / 4.0) < 1e-9);
    fmi2ValueReference normal = vr_of("wheel.1.normal");
    double bad = -1.0;
    ck_assert(api.set_real(c, &normal, 1, &bad) == fmi2Error);
    set_real(c, "sim.gravity", 9.81);
    ck_assert_msg(fabs(get_real(c, "wheel.1.normal") - 30.0 * 9.81 / 4.0) < 1e-9, "wheel.1.normal = %g after a "
                  "refused value and a retune", get_real(c, "wheel.1.normal"));
    api.free_instance(c);
    unload_fmu();
}
END_TEST

/* A host in a locale with a decimal comma: the GUID, the table's text and
 * the numbers in it are C's notation still. */
START_TEST(fmu_works_under_a_comma_locale)
{
    char tmp[] = "/tmp/omnisim-fmu-locale-XXXXXX";
    make_temp_dir(tmp);
    char cmd[600];
    snprintf(cmd, sizeof cmd, "localedef -i de_DE -f UTF-8 '%s/de_DE.UTF-8' 2>/dev/null", tmp);
    ck_assert_msg(run_shell(cmd) <= 1, "localedef could not build de_DE.UTF-8 (package locales is needed)");
    setenv("LOCPATH", tmp, 1);
    ck_assert_msg(setlocale(LC_ALL, "de_DE.UTF-8") != NULL, "the locale de_DE.UTF-8 in %s does not load", tmp);
    char probe[16];
    snprintf(probe, sizeof probe, "%.1f", 0.5);
    ck_assert_msg(strcmp(probe, "0,5") == 0, "the locale does not use a comma (%s)", probe);
    load_fmu();
    fmi2Component c = instantiate("komma");
    fmi2GetStringTYPE *get_string = api.get_string;
    fmi2ValueReference table = vr_of("friction.table");
    fmi2String text = NULL;
    ck_assert(get_string(c, &table, 1, &text) == fmi2OK);
    ck_assert_msg(strcmp(text, "0:0, 0.02:0.2, 0.1:0.25") == 0, "friction.table starts as '%s'", text);
    fmi2SetStringTYPE *set_string;
    *(void **)&set_string = symbol("fmi2SetString");
    fmi2String mine = "0:0, 0.05:0.6, 1:0.5";
    ck_assert(set_string(c, &table, 1, &mine) == fmi2OK);
    fmi2ValueReference model = vr_of("friction.model");
    fmi2Integer item = 3;
    ck_assert(api.set_integer(c, &model, 1, &item) == fmi2OK);
    ck_assert(api.enter_init(c) == fmi2OK);
    ck_assert_msg(api.exit_init(c) == fmi2OK, MSG_TEXT, env.log);
    ck_assert_msg(fabs(get_real(c, "wheel.1.mu_max") - 0.6) < 1e-12, "the table's peak %g", get_real(c, "wheel.1.mu_max"));
    step(c, 0);
    api.free_instance(c);
    unload_fmu();
    setlocale(LC_ALL, "C");
    unsetenv("LOCPATH");
    remove_temp_dir(tmp);
}
END_TEST

/* FMPy, from PyPI in the test venv, drives the packed FMU: tests/python/fmu_check.py. */
START_TEST(fmu_through_fmpy)
{
    const char *dir = getenv("OMNISIM_FMU");
    ck_assert_msg(dir != NULL, "OMNISIM_FMU is not set");
    char tmp[] = "/tmp/omnisim-fmpy-XXXXXX";
    make_temp_dir(tmp);
    char args[8400];
    snprintf(args, sizeof args, "'%s' '%s' '%s/../omnisim.fmu' '%s'", source_root(), cli_path(), dir, tmp);
    const int code = run_venv_python("fmu_check.py", args, 600);
    remove_temp_dir(tmp);
    expect_script_passed(code, "FMPy against omnisim.fmu (a failure prints the first difference above)");
}
END_TEST

Suite *suite_fmu(void)
{
    Suite *s = suite_create("fmu");
    TCase *tc = tcase_create("host");
    tcase_set_tags(tc, "fmu");
    tcase_add_test(tc, fmu_runs_the_paper_scenario_as_the_library_does);
    tcase_add_test(tc, fmu_allocates_only_through_the_callbacks);
    tcase_add_test(tc, fmu_state_round_trips_and_refuses_damaged_bytes);
    tcase_add_test(tc, fmu_instances_are_independent);
    tcase_add_test(tc, fmu_tunable_parameter_takes_effect_at_the_next_step);
    tcase_add_test(tc, fmu_refuses_wrong_calls_with_a_message);
    tcase_add_test(tc, fmu_start_values_written_back_keep_the_derived_defaults);
    tcase_add_test(tc, fmu_works_under_a_comma_locale);
    tcase_set_timeout(tc, 120);
    suite_add_tcase(s, tc);

    TCase *py = tcase_create("fmpy");
    tcase_set_tags(py, "fmpy");
    tcase_add_test(py, fmu_through_fmpy);
    tcase_set_timeout(py, 900);
    suite_add_tcase(s, py);
    return s;
}

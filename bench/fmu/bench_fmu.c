/* SPDX-License-Identifier: MIT */
/*
 * `make bench`: what the FMU costs over the library it wraps, measured in one
 * run, alternating, fastest of several (a shared machine's noise is slower,
 * never faster):
 *   - the library alone: omni_step and omni_observe at every 1 ms step;
 *   - the FMU from a C host (dlopen): fmi2DoStep of 1 ms and fmi2GetReal of
 *     the 27 outputs of three wheels at every step, as a co-simulation master
 *     that records each step does;
 *   - the FMU stepping the whole run in one fmi2DoStep (its own loop).
 * Each over paper_fig5's 3 s with the set-point (2, 0, 0).
 *
 *     omnisim-bench-fmu FMU_DIR
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <omnisim/omnisim.h>

#include "../../fmu/fmi2/fmi2Functions.h"

#define STEPS 3000
#define ROUNDS 7

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void say(fmi2ComponentEnvironment e, fmi2String name, fmi2Status status, fmi2String category,
                fmi2String message, ...)
{
    (void)e;
    (void)status;
    (void)category;
    va_list ap;
    va_start(ap, message);
    fprintf(stderr, "bench-fmu: %s: ", name);
    vfprintf(stderr, message, ap);
    fputc('\n', stderr);
    va_end(ap);
}

static const fmi2CallbackFunctions callbacks = {say, calloc, free, NULL, NULL};

static struct {
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2EnterInitializationModeTYPE *enter_init;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2SetRealTYPE *set_real;
    fmi2GetRealTYPE *get_real;
    fmi2DoStepTYPE *do_step;
} fmi;

static char guid[64], *description;
static fmi2ValueReference outputs[27];

static fmi2ValueReference vr_of(const char *name)
{
    char key[96];
    snprintf(key, sizeof key, "name=\"%s\" valueReference=\"", name);
    const char *at = strstr(description, key);
    if (at == NULL) {
        fprintf(stderr, "bench-fmu: modelDescription.xml has no %s\n", name);
        exit(2);
    }
    return (fmi2ValueReference)strtoul(at + strlen(key), NULL, 10);
}

static void load(const char *dir)
{
    char path[4200];
    snprintf(path, sizeof path, "%s/binaries/linux64/omnisim.so", dir);
    void *so = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (so == NULL) {
        fprintf(stderr, "bench-fmu: %s\n", dlerror());
        exit(2);
    }
    *(void **)&fmi.instantiate = dlsym(so, "fmi2Instantiate");
    *(void **)&fmi.free_instance = dlsym(so, "fmi2FreeInstance");
    *(void **)&fmi.enter_init = dlsym(so, "fmi2EnterInitializationMode");
    *(void **)&fmi.exit_init = dlsym(so, "fmi2ExitInitializationMode");
    *(void **)&fmi.set_real = dlsym(so, "fmi2SetReal");
    *(void **)&fmi.get_real = dlsym(so, "fmi2GetReal");
    *(void **)&fmi.do_step = dlsym(so, "fmi2DoStep");
    snprintf(path, sizeof path, "%s/modelDescription.xml", dir);
    FILE *f = fopen(path, "rb");
    if (f == NULL || fmi.do_step == NULL) {
        fprintf(stderr, "bench-fmu: %s: not an unpacked omnisim FMU\n", dir);
        exit(2);
    }
    description = calloc(1 << 20, 1);
    size_t got = fread(description, 1, (1 << 20) - 1, f);
    fclose(f);
    description[got] = '\0';
    const char *g = strstr(description, "guid=\"") + 6;
    snprintf(guid, sizeof guid, "%.*s", (int)strcspn(g, "\""), g);
    static const char *const names[27] = {"x",       "y",        "heading",  "vx",     "vy",       "omega",
                                          "w1",      "w1_set",   "slip1",    "force1", "normal1",  "current1",
                                          "voltage1", "w2",      "w2_set",   "slip2",  "force2",   "normal2",
                                          "current2", "voltage2", "w3",      "w3_set", "slip3",    "force3",
                                          "normal3", "current3", "voltage3"};
    for (int k = 0; k < 27; k++)
        outputs[k] = vr_of(names[k]);
}

static const double normals[3] = {60.43, 50.63, 55.53};

/* The library alone; returns the final vx (so that nothing is optimised away). */
static double run_library(void)
{
    omni_params p;
    omni_default_params(&p, 3);
    for (int i = 0; i < 3; i++)
        p.wheel[i].normal = omni_from_double(normals[i]);
    omni_model m;
    omni_state s;
    omni_inputs in;
    omni_outputs out;
    if (omni_model_init(&m, &p, NULL) != OMNI_OK)
        exit(2);
    omni_reset(&m, &s);
    omni_inputs_init(&m, &in);
    in.setpoint[0] = omni_from_double(2.0);
    for (int k = 0; k < STEPS; k++) {
        omni_control(&m, &s, &in);
        omni_observe(&m, &s, &in, &out);
        omni_advance(&m, &s, &in);
    }
    return omni_to_double(s.vel[0]);
}

static fmi2Component start(void)
{
    fmi2Component c = fmi.instantiate("bench", fmi2CoSimulation, guid, "", &callbacks, fmi2False, fmi2False);
    if (c == NULL)
        exit(2);
    for (int i = 0; i < 3; i++) {
        char name[32];
        snprintf(name, sizeof name, "wheel.%d.normal", i + 1);
        fmi2ValueReference vr = vr_of(name);
        fmi.set_real(c, &vr, 1, &normals[i]);
    }
    fmi.enter_init(c);
    fmi2ValueReference vx = vr_of("setpoint.vx");
    const double two = 2.0;
    fmi.set_real(c, &vx, 1, &two);
    if (fmi.exit_init(c) != fmi2OK)
        exit(2);
    return c;
}

/* The FMU, 1 ms communication steps with every output read, or one step. */
static double run_fmu(int recording)
{
    fmi2Component c = start();
    double values[27] = {0};
    if (recording) {
        for (int k = 0; k < STEPS; k++) {
            fmi.get_real(c, outputs, 27, values);
            if (fmi.do_step(c, k * 0.001, 0.001, fmi2True) != fmi2OK)
                exit(2);
        }
    } else if (fmi.do_step(c, 0.0, STEPS * 0.001, fmi2True) != fmi2OK) {
        exit(2);
    }
    fmi.get_real(c, outputs, 27, values);
    fmi.free_instance(c);
    return values[3];
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: omnisim-bench-fmu FMU_DIR\n");
        return 2;
    }
    load(argv[1]);
    double best[3] = {1e9, 1e9, 1e9}, vx[3] = {0};
    for (int round = 0; round < ROUNDS; round++) {
        for (int kind = 0; kind < 3; kind++) {
            double t0 = now();
            vx[kind] = kind == 0 ? run_library() : run_fmu(kind == 1);
            double t = now() - t0;
            best[kind] = t < best[kind] ? t : best[kind];
        }
    }
    printf("FMU (paper_fig5, 3 s at 1 ms, fastest of %d alternating rounds):\n", ROUNDS);
    printf("  library alone           %8.0f steps/s  %6.0fx real time  vx %.6f\n", STEPS / best[0],
           STEPS * 0.001 / best[0], vx[0]);
    printf("  FMU, 1 ms steps, record %8.0f steps/s  %6.0fx real time  vx %.6f  time ratio to the library %.2f\n",
           STEPS / best[1], STEPS * 0.001 / best[1], vx[1], best[1] / best[0]);
    printf("  FMU, one 3 s step       %8.0f steps/s  %6.0fx real time  vx %.6f  time ratio to the library %.2f\n",
           STEPS / best[2], STEPS * 0.001 / best[2], vx[2], best[2] / best[0]);
    free(description);
    return 0;
}

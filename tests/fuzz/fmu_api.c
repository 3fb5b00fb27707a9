/* SPDX-License-Identifier: MIT */
/*
 * The FMU as a hostile importer drives it: the input is a program of calls on
 * one instance (fmu/omnisim_fmu.c, linked in), each an opcode byte and its
 * operands:
 *   0 VR(1) REAL(8)   fmi2SetReal          4 H(1)          fmi2DoStep of H sim.dt steps
 *   1 VR(1) INT(4)    fmi2SetInteger       5 AT(2) N(1)... the FMU state: got, serialised, N
 *   2 LEN(1) TEXT     fmi2SetString of the    bytes laid over it at AT, deserialised, set
 *                     friction table       6               fmi2GetReal of every variable
 *   3                 enter, exit          7               fmi2Reset
 *                     initialization mode
 * (VR: the value reference, modulo the variables and a few beyond.) Whatever the
 * calls, the FMU answers with a status, its memory all comes back through the
 * callbacks, and an output it gives is finite.
 */
#include <math.h>
#include <stdarg.h>

#include "../../fmu/fmi2/fmi2Functions.h"
#include "../../fmu/variables.h"
#include "fuzz_util.h"

static long live; /* blocks out through allocateMemory (one fuzz input at a time) */

static void *count_alloc(size_t n, size_t size)
{
    void *p = calloc(n, size);
    live += p != NULL;
    return p;
}

static void count_free(void *p)
{
    live -= p != NULL;
    free(p);
}

static void quiet(fmi2ComponentEnvironment e, fmi2String name, fmi2Status status, fmi2String category,
                  fmi2String message, ...)
{
    (void)e;
    (void)name;
    (void)status;
    (void)category;
    char text[1024];
    va_list ap;
    va_start(ap, message);
    vsnprintf(text, sizeof text, message, ap); /* formatted, as an importer's logger would */
    va_end(ap);
}

static const fmi2CallbackFunctions callbacks = {quiet, count_alloc, count_free, NULL, NULL};
static size_t var_count, real_count;
static fmi2ValueReference *reals; /* the Real variables' value references */
static char guid[39];

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    var_count = fmu_variable_count();
    fmu_variable *vars = calloc(var_count, sizeof *vars);
    if (vars == NULL)
        abort();
    fmu_variables(vars);
    fmu_guid(vars, var_count, guid);
    reals = calloc(var_count, sizeof *reals);
    if (reals == NULL)
        abort();
    for (size_t k = 0; k < var_count; k++)
        if (vars[k].type == FMU_TYPE_REAL)
            reals[real_count++] = (fmi2ValueReference)k;
    free(vars);
    return 0;
}

typedef struct {
    const uint8_t *p, *end;
} reader;

static int take(reader *r, void *out, size_t n)
{
    if ((size_t)(r->end - r->p) < n)
        return 0;
    memcpy(out, r->p, n);
    r->p += n;
    return 1;
}

/* The state of c, got and serialised, with some bytes laid over it, back in. */
static void mangle_state(fmi2Component c, reader *r)
{
    uint8_t at[2], n;
    if (!take(r, at, 2) || !take(r, &n, 1))
        return;
    fmi2FMUstate state = NULL;
    if (fmi2GetFMUstate(c, &state) != fmi2OK)
        return;
    size_t size = 0;
    if (fmi2SerializedFMUstateSize(c, state, &size) != fmi2OK || size == 0)
        abort();
    fmi2Byte *bytes = malloc(size);
    if (bytes == NULL || fmi2SerializeFMUstate(c, state, bytes, size) != fmi2OK)
        abort();
    size_t offset = ((size_t)at[0] << 8 | at[1]) * 7 % size;
    for (size_t k = 0; k < n && r->p < r->end; k++)
        bytes[(offset + k) % size] ^= *r->p++;
    fmi2FMUstate back = NULL;
    size_t given = n == 255 ? size - 1 : size; /* and now and then a short one */
    if (fmi2DeSerializeFMUstate(c, bytes, given, &back) == fmi2OK) {
        (void)fmi2SetFMUstate(c, back);
        fmi2FreeFMUstate(c, &back);
    } else if (back != NULL) {
        abort(); /* refused, yet handed out */
    }
    fmi2FreeFMUstate(c, &state);
    free(bytes);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fmi2Component c = fmi2Instantiate("fuzz", fmi2CoSimulation, guid, "", &callbacks, fmi2False, fmi2False);
    if (c == NULL)
        abort();
    reader r = {data, data + size};
    double t = 0.0;
    fmi2Real *values = calloc(real_count, sizeof *values);
    if (values == NULL)
        abort();
    uint8_t op;
    int ops = 0;
    while (take(&r, &op, 1) && ops++ < 64) {
        uint8_t vr8;
        switch (op % 8) {
        case 0: {
            double v;
            if (take(&r, &vr8, 1) && take(&r, &v, sizeof v)) {
                fmi2ValueReference vr = vr8 % (var_count + 4);
                (void)fmi2SetReal(c, &vr, 1, &v);
            }
            break;
        }
        case 1: {
            int32_t v;
            if (take(&r, &vr8, 1) && take(&r, &v, sizeof v)) {
                fmi2ValueReference vr = vr8 % (var_count + 4);
                fmi2Integer i = v;
                (void)fmi2SetInteger(c, &vr, 1, &i);
            }
            break;
        }
        case 2: {
            uint8_t len;
            char text[256];
            if (take(&r, &len, 1) && take(&r, text, len)) {
                text[len] = '\0';
                for (size_t k = 0; k < var_count; k++) {
                    fmi2String s = text;
                    fmi2ValueReference vr = (fmi2ValueReference)k;
                    if (fmi2SetString(c, &vr, 1, &s) == fmi2OK)
                        break;
                }
            }
            break;
        }
        case 3:
            (void)fmi2EnterInitializationMode(c);
            (void)fmi2ExitInitializationMode(c);
            t = 0.0;
            break;
        case 4: {
            uint8_t h;
            if (take(&r, &h, 1)) {
                double dt = 0.001; /* (the default; another sim.dt refuses the step, also fine) */
                if (fmi2DoStep(c, t, (h % 32) * dt, fmi2True) == fmi2OK)
                    t += (h % 32) * dt;
                (void)fmi2GetRealStatus(c, fmi2LastSuccessfulTime, &t);
            }
            break;
        }
        case 5:
            mangle_state(c, &r);
            (void)fmi2GetRealStatus(c, fmi2LastSuccessfulTime, &t);
            break;
        case 6:
            if (fmi2GetReal(c, reals, real_count, values) == fmi2OK)
                for (size_t k = 0; k < real_count; k++)
                    if (!isfinite(values[k]))
                        abort(); /* every Real the FMU gives is a number */
            break;
        default:
            (void)fmi2Reset(c);
            t = 0.0;
        }
    }
    fmi2FreeInstance(c);
    free(values);
    if (live != 0)
        abort(); /* every block given back */
    return 0;
}

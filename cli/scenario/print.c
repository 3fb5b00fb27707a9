/* SPDX-License-Identifier: MIT */
/* `omnisim check`: every resolved parameter with its unit. */
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>

#include "scenario/loader.h"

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
    fprintf(out, "# %s: every resolved parameter, with its unit\n", sc->path);
    scenario_keys_print(sc, "sim", out);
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
    scenario_keys_print(sc, "command", out);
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
    scenario_keys_print(sc, "output", out);
    scenario_keys_print(sc, "can", out);
}

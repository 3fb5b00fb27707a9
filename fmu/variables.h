/* SPDX-License-Identifier: MIT */
/*
 * The FMU's variables, listed once: the model's parameters from the library's
 * parameter table (lib/params.c) and command.frame, then the inputs, then the
 * outputs, which are the CSV's columns (cli/csv/columns.h). describe.c writes
 * modelDescription.xml from this list and omnisim_fmu.c serves get and set
 * from it, so a value reference is a variable's index here in both.
 */
#ifndef OMNISIM_FMU_VARIABLES_H
#define OMNISIM_FMU_VARIABLES_H

#include <stddef.h>
#include <stdint.h>

#include <omnisim/params.h>

enum fmu_var_kind {
    FMU_VAR_PARAM, /* an entry of the parameter table; wheel >= 0 for a wheel's */
    FMU_VAR_FRAME, /* command.frame: which inputs set the robot's set-point */
    FMU_VAR_INPUT, /* index: enum fmu_input */
    FMU_VAR_OUTPUT /* offset: of the omni_real in omni_outputs */
};

enum fmu_var_type { FMU_TYPE_REAL, FMU_TYPE_INTEGER, FMU_TYPE_ENUM, FMU_TYPE_STRING };

/* command.frame's values; the FMU's enumeration items are these plus 1. */
enum fmu_frame { FMU_FRAME_LOCAL = 0, FMU_FRAME_WHEELS = 1, FMU_FRAME_VOLTAGE = 2 };

enum fmu_input {
    FMU_IN_VX,
    FMU_IN_VY,
    FMU_IN_OMEGA,
    FMU_IN_WHEEL, /* + wheel: setpoint.w1 .. w6 */
    FMU_IN_VOLTAGE = FMU_IN_WHEEL + OMNI_MAX_WHEELS, /* + wheel: setpoint.voltage1 .. 6 */
    FMU_IN_FX = FMU_IN_VOLTAGE + OMNI_MAX_WHEELS,
    FMU_IN_FY,
    FMU_IN_TAU,
    FMU_INPUT_COUNT
};

/* The largest magnitude of an input, as of a [command] value (SCENARIO_MAX_VALUE). */
#define FMU_MAX_INPUT 1e6

typedef struct {
    char name[40];
    int kind;                     /* enum fmu_var_kind */
    int type;                     /* enum fmu_var_type */
    const omni_param_info *param; /* FMU_VAR_PARAM */
    int wheel;                    /* 0-based, of a wheel's parameter, input or output; -1 */
    int input;                    /* FMU_VAR_INPUT: enum fmu_input */
    size_t offset;                /* FMU_VAR_OUTPUT */
    const char *unit;             /* "" for none */
    char description[192];        /* a unit FMI has no place for (not Real) ends it: "[counts/rev]" */
    const char *const *items;     /* FMU_TYPE_ENUM: item names, NULL-terminated */
    double start;                 /* Real and Integer; an enumeration's item value (1-based) */
    double min, max;              /* parameters' range; NAN for none */
    int tunable;                  /* a parameter that may change between steps */
} fmu_variable;

/* How many variables there are. */
size_t fmu_variable_count(void);

/* Fills out[0 .. fmu_variable_count()) (out must have room for them all). */
void fmu_variables(fmu_variable *out);

/* The variable list's fingerprint, as the FMU's GUID: "{8-4-4-4-12 hex}" of a
 * hash of every name, type, unit and start value, and the version. guid must
 * have room for 39 bytes. */
void fmu_guid(const fmu_variable *vars, size_t count, char guid[39]);

/* A double in the fewest digits (15 to 17) that read back as the same value. */
void fmu_format_real(double value, char text[32]);

/* The friction table as its String parameter writes it ("0:0, 0.02:0.2, ...",
 * as omnisim check prints it); text must have room for FMU_TABLE_TEXT bytes. */
#define FMU_TABLE_TEXT 1024
void fmu_table_text(const omni_params *p, char *text);

#endif

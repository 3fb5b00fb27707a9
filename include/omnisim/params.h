/* SPDX-License-Identifier: MIT */
/*
 * The parameter table: every model parameter once, with the section and key a
 * scenario file names it by, its unit, default and range. Defaults, range
 * checks, the scenario loader, `omnisim check` and the docs all read it.
 */
#ifndef OMNISIM_PARAMS_H
#define OMNISIM_PARAMS_H

#include <stddef.h>

#include "model.h"

#ifdef __cplusplus
extern "C" {
#endif

enum omni_param_kind {
    OMNI_PARAM_REAL = 0, /* omni_real */
    OMNI_PARAM_INT = 1,  /* int (int32_t for cpr, see omni_param_info.size) */
    OMNI_PARAM_ENUM = 2, /* int holding an index into names[] */
    OMNI_PARAM_TABLE = 3 /* the friction table: "slip:mu, slip:mu, ..." (table_count, _slip, _mu) */
};

enum omni_param_scope {
    OMNI_SCOPE_GLOBAL = 0,    /* a field of omni_params */
    OMNI_SCOPE_WHEEL = 1,     /* a field of omni_wheel_params; set for all wheels in its
                                 section, or for wheel N in [wheel.N] */
    OMNI_SCOPE_WHEEL_ONLY = 2 /* a field of omni_wheel_params, only in [wheel.N] */
};

#define OMNI_RANGE_MIN_OPEN 0x1u /* value must be > min (not >=) */
#define OMNI_RANGE_MAX_OPEN 0x2u /* value must be < max (not <=) */

typedef struct {
    const char *section; /* "robot", "wheel", "friction", ... */
    const char *key;     /* as in the scenario file */
    const char *unit;    /* of the file's value ("deg" for angles), "" if none */
    const char *help;    /* one line */
    int kind;            /* enum omni_param_kind */
    int scope;           /* enum omni_param_scope */
    size_t offset;       /* in omni_params, or in omni_wheel_params for wheel scopes */
    size_t size;         /* of the field, for integer kinds */
    double def;          /* default, in the file's unit; wheel angle/normal: see help */
    double min, max;     /* range, in the file's unit */
    unsigned range_flags; /* OMNI_RANGE_* */
    double scale;        /* stored value = file value * scale (degrees to radians) */
    const char *const *names; /* enum kind: value names, NULL-terminated */
} omni_param_info;

/* The table of model parameters and its length. */
#define omni_param_table OMNI_ABI(omni_param_table)
extern const omni_param_info omni_param_table[];
#define omni_param_count OMNI_ABI(omni_param_count)
extern const size_t omni_param_count;

/* Address of the field an entry describes in *p (wheel: 0-based, for wheel scopes). */
#define omni_param_field OMNI_ABI(omni_param_field)
void *omni_param_field(const omni_param_info *info, omni_params *p, int wheel);

/* Checks a value (in the file's unit) against an entry's range; returns NULL
 * if it fits, else a fixed message ("must be > 0", ...). */
#define omni_param_range_error OMNI_ABI(omni_param_range_error)
const char *omni_param_range_error(const omni_param_info *info, double value);

/* The entry of section.key: "robot", "mass"; wheel keys under "wheel" (for
 * [wheel] and [wheel.N] alike). NULL when there is none. */
#define omni_param_find OMNI_ABI(omni_param_find)
const omni_param_info *omni_param_find(const char *section, const char *key);

/* A parameter's value in the file's unit (degrees for angles; an enum's
 * index; NAN for the table kind). wheel: 0-based, for wheel scopes. */
#define omni_param_get OMNI_ABI(omni_param_get)
double omni_param_get(const omni_param_info *info, const omni_params *p, int wheel);

/* Sets a parameter from a value in the file's unit, range-checked (and, for
 * integer and enum kinds, checked to be whole and in range). Returns NULL, or
 * why not (then *p is unchanged). Not for the table kind (omni_param_set_table). */
#define omni_param_set OMNI_ABI(omni_param_set)
const char *omni_param_set(const omni_param_info *info, omni_params *p, int wheel, double value);

/* Sets the friction table from its text, "slip:mu, slip:mu, ..." as a
 * scenario file writes it: every item given, spaces around numbers allowed.
 * Returns NULL, or why not (then *p is unchanged) with *item the 1-based item
 * at fault. The points' order and values are omni_model_init's to check. */
#if !defined(OMNI_RT32) /* (lib/param_text.c: not in the real-time profile, whose curve is the atan one) */
#define omni_param_set_table OMNI_ABI(omni_param_set_table)
const char *omni_param_set_table(omni_params *p, const char *text, int *item);
#endif

#ifdef __cplusplus
}
#endif

#endif

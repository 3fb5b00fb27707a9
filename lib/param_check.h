/* SPDX-License-Identifier: MIT */
/* Helpers of the parameter check, shared by the parameter table (params.c)
 * and the model's set-up (model.c); not part of the API. */
#ifndef OMNISIM_LIB_PARAM_CHECK_H
#define OMNISIM_LIB_PARAM_CHECK_H

#include <omnisim/params.h>

/* The default layout's polar angle of wheel i (0-based) of n, in radians. */
omni_real omni_default_wheel_angle(int i, int n);

/* Checks every field of the parameter table against its range; OMNI_OK or
 * OMNI_ERR_PARAM with *err filled. */
int omni_check_table_ranges(const omni_params *p, omni_error *err);

/* Fills *err (if not NULL) and returns OMNI_ERR_PARAM. */
int omni_param_fail(omni_error *err, const char *section, const char *key, int wheel, const char *message);

/* A table entry's field at field, in the file's unit: omni_param_get and
 * omni_param_set for any table whose entries say where their fields are
 * (the model's, the team's). */
double omni_param_load(const omni_param_info *info, const void *field);
const char *omni_param_store(const omni_param_info *info, void *field, double value);

#endif

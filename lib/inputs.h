/* SPDX-License-Identifier: MIT */
/* The inputs' check, shared by the step (step.c) and the team's step
 * (team.c), which checks every robot's before it steps any; not part of the
 * API. */
#ifndef OMNISIM_LIB_INPUTS_H
#define OMNISIM_LIB_INPUTS_H

#include <omnisim/model.h>

/* The inputs fit the model: a known frame, a known drive mode of every
 * wheel, finite numbers (what omni_control refuses with OMNI_ERR_INPUT). */
int omni_inputs_fit(const omni_model *m, const omni_inputs *in);

#endif

/* SPDX-License-Identifier: MIT */
/* The inputs' check, shared by the step (step.c) and the team's step
 * (team.c), which checks every robot's before it steps any; not part of the
 * API. */
#ifndef OMNISIM_LIB_INPUTS_H
#define OMNISIM_LIB_INPUTS_H

#include <omnisim/batch.h>
#include <omnisim/model.h>

/* The inputs fit the model: a known frame, a known drive mode of every
 * wheel, finite numbers (what omni_control refuses with OMNI_ERR_INPUT). */
int omni_inputs_fit(const omni_model *m, const omni_inputs *in);

/* omni_control and omni_batch_advance_observed for inputs the caller has
 * found fit (the team's step checks every robot's once). */
void omni_control_fitted(const omni_model *m, omni_state *s, const omni_inputs *in);
void omni_batch_advance_fitted(const omni_batch *b, omni_state *const *s, const omni_inputs *const *in,
                               omni_outputs *out, int *rc, unsigned active);

#endif

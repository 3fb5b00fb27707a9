/* SPDX-License-Identifier: MIT */
/*
 * omnisim batch: several robots stepped together, for studies that run many
 * variants of one robot (omnisim sweep). The state of up to OMNI_BATCH_LANES
 * robots is laid out lane by lane, so that the compiler vectorises the
 * default integrator across them (AVX-512 or AVX2 on x86-64 where the
 * processor has it, NEON on arm64); each lane keeps its own substep control,
 * W and heading.
 *
 * Every lane's result is the scalar step's, bit for bit: for each active lane
 * l, omni_batch_advance_observed does exactly what
 *     rc[l] = omni_advance_observed(models[l], s[l], in[l], out ? &out[l] : NULL)
 * does (omni_batch_step_observed: omni_control, then that), in any order of
 * lanes and whatever the other lanes hold. Lanes in the
 * batch's shape (three wheels, the atan curve, a quasi-static armature, wheel
 * loads given or from the centre of gravity, with or without an extra load
 * from the inputs, no current limit, the default
 * integrator; floating point) step together while every wheel is driven in
 * speed mode; a lane outside that shape, or at a step where a wheel is off or
 * in current mode, takes the scalar step on its own (docs/sweep.md).
 *
 * Memory: the batch is owned by the caller (6.7 kB); a step takes about
 * 22 kB of stack (the lanes' stages), against 4 kB for the scalar step, so it
 * is meant for a host, not a motor controller (the Cortex-M builds leave the
 * lane kernel out, docs/mcu.md). Nothing here allocates, keeps
 * static mutable data, does I/O or reads a clock.
 */
#ifndef OMNISIM_BATCH_H
#define OMNISIM_BATCH_H

#include "model.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Eight lanes: one AVX-512 vector of doubles a statement, or two AVX2
 * vectors whose independent chains hide each other's latency (400 runs of
 * paper_fig5 in 0.89 of the time four lanes took with AVX2; sixteen gained
 * nothing more there, measured before the AVX-512 build). */
#define OMNI_BATCH_LANES 8

/* One quantity of every lane. */
typedef omni_real omni_lanes[OMNI_BATCH_LANES];

/* The lanes' models and their constants lane by lane (derived by
 * omni_batch_init; the fields are the integrator's, not an interface). */
typedef struct {
    const omni_model *model[OMNI_BATCH_LANES];
    int count;         /* lanes 0..count-1 */
    unsigned together; /* bit l: lane l has the batch's shape */
    omni_lanes dir[3][3], roll[3][2], radius[3], fric_c[3], slipping_mu[3];
    omni_lanes dw_di[3], dw_df[3], dw_dw[3], damping[3], normal[3];
    omni_lanes friction_k, roller_damping, resistance, inv_resistance, supply, emf_k, gear_ratio, gear_loss;
    omni_lanes inv_mass, inv_inertia, knee_slip, dt;
    /* the Jacobian's constants (omni_wheel_derived's jb.. w_weight, the rollers') */
    omni_lanes jb[3][3][3], jbw[3][3], jwb[3][3], jww[3], w_weight[3], jac_roller[2][2];
} omni_batch;

/* Sets up a batch of count (1..OMNI_BATCH_LANES) models, each initialised
 * by omni_model_init and left unchanged while the batch is used. Returns the
 * number of lanes in the batch's shape (the others step alone), or
 * OMNI_ERR_PARAM if count is out of range. */
#define omni_batch_init OMNI_ABI(omni_batch_init)
int omni_batch_init(omni_batch *b, const omni_model *const *models, int count);

/* One step of every lane l whose bit is set in active (l < count): s[l] and
 * in[l] as omni_advance_observed takes them, out[l] (out may be NULL) the
 * signals at the step's start, rc[l] its return code. Lanes not in active
 * are not touched. */
#define omni_batch_advance_observed OMNI_ABI(omni_batch_advance_observed)
void omni_batch_advance_observed(const omni_batch *b, omni_state *const *s, const omni_inputs *const *in,
                                 omni_outputs *out, int *rc, unsigned active);

/* omni_control, then omni_batch_advance_observed, for every lane l whose bit
 * is set in active (l < count; out may be NULL), with each lane's inputs
 * checked once instead of by both: rc[l] is OMNI_ERR_INPUT, s[l] and out[l]
 * untouched, where omni_control refuses lane l's inputs, and otherwise what
 * omni_advance_observed returns. Lanes not in active are not touched. */
#define omni_batch_step_observed OMNI_ABI(omni_batch_step_observed)
void omni_batch_step_observed(const omni_batch *b, omni_state *const *s, const omni_inputs *const *in,
                              omni_outputs *out, int *rc, unsigned active);

#ifdef __cplusplus
}
#endif

#endif

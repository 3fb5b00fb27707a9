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
 * A caller that steps the same lanes many times (a study's runs) holds
 * them: omni_batch_hold takes the lanes' states into an omni_batch_state in
 * the kernel's layout, omni_batch_step_held steps them there (the PID's
 * tick, the integrator and the encoders over the lanes at once, and the
 * signals the metrics read lane by lane, omni_batch_signals, for
 * omni_metrics_lanes_step), and omni_batch_release writes them back.
 *
 * Memory: the batch is owned by the caller (7.7 kB, a held state 6.5 kB,
 * the signals 1.6 kB); a step takes about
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

/* A lane's flags or yes/no, as wide as its reals: the vectoriser gives a loop
 * over the lanes that mixes 32-bit integers with doubles half the vector
 * width AVX-512 has (8 ints fill 256 bits, 8 doubles 512). */
#if defined(OMNI_NUM_FLOAT)
typedef int32_t omni_lane_int;
#else
typedef int64_t omni_lane_int;
#endif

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
    /* the controller's (a PID in the local frame, control_tick) and the encoder's */
    unsigned controlled; /* bit l: lane l has the shape and a PID: held lanes (omni_batch_hold) */
    int steps_per_tick[OMNI_BATCH_LANES];
    omni_lanes inv_radius[3], kp, ki, kd, kd_filter, inv_kd_filter, period, accel_limit;
    omni_lanes counts_to_speed, counts_per_rad;
    omni_lane_int encoder[OMNI_BATCH_LANES]; /* cpr > 0 */
} omni_batch;

/* The rows of a lane's state vector in the kernel (three wheels). */
#define OMNI_BATCH_ROWS 21

/* W's factors and what decides whether they still serve, lane by lane: a
 * copy of the lanes' omni_w_cache as the kernel reads it (the caches stay
 * whole: a lane factored anew writes its own). */
typedef struct {
    omni_lanes s_inv[3][3], b[3][3], c[3][3], d00[3];
    omni_lanes g, vel[3], vel_drift, stiffness[3], stiffness_drift[3], du_dw[3];
    omni_lane_int invertible[OMNI_BATCH_LANES];
    omni_lane_int same_model[OMNI_BATCH_LANES]; /* drives and model key as the cache's */
} omni_batch_w;

/* The signals at a step's start that the metrics read (omni_outputs' t,
 * pose, vel, wheel, slip and current), lane by lane: what
 * omni_batch_step_held gives for omni_metrics_step_lanes without filling
 * whole omni_outputs. Wheels beyond a lane's count are 0. */
typedef struct {
    omni_lanes t, pose[3], vel[3], wheel[OMNI_MAX_WHEELS], slip[OMNI_MAX_WHEELS], current[OMNI_MAX_WHEELS];
} omni_batch_signals;

/* Lanes' states held in the kernel's layout from step to step
 * (omni_batch_hold): what a step reads and writes, so that a lane that
 * steps with the others is not copied out of its omni_state and back at
 * every step. While lane l is held, s[l] is the batch's: its fields that a
 * step changes are stale until omni_batch_release writes them back, and the
 * caller neither reads nor writes it. (6.5 kB; the fields are the batch's,
 * not an interface.) */
typedef struct {
    unsigned held;   /* bit l: lane l's state is here */
    unsigned parked; /* bit l: released by omni_batch_step_held to step alone, held again when it can */
    omni_lanes y[OMNI_BATCH_ROWS];
    omni_lanes trig_c, trig_s, substep;
    omni_lanes enc_phase[3], command[3], motor_set[3], motor_meas[3], integral[3], deriv[3], voltage_cmd[3];
    uint32_t enc_count[3][OMNI_BATCH_LANES], enc_prev[3][OMNI_BATCH_LANES];
    omni_heading_trig trig_held[OMNI_BATCH_LANES]; /* s[l]->trig when held, until a step moves it */
    int moved[OMNI_BATCH_LANES];
    unsigned flags[OMNI_BATCH_LANES];
    omni_lane_int ticked[OMNI_BATCH_LANES];
    uint64_t step[OMNI_BATCH_LANES], substeps[OMNI_BATCH_LANES];
    omni_batch_w w;
} omni_batch_state;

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

/* Takes the lanes of lanes (bits l < count) that step in the batch's layout
 * (omni_batch.controlled) from s[l] into h, as held lanes; the others stay
 * in their omni_state and step there. Call it with h->held = 0 (a fresh
 * omni_batch_state) or for lanes not held yet. */
#define omni_batch_hold OMNI_ABI(omni_batch_hold)
void omni_batch_hold(const omni_batch *b, omni_batch_state *h, omni_state *const *s, unsigned lanes);

/* Writes the held lanes of lanes back into s[l] and lets them go: s[l] is
 * then exactly the state omni_batch_step_observed's steps would have left. */
#define omni_batch_release OMNI_ABI(omni_batch_release)
void omni_batch_release(const omni_batch *b, omni_batch_state *h, omni_state *const *s, unsigned lanes);

/* omni_batch_step_observed for held lanes too: rc[l] and out[l] as it gives
 * them (out may be NULL), and the same signals in sig (may be NULL; lanes
 * without outputs keep what sig held) for every lane that
 * omni_batch_step_observed would give outputs; the state in h for a held
 * lane, in s[l] for the others (which step alone). A held lane whose inputs
 * the layout does not take (a wheel off or in current mode, the wheels'
 * frame, a change of frame) is released, steps on its own and is held
 * again when they do. h must have been through omni_batch_hold (of no
 * lanes, if need be). */
#define omni_batch_step_held OMNI_ABI(omni_batch_step_held)
void omni_batch_step_held(const omni_batch *b, omni_batch_state *h, omni_state *const *s,
                          const omni_inputs *const *in, omni_outputs *out, omni_batch_signals *sig, int *rc,
                          unsigned active);

#ifdef __cplusplus
}
#endif

#endif

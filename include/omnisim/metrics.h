/* SPDX-License-Identifier: MIT */
/*
 * omnisim metrics: figures of merit of one run, computed incrementally from
 * its trajectory, so that the CLI's parameter sweeps, a firmware harness and
 * the motor controller itself compute them the same way (docs/sweep.md).
 *
 * Memory: the accumulator is owned by the caller (about 2 kB); nothing here
 * allocates, keeps static mutable data, does I/O or reads a clock.
 * Complexity: O(axes + wheels) per step.
 *
 * Use, in the loop of model.h:
 *     omni_metrics_acc acc;  omni_metrics_init(&acc, &m, duration);
 *     for (;;) {
 *         omni_control(&m, &s, &in);
 *         omni_observe(&m, &s, &in, &out);
 *         omni_metrics_step(&acc, &m, &in, &out);   // once per step, t = 0 included
 *         if (done) break;
 *         if (omni_advance(&m, &s, &in) != OMNI_OK) break;
 *     }
 * or, with the observation taken from the step itself (one evaluation less):
 *         if (done) { omni_observe(&m, &s, &in, &out); omni_metrics_step(...); break; }
 *         rc = omni_advance_observed(&m, &s, &in, &out);  // out: the signals at t
 *         omni_metrics_step(&acc, &m, &in, &out);
 *         if (rc != OMNI_OK) break;
 *     omni_metrics r;  omni_metrics_finish(&acc, &m, &s, &r);
 *
 * Axes: with a set-point in the local frame, axes 0, 1, 2 are vx (m/s), vy
 * (m/s) and omega (rad/s), the response being the body velocity; in the
 * wheels frame, axis i is wheel i's speed (rad/s, wheel side). A step on an
 * axis is any change of the set-point the caller feeds (the raw command,
 * before the model's acceleration limit); the set-point before t = 0 is 0
 * (omni_reset puts the robot at rest). The segment of a step lasts until
 * the next step on the same axis, or the end of the run.
 *
 * Definitions (a = set-point before the step, b = after, y = response,
 * crossing times interpolated linearly between samples):
 *   rise time      time from y first reaching a + 0.1 (b - a) to y first
 *                  reaching a + 0.9 (b - a), within the step's segment (s);
 *   settling time  from the step to the time y last entered the band
 *                  |y - b| <= 0.02 |b - a| and stayed inside it to the end
 *                  of the segment (s);
 *   overshoot      largest excursion of y beyond b, away from a, within the
 *                  segment, in percent of |b - a| (0 when none);
 *   each of these is the worst (largest) over the axis's steps; it is NaN
 *   when the axis has no step, or when for some step y never reached the
 *   90 % level (rise time) or was outside the band at the segment's end
 *   (settling time);
 *   steady-state error  mean of (set-point - y) over the samples with
 *                  t >= 0.9 duration (signed, axis unit; NaN if none);
 *   peak slip      largest |s_i| over the run, per wheel (m/s);
 *   path error     largest distance between the robot's position and the
 *                  position of a reference pose that integrates the
 *                  commanded body velocity exactly (held over each step, from
 *                  the same start); in the wheels frame the commanded body
 *                  velocity is the forward kinematics of the set speeds (m);
 *   heading drift  final heading minus the reference pose's heading, i.e.
 *                  the integral of the commanded omega (rad, signed);
 *   energy         electrical energy taken from the supply, the integral of
 *                  sum U_i I_i (J; regeneration counts negative);
 *   peak current   largest |I_i| over the run and the wheels (A).
 */
#ifndef OMNISIM_METRICS_H
#define OMNISIM_METRICS_H

#include "batch.h"
#include "model.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Fractions that define the metrics (of the step size; of the duration). */
#define OMNI_METRICS_RISE_LOW OMNI_R(0.1)
#define OMNI_METRICS_RISE_HIGH OMNI_R(0.9)
#define OMNI_METRICS_SETTLING_BAND OMNI_R(0.02)
#define OMNI_METRICS_STEADY_WINDOW OMNI_R(0.1)

/* The open segment of the latest step on one axis. */
typedef struct {
    int active;            /* a step has happened on this axis */
    omni_real t_step;      /* s, time of the step */
    omni_real from, to;    /* set-point before and after */
    omni_real t_low;       /* s, y first reached the 10 % level (< 0: not yet) */
    omni_real t_high;      /* s, y first reached the 90 % level (< 0: not yet) */
    omni_real excursion;   /* largest (y - to) sign(to - from) seen, axis unit */
    omni_real t_entered;   /* s, y last entered the settling band */
    int inside;            /* y is inside the band at the latest sample */
} omni_metrics_segment;

/* The accumulator: fill with omni_metrics_init, feed with omni_metrics_step. */
typedef struct {
    int frame;          /* enum omni_frame of the first sample */
    int axes;           /* 3 (local frame) or the wheel count (wheels frame) */
    int samples;        /* steps fed so far */
    omni_real window_start;             /* s, start of the steady-state window */
    omni_real prev_t;                   /* s, time of the previous sample */
    omni_real setpoint[OMNI_MAX_WHEELS]; /* latest set-point per axis */
    omni_real prev_y[OMNI_MAX_WHEELS];   /* response at the previous sample */
    omni_metrics_segment seg[OMNI_MAX_WHEELS];
    /* worst over the finished segments; flags for NaN results */
    omni_real rise[OMNI_MAX_WHEELS], settling[OMNI_MAX_WHEELS], overshoot[OMNI_MAX_WHEELS];
    int steps[OMNI_MAX_WHEELS];          /* finished segments per axis */
    int rise_missed[OMNI_MAX_WHEELS], settle_missed[OMNI_MAX_WHEELS];
    omni_real error_sum[OMNI_MAX_WHEELS]; /* sum of (set-point - y) in the window */
    int window_samples;
    omni_real peak_slip[OMNI_MAX_WHEELS]; /* m/s */
    omni_real peak_current;               /* A */
    omni_real ref_pose[3];                /* reference pose: x, y (m), heading (rad) */
    omni_real ref_body[3];                /* commanded body velocity held since the last sample */
    omni_real ref_trig[3];                /* heading, cos, sin of the last reference turn's midpoint */
    omni_real path_error;                 /* m */
} omni_metrics_acc;

/* The metrics, listed once: the fields of omni_metrics below, the columns of
 * the CLI's sweep CSV and their formatting are generated from these lists
 * (X-macros: define X(name, unit, is_signed), then OMNI_METRICS_PER_AXIS(X)).
 * unit is the metric's unit as text; is_signed is 1 when the sign carries
 * meaning (the best value is the smallest magnitude), 0 when smaller is
 * better. The order is the order of the fields and of the columns; a new
 * metric goes at the end of its list and is computed in lib/metrics.c. */
#define OMNI_METRICS_PER_AXIS(X)                 \
    X(rise_time, "s, or NaN", 0)                 \
    X(settling_time, "s, or NaN", 0)             \
    X(overshoot, "%, or NaN", 0)                 \
    X(steady_state_error, "axis unit, or NaN", 1)
#define OMNI_METRICS_PER_WHEEL(X) \
    X(peak_slip, "m/s", 0)
#define OMNI_METRICS_SCALARS(X)  \
    X(path_error, "m", 0)        \
    X(heading_drift, "rad", 1)   \
    X(energy, "J", 0)            \
    X(peak_current, "A", 0)

/* The results. Arrays run over axes (see above) and wheels; unused entries are 0:
 *     int frame;                          enum omni_frame of the axes
 *     int axes;                           3 or the wheel count
 *     int wheels;                         wheel count
 *     omni_real NAME[OMNI_MAX_WHEELS];    per axis, then per wheel, in list order
 *     omni_real NAME;                     the scalars, in list order */
#define OMNI_METRICS_ARRAY_FIELD_(name, unit, is_signed) omni_real name[OMNI_MAX_WHEELS];
#define OMNI_METRICS_SCALAR_FIELD_(name, unit, is_signed) omni_real name;
typedef struct {
    int frame;
    int axes;
    int wheels;
    OMNI_METRICS_PER_AXIS(OMNI_METRICS_ARRAY_FIELD_)
    OMNI_METRICS_PER_WHEEL(OMNI_METRICS_ARRAY_FIELD_)
    OMNI_METRICS_SCALARS(OMNI_METRICS_SCALAR_FIELD_)
} omni_metrics;
#undef OMNI_METRICS_ARRAY_FIELD_
#undef OMNI_METRICS_SCALAR_FIELD_

/* Starts an accumulator for a run of the given duration (s; it places the
 * steady-state window, [0.9 duration, duration]). The frame of the axes is
 * taken from the first sample's inputs. O(1); cannot fail. */
#define omni_metrics_init OMNI_ABI(omni_metrics_init)
void omni_metrics_init(omni_metrics_acc *acc, const omni_model *m, omni_real duration);

/* Feeds the sample at time out->t: the inputs in effect (in->setpoint is
 * the set-point, in->frame its frame; it must not change during a run,
 * samples in another frame are ignored) and the outputs of omni_observe (or
 * omni_advance_observed) for them, which carry the state at t. Call it once
 * per step, from t = 0 on, and once more for the final state.
 * O(axes + wheels); cannot fail. */
#define omni_metrics_step OMNI_ABI(omni_metrics_step)
void omni_metrics_step(omni_metrics_acc *acc, const omni_model *m, const omni_inputs *in,
                       const omni_outputs *out);

/* omni_metrics_step(acc[l], m[l], in[l], out) for each lane l in lanes, out
 * holding lane l's signals in sig (omni_batch_step_held): the metrics of a
 * batch's lanes without their outputs. */
#define omni_metrics_step_lanes OMNI_ABI(omni_metrics_step_lanes)
void omni_metrics_step_lanes(omni_metrics_acc *const *acc, const omni_model *const *m,
                             const omni_inputs *const *in, const omni_batch_signals *sig, unsigned lanes);

/* The accumulators of a batch's lanes of three wheels in the lanes' layout,
 * so that one step's samples of all of them are taken at once: lane l's
 * numbers are those of an omni_metrics_acc fed the same samples, bit for
 * bit (omni_metrics_lanes_acc gives it). About 4.4 kB; the fields are the
 * accumulator's, not an interface. */
typedef struct {
    omni_lanes window_start, prev_t, path_error, peak_current;
    omni_lanes setpoint[3], prev_y[3], error_sum[3], peak_slip[3];
    omni_lanes ref_pose[3], ref_body[3], ref_trig[3];
    omni_lanes t_step[3], from[3], to[3], t_low[3], t_high[3], excursion[3], t_entered[3]; /* the segments' */
    omni_lanes rise[3], settling[3], overshoot[3];
    omni_lane_int active[3][OMNI_BATCH_LANES], inside[3][OMNI_BATCH_LANES];
    int steps[3][OMNI_BATCH_LANES], rise_missed[3][OMNI_BATCH_LANES], settle_missed[3][OMNI_BATCH_LANES];
    omni_lane_int frame[OMNI_BATCH_LANES], samples[OMNI_BATCH_LANES], window_samples[OMNI_BATCH_LANES];
} omni_metrics_lanes;

/* omni_metrics_init(lane l, m[l], duration[l]) for each lane l of lanes
 * whose robot has three wheels; returns the lanes taken (the others are
 * left to omni_metrics_acc). */
#define omni_metrics_lanes_init OMNI_ABI(omni_metrics_lanes_init)
unsigned omni_metrics_lanes_init(omni_metrics_lanes *ml, const omni_model *const *m, const omni_real *duration,
                                 unsigned lanes);

/* omni_metrics_step(lane l, m[l], in[l], out) for each lane l of lanes
 * (taken by omni_metrics_lanes_init), out holding lane l's signals in sig. */
#define omni_metrics_lanes_step OMNI_ABI(omni_metrics_lanes_step)
void omni_metrics_lanes_step(omni_metrics_lanes *ml, const omni_model *const *m, const omni_inputs *const *in,
                             const omni_batch_signals *sig, unsigned lanes);

/* Lane l's accumulator as an omni_metrics_acc, for omni_metrics_finish or
 * for more samples fed one by one. */
#define omni_metrics_lanes_acc OMNI_ABI(omni_metrics_lanes_acc)
void omni_metrics_lanes_acc(const omni_metrics_lanes *ml, int l, omni_metrics_acc *acc);

/* The metrics of what was fed, with s the last state fed (for the heading
 * and the energy). Does not change the accumulator, so it may be called
 * mid-run for the metrics so far. O(axes + wheels); cannot fail. */
#define omni_metrics_finish OMNI_ABI(omni_metrics_finish)
void omni_metrics_finish(const omni_metrics_acc *acc, const omni_model *m, const omni_state *s,
                         omni_metrics *r);

#ifdef __cplusplus
}
#endif

#endif

/* SPDX-License-Identifier: MIT */
/* The metrics of a batch's lanes at once (omni_metrics_lanes, metrics.h):
 * metrics.c's sample written as loops over the lanes for the compiler to
 * vectorise, each decision a select, the operations and their order the
 * scalar ones, so that every lane rounds as its own accumulator would. What
 * is rare is done lane by lane with the scalar parts (metrics_parts.h): a
 * set-point's step (a segment folded, another started), libm for a reference
 * turn, the forward kinematics of the wheels frame. */
#include <omnisim/metrics.h>

#include <string.h>

#include "kernel.h"
#include "lanes.h"
#include "metrics_parts.h"

unsigned omni_metrics_lanes_init(omni_metrics_lanes *ml, const omni_model *const *m, const omni_real *duration,
                                 unsigned lanes)
{
    memset(ml, 0, sizeof *ml);
    unsigned taken = 0u;
    EACH_LANE(l)
    {
        ml->frame[l] = OMNI_FRAME_LOCAL;
        if (!((lanes >> l) & 1u) || m[l]->n != 3)
            continue;
        omni_metrics_acc acc; /* (the window as the scalar accumulator has it) */
        omni_metrics_init(&acc, m[l], duration[l]);
        ml->window_start[l] = acc.window_start;
        taken |= 1u << l;
    }
    return taken;
}

void omni_metrics_lanes_acc(const omni_metrics_lanes *ml, int l, omni_metrics_acc *acc)
{
    memset(acc, 0, sizeof *acc);
    acc->frame = (int)ml->frame[l];
    acc->axes = 3;
    acc->samples = (int)ml->samples[l];
    acc->window_start = ml->window_start[l];
    acc->prev_t = ml->prev_t[l];
    for (int j = 0; j < 3; j++) {
        acc->setpoint[j] = ml->setpoint[j][l];
        acc->prev_y[j] = ml->prev_y[j][l];
        omni_metrics_segment *g = &acc->seg[j];
        g->active = (int)ml->active[j][l];
        g->t_step = ml->t_step[j][l];
        g->from = ml->from[j][l];
        g->to = ml->to[j][l];
        g->t_low = ml->t_low[j][l];
        g->t_high = ml->t_high[j][l];
        g->excursion = ml->excursion[j][l];
        g->t_entered = ml->t_entered[j][l];
        g->inside = (int)ml->inside[j][l];
        acc->rise[j] = ml->rise[j][l];
        acc->settling[j] = ml->settling[j][l];
        acc->overshoot[j] = ml->overshoot[j][l];
        acc->steps[j] = ml->steps[j][l];
        acc->rise_missed[j] = ml->rise_missed[j][l];
        acc->settle_missed[j] = ml->settle_missed[j][l];
        acc->error_sum[j] = ml->error_sum[j][l];
        acc->peak_slip[j] = ml->peak_slip[j][l];
        acc->ref_pose[j] = ml->ref_pose[j][l];
        acc->ref_body[j] = ml->ref_body[j][l];
        acc->ref_trig[j] = ml->ref_trig[j][l];
    }
    acc->window_samples = (int)ml->window_samples[l];
    acc->peak_current = ml->peak_current[l];
    acc->path_error = ml->path_error[l];
}

/* A step of lane l's set-point on axis j at time t: its segment folded into
 * the worst so far and the next one started (fold_segment, segment_start). */
static void lane_step_segment(omni_metrics_lanes *ml, int j, int l, omni_real t, omni_real to)
{
    omni_metrics_segment g = {(int)ml->active[j][l], ml->t_step[j][l], ml->from[j][l],    ml->to[j][l],
                              ml->t_low[j][l],       ml->t_high[j][l], ml->excursion[j][l], ml->t_entered[j][l],
                              (int)ml->inside[j][l]};
    fold_segment(&g, &ml->rise[j][l], &ml->settling[j][l], &ml->overshoot[j][l], &ml->steps[j][l],
                 &ml->rise_missed[j][l], &ml->settle_missed[j][l]);
    segment_start(&g, t, ml->setpoint[j][l], to);
    ml->active[j][l] = g.active;
    ml->t_step[j][l] = g.t_step;
    ml->from[j][l] = g.from;
    ml->to[j][l] = g.to;
    ml->t_low[j][l] = g.t_low;
    ml->t_high[j][l] = g.t_high;
    ml->excursion[j][l] = g.excursion;
    ml->t_entered[j][l] = g.t_entered;
    ml->inside[j][l] = g.inside;
    ml->setpoint[j][l] = to;
}

/* The reference pose caught up with each sample's time under the command
 * held since the last sample (metrics.c's reference_advance), and the path
 * error against it. */
OMNI_KERNEL void lanes_reference(omni_metrics_lanes *restrict ml, const omni_batch_signals *restrict sig,
                                 const omni_lane_int *restrict on)
{
    omni_lane_int advance[OMNI_BATCH_LANES], series[OMNI_BATCH_LANES], turned[OMNI_BATCH_LANES];
    omni_lanes dt, half, mid, sinc_half;
    LANES(l)
    {
        advance[l] = on[l] & (omni_lane_int)(ml->samples[l] > 0);
        dt[l] = sig->t[l] - ml->prev_t[l];
        half[l] = OMNI_MUL(OMNI_MUL(OMNI_R(0.5), ml->ref_body[2][l]), dt[l]);
        mid[l] = ml->ref_pose[2][l] + half[l];
        series[l] = omni_fabs(half[l]) < OMNI_R(1e-3);
        sinc_half[l] = OMNI_R(1.0) - OMNI_DIV(OMNI_MUL(half[l], half[l]), OMNI_R(6.0));
        const omni_lane_int moved = !(omni_fabs(ml->ref_trig[0][l] - mid[l]) <= OMNI_R(0.0));
        const omni_lane_int unset = !(OMNI_MUL(ml->ref_trig[1][l], ml->ref_trig[1][l]) +
                                          OMNI_MUL(ml->ref_trig[2][l], ml->ref_trig[2][l]) >
                                      OMNI_R(0.5));
        turned[l] = advance[l] & (moved | unset);
    }
    EACH_LANE(l)
    {
        if (advance[l] && !series[l])
            sinc_half[l] = sinc(half[l]);
        if (turned[l]) {
            ml->ref_trig[0][l] = mid[l];
            ml->ref_trig[1][l] = omni_cos(mid[l]);
            ml->ref_trig[2][l] = omni_sin(mid[l]);
        }
    }
    LANES(l)
    {
        const omni_real scale = OMNI_MUL(dt[l], sinc_half[l]), c = ml->ref_trig[1][l], sn = ml->ref_trig[2][l];
        const omni_real b0 = ml->ref_body[0][l], b1 = ml->ref_body[1][l];
        const omni_real x = ml->ref_pose[0][l] + OMNI_MUL(scale, OMNI_MUL(b0, c) - OMNI_MUL(b1, sn));
        const omni_real y = ml->ref_pose[1][l] + OMNI_MUL(scale, OMNI_MUL(b0, sn) + OMNI_MUL(b1, c));
        const omni_real heading = ml->ref_pose[2][l] + OMNI_MUL(OMNI_R(2.0), half[l]);
        ml->ref_pose[0][l] = advance[l] ? x : ml->ref_pose[0][l];
        ml->ref_pose[1][l] = advance[l] ? y : ml->ref_pose[1][l];
        ml->ref_pose[2][l] = advance[l] ? heading : ml->ref_pose[2][l];
        /* the root only when it is a new worst */
        const omni_real ex = sig->pose[0][l] - ml->ref_pose[0][l], ey = sig->pose[1][l] - ml->ref_pose[1][l];
        const omni_real dist2 = OMNI_MUL(ex, ex) + OMNI_MUL(ey, ey);
        const omni_lane_int worse = on[l] & (omni_lane_int)(dist2 > OMNI_MUL(ml->path_error[l], ml->path_error[l]));
        ml->path_error[l] = worse ? omni_sqrt(dist2) : ml->path_error[l];
    }

}

/* Steps and their responses, per axis (metrics.c's fold_segment,
 * segment_start and segment_sample): a step lane by lane, the samples at
 * once, a crossing between samples lane by lane. */
OMNI_KERNEL void lanes_segments(omni_metrics_lanes *restrict ml, const omni_batch_signals *restrict sig,
                                const omni_lane_int *restrict on, const omni_lane_int *restrict wheels_frame,
                                const omni_lanes *restrict setpoint)
{
    omni_lane_int changed[3][OMNI_BATCH_LANES];
    omni_lane_int cross[3][OMNI_BATCH_LANES]; /* 1, 2, 4: the 10 %, 90 % level or the band crossed between samples */
    omni_lanes prev_t, prev_y[3];
    LANES(l)
    {
        AXES(j) changed[j][l] = on[l] & ((omni_lane_int)(setpoint[j][l] < ml->setpoint[j][l]) |
                                         (omni_lane_int)(setpoint[j][l] > ml->setpoint[j][l]));
    }
    EACH_LANE(l)
    {
        for (int j = 0; j < 3; j++)
            if (changed[j][l])
                lane_step_segment(ml, j, l, sig->t[l], setpoint[j][l]);
    }
    memcpy(prev_t, ml->prev_t, sizeof prev_t);
    memcpy(prev_y, ml->prev_y, sizeof prev_y);
    LANES(l)
    {
        const omni_real t = sig->t[l];
        /* (conditions joined by &, not &&: a branch would keep the loop from the vectoriser) */
        const omni_lane_int in_window = on[l] & (omni_lane_int)(t >= ml->window_start[l]);
        AXES(j) {
            const omni_real y = wheels_frame[l] ? sig->wheel[j][l] : sig->vel[j][l], y0 = ml->prev_y[j][l];
            const omni_lane_int first = changed[j][l], live = on[l] & ml->active[j][l];
            const omni_real from = ml->from[j][l], to = ml->to[j][l];
            const omni_real delta = to - from;
            const omni_real dir = delta > OMNI_R(0.0) ? OMNI_R(1.0) : OMNI_R(-1.0);
            const omni_real low = from + OMNI_MUL(OMNI_METRICS_RISE_LOW, delta);
            const omni_real high = from + OMNI_MUL(OMNI_METRICS_RISE_HIGH, delta);
            const omni_real above_low = OMNI_MUL(y - low, dir), above_high = OMNI_MUL(y - high, dir);
            const omni_lane_int reach_low = live & (omni_lane_int)(ml->t_low[j][l] < OMNI_R(0.0)) &
                                            (omni_lane_int)(above_low >= OMNI_R(0.0));
            const omni_lane_int reach_high = live & (omni_lane_int)(ml->t_high[j][l] < OMNI_R(0.0)) &
                                             (omni_lane_int)(above_high >= OMNI_R(0.0));
            /* a crossing (a division) only where a level is reached: lane by lane below */
            cross[j][l] = (reach_low & ~first & 1) | ((reach_high & ~first & 1) << 1);
            ml->t_low[j][l] = reach_low ? t : ml->t_low[j][l];
            ml->t_high[j][l] = reach_high ? t : ml->t_high[j][l];
            const omni_real beyond = OMNI_MUL(y - to, dir);
            const omni_lane_int further = live & (omni_lane_int)(beyond > ml->excursion[j][l]);
            ml->excursion[j][l] = further ? beyond : ml->excursion[j][l];
            const omni_real band = OMNI_MUL(OMNI_METRICS_SETTLING_BAND, omni_fabs(delta));
            const omni_lane_int inside = omni_fabs(y - to) <= band;
            const omni_lane_int enters = live & inside & (omni_lane_int)!ml->inside[j][l];
            cross[j][l] |= (enters & ~first & 1) << 2;
            ml->t_entered[j][l] = enters ? t : ml->t_entered[j][l];
            ml->inside[j][l] = live ? inside : ml->inside[j][l];
            ml->error_sum[j][l] = in_window ? ml->error_sum[j][l] + (setpoint[j][l] - y) : ml->error_sum[j][l];
            ml->prev_y[j][l] = on[l] ? y : y0;
        }
    }
    EACH_LANE(l) /* the crossings between the samples (metrics.c's segment_sample) */
    {
        for (int j = 0; j < 3; j++) {
            if (!cross[j][l])
                continue;
            const omni_real t = sig->t[l], t0 = prev_t[l], y0 = prev_y[j][l];
            const omni_real y = wheels_frame[l] ? sig->wheel[j][l] : sig->vel[j][l];
            const omni_real from = ml->from[j][l], to = ml->to[j][l], delta = to - from;
            const omni_real dir = delta > OMNI_R(0.0) ? OMNI_R(1.0) : OMNI_R(-1.0);
            const omni_real low = from + OMNI_MUL(OMNI_METRICS_RISE_LOW, delta);
            const omni_real high = from + OMNI_MUL(OMNI_METRICS_RISE_HIGH, delta);
            if (cross[j][l] & 1)
                ml->t_low[j][l] = crossing(t0, OMNI_MUL(y0 - low, dir), t, OMNI_MUL(y - low, dir));
            if (cross[j][l] & 2)
                ml->t_high[j][l] = crossing(t0, OMNI_MUL(y0 - high, dir), t, OMNI_MUL(y - high, dir));
            if (cross[j][l] & 4) {
                const omni_real band = OMNI_MUL(OMNI_METRICS_SETTLING_BAND, omni_fabs(delta));
                const omni_real edge = y0 > to ? to + band : to - band;
                ml->t_entered[j][l] = crossing(t0, y0 - edge, t, y - edge);
            }
        }
    }
}

OMNI_LANE_TARGETS
void omni_metrics_lanes_step(omni_metrics_lanes *restrict ml, const omni_model *const *m,
                             const omni_inputs *const *in, const omni_batch_signals *restrict sig, unsigned lanes)
{
    omni_lane_int on[OMNI_BATCH_LANES], wheels_frame[OMNI_BATCH_LANES];
    omni_lanes setpoint[3];
    EACH_LANE(l)
    {
        const int given = (lanes >> l) & 1u;
        const int frame = given && in[l]->frame == OMNI_FRAME_WHEELS ? OMNI_FRAME_WHEELS : OMNI_FRAME_LOCAL;
        if (given && ml->samples[l] == 0)
            ml->frame[l] = frame;
        on[l] = given && frame == ml->frame[l]; /* (a sample in another frame is ignored) */
        wheels_frame[l] = ml->frame[l] == OMNI_FRAME_WHEELS;
        for (int j = 0; j < 3; j++)
            setpoint[j][l] = given ? in[l]->setpoint[j] : OMNI_R(0.0);
    }
    lanes_reference(ml, sig, on);
    lanes_segments(ml, sig, on, wheels_frame, (const omni_lanes *)setpoint);
    LANES(l)
    {
        ml->window_samples[l] += on[l] & (omni_lane_int)(sig->t[l] >= ml->window_start[l]);
        WHEELS(i) {
            const omni_real slip = omni_fabs(sig->slip[i][l]), current = omni_fabs(sig->current[i][l]);
            const omni_lane_int slips = on[l] & (omni_lane_int)(slip > ml->peak_slip[i][l]);
            const omni_lane_int draws = on[l] & (omni_lane_int)(current > ml->peak_current[l]);
            ml->peak_slip[i][l] = slips ? slip : ml->peak_slip[i][l];
            ml->peak_current[l] = draws ? current : ml->peak_current[l];
        }
        /* the command held from t on, as a body velocity (the wheels frame's below) */
        AXES(j) ml->ref_body[j][l] = on[l] ? setpoint[j][l] : ml->ref_body[j][l];
        ml->prev_t[l] = on[l] ? sig->t[l] : ml->prev_t[l];
        ml->samples[l] += on[l];
    }
    EACH_LANE(l)
    {
        if (on[l] && wheels_frame[l]) {
            omni_real body[3];
            omni_forward_kinematics(m[l], in[l]->setpoint, body);
            for (int j = 0; j < 3; j++)
                ml->ref_body[j][l] = body[j];
        }
    }
}

/* SPDX-License-Identifier: MIT */
/* Metrics of a run from its trajectory (include/omnisim/metrics.h). */
#include <omnisim/metrics.h>

#include <string.h>

#include "metrics_parts.h"

void omni_metrics_init(omni_metrics_acc *acc, const omni_model *m, omni_real duration)
{
    memset(acc, 0, sizeof *acc);
    acc->frame = OMNI_FRAME_LOCAL;
    acc->axes = 3;
    /* Sample times are multiples of dt: half a step of slack keeps the sample at
     * 0.9 duration inside the window whatever the rounding. */
    acc->window_start = OMNI_MUL(OMNI_R(1.0) - OMNI_METRICS_STEADY_WINDOW, duration) - OMNI_MUL(OMNI_R(0.5), m->p.dt);
}

/* Advances the reference pose by dt under a body velocity held constant
 * (exact). trig caches cos and sin of the last midpoint heading: while the
 * command does not turn, every step has the same one. */
static void reference_advance(omni_real pose[3], const omni_real body[3], omni_real dt, omni_real trig[3])
{
    omni_real half = OMNI_MUL(OMNI_MUL(OMNI_R(0.5), body[2]), dt);
    omni_real mid = pose[2] + half;
    omni_real scale = OMNI_MUL(dt, sinc(half));
    if (!(omni_fabs(trig[0] - mid) <= OMNI_R(0.0)) ||
        !(OMNI_MUL(trig[1], trig[1]) + OMNI_MUL(trig[2], trig[2]) > OMNI_R(0.5))) {
        trig[0] = mid;
        trig[1] = omni_cos(mid);
        trig[2] = omni_sin(mid);
    }
    omni_real c = trig[1], sn = trig[2];
    pose[0] += OMNI_MUL(scale, OMNI_MUL(body[0], c) - OMNI_MUL(body[1], sn));
    pose[1] += OMNI_MUL(scale, OMNI_MUL(body[0], sn) + OMNI_MUL(body[1], c));
    pose[2] += OMNI_MUL(OMNI_R(2.0), half);
}

/* One sample y at time t in the open segment; first: the sample at the step itself. */
static void segment_sample(omni_metrics_segment *g, int first, omni_real t0, omni_real y0, omni_real t,
                           omni_real y)
{
    omni_real delta = g->to - g->from;
    omni_real dir = delta > OMNI_R(0.0) ? OMNI_R(1.0) : OMNI_R(-1.0);
    omni_real low = g->from + OMNI_MUL(OMNI_METRICS_RISE_LOW, delta);
    omni_real high = g->from + OMNI_MUL(OMNI_METRICS_RISE_HIGH, delta);
    if (g->t_low < OMNI_R(0.0) && OMNI_MUL(y - low, dir) >= OMNI_R(0.0))
        g->t_low = first ? t : crossing(t0, OMNI_MUL(y0 - low, dir), t, OMNI_MUL(y - low, dir));
    if (g->t_high < OMNI_R(0.0) && OMNI_MUL(y - high, dir) >= OMNI_R(0.0))
        g->t_high = first ? t : crossing(t0, OMNI_MUL(y0 - high, dir), t, OMNI_MUL(y - high, dir));
    omni_real beyond = OMNI_MUL(y - g->to, dir);
    if (beyond > g->excursion)
        g->excursion = beyond;
    omni_real band = OMNI_MUL(OMNI_METRICS_SETTLING_BAND, omni_fabs(delta));
    int inside = omni_fabs(y - g->to) <= band;
    if (inside && !g->inside) {
        if (first) {
            g->t_entered = t;
        } else {
            omni_real edge = y0 > g->to ? g->to + band : g->to - band;
            g->t_entered = crossing(t0, y0 - edge, t, y - edge);
        }
    }
    g->inside = inside;
}

/* One sample: its time t, and the outputs' arrays pose, vel, wheel, slip
 * and current with their values stride apart (1 in omni_outputs,
 * OMNI_BATCH_LANES in omni_batch_signals). */
static inline void sample(omni_metrics_acc *acc, const omni_model *m, const omni_inputs *in, const omni_real t,
                          const omni_real *pose, const omni_real *vel, const omni_real *wheel,
                          const omni_real *slip, const omni_real *current, const int stride)
{
    const int n = m->n;
    if (acc->samples == 0) {
        acc->frame = in->frame == OMNI_FRAME_WHEELS ? OMNI_FRAME_WHEELS : OMNI_FRAME_LOCAL;
        acc->axes = acc->frame == OMNI_FRAME_WHEELS ? n : 3;
    } else if ((in->frame == OMNI_FRAME_WHEELS ? OMNI_FRAME_WHEELS : OMNI_FRAME_LOCAL) != acc->frame) {
        return;
    }

    /* The reference pose catches up with t under the command held since the last sample. */
    if (acc->samples > 0)
        reference_advance(acc->ref_pose, acc->ref_body, t - acc->prev_t, acc->ref_trig);
    omni_real ex = pose[0] - acc->ref_pose[0], ey = pose[stride] - acc->ref_pose[1];
    omni_real dist2 = OMNI_MUL(ex, ex) + OMNI_MUL(ey, ey); /* the root only when it is a new worst */
    if (dist2 > OMNI_MUL(acc->path_error, acc->path_error))
        acc->path_error = omni_sqrt(dist2);

    /* Steps and their responses, per axis. */
    const int in_window = t >= acc->window_start;
    for (int j = 0; j < acc->axes; j++) {
        omni_real y = acc->frame == OMNI_FRAME_WHEELS ? wheel[j * stride] : vel[j * stride];
        omni_real sp = in->setpoint[j];
        omni_metrics_segment *g = &acc->seg[j];
        int first = 0;
        if (sp < acc->setpoint[j] || sp > acc->setpoint[j]) {
            fold_segment(g, &acc->rise[j], &acc->settling[j], &acc->overshoot[j], &acc->steps[j],
                         &acc->rise_missed[j], &acc->settle_missed[j]);
            segment_start(g, t, acc->setpoint[j], sp);
            acc->setpoint[j] = sp;
            first = 1;
        }
        if (g->active)
            segment_sample(g, first, acc->prev_t, acc->prev_y[j], t, y);
        if (in_window)
            acc->error_sum[j] += sp - y;
        acc->prev_y[j] = y;
    }
    if (in_window)
        acc->window_samples++;

    for (int i = 0; i < n; i++) {
        omni_real slip_i = omni_fabs(slip[i * stride]), current_i = omni_fabs(current[i * stride]);
        if (slip_i > acc->peak_slip[i])
            acc->peak_slip[i] = slip_i;
        if (current_i > acc->peak_current)
            acc->peak_current = current_i;
    }

    /* The command held from t on, as a body velocity. */
    if (acc->frame == OMNI_FRAME_WHEELS) {
        omni_forward_kinematics(m, in->setpoint, acc->ref_body);
    } else {
        for (int k = 0; k < 3; k++)
            acc->ref_body[k] = in->setpoint[k];
    }
    acc->prev_t = t;
    acc->samples++;
}

void omni_metrics_step(omni_metrics_acc *acc, const omni_model *m, const omni_inputs *in,
                       const omni_outputs *out)
{
    sample(acc, m, in, out->t, out->pose, out->vel, out->wheel, out->slip, out->current, 1);
}

void omni_metrics_step_lanes(omni_metrics_acc *const *acc, const omni_model *const *m,
                             const omni_inputs *const *in, const omni_batch_signals *sig, unsigned lanes)
{
    for (int l = 0; l < OMNI_BATCH_LANES; l++)
        if (lanes & (1u << l))
            sample(acc[l], m[l], in[l], sig->t[l], &sig->pose[0][l], &sig->vel[0][l], &sig->wheel[0][l],
                   &sig->slip[0][l], &sig->current[0][l], OMNI_BATCH_LANES);
}

void omni_metrics_finish(const omni_metrics_acc *acc, const omni_model *m, const omni_state *s,
                         omni_metrics *r)
{
    memset(r, 0, sizeof *r);
    r->frame = acc->frame;
    r->axes = acc->axes;
    r->wheels = m->n;
    for (int j = 0; j < acc->axes; j++) {
        omni_real rise = acc->rise[j], settling = acc->settling[j], overshoot = acc->overshoot[j];
        int steps = acc->steps[j], rise_missed = acc->rise_missed[j], settle_missed = acc->settle_missed[j];
        fold_segment(&acc->seg[j], &rise, &settling, &overshoot, &steps, &rise_missed, &settle_missed);
        r->rise_time[j] = steps == 0 || rise_missed ? OMNI_NAN : rise;
        r->settling_time[j] = steps == 0 || settle_missed ? OMNI_NAN : settling;
        r->overshoot[j] = steps == 0 ? OMNI_NAN : overshoot;
        r->steady_state_error[j] =
            acc->window_samples > 0 ? OMNI_DIV(acc->error_sum[j], omni_from_int(acc->window_samples)) : OMNI_NAN;
    }
    for (int i = 0; i < m->n; i++)
        r->peak_slip[i] = acc->peak_slip[i];
    r->path_error = acc->path_error;
    r->heading_drift = acc->samples > 0 ? s->pose[2] - acc->ref_pose[2] : OMNI_R(0.0);
    r->energy = s->energy.electrical;
    r->peak_current = acc->peak_current;
}

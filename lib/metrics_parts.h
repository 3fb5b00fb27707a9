/* SPDX-License-Identifier: MIT */
/* Parts of a run's metrics that the scalar accumulator (metrics.c) and the
 * lanes' (metrics_lanes.c) share, so that both compute the same numbers;
 * not part of the API. */
#ifndef OMNISIM_LIB_METRICS_PARTS_H
#define OMNISIM_LIB_METRICS_PARTS_H

#include <omnisim/metrics.h>

/* sin(x) / x, with its series near 0. */
static inline omni_real sinc(omni_real x)
{
    if (omni_fabs(x) < OMNI_R(1e-3))
        return OMNI_R(1.0) - OMNI_DIV(OMNI_MUL(x, x), OMNI_R(6.0));
    return OMNI_DIV(omni_sin(x), x);
}

/* Time at which a quantity going from p0 (t0) to p1 (t1) crosses 0. */
static inline omni_real crossing(omni_real t0, omni_real p0, omni_real t1, omni_real p1)
{
    omni_real span = p1 - p0;
    if (!(omni_fabs(span) > OMNI_R(0.0)))
        return t1;
    return t0 + OMNI_MUL(t1 - t0, omni_clamp(OMNI_DIV(-p0, span), OMNI_R(0.0), OMNI_R(1.0)));
}

/* Folds a segment into the worst-so-far values of its axis. */
static inline void fold_segment(const omni_metrics_segment *g, omni_real *rise, omni_real *settling,
                                omni_real *overshoot, int *steps, int *rise_missed, int *settle_missed)
{
    if (!g->active)
        return;
    omni_real size = omni_fabs(g->to - g->from);
    if (g->t_high >= OMNI_R(0.0) && g->t_low >= OMNI_R(0.0)) {
        omni_real r = g->t_high - g->t_low;
        *rise = *steps == 0 || r > *rise ? r : *rise;
    } else {
        *rise_missed = 1;
    }
    if (g->inside) {
        omni_real st = g->t_entered - g->t_step;
        *settling = *steps == 0 || st > *settling ? st : *settling;
    } else {
        *settle_missed = 1;
    }
    omni_real os = g->excursion > OMNI_R(0.0) ? OMNI_DIV(OMNI_MUL(OMNI_R(100.0), g->excursion), size) : OMNI_R(0.0);
    *overshoot = *steps == 0 || os > *overshoot ? os : *overshoot;
    (*steps)++;
}

static inline void segment_start(omni_metrics_segment *g, omni_real t, omni_real from, omni_real to)
{
    g->active = 1;
    g->t_step = t;
    g->from = from;
    g->to = to;
    g->t_low = OMNI_R(-1.0);
    g->t_high = OMNI_R(-1.0);
    g->excursion = OMNI_R(0.0);
    g->t_entered = t;
    g->inside = 0;
}

#endif

/* SPDX-License-Identifier: MIT */
/* The default integrator over a batch's lanes (omnisim/batch.h): the scheme of
 * integrate.c, ROS2 with its substep control, written once more as loops over
 * the lanes for the compiler to vectorise. */
#include <omnisim/model.h>

#include <string.h>

#include "contact.h"
#include "integrate.h"
#include "lanes.h"

#if OMNI_LANE_KERNEL /* (the fixed-point and MCU builds step a batch's lanes alone: batch.h) */

/* ---- the batch: the same scheme over OMNI_BATCH_LANES robots at once ----------
 *
 * Each statement below is the scalar kernel's for the common shape (three
 * wheels, quasi-static armature, the atan curve, speed mode without a current
 * limit), written as a loop over the lanes so that the compiler vectorises it;
 * the operations and their order are the scalar ones, so every lane rounds as
 * omni_integrate_ros2 does. The arctangent is omnisim's own (scalar.h),
 * evaluated for all lanes at once; libm (cos and sin for a large turn) is
 * called lane by lane, as the scalar step calls it. What is decided per lane
 * (a substep accepted or rejected, W factored again) is decided per lane: the
 * lanes run the same number of tries, and a lane that has finished its step
 * idles while the others end theirs. */

typedef omni_batch_w lane_w;

/* Every field of omni_batch_w is a row of one value per lane, all of one
 * size: lane l of a W is copied row by row. */
typedef char w_rows_are_lanes[sizeof(omni_lane_int) == sizeof(omni_real) &&
                                      sizeof(omni_batch_w) % sizeof(omni_lanes) == 0
                                  ? 1
                                  : -1];

void omni_lanes_w_copy(omni_batch_w *restrict to, const omni_batch_w *restrict from, int l)
{
    const size_t rows = sizeof(omni_batch_w) / sizeof(omni_lanes);
    unsigned char *dst = (unsigned char *)to;
    const unsigned char *src = (const unsigned char *)from;
    for (size_t r = 0; r < rows; r++) {
        const size_t at = r * sizeof(omni_lanes) + (size_t)l * sizeof(omni_real);
        memcpy(dst + at, src + at, sizeof(omni_real));
    }
}

OMNI_LANE_TARGETS
void omni_lanes_w_gather(lane_w *restrict w, const omni_batch *b, omni_state *const *s,
                         const omni_inputs *const *in, unsigned active)
{
    static const omni_w_cache idle; /* for the lanes not stepping: any finite W */
    static const omni_inputs idle_inputs;
    const omni_w_cache *cache[OMNI_BATCH_LANES];
    EACH_LANE(l)
    {
        const int on = (active >> l) & 1u;
        cache[l] = on ? &s[l]->w_cache : &idle;
        const omni_inputs *lane_in = on ? in[l] : &idle_inputs;
        const omni_model *m = on ? b->model[l] : b->model[0];
        w->same_model[l] = cache[l]->drives == omni_drive_key(lane_in, 3) && cache[l]->model_key == m->jacobian_key;
        w->invertible[l] = cache[l]->invertible;
    }
    /* field by field over the lanes (loads through the lanes' pointers, for
     * the vectoriser) */
    LANES(l)
    {
        const omni_w_cache *c = cache[l];
        AXES(a) AXES(k) {
            w->s_inv[a][k][l] = c->w.s_inv[a][k];
            w->b[a][k][l] = c->w.b[a][k];
            w->c[a][k][l] = c->w.c[a][k];
        }
    }
    LANES(l)
    {
        const omni_w_cache *c = cache[l];
        WHEELS(i) {
            w->d00[i][l] = c->w.d_inv[i][0][0];
            w->stiffness[i][l] = c->stiffness[i];
            w->stiffness_drift[i][l] = c->stiffness_drift[i];
            w->du_dw[i][l] = c->du_dw[i];
            w->vel[i][l] = c->vel[i];
        }
        w->g[l] = c->g;
        w->vel_drift[l] = c->vel_drift;
    }
}

/* w_solve_kernel over the rows z[0..5] (vx, vy, omega, w_1..3) of each lane
 * whose W is invertible; the others keep z. */
OMNI_KERNEL void lane_w_solve(const lane_w *restrict w, omni_lanes *restrict z)
{
    omni_lanes out[6];
    LANES(l)
    {
        const omni_real tw0 = OMNI_MUL(w->d00[0][l], z[3][l]), tw1 = OMNI_MUL(w->d00[1][l], z[4][l]);
        const omni_real tw2 = OMNI_MUL(w->d00[2][l], z[5][l]);
        omni_real rb0 = z[0][l], rb1 = z[1][l], rb2 = z[2][l];
        rb0 -= OMNI_MUL(w->b[0][0][l], tw0);
        rb1 -= OMNI_MUL(w->b[1][0][l], tw0);
        rb2 -= OMNI_MUL(w->b[2][0][l], tw0);
        rb0 -= OMNI_MUL(w->b[0][1][l], tw1);
        rb1 -= OMNI_MUL(w->b[1][1][l], tw1);
        rb2 -= OMNI_MUL(w->b[2][1][l], tw1);
        rb0 -= OMNI_MUL(w->b[0][2][l], tw2);
        rb1 -= OMNI_MUL(w->b[1][2][l], tw2);
        rb2 -= OMNI_MUL(w->b[2][2][l], tw2);
        const omni_real x0 = OMNI_MUL(w->s_inv[0][0][l], rb0) + OMNI_MUL(w->s_inv[0][1][l], rb1) +
                             OMNI_MUL(w->s_inv[0][2][l], rb2);
        const omni_real x1 = OMNI_MUL(w->s_inv[1][0][l], rb0) + OMNI_MUL(w->s_inv[1][1][l], rb1) +
                             OMNI_MUL(w->s_inv[1][2][l], rb2);
        const omni_real x2 = OMNI_MUL(w->s_inv[2][0][l], rb0) + OMNI_MUL(w->s_inv[2][1][l], rb1) +
                             OMNI_MUL(w->s_inv[2][2][l], rb2);
        const omni_real w0 = tw0 - OMNI_MUL(w->d00[0][l], OMNI_MUL(w->c[0][0][l], x0) + OMNI_MUL(w->c[0][1][l], x1) +
                                                              OMNI_MUL(w->c[0][2][l], x2));
        const omni_real w1 = tw1 - OMNI_MUL(w->d00[1][l], OMNI_MUL(w->c[1][0][l], x0) + OMNI_MUL(w->c[1][1][l], x1) +
                                                              OMNI_MUL(w->c[1][2][l], x2));
        const omni_real w2 = tw2 - OMNI_MUL(w->d00[2][l], OMNI_MUL(w->c[2][0][l], x0) + OMNI_MUL(w->c[2][1][l], x1) +
                                                              OMNI_MUL(w->c[2][2][l], x2));
        out[0][l] = x0;
        out[1][l] = x1;
        out[2][l] = x2;
        out[3][l] = w0;
        out[4][l] = w1;
        out[5][l] = w2;
    }
    LANES(l)
    {
        ROWS(k, 0, 6) z[k][l] = w->invertible[l] ? out[k][l] : z[k][l];
    }
}

/* omni_w_refactor of the batch's shape for every lane at once: the
 * operations of omni_jacobian_eval (every wheel in speed mode, dU/dw 0),
 * omni_w_factor and invert3, and the drifts, in their order, so that a lane's
 * factors are the scalar ones bit for bit. regular[l]: lane l's blocks and
 * Schur complement passed the scalar code's invertibility tests (a lane that
 * fails them is factored by the scalar code, which leaves a singular W as it
 * does). */
typedef struct {
    omni_lanes s_inv[3][3], b[3][3], c[3][3], d_inv[3][2][2], stiffness[3], stiffness_drift[3], vel_drift;
    omni_lane_int regular[OMNI_BATCH_LANES];
} lane_factors;

OMNI_KERNEL void lane_w_factor(const omni_batch *restrict bt, omni_lanes *restrict y, const omni_lanes *restrict normal,
                               const omni_lane_eval *restrict aux, const omni_lanes g, lane_factors *restrict f)
{
    /* omni_jacobian_eval; one loop over the lanes per stage, each small
     * enough for the vectoriser */
    omni_lanes body[3][3], body_wheel[3][3], wheel_body[3][3], ww[3], schur[3][3];
    LANES(l)
    {
        const omni_real v0 = y[Y_VEL][l], v1 = y[Y_VEL + 1][l], v2 = y[Y_VEL + 2][l];
        AXES(a) AXES(c) body[a][c][l] = a < 2 && c < 2 ? bt->jac_roller[a][c][l] : OMNI_R(0.0);
        body[0][1][l] += v2;
        body[0][2][l] += v1;
        body[1][0][l] -= v2;
        body[1][2][l] -= v0;
    }
    LANES(l)
    {
        const omni_real gl = g[l];
        WHEELS(i) {
            const omni_real D = OMNI_MUL(-aux->dmu[i][l], normal[i][l]);
            AXES(a) {
                AXES(c) body[a][c][l] += OMNI_MUL(D, bt->jb[i][a][c][l]);
                body_wheel[a][i][l] = OMNI_MUL(D, bt->jbw[i][a][l]);
                wheel_body[i][a][l] = OMNI_MUL(D, bt->jwb[i][a][l]);
            }
            const omni_real dU = OMNI_R(0.0) - bt->emf_k[l];
            const omni_real wheel = OMNI_MUL(D, bt->jww[i][l]) - bt->dw_dw[i][l];
            ww[i][l] = wheel + OMNI_MUL(OMNI_MUL(bt->dw_di[i][l], dU), bt->inv_resistance[l]);
            /* omni_w_refactor's record of it */
            const omni_real sigma = bt->w_weight[i][l];
            f->stiffness[i][l] = D;
            f->stiffness_drift[i][l] = OMNI_DIV(
                OMNI_MUL(ROS2_W_DRIFT, OMNI_R(1.0) + OMNI_MUL(OMNI_MUL(gl, omni_fabs(D)), sigma)), OMNI_MUL(gl, sigma));
        }
        f->vel_drift[l] = OMNI_DIV(ROS2_W_DRIFT, gl);
    }
    /* omni_w_factor (wi = iw = ii = 0 without inductance) */
    LANES(l)
    {
        const omni_real gl = g[l];
        AXES(a) AXES(c) schur[a][c][l] = (a == c ? OMNI_R(1.0) : OMNI_R(0.0)) - OMNI_MUL(gl, body[a][c][l]);
        omni_lane_int regular = 1;
        WHEELS(i) {
            const omni_real d00 = OMNI_R(1.0) - OMNI_MUL(gl, ww[i][l]), d01 = OMNI_MUL(-gl, OMNI_R(0.0));
            const omni_real d10 = OMNI_MUL(-gl, OMNI_R(0.0)), d11 = OMNI_R(1.0) - OMNI_MUL(gl, OMNI_R(0.0));
            const omni_real det = OMNI_MUL(d00, d11) - OMNI_MUL(d01, d10);
            regular &= omni_fabs(det) > OMNI_R(0.0);
            const omni_real inv00 = OMNI_DIV(d11, det);
            f->d_inv[i][0][0][l] = inv00;
            f->d_inv[i][0][1][l] = OMNI_DIV(-d01, det);
            f->d_inv[i][1][0][l] = OMNI_DIV(-d10, det);
            f->d_inv[i][1][1][l] = OMNI_DIV(d00, det);
            AXES(a) {
                f->b[a][i][l] = OMNI_MUL(-gl, body_wheel[a][i][l]);
                f->c[i][a][l] = OMNI_MUL(-gl, wheel_body[i][a][l]);
            }
            AXES(a) AXES(c) schur[a][c][l] -= OMNI_MUL(OMNI_MUL(f->b[a][i][l], inv00), f->c[i][c][l]);
        }
        f->regular[l] = regular;
    }
    /* invert3 */
    LANES(l)
    {
#define M(a, c) schur[a][c][l]
        const omni_real c00 = OMNI_MUL(M(1, 1), M(2, 2)) - OMNI_MUL(M(1, 2), M(2, 1));
        const omni_real c01 = OMNI_MUL(M(1, 2), M(2, 0)) - OMNI_MUL(M(1, 0), M(2, 2));
        const omni_real c02 = OMNI_MUL(M(1, 0), M(2, 1)) - OMNI_MUL(M(1, 1), M(2, 0));
        const omni_real det = OMNI_MUL(M(0, 0), c00) + OMNI_MUL(M(0, 1), c01) + OMNI_MUL(M(0, 2), c02);
        f->regular[l] &= (omni_fabs(det) > OMNI_R(0.0)) & (omni_isfinite(det) != 0); /* (C99: "nonzero") */
        const omni_real r = OMNI_DIV(OMNI_R(1.0), det);
        f->s_inv[0][0][l] = OMNI_MUL(c00, r);
        f->s_inv[1][0][l] = OMNI_MUL(c01, r);
        f->s_inv[2][0][l] = OMNI_MUL(c02, r);
        f->s_inv[0][1][l] = OMNI_MUL(OMNI_MUL(M(0, 2), M(2, 1)) - OMNI_MUL(M(0, 1), M(2, 2)), r);
        f->s_inv[1][1][l] = OMNI_MUL(OMNI_MUL(M(0, 0), M(2, 2)) - OMNI_MUL(M(0, 2), M(2, 0)), r);
        f->s_inv[2][1][l] = OMNI_MUL(OMNI_MUL(M(0, 1), M(2, 0)) - OMNI_MUL(M(0, 0), M(2, 1)), r);
        f->s_inv[0][2][l] = OMNI_MUL(OMNI_MUL(M(0, 1), M(1, 2)) - OMNI_MUL(M(0, 2), M(1, 1)), r);
        f->s_inv[1][2][l] = OMNI_MUL(OMNI_MUL(M(0, 2), M(1, 0)) - OMNI_MUL(M(0, 0), M(1, 2)), r);
        f->s_inv[2][2][l] = OMNI_MUL(OMNI_MUL(M(0, 0), M(1, 1)) - OMNI_MUL(M(0, 1), M(1, 0)), r);
#undef M
    }
}

/* The fresh factors into w for the lanes keep[l], as lane_w_gather would
 * read them back from the caches lane_w_store fills. */
OMNI_KERNEL void lane_w_keep(lane_w *restrict w, const lane_factors *restrict f, const omni_lane_int *keep,
                             omni_lanes *restrict y, const omni_lanes g)
{
    LANES(l)
    {
        const omni_lane_int k = keep[l];
        AXES(a) AXES(c) {
            w->s_inv[a][c][l] = k ? f->s_inv[a][c][l] : w->s_inv[a][c][l];
            w->b[a][c][l] = k ? f->b[a][c][l] : w->b[a][c][l];
            w->c[a][c][l] = k ? f->c[a][c][l] : w->c[a][c][l];
        }
    }
    LANES(l)
    {
        const omni_lane_int k = keep[l];
        WHEELS(i) {
            w->d00[i][l] = k ? f->d_inv[i][0][0][l] : w->d00[i][l];
            w->stiffness[i][l] = k ? f->stiffness[i][l] : w->stiffness[i][l];
            w->stiffness_drift[i][l] = k ? f->stiffness_drift[i][l] : w->stiffness_drift[i][l];
            w->du_dw[i][l] = k ? OMNI_R(0.0) : w->du_dw[i][l];
            w->vel[i][l] = k ? y[Y_VEL + i][l] : w->vel[i][l];
        }
        w->g[l] = k ? g[l] : w->g[l];
        w->vel_drift[l] = k ? f->vel_drift[l] : w->vel_drift[l];
        w->invertible[l] = k ? 1 : w->invertible[l];
        w->same_model[l] = k ? 1 : w->same_model[l];
    }
}

/* Lane l's fresh factors into its cache, as omni_w_refactor records them. */
OMNI_KERNEL void lane_w_store(const lane_factors *restrict f, int l, const omni_model *m, omni_real g,
                              omni_lanes *restrict y, const omni_inputs *in, omni_w_cache *restrict c)
{
    for (int a = 0; a < 3; a++)
        for (int k = 0; k < 3; k++) {
            c->w.s_inv[a][k] = f->s_inv[a][k][l];
            c->w.b[a][k] = f->b[a][k][l];
            c->w.c[a][k] = f->c[a][k][l];
        }
    for (int i = 0; i < 3; i++) {
        for (int r = 0; r < 2; r++)
            for (int k = 0; k < 2; k++)
                c->w.d_inv[i][r][k] = f->d_inv[i][r][k][l];
        c->stiffness[i] = f->stiffness[i][l];
        c->stiffness_drift[i] = f->stiffness_drift[i][l];
        c->du_dw[i] = OMNI_R(0.0);
        c->vel[i] = y[Y_VEL + i][l];
    }
    c->invertible = 1;
    c->factorizations++;
    c->g = g;
    c->model_key = m->jacobian_key;
    c->drives = omni_drive_key(in, 3);
    c->vel_drift = f->vel_drift[l];
}

/* trig_turned lane by lane: the series where the turn is small, libm where not. */
OMNI_KERNEL void lane_trig_turned(omni_lanes c, omni_lanes sn, const omni_lanes theta_new, const omni_lanes delta)
{
    omni_lanes nc, ns;
    omni_lane_int large_l[OMNI_BATCH_LANES], large = 0;
    LANES(l)
    {
        const omni_real d = delta[l], d2 = OMNI_MUL(d, d);
        const omni_real sd = d - OMNI_MUL(OMNI_MUL(d, d2), OMNI_R(1.0 / 6.0) - OMNI_MUL(d2, OMNI_R(1.0 / 120.0)));
        const omni_real cd = OMNI_R(1.0) -
                             OMNI_MUL(d2, OMNI_R(0.5) - OMNI_MUL(d2, OMNI_R(1.0 / 24.0) - OMNI_MUL(d2, OMNI_R(1.0 / 720.0))));
        const omni_real cc = OMNI_MUL(c[l], cd) - OMNI_MUL(sn[l], sd), ss = OMNI_MUL(sn[l], cd) + OMNI_MUL(c[l], sd);
        const omni_real f = OMNI_R(1.5) - OMNI_MUL(OMNI_R(0.5), OMNI_MUL(cc, cc) + OMNI_MUL(ss, ss));
        nc[l] = OMNI_MUL(cc, f);
        ns[l] = OMNI_MUL(ss, f);
        large_l[l] = !(omni_fabs(d) < OMNI_R(0.005));
    }
    EACH_LANE(l) large |= large_l[l];
    if (large)
        EACH_LANE(l) if (!(omni_fabs(delta[l]) < OMNI_R(0.005)))
        {
            nc[l] = omni_cos(theta_new[l]);
            ns[l] = omni_sin(theta_new[l]);
        }
    LANES(l)
    {
        c[l] = nc[l];
        sn[l] = ns[l];
    }
}

/* The atan curve's angles atan(ks) of the three wheels, for every lane at
 * once: omnisim's own atan (anchor NULL), or atan_near's series from the
 * anchor's angles where it holds and the own atan where not (both computed,
 * one kept: the lane's value is the scalar step's). */
OMNI_KERNEL void lane_curve_angles(const omni_batch *restrict b, omni_lanes *restrict ks,
                                   const omni_lane_eval *restrict anchor, omni_lanes *restrict angle)
{
    if (anchor == NULL) {
        LANES(l)
        {
            WHEELS(i) angle[i][l] = omni_atan(ks[i][l]);
        }
    } else {
        LANES(l)
        {
            WHEELS(i) {
                const omni_real x = ks[i][l], x0 = OMNI_MUL(b->friction_k[l], anchor->slip[i][l]);
                const omni_real p = OMNI_R(1.0) + OMNI_MUL(x, x0);
                const omni_real z = OMNI_DIV(x - x0, p);
                const omni_real near = anchor->curve_angle[i][l] + atan_series(z), far = omni_atan(x);
                angle[i][l] = ((p > OMNI_R(0.5)) & (omni_fabs(z) < ATAN_SERIES_LIMIT)) ? near : far;
            }
        }
    }
}

/* rhs_kernel of the batch's shape, lane by lane (anchor: atan_near from its
 * angles, or NULL: omni_atan). Three passes over the lanes, each one loop
 * whose body is a lane's whole computation, so that the vectorised body keeps
 * its values in registers: the slips, the curve's angles (omni_atan, or the
 * series of atan_near and omni_atan where it does not hold), then the
 * forces, the drive train and the rigid body. */
OMNI_KERNEL void lane_rhs(const omni_batch *restrict b, omni_lanes *restrict y, const omni_lanes hc,
                          const omni_lanes hs, omni_lanes *restrict u, omni_lanes *restrict ext,
                          const omni_lanes *restrict normal, omni_lanes *restrict dy, omni_lane_eval *restrict aux,
                          const omni_lane_eval *restrict anchor)
{
    omni_lanes ks[3], angle[3];
    LANES(l)
    {
        const omni_real v0 = y[Y_VEL][l], v1 = y[Y_VEL + 1][l], v2 = y[Y_VEL + 2][l], k = b->friction_k[l];
        WHEELS(i) {
            const omni_real s = OMNI_MUL(b->dir[i][0][l], v0) + OMNI_MUL(b->dir[i][1][l], v1) +
                                OMNI_MUL(b->dir[i][2][l], v2) - OMNI_MUL(b->radius[i][l], y[Y_WHEEL + i][l]);
            aux->slip[i][l] = s;
            ks[i][l] = OMNI_MUL(k, s);
        }
    }
    lane_curve_angles(b, ks, anchor, angle);
    LANES(l)
    {
        const omni_real v0 = y[Y_VEL][l], v1 = y[Y_VEL + 1][l], v2 = y[Y_VEL + 2][l];
        omni_real q0 = ext[0][l], q1 = ext[1][l], q2 = ext[2][l];
        omni_real p_slip = OMNI_R(0.0), p_el = OMNI_R(0.0), p_cu = OMNI_R(0.0), p_gear = OMNI_R(0.0);
        omni_real p_bear = OMNI_R(0.0);
        omni_lane_int flags = 0;
        WHEELS(i) { /* contact and friction */
            const omni_real c = b->fric_c[i][l], k = b->friction_k[l], x = ks[i][l];
            const omni_real mu = OMNI_MUL(c, angle[i][l]);
            aux->curve_angle[i][l] = angle[i][l];
            aux->mu[i][l] = mu;
            aux->dmu[i][l] = OMNI_DIV(OMNI_MUL(c, k), OMNI_R(1.0) + OMNI_MUL(x, x));
            flags |= (omni_lane_int)((omni_fabs(mu) >= b->slipping_mu[i][l]) & (b->slipping_mu[i][l] > OMNI_R(0.0))) *
                     (omni_lane_int)OMNI_FLAG_SLIPPING;
            const omni_real v_r = OMNI_MUL(b->roll[i][0][l], v0) + OMNI_MUL(b->roll[i][1][l], v1);
            const omni_real roller = OMNI_MUL(-b->roller_damping[l], v_r);
            aux->roller[i][l] = roller;
            q0 += OMNI_MUL(roller, b->roll[i][0][l]);
            q1 += OMNI_MUL(roller, b->roll[i][1][l]);
            p_slip -= OMNI_MUL(roller, v_r);
        }
        WHEELS(i) {
            /* traction */
            const omni_real F = OMNI_MUL(-aux->mu[i][l], normal[i][l]);
            aux->force[i][l] = F;
            q0 += OMNI_MUL(F, b->dir[i][0][l]);
            q1 += OMNI_MUL(F, b->dir[i][1][l]);
            q2 += OMNI_MUL(F, b->dir[i][2][l]);
            p_slip -= OMNI_MUL(F, aux->slip[i][l]);
            /* the drive train in speed mode without a current limit */
            const omni_real wheel = y[Y_WHEEL + i][l], emf = OMNI_MUL(b->emf_k[l], wheel);
            const omni_real U = omni_clamp(u[i][l], -b->supply[l], b->supply[l]);
            const omni_real I = OMNI_MUL(U - emf, b->inv_resistance[l]);
            aux->voltage[i][l] = U;
            aux->current[i][l] = I;
            dy[Y_WHEEL + i][l] =
                OMNI_MUL(b->dw_di[i][l], I) - OMNI_MUL(b->dw_df[i][l], F) - OMNI_MUL(b->dw_dw[i][l], wheel);
            dy[Y_CURRENT(3) + i][l] = OMNI_R(0.0);
            dy[Y_ANGLE(3) + i][l] = OMNI_MUL(b->gear_ratio[l], wheel);
            p_el += OMNI_MUL(U, I);
            p_cu += OMNI_MUL(OMNI_MUL(b->resistance[l], I), I);
            p_gear += OMNI_MUL(OMNI_MUL(b->gear_loss[l], I), wheel);
            p_bear += OMNI_MUL(OMNI_MUL(b->damping[i][l], wheel), wheel);
        }
        /* rigid body and energy rates */
        const omni_real a0 = OMNI_MUL(q0, b->inv_mass[l]), a1 = OMNI_MUL(q1, b->inv_mass[l]);
        const omni_real a2 = OMNI_MUL(q2, b->inv_inertia[l]);
        aux->accel[0][l] = a0;
        aux->accel[1][l] = a1;
        aux->accel[2][l] = a2;
        dy[Y_POSE][l] = OMNI_MUL(v0, hc[l]) - OMNI_MUL(v1, hs[l]);
        dy[Y_POSE + 1][l] = OMNI_MUL(v0, hs[l]) + OMNI_MUL(v1, hc[l]);
        dy[Y_POSE + 2][l] = v2;
        dy[Y_VEL][l] = a0 + OMNI_MUL(v2, v1);
        dy[Y_VEL + 1][l] = a1 - OMNI_MUL(v2, v0);
        dy[Y_VEL + 2][l] = a2;
        omni_lanes *e = &dy[Y_ENERGY(3)];
        e[E_electrical][l] = p_el;
        e[E_copper][l] = p_cu;
        e[E_gear][l] = p_gear;
        e[E_bearing][l] = p_bear;
        e[E_slip][l] = p_slip;
        e[E_external][l] = OMNI_MUL(ext[0][l], v0) + OMNI_MUL(ext[1][l], v1) + OMNI_MUL(ext[2][l], v2);
        aux->power[l] = p_el;
        aux->flags[l] = flags;
    }
}

/* Lane l's y and signals as the scalar code holds them (for w_refactor). */
OMNI_KERNEL void lane_unstripe(omni_lanes *restrict y, const omni_lane_eval *restrict aux,
                               const omni_lanes *restrict normal, int l, omni_real *restrict y_l,
                               omni_eval *restrict aux_l)
{
    for (int k = 0; k < LANE_ROWS; k++)
        y_l[k] = y[k][l];
    omni_lanes_eval_of(aux, normal, l, aux_l);
}

/* ros2_error_norm and knee_change of lane_try's substep, lane by lane: err
 * the largest scaled error or knee criterion, NaN where one is not finite,
 * 1e30 where W is singular. */
OMNI_KERNEL void lane_error(const omni_batch *restrict b, omni_lanes *restrict y, omni_lanes *restrict e,
                            omni_lanes *restrict incr, const lane_w *restrict w, const omni_lanes *restrict normal,
                            const omni_lane_eval *restrict aux, omni_lanes err)
{
    /* ros2_error_norm of the estimate e (h half (k1 + k2) on the velocity block) */
    omni_lanes poison;
    lane_w_solve(w, e);
    LANES(l)
    {
        err[l] = OMNI_R(0.0);
        poison[l] = OMNI_R(0.0);
    }
    LANES(l)
    {
        ROWS(k, Y_VEL, Y_CURRENT(3)) {
            const omni_real tol = k < Y_WHEEL ? ROS2_ATOL_BODY : ROS2_ATOL_WHEEL;
            const omni_real r = OMNI_DIV(omni_fabs(e[k - Y_VEL][l]), tol + OMNI_MUL(ROS2_RTOL, omni_fabs(y[k][l])));
            err[l] = r > err[l] ? r : err[l];
            poison[l] = omni_poison(poison[l], r);
        }
    }
    /* knee_change */
    for (int i = 0; i < 3; i++)
        LANES(l)
        {
            const omni_real v0 = y[Y_VEL][l] + incr[Y_VEL][l], v1 = y[Y_VEL + 1][l] + incr[Y_VEL + 1][l];
            const omni_real v2 = y[Y_VEL + 2][l] + incr[Y_VEL + 2][l];
            const omni_real s1 = OMNI_MUL(b->dir[i][0][l], v0) + OMNI_MUL(b->dir[i][1][l], v1) +
                                 OMNI_MUL(b->dir[i][2][l], v2) -
                                 OMNI_MUL(b->radius[i][l], y[Y_WHEEL + i][l] + incr[Y_WHEEL + i][l]);
            const omni_real a0 = omni_fabs(aux->slip[i][l]) + b->knee_slip[l], a1 = omni_fabs(s1) + b->knee_slip[l];
            const omni_real hi = a0 > a1 ? a0 : a1, lo = a0 > a1 ? a1 : a0;
            omni_real change = OMNI_DIV(hi - lo, OMNI_MUL(lo, ROS2_CHORD_RATIO - OMNI_R(1.0)));
            change = normal[i][l] > OMNI_R(0.0) ? change : OMNI_R(0.0);
            err[l] = change > err[l] ? change : err[l];
            poison[l] = omni_poison(poison[l], change);
        }
    LANES(l) err[l] = omni_poisoned(poison[l]) ? OMNI_NAN : (w->invertible[l] ? err[l] : OMNI_R(1e30));
}

/* w_still_serves lane by lane at y with the signals aux and the substeps'
 * g; where W does not serve an active lane, W factored anew for every lane at
 * once and kept for those lanes (in w and their caches), or, where it comes
 * out irregular, factored by the scalar code as the lane alone would be. */
OMNI_KERNEL void lane_w_refresh(const omni_batch *restrict b, omni_lanes *restrict y,
                                const omni_lanes *restrict normal, const omni_inputs *const *in,
                                omni_state *const *s, unsigned active, const omni_lane_eval *restrict aux,
                                const omni_lanes g, lane_w *restrict w)
{
    omni_lane_int serves[OMNI_BATCH_LANES];
    LANES(l)
    {
        omni_lane_int ok = omni_fabs(w->g[l] - g[l]) <= OMNI_MUL(OMNI_R(1e-12), g[l]);
        for (int a = 0; a < 3; a++)
            ok &= !(omni_fabs(y[Y_VEL + a][l] - w->vel[a][l]) > w->vel_drift[l]);
        for (int i = 0; i < 3; i++) {
            const omni_real D = OMNI_MUL(-aux->dmu[i][l], normal[i][l]);
            ok &= !(omni_fabs(D - w->stiffness[i][l]) > w->stiffness_drift[i][l]);
            ok &= !(omni_fabs(OMNI_R(0.0) - w->du_dw[i][l]) > OMNI_R(0.0));
        }
        serves[l] = ok;
    }
    unsigned stale = 0u;
    EACH_LANE(l) stale |= (unsigned)(!(serves[l] && w->same_model[l])) << l;
    stale &= active;
    if (stale == 0u)
        return;
    lane_factors fresh;
    lane_w_factor(b, y, normal, aux, g, &fresh);
    omni_lane_int keep[OMNI_BATCH_LANES];
    EACH_LANE(l) keep[l] = (omni_lane_int)((stale >> l) & 1u) & fresh.regular[l];
    lane_w_keep(w, &fresh, keep, y, g);
    unsigned alone = 0u;
    EACH_LANE(l) if (stale & (1u << l))
    {
        omni_w_cache *cache = &s[l]->w_cache;
        if (keep[l]) {
            lane_w_store(&fresh, l, b->model[l], g[l], y, in[l], cache);
        } else {
            omni_eval aux_l;
            omni_real y_l[LANE_ROWS];
            lane_unstripe(y, aux, normal, l, y_l, &aux_l);
            omni_w_refactor(b->model[l], cache, g[l], y_l, in[l], omni_drive_key(in[l], 3), &aux_l);
            alone |= 1u << l;
        }
    }
    /* the scalar code's factors of those lanes into w, the other lanes' left
     * as they are (a held batch keeps w from step to step, also of lanes
     * done or idle in this one) */
    if (alone != 0u) {
        lane_w again;
        omni_lanes_w_gather(&again, b, s, in, alone);
        EACH_LANE(l) if (alone & (1u << l))
            omni_lanes_w_copy(w, &again, l);
    }
}

/* ros2_try for every lane: incr and the error norm err per lane, aux the
 * signals at y; W (in w) is checked and factored again for the lanes in
 * active only. */
OMNI_KERNEL void lane_try(const omni_batch *restrict b, omni_lanes *restrict y, const omni_lanes hc,
                          const omni_lanes hs, omni_lanes *restrict incr, omni_lanes *restrict u,
                          omni_lanes *restrict ext, const omni_lanes *restrict normal,
                          const omni_inputs *const *in, const omni_lanes h,
                          omni_state *const *s, unsigned active, lane_w *restrict w,
                          omni_lane_eval *restrict aux, omni_lanes err)
{
    omni_lanes k1[LANE_ROWS], y2[LANE_ROWS], e[6], g, half, c2, s2, th2, dth;
    omni_lanes *k2 = incr; /* (the second stage formed where its increment goes: 1.5 kB less of
                            * the kernel's data in the cache, 1 % faster) */
    omni_lane_eval aux2;

    lane_rhs(b, y, hc, hs, u, ext, normal, k1, aux, NULL);
    /* the gamma of each lane's substep, from its stiffest mode (ros2_try) */
    LANES(l)
    {
        omni_real rate = OMNI_R(0.0);
        WHEELS(i) {
            const omni_real r = ros2_wheel_rate(aux->dmu[i][l], normal[i][l], b->w_weight[i][l]);
            rate = r > rate ? r : rate;
        }
        const int small = ros2_small_gamma(OMNI_MUL(h[l], rate), h[l], w->g[l]);
        g[l] = OMNI_MUL(small ? ROS2_GAMMA_SMALL : ROS2_GAMMA_LARGE, h[l]);
        half[l] = ros2_estimate_half(small);
    }
    lane_w_refresh(b, y, normal, in, s, active, aux, g, w);
    lane_w_solve(w, &k1[Y_VEL]);

    LANES(l)
    {
        th2[l] = y[Y_POSE + 2][l] + OMNI_MUL(h[l], k1[Y_POSE + 2][l]);
        dth[l] = th2[l] - y[Y_POSE + 2][l];
        y2[Y_POSE + 2][l] = th2[l];
        c2[l] = hc[l];
        s2[l] = hs[l];
    }
    LANES(l)
    {
        ROWS(k, Y_VEL, Y_CURRENT(3)) y2[k][l] = y[k][l] + OMNI_MUL(h[l], k1[k][l]);
    }
    lane_trig_turned(c2, s2, th2, dth);
    lane_rhs(b, y2, c2, s2, u, ext, normal, k2, &aux2, aux);
    LANES(l)
    {
        ROWS(k, Y_VEL, Y_CURRENT(3)) k2[k][l] -= OMNI_MUL(OMNI_R(2.0), k1[k][l]);
    }
    lane_w_solve(w, &k2[Y_VEL]);

    LANES(l)
    {
        ROWS(k, 0, 6) e[k][l] = OMNI_MUL(OMNI_MUL(h[l], half[l]), k1[Y_VEL + k][l] + k2[Y_VEL + k][l]);
    }
    LANES(l)
    {
        ROWS(k, 0, Y_VEL) incr[k][l] = OMNI_MUL(OMNI_MUL(h[l], OMNI_R(0.5)), k1[k][l] + k2[k][l]);
        ROWS(k, Y_VEL, Y_CURRENT(3))
        incr[k][l] = OMNI_MUL(h[l], OMNI_MUL(OMNI_R(1.5), k1[k][l]) + OMNI_MUL(OMNI_R(0.5), k2[k][l]));
        ROWS(k, Y_CURRENT(3), Y_ANGLE(3)) incr[k][l] = OMNI_R(0.0);
        ROWS(k, Y_ANGLE(3), LANE_ROWS) incr[k][l] = OMNI_MUL(OMNI_MUL(h[l], OMNI_R(0.5)), k1[k][l] + k2[k][l]);
    }

    lane_error(b, y, e, incr, w, normal, aux, err);
}

OMNI_LANE_TARGETS
unsigned omni_lanes_sane(const omni_lanes *restrict y)
{
    omni_lane_int ok[OMNI_BATCH_LANES];
    LANES(l)
    {
        omni_lane_int all = 1;
        ROWS(k, 0, LANE_ROWS) all &= omni_fabs(y[k][l]) <= absurd_row(k, 3);
        ok[l] = all;
    }
    unsigned lanes = 0u;
    EACH_LANE(l) lanes |= (unsigned)ok[l] << l;
    return lanes;
}

OMNI_LANE_TARGETS
void omni_integrate_ros2_lanes(const omni_batch *restrict b, omni_lanes *restrict y, omni_lanes *restrict u,
                               omni_lanes *restrict ext, const omni_lanes *restrict normal,
                               const omni_inputs *const *in, omni_state *const *s,
                               unsigned active, omni_lane_eval *restrict first, omni_lanes hc, omni_lanes hs,
                               omni_lanes h_next, omni_batch_w *restrict w, int *substeps)
{
    omni_lanes done, h, h_min, err, incr[LANE_ROWS];
    omni_lane_eval aux;
    omni_lane_int last[OMNI_BATCH_LANES], retry[OMNI_BATCH_LANES];
    int tries = 0;
    EACH_LANE(l)
    {
        const omni_real dt = b->dt[l], h_try = active & (1u << l) ? h_next[l] : dt;
        h_min[l] = OMNI_MUL(dt, ROS2_MIN_FRACTION);
        done[l] = OMNI_R(0.0);
        h[l] = h_try > OMNI_R(0.0) && h_try < dt ? h_try : dt;
        substeps[l] = 0;
        retry[l] = 0;
    }
    unsigned going = active;
    while (going != 0u) {
        LANES(l)
        {
            last[l] = done[l] + (retry[l] ? h[l] : OMNI_MUL(h[l], ROS2_STRETCH)) >=
                      OMNI_MUL(b->dt[l], OMNI_R(1.0) - OMNI_R(1e-9));
            h[l] = last[l] ? b->dt[l] - done[l] : h[l];
        }
        /* The first try's signals are at every lane's y at the step's start;
         * a lane that retries with substeps 0 evaluates there again, to the
         * same numbers. */
        lane_try(b, y, hc, hs, incr, u, ext, normal, in, h, s, going, w, tries == 0 ? first : &aux, err);
        tries++;
        unsigned accepted = 0u, broken = 0u;
        omni_lanes before, th, turn, c1, s1;
        EACH_LANE(l) if (going & (1u << l))
        {
            /* NaN: reject and shrink, and at h_min give up */
            if (!(err[l] >= OMNI_R(0.0) && err[l] <= OMNI_R(1e30))) {
                err[l] = OMNI_R(1e30);
                s[l]->nonfinite_substeps++;
                broken |= 1u << l;
            }
            if (err[l] <= OMNI_R(1.0) || h[l] <= OMNI_MUL(h_min[l], OMNI_R(1.0) + OMNI_R(1e-6)))
                accepted |= 1u << l;
        }
        omni_lane_int take[OMNI_BATCH_LANES];
        EACH_LANE(l)
        {
            take[l] = (accepted >> l) & 1u;
            retry[l] = !take[l];
        }
        LANES(l) before[l] = y[Y_POSE + 2][l];
        LANES(l)
        {
            ROWS(k, 0, LANE_ROWS) {
                const omni_real sum = y[k][l] + incr[k][l];
                y[k][l] = take[l] ? sum : y[k][l];
            }
        }
        LANES(l)
        {
            th[l] = y[Y_POSE + 2][l];
            turn[l] = th[l] - before[l];
            c1[l] = hc[l];
            s1[l] = hs[l];
        }
        lane_trig_turned(c1, s1, th, turn);
        LANES(l)
        {
            hc[l] = take[l] ? c1[l] : hc[l];
            hs[l] = take[l] ? s1[l] : hs[l];
        }
        EACH_LANE(l) if (going & (1u << l))
        {
            const omni_real e = err[l];
            if (accepted & (1u << l)) {
                done[l] = last[l] ? b->dt[l] : done[l] + h[l];
                substeps[l]++;
            }
            /* the usual controller for an order-1 estimate: h ~ err^-1/2 */
            omni_real factor = e > OMNI_R(1e-8) ? OMNI_DIV(OMNI_R(0.9), omni_sqrt(e)) : OMNI_R(4.0);
            factor = omni_clamp(factor, OMNI_R(0.2), OMNI_R(4.0));
            const omni_real proposal = OMNI_MUL(h[l], factor);
            if (!last[l] || e > OMNI_R(1.0))
                h[l] = proposal;
            else
                h_next[l] = proposal;
            if (h[l] < h_min[l])
                h[l] = h_min[l];
            if ((broken & accepted & (1u << l)) || !(done[l] < b->dt[l])) {
                going &= ~(1u << l);
                if (h_next[l] > b->dt[l])
                    h_next[l] = b->dt[l];
            }
        }
    }
}

OMNI_LANE_TARGETS
void omni_lanes_control(const omni_batch *restrict b, omni_batch_state *restrict h,
                        const omni_lanes *restrict setpoint, unsigned ticking)
{
    omni_lane_int tick[OMNI_BATCH_LANES];
    LANES(l) tick[l] = (omni_lane_int)((ticking >> l) & 1u); /* (a mask: see omni_lanes_encoders) */
    omni_lane_int saturated[OMNI_BATCH_LANES];
    omni_lanes command[3]; /* (the ramped command kept here for the next loop, stored at the end) */
    /* ramp_command in the local frame: every component arrives together;
     * conditions joined by &, not &&, which the vectoriser would take as branches */
    LANES(l)
    {
        omni_real delta[3], largest = OMNI_R(0.0);
        AXES(j) {
            delta[j] = setpoint[j][l] - h->command[j][l];
            largest = omni_fabs(delta[j]) > largest ? omni_fabs(delta[j]) : largest;
        }
        const omni_real allowed = OMNI_MUL(b->accel_limit[l], b->period[l]);
        const omni_lane_int limited =
            (omni_lane_int)(b->accel_limit[l] > OMNI_R(0.0)) & (omni_lane_int)(largest > allowed);
        const omni_real share = OMNI_DIV(allowed, limited ? largest : OMNI_R(1.0));
        AXES(j) {
            const omni_real c = limited ? h->command[j][l] + OMNI_MUL(delta[j], share) : setpoint[j][l];
            command[j][l] = tick[l] ? c : h->command[j][l];
        }
    }
    /* the encoders' counts since the last tick, and enc_prev then (32-bit
     * integers: a loop of their own, so that the reals' go at full width) */
    omni_lanes counted[3];
    LANES(l)
    {
        WHEELS(i) {
            counted[i][l] = omni_from_int((int32_t)(h->enc_count[i][l] - h->enc_prev[i][l]));
            h->enc_prev[i][l] = tick[l] & b->encoder[l] ? h->enc_count[i][l] : h->enc_prev[i][l];
        }
    }
    LANES(l)
    {
        omni_lane_int sat = 0;
        const omni_real supply = b->supply[l];
        WHEELS(i) {
            const omni_real ground = OMNI_MUL(b->dir[i][0][l], command[0][l]) +
                                     OMNI_MUL(b->dir[i][1][l], command[1][l]) +
                                     OMNI_MUL(b->dir[i][2][l], command[2][l]);
            const omni_real set = OMNI_MUL(b->gear_ratio[l], OMNI_MUL(ground, b->inv_radius[i][l]));
            const omni_real meas = b->encoder[l] ? OMNI_MUL(counted[i][l], b->counts_to_speed[l])
                                                 : OMNI_MUL(b->gear_ratio[l], h->y[Y_WHEEL + i][l]);
            const omni_real previous = h->ticked[l] ? h->motor_meas[i][l] : meas;
            const omni_real e = set - meas;
            const omni_real deriv =
                b->kd[l] > OMNI_R(0.0)
                    ? OMNI_MUL(OMNI_MUL(b->kd_filter[l], h->deriv[i][l]) - OMNI_MUL(b->kd[l], meas - previous),
                               b->inv_kd_filter[l])
                    : h->deriv[i][l];
            const omni_real step_i = OMNI_MUL(OMNI_MUL(b->ki[l], b->period[l]), e);
            omni_real u = OMNI_MUL(b->kp[l], e) + h->integral[i][l] + step_i + deriv;
            const omni_lane_int inside = (omni_lane_int)(u <= supply) & (omni_lane_int)(u >= -supply);
            const omni_real integral = inside ? h->integral[i][l] + step_i : h->integral[i][l];
            u = inside ? u : omni_clamp(u, -supply, supply);
            sat |= tick[l] & !inside;
            h->motor_set[i][l] = tick[l] ? set : h->motor_set[i][l];
            h->motor_meas[i][l] = tick[l] ? meas : h->motor_meas[i][l];
            h->deriv[i][l] = tick[l] ? deriv : h->deriv[i][l];
            h->integral[i][l] = tick[l] ? integral : h->integral[i][l];
            h->voltage_cmd[i][l] = tick[l] ? u : h->voltage_cmd[i][l];
        }
        saturated[l] = sat;
    }
    LANES(l)
    {
        AXES(j) h->command[j][l] = command[j][l];
    }
    EACH_LANE(l) if (tick[l])
    {
        h->flags[l] = OMNI_FLAG_ENABLED | (saturated[l] ? OMNI_FLAG_SATURATED : 0u);
        h->ticked[l] = 1;
    }
}

OMNI_LANE_TARGETS
void omni_lanes_encoders(const omni_batch *restrict b, omni_batch_state *restrict h, unsigned lanes)
{
    /* (integers and masks, and the phases' selects in a loop of their own: the
     * vectoriser takes these selects as branches in the first) */
    omni_lanes fresh[3];
    LANES(l)
    {
        WHEELS(i) {
            const omni_real phase = h->enc_phase[i][l] + OMNI_MUL(h->y[Y_ANGLE(3) + i][l], b->counts_per_rad[l]);
            /* floor(phase) by truncation: |phase| is a step's counts, small */
            const int64_t truncated = (int64_t)omni_to_int(phase);
            const int64_t whole = truncated - (int64_t)(omni_from_int(truncated) > phase);
            const omni_lane_int on = (omni_lane_int)((lanes >> l) & 1u) & b->encoder[l];
            h->enc_count[i][l] += (uint32_t)(whole & -(int64_t)on);
            fresh[i][l] = phase - omni_from_int(whole);
        }
    }
    LANES(l)
    {
        const omni_lane_int on = (omni_lane_int)((lanes >> l) & 1u) & b->encoder[l];
        WHEELS(i) h->enc_phase[i][l] = on ? fresh[i][l] : h->enc_phase[i][l];
    }
}

OMNI_LANE_TARGETS
void omni_lanes_begin(omni_batch_state *restrict h, omni_lanes *restrict y0, omni_lanes c0, omni_lanes s0)
{
    LANES(l)
    {
        /* (not the shaft angles: they start every step at 0) */
        ROWS(k, 0, Y_ANGLE(3)) y0[k][l] = h->y[k][l];
        ROWS(k, Y_ENERGY(3), LANE_ROWS) y0[k][l] = h->y[k][l];
        c0[l] = h->trig_c[l];
        s0[l] = h->trig_s[l];
        WHEELS(i) h->y[Y_ANGLE(3) + i][l] = OMNI_R(0.0);
    }
}

OMNI_LANE_TARGETS
void omni_lanes_signals(const omni_batch *restrict b, const omni_batch_state *restrict h, unsigned lanes,
                        const omni_lanes *restrict y0, const omni_lane_eval *restrict first,
                        omni_batch_signals *restrict sig)
{
    omni_lane_int on[OMNI_BATCH_LANES];
    EACH_LANE(l) on[l] = (lanes >> l) & 1u;
    LANES(l)
    {
        sig->t[l] = on[l] ? omni_mul_int(b->dt[l], h->step[l]) : sig->t[l];
        AXES(k) {
            sig->pose[k][l] = on[l] ? y0[Y_POSE + k][l] : sig->pose[k][l];
            sig->vel[k][l] = on[l] ? y0[Y_VEL + k][l] : sig->vel[k][l];
        }
        WHEELS(i) {
            sig->wheel[i][l] = on[l] ? y0[Y_WHEEL + i][l] : sig->wheel[i][l];
            sig->slip[i][l] = on[l] ? first->slip[i][l] : sig->slip[i][l];
            sig->current[i][l] = on[l] ? first->current[i][l] : sig->current[i][l];
        }
    }
    for (int i = 3; i < OMNI_MAX_WHEELS; i++)
        LANES(l)
        {
            sig->wheel[i][l] = on[l] ? OMNI_R(0.0) : sig->wheel[i][l];
            sig->slip[i][l] = on[l] ? OMNI_R(0.0) : sig->slip[i][l];
            sig->current[i][l] = on[l] ? OMNI_R(0.0) : sig->current[i][l];
        }
}

#endif

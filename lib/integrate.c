/* The two integrators over the state vector y, and a small dense LU.
 *
 * default: ROS2 (Verwer et al. 1999), a two-stage Rosenbrock W-method:
 *     W = I - gamma h J,  gamma = 1 + 1/sqrt(2)
 *     W k1 = f(y_n)
 *     W k2 = f(y_n + h k1) - 2 k1
 *     y_n+1 = y_n + h (3/2 k1 + 1/2 k2)
 * second order for any W (so the Jacobian may be approximate: loads frozen,
 * limits piecewise) and L-stable with the exact one, so the stiff slip and
 * armature modes are damped, not amplified, at a 1 ms step. Only the velocity
 * block (body velocity, wheel speeds, currents) carries a Jacobian; for the
 * other rows (pose, shaft angles, energies) W = I and the scheme is Heun's.
 *
 * rk4: the classic explicit Runge-Kutta scheme, for reference runs at small
 * steps; it is unstable once h exceeds about 2.8 slip time constants. */
#include <omnisim/model.h>

#include "internal.h"

/* Error tolerance per substep of the default integrator, on the velocity block. */
#define ROS2_ATOL_BODY OMNI_R(3e-4)    /* m/s, rad/s */
#define ROS2_ATOL_WHEEL OMNI_R(3e-2)   /* rad/s */
#define ROS2_ATOL_CURRENT OMNI_R(3e-2) /* A */
#define ROS2_RTOL OMNI_R(3e-3)
#define ROS2_MIN_FRACTION OMNI_R(1.0 / 4096.0) /* smallest substep, of dt */

int omni_lu_factor(omni_real *a, int d, int *pivot)
{
    for (int k = 0; k < d; k++) {
        int best = k;
        for (int i = k + 1; i < d; i++)
            if (omni_fabs(a[i * d + k]) > omni_fabs(a[best * d + k]))
                best = i;
        pivot[k] = best;
        if (!(omni_fabs(a[best * d + k]) > OMNI_R(0.0)))
            return 0;
        if (best != k)
            for (int j = 0; j < d; j++) {
                omni_real t = a[k * d + j];
                a[k * d + j] = a[best * d + j];
                a[best * d + j] = t;
            }
        omni_real inv = OMNI_R(1.0) / a[k * d + k];
        for (int i = k + 1; i < d; i++) {
            omni_real f = a[i * d + k] * inv;
            a[i * d + k] = f;
            if (f > OMNI_R(0.0) || f < OMNI_R(0.0))
                for (int j = k + 1; j < d; j++)
                    a[i * d + j] -= f * a[k * d + j];
        }
    }
    return 1;
}

void omni_lu_solve(const omni_real *lu, const int *pivot, int d, omni_real *b)
{
    /* The factorisation swapped whole rows (its multipliers too): permute
     * b completely first, then substitute forward. */
    for (int k = 0; k < d; k++)
        if (pivot[k] != k) {
            omni_real t = b[k];
            b[k] = b[pivot[k]];
            b[pivot[k]] = t;
        }
    for (int k = 0; k < d; k++)
        for (int i = k + 1; i < d; i++)
            b[i] -= lu[i * d + k] * b[k];
    for (int k = d - 1; k >= 0; k--) {
        for (int j = k + 1; j < d; j++)
            b[k] -= lu[k * d + j] * b[j];
        b[k] /= lu[k * d + k];
    }
}

/* One ROS2 step of size h: y becomes the second-order solution; returns the
 * scaled norm of its difference to the embedded first-order one (<= 1 is
 * within tolerance). */
static omni_real ros2_try(const omni_model *m, omni_real *y, const omni_real *u, const omni_inputs *in,
                          omni_real h)
{
    const omni_real gamma = OMNI_R(1.7071067811865475);
    const int size = Y_SIZE(m->n), d = omni_block_size(m), n = m->n;
    omni_real w[Z_MAX * Z_MAX], k1[Y_MAX], k2[Y_MAX], y2[Y_MAX];
    int pivot[Z_MAX];
    omni_eval aux;

    omni_rhs(m, y, u, in, k1, &aux, w);
    for (int k = 0; k < d * d; k++)
        w[k] *= -gamma * h;
    for (int k = 0; k < d; k++)
        w[k * d + k] += OMNI_R(1.0);
    /* W is I minus a small multiple of a Jacobian with a non-positive
     * dominant part; a singular W means h is absurd for the model. */
    int invertible = omni_lu_factor(w, d, pivot);
    if (invertible)
        omni_lu_solve(w, pivot, d, &k1[Y_VEL]);

    for (int k = 0; k < size; k++)
        y2[k] = y[k] + h * k1[k];
    omni_rhs(m, y2, u, in, k2, &aux, NULL);
    for (int k = 0; k < size; k++)
        k2[k] -= OMNI_R(2.0) * k1[k];
    if (invertible)
        omni_lu_solve(w, pivot, d, &k2[Y_VEL]);

    /* Error: y_ros2 - (y_n + h k1) = h (k1 + k2) / 2 on the velocity block,
     * filtered through W^-1 (Shampine): the embedded first-order solution is
     * not L-stable, and unfiltered its stiff components would force tiny
     * substeps where the solution itself is smooth. */
    omni_real err[Z_MAX];
    for (int k = 0; k < d; k++)
        err[k] = h * OMNI_R(0.5) * (k1[Y_VEL + k] + k2[Y_VEL + k]);
    if (invertible)
        omni_lu_solve(w, pivot, d, err);
    omni_real norm = OMNI_R(0.0);
    for (int k = Y_VEL; k < Y_VEL + d; k++) {
        omni_real tol = k < Y_WHEEL ? ROS2_ATOL_BODY : (k < Y_CURRENT(n) ? ROS2_ATOL_WHEEL : ROS2_ATOL_CURRENT);
        omni_real e = omni_fabs(err[k - Y_VEL]) / (tol + ROS2_RTOL * omni_fabs(y[k]));
        if (e > norm)
            norm = e;
    }
    for (int k = 0; k < size; k++)
        y[k] += h * (OMNI_R(1.5) * k1[k] + OMNI_R(0.5) * k2[k]);
    return invertible ? norm : OMNI_R(1e30);
}

int omni_integrate_ros2(const omni_model *m, omni_real *y, const omni_real *u, const omni_inputs *in,
                        omni_real dt, omni_real *h_next)
{
    const int size = Y_SIZE(m->n);
    const omni_real h_min = dt * ROS2_MIN_FRACTION;
    omni_real done = OMNI_R(0.0), h = *h_next > OMNI_R(0.0) && *h_next < dt ? *h_next : dt;
    omni_real trial[Y_MAX];
    int substeps = 0;
    while (done < dt) {
        int last = done + h >= dt * (OMNI_R(1.0) - OMNI_R(1e-9));
        if (last)
            h = dt - done;
        for (int k = 0; k < size; k++)
            trial[k] = y[k];
        omni_real err = ros2_try(m, trial, u, in, h);
        if (err <= OMNI_R(1.0) || h <= h_min) {
            for (int k = 0; k < size; k++)
                y[k] = trial[k];
            done = last ? dt : done + h;
            substeps++;
        }
        /* The usual controller for an order-1 estimate: h ~ err^-1/2. */
        omni_real factor = err > OMNI_R(1e-8) ? OMNI_R(0.9) / omni_sqrt(err) : OMNI_R(4.0);
        factor = omni_clamp(factor, OMNI_R(0.2), OMNI_R(4.0));
        omni_real proposal = h * factor;
        if (!last || err > OMNI_R(1.0))
            h = proposal;
        else
            *h_next = proposal;
        if (h < h_min)
            h = h_min;
    }
    if (*h_next > dt)
        *h_next = dt;
    return substeps;
}

void omni_integrate_rk4(const omni_model *m, omni_real *y, const omni_real *u, const omni_inputs *in,
                        omni_real h)
{
    const int size = Y_SIZE(m->n);
    omni_real k[Y_MAX], acc[Y_MAX], tmp[Y_MAX];
    omni_eval aux;
    static const omni_real stage_weight[4] = {OMNI_R(1.0), OMNI_R(2.0), OMNI_R(2.0), OMNI_R(1.0)};
    static const omni_real stage_step[4] = {OMNI_R(0.5), OMNI_R(0.5), OMNI_R(1.0), OMNI_R(0.0)};

    omni_rhs(m, y, u, in, k, &aux, NULL);
    for (int s = 0;; s++) {
        for (int j = 0; j < size; j++) {
            acc[j] = (s == 0 ? OMNI_R(0.0) : acc[j]) + stage_weight[s] * k[j];
            tmp[j] = y[j] + stage_step[s] * h * k[j];
        }
        if (s == 3)
            break;
        omni_rhs(m, tmp, u, in, k, &aux, NULL);
    }
    for (int j = 0; j < size; j++)
        y[j] += h / OMNI_R(6.0) * acc[j];
}

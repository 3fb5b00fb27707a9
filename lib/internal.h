/* Declarations shared by the library's modules; not part of the API. */
#ifndef OMNISIM_LIB_INTERNAL_H
#define OMNISIM_LIB_INTERNAL_H

#include <omnisim/model.h>

/* Layout of the integrated state vector y. */
#define Y_POSE 0 /* x, y, heading */
#define Y_VEL 3  /* vx, vy, omega: the first of the velocity block */
#define Y_WHEEL 6
#define Y_CURRENT(n) (6 + (n))
#define Y_ANGLE(n) (6 + 2 * (n)) /* motor shaft angle gained since the step's start */
#define Y_ENERGY(n) (6 + 3 * (n)) /* the six omni_energy fields, in order */
#define Y_SIZE(n) (12 + 3 * (n))
#define Y_MAX Y_SIZE(OMNI_MAX_WHEELS)
#define Z_MAX (3 + 2 * OMNI_MAX_WHEELS) /* velocity block: vel, wheels, currents */

/* Size of the velocity block (the stiff part, with a Jacobian). */
static inline int omni_block_size(const omni_model *m)
{
    return m->p.inductance > OMNI_R(0.0) ? 3 + 2 * m->n : 3 + m->n;
}

/* Signals computed with the derivatives. */
typedef struct {
    omni_real slip[OMNI_MAX_WHEELS];
    omni_real mu[OMNI_MAX_WHEELS];
    omni_real dmu[OMNI_MAX_WHEELS]; /* d mu / d s */
    omni_real force[OMNI_MAX_WHEELS];
    omni_real roller[OMNI_MAX_WHEELS];
    omni_real normal[OMNI_MAX_WHEELS];
    omni_real current[OMNI_MAX_WHEELS];
    omni_real voltage[OMNI_MAX_WHEELS];
    omni_real du_dw[OMNI_MAX_WHEELS]; /* d U / d w of the driver's limits (wheel side) */
    omni_real accel[3];
    omni_real power;
    unsigned flags;
} omni_eval;

/* dy = f(y) with the held voltages u and the inputs' forces; fills aux, and
 * the velocity block's Jacobian (row-major, omni_block_size squared) if jac. */
void omni_rhs(const omni_model *m, const omni_real *y, const omni_real *u, const omni_inputs *in,
              omni_real *dy, omni_eval *aux, omni_real *jac);

/* Integrates y over one step: ROS2 in error-controlled substeps (h_next: the
 * substep to try first, updated; returns the substeps taken), or RK4 in one. */
int omni_integrate_ros2(const omni_model *m, omni_real *y, const omni_real *u, const omni_inputs *in,
                        omni_real dt, omni_real *h_next);
void omni_integrate_rk4(const omni_model *m, omni_real *y, const omni_real *u, const omni_inputs *in,
                        omni_real h);

/* Solves A x = b in place (b becomes x) for a d x d row-major A, which it
 * overwrites with its LU factors; partial pivoting. Returns 0 if singular. */
int omni_lu_factor(omni_real *a, int d, int *pivot);
void omni_lu_solve(const omni_real *lu, const int *pivot, int d, omni_real *b);

omni_real omni_default_wheel_angle(int i, int n);
int omni_check_table_ranges(const omni_params *p, omni_error *err);

#endif

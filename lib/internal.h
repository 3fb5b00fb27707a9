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

/* What the hot loops branch on, gathered so that they can be instantiated
 * with constants: the wheel count, the armature model, the friction curve. */
typedef struct {
    int n;          /* wheels */
    int inductive;  /* the armature current is a state */
    int atan_curve; /* the default atan friction curve */
} omni_shape;

static inline omni_shape omni_shape_of(const omni_model *m)
{
    omni_shape s = {m->n, m->p.inductance > OMNI_R(0.0), m->p.friction_model == OMNI_FRICTION_ATAN};
    return s;
}

/* A kernel: always inlined where the compiler allows it, so that each
 * instantiation gets its own code; left to the compiler when optimising for
 * size. */
#if defined(__GNUC__) && !defined(__OPTIMIZE_SIZE__)
#define OMNI_KERNEL static inline __attribute__((always_inline))
#else
#define OMNI_KERNEL static inline
#endif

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
    omni_real curve_angle[OMNI_MAX_WHEELS]; /* atan(k s) of the atan curve */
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

/* The velocity block's Jacobian, by its structure: the body couples to every
 * wheel speed, a wheel to the body and to its own current, and nothing else. */
typedef struct {
    omni_real body[3][3];                    /* d(body rates) / d(vx, vy, omega) */
    omni_real body_wheel[3][OMNI_MAX_WHEELS]; /* d(body rates) / d w_i */
    omni_real wheel_body[OMNI_MAX_WHEELS][3]; /* d(dw_i/dt) / d(vx, vy, omega) */
    omni_real ww[OMNI_MAX_WHEELS];           /* d(dw_i/dt) / d w_i */
    omni_real wi[OMNI_MAX_WHEELS];           /* d(dw_i/dt) / d I_i (inductive armature) */
    omni_real iw[OMNI_MAX_WHEELS];           /* d(dI_i/dt) / d w_i */
    omni_real ii[OMNI_MAX_WHEELS];           /* d(dI_i/dt) / d I_i */
} omni_jacobian;

/* dy = f(y) with the held voltages u and the inputs' forces; fills aux, and
 * the velocity block's Jacobian if jac is not NULL. */
void omni_rhs(const omni_model *restrict m, const omni_real *restrict y, const omni_real *restrict u,
              const omni_inputs *restrict in, omni_real *restrict dy, omni_eval *restrict aux,
              omni_jacobian *restrict jac);

/* The velocity block's Jacobian at y from the signals rhs computed there. */
void omni_jacobian_eval(const omni_model *restrict m, const omni_real *restrict y, const omni_inputs *restrict in,
                        const omni_eval *restrict aux, omni_jacobian *restrict jac);

/* The same with cos and sin of y's heading given (the integrator carries
 * them from stage to stage instead of calling libm at each), and, if anchor
 * is not NULL, the signals of a nearby evaluation, from which the atan
 * curve's angles follow by the addition formula. */
void omni_rhs_rotated(const omni_model *restrict m, const omni_real *restrict y, omni_real cos_h, omni_real sin_h,
                      const omni_real *restrict u, const omni_inputs *restrict in, omni_real *restrict dy,
                      omni_eval *restrict aux, omni_jacobian *restrict jac, const omni_eval *restrict anchor);

/* The Jacobian as a dense row-major matrix of omni_block_size squared (for tests). */
void omni_jacobian_dense(const omni_model *m, const omni_jacobian *jac, omni_real *dense);

/* Integrates y over one step: ROS2 in error-controlled substeps (h_next: the
 * substep to try first, updated; returns the substeps taken), or RK4 in one.
 * *first gets the signals of the evaluation at the step's start; *trig
 * holds cos and sin of y's heading, on return of the new y's; *nonfinite
 * counts the substeps rejected for a non-finite error estimate. */
int omni_integrate_ros2(const omni_model *m, omni_real *y, const omni_real *u, const omni_inputs *in,
                        omni_real dt, omni_real *h_next, omni_w_cache *cache, omni_eval *first,
                        omni_heading_trig *trig, uint64_t *nonfinite);

/* cos and sin of s->pose[2]: the ones the last step carried while they
 * belong to it, libm's otherwise. */
omni_heading_trig omni_state_trig(const omni_state *s);
/* One classic RK4 step; nonzero if a stage was not finite where the state
 * may not show it (fixed point: saturated terms of opposite sign cancel). */
int omni_integrate_rk4(const omni_model *m, omni_real *y, const omni_real *u, const omni_inputs *in,
                       omni_real h, omni_eval *first);

/* W = I - g J factored by its structure (omni_w_factors, in model.h): the
 * wheels' own blocks (1x1, or 2x2 with the armature current) are inverted and
 * eliminated, leaving a 3x3 Schur complement for the body. O(n) instead of the
 * O(n^3) of a dense LU. */

/* Returns 0 if W is singular (then f is unusable). */
int omni_w_factor(const omni_model *restrict m, const omni_jacobian *restrict jac, omni_real g,
                  omni_w_factors *restrict f);
/* Solves W z = r in place; z is the velocity block (vx, vy, omega, w_1..n, I_1..n). */
void omni_w_solve(const omni_model *restrict m, const omni_w_factors *restrict f, omni_real *restrict z);

omni_real omni_default_wheel_angle(int i, int n);
int omni_check_table_ranges(const omni_params *p, omni_error *err);

/* Fills *err (if not NULL) and returns OMNI_ERR_PARAM. */
int omni_param_fail(omni_error *err, const char *section, const char *key, int wheel, const char *message);

#endif

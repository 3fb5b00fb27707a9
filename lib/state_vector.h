/* SPDX-License-Identifier: MIT */
/* The integrated state vector y: its layout, the signals an evaluation of
 * its derivative yields, and the shape the hot loops are instantiated over.
 * Shared by the continuous model (dynamics.h), the right-hand side's functions
 * and Jacobian (rhs.h), the integrators (integrate.h) and the step (step.c);
 * not part of the API. */
#ifndef OMNISIM_LIB_STATE_VECTOR_H
#define OMNISIM_LIB_STATE_VECTOR_H

#include <omnisim/model.h>

#include "kernel.h"

/* The energy rows of y, in OMNI_ENERGY_FIELDS's order: E_electrical, ... */
enum {
#define OMNI_ENERGY_INDEX(name) E_##name,
    OMNI_ENERGY_FIELDS(OMNI_ENERGY_INDEX)
#undef OMNI_ENERGY_INDEX
    E_COUNT
};

/* Layout of the integrated state vector y. */
#define Y_POSE 0 /* x, y, heading */
#define Y_VEL 3  /* vx, vy, omega: the first of the velocity block */
#define Y_WHEEL 6
#define Y_CURRENT(n) (6 + (n))
#define Y_ANGLE(n) (6 + 2 * (n)) /* motor shaft angle gained since the step's start */
#define Y_ENERGY(n) (6 + 3 * (n)) /* the omni_energy fields, in order (E_*) */
#define Y_SIZE(n) (Y_ENERGY(n) + E_COUNT)
#define Y_MAX Y_SIZE(OMNI_MAX_WHEELS)
#define Z_MAX (3 + 2 * OMNI_MAX_WHEELS) /* velocity block: vel, wheels, currents */

/* Limits beyond which a state is taken as diverged: far beyond any robot. */
#define ABSURD_SPEED OMNI_R(1e3)    /* m/s */
#define ABSURD_SPIN OMNI_R(1e5)     /* rad/s, body or wheel */
#define ABSURD_CURRENT OMNI_R(1e6)  /* A */
#define ABSURD_DISTANCE OMNI_R(1e7) /* m */
#define ABSURD_HEADING OMNI_R(1e12) /* rad, unwrapped */
#define ABSURD_ENERGY OMNI_R(1e15)  /* J */

/* The limit of row k of an n-wheel y. */
OMNI_INLINE omni_real absurd_row(int k, int n)
{
    return k < Y_POSE + 2 ? ABSURD_DISTANCE
           : k == Y_POSE + 2 ? ABSURD_HEADING
           : k < Y_VEL + 2 ? ABSURD_SPEED
           : k >= Y_ENERGY(n) ? ABSURD_ENERGY
           : k >= Y_CURRENT(n) && k < Y_ANGLE(n) ? ABSURD_CURRENT
           : ABSURD_SPIN; /* omega, the wheels, the angles */
}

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

/* The effective enum omni_drive of wheel i: OFF when the inputs disable every
 * driver, the wheel's own mode otherwise (omni_control refuses an unknown one). */
static inline int omni_drive_of(const omni_inputs *in, int i)
{
    return in->enabled ? (int)in->drive[i] : OMNI_DRIVE_OFF;
}

/* The effective modes of n wheels, two bits a wheel (wheel i at bit 2 i):
 * what the integrator's cached W was factored for (omni_w_cache.drives). */
static inline uint32_t omni_drive_key(const omni_inputs *in, int n)
{
    uint32_t key = 0u;
    for (int i = 0; i < n; i++)
        key |= (uint32_t)omni_drive_of(in, i) << (2 * i);
    return key;
}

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

#endif

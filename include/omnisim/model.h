/* SPDX-License-Identifier: MIT */
/*
 * omnisim model: an omnidirectional robot with 3..6 wheels, wheel slip on a
 * friction curve, per-wheel normal loads, DC motors behind a gearbox, discrete
 * motor controllers with encoders, and the rigid body in its rotating frame.
 *
 * Frames and signs follow docs/model.md: world frame W (x, y on the floor,
 * heading CCW), local frame L (x forward, y left). Wheel i sits at polar angle
 * alpha_i, distance L_i; it rolls along e_t = (-sin alpha, cos alpha), and a
 * positive wheel speed pushes the robot along +e_t.
 *
 * Memory: every object is owned by the caller; nothing here allocates, keeps
 * static mutable data, does I/O or reads a clock. Functions are reentrant:
 * any number of models and states may be stepped from any number of threads
 * as long as each state is used by one thread at a time.
 *
 * Use:
 *     omni_params p;  omni_default_params(&p, 3);  ...edit p...
 *     omni_model m;   omni_error e;
 *     if (omni_model_init(&m, &p, &e) != OMNI_OK) { report e.message, e.key, e.wheel }
 *     omni_state s;   omni_reset(&m, &s);
 *     omni_inputs in; omni_inputs_init(&m, &in);  ...set in.setpoint...
 *     for (;;) {
 *         omni_control(&m, &s, &in);          // controller tick at time t (if due)
 *         omni_observe(&m, &s, &in, &out);    // signals at t, just after the tick
 *         if (omni_advance(&m, &s, &in) != OMNI_OK) break;   // state t -> t + dt
 *     }
 * (omni_advance_observed does the last two in one, for a caller that
 * records every step.)
 */
#ifndef OMNISIM_MODEL_H
#define OMNISIM_MODEL_H

#include <stddef.h>
#include <stdint.h>

#include "scalar.h"

#ifdef __cplusplus
extern "C" {
#endif

#define OMNI_MIN_WHEELS 3
#if defined(OMNI_RT32)
#define OMNI_MAX_WHEELS 3 /* the real-time profile: the 32-bit kernel's robot */
#else
#define OMNI_MAX_WHEELS 6
#endif
#define OMNI_MAX_TABLE 16 /* points of a tabulated friction curve */

/* Return codes: 0 is success, errors are negative. */
enum omni_status {
    OMNI_OK = 0,
    OMNI_ERR_PARAM = -1,    /* a parameter is out of range or inconsistent */
    OMNI_ERR_DIVERGED = -2, /* the state became non-finite or absurd */
    OMNI_ERR_INPUT = -3     /* an input is non-finite or does not fit the model */
};

enum omni_integrator {
    OMNI_INTEGRATOR_DEFAULT = 0, /* ROS2: 2nd-order L-stable Rosenbrock (W-method) */
    OMNI_INTEGRATOR_RK4 = 1      /* classic explicit Runge-Kutta, the reference */
};

enum omni_friction_model {
    OMNI_FRICTION_ATAN = 0,   /* mu = mu_max (2/pi) atan(k s) */
    OMNI_FRICTION_LINEAR = 1, /* mu = mu_max clamp(s / knee, -1, 1) */
    OMNI_FRICTION_TABLE = 2   /* piecewise linear through (s, mu/mu_max), odd */
};

enum omni_load_mode {
    OMNI_LOAD_GIVEN = 0,  /* normal forces as given per wheel */
    OMNI_LOAD_COG = 1,    /* static equilibrium from the centre of gravity */
    OMNI_LOAD_DYNAMIC = 2 /* cog plus load transfer from the CoG height */
};

enum omni_controller_type {
    OMNI_CONTROLLER_PID = 0,       /* discrete PID on motor speed, clamping anti-windup */
    OMNI_CONTROLLER_OPEN_LOOP = 1, /* U = k_e w_m,set: back-EMF feed-forward, no feedback */
    OMNI_CONTROLLER_NONE = 2       /* terminal voltages come from omni_inputs.voltage */
};

/* How the driver of one wheel drives its motor (omni_inputs.drive). */
enum omni_drive {
    OMNI_DRIVE_SPEED = 0,  /* the controller (pid, open loop, or none with omni_inputs.voltage)
                              sets the voltage held until the next tick */
    OMNI_DRIVE_OFF = 1,    /* driver off: open terminals, no current, the wheel coasts */
    OMNI_DRIVE_CURRENT = 2 /* the driver's own (ideal) current loop holds the armature
                              current at omni_inputs.current_set, within the supply */
};

enum omni_frame {
    OMNI_FRAME_LOCAL = 0, /* set-point (vx, vy, omega) in L: m/s, m/s, rad/s */
    OMNI_FRAME_WHEELS = 1 /* set-point is one wheel speed per wheel, rad/s (wheel side) */
};

/* Bits of omni_state.flags and omni_outputs.flags (the CAN Status flags). */
#define OMNI_FLAG_ENABLED 0x01u         /* some wheel is driven (not OMNI_DRIVE_OFF) */
#define OMNI_FLAG_SATURATED 0x02u       /* some controller output, or some current-mode
                                           driver's voltage, hit the supply */
#define OMNI_FLAG_SLIPPING 0x04u        /* some wheel beyond the friction peak's knee */
#define OMNI_FLAG_CURRENT_LIMITED 0x08u /* some driver is limiting its current */

/* ---- parameters: constant during a run ------------------------------------ */

typedef struct {
    omni_real angle;    /* rad, polar angle alpha_i of the wheel from the L x axis */
    omni_real distance; /* m, L_i, centre to wheel contact */
    omni_real radius;   /* m, r_i */
    omni_real inertia;  /* kg m^2, wheel and its shaft, without the rotor */
    omni_real damping;  /* N m s/rad, bearing friction b on the wheel */
    omni_real normal;   /* N, normal force in load mode "given" */
    omni_real mu_max;   /* 1, peak friction coefficient of this wheel */
} omni_wheel_params;

typedef struct {
    /* [sim] */
    omni_real dt;     /* s, integration step; controller.period is a multiple of it */
    int integrator;   /* enum omni_integrator */
    omni_real gravity; /* m/s^2 */
    uint32_t seed;     /* initial encoder phases (where each encoder sits within a
                          count at t = 0); 0 puts every encoder at the start of a count */

    /* [robot] */
    omni_real mass;    /* kg */
    omni_real inertia; /* kg m^2, about the vertical axis through the centre */
    int wheel_count;   /* 3..OMNI_MAX_WHEELS */
    omni_wheel_params wheel[OMNI_MAX_WHEELS];

    /* [load] */
    int load_mode;        /* enum omni_load_mode */
    omni_real cog_x;      /* m, centre of gravity in L */
    omni_real cog_y;      /* m */
    omni_real cog_height; /* m, above the floor (load mode "dynamic") */

    /* [friction] */
    int friction_model;       /* enum omni_friction_model */
    omni_real friction_k;     /* s/m, atan slope factor */
    omni_real friction_knee;  /* m/s, slip where the linear curve saturates */
    int table_count;          /* points in table_slip / table_mu (model "table") */
    omni_real table_slip[OMNI_MAX_TABLE]; /* m/s, increasing, first 0 */
    omni_real table_mu[OMNI_MAX_TABLE];   /* 1, mu at that slip (scaled by mu_max/peak) */
    omni_real roller_damping; /* N s/m, roller resistance along e_r */

    /* [motor] */
    omni_real kt;            /* N m/A, torque constant */
    omni_real ke;            /* V s/rad, back-EMF constant */
    omni_real resistance;    /* ohm, armature */
    omni_real inductance;    /* H, armature; 0 = quasi-static current */
    omni_real rotor_inertia; /* kg m^2, motor side */
    omni_real supply;        /* V, |U| limit */
    omni_real current_limit; /* A, driver limit on |I|; 0 = none */

    /* [gear] */
    omni_real gear_ratio; /* 1, motor speed / wheel speed */
    omni_real gear_efficiency; /* 1, multiplies the torque in both directions */

    /* [encoder] */
    int32_t cpr; /* counts per motor revolution (quadrature); 0 = ideal speed */

    /* [controller] */
    int controller_type;  /* enum omni_controller_type */
    omni_real period;     /* s, T_c */
    omni_real kp;         /* V s/rad, on motor speed error */
    omni_real ki;         /* V/rad */
    omni_real kd;         /* V s^2/rad */
    omni_real kd_filter;  /* s, derivative filter time constant T_f */

    /* [command] (how set-points are shaped; the values are inputs) */
    omni_real accel_limit; /* largest set-point change per second, in the
                              set-point's unit per second; 0 = none */
} omni_params;

/* Fills *p with the documented defaults for a robot with wheel_count wheels
 * (clamped to the supported range). Wheels are laid clockwise from
 * 180/n degrees: 60, 300, 180 for three wheels. */
#define omni_default_params OMNI_ABI(omni_default_params)
void omni_default_params(omni_params *p, int wheel_count);

/* What omni_model_init found wrong: a fixed message, the key as the scenario
 * names it ("mass", "radius"), its section ("robot", "wheel") and the
 * 1-based wheel number for per-wheel keys (0 otherwise). */
typedef struct {
    const char *message;
    const char *section;
    const char *key;
    int wheel;
} omni_error;

/* ---- the model: parameters plus what is derived from them ------------------ */

#if defined(OMNI_NUM_FIXED)
/* The 32-bit kernel's constants, derived with the model: the robot's
 * (three wheels) in the formats of lib/qformat.h. */
typedef struct {
    omni_qc dir[3][3], roll[3][2], radius[3], fric_c[3], fric_ck[3];
    omni_qc dw_di[3], dw_df[3], dw_dw[3], damping[3], w_weight[3];
    /* the Jacobian's (omni_wheel_derived's jb, jbw, jwb, jww; the rollers'
     * constant part; dw_di k_e G / R, the back-EMF's term where U is held) */
    omni_qc jb[3][3][3], jbw[3][3], jwb[3][3], jww[3], jac_roller[2][2], emf_damping[3];
    omni_qc c_roll, emf_k, inv_resistance, inv_mass, inv_inertia, gear_ratio, gear_loss;
    int32_t slipping_angle[3]; /* the curve's angle from which a wheel slips: QF_ANG */
    int32_t knee_slip;      /* m/s, QF_V */
    int32_t load_static[3], cn_static[3]; /* the static loads, QF_N, and c N, QF_CN */
    int32_t supply, limit_drop; /* V, QF_U: the supply, R times the current limit (0: none) */
    int32_t current_limit;      /* A, QF_I (0: none) */
    omni_qc resistance;         /* ohm: a current-mode driver's U - emf = R I */
    int32_t dt;             /* s, QF_H */
    /* the controller's tick (omni_q_control): motor set speed per local
     * set-point component, G dir / r; rad/s per count; kp; ki T_c */
    omni_qc set_gain[3][3], counts_gain, kp, ki_period;
    int32_t pid;            /* the tick is the kernel's: a PID without derivative, no ramp */
    int32_t usable;         /* the kernel takes this model's steps (omni_model_init sets it
                               where the model fits the kernel; a caller may clear it to
                               have the Q31.32 kernel take every step) */
} omni_q_model;
#endif

/* Per-wheel constants of the right-hand side and its Jacobian (derived). */
typedef struct {
    omni_real dir[3];   /* slip direction: s = dir . (vx, vy, omega) - r w; the
                           traction F acts on the body along it: (-sin a, cos a, L) */
    omni_real roll[2];  /* roller axis e_r in L: (cos a, sin a) */
    omni_real inv_radius; /* 1/m */
    omni_real fric_c;   /* atan curve: mu = fric_c atan(k s), fric_c = 2 mu_max / pi */
    omni_real slipping_mu; /* |mu| from which the wheel counts as slipping: 0.9 mu_max */
    omni_real dw_di, dw_df, dw_dw; /* the wheel: dw/dt = dw_di I - dw_df F - dw_dw w */
    omni_real jb[3][3]; /* d(body rates)/d(vx, vy, omega) per unit dF/ds */
    omni_real jbw[3];   /* d(body rates)/d w per unit dF/ds */
    omni_real jwb[3];   /* d(dw/dt)/d(vx, vy, omega) per unit dF/ds */
    omni_real jww;      /* d(dw/dt)/d w per unit dF/ds: r^2 / J */
    omni_real w_weight; /* jww + trace(jb): how strongly dF/ds enters W (integrate.c) */
} omni_wheel_derived;

typedef struct {
    omni_params p;
    int n;                               /* wheel count */
    int steps_per_tick;                  /* controller period / dt */
    omni_real sin_a[OMNI_MAX_WHEELS];    /* sin alpha_i */
    omni_real cos_a[OMNI_MAX_WHEELS];    /* cos alpha_i */
    omni_real j_eff[OMNI_MAX_WHEELS];    /* kg m^2, wheel side: J_wheel + G^2 J_rotor */
    omni_real fk[3][OMNI_MAX_WHEELS];    /* forward kinematics: body velocity from rim speeds */
    omni_real load_static[OMNI_MAX_WHEELS]; /* N, normal forces at rest */
    omni_real load_share[OMNI_MAX_WHEELS];  /* dN_i / d(omni_inputs.load[0]) at the centre */
    omni_real load_transfer[2][OMNI_MAX_WHEELS]; /* dN_i/d(m h a_x), dN_i/d(m h a_y); minus
                                                    dN_i/d(omni_inputs.load[1], [2]) */
    omni_real table_peak;                /* largest table mu, for scaling by mu_max */
    /* constants of the hot loop */
    omni_real inv_j[OMNI_MAX_WHEELS];    /* 1/kg m^2, 1 / j_eff */
    omni_real inv_mass, inv_inertia;     /* 1/kg, 1/(kg m^2) */
    omni_real emf_per_wheel;             /* V s/rad, k_e G: back-EMF per wheel speed */
    omni_real torque_per_amp;            /* N m/A, eta G k_t: wheel torque per ampere */
    omni_real knee_slip;                 /* m/s, where the friction curve bends: 1/k, knee, 1st table point */
    omni_real inv_resistance;            /* 1/ohm */
    omni_real inv_inductance;            /* 1/H; 0 without inductance */
    omni_real gear_loss_per_amp_speed;   /* W s/(A rad): (1 - eta) k_t G, gear loss per I w */
    omni_real counts_to_speed;           /* rad/s per count per period: 2 pi / (cpr T_c) */
    omni_real counts_per_rad;            /* encoder counts per motor radian: cpr / (2 pi) */
    omni_real inv_gear_ratio;            /* 1 / G */
    omni_real inv_kd_filter;             /* 1/s: 1 / (T_f + T_c) */
    omni_real jac_roller[2][2];          /* d(vx, vy rates)/d(vx, vy) of the rollers, constant */
    omni_wheel_derived wd[OMNI_MAX_WHEELS];
    uint32_t jacobian_key;               /* hash of every constant the Jacobian uses */
#if defined(OMNI_NUM_FIXED)
    omni_q_model q;                      /* the 32-bit kernel's constants */
#endif
} omni_model;

/* Checks *p and derives the model. Returns OMNI_OK, or OMNI_ERR_PARAM with
 * *err saying what is wrong (err may be NULL). O(1); never fails otherwise. */
#define omni_model_init OMNI_ABI(omni_model_init)
int omni_model_init(omni_model *m, const omni_params *p, omni_error *err);

/* ---- state: what the integrator advances, plus the discrete controller ---- */

/* The energy account, J, each the integral of a power: one list for the
 * struct, the state vector's energy rows and their rates (lib/dynamics.h). */
#define OMNI_ENERGY_FIELDS(X)                                                     \
    X(electrical) /* sum U I, taken from the supply */                          \
    X(copper)     /* sum R I^2 */                                               \
    X(gear)       /* sum (1 - eta) tau_m w_m (signed) */                        \
    X(bearing)    /* sum b w^2 */                                               \
    X(slip)       /* sum -F s (slip), and the rollers' losses */                \
    X(external)   /* the work of the external force and torque */

typedef struct {
#define OMNI_ENERGY_FIELD(name) omni_real name;
    OMNI_ENERGY_FIELDS(OMNI_ENERGY_FIELD)
#undef OMNI_ENERGY_FIELD
} omni_energy;

/* The default integrator's iteration matrix W = I - gamma h J, factored by
 * its structure (the wheels' own blocks and the body's 3x3 Schur complement),
 * and what it was factored for. A W-method stays second order with any W, so
 * W is kept from step to step and factored again only when the Jacobian has
 * moved enough to matter (lib/integrate.c). It is part of the state so that
 * a copied state continues exactly as the original would. */
typedef struct {
    omni_real s_inv[3][3];                   /* inverse Schur complement */
    omni_real b[3][OMNI_MAX_WHEELS];         /* W's body rows, wheel columns */
    omni_real c[OMNI_MAX_WHEELS][3];         /* W's wheel rows, body columns */
    omni_real d_inv[OMNI_MAX_WHEELS][2][2];  /* inverse per-wheel blocks (w, I) */
} omni_w_factors;

#if defined(OMNI_NUM_FIXED)
/* W as the 32-bit kernel uses it: the factors' nonzero entries (the wheels'
 * blocks are 1x1 there; b and c multiplied by them), each row with one
 * exponent (m / 2^f), and what W was factored for in the kernel's formats;
 * converted from the rest of omni_w_cache whenever that is factored anew.
 * Where the kernel factors W, it writes only this part and marks the rest as
 * no model's (model_key), so that the Q31.32 kernel factors W again before it
 * uses it. */
typedef struct {
    int32_t s_inv[3][3], bd[3][3], cd[3][3]; /* mantissas */
    int32_t s_inv_f[3], bd_f[3], cd_f[3];    /* each row's fraction bits */
    omni_qc d_inv[3];
    int32_t g;                    /* QF_H */
    int32_t vel[3], vel_drift;    /* QF_V */
    int32_t stiffness[3], stiffness_drift[3]; /* QF_D */
    uint32_t limited;             /* bit i: wheel i's dU/dw was not 0 */
    uint32_t factorization;       /* the omni_w_cache.factorizations it holds */
    uint32_t drives, model_key;   /* as in omni_w_cache, for this part */
    int32_t invertible;           /* (58 words: a whole number of 8 bytes, no padding) */
} omni_w_q;
#endif

typedef struct {
    omni_w_factors w;
#if defined(OMNI_NUM_FIXED)
    omni_w_q q;
#endif
    omni_real g;                          /* s, gamma h it was factored for; 0: none yet */
    omni_real stiffness[OMNI_MAX_WHEELS]; /* N s/m, each wheel's dF/ds then */
    omni_real stiffness_drift[OMNI_MAX_WHEELS]; /* N s/m, how far it may move with this W */
    omni_real du_dw[OMNI_MAX_WHEELS];     /* V s/rad, each driver's dU/dw then */
    omni_real vel[3];                     /* the body velocity then */
    omni_real vel_drift;                  /* how far it may move with this W */
    uint32_t model_key;                   /* omni_model.jacobian_key of the model then */
    uint32_t factorizations;              /* times W was factored since reset (diagnostic) */
    uint32_t drives;                      /* each wheel's effective enum omni_drive then,
                                             two bits a wheel (wheel i at bit 2 i) */
    int invertible;                       /* W was invertible */
} omni_w_cache; /* (no padding: whole states compare bytewise) */

/* cos and sin of a heading, and the heading they belong to; all zero (as
 * after omni_reset) for none. No padding, so whole states compare bytewise. */
typedef struct {
    omni_real heading, c, s;
} omni_heading_trig;

typedef struct {
    uint64_t step;        /* steps since reset: t = step * dt */
    omni_real pose[3];    /* x (m), y (m), heading (rad) in W; heading unwrapped */
    omni_real vel[3];     /* vx (m/s), vy (m/s), omega (rad/s) in L */
    omni_real wheel[OMNI_MAX_WHEELS];   /* rad/s, wheel side */
    omni_real current[OMNI_MAX_WHEELS]; /* A, armature (integrated when inductance > 0) */
    uint32_t enc_count[OMNI_MAX_WHEELS]; /* encoder counter, wraps modulo 2^32 */
    omni_real enc_phase[OMNI_MAX_WHEELS]; /* counts, fraction [0, 1) past enc_count */
    omni_energy energy;

    /* discrete controller, updated at ticks */
    omni_real command[OMNI_MAX_WHEELS]; /* ramped set-point in its frame */
    int command_frame;                  /* frame of command[] */
    omni_real motor_set[OMNI_MAX_WHEELS];  /* rad/s, motor side set speed */
    omni_real motor_meas[OMNI_MAX_WHEELS]; /* rad/s, motor side measured speed */
    uint32_t enc_prev[OMNI_MAX_WHEELS];    /* encoder count at the previous tick */
    omni_real integral[OMNI_MAX_WHEELS];   /* V, PID integrator */
    omni_real deriv[OMNI_MAX_WHEELS];      /* V, filtered PID derivative term */
    omni_real voltage_cmd[OMNI_MAX_WHEELS]; /* V, controller output, held until the next tick */
    unsigned flags;       /* OMNI_FLAG_* of the last tick */
    int ticked;           /* the controller has run at least once since reset */

    /* default integrator */
    omni_real substep;    /* s, the substep to try first in the next step */
    omni_w_cache w_cache; /* W as last factored (a state moved to a model with
                             other constants factors W again: model_key) */
    omni_heading_trig trig; /* cos, sin of pose[2] as the last step turned them: used
                               while pose[2] is still that heading, so a step needs
                               no libm call (a caller that sets pose[2] voids it) */
    uint64_t substeps;    /* substeps taken since reset (diagnostic) */
    uint64_t nonfinite_substeps; /* substeps rejected because a value was not finite:
                                    NaN or infinity, in fixed point a saturated value
                                    (an overflow); a run that keeps meeting them ends
                                    with OMNI_ERR_DIVERGED */
} omni_state;

/* Puts the robot at rest at the origin, heading 0, t = 0. */
#define omni_reset OMNI_ABI(omni_reset)
void omni_reset(const omni_model *m, omni_state *s);

/* Checks a state that did not come from omni_reset and the steps (built by
 * hand, or read back from bytes): OMNI_OK if every number in it is finite and
 * within what a step accepts (the bounds beyond which a step counts as
 * diverged, the held voltages within the supply, the encoder phases in
 * [0, 1), the substep within dt), else OMNI_ERR_DIVERGED. Step only states it
 * accepts: the step trusts its own. */
#define omni_state_check OMNI_ABI(omni_state_check)
int omni_state_check(const omni_model *m, const omni_state *s);

/* ---- inputs: what the world and the higher-level software provide --------- */

/* Each wheel's driver runs in the mode drive[i] (enum omni_drive); enabled = 0
 * turns every driver off whatever drive[] says. The effective mode of wheel i
 * is OMNI_DRIVE_OFF if !enabled, drive[i] otherwise:
 *   SPEED    the voltage is the controller's (controller_type), held from the
 *            tick, then limited by the driver (supply, current_limit);
 *   OFF      open terminals: no current, no motor torque, the wheel coasts
 *            (with inductance the current decays with L_a/R_a); the controller
 *            does not run for the wheel and its PID state is reset to 0;
 *   CURRENT  an ideal current loop: at every evaluation of the dynamics
 *            U = k_e w_m + R_a I_set, clamped to +-supply, with I_set =
 *            current_set[i] clamped first to +-current_limit (if > 0). Without
 *            inductance I = I_set exactly while the supply allows it; with
 *            inductance I follows I_set with the time constant L_a/R_a. The
 *            controller does not run for the wheel (PID state reset to 0). */
typedef struct {
    int frame;                           /* enum omni_frame of setpoint[] */
    omni_real setpoint[OMNI_MAX_WHEELS]; /* local: vx, vy, omega; wheels: rad/s each */
    omni_real voltage[OMNI_MAX_WHEELS];  /* V, terminal voltages (controller "none") */
    omni_real current_set[OMNI_MAX_WHEELS]; /* A, armature current set-point of an
                                               OMNI_DRIVE_CURRENT wheel (positive drives
                                               the wheel forward, as omni_outputs.current) */
    omni_real force[2];  /* N, external force on the body, in L */
    omni_real torque;    /* N m, external torque about the vertical axis */
    omni_real load[3];   /* an extra load on the wheels, shared among them as the
                            robot's weight is: load[0] N pressing the robot down,
                            load[1] and load[2] N m the moments sum N_i x_i and
                            sum N_i y_i it adds (in L). A vertical load Fz at (x, y)
                            adds (Fz, Fz x, Fz y); a horizontal force (Fx, Fy) on the
                            robot at height z adds (0, -Fx z, -Fy z). Every load mode
                            takes it; the body force is force[] alone. */
    int enabled;         /* 0: every driver off, motors coast (open terminals) */
    unsigned char drive[OMNI_MAX_WHEELS]; /* enum omni_drive of each wheel */
} omni_inputs;

/* Zero set-point in the local frame, zero voltages, current set-points,
 * forces and loads, drives enabled, every wheel in OMNI_DRIVE_SPEED. */
#define omni_inputs_init OMNI_ABI(omni_inputs_init)
void omni_inputs_init(const omni_model *m, omni_inputs *in);

/* ---- outputs: signals derived from a state and inputs ---------------------- */

typedef struct {
    omni_real t;                            /* s */
    omni_real pose[3];                      /* the state at t, so that an output is a */
    omni_real vel[3];                       /* whole record: as omni_state.pose, .vel */
    omni_real wheel[OMNI_MAX_WHEELS];       /* and .wheel */
    omni_real slip[OMNI_MAX_WHEELS];        /* m/s, s_i = v_t,i - r_i w_i */
    omni_real mu[OMNI_MAX_WHEELS];          /* 1, friction coefficient in use */
    omni_real force[OMNI_MAX_WHEELS];       /* N, traction on the robot along e_t */
    omni_real roller_force[OMNI_MAX_WHEELS]; /* N, along e_r */
    omni_real normal[OMNI_MAX_WHEELS];      /* N */
    omni_real current[OMNI_MAX_WHEELS];     /* A */
    omni_real voltage[OMNI_MAX_WHEELS];     /* V, terminal voltage after driver limits */
    omni_real torque[OMNI_MAX_WHEELS];      /* N m, motor torque k_t I (motor side) */
    omni_real wheel_set[OMNI_MAX_WHEELS];   /* rad/s, wheel side set speed */
    omni_real wheel_meas[OMNI_MAX_WHEELS];  /* rad/s, wheel side, as the encoder measured it */
    omni_real accel[3];       /* m/s^2, m/s^2, rad/s^2: inertial acceleration in L */
    omni_real power;          /* W, electrical power in: sum U I */
    unsigned flags;           /* OMNI_FLAG_* */
} omni_outputs;

/* Runs the controller tick if one is due at the state's time (every
 * steps_per_tick steps, the first at t = 0): ramps the set-point, reads the
 * encoders, computes the voltages to hold until the next tick (0 for a wheel
 * that is OFF or in CURRENT mode). Returns OMNI_ERR_INPUT (and leaves the state
 * as it was) for a non-finite input, an unknown frame or an unknown drive mode
 * of one of the model's wheels. */
#define omni_control OMNI_ABI(omni_control)
int omni_control(const omni_model *m, omni_state *s, const omni_inputs *in);

/* Advances the state by one dt with the held voltages, the inputs' drive
 * modes and current set-points, and their forces. Returns OMNI_ERR_INPUT for
 * inputs that omni_control refuses (the state unchanged), OMNI_ERR_DIVERGED
 * if the new state is non-finite or absurd, or, in the real-time profile
 * (OMNI_RT32, docs/mcu.md), if a value leaves the 32-bit kernel's formats:
 * then the state keeps its last good value; only the integrator's
 * bookkeeping, w_cache and substep, may have moved. */
#define omni_advance OMNI_ABI(omni_advance)
int omni_advance(const omni_model *m, omni_state *s, const omni_inputs *in);

/* omni_advance that also fills *out with exactly what omni_observe would
 * have given just before it (the signals at the step's start), taken from
 * the integrator's first evaluation: a caller that records every step saves
 * an evaluation of the model per step. *out is filled even when the step
 * then diverges, but not when the inputs are rejected (OMNI_ERR_INPUT). */
#define omni_advance_observed OMNI_ABI(omni_advance_observed)
int omni_advance_observed(const omni_model *m, omni_state *s, const omni_inputs *in, omni_outputs *out);

/* omni_control then omni_advance. OMNI_ERR_INPUT: nothing has run;
 * OMNI_ERR_DIVERGED is the advance's, after the controller's tick, which has
 * run and stays (a retry of the same step is omni_advance, which does not
 * tick again; a copy of the state taken before omni_step undoes both). */
#define omni_step OMNI_ABI(omni_step)
int omni_step(const omni_model *m, omni_state *s, const omni_inputs *in);

/* The signals at the state's time, with the voltages currently held. */
#define omni_observe OMNI_ABI(omni_observe)
void omni_observe(const omni_model *m, const omni_state *s, const omni_inputs *in,
                  omni_outputs *out);

/* Simulated time of a state, s. */
#define omni_time OMNI_ABI(omni_time)
omni_real omni_time(const omni_model *m, const omni_state *s);

/* ---- kinematics and curves, for callers and tests -------------------------- */

/* Wheel set speeds (rad/s) for a body velocity in L. */
#define omni_inverse_kinematics OMNI_ABI(omni_inverse_kinematics)
void omni_inverse_kinematics(const omni_model *m, const omni_real body[3],
                             omni_real wheel[OMNI_MAX_WHEELS]);

/* Body velocity in L from wheel speeds (least squares for n > 3). */
#define omni_forward_kinematics OMNI_ABI(omni_forward_kinematics)
void omni_forward_kinematics(const omni_model *m, const omni_real wheel[OMNI_MAX_WHEELS],
                             omni_real body[3]);

/* Friction coefficient at slip s for a wheel with peak mu_max, and its slope
 * d mu / d s (may be NULL). */
#define omni_friction OMNI_ABI(omni_friction)
omni_real omni_friction(const omni_model *m, omni_real mu_max, omni_real s, omni_real *slope);

/* ---- the plant alone, for a firmware test harness -------------------------
 *
 * With controller_type OMNI_CONTROLLER_NONE the library's controller is out of
 * the loop: the harness's firmware reads omni_encoder_count() and the
 * currents of omni_observe(), writes omni_inputs.voltage (the drivers still
 * apply the supply and current limits), and calls omni_run_period() once per
 * controller period. */

/* The encoder counter of wheel i (0-based) as a 32-bit up/down counter; a
 * firmware with a 16-bit timer takes the low 16 bits. */
#define omni_encoder_count OMNI_ABI(omni_encoder_count)
uint32_t omni_encoder_count(const omni_state *s, int wheel);

/* Advances one controller period (steps_per_tick steps). */
#define omni_run_period OMNI_ABI(omni_run_period)
int omni_run_period(const omni_model *m, omni_state *s, const omni_inputs *in);

#ifdef __cplusplus
}
#endif

#endif

/* SPDX-License-Identifier: MIT */
/* Model set-up: the parameter check, derived constants (the static wheel
 * loads among them), kinematics, and omni_friction over the curves of
 * contact.h. */
#include <omnisim/model.h>

#include <string.h>

#include "contact.h"
#include "integrate.h"
#include "param_check.h"

/* Inverts a 3x3 matrix; returns 0 if it is singular relative to its scale.
 * Unlike the step's invert3 (integrate.c, for W) it divides every cofactor
 * by det: here det can be large (1/r^2 terms), and a Q31.32 reciprocal of
 * it would keep few significant bits. */
static int invert3(omni_real a[3][3], omni_real inv[3][3])
{
    omni_real c00 = OMNI_MUL(a[1][1], a[2][2]) - OMNI_MUL(a[1][2], a[2][1]);
    omni_real c01 = OMNI_MUL(a[1][2], a[2][0]) - OMNI_MUL(a[1][0], a[2][2]);
    omni_real c02 = OMNI_MUL(a[1][0], a[2][1]) - OMNI_MUL(a[1][1], a[2][0]);
    omni_real det = OMNI_MUL(a[0][0], c00) + OMNI_MUL(a[0][1], c01) + OMNI_MUL(a[0][2], c02);
    omni_real scale = OMNI_R(0.0);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            scale = omni_fabs(a[i][j]) > scale ? omni_fabs(a[i][j]) : scale;
    if (!(omni_fabs(det) > OMNI_MUL(OMNI_MUL(OMNI_MUL(OMNI_R(1e-9), scale), scale), scale)))
        return 0;
    inv[0][0] = OMNI_DIV(c00, det);
    inv[1][0] = OMNI_DIV(c01, det);
    inv[2][0] = OMNI_DIV(c02, det);
    inv[0][1] = OMNI_DIV(OMNI_MUL(a[0][2], a[2][1]) - OMNI_MUL(a[0][1], a[2][2]), det);
    inv[1][1] = OMNI_DIV(OMNI_MUL(a[0][0], a[2][2]) - OMNI_MUL(a[0][2], a[2][0]), det);
    inv[2][1] = OMNI_DIV(OMNI_MUL(a[0][1], a[2][0]) - OMNI_MUL(a[0][0], a[2][1]), det);
    inv[0][2] = OMNI_DIV(OMNI_MUL(a[0][1], a[1][2]) - OMNI_MUL(a[0][2], a[1][1]), det);
    inv[1][2] = OMNI_DIV(OMNI_MUL(a[0][2], a[1][0]) - OMNI_MUL(a[0][0], a[1][2]), det);
    inv[2][2] = OMNI_DIV(OMNI_MUL(a[0][0], a[1][1]) - OMNI_MUL(a[0][1], a[1][0]), det);
    return 1;
}

/* Pseudo-inverse rows of an n x 3 matrix given by its rows: pinv = (A^T A)^-1 A^T. */
static int pseudo_inverse(omni_real rows[][3], int n, omni_real pinv[3][OMNI_MAX_WHEELS])
{
    omni_real ata[3][3] = {{OMNI_R(0)}}, inv[3][3];
    for (int i = 0; i < n; i++)
        for (int j = 0; j < 3; j++)
            for (int k = 0; k < 3; k++)
                ata[j][k] += OMNI_MUL(rows[i][j], rows[i][k]);
    if (!invert3(ata, inv))
        return 0;
    for (int j = 0; j < 3; j++)
        for (int i = 0; i < n; i++)
            pinv[j][i] =
                OMNI_MUL(inv[j][0], rows[i][0]) + OMNI_MUL(inv[j][1], rows[i][1]) + OMNI_MUL(inv[j][2], rows[i][2]);
    return 1;
}

static int check_friction_table(const omni_params *p, omni_real *peak, omni_error *err)
{
    if (p->table_count < 2 || p->table_count > OMNI_MAX_TABLE)
        return omni_param_fail(err, "friction", "table", 0, "needs 2 to 16 slip:mu points");
    if (omni_fabs(p->table_slip[0]) > OMNI_R(0.0) || omni_fabs(p->table_mu[0]) > OMNI_R(0.0))
        return omni_param_fail(err, "friction", "table", 0, "must start at 0:0 (the curve is odd)");
    *peak = OMNI_R(0.0);
    for (int k = 0; k < p->table_count; k++) {
        if (!omni_isfinite(p->table_slip[k]) || !omni_isfinite(p->table_mu[k]))
            return omni_param_fail(err, "friction", "table", 0, "has a value that is not a finite number");
        if (k > 0 && !(p->table_slip[k] > p->table_slip[k - 1]))
            return omni_param_fail(err, "friction", "table", 0, "slip values must increase");
        if (p->table_mu[k] < OMNI_R(0.0))
            return omni_param_fail(err, "friction", "table", 0, "mu values must be >= 0");
        if (p->table_mu[k] > *peak)
            *peak = p->table_mu[k];
    }
    if (!(*peak > OMNI_R(0.0)))
        return omni_param_fail(err, "friction", "table", 0, "has no positive mu");
    return OMNI_OK;
}

/* The hot loop's per-wheel constants: what omni_rhs would otherwise
 * recompute at every evaluation. */
static void derive_wheels(omni_model *m)
{
    const omni_params *p = &m->p;
    const omni_real scale[3] = {m->inv_mass, m->inv_mass, m->inv_inertia};
    for (int a = 0; a < 2; a++)
        for (int b = 0; b < 2; b++)
            m->jac_roller[a][b] = OMNI_R(0.0);
    for (int i = 0; i < m->n; i++) {
        const omni_wheel_params *w = &p->wheel[i];
        omni_wheel_derived *d = &m->wd[i];
        d->dir[0] = -m->sin_a[i];
        d->dir[1] = m->cos_a[i];
        d->dir[2] = w->distance;
        d->inv_radius = OMNI_DIV(OMNI_R(1.0), w->radius);
        d->roll[0] = m->cos_a[i];
        d->roll[1] = m->sin_a[i];
        d->fric_c = friction_atan_factor(w->mu_max);
        d->slipping_mu = OMNI_MUL(OMNI_R(0.9), w->mu_max);
        d->dw_di = OMNI_MUL(m->torque_per_amp, m->inv_j[i]);
        d->dw_df = OMNI_MUL(w->radius, m->inv_j[i]);
        d->dw_dw = OMNI_MUL(w->damping, m->inv_j[i]);
        /* Body rates Q/m: dQ/dv = D dir dir^T, dQ/dw = -r D dir (D = dF/ds);
         * the wheel: J dw/dt = ... - r F, so d/dv = -r D dir^T / J, d/dw = r^2 D / J. */
        for (int a = 0; a < 3; a++) {
            for (int b = 0; b < 3; b++)
                d->jb[a][b] = OMNI_MUL(OMNI_MUL(d->dir[a], d->dir[b]), scale[a]);
            d->jbw[a] = OMNI_MUL(OMNI_MUL(-w->radius, d->dir[a]), scale[a]);
            d->jwb[a] = OMNI_MUL(OMNI_MUL(-w->radius, d->dir[a]), m->inv_j[i]);
        }
        d->jww = OMNI_MUL(OMNI_MUL(w->radius, w->radius), m->inv_j[i]);
        d->w_weight = d->jww + d->jb[0][0] + d->jb[1][1] + d->jb[2][2];
        for (int a = 0; a < 2; a++)
            for (int b = 0; b < 2; b++)
                m->jac_roller[a][b] -=
                    OMNI_MUL(OMNI_MUL(OMNI_MUL(p->roller_damping, d->roll[a]), d->roll[b]), m->inv_mass);
    }
}

/* FNV-1a over n reals, 32 bits a product (a product a byte made every
 * model's set-up wait some 1500 cycles on the chain), each
 * word's high bits folded down after its product: a product moves bits up
 * only, and two sign bits flipped would cancel. */
static uint32_t hash_reals(uint32_t h, const omni_real *x, size_t n)
{
    for (size_t k = 0; k < n; k++) {
        uint32_t words[(sizeof x[k] + 3) / 4] = {0};
        memcpy(words, &x[k], sizeof x[k]);
        for (size_t w = 0; w < sizeof words / sizeof words[0]; w++) {
            h = (h ^ words[w]) * 16777619u;
            h ^= h >> 15;
        }
    }
    return h;
}

/* A key of the constants the velocity block's Jacobian is made of, so that a
 * state's cached W is factored again when it is moved to another model. */
static uint32_t jacobian_key(const omni_model *m)
{
    const omni_params *p = &m->p;
    const omni_real scalars[] = {omni_from_int(m->n), p->inductance, p->resistance, m->inv_mass, m->inv_inertia,
                                 m->emf_per_wheel, m->torque_per_amp, m->jac_roller[0][0], m->jac_roller[0][1],
                                 m->jac_roller[1][0], m->jac_roller[1][1]};
    uint32_t h = hash_reals(2166136261u, scalars, sizeof scalars / sizeof scalars[0]);
    for (int i = 0; i < m->n; i++) {
        const omni_wheel_derived *d = &m->wd[i];
        const omni_real wheel[] = {d->dw_di, d->dw_dw, d->jww, d->jb[0][0], d->jb[1][1], d->jb[2][2],
                                   d->jbw[0], d->jbw[1], d->jbw[2], d->jwb[0], d->jwb[1], d->jwb[2]};
        h = hash_reals(h, wheel, sizeof wheel / sizeof wheel[0]);
    }
    return h;
}

/* The controller period as a whole number of steps. */
static int derive_tick(omni_model *m, const omni_params *p, omni_error *err)
{
    omni_real ratio = OMNI_DIV(p->period, p->dt);
    omni_real steps = omni_floor(ratio + OMNI_R(0.5));
    /* (in fixed point dt and period are rounded to 2^-32 s: the ratio is off
     * by up to ratio 2^-32 / dt, 2.3e-6 relative at dt = 0.1 ms) */
    const omni_real slack = OMNI_MUL(OMNI_R(1e-6), ratio) + OMNI_DIV(OMNI_MUL(ratio, OMNI_EPS + OMNI_EPS), p->dt);
    if (steps < OMNI_R(1.0) || omni_fabs(ratio - steps) > slack)
        return omni_param_fail(err, "controller", "period", 0, "must be a whole multiple of sim.dt");
    if (steps > OMNI_R(1e6))
        return omni_param_fail(err, "controller", "period", 0, "is more than a million steps");
    m->steps_per_tick = (int)omni_to_int(steps);
    return OMNI_OK;
}

/* The wheels' directions and inertias, and the forward kinematics (the
 * pseudo-inverse of the ground-speed rows); pos gets each wheel's row of the
 * static equilibrium (1, x_i, y_i) for static_loads. */
static int derive_geometry(omni_model *m, const omni_params *p, omni_real pos[OMNI_MAX_WHEELS][3], omni_error *err)
{
    const int n = m->n;
    omni_real kin[OMNI_MAX_WHEELS][3];
    for (int i = 0; i < n; i++) {
        const omni_wheel_params *w = &p->wheel[i];
        m->sin_a[i] = omni_sin(w->angle);
        m->cos_a[i] = omni_cos(w->angle);
        m->j_eff[i] = w->inertia + OMNI_MUL(OMNI_MUL(p->gear_ratio, p->gear_ratio), p->rotor_inertia);
        if (!(m->j_eff[i] > OMNI_R(0.0)))
            return omni_param_fail(err, "wheel", "inertia", i + 1, "and motor.rotor_inertia are both 0: no inertia");
        kin[i][0] = -m->sin_a[i];
        kin[i][1] = m->cos_a[i];
        kin[i][2] = w->distance;
        pos[i][0] = OMNI_R(1.0);
        pos[i][1] = OMNI_MUL(w->distance, m->cos_a[i]);
        pos[i][2] = OMNI_MUL(w->distance, m->sin_a[i]);
    }

    if (!pseudo_inverse(kin, n, m->fk))
        return omni_param_fail(err, "wheel", "angle_deg", 0,
                    "the wheel directions leave the body uncontrollable (some motion moves no wheel)");
    for (int j = 0; j < 3; j++)
        for (int i = 0; i < n; i++)
            m->fk[j][i] = OMNI_MUL(m->fk[j][i], p->wheel[i].radius);
    return OMNI_OK;
}

/* Wheel loads at rest (docs/model.md, "Wheel loads"): load mode given takes
 * the scenario's N_i; cog the static equilibrium sum N_i = m g, sum N_i p_i
 * = m g p_cg, N = P b with P the minimum-norm inverse of the equilibrium
 * rows pos. Also the load transfer per unit m h a that load mode dynamic
 * adds (dynamics.h). */
static int static_loads(omni_model *m, const omni_params *p, omni_real pos[OMNI_MAX_WHEELS][3], omni_error *err)
{
    omni_real pinv[3][OMNI_MAX_WHEELS];
    if (!pseudo_inverse(pos, m->n, pinv))
        return omni_param_fail(err, "wheel", "angle_deg", 0, "the wheels stand on one line: the robot would tip");
    omni_real weight = OMNI_MUL(p->mass, p->gravity);
    for (int i = 0; i < m->n; i++) {
        if (p->load_mode == OMNI_LOAD_GIVEN)
            m->load_static[i] = p->wheel[i].normal;
        else
            m->load_static[i] =
                OMNI_MUL(weight, pinv[0][i] + OMNI_MUL(pinv[1][i], p->cog_x) + OMNI_MUL(pinv[2][i], p->cog_y));
        m->load_share[i] = pinv[0][i];
        m->load_transfer[0][i] = -pinv[1][i];
        m->load_transfer[1][i] = -pinv[2][i];
        if (p->load_mode != OMNI_LOAD_GIVEN && m->load_static[i] < OMNI_MUL(-OMNI_R(1e-9), weight))
            return omni_param_fail(err, "load", "cog_x", 0,
                        "puts the centre of gravity outside the wheels' support polygon");
        if (m->load_static[i] < OMNI_R(0.0))
            m->load_static[i] = OMNI_R(0.0);
    }
    return OMNI_OK;
}

/* The drive train's and the controller's constants of the hot loop. */
static int derive_drive(omni_model *m, const omni_params *p, omni_error *err)
{
    for (int i = 0; i < m->n; i++)
        m->inv_j[i] = OMNI_DIV(OMNI_R(1.0), m->j_eff[i]);
    m->inv_mass = OMNI_DIV(OMNI_R(1.0), p->mass);
    m->inv_inertia = OMNI_DIV(OMNI_R(1.0), p->inertia);
    m->emf_per_wheel = OMNI_MUL(p->ke, p->gear_ratio);
    m->torque_per_amp = OMNI_MUL(OMNI_MUL(p->gear_efficiency, p->gear_ratio), p->kt);
    m->inv_resistance = OMNI_DIV(OMNI_R(1.0), p->resistance);
    m->inv_inductance = p->inductance > OMNI_R(0.0) ? OMNI_DIV(OMNI_R(1.0), p->inductance) : OMNI_R(0.0);
    m->gear_loss_per_amp_speed = OMNI_MUL(OMNI_MUL(OMNI_R(1.0) - p->gear_efficiency, p->kt), p->gear_ratio);
    m->counts_to_speed =
        p->cpr > 0 ? OMNI_DIV(OMNI_MUL(OMNI_R(2.0), OMNI_PI), OMNI_MUL(omni_from_int(p->cpr), p->period)) : OMNI_R(0.0);
    m->counts_per_rad = OMNI_DIV(omni_from_int(p->cpr), OMNI_MUL(OMNI_R(2.0), OMNI_PI));
    if (p->cpr > 0 && !(omni_isfinite(m->counts_per_rad) && m->counts_to_speed > OMNI_R(0.0)))
        return omni_param_fail(err, "encoder", "cpr", 0, "is beyond the range of this build's numbers");
    m->inv_gear_ratio = OMNI_DIV(OMNI_R(1.0), p->gear_ratio);
    m->inv_kd_filter = OMNI_DIV(OMNI_R(1.0), p->kd_filter + p->period);
    return OMNI_OK;
}

/* Every reciprocal derived above is a number of this build: a value within
 * its range can still be so small that its reciprocal is not (a resistance of
 * 1e-310 ohm: 1/R is infinite, and every current with it). */
static int check_reciprocals(const omni_model *m, omni_error *err)
{
    static const char why[] = "is so small that its reciprocal is beyond the range of this build's numbers";
    const struct {
        omni_real value;
        const char *section, *key;
    } global[] = {
        {m->inv_mass, "robot", "mass"},
        {m->inv_inertia, "robot", "inertia"},
        {m->inv_resistance, "motor", "resistance"},
        {m->inv_inductance, "motor", "inductance"},
        {m->inv_gear_ratio, "gear", "ratio"},
        {m->inv_kd_filter, "controller", "kd_filter"},
        {m->knee_slip, "friction", m->p.friction_model == OMNI_FRICTION_ATAN ? "k" : "knee"},
    };
    for (size_t k = 0; k < sizeof global / sizeof global[0]; k++)
        if (!omni_isfinite(global[k].value))
            return omni_param_fail(err, global[k].section, global[k].key, 0, why);
    for (int i = 0; i < m->n; i++) {
        if (!omni_isfinite(m->inv_j[i]))
            return omni_param_fail(err, "wheel", "inertia", i + 1, why);
        if (!omni_isfinite(m->wd[i].inv_radius))
            return omni_param_fail(err, "wheel", "radius", i + 1, why);
    }
    return OMNI_OK;
}

#if defined(OMNI_RT32)
/* The real-time profile steps by the 32-bit kernel alone: a model it does
 * not take is refused, by the first parameter that keeps it out
 * (omni_q_fits), and so is the RK4 integrator, which the profile leaves out. */
#define BEYOND_KERNEL "is beyond the real-time profile's kernel (docs/mcu.md)"
static int check_realtime(const omni_model *m, omni_error *err)
{
    omni_q_misfit why;
    if (m->p.integrator != OMNI_INTEGRATOR_DEFAULT)
        return omni_param_fail(err, "sim", "integrator", 0, BEYOND_KERNEL);
    if (!omni_q_fits(m, &why))
        return omni_param_fail(err, why.section, why.key, why.wheel,
                               why.by_loads ? "with these loads and mu_max " BEYOND_KERNEL : BEYOND_KERNEL);
    return OMNI_OK;
}
#endif

int omni_model_init(omni_model *m, const omni_params *p, omni_error *err)
{
    int rc = omni_check_table_ranges(p, err);
    if (rc != OMNI_OK)
        return rc;

    m->p = *p;
    m->n = p->wheel_count;
    omni_real pos[OMNI_MAX_WHEELS][3];
    rc = derive_tick(m, p, err);
    if (rc != OMNI_OK)
        return rc;
    rc = derive_geometry(m, p, pos, err);
    if (rc != OMNI_OK)
        return rc;
    rc = static_loads(m, p, pos, err);
    if (rc != OMNI_OK)
        return rc;
    rc = derive_drive(m, p, err);
    if (rc != OMNI_OK)
        return rc;
    derive_wheels(m);
    m->jacobian_key = jacobian_key(m);

    m->knee_slip = p->friction_model == OMNI_FRICTION_LINEAR ? p->friction_knee :
                   p->friction_model == OMNI_FRICTION_TABLE  ? p->table_slip[1] :
                                                               OMNI_DIV(OMNI_R(1.0), p->friction_k);
    rc = check_reciprocals(m, err);
    if (rc != OMNI_OK)
        return rc;

    m->table_peak = OMNI_R(1.0);
    if (!OMNI_KERNEL32_ONLY && p->friction_model == OMNI_FRICTION_TABLE) {
        rc = check_friction_table(p, &m->table_peak, err);
        if (rc != OMNI_OK)
            return rc;
    }
#if defined(OMNI_NUM_FIXED)
    omni_q_model_init(m);
#endif
#if defined(OMNI_RT32)
    return check_realtime(m, err);
#else
    return OMNI_OK;
#endif
}

omni_real omni_time(const omni_model *m, const omni_state *s)
{
    return omni_mul_int(m->p.dt, s->step); /* (fixed point: not through a real step count, which ends at 2^27) */
}

void omni_inverse_kinematics(const omni_model *m, const omni_real body[3], omni_real wheel[OMNI_MAX_WHEELS])
{
    for (int i = 0; i < m->n; i++)
        wheel[i] = rolling_wheel_speed(&m->wd[i], body);
}

void omni_forward_kinematics(const omni_model *m, const omni_real wheel[OMNI_MAX_WHEELS], omni_real body[3])
{
    for (int j = 0; j < 3; j++) {
        omni_real sum = OMNI_R(0.0);
        for (int i = 0; i < m->n; i++)
            sum += OMNI_MUL(m->fk[j][i], wheel[i]);
        body[j] = sum;
    }
}

omni_real omni_friction(const omni_model *m, omni_real mu_max, omni_real s, omni_real *slope)
{
    const omni_params *p = &m->p;
    omni_real mu, dmu;
    if (!OMNI_KERNEL32_ONLY && p->friction_model == OMNI_FRICTION_LINEAR) {
        mu = friction_linear(mu_max, p->friction_knee, s, &dmu);
    } else if (!OMNI_KERNEL32_ONLY && p->friction_model == OMNI_FRICTION_TABLE) {
        mu = friction_table(p, m->table_peak, mu_max, s, &dmu);
    } else {
        const omni_real ks = OMNI_MUL(p->friction_k, s);
        mu = friction_atan(friction_atan_factor(mu_max), p->friction_k, ks, omni_atan(ks), &dmu);
    }
    if (slope != NULL)
        *slope = dmu;
    return mu;
}

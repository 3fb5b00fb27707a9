/* SPDX-License-Identifier: MIT */
/* The yardstick of `make bench-sweep`: what a careful user would write by
 * hand for a study of the paper's robot. A fixed-step classic RK4 loop at the
 * scenario's dt over the same equations (docs/model.md: slip, the atan
 * friction curve, the given wheel loads, quasi-static DC motors through the
 * gearbox, the rigid body in its rotating frame, the pose), with the same
 * discrete PI speed controller ticking every step, in plain double, and
 * nothing else: no substep control, no signals, no energies, no metrics, no
 * checks. It reads the scenario's parameters and set-points and refuses a
 * scenario outside that model.
 *
 * Usage: omnisim-rk4-yardstick SCENARIO.ini RUNS
 * Runs the scenario RUNS times and prints the wall time of the runs, the
 * steps per second and the final state, so that its trajectory can be held
 * against `omnisim run`'s. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "bench_scenario.h"

enum { WHEELS = 3, STATE = 6 + 2 * WHEELS }; /* pose, velocity, wheel speeds, wheel angles */

/* The robot's constants as the user derives them from the parameters. */
typedef struct {
    double dir[WHEELS][3]; /* (-sin a, cos a, L): ground speed = dir . v */
    double roll[WHEELS][2]; /* roller axis (cos a, sin a) */
    double radius[WHEELS], inv_j[WHEELS], damping[WHEELS], normal[WHEELS], fric_c[WHEELS];
    double k, c_roll, mass, inertia, emf_k, torque_k, resistance, supply;
    double gear, kp, ki, period;
    double counts_per_rad, phase[WHEELS]; /* the encoders (cpr 0: ideal) */
} robot;

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* dy/dt at y = (x, y, heading, vx, vy, omega, w1..w3, wheel angles) with the voltages u. */
static void rhs(const robot *r, const double *y, const double *u, double *dy)
{
    const double *v = &y[3];
    double q[3] = {0.0, 0.0, 0.0};
    for (int i = 0; i < WHEELS; i++) {
        const double *d = r->dir[i];
        const double slip = d[0] * v[0] + d[1] * v[1] + d[2] * v[2] - r->radius[i] * y[6 + i];
        const double force = -r->fric_c[i] * atan(r->k * slip) * r->normal[i];
        const double roller_speed = r->roll[i][0] * v[0] + r->roll[i][1] * v[1];
        const double roller = -r->c_roll * roller_speed;
        double volts = u[i] > r->supply ? r->supply : (u[i] < -r->supply ? -r->supply : u[i]);
        const double current = (volts - r->emf_k * y[6 + i]) / r->resistance;
        dy[6 + i] = (r->torque_k * current - r->radius[i] * force - r->damping[i] * y[6 + i]) * r->inv_j[i];
        dy[6 + WHEELS + i] = y[6 + i];
        q[0] += force * d[0] + roller * r->roll[i][0];
        q[1] += force * d[1] + roller * r->roll[i][1];
        q[2] += force * d[2];
    }
    const double c = cos(y[2]), s = sin(y[2]);
    dy[0] = v[0] * c - v[1] * s;
    dy[1] = v[0] * s + v[1] * c;
    dy[2] = v[2];
    dy[3] = q[0] / r->mass + v[2] * v[1];
    dy[4] = q[1] / r->mass - v[2] * v[0];
    dy[5] = q[2] / r->inertia;
}

static void rk4_step(const robot *r, double *y, const double *u, double h)
{
    double k1[STATE], k2[STATE], k3[STATE], k4[STATE], t[STATE];
    rhs(r, y, u, k1);
    for (int j = 0; j < STATE; j++)
        t[j] = y[j] + 0.5 * h * k1[j];
    rhs(r, t, u, k2);
    for (int j = 0; j < STATE; j++)
        t[j] = y[j] + 0.5 * h * k2[j];
    rhs(r, t, u, k3);
    for (int j = 0; j < STATE; j++)
        t[j] = y[j] + h * k3[j];
    rhs(r, t, u, k4);
    for (int j = 0; j < STATE; j++)
        y[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
}

/* One run of the scenario; y gets the final state. */
static void run(const robot *r, const scenario *sc, double dt, long steps, double *y)
{
    double integral[WHEELS] = {0.0, 0.0, 0.0}, u[WHEELS], set[3] = {0.0, 0.0, 0.0};
    long counts_before[WHEELS] = {0, 0, 0};
    omni_inputs in = {0};
    double next_event = -INFINITY;
    for (int j = 0; j < STATE; j++)
        y[j] = 0.0;
    for (long k = 0; k < steps; k++) {
        const double t = (double)k * dt;
        if (t + 1e-9 >= next_event) {
            scenario_inputs_at(sc, t, &in);
            next_event = scenario_next_event(sc, t);
            for (int j = 0; j < 3; j++)
                set[j] = omni_to_double(in.setpoint[j]);
        }
        /* the PI tick: conditional integration, as the model's controller */
        for (int i = 0; i < WHEELS; i++) {
            const double *d = r->dir[i];
            const double wheel_set = (d[0] * set[0] + d[1] * set[1] + d[2] * set[2]) / r->radius[i];
            double measured = r->gear * y[6 + i];
            if (r->counts_per_rad > 0.0) { /* counts since the last tick, as speed */
                const long counts = (long)floor(r->phase[i] + r->counts_per_rad * r->gear * y[6 + WHEELS + i]);
                measured = (double)(counts - counts_before[i]) / (r->counts_per_rad * r->period);
                counts_before[i] = counts;
            }
            const double e = r->gear * wheel_set - measured;
            const double step_i = r->ki * r->period * e;
            u[i] = r->kp * e + integral[i] + step_i;
            if (u[i] <= r->supply && u[i] >= -r->supply)
                integral[i] += step_i;
        }
        rk4_step(r, y, u, dt);
    }
}

int main(int argc, char **argv)
{
    if (argc != 3) {
        fprintf(stderr, "usage: %s SCENARIO.ini RUNS\n", argv[0]);
        return 2;
    }
    scenario *sc = bench_scenario_load(argv[1]);
    const omni_params *p = &sc->params;
    omni_model m;
    omni_error perr;
    if (omni_model_init(&m, p, &perr) != OMNI_OK) {
        fprintf(stderr, "%s.%s %s\n", perr.section, perr.key, perr.message);
        return 2;
    }
    const double dt = omni_to_double(p->dt);
    if (p->wheel_count != WHEELS || p->friction_model != OMNI_FRICTION_ATAN || p->inductance > 0 ||
        p->current_limit > 0 || p->controller_type != OMNI_CONTROLLER_PID || p->kd > 0 ||
        p->accel_limit > 0 || p->load_mode == OMNI_LOAD_DYNAMIC || fabs(omni_to_double(p->period) - dt) > 1e-12) {
        fprintf(stderr, "%s: the yardstick models three wheels, the atan curve, quasi-static motors without a "
                        "current limit, a PI ticking every step, no ramp, static loads\n",
                argv[1]);
        return 2;
    }
    robot r;
    for (int i = 0; i < WHEELS; i++) {
        const omni_wheel_params *w = &p->wheel[i];
        const double a = omni_to_double(w->angle);
        r.dir[i][0] = -sin(a);
        r.dir[i][1] = cos(a);
        r.dir[i][2] = omni_to_double(w->distance);
        r.roll[i][0] = cos(a);
        r.roll[i][1] = sin(a);
        r.radius[i] = omni_to_double(w->radius);
        r.inv_j[i] = 1.0 / (omni_to_double(w->inertia) + omni_to_double(p->gear_ratio) *
                                                             omni_to_double(p->gear_ratio) *
                                                             omni_to_double(p->rotor_inertia));
        r.damping[i] = omni_to_double(w->damping);
        r.normal[i] = omni_to_double(m.load_static[i]); /* the given loads, or the centre of gravity's */
        r.fric_c[i] = 2.0 * omni_to_double(w->mu_max) / 3.14159265358979323846;
    }
    r.k = omni_to_double(p->friction_k);
    r.c_roll = omni_to_double(p->roller_damping);
    r.mass = omni_to_double(p->mass);
    r.inertia = omni_to_double(p->inertia);
    r.gear = omni_to_double(p->gear_ratio);
    r.emf_k = omni_to_double(p->ke) * r.gear;
    r.torque_k = omni_to_double(p->gear_efficiency) * r.gear * omni_to_double(p->kt);
    r.resistance = omni_to_double(p->resistance);
    r.supply = omni_to_double(p->supply);
    r.kp = omni_to_double(p->kp);
    r.ki = omni_to_double(p->ki);
    r.period = omni_to_double(p->period);
    r.counts_per_rad = (double)p->cpr / (2.0 * 3.14159265358979323846);
    omni_state s0;
    omni_reset(&m, &s0); /* the encoders' phases of the scenario's seed */
    for (int i = 0; i < WHEELS; i++)
        r.phase[i] = omni_to_double(s0.enc_phase[i]);

    const long runs = atol(argv[2]), steps = lround(sc->duration / dt);
    double y[STATE];
    const double start = now();
    for (long k = 0; k < runs; k++)
        run(&r, sc, dt, steps, y);
    const double wall = now() - start;
    printf("rk4 yardstick: %ld runs of %ld steps in %.4f s (%.0f runs/s, %.0f steps/s)\n", runs, steps, wall,
           (double)runs / wall, (double)(runs * steps) / wall);
    printf("final: x %.6f y %.6f heading %.6f vx %.6f vy %.6f omega %.6f\n", y[0], y[1], y[2], y[3], y[4], y[5]);
    free(sc);
    return 0;
}

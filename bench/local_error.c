/* SPDX-License-Identifier: MIT */
/* `make bench-local-error`: the default integrator's local error, step by
 * step, over a window of a scenario. At each step from T0 to T1 the state the
 * run has reached is advanced by one dt with the scenario's step, by two steps
 * of dt/2, and by RK4 at 1e-5 s (the reference), all with the same held
 * voltages; it prints omega's and each wheel's error per millisecond at dt and
 * at dt/2. Their ratio is the local order: 4 where ROS2's error goes as h^3, 2
 * where it goes as h^2 (docs/model.md, "Integrators": the hard stop).
 * Usage: omnisim-local-error SCENARIO.ini T0 T1 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "bench_scenario.h"

static void model_at(const scenario *sc, int integrator, double dt, omni_model *m)
{
    omni_params p = sc->params;
    omni_error err;
    p.integrator = integrator;
    p.dt = omni_from_double(dt);
    if (omni_model_init(m, &p, &err) != OMNI_OK) {
        fprintf(stderr, "local-error: %s.%s %s\n", err.section, err.key, err.message);
        exit(2);
    }
}

/* s advanced by `steps` steps of m, or exit on a failure. */
static omni_state advanced(const omni_model *m, omni_state s, const omni_inputs *in, long steps)
{
    for (long k = 0; k < steps; k++)
        if (omni_advance(m, &s, in) != OMNI_OK) {
            fprintf(stderr, "local-error: a step failed\n");
            exit(1);
        }
    return s;
}

int main(int argc, char **argv)
{
    if (argc != 4) {
        fprintf(stderr, "usage: omnisim-local-error SCENARIO.ini T0 T1\n");
        return 2;
    }
    scenario *sc = bench_scenario_load(argv[1]);
    const double t0 = strtod(argv[2], NULL), t1 = strtod(argv[3], NULL), dt = 1e-3, dt_ref = 1e-5;
    if (!(t0 >= 0.0 && t1 > t0 && t1 < sc->duration)) {
        fprintf(stderr, "local-error: the window must lie within the run (0 to %g s)\n", sc->duration);
        return 2;
    }
    omni_model m, half, ref;
    model_at(sc, OMNI_INTEGRATOR_DEFAULT, dt, &m);
    model_at(sc, OMNI_INTEGRATOR_DEFAULT, dt / 2.0, &half);
    model_at(sc, OMNI_INTEGRATOR_RK4, dt_ref, &ref);
    omni_state s;
    omni_inputs in;
    omni_reset(&m, &s);
    omni_inputs_init(&m, &in);
    printf("local error per ms of the default integrator on %s, each step from the run's state:\n", argv[1]);
    printf("%7s %11s %11s %6s", "t (s)", "omega dt", "omega dt/2", "ratio");
    for (int i = 0; i < m.n; i++)
        printf("  w%d dt      w%d dt/2", i + 1, i + 1);
    printf("\n");
    double next_event = -INFINITY;
    const long steps = lround(sc->duration / dt);
    for (long k = 0; k < steps; k++) {
        const double t = (double)k * dt;
        if (t + 1e-9 >= next_event) { /* as omnisim run does */
            scenario_inputs_at(sc, t, &in);
            next_event = scenario_next_event(sc, t);
        }
        if (omni_control(&m, &s, &in) != OMNI_OK)
            return 1;
        if (t >= t0 - 1e-9 && t <= t1 + 1e-9) {
            const omni_state a = advanced(&m, s, &in, 1), b = advanced(&half, s, &in, 2);
            const omni_state r = advanced(&ref, s, &in, lround(dt / dt_ref));
            const double ea = omni_to_double(a.vel[2]) - omni_to_double(r.vel[2]);
            const double eb = omni_to_double(b.vel[2]) - omni_to_double(r.vel[2]);
            printf("%7.3f %11.3e %11.3e %6.2f", t, ea, eb, fabs(eb) > 0.0 ? fabs(ea / eb) : 0.0);
            for (int i = 0; i < m.n; i++)
                printf("  %9.2e  %9.2e", omni_to_double(a.wheel[i]) - omni_to_double(r.wheel[i]),
                       omni_to_double(b.wheel[i]) - omni_to_double(r.wheel[i]));
            printf("\n");
        }
        if (omni_advance(&m, &s, &in) != OMNI_OK)
            return 1;
    }
    free(sc);
    return 0;
}

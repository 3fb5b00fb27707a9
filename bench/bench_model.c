/* SPDX-License-Identifier: MIT */
/* `make bench`: speed and accuracy of the model on a scenario (default
 * scenarios/paper_fig5.ini), measured in one run so that ratios compare like
 * with like:
 *   - steps per second and simulated seconds per wall second of the model
 *     alone (set-point schedule, controller, integrator), for both integrators;
 *   - the same through the CLI (`omnisim run --no-plots`, CSV at every step),
 *     which is the model plus CSV output plus process start;
 *   - the whole `omnisim run` with its pictures (the figure by gnuplot, the
 *     field view by OSMesa), as a user waits for it;
 *   - the default integrator's error against a converged RK4 reference, at
 *     the end and worst over the run (`SCENARIO --accuracy [DT]`: that table
 *     alone, at the step DT).
 * Targets (issue "The model library and omnisim run"): the default within
 * 1 mm, 1e-3 rad and 1e-3 m/s of the reference over the whole run; the model
 * alone >= 5000x real time; a CLI run writing CSV at 1 ms >= 300x; the run
 * with its pictures under 0.4 s wall. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "bench_scenario.h"

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

typedef struct {
    double pose[3], vel[3], wheel[OMNI_MAX_WHEELS];
} sample;

/* Runs the scenario with the given integrator and step; stores a sample every
 * `every` steps (if samples) and returns the number of steps, or -1 on divergence;
 * the integrator's substeps per step into *substeps_per_step if not NULL. */
static long simulate_counting(const scenario *sc, int integrator, double dt, long every, sample *samples,
                              double *substeps_per_step)
{
    omni_params p = sc->params;
    p.integrator = integrator;
    p.dt = omni_from_double(dt);
    omni_model m;
    omni_error err;
    if (omni_model_init(&m, &p, &err) != OMNI_OK) {
        fprintf(stderr, "bench: %s.%s %s\n", err.section, err.key, err.message);
        exit(2);
    }
    omni_state s;
    omni_inputs in;
    omni_reset(&m, &s);
    omni_inputs_init(&m, &in);
    long steps = lround(sc->duration / dt);
    double next_event = -INFINITY;
    for (long k = 0;; k++) {
        if ((double)k * dt + 1e-9 >= next_event) { /* as omnisim run does */
            scenario_inputs_at(sc, (double)k * dt, &in);
            next_event = scenario_next_event(sc, (double)k * dt);
        }
        omni_control(&m, &s, &in);
        if (samples != NULL && k % every == 0) {
            sample *o = &samples[k / every];
            for (int j = 0; j < 3; j++) {
                o->pose[j] = omni_to_double(s.pose[j]);
                o->vel[j] = omni_to_double(s.vel[j]);
            }
            for (int i = 0; i < OMNI_MAX_WHEELS; i++)
                o->wheel[i] = i < m.n ? omni_to_double(s.wheel[i]) : 0.0;
        }
        if (k == steps) {
            if (substeps_per_step != NULL)
                *substeps_per_step = steps > 0 ? (double)s.substeps / (double)steps : 0.0;
            return steps;
        }
        if (omni_advance(&m, &s, &in) != OMNI_OK)
            return -1;
    }
}

static long simulate(const scenario *sc, int integrator, double dt, long every, sample *samples)
{
    return simulate_counting(sc, integrator, dt, every, samples, NULL);
}

/* Steps per second of the fastest of the runs made in at least min_wall
 * seconds (at least 20): on a shared machine the fastest run is the one
 * least disturbed by others, and what the code itself costs. Also returns
 * the median in *median (if not NULL), to show the spread. */
static int compare_doubles(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double steps_per_second(const scenario *sc, int integrator, double dt, double min_wall, double *median)
{
    enum { MAX_RUNS = 100000 };
    static double rates[MAX_RUNS];
    int runs = 0;
    double start = now();
    do {
        double t0 = now();
        long steps = simulate(sc, integrator, dt, 1, NULL);
        double t1 = now();
        if (steps < 0)
            return 0.0;
        rates[runs++] = (double)steps / (t1 - t0);
    } while (runs < MAX_RUNS && (runs < 20 || now() - start < min_wall));
    qsort(rates, (size_t)runs, sizeof rates[0], compare_doubles);
    if (median != NULL)
        *median = rates[runs / 2];
    return rates[runs - 1];
}

/* Wall time of one `omnisim run` (--no-plots unless plots), the best of reps (at most 32); the
 * median too in *median, if not NULL. */
static double cli_seconds(const char *cli, const char *path, int reps, int plots, double *median)
{
    double times[32];
    char dir[] = "/tmp/omnisim-bench-XXXXXX";
    if (reps < 1 || reps > 32 || mkdtemp(dir) == NULL)
        return -1.0;
    for (int r = 0; r < reps; r++) {
        double start = now();
        fflush(stdout);
        pid_t pid = fork();
        if (pid == 0) {
            if (freopen("/dev/null", "w", stdout) == NULL)
                _exit(127);
            if (plots)
                execl(cli, cli, "run", path, "-o", dir, (char *)NULL);
            else
                execl(cli, cli, "run", path, "-o", dir, "--no-plots", (char *)NULL);
            _exit(127);
        }
        int status;
        if (pid < 0 || waitpid(pid, &status, 0) < 0 || !WIFEXITED(status) || WEXITSTATUS(status) != 0)
            return -1.0;
        times[r] = now() - start;
    }
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    if (system(cmd) != 0)
        return -1.0;
    qsort(times, (size_t)reps, sizeof times[0], compare_doubles);
    if (median != NULL)
        *median = times[reps / 2];
    return times[0];
}

/* Prints an integrator's error at dt against RK4 at 1e-5 s; returns 1 if
 * within the targets over the whole run. */
static int accuracy(const scenario *sc, int integrator, double dt, const char *label)
{
    const double dt_ref = 1e-5;
    const long ratio = lround(dt / dt_ref), rows = lround(sc->duration / dt) + 1;
    double substeps = 0.0;
    sample *ref = calloc((size_t)rows, sizeof *ref), *fine = calloc((size_t)rows, sizeof *fine);
    sample *def = calloc((size_t)rows, sizeof *def);
    if (ref == NULL || fine == NULL || def == NULL)
        exit(1);
    if (simulate(sc, OMNI_INTEGRATOR_RK4, dt_ref, ratio, ref) < 0 ||
        simulate(sc, OMNI_INTEGRATOR_RK4, dt_ref / 2, 2 * ratio, fine) < 0 ||
        simulate_counting(sc, integrator, dt, 1, def, &substeps) < 0) {
        printf("accuracy: a run diverged\n");
        exit(1);
    }
    double worst_pos = 0, worst_head = 0, conv = 0;
    double worst_vel[2] = {0, 0}, worst_vel_t[2] = {0, 0}; /* linear (vx or vy, m/s); omega (rad/s) */
    int worst_lin_j = 0, worst_wheel_i = 0;
    double worst_wheel = 0, worst_wheel_t = 0; /* rad/s */
    for (long k = 0; k < rows; k++) {
        for (int i = 0; i < OMNI_MAX_WHEELS; i++)
            if (fabs(def[k].wheel[i] - ref[k].wheel[i]) > worst_wheel) {
                worst_wheel = fabs(def[k].wheel[i] - ref[k].wheel[i]);
                worst_wheel_t = (double)k * dt;
                worst_wheel_i = i;
            }
        worst_pos = fmax(worst_pos, hypot(def[k].pose[0] - ref[k].pose[0], def[k].pose[1] - ref[k].pose[1]));
        worst_head = fmax(worst_head, fabs(def[k].pose[2] - ref[k].pose[2]));
        for (int j = 0; j < 3; j++) {
            int kind = j == 2;
            if (fabs(def[k].vel[j] - ref[k].vel[j]) > worst_vel[kind]) {
                worst_vel[kind] = fabs(def[k].vel[j] - ref[k].vel[j]);
                worst_vel_t[kind] = (double)k * dt;
                if (!kind)
                    worst_lin_j = j;
            }
            conv = fmax(conv, fabs(fine[k].pose[j] - ref[k].pose[j]));
        }
    }
    const sample *a = &def[rows - 1], *b = &ref[rows - 1];
    static const char *const names[] = {"vx", "vy", "omega"};
    printf("%s at %g s against RK4 at %g s, %s\n",
           integrator == OMNI_INTEGRATOR_RK4 ? "rk4 (for scale)" : "default integrator", dt, dt_ref, label);
    printf("  (the reference: halving its step moves the pose by %.2g)\n", conv);
    if (integrator != OMNI_INTEGRATOR_RK4)
        printf("  substeps per step: %.4f\n", substeps);
    printf("  final: position %.3g m, heading %.3g rad, velocity vx %.3g, vy %.3g m/s, omega %.3g rad/s\n",
           hypot(a->pose[0] - b->pose[0], a->pose[1] - b->pose[1]), fabs(a->pose[2] - b->pose[2]),
           a->vel[0] - b->vel[0], a->vel[1] - b->vel[1], a->vel[2] - b->vel[2]);
    printf("  worst over the run: position %.3g m, heading %.3g rad, velocity %.3g m/s (%s at t = %.3f s), "
           "omega %.3g rad/s (at t = %.3f s)\n",
           worst_pos, worst_head, worst_vel[0], names[worst_lin_j], worst_vel_t[0], worst_vel[1], worst_vel_t[1]);
    printf("  worst wheel speed %.3g rad/s (wheel %d at t = %.3f s)\n", worst_wheel, worst_wheel_i + 1, worst_wheel_t);
    free(ref);
    free(fine);
    free(def);
    return worst_pos <= 1e-3 && worst_head <= 1e-3 && worst_vel[0] <= 1e-3 && worst_vel[1] <= 1e-3 &&
           worst_wheel <= 2e-2;
}

int main(int argc, char **argv)
{
    const char *path = argc > 1 ? argv[1] : "scenarios/paper_fig5.ini";
    /* `--accuracy [DT]`: the table alone, at the step DT (s; default 1 ms) */
    const int accuracy_only = argc > 2 && strcmp(argv[2], "--accuracy") == 0;
    const char *cli = getenv("OMNISIM_CLI") != NULL ? getenv("OMNISIM_CLI") : "build/omnisim";
    scenario *sc = bench_scenario_load(path);
    const double dt = accuracy_only && argc > 3 ? strtod(argv[3], NULL) : 1e-3;
    if (!(dt >= 1e-5 && dt <= 1e-2) || fabs(dt / 1e-5 - (double)lround(dt / 1e-5)) > 1e-6) {
        fprintf(stderr, "bench: the step must be a multiple of the reference's 1e-5 s, up to 0.01 s\n");
        return 2;
    }
    printf("omnisim benchmark: %s, %.3g s simulated, dt = %g s, %s build\n\n", path, sc->duration, dt,
           OMNI_NUM_NAME);

    double med_default = 0, med_rk4 = 0, sps_default = 0, sps_rk4 = 0, wall = 0, pictures = 0,
           pictures_median = -1.0;
    if (accuracy_only)
        goto accuracy_table;
    /* Speed, model alone. */
    sps_default = steps_per_second(sc, OMNI_INTEGRATOR_DEFAULT, dt, 1.5, &med_default);
    sps_rk4 = steps_per_second(sc, OMNI_INTEGRATOR_RK4, dt, 1.5, &med_rk4);
    printf("model alone (schedule + controller + integrator, one core; fastest of the runs in 1.5 s, median):\n");
    printf("  %-28s %12.0f steps/s  %8.0fx real time  (median %.0fx)\n", "default (ROS2, substeps)", sps_default,
           sps_default * dt, med_default * dt);
    printf("  %-28s %12.0f steps/s  %8.0fx real time  (median %.0fx)\n", "rk4", sps_rk4, sps_rk4 * dt,
           med_rk4 * dt);
    printf("  ratio default / rk4: %.2f (medians %.2f)\n\n", sps_default / sps_rk4, med_default / med_rk4);

    /* Speed through the CLI, CSV every step. */
    wall = cli_seconds(cli, path, 5, 0, NULL);
    if (wall > 0.0)
        printf("omnisim run --no-plots (CSV every %g s, whole process, best of 5): %.4f s wall, %.0fx real time\n",
               sc->output_interval, wall, sc->duration / wall);
    else
        printf("omnisim run: could not run %s\n", cli);

    /* The same with its pictures, as a user waits for them: gnuplot draws the figure while the
     * CLI renders the field view, so the slower of the two sets the time. */
    pictures = cli_seconds(cli, path, 7, 1, &pictures_median);
    if (pictures > 0.0)
        printf("omnisim run with its pictures (figure and field view, whole process, best of 7): %.3f s wall "
               "(median %.3f s)\n\n", pictures, pictures_median);
    else
        printf("omnisim run with its pictures: could not run %s (or a picture failed)\n\n", cli);

    /* Accuracy against converged RK4: as the scenario says, and with an ideal
     * encoder (cpr = 0), which separates integration error from the effect of
     * counts that move to a neighbouring tick. RK4 at the same step, for
     * scale: it shows how much of the error any 1 ms integrator makes. */
accuracy_table:;
    int ok_as_is = 1, ok_ideal = 1, rk4_as_is = 1;
    for (int pass = 0; pass < 2; pass++) {
        if (pass == 1 && sc->params.cpr == 0)
            break;
        scenario *variant = malloc(sizeof *variant);
        if (variant == NULL)
            return 1;
        *variant = *sc;
        if (pass == 1)
            variant->params.cpr = 0;
        const char *label = pass == 0 ? "as the scenario says" : "with an ideal encoder (encoder.cpr = 0)";
        int ok = accuracy(variant, OMNI_INTEGRATOR_DEFAULT, dt, label);
        *(pass == 0 ? &ok_as_is : &ok_ideal) = ok;
        printf("\n");
        int rk4_ok = accuracy(variant, OMNI_INTEGRATOR_RK4, dt, label);
        if (pass == 0)
            rk4_as_is = rk4_ok;
        printf("\n");
        free(variant);
    }
    printf("accuracy target (1 mm, 1e-3 rad, 1e-3 m/s or rad/s, 2e-2 rad/s on a wheel, worst over the run):\n"
           "  integration error (ideal encoder): %s\n",
           (sc->params.cpr == 0 ? ok_as_is : ok_ideal) ? "met" : "NOT met");
    if (sc->params.cpr != 0)
        printf("  with the scenario's %d-count encoder: %s (RK4 at the same step: %s; counts that move to the\n"
               "  neighbouring tick kick the controller, whatever the integrator: docs/model.md)\n",
               (int)sc->params.cpr, ok_as_is ? "met" : "NOT met", rk4_as_is ? "met" : "NOT met");
    if (accuracy_only) {
        free(sc);
        return 0;
    }
    printf("\ntargets: model alone >= 5000x: %s; CLI with CSV >= 300x: %s; run with its pictures < 0.4 s "
           "(median): %s\n",
           sps_default * dt >= 5000 ? "met" : "NOT met", wall > 0 && sc->duration / wall >= 300 ? "met" : "NOT met",
           pictures_median > 0.0 && pictures_median < 0.4 ? "met" : "NOT met");
    free(sc);
    return 0;
}

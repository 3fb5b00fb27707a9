/* `omnisim run` and `omnisim check`. */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "commands.h"
#include "csv/csv_write.h"
#include "plot/plot.h"
#include "scenario.h"

#define MAX_SETS 256

static int usage_error(const char *fmt, const char *arg)
{
    fprintf(stderr, "omnisim: ");
    fprintf(stderr, fmt, arg);
    fprintf(stderr, "\nusage: omnisim run SCENARIO.ini [-o DIR] [--set SECTION.KEY=VALUE]... [--no-plots]\n");
    return EXIT_BAD_INPUT;
}

static double wall_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* The figure, in the calling process: 0, or -1 after printing why. */
static int draw_figure(const scenario *sc, const char *dir, const char *csv_path)
{
    char err[4600];
    int rc = plot_figure_file(csv_path, dir, sc->name, err, sizeof err);
    if (rc == PLOT_UNAVAILABLE)
        fprintf(stderr, "omnisim: notice: %s; the CSV is written, the figure is not\n", err);
    else if (rc != PLOT_OK)
        return fprintf(stderr, "omnisim: %s\n", err), -1;
    return 0;
}

static int draw_field(const scenario *sc, const char *dir, const char *csv_path)
{
    char err[4600];
    plot_geometry geometry;
    geometry.wheel_count = sc->params.wheel_count;
    for (int i = 0; i < geometry.wheel_count; i++) {
        geometry.angle_deg[i] = omni_to_double(sc->params.wheel[i].angle) * 180.0 / 3.14159265358979323846;
        geometry.distance[i] = omni_to_double(sc->params.wheel[i].distance);
        geometry.radius[i] = omni_to_double(sc->params.wheel[i].radius);
    }
    int rc = plot_field_file(csv_path, dir, sc->name, &geometry, err, sizeof err);
    if (rc == PLOT_UNAVAILABLE)
        fprintf(stderr, "omnisim: notice: %s; the CSV is written, the field view is not\n", err);
    else if (rc != PLOT_OK)
        return fprintf(stderr, "omnisim: %s\n", err), -1;
    return 0;
}

/* Renders the pictures; a missing renderer is a notice, not a failure. The
 * figure (gnuplot, a few tenths of a second) is drawn in a child process while
 * this one renders the field view, so a run waits for the slower of the two. */
static int draw_pictures(const scenario *sc, const char *dir, const char *csv_path)
{
    pid_t child = -1;
    int failed = 0;
    if (sc->plots && sc->field) {
        fflush(NULL);
        child = fork();
        if (child == 0)
            _exit(draw_figure(sc, dir, csv_path) == 0 ? 0 : 1);
    }
    if (sc->plots && child < 0) /* no field view, or no fork: in turn */
        failed |= draw_figure(sc, dir, csv_path) != 0;
    if (sc->field)
        failed |= draw_field(sc, dir, csv_path) != 0;
    if (child > 0) {
        int status = 0;
        pid_t got;
        while ((got = waitpid(child, &status, 0)) < 0 && errno == EINTR)
            ;
        failed |= got != child || !WIFEXITED(status) || WEXITSTATUS(status) != 0;
    }
    return failed ? -1 : 0;
}

static void remove_outputs(const char *dir, const char *name)
{
    static const char *const suffixes[] = {".csv", ".png", ".gp", "-field.png"};
    char path[4400];
    for (size_t k = 0; k < sizeof suffixes / sizeof suffixes[0]; k++) {
        snprintf(path, sizeof path, "%s/%s%s", dir, name, suffixes[k]);
        remove(path);
    }
}

int cmd_run(int argc, char **argv)
{
    const char *path = NULL, *dir = "out";
    const char *sets[MAX_SETS];
    size_t set_count = 0;
    int no_plots = 0;
    for (int k = 1; k < argc; k++) {
        const char *a = argv[k];
        if (strcmp(a, "-o") == 0 || strcmp(a, "--set") == 0) {
            if (k + 1 >= argc)
                return usage_error("%s needs a value", a);
            if (a[1] == 'o')
                dir = argv[++k];
            else if (set_count == MAX_SETS)
                return usage_error("more than 256 %s options", a);
            else
                sets[set_count++] = argv[++k];
        } else if (strncmp(a, "--set=", 6) == 0 && set_count < MAX_SETS) {
            sets[set_count++] = a + 6;
        } else if (strcmp(a, "--no-plots") == 0) {
            no_plots = 1;
        } else if (a[0] == '-' && a[1] != '\0') {
            return usage_error("unknown option '%s'", a);
        } else if (path == NULL) {
            path = a;
        } else {
            return usage_error("more than one scenario ('%s')", a);
        }
    }
    if (path == NULL)
        return usage_error("%s", "run needs a scenario file");

    scenario *sc = malloc(sizeof *sc);
    omni_model *m = malloc(sizeof *m);
    if (sc == NULL || m == NULL)
        return free(sc), free(m), fprintf(stderr, "omnisim: out of memory\n"), EXIT_SIM_FAILED;
    char err[8192];
    int status = 0;
    if (scenario_load(sc, path, sets, set_count, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        status = EXIT_BAD_INPUT;
        goto done;
    }
    if (no_plots)
        sc->plots = sc->field = 0;
    omni_error perr;
    if (omni_model_init(m, &sc->params, &perr) != OMNI_OK) { /* scenario_load checked it already */
        fprintf(stderr, "%s: %s.%s %s\n", path, perr.section, perr.key, perr.message);
        status = EXIT_BAD_INPUT;
        goto done;
    }
    if (make_dirs(dir) != 0) {
        fprintf(stderr, "omnisim: %s: cannot create the output folder: %s\n", dir, strerror(errno));
        status = EXIT_BAD_INPUT;
        goto done;
    }

    csv_writer csv;
    if (csv_open(&csv, dir, sc->name, m->n, err, sizeof err) != 0) {
        fprintf(stderr, "omnisim: %s\n", err);
        status = EXIT_BAD_INPUT;
        goto done;
    }
    double started = wall_seconds();
    const uint64_t every = (uint64_t)(sc->output_interval / scenario_step_seconds(&m->p) + 0.5);
    omni_outputs out = {0};
    double peak_slip[OMNI_MAX_WHEELS] = {0};
    scenario_run run;
    scenario_run_start(&run, sc, m);
    for (;;) {
        int rc = scenario_run_sample(&run, &out);
        if (rc == OMNI_ERR_INPUT) {
            csv_discard(&csv);
            fprintf(stderr, "%s: the schedule gave inputs the model rejects at t = %.6g s; no output written\n", path,
                    run.t);
            status = EXIT_SIM_FAILED;
            goto done;
        }
        for (int i = 0; i < m->n; i++)
            if (fabs(omni_to_double(out.slip[i])) > peak_slip[i])
                peak_slip[i] = fabs(omni_to_double(out.slip[i]));
        if (run.k % every == 0 || run.last)
            csv_row(&csv, run.t, &out);
        if (run.last)
            break;
        if (rc != OMNI_OK) {
            csv_discard(&csv);
            char why[96] = "";
            if (run.s.nonfinite_substeps > 0)
                snprintf(why, sizeof why, "; %llu substeps rejected for non-finite values",
                         (unsigned long long)run.s.nonfinite_substeps);
            fprintf(stderr,
                    "%s: the simulation diverged at t = %.6g s (state not finite or absurd%s); no output "
                    "written. Try a smaller sim.dt or check the parameters.\n",
                    path, run.t, why);
            status = EXIT_SIM_FAILED;
            goto done;
        }
    }
    const omni_state s = run.s;
    double sim_wall = wall_seconds() - started;
    if (csv_commit(&csv, err, sizeof err) != 0) {
        fprintf(stderr, "omnisim: %s\n", err);
        status = EXIT_SIM_FAILED;
        goto done;
    }
    if (draw_pictures(sc, dir, csv.final_path) != 0) {
        remove_outputs(dir, sc->name);
        status = EXIT_SIM_FAILED;
        goto done;
    }
    double wall = wall_seconds() - started;

    printf("%s: %.6g s simulated in %.3f s wall (%.0fx real time; the model and CSV alone %.3f s)\n", sc->name,
           sc->duration, wall, sc->duration / (wall > 1e-9 ? wall : 1e-9), sim_wall);
    printf("  final pose      x %.4f m  y %.4f m  heading %.4f rad\n", omni_to_double(s.pose[0]),
           omni_to_double(s.pose[1]), omni_to_double(s.pose[2]));
    printf("  final velocity  vx %.4f m/s  vy %.4f m/s  omega %.4f rad/s\n", omni_to_double(s.vel[0]),
           omni_to_double(s.vel[1]), omni_to_double(s.vel[2]));
    printf("  peak slip      ");
    for (int i = 0; i < m->n; i++)
        printf(" wheel %d %.4f m/s%s", i + 1, peak_slip[i], i + 1 < m->n ? "," : "\n");
    printf("  wrote %s\n", csv.final_path);
done:
    free(sc);
    free(m);
    return status;
}

int cmd_check(int argc, char **argv)
{
    const char *sets[MAX_SETS];
    size_t set_count = 0;
    const char *path = NULL;
    for (int k = 1; k < argc; k++) {
        if (strcmp(argv[k], "--set") == 0 && k + 1 < argc && set_count < MAX_SETS)
            sets[set_count++] = argv[++k];
        else if (argv[k][0] == '-' || path != NULL)
            return fprintf(stderr, "usage: omnisim check SCENARIO.ini [--set SECTION.KEY=VALUE]...\n"),
                   EXIT_BAD_INPUT;
        else
            path = argv[k];
    }
    if (path == NULL)
        return fprintf(stderr, "usage: omnisim check SCENARIO.ini [--set SECTION.KEY=VALUE]...\n"), EXIT_BAD_INPUT;
    scenario *sc = malloc(sizeof *sc);
    if (sc == NULL)
        return EXIT_SIM_FAILED;
    char err[8192];
    int status = 0;
    if (scenario_load(sc, path, sets, set_count, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        status = EXIT_BAD_INPUT;
    } else {
        scenario_print(sc, stdout);
    }
    free(sc);
    return status;
}

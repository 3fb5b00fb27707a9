/* SPDX-License-Identifier: MIT */
/* `omnisim run` and `omnisim check`. */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "commands.h"
#include "csv/csv_write.h"
#include "plot/plot.h"
#include "scenario/scenario.h"
#include "util/clock.h"
#include "util/message.h"
#include "util/options.h"
#include "util/status.h"

#define MAX_SETS 256

static const char run_usage[] =
    "usage: omnisim run SCENARIO.ini [-o DIR] [--set SECTION.KEY=VALUE]... [--no-plots]\n"
    "Runs the scenario and writes DIR/NAME.csv, the figure DIR/NAME.png (and its gnuplot\n"
    "script NAME.gp) and the field view DIR/NAME-field.png; DIR defaults to out. A team\n"
    "([team]) writes DIR/NAME-robotK.csv for each robot and DIR/NAME-ball.csv, each robot's\n"
    "figure DIR/NAME-robotK.png (and .gp) and the team's field view DIR/NAME-field.png.\n"
    "  -o, --output DIR        the output folder (created if missing)\n"
    "  --set SECTION.KEY=VALUE overrides a scenario key, as if written in the file\n"
    "  --no-plots              the CSV only\n";

static const char check_usage[] =
    "usage: omnisim check SCENARIO.ini [--set SECTION.KEY=VALUE]...\n"
    "Validates the scenario and prints every resolved parameter with its unit (a team's:\n"
    "each robot's where it differs).\n"
    "  --set SECTION.KEY=VALUE overrides a scenario key, as if written in the file\n";

enum { OPT_OUTPUT = 1, OPT_SET, OPT_NO_PLOTS };

static const cli_option run_options[] = {
    {"--output", "-o", OPT_OUTPUT, 1},
    {"--set", NULL, OPT_SET, 1},
    {"--no-plots", NULL, OPT_NO_PLOTS, 0},
    {NULL, NULL, 0, 0},
};

static const cli_option check_options[] = {
    {"--set", NULL, OPT_SET, 1},
    {NULL, NULL, 0, 0},
};

typedef struct {
    const char *path, *dir;
    const char *sets[MAX_SETS];
    size_t set_count;
    int no_plots;
} run_options_t;

/* run's and check's arguments (check takes --set only). Returns -1 when they
 * are good, else the exit status. */
static int parse_run_options(run_options_t *o, int argc, char **argv, int is_check)
{
    option_reader r;
    option_reader_init(&r, argc, argv, argv[0], is_check ? check_usage : run_usage);
    o->path = NULL;
    o->dir = "out";
    o->set_count = 0;
    o->no_plots = 0;
    const char *val;
    int id;
    while ((id = option_next(&r, is_check ? check_options : run_options, &val)) != OPTION_END) {
        if (id == OPTION_HELP)
            return EXIT_DONE;
        if (id == OPTION_ERROR)
            return EXIT_BAD_INPUT;
        if (id == OPT_OUTPUT)
            o->dir = val;
        else if (id == OPT_NO_PLOTS)
            o->no_plots = 1;
        else if (id == OPT_SET && o->set_count == MAX_SETS)
            return option_usage_error(&r, "more than %d --set options", MAX_SETS);
        else if (id == OPT_SET)
            o->sets[o->set_count++] = val;
        else if (o->path != NULL)
            return option_usage_error(&r, "more than one scenario ('%s')", val);
        else
            o->path = val;
    }
    if (o->path == NULL)
        return option_usage_error(&r, "%s needs a scenario file", argv[0]);
    return -1;
}

/* The figure that gnuplot, started before the run, has been drawing: 0, or -1 after printing
 * why. */
static int end_figure(plot_figure_job *figure)
{
    char err[4600];
    int rc = plot_figure_end(figure, err, sizeof err);
    if (rc == PLOT_UNAVAILABLE)
        fprintf(stderr, "omnisim: notice: %s; the CSV is written, the figure is not\n", err);
    else if (rc != PLOT_OK)
        return fprintf(stderr, "omnisim: %s\n", err), -1;
    return 0;
}

static int draw_field(const scenario *sc, const char *dir, const plot_csv *csv)
{
    char err[4600];
    plot_geometry geometry;
    geometry.wheel_count = sc->params.wheel_count;
    for (int i = 0; i < geometry.wheel_count; i++) {
        geometry.angle_deg[i] = omni_to_double(sc->params.wheel[i].angle) * 180.0 / 3.14159265358979323846;
        geometry.distance[i] = omni_to_double(sc->params.wheel[i].distance);
        geometry.radius[i] = omni_to_double(sc->params.wheel[i].radius);
    }
    int rc = plot_field(csv, dir, sc->name, &geometry, err, sizeof err);
    if (rc == PLOT_UNAVAILABLE)
        fprintf(stderr, "omnisim: notice: %s; the CSV is written, the field view is not\n", err);
    else if (rc != PLOT_OK)
        return fprintf(stderr, "omnisim: %s\n", err), -1;
    return 0;
}

/* gnuplot, started for a run that failed, ends at the end of its input; nothing is drawn. */
static void cancel_figure(const scenario *sc, plot_figure_job *figure)
{
    char ignored[4600];
    if (sc->plots)
        plot_figure_end(figure, ignored, sizeof ignored);
}

/* Renders the pictures from the CSV just written; a missing renderer is a
 * notice, not a failure. gnuplot (a few tenths of a second), started before the
 * run, draws the figure while this process renders the field view, so a run
 * waits for the slower of the two. */
static int draw_pictures(const scenario *sc, const omni_model *m, const char *dir, const char *csv_path,
                         plot_figure_job *figure)
{
    int failed = 0;
    if (sc->plots)
        plot_figure_draw(figure, csv_path, m->n, 0); /* our CSV has no byte-order mark */
    if (sc->field) {
        char err[4600];
        plot_csv csv;
        if (plot_csv_load(&csv, csv_path, err, sizeof err) != PLOT_OK) {
            fprintf(stderr, "omnisim: %s\n", err);
            failed = 1;
        } else {
            failed |= draw_field(sc, dir, &csv) != 0;
            plot_csv_free(&csv);
        }
    }
    if (sc->plots)
        failed |= end_figure(figure) != 0;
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

/* The run itself, its CSV written as it goes; the peak slip of each wheel
 * into peak_slip. Returns 0, or the exit status after printing why. */
static int simulate_to_csv(const scenario *sc, const omni_model *m, csv_writer *csv,
                           double peak_slip[], omni_state *final)
{
    const uint64_t every = scenario_output_every(sc, m);
    omni_outputs out = {0};
    scenario_run run;
    scenario_run_start(&run, sc, m);
    for (;;) {
        int rc = scenario_run_sample(&run, &out);
        if (rc == OMNI_ERR_INPUT) {
            fprintf(stderr, "%s: the schedule gave inputs the model rejects at t = %.6g s; no output written\n",
                    sc->path, run.t);
            return EXIT_SIM_FAILED;
        }
        for (int i = 0; i < m->n; i++)
            if (fabs(omni_to_double(out.slip[i])) > peak_slip[i])
                peak_slip[i] = fabs(omni_to_double(out.slip[i]));
        if (run.k % every == 0 || run.last)
            csv_row(csv, run.t, &out);
        if (run.last)
            break;
        if (rc != OMNI_OK) {
            char why[96] = "";
            if (run.s.nonfinite_substeps > 0)
                snprintf(why, sizeof why, "; %llu substeps rejected for non-finite values",
                         (unsigned long long)run.s.nonfinite_substeps);
            fprintf(stderr,
                    "%s: the simulation diverged at t = %.6g s (state not finite or absurd%s); no output "
                    "written. Try a smaller sim.dt or check the parameters.\n",
                    sc->path, run.t, why);
            return EXIT_SIM_FAILED;
        }
    }
    *final = run.s;
    return 0;
}

static void print_run_summary(const scenario *sc, const omni_state *s, int wheels,
                              const double peak_slip[], double wall, double sim_wall,
                              const char *csv_path)
{
    printf("%s: %.6g s simulated in %.3f s wall (%.0fx real time; the model and CSV alone %.3f s)\n", sc->name,
           sc->duration, wall, sc->duration / (wall > 1e-9 ? wall : 1e-9), sim_wall);
    printf("  final pose      x %.4f m  y %.4f m  heading %.4f rad\n", omni_to_double(s->pose[0]),
           omni_to_double(s->pose[1]), omni_to_double(s->pose[2]));
    printf("  final velocity  vx %.4f m/s  vy %.4f m/s  omega %.4f rad/s\n", omni_to_double(s->vel[0]),
           omni_to_double(s->vel[1]), omni_to_double(s->vel[2]));
    printf("  peak slip      ");
    for (int i = 0; i < wheels; i++)
        printf(" wheel %d %.4f m/s%s", i + 1, peak_slip[i], i + 1 < wheels ? "," : "\n");
    printf("  wrote %s\n", csv_path);
}

/* Runs the loaded scenario, writes the CSV and draws the pictures. Returns the exit status. */
static int run_scenario(const run_options_t *o, scenario *sc, omni_model *m)
{
    char err[8192];
    if (o->no_plots)
        sc->plots = sc->field = 0;
    omni_error perr;
    if (omni_model_init(m, &sc->params, &perr) != OMNI_OK) /* scenario_load checked it already */
        return fprintf(stderr, "%s: %s.%s %s\n", o->path, perr.section, perr.key, perr.message), EXIT_BAD_INPUT;
    if (make_dirs(o->dir) != 0)
        return fail(EXIT_SIM_FAILED, "%s: cannot create the output folder: %s", o->dir, strerror(errno));
    /* gnuplot starts up (tens of ms) while the model runs; it is told what to draw once the
     * CSV is complete. */
    plot_figure_job *figure = sc->plots ? plot_figure_start(o->dir, sc->name) : NULL;
    csv_writer csv;
    if (csv_open(&csv, o->dir, sc->name, m->n, err, sizeof err) != 0) {
        cancel_figure(sc, figure);
        return fail(EXIT_SIM_FAILED, "%s", err);
    }
    double started = monotonic_seconds();
    double peak_slip[OMNI_MAX_WHEELS] = {0};
    omni_state final;
    int status = simulate_to_csv(sc, m, &csv, peak_slip, &final);
    if (status != 0) {
        csv_discard(&csv);
        cancel_figure(sc, figure);
        return status;
    }
    double sim_wall = monotonic_seconds() - started;
    if (csv_commit(&csv, err, sizeof err) != 0) {
        cancel_figure(sc, figure);
        return fail(EXIT_SIM_FAILED, "%s", err);
    }
    if (draw_pictures(sc, m, o->dir, csv.final_path, figure) != 0) {
        remove_outputs(o->dir, sc->name);
        return EXIT_SIM_FAILED;
    }
    print_run_summary(sc, &final, m->n, peak_slip, monotonic_seconds() - started, sim_wall,
                      csv.final_path);
    return EXIT_DONE;
}

int cmd_run(int argc, char **argv)
{
    run_options_t o;
    int status = parse_run_options(&o, argc, argv, 0);
    if (status >= 0)
        return status;
    team_scenario *ts = malloc(sizeof *ts);
    omni_model *m = malloc(sizeof *m);
    char err[8192];
    if (ts == NULL || m == NULL)
        status = fail(EXIT_SIM_FAILED, "out of memory");
    else if (team_scenario_load(ts, o.path, o.sets, o.set_count, err, sizeof err) != 0)
        status = (fprintf(stderr, "%s\n", err), EXIT_BAD_INPUT);
    else if (ts->robots > 0)
        status = run_team(ts, o.dir, o.no_plots);
    else
        status = run_scenario(&o, &ts->sc, m);
    if (ts != NULL)
        team_scenario_free(ts);
    free(ts);
    free(m);
    return status;
}

int cmd_check(int argc, char **argv)
{
    run_options_t o;
    int status = parse_run_options(&o, argc, argv, 1);
    if (status >= 0)
        return status;
    team_scenario *ts = malloc(sizeof *ts);
    if (ts == NULL)
        return fail(EXIT_SIM_FAILED, "out of memory");
    char err[8192];
    status = EXIT_DONE;
    if (team_scenario_load(ts, o.path, o.sets, o.set_count, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        status = EXIT_BAD_INPUT;
    } else if (ts->robots > 0) {
        team_scenario_print(ts, stdout);
    } else {
        scenario_print(&ts->sc, stdout);
    }
    team_scenario_free(ts);
    free(ts);
    return status;
}

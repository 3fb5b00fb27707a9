/* SPDX-License-Identifier: MIT */
/* `omnisim run` of a team scenario (docs/team.md): DIR/NAME-robotK.csv for
 * each robot, as the single robot's CSV, and DIR/NAME-ball.csv when the team
 * has a ball; every file under its temporary name until the run is complete. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "commands.h"
#include "csv/csv_write.h"
#include "plot/plot.h"
#include "util/clock.h"
#include "util/files.h"
#include "util/message.h"

/* What a team run holds: large (the model, the state, a stdio buffer per file), so malloc'ed. */
typedef struct {
    omni_team_model tm;
    team_run run;
    omni_team_outputs out;
    csv_writer csv[OMNI_TEAM_MAX_ROBOTS + 1]; /* robot k's, then the ball's at [robots] */
    int files;                                /* open */
    double peak_slip[OMNI_TEAM_MAX_ROBOTS][OMNI_MAX_WHEELS];
} team_job;

/* Opens every CSV. Returns 0, or -1 after printing why (the ones opened discarded). */
static int open_files(team_job *job, const team_scenario *ts, const char *dir)
{
    char err[8192], name[sizeof ts->sc.name + 32];
    const int files = ts->robots + ts->team.ball;
    for (job->files = 0; job->files < files; job->files++) {
        int k = job->files, rc;
        if (k < ts->robots) {
            snprintf(name, sizeof name, "%s-robot%d", ts->sc.name, k + 1);
            rc = csv_open(&job->csv[k], dir, name, ts->team.robot[k].model.wheel_count, err, sizeof err);
        } else {
            snprintf(name, sizeof name, "%s-ball", ts->sc.name);
            rc = csv_ball_open(&job->csv[k], dir, name, err, sizeof err);
        }
        if (rc != 0) {
            for (int i = 0; i < k; i++)
                csv_discard(&job->csv[i]);
            return fprintf(stderr, "omnisim: %s\n", err), -1;
        }
    }
    return 0;
}

static void discard_files(team_job *job)
{
    for (int k = 0; k < job->files; k++)
        csv_discard(&job->csv[k]);
}

/* Renames every CSV into place; if one fails, none is left (the ones already in place removed). */
static int commit_files(team_job *job)
{
    char err[8192];
    if (csv_commit_all(job->csv, job->files, err, sizeof err) != 0)
        return fprintf(stderr, "omnisim: %s\n", err), -1;
    return 0;
}

/* One sample's rows, every output.interval and at the end. */
static void write_rows(team_job *job, const team_scenario *ts)
{
    const team_run *r = &job->run;
    for (int k = 0; k < ts->robots; k++) {
        for (int i = 0; i < ts->team.robot[k].model.wheel_count; i++)
            if (fabs(omni_to_double(job->out.robot[k].slip[i])) > job->peak_slip[k][i])
                job->peak_slip[k][i] = fabs(omni_to_double(job->out.robot[k].slip[i]));
    }
    const uint64_t every = (uint64_t)(ts->sc.output_interval / r->dt + 0.5);
    if (r->k % every != 0 && !r->last)
        return;
    for (int k = 0; k < ts->robots; k++)
        csv_row(&job->csv[k], r->t, &job->out.robot[k]);
    if (ts->team.ball)
        csv_ball_row(&job->csv[ts->robots], r->t, &job->out.ball);
}

/* The run, its CSVs written as it goes. Returns 0, or the exit status after printing why. */
static int simulate_team(team_job *job, const team_scenario *ts)
{
    team_run *r = &job->run;
    team_run_start(r, ts, &job->tm);
    for (;;) {
        int rc = team_run_sample(r, &job->out);
        if (rc == OMNI_ERR_INPUT) {
            fprintf(stderr, "%s: robot %d: the schedule gave inputs the model rejects at t = %.6g s; no output "
                    "written\n", ts->sc.path, r->culprit + 1, r->t);
            return EXIT_SIM_FAILED;
        }
        write_rows(job, ts);
        if (r->last)
            return 0;
        if (rc != OMNI_OK) {
            char why[96] = "";
            const omni_state *s = &r->s.robot[r->culprit];
            if (s->nonfinite_substeps > 0)
                snprintf(why, sizeof why, "; %llu substeps rejected for non-finite values",
                         (unsigned long long)s->nonfinite_substeps);
            fprintf(stderr,
                    "%s: robot %d: the simulation diverged at t = %.6g s (state not finite or absurd%s); no output "
                    "written. Try a smaller sim.dt or check the parameters.\n",
                    ts->sc.path, r->culprit + 1, r->t, why);
            return EXIT_SIM_FAILED;
        }
    }
}

static void print_team_summary(const team_job *job, const team_scenario *ts, double wall, double sim_wall)
{
    const omni_team_state *s = &job->run.s;
    printf("%s: %.6g s simulated in %.3f s wall (%.0fx real time; the model and CSVs alone %.3f s), %d robot%s%s\n",
           ts->sc.name, ts->sc.duration, wall, ts->sc.duration / (wall > 1e-9 ? wall : 1e-9), sim_wall, ts->robots,
           ts->robots == 1 ? "" : "s", ts->team.ball ? " and a ball" : "");
    for (int k = 0; k < ts->robots; k++) {
        const omni_state *rs = &s->robot[k];
        printf("  robot %d final pose      x %.4f m  y %.4f m  heading %.4f rad\n", k + 1,
               omni_to_double(rs->pose[0]), omni_to_double(rs->pose[1]), omni_to_double(rs->pose[2]));
        printf("  robot %d final velocity  vx %.4f m/s  vy %.4f m/s  omega %.4f rad/s\n", k + 1,
               omni_to_double(rs->vel[0]), omni_to_double(rs->vel[1]), omni_to_double(rs->vel[2]));
        printf("  robot %d peak slip      ", k + 1);
        const int wheels = ts->team.robot[k].model.wheel_count;
        for (int i = 0; i < wheels; i++)
            printf(" wheel %d %.4f m/s%s", i + 1, job->peak_slip[k][i], i + 1 < wheels ? "," : "\n");
    }
    if (ts->team.ball) {
        const omni_ball_state *b = &s->ball;
        printf("  ball final             x %.4f m  y %.4f m  vx %.4f m/s  vy %.4f m/s  %s\n",
               omni_to_double(b->pos[0]), omni_to_double(b->pos[1]), omni_to_double(b->vel[0]),
               omni_to_double(b->vel[1]), csv_ball_state(b->phase));
    }
    for (int k = 0; k < job->files; k++)
        printf("  wrote %s\n", job->csv[k].final_path);
}

/* A picture of the team as the run reports it: a missing renderer is a notice, not a failure. */
static void report_picture(void *context, int result, const char *err, const char *files)
{
    (void)context;
    if (result == PLOT_UNAVAILABLE)
        fprintf(stderr, "omnisim: notice: %s; the CSVs are written, not %s\n", err, files);
    else if (result != PLOT_OK)
        fprintf(stderr, "omnisim: %s\n", err);
}

/* The pictures of the complete CSVs ([output] plots: each robot's figure, field: the team's field
 * view), with the scenario's outlines and field. Returns 0, or -1 after printing why. */
static int draw_pictures(const team_job *job, const team_scenario *ts, const char *dir, int plots, int field)
{
    const char *robot_paths[OMNI_TEAM_MAX_ROBOTS];
    for (int k = 0; k < ts->robots; k++)
        robot_paths[k] = job->csv[k].final_path;
    const char *ball_path = ts->team.ball ? job->csv[ts->robots].final_path : NULL;
    char err[8192];
    plot_team_csv *csv = malloc(sizeof *csv);
    if (csv == NULL)
        return fprintf(stderr, "omnisim: out of memory for the pictures\n"), -1;
    int rc = plot_team_load(csv, ts->robots, robot_paths, ball_path, err, sizeof err);
    if (rc != PLOT_OK) {
        fprintf(stderr, "omnisim: %s\n", err);
    } else {
        rc = plot_team(csv, &job->tm, dir, ts->sc.name, plots, field, report_picture, NULL);
        plot_team_free(csv);
    }
    free(csv);
    return rc == PLOT_OK || rc == PLOT_UNAVAILABLE ? 0 : -1;
}

/* Every output of the run, after its pictures failed: the CSVs and the pictures drawn. */
static void remove_outputs(const team_job *job, const team_scenario *ts, const char *dir)
{
    char path[CLI_PATH_MAX + 300];
    for (int k = 0; k < job->files; k++)
        remove(job->csv[k].final_path);
    for (int k = 0; k < ts->robots; k++)
        for (int gp = 0; gp < 2; gp++) {
            snprintf(path, sizeof path, "%s/%s-robot%d.%s", dir, ts->sc.name, k + 1, gp ? "gp" : "png");
            remove(path);
        }
    snprintf(path, sizeof path, "%s/%s-field.png", dir, ts->sc.name);
    remove(path);
}

/* Runs the loaded team into dir. Returns the exit status. */
static int run_team_job(team_job *job, const team_scenario *ts, const char *dir, int no_plots)
{
    omni_team_error terr;
    if (omni_team_init(&job->tm, &ts->team, &terr) != OMNI_OK) { /* team_scenario_load checked it already */
        const omni_error *e = &terr.error;
        if (terr.robot > 0)
            return fail(EXIT_BAD_INPUT, "%s: robot %d: %s.%s %s", ts->sc.path, terr.robot, e->section, e->key,
                        e->message);
        return fail(EXIT_BAD_INPUT, "%s: %s.%s %s", ts->sc.path, e->section, e->key, e->message);
    }
    if (make_dirs(dir) != 0)
        return fail(EXIT_SIM_FAILED, "%s: cannot create the output folder: %s", dir, strerror(errno));
    if (open_files(job, ts, dir) != 0)
        return EXIT_SIM_FAILED;
    double started = monotonic_seconds();
    int status = simulate_team(job, ts);
    if (status != 0) {
        discard_files(job);
        return status;
    }
    double sim_wall = monotonic_seconds() - started;
    if (commit_files(job) != 0)
        return EXIT_SIM_FAILED;
    const int plots = !no_plots && ts->sc.plots, field = !no_plots && ts->sc.field;
    if ((plots || field) && draw_pictures(job, ts, dir, plots, field) != 0) {
        remove_outputs(job, ts, dir);
        return EXIT_SIM_FAILED;
    }
    print_team_summary(job, ts, monotonic_seconds() - started, sim_wall);
    return EXIT_DONE;
}

int run_team(const team_scenario *ts, const char *dir, int no_plots)
{
    team_job *job = calloc(1, sizeof *job);
    if (job == NULL)
        return fail(EXIT_SIM_FAILED, "out of memory");
    int status = run_team_job(job, ts, dir, no_plots);
    free(job);
    return status;
}

/* SPDX-License-Identifier: MIT */
/* A team's pictures (docs/plots.md): its CSVs read and checked together, each robot's figure as
 * one robot's, and the one field view with every robot and the ball. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "plot/field_view.h"
#include "util/message.h"

const char *const plot_ball_states[4] = {"resting", "sliding", "rolling", "held"};

/* Whether two times are one sample's (the CSVs print them alike; a hand-written file may not). */
static int same_time(double a, double b)
{
    return fabs(a - b) <= 1e-9 * fmax(1.0, fabs(a));
}

/* Whether table (at path, its time in column t) has its rows at the reference's times. Returns 0,
 * or -1 with "FILE:LINE: ..." in err. */
static int check_times(const csv_table *table, size_t t, const char *path, const plot_csv *reference,
                       char *err, size_t err_size)
{
    const csv_table *ref = &reference->table;
    size_t rows = table->row_count < ref->row_count ? table->row_count : ref->row_count;
    for (size_t row = 0; row < rows; row++) {
        double mine = csv_value(table, row, t), theirs = csv_value(ref, row, reference->layout.t);
        if (!same_time(mine, theirs)) {
            set_error(err, err_size, "%s:%ld: t = %.9g, but %s has t = %.9g on its line %ld: not the same "
                      "run's time grid", path, table->lines[row], mine, reference->path, theirs, ref->lines[row]);
            return -1;
        }
    }
    if (table->row_count < ref->row_count) {
        set_error(err, err_size, "%s:%ld: ends after %zu rows at t = %.9g, but %s has %zu rows (to t = %.9g)",
                  path, table->lines[rows - 1], table->row_count, csv_value(table, rows - 1, t),
                  reference->path, ref->row_count, csv_value(ref, ref->row_count - 1, reference->layout.t));
        return -1;
    }
    if (table->row_count > ref->row_count) {
        set_error(err, err_size, "%s:%ld: a row at t = %.9g after %s's last (%zu rows, to t = %.9g)", path,
                  table->lines[rows], csv_value(table, rows, t), reference->path, ref->row_count,
                  csv_value(ref, ref->row_count - 1, reference->layout.t));
        return -1;
    }
    return 0;
}

static int load_ball(plot_team_csv *team, const char *path, char *err, size_t err_size)
{
    static const csv_words states = {"state", plot_ball_states, 4};
    if (csv_read_words(path, &team->ball_table, 0u, &states, err, err_size) != 0)
        return -1;
    team->ball = 1;
    static const char *const names[] = {"t", "x", "y", "vx", "vy", "spin", "state"};
    size_t index[sizeof names / sizeof names[0]];
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++)
        if (csv_column_find(&team->ball_table, names[i], &index[i], path, err, err_size) != 0)
            return -1;
    team->ball_t = index[0];
    team->ball_x = index[1];
    team->ball_y = index[2];
    team->ball_state = index[6];
    return check_times(&team->ball_table, team->ball_t, path, &team->robot[0], err, err_size);
}

int plot_team_load(plot_team_csv *team, int robots, const char *const *robot_paths, const char *ball_path,
                   char *err, size_t err_size)
{
    memset(team, 0, sizeof *team);
    if (robots < 1 || robots > PLOT_TEAM_MAX_ROBOTS) {
        set_error(err, err_size, "a team has 1 to %d robots, not %d", PLOT_TEAM_MAX_ROBOTS, robots);
        return PLOT_BAD_CSV;
    }
    int failed = 0;
    for (; team->robots < robots && !failed; team->robots++) {
        int k = team->robots;
        if (plot_csv_load(&team->robot[k], robot_paths[k], err, err_size) != PLOT_OK)
            break;
        failed = k > 0 && check_times(&team->robot[k].table, team->robot[k].layout.t, robot_paths[k],
                                      &team->robot[0], err, err_size) != 0;
    }
    team->ball_path = ball_path;
    if (team->robots == robots && !failed && (ball_path == NULL || load_ball(team, ball_path, err, err_size) == 0))
        return PLOT_OK;
    plot_team_free(team);
    return PLOT_BAD_CSV;
}

void plot_team_free(plot_team_csv *team)
{
    for (int k = 0; k < team->robots; k++)
        plot_csv_free(&team->robot[k]);
    team->robots = 0;
    if (team->ball)
        csv_free(&team->ball_table);
    team->ball = 0;
}

/* The outlines and the field of tm in metres. */
static void team_scene_of(team_scene *team, const plot_team_csv *csv, const omni_team_model *tm)
{
    memset(team, 0, sizeof *team);
    team->csv = csv;
    const omni_team_params *p = &tm->p;
    for (int k = 0; k < csv->robots; k++) {
        team->radius[k] = omni_to_double(p->robot[k].shape.radius);
        team->front[k] = omni_to_double(tm->mouth[k].front);
        team->back[k] = omni_to_double(tm->mouth[k].back);
        team->half_width[k] = omni_to_double(tm->mouth[k].half_width);
    }
    team->ball_radius = omni_to_double(p->ball_params.radius);
    team->field = 1;
    team->length = omni_to_double(p->field.length);
    team->width = omni_to_double(p->field.width);
    team->walls = p->field.walls;
    team->wall_x = omni_to_double(tm->wall_x);
    team->wall_y = omni_to_double(tm->wall_y);
    team->post_count = tm->post_count;
    team->post_radius = omni_to_double(p->field.post_radius);
    for (int i = 0; i < tm->post_count; i++)
        for (int j = 0; j < 2; j++)
            team->post[i][j] = omni_to_double(tm->post[i][j]);
    team->net_count = tm->segment_count;
    for (int i = 0; i < tm->segment_count; i++)
        for (int j = 0; j < 2; j++) {
            team->net[i][j] = omni_to_double(tm->segment[i].a[j]);
            team->net[i][2 + j] = omni_to_double(tm->segment[i].b[j]);
        }
}

/* Whether every path lies within the walls (or the lines, without walls). */
static int paths_on_field(const team_scene *team)
{
    const plot_team_csv *csv = team->csv;
    double box[4] = {HUGE_VAL, -HUGE_VAL, HUGE_VAL, -HUGE_VAL};
    for (int k = 0; k < csv->robots; k++)
        path_box(&csv->robot[k].table, csv->robot[k].layout.x, csv->robot[k].layout.y, box);
    if (csv->ball)
        path_box(&csv->ball_table, csv->ball_x, csv->ball_y, box);
    double reach_x = team->walls ? team->wall_x : 0.5 * team->length;
    double reach_y = team->walls ? team->wall_y : 0.5 * team->width;
    return box[0] >= -reach_x && box[1] <= reach_x && box[2] >= -reach_y && box[3] <= reach_y;
}

/* The scene of the team's CSVs with tm's outlines and field, or the defaults' (NULL). Returns
 * PLOT_OK, or PLOT_ERROR with err saying why. */
static int team_scene_init(team_scene *team, const plot_team_csv *csv, const omni_team_model *tm, char *err,
                           size_t err_size)
{
    if (tm != NULL) {
        team_scene_of(team, csv, tm);
        return PLOT_OK;
    }
    omni_team_params *p = malloc(sizeof *p);
    omni_team_model *fallback = malloc(sizeof *fallback);
    if (p == NULL || fallback == NULL) {
        free(p);
        free(fallback);
        set_error(err, err_size, "out of memory");
        return PLOT_ERROR;
    }
    omni_team_default_params(p, csv->robots, csv->robot[0].layout.wheel_count);
    omni_team_error e;
    int rc = omni_team_init(fallback, p, &e);
    if (rc == OMNI_OK) {
        team_scene_of(team, csv, fallback);
        team->field = paths_on_field(team);
    } else {
        set_error(err, err_size, "the team's default outlines: %s.%s %s", e.error.section, e.error.key,
                  e.error.message);
    }
    free(p);
    free(fallback);
    return rc == OMNI_OK ? PLOT_OK : PLOT_ERROR;
}

int plot_team_frame(const plot_team_csv *csv, const omni_team_model *tm, plot_field_view *view)
{
    team_scene team;
    char ignored[256];
    if (team_scene_init(&team, csv, tm, ignored, sizeof ignored) != PLOT_OK)
        return PLOT_ERROR;
    field_scene scene;
    team_scene_frame(&scene, &team, "");
    *view = scene.view;
    return PLOT_OK;
}

int plot_team_field(const plot_team_csv *csv, const omni_team_model *tm, const char *out_dir, const char *name,
                    char *err, size_t err_size)
{
    team_scene team;
    int result = team_scene_init(&team, csv, tm, err, err_size);
    if (result != PLOT_OK)
        return result;
    field_scene scene;
    team_scene_frame(&scene, &team, name);
    return field_write(&scene, out_dir, name, err, err_size);
}

/* PLOT_ERROR over PLOT_UNAVAILABLE over PLOT_OK. */
static int worse(int a, int b)
{
    if (a == PLOT_ERROR || b == PLOT_ERROR)
        return PLOT_ERROR;
    return a == PLOT_UNAVAILABLE || b == PLOT_UNAVAILABLE ? PLOT_UNAVAILABLE : PLOT_OK;
}

int plot_team(const plot_team_csv *team, const omni_team_model *tm, const char *out_dir, const char *name,
              int figures, int field, plot_team_report *report, void *context)
{
    char figure_name[PLOT_TEAM_MAX_ROBOTS][300], err[PLOT_PATH_MAX + 1024] = "", files[1024];
    plot_figure_job *job[PLOT_TEAM_MAX_ROBOTS] = {NULL};
    for (int k = 0; figures && k < team->robots; k++) {
        const plot_csv *csv = &team->robot[k];
        snprintf(figure_name[k], sizeof figure_name[k], "%.250s-robot%d", name, k + 1);
        job[k] = plot_figure_start(out_dir, figure_name[k]);
        plot_figure_draw(job[k], csv->path, csv->layout.wheel_count,
                         csv->table.starts_with_bom && csv->layout.t == 0);
    }
    /* The field view while the gnuplots draw. */
    char field_err[PLOT_PATH_MAX + 1024] = "";
    int field_result = field ? plot_team_field(team, tm, out_dir, name, field_err, sizeof field_err) : PLOT_OK;
    int result = PLOT_OK;
    for (int k = 0; figures && k < team->robots; k++) {
        int figure = plot_figure_end(job[k], err, sizeof err);
        snprintf(files, sizeof files, "%.299s.png and %.299s.gp", figure_name[k], figure_name[k]);
        if (report != NULL)
            report(context, figure, err, files);
        result = worse(result, figure);
    }
    if (field) {
        snprintf(files, sizeof files, "%.900s-field.png", name);
        if (report != NULL)
            report(context, field_result, field_err, files);
        result = worse(result, field_result);
    }
    return result;
}

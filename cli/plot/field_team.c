/* SPDX-License-Identifier: MIT */
/* The map of a team's field view: the field with its walls and goals, every robot's outline (its
 * circle and mouth) along the run and its path in its own colour, the ball's outline, its path by
 * state and its start and end. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "plot/draw.h"
#include "plot/field_view.h"

#define BALL_MIN_RADIUS_PX 5.0 /* a small-scale ball is enlarged to stay visible */
#define WALL_THICKNESS 0.1     /* m, drawn outside the walls' faces */
#define NET_WIDTH 0.04         /* m */
#define NUMBER_PX 24.0         /* the robots' numbers on the map */
#define ARC_STEP_PX 3.0        /* between an outline's points */
#define FILL_SHARE 0.3         /* of the robot's colour in its outline's fill, the rest white */
#define FILL_ALPHA 0.6

unsigned plot_team_colour(int k)
{
    static const unsigned colours[PLOT_TEAM_MAX_ROBOTS] = {
        0x0072b2u, 0xd55e00u, 0x009e73u, 0xcc79a7u, 0xe69f00u, 0x56b4e9u, 0x882255u, 0x999933u,
    };
    return colours[k < 0 ? 0 : k % PLOT_TEAM_MAX_ROBOTS];
}

void team_scene_frame(field_scene *scene, const team_scene *team, const char *name)
{
    const plot_team_csv *csv = team->csv;
    double box[4] = {HUGE_VAL, -HUGE_VAL, HUGE_VAL, -HUGE_VAL}, grow = 0.0;
    for (int k = 0; k < csv->robots; k++) {
        path_box(&csv->robot[k].table, csv->robot[k].layout.x, csv->robot[k].layout.y, box);
        grow = fmax(grow, team->radius[k]);
    }
    if (csv->ball) {
        path_box(&csv->ball_table, csv->ball_x, csv->ball_y, box);
        grow = fmax(grow, team->ball_radius);
    }
    const csv_table *table = &csv->robot[0].table;
    const csv_layout *layout = &csv->robot[0].layout;
    double duration = csv_value(table, table->row_count - 1, layout->t) - csv_value(table, 0, layout->t);
    memset(scene, 0, sizeof *scene);
    scene->table = table;
    scene->layout = layout;
    scene->name = name;
    scene->team = team;
    scene->body_radius = grow;
    field_view_frame(&scene->view, box[0], box[1], box[2], box[3], grow, duration);
    scene->view.field_lines = team->field;
}

/* Points of the circle of radius r (px) about (x, y) from angle a to b (rad, in the robot's frame,
 * turned by heading onto the picture), appended to points at *count. */
static void arc_points(double *points, size_t *count, double x, double y, double r, double heading, double a,
                       double b)
{
    int steps = (int)ceil(fabs(b - a) * r / ARC_STEP_PX);
    if (steps < 4)
        steps = 4;
    if (steps > 180)
        steps = 180;
    for (int i = 0; i <= steps; i++) {
        double angle = heading + a + (b - a) * i / steps;
        points[2 * *count] = x + r * cos(angle);
        points[2 * *count + 1] = y - r * sin(angle);
        (*count)++;
    }
}

/* The robot-frame point (u, v) in m on the picture. */
static void robot_point(double *points, size_t *count, double x, double y, double c, double s, double px_per_m,
                        double u, double v)
{
    points[2 * *count] = x + px_per_m * (c * u - s * v);
    points[2 * *count + 1] = y - px_per_m * (s * u + c * v);
    (*count)++;
}

/* rgb mixed with white, share of it rgb's. */
static unsigned tint(unsigned rgb, double share)
{
    unsigned mixed = 0;
    for (int shift = 16; shift >= 0; shift -= 8)
        mixed |= (unsigned)lround(255.0 - (255.0 - (double)((rgb >> shift) & 0xffu)) * share) << shift;
    return mixed;
}

void draw_team_robot(const team_scene *team, int k, double x, double y, double heading, double px_per_m,
                     unsigned rgb)
{
    const double R = team->radius[k], hw = team->half_width[k], back = team->back[k], front = team->front[k];
    const double c = cos(heading), s = sin(heading), r_px = R * px_per_m;
    double points[2 * 2 * 190];
    size_t count = 0;
    /* Filled with a pale tint, so that however many outlines overlap the path stays apart. */
    const unsigned fill = tint(rgb, FILL_SHARE);
    if (!(hw > 0.0)) {
        set_colour(fill, FILL_ALPHA);
        fill_disc(x, y, r_px);
        set_colour(rgb, 1.0);
        stroke_circle(x, y, r_px, 2.0);
        return;
    }
    /* Three convex pieces, as lib/team_contact.c cuts the outline: behind the mouth's back, and the two
     * horns beside the mouth. */
    const double behind = acos(back / R), corner = atan2(hw, front);
    set_colour(fill, FILL_ALPHA);
    arc_points(points, &count, x, y, r_px, heading, behind, 2.0 * PI - behind);
    fill_convex(points, count);
    for (int sign = -1; sign <= 1; sign += 2) {
        count = 0;
        robot_point(points, &count, x, y, c, s, px_per_m, back, sign * hw);
        arc_points(points, &count, x, y, r_px, heading, sign * corner, sign * behind); /* to (back, side) */
        fill_convex(points, count);
    }
    /* The outline: round the back from one corner to the other, then into the mouth and out. */
    count = 0;
    arc_points(points, &count, x, y, r_px, heading, corner, 2.0 * PI - corner);
    robot_point(points, &count, x, y, c, s, px_per_m, back, -hw);
    robot_point(points, &count, x, y, c, s, px_per_m, back, hw);
    set_colour(rgb, 1.0);
    stroke_polyline(points, count, 2.0, 1);
}

void draw_ball(double x, double y, double radius_px)
{
    set_colour(0xffffffu, 1.0);
    fill_disc(x, y, radius_px);
    set_colour(PLOT_BALL_RGB, 1.0);
    stroke_circle(x, y, radius_px, 1.5);
}

static double ball_radius_px(const field_scene *scene)
{
    return fmax(scene->team->ball_radius * scene->view.scale, BALL_MIN_RADIUS_PX);
}

/* The field: carpet, lines and grid, the walls, the nets and the posts; or the floor's grid. */
static void draw_team_field(const field_scene *scene)
{
    const team_scene *team = scene->team;
    const double scale = scene->view.scale;
    if (!team->field) {
        draw_grid(scene);
        return;
    }
    double reach_x = team->walls ? team->wall_x : 0.5 * team->length;
    double reach_y = team->walls ? team->wall_y : 0.5 * team->width;
    const double carpet[4] = {-reach_x, reach_y, reach_x, -reach_y};
    draw_field_lines(scene, carpet, team->length, team->width);
    if (team->walls) {
        double thickness = fmax(WALL_THICKNESS, 4.0 / scale), left, top, right, bottom, out_left, out_top;
        double out_right, out_bottom;
        world_to_px(scene, -reach_x, reach_y, &left, &top);
        world_to_px(scene, reach_x, -reach_y, &right, &bottom);
        world_to_px(scene, -reach_x - thickness, reach_y + thickness, &out_left, &out_top);
        world_to_px(scene, reach_x + thickness, -reach_y - thickness, &out_right, &out_bottom);
        set_colour(PLOT_FIELD_WALL_RGB, 1.0);
        fill_rect(out_left, out_top, out_right, top);
        fill_rect(out_left, bottom, out_right, out_bottom);
        fill_rect(out_left, top, left, bottom);
        fill_rect(right, top, out_right, bottom);
    }
    double net_px = fmax(NET_WIDTH * scale, 2.0);
    set_colour(PLOT_FIELD_NET_RGB, 1.0);
    for (int i = 0; i < team->net_count; i++)
        stroke_world(scene, team->net[i], 2, net_px, 0);
    set_colour(PLOT_FIELD_POST_RGB, 1.0);
    for (int i = 0; i < team->post_count; i++) {
        double x, y;
        world_to_px(scene, team->post[i][0], team->post[i][1], &x, &y);
        fill_disc(x, y, fmax(team->post_radius * scale, 3.0));
    }
}

/* Every robot's outline and the ball's at each snapshot row. */
static void draw_team_snapshots(const field_scene *scene)
{
    const plot_team_csv *csv = scene->team->csv;
    size_t rows[SNAPSHOT_MAX];
    size_t count = snapshot_rows(scene, rows, SNAPSHOT_MAX);
    for (size_t n = 0; n < count; n++) {
        size_t row = rows[n];
        for (int k = 0; k < csv->robots; k++) {
            const csv_table *table = &csv->robot[k].table;
            const csv_layout *layout = &csv->robot[k].layout;
            double x, y, px_per_m = fmax(scene->view.scale, ROBOT_MIN_RADIUS_PX / scene->team->radius[k]);
            world_to_px(scene, csv_value(table, row, layout->x), csv_value(table, row, layout->y), &x, &y);
            draw_team_robot(scene->team, k, x, y, csv_value(table, row, layout->heading), px_per_m,
                            plot_team_colour(k));
        }
        if (csv->ball) {
            double x, y;
            world_to_px(scene, csv_value(&csv->ball_table, row, csv->ball_x),
                        csv_value(&csv->ball_table, row, csv->ball_y), &x, &y);
            draw_ball(x, y, ball_radius_px(scene));
        }
    }
}

/* Rows first .. last of columns x, y in picture px, leaving out points less than a pixel from the
 * last one kept (first and last always kept); returns the count. */
static size_t thin_points(const field_scene *scene, const csv_table *table, size_t x_column, size_t y_column,
                          size_t first, size_t last, double *points)
{
    size_t kept = 0;
    for (size_t row = first; row <= last; row++) {
        double x, y;
        world_to_px(scene, csv_value(table, row, x_column), csv_value(table, row, y_column), &x, &y);
        if (kept > 0 && row != last && hypot(x - points[2 * kept - 2], y - points[2 * kept - 1]) < 1.0)
            continue;
        points[2 * kept] = x;
        points[2 * kept + 1] = y;
        kept++;
    }
    return kept;
}

/* The ball's path: each stretch of one state from its first row to the next stretch's, rolling solid,
 * sliding dashed, held in grey, and a dot where it comes to rest. */
static void draw_ball_path(const field_scene *scene, double *points)
{
    const plot_team_csv *csv = scene->team->csv;
    const csv_table *table = &csv->ball_table;
    size_t first = 0;
    while (first < table->row_count) {
        int state = (int)csv_value(table, first, csv->ball_state);
        size_t next = first + 1;
        while (next < table->row_count && (int)csv_value(table, next, csv->ball_state) == state)
            next++;
        size_t last = next < table->row_count ? next : table->row_count - 1;
        size_t count = thin_points(scene, table, csv->ball_x, csv->ball_y, first, last, points);
        if (state == OMNI_BALL_RESTING) {
            set_colour(PLOT_BALL_RGB, 1.0);
            fill_disc(points[0], points[1], RESTING_DOT_PX);
        } else if (state == OMNI_BALL_SLIDING) {
            set_colour(PLOT_BALL_RGB, 1.0);
            stroke_dashed(points, count, BALL_PATH_PX, DASH_PX, GAP_PX);
        } else {
            set_colour(state == OMNI_BALL_HELD ? PLOT_BALL_HELD_RGB : PLOT_BALL_RGB, 1.0);
            stroke_polyline(points, count, BALL_PATH_PX, 0);
        }
        first = next;
    }
}

/* Robot k's number beside its outline at picture point (x, y). */
static void label_robot(const field_scene *scene, int k, double x, double y)
{
    char number[8];
    snprintf(number, sizeof number, "%d", k + 1);
    double r = fmax(scene->team->radius[k] * scene->view.scale, ROBOT_MIN_RADIUS_PX);
    text_label(scene->text, x + 0.75 * r + 4.0, y - 0.75 * r - 4.0, NUMBER_PX, plot_team_colour(k), number);
}

int draw_team_map(const field_scene *scene)
{
    const plot_field_view *view = &scene->view;
    const plot_team_csv *csv = scene->team->csv;
    size_t rows = csv->robot[0].table.row_count;
    double *points = malloc(2 * rows * sizeof *points);
    if (points == NULL)
        return -1;
    draw_clip(view->map_left, view->map_top, view->map_width, view->map_height, view->height);
    draw_clear(PLOT_FIELD_FLOOR_RGB);
    draw_team_field(scene);
    draw_team_snapshots(scene);
    /* The paths last, the ball's on top, so that nothing hides where they went. */
    for (int k = 0; k < csv->robots; k++) {
        const plot_csv *robot = &csv->robot[k];
        size_t count = thin_points(scene, &robot->table, robot->layout.x, robot->layout.y, 0, rows - 1, points);
        unsigned rgb = plot_team_colour(k);
        draw_start_marker_in(points[0], points[1], rgb);
        draw_end_marker_in(points[2 * count - 2], points[2 * count - 1], rgb);
        set_colour(rgb, 1.0);
        stroke_polyline(points, count, PATH_WIDTH_PX, 0);
        label_robot(scene, k, points[0], points[1]);
        label_robot(scene, k, points[2 * count - 2], points[2 * count - 1]);
    }
    if (csv->ball) {
        draw_ball_path(scene, points);
        size_t count = thin_points(scene, &csv->ball_table, csv->ball_x, csv->ball_y, 0, rows - 1, points);
        draw_start_marker_in(points[0], points[1], PLOT_BALL_RGB);
        draw_end_marker_in(points[2 * count - 2], points[2 * count - 1], PLOT_BALL_RGB);
    }
    draw_unclip();
    free(points);
    return 0;
}

/* SPDX-License-Identifier: MIT */
/* The map of the field view: the floor, its grid or the RoboCup field's lines, the robot's
 * outline along the run, the start and end markers and the path. */
#include <math.h>
#include <stdlib.h>

#include "plot/draw.h"
#include "plot/field_view.h"

#define MSL_LINE_WIDTH 0.125       /* m */
#define MSL_CIRCLE_RADIUS 2.0      /* m */
#define MSL_GOAL_AREA_DEPTH 0.75   /* m */
#define MSL_GOAL_AREA_WIDTH 3.5    /* m */
#define MSL_PENALTY_DEPTH 2.25     /* m */
#define MSL_PENALTY_WIDTH 6.5      /* m */

void draw_robot(const plot_geometry *geometry, double body_radius, double x, double y,
                       double heading, double px_per_m, const unsigned *wheel_rgb)
{
    double c = cos(heading), s = sin(heading);
    /* Robot frame (u forward, v left), m, to picture px. */
#define ROBOT_X(u, v) (x + px_per_m * (c * (u) - s * (v)))
#define ROBOT_Y(u, v) (y - px_per_m * (s * (u) + c * (v)))
    double radius_px = body_radius * px_per_m;
    set_colour(0xffffffu, 0.7);
    fill_disc(x, y, radius_px);
    set_colour(OUTLINE_RGB, 1.0);
    stroke_circle(x, y, radius_px, 1.5);

    double r = body_radius;
    double pointer[6] = {
        ROBOT_X(0.78 * r, 0.0),         ROBOT_Y(0.78 * r, 0.0),
        ROBOT_X(0.12 * r, 0.26 * r),    ROBOT_Y(0.12 * r, 0.26 * r),
        ROBOT_X(0.12 * r, -0.26 * r),   ROBOT_Y(0.12 * r, -0.26 * r),
    };
    set_colour(OUTLINE_RGB, 0.8);
    fill_convex(pointer, 3);

    for (int i = 0; i < geometry->wheel_count; i++) {
        double angle = geometry->angle_deg[i] * PI / 180.0;
        double er_u = cos(angle), er_v = sin(angle), et_u = -sin(angle), et_v = cos(angle);
        double centre_u = geometry->distance[i] * er_u, centre_v = geometry->distance[i] * er_v;
        double half_length = geometry->radius[i], half_width = 0.3 * geometry->radius[i];
        double corner[8];
        static const int signs[4][2] = {{1, 1}, {-1, 1}, {-1, -1}, {1, -1}};
        for (int k = 0; k < 4; k++) {
            double u = centre_u + signs[k][0] * half_length * et_u + signs[k][1] * half_width * er_u;
            double v = centre_v + signs[k][0] * half_length * et_v + signs[k][1] * half_width * er_v;
            corner[2 * k] = ROBOT_X(u, v);
            corner[2 * k + 1] = ROBOT_Y(u, v);
        }
        set_colour(wheel_rgb[i], 1.0);
        fill_convex(corner, 4);
        set_colour(OUTLINE_RGB, 1.0);
        stroke_polyline(corner, 4, 1.0, 1);
    }
#undef ROBOT_X
#undef ROBOT_Y
}

void world_to_px(const field_scene *scene, double x, double y, double *px, double *py)
{
    plot_field_to_pixel(&scene->view, x, y, px, py);
}

void draw_grid(const field_scene *scene)
{
    const plot_field_view *view = &scene->view;
    double half_w = 0.5 * view->map_width / view->scale, half_h = 0.5 * view->map_height / view->scale;
    double step = view->grid_step;
    double top = view->map_top, bottom = view->map_top + view->map_height;
    double left = view->map_left, right = view->map_left + view->map_width;
    for (double k = ceil((view->centre_x - half_w) / step); k * step <= view->centre_x + half_w; k += 1.0) {
        double px, py;
        world_to_px(scene, k * step, 0.0, &px, &py);
        set_colour(0x000000u, fabs(k) < 0.5 ? 0.32 : 0.13); /* the y axis darker */
        fill_rect(px - 0.5, top, px + 0.5, bottom);
    }
    for (double k = ceil((view->centre_y - half_h) / step); k * step <= view->centre_y + half_h; k += 1.0) {
        double px, py;
        world_to_px(scene, 0.0, k * step, &px, &py);
        set_colour(0x000000u, fabs(k) < 0.5 ? 0.32 : 0.13); /* the x axis darker */
        fill_rect(left, py - 0.5, right, py + 0.5);
    }
}

void stroke_world(const field_scene *scene, const double *points, size_t count, double width,
                         int closed)
{
    double px[16];
    for (size_t i = 0; i < count && i < 8; i++)
        world_to_px(scene, points[2 * i], points[2 * i + 1], &px[2 * i], &px[2 * i + 1]);
    stroke_polyline(px, count < 8 ? count : 8, width, closed);
}

void draw_field_lines(const field_scene *scene, const double carpet[4], double length, double width)
{
    const double half_l = length / 2, half_w = width / 2;
    double left, top, right, bottom;
    world_to_px(scene, carpet[0], carpet[1], &left, &top);
    world_to_px(scene, carpet[2], carpet[3], &right, &bottom);
    set_colour(PLOT_FIELD_CARPET_RGB, 1.0);
    fill_rect(left, top, right, bottom);
    draw_grid(scene);

    double line_width = fmax(MSL_LINE_WIDTH * scene->view.scale, 1.5);
    set_colour(PLOT_FIELD_LINE_RGB, 1.0);
    const double boundary[8] = {-half_l, -half_w, half_l, -half_w, half_l, half_w, -half_l, half_w};
    stroke_world(scene, boundary, 4, line_width, 1);
    const double centre_line[4] = {0.0, -half_w, 0.0, half_w};
    stroke_world(scene, centre_line, 2, line_width, 0);
    double cx, cy;
    world_to_px(scene, 0.0, 0.0, &cx, &cy);
    stroke_circle(cx, cy, fmin(MSL_CIRCLE_RADIUS, 0.25 * width) * scene->view.scale, line_width);
    fill_disc(cx, cy, fmax(0.1 * scene->view.scale, 1.5 * line_width));
    for (int side = -1; side <= 1; side += 2) {
        const double depths[2] = {MSL_GOAL_AREA_DEPTH, MSL_PENALTY_DEPTH};
        const double widths[2] = {MSL_GOAL_AREA_WIDTH, MSL_PENALTY_WIDTH};
        for (int k = 0; k < 2; k++) {
            if (!(widths[k] < width && depths[k] < half_l))
                continue;
            double goal_x = side * half_l, inner_x = side * (half_l - depths[k]), w = widths[k] / 2;
            const double area[8] = {goal_x, w, inner_x, w, inner_x, -w, goal_x, -w};
            stroke_world(scene, area, 4, line_width, 0);
        }
    }
}

size_t snapshot_rows(const field_scene *scene, size_t *rows, size_t max)
{
    const csv_table *table = scene->table;
    const csv_layout *layout = scene->layout;
    double t0 = csv_value(table, 0, layout->t);
    double t_end = csv_value(table, table->row_count - 1, layout->t);
    double interval = scene->view.snapshot_interval;
    size_t row = 0, count = 0;
    double last_drawn = -HUGE_VAL;
    for (long k = 0; count < max; k++) {
        double target = t0 + (double)k * interval;
        int final = target > t_end - 0.25 * interval;
        if (final)
            row = table->row_count - 1;
        else
            while (row + 1 < table->row_count && csv_value(table, row, layout->t) < target - 1e-9 * interval)
                row++;
        double t = csv_value(table, row, layout->t);
        if (t > last_drawn) {
            rows[count++] = row;
            last_drawn = t;
        }
        if (final)
            break;
    }
    return count;
}

/* A robot outline at each snapshot row. */
static void draw_snapshots(const field_scene *scene)
{
    const csv_table *table = scene->table;
    const csv_layout *layout = scene->layout;
    double px_per_m = fmax(scene->view.scale, ROBOT_MIN_RADIUS_PX / scene->body_radius);
    size_t rows[SNAPSHOT_MAX];
    size_t count = snapshot_rows(scene, rows, SNAPSHOT_MAX);
    for (size_t n = 0; n < count; n++) {
        size_t row = rows[n];
        unsigned wheel_rgb[PLOT_MAX_WHEELS];
        for (int i = 0; i < layout->wheel_count; i++)
            wheel_rgb[i] = slip_colour(fabs(csv_value(table, row, layout->slip[i])) / scene->slip_scale);
        double x, y;
        world_to_px(scene, csv_value(table, row, layout->x), csv_value(table, row, layout->y), &x, &y);
        draw_robot(scene->geometry, scene->body_radius, x, y, csv_value(table, row, layout->heading), px_per_m,
                   wheel_rgb);
    }
}

double *path_points(const field_scene *scene, size_t *count)
{
    const csv_table *table = scene->table;
    double *points = malloc(2 * table->row_count * sizeof *points);
    if (points == NULL)
        return NULL;
    size_t kept = 0;
    for (size_t row = 0; row < table->row_count; row++) {
        double x, y;
        world_to_px(scene, csv_value(table, row, scene->layout->x),
                    csv_value(table, row, scene->layout->y), &x, &y);
        int last = row + 1 == table->row_count;
        if (kept > 0 && !last && hypot(x - points[2 * kept - 2], y - points[2 * kept - 1]) < 1.0)
            continue;
        points[2 * kept] = x;
        points[2 * kept + 1] = y;
        kept++;
    }
    *count = kept;
    return points;
}

void draw_start_marker_in(double x, double y, unsigned rgb)
{
    set_colour(rgb, 1.0);
    stroke_circle(x, y, 9.0, 3.0);
}

void draw_end_marker_in(double x, double y, unsigned rgb)
{
    set_colour(rgb, 1.0);
    fill_rect(x - 7.0, y - 7.0, x + 7.0, y + 7.0);
}

void draw_start_marker(double x, double y)
{
    draw_start_marker_in(x, y, MARKER_RGB);
}

void draw_end_marker(double x, double y)
{
    draw_end_marker_in(x, y, MARKER_RGB);
}

void draw_map(const field_scene *scene, const double *path, size_t path_count)
{
    const plot_field_view *view = &scene->view;
    draw_clip(view->map_left, view->map_top, view->map_width, view->map_height, view->height);
    draw_clear(PLOT_FIELD_FLOOR_RGB);
    if (view->field_lines) {
        const double carpet[4] = {-PLOT_MSL_LENGTH / 2, PLOT_MSL_WIDTH / 2, PLOT_MSL_LENGTH / 2,
                                  -PLOT_MSL_WIDTH / 2};
        draw_field_lines(scene, carpet, PLOT_MSL_LENGTH, PLOT_MSL_WIDTH);
    } else
        draw_grid(scene);
    draw_snapshots(scene);
    draw_start_marker(path[0], path[1]);
    draw_end_marker(path[2 * path_count - 2], path[2 * path_count - 1]);
    /* The path last, so that nothing hides where the robot went. */
    set_colour(PLOT_FIELD_PATH_RGB, 1.0);
    stroke_polyline(path, path_count, PATH_WIDTH_PX, 0);
    draw_unclip();
}

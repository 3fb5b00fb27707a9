/* SPDX-License-Identifier: MIT */
/* The legend panel below the field view's map, in five columns: what and when, the symbols,
 * the slip colour scale, the scale bar and the wheel numbers. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "plot/draw.h"
#include "plot/field_view.h"
#include "plot/text.h"

#define LABEL_PX 19.0 /* the em: capitals 14 px tall */
#define TITLE_PX 29.0

/* The first and the last row's time. */
static double first_time(const field_scene *scene)
{
    return csv_value(scene->table, 0, scene->layout->t);
}

static double last_time(const field_scene *scene)
{
    return csv_value(scene->table, scene->table->row_count - 1, scene->layout->t);
}

/* A label in the text colour, its baseline at y, starting at x or centred on it. */
static void label(const field_scene *scene, double x, double y, const char *text)
{
    text_label(scene->text, x, y, LABEL_PX, TEXT_RGB, text);
}

static void label_centred(const field_scene *scene, double x, double y, const char *text)
{
    label(scene, x - 0.5 * text_width(scene->text, text, LABEL_PX), y, text);
}

static void grey_wheels(unsigned *rgb)
{
    for (int i = 0; i < PLOT_MAX_WHEELS; i++)
        rgb[i] = 0x8a8a8au;
}

/* "start (t = T0 s)" and "end (t = T1 s)" with their baselines at start_y, end_y. */
static void label_start_end(const field_scene *scene, double x, double start_y, double end_y)
{
    char text[512], number[32];
    format_number(number, sizeof number, first_time(scene));
    snprintf(text, sizeof text, "start (t = %s s)", number);
    label(scene, x, start_y, text);
    format_number(number, sizeof number, last_time(scene));
    snprintf(text, sizeof text, "end (t = %s s)", number);
    label(scene, x, end_y, text);
}

/* Column 1: what and when. */
static void legend_run(const field_scene *scene, double top)
{
    const plot_field_view *view = &scene->view;
    char text[512], number[32], other[32];
    double x = 24.0;
    snprintf(text, sizeof text, "%.21s%s", scene->name, strlen(scene->name) > 21 ? ".." : "");
    text_label(scene->text, x, top + 42.0, TITLE_PX, TEXT_RGB, text);
    format_number(number, sizeof number, first_time(scene));
    format_number(other, sizeof other, last_time(scene));
    snprintf(text, sizeof text, "t = %s to %s s", number, other);
    label(scene, x, top + 76.0, text);
    format_number(number, sizeof number, view->grid_step);
    snprintf(text, sizeof text, "grid: %s m squares", number);
    label(scene, x, top + 104.0, text);
    label(scene, x, top + 132.0, "floor frame: x right, y up");
    if (scene->team != NULL && scene->team->field) {
        const team_scene *team = scene->team;
        format_number(number, sizeof number, team->length);
        format_number(other, sizeof other, team->width);
        snprintf(text, sizeof text, "field %s m x %s m%s%s", number, other, team->walls ? ", walls" : "",
                 team->post_count > 0 ? ", goals" : "");
        label(scene, x, top + 160.0, text);
    } else if (scene->team == NULL && view->field_lines) {
        label(scene, x, top + 160.0, "RoboCup mid-size field lines");
    }
}

/* Column 2: the symbols. */
static void legend_symbols(const field_scene *scene, double top)
{
    char text[512], number[32];
    double x = 420.0;
    double row_y[4] = {top + 34.0, top + 70.0, top + 110.0, top + 148.0};
    set_colour(PLOT_FIELD_PATH_RGB, 1.0);
    stroke_segment(x, row_y[0], x + 44.0, row_y[0], PATH_WIDTH_PX);
    unsigned grey[PLOT_MAX_WHEELS];
    grey_wheels(grey);
    draw_robot(scene->geometry, scene->body_radius, x + 22.0, row_y[1], 0.0,
               15.0 / scene->body_radius, grey);
    draw_start_marker(x + 22.0, row_y[2]);
    draw_end_marker(x + 22.0, row_y[3]);
    label(scene, x + 64.0, row_y[0] + 7.0, "path of the robot's centre");
    format_number(number, sizeof number, scene->view.snapshot_interval);
    snprintf(text, sizeof text, "robot every %s s, arrow: heading", number);
    label(scene, x + 64.0, row_y[1] + 7.0, text);
    label_start_end(scene, x + 64.0, row_y[2] + 7.0, row_y[3] + 7.0);
}

/* Column 3: the slip colour scale. */
static void legend_slip_scale(const field_scene *scene, double top)
{
    char number[32];
    double x = 900.0;
    double bar_width = 300.0, bar_top = top + 58.0, bar_bottom = top + 84.0;
    label(scene, x, top + 40.0, "wheel slip |s_i| [m/s]");
    const int steps = 150;
    for (int i = 0; i < steps; i++) {
        set_colour(slip_colour((i + 0.5) / steps), 1.0);
        fill_rect(x + bar_width * i / steps, bar_top, x + bar_width * (i + 1) / steps, bar_bottom);
    }
    set_colour(OUTLINE_RGB, 1.0);
    double frame[8] = {x, bar_top, x + bar_width, bar_top, x + bar_width, bar_bottom, x, bar_bottom};
    stroke_polyline(frame, 4, 1.0, 1);
    for (int i = 0; i <= 2; i++) {
        double tick_x = x + bar_width * i / 2.0;
        fill_rect(tick_x - 0.5, bar_bottom, tick_x + 0.5, bar_bottom + 6.0);
        format_number(number, sizeof number, scene->slip_scale * i / 2.0);
        label_centred(scene, tick_x, bar_bottom + 26.0, number);
    }
    label(scene, x, top + 160.0, "0 = rolling without slip");
}

/* Column 4: the scale bar, a round length 64 to 160 px long. */
static void legend_scale_bar(const field_scene *scene, double top)
{
    char text[512], number[32];
    double x = 1262.0;
    double length = nice_floor(160.0 / scene->view.scale);
    double length_px = length * scene->view.scale;
    double bar_y = top + 92.0;
    format_number(number, sizeof number, length);
    snprintf(text, sizeof text, "%s m", number);
    label_centred(scene, x + 0.5 * length_px, bar_y - 16.0, text);
    set_colour(TEXT_RGB, 1.0);
    fill_rect(x, bar_y, x + length_px, bar_y + 5.0);
    fill_rect(x, bar_y - 8.0, x + 2.0, bar_y + 13.0);
    fill_rect(x + length_px - 2.0, bar_y - 8.0, x + length_px, bar_y + 13.0);
    label(scene, x, top + 40.0, "scale");
}

/* Column 5: the wheel numbers, on a large robot heading right (+x). */
static void legend_wheels(const field_scene *scene, double top)
{
    char number[32];
    unsigned grey[PLOT_MAX_WHEELS];
    grey_wheels(grey);
    double cx = 1520.0, cy = top + 96.0, px_per_m = 48.0 / scene->body_radius;
    draw_robot(scene->geometry, scene->body_radius, cx, cy, 0.0, px_per_m, grey);
    label_centred(scene, cx, top + 26.0, "wheels");
    for (int i = 0; i < scene->geometry->wheel_count; i++) {
        double angle = scene->geometry->angle_deg[i] * PI / 180.0;
        double reach = (scene->body_radius * px_per_m) + 13.0;
        snprintf(number, sizeof number, "%d", i + 1);
        double label_x = cx + reach * cos(angle), label_y = cy - reach * sin(angle);
        label_centred(scene, label_x, label_y + 7.0, number);
    }
}

/* A team's second column: each robot's colour; then what the outlines and markers are. */
static void legend_robots(const field_scene *scene, double top)
{
    char text[512], number[32];
    for (int k = 0; k < scene->team->csv->robots; k++) {
        double x = 420.0 + (k / 4) * 124.0, y = top + 34.0 + (k % 4) * 36.0;
        set_colour(plot_team_colour(k), 1.0);
        stroke_segment(x, y, x + 36.0, y, PATH_WIDTH_PX);
        snprintf(text, sizeof text, "robot %d", k + 1);
        label(scene, x + 46.0, y + 7.0, text);
    }
    double x = 680.0, row_y[3] = {top + 40.0, top + 96.0, top + 140.0};
    draw_team_robot(scene->team, 0, x + 22.0, row_y[0], 0.0, 17.0 / scene->team->radius[0], OUTLINE_RGB);
    draw_start_marker_in(x + 22.0, row_y[1], OUTLINE_RGB);
    draw_end_marker_in(x + 22.0, row_y[2], OUTLINE_RGB);
    format_number(number, sizeof number, scene->view.snapshot_interval);
    snprintf(text, sizeof text, "robot every %s s,", number);
    label(scene, x + 50.0, row_y[0] - 3.0, text);
    label(scene, x + 50.0, row_y[0] + 19.0, "its mouth at the front");
    label_start_end(scene, x + 50.0, row_y[1] + 7.0, row_y[2] + 7.0);
}

/* A team's third column: the ball's path by state, and its outline. */
static void legend_ball(const field_scene *scene, double top)
{
    char text[512], number[32];
    double x = 1000.0, y[5];
    for (int i = 0; i < 5; i++)
        y[i] = top + 28.0 + 30.0 * i;
    const double dashed[4] = {x, y[1], x + 40.0, y[1]};
    set_colour(PLOT_BALL_RGB, 1.0);
    stroke_segment(x, y[0], x + 40.0, y[0], BALL_PATH_PX);
    stroke_dashed(dashed, 2, BALL_PATH_PX, DASH_PX, GAP_PX);
    fill_disc(x + 20.0, y[3], RESTING_DOT_PX);
    set_colour(PLOT_BALL_HELD_RGB, 1.0);
    stroke_segment(x, y[2], x + 40.0, y[2], BALL_PATH_PX);
    draw_ball(x + 20.0, y[4], 8.0);
    label(scene, x + 52.0, y[0] + 7.0, "ball rolling");
    label(scene, x + 52.0, y[1] + 7.0, "ball sliding");
    label(scene, x + 52.0, y[2] + 7.0, "ball held");
    label(scene, x + 52.0, y[3] + 7.0, "ball resting");
    format_number(number, sizeof number, scene->view.snapshot_interval);
    snprintf(text, sizeof text, "ball every %s s", number);
    label(scene, x + 52.0, y[4] + 7.0, text);
}

void draw_legend(const field_scene *scene)
{
    const plot_field_view *view = &scene->view;
    double top = view->map_top + view->map_height;
    double bottom = view->height;

    set_colour(PLOT_FIELD_PANEL_RGB, 1.0);
    fill_rect(0.0, top, view->width, bottom);
    set_colour(0x9a9a9au, 1.0);
    fill_rect(0.0, top, view->width, top + 1.0);

    legend_run(scene, top);
    if (scene->team != NULL) {
        legend_robots(scene, top);
        if (scene->team->csv->ball)
            legend_ball(scene, top);
        legend_scale_bar(scene, top);
        return;
    }
    legend_symbols(scene, top);
    legend_slip_scale(scene, top);
    legend_scale_bar(scene, top);
    legend_wheels(scene, top);
}

/* SPDX-License-Identifier: MIT */
/* How the field view is framed and scaled: the default robot, the view of the path, 1-2-5
 * steps, the slip colour scale and the scene of a CSV. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "plot/field_view.h"

#define MAP_HEIGHT 1020            /* px; the legend panel takes the rest of the picture */
#define FRAME_MARGIN_PX 28.0       /* between the framed path (grown by the robot) and the edge */
#define MIN_SPAN 1.0               /* m: a robot that hardly moves still gets a 1 m view */
#define GRID_MIN_PX 50.0           /* the grid step is the first 1-2-5 value at least this wide */
#define SNAPSHOT_TARGET 10.0       /* about this many robot outlines along the run */
#define DEFAULT_DISTANCE 0.20      /* m, docs/model.md, the default layout */
#define DEFAULT_RADIUS 0.05        /* m */

double nice_ceil(double value)
{
    double power = pow(10.0, floor(log10(value)));
    static const double steps[] = {1.0, 2.0, 5.0, 10.0};
    for (size_t i = 0; i < sizeof steps / sizeof steps[0]; i++)
        if (steps[i] * power >= value * (1.0 - 1e-9))
            return steps[i] * power;
    return 10.0 * power;
}

double nice_floor(double value)
{
    double power = pow(10.0, floor(log10(value)));
    static const double steps[] = {5.0, 2.0, 1.0};
    for (size_t i = 0; i < sizeof steps / sizeof steps[0]; i++)
        if (steps[i] * power <= value * (1.0 + 1e-9))
            return steps[i] * power;
    return power;
}

void format_number(char *out, size_t size, double value)
{
    snprintf(out, size, "%.4g", fabs(value) < 1e-12 ? 0.0 : value);
}

/* Viridis, sampled at five points and interpolated linearly: dark blue (0) to yellow (1). */
unsigned slip_colour(double fraction)
{
    static const unsigned stops[] = {0x440154u, 0x3b528bu, 0x21918cu, 0x5ec962u, 0xfde725u};
    const int last = (int)(sizeof stops / sizeof stops[0]) - 1;
    if (!(fraction > 0.0))
        return stops[0];
    if (fraction >= 1.0)
        return stops[last];
    double position = fraction * last;
    int index = (int)position;
    double weight = position - index;
    unsigned colour = 0;
    for (int shift = 16; shift >= 0; shift -= 8) {
        double a = (double)((stops[index] >> shift) & 0xffu);
        double b = (double)((stops[index + 1] >> shift) & 0xffu);
        colour |= (unsigned)lround(a + (b - a) * weight) << shift;
    }
    return colour;
}

void plot_geometry_default(plot_geometry *geometry, int wheel_count)
{
    memset(geometry, 0, sizeof *geometry);
    if (wheel_count < 3)
        wheel_count = 3;
    if (wheel_count > PLOT_MAX_WHEELS)
        wheel_count = PLOT_MAX_WHEELS;
    geometry->wheel_count = wheel_count;
    for (int i = 0; i < wheel_count; i++) {
        double angle = 180.0 / wheel_count - i * 360.0 / wheel_count;
        geometry->angle_deg[i] = angle < 0.0 ? angle + 360.0 : angle;
        geometry->distance[i] = DEFAULT_DISTANCE;
        geometry->radius[i] = DEFAULT_RADIUS;
    }
}

static double body_radius_of(const plot_geometry *geometry)
{
    double radius = 0.0;
    for (int i = 0; i < geometry->wheel_count; i++)
        radius = fmax(radius, geometry->distance[i] + geometry->radius[i]);
    return radius;
}

void field_view_frame(plot_field_view *view, double x_min, double x_max, double y_min, double y_max,
                      double robot, double duration)
{
    memset(view, 0, sizeof *view);
    view->width = PLOT_FIELD_WIDTH;
    view->height = PLOT_FIELD_HEIGHT;
    view->map_left = 0;
    view->map_top = 0;
    view->map_width = PLOT_FIELD_WIDTH;
    view->map_height = MAP_HEIGHT;

    /* The path's box, at least MIN_SPAN wide, grown by the robot's outline on every side. */
    double span_x = fmax(x_max - x_min, MIN_SPAN) + 2.0 * robot;
    double span_y = fmax(y_max - y_min, MIN_SPAN) + 2.0 * robot;
    view->scale = fmin((view->map_width - 2.0 * FRAME_MARGIN_PX) / span_x,
                       (view->map_height - 2.0 * FRAME_MARGIN_PX) / span_y);
    view->centre_x = 0.5 * (x_min + x_max);
    view->centre_y = 0.5 * (y_min + y_max);
    view->grid_step = nice_ceil(GRID_MIN_PX / view->scale);
    view->snapshot_interval = duration > 0.0 ? nice_ceil(duration / SNAPSHOT_TARGET) : 1.0;
}

void path_box(const csv_table *table, size_t x, size_t y, double box[4])
{
    for (size_t row = 0; row < table->row_count; row++) {
        box[0] = fmin(box[0], csv_value(table, row, x));
        box[1] = fmax(box[1], csv_value(table, row, x));
        box[2] = fmin(box[2], csv_value(table, row, y));
        box[3] = fmax(box[3], csv_value(table, row, y));
    }
}

void plot_field_frame(const csv_table *table, const csv_layout *layout,
                      const plot_geometry *geometry, plot_field_view *view)
{
    plot_geometry fallback;
    if (geometry == NULL) {
        plot_geometry_default(&fallback, layout->wheel_count);
        geometry = &fallback;
    }
    double box[4] = {HUGE_VAL, -HUGE_VAL, HUGE_VAL, -HUGE_VAL};
    path_box(table, layout->x, layout->y, box);
    double duration = csv_value(table, table->row_count - 1, layout->t) - csv_value(table, 0, layout->t);
    field_view_frame(view, box[0], box[1], box[2], box[3], body_radius_of(geometry), duration);
    view->field_lines = box[0] >= -PLOT_MSL_LENGTH / 2 && box[1] <= PLOT_MSL_LENGTH / 2 &&
                        box[2] >= -PLOT_MSL_WIDTH / 2 && box[3] <= PLOT_MSL_WIDTH / 2;
}

void plot_field_to_pixel(const plot_field_view *view, double x, double y, double *column,
                         double *row)
{
    *column = view->map_left + 0.5 * view->map_width + (x - view->centre_x) * view->scale;
    *row = view->map_top + 0.5 * view->map_height - (y - view->centre_y) * view->scale;
}

void field_scene_init(field_scene *scene, const csv_table *table, const csv_layout *layout,
                      const plot_geometry *geometry, const char *name)
{
    memset(scene, 0, sizeof *scene);
    scene->table = table;
    scene->layout = layout;
    scene->geometry = geometry;
    scene->name = name;
    scene->body_radius = body_radius_of(geometry);
    plot_field_frame(table, layout, geometry, &scene->view);
    scene->slip_scale = plot_slip_scale(table, layout);
}

double plot_slip_scale(const csv_table *table, const csv_layout *layout)
{
    double peak_slip = 0.0;
    for (size_t row = 0; row < table->row_count; row++)
        for (int i = 0; i < layout->wheel_count; i++)
            peak_slip = fmax(peak_slip, fabs(csv_value(table, row, layout->slip[i])));
    return nice_ceil(fmax(peak_slip, 0.01));
}

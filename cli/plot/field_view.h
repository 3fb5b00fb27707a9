/* SPDX-License-Identifier: MIT */
/* The field view's parts (field_frame.c, field_scene.c, legend.c, field_render.c): what a
 * picture is drawn from, and the functions they share. Private to cli/plot/. */
#ifndef OMNISIM_CLI_PLOT_FIELD_VIEW_H
#define OMNISIM_CLI_PLOT_FIELD_VIEW_H

#include <stddef.h>

#include "plot/plot.h"
#include "plot/text.h"

#define PATH_WIDTH_PX 4.0
#define OUTLINE_RGB 0x3a3a3au
#define MARKER_RGB 0x1b5e20u
#define TEXT_RGB 0x202020u

#define PI 3.14159265358979323846

/* What a picture is drawn from. */
typedef struct {
    const csv_table *table;
    const csv_layout *layout;
    const plot_geometry *geometry;
    plot_field_view view;
    double body_radius; /* m: the robot's outline */
    double slip_scale;  /* m/s: the top of the colour scale */
    const char *name;
    plot_text *text;    /* the labels, put on the picture after the rest */
} field_scene;

/* --- field_frame.c: numbers, scales and the framing ----------------------------------------- */

/* The scene of this CSV for this geometry (never NULL): framing, the robot's size and the
 * top of the slip colour scale. */
void field_scene_init(field_scene *scene, const csv_table *table, const csv_layout *layout,
                      const plot_geometry *geometry, const char *name);

/* The smallest of 1, 2, 5 times a power of ten that is >= value (value > 0). */
double nice_ceil(double value);

/* The largest of 1, 2, 5 times a power of ten that is <= value (value > 0). */
double nice_floor(double value);

/* A short decimal: "0.05", "2", "12.5", "3600". */
void format_number(char *out, size_t size, double value);

/* Viridis, from dark blue (0) to yellow (1), as 0xRRGGBB. */
unsigned slip_colour(double fraction);

/* --- field_scene.c: the map --------------------------------------------------------------- */

/* The robot with its centre at picture point (x, y), px_per_m px per metre, heading in rad
 * (CCW on the floor, whose y axis points up the picture), wheel i filled with wheel_rgb[i]. */
void draw_robot(const plot_geometry *geometry, double body_radius, double x, double y,
                double heading, double px_per_m, const unsigned *wheel_rgb);

void draw_start_marker(double x, double y);
void draw_end_marker(double x, double y);

/* The path in picture px (x, y pairs, *count of them), leaving out points less than a pixel
 * from the last one kept; NULL when out of memory. The caller frees it. */
double *path_points(const field_scene *scene, size_t *count);

/* The map: floor, grid or field lines, robot outlines, markers and the path. */
void draw_map(const field_scene *scene, const double *path, size_t path_count);

/* --- legend.c: the panel below the map ------------------------------------------------------ */

void draw_legend(const field_scene *scene);

#endif

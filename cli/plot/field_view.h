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
#define ROBOT_MIN_RADIUS_PX 14.0 /* a small-scale robot is enlarged to stay recognisable */
#define SNAPSHOT_MAX 64          /* robot outlines at most (about ten are drawn) */
#define BALL_PATH_PX 3.0         /* a team's ball: its path's width, */
#define DASH_PX 12.0             /* the sliding ball's dashes and gaps, */
#define GAP_PX 8.0
#define RESTING_DOT_PX 5.5       /* the dot where it comes to rest */

#define PI 3.14159265358979323846

/* A team's picture besides its robot 1 (field_team.c): the outlines and the field, in m. */
typedef struct {
    const plot_team_csv *csv;
    double radius[PLOT_TEAM_MAX_ROBOTS];     /* each robot's outline */
    double front[PLOT_TEAM_MAX_ROBOTS];      /* its mouth's corners, x in its frame */
    double back[PLOT_TEAM_MAX_ROBOTS];       /* its mouth's flat back */
    double half_width[PLOT_TEAM_MAX_ROBOTS]; /* 0: no mouth */
    double ball_radius;
    int field;                               /* 1: the field's lines (and walls, goals) are drawn */
    double length, width;                    /* between the outer lines */
    int walls;
    double wall_x, wall_y;                   /* the walls' faces */
    int post_count, net_count;
    double post[OMNI_TEAM_MAX_POSTS][2], post_radius;
    double net[OMNI_TEAM_MAX_SEGMENTS][4];   /* a, b */
} team_scene;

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
    const team_scene *team; /* a team's picture (table and layout are robot 1's); NULL: one robot */
} field_scene;

/* --- field_frame.c: numbers, scales and the framing ----------------------------------------- */

/* The scene of this CSV for this geometry (never NULL): framing, the robot's size and the
 * top of the slip colour scale. */
void field_scene_init(field_scene *scene, const csv_table *table, const csv_layout *layout,
                      const plot_geometry *geometry, const char *name);

/* The framing of the box x_min..x_max, y_min..y_max grown by robot on every side, for a run of
 * duration s (field_lines left 0). */
void field_view_frame(plot_field_view *view, double x_min, double x_max, double y_min, double y_max,
                      double robot, double duration);

/* Grows box (x_min, x_max, y_min, y_max) by the points of columns x, y. */
void path_box(const csv_table *table, size_t x, size_t y, double box[4]);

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
/* The same markers in another colour. */
void draw_start_marker_in(double x, double y, unsigned rgb);
void draw_end_marker_in(double x, double y, unsigned rgb);

/* The path in picture px (x, y pairs, *count of them), leaving out points less than a pixel
 * from the last one kept; NULL when out of memory. The caller frees it. */
double *path_points(const field_scene *scene, size_t *count);

/* The map: floor, grid or field lines, robot outlines, markers and the path. */
void draw_map(const field_scene *scene, const double *path, size_t path_count);

/* The rows of the robot outlines: one every snapshot_interval from the first row's time and one at
 * the last row, at most max of them, in rows[]; returns how many. */
size_t snapshot_rows(const field_scene *scene, size_t *rows, size_t max);

/* Floor point (x, y) in m to picture px. */
void world_to_px(const field_scene *scene, double x, double y, double *px, double *py);

void draw_grid(const field_scene *scene);

/* Carpet over the box (m, left top right bottom as floor coordinates), the grid, and the lines of a
 * field length x width centred at the origin: outer boundary, halfway line, centre circle and spot,
 * goal and penalty areas of the mid-size dimensions where they fit. */
void draw_field_lines(const field_scene *scene, const double carpet[4], double length, double width);

/* A polyline given in floor metres (at most 8 points). */
void stroke_world(const field_scene *scene, const double *points, size_t count, double width, int closed);

/* --- field_team.c: a team's map ------------------------------------------------------------- */

/* The scene of a team: framing over every path, robot 1's table for the times. */
void team_scene_frame(field_scene *scene, const team_scene *team, const char *name);

/* A team robot's outline (circle and mouth) with its centre at picture point (x, y), in rgb. */
void draw_team_robot(const team_scene *team, int k, double x, double y, double heading, double px_per_m,
                     unsigned rgb);

/* The ball's outline, its markers, as the map draws them. */
void draw_ball(double x, double y, double radius_px);

/* The map of a team. Returns 0, or -1 when out of memory. */
int draw_team_map(const field_scene *scene);

/* --- field_render.c --------------------------------------------------------------------------- */

/* Renders the scene (its text opened here) to out_dir/NAME-field.png. Returns as plot_field. */
int field_write(field_scene *scene, const char *out_dir, const char *name, char *err, size_t err_size);

/* --- legend.c: the panel below the map ------------------------------------------------------ */

void draw_legend(const field_scene *scene);

#endif

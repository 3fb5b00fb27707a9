/* SPDX-License-Identifier: MIT */
/* The pictures of a run, drawn from its CSV (docs/plots.md):
 *   NAME.png + NAME.gp   the paper's Fig. 5 as four panels, by gnuplot (pngcairo) in a child process;
 *   NAME-field.png       a top view of the floor with the robot's path, by OSMesa, labelled by
 *                        FreeType, written with libpng.
 * A team's (docs/team.md): NAME-robotK.png + .gp for each robot, from NAME-robotK.csv as above, and
 * one NAME-field.png with every robot and the ball (NAME-ball.csv).
 * Every output is written to a hidden temporary name in the output folder and renamed at the
 * end, so a failure leaves no half-written file behind. */
#ifndef OMNISIM_CLI_PLOT_PLOT_H
#define OMNISIM_CLI_PLOT_PLOT_H

#include <stddef.h>

#include <omnisim/team.h>

#include "csv/csv_read.h"
#include "util/files.h"

/* Results of the functions below. */
#define PLOT_OK 0
#define PLOT_UNAVAILABLE 1 /* gnuplot or OSMesa is missing: tell the user, it is not an error */
#define PLOT_ERROR (-1)    /* could not draw or write the picture (err says why) */
#define PLOT_BAD_CSV (-2)  /* the CSV is unreadable or malformed (err says "FILE:LINE: ...") */

#define PLOT_MAX_WHEELS CSV_MAX_WHEELS
#define PLOT_PATH_MAX CLI_PATH_MAX

/* Picture sizes, px. */
#define PLOT_FIGURE_WIDTH 1600
#define PLOT_FIGURE_HEIGHT 1200
#define PLOT_FIELD_WIDTH 1600
#define PLOT_FIELD_HEIGHT 1200

/* Colours of the field view, 0xRRGGBB, so that tests and docs can name them. */
#define PLOT_FIELD_PATH_RGB 0xd62728u   /* the path of the robot's centre */
#define PLOT_FIELD_FLOOR_RGB 0xf2f2eeu  /* the floor */
#define PLOT_FIELD_CARPET_RGB 0xd9ead3u /* the floor inside a RoboCup field's boundary */
#define PLOT_FIELD_LINE_RGB 0xffffffu   /* RoboCup field lines */
#define PLOT_FIELD_PANEL_RGB 0xffffffu  /* the legend panel */

/* A team's field view: robot K's path in plot_team_colour(K - 1); the ball's path by its state. */
#define PLOT_BALL_RGB 0x111111u      /* rolling (solid), sliding (dashed), its markers */
#define PLOT_BALL_HELD_RGB 0x8c8c8cu /* held in a dribbler (solid) */
#define PLOT_FIELD_WALL_RGB 0x5a5a5au
#define PLOT_FIELD_NET_RGB 0x7a7a7au
#define PLOT_FIELD_POST_RGB 0x2b2b2bu

/* RoboCup mid-size field (docs/plots.md): 18 m x 12 m, centred at the origin. */
#define PLOT_MSL_LENGTH 18.0
#define PLOT_MSL_WIDTH 12.0

/* The robot as drawn in the field view: wheel i at polar angle angle_deg[i] and distance
 * distance[i] from the centre (robot frame, x forward, y left), radius radius[i]. */
typedef struct {
    int wheel_count;                     /* 3..PLOT_MAX_WHEELS */
    double angle_deg[PLOT_MAX_WHEELS];   /* deg, CCW from the robot's x axis */
    double distance[PLOT_MAX_WHEELS];    /* m */
    double radius[PLOT_MAX_WHEELS];      /* m */
} plot_geometry;

/* The default layout for n wheels (docs/model.md): angle 180/n - (i-1) 360/n deg (60, 300, 180 for
 * three), distance 0.20 m, radius 0.05 m. */
void plot_geometry_default(plot_geometry *geometry, int wheel_count);

/* How the field view maps the floor to pixels. Pixel (column, row) counts from the top-left
 * corner of the picture; pixel centres are at +0.5. */
typedef struct {
    int width, height;             /* picture, px */
    int map_left, map_top;         /* the map's viewport in the picture, px */
    int map_width, map_height;     /* px */
    double centre_x, centre_y;     /* m, the floor point at the centre of the viewport */
    double scale;                  /* px per m */
    double grid_step;              /* m between grid lines */
    int field_lines;               /* 1 when the RoboCup field is drawn */
    double snapshot_interval;      /* s between the drawn robot outlines */
} plot_field_view;

/* The framing that plot_field chooses for this CSV: the path's bounding box, grown by the
 * robot's size and a margin, fills the viewport; field lines when the path's bounding box lies
 * inside the 18 m x 12 m field centred at the origin. */
void plot_field_frame(const csv_table *table, const csv_layout *layout,
                      const plot_geometry *geometry, plot_field_view *view);

/* Floor point (x, y) in m to picture coordinates in px (column right, row down). */
void plot_field_to_pixel(const plot_field_view *view, double x, double y, double *column,
                         double *row);

/* A run's CSV, read once and checked, for both pictures. */
typedef struct {
    const char *path; /* as given: the figure's script reads the file by it */
    csv_table table;
    csv_layout layout;
} plot_csv;

/* Reads and checks the CSV at path (kept by pointer, not copied). Returns PLOT_OK, or
 * PLOT_BAD_CSV with "FILE:LINE: ..." in err and nothing to free. */
int plot_csv_load(plot_csv *csv, const char *path, char *err, size_t err_size);

/* text as a gnuplot single-quoted string, in which only ' needs escaping (as ''); -1 when
 * it does not fit. */
int gnuplot_quote(char *out, size_t out_size, const char *text);

/* The top of the field view's slip colour scale (m/s): the run's peak |slip|, rounded up to 1, 2
 * or 5 times a power of ten. */
double plot_slip_scale(const csv_table *table, const csv_layout *layout);

/* Releases what plot_csv_load allocated. */
void plot_csv_free(plot_csv *csv);

/* Writes out_dir/NAME.gp (reading the CSV by its path relative to out_dir) and runs gnuplot in
 * out_dir to draw out_dir/NAME.png. out_dir must exist. Returns PLOT_OK, PLOT_UNAVAILABLE
 * (no gnuplot on PATH, or one without the pngcairo terminal; nothing written) or PLOT_ERROR,
 * with a message in err for all but PLOT_OK. */
int plot_figure(const plot_csv *csv, const char *out_dir, const char *name, char *err,
                size_t err_size);

/* The figure in steps, so that gnuplot starts up while the run is still being computed:
 * plot_figure_start runs gnuplot in out_dir (which must exist), reading its commands from a
 * pipe; plot_figure_draw writes NAME.gp for the complete CSV at csv_path (time_by_number: its
 * header starts with a byte-order mark) and has gnuplot draw it, without waiting;
 * plot_figure_end waits, renames the picture and the script into place and frees the job.
 * Without plot_figure_draw (the run failed), gnuplot ends at the end of its input and nothing is
 * written. plot_figure_end returns as plot_figure does. */
typedef struct plot_figure_job plot_figure_job;
plot_figure_job *plot_figure_start(const char *out_dir, const char *name); /* NULL: no memory */
void plot_figure_draw(plot_figure_job *job, const char *csv_path, int wheel_count, int time_by_number);
int plot_figure_end(plot_figure_job *job, char *err, size_t err_size);

/* Renders out_dir/NAME-field.png off-screen. geometry may be NULL for the default layout of
 * the CSV's wheel count; otherwise its wheel count must match the CSV's. The same CSV gives
 * the same bytes. Returns PLOT_OK, PLOT_UNAVAILABLE (no OSMesa context could be created, or no
 * DejaVu Sans for the labels; nothing written) or PLOT_ERROR, with a message in err for all but
 * PLOT_OK. */
int plot_field(const plot_csv *csv, const char *out_dir, const char *name,
               const plot_geometry *geometry, char *err, size_t err_size);

/* plot_figure and plot_field for a CSV given by its path, read here: for a caller that draws
 * the two pictures in different processes. A bad CSV gives PLOT_BAD_CSV. */
int plot_figure_file(const char *csv_path, const char *out_dir, const char *name, char *err,
                     size_t err_size);
int plot_field_file(const char *csv_path, const char *out_dir, const char *name,
                    const plot_geometry *geometry, char *err, size_t err_size);

/* ---- teams ------------------------------------------------------------------------------- */

#define PLOT_TEAM_MAX_ROBOTS OMNI_TEAM_MAX_ROBOTS

/* Robot k's colour (0-based) in the team's field view, 0xRRGGBB: the colour-blind-safe palette of
 * Okabe and Ito without its yellow (faint on the floor) and black (the ball's), then two of Paul
 * Tol's muted colours (wine, olive). */
unsigned plot_team_colour(int k);

/* The ball's state column, as the team run writes it: the words in the order of enum
 * omni_ball_phase (resting, sliding, rolling, held). */
extern const char *const plot_ball_states[4];

/* A team's CSVs, read once and checked together: every robot's (as plot_csv_load reads one) and
 * the ball's (t,x,y,vx,vy,spin,state, the state read as its omni_ball_phase), all on one time grid. */
typedef struct {
    int robots;                              /* 1..PLOT_TEAM_MAX_ROBOTS */
    plot_csv robot[PLOT_TEAM_MAX_ROBOTS];
    int ball;                                /* 1: there is a ball CSV */
    const char *ball_path;
    csv_table ball_table;
    size_t ball_t, ball_x, ball_y, ball_state; /* its columns */
} plot_team_csv;

/* Reads robot_paths[0 .. robots - 1] and ball_path (NULL: none; every path kept by pointer).
 * Returns PLOT_OK, or PLOT_BAD_CSV with "FILE:LINE: ..." in err and nothing to free: a bad file,
 * a ball CSV without those columns or with another state word, or a file whose rows are not at
 * robot 1's times. */
int plot_team_load(plot_team_csv *team, int robots, const char *const *robot_paths, const char *ball_path,
                   char *err, size_t err_size);

void plot_team_free(plot_team_csv *team);

/* Renders out_dir/NAME-field.png of a team: every robot's path and outline (its circle and the
 * mouth at its front), the ball's path by state, the field's lines, walls and goals. tm gives the
 * outlines and the field; NULL: those of omni_team_default_params for the CSVs' number of robots,
 * the field then drawn only if every path lies within its walls. Returns as plot_field. */
int plot_team_field(const plot_team_csv *team, const omni_team_model *tm, const char *out_dir,
                    const char *name, char *err, size_t err_size);

/* The framing plot_team_field chooses (tm as there): the box of every robot's and the ball's
 * path, grown by the largest outline, as plot_field_frame frames one robot's; field_lines 1 when
 * the field is drawn. Returns PLOT_OK, or PLOT_ERROR (out of memory). */
int plot_team_frame(const plot_team_csv *team, const omni_team_model *tm, plot_field_view *view);

/* How one of a team's pictures went: result PLOT_OK, PLOT_UNAVAILABLE or PLOT_ERROR (err says why),
 * files the files it is ("NAME-robot1.png and NAME-robot1.gp"). */
typedef void plot_team_report(void *context, int result, const char *err, const char *files);

/* A team's pictures from its complete CSVs, into out_dir (which must exist): with figures each
 * robot's NAME-robotK.png and .gp (plot_figure of its CSV; the gnuplots run side by side), with
 * field the field view (plot_team_field, tm as there). report (may be NULL) is called once per
 * picture, the figures' first. Returns the worst result: PLOT_ERROR, else PLOT_UNAVAILABLE, else PLOT_OK.
 * `omnisim plot` and a team's `omnisim run` both draw by it. */
int plot_team(const plot_team_csv *team, const omni_team_model *tm, const char *out_dir, const char *name,
              int figures, int field, plot_team_report *report, void *context);

/* `omnisim plot NAME.csv [-o DIR]` (argv[0] is "plot"; options as util/options.h reads them):
 * reads the CSV once and draws both pictures again into DIR (default: the CSV's folder;
 * created if missing). A team's files (NAME-robotK.csv, NAME-ball.csv: all of them, or one, its
 * siblings then found by NAME) draw the team's pictures (plot_team). Prints a notice and carries on when a renderer is unavailable. Returns
 * the exit status (util/status.h): EXIT_DONE, EXIT_SIM_FAILED when a picture could not be
 * written, EXIT_BAD_INPUT for bad usage or a bad CSV. */
int cmd_plot(int argc, char **argv);

#endif

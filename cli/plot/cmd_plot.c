/* SPDX-License-Identifier: MIT */
/* `omnisim plot NAME.csv [-o DIR]`: draws the pictures of a run again from its CSV; and a team's,
 * from NAME-robot1.csv ... and NAME-ball.csv. */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "plot/plot.h"
#include "util/files.h"
#include "util/options.h"
#include "util/status.h"

static const char plot_usage[] =
    "usage: omnisim plot NAME.csv [-o DIR]\n"
    "       omnisim plot NAME-robot1.csv [NAME-robot2.csv ...] [NAME-ball.csv] [-o DIR]\n"
    "Draws DIR/NAME.png and DIR/NAME.gp (the paper's Fig. 5, by gnuplot) and DIR/NAME-field.png\n"
    "(the top view, by OSMesa) from the CSV of a run. From a team's CSVs, each robot's\n"
    "DIR/NAME-robotK.png and .gp and the team's DIR/NAME-field.png; one of them alone finds the\n"
    "others beside it by NAME.\n"
    "  -o, --output DIR        the output folder (default: the CSV's; created if missing)\n";

/* At most a team's files: its robots' and the ball's. */
#define PLOT_MAX_FILES (PLOT_TEAM_MAX_ROBOTS + 1)

enum { OPTION_OUT_DIR = 1 };

static const cli_option plot_options[] = {
    {"--output", "-o", OPTION_OUT_DIR, 1},
    {NULL, NULL, 0, 0},
};

/* The CSVs (*count of them) and the output folder (NULL: not given). Returns -1 to go on, or the
 * exit status. */
static int read_arguments(int argc, char **argv, const char **csv_path, size_t *count, const char **out_dir)
{
    option_reader reader;
    option_reader_init(&reader, argc, argv, "plot", plot_usage);
    const char *value;
    *count = 0;
    *out_dir = NULL;
    for (;;) {
        int option = option_next(&reader, plot_options, &value);
        if (option == OPTION_END)
            break;
        if (option == OPTION_HELP)
            return EXIT_DONE;
        if (option == OPTION_ERROR)
            return EXIT_BAD_INPUT;
        if (option == OPTION_OUT_DIR && value[0] == '\0')
            return option_usage_error(&reader, "plot: -o needs a folder");
        if (option == OPTION_OUT_DIR)
            *out_dir = value;
        else if (*count == PLOT_MAX_FILES)
            return option_usage_error(&reader, "plot: at most %d CSVs (a team's robots and its ball)",
                                      PLOT_MAX_FILES);
        else if (value[0] == '\0')
            return option_usage_error(&reader, "plot: an empty CSV name");
        else
            csv_path[(*count)++] = value;
    }
    if (*count == 0)
        return option_usage_error(&reader, "plot: which CSV?");
    return -1;
}

/* NAME is the CSV's base name without ".csv"; the CSV's folder is the default output folder.
 * Returns 0, or -1 when the name does not fit. */
static int name_and_folder(const char *csv_path, char *name, size_t name_size, char *csv_dir,
                           size_t dir_size)
{
    const char *base = path_base(csv_path);
    size_t base_length = strlen(base);
    if (base_length > 4 && strcmp(base + base_length - 4, ".csv") == 0)
        base_length -= 4;
    if (base_length == 0 || base_length >= name_size)
        return -1;
    memcpy(name, base, base_length);
    name[base_length] = '\0';
    if (base == csv_path)
        snprintf(csv_dir, dir_size, ".");
    else if (base == csv_path + 1)
        snprintf(csv_dir, dir_size, "/");
    else
        snprintf(csv_dir, dir_size, "%.*s", (int)(base - 1 - csv_path), csv_path);
    return 0;
}

/* How one picture went: EXIT_DONE drawn or renderer unavailable (a notice), EXIT_SIM_FAILED
 * not written, EXIT_BAD_INPUT a bad CSV. dir/files are the files drawn, for the message. */
static int report(int result, const char *err, const char *dir, const char *files)
{
    if (result == PLOT_OK) {
        printf("omnisim plot: wrote %s%s%s\n", dir, dir[strlen(dir) - 1] == '/' ? "" : "/", files);
        return EXIT_DONE;
    }
    if (result == PLOT_UNAVAILABLE) {
        fprintf(stderr, "omnisim plot: notice: %s\n", err);
        return EXIT_DONE;
    }
    fprintf(stderr, "omnisim plot: %s\n", err);
    return result == PLOT_BAD_CSV ? EXIT_BAD_INPUT : EXIT_SIM_FAILED;
}

/* Both pictures of one CSV into out_dir, gnuplot drawing the figure while this process renders
 * the field view; the worse status. */
static int draw_both(const plot_csv *csv, const char *out_dir, const char *name)
{
    char err[1024] = "", field_err[1024] = "", files[3 * 256];
    plot_figure_job *job = plot_figure_start(out_dir, name);
    plot_figure_draw(job, csv->path, csv->layout.wheel_count,
                     csv->table.starts_with_bom && csv->layout.t == 0);
    int field = plot_field(csv, out_dir, name, NULL, field_err, sizeof field_err);
    int figure = plot_figure_end(job, err, sizeof err);
    snprintf(files, sizeof files, "%s.png and %s.gp", name, name);
    int status = report(figure, err, out_dir, files);

    snprintf(files, sizeof files, "%s-field.png", name);
    int field_status = report(field, field_err, out_dir, files);
    return status > field_status ? status : field_status;
}

/* A team's file: PREFIX + NAME-robotK.csv (robot K, 1..PLOT_TEAM_MAX_ROBOTS) or NAME-ball.csv. */
typedef struct {
    const char *path;
    size_t prefix;  /* the folder's part of path, up to its base name */
    char name[256]; /* NAME */
    int robot;      /* K; 0: the ball's */
} team_file;

/* Whether path is a team's file name (1, *file filled) or not (0). */
static int team_file_of(const char *path, team_file *file)
{
    const char *base = path_base(path);
    size_t length = strlen(base);
    if (length < 4 || strcmp(base + length - 4, ".csv") != 0)
        return 0;
    length -= 4;
    const char *dash = NULL;
    for (const char *p = base; p < base + length; p++)
        if (*p == '-')
            dash = p;
    if (dash == NULL || dash == base || (size_t)(dash - base) >= sizeof file->name)
        return 0;
    const char *suffix = dash + 1;
    size_t suffix_length = length - (size_t)(suffix - base);
    if (suffix_length == 4 && strncmp(suffix, "ball", 4) == 0) {
        file->robot = 0;
    } else if (suffix_length == 6 && strncmp(suffix, "robot", 5) == 0 && suffix[5] >= '1' &&
               suffix[5] <= '0' + PLOT_TEAM_MAX_ROBOTS) {
        file->robot = suffix[5] - '0';
    } else {
        return 0;
    }
    file->path = path;
    file->prefix = (size_t)(base - path);
    memcpy(file->name, base, (size_t)(dash - base));
    file->name[dash - base] = '\0';
    return 1;
}

/* Whether NAME-robot1.csv is beside the file. */
static int robot1_beside(const team_file *file)
{
    char path[PLOT_PATH_MAX];
    snprintf(path, sizeof path, "%.*s%s-robot1.csv", (int)file->prefix, file->path, file->name);
    return access(path, F_OK) == 0;
}

/* The team's CSVs: robots[k] robot k + 1's, ball the ball's or "" for none. */
typedef struct {
    char robot[PLOT_TEAM_MAX_ROBOTS][PLOT_PATH_MAX];
    int robots;
    char ball[PLOT_PATH_MAX];
} team_paths;

/* The team of one of its files: robots 1, 2, ... as long as they are there, and the ball's if it is.
 * Returns 0, or -1 after saying which is missing. */
static int find_siblings(const team_file *given, team_paths *paths)
{
    paths->robots = 0;
    for (int k = 1; k <= PLOT_TEAM_MAX_ROBOTS; k++) {
        char *path = paths->robot[k - 1];
        snprintf(path, PLOT_PATH_MAX, "%.*s%s-robot%d.csv", (int)given->prefix, given->path, given->name, k);
        if (access(path, F_OK) != 0) {
            if (k <= given->robot || k == 1) {
                fprintf(stderr, "omnisim plot: %s: %s (robot %d of the team of %s)\n", path, strerror(errno), k,
                        given->path);
                return -1;
            }
            break;
        }
        paths->robots = k;
    }
    snprintf(paths->ball, sizeof paths->ball, "%.*s%s-ball.csv", (int)given->prefix, given->path, given->name);
    if (access(paths->ball, F_OK) != 0)
        paths->ball[0] = '\0';
    return 0;
}

/* The team of the files given: robots 1 to N without a gap, the ball's at most once. Returns 0, or
 * -1 after saying what is wrong. */
static int given_team(const team_file *files, size_t count, team_paths *paths)
{
    memset(paths->robot, 0, sizeof paths->robot);
    paths->robots = 0;
    paths->ball[0] = '\0';
    for (size_t i = 0; i < count; i++) {
        const team_file *file = &files[i];
        if (strcmp(file->name, files[0].name) != 0) {
            fprintf(stderr, "omnisim plot: %s and %s are not one team's: %s-... and %s-...\n", files[0].path,
                    file->path, files[0].name, file->name);
            return -1;
        }
        char *slot = file->robot > 0 ? paths->robot[file->robot - 1] : paths->ball;
        if (slot[0] != '\0') {
            fprintf(stderr, "omnisim plot: %s and %s: the team's %s given twice\n", slot, file->path,
                    file->robot > 0 ? "robot" : "ball");
            return -1;
        }
        snprintf(slot, PLOT_PATH_MAX, "%s", file->path);
        if (file->robot > paths->robots)
            paths->robots = file->robot;
    }
    for (int k = 0; k < paths->robots; k++)
        if (paths->robot[k][0] == '\0') {
            fprintf(stderr, "omnisim plot: %.*s%s-robot%d.csv: not given (robots 1 to %d of the team %s: give "
                    "all of them, or one to draw its siblings)\n", (int)files[0].prefix, files[0].path,
                    files[0].name, k + 1, paths->robots, files[0].name);
            return -1;
        }
    if (paths->robots == 0) {
        fprintf(stderr, "omnisim plot: %s: a ball without its robots: give NAME-robot1.csv too\n", paths->ball);
        return -1;
    }
    return 0;
}

typedef struct {
    const char *out_dir;
    int status;
} team_report;

static void report_team_picture(void *context, int result, const char *err, const char *files)
{
    team_report *r = context;
    int status = report(result, err, r->out_dir, files);
    if (status > r->status)
        r->status = status;
}

/* `omnisim plot` of a team's files. */
static int plot_team_files(const char *const *csv_path, size_t count, const char *out_dir)
{
    team_file files[PLOT_MAX_FILES];
    for (size_t i = 0; i < count; i++)
        if (!team_file_of(csv_path[i], &files[i])) {
            fprintf(stderr, "omnisim plot: %s: not a team's CSV (NAME-robotK.csv or NAME-ball.csv); other CSVs "
                    "one at a time\n", csv_path[i]);
            return EXIT_BAD_INPUT;
        }
    team_paths paths;
    if ((count == 1 ? find_siblings(&files[0], &paths) : given_team(files, count, &paths)) != 0)
        return EXIT_BAD_INPUT;
    char name[256], csv_dir[PLOT_PATH_MAX];
    if (name_and_folder(csv_path[0], name, sizeof name, csv_dir, sizeof csv_dir) != 0) {
        fprintf(stderr, "omnisim plot: %s: not a CSV file name\n", csv_path[0]);
        return EXIT_BAD_INPUT;
    }
    if (out_dir == NULL)
        out_dir = csv_dir;

    const char *robot_paths[PLOT_TEAM_MAX_ROBOTS];
    for (int k = 0; k < paths.robots; k++)
        robot_paths[k] = paths.robot[k];
    char err[PLOT_PATH_MAX + 1024] = "";
    plot_team_csv *team = malloc(sizeof *team);
    if (team == NULL) {
        fprintf(stderr, "omnisim plot: out of memory\n");
        return EXIT_SIM_FAILED;
    }
    if (plot_team_load(team, paths.robots, robot_paths, paths.ball[0] != '\0' ? paths.ball : NULL, err,
                       sizeof err) != PLOT_OK) {
        fprintf(stderr, "omnisim plot: %s\n", err);
        free(team);
        return EXIT_BAD_INPUT;
    }
    team_report r = {out_dir, EXIT_DONE};
    if (make_dirs(out_dir) != 0) {
        fprintf(stderr, "omnisim plot: %s: %s\n", out_dir, strerror(errno));
        r.status = EXIT_SIM_FAILED;
    } else {
        plot_team(team, NULL, out_dir, files[0].name, 1, 1, report_team_picture, &r);
    }
    plot_team_free(team);
    free(team);
    return r.status;
}

int cmd_plot(int argc, char **argv)
{
    const char *csv_paths[PLOT_MAX_FILES], *out_dir;
    size_t count;
    int status = read_arguments(argc, argv, csv_paths, &count, &out_dir);
    if (status >= 0)
        return status;
    /* One file: a team's when it is named NAME-robotK.csv, or NAME-ball.csv with NAME-robot1.csv
     * beside it; else (a single run's CSV may be called NAME-ball.csv) one robot's. */
    team_file file;
    int team = count > 1 || team_file_of(csv_paths[0], &file);
    int lone_ball = team && count == 1 && file.robot == 0 && !robot1_beside(&file);
    if (team && !lone_ball)
        return plot_team_files(csv_paths, count, out_dir);
    const char *csv_path = csv_paths[0];
    char name[256], csv_dir[PLOT_PATH_MAX];
    if (name_and_folder(csv_path, name, sizeof name, csv_dir, sizeof csv_dir) != 0) {
        fprintf(stderr, "omnisim plot: %s: not a CSV file name\n", csv_path);
        return EXIT_BAD_INPUT;
    }
    if (out_dir == NULL)
        out_dir = csv_dir;

    /* A bad CSV is bad input, found before any folder is made. */
    char err[1024] = "";
    plot_csv csv;
    if (plot_csv_load(&csv, csv_path, err, sizeof err) != PLOT_OK) {
        fprintf(stderr, "omnisim plot: %s\n", err);
        if (lone_ball)
            fprintf(stderr, "omnisim plot: (a team's ball CSV is drawn with its robots: %.*s%s-robot1.csv, ... "
                    "beside it)\n", (int)file.prefix, file.path, file.name);
        return EXIT_BAD_INPUT;
    }
    if (make_dirs(out_dir) != 0) {
        fprintf(stderr, "omnisim plot: %s: %s\n", out_dir, strerror(errno));
        status = EXIT_SIM_FAILED;
    } else {
        status = draw_both(&csv, out_dir, name);
    }
    plot_csv_free(&csv);
    return status;
}

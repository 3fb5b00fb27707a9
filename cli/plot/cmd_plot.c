/* SPDX-License-Identifier: MIT */
/* `omnisim plot NAME.csv [-o DIR]`: draws the pictures of a run again from its CSV. */
#include <errno.h>
#include <stdio.h>
#include <string.h>

#include "plot/plot.h"
#include "util/files.h"
#include "util/options.h"
#include "util/status.h"

static const char plot_usage[] =
    "usage: omnisim plot NAME.csv [-o DIR]\n"
    "Draws DIR/NAME.png and DIR/NAME.gp (the paper's Fig. 5, by gnuplot) and DIR/NAME-field.png\n"
    "(the top view, by OSMesa) from the CSV of a run.\n"
    "  -o, --output DIR        the output folder (default: the CSV's; created if missing)\n";

enum { OPTION_OUT_DIR = 1 };

static const cli_option plot_options[] = {
    {"--output", "-o", OPTION_OUT_DIR, 1},
    {NULL, NULL, 0, 0},
};

/* The CSV and the output folder (NULL: not given). Returns -1 to go on, or the exit status. */
static int read_arguments(int argc, char **argv, const char **csv_path, const char **out_dir)
{
    option_reader reader;
    option_reader_init(&reader, argc, argv, "plot", plot_usage);
    const char *value;
    *csv_path = NULL;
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
        else if (*csv_path != NULL)
            return option_usage_error(&reader, "plot: one CSV at a time ('%s' and '%s')", *csv_path,
                                      value);
        else
            *csv_path = value;
    }
    if (*csv_path == NULL || (*csv_path)[0] == '\0')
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

int cmd_plot(int argc, char **argv)
{
    const char *csv_path, *out_dir;
    int status = read_arguments(argc, argv, &csv_path, &out_dir);
    if (status >= 0)
        return status;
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

/* `omnisim plot NAME.csv [-o DIR]`: draws the pictures of a run again from its CSV. */
#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>

#include "plot/plot.h"

static const char plot_usage[] =
    "usage: omnisim plot NAME.csv [-o DIR]\n"
    "Draws DIR/NAME.png and DIR/NAME.gp (the paper's Fig. 5, by gnuplot) and DIR/NAME-field.png\n"
    "(the top view, by OSMesa) from the CSV of a run. DIR defaults to the CSV's folder.\n";

/* How one picture went: 0 drawn or renderer unavailable (a notice), 1 failed, 2 bad CSV.
 * dir/files are the files drawn, for the message. */
static int report(int result, const char *err, const char *dir, const char *files)
{
    if (result == PLOT_OK) {
        printf("omnisim plot: wrote %s%s%s\n", dir, dir[strlen(dir) - 1] == '/' ? "" : "/", files);
        return 0;
    }
    if (result == PLOT_UNAVAILABLE) {
        fprintf(stderr, "omnisim plot: notice: %s\n", err);
        return 0;
    }
    fprintf(stderr, "omnisim plot: %s\n", err);
    return result == PLOT_BAD_CSV ? 2 : 1;
}

int cmd_plot(int argc, char **argv)
{
    const char *csv_path = NULL, *out_dir = NULL;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "-h") == 0 || strcmp(argv[i], "--help") == 0) {
            fputs(plot_usage, stdout);
            return 0;
        }
        if (strcmp(argv[i], "-o") == 0) {
            if (i + 1 >= argc || argv[i + 1][0] == '\0') {
                fprintf(stderr, "omnisim plot: -o needs a folder\n%s", plot_usage);
                return 2;
            }
            out_dir = argv[++i];
        } else if (argv[i][0] == '-' && argv[i][1] != '\0') {
            fprintf(stderr, "omnisim plot: unknown option '%s'\n%s", argv[i], plot_usage);
            return 2;
        } else if (csv_path == NULL) {
            csv_path = argv[i];
        } else {
            fprintf(stderr, "omnisim plot: one CSV at a time ('%s' and '%s')\n%s", csv_path,
                    argv[i], plot_usage);
            return 2;
        }
    }
    if (csv_path == NULL || csv_path[0] == '\0') {
        fprintf(stderr, "omnisim plot: which CSV?\n%s", plot_usage);
        return 2;
    }

    /* NAME is the CSV's base name without ".csv"; DIR defaults to its folder. */
    const char *slash = strrchr(csv_path, '/');
    const char *base = slash == NULL ? csv_path : slash + 1;
    size_t base_length = strlen(base);
    if (base_length > 4 && strcmp(base + base_length - 4, ".csv") == 0)
        base_length -= 4;
    char name[256], csv_dir[PLOT_PATH_MAX];
    if (base_length == 0 || base_length >= sizeof name) {
        fprintf(stderr, "omnisim plot: %s: not a CSV file name\n", csv_path);
        return 2;
    }
    memcpy(name, base, base_length);
    name[base_length] = '\0';
    if (out_dir == NULL) {
        if (slash == NULL)
            snprintf(csv_dir, sizeof csv_dir, ".");
        else if (slash == csv_path)
            snprintf(csv_dir, sizeof csv_dir, "/");
        else
            snprintf(csv_dir, sizeof csv_dir, "%.*s", (int)(slash - csv_path), csv_path);
        out_dir = csv_dir;
    }

    /* A bad CSV is bad input (2), found before any folder is made. */
    char err[1024] = "";
    plot_csv csv;
    if (plot_csv_load(&csv, csv_path, err, sizeof err) != PLOT_OK) {
        fprintf(stderr, "omnisim plot: %s\n", err);
        return 2;
    }
    if (make_dirs(out_dir) != 0) {
        fprintf(stderr, "omnisim plot: %s: %s\n", out_dir, strerror(errno));
        plot_csv_free(&csv);
        return 1;
    }

    /* The CSV, read once, for both pictures. */
    char files[3 * sizeof name];
    int figure = plot_figure(&csv, out_dir, name, err, sizeof err);
    snprintf(files, sizeof files, "%s.png and %s.gp", name, name);
    int status = report(figure, err, out_dir, files);

    err[0] = '\0';
    int field = plot_field(&csv, out_dir, name, NULL, err, sizeof err);
    snprintf(files, sizeof files, "%s-field.png", name);
    int field_status = report(field, err, out_dir, files);
    plot_csv_free(&csv);
    return status > field_status ? status : field_status;
}

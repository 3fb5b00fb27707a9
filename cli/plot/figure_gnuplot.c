/* SPDX-License-Identifier: MIT */
/* NAME.gp and NAME.png: the paper's Fig. 5 as four panels, drawn by gnuplot in a child process.
 * The script reads the CSV itself, by its header names, so that it can be rerun and restyled. */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <unistd.h>

#include "plot/plot.h"
#include "util/child.h"
#include "util/message.h"

/* Wheel colours (the same wheel has the same colour in every panel), then vx, vy, omega. */
static const char *const figure_colours[PLOT_MAX_WHEELS + 3] = {
    "#1f77b4", "#d62728", "#2ca02c", "#8c564b", "#e377c2", "#17becf",
    "#222222", "#ff7f0e", "#9467bd",
};

int gnuplot_quote(char *out, size_t out_size, const char *text)
{
    size_t used = 0;
    if (out_size < 3)
        return -1;
    out[used++] = '\'';
    for (; *text != '\0'; text++) {
        if (used + 4 > out_size)
            return -1;
        if (*text == '\'')
            out[used++] = '\'';
        out[used++] = *text;
    }
    out[used++] = '\'';
    out[used] = '\0';
    return 0;
}

static void write_quoted(FILE *file, const char *text)
{
    char quoted[2 * PLOT_PATH_MAX + 3];
    if (gnuplot_quote(quoted, sizeof quoted, text) == 0)
        fputs(quoted, file);
}

/* The comments, the file names, the terminal and the line types. */
static void write_preamble(FILE *file, const char *name, const char *data_path, int wheel_count)
{
    fprintf(file,
            "# omnisim: the paper's Fig. 5 as four panels over time, drawn from the CSV of a run.\n"
            "# Draw it again in this folder with:   gnuplot %s.gp\n"
            "# Another CSV or picture:              gnuplot -e \"datafile='other.csv'; "
            "outfile='other.png'\" %s.gp\n"
            "# Restyle freely: size and font (set terminal), colours (set linetype), ranges, titles.\n"
            "# Columns are read by their header names (t, slip1, force1, vx, w1, w1_set, ...).\n\n",
            name, name);
    fputs("if (!exists(\"datafile\")) datafile = ", file);
    write_quoted(file, data_path);
    fputs("\nif (!exists(\"outfile\")) outfile = ", file);
    char png_name[PLOT_PATH_MAX];
    snprintf(png_name, sizeof png_name, "%s.png", name);
    write_quoted(file, png_name);
    fprintf(file, "\nwheels = %d\n\n", wheel_count);

    fprintf(file,
            "set encoding utf8\n"
            "set terminal pngcairo size %d,%d enhanced font 'DejaVu Sans,14' linewidth 1.5\n"
            "set output outfile\n"
            "set datafile separator comma\n\n",
            PLOT_FIGURE_WIDTH, PLOT_FIGURE_HEIGHT);

    fputs("# Line types 1..6: wheels 1..6; 7, 8, 9: vx, vy, omega.\n", file);
    for (int i = 0; i < PLOT_MAX_WHEELS + 3; i++)
        fprintf(file, "set linetype %d lc rgb '%s' lw 2\n", i + 1, figure_colours[i]);
}

/* text, with the time column named 't' or, where the CSV's header starts with
 * a byte-order mark (gnuplot would read the first name as "\xef\xbb\xbft"),
 * numbered 1. */
static void put_timed(FILE *file, const char *text, int time_by_number)
{
    for (const char *p = text; *p != '\0';) {
        const char *at = time_by_number ? strstr(p, "('t')") : NULL;
        if (at == NULL) {
            fputs(p, file);
            return;
        }
        fwrite(p, 1, (size_t)(at - p), file);
        fputs("(1)", file);
        p = at + 5;
    }
}

/* The table the panels are drawn from: reading the CSV for each of the 15 curves (three wheels)
 * was most of gnuplot's time, and once per panel still a sixth. */
static void write_table(FILE *file, int time_by_number)
{
    put_timed(file,
              "\n# The columns the figure draws, read from the CSV once into the table $run (gnuplot\n"
              "# reads a file again for every curve) as the CSV's text, so that no digit is lost:\n"
              "# t, slip1 .. slipN, force1 .. forceN, vx, vy, omega, w1, w1_set, .. wN, wN_set.\n"
              "# Each string column of the table holds several of them.\n"
              "slips = forces = speeds = ''\n"
              "do for [i=1:wheels] {\n"
              "    slips = slips . sprintf(\".' '.strcol('slip%d')\", i)\n"
              "    forces = forces . sprintf(\".' '.strcol('force%d')\", i)\n"
              "    speeds = speeds . sprintf(\".' '.strcol('w%d').' '.strcol('w%d_set')\", i, i)\n"
              "}\n"
              "set table $run\n"
              "plot datafile using (strcol('t')):(''@slips):(''@forces):"
              "(strcol('vx').' '.strcol('vy').' '.strcol('omega')):(''@speeds) with table\n"
              "unset table\n"
              "# Their column numbers in $run. It is read with gnuplot's own separator, faster than\n"
              "# commas: plot datafile itself after 'set datafile separator comma'.\n"
              "slip(i) = 1 + i\n"
              "force(i) = 1 + wheels + i\n"
              "vx = 2 + 2 * wheels\n"
              "vy = vx + 1\n"
              "omega = vx + 2\n"
              "w(i) = 3 + 2 * wheels + 2 * i\n"
              "w_set(i) = w(i) + 1\n"
              "set datafile separator whitespace\n",
              time_by_number);
}

/* The four panels on one time axis, from the table. */
static void write_panels(FILE *file, const char *name)
{
    fputs("\n# Four panels on one time axis: equal plot areas, time labels on the last only.\n"
          "set grid\n"
          "set xzeroaxis lt -1 lw 0.5\n"
          "set autoscale xfix\n"
          "set key at screen 0.845, graph 1 left top Left reverse samplen 3 spacing 1.1\n"
          "set multiplot layout 4,1 margins 0.08,0.83,0.06,0.93 spacing 0,0.06 title ",
          file);
    char title[PLOT_PATH_MAX + 64];
    snprintf(title, sizeof title, "%s: slip, traction, body velocity and wheel speeds", name);
    write_quoted(file, title);
    fputs(" noenhanced font ',18'\n\n", file);

    fputs("set title '(a) slip velocity of each wheel'\n"
          "set ylabel 'slip s_i [m/s]'\n"
          "set format x ''\n"
          "plot for [i=1:wheels] $run using 1:slip(i) \\\n"
          "     with lines lt i title sprintf('wheel %d', i)\n\n"
          "set title '(b) traction force of each wheel'\n"
          "set ylabel 'force F_i [N]'\n"
          "plot for [i=1:wheels] $run using 1:force(i) \\\n"
          "     with lines lt i title sprintf('wheel %d', i)\n\n"
          "set title '(c) body velocity in the local frame'\n"
          "set ylabel 'v_x, v_y [m/s];  ω [rad/s]'\n"
          "plot $run using 1:vx with lines lt 7 title 'v_x [m/s]', \\\n"
          "     $run using 1:vy with lines lt 8 title 'v_y [m/s]', \\\n"
          "     $run using 1:omega with lines lt 9 title 'ω [rad/s]'\n\n"
          "set title '(d) wheel speeds (solid) and their set-points (dashed)'\n"
          "set ylabel 'wheel speed w_i [rad/s]'\n"
          "set format x '%g'\n"
          "set xlabel 'time t [s]'\n"
          "plot for [i=1:wheels] $run using 1:w(i) \\\n"
          "     with lines lt i title sprintf('wheel %d', i), \\\n"
          "     for [i=1:wheels] $run using 1:w_set(i) \\\n"
          "     with lines lt i dt 2 title sprintf('wheel %d set-point', i)\n\n"
          "unset multiplot\n"
          "set output\n",
          file);
}

static void write_script(FILE *file, const char *name, const char *data_path, int wheel_count,
                         int time_by_number)
{
    write_preamble(file, name, data_path, wheel_count);
    write_table(file, time_by_number);
    write_panels(file, name);
}

/* The files of one figure: final names and the temporary ones they are written under. */
typedef struct {
    char gnuplot[PLOT_PATH_MAX];   /* the program, an absolute path */
    char data_path[PLOT_PATH_MAX]; /* the CSV, relative to the output folder */
    char script_path[PLOT_PATH_MAX], png_path[PLOT_PATH_MAX];
    char script_temp[PLOT_PATH_MAX], png_temp[PLOT_PATH_MAX];
} figure_files;

struct plot_figure_job {
    figure_files files;
    char out_dir[PLOT_PATH_MAX], name[256]; /* NAME: a file's base name */
    child_process child;
    int started; /* gnuplot is running */
    int drawn;   /* and told to draw the script, whose temporary files exist */
    int result;  /* PLOT_OK so far, or the first step's failure, message saying why */
    char message[PLOT_PATH_MAX + 512];
};

/* The final paths. Returns PLOT_OK or PLOT_ERROR. */
static int figure_paths(figure_files *files, const char *csv_path, const char *out_dir,
                        const char *name, char *err, size_t err_size)
{
    char file_name[PLOT_PATH_MAX];
    if (path_relative(out_dir, csv_path, files->data_path, sizeof files->data_path) != 0) {
        set_error(err, err_size, "%s: cannot locate it from %s: %s", csv_path, out_dir,
                  strerror(errno));
        return PLOT_ERROR;
    }
    snprintf(file_name, sizeof file_name, "%s.gp", name);
    int joined = path_join(files->script_path, sizeof files->script_path, out_dir, file_name);
    snprintf(file_name, sizeof file_name, "%s.png", name);
    joined |= path_join(files->png_path, sizeof files->png_path, out_dir, file_name);
    if (joined != 0) {
        set_error(err, err_size, "%s: output path too long", out_dir);
        return PLOT_ERROR;
    }
    return PLOT_OK;
}

/* Reserves both temporary names and writes the script under its own. Returns PLOT_OK, or
 * PLOT_ERROR with nothing left behind. */
static int figure_script(figure_files *files, const char *name, int wheel_count, int time_by_number,
                         char *err, size_t err_size)
{
    int script_fd = temp_create(files->script_path, files->script_temp, sizeof files->script_temp);
    if (script_fd < 0) {
        set_error(err, err_size, "%s: %s", files->script_path, strerror(errno));
        return PLOT_ERROR;
    }
    int png_fd = temp_create(files->png_path, files->png_temp, sizeof files->png_temp);
    if (png_fd < 0) {
        set_error(err, err_size, "%s: %s", files->png_path, strerror(errno));
        close(script_fd);
        temp_remove(files->script_temp);
        return PLOT_ERROR;
    }
    close(png_fd); /* gnuplot writes it; the name is reserved */

    FILE *script = fdopen(script_fd, "w");
    if (script == NULL) {
        close(script_fd);
        set_error(err, err_size, "%s: %s", files->script_path, strerror(errno));
    } else {
        write_script(script, name, files->data_path, wheel_count, time_by_number);
        int failed = fflush(script) != 0 || ferror(script);
        int saved = errno;
        if (fclose(script) != 0 && !failed) {
            failed = 1;
            saved = errno;
        }
        if (!failed)
            return PLOT_OK;
        set_error(err, err_size, "%s: write error: %s", files->script_path, strerror(saved));
    }
    temp_remove(files->script_temp);
    temp_remove(files->png_temp);
    return PLOT_ERROR;
}

/* What gnuplot's exit status and messages say about the temporary picture. Returns PLOT_OK,
 * PLOT_UNAVAILABLE (no pngcairo terminal) or PLOT_ERROR. */
static int figure_drawn(const figure_files *files, const char *name, int status, const char *messages,
                        char *err, size_t err_size)
{
    if (status == 0)
        return PLOT_OK;
    char line[512];
    last_line(messages, line, sizeof line);
    if (strstr(messages, "unknown or ambiguous terminal") != NULL) {
        set_error(err, err_size, "%s has no pngcairo terminal: %s.png and %s.gp not drawn",
                  files->gnuplot, name, name);
        return PLOT_UNAVAILABLE;
    }
    if (status < 0)
        set_error(err, err_size, "%s: could not run %s", files->png_path, files->gnuplot);
    else
        set_error(err, err_size, "%s: gnuplot failed (exit status %d): %s", files->png_path,
                  status, line[0] != '\0' ? line : "no message");
    return PLOT_ERROR;
}

/* Renames the picture, then the script, into place. Returns PLOT_OK or PLOT_ERROR. */
static int figure_commit(const figure_files *files, char *err, size_t err_size)
{
    struct stat info;
    if (stat(files->png_temp, &info) != 0 || info.st_size == 0) {
        set_error(err, err_size, "%s: gnuplot wrote no picture", files->png_path);
        return PLOT_ERROR;
    }
    if (!png_file_complete(files->png_temp)) { /* e.g. a full disk, which gnuplot does not report */
        set_error(err, err_size, "%s: gnuplot wrote an incomplete picture (%lld bytes, no PNG end): "
                  "is the disk full?", files->png_path, (long long)info.st_size);
        return PLOT_ERROR;
    }
    if (rename(files->png_temp, files->png_path) != 0) {
        set_error(err, err_size, "%s: %s", files->png_path, strerror(errno));
        return PLOT_ERROR;
    }
    temp_forget(files->png_temp);
    if (rename(files->script_temp, files->script_path) != 0) {
        set_error(err, err_size, "%s: %s", files->script_path, strerror(errno));
        unlink(files->png_path);
        return PLOT_ERROR;
    }
    temp_forget(files->script_temp);
    return PLOT_OK;
}

plot_figure_job *plot_figure_start(const char *out_dir, const char *name)
{
    plot_figure_job *job = calloc(1, sizeof *job);
    if (job == NULL)
        return NULL;
    if (strlen(out_dir) >= sizeof job->out_dir || strlen(name) >= sizeof job->name) {
        job->result = PLOT_ERROR;
        set_error(job->message, sizeof job->message, "%s: output path too long", out_dir);
        return job;
    }
    memcpy(job->out_dir, out_dir, strlen(out_dir) + 1);
    memcpy(job->name, name, strlen(name) + 1);
    if (child_find_program("gnuplot", job->files.gnuplot, sizeof job->files.gnuplot) != 0) {
        job->result = PLOT_UNAVAILABLE; /* said by plot_figure_draw, which knows the CSV */
        return job;
    }
    /* Its commands come later, on its standard input: no arguments. */
    char arg0[] = "gnuplot";
    char *argv[] = {arg0, NULL};
    job->started = child_start(&job->child, job->files.gnuplot, argv, out_dir) == 0;
    if (!job->started) {
        job->result = PLOT_ERROR;
        set_error(job->message, sizeof job->message, "%s.png: could not run %s", name,
                  job->files.gnuplot);
    }
    return job;
}

void plot_figure_draw(plot_figure_job *job, const char *csv_path, int wheel_count, int time_by_number)
{
    if (job == NULL)
        return;
    if (job->result == PLOT_UNAVAILABLE)
        set_error(job->message, sizeof job->message, "gnuplot not found on PATH: %s.png and %s.gp not "
                  "drawn (install gnuplot, then run 'omnisim plot %s')", job->name, job->name, csv_path);
    if (job->result != PLOT_OK)
        return;
    figure_files *files = &job->files;
    job->result = figure_paths(files, csv_path, job->out_dir, job->name, job->message,
                               sizeof job->message);
    if (job->result == PLOT_OK)
        job->result = figure_script(files, job->name, wheel_count, time_by_number, job->message,
                                    sizeof job->message);
    if (job->result != PLOT_OK)
        return;
    job->drawn = 1;
    /* The picture's name as -e outfile='...' would set it, then the script. A gnuplot that has
     * gone does not read them: its exit status and messages say why, in plot_figure_end. */
    char quoted[2 * PLOT_PATH_MAX + 3], commands[4 * PLOT_PATH_MAX + 32];
    gnuplot_quote(quoted, sizeof quoted, path_base(files->png_temp));
    int length = snprintf(commands, sizeof commands, "outfile=%s\nload ", quoted);
    gnuplot_quote(quoted, sizeof quoted, path_base(files->script_temp));
    snprintf(commands + length, sizeof commands - (size_t)length, "%s\n", quoted);
    child_send(&job->child, commands);
}

int plot_figure_end(plot_figure_job *job, char *err, size_t err_size)
{
    if (job == NULL) {
        set_error(err, err_size, "out of memory for the figure");
        return PLOT_ERROR;
    }
    int result = job->result;
    if (job->started) {
        char messages[2048];
        int status = child_finish(&job->child, messages, sizeof messages); /* undrawn: it ends at EOF */
        if (job->drawn) {
            result = figure_drawn(&job->files, job->name, status, messages, job->message,
                                  sizeof job->message);
            if (result == PLOT_OK)
                result = figure_commit(&job->files, job->message, sizeof job->message);
            if (result != PLOT_OK) {
                temp_remove(job->files.script_temp);
                temp_remove(job->files.png_temp);
            }
        }
    }
    if (result != PLOT_OK)
        set_error(err, err_size, "%s", job->message);
    free(job);
    return result;
}

int plot_figure(const plot_csv *csv, const char *out_dir, const char *name, char *err,
                size_t err_size)
{
    plot_figure_job *job = plot_figure_start(out_dir, name);
    plot_figure_draw(job, csv->path, csv->layout.wheel_count,
                     csv->table.starts_with_bom && csv->layout.t == 0);
    return plot_figure_end(job, err, err_size);
}

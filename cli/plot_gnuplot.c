/* NAME.gp and NAME.png: the paper's Fig. 5 as four panels, drawn by gnuplot in a child process. */
#define _XOPEN_SOURCE 700 /* realpath */

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include "plot.h"
#include "plot_io.h"

/* Without PATH, look where execvp would. */
#define PLOT_DEFAULT_PATH "/usr/local/bin:/usr/bin:/bin"

/* Wheel colours (the same wheel has the same colour in every panel), then vx, vy, omega. */
static const char *const figure_colours[PLOT_MAX_WHEELS + 3] = {
    "#1f77b4", "#d62728", "#2ca02c", "#8c564b", "#e377c2", "#17becf",
    "#222222", "#ff7f0e", "#9467bd",
};

/* text as a gnuplot single-quoted string, in which only ' needs escaping (as ''); -1 when
 * it does not fit. */
static int quote(char *out, size_t out_size, const char *text)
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
    if (quote(quoted, sizeof quoted, text) == 0)
        fputs(quoted, file);
}

static void write_script(FILE *file, const char *name, const char *data_path, int wheel_count)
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
          "plot for [i=1:wheels] datafile using 't':(column(sprintf('slip%d', i))) \\\n"
          "     with lines lt i title sprintf('wheel %d', i)\n\n"
          "set title '(b) traction force of each wheel'\n"
          "set ylabel 'force F_i [N]'\n"
          "plot for [i=1:wheels] datafile using 't':(column(sprintf('force%d', i))) \\\n"
          "     with lines lt i title sprintf('wheel %d', i)\n\n"
          "set title '(c) body velocity in the local frame'\n"
          "set ylabel 'v_x, v_y [m/s];  ω [rad/s]'\n"
          "plot datafile using 't':'vx' with lines lt 7 title 'v_x [m/s]', \\\n"
          "     datafile using 't':'vy' with lines lt 8 title 'v_y [m/s]', \\\n"
          "     datafile using 't':'omega' with lines lt 9 title 'ω [rad/s]'\n\n"
          "set title '(d) wheel speeds (solid) and their set-points (dashed)'\n"
          "set ylabel 'wheel speed w_i [rad/s]'\n"
          "set format x '%g'\n"
          "set xlabel 'time t [s]'\n"
          "plot for [i=1:wheels] datafile using 't':(column(sprintf('w%d', i))) \\\n"
          "     with lines lt i title sprintf('wheel %d', i), \\\n"
          "     for [i=1:wheels] datafile using 't':(column(sprintf('w%d_set', i))) \\\n"
          "     with lines lt i dt 2 title sprintf('wheel %d set-point', i)\n\n"
          "unset multiplot\n"
          "set output\n",
          file);
}

/* The first executable called "gnuplot" in PATH, as an absolute path (the child changes folder). */
static int find_gnuplot(char *found, size_t found_size)
{
    const char *path = getenv("PATH");
    if (path == NULL)
        path = PLOT_DEFAULT_PATH;
    while (*path != '\0') {
        const char *end = strchr(path, ':');
        size_t length = end == NULL ? strlen(path) : (size_t)(end - path);
        char candidate[PLOT_PATH_MAX];
        /* An empty entry means the current folder, as for execvp. */
        int written = snprintf(candidate, sizeof candidate, "%.*s%sgnuplot", (int)length, path,
                               length == 0 ? "./" : "/");
        struct stat info;
        char resolved[PATH_MAX];
        if (written > 0 && (size_t)written < sizeof candidate && stat(candidate, &info) == 0 &&
            S_ISREG(info.st_mode) && access(candidate, X_OK) == 0 &&
            realpath(candidate, resolved) != NULL && strlen(resolved) < found_size) {
            memcpy(found, resolved, strlen(resolved) + 1);
            return 0;
        }
        if (end == NULL)
            break;
        path = end + 1;
    }
    return -1;
}

/* The last non-empty line of text, for a one-line message. */
static void last_line(const char *text, char *line, size_t line_size)
{
    const char *end = text + strlen(text);
    while (end > text && (end[-1] == '\n' || end[-1] == '\r' || end[-1] == ' '))
        end--;
    const char *start = end;
    while (start > text && start[-1] != '\n')
        start--;
    snprintf(line, line_size, "%.*s", (int)(end - start), start);
}

/* Runs gnuplot with cwd = dir, arguments as given; its stderr lands in messages. Returns the
 * exit status (0..255), or -1 when it could not be started or died from a signal. */
static int run_child(const char *program, char *const argv[], const char *dir, char *messages,
                     size_t messages_size)
{
    int pipe_fds[2];
    if (pipe(pipe_fds) != 0)
        return -1;
    pid_t child = fork();
    if (child < 0) {
        close(pipe_fds[0]);
        close(pipe_fds[1]);
        return -1;
    }
    if (child == 0) {
        /* Only async-signal-safe calls between fork and exec. */
        static const char exec_failed[] = "cannot start gnuplot\n";
        int null_fd = open("/dev/null", O_RDWR);
        if (null_fd >= 0) {
            dup2(null_fd, STDIN_FILENO);
            dup2(null_fd, STDOUT_FILENO);
        }
        dup2(pipe_fds[1], STDERR_FILENO);
        close(pipe_fds[0]);
        if (chdir(dir) == 0)
            execv(program, argv);
        if (write(STDERR_FILENO, exec_failed, sizeof exec_failed - 1) < 0)
            _exit(127);
        _exit(127);
    }
    close(pipe_fds[1]);
    /* Keep the end of what it says: the error comes last. */
    size_t capacity = messages_size - 1, used = 0;
    for (;;) {
        if (used == capacity) {
            size_t keep = capacity / 2;
            memmove(messages, messages + (used - keep), keep);
            used = keep;
        }
        ssize_t got = read(pipe_fds[0], messages + used, capacity - used);
        if (got < 0 && errno == EINTR)
            continue;
        if (got <= 0)
            break;
        used += (size_t)got;
    }
    messages[used] = '\0';
    close(pipe_fds[0]);
    int status = 0;
    while (waitpid(child, &status, 0) < 0)
        if (errno != EINTR)
            return -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

static char *base_name(char *path)
{
    char *slash = strrchr(path, '/');
    return slash == NULL ? path : slash + 1;
}

int plot_figure(const char *csv_path, const char *out_dir, const char *name, char *err,
                size_t err_size)
{
    csv_table table;
    csv_layout layout;
    int result = plot_load_csv(csv_path, &table, &layout, err, err_size);
    if (result != 0)
        return result;
    int wheel_count = layout.wheel_count;
    csv_free(&table);

    char gnuplot[PLOT_PATH_MAX];
    if (find_gnuplot(gnuplot, sizeof gnuplot) != 0) {
        set_error(err, err_size, "gnuplot not found on PATH: %s.png and %s.gp not drawn "
                       "(install gnuplot, then run 'omnisim plot %s')", name, name, csv_path);
        return PLOT_UNAVAILABLE;
    }

    char data_path[PLOT_PATH_MAX], script_path[PLOT_PATH_MAX], png_path[PLOT_PATH_MAX];
    char file_name[PLOT_PATH_MAX];
    if (path_relative(out_dir, csv_path, data_path, sizeof data_path) != 0) {
        set_error(err, err_size, "%s: cannot locate it from %s: %s", csv_path, out_dir,
                       strerror(errno));
        return PLOT_ERROR;
    }
    snprintf(file_name, sizeof file_name, "%s.gp", name);
    int joined = path_join(script_path, sizeof script_path, out_dir, file_name);
    snprintf(file_name, sizeof file_name, "%s.png", name);
    joined |= path_join(png_path, sizeof png_path, out_dir, file_name);
    if (joined != 0) {
        set_error(err, err_size, "%s: output path too long", out_dir);
        return PLOT_ERROR;
    }

    char script_temp[PLOT_PATH_MAX], png_temp[PLOT_PATH_MAX];
    int script_fd = temp_create(script_path, script_temp, sizeof script_temp);
    if (script_fd < 0) {
        set_error(err, err_size, "%s: %s", script_path, strerror(errno));
        return PLOT_ERROR;
    }
    int png_fd = temp_create(png_path, png_temp, sizeof png_temp);
    if (png_fd < 0) {
        set_error(err, err_size, "%s: %s", png_path, strerror(errno));
        close(script_fd);
        unlink(script_temp);
        return PLOT_ERROR;
    }
    close(png_fd); /* gnuplot writes it; the name is reserved */

    result = PLOT_ERROR;
    FILE *script = fdopen(script_fd, "w");
    if (script == NULL) {
        close(script_fd);
        set_error(err, err_size, "%s: %s", script_path, strerror(errno));
        goto fail;
    }
    write_script(script, name, data_path, wheel_count);
    if (ferror(script) | fclose(script)) {
        set_error(err, err_size, "%s: write error", script_path);
        goto fail;
    }

    char out_assignment[2 * PLOT_PATH_MAX + 16];
    memcpy(out_assignment, "outfile=", 8);
    quote(out_assignment + 8, sizeof out_assignment - 8, base_name(png_temp));
    char arg0[] = "gnuplot", arg1[] = "-e";
    char *argv[] = {arg0, arg1, out_assignment, base_name(script_temp), NULL};
    char messages[2048];
    int status = run_child(gnuplot, argv, out_dir, messages, sizeof messages);
    if (status != 0) {
        char line[512];
        last_line(messages, line, sizeof line);
        if (strstr(messages, "unknown or ambiguous terminal") != NULL) {
            set_error(err, err_size, "%s has no pngcairo terminal: %s.png and %s.gp not drawn",
                           gnuplot, name, name);
            result = PLOT_UNAVAILABLE;
        } else if (status < 0) {
            set_error(err, err_size, "%s: could not run %s", png_path, gnuplot);
        } else {
            set_error(err, err_size, "%s: gnuplot failed (exit status %d): %s", png_path,
                           status, line[0] != '\0' ? line : "no message");
        }
        goto fail;
    }
    struct stat info;
    if (stat(png_temp, &info) != 0 || info.st_size == 0) {
        set_error(err, err_size, "%s: gnuplot wrote no picture", png_path);
        goto fail;
    }
    if (rename(png_temp, png_path) != 0) {
        set_error(err, err_size, "%s: %s", png_path, strerror(errno));
        goto fail;
    }
    if (rename(script_temp, script_path) != 0) {
        set_error(err, err_size, "%s: %s", script_path, strerror(errno));
        unlink(png_path);
        goto fail;
    }
    return PLOT_OK;
fail:
    unlink(script_temp);
    unlink(png_temp);
    return result;
}

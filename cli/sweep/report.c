/* SPDX-License-Identifier: MIT */
/* The results of a sweep (report.h). */
#include "sweep/report.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "sweep/columns.h"
#include "sweep/study.h"
#include "util/child.h"
#include "util/files.h"
#include "util/parse.h"

int report_write_csv(const char *path, const char *header, char *const *rows, long count, char *err,
                     size_t err_size)
{
    atomic_file out;
    if (atomic_open(&out, path, err, err_size) != 0)
        return -1;
    fprintf(out.file, "%s\n", header);
    for (long k = 0; k < count; k++)
        if (rows[k] != NULL)
            fprintf(out.file, "%s\n", rows[k]);
    return atomic_commit(&out, err, err_size);
}

/* ---- the best runs ---------------------------------------------------------------------- */

typedef struct {
    long index;
    double score;
} ranked;

static int compare_ranked(const void *a, const void *b)
{
    const ranked *x = a, *y = b;
    if (x->score < y->score)
        return -1;
    if (x->score > y->score)
        return 1;
    return x->index < y->index ? -1 : (x->index > y->index);
}

/* The runs without an error that have a value of column col, best first; returns how many. */
static long rank_runs(char *const *rows, long count, long col, size_t err_col, int by_magnitude, ranked *list)
{
    long n = 0;
    for (long k = 0; k < count; k++) {
        char field[SWEEP_VALUE_MAX];
        double v;
        if (rows[k] == NULL || columns_field(rows[k], err_col, field, sizeof field) != 0 || field[0] != '\0')
            continue;
        if (columns_field(rows[k], (size_t)col, field, sizeof field) != 0 || parse_real(field, &v) != 0)
            continue;
        list[n].index = k;
        list[n].score = by_magnitude ? fabs(v) : v;
        n++;
    }
    qsort(list, (size_t)n, sizeof *list, compare_ranked);
    return n;
}

void report_best(const char *header, char *const *rows, long count, const char *objective, long best)
{
    long col = columns_index(header, objective);
    int keys = columns_key_count(header), by_magnitude = columns_signed_metric(objective);
    ranked *list = malloc((size_t)(count > 0 ? count : 1) * sizeof *list);
    if (list == NULL)
        return;
    long n = rank_runs(rows, count, col, columns_count(header) - 1, by_magnitude, list);
    printf("  best by %s%s:%s\n", objective, by_magnitude ? " (smallest magnitude)" : " (smallest)",
           n == 0 ? " no run has a value" : "");
    for (long r = 0; r < n && r < best; r++) {
        const char *row = rows[list[r].index];
        char field[SWEEP_VALUE_MAX], name[SWEEP_KEY_MAX];
        columns_field(row, 0, field, sizeof field);
        printf("    run %s:", field);
        for (int j = 1; j <= keys; j++) {
            columns_field(header, (size_t)j, name, sizeof name);
            columns_field(row, (size_t)j, field, sizeof field);
            printf(" %s=%s", name, field);
        }
        columns_field(row, (size_t)col, field, sizeof field);
        printf("  %s=%s\n", objective, field);
    }
    free(list);
}

/* ---- the plot -------------------------------------------------------------------------------- */

static int compare_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : (x > y);
}

/* Distinct numeric values of column col, sorted; returns how many (0 if one is not a number). */
static long distinct_values(char *const *rows, long count, long col, double *out)
{
    long n = 0;
    for (long k = 0; k < count; k++) {
        char field[SWEEP_VALUE_MAX];
        double v;
        if (rows[k] == NULL)
            continue;
        if (columns_field(rows[k], (size_t)col, field, sizeof field) != 0 || parse_real(field, &v) != 0)
            return 0;
        out[n++] = v;
    }
    qsort(out, (size_t)n, sizeof *out, compare_double);
    long d = 0;
    for (long k = 0; k < n; k++)
        if (d == 0 || out[k] > out[d - 1])
            out[d++] = out[k];
    return d;
}

/* Evenly spaced to a part in a million of the span. */
static int evenly_spaced(const double *v, long n)
{
    if (n < 2)
        return 0;
    double step = (v[n - 1] - v[0]) / (double)(n - 1);
    for (long k = 1; k < n; k++)
        if (fabs(v[k] - v[k - 1] - step) > 1e-6 * (v[n - 1] - v[0]))
            return 0;
    return 1;
}

/* What the plot shows: one key (a line) or two (a heat map; an image when the points are
 * a full, evenly spaced grid). */
typedef struct {
    int keys;
    int image;
    char key1[SWEEP_KEY_MAX], key2[SWEEP_KEY_MAX];
} plot_shape;

/* The shape of the plot; 0, 1 when the study cannot be plotted (after the notice), -1 when
 * out of memory. */
static int shape_of(const char *header, char *const *rows, long count, const char *objective, plot_shape *s)
{
    s->keys = columns_key_count(header);
    if (s->keys < 1 || s->keys > 2) {
        fprintf(stderr, "omnisim: notice: no plot of %s: it needs one or two varied keys, the study has %d\n",
                objective, s->keys);
        return 1;
    }
    double *xs = malloc((size_t)(count > 0 ? count : 1) * sizeof *xs);
    double *ys = malloc((size_t)(count > 0 ? count : 1) * sizeof *ys);
    if (xs == NULL || ys == NULL)
        return free(xs), free(ys), -1;
    long nx = distinct_values(rows, count, 1, xs), ny = s->keys == 2 ? distinct_values(rows, count, 2, ys) : 1;
    s->image = s->keys == 2 && evenly_spaced(xs, nx) && evenly_spaced(ys, ny) && nx * ny == count;
    free(xs);
    free(ys);
    if (nx == 0 || ny == 0) {
        fprintf(stderr, "omnisim: notice: no plot of %s: a varied key is not numeric\n", objective);
        return 1;
    }
    s->key2[0] = '\0';
    columns_field(header, 1, s->key1, sizeof s->key1);
    if (s->keys == 2)
        columns_field(header, 2, s->key2, sizeof s->key2);
    return 0;
}

/* text as a gnuplot single-quoted string. */
static void write_quoted(FILE *f, const char *text)
{
    fputc('\'', f);
    for (; *text; text++) {
        if (*text == '\'')
            fputc('\'', f);
        fputc(*text, f);
    }
    fputc('\'', f);
}

/* The plot commands after the script's settings. */
static void write_plot_commands(FILE *f, const plot_shape *s)
{
    fputs(s->keys == 2 ? ".' and '.key2 noenhanced\n" : " noenhanced\n", f);
    fputs("set xlabel key1 noenhanced\n", f);
    if (s->keys == 1) {
        fputs("set ylabel metric noenhanced\n"
              "set grid\n"
              "plot datafile using key1:metric smooth unique with linespoints lw 2 pt 7 notitle\n",
              f);
    } else {
        fputs("set ylabel key2 noenhanced\n"
              "set cblabel metric noenhanced\n"
              "set palette defined (0 '#440154', 1 '#3b528b', 2 '#21918c', 3 '#5ec962', 4 '#fde725')\n",
              f);
        if (s->image)
            fputs("set autoscale xfix\nset autoscale yfix\n"
                  "plot datafile using key1:key2:metric with image notitle, \\\n"
                  "     datafile using key1:key2:(sprintf('%.3g', column(metric))) with labels "
                  "font ',9' tc rgb 'white' notitle\n",
                  f);
        else
            fputs("set grid\n"
                  "plot datafile using key1:key2:metric with points pt 5 ps 2.5 lc palette notitle\n",
                  f);
    }
    fputs("set output\n", f);
}

/* DIR/STEM.gp. Returns 0, or -1 after the message. */
static int write_script(const char *dir, const char *stem, const char *objective, const plot_shape *s)
{
    char gp_name[600], png_name[600], csv_name[600], path[5000], err[CLI_PATH_MAX + 200];
    snprintf(gp_name, sizeof gp_name, "%s.gp", stem);
    snprintf(png_name, sizeof png_name, "%s.png", stem);
    snprintf(csv_name, sizeof csv_name, "%s.csv", stem);
    snprintf(path, sizeof path, "%s/%s", dir, gp_name);
    atomic_file out;
    if (atomic_open(&out, path, err, sizeof err) != 0)
        return fprintf(stderr, "omnisim: %s\n", err), -1;
    FILE *f = out.file;
    fprintf(f, "# omnisim sweep: %s over %s%s%s, drawn from the sweep's CSV.\n"
               "# Draw it again in this folder with:  gnuplot %s\n"
               "# Another metric:  gnuplot -e \"metric='energy'\" %s\n\n",
            objective, s->key1, s->keys == 2 ? " and " : "", s->key2, gp_name, gp_name);
    fputs("if (!exists(\"datafile\")) datafile = ", f);
    write_quoted(f, csv_name);
    fputs("\nif (!exists(\"outfile\")) outfile = ", f);
    write_quoted(f, png_name);
    fputs("\nif (!exists(\"metric\")) metric = ", f);
    write_quoted(f, objective);
    fputs("\nkey1 = ", f);
    write_quoted(f, s->key1);
    if (s->keys == 2) {
        fputs("\nkey2 = ", f);
        write_quoted(f, s->key2);
    }
    fputs("\n\nset encoding utf8\n"
          "set terminal pngcairo size 1200,900 enhanced font 'DejaVu Sans,14'\n"
          "set output outfile\n"
          "set datafile separator comma\n"
          "set datafile missing 'nan'\n"
          "set title metric.' over '.key1",
          f);
    write_plot_commands(f, s);
    if (atomic_commit(&out, err, sizeof err) != 0)
        return fprintf(stderr, "omnisim: %s\n", err), -1;
    return 0;
}

/* gnuplot on DIR/STEM.gp in DIR, drawing into a temporary picture renamed into place when it
 * succeeded. Returns 0, or -1 after the message. */
static int draw(const char *dir, const char *stem)
{
    char gp_path[5000], png_path[5000], temp_path[CLI_PATH_MAX + 64], gnuplot[CLI_PATH_MAX];
    snprintf(gp_path, sizeof gp_path, "%s/%s.gp", dir, stem);
    snprintf(png_path, sizeof png_path, "%s/%s.png", dir, stem);
    if (child_find_program("gnuplot", gnuplot, sizeof gnuplot) != 0) {
        fprintf(stderr, "omnisim: notice: gnuplot is not installed; %s is written, the picture is not\n", gp_path);
        return 0;
    }
    int fd = temp_create(png_path, temp_path, sizeof temp_path);
    if (fd < 0)
        return fprintf(stderr, "omnisim: gnuplot could not draw %s\n", png_path), -1;
    close(fd); /* gnuplot writes it; the name is reserved */
    char set_outfile[CLI_PATH_MAX + 80], script[700], messages[2048];
    size_t used = (size_t)snprintf(set_outfile, sizeof set_outfile, "outfile = '");
    for (const char *c = path_base(temp_path); *c != '\0' && used + 3 < sizeof set_outfile; c++) {
        if (*c == '\'')
            set_outfile[used++] = '\''; /* gnuplot's single quotes: ' doubled */
        set_outfile[used++] = *c;
    }
    snprintf(set_outfile + used, sizeof set_outfile - used, "'");
    snprintf(script, sizeof script, "%s.gp", stem);
    char arg0[] = "gnuplot", arg1[] = "-e";
    char *const argv[] = {arg0, arg1, set_outfile, script, NULL};
    int status = child_run(gnuplot, argv, dir, messages, sizeof messages);
    fputs(messages, stderr); /* gnuplot's warnings, as when it wrote to our standard error */
    char err[CLI_PATH_MAX + 200];
    if (status == 0 && !png_file_complete(temp_path)) { /* e.g. a full disk, which gnuplot does not report */
        temp_remove(temp_path);
        return fprintf(stderr, "omnisim: %s: gnuplot wrote an incomplete picture (no PNG end): is the disk "
                       "full?\n", png_path), -1;
    }
    if (status != 0 || temp_commit(temp_path, png_path, err, sizeof err) != 0) {
        if (status != 0)
            temp_remove(temp_path);
        return fprintf(stderr, "omnisim: gnuplot could not draw %s\n", png_path), -1;
    }
    printf("  wrote %s\n", png_path);
    return 0;
}

int report_plot(const char *dir, const char *stem, const char *header, char *const *rows, long count,
                const char *objective)
{
    plot_shape s;
    int rc = shape_of(header, rows, count, objective, &s);
    if (rc != 0)
        return rc < 0 ? -1 : 0;
    if (write_script(dir, stem, objective, &s) != 0)
        return -1;
    return draw(dir, stem);
}

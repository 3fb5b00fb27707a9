/* SPDX-License-Identifier: MIT */
/* The terminal summary, the table and the picture of a fit (report.h). */
#include "fit/report.h"

#include <errno.h>
#include <math.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "plot/plot.h"
#include "util/child.h"
#include "util/files.h"
#include "util/message.h"

#define MAX_PANELS 24

/* The root-mean-square of a column's residuals in its own unit (residuals are / sigma). */
static double column_rms(const fit_problem *pb, const double *r, size_t column)
{
    const fit_log *log = &pb->log;
    double sum = 0.0;
    size_t count = 0;
    for (size_t i = 0; i < log->sample_count; i++)
        if (log->samples[i].column == (int)column) {
            const double d = r[i] * log->columns[column].sigma;
            sum += d * d;
            count++;
        }
    return count > 0 ? sqrt(sum / (double)count) : (double)NAN;
}

void fit_print(const fit_problem *pb, const fit_result *res, FILE *out)
{
    const size_t n = res->n;
    const fit_log *log = &pb->log;
    fprintf(out, "fit of %s to %s: %zu samples in %zu columns, %zu free parameters, %ld simulations\n",
            pb->scenario_path, log->path, res->m, log->column_count, n, res->simulations);
    if (res->best_start > 0)
        fprintf(out, "best of the starts: restart %d\n", res->best_start);
    fprintf(out, "\n%-22s %13s %13s %13s %27s\n", "parameter", "start", "value", "std error", "95 % interval");
    for (size_t k = 0; k < n; k++) {
        const fit_free *f = &pb->free[k];
        fprintf(out, "%-22s %13.6g %13.6g %13.4g   [%11.6g, %11.6g] %s%s\n", f->key, res->start[k], res->value[k],
                res->std_error[k], res->ci_low[k], res->ci_high[k], f->info->unit,
                res->flags[k] ? "  (!)" : "");
    }
    fprintf(out, "\n%-12s %8s %12s %14s %14s %s\n", "column", "samples", "sigma", "rms before", "rms after", "");
    for (size_t c = 0; c < log->column_count; c++) {
        const fit_column *col = &log->columns[c];
        fprintf(out, "%-12s %8zu %12.4g %14.6g %14.6g %s (sigma %s)\n", col->name, col->count, col->sigma,
                column_rms(pb, res->r_start, c), column_rms(pb, res->r_fit, c), col->unit,
                col->sigma_given ? "given" : "estimated");
    }
    const double dof = (double)res->m - (double)res->rank;
    fprintf(out, "\nchi-square %.6g before, %.6g after; per degree of freedom (%.0f): %.4g%s\n", res->cost_start,
            res->cost, dof, res->chi2_dof,
            res->sigma_scaled ? "; the errors are scaled by it (some sigma estimated)" : "");
    if (n > 1) {
        fprintf(out, "\ncorrelation\n%-22s", "");
        for (size_t j = 0; j < n; j++)
            fprintf(out, " %8zu", j + 1);
        fputc('\n', out);
        for (size_t i = 0; i < n; i++) {
            fprintf(out, "%2zu %-19s", i + 1, pb->free[i].key);
            for (size_t j = 0; j < n; j++)
                fprintf(out, " %8.4f", res->correlation[i * n + j]);
            fputc('\n', out);
        }
    }
}

int fit_print_warnings(const fit_problem *pb, const fit_result *res, FILE *out)
{
    int count = 0;
    const size_t n = res->n;
    for (size_t k = 0; k < n; k++) {
        const fit_free *f = &pb->free[k];
        const unsigned fl = res->flags[k];
        if (fl & FIT_FLAG_UNDETERMINED)
            fprintf(out, "omnisim: warning: %s is not identifiable from this log: the Jacobian is singular in it "
                         "(the logged signals do not depend on it, or only together with another parameter)\n",
                    f->key), count++;
        if (fl & FIT_FLAG_WIDE)
            fprintf(out, "omnisim: warning: %s is not identifiable from this log: its 95 %% interval [%.6g, %.6g] is "
                         "wider than its range %g to %g (the log hardly depends on it)\n",
                    f->key, res->ci_low[k], res->ci_high[k], f->lo, f->hi), count++;
        if (fl & FIT_FLAG_LOOSE)
            fprintf(out, "omnisim: warning: %s is poorly determined: its standard error %.4g exceeds its value %.6g\n",
                    f->key, res->std_error[k], res->value[k]), count++;
        if (fl & FIT_FLAG_AT_BOUND)
            fprintf(out, "omnisim: warning: %s = %.6g is at its bound (%g to %g): the best value may lie beyond it, "
                         "and its error does not hold there; widen --free %s=LO:HI if the bound is not physical\n",
                    f->key, res->value[k], f->lo, f->hi, f->key), count++;
    }
    if (res->chi2_dof > 2.0)
        fprintf(out, "omnisim: warning: the fitted simulation does not follow the log within its noise (chi-square per "
                     "degree of freedom %.3g), and the intervals assume that it does: a local minimum (try --starts N), "
                     "a parameter that should be free, or the switching of the encoder's counts and the controller's "
                     "anti-windup (docs/fit.md)\n",
                res->chi2_dof), count++;
    for (size_t i = 0; i < n; i++)
        for (size_t j = i + 1; j < n; j++) {
            const double rho = res->correlation[i * n + j];
            if (fabs(rho) > 0.99)
                fprintf(out, "omnisim: warning: %s and %s are correlated (%.4f): the log determines a combination "
                             "of them better than each\n",
                        pb->free[i].key, pb->free[j].key, rho), count++;
        }
    return count;
}

int fit_write_table(const fit_problem *pb, const fit_result *res, const char *path, char *err, size_t err_size)
{
    atomic_file a;
    if (atomic_open(&a, path, err, err_size) != 0)
        return -1;
    fputs("parameter,start,value,stderr,ci95_low,ci95_high\n", a.file);
    for (size_t k = 0; k < res->n; k++)
        fprintf(a.file, "%s,%.17g,%.17g,%.17g,%.17g,%.17g\n", pb->free[k].key, res->start[k], res->value[k],
                res->std_error[k], res->ci_low[k], res->ci_high[k]);
    return atomic_commit(&a, err, err_size);
}

/* ---- the picture --------------------------------------------------------------- */

/* The data, a block per column (gnuplot's index): t, measured, before, after; a blank line
 * where the samples have a gap (more than five times their median spacing), so that the lines
 * do not bridge it. */
static void write_plot_data(const fit_problem *pb, const fit_result *res, FILE *file, size_t panels)
{
    const fit_log *log = &pb->log;
    for (size_t c = 0; c < panels; c++) {
        const fit_column *col = &log->columns[c];
        double previous = -1.0, spacing = 0.0;
        if (col->count > 1) {
            double first = -1.0, last = 0.0;
            for (size_t i = 0; i < log->sample_count; i++)
                if (log->samples[i].column == (int)c) {
                    first = first < 0 ? log->samples[i].t : first;
                    last = log->samples[i].t;
                }
            spacing = (last - first) / (double)(col->count - 1);
        }
        fprintf(file, "# %s\n", col->name);
        for (size_t i = 0; i < log->sample_count; i++) {
            const fit_sample *s = &log->samples[i];
            if (s->column != (int)c)
                continue;
            if (previous >= 0.0 && s->t - previous > 5.0 * spacing && spacing > 0.0)
                fputc('\n', file);
            previous = s->t;
            fprintf(file, "%.9g %.9g %.9g %.9g\n", s->t, s->value, s->value + res->r_start[i] * col->sigma,
                    s->value + res->r_fit[i] * col->sigma);
        }
        fputs("\n\n", file);
    }
}

static void write_plot_script(const fit_problem *pb, FILE *file, const char *data, const char *png, size_t panels,
                              const char *name)
{
    const fit_log *log = &pb->log;
    const size_t rows = (panels + 1) / 2;
    char quoted_data[2 * PLOT_PATH_MAX + 3], quoted_png[2 * PLOT_PATH_MAX + 3], title[2 * PLOT_PATH_MAX],
        quoted_title[4 * PLOT_PATH_MAX + 3];
    gnuplot_quote(quoted_data, sizeof quoted_data, data);
    gnuplot_quote(quoted_png, sizeof quoted_png, png);
    /* names from the command line, in a single-quoted string (gnuplot reads nothing in it) */
    snprintf(title, sizeof title, "omnisim fit of %s to %s: measured, simulated before and after", name,
             path_base(log->path));
    gnuplot_quote(quoted_title, sizeof quoted_title, title);
    fprintf(file,
            "set terminal pngcairo size 1400,%zu enhanced font 'DejaVu Sans,12' linewidth 1.3\n"
            "set output %s\n"
            "set multiplot layout %zu,2 title %s noenhanced font ',15'\n"
            "set grid\nset key top right font ',10'\nset xlabel 't (s)'\n",
            80 + 280 * rows, quoted_png, rows, quoted_title);
    for (size_t c = 0; c < panels; c++) {
        const fit_column *col = &log->columns[c];
        fprintf(file, "set title '%s (%s)' noenhanced\n", col->name, col->unit);
        fprintf(file,
                "plot %s index %zu using 1:2 with points pt 7 ps 0.35 lc rgb '#555555' title 'measured', \\\n"
                "     '' index %zu using 1:3 with lines dt 2 lc rgb '#ff7f0e' title 'before', \\\n"
                "     '' index %zu using 1:4 with lines lw 1.6 lc rgb '#1f77b4' title 'after'\n",
                quoted_data, c, c, c);
    }
    fputs("unset multiplot\n", file);
}

int fit_write_plot(const fit_problem *pb, const fit_result *res, const char *dir, const char *name, char *err,
                   size_t err_size)
{
    char gnuplot[PLOT_PATH_MAX], png[PLOT_PATH_MAX], base[PLOT_PATH_MAX];
    char png_temp[PLOT_PATH_MAX + 64], data_temp[PLOT_PATH_MAX + 64], script_temp[PLOT_PATH_MAX + 64];
    snprintf(base, sizeof base, "%s-fit.png", name);
    if (path_join(png, sizeof png, dir, base) != 0) {
        set_error(err, err_size, "%s: output path too long", dir);
        return PLOT_ERROR;
    }
    if (child_find_program("gnuplot", gnuplot, sizeof gnuplot) != 0) {
        set_error(err, err_size, "gnuplot not found on PATH: %s not drawn", png);
        return PLOT_UNAVAILABLE;
    }
    const size_t panels = pb->log.column_count < MAX_PANELS ? pb->log.column_count : MAX_PANELS;
    int png_fd = temp_create(png, png_temp, sizeof png_temp);
    if (png_fd < 0) {
        set_error(err, err_size, "%s: %s", png, strerror(errno));
        return PLOT_ERROR;
    }
    close(png_fd);
    int data_fd = temp_create(png, data_temp, sizeof data_temp);
    int script_fd = data_fd < 0 ? -1 : temp_create(png, script_temp, sizeof script_temp);
    int rc = PLOT_ERROR;
    FILE *data = data_fd < 0 ? NULL : fdopen(data_fd, "w");
    FILE *script = script_fd < 0 ? NULL : fdopen(script_fd, "w");
    if (data == NULL || script == NULL) {
        set_error(err, err_size, "%s: %s", png, strerror(errno));
        goto done;
    }
    write_plot_data(pb, res, data, panels);
    write_plot_script(pb, script, path_base(data_temp), path_base(png_temp), panels, name);
    int failed = fclose(data) != 0;
    failed |= fclose(script) != 0;
    data = script = NULL;
    if (failed) {
        set_error(err, err_size, "%s: write error: %s", png, strerror(errno));
        goto done;
    }
    char arg0[] = "gnuplot", script_arg[PLOT_PATH_MAX + 64];
    snprintf(script_arg, sizeof script_arg, "%s", path_base(script_temp));
    char *argv[] = {arg0, script_arg, NULL};
    char messages[2048], line[512];
    int status = child_run(gnuplot, argv, dir, messages, sizeof messages);
    last_line(messages, line, sizeof line);
    if (status != 0) {
        set_error(err, err_size, "%s: gnuplot failed (exit status %d): %s", png, status, line[0] ? line : "no message");
        goto done;
    }
    if (!png_file_complete(png_temp)) {
        set_error(err, err_size, "%s: gnuplot wrote no whole picture (is the disk full?)", png);
        goto done;
    }
    rc = temp_commit(png_temp, png, err, err_size) == 0 ? PLOT_OK : PLOT_ERROR;
done:
    if (data != NULL)
        fclose(data);
    if (script != NULL)
        fclose(script);
    if (rc != PLOT_OK)
        temp_remove(png_temp);
    if (data_fd >= 0)
        temp_remove(data_temp);
    if (script_fd >= 0)
        temp_remove(script_temp);
    return rc;
}

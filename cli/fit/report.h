/* SPDX-License-Identifier: MIT */
/* What a fit tells: the table, the residuals per column, chi-square, the correlations and the
 * warnings on the terminal; DIR/NAME-fit.csv, DIR/NAME-fit.ini and DIR/NAME-fit.png. */
#ifndef OMNISIM_CLI_FIT_REPORT_H
#define OMNISIM_CLI_FIT_REPORT_H

#include <stdio.h>

#include "fit/solve.h"

/* The summary on out. */
void fit_print(const fit_problem *pb, const fit_result *res, FILE *out);

/* Each warning: a parameter the log does not determine, correlations near 1. Returns how many. */
int fit_print_warnings(const fit_problem *pb, const fit_result *res, FILE *out);

/* DIR/NAME-fit.csv: parameter,start,value,stderr,ci95_low,ci95_high. 0, or -1 with err. */
int fit_write_table(const fit_problem *pb, const fit_result *res, const char *path, char *err, size_t err_size);

/* DIR/NAME-fit.ini: the scenario's text with the fitted values (and the --set values) written
 * in where the file has the key, or added to its section; the log's commands, if it has any,
 * replace [command]; [sim] duration covers the log. 0, or -1 with err. */
int fit_write_scenario(const fit_problem *pb, const fit_result *res, const char *path, char *err,
                       size_t err_size);

/* DIR/NAME-fit.png: each logged column against the simulation before and after the fit, by
 * gnuplot. Returns PLOT_OK, PLOT_UNAVAILABLE (no gnuplot) or PLOT_ERROR, with err. */
int fit_write_plot(const fit_problem *pb, const fit_result *res, const char *dir, const char *name, char *err,
                   size_t err_size);

#endif

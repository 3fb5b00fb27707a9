/* SPDX-License-Identifier: MIT */
/* The results of a sweep (or of a merge): the CSV written, the runs ranked by an objective
 * (the best printed), and the objective plotted by gnuplot over one varied key (a line) or two
 * (a heat map). rows[] holds count rows in run order; NULL entries are runs without a row. */
#ifndef OMNISIM_CLI_SWEEP_REPORT_H
#define OMNISIM_CLI_SWEEP_REPORT_H

#include <stddef.h>

/* Writes header and rows (NULL entries skipped) to path via a temporary file. Returns 0, or
 * -1 with the reason in err. */
int report_write_csv(const char *path, const char *header, char *const *rows, long count, char *err,
                     size_t err_size);

/* Prints the best runs by metric column objective (the smallest; for a signed metric the
 * smallest magnitude), at most best of them, skipping runs with an error or no value. */
void report_best(const char *header, char *const *rows, long count, const char *objective, long best);

/* DIR/STEM.gp (the gnuplot script, drawn from DIR/STEM.csv) and DIR/STEM.png. A study that
 * cannot be plotted (not one or two varied keys, a key not numeric) or a missing gnuplot is a
 * notice. Returns 0, or -1 after the message when a file could not be written or gnuplot
 * failed. */
int report_plot(const char *dir, const char *stem, const char *header, char *const *rows, long count,
                const char *objective);

#endif

/* SPDX-License-Identifier: MIT */
/* The log a fit reproduces, read once: a CSV with `t` and any of omnisim's columns (empty
 * cells are missing samples), or a candump log of the omnisim CAN profile (`serve --log`,
 * `candump -l`). Which one: a candump log's first line starts with '('. */
#ifndef OMNISIM_CLI_FIT_LOG_H
#define OMNISIM_CLI_FIT_LOG_H

#include "fit/fit.h"

/* Reads path into log, for the scenario's robot (its wheels, controller, dt and CAN node).
 * Columns named in ignore[] are skipped. Returns 0, or -1 with "FILE:LINE: message" in err
 * (log left empty). */
int fit_log_read(fit_log *log, const char *path, const scenario *sc, const char *const *ignore,
                 size_t ignore_count, char *err, size_t err_size);

void fit_log_free(fit_log *log);

/* The column called name, or -1. */
int fit_log_column(const fit_log *log, const char *name);

/* Each column without a given sigma gets one from its samples: the scatter of each sample about
 * the line through its neighbours (robust: the median absolute value), at least a part in a
 * million of the column's largest value and a CAN scale's quantisation (step / sqrt 12). */
void fit_log_estimate_sigmas(fit_log *log);

#endif

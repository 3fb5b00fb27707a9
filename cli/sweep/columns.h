/* SPDX-License-Identifier: MIT */
/* The columns of the sweep CSV: "run", the varied keys, the metrics (generated from the lists
 * of include/omnisim/metrics.h), "error"; a point's row, and the fields of a row read back. */
#ifndef OMNISIM_CLI_SWEEP_COLUMNS_H
#define OMNISIM_CLI_SWEEP_COLUMNS_H

#include <stddef.h>

#include <omnisim/metrics.h>

#include "sweep/points.h"
#include "sweep/study.h"

/* st->header from the varied keys, the frame, the axes and the wheels. */
void columns_header(study *st);

/* The row of point run: its values, its metrics (r NULL: every metric nan) and its error
 * (NULL: none), with what a CSV field or a journal line cannot hold replaced. */
void columns_format_row(const study *st, long run, const point_sets *ps, const omni_metrics *r, const char *error,
                        char *row, size_t size);

/* Field column (0-based) of a CSV row into buf (cut to size). Returns 0, or -1 when the row
 * has fewer fields. */
int columns_field(const char *row, size_t column, char *buf, size_t size);

/* The index of the column called name in header, or -1. */
long columns_index(const char *header, const char *name);

/* The number of columns of header. */
size_t columns_count(const char *header);

/* The number of varied keys of a header (the columns between "run" and the first metric). */
int columns_key_count(const char *header);

/* Whether header is the header of a sweep CSV: "run", at least one varied key, the metric
 * columns, "error". */
int columns_header_ok(const char *header);

/* Checks a row of the sweep CSV of header, as columns_format_row writes it: as many fields as
 * the header; the run a whole number from 0 to SWEEP_MAX_RUNS - 1 (into *run); each varied
 * key a value; each metric a number, nan or inf; with an error, every metric nan. Returns 0,
 * or -1 with why in why. */
int columns_check_row(const char *header, const char *row, long *run, char *why, size_t why_size);

/* Whether metric column name carries its sign: the best value is then the smallest
 * magnitude, else the smallest. */
int columns_signed_metric(const char *name);

#endif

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

/* Whether metric column name carries its sign: the best value is then the smallest
 * magnitude, else the smallest. */
int columns_signed_metric(const char *name);

#endif

/* SPDX-License-Identifier: MIT */
/* Reading an omnisim CSV (README.md, "The CSV") back into memory, for the plots. */
#ifndef OMNISIM_CLI_CSV_READ_H
#define OMNISIM_CLI_CSV_READ_H

#include <stddef.h>

#include "csv/columns.h"

#define CSV_MAX_WHEELS 6

/* A whole file: the header's names and every value, row after row. */
typedef struct {
    size_t column_count;
    char **names;     /* column_count header names */
    size_t row_count; /* data rows, the header not counted */
    double *values;   /* row_count * column_count, row-major */
    long *lines;      /* row_count: the file's line of each row (blank lines are skipped) */
    int starts_with_bom; /* the file began with a UTF-8 byte-order mark (dropped from names[0]) */
} csv_table;

/* Where each omnisim column (csv/columns.h) sits in a table: the members are
 * t, x, y, heading, vx, vy, omega, and the arrays w, w_set, slip, force,
 * normal, current, voltage, indexed by wheel (0 is wheel 1). */
#define CSV_LAYOUT_BODY_(name, field, index, unit) size_t name;
#define CSV_LAYOUT_WHEEL_(name, header, field, unit) size_t name[CSV_MAX_WHEELS];
typedef struct {
    int wheel_count; /* 3..CSV_MAX_WHEELS, inferred from the header */
    size_t t;
    CSV_BODY_COLUMNS(CSV_LAYOUT_BODY_)
    CSV_WHEEL_COLUMNS(CSV_LAYOUT_WHEEL_)
} csv_layout;
#undef CSV_LAYOUT_BODY_
#undef CSV_LAYOUT_WHEEL_

/* Reads a comma-separated file with one header row and at least one data row of
 * finite numbers ('.' as decimal point), every row as wide as the header, time
 * (a column "t", if present) never decreasing. On success returns 0 and the table
 * owns its memory (free it with csv_free). On failure returns -1, leaves the table
 * empty and writes "FILE:LINE: message" (or "FILE: message") to err. */
int csv_read(const char *path, csv_table *table, char *err, size_t err_size);

/* csv_read's options: an empty cell is a missing sample (NAN) except in column "t"; time
 * strictly increasing, not only never decreasing. */
#define CSV_MISSING_ALLOWED 0x1u
#define CSV_TIME_INCREASING 0x2u

/* csv_read with flags (CSV_*). */
int csv_read_with(const char *path, csv_table *table, unsigned flags, char *err, size_t err_size);

/* A column of words rather than numbers (the ball's state): each cell must be one of word[0]
 * .. word[count - 1] and is read as that word's index. */
typedef struct {
    const char *column; /* its header name */
    const char *const *word;
    size_t count;
} csv_words;

/* csv_read_with, the column words->column (if the header has it; words may be NULL) read as
 * words: a cell that is none of them is "FILE:LINE: column 'NAME': 'CELL' is not one of ...". */
int csv_read_words(const char *path, csv_table *table, unsigned flags, const csv_words *words, char *err,
                   size_t err_size);

/* Releases what csv_read allocated; the table is then empty. Safe on an empty table. */
void csv_free(csv_table *table);

/* The index of the column with this header name, or -1 when there is none. */
long csv_column(const csv_table *table, const char *name);

/* The value at (row, column); both must be in range. */
double csv_value(const csv_table *table, size_t row, size_t column);

/* The index of the column with this header name in *index. Returns 0, or -1 with
 * "FILE:1: no column 'NAME' in the header" in err (file is only used in the message). */
int csv_column_find(const csv_table *table, const char *name, size_t *index, const char *file, char *err,
                    size_t err_size);

/* Finds the omnisim columns (csv/columns.h): t and the body's, then each wheel's
 * for wheels 1..n, n being the number of consecutive w{i} columns. Returns 0, or -1 with "FILE:1: message" in err
 * (file is only used in the message). */
int csv_layout_find(const csv_table *table, const char *file, csv_layout *layout, char *err,
                    size_t err_size);

#endif

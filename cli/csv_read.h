/* Reading an omnisim CSV (INTERFACES.md, "CSV") back into memory, for the plots. */
#ifndef OMNISIM_CLI_CSV_READ_H
#define OMNISIM_CLI_CSV_READ_H

#include <stddef.h>

#define CSV_MAX_WHEELS 6
#define CSV_BODY_COLUMNS 7  /* t, x, y, heading, vx, vy, omega */
#define CSV_WHEEL_COLUMNS 7 /* w, w_set, slip, force, normal, current, voltage */

/* A whole file: the header's names and every value, row after row. */
typedef struct {
    size_t column_count;
    char **names;     /* column_count header names */
    size_t row_count; /* data rows, the header not counted */
    double *values;   /* row_count * column_count, row-major */
} csv_table;

/* Where the columns the plots need sit in a table. */
typedef struct {
    int wheel_count; /* 3..CSV_MAX_WHEELS, inferred from the header */
    size_t t, x, y, heading, vx, vy, omega;
    size_t w[CSV_MAX_WHEELS], w_set[CSV_MAX_WHEELS], slip[CSV_MAX_WHEELS];
    size_t force[CSV_MAX_WHEELS], normal[CSV_MAX_WHEELS];
    size_t current[CSV_MAX_WHEELS], voltage[CSV_MAX_WHEELS];
} csv_layout;

/* Reads a comma-separated file with one header row and at least one data row of
 * finite numbers ('.' as decimal point), every row as wide as the header, time
 * (a column "t", if present) never decreasing. On success returns 0 and the table
 * owns its memory (free it with csv_free). On failure returns -1, leaves the table
 * empty and writes "FILE:LINE: message" (or "FILE: message") to err. */
int csv_read(const char *path, csv_table *table, char *err, size_t err_size);

/* Releases what csv_read allocated; the table is then empty. Safe on an empty table. */
void csv_free(csv_table *table);

/* The index of the column with this header name, or -1 when there is none. */
long csv_column(const csv_table *table, const char *name);

/* The value at (row, column); both must be in range. */
double csv_value(const csv_table *table, size_t row, size_t column);

/* Finds the omnisim columns: t, x, y, heading, vx, vy, omega and, for wheels 1..n,
 * w{i}, w{i}_set, slip{i}, force{i}, normal{i}, current{i}, voltage{i}, n being the
 * number of consecutive w{i} columns. Returns 0, or -1 with "FILE:1: message" in err
 * (file is only used in the message). */
int csv_layout_find(const csv_table *table, const char *file, csv_layout *layout, char *err,
                    size_t err_size);

#endif

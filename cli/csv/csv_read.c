/* SPDX-License-Identifier: MIT */
/* Reading an omnisim CSV back: a header of names, then rows of numbers. */
#include "csv/csv_read.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "util/message.h"

static int is_blank(char c)
{
    return c == ' ' || c == '\t';
}

/* Strips the line ending (LF or CRLF) in place. */
static void chomp(char *line)
{
    size_t length = strlen(line);
    while (length > 0 && (line[length - 1] == '\n' || line[length - 1] == '\r'))
        line[--length] = '\0';
}

static int line_is_empty(const char *line)
{
    for (; *line != '\0'; line++)
        if (!is_blank(*line))
            return 0;
    return 1;
}

/* Splits line at commas in place; fields[] points into line, without surrounding blanks.
 * Returns the number of fields, or capacity + 1 when there are more than capacity. */
static size_t split_fields(char *line, char **fields, size_t capacity)
{
    size_t count = 0;
    char *start = line;
    for (;;) {
        char *end = strchr(start, ',');
        if (end != NULL)
            *end = '\0';
        if (count == capacity)
            return capacity + 1;
        while (is_blank(*start))
            start++;
        size_t length = strlen(start);
        while (length > 0 && is_blank(start[length - 1]))
            start[--length] = '\0';
        fields[count++] = start;
        if (end == NULL)
            return count;
        start = end + 1;
    }
}

static size_t count_fields(const char *line)
{
    size_t count = 1;
    for (; *line != '\0'; line++)
        if (*line == ',')
            count++;
    return count;
}

/* A number as omnisim writes it ("%.9g" or similar, '.' as decimal point); with
 * CSV_MISSING_ALLOWED an empty cell is a missing sample, NAN. */
static int parse_number(const char *text, double *value, unsigned flags)
{
    if (*text == '\0' && (flags & CSV_MISSING_ALLOWED)) {
        *value = (double)NAN;
        return 0;
    }
    if (*text == '\0')
        return -1;
    char *end = NULL;
    errno = 0;
    double parsed = strtod(text, &end);
    if (end == text || *end != '\0' || !isfinite(parsed))
        return -1;
    if (errno == ERANGE && fabs(parsed) > 1.0)
        return -1;
    *value = parsed;
    return 0;
}

void csv_free(csv_table *table)
{
    if (table->names != NULL)
        for (size_t i = 0; i < table->column_count; i++)
            free(table->names[i]);
    free(table->names);
    free(table->values);
    free(table->lines);
    table->names = NULL;
    table->values = NULL;
    table->lines = NULL;
    table->column_count = 0;
    table->row_count = 0;
}

typedef struct {
    const char *name;
    size_t index;
} named_column;

/* By name, and equal names by their place. */
static int compare_names(const void *a, const void *b)
{
    const named_column *x = a, *y = b;
    int order = strcmp(x->name, y->name);
    return order != 0 ? order : (x->index > y->index) - (x->index < y->index);
}

/* The first column (in the header's order) whose name an earlier column has,
 * or column_count: sorted, equal names are neighbours, so that this is
 * O(n log n) (a header of many thousand columns is read at once). */
static int first_repeat(const csv_table *table, size_t *repeat)
{
    size_t count = table->column_count;
    named_column *order = malloc(count * sizeof *order);
    if (order == NULL)
        return -1;
    for (size_t i = 0; i < count; i++)
        order[i] = (named_column){table->names[i], i};
    qsort(order, count, sizeof *order, compare_names);
    *repeat = count;
    for (size_t k = 1; k < count; k++)
        if (strcmp(order[k].name, order[k - 1].name) == 0 && order[k].index < *repeat)
            *repeat = order[k].index;
    free(order);
    return 0;
}

static int read_header(csv_table *table, char *line, char **fields, const char *path, char *err,
                       size_t err_size)
{
    size_t count = split_fields(line, fields, count_fields(line));
    table->names = calloc(count, sizeof *table->names);
    if (table->names == NULL) {
        set_error(err, err_size, "%s: out of memory", path);
        return -1;
    }
    table->column_count = count;
    for (size_t i = 0; i < count; i++) {
        if (fields[i][0] == '\0') {
            set_error(err, err_size, "%s:1: column %zu has an empty name", path, i + 1);
            return -1;
        }
        size_t size = strlen(fields[i]) + 1;
        table->names[i] = malloc(size);
        if (table->names[i] == NULL) {
            set_error(err, err_size, "%s: out of memory", path);
            return -1;
        }
        memcpy(table->names[i], fields[i], size);
    }
    size_t repeat;
    if (first_repeat(table, &repeat) != 0) {
        set_error(err, err_size, "%s: out of memory", path);
        return -1;
    }
    if (repeat < count) {
        set_error(err, err_size, "%s:1: column '%s' appears twice", path, table->names[repeat]);
        return -1;
    }
    return 0;
}

/* Makes room for one more row. */
static int grow_rows(csv_table *table, size_t *row_capacity)
{
    if (table->row_count < *row_capacity)
        return 0;
    size_t capacity = *row_capacity == 0 ? 1024 : 2 * *row_capacity;
    if (capacity > (size_t)-1 / sizeof(double) / table->column_count)
        return -1;
    double *grown = realloc(table->values, capacity * table->column_count * sizeof(double));
    if (grown == NULL)
        return -1;
    table->values = grown;
    long *lines = realloc(table->lines, capacity * sizeof *lines);
    if (lines == NULL)
        return -1;
    table->lines = lines;
    *row_capacity = capacity;
    return 0;
}

/* A cell of the word column: the word's index in words->word[]. */
static int parse_word(const char *text, const csv_words *words, double *value)
{
    for (size_t k = 0; k < words->count; k++)
        if (strcmp(text, words->word[k]) == 0) {
            *value = (double)k;
            return 0;
        }
    return -1;
}

/* "'flying' is not one of sliding, rolling, ...". */
static void word_error(char *err, size_t err_size, const char *path, long line_number,
                       const csv_words *words, const char *text)
{
    char list[256] = "";
    size_t used = 0;
    for (size_t k = 0; k < words->count && used < sizeof list; k++)
        used += (size_t)snprintf(list + used, sizeof list - used, "%s%s", k > 0 ? ", " : "", words->word[k]);
    set_error(err, err_size, "%s:%ld: column '%s': '%s' is not one of %s", path, line_number, words->column,
              text, list);
}

static int read_rows(csv_table *table, FILE *file, char **fields, unsigned flags, const csv_words *words,
                     const char *path, char *err, size_t err_size)
{
    char *line = NULL;
    size_t line_size = 0;
    size_t row_capacity = 0;
    long line_number = 1;
    long time_column = csv_column(table, "t");
    long word_column = words != NULL ? csv_column(table, words->column) : -1;
    int result = 0;
    ssize_t length;
    while ((length = getline(&line, &line_size, file)) >= 0) {
        line_number++;
        if (strlen(line) != (size_t)length) {
            set_error(err, err_size, "%s:%ld: NUL byte: not a text file", path, line_number);
            result = -1;
            break;
        }
        chomp(line);
        if (line_is_empty(line))
            continue;
        size_t count = split_fields(line, fields, table->column_count);
        if (count != table->column_count) {
            if (count > table->column_count)
                set_error(err, err_size, "%s:%ld: more than the header's %zu fields", path,
                          line_number, table->column_count);
            else
                set_error(err, err_size, "%s:%ld: %zu fields, the header has %zu", path,
                          line_number, count, table->column_count);
            result = -1;
            break;
        }
        if (grow_rows(table, &row_capacity) != 0) {
            set_error(err, err_size, "%s:%ld: out of memory", path, line_number);
            result = -1;
            break;
        }
        double *row = table->values + table->row_count * table->column_count;
        for (size_t i = 0; i < count && result == 0; i++)
            if ((long)i == word_column) {
                if (parse_word(fields[i], words, &row[i]) != 0) {
                    word_error(err, err_size, path, line_number, words, fields[i]);
                    result = -1;
                }
            } else if (parse_number(fields[i], &row[i], (long)i == time_column ? 0u : flags) != 0) {
                set_error(err, err_size, "%s:%ld: column '%s': '%s' is not a finite number", path,
                          line_number, table->names[i], fields[i]);
                result = -1;
            }
        if (result != 0)
            break;
        if (time_column >= 0 && table->row_count > 0) {
            size_t tc = (size_t)time_column;
            double previous = table->values[(table->row_count - 1) * table->column_count + tc];
            if (row[tc] < previous || ((flags & CSV_TIME_INCREASING) && !(row[tc] > previous))) {
                set_error(err, err_size, "%s:%ld: time %s (%.9g after %.9g)", path, line_number,
                          row[tc] < previous ? "goes backwards" : "does not increase", row[tc], previous);
                result = -1;
                break;
            }
        }
        table->lines[table->row_count++] = line_number;
    }
    if (result == 0 && ferror(file)) {
        set_error(err, err_size, "%s:%ld: read error", path, line_number);
        result = -1;
    }
    if (result == 0 && table->row_count == 0) {
        set_error(err, err_size, "%s:%ld: no data rows after the header", path, line_number);
        result = -1;
    }
    free(line);
    return result;
}

int csv_read(const char *path, csv_table *table, char *err, size_t err_size)
{
    return csv_read_with(path, table, 0u, err, err_size);
}

int csv_read_with(const char *path, csv_table *table, unsigned flags, char *err, size_t err_size)
{
    return csv_read_words(path, table, flags, NULL, err, err_size);
}

int csv_read_words(const char *path, csv_table *table, unsigned flags, const csv_words *words, char *err,
                   size_t err_size)
{
    table->column_count = 0;
    table->names = NULL;
    table->row_count = 0;
    table->values = NULL;
    table->lines = NULL;
    table->starts_with_bom = 0;

    FILE *file = fopen(path, "r");
    if (file == NULL) {
        set_error(err, err_size, "%s: %s", path, strerror(errno));
        return -1;
    }
    char *line = NULL;
    size_t line_size = 0;
    char **fields = NULL;
    int result = -1;
    ssize_t length = getline(&line, &line_size, file);
    if (length < 0) {
        set_error(err, err_size, "%s:1: empty file, expected a header row", path);
        goto done;
    }
    if (strlen(line) != (size_t)length) {
        set_error(err, err_size, "%s:1: NUL byte: not a text file", path);
        goto done;
    }
    chomp(line);
    /* A byte-order mark, as some spreadsheets write. */
    table->starts_with_bom = strncmp(line, "\xef\xbb\xbf", 3) == 0;
    if (table->starts_with_bom)
        memmove(line, line + 3, strlen(line + 3) + 1);
    if (line_is_empty(line)) {
        set_error(err, err_size, "%s:1: empty header row", path);
        goto done;
    }
    /* One more than the header needs, so that a longer row is seen as such. */
    fields = malloc((count_fields(line) + 1) * sizeof *fields);
    if (fields == NULL) {
        set_error(err, err_size, "%s: out of memory", path);
        goto done;
    }
    if (read_header(table, line, fields, path, err, err_size) != 0)
        goto done;
    result = read_rows(table, file, fields, flags, words, path, err, err_size);
done:
    free(fields);
    free(line);
    fclose(file);
    if (result != 0)
        csv_free(table);
    return result;
}

long csv_column(const csv_table *table, const char *name)
{
    for (size_t i = 0; i < table->column_count; i++)
        if (strcmp(table->names[i], name) == 0)
            return (long)i;
    return -1;
}

double csv_value(const csv_table *table, size_t row, size_t column)
{
    return table->values[row * table->column_count + column];
}

int csv_column_find(const csv_table *table, const char *name, size_t *index, const char *file, char *err,
                    size_t err_size)
{
    long found = csv_column(table, name);
    if (found < 0) {
        set_error(err, err_size, "%s:1: no column '%s' in the header", file, name);
        return -1;
    }
    *index = (size_t)found;
    return 0;
}

/* The header of each wheel column, as a printf format of the wheel number. */
#define CSV_WHEEL_HEADER_(name, header, field, unit) header,
static const char *const wheel_headers[] = {CSV_WHEEL_COLUMNS(CSV_WHEEL_HEADER_)};
#undef CSV_WHEEL_HEADER_

/* The body's columns: where each name's index goes. */
static int find_body(const csv_table *table, const char *file, csv_layout *layout, char *err,
                     size_t err_size)
{
#define CSV_BODY_ENTRY_(name, field, index, unit) {#name, &layout->name},
    const struct {
        const char *name;
        size_t *index;
    } body[] = {{CSV_TIME_NAME, &layout->t}, CSV_BODY_COLUMNS(CSV_BODY_ENTRY_)};
#undef CSV_BODY_ENTRY_
    for (size_t i = 0; i < sizeof body / sizeof body[0]; i++)
        if (csv_column_find(table, body[i].name, body[i].index, file, err, err_size) != 0)
            return -1;
    return 0;
}

/* Wheel i's columns (0 is wheel 1). */
static int find_wheel(const csv_table *table, const char *file, int i, csv_layout *layout,
                      char *err, size_t err_size)
{
#define CSV_WHEEL_ENTRY_(name, header, field, unit) &layout->name[i],
    size_t *const index[] = {CSV_WHEEL_COLUMNS(CSV_WHEEL_ENTRY_)};
#undef CSV_WHEEL_ENTRY_
    char name[32];
    for (size_t k = 0; k < sizeof index / sizeof index[0]; k++) {
        snprintf(name, sizeof name, wheel_headers[k], i + 1);
        if (csv_column_find(table, name, index[k], file, err, err_size) != 0)
            return -1;
    }
    return 0;
}

int csv_layout_find(const csv_table *table, const char *file, csv_layout *layout, char *err,
                    size_t err_size)
{
    memset(layout, 0, sizeof *layout);
    if (find_body(table, file, layout, err, err_size) != 0)
        return -1;

    /* The wheel count: how many wheels have their first column (w1, w2, ...). */
    int wheels = 0;
    char name[32], second[32];
    for (;;) {
        snprintf(name, sizeof name, wheel_headers[0], wheels + 1);
        if (csv_column(table, name) < 0)
            break;
        wheels++;
    }
    if (wheels < 3 || wheels > CSV_MAX_WHEELS) {
        snprintf(name, sizeof name, wheel_headers[0], 1);
        snprintf(second, sizeof second, wheel_headers[0], 2);
        set_error(err, err_size, "%s:1: %d wheel columns (%s, %s, ...), expected 3 to %d", file,
                  wheels, name, second, CSV_MAX_WHEELS);
        return -1;
    }
    layout->wheel_count = wheels;
    for (int i = 0; i < wheels; i++)
        if (find_wheel(table, file, i, layout, err, err_size) != 0)
            return -1;
    return 0;
}

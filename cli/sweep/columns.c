/* SPDX-License-Identifier: MIT */
/* The columns of the sweep CSV (columns.h). */
#include "sweep/columns.h"

#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "csv/numfmt.h"
#include "util/parse.h"

/* The metric columns, from the lists of include/omnisim/metrics.h: for each axis its
 * per-axis metrics (NAME_AXIS), for each wheel its per-wheel ones (NAMEWHEEL, from 1), then
 * the scalars (NAME). */
typedef struct {
    const char *name;
    int is_signed; /* the sign carries meaning: the best is the smallest magnitude */
} metric_kind;

#define SWEEP_METRIC_KIND(name, unit, is_signed) {#name, is_signed},
static const metric_kind per_axis[] = {OMNI_METRICS_PER_AXIS(SWEEP_METRIC_KIND)};
static const metric_kind per_wheel[] = {OMNI_METRICS_PER_WHEEL(SWEEP_METRIC_KIND)};
static const metric_kind scalars[] = {OMNI_METRICS_SCALARS(SWEEP_METRIC_KIND)};
#undef SWEEP_METRIC_KIND
#define SWEEP_COUNT(table) ((int)(sizeof table / sizeof table[0]))
#define SWEEP_MAX_METRICS (SWEEP_COUNT(per_axis) * OMNI_MAX_WHEELS + SWEEP_COUNT(per_wheel) * OMNI_MAX_WHEELS + \
                           SWEEP_COUNT(scalars))

static int metric_count(int axes, int wheels)
{
    return SWEEP_COUNT(per_axis) * axes + SWEEP_COUNT(per_wheel) * wheels + SWEEP_COUNT(scalars);
}

static const char *axis_name(const study *st, int j, char *buf, size_t size)
{
    static const char *const local[3] = {"vx", "vy", "omega"};
    if (st->frame == OMNI_FRAME_WHEELS)
        snprintf(buf, size, "w%d", j + 1);
    else
        snprintf(buf, size, "%s", local[j]);
    return buf;
}

/* Metric column names, in order, into names (each up to 64 bytes); returns how many. */
static int metric_names(const study *st, char names[][64])
{
    int n = 0;
    for (int j = 0; j < st->axes; j++) {
        char axis[16];
        axis_name(st, j, axis, sizeof axis);
        for (int k = 0; k < SWEEP_COUNT(per_axis); k++)
            snprintf(names[n++], 64, "%s_%s", per_axis[k].name, axis);
    }
    for (int i = 0; i < st->wheels; i++)
        for (int k = 0; k < SWEEP_COUNT(per_wheel); k++)
            snprintf(names[n++], 64, "%s%d", per_wheel[k].name, i + 1);
    for (int k = 0; k < SWEEP_COUNT(scalars); k++)
        snprintf(names[n++], 64, "%s", scalars[k].name);
    return n;
}

/* Metrics in column order. */
static int metric_values(const omni_metrics *r, double *v)
{
    int n = 0;
#define SWEEP_ARRAY_VALUE(name, unit, is_signed) v[n++] = omni_to_double(r->name[k]);
#define SWEEP_SCALAR_VALUE(name, unit, is_signed) v[n++] = omni_to_double(r->name);
    for (int k = 0; k < r->axes; k++) {
        OMNI_METRICS_PER_AXIS(SWEEP_ARRAY_VALUE)
    }
    for (int k = 0; k < r->wheels; k++) {
        OMNI_METRICS_PER_WHEEL(SWEEP_ARRAY_VALUE)
    }
    OMNI_METRICS_SCALARS(SWEEP_SCALAR_VALUE)
#undef SWEEP_ARRAY_VALUE
#undef SWEEP_SCALAR_VALUE
    return n;
}

int columns_signed_metric(const char *name)
{
    for (int k = 0; k < SWEEP_COUNT(per_axis); k++) {
        size_t len = strlen(per_axis[k].name);
        if (per_axis[k].is_signed && strncmp(name, per_axis[k].name, len) == 0 && name[len] == '_')
            return 1;
    }
    for (int k = 0; k < SWEEP_COUNT(per_wheel); k++) {
        size_t len = strlen(per_wheel[k].name);
        if (per_wheel[k].is_signed && strncmp(name, per_wheel[k].name, len) == 0 &&
            isdigit((unsigned char)name[len]))
            return 1;
    }
    for (int k = 0; k < SWEEP_COUNT(scalars); k++)
        if (scalars[k].is_signed && strcmp(name, scalars[k].name) == 0)
            return 1;
    return 0;
}

void columns_header(study *st)
{
    char names[SWEEP_MAX_METRICS][64];
    int n = metric_names(st, names);
    size_t used = (size_t)snprintf(st->header, sizeof st->header, "run");
    for (int j = 0; j < st->vary_count; j++)
        used += (size_t)snprintf(st->header + used, sizeof st->header - used, ",%s", st->vary[j].key);
    for (int k = 0; k < n; k++)
        used += (size_t)snprintf(st->header + used, sizeof st->header - used, ",%s", names[k]);
    snprintf(st->header + used, sizeof st->header - used, ",error");
}

/* Appends text to a row, dropping what a CSV field or a journal line cannot hold. */
static size_t append_clean(char *row, size_t used, size_t size, const char *text)
{
    for (; *text != '\0' && used + 1 < size; text++) {
        char c = *text;
        row[used++] = c == ',' ? ';' : (c == '\n' || c == '\r' || c == '\t' || c == '"') ? ' ' : c;
    }
    row[used] = '\0';
    return used;
}

void columns_format_row(const study *st, long run, const point_sets *ps, const omni_metrics *r, const char *error,
                        char *row, size_t size)
{
    size_t used = (size_t)snprintf(row, size, "%ld", run);
    for (int j = 0; j < st->vary_count; j++) {
        row[used++] = ',';
        used = append_clean(row, used, size, ps->value[j]);
    }
    int n = metric_count(st->axes, st->wheels);
    double v[SWEEP_MAX_METRICS];
    if (r != NULL)
        metric_values(r, v);
    for (int k = 0; k < n; k++) {
        char num[FORMAT_G9_MAX];
        if (r == NULL || isnan(v[k]))
            snprintf(num, sizeof num, "nan");
        else
            format_g9(num, v[k]);
        used += (size_t)snprintf(row + used, size - used, ",%s", num);
    }
    row[used++] = ',';
    row[used] = '\0';
    append_clean(row, used, size, error != NULL ? error : "");
}

int columns_field(const char *row, size_t column, char *buf, size_t size)
{
    const char *p = row;
    for (size_t k = 0; k < column; k++) {
        p = strchr(p, ',');
        if (p == NULL)
            return -1;
        p++;
    }
    size_t len = strcspn(p, ",");
    if (len >= size)
        len = size - 1;
    memcpy(buf, p, len);
    buf[len] = '\0';
    return 0;
}

long columns_index(const char *header, const char *name)
{
    long k = 0;
    for (const char *p = header;; k++) {
        size_t len = strcspn(p, ",");
        if (len == strlen(name) && strncmp(p, name, len) == 0)
            return k;
        if (p[len] == '\0')
            return -1;
        p += len + 1;
    }
}

size_t columns_count(const char *header)
{
    size_t n = 1;
    for (const char *p = header; *p; p++)
        n += *p == ',';
    return n;
}

int columns_key_count(const char *header)
{
    char first[64]; /* the first metric column, in either frame */
    snprintf(first, sizeof first, "%s_vx", per_axis[0].name);
    long c = columns_index(header, first);
    if (c < 0) {
        snprintf(first, sizeof first, "%s_w1", per_axis[0].name);
        c = columns_index(header, first);
    }
    return c < 1 ? 0 : (int)c - 1;
}

int columns_header_ok(const char *header)
{
    size_t n = columns_count(header), len = strlen(header);
    int keys = columns_key_count(header);
    return strncmp(header, "run,", 4) == 0 && len > 6 && strcmp(header + len - 6, ",error") == 0 && keys >= 1 &&
           (size_t)keys + 2 < n;
}

/* A metric as columns_format_row writes it: a number, nan or inf. */
static int metric_text_ok(const char *text, int *is_nan)
{
    double v;
    *is_nan = strcmp(text, "nan") == 0;
    return *is_nan || strcmp(text, "inf") == 0 || strcmp(text, "-inf") == 0 || parse_real(text, &v) == 0;
}

int columns_check_row(const char *header, const char *row, long *run, char *why, size_t why_size)
{
    size_t want = columns_count(header), have = columns_count(row);
    size_t keys = (size_t)columns_key_count(header);
    if (have != want) {
        snprintf(why, why_size, "%zu fields, the header has %zu", have, want);
        return -1;
    }
    char field[SWEEP_VALUE_MAX], name[SWEEP_KEY_MAX];
    columns_field(row, 0, field, sizeof field);
    char canonical[32];
    if (parse_long(field, 0, SWEEP_MAX_RUNS - 1, run) != 0 ||
        (snprintf(canonical, sizeof canonical, "%ld", *run), strcmp(canonical, field) != 0)) {
        snprintf(why, why_size, "run '%.40s': not a run number (0 to %d)", field, SWEEP_MAX_RUNS - 1);
        return -1;
    }
    for (size_t c = 1; c <= keys; c++) {
        columns_field(row, c, field, sizeof field);
        if (field[0] == '\0') {
            columns_field(header, c, name, sizeof name);
            snprintf(why, why_size, "run %ld: %s is empty", *run, name);
            return -1;
        }
    }
    int all_nan = 1;
    for (size_t c = keys + 1; c + 1 < want; c++) {
        int is_nan;
        columns_field(row, c, field, sizeof field);
        if (!metric_text_ok(field, &is_nan)) {
            columns_field(header, c, name, sizeof name);
            snprintf(why, why_size, "run %ld: %s = '%.40s': not a number", *run, name, field);
            return -1;
        }
        all_nan &= is_nan;
    }
    columns_field(row, want - 1, field, sizeof field);
    if (field[0] != '\0' && !all_nan) {
        snprintf(why, why_size, "run %ld: metrics beside the error '%.60s'", *run, field);
        return -1;
    }
    return 0;
}

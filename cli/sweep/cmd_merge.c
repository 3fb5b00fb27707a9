/* SPDX-License-Identifier: MIT */
/* `omnisim merge DIR... [-o DIR]` (docs/sweep.md): the NAME-sweep-K-of-N.csv of every shard
 * found in the folders, checked to be shards 1..N of one study, each once, and joined in run
 * order into NAME-sweep.csv, byte-identical to the CSV of the whole study. */
#include "sweep/sweep.h"

#include <ctype.h>
#include <dirent.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sweep/columns.h"
#include "sweep/report.h"
#include "sweep/study.h"
#include "util/files.h"
#include "util/message.h"
#include "util/options.h"
#include "util/parse.h"
#include "util/status.h"

#define MERGE_MAX_DIRS 256

typedef struct {
    char name[256];
    long k, n;
    char path[4400];
} shard_file;

typedef struct {
    const char *dirs[MERGE_MAX_DIRS];
    size_t dir_count;
    const char *out_dir, *objective;
    long best;
    int plots;
} merge_options;

/* A number of the file name: text[0..length) in [1, hi]; 0, or -1. */
static int name_number(const char *text, size_t length, long hi, long *out)
{
    char num[32];
    if (length == 0 || length >= sizeof num)
        return -1;
    memcpy(num, text, length);
    num[length] = '\0';
    return parse_long(num, 1, hi, out);
}

/* NAME-sweep-K-of-N.csv -> its parts; 1, or 0 when file is not one. */
static int parse_shard_name(const char *file, shard_file *s)
{
    size_t len = strlen(file);
    if (len < 4 || strcmp(file + len - 4, ".csv") != 0)
        return 0;
    const char *of = NULL;
    for (const char *p = strstr(file, "-of-"); p != NULL; p = strstr(p + 1, "-of-"))
        of = p;
    if (of == NULL || name_number(of + 4, (size_t)(file + len - 4 - (of + 4)), SWEEP_MAX_RUNS, &s->n) != 0)
        return 0;
    const char *dash = of;
    while (dash > file && isdigit((unsigned char)dash[-1]))
        dash--;
    if (dash == of || (size_t)(dash - file) < 7 || strncmp(dash - 7, "-sweep-", 7) != 0)
        return 0;
    if (name_number(dash, (size_t)(of - dash), s->n, &s->k) != 0)
        return 0;
    size_t name_len = (size_t)(dash - 7 - file);
    if (name_len == 0 || name_len >= sizeof s->name)
        return 0;
    memcpy(s->name, file, name_len);
    s->name[name_len] = '\0';
    return 1;
}

static int compare_shards(const void *a, const void *b)
{
    const shard_file *x = a, *y = b;
    int c = strcmp(x->name, y->name);
    return c != 0 ? c : (x->k < y->k ? -1 : (x->k > y->k));
}

/* Appends a copy of line to the growing array rows; 0, or -1 when out of memory. */
static int push_row(char ***rows, long *count, long *cap, const char *line)
{
    if (*count == *cap) {
        long ncap = *cap ? 2 * *cap : 1024;
        char **grown = realloc(*rows, (size_t)ncap * sizeof *grown);
        if (grown == NULL)
            return -1;
        *rows = grown;
        *cap = ncap;
    }
    if (((*rows)[*count] = strdup(line)) == NULL)
        return -1;
    (*count)++;
    return 0;
}

/* Reads a CSV into header and a growing array of row strings. */
static int read_rows(const char *path, char *header, size_t header_size, char ***rows, long *count, long *cap)
{
    FILE *f = fopen(path, "r");
    if (f == NULL)
        return usage_error("%s: cannot open: %s", path, strerror(errno));
    char *line = malloc(SWEEP_ROW_MAX + 64);
    if (line == NULL)
        return fclose(f), fail(EXIT_SIM_FAILED, "out of memory");
    int status = 0, first = 1;
    long lineno = 0;
    while (status == 0 && fgets(line, SWEEP_ROW_MAX + 64, f) != NULL) {
        lineno++;
        size_t len = strlen(line);
        if (len == 0 || line[len - 1] != '\n') {
            status = usage_error("%s:%ld: line cut short or too long", path, lineno);
            break;
        }
        line[len - 1] = '\0';
        if (len > 1 && line[len - 2] == '\r')
            line[len - 2] = '\0';
        char why[256];
        long run;
        if (first) {
            if (!columns_header_ok(line) || strlen(line) >= header_size)
                status = usage_error("%s:%ld: not the header of a sweep CSV (run,KEY...,METRIC...,error)", path,
                                     lineno);
            snprintf(header, header_size, "%s", line);
            first = 0;
        } else if (columns_check_row(header, line, &run, why, sizeof why) != 0) {
            status = usage_error("%s:%ld: bad row: %s", path, lineno, why);
        } else if (push_row(rows, count, cap, line) != 0) {
            status = fail(EXIT_SIM_FAILED, "out of memory");
        }
    }
    if (status == 0 && first)
        status = usage_error("%s: empty (no header)", path);
    free(line);
    fclose(f);
    return status;
}

static int compare_rows(const void *a, const void *b)
{
    long x = strtol(*(char *const *)a, NULL, 10), y = strtol(*(char *const *)b, NULL, 10);
    return x < y ? -1 : (x > y);
}

/* The shards of one study are 1..N of one split, each once. */
static int check_group(const shard_file *group, size_t count)
{
    const char *name = group[0].name;
    long n = group[0].n;
    for (size_t k = 0; k < count; k++)
        if (group[k].n != n)
            return usage_error("%s: shards of different splits (%s and %s)", name, group[0].path, group[k].path);
    for (size_t k = 1; k < count; k++)
        if (group[k].k == group[k - 1].k)
            return usage_error("%s: shard %ld of %ld found twice (%s and %s)", name, group[k].k, n,
                               group[k - 1].path, group[k].path);
    if ((long)count == n)
        return 0;
    char missing[1024] = "";
    size_t used = 0;
    for (long want = 1, k = 0; want <= n && used + 24 < sizeof missing; want++) {
        if ((size_t)k < count && group[k].k == want) {
            k++;
            continue;
        }
        used += (size_t)snprintf(missing + used, sizeof missing - used, "%s%ld", used ? ", " : "", want);
    }
    return usage_error("%s: shards %s of %ld missing (not finished, or in a folder not named)", name, missing, n);
}

/* Every shard's rows into rows, checked: the same columns, each run in its shard, runs 0..R-1
 * exactly once; sorted in run order. */
static int read_group(const shard_file *group, size_t count, char *header, size_t header_size, char ***rows,
                      long *row_count)
{
    char shard_header[SWEEP_ROW_MAX];
    long cap = 0, n = group[0].n;
    int status = 0;
    for (size_t k = 0; k < count && status == 0; k++) {
        long before = *row_count;
        status = read_rows(group[k].path, shard_header, sizeof shard_header, rows, row_count, &cap);
        if (status != 0)
            break;
        if (k == 0)
            snprintf(header, header_size, "%s", shard_header);
        else if (strcmp(shard_header, header) != 0)
            status = usage_error("%s: its columns differ from %s's: not the same study", group[k].path,
                                 group[0].path);
        for (long r = before; r < *row_count && status == 0; r++) {
            long run = strtol((*rows)[r], NULL, 10);
            if (run % n != group[k].k - 1)
                status = usage_error("%s:%ld: run %ld does not belong to shard %ld of %ld", group[k].path,
                                     r - before + 2, run, group[k].k, n);
        }
    }
    if (status != 0)
        return status;
    qsort(*rows, (size_t)*row_count, sizeof **rows, compare_rows);
    for (long r = 0; r < *row_count; r++)
        if (strtol((*rows)[r], NULL, 10) != r)
            return usage_error("%s: the shards do not hold runs 0 to %ld exactly once (run %ld)", group[0].name,
                               *row_count - 1, r);
    return 0;
}

/* The merged CSV written, and with --objective the best runs and the plot. */
static int write_group(const shard_file *group, const merge_options *o, const char *header, char *const *rows,
                       long row_count)
{
    const char *name = group[0].name;
    char path[4400], err[SWEEP_ERR_MAX];
    snprintf(path, sizeof path, "%s/%s-sweep.csv", o->out_dir, name);
    if (make_dirs(o->out_dir) != 0)
        return fail(EXIT_SIM_FAILED, "%s: cannot create the output folder: %s", o->out_dir, strerror(errno));
    if (report_write_csv(path, header, rows, row_count, err, sizeof err) != 0)
        return fail(EXIT_SIM_FAILED, "%s", err);
    printf("%s: %ld runs from %ld shards\n  wrote %s\n", name, row_count, group[0].n, path);
    if (o->objective == NULL)
        return 0;
    long c = columns_index(header, o->objective);
    if (c <= columns_key_count(header) || (size_t)c + 1 >= columns_count(header))
        return usage_error("--objective %s: not a metric of %s", o->objective, path);
    report_best(header, rows, row_count, o->objective, o->best);
    char stem[300];
    snprintf(stem, sizeof stem, "%s-sweep", name);
    if (o->plots && report_plot(o->out_dir, stem, header, rows, row_count, o->objective) != 0)
        return EXIT_SIM_FAILED;
    return 0;
}

static int merge_group(const shard_file *group, size_t count, const merge_options *o)
{
    int status = check_group(group, count);
    if (status != 0)
        return status;
    char header[SWEEP_ROW_MAX];
    char **rows = NULL;
    long row_count = 0;
    status = read_group(group, count, header, sizeof header, &rows, &row_count);
    if (status == 0)
        status = write_group(group, o, header, rows, row_count);
    for (long r = 0; r < row_count; r++)
        free(rows[r]);
    free(rows);
    return status;
}

/* ---- the options and the folders ---------------------------------------------------------- */

enum { OPT_OUT = 1, OPT_OBJECTIVE, OPT_BEST, OPT_NO_PLOTS };

static const cli_option merge_option_table[] = {
    {"-o", NULL, OPT_OUT, 1},
    {"--objective", NULL, OPT_OBJECTIVE, 1},
    {"--best", NULL, OPT_BEST, 1},
    {"--no-plots", NULL, OPT_NO_PLOTS, 0},
    {NULL, NULL, 0, 0},
};

/* Returns 0, EXIT_BAD_INPUT after the message, or -1 when the usage was asked for. */
static int parse_merge_args(merge_options *o, int argc, char **argv)
{
    option_reader r;
    option_reader_init(&r, argc, argv, "merge", merge_usage);
    const char *value;
    for (int id; (id = option_next(&r, merge_option_table, &value)) != OPTION_END;) {
        if (id == OPTION_HELP)
            return -1;
        if (id == OPTION_ERROR)
            return EXIT_BAD_INPUT;
        if (id == OPT_OUT)
            o->out_dir = value;
        else if (id == OPT_OBJECTIVE)
            o->objective = value;
        else if (id == OPT_BEST && parse_long(value, 1, SWEEP_MAX_RUNS, &o->best) != 0)
            return usage_error("--best %s: must be a whole number >= 1", value);
        else if (id == OPT_NO_PLOTS)
            o->plots = 0;
        else if (id == OPTION_POSITIONAL && o->dir_count == MERGE_MAX_DIRS)
            return usage_error("more than %d folders", MERGE_MAX_DIRS);
        else if (id == OPTION_POSITIONAL)
            o->dirs[o->dir_count++] = value;
    }
    if (o->dir_count == 0)
        return usage_error("merge needs the folders of the shards\n%s", merge_usage);
    if (o->out_dir == NULL)
        o->out_dir = o->dirs[0];
    return 0;
}

/* The shard outputs of folder dir appended to *files. */
static int find_shards(const char *dir_path, shard_file **files, size_t *count, size_t *cap)
{
    DIR *dir = opendir(dir_path);
    if (dir == NULL)
        return usage_error("%s: cannot open: %s", dir_path, strerror(errno));
    int status = 0;
    for (struct dirent *e; status == 0 && (e = readdir(dir)) != NULL;) {
        shard_file s;
        if (e->d_name[0] == '.' || !parse_shard_name(e->d_name, &s))
            continue;
        if (*count == *cap) {
            size_t ncap = *cap ? 2 * *cap : 64;
            shard_file *grown = realloc(*files, ncap * sizeof *grown);
            if (grown == NULL) {
                status = fail(EXIT_SIM_FAILED, "out of memory");
                break;
            }
            *files = grown;
            *cap = ncap;
        }
        snprintf(s.path, sizeof s.path, "%s/%s", dir_path, e->d_name);
        (*files)[(*count)++] = s;
    }
    closedir(dir);
    return status;
}

int cmd_merge(int argc, char **argv)
{
    merge_options o;
    memset(&o, 0, sizeof o);
    o.best = SWEEP_BEST_DEFAULT;
    o.plots = 1;
    int status = parse_merge_args(&o, argc, argv);
    if (status != 0)
        return status < 0 ? EXIT_DONE : status;
    shard_file *files = NULL;
    size_t count = 0, cap = 0;
    for (size_t d = 0; d < o.dir_count && status == 0; d++)
        status = find_shards(o.dirs[d], &files, &count, &cap);
    if (status == 0 && count == 0)
        status = usage_error("no shard outputs (NAME-sweep-K-of-N.csv) in the folders given");
    if (status == 0)
        qsort(files, count, sizeof *files, compare_shards);
    for (size_t start = 0; start < count && status == 0;) {
        size_t end = start + 1;
        while (end < count && strcmp(files[end].name, files[start].name) == 0)
            end++;
        status = merge_group(files + start, end - start, &o);
        start = end;
    }
    free(files);
    return status;
}

/* SPDX-License-Identifier: MIT */
/* DIR/NAME-fit.ini (report.h): the scenario file as the user wrote it, line by line, with the
 * fitted values written into their keys, so that comments and layout survive. */
#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fit/report.h"
#include "fit/simulate.h"
#include "util/files.h"
#include "util/message.h"

#define MAX_ITEMS (64 + FIT_MAX_FREE + 1)
#define MAX_SECTIONS_COUNTED 256

typedef struct {
    char section[64];
    char key[64];
    char value[128];
    int written;
} item;

typedef struct {
    item items[MAX_ITEMS];
    size_t count;
    int replace_commands; /* the log's commands replace [command]'s */
    int commands_written;
} edit;

/* "section.key=value" into an item, as the loader splits a --set (at the first dot; wheel.2.normal:
 * section wheel.2; command.1.5: section command, key 1.5), replacing an earlier item of the key. */
static void add_item(edit *e, const char *set)
{
    const char *eq = strchr(set, '=');
    if (eq == NULL || e->count >= MAX_ITEMS)
        return;
    char name[60];
    if ((size_t)(eq - set) >= sizeof name)
        return;
    snprintf(name, sizeof name, "%.*s", (int)(eq - set), set);
    for (size_t len = strlen(name); len > 0 && isspace((unsigned char)name[len - 1]);)
        name[--len] = '\0';
    char *dot = strchr(name, '.');
    if (dot != NULL && strncmp(name, "wheel.", 6) == 0 && isdigit((unsigned char)name[6]))
        dot = strchr(name + 6, '.');
    if (dot == NULL)
        return;
    *dot = '\0';
    const char *value = eq + 1;
    while (isspace((unsigned char)*value))
        value++;
    item it;
    memset(&it, 0, sizeof it);
    snprintf(it.section, sizeof it.section, "%s", name);
    snprintf(it.key, sizeof it.key, "%s", dot + 1);
    snprintf(it.value, sizeof it.value, "%s", value);
    for (size_t k = 0; k < e->count; k++)
        if (strcmp(e->items[k].section, it.section) == 0 && strcmp(e->items[k].key, it.key) == 0) {
            e->items[k] = it;
            return;
        }
    e->items[e->count++] = it;
}

static const char *trim_start(const char *s)
{
    while (*s == ' ' || *s == '\t')
        s++;
    return s;
}

/* The fewest digits that read back as v. */
static void write_exact(FILE *out, double v)
{
    char text[40];
    for (int digits = 9; digits <= 17; digits++) {
        snprintf(text, sizeof text, "%.*g", digits, v);
        const double back = strtod(text, NULL);
        if (!(back < v) && !(back > v))
            break;
    }
    fputs(text, out);
}

/* The log's commands, as [command] lines: the frame, zero until the log's first (as the fit
 * drove), then a line where the command changes, each with a value per wheel (or vx vy omega). */
static void write_commands(const fit_log *log, int wheels, FILE *out)
{
    static const char *const frames[] = {"", "local", "wheels", "voltage"};
    fprintf(out, "; the commands of %s\nframe = %s\n", path_base(log->path), frames[log->command_kind]);
    const int used = log->command_kind == FIT_COMMAND_LOCAL ? 3 : wheels;
    if (log->commands[0].t > 0.0) {
        fputs("0 =", out);
        for (int i = 0; i < used; i++)
            fputs(" 0", out);
        fputc('\n', out);
    }
    for (size_t c = 0; c < log->command_count; c++) {
        if (c > 0 && memcmp(log->commands[c].value, log->commands[c - 1].value, sizeof log->commands[c].value) == 0)
            continue;
        write_exact(out, log->commands[c].t);
        fputs(" =", out);
        for (int i = 0; i < used; i++) {
            fputc(' ', out);
            write_exact(out, log->commands[c].value[i]);
        }
        fputc('\n', out);
    }
}

/* The items of section not yet written (at the end of the section, or of the file). */
static void flush_section(edit *e, const fit_log *log, int wheels, const char *section, FILE *out)
{
    for (size_t k = 0; k < e->count; k++)
        if (!e->items[k].written && strcmp(e->items[k].section, section) == 0) {
            fprintf(out, "%s = %s\n", e->items[k].key, e->items[k].value);
            e->items[k].written = 1;
        }
    if (e->replace_commands && !e->commands_written && strcmp(section, "command") == 0) {
        write_commands(log, wheels, out);
        e->commands_written = 1;
    }
}

/* A key line of the file: its key (trimmed) into key; 0 if the line is none. */
static int key_of(const char *line, char *key, size_t size)
{
    const char *p = trim_start(line);
    if (*p == ';' || *p == '#' || *p == '[' || *p == '\0' || *p == '\n')
        return 0;
    size_t len = strcspn(p, "=:");
    if (p[len] == '\0')
        return 0;
    while (len > 0 && isspace((unsigned char)p[len - 1]))
        len--;
    snprintf(key, size, "%.*s", (int)len, p);
    return 1;
}

/* How often each [section] appears: a key the file lacks goes at the end of its last one (a
 * key in an earlier one would be given twice if a later one has it). */
typedef struct {
    char name[MAX_SECTIONS_COUNTED][64];
    int total[MAX_SECTIONS_COUNTED], seen[MAX_SECTIONS_COUNTED];
    int count;
} section_counts;

static void section_name(const char *p, char *name, size_t size)
{
    size_t n = strcspn(p + 1, "]\n");
    snprintf(name, size, "%.*s", (int)(n < size ? n : size - 1), p + 1);
    char *s = name + strlen(name);
    while (s > name && isspace((unsigned char)s[-1]))
        *--s = '\0';
    const char *start = trim_start(name);
    memmove(name, start, strlen(start) + 1);
}

static int section_index(section_counts *c, const char *name)
{
    for (int k = 0; k < c->count; k++)
        if (strcmp(c->name[k], name) == 0)
            return k;
    if (c->count == MAX_SECTIONS_COUNTED)
        return -1;
    snprintf(c->name[c->count], sizeof c->name[0], "%s", name);
    c->total[c->count] = c->seen[c->count] = 0;
    return c->count++;
}

static void count_sections(const char *text, const char *end, section_counts *c)
{
    c->count = 0;
    while (text < end) {
        const char *nl = memchr(text, '\n', (size_t)(end - text));
        const char *p = trim_start(text);
        if (p < end && *p == '[') {
            char name[64];
            section_name(p, name, sizeof name);
            int k = section_index(c, name);
            if (k >= 0)
                c->total[k]++;
        }
        text = nl != NULL ? nl + 1 : end;
    }
}

/* Leaving an occurrence of section: whether it was the last (the file's start, "", is one). */
static int last_occurrence(section_counts *c, const char *section)
{
    if (section[0] == '\0')
        return 1;
    int k = section_index(c, section);
    return k < 0 || ++c->seen[k] >= c->total[k];
}

/* The number of log command changes (what [command] would hold). */
static size_t command_changes(const fit_log *log)
{
    size_t changes = 0;
    for (size_t c = 0; c < log->command_count; c++)
        changes += c == 0 || memcmp(log->commands[c].value, log->commands[c - 1].value,
                                    sizeof log->commands[c].value) != 0;
    return changes;
}

int fit_write_scenario(const fit_problem *pb, const fit_result *res, const char *path, char *err,
                       size_t err_size)
{
    edit *e = calloc(1, sizeof *e);
    if (e == NULL) {
        set_error(err, err_size, "%s: out of memory", path);
        return -1;
    }
    const fit_log *log = &pb->log;
    for (size_t k = 0; k < pb->set_count; k++)
        add_item(e, pb->sets[k]);
    for (size_t k = 0; k < res->n; k++) {
        char set[FIT_NAME_MAX + 40];
        fit_set_string(pb, k, res->value[k], set, sizeof set);
        add_item(e, set);
    }
    char duration[64];
    const double t_end = (double)log->steps * pb->dt;
    snprintf(duration, sizeof duration, "sim.duration=%.17g", t_end);
    if (t_end > pb->duration + 1e-9)
        add_item(e, duration);
    e->replace_commands = log->kind == FIT_LOG_CSV && log->command_count > 0;
    if (e->replace_commands && command_changes(log) > SCENARIO_MAX_EVENTS) {
        fprintf(stderr, "omnisim: warning: the log's %zu command changes are more than a scenario holds (%d): %s keeps "
                        "the scenario's commands\n",
                command_changes(log), SCENARIO_MAX_EVENTS, path);
        e->replace_commands = 0;
    }

    atomic_file a;
    if (atomic_open(&a, path, err, err_size) != 0) {
        free(e);
        return -1;
    }
    FILE *out = a.file;
    fprintf(out, "; %s fitted by omnisim fit to %s (chi-square per degree of freedom %.4g):\n",
            path_base(pb->scenario_path), path_base(log->path), res->chi2_dof);
    for (size_t k = 0; k < res->n; k++)
        fprintf(out, ";   %s = %.9g +- %.3g (95 %%: %.9g to %.9g)%s\n", pb->free[k].key, res->value[k],
                res->std_error[k], res->ci_low[k], res->ci_high[k], res->flags[k] ? " (see the fit's warnings)" : "");
    if (log->kind == FIT_LOG_CANDUMP)
        fprintf(out, "; (the log's commands came over CAN: serve this scenario and replay them, as with canplayer,\n"
                     ";  to drive it as the log was; its [command] lines are the scenario's)\n");
    fputc('\n', out);

    char section[64] = "";
    const char *text = pb->scenario_text, *end = text + pb->scenario_size;
    if (end - text >= 3 && memcmp(text, "\xef\xbb\xbf", 3) == 0) /* a byte-order mark: the header comes first */
        text += 3;
    section_counts counts;
    count_sections(text, end, &counts);
    while (text < end) {
        const char *nl = memchr(text, '\n', (size_t)(end - text));
        const size_t len = nl != NULL ? (size_t)(nl - text) + 1 : (size_t)(end - text);
        char line[1024];
        snprintf(line, sizeof line, "%.*s", (int)(len < sizeof line - 1 ? len : sizeof line - 2), text);
        if (line[strlen(line) - 1] != '\n')
            strcat(line, "\n");
        text += len;
        const char *p = trim_start(line);
        char key[64];
        if (*p == '[') {
            if (last_occurrence(&counts, section))
                flush_section(e, log, pb->wheels, section, out);
            section_name(p, section, sizeof section);
            fputs(line, out);
            continue;
        }
        if (!key_of(line, key, sizeof key)) {
            fputs(line, out);
            continue;
        }
        if (e->replace_commands && strcmp(section, "command") == 0 && strcmp(key, "accel_limit") != 0)
            continue; /* the log's commands replace these, and the frame */
        item *match = NULL;
        for (size_t k = 0; k < e->count; k++)
            if (strcmp(e->items[k].section, section) == 0 && strcmp(e->items[k].key, key) == 0)
                match = &e->items[k];
        if (match == NULL) {
            fputs(line, out);
            continue;
        }
        const char *comment = strstr(line, " ;"), *hash = strstr(line, " #");
        if (comment == NULL || (hash != NULL && hash < comment))
            comment = hash;
        fprintf(out, "%s = %s%s", key, match->value, comment != NULL ? comment : "\n");
        match->written = 1;
    }
    flush_section(e, log, pb->wheels, section, out);
    for (size_t k = 0; k < e->count; k++) /* keys of sections the file does not have */
        if (!e->items[k].written) {
            fprintf(out, "\n[%s]\n", e->items[k].section);
            flush_section(e, log, pb->wheels, e->items[k].section, out);
        }
    if (e->replace_commands && !e->commands_written) {
        fputs("\n[command]\n", out);
        write_commands(log, pb->wheels, out);
    }
    free(e);
    return atomic_commit(&a, err, err_size);
}

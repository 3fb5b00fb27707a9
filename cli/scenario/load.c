/* SPDX-License-Identifier: MIT */
/* Scenario files: inih reads the INI text into entries, with FILE:LINE for
 * each; --set options are entries too; resolve.c makes the scenario of them. */
#include <ctype.h>
#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <sys/stat.h>

#include <ini.h>

#include "scenario/loader.h"
#include "util/files.h"

/* Length of a valid UTF-8 sequence at s (of at most n bytes), or 0. */
static size_t utf8_length(const unsigned char *s, size_t n)
{
    size_t len = s[0] < 0x80 ? 1 : s[0] >= 0xc2 && s[0] <= 0xdf ? 2 : s[0] >= 0xe0 && s[0] <= 0xef ? 3
                                  : s[0] >= 0xf0 && s[0] <= 0xf4 ? 4 : 0;
    if (len == 0 || len > n)
        return 0;
    for (size_t k = 1; k < len; k++)
        if ((s[k] & 0xc0) != 0x80)
            return 0;
    if ((s[0] == 0xe0 && s[1] < 0xa0) || (s[0] == 0xed && s[1] > 0x9f) || /* overlong, surrogates */
        (s[0] == 0xf0 && s[1] < 0x90) || (s[0] == 0xf4 && s[1] > 0x8f))   /* overlong, > U+10FFFF */
        return 0;
    return len;
}

/* Where a line's comment starts: '#' anywhere, ';' first or after a blank
 * (inih's inline comments), or the end. */
static size_t comment_start(const char *line, size_t len)
{
    size_t lead = strspn(line, " \t");
    for (size_t k = 0; k < len; k++)
        if (line[k] == '#' || (line[k] == ';' && (k == lead || line[k - 1] == ' ' || line[k - 1] == '\t')))
            return k;
    return len;
}

/* A [section] header: the whole line (before a comment), a name inih keeps
 * whole, recorded once for check_sections (a header without keys reaches no
 * handler). Returns 0, or -1 after failf. */
static int read_header(loader *ld, const char *text, size_t len, const entry *here)
{
    const char *close = memchr(text, ']', len);
    if (close == NULL)
        return failf(ld, here, "'[' without ']': expected a [section] header");
    for (const char *c = close + 1; c < text + len; c++)
        if (*c != ' ' && *c != '\t')
            return failf(ld, here, "text after the section header [%.*s]", (int)(close - text - 1), text + 1);
    /* inih strips blanks inside the brackets too */
    const char *name = text + 1;
    while (name < close && (*name == ' ' || *name == '\t'))
        name++;
    size_t name_len = (size_t)(close - name);
    while (name_len > 0 && (name[name_len - 1] == ' ' || name[name_len - 1] == '\t'))
        name_len--;
    if (name_len > SECTION_NAME_MAX)
        return failf(ld, here, "section name longer than %d characters", SECTION_NAME_MAX);
    for (size_t k = 0; k < ld->section_count; k++)
        if (strlen(ld->sections[k]) == name_len && memcmp(ld->sections[k], name, name_len) == 0)
            return 0;
    if (ld->section_count == MAX_SECTIONS)
        return failf(ld, here, "more than %d different [sections]", MAX_SECTIONS);
    memcpy(ld->sections[ld->section_count], name, name_len);
    ld->sections[ld->section_count][name_len] = '\0';
    ld->section_lines[ld->section_count++] = ld->line;
    return 0;
}

/* Line reader for inih: counts lines (inih's handler has no line number in
 * Debian's build), reads byte by byte so that a NUL is seen, and checks what
 * inih would pass over: the text is UTF-8 (a BOM first is dropped, CRLF is a
 * line end), no control bytes outside comments, no overlong line, headers
 * whole, every other line a comment or key = value. It hands inih the line
 * without blanks in front (no continuation lines: an indented line is an
 * ordinary line) and without its comment. The first error ends the reading. */
static char *read_line(char *str, int num, void *stream)
{
    loader *ld = stream;
    if (ld->failed)
        return NULL;
    const size_t max = (size_t)num - 2; /* room for '\n' and '\0' */
    size_t len = 0;
    int c, too_long = 0;
    while ((c = getc(ld->file)) != EOF && c != '\n' && c != '\0') {
        if (len == max + 1) {
            too_long = 1;
            break;
        }
        str[len++] = (char)c;
    }
    if (c == EOF && len == 0)
        return NULL;
    ld->line++;
    entry here = {{0}, {0}, {0}, ld->line, NULL, 0};
    if (c == '\0')
        return failf(ld, &here, "NUL byte: not a text file"), NULL;
    if (!too_long && len > 0 && str[len - 1] == '\r')
        len--; /* CRLF (the check below sees a CR anywhere else) */
    if (too_long || len > max)
        return failf(ld, &here, "line too long (at most %zu characters)", max), NULL;
    str[len] = '\0';
    size_t skip = 0;
    if (ld->line == 1 && strncmp(str, "\xef\xbb\xbf", 3) == 0)
        skip = 3; /* a byte-order mark */
    size_t comment = comment_start(str + skip, len - skip) + skip;
    for (size_t k = skip; k < len;) {
        size_t n = utf8_length((const unsigned char *)str + k, len - k);
        if (n == 0)
            return failf(ld, &here, "not UTF-8 text (byte %zu)", k + 1), NULL;
        if (k < comment && n == 1 && ((unsigned char)str[k] < 0x20 || str[k] == 0x7f) && str[k] != '\t')
            return failf(ld, &here, "control character 0x%02x (byte %zu)", (unsigned)str[k], k + 1), NULL;
        k += n;
    }
    size_t lead = skip + strspn(str + skip, " \t");
    size_t end = comment;
    while (end > lead && (str[end - 1] == ' ' || str[end - 1] == '\t'))
        end--;
    if (end > lead && str[lead] == '[' && read_header(ld, str + lead, end - lead, &here) != 0)
        return NULL;
    if (end > lead && str[lead] != '[' && memchr(str + lead, '=', end - lead) == NULL &&
        memchr(str + lead, ':', end - lead) == NULL)
        return failf(ld, &here, "syntax error: expected [section], key = value, or a comment"), NULL;
    memmove(str, str + lead, end - lead);
    str[end - lead] = '\n';
    str[end - lead + 1] = '\0';
    return str;
}

static int on_key(void *user, const char *section, const char *name, const char *value)
{
    loader *ld = user;
    if (ld->failed)
        return 0;
    if (section[0] == '\0') {
        entry probe = {{0}, {0}, {0}, ld->line, NULL, 0};
        failf(ld, &probe, "key '%s' before any [section]", name);
        return 0;
    }
    return add_entry(ld, section, name, value, ld->line, NULL) == 0;
}

/* After "NAME." at p: the end of "N." (wheel.N., robot.N.), or NULL. */
static const char *after_number(const char *p, const char *eq)
{
    if (!isdigit((unsigned char)*p))
        return NULL;
    while (isdigit((unsigned char)*p))
        p++;
    return *p == '.' && p < eq ? p + 1 : NULL;
}

/* The key of a --set of robot K's sections at p, after "robot.K.": past
 * "wheel.N." or one of robot K's own sections' names and its dot. */
static const char *robot_key_start(const char *p, const char *eq)
{
    if (strncmp(p, "wheel.", 6) == 0 && after_number(p + 6, eq) != NULL)
        return after_number(p + 6, eq);
    for (size_t k = 0; team_robot_sections[k] != NULL; k++) {
        size_t len = strlen(team_robot_sections[k]);
        if (strncmp(p, team_robot_sections[k], len) == 0 && p[len] == '.' && p + len + 1 < eq)
            return p + len + 1;
    }
    return p;
}

/* "section.key=value" (wheel.2.normal=48, command.1.5=2 0 0, robot.2.x=1.5,
 * robot.2.wheel.1.radius=0.06, robot.2.command.0.5=1 0 0) into its parts. */
static int split_set(const char *arg, char *section, char *key, const char **value)
{
    const char *eq = strchr(arg, '=');
    const char *dot = strchr(arg, '.');
    if (eq == NULL || dot == NULL || dot > eq || dot == arg)
        return 0;
    size_t slen = (size_t)(dot - arg);
    const char *key_start = dot + 1;
    if (slen == 5 && (strncmp(arg, "wheel", 5) == 0 || strncmp(arg, "robot", 5) == 0) &&
        isdigit((unsigned char)*key_start)) {
        const char *after = after_number(key_start, eq);
        if (after == NULL)
            return 0;
        key_start = arg[0] == 'r' ? robot_key_start(after, eq) : after;
        slen = (size_t)(key_start - 1 - arg);
    }
    size_t klen = (size_t)(eq - key_start);
    if (slen >= SECTION_SIZE || klen == 0 || klen >= KEY_SIZE)
        return 0;
    memcpy(section, arg, slen);
    section[slen] = '\0';
    memcpy(key, key_start, klen);
    key[klen] = '\0';
    /* Trim blanks around the key and value, as the INI parser does. */
    while (klen > 0 && isspace((unsigned char)key[klen - 1]))
        key[--klen] = '\0';
    *value = eq + 1;
    while (isspace((unsigned char)**value))
        (*value)++;
    return 1;
}

/* Reads the open file (closed here) into ld's entries: 0, or -1 after failf. */
static int read_file(loader *ld, const char *path, FILE *file, char *err, size_t err_size)
{
    static const loader empty;
    *ld = empty;
    ld->path = path;
    ld->err = err;
    ld->err_size = err_size;
    ld->file = file;
    int rc = ini_parse_stream(read_line, ld, on_key, ld);
    int read_error = ferror(ld->file);
    fclose(ld->file);
    ld->file = NULL;
    if (!ld->failed && read_error)
        failf(ld, NULL, "read error");
    if (!ld->failed && rc > 0) {
        entry probe = {{0}, {0}, {0}, rc, NULL, 0};
        failf(ld, &probe, "syntax error: expected [section], key = value, or a comment");
    }
    return ld->failed ? -1 : 0;
}

/* The --set strings into the file's entries in ld, and all of them resolved
 * into sc, or a team into ts (NULL: the caller takes one robot, and a team is
 * an error); ld's memory freed. */
static int finish_load(loader *ld, scenario *sc, team_scenario *ts, const char *const *sets, size_t set_count)
{
    for (size_t k = 0; k < set_count && !ld->failed; k++) {
        char section[SECTION_SIZE], key[KEY_SIZE];
        const char *value;
        entry probe = {{0}, {0}, {0}, 0, sets[k], 0};
        if (!split_set(sets[k], section, key, &value))
            failf(ld, &probe, "expected SECTION.KEY=VALUE (e.g. wheel.2.normal=48)");
        else
            add_entry(ld, section, key, value, 0, sets[k]);
    }
    ld->team = !ld->failed && section_given(ld, "team");
    if (!ld->failed && ld->team && ts == NULL)
        refuse_team(ld);
    else if (!ld->failed && ld->team)
        resolve_team(ld, ts);
    else if (!ld->failed)
        resolve(ld, sc);
    free(ld->entries);
    free(ld->slots);
    return ld->failed ? -1 : 0;
}

/* Reads the open file (closed here) and the --set strings into sc, or a team
 * into ts (NULL: the caller takes one robot, and a team is an error). */
static int load_from(scenario *sc, team_scenario *ts, const char *path, FILE *file, const char *const *sets,
                     size_t set_count, char *err, size_t err_size)
{
    loader ld;
    if (read_file(&ld, path, file, err, err_size) != 0) {
        free(ld.entries);
        free(ld.slots);
        return -1;
    }
    return finish_load(&ld, sc, ts, sets, set_count);
}

static void start_scenario(scenario *sc, const char *path, char *err)
{
    err[0] = '\0';
    memset(sc, 0, offsetof(scenario, command));
    snprintf(sc->path, sizeof sc->path, "%s", path);
    path_stem(path, sc->name, sizeof sc->name);
    scenario_keys_default(sc);
}

/* The file at path opened for reading, or NULL with the reason in err. */
static FILE *open_scenario(const char *path, char *err, size_t err_size)
{
    struct stat st;
    FILE *file = fopen(path, "r");
    if (file == NULL || fstat(fileno(file), &st) != 0 || !S_ISREG(st.st_mode)) {
        snprintf(err, err_size, "%s: cannot open: %s", path, file == NULL ? strerror(errno) : "not a regular file");
        if (file != NULL)
            fclose(file);
        return NULL;
    }
    return file;
}

int scenario_load(scenario *sc, const char *path, const char *const *sets, size_t set_count, char *err,
                  size_t err_size)
{
    start_scenario(sc, path, err);
    FILE *file = open_scenario(path, err, err_size);
    return file == NULL ? -1 : load_from(sc, NULL, path, file, sets, set_count, err, err_size);
}

int team_scenario_load(team_scenario *ts, const char *path, const char *const *sets, size_t set_count, char *err,
                       size_t err_size)
{
    start_scenario(&ts->sc, path, err);
    memset(&ts->robots, 0, sizeof *ts - offsetof(team_scenario, robots));
    FILE *file = open_scenario(path, err, err_size);
    return file == NULL ? -1 : load_from(&ts->sc, ts, path, file, sets, set_count, err, err_size);
}

void team_scenario_free(team_scenario *ts)
{
    for (size_t k = 0; k < OMNI_TEAM_MAX_ROBOTS + 1; k++)
        for (size_t kind = 0; kind < SCHEDULE_KINDS; kind++) {
            free(ts->list[k][kind].event);
            ts->list[k][kind].event = NULL;
        }
}

int scenario_load_text(scenario *sc, const char *path, const char *text, size_t size, const char *const *sets,
                       size_t set_count, char *err, size_t err_size)
{
    start_scenario(sc, path, err);
    static const char nothing[1] = "";
    /* fmemopen of an empty buffer fails on some C libraries: an empty file reads as "" */
    FILE *file = fmemopen((void *)(size > 0 ? text : nothing), size > 0 ? size : 1, "r");
    if (file == NULL) {
        snprintf(err, err_size, "%s: cannot read: %s", path, strerror(errno));
        return -1;
    }
    if (size == 0)
        (void)getc(file);
    return load_from(sc, NULL, path, file, sets, set_count, err, err_size);
}

/* The file's entries as read, copied for each load (resolving marks them used). */
struct scenario_source {
    char path[4096];
    loader ld;
};

scenario_source *scenario_source_read(const char *path, char *err, size_t err_size)
{
    err[0] = '\0';
    scenario_source *src = malloc(sizeof *src);
    if (src == NULL) {
        snprintf(err, err_size, "%s: out of memory", path);
        return NULL;
    }
    snprintf(src->path, sizeof src->path, "%s", path);
    FILE *file = open_scenario(src->path, err, err_size);
    if (file == NULL || read_file(&src->ld, src->path, file, err, err_size) != 0) {
        if (file != NULL)
            scenario_source_free(src);
        else
            free(src);
        return NULL;
    }
    src->ld.err = NULL;
    src->ld.err_size = 0;
    return src;
}

int scenario_source_load(scenario *sc, const scenario_source *src, const char *const *sets, size_t set_count,
                         char *err, size_t err_size)
{
    start_scenario(sc, src->path, err);
    loader *ld = malloc(sizeof *ld); /* (17 kB: its sections' names) */
    if (ld == NULL) {
        snprintf(err, err_size, "%s: out of memory", src->path);
        return -1;
    }
    /* (the fields and the sections in use: the names of 256 are 16 kB) */
    memcpy(ld, &src->ld, offsetof(loader, sections));
    memcpy(ld->sections, src->ld.sections, src->ld.section_count * sizeof ld->sections[0]);
    memcpy(ld->section_lines, src->ld.section_lines, src->ld.section_count * sizeof ld->section_lines[0]);
    memcpy(&ld->section_count, &src->ld.section_count, sizeof *ld - offsetof(loader, section_count));
    ld->err = err;
    ld->err_size = err_size;
    ld->entries = malloc(src->ld.capacity * sizeof *ld->entries);
    ld->slots = malloc(src->ld.slot_count * sizeof *ld->slots);
    if ((src->ld.capacity > 0 && ld->entries == NULL) || (src->ld.slot_count > 0 && ld->slots == NULL)) {
        free(ld->entries);
        free(ld->slots);
        free(ld);
        snprintf(err, err_size, "%s: out of memory", src->path);
        return -1;
    }
    if (src->ld.count > 0)
        memcpy(ld->entries, src->ld.entries, src->ld.count * sizeof *ld->entries);
    if (src->ld.slot_count > 0)
        memcpy(ld->slots, src->ld.slots, src->ld.slot_count * sizeof *ld->slots);
    int rc = finish_load(ld, sc, NULL, sets, set_count);
    free(ld);
    return rc;
}

void scenario_source_free(scenario_source *src)
{
    if (src == NULL)
        return;
    free(src->ld.entries);
    free(src->ld.slots);
    free(src);
}

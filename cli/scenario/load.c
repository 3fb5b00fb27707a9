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

/* Line reader for inih: counts lines (inih's handler has no line number in
 * Debian's build), drops leading blanks (no continuation lines: an indented
 * line is an ordinary line) and '#' comments anywhere, and flags overlong lines. */
static char *read_line(char *str, int num, void *stream)
{
    loader *ld = stream;
    if (fgets(str, num, ld->file) == NULL)
        return NULL;
    ld->line++;
    size_t len = strlen(str);
    if (len == (size_t)num - 1 && str[len - 1] != '\n' && !feof(ld->file)) {
        int c;
        while ((c = fgetc(ld->file)) != EOF && c != '\n')
            ;
        if (!ld->overlong)
            ld->overlong = ld->line;
    }
    char *hash = strchr(str, '#');
    if (hash != NULL) {
        hash[0] = '\n';
        hash[1] = '\0';
    }
    size_t lead = strspn(str, " \t\r");
    if (lead > 0)
        memmove(str, str + lead, strlen(str + lead) + 1);
    char *close = str[0] == '[' ? strchr(str, ']') : NULL;
    if (close != NULL && ld->section_count < sizeof ld->sections / sizeof ld->sections[0]) {
        size_t name_len = (size_t)(close - str - 1);
        char *name = ld->sections[ld->section_count];
        snprintf(name, SECTION_SIZE, "%.*s", (int)(name_len < SECTION_SIZE ? name_len : SECTION_SIZE - 1), str + 1);
        /* inih strips blanks inside the brackets too */
        while (name[0] == ' ' || name[0] == '\t')
            memmove(name, name + 1, strlen(name));
        for (size_t n = strlen(name); n > 0 && (name[n - 1] == ' ' || name[n - 1] == '\t'); n--)
            name[n - 1] = '\0';
        ld->section_lines[ld->section_count++] = ld->line;
    }
    return str;
}

static int on_key(void *user, const char *section, const char *name, const char *value)
{
    loader *ld = user;
    if (section[0] == '\0') {
        entry probe = {{0}, {0}, {0}, ld->line, NULL, 0};
        failf(ld, &probe, "key '%s' before any [section]", name);
        return 0;
    }
    return add_entry(ld, section, name, value, ld->line, NULL) == 0;
}

/* "section.key=value" (wheel.2.normal=48, command.1.5=2 0 0) into its parts. */
static int split_set(const char *arg, char *section, char *key, const char **value)
{
    const char *eq = strchr(arg, '=');
    const char *dot = strchr(arg, '.');
    if (eq == NULL || dot == NULL || dot > eq || dot == arg)
        return 0;
    size_t slen = (size_t)(dot - arg);
    const char *key_start = dot + 1;
    if (slen == 5 && strncmp(arg, "wheel", 5) == 0 && isdigit((unsigned char)*key_start)) {
        const char *dot2 = strchr(key_start, '.');
        if (dot2 == NULL || dot2 > eq)
            return 0;
        slen = (size_t)(dot2 - arg);
        key_start = dot2 + 1;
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

int scenario_load(scenario *sc, const char *path, const char *const *sets, size_t set_count, char *err,
                  size_t err_size)
{
    static const loader empty;
    loader ld = empty;
    ld.path = path;
    ld.err = err;
    ld.err_size = err_size;
    err[0] = '\0';
    memset(sc, 0, offsetof(scenario, command));
    snprintf(sc->path, sizeof sc->path, "%s", path);
    path_stem(path, sc->name, sizeof sc->name);
    scenario_keys_default(sc);

    struct stat st;
    ld.file = fopen(path, "r");
    if (ld.file == NULL || fstat(fileno(ld.file), &st) != 0 || !S_ISREG(st.st_mode)) {
        snprintf(err, err_size, "%s: cannot open: %s", path, ld.file == NULL ? strerror(errno) : "not a regular file");
        if (ld.file != NULL)
            fclose(ld.file);
        free(ld.entries);
        return -1;
    }
    int rc = ini_parse_stream(read_line, &ld, on_key, &ld);
    int read_error = ferror(ld.file);
    fclose(ld.file);
    if (!ld.failed && read_error)
        failf(&ld, NULL, "read error");
    if (!ld.failed && ld.overlong) {
        entry probe = {{0}, {0}, {0}, ld.overlong, NULL, 0};
        failf(&ld, &probe, "line too long (at most %d characters)", INI_MAX_LINE - 2);
    }
    if (!ld.failed && rc > 0) {
        entry probe = {{0}, {0}, {0}, rc, NULL, 0};
        failf(&ld, &probe, "syntax error: expected [section], key = value, or a comment");
    }
    for (size_t k = 0; k < set_count && !ld.failed; k++) {
        char section[SECTION_SIZE], key[KEY_SIZE];
        const char *value;
        entry probe = {{0}, {0}, {0}, 0, sets[k], 0};
        if (!split_set(sets[k], section, key, &value))
            failf(&ld, &probe, "expected SECTION.KEY=VALUE (e.g. wheel.2.normal=48)");
        else
            add_entry(&ld, section, key, value, 0, sets[k]);
    }
    if (!ld.failed)
        resolve(&ld, sc);
    free(ld.entries);
    return ld.failed ? -1 : 0;
}

/* Significant digits of a parameter as `check` prints it: a float holds about
 * 7, and more would print its binary rounding (60.43 as 60.4300003). */
#if defined(OMNI_NUM_FLOAT)
#define PARAM_DIGITS 7
#else
#define PARAM_DIGITS 9
#endif


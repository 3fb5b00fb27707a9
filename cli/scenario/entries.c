/* SPDX-License-Identifier: MIT */
/* The loader's entries: each key of the file or of a --set, where it came
 * from, and the first error, with its place. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "scenario/loader.h"

static void where(const loader *ld, const entry *e, char *buf, size_t size)
{
    if (e == NULL || (e->line == 0 && e->set == NULL))
        snprintf(buf, size, "%s", ld->path);
    else if (e->set != NULL)
        snprintf(buf, size, "--set %s", e->set);
    else
        snprintf(buf, size, "%s:%d", ld->path, e->line);
}

/* Records the first error only: later ones are usually its consequences. */
int failf(loader *ld, const entry *e, const char *fmt, ...)
{
    if (ld->failed)
        return -1;
    char place[4200], msg[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    where(ld, e, place, sizeof place);
    for (char *c = msg; *c != '\0'; c++) /* a binary file must not garble the terminal */
        if ((unsigned char)*c < 0x20 || (unsigned char)*c >= 0x7f)
            *c = '?';
    snprintf(ld->err, ld->err_size, "%s: %s", place, msg);
    ld->failed = 1;
    return -1;
}

entry *find(loader *ld, const char *section, const char *key)
{
    for (size_t k = 0; k < ld->count; k++)
        if (strcmp(ld->entries[k].section, section) == 0 && strcmp(ld->entries[k].key, key) == 0)
            return &ld->entries[k];
    return NULL;
}

int add_entry(loader *ld, const char *section, const char *key, const char *value, int line,
                     const char *set)
{
    entry probe = {{0}, {0}, {0}, line, set, 0};
    if (strlen(section) >= SECTION_SIZE || strlen(key) >= KEY_SIZE || strlen(value) >= VALUE_SIZE)
        return failf(ld, &probe, "section, key or value too long");
    entry *old = find(ld, section, key);
    if (old != NULL) {
        if (set != NULL && old->set == NULL) { /* --set overrides the file */
            snprintf(old->value, sizeof old->value, "%s", value);
            old->line = 0;
            old->set = set;
            return 0;
        }
        if (old->set != NULL)
            return failf(ld, &probe, "%s.%s is set twice", section, key);
        return failf(ld, &probe, "duplicate key '%s' in [%s] (first on line %d)", key, section, old->line);
    }
    if (ld->count >= MAX_ENTRIES)
        return failf(ld, &probe, "too many keys (more than %d)", MAX_ENTRIES);
    if (ld->count == ld->capacity) {
        size_t capacity = ld->capacity ? 2 * ld->capacity : 64;
        entry *grown = realloc(ld->entries, capacity * sizeof *grown);
        if (grown == NULL)
            return failf(ld, &probe, "out of memory");
        ld->entries = grown;
        ld->capacity = capacity;
    }
    entry *e = &ld->entries[ld->count++];
    snprintf(e->section, sizeof e->section, "%s", section);
    snprintf(e->key, sizeof e->key, "%s", key);
    snprintf(e->value, sizeof e->value, "%s", value);
    e->line = line;
    e->set = set;
    e->used = 0;
    return 0;
}


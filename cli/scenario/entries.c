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

/* The entries are indexed by a hash of section and key (open addressing,
 * slots hold index + 1, at most half full), so that reading a file is
 * linear in its keys. */
static size_t hash_of(const char *section, const char *key)
{
    /* h 33 + c (Bernstein's): a shift and two additions a character, where a
     * product would wait on the last (a load makes some 200 lookups) */
    size_t h = 5381u;
    for (const char *c = section; *c != '\0'; c++)
        h = (h << 5) + h + (unsigned char)*c;
    h = (h << 5) + h + '.';
    for (const char *c = key; *c != '\0'; c++)
        h = (h << 5) + h + (unsigned char)*c;
    return h ^ (h >> 15); /* (the slots are the low bits) */
}

entry *find(loader *ld, const char *section, const char *key)
{
    if (ld->slot_count == 0)
        return NULL;
    for (size_t k = hash_of(section, key) & (ld->slot_count - 1);; k = (k + 1) & (ld->slot_count - 1)) {
        if (ld->slots[k] == 0)
            return NULL;
        entry *e = &ld->entries[ld->slots[k] - 1];
        if (strcmp(e->section, section) == 0 && strcmp(e->key, key) == 0)
            return e;
    }
}

/* Index entry i (its section and key not yet in the index). */
static void index_entry(loader *ld, size_t i)
{
    const entry *e = &ld->entries[i];
    size_t k = hash_of(e->section, e->key) & (ld->slot_count - 1);
    while (ld->slots[k] != 0)
        k = (k + 1) & (ld->slot_count - 1);
    ld->slots[k] = i + 1;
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
        size_t *slots = calloc(2 * capacity, sizeof *slots);
        if (slots == NULL)
            return failf(ld, &probe, "out of memory");
        free(ld->slots);
        ld->slots = slots;
        ld->slot_count = 2 * capacity;
        for (size_t i = 0; i < ld->count; i++)
            index_entry(ld, i);
    }
    entry *e = &ld->entries[ld->count++];
    snprintf(e->section, sizeof e->section, "%s", section);
    snprintf(e->key, sizeof e->key, "%s", key);
    snprintf(e->value, sizeof e->value, "%s", value);
    e->line = line;
    e->set = set;
    e->used = 0;
    index_entry(ld, ld->count - 1);
    return 0;
}


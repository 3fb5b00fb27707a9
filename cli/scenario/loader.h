/* SPDX-License-Identifier: MIT */
/* Inside the scenario loader: the entries read from the file and --set, and
 * the steps that resolve them (entries.c holds them, load.c reads, resolve.c resolves against the
 * library's parameter table, keys.c holds the CLI's own keys, schedule.c the
 * [command] and [external] lines). Not for use outside cli/scenario/. */
#ifndef OMNISIM_CLI_SCENARIO_LOADER_H
#define OMNISIM_CLI_SCENARIO_LOADER_H

#include <stdio.h>

#include "scenario/scenario.h"
#include "util/message.h"
#include "util/parse.h"

#define MAX_ENTRIES 16384
#define SECTION_SIZE 64
#define KEY_SIZE 64
#define VALUE_SIZE 512
#define MAX_SECTIONS 256     /* different [section] names in a file */
#define SECTION_NAME_MAX 49  /* inih keeps 49 characters of a section name (its MAX_SECTION) */

typedef struct {
    char section[SECTION_SIZE];
    char key[KEY_SIZE];
    char value[VALUE_SIZE];
    int line;        /* 0 for a --set */
    const char *set; /* the --set argument, if it came from one */
    int used;
} entry;

typedef struct {
    const char *path;
    FILE *file;
    int line;
    entry *entries; /* grown as keys come: most files have a few dozen */
    size_t count, capacity;
    size_t *slots;     /* entries indexed by section and key (entries.c) */
    size_t slot_count; /* a power of two, 2 * capacity */
    char sections[MAX_SECTIONS][SECTION_SIZE]; /* each [section] name once, even without keys */
    int section_lines[MAX_SECTIONS];           /* where each was first */
    size_t section_count;
    char *err;
    size_t err_size;
    int failed;
} loader;

/* Records the first error only, as "FILE:LINE: message" (or "--set ...:
 * message", or "FILE: message" for e NULL): later ones are usually its
 * consequences. Returns -1. */
int failf(loader *ld, const entry *e, const char *fmt, ...) CLI_PRINTF(3, 4);

/* The entry of section.key, or NULL. */
entry *find(loader *ld, const char *section, const char *key);

/* A key read at line (0 for a --set, then set is its argument). A --set
 * replaces the file's value; a key given twice otherwise is an error.
 * Returns 0, or -1 after failf. */
int add_entry(loader *ld, const char *section, const char *key, const char *value, int line,
              const char *set);

/* A finite number, the whole text. */
static inline int is_real(const char *text, double *out)
{
    return parse_real(text, out) == 0;
}

/* "a, b, c" from a NULL-terminated list of names. */
void join_names(const char *const *names, char *buf, size_t size);

/* [wheel.N] -> N (1-based), 0 if the section is not of that form, -1 if malformed. */
int wheel_section_number(const char *section);

/* Every entry resolved into sc: the parameter table, the CLI's keys, the schedule. */
int resolve(loader *ld, scenario *sc);

/* ---- the CLI's own keys (keys.c) ------------------------------------------ */

/* The defaults of the CLI's keys ([sim] duration has none: it is required). */
void scenario_keys_default(scenario *sc);
/* 1 if the section holds CLI keys or lines ([sim], [command], ...). */
int scenario_keys_section(const char *section);
/* Sets the CLI key e names; an unknown key is an error. */
int scenario_keys_apply(loader *ld, entry *e, scenario *sc);
/* "section.key = value unit" for each CLI key of section. */
void scenario_keys_print(const scenario *sc, const char *section, FILE *out);

/* ---- [command] and [external] lines (schedule.c) --------------------------- */

/* One line TIME = V1 V2 ...; external: 1 for [external]. */
int schedule_add(loader *ld, entry *e, scenario *sc, int external);
/* Sorted by time, and no time given twice. */
int schedule_sort(loader *ld, scenario *sc, int external);

#endif

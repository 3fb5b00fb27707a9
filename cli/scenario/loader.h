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
    int team;                            /* the file has a [team] section (team.c) */
    int robots;                          /* [team] robots */
    int wheels[OMNI_TEAM_MAX_ROBOTS];    /* each robot's robot.wheels */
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

/* Every entry resolved into sc: the parameter table, the CLI's keys, the schedule.
 * In a team (ld->team) the file's part only, and the team's entries left unused. */
int resolve(loader *ld, scenario *sc);

/* Sets an entry's value through set (omni_param_set or omni_team_param_set on
 * target, index the wheel or robot) with the table's checks and messages. */
typedef const char *(*param_setter)(const omni_param_info *info, void *target, int index, double value);
int apply_table_param(loader *ld, entry *e, const omni_param_info *info, param_setter set, void *target,
                      int index);

/* The entry that gives robot robot (1-based; 0: the file's robot) section.key,
 * of wheel wheel (1-based; 0: none): [robot.K.wheel.N], [wheel.N], then
 * [robot.K] for [robot] ([robot.K.command] for [command], ...), then the file's
 * section. NULL when none does. */
entry *robot_entry(loader *ld, int robot, const char *section, const char *key, int wheel);

/* Robot robot's own section for section ("robot" -> "robot.K", "command" ->
 * "robot.K.command", ...) into name; 0 if a robot has none of its own. */
int robot_section_name(int robot, const char *section, char *name, size_t size);

/* The wheel count, the model's parameters (after omni_default_params) and the
 * default loads of robot robot (0: the file's), as robot_entry finds them. */
int resolve_wheel_count(loader *ld, int robot);
int apply_params(loader *ld, omni_params *p, int wheels, int robot);
void default_loads(loader *ld, omni_params *p, int wheels, int robot);

/* omni_model_init's and the [command] frame's checks of robot robot's parameters. */
int check_model(loader *ld, int robot, const omni_params *p, int command_frame);

/* The entry an omni_model_init error of robot robot names, or NULL. */
entry *model_error_entry(loader *ld, int robot, const omni_error *err);

/* Is a multiple of dt, to a part in a million. */
int whole_multiple(double value, double dt);

/* Every entry used, else an error naming the first that is not. */
int check_all_used(loader *ld);

/* ---- teams (team.c) --------------------------------------------------------- */

/* Robot K's own sections, [robot.K.NAME]: command, external, dribble, kick
 * (indexed by enum scenario_list_kind), dribbler, kicker; NULL-terminated. */
extern const char *const team_robot_sections[];

/* The error for a team given to a command that takes one robot. */
int refuse_team(loader *ld);

/* Whether a section was written in the file (a header) or by a --set. */
int section_given(const loader *ld, const char *section);

/* A [team] section's own check of the section e names: 0 if it is none of the
 * team's sections, 1 if it is one and fine, -1 after failf (a team section
 * without [team], a robot the team does not have, an unknown robot section). */
int team_check_section(loader *ld, const entry *e);

/* 1 if e is the team's to resolve (a team section, [robot.K...], a key of the
 * team's table such as [robot] x), not the file's robot's. */
int team_entry(const loader *ld, const entry *e);

/* The team of a file with [team]: the file's part (resolve), the team's
 * sections, each robot's parameters and schedule, the cross-checks. */
int resolve_team(loader *ld, team_scenario *ts);

/* ---- the CLI's own keys (keys.c) ------------------------------------------ */

/* The defaults of the CLI's keys ([sim] duration has none: it is required). */
void scenario_keys_default(scenario *sc);
/* 1 if the section holds CLI keys or lines ([sim], [command], ...). */
int scenario_keys_section(const char *section);
/* Sets the CLI key e names; an unknown key is an error. */
int scenario_keys_apply(loader *ld, entry *e, scenario *sc);
/* Sets e's value as the CLI key section.KEY would be set, into field (the
 * [command] frame of a [robot.K.command]). */
int scenario_key_apply_as(loader *ld, entry *e, const char *section, void *field);
/* "local", "wheels" or "voltage". */
const char *scenario_frame_name(int frame);
/* "section.key = value unit" for each CLI key of section. */
void scenario_keys_print(const scenario *sc, const char *section, FILE *out);

/* ---- [command] and [external] lines (schedule.c) --------------------------- */

/* One line TIME = ... of a kind (enum scenario_list_kind) into list; frame and
 * wheels: how many values a command line has. */
int schedule_add(loader *ld, entry *e, scenario_list *list, int kind, int frame, int wheels);
/* One line of a scenario's [command] (external 0) or [external] (1). */
int schedule_add_scenario(loader *ld, entry *e, scenario *sc, int external);
/* Sorted by time, and no time given twice (section names the list in messages). */
int schedule_sort(loader *ld, const char *section, scenario_event *list, size_t count);

#endif

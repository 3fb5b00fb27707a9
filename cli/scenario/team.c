/* SPDX-License-Identifier: MIT */
/* A team scenario's entries (docs/team.md): [team] robots first, then the
 * file's part as one robot's (resolve.c), the team's sections from the team's
 * parameter table (lib/team.c), each robot's parameters and schedule, and the
 * cross-checks of omni_model_init per robot and omni_team_init. */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include "scenario/loader.h"

/* Sections of a team's own, beside [robot.K...]. */
static const char *const team_sections[] = {"team", "field", "ball", "contact", "dribbler", "kicker", "dribble",
                                            "kick", NULL};

const char *const team_robot_sections[] = {"command", "external", "dribble", "kick", "dribbler", "kicker", NULL};

static int is_team_section(const char *section)
{
    for (size_t k = 0; team_sections[k] != NULL; k++)
        if (strcmp(section, team_sections[k]) == 0)
            return 1;
    return 0;
}

/* [robot.K...] -> K (1-based; a K of 0 or beyond OMNI_TEAM_MAX_ROBOTS as
 * OMNI_TEAM_MAX_ROBOTS + 1, a robot no team has) and in *rest what follows it
 * ("" or ".wheel.2", ".command"); 0 if the section is not of that form, -1 if
 * K is not a number. */
static int robot_number(const char *section, const char **rest)
{
    if (strncmp(section, "robot.", 6) != 0)
        return 0;
    char *end;
    long n = strtol(section + 6, &end, 10);
    if (end == section + 6 || (*end != '\0' && *end != '.') || !(section[6] >= '0' && section[6] <= '9'))
        return -1;
    *rest = end;
    return n >= 1 && n <= OMNI_TEAM_MAX_ROBOTS ? (int)n : OMNI_TEAM_MAX_ROBOTS + 1;
}

int robot_section_name(int robot, const char *section, char *name, size_t size)
{
    if (strcmp(section, "robot") == 0)
        return snprintf(name, size, "robot.%d", robot), 1;
    for (size_t k = 0; team_robot_sections[k] != NULL; k++)
        if (strcmp(section, team_robot_sections[k]) == 0)
            return snprintf(name, size, "robot.%d.%s", robot, section), 1;
    return 0;
}

int section_given(const loader *ld, const char *section)
{
    for (size_t k = 0; k < ld->section_count; k++)
        if (strcmp(ld->sections[k], section) == 0)
            return 1;
    for (size_t k = 0; k < ld->count; k++)
        if (strcmp(ld->entries[k].section, section) == 0)
            return 1;
    return 0;
}

/* The first place a section was written: its header, or its first entry. */
static entry section_place(const loader *ld, const char *section)
{
    entry place = {{0}, {0}, {0}, 0, NULL, 0};
    for (size_t k = 0; k < ld->section_count; k++)
        if (strcmp(ld->sections[k], section) == 0) {
            place.line = ld->section_lines[k];
            return place;
        }
    for (size_t k = 0; k < ld->count; k++)
        if (strcmp(ld->entries[k].section, section) == 0)
            return ld->entries[k];
    return place;
}

int refuse_team(loader *ld)
{
    entry place = section_place(ld, "team");
    return failf(ld, &place, "[team]: a team scenario (docs/team.md); omnisim run, check and serve take one, this "
                 "command takes a single robot");
}

int team_check_section(loader *ld, const entry *e)
{
    const char *rest = "";
    int n = robot_number(e->section, &rest);
    if (n < 0)
        return failf(ld, e, "unknown section [%s]", e->section);
    if (n == 0 && !is_team_section(e->section))
        return 0;
    if (!ld->team)
        return failf(ld, e, "[%s] is a team section: it needs a [team] section with robots = N (docs/team.md)",
                     e->section);
    if (n == 0)
        return 1;
    if (n > ld->robots)
        return failf(ld, e, "[%s]: the team has robots 1 to %d (team.robots)", e->section, ld->robots);
    if (*rest == '\0')
        return 1;
    int wheel = wheel_section_number(rest + 1);
    if (wheel < 0 || wheel > ld->wheels[n - 1])
        return failf(ld, e, "[%s]: robot %d has wheels 1 to %d (robot.wheels)", e->section, n, ld->wheels[n - 1]);
    if (wheel > 0)
        return 1;
    for (size_t k = 0; team_robot_sections[k] != NULL; k++)
        if (strcmp(rest + 1, team_robot_sections[k]) == 0)
            return 1;
    return failf(ld, e, "unknown section [%s]", e->section);
}

int team_entry(const loader *ld, const entry *e)
{
    const char *rest;
    if (omni_team_param_find(e->section, e->key) != NULL) /* (without [team]: check_all_used says what it is) */
        return 1;
    return ld->team && (robot_number(e->section, &rest) != 0 || is_team_section(e->section));
}

/* [team] robots (the table's default if not given), before anything else: robot
 * sections are checked against it. Returns the count, or -1. */
static int resolve_robot_count(loader *ld)
{
    const omni_param_info *info = omni_team_param_find("team", "robots");
    entry *e = find(ld, "team", "robots");
    double v = info != NULL ? info->def : 1.0;
    if (e != NULL) {
        e->used = 1;
        if (!is_real(e->value, &v) || floor(v) < v || floor(v) > v || v < 1 || v > OMNI_TEAM_MAX_ROBOTS)
            return failf(ld, e, "robots = '%s': must be a whole number 1 to %d", e->value, OMNI_TEAM_MAX_ROBOTS);
    }
    return (int)v;
}

static const char *set_team_param(const omni_param_info *info, void *target, int index, double value)
{
    return omni_team_param_set(info, target, index, value);
}

/* The team's own keys, then robot robot's (0-based) keys of the team's table:
 * [robot.K] before [robot], [robot.K.dribbler] before [dribbler], ... */
static int apply_team_params(loader *ld, omni_team_params *p, int scope, int robot)
{
    for (size_t t = 0; t < omni_team_param_count; t++) {
        const omni_param_info *info = &omni_team_param_table[t];
        if (info->scope != scope || (scope == OMNI_SCOPE_TEAM && info->offset == offsetof(omni_team_params, robots)))
            continue;
        entry *e = scope == OMNI_SCOPE_TEAM ? find(ld, info->section, info->key)
                                            : robot_entry(ld, robot + 1, info->section, info->key, 0);
        if (e != NULL && apply_table_param(ld, e, info, set_team_param, p, robot) != 0)
            return -1;
    }
    return 0;
}

/* The section that holds list kind of robot robot (1-based; 0: the file's). */
static void list_section(int robot, int kind, char *name, size_t size)
{
    if (robot == 0)
        snprintf(name, size, "%s", team_robot_sections[kind]);
    else
        snprintf(name, size, "robot.%d.%s", robot, team_robot_sections[kind]);
}

/* The kind of list an entry's section is (robot: 1-based, 0 the file's), or -1. */
static int list_of(const entry *e, int *robot)
{
    const char *rest = "";
    *robot = robot_number(e->section, &rest);
    const char *name = *robot > 0 && *rest == '.' ? rest + 1 : *robot == 0 ? e->section : "";
    for (int kind = *robot > 0 ? SCHEDULE_COMMAND : SCHEDULE_DRIBBLE; kind < SCHEDULE_KINDS; kind++)
        if (strcmp(name, team_robot_sections[kind]) == 0)
            return kind;
    return -1;
}

/* Every robot's [command] frame: its [robot.K.command] frame, or the file's. */
static int resolve_frames(loader *ld, team_scenario *ts)
{
    for (int k = 0; k < ts->robots; k++) {
        ts->schedule[k].command_frame = ts->sc.command_frame;
        char name[SECTION_SIZE];
        list_section(k + 1, SCHEDULE_COMMAND, name, sizeof name);
        entry *frame = find(ld, name, "frame");
        if (frame != NULL && scenario_key_apply_as(ld, frame, "command", &ts->schedule[k].command_frame) != 0)
            return -1;
    }
    return 0;
}

/* The TIME = ... lines of [dribble], [kick] and every [robot.K.command], ...,
 * each into its list. */
static int read_lists(loader *ld, team_scenario *ts)
{
    for (size_t i = 0; i < ld->count; i++) {
        entry *e = &ld->entries[i];
        int robot, kind = list_of(e, &robot);
        if (e->used || kind < 0)
            continue;
        const scenario_schedule *sch = robot > 0 ? &ts->schedule[robot - 1] : NULL;
        if (schedule_add(ld, e, &ts->list[robot][kind], kind, sch ? sch->command_frame : 0,
                         sch ? ts->team.robot[robot - 1].model.wheel_count : 0) != 0)
            return -1;
    }
    return 0;
}

/* Each list sorted and checked: a kick fires at a step, so its time is a whole multiple of sim.dt. */
static int sort_lists(loader *ld, team_scenario *ts)
{
    const double dt = scenario_step_seconds(&ts->sc.params);
    for (int robot = 0; robot <= ts->robots; robot++)
        for (int kind = robot > 0 ? SCHEDULE_COMMAND : SCHEDULE_DRIBBLE; kind < SCHEDULE_KINDS; kind++) {
            char name[SECTION_SIZE];
            list_section(robot, kind, name, sizeof name);
            scenario_list *list = &ts->list[robot][kind];
            if (schedule_sort(ld, name, list->event, list->count) != 0)
                return -1;
            for (size_t k = 0; kind == SCHEDULE_KICK && k < list->count; k++)
                if (list->event[k].t > 0.0 && !whole_multiple(list->event[k].t, dt)) {
                    entry probe = {{0}, {0}, {0}, list->event[k].line, NULL, 0};
                    return failf(ld, &probe, "[%s] time %g must be a whole multiple of sim.dt = %g s (a kick fires "
                                 "at a step)", name, list->event[k].t, dt);
                }
        }
    return 0;
}

/* What robot k (0-based) follows: its own lists where it has the section, else the file's. */
static int build_schedule(loader *ld, team_scenario *ts, int k)
{
    scenario_schedule *sch = &ts->schedule[k];
    const scenario_list *own = ts->list[k + 1], *file = ts->list[0];
    sch->wheels = ts->team.robot[k].model.wheel_count;
    for (int kind = 0; kind < SCHEDULE_KINDS; kind++) {
        char name[SECTION_SIZE];
        list_section(k + 1, kind, name, sizeof name);
        ts->own[k][kind] = section_given(ld, name);
    }
    sch->command = ts->own[k][SCHEDULE_COMMAND] ? own[SCHEDULE_COMMAND].event : ts->sc.command;
    sch->command_count = ts->own[k][SCHEDULE_COMMAND] ? own[SCHEDULE_COMMAND].count : ts->sc.command_count;
    sch->external = ts->own[k][SCHEDULE_EXTERNAL] ? own[SCHEDULE_EXTERNAL].event : ts->sc.external;
    sch->external_count = ts->own[k][SCHEDULE_EXTERNAL] ? own[SCHEDULE_EXTERNAL].count : ts->sc.external_count;
    const scenario_list *dribble = ts->own[k][SCHEDULE_DRIBBLE] ? &own[SCHEDULE_DRIBBLE] : &file[SCHEDULE_DRIBBLE];
    const scenario_list *kick = ts->own[k][SCHEDULE_KICK] ? &own[SCHEDULE_KICK] : &file[SCHEDULE_KICK];
    sch->dribble = dribble->event;
    sch->dribble_count = dribble->count;
    sch->kick = kick->event;
    sch->kick_count = kick->count;
    if (!ts->own[k][SCHEDULE_COMMAND] && sch->command_frame != OMNI_FRAME_LOCAL &&
        sch->wheels != ts->sc.params.wheel_count)
        return failf(ld, robot_entry(ld, k + 1, "robot", "wheels", 0),
                     "robot %d has %d wheels and follows [command] (frame = %s: %d values a line); give it a "
                     "[robot.%d.command] of its own", k + 1, sch->wheels, scenario_frame_name(sch->command_frame),
                     ts->sc.params.wheel_count, k + 1);
    return 0;
}

/* omni_team_init's cross-checks (the robots' spacing, the ball on the field, ...). */
static int check_team(loader *ld, const omni_team_params *p)
{
    omni_team_model *tm = malloc(sizeof *tm);
    if (tm == NULL)
        return failf(ld, NULL, "out of memory");
    omni_team_error err;
    memset(&err, 0, sizeof err);
    int rc = omni_team_init(tm, p, &err);
    free(tm);
    if (rc == OMNI_OK)
        return 0;
    const omni_error *e = &err.error;
    if (err.robot == 0)
        return failf(ld, find(ld, e->section, e->key), "%s.%s %s", e->section, e->key, e->message);
    entry *place = model_error_entry(ld, err.robot, e);
    if (e->wheel > 0)
        return failf(ld, place, "robot %d: wheel %d %s: %s", err.robot, e->wheel, e->key, e->message);
    return failf(ld, place, "robot %d: %s.%s %s", err.robot, e->section, e->key, e->message);
}

int resolve_team(loader *ld, team_scenario *ts)
{
    int robots = resolve_robot_count(ld);
    if (robots < 0)
        return -1;
    ld->robots = robots;
    for (int k = 0; k < robots; k++)
        if ((ld->wheels[k] = resolve_wheel_count(ld, k + 1)) < 0)
            return -1;
    if (resolve(ld, &ts->sc) != 0)
        return -1;
    ts->robots = robots;
    omni_team_default_params(&ts->team, robots, ts->sc.params.wheel_count);
    ts->team.robots = robots;
    ts->team.ball = section_given(ld, "ball");
    if (apply_team_params(ld, &ts->team, OMNI_SCOPE_TEAM, 0) != 0)
        return -1;
    for (int k = 0; k < robots; k++) {
        omni_params *p = &ts->team.robot[k].model;
        omni_default_params(p, ld->wheels[k]);
        if (apply_params(ld, p, ld->wheels[k], k + 1) != 0)
            return -1;
        default_loads(ld, p, ld->wheels[k], k + 1);
        if (apply_team_params(ld, &ts->team, OMNI_SCOPE_TEAM_ROBOT, k) != 0)
            return -1;
    }
    if (resolve_frames(ld, ts) != 0 || read_lists(ld, ts) != 0 || check_all_used(ld) != 0 || sort_lists(ld, ts) != 0)
        return -1;
    for (int k = 0; k < robots; k++)
        if (build_schedule(ld, ts, k) != 0 ||
            check_model(ld, k + 1, &ts->team.robot[k].model, ts->schedule[k].command_frame) != 0)
            return -1;
    return check_team(ld, &ts->team);
}

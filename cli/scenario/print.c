/* SPDX-License-Identifier: MIT */
/* `omnisim check`: every resolved parameter with its unit. */
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "scenario/loader.h"

/* Significant digits of a parameter as `check` prints it: a float holds about
 * 7, and more would print its binary rounding (60.43 as 60.4300003). */
#if defined(OMNI_NUM_FLOAT)
#define PARAM_DIGITS 7
#else
#define PARAM_DIGITS 9
#endif

/* A real parameter in the file's unit. In fixed point, as the shortest
 * decimal that reads back to the same stored value (0.0302, not its Q31.32
 * neighbour 0.0301999999). */
static void print_real(FILE *out, omni_real v, double scale)
{
#if defined(OMNI_NUM_FIXED)
    char text[40];
    const double x = fabs(omni_to_double(v) / scale);
    for (int digits = x >= 1.0 ? 1 + (int)floor(log10(x)) : 1; digits <= 12; digits++) { /* 300, not 3e+02 */
        snprintf(text, sizeof text, "%.*g", digits, omni_to_double(v) / scale);
        if (omni_from_double(strtod(text, NULL) * scale) == v)
            break;
    }
    fputs(text, out);
#else
    fprintf(out, "%.*g", PARAM_DIGITS, omni_to_double(v) / scale);
#endif
}

/* The value of a table's entry at field (p: the model's, for the friction table). */
static void print_field(FILE *out, const omni_param_info *info, const void *field, const omni_params *p)
{
    if (info->kind == OMNI_PARAM_ENUM)
        fprintf(out, "%s", info->names[*(const int *)field]);
    else if (info->kind == OMNI_PARAM_TABLE)
        for (int k = 0; k < p->table_count; k++) {
            fputs(k ? ", " : "", out);
            print_real(out, p->table_slip[k], 1.0);
            fputc(':', out);
            print_real(out, p->table_mu[k], 1.0);
        }
    else if (info->kind == OMNI_PARAM_INT && info->max > 2147483647.0)
        fprintf(out, "%lu", (unsigned long)*(const uint32_t *)field);
    else if (info->kind == OMNI_PARAM_INT)
        fprintf(out, "%ld", (long)(info->size == sizeof(int32_t) ? *(const int32_t *)field : *(const int *)field));
    else
        print_real(out, *(const omni_real *)field, info->scale);
    if (info->unit[0] != '\0' && info->kind != OMNI_PARAM_ENUM)
        fprintf(out, " %s", info->unit);
    fputc('\n', out);
}

static void print_value(FILE *out, const omni_param_info *info, const omni_params *p, int wheel)
{
    print_field(out, info, omni_param_field(info, (omni_params *)p, wheel), p);
}

/* The wheels' loads at rest as p gives them (derived: load.mode cog or dynamic), or NULL: the
 * given ones, or a model that cannot be made (then malloc'ed into *m: free it). */
static const omni_real *static_loads(const omni_params *p, omni_model **m)
{
    *m = malloc(sizeof **m);
    if (*m != NULL && omni_model_init(*m, p, NULL) == OMNI_OK && p->load_mode != OMNI_LOAD_GIVEN)
        return (*m)->load_static;
    return NULL;
}

/* Whether two values of an entry are the same (fields a and b, of models pa and pb for the table kind). */
static int same_value(const omni_param_info *info, const void *a, const void *b, const omni_params *pa,
                      const omni_params *pb)
{
    if (info->kind == OMNI_PARAM_TABLE)
        return pa->table_count == pb->table_count &&
               memcmp(pa->table_slip, pb->table_slip, sizeof pa->table_slip) == 0 &&
               memcmp(pa->table_mu, pb->table_mu, sizeof pa->table_mu) == 0;
    size_t size = info->kind == OMNI_PARAM_REAL ? sizeof(omni_real) : info->kind == OMNI_PARAM_INT ? info->size
                                                                                                  : sizeof(int);
    return memcmp(a, b, size) == 0;
}

/* Every wheel key of p as "PREFIXwheel.N.key = value unit"; with base, only
 * those that differ from base's (and every key of a wheel base does not have). */
static void print_wheels(FILE *out, const char *prefix, const omni_params *p, const omni_params *base)
{
    omni_model *m, *bm = NULL;
    const omni_real *loads = static_loads(p, &m), *base_loads = base != NULL ? static_loads(base, &bm) : NULL;
    for (int i = 0; i < p->wheel_count; i++)
        for (size_t t = 0; t < omni_param_count; t++) {
            const omni_param_info *info = &omni_param_table[t];
            if (info->scope == OMNI_SCOPE_GLOBAL)
                continue;
            int load = loads != NULL && info->offset == offsetof(omni_wheel_params, normal);
            const void *field = omni_param_field(info, (omni_params *)p, i);
            if (base != NULL && i < base->wheel_count &&
                (load ? base_loads != NULL && memcmp(&loads[i], &base_loads[i], sizeof loads[i]) == 0
                      : same_value(info, field, omni_param_field(info, (omni_params *)base, i), p, base)))
                continue;
            fprintf(out, "%swheel.%d.%s = ", prefix, i + 1, info->key);
            if (load)
                fprintf(out, "%.*g N (at rest, from load.mode = %s)\n", PARAM_DIGITS, omni_to_double(loads[i]),
                        p->load_mode == OMNI_LOAD_COG ? "cog" : "dynamic");
            else
                print_value(out, info, p, i);
        }
    free(m);
    free(bm);
}

void scenario_print(const scenario *sc, FILE *out)
{
    const omni_params *p = &sc->params;
    fprintf(out, "# %s: every resolved parameter, with its unit\n", sc->path);
    scenario_keys_print(sc, "sim", out);
    for (size_t t = 0; t < omni_param_count; t++) {
        const omni_param_info *info = &omni_param_table[t];
        if (info->scope != OMNI_SCOPE_GLOBAL)
            continue;
        fprintf(out, "%s.%s = ", info->section, info->key);
        print_value(out, info, p, 0);
    }
    print_wheels(out, "", p, NULL);
    scenario_keys_print(sc, "command", out);
    const char *unit = sc->command_frame == OMNI_FRAME_LOCAL ? "m/s m/s rad/s" :
                       sc->command_frame == OMNI_FRAME_WHEELS ? "rad/s each" : "V each";
    for (size_t k = 0; k < sc->command_count; k++) {
        fprintf(out, "command.%.9g =", sc->command[k].t);
        int count = sc->command_frame == OMNI_FRAME_LOCAL ? 3 : p->wheel_count;
        for (int i = 0; i < count; i++)
            fprintf(out, " %.9g", sc->command[k].value[i]);
        fprintf(out, " %s\n", unit);
    }
    for (size_t k = 0; k < sc->external_count; k++)
        fprintf(out, "external.%.9g = %.9g %.9g %.9g N N N.m\n", sc->external[k].t, sc->external[k].value[0],
                sc->external[k].value[1], sc->external[k].value[2]);
    scenario_keys_print(sc, "output", out);
    scenario_keys_print(sc, "can", out);
}

/* ---- teams ------------------------------------------------------------------ */

/* The field of a team table's entry: the team's, or robot k's (0-based). */
static const void *team_field(const omni_param_info *info, const omni_team_params *p, int k)
{
    if (info->scope == OMNI_SCOPE_TEAM)
        return (const char *)p + info->offset;
    return (const char *)&p->robot[k] + info->offset;
}

/* "robot.K." and robot K's own section of section: "robot.2.x", "robot.2.dribbler.force". */
static void robot_key_prefix(int k, const char *section, char *prefix, size_t size)
{
    if (strcmp(section, "robot") == 0)
        snprintf(prefix, size, "robot.%d.", k + 1);
    else
        snprintf(prefix, size, "robot.%d.%s.", k + 1, section);
}

/* The team's keys; a robot's once if every robot has the same value, else robot by robot. */
static void print_team_params(const team_scenario *ts, FILE *out)
{
    const omni_team_params *p = &ts->team;
    for (size_t t = 0; t < omni_team_param_count; t++) {
        const omni_param_info *info = &omni_team_param_table[t];
        int same = 1;
        for (int k = 1; k < ts->robots && info->scope == OMNI_SCOPE_TEAM_ROBOT; k++)
            same = same && same_value(info, team_field(info, p, k), team_field(info, p, 0), NULL, NULL);
        for (int k = 0; k < (same ? 1 : ts->robots); k++) {
            char prefix[64] = "";
            if (!same)
                robot_key_prefix(k, info->section, prefix, sizeof prefix);
            if (same)
                fprintf(out, "%s.%s = ", info->section, info->key);
            else
                fprintf(out, "%s%s = ", prefix, info->key);
            print_field(out, info, team_field(info, p, k), NULL);
        }
    }
    if (!p->ball)
        fputs("# no [ball]: the team plays without one\n", out);
}

/* Robot k's model keys that are not the file's robot's. */
static void print_robot_model(const team_scenario *ts, int k, FILE *out)
{
    const omni_params *p = &ts->team.robot[k].model, *base = &ts->sc.params;
    for (size_t t = 0; t < omni_param_count; t++) {
        const omni_param_info *info = &omni_param_table[t];
        if (info->scope != OMNI_SCOPE_GLOBAL ||
            same_value(info, omni_param_field(info, (omni_params *)p, 0),
                       omni_param_field(info, (omni_params *)base, 0), p, base))
            continue;
        char prefix[64];
        robot_key_prefix(k, info->section, prefix, sizeof prefix);
        fprintf(out, "%s%s = ", prefix, info->key);
        print_value(out, info, p, 0);
    }
    char prefix[32];
    snprintf(prefix, sizeof prefix, "robot.%d.", k + 1);
    print_wheels(out, prefix, p, base);
}

/* Lines of a list as "NAME.TIME = values unit". */
static void print_lines(FILE *out, const char *name, int kind, const scenario_event *list, size_t count,
                        int frame, int wheels)
{
    const char *unit = kind == SCHEDULE_KICK ? "N s" : kind == SCHEDULE_EXTERNAL ? "N N N.m" :
                       frame == OMNI_FRAME_LOCAL ? "m/s m/s rad/s" : frame == OMNI_FRAME_WHEELS ? "rad/s each" :
                       "V each";
    for (size_t k = 0; k < count; k++) {
        fprintf(out, "%s.%.9g =", name, list[k].t);
        if (kind == SCHEDULE_DRIBBLE) {
            fputs(list[k].value[0] > 0.5 ? " on\n" : " off\n", out);
            continue;
        }
        int values = kind == SCHEDULE_KICK ? 1 : kind == SCHEDULE_EXTERNAL || frame == OMNI_FRAME_LOCAL ? 3 : wheels;
        for (int i = 0; i < values; i++)
            fprintf(out, " %.9g", list[k].value[i]);
        fprintf(out, " %s\n", unit);
    }
}

/* Robot k's own lines, and what it follows of the file's. */
static void print_robot_schedule(const team_scenario *ts, int k, FILE *out)
{
    static const char *const names[] = {"command", "external", "dribble", "kick"};
    const scenario_schedule *sch = &ts->schedule[k];
    const scenario_event *lists[] = {sch->command, sch->external, sch->dribble, sch->kick};
    const size_t counts[] = {sch->command_count, sch->external_count, sch->dribble_count, sch->kick_count};
    char follows[128] = "";
    for (int kind = 0; kind < SCHEDULE_KINDS; kind++) {
        char name[64];
        snprintf(name, sizeof name, "robot.%d.%s", k + 1, names[kind]);
        if (!ts->own[k][kind]) {
            size_t len = strlen(follows);
            snprintf(follows + len, sizeof follows - len, "%s[%s]", len ? ", " : "", names[kind]);
            continue;
        }
        if (kind == SCHEDULE_COMMAND)
            fprintf(out, "%s.frame = %s\n", name, scenario_frame_name(sch->command_frame));
        print_lines(out, name, kind, lists[kind], counts[kind], sch->command_frame, sch->wheels);
    }
    if (follows[0] != '\0')
        fprintf(out, "# robot %d follows the file's %s\n", k + 1, follows);
}

void team_scenario_print(const team_scenario *ts, FILE *out)
{
    scenario_print(&ts->sc, out);
    fprintf(out, "# the team: robot K is the file's robot but for the robot.K keys below\n");
    print_team_params(ts, out);
    for (int kind = SCHEDULE_DRIBBLE; kind < SCHEDULE_KINDS; kind++)
        print_lines(out, kind == SCHEDULE_DRIBBLE ? "dribble" : "kick", kind, ts->list[0][kind].event,
                    ts->list[0][kind].count, 0, 0);
    for (int k = 0; k < ts->robots; k++) {
        print_robot_model(ts, k, out);
        print_robot_schedule(ts, k, out);
    }
}

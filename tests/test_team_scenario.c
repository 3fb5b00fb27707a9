/* SPDX-License-Identifier: MIT */
/* Team scenarios (docs/team.md): the loader's [team], [robot.K...], [ball],
 * [field], [contact], [dribbler], [kicker], [dribble] and [kick] sections,
 * what a robot follows, every class of bad input, --set of the new keys, and
 * omnisim run and check of a team end to end. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "scenario/scenario.h"
#include "suites.h"
#include "test_util.h"

static char dir[] = "/tmp/omnisim-team-XXXXXX";
static team_scenario *ts;

static void setup(void)
{
    make_temp_dir(dir);
    ts = calloc(1, sizeof *ts);
    ck_assert_ptr_nonnull(ts);
}

static void teardown(void)
{
    team_scenario_free(ts);
    free(ts);
    remove_temp_dir(dir);
    strcpy(dir, "/tmp/omnisim-team-XXXXXX");
}

static void write_case(const char *text)
{
    char path[256];
    snprintf(path, sizeof path, "%s/case.ini", dir);
    FILE *f = fopen(path, "w");
    ck_assert_ptr_nonnull(f);
    fputs(text, f);
    fclose(f);
}

/* Writes text to DIR/case.ini and loads it as omnisim run does; returns the loader's status. */
static int load_team(const char *text, const char *const *sets, size_t set_count, char *err, size_t size)
{
    char path[256];
    write_case(text);
    snprintf(path, sizeof path, "%s/case.ini", dir);
    team_scenario_free(ts);
    return team_scenario_load(ts, path, sets, set_count, err, size);
}

static void expect_ok(const char *text, const char *const *sets, size_t set_count)
{
    char err[4096];
    ck_assert_msg(load_team(text, sets, set_count, err, sizeof err) == 0, "%s\nin:\n%s", err, text);
}

/* The load fails naming case.ini:LINE (line 0: no line) and saying fragment. */
static void expect_error(const char *text, int line, const char *fragment)
{
    char err[4096], place[64];
    ck_assert_msg(load_team(text, NULL, 0, err, sizeof err) != 0, "accepted:\n%s", text);
    snprintf(place, sizeof place, "case.ini:%d: ", line);
    if (line > 0)
        ck_assert_msg(strstr(err, place) != NULL, "'%s' does not name line %d", err, line);
    ck_assert_msg(strstr(err, fragment) != NULL, "'%s' does not say '%s'", err, fragment);
}

static double real(omni_real v)
{
    return omni_to_double(v);
}

#define HEAD "[sim]\nduration = 1\n[team]\nrobots = 2\n" /* lines 1 to 4 */

START_TEST(team_sections_resolve)
{
    expect_ok(HEAD "[robot]\nmass = 18\nradius = 0.2\n"
                   "[robot.2]\nmass = 20\nx = 1.5\ny = -0.5\nheading_deg = 90\n"
                   "[robot.2.wheel.1]\nradius = 0.06\n"
                   "[ball]\nx = 0.3\nvx = 1\nmass = 0.45\n"
                   "[field]\nwalls = no\nlength = 9\n"
                   "[contact]\nfriction = 0.4\n"
                   "[dribbler]\nforce = 5\n[robot.2.dribbler]\nforce = 6\n"
                   "[kicker]\nrecharge = 0.3\n",
              NULL, 0);
    ck_assert_int_eq(ts->robots, 2);
    const omni_team_params *p = &ts->team;
    ck_assert_int_eq(p->robots, 2);
    /* robot 1 is the file's robot, robot 2 the file's but for its overrides */
    ck_assert_near(real(p->robot[0].model.mass), 18.0, 0.0);
    ck_assert_near(real(p->robot[1].model.mass), 20.0, 0.0);
    ck_assert_near(real(ts->sc.params.mass), 18.0, 0.0);
    /* each robot's default loads from its own mass */
    ck_assert_near(real(p->robot[0].model.wheel[0].normal), 18.0 * 9.81 / 3.0, TOL(1e-9, 1e-5));
    ck_assert_near(real(p->robot[1].model.wheel[0].normal), 20.0 * 9.81 / 3.0, TOL(1e-9, 1e-5));
    ck_assert_near(real(p->robot[1].model.wheel[0].radius), 0.06, TOL(1e-15, 1e-7));
    ck_assert_near(real(p->robot[1].model.wheel[1].radius), 0.05, TOL(1e-15, 1e-7));
    ck_assert_near(real(p->robot[0].model.wheel[0].radius), 0.05, TOL(1e-15, 1e-7));
    ck_assert_near(real(p->robot[1].start[0]), 1.5, TOL(1e-15, 1e-7));
    ck_assert_near(real(p->robot[1].start[1]), -0.5, TOL(1e-15, 1e-7));
    ck_assert_near(real(p->robot[1].start[2]), TEST_PI / 2.0, TOL(1e-12, 1e-6));
    ck_assert_near(real(p->robot[0].shape.radius), 0.2, TOL(1e-15, 1e-7));
    ck_assert_near(real(p->robot[1].shape.radius), 0.2, TOL(1e-15, 1e-7));
    ck_assert_int_eq(p->ball, 1);
    ck_assert_near(real(p->ball_params.pos[0]), 0.3, TOL(1e-15, 1e-7));
    ck_assert_near(real(p->ball_params.vel[0]), 1.0, 0.0);
    ck_assert_near(real(p->ball_params.mass), 0.45, TOL(1e-15, 1e-7));
    ck_assert_int_eq(p->field.walls, 0);
    ck_assert_near(real(p->field.length), 9.0, 0.0);
    ck_assert_near(real(p->contact.friction), 0.4, TOL(1e-15, 1e-7));
    ck_assert_near(real(p->robot[0].dribbler.force), 5.0, 0.0);
    ck_assert_near(real(p->robot[1].dribbler.force), 6.0, 0.0);
    ck_assert_near(real(p->robot[0].kicker.recharge), 0.3, TOL(1e-15, 1e-7));
    ck_assert_near(real(p->robot[1].kicker.recharge), 0.3, TOL(1e-15, 1e-7));

    /* the defaults of what the file does not say */
    omni_team_params def;
    omni_team_default_params(&def, 2, 3);
    ck_assert_near(real(p->robot[0].start[0]), real(def.robot[0].start[0]), 0.0);
    ck_assert_near(real(p->ball_params.radius), real(def.ball_params.radius), 0.0);
    ck_assert_near(real(p->field.width), real(def.field.width), 0.0);

    /* no [ball]: a team without one */
    expect_ok(HEAD, NULL, 0);
    ck_assert_int_eq(ts->team.ball, 0);
    /* [team] alone: the table's default count */
    expect_ok("[sim]\nduration = 1\n[team]\n", NULL, 0);
    ck_assert_int_ge(ts->robots, 1);
}
END_TEST

/* A robot without a section of its own follows the file's; a section of its
 * own, even an empty one, replaces the file's lines; its keys (frame,
 * accel_limit) default to the file's [command]. */
START_TEST(robots_follow_the_file_unless_their_own)
{
    expect_ok(HEAD "[command]\naccel_limit = 4\n0 = 1 0 0\n0.5 = 0 0 0\n"
                   "[external]\n0 = 1 2 0\n"
                   "[dribble]\n0.25 = on\n0.75 = off\n"
                   "[kick]\n0.5 = 2\n"
                   "[robot.2.command]\naccel_limit = 2\n0 = 0 1 0\n"
                   "[robot.2.external]\n"
                   "[robot.1.kick]\n0.2 = 3\n0.1 = 1.5\n",
              NULL, 0);
    const scenario_schedule *r1 = &ts->schedule[0], *r2 = &ts->schedule[1];
    ck_assert_uint_eq(r1->command_count, 2);
    ck_assert_ptr_eq(r1->command, ts->sc.command);
    ck_assert_uint_eq(r2->command_count, 1);
    ck_assert_near(r2->command[0].value[1], 1.0, 0.0);
    ck_assert_int_eq(r2->command_frame, OMNI_FRAME_LOCAL);
    ck_assert_near(real(ts->team.robot[0].model.accel_limit), 4.0, 0.0);
    ck_assert_near(real(ts->team.robot[1].model.accel_limit), 2.0, 0.0);
    ck_assert_uint_eq(r1->external_count, 1);
    ck_assert_uint_eq(r2->external_count, 0); /* its own, empty */
    ck_assert_uint_eq(r1->dribble_count, 2);
    ck_assert_uint_eq(r2->dribble_count, 2);
    ck_assert_near(r2->dribble[0].value[0], 1.0, 0.0);
    ck_assert_near(r2->dribble[1].value[0], 0.0, 0.0);
    ck_assert_uint_eq(r1->kick_count, 2); /* its own, sorted */
    ck_assert_near(r1->kick[0].t, 0.1, 0.0);
    ck_assert_near(r1->kick[1].value[0], 3.0, 0.0);
    ck_assert_uint_eq(r2->kick_count, 1);
    ck_assert_near(r2->kick[0].value[0], 2.0, 0.0);
    ck_assert_int_eq(ts->own[0][SCHEDULE_KICK], 1);
    ck_assert_int_eq(ts->own[1][SCHEDULE_COMMAND], 1);
    ck_assert_int_eq(ts->own[1][SCHEDULE_KICK], 0);

    omni_inputs in;
    omni_inputs_init(NULL, &in);
    schedule_inputs_at(r2, 0.6, &in);
    ck_assert_near(real(in.setpoint[1]), 1.0, 0.0);
    ck_assert_near(real(in.force[0]), 0.0, 0.0);
    schedule_inputs_at(r1, 0.1, &in);
    ck_assert_near(real(in.setpoint[0]), 1.0, 0.0);
    ck_assert_near(real(in.force[1]), 2.0, 0.0);

    /* the frame follows [command] when [robot.K.command] does not set its own */
    expect_ok(HEAD "[command]\nframe = wheels\n0 = 1 2 3\n[robot.2.command]\n0 = 3 2 1\n"
                   "[robot.1.command]\nframe = local\n0 = 1 0 0\n",
              NULL, 0);
    ck_assert_int_eq(ts->schedule[1].command_frame, OMNI_FRAME_WHEELS);
    ck_assert_near(ts->schedule[1].command[0].value[2], 1.0, 0.0);
    ck_assert_int_eq(ts->schedule[0].command_frame, OMNI_FRAME_LOCAL);
    /* a robot of its own wheel count: its own lines in that count */
    expect_ok(HEAD "[robot.2]\nwheels = 4\n[robot.2.wheel.4]\nradius = 0.04\n[robot.2.command]\nframe = wheels\n"
                   "0 = 1 1 1 1\n",
              NULL, 0);
    ck_assert_int_eq(ts->team.robot[1].model.wheel_count, 4);
    ck_assert_int_eq(ts->schedule[1].wheels, 4);
    ck_assert_near(real(ts->team.robot[1].model.wheel[3].radius), 0.04, TOL(1e-15, 1e-7));
    ck_assert_int_eq(ts->team.robot[0].model.wheel_count, 3);
}
END_TEST

START_TEST(bad_team_input_names_file_and_line)
{
    /* team sections and keys without [team] */
    expect_error("[sim]\nduration = 1\n[ball]\nx = 1\n", 3, "[ball] is a team section: it needs a [team] section");
    expect_error("[sim]\nduration = 1\n[field]\n", 3, "[field] is a team section");
    expect_error("[sim]\nduration = 1\n[contact]\nfriction = 1\n", 3, "[contact] is a team section");
    expect_error("[sim]\nduration = 1\n[dribbler]\nforce = 1\n", 3, "[dribbler] is a team section");
    expect_error("[sim]\nduration = 1\n[kicker]\n", 3, "[kicker] is a team section");
    expect_error("[sim]\nduration = 1\n[dribble]\n0 = on\n", 3, "[dribble] is a team section");
    expect_error("[sim]\nduration = 1\n[kick]\n0 = 1\n", 3, "[kick] is a team section");
    expect_error("[sim]\nduration = 1\n[robot.2]\nmass = 3\n", 3, "[robot.2] is a team section");
    expect_error("[sim]\nduration = 1\n[robot.1.command]\n", 3, "[robot.1.command] is a team section");
    expect_error("[sim]\nduration = 1\n[robot]\nx = 1\n", 4, "'x' in [robot] is a team key: it needs a [team]");
    /* robots and wheels the team does not have */
    expect_error(HEAD "[robot.3]\nmass = 3\n", 5, "[robot.3]: the team has robots 1 to 2 (team.robots)");
    expect_error(HEAD "[robot.0.kick]\n", 5, "[robot.0.kick]: the team has robots 1 to 2");
    expect_error(HEAD "[robot.x]\n", 5, "unknown section [robot.x]");
    expect_error(HEAD "[robot.2.wheel.4]\nradius = 0.05\n", 5, "[robot.2.wheel.4]: robot 2 has wheels 1 to 3");
    expect_error(HEAD "[robot.2.motor]\nkt = 0.02\n", 5, "unknown section [robot.2.motor]");
    expect_error("[sim]\nduration = 1\n[team]\nrobots = 9\n", 4, "robots = '9': must be a whole number 1 to 8");
    expect_error("[sim]\nduration = 1\n[team]\nrobots = 1.5\n", 4, "must be a whole number 1 to 8");
    /* unknown keys and bad values */
    expect_error(HEAD "[ball]\nspeed = 3\n", 6, "unknown key 'speed' in [ball]");
    expect_error(HEAD "[robot.2]\nmas = 3\n", 6, "unknown key 'mas' in [robot.2]");
    expect_error(HEAD "[robot.1.kicker]\nforce = 3\n", 6, "unknown key 'force' in [robot.1.kicker]");
    expect_error(HEAD "[team]\ncolour = blue\n", 6, "unknown key 'colour' in [team]");
    expect_error(HEAD "[ball]\nmass = -1\n", 6, "mass = -1: must be > 0");
    expect_error(HEAD "[ball]\nx = far\n", 6, "x: 'far' is not a finite number");
    expect_error(HEAD "[field]\nwalls = maybe\n", 6, "field.walls = 'maybe': must be one of no, yes");
    expect_error(HEAD "[robot.2]\nmass = 0\n", 6, "mass = 0: must be > 0");
    expect_error(HEAD "[robot.2.wheel.1]\nradius = -1\n", 6, "radius = -1: must be > 0");
    expect_error(HEAD "[robot.2.dribbler]\nforce = -1\n", 6, "force = -1");
    /* the lines */
    expect_error(HEAD "[dribble]\n0.5 = maybe\n", 6, "[dribble] 0.5 = 'maybe': must be on or off");
    expect_error(HEAD "[robot.2.dribble]\nsoon = on\n", 6, "not a time");
    expect_error(HEAD "[kick]\n0.5 = -1\n", 6, "[kick] 0.5 = -1: a kick's impulse must be > 0 N s");
    expect_error(HEAD "[kick]\n0.5 = 1 2\n", 6, "expected 1 value (the impulse, N s), got 2");
    expect_error(HEAD "[robot.1.kick]\n0.0005 = 1\n", 6, "[robot.1.kick] time 0.0005 must be a whole multiple of sim.dt");
    expect_error(HEAD "[robot.2.kick]\n1 = 1\n1.0 = 2\n", 7, "[robot.2.kick] time 1 is given twice (also on line 6)");
    expect_error(HEAD "[robot.2.command]\n0 = 1 0\n", 6, "[robot.2.command] 0: expected 3 values (vx vy omega)");
    expect_error(HEAD "[robot.2.command]\nframe = sideways\n", 6, "frame = 'sideways'");
    expect_error(HEAD "[robot.2.external]\n0 = 1e9 0 0\n", 6, "out of range");
    /* what follows [command] in a frame of wheels must have the file's wheel count */
    expect_error(HEAD "[command]\nframe = wheels\n0 = 1 1 1\n[robot.2]\nwheels = 4\n", 9,
                 "robot 2 has 4 wheels and follows [command] (frame = wheels: 3 values a line)");
    /* a robot's own model checks, with its number */
    expect_error(HEAD "[robot.2.wheel.1]\nangle_deg = 0\n[robot.2.wheel.2]\nangle_deg = 0\n[robot.2.wheel.3]\n"
                      "angle_deg = 180\n", 0, "robot 2: ");
    expect_error(HEAD "[controller]\ntype = none\n[command]\nframe = voltage\n[robot.2.command]\nframe = local\n", 6,
                 "robot 2: controller.type = none needs [command] frame = voltage");
}
END_TEST

START_TEST(commands_of_one_robot_refuse_a_team)
{
    char path[256], err[4096];
    write_case("[sim]\nduration = 1\n[robot]\nmass = 17\n[team]\nrobots = 2\n");
    snprintf(path, sizeof path, "%s/case.ini", dir);
    scenario *sc = malloc(sizeof *sc);
    ck_assert_int_ne(scenario_load(sc, path, NULL, 0, err, sizeof err), 0);
    free(sc);
    ck_assert_msg(strstr(err, "case.ini:5: [team]: a team scenario") != NULL, "%s", err);
    /* and --set team.robots makes one */
    const char *sets[] = {"team.robots=2"};
    expect_ok("[sim]\nduration = 1\n", sets, 1);
    ck_assert_int_eq(ts->robots, 2);
}
END_TEST

START_TEST(set_reaches_the_team_keys)
{
    const char *sets[] = {"robot.2.x=1.5", "ball.vx=3", "robot.2.wheel.1.radius=0.06", "robot.2.command.0.5=0 1 0",
                          "robot.1.dribbler.force = 3", "kick.0.2=1", "robot.2.mass=21", "robot.1.kick.0.3=2",
                          "robot.2.command.frame=local", "field.walls=no", "robot.2.dribble.0.1=on"};
    expect_ok(HEAD "[robot.2]\nx = 0.5\n", sets, sizeof sets / sizeof sets[0]);
    const omni_team_params *p = &ts->team;
    ck_assert_near(real(p->robot[1].start[0]), 1.5, TOL(1e-15, 1e-7));
    ck_assert_int_eq(p->ball, 1);
    ck_assert_near(real(p->ball_params.vel[0]), 3.0, 0.0);
    ck_assert_near(real(p->robot[1].model.wheel[0].radius), 0.06, TOL(1e-15, 1e-7));
    ck_assert_near(real(p->robot[1].model.mass), 21.0, 0.0);
    ck_assert_near(real(p->robot[0].dribbler.force), 3.0, 0.0);
    ck_assert_int_eq(p->field.walls, 0);
    ck_assert_uint_eq(ts->schedule[1].command_count, 1);
    ck_assert_near(ts->schedule[1].command[0].t, 0.5, 0.0);
    ck_assert_uint_eq(ts->schedule[1].kick_count, 1);  /* the file's */
    ck_assert_uint_eq(ts->schedule[0].kick_count, 1);  /* its own */
    ck_assert_near(ts->schedule[0].kick[0].value[0], 2.0, 0.0);
    ck_assert_uint_eq(ts->schedule[1].dribble_count, 1);
    ck_assert_uint_eq(ts->schedule[0].dribble_count, 0);

    char err[4096];
    const char *beyond[] = {"robot.5.x=1"};
    ck_assert_int_ne(load_team(HEAD, beyond, 1, err, sizeof err), 0);
    ck_assert_msg(strstr(err, "--set robot.5.x=1: [robot.5]: the team has robots 1 to 2") != NULL, "%s", err);
    const char *bad[] = {"ball.mass=heavy"};
    ck_assert_int_ne(load_team(HEAD, bad, 1, err, sizeof err), 0);
    ck_assert_msg(strstr(err, "--set ball.mass=heavy: mass: 'heavy' is not a finite number") != NULL, "%s", err);
    const char *malformed[] = {"robot.2=1"};
    ck_assert_int_ne(load_team(HEAD, malformed, 1, err, sizeof err), 0);
    ck_assert_msg(strstr(err, "SECTION.KEY=VALUE") != NULL, "%s", err);
}
END_TEST

/* A file without [team] loads as it always has: the same scenario, byte for byte. */
START_TEST(single_robot_files_load_unchanged)
{
    static const char *const names[] = {"paper_fig5", "equal_loads", "spin_in_place", "command_sequence",
                                        "four_wheels", "cog_offset", "dynamic_braking", "motor_step"};
    scenario *sc = calloc(1, sizeof *sc);
    for (size_t k = 0; k < sizeof names / sizeof names[0]; k++) {
        char path[4096], err[4096];
        snprintf(path, sizeof path, "%s/scenarios/%s.ini", source_root(), names[k]);
        ck_assert_msg(scenario_load(sc, path, NULL, 0, err, sizeof err) == 0, "%s", err);
        team_scenario_free(ts);
        ck_assert_msg(team_scenario_load(ts, path, NULL, 0, err, sizeof err) == 0, "%s", err);
        ck_assert_int_eq(ts->robots, 0);
        ck_assert_msg(memcmp(sc, &ts->sc, offsetof(scenario, command)) == 0, "%s: not the same scenario", names[k]);
        ck_assert_uint_eq(sc->command_count, ts->sc.command_count);
        ck_assert_int_eq(memcmp(sc->command, ts->sc.command, sc->command_count * sizeof sc->command[0]), 0);
        ck_assert_uint_eq(sc->external_count, ts->sc.external_count);
        ck_assert_int_eq(memcmp(sc->external, ts->sc.external, sc->external_count * sizeof sc->external[0]), 0);
    }
    free(sc);
}
END_TEST

/* ---- omnisim run and check ------------------------------------------------ */

/* Runs "omnisim ARGS" in dir with stdout and stderr into dir/out.txt and dir/err.txt. */
static int omnisim(const char *args)
{
    char cmd[8192];
    snprintf(cmd, sizeof cmd, "cd '%s' && '%s' %s > out.txt 2> err.txt", dir, cli_path(), args);
    return run_shell(cmd);
}

/* The rows of a CSV after its header, and the header in header (its first line). */
static int csv_rows(const char *text, char *header, size_t size)
{
    const char *nl = strchr(text, '\n');
    ck_assert_ptr_nonnull(nl);
    snprintf(header, size, "%.*s", (int)(nl - text), text);
    int rows = 0;
    for (const char *p = nl + 1; *p; p++)
        rows += *p == '\n';
    return rows;
}

/* The value of column col (0-based) in the last row of a CSV. */
static double last_value(const char *text, int col)
{
    const char *end = text + strlen(text) - 1, *line = end;
    while (line > text && line[-1] != '\n')
        line--;
    for (int k = 0; k < col; k++)
        line = strchr(line, ',') + 1;
    return strtod(line, NULL);
}

static const char team_ini[] =
    "# two robots: robot 1 drives forward at 1 m/s, robot 2 stands still; a ball at rest\n"
    "[sim]\nduration = 2\n[team]\nrobots = 2\n"
    "[robot.1]\nx = -2\ny = -2\n[robot.2]\nx = -2\ny = 2\n"
    "[ball]\nx = 3\ny = 1\n"
    "[command]\n0 = 1 0 0\n[robot.2.command]\n"
    "[output]\ninterval = 0.01\n";

START_TEST(run_writes_a_csv_per_robot_and_the_ball)
{
    write_case(team_ini);
    ck_assert_int_eq(omnisim("run case.ini -o out"), 0);
    char *err = read_file_in(dir, "err.txt"), *out = read_file_in(dir, "out.txt");
    ck_assert_msg(err[0] == '\0', MSG_TEXT, err);
    ck_assert_msg(strstr(out, "2 robots and a ball") && strstr(out, "robot 2 final pose") &&
                      strstr(out, "out/case-ball.csv"),
                  MSG_TEXT, out);
    free(err);
    free(out);
    char path[512];
    snprintf(path, sizeof path, "%s/out", dir);
    /* the three CSVs, each robot's figure and script, the field view; no temporary */
    ck_assert_int_eq(count_files(path), 3 + 2 * 2 + 1);
    static const char *const pictures[] = {"case-robot1.png", "case-robot1.gp", "case-robot2.png",
                                           "case-robot2.gp", "case-field.png"};
    for (size_t i = 0; i < sizeof pictures / sizeof pictures[0]; i++) {
        char picture[600];
        snprintf(picture, sizeof picture, "%s/out/%s", dir, pictures[i]);
        ck_assert_msg(access(picture, F_OK) == 0, "%s missing", picture);
    }

    static const char header3[] = "t,x,y,heading,vx,vy,omega,"
                                  "w1,w1_set,slip1,force1,normal1,current1,voltage1,"
                                  "w2,w2_set,slip2,force2,normal2,current2,voltage2,"
                                  "w3,w3_set,slip3,force3,normal3,current3,voltage3";
    char header[1024];
    char *r1 = read_file_in(dir, "out/case-robot1.csv"), *r2 = read_file_in(dir, "out/case-robot2.csv");
    char *ball = read_file_in(dir, "out/case-ball.csv");
    ck_assert_msg(r1 && r2 && ball, "a CSV is missing");
    ck_assert_int_eq(csv_rows(r1, header, sizeof header), 201); /* t = 0 .. 2 s every 10 ms */
    ck_assert_str_eq(header, header3);
    ck_assert_int_eq(csv_rows(r2, header, sizeof header), 201);
    ck_assert_str_eq(header, header3);
    ck_assert_int_eq(csv_rows(ball, header, sizeof header), 201);
    ck_assert_str_eq(header, "t,x,y,vx,vy,spin,state");
    ck_assert_msg(strstr(r1, "\n0,-2,-2,0,0,0,0,") != NULL, "robot 1's row 0 is its start, at rest");
    ck_assert_msg(strstr(r2, "\n0,-2,2,0,0,0,0,") != NULL, "robot 2's row 0 is its start, at rest");
    /* robot 1 reaches about 1 m/s along x; robot 2 stays where it is */
    ck_assert_near(last_value(r1, 0), 2.0, 0.0);
    ck_assert_near(last_value(r1, 4), 1.0, 0.05);
    ck_assert_msg(last_value(r1, 1) > -1.0, "robot 1 drove forward (x = %g)", last_value(r1, 1));
    ck_assert_near(last_value(r2, 1), -2.0, 1e-3);
    ck_assert_near(last_value(r2, 2), 2.0, 1e-3);
    ck_assert_near(last_value(r2, 4), 0.0, 1e-3);
    /* the ball at rest stays resting, every row */
    for (const char *line = strchr(ball, '\n') + 1; *line; line = strchr(line, '\n') + 1) {
        double t, x, y, vx, vy, spin;
        char state[16];
        ck_assert_int_eq(sscanf(line, "%lf,%lf,%lf,%lf,%lf,%lf,%15[a-z]", &t, &x, &y, &vx, &vy, &spin, state), 7);
        ck_assert_near(x, 3.0, 0.0);
        ck_assert_near(y, 1.0, 0.0);
        ck_assert_near(hypot(vx, vy) + spin, 0.0, 0.0);
        ck_assert_str_eq(state, "resting");
    }
    free(r1);
    free(r2);
    free(ball);

    /* the same run again: the same bytes (and no notice with --no-plots) */
    ck_assert_int_eq(omnisim("run case.ini -o again --no-plots"), 0);
    err = read_file_in(dir, "err.txt");
    ck_assert_msg(err[0] == '\0', MSG_TEXT, err);
    free(err);
    size_t na, nb;
    char pa[512], pb[512];
    snprintf(pa, sizeof pa, "%s/out/case-robot1.csv", dir);
    snprintf(pb, sizeof pb, "%s/again/case-robot1.csv", dir);
    char *a = read_whole_file(pa, &na), *b = read_whole_file(pb, &nb);
    ck_assert_uint_eq(na, nb);
    ck_assert_int_eq(memcmp(a, b, na), 0);
    free(a);
    free(b);
}
END_TEST

/* A ball given a start velocity rolls, slows on the carpet and is written as rolling; no [ball]: no ball CSV. */
START_TEST(run_rolls_the_ball_and_writes_no_ball_csv_without_one)
{
    write_case("[sim]\nduration = 1\n[team]\nrobots = 1\n[robot]\nx = -3\ny = -3\n[ball]\nx = 0\ny = 0\nvx = 1\n"
               "[output]\ninterval = 0.1\nplots = no\nfield = no\n");
    ck_assert_int_eq(omnisim("run case.ini -o out"), 0);
    char *ball = read_file_in(dir, "out/case-ball.csv");
    ck_assert_ptr_nonnull(ball);
    char header[256];
    ck_assert_int_eq(csv_rows(ball, header, sizeof header), 11);
    double x = last_value(ball, 1), vx = last_value(ball, 3);
    ck_assert_msg(vx > 0.5 && vx < 1.0, "the ball slows down (vx = %g after 1 s)", vx);
    ck_assert_msg(x > 0.5 && x < 1.0, "the ball rolled on (x = %g after 1 s)", x);
    ck_assert_msg(strstr(ball, "\n1,") != NULL && strstr(strstr(ball, "\n1,"), ",rolling\n") != NULL,
                  "rolling at t = 1: " MSG_TEXT, ball);
    free(ball);

    write_case("[sim]\nduration = 0.1\n[team]\nrobots = 2\n[output]\nplots = no\nfield = no\n");
    ck_assert_int_eq(omnisim("run case.ini -o noball"), 0);
    char path[512];
    snprintf(path, sizeof path, "%s/noball", dir);
    ck_assert_int_eq(count_files(path), 2);
}
END_TEST

/* The team's pictures as [output] and --no-plots ask, from the scenario; a picture that cannot be
 * drawn fails the run and leaves no output. */
START_TEST(run_draws_the_team_pictures_as_asked)
{
    static const char base[] = "[sim]\nduration = 0.5\n[team]\nrobots = 2\n[ball]\nx = 3\n[command]\n0 = 1 0 0\n"
                               "[output]\ninterval = 0.01\n";
    char text[512], path[512];
    snprintf(text, sizeof text, "%splots = no\n", base);
    write_case(text);
    ck_assert_int_eq(omnisim("run case.ini -o field"), 0);
    snprintf(path, sizeof path, "%s/field", dir);
    ck_assert_int_eq(count_files(path), 3 + 1);
    char *picture = read_file_in(dir, "field/case-field.png");
    ck_assert_msg(picture != NULL && memcmp(picture, "\x89PNG", 4) == 0, "no field view");
    free(picture);

    snprintf(text, sizeof text, "%sfield = no\n", base);
    write_case(text);
    ck_assert_int_eq(omnisim("run case.ini -o figures"), 0);
    snprintf(path, sizeof path, "%s/figures", dir);
    ck_assert_int_eq(count_files(path), 3 + 4);
    ck_assert_int_eq(omnisim("run case.ini -o none --no-plots"), 0);
    snprintf(path, sizeof path, "%s/none", dir);
    ck_assert_int_eq(count_files(path), 3);

    /* A gnuplot that fails: exit status 1, no CSV and no picture left. */
    char bin[600];
    install_fake_program(dir, "gnuplot", "cat > /dev/null\necho 'broken' >&2\nexit 1\n", bin, sizeof bin);
    write_case(base);
    char cmd[2400];
    snprintf(cmd, sizeof cmd, "cd '%s' && PATH='%s' '%s' run case.ini -o failed > out.txt 2> err.txt", dir, bin,
             cli_path());
    ck_assert_int_eq(run_shell(cmd), 1);
    char *err = read_file_in(dir, "err.txt");
    ck_assert_msg(strstr(err, "gnuplot failed") != NULL, MSG_TEXT, err);
    free(err);
    snprintf(path, sizeof path, "%s/failed", dir);
    ck_assert_int_eq(count_files(path), 0);
}
END_TEST

/* The state column of the row at time t (to the CSV's 9 digits) of a ball CSV, into state. */
static void ball_state_at(const char *csv, double t, char *state, size_t size, double *x)
{
    for (const char *line = strchr(csv, '\n') + 1; *line; line = strchr(line, '\n') + 1) {
        char *end;
        if (fabs(strtod(line, &end) - t) > 1e-6)
            continue;
        *x = strtod(end + 1, NULL);
        const char *last = strchr(line, '\n');
        const char *comma = last;
        while (comma > line && comma[-1] != ',')
            comma--;
        snprintf(state, size, "%.*s", (int)(last - comma), comma);
        return;
    }
    ck_abort_msg("no row at t = %g", t);
}

/* The shipped pass (scenarios/team_pass.ini) does what its comment says. */
START_TEST(the_shipped_pass_reaches_robot_2)
{
    char args[4200];
    snprintf(args, sizeof args, "run '%s/scenarios/team_pass.ini' -o out --no-plots", source_root());
    ck_assert_int_eq(omnisim(args), 0);
    char *ball = read_file_in(dir, "out/team_pass-ball.csv");
    ck_assert_ptr_nonnull(ball);
    static const struct {
        double t;
        const char *state;
    } expect[] = {{1.0, "resting"}, {1.3, "held"}, {1.55, "sliding"}, {2.0, "rolling"}, {3.0, "rolling"},
                  {3.5, "held"}, {4.0, "held"}};
    char state[16];
    double x;
    for (size_t k = 0; k < sizeof expect / sizeof expect[0]; k++) {
        ball_state_at(ball, expect[k].t, state, sizeof state, &x);
        ck_assert_msg(strcmp(state, expect[k].state) == 0, "t = %g: the ball is %s, not %s", expect[k].t, state,
                      expect[k].state);
    }
    ck_assert_near(x, 2.737, 0.01); /* in robot 2's mouth */
    free(ball);
}
END_TEST

/* The value of column col in the row at time t of a CSV. */
static double value_at(const char *csv, double t, int col)
{
    for (const char *line = strchr(csv, '\n') + 1; *line; line = strchr(line, '\n') + 1) {
        char *end;
        if (fabs(strtod(line, &end) - t) > 1e-6)
            continue;
        for (int c = 1; c <= col; c++)
            end = strchr(end, ',') + 1;
        return strtod(end, NULL);
    }
    ck_abort_msg("no row at t = %g", t);
    return NAN;
}

/* The ball's states at the given times, as a shipped scenario's comment says. */
static void expect_ball_states(const char *ball, const double *t, const char *const *states, size_t count)
{
    char state[16];
    double x;
    for (size_t k = 0; k < count; k++) {
        ball_state_at(ball, t[k], state, sizeof state, &x);
        ck_assert_msg(strcmp(state, states[k]) == 0, "t = %g: the ball is %s, not %s", t[k], state, states[k]);
    }
}

/* The shipped dribble and turn (scenarios/dribble_turn.ini) does what its comment says. */
START_TEST(the_shipped_dribble_turn_keeps_the_ball)
{
    char args[4200];
    snprintf(args, sizeof args, "run '%s/scenarios/dribble_turn.ini' -o out --no-plots", source_root());
    ck_assert_int_eq(omnisim(args), 0);
    char *ball = read_file_in(dir, "out/dribble_turn-ball.csv"), *robot = read_file_in(dir, "out/dribble_turn-robot1.csv");
    ck_assert_ptr_nonnull(ball);
    ck_assert_ptr_nonnull(robot);
    static const double t[] = {1.0, 1.08, 2.0, 3.0, 4.0, 5.0, 6.0};
    static const char *const states[] = {"resting", "held", "held", "held", "held", "held", "held"};
    expect_ball_states(ball, t, states, sizeof t / sizeof t[0]);
    /* columns: normal1, normal2, normal3 are 11, 18, 25 (0-based) */
    const double front = value_at(robot, 1.5, 11) - value_at(robot, 0.5, 11);
    const double front2 = value_at(robot, 1.5, 18) - value_at(robot, 0.5, 18);
    const double back = value_at(robot, 1.5, 25) - value_at(robot, 0.5, 25);
    ck_assert_msg(fabs(front - 0.99) < 0.02 && fabs(front2 - 0.99) < 0.02 && fabs(back + 0.70) < 0.02,
                  "loads changed by %.4f, %.4f, %.4f N", front, front2, back);
    ck_assert_near(front + front2 + back, 0.3 * 0.43 * 9.81, 0.01);
    ck_assert_near(last_value(robot, 3), 3.143, 0.005);
    free(ball);
    free(robot);
}
END_TEST

/* The shipped kick (scenarios/kick_at_goal.ini) ends in the net. */
START_TEST(the_shipped_kick_ends_in_the_net)
{
    char args[4200];
    snprintf(args, sizeof args, "run '%s/scenarios/kick_at_goal.ini' -o out --no-plots", source_root());
    ck_assert_int_eq(omnisim(args), 0);
    char *ball = read_file_in(dir, "out/kick_at_goal-ball.csv");
    ck_assert_ptr_nonnull(ball);
    static const double t[] = {1.0, 1.02, 1.99, 2.01, 2.45, 3.41, 5.0};
    static const char *const states[] = {"resting", "held", "held", "sliding", "sliding", "resting", "resting"};
    expect_ball_states(ball, t, states, sizeof t / sizeof t[0]);
    ck_assert_msg(value_at(ball, 2.48, 1) < 9.0 && value_at(ball, 2.49, 1) >= 9.0, "crosses the line at 2.49 s");
    ck_assert_near(last_value(ball, 1), 9.39, 0.001);
    ck_assert(fabs(last_value(ball, 2)) < 0.002);
    free(ball);
}
END_TEST

START_TEST(failed_team_runs_write_nothing)
{
    /* bad input: exit 2, the place named */
    write_case(HEAD "[robot.2]\nmass = -3\n");
    ck_assert_int_eq(omnisim("run case.ini -o out"), 2);
    char *err = read_file_in(dir, "err.txt");
    ck_assert_msg(strstr(err, "case.ini:6: mass = -3: must be > 0") != NULL, MSG_TEXT, err);
    free(err);
    /* diverged (explicit RK4 at 1 ms with the armature inductance on): exit 1, no file left */
    write_case(team_ini);
    ck_assert_int_eq(omnisim("run case.ini -o out --set sim.integrator=rk4 --set motor.inductance=8.2e-5"), 1);
    err = read_file_in(dir, "err.txt");
    ck_assert_msg(strstr(err, ": robot 1: the simulation diverged at t =") != NULL, MSG_TEXT, err);
    free(err);
    char path[512];
    snprintf(path, sizeof path, "%s/out", dir);
    ck_assert_int_eq(count_files(path), 0);
    /* a command that takes one robot says so */
    ck_assert_int_eq(omnisim("sweep case.ini --vary robot.mass=15,17 -o sweep"), 2);
    err = read_file_in(dir, "err.txt");
    ck_assert_msg(strstr(err, "case.ini:4: [team]: a team scenario") != NULL, MSG_TEXT, err);
    free(err);
}
END_TEST

START_TEST(check_prints_the_team)
{
    write_case(HEAD "[robot.2]\nmass = 20\nx = 1.5\n[robot.2.wheel.1]\nradius = 0.06\n[ball]\nx = 0.5\n"
                    "[command]\n0 = 1 0 0\n[robot.2.command]\n0 = 0 1 0\n[kick]\n0.5 = 2\n[robot.1.dribble]\n0 = on\n");
    ck_assert_int_eq(omnisim("check case.ini"), 0);
    char *out = read_file_in(dir, "out.txt");
    static const char *const lines[] = {
        "robot.mass = 17 kg",  /* the file's robot, as check prints one */
        "team.robots = 2\n",   "robot.2.x = 1.5 m\n", "ball.x = 0.5 m\n",
        "ball.mass = 0.43 kg\n", "field.walls = yes\n",
        "robot.2.mass = 20 kg\n", "robot.2.wheel.1.radius = 0.06 m\n",
        "robot.2.command.frame = local\n",
        "robot.2.command.0 = 0 1 0 m/s m/s rad/s\n", "kick.0.5 = 2 N s\n", "robot.1.dribble.0 = on\n",
        "# robot 1 follows the file's [command], [external], [kick]\n",
        "# robot 2 follows the file's [external], [dribble], [kick]\n"};
    for (size_t k = 0; k < sizeof lines / sizeof lines[0]; k++)
        ck_assert_msg(strstr(out, lines[k]) != NULL, "check output lacks '%s':\n" MSG_TEXT, lines[k], out);
    /* robot 2's loads follow its own mass */
    const char *normal = strstr(out, "robot.2.wheel.1.normal = ");
    ck_assert_msg(normal != NULL, "check output lacks robot 2's loads:\n" MSG_TEXT, out);
    ck_assert_near(strtod(normal + strlen("robot.2.wheel.1.normal = "), NULL), 20.0 * 9.81 / 3.0, TOL(1e-9, 1e-4));
    ck_assert_msg(strstr(out, "robot.1.mass") == NULL, "robot 1's mass is the file's");
    ck_assert_msg(strstr(out, "robot.2.wheel.2.radius") == NULL, "robot 2's wheel 2 is the file's");
    /* every key of the team's table, once or robot by robot */
    for (size_t k = 0; k < omni_team_param_count; k++) {
        const omni_param_info *info = &omni_team_param_table[k];
        char once[128], robot1[128];
        snprintf(once, sizeof once, "\n%s.%s = ", info->section, info->key);
        if (strcmp(info->section, "robot") == 0)
            snprintf(robot1, sizeof robot1, "\nrobot.1.%s = ", info->key);
        else
            snprintf(robot1, sizeof robot1, "\nrobot.1.%s.%s = ", info->section, info->key);
        ck_assert_msg(strstr(out, once) != NULL || strstr(out, robot1) != NULL, "check output lacks %s.%s",
                      info->section, info->key);
    }
    free(out);
}
END_TEST

Suite *suite_team_scenario(void)
{
    Suite *s = suite_create("team_scenario");
    TCase *tc = tcase_create("loader");
    tcase_add_checked_fixture(tc, setup, teardown);
    tcase_add_test(tc, team_sections_resolve);
    tcase_add_test(tc, robots_follow_the_file_unless_their_own);
    tcase_add_test(tc, bad_team_input_names_file_and_line);
    tcase_add_test(tc, commands_of_one_robot_refuse_a_team);
    tcase_add_test(tc, set_reaches_the_team_keys);
    tcase_add_test(tc, single_robot_files_load_unchanged);
    suite_add_tcase(s, tc);
    tc = tcase_create("run");
    tcase_add_checked_fixture(tc, setup, teardown);
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, run_writes_a_csv_per_robot_and_the_ball);
    tcase_add_test(tc, run_rolls_the_ball_and_writes_no_ball_csv_without_one);
    tcase_add_test(tc, run_draws_the_team_pictures_as_asked);
    tcase_add_test(tc, the_shipped_pass_reaches_robot_2);
    tcase_add_test(tc, the_shipped_dribble_turn_keeps_the_ball);
    tcase_add_test(tc, the_shipped_kick_ends_in_the_net);
    tcase_add_test(tc, failed_team_runs_write_nothing);
    tcase_add_test(tc, check_prints_the_team);
    suite_add_tcase(s, tc);
    return s;
}

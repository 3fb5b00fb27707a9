/* SPDX-License-Identifier: MIT */
/* The scenario loader: resolution, --set, and every class of bad input. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "scenario/scenario.h"
#include "suites.h"
#include "test_util.h"

static char dir[] = "/tmp/omnisim-scenario-XXXXXX";
static scenario *sc, *from_source;

static void setup(void)
{
    make_temp_dir(dir);
    sc = malloc(sizeof *sc);
    from_source = malloc(sizeof *from_source);
}

static void teardown(void)
{
    remove_temp_dir(dir);
    strcpy(dir, "/tmp/omnisim-scenario-XXXXXX");
    free(sc);
    free(from_source);
}

/* scenario_load, checked against the file read once (scenario_source, as a
 * sweep loads its points): the same outcome, message and scenario, also
 * when the source is loaded a second time. */
static int load_both(const char *path, const char *const *sets, size_t set_count, char *err, size_t size)
{
    memset(sc, 0x5A, sizeof *sc);
    const int rc = scenario_load(sc, path, sets, set_count, err, size);
    char source_err[4096];
    scenario_source *src = scenario_source_read(path, source_err, sizeof source_err);
    for (int round = 0; round < 2; round++) {
        int source_rc = -1;
        memset(from_source, 0x5A, sizeof *from_source);
        if (src != NULL)
            source_rc = scenario_source_load(from_source, src, sets, set_count, source_err, sizeof source_err);
        ck_assert_int_eq(source_rc, rc);
        ck_assert_msg(rc == 0 || strncmp(source_err, err, size - 1) == 0, "'%s' read once: '%s'", err, source_err);
        ck_assert_msg(rc != 0 || memcmp(sc, from_source, sizeof *sc) == 0, "%s read once: another scenario", path);
    }
    scenario_source_free(src);
    return rc;
}

/* Writes text to DIR/name.ini and loads it; returns the loader's status. */
static int load_text(const char *text, const char *const *sets, size_t set_count, char *err, size_t size)
{
    char path[256];
    snprintf(path, sizeof path, "%s/case.ini", dir);
    FILE *f = fopen(path, "w");
    ck_assert_ptr_nonnull(f);
    fputs(text, f);
    fclose(f);
    return load_both(path, sets, set_count, err, size);
}

static void expect_error(const char *text, int line, const char *fragment)
{
    char err[4096], place[64];
    ck_assert_msg(load_text(text, NULL, 0, err, sizeof err) != 0, "accepted:\n%s", text);
    snprintf(place, sizeof place, "case.ini:%d: ", line);
    if (line > 0)
        ck_assert_msg(strstr(err, place) != NULL, "'%s' does not name line %d", err, line);
    ck_assert_msg(strstr(err, fragment) != NULL, "'%s' does not say '%s'", err, fragment);
}

/* Writes size bytes (NULs and all) to DIR/case.ini and loads it. */
static int load_bytes(const char *bytes, size_t size, char *err, size_t err_size)
{
    char path[256];
    snprintf(path, sizeof path, "%s/case.ini", dir);
    FILE *f = fopen(path, "wb");
    ck_assert_ptr_nonnull(f);
    ck_assert_uint_eq(fwrite(bytes, 1, size, f), size);
    fclose(f);
    return load_both(path, NULL, 0, err, err_size);
}

static void expect_bytes_error(const char *bytes, size_t size, int line, const char *fragment)
{
    char err[4096], place[64];
    ck_assert_msg(load_bytes(bytes, size, err, sizeof err) != 0, "accepted:\n%s", bytes);
    snprintf(place, sizeof place, "case.ini:%d: ", line);
    ck_assert_msg(strstr(err, place) != NULL, "'%s' does not name line %d", err, line);
    ck_assert_msg(strstr(err, fragment) != NULL, "'%s' does not say '%s'", err, fragment);
}

/* Loads text with one --set and expects an error naming the --set and saying fragment. */
static void expect_set_error(const char *text, const char *set, const char *fragment)
{
    char err[4096], place[256];
    const char *sets[] = {set};
    ck_assert_msg(load_text(text, sets, 1, err, sizeof err) != 0, "accepted --set %s", set);
    snprintf(place, sizeof place, "--set %s: ", set);
    ck_assert_msg(strstr(err, place) != NULL, "'%s' does not name the --set", err);
    ck_assert_msg(strstr(err, fragment) != NULL, "'%s' does not say '%s'", err, fragment);
}

START_TEST(resolves_sections_and_defaults)
{
    char err[4096];
    int rc = load_text("[sim]\nduration = 2 ; inline comment\n[wheel]\nradius = 0.06\n"
                       "[wheel.2]\nradius = 0.07   # hash comment\nnormal = 40\n"
                       "[friction]\nmu_max = 0.3\n[wheel.3]\nmu_max = 0.2\n"
                       "[command]\n1.5 = 1 0 0\n0 = 0 0 1\n",
                       NULL, 0, err, sizeof err);
    ck_assert_msg(rc == 0, "%s", err);
    ck_assert_str_eq(sc->name, "case");
    ck_assert_near(sc->duration, 2.0, 0.0);
    ck_assert_near(omni_to_double(sc->params.wheel[0].radius), 0.06, TOL(1e-15, 1e-7));
    ck_assert_near(omni_to_double(sc->params.wheel[1].radius), 0.07, TOL(1e-15, 1e-7));
    ck_assert_near(omni_to_double(sc->params.wheel[1].normal), 40.0, 0.0);
    ck_assert_near(omni_to_double(sc->params.wheel[0].normal), 17.0 * 9.81 / 3.0, TOL(1e-9, 1e-5));
    ck_assert_near(omni_to_double(sc->params.wheel[0].mu_max), 0.3, TOL(1e-15, 1e-7));
    ck_assert_near(omni_to_double(sc->params.wheel[2].mu_max), 0.2, TOL(1e-15, 1e-7));
    ck_assert_uint_eq(sc->command_count, 2);
    ck_assert_near(sc->command[0].t, 0.0, 0.0); /* sorted */
    omni_inputs in;
    omni_inputs_init(NULL, &in);
    scenario_inputs_at(sc, 1.499, &in);
    ck_assert_near(omni_to_double(in.setpoint[2]), 1.0, 0.0);
    scenario_inputs_at(sc, 1.5, &in);
    ck_assert_near(omni_to_double(in.setpoint[0]), 1.0, 0.0);
    /* the next event, as the run loops use it to skip unchanged schedules */
    ck_assert_near(scenario_next_event(sc, 0.0), 1.5, 0.0);
    ck_assert_near(scenario_next_event(sc, 1.499), 1.5, 0.0);
    ck_assert_msg(isinf(scenario_next_event(sc, 1.5)), "no event after the last");
}
END_TEST

START_TEST(set_overrides_as_if_in_the_file)
{
    char err[4096];
    const char *sets[] = {"wheel.2.normal=48", "robot.mass = 20", "command.0.5=0 1 0"};
    int rc = load_text("[sim]\nduration = 1\n[robot]\nmass = 17\n", sets, 3, err, sizeof err);
    ck_assert_msg(rc == 0, "%s", err);
    ck_assert_near(omni_to_double(sc->params.wheel[1].normal), 48.0, 0.0);
    ck_assert_near(omni_to_double(sc->params.mass), 20.0, 0.0);
    ck_assert_uint_eq(sc->command_count, 1);
    const char *bad[] = {"wheel.2.normal=abc"};
    ck_assert_int_ne(load_text("[sim]\nduration = 1\n", bad, 1, err, sizeof err), 0);
    ck_assert_msg(strstr(err, "--set wheel.2.normal=abc") != NULL, "%s", err);
    const char *malformed[] = {"mass=3"};
    ck_assert_int_ne(load_text("[sim]\nduration = 1\n", malformed, 1, err, sizeof err), 0);
    ck_assert_msg(strstr(err, "SECTION.KEY=VALUE") != NULL, "%s", err);
}
END_TEST

START_TEST(bad_input_names_file_and_line)
{
    expect_error("[sim]\nduration = 1\n[robt]\nmass = 3\n", 3, "unknown section [robt]");
    expect_error("[sim]\nduration = 1\n[robt]\n", 3, "unknown section [robt]");
    expect_error("[sim]\nduration = 1\n[robot]\nmas = 3\n", 4, "unknown key 'mas'");
    expect_error("[sim]\nduration = 1\n[robot]\nmass = 3\nmass = 4\n", 5, "duplicate key");
    expect_error("[sim]\nduration = 1\n[robot]\nmass = 3kg\n", 4, "not a finite number");
    expect_error("[sim]\nduration = 1\n[robot]\nmass = nan\n", 4, "not a finite number");
    expect_error("[sim]\nduration = 1\n[robot]\nmass = inf\n", 4, "not a finite number");
    expect_error("[sim]\nduration = 1\n[robot]\nmass = -17\n", 4, "must be > 0");
    expect_error("[sim]\nduration = 1\n[wheel.2]\nradius = 0\n", 4, "must be > 0");
    expect_error("[sim]\nduration = 1\n[robot]\nwheels = 7\n", 4, "3 to 6 wheels");
    expect_error("[sim]\nduration = 1\n[wheel.4]\nradius = 0.05\n", 3, "wheels 1 to 3");
    expect_error(
        "[sim]\nduration = 1\n[wheel.1]\nangle_deg = 0\n[wheel.2]\nangle_deg = 0\n[wheel.3]\nangle_deg = 180\n", 0,
        "uncontrollable");
    expect_error("[sim]\nduration = 1\n[command]\n0 = 1 0\n", 4, "expected 3 values");
    expect_error("[sim]\nduration = 1\n[command]\n0 = 1 x 0\n", 4, "finite numbers");
    expect_error("[sim]\nduration = 1\n[command]\nsoon = 1 0 0\n", 4, "not a time");
    expect_error("[sim]\nduration = 1\n[command]\n1 = 1 0 0\n1.0 = 0 0 0\n", 5, "given twice");
    expect_error("[robot]\nmass = 17\n", 0, "duration is required");
    expect_error("[sim]\nduration = 1\n[friction]\nmodel = coulomb\n", 4, "must be one of atan, linear, table");
    expect_error("[sim]\nduration = 1\nthis line is not ini\n", 3, "syntax error");
    expect_error("[sim]\nduration = 1\n[controller]\nperiod = 0.0015\n", 4, "whole multiple of sim.dt");
    expect_error("[sim]\nduration = 1\n[controller]\ntype = none\n", 4, "frame = voltage");
    expect_error("[sim]\nduration = 1\n[can]\nnode = 16\n", 4, "0 to 15");
    expect_error("[sim]\nduration = 1\n[friction]\nmodel = table\ntable = 0:0, 0.1\n", 5, "slip:mu");
}
END_TEST

/* Every time over sim.dt that becomes an integer count is range-checked at
 * load (an interval of 1e17 s made a step counter of 0, then a modulo by it). */
START_TEST(step_counts_are_range_checked)
{
    expect_set_error("[sim]\nduration = 3\n", "output.interval=1e17", "more than 1e+15 steps");
    expect_error("[sim]\nduration = 1\ndt = 0x1p-1074\n", 3, "sim.duration = 1 s over sim.dt = "); /* (0 in float) */
    expect_error("[sim]\nduration = 1e7\ndt = 1e-9\n", 3, "sim.duration = 1e+07 s over sim.dt = 1e-09 s");
#if !defined(OMNI_NUM_FIXED) /* (steps below its resolution of 2^-32 s) */
    expect_error("[sim]\nduration = 1e-6\ndt = 1e-10\n", 3, "controller.period = 0.001 s over sim.dt");
    expect_error("[sim]\nduration = 1e-12\ndt = 1e-15\n[controller]\nperiod = 1e-12\n[can]\nperiod = 10\n", 7,
                 "can.period = 10 s over sim.dt = 1e-15 s is more than 1e+15 steps");
    expect_error("[sim]\nduration = 1e-12\ndt = 1e-15\n[controller]\nperiod = 1e-12\n[can]\ntimeout = 1e6\n", 7,
                 "can.timeout");
#endif
    /* a duration is a whole number of steps, as output.interval is */
    expect_error("[sim]\nduration = 1.0005\n", 2, "sim.duration = 1.0005 s must be a whole multiple of sim.dt");
    expect_error("[sim]\nduration = 1\n[output]\ninterval = 0.0015\n", 4, "whole multiple of sim.dt");
    char err[4096];
    ck_assert_msg(load_text("[sim]\nduration = 1.5\ndt = 0.0005\n", NULL, 0, err, sizeof err) == 0, "%s", err);
    /* the run that died of SIGFPE: an input error, and nothing written */
    char cmd[8192];
    snprintf(cmd, sizeof cmd,
             "'%s' run '%s/scenarios/paper_fig5.ini' -o '%s/out' --no-plots --set output.interval=1e17 "
             "2> '%s/err.txt'",
             cli_path(), source_root(), dir, dir);
    ck_assert_int_eq(run_shell(cmd), 2);
    char *message = read_file_in(dir, "err.txt");
    ck_assert_msg(message != NULL && strstr(message, "--set output.interval=1e17: ") != NULL, "%s", message);
    free(message);
    snprintf(cmd, sizeof cmd, "test -z \"$(ls -A '%s/out' 2>/dev/null)\"", dir);
    ck_assert_msg(run_shell(cmd) == 0, "a file was left in %s/out", dir);
}
END_TEST

/* A header is the whole line; text after it, a missing ']' and unknown
 * sections however many headers come first are errors on their own line. */
START_TEST(headers_are_whole_lines)
{
    expect_error("[sim]\nduration = 1\n[robot] mass = -5\n", 3, "text after the section header [robot]");
    expect_error("[sim]\nduration = 1\n[robot]]\nmass = 3\n", 3, "text after the section header");
    expect_error("[sim]\nduration = 1\n[robot\nmass = 3\n", 3, "'[' without ']'");
    expect_error("[sim\nduration = 1\n", 1, "'[' without ']'");
    expect_error("[sim]\nduration = 1\n[robot] ; a comment\nmass = 3\n[robot]x\n", 5, "text after");
    /* (50 characters: inih would cut the name) */
    expect_error("[sim]\nduration = 1\n[frictionfrictionfrictionfrictionfrictionfrictionab]\n", 3, "longer than 49");
    size_t size = 300 * 12 + 64;
    char *text = malloc(size);
    strcpy(text, "[sim]\nduration = 1\n");
    for (int k = 0; k < 300; k++)
        strcat(text, "[robot]\n");
    strcat(text, "[robt]\n");
    expect_error(text, 303, "unknown section [robt]");
    strcpy(text, "[sim]\nduration = 1\n");
    for (int k = 0; k < 257; k++)
        snprintf(text + strlen(text), size - strlen(text), "[s%d]\n", k);
    expect_error(text, 258, "more than 256 different [sections]"); /* [sim] and s0 to s254 are 256 */
    strcpy(text, "[sim]\nduration = 1\n[command]\n[sim]\n[external]\n[output]\n[can]\n[robot]\n");
    for (int k = 0; k < 250; k++)
        snprintf(text + strlen(text), size - strlen(text), "[wheel.%d]\n", k % 3 + 1);
    char err[4096];
    ck_assert_msg(load_text(text, NULL, 0, err, sizeof err) == 0, "%s", err);
    free(text);
}
END_TEST

/* Scenario files are UTF-8 text: NUL, control bytes outside comments and
 * invalid UTF-8 are errors with the line; a BOM and CRLF are fine. */
START_TEST(files_are_text)
{
    static const char nul_line[] = "[sim]\nduration = 1\n\0[robot]\nmass = -5\n";
    expect_bytes_error(nul_line, sizeof nul_line - 1, 3, "NUL byte");
    static const char nul_inside[] = "[sim]\nduration = 1\n[robot]\nmass = 3\0 -5\n";
    expect_bytes_error(nul_inside, sizeof nul_inside - 1, 4, "NUL byte");
    static const char nul_comment[] = "[sim]\nduration = 1 # \0\n";
    expect_bytes_error(nul_comment, sizeof nul_comment - 1, 2, "NUL byte");
    expect_error("[sim]\nduration = 1\x01\n", 2, "control character 0x01");
    expect_error("[sim]\nduration = 1\r2\n", 2, "control character 0x0d");
    expect_error("[sim]\nduration = 1\n[robot]\nmass = 3\x1b[0m\n", 4, "control character 0x1b");
    expect_error("[sim]\nduration = 1\n[robot]\nmass = 3\xff\n", 4, "not UTF-8");
    expect_error("[sim]\nduration = 1\n# caf\xe9\n", 3, "not UTF-8");      /* Latin-1 */
    expect_error("[sim]\nduration = 1\n# \xc0\xaf\n", 3, "not UTF-8");     /* overlong '/' */
    expect_error("[sim]\nduration = 1\n# \xed\xa0\x80\n", 3, "not UTF-8"); /* a surrogate */
    expect_error("[sim]\nduration = 1\n# \xe2\x82\n", 3, "not UTF-8");     /* cut short */
    char err[4096];
    int rc = load_text("\xef\xbb\xbf[sim]\r\nduration = 2\r\n; \x01 in a comment \xcf\x89\r\n[robot]\r\n"
                       "mass = 20   # \xe2\x80\x94 \x7f\r\n",
                       NULL, 0, err, sizeof err);
    ck_assert_msg(rc == 0, "%s", err);
    ck_assert_near(sc->duration, 2.0, 0.0);
    ck_assert_near(omni_to_double(sc->params.mass), 20.0, 0.0);
    /* a BOM on a later line is not a BOM */
    expect_error("[sim]\nduration = 1\n\xef\xbb\xbf[robot]\n", 3, "syntax error");
}
END_TEST

/* Set-points and external forces are bounded, so that no wheel set-point,
 * voltage or force is infinite in any number type. */
START_TEST(schedule_values_are_bounded)
{
    expect_error("[sim]\nduration = 1\n[command]\n0 = 1e308 0 0\n", 4, "value 1 = 1e+308 is out of range");
    expect_error("[sim]\nduration = 1\n[command]\n0 = 0 -2e6 0\n", 4, "at most 1e+06 in magnitude");
    expect_error("[sim]\nduration = 1\n[command]\nframe = wheels\n0 = 0 0 1e7\n", 5, "value 3");
    expect_error("[sim]\nduration = 1\n[external]\n0.5 = 0 0 -1e9\n", 4, "out of range");
    char err[4096];
    ck_assert_msg(load_text("[sim]\nduration = 1\n[command]\n0 = 1e6 -1e6 0\n[external]\n0 = 1e6 0 0\n", NULL, 0,
                            err, sizeof err) == 0,
                  "%s", err);
}
END_TEST

START_TEST(friction_table_items_are_all_given)
{
    const char *head = "[sim]\nduration = 1\n[friction]\nmodel = table\n";
    char text[512];
    snprintf(text, sizeof text, "%stable = 0:0,,0.1:0.25\n", head);
    expect_error(text, 5, "item 2 is empty");
    snprintf(text, sizeof text, "%stable = 0:0, 0.1:0.25,\n", head);
    expect_error(text, 5, "item 3 is empty");
    snprintf(text, sizeof text, "%stable = , 0:0, 0.1:0.25\n", head);
    expect_error(text, 5, "item 1 is empty");
    char err[4096];
    snprintf(text, sizeof text, "%stable = 0:0, 0.02:0.2 ,0.1:0.25\n", head);
    ck_assert_msg(load_text(text, NULL, 0, err, sizeof err) == 0, "%s", err);
    ck_assert_int_eq(sc->params.table_count, 3);
}
END_TEST

/* The first error ends the reading: 200 000 [command] lines (15 s before,
 * as every later key was looked up among the first 16 384) stop at the
 * line after the last key the loader holds. */
START_TEST(first_error_ends_the_reading)
{
    const int lines = 200000;
    char *text = malloc((size_t)lines * 24 + 64);
    size_t used = (size_t)sprintf(text, "[sim]\nduration = 1\n[command]\n");
    for (int k = 0; k < lines; k++)
        used += (size_t)sprintf(text + used, "%d.5 = 1 0 0\n", k);
    expect_error(text, 16387, "too many keys");
    free(text);
}
END_TEST

START_TEST(missing_file_is_an_error)
{
    char err[4096];
    ck_assert_int_ne(load_both("/nonexistent/x.ini", NULL, 0, err, sizeof err), 0);
    ck_assert_msg(strstr(err, "/nonexistent/x.ini: cannot open") != NULL, "%s", err);
    ck_assert_int_ne(load_both(dir, NULL, 0, err, sizeof err), 0); /* a folder */
    ck_assert_msg(strstr(err, "not a regular file") != NULL, "%s", err);
    /* Binary garbage: an error, and a printable one. */
    char path[256];
    snprintf(path, sizeof path, "%s/garbage.ini", dir);
    FILE *f = fopen(path, "wb");
    for (int k = 0; k < 3000; k++)
        fputc((k * 7919 + 13) % 256, f);
    fclose(f);
    ck_assert_int_ne(load_both(path, NULL, 0, err, sizeof err), 0);
    for (const char *c = err; *c; c++)
        ck_assert_msg((unsigned char)*c >= 0x20 && (unsigned char)*c < 0x7f, "unprintable byte in '%s'", err);
}
END_TEST

START_TEST(every_shipped_scenario_loads)
{
    static const char *const names[] = {"paper_fig5", "equal_loads", "spin_in_place", "command_sequence",
                                        "four_wheels", "cog_offset", "dynamic_braking", "motor_step"};
    for (size_t k = 0; k < sizeof names / sizeof names[0]; k++) {
        char path[4096], err[4096];
        snprintf(path, sizeof path, "%s/scenarios/%s.ini", source_root(), names[k]);
        ck_assert_msg(load_both(path, NULL, 0, err, sizeof err) == 0, "%s", err);
        static const char *const sets[] = {"robot.mass=12", "friction.k=300", "sim.seed=7"};
        ck_assert_msg(load_both(path, sets, 3, err, sizeof err) == 0, "%s", err);
    }
}
END_TEST

Suite *suite_scenario(void)
{
    Suite *s = suite_create("scenario");
    TCase *tc = tcase_create("loader");
    tcase_add_checked_fixture(tc, setup, teardown);
    tcase_add_test(tc, resolves_sections_and_defaults);
    tcase_add_test(tc, set_overrides_as_if_in_the_file);
    tcase_add_test(tc, bad_input_names_file_and_line);
    tcase_add_test(tc, step_counts_are_range_checked);
    tcase_add_test(tc, headers_are_whole_lines);
    tcase_add_test(tc, files_are_text);
    tcase_add_test(tc, schedule_values_are_bounded);
    tcase_add_test(tc, friction_table_items_are_all_given);
    tcase_add_test(tc, first_error_ends_the_reading);
    tcase_add_test(tc, missing_file_is_an_error);
    tcase_add_test(tc, every_shipped_scenario_loads);
    suite_add_tcase(s, tc);
    return s;
}

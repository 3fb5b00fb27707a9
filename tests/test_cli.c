/* SPDX-License-Identifier: MIT */
/* The CLI end to end: the real binary (OMNISIM_CLI) on the shipped scenarios. */
#include <dirent.h>
#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "suites.h"
#include "test_util.h"

static char tmp[] = "/tmp/omnisim-cli-XXXXXX";

static void setup(void)
{
    make_temp_dir(tmp);
}

static void teardown(void)
{
    remove_temp_dir(tmp);
    strcpy(tmp, "/tmp/omnisim-cli-XXXXXX");
}

/* Runs "omnisim ARGS" (a shell fragment) with stdout and stderr into tmp/out.txt and
 * tmp/err.txt; returns the exit status. */
static int omnisim(const char *env, const char *args)
{
    char cmd[8192];
    snprintf(cmd, sizeof cmd, "cd '%s' && %s '%s' %s > '%s/out.txt' 2> '%s/err.txt'", source_root(), env,
             cli_path(), args, tmp, tmp);
    return run_shell(cmd);
}


static char *tmp_file(const char *name)
{
    return read_file_in(tmp, name);
}

static const char header3[] =
    "t,x,y,heading,vx,vy,omega,"
    "w1,w1_set,slip1,force1,normal1,current1,voltage1,"
    "w2,w2_set,slip2,force2,normal2,current2,voltage2,"
    "w3,w3_set,slip3,force3,normal3,current3,voltage3\n";

START_TEST(run_paper_fig5_writes_the_csv)
{
    char args[1024];
    snprintf(args, sizeof args, "run scenarios/paper_fig5.ini -o '%s/out' --no-plots", tmp);
    ck_assert_int_eq(omnisim("", args), 0);
    char *out = tmp_file("out.txt");
    ck_assert_msg(strstr(out, "final pose") && strstr(out, "peak slip") && strstr(out, "wall"), MSG_TEXT, out);
    free(out);
    char *csv = tmp_file("out/paper_fig5.csv");
    ck_assert_ptr_nonnull(csv);
    ck_assert_int_eq(strncmp(csv, header3, strlen(header3)), 0);
    int rows = 0;
    for (const char *p = csv; *p; p++)
        rows += *p == '\n';
    ck_assert_int_eq(rows, 1 + 3001); /* header, t = 0 .. 3 s every 1 ms */
    ck_assert_msg(strstr(csv, "\n0,0,0,0,0,0,0,") != NULL, "row 0 is t = 0 at rest");
    /* (t is the step count times the scenario's dt in every build, not the
     * float's 3.00000024 or the fixed point's 2.99999979) */
    ck_assert_msg(strstr(csv, "\n3,") != NULL, "last row at t = 3");
    free(csv);
    snprintf(args, sizeof args, "%s/out", tmp);
    ck_assert_int_eq(count_files(args), 1); /* --no-plots: the CSV only, no temporary left */
}
END_TEST

START_TEST(runs_are_byte_identical)
{
    char args[1024];
    size_t na, nb;
    snprintf(args, sizeof args, "run scenarios/command_sequence.ini -o '%s/a' --no-plots", tmp);
    ck_assert_int_eq(omnisim("", args), 0);
    snprintf(args, sizeof args, "run scenarios/command_sequence.ini -o '%s/b' --no-plots", tmp);
    ck_assert_int_eq(omnisim("", args), 0);
    char pa[512], pb[512];
    snprintf(pa, sizeof pa, "%s/a/command_sequence.csv", tmp);
    snprintf(pb, sizeof pb, "%s/b/command_sequence.csv", tmp);
    char *a = read_whole_file(pa, &na), *b = read_whole_file(pb, &nb);
    ck_assert_uint_eq(na, nb);
    ck_assert_int_eq(memcmp(a, b, na), 0);
    free(a);
    free(b);
}
END_TEST

START_TEST(decimal_point_under_a_comma_locale)
{
    /* A locale whose decimal separator is ',' (built into tmp with localedef). */
    char env[1024], cmd[1024];
    snprintf(cmd, sizeof cmd, "localedef -i de_DE -f UTF-8 '%s/de_DE.UTF-8' 2>/dev/null", tmp);
    int built = system(cmd);
    ck_assert_msg(built == 0, "localedef could not build de_DE.UTF-8 (package locales is needed)");
    snprintf(env, sizeof env, "LOCPATH='%s' LC_ALL=de_DE.UTF-8", tmp);
    snprintf(cmd, sizeof cmd, "LOCPATH='%s' LC_ALL=de_DE.UTF-8 /usr/bin/printf '%%.1f' 0.5 > '%s/probe.txt'", tmp, tmp);
    ck_assert_int_eq(system(cmd), 0);
    char *probe = tmp_file("probe.txt");
    ck_assert_msg(strcmp(probe, "0,5") == 0, "the locale does not use a comma (%s)", probe);
    free(probe);
    char args[1024];
    snprintf(args, sizeof args, "run scenarios/paper_fig5.ini -o '%s/out' --no-plots --set output.interval=0.5", tmp);
    ck_assert_int_eq(omnisim(env, args), 0);
    char *csv = tmp_file("out/paper_fig5.csv");
    ck_assert_ptr_nonnull(csv);
    ck_assert_msg(strstr(csv, "\n0.5,") != NULL, "t = 0.5 must print with a point");
    ck_assert_msg(strchr(strchr(csv, '\n') + 1, ';') == NULL, "no ';' separators");
    /* Every row has exactly 28 fields: no comma inside a number. */
    for (char *line = strchr(csv, '\n') + 1; *line; line = strchr(line, '\n') + 1) {
        int commas = 0;
        for (char *p = line; *p && *p != '\n'; p++)
            commas += *p == ',';
        ck_assert_int_eq(commas, 27);
    }
    free(csv);
}
END_TEST

/* Golden outputs: every shipped scenario at a 10 ms sample interval against
 * tests/golden/NAME.csv. Tolerance |a - b| <= 1e-6 (1 + |b|): the model is
 * deterministic, so on one platform the files match exactly; the tolerance
 * absorbs a different libm's last bits.
 *
 * The float build is compared with the same (double) files, column by column,
 * within |a - b| <= tol + 1e-3 |b| (docs/numeric.md has the measured worst
 * differences, a third or less of these): t 1e-6 s; pose 1 mm and 1 mrad;
 * vx, vy 1e-3 m/s; set speeds 1e-3 rad/s; loads 1e-4 N. Wheel speeds (0.3
 * rad/s), slips (0.02 m/s) and omega (0.02 rad/s) get room for the kick an
 * encoder count landing on the other side of a tick gives the controller for
 * one period (one count is 0.26 rad/s at the wheel). Force, current and
 * voltage are not compared sample by sample in float: the same kick moves them
 * by up to 4.5 N, 2.4 A and 0.7 V for one period, a quantisation event, not an
 * arithmetic error. dynamic_braking is compared in float and fixed point for
 * its first 80 ms only: its straight run is unstable (the load transfer feeds
 * a difference of wheels 1 and 2 back into their traction), and the symmetry
 * breaks from rounding-level asymmetry within 0.1 s, at a time and to a side
 * that depend on the last bits. In its load mode, dynamic, the normal forces
 * follow the traction through the load transfer, and a count's kick moves
 * them by up to 8 N for one period (46.8 N against 38.8 N at 40 ms in
 * Q31.32, 31.7 N against 38.8 N at 80 ms in double): there they are not
 * compared sample by sample either. */
#if defined(OMNI_NUM_FLOAT) || defined(OMNI_NUM_FIXED)
#define GOLDEN_REL 1e-3
#else
#define GOLDEN_REL 1e-6
#endif
static double golden_tolerance(const char *column, int dynamic_loads)
{
#if defined(OMNI_NUM_FLOAT) || defined(OMNI_NUM_FIXED)
    static const struct {
        const char *name;
        double tol; /* < 0: not compared */
    } cols[] = {{"t", 1e-6},       {"x", 1e-3},     {"y", 1e-3},       {"heading", 1e-3},  {"vx", 1e-3},
                {"vy", 1e-3},      {"omega", 2e-2}, {"w", 0.3},        {"w_set", 1e-3},    {"slip", 2e-2},
                {"normal", 1e-4},  {"force", -1.0}, {"current", -1.0}, {"voltage", -1.0}};
    char base[32];
    size_t n = 0;
    for (const char *c = column; *c != '\0' && *c != '\n' && *c != '\r' && n + 1 < sizeof base; c++)
        if (*c < '0' || *c > '9')
            base[n++] = *c;
    base[n] = '\0';
    if (dynamic_loads && strcmp(base, "normal") == 0)
        return -1.0;
    for (size_t k = 0; k < sizeof cols / sizeof cols[0]; k++)
        if (strcmp(base, cols[k].name) == 0)
            return cols[k].tol;
    ck_abort_msg("golden column %s has no float tolerance", column);
    return 0.0;
#else
    (void)column;
    (void)dynamic_loads;
    return 1e-6;
#endif
}

static void compare_golden(const char *name, double until)
{
    char args[2048], path[4096], golden[4096];
    snprintf(args, sizeof args, "run scenarios/%s.ini -o '%s/g' --no-plots --set output.interval=0.01", name, tmp);
    ck_assert_int_eq(omnisim("", args), 0);
    snprintf(path, sizeof path, "%s/g/%s.csv", tmp, name);
    snprintf(golden, sizeof golden, "%s/tests/golden/%s.csv", source_root(), name);
    FILE *a = fopen(path, "r"), *b = fopen(golden, "r");
    ck_assert_msg(a != NULL && b != NULL, "missing %s or %s", path, golden);
    char la[8192], lb[8192];
    int line = 0;
    double worst = 0.0, tol[7 + 7 * OMNI_MAX_WHEELS], last_a[7] = {0}, last_b[7] = {0};
    while (fgets(lb, sizeof lb, b) != NULL) {
        line++;
        ck_assert_msg(fgets(la, sizeof la, a) != NULL, "%s: ends before line %d", name, line);
        if (line == 1) {
            ck_assert_str_eq(la, lb);
            int col = 0;
            for (char *c = strtok(lb, ","); c != NULL && col < 7 + 7 * OMNI_MAX_WHEELS; c = strtok(NULL, ","))
                tol[col++] = golden_tolerance(c, strcmp(name, "dynamic_braking") == 0);
            continue;
        }
        char *pa = la, *pb = lb;
        if (strtod(lb, NULL) > until)
            break;
        for (int col = 0; *pb && *pb != '\n'; col++) {
            char *ea, *eb;
            double va = strtod(pa, &ea), vb = strtod(pb, &eb);
            double err = fabs(va - vb) / (tol[col] + GOLDEN_REL * fabs(vb));
            if (tol[col] >= 0.0)
                worst = fmax(worst, err);
            ck_assert_msg(tol[col] < 0.0 || err <= 1.0, "%s line %d column %d: %.12g, golden %.12g", name, line,
                          col + 1, va, vb);
            if (col < 7) {
                last_a[col] = va;
                last_b[col] = vb;
            }
            pa = *ea == ',' ? ea + 1 : ea;
            pb = *eb == ',' ? eb + 1 : eb;
        }
    }
    ck_assert_msg(until < 1e9 || fgets(la, sizeof la, a) == NULL, "%s: longer than its golden file", name);
    fclose(a);
    fclose(b);
    /* The issue's targets for the final state against the double build (golden):
     * float within 1 mm on the position and 1e-3 relative on the body velocity
     * (measured on paper_fig5: 0.048 mm and 3.1e-5). */
    double dpos = hypot(last_a[1] - last_b[1], last_a[2] - last_b[2]);
    double dvel = hypot(last_a[4] - last_b[4], last_a[5] - last_b[5]) / fmax(hypot(last_b[4], last_b[5]), 1e-3);
    if (strcmp(name, "paper_fig5") == 0) {
        /* fixed point: the issue's 1 cm and 1 % (measured 0.008 mm, 2.2e-5) */
        ck_assert_msg(dpos <= TOL3(1e-6, 1e-3, 1e-2), "%s: final position off by %.3g m", name, dpos);
        ck_assert_msg(dvel <= TOL3(1e-6, 1e-3, 1e-2), "%s: final velocity off by %.3g relative", name, dvel);
    }
}

START_TEST(golden_outputs)
{
    static const char *const names[] = {"paper_fig5", "equal_loads", "spin_in_place", "command_sequence",
                                        "four_wheels", "cog_offset", "dynamic_braking", "motor_step"};
    int unstable = strcmp(names[_i], "dynamic_braking") == 0;
    compare_golden(names[_i], unstable ? TOL(1e30, 0.08) : 1e30);
}
END_TEST

static void expect_bad(const char *ini, const char *extra, const char *fragment)
{
    char path[512], args[2048];
    snprintf(path, sizeof path, "%s/bad.ini", tmp);
    FILE *f = fopen(path, "w");
    fputs(ini, f);
    fclose(f);
    snprintf(args, sizeof args, "run '%s' -o '%s/bad-out' %s", path, tmp, extra);
    ck_assert_int_eq(omnisim("", args), 2);
    char *err = tmp_file("err.txt");
    ck_assert_msg(strstr(err, fragment) != NULL, "stderr '%s' lacks '%s'", err, fragment);
    free(err);
    snprintf(path, sizeof path, "%s/bad-out", tmp);
    ck_assert_int_eq(count_files(path), 0);
}

START_TEST(bad_input_exits_2_and_writes_nothing)
{
    expect_bad("[sim]\nduration = 1\n[robot]\nmass = -3\n", "", "bad.ini:4: mass = -3: must be > 0");
    expect_bad("[sim]\nduration = 1\n[robto]\n", "", "bad.ini:3: unknown section [robto]");
    expect_bad("[sim]\nduration = 1\nduration = 2\n", "", "bad.ini:3: duplicate key");
    expect_bad("[sim]\nduration = 1\n[command]\n0 = 1 2\n", "", "bad.ini:4:");
    expect_bad("[sim]\nduration = 1\n", "--set robot.mass=heavy", "--set robot.mass=heavy:");
    expect_bad("[sim]\nduration = 1\n", "--frobnicate", "unknown option");
    ck_assert_int_eq(omnisim("", "run /nonexistent/none.ini"), 2);
    char *err = tmp_file("err.txt");
    ck_assert_msg(strstr(err, "/nonexistent/none.ini: cannot open") != NULL, MSG_TEXT, err);
    free(err);
}
END_TEST

START_TEST(diverged_run_exits_1_and_writes_nothing)
{
    /* Explicit RK4 at 1 ms with the armature inductance on (L/R = 0.27 ms) is unstable. */
    char args[1024], path[512];
    snprintf(args, sizeof args,
             "run scenarios/paper_fig5.ini -o '%s/out' --set sim.integrator=rk4 --set motor.inductance=8.2e-5", tmp);
    ck_assert_int_eq(omnisim("", args), 1);
    char *err = tmp_file("err.txt");
    ck_assert_msg(strstr(err, "diverged at t =") != NULL, MSG_TEXT, err);
    free(err);
    snprintf(path, sizeof path, "%s/out", tmp);
    ck_assert_int_eq(count_files(path), 0);
}
END_TEST

START_TEST(check_prints_every_parameter_with_its_unit)
{
    ck_assert_int_eq(omnisim("", "check scenarios/paper_fig5.ini"), 0);
    char *out = tmp_file("out.txt");
    static const char *const lines[] = {"sim.duration = 3 s", "robot.mass = 17 kg", "wheel.1.normal = 60.43 N",
                                        "wheel.2.angle_deg = 300 deg", "motor.kt = 0.0302 N m/A",
                                        "controller.kp = 0.1 V s/rad", "command.0 = 2 0 0 m/s m/s rad/s",
                                        "friction.model = atan", "can.node = 1"};
    for (size_t k = 0; k < sizeof lines / sizeof lines[0]; k++)
        ck_assert_msg(strstr(out, lines[k]) != NULL, "check output lacks '%s'", lines[k]);
    for (size_t k = 0; k < omni_param_count; k++) {
        char key[128];
        snprintf(key, sizeof key, "%s.%s = ", omni_param_table[k].section, omni_param_table[k].key);
        if (omni_param_table[k].scope == OMNI_SCOPE_GLOBAL)
            ck_assert_msg(strstr(out, key) != NULL, "check output lacks %s", key);
    }
    free(out);
}
END_TEST

START_TEST(missing_renderers_still_write_the_csv)
{
    /* No gnuplot on PATH and no OSMesa library: a notice each, the CSV, exit 0. */
    char args[1024], path[512];
    snprintf(args, sizeof args, "run scenarios/motor_step.ini -o '%s/out'", tmp);
    ck_assert_int_eq(omnisim("PATH=/nonexistent OMNISIM_OSMESA=/nonexistent/libOSMesa.so", args), 0);
    char *err = tmp_file("err.txt");
    ck_assert_msg(strstr(err, "gnuplot") != NULL && strstr(err, "OSMesa unavailable") != NULL, MSG_TEXT, err);
    free(err);
    snprintf(path, sizeof path, "%s/out", tmp);
    ck_assert_int_eq(count_files(path), 1);
    char *csv = tmp_file("out/motor_step.csv");
    ck_assert_ptr_nonnull(csv);
    free(csv);

    /* Without the labels' font: a notice that names its package, no field view, exit 0. */
    snprintf(args, sizeof args, "run scenarios/motor_step.ini -o '%s/font' --set output.plots=no", tmp);
    ck_assert_int_eq(omnisim("OMNISIM_FONT=/nonexistent/DejaVuSans.ttf", args), 0);
    err = tmp_file("err.txt");
    ck_assert_msg(strstr(err, "fonts-dejavu-core") != NULL && strstr(err, "the field view is not") != NULL,
                  MSG_TEXT, err);
    free(err);
    snprintf(path, sizeof path, "%s/font", tmp);
    ck_assert_int_eq(count_files(path), 1);
}
END_TEST

/* make install into a staging folder, then build the README's harness example
 * against the staged library with pkg-config, and run it. */
START_TEST(install_and_link_the_readme_harness)
{
    char build_dir[4096], cmd[16384], path[512];
    snprintf(build_dir, sizeof build_dir, "%s", cli_path());
    char *slash = strrchr(build_dir, '/');
    ck_assert_ptr_nonnull(slash);
    *slash = '\0';
    /* The build's own flags, in case make finds something to rebuild. */
    const char *sanitize = getenv("OMNISIM_SANITIZE");
    if (sanitize == NULL)
        sanitize = "";
    snprintf(cmd, sizeof cmd,
             "make -s -C '%s' install NUM=%s BUILD='%s' SANITIZE='%s' PREFIX=/usr DESTDIR='%s/stage' "
             "> '%s/make.txt' 2>&1",
             source_root(), OMNI_NUM_NAME, build_dir, sanitize, tmp, tmp);
    ck_assert_msg(system(cmd) == 0, "make install failed: " MSG_TEXT, tmp_file("make.txt"));
    static const char *const installed[] = {"usr/lib/libomnisim.a", "usr/include/omnisim/omnisim.h",
                                            "usr/include/omnisim/model.h", "usr/lib/pkgconfig/omnisim.pc",
                                            "usr/bin/omnisim", "usr/share/omnisim/scenarios/paper_fig5.ini",
                                            "usr/share/omnisim/omnisim.dbc", "usr/share/omnisim/omnisim.eds",
                                            "usr/share/man/man1/omnisim.1",
                                            "usr/share/bash-completion/completions/omnisim"};
    for (size_t k = 0; k < sizeof installed / sizeof installed[0]; k++) {
        snprintf(path, sizeof path, "%s/stage/%s", tmp, installed[k]);
        ck_assert_msg(access(path, R_OK) == 0, "not installed: %s", installed[k]);
    }
    /* The example as the README shows it, with a one-line proportional "firmware". */
    char readme[4096];
    snprintf(readme, sizeof readme, "%s/README.md", source_root());
    char *text = read_whole_file(readme, NULL);
    ck_assert_ptr_nonnull(text);
    char *start = strstr(text, "## Linking the library into a test harness");
    ck_assert_ptr_nonnull(start);
    start = strstr(start, "```c\n");
    ck_assert_ptr_nonnull(start);
    start += 5;
    char *end = strstr(start, "```");
    ck_assert_ptr_nonnull(end);
    snprintf(path, sizeof path, "%s/harness.c", tmp);
    FILE *f = fopen(path, "w");
    fputs("#include <stdint.h>\n#include <omnisim/omnisim.h>\n"
          "static uint16_t last;\n"
          "static double my_firmware_step(uint16_t count, double current)\n"
          "{ int16_t delta = (int16_t)(count - last); last = count; (void)current;\n"
          "  return 0.1 * (100.0 - delta * 6.2831853 / (2000 * 1e-3)); }\n", f);
    fwrite(start, 1, (size_t)(end - start), f);
    fclose(f);
    free(text);
    snprintf(cmd, sizeof cmd,
             "cd '%s' && PKG_CONFIG_PATH='%s/stage/usr/lib/pkgconfig' PKG_CONFIG_SYSROOT_DIR='%s/stage' "
             "cc -std=c99 -Wall -Wextra -Werror %s harness.c $(PKG_CONFIG_PATH='%s/stage/usr/lib/pkgconfig' "
             "PKG_CONFIG_SYSROOT_DIR='%s/stage' pkg-config --cflags --libs omnisim) -lm -o harness > cc.txt 2>&1 "
             "&& ./harness",
             tmp, tmp, tmp, sanitize, tmp, tmp);
    int rc = system(cmd);
    ck_assert_msg(rc == 0, "the README's harness did not build or run: " MSG_TEXT, tmp_file("cc.txt"));

    /* The same program with the other number type's header must not link
     * against this library (the exported names carry the type). */
    snprintf(cmd, sizeof cmd,
             "cd '%s' && cc -std=c99 harness.c $(PKG_CONFIG_PATH='%s/stage/usr/lib/pkgconfig' "
             "PKG_CONFIG_SYSROOT_DIR='%s/stage' pkg-config --cflags --libs omnisim) %s -lm -o other > other.txt 2>&1",
             tmp, tmp, tmp, strcmp(OMNI_NUM_NAME, "double") == 0 ? "-DOMNI_NUM_FLOAT"
             : strcmp(OMNI_NUM_NAME, "float") == 0  ? "-UOMNI_NUM_FLOAT"
                                                    : "-UOMNI_NUM_FIXED");
    ck_assert_msg(system(cmd) != 0, "a header of the other number type linked against the %s library", OMNI_NUM_NAME);
    char *why = tmp_file("other.txt");
    ck_assert_msg(strstr(why, "undefined reference") != NULL, "expected a link error, got: " MSG_TEXT, why);
    free(why);
}
END_TEST

START_TEST(usage_and_version)
{
    ck_assert_int_eq(omnisim("", "--version"), 0);
    char *out = tmp_file("out.txt");
    ck_assert_msg(strncmp(out, "omnisim ", 8) == 0, MSG_TEXT, out);
    free(out);
    ck_assert_int_eq(omnisim("", "--help"), 0);
    ck_assert_int_eq(omnisim("", "fly"), 2);
    ck_assert_int_eq(omnisim("", ""), 2);
    ck_assert_int_eq(omnisim("", "run"), 2);
}
END_TEST

/* The man page renders without a warning from man, names every option that
 * each subcommand's --help lists, and carries the program's version. */
START_TEST(man_page_renders_and_names_every_option)
{
    char build_dir[4096], cmd[16384];
    snprintf(build_dir, sizeof build_dir, "%s", cli_path());
    *strrchr(build_dir, '/') = '\0';
    snprintf(cmd, sizeof cmd,
             "LC_ALL=C.UTF-8 MANWIDTH=80 man --warnings -E UTF-8 -l -Tutf8 -Z '%s/omnisim.1' "
             "2> '%s/warnings.txt' > /dev/null",
             build_dir, tmp);
    ck_assert_msg(run_shell(cmd) == 0, "man could not render omnisim.1");
    char *warnings = tmp_file("warnings.txt");
    ck_assert_msg(warnings[0] == '\0', "man warns: " MSG_TEXT, warnings);
    free(warnings);
    char page_path[4200];
    snprintf(page_path, sizeof page_path, "%s/omnisim.1", build_dir);
    char *page = read_whole_file(page_path, NULL);
    ck_assert_ptr_nonnull(page);
    ck_assert_msg(strstr(page, "\"omnisim " OMNISIM_VERSION "\"") != NULL, "the man page is not of version %s",
                  OMNISIM_VERSION);
    static const char *const commands[] = {"run", "check", "plot", "serve", "sweep", "merge", "fit", "view"};
    for (size_t c = 0; c < sizeof commands / sizeof commands[0]; c++) {
        char args[64];
        snprintf(args, sizeof args, "%s --help", commands[c]);
        ck_assert_int_eq(omnisim("", args), 0);
        char *help = tmp_file("out.txt");
        for (char *p = strstr(help, "--"); p != NULL; p = strstr(p + 2, "--")) {
            char option[64], roff[160];
            size_t n = 2;
            while (n < sizeof option - 1 && (p[n] == '-' || (p[n] >= 'a' && p[n] <= 'z')))
                n++;
            if (n == 2)
                continue;
            memcpy(option, p, n);
            option[n] = '\0';
            /* as roff writes it: every '-' as \- */
            size_t used = 0;
            for (size_t k = 0; k < n; k++) {
                if (option[k] == '-')
                    roff[used++] = '\\';
                roff[used++] = option[k];
            }
            roff[used] = '\0';
            ck_assert_msg(strstr(page, roff) != NULL, "omnisim %s --help lists %s, the man page does not",
                          commands[c], option);
        }
        free(help);
    }
    free(page);
}
END_TEST

/* The bash completion, run by bash-completion (tests/package/completion-test.sh). */
START_TEST(bash_completion_offers_commands_options_and_keys)
{
    char cmd[9000];
    snprintf(cmd, sizeof cmd, "'%s/tests/package/completion-test.sh' '%s' '%s' > '%s/out.txt' 2>&1",
             source_root(), cli_path(), source_root(), tmp);
    int rc = run_shell(cmd);
    char *out = tmp_file("out.txt");
    if (rc == 77) {
        skip_test(out);
        free(out);
        return;
    }
    ck_assert_msg(rc == 0, "completion: " MSG_TEXT, out);
    free(out);
}
END_TEST

/* Every docs/ page that the code or the docs name exists; every source file
 * carries its licence's SPDX identifier. */
START_TEST(named_pages_exist_and_sources_carry_a_licence)
{
    char cmd[16384];
    snprintf(cmd, sizeof cmd,
             "cd '%s' && for f in $(grep -rhoE 'docs/[A-Za-z0-9_-]+\\.md' README.md CHANGELOG.md docs scenarios lib "
             "include cli fmu tests bench mcu scripts | sort -u); do [ -f \"$f\" ] || echo \"missing: $f\"; done "
             "> '%s/pages.txt' 2>&1; "
             "find lib include cli fmu tests bench mcu scripts completion debian/rules Makefile .ci -type f "
             "\\( -name '*.c' -o -name '*.h' -o -name '*.sh' -o -name '*.py' -o -name '*.ld' -o -name rules "
             "-o -name Makefile -o -name run -o -name vm-run -o -name omnisim \\) ! -path 'fmu/fmi2/*' "
             "-exec grep -L 'SPDX-License-Identifier: MIT' {} + > '%s/unlicensed.txt' 2>&1; "
             /* the FMI headers are the standard's own: their BSD-2-Clause notice, kept */
             "grep -L 'licensed by the copyright holders under the 2-Clause BSD License' fmu/fmi2/*.h "
             ">> '%s/unlicensed.txt' 2>&1; true",
             source_root(), tmp, tmp, tmp);
    run_shell(cmd);
    char *pages = tmp_file("pages.txt");
    ck_assert_msg(pages[0] == '\0', "pages named but missing: " MSG_TEXT, pages);
    free(pages);
    char *unlicensed = tmp_file("unlicensed.txt");
    ck_assert_msg(unlicensed[0] == '\0', "sources without an SPDX identifier: " MSG_TEXT, unlicensed);
    free(unlicensed);
}
END_TEST

/* Starts "omnisim ARGV..." in a process group of its own (so that a child it runs gets the
 * signal too, as from a terminal), waits until a temporary output appears in out_dir, sends
 * sig to the group and returns the wait status. */
static int signal_mid_write(const char *out_dir, char *const argv[], int sig)
{
    fflush(NULL);
    pid_t pid = fork();
    ck_assert_int_ge(pid, 0);
    if (pid == 0) {
        setpgid(0, 0);
        if (chdir(source_root()) != 0)
            _exit(126);
        int null_fd = open("/dev/null", O_WRONLY);
        dup2(null_fd, STDOUT_FILENO);
        dup2(null_fd, STDERR_FILENO);
        execv(cli_path(), argv);
        _exit(127);
    }
    setpgid(pid, pid);
    int seen = 0;
    for (int k = 0; k < 2000 && !seen; k++) { /* up to 20 s */
        seen = has_temp_file(out_dir);
        struct timespec pause = {0, 10000000};
        if (!seen)
            nanosleep(&pause, NULL);
    }
    if (!seen) { /* not left running */
        kill(-pid, SIGKILL);
        waitpid(pid, NULL, 0);
    }
    ck_assert_msg(seen, "no temporary output appeared in %s", out_dir);
    ck_assert_int_eq(kill(-pid, sig), 0);
    int status = 0;
    ck_assert_int_eq(waitpid(pid, &status, 0), pid);
    for (int k = 0; k < 500 && kill(-pid, 0) == 0; k++) { /* the children it ran, up to 5 s */
        struct timespec pause = {0, 10000000};
        nanosleep(&pause, NULL);
    }
    return status;
}

START_TEST(signals_during_run_leave_no_temporary_file)
{
    static const int sigs[] = {SIGTERM, SIGINT, SIGHUP};
    for (size_t k = 0; k < sizeof sigs / sizeof sigs[0]; k++) {
        char out[1100];
        snprintf(out, sizeof out, "%s/out%zu", tmp, k);
        ck_assert_int_eq(mkdir(out, 0755), 0);
        char a0[] = "omnisim", a1[] = "run", a2[] = "scenarios/paper_fig5.ini", a3[] = "--no-plots", a4[] = "-o",
             a6[] = "--set", a7[] = "sim.duration=100000";
        char *argv[] = {a0, a1, a2, a3, a4, out, a6, a7, NULL};
        int status = signal_mid_write(out, argv, sigs[k]);
        ck_assert_msg(WIFSIGNALED(status) && WTERMSIG(status) == sigs[k],
                      "signal %d: wait status %#x, expected death by the signal", sigs[k], (unsigned)status);
        ck_assert_msg(!has_temp_file(out), "signal %d left a temporary file in %s", sigs[k], out);
        ck_assert_int_eq(count_files(out), 0);
    }
}
END_TEST

START_TEST(signal_during_sweep_leaves_no_temporary_file)
{
    /* --keep-runs: each worker writes its run's CSV under a temporary name */
    char out[1100], runs[1200];
    snprintf(out, sizeof out, "%s/study", tmp);
    snprintf(runs, sizeof runs, "%s/runs", out);
    char a0[] = "omnisim", a1[] = "sweep", a2[] = "scenarios/paper_fig5.ini", a3[] = "--set",
         a4[] = "sim.duration=100000", a5[] = "--vary", a6[] = "controller.kp=0.1,0.2", a7[] = "--keep-runs",
         a8[] = "-j", a9[] = "2", a10[] = "-o";
    char *argv[] = {a0, a1, a2, a3, a4, a5, a6, a7, a8, a9, a10, out, NULL};
    int status = signal_mid_write(runs, argv, SIGINT);
    ck_assert_msg(WIFSIGNALED(status) && WTERMSIG(status) == SIGINT, "wait status %#x", (unsigned)status);
    ck_assert_msg(!has_temp_file(runs) && !has_temp_file(out), "SIGINT left a temporary file in %s", out);
}
END_TEST

START_TEST(signal_during_plot_leaves_no_temporary_file)
{
    /* a gnuplot that takes its time: SIGTERM arrives while the script and the picture are
     * temporary files */
    char bin[1100], out[1100], csv[1200];
    install_fake_program(tmp, "gnuplot", "exec sleep 30\n", bin, sizeof bin);
    snprintf(out, sizeof out, "%s/out", tmp);
    ck_assert_int_eq(mkdir(out, 0755), 0);
    char args[3000];
    snprintf(args, sizeof args, "run scenarios/paper_fig5.ini --no-plots -o '%s'", out);
    ck_assert_int_eq(omnisim("", args), 0);
    snprintf(csv, sizeof csv, "%s/paper_fig5.csv", out);
    const char *old_path = getenv("PATH");
    char saved_path[4096];
    snprintf(saved_path, sizeof saved_path, "%s", old_path != NULL ? old_path : "/usr/bin:/bin");
    char path[5200];
    snprintf(path, sizeof path, "%s:%s", bin, saved_path);
    ck_assert_int_eq(setenv("PATH", path, 1), 0);
    char a0[] = "omnisim", a1[] = "plot", a3[] = "-o";
    char *argv[] = {a0, a1, csv, a3, out, NULL};
    int status = signal_mid_write(out, argv, SIGTERM);
    setenv("PATH", saved_path, 1);
    ck_assert_msg(WIFSIGNALED(status) && WTERMSIG(status) == SIGTERM, "wait status %#x", (unsigned)status);
    ck_assert_msg(!has_temp_file(out), "SIGTERM left a temporary file in %s", out);
    ck_assert_int_eq(count_files(out), 1); /* the CSV alone */
}
END_TEST

START_TEST(serve_log_write_failure_is_reported_at_once)
{
    /* /dev/full: every write fails; the message comes when it happens, before the summary, no
     * line is counted that was not written, and the exit status is 1 */
    ck_assert_int_eq(omnisim("", "serve scenarios/paper_fig5.ini --tcp 127.0.0.1:0 --clock fast --duration 5 "
                                 "--log /dev/full"),
                     1);
    char *err = tmp_file("err.txt");
    ck_assert_ptr_nonnull(err);
    const char *failed = strstr(err, "--log /dev/full: write failed: No space left on device");
    const char *stopped = strstr(err, "omnisim serve: stopped (");
    ck_assert_msg(failed != NULL && stopped != NULL && failed < stopped, "the failure not reported at once:\n" MSG_TEXT,
                  err);
    ck_assert_msg(strstr(err, "log lines=0 (stopped by a failed write)") != NULL, MSG_TEXT, err);
    free(err);
}
END_TEST

START_TEST(serve_log_on_a_full_disk_holds_the_lines_counted)
{
    if (geteuid() != 0) {
        skip_test("serve --log on a full disk: mounting a small tmpfs needs root");
        return;
    }
    char full[1100], cmd[2400], args[2400], log[1200];
    snprintf(full, sizeof full, "%s/full", tmp);
    ck_assert_int_eq(mkdir(full, 0755), 0);
    snprintf(cmd, sizeof cmd, "mount -t tmpfs -o size=64k tmpfs '%s'", full);
    if (run_shell(cmd) != 0) {
        skip_test("serve --log on a full disk: mount -t tmpfs failed");
        return;
    }
    snprintf(log, sizeof log, "%s/bus.log", full);
    snprintf(args, sizeof args, "serve scenarios/paper_fig5.ini --tcp 127.0.0.1:0 --clock fast --duration 5 --log '%s'",
             log);
    int rc = omnisim("", args);
    size_t size = 0;
    char *text = read_whole_file(log, &size);
    snprintf(cmd, sizeof cmd, "umount '%s'", full);
    ck_assert_int_eq(run_shell(cmd), 0);
    ck_assert_int_eq(rc, 1);
    ck_assert_ptr_nonnull(text);
    long lines = 0;
    for (size_t k = 0; k < size; k++)
        lines += text[k] == '\n';
    ck_assert_msg(size > 0 && text[size - 1] == '\n', "the log ends in a line cut short (%zu bytes)", size);
    free(text);
    char *err = tmp_file("err.txt");
    char want[64];
    snprintf(want, sizeof want, "log lines=%ld (stopped by a failed write)", lines);
    ck_assert_msg(strstr(err, want) != NULL, "the file holds %ld lines:\n" MSG_TEXT, lines, err);
    free(err);
}
END_TEST

/* The CLI is built with Debian's hardening (the Makefile's HARDEN flags): hardening-check
 * answers no to none of its checks. Control-flow protection is not asked for: Debian 12's
 * flags do not have it, and its own start-up files are not marked for it. */
START_TEST(cli_is_built_hardened)
{
    if (run_shell("command -v hardening-check > /dev/null 2>&1") != 0) {
        skip_test("hardening-check (Debian package devscripts) is not installed");
        return;
    }
    char cmd[8192];
    snprintf(cmd, sizeof cmd, "hardening-check --nocfprotection '%s' > '%s/out.txt' 2>&1", cli_path(), tmp);
    int rc = run_shell(cmd);
    char *out = tmp_file("out.txt");
    ck_assert_msg(rc == 0, "hardening-check failed: " MSG_TEXT, out);
    int checks = 0;
    for (char *line = out; *line != '\0';) {
        char *end = strchr(line, '\n');
        if (end != NULL)
            *end = '\0';
        char *value = strstr(line, ": ");
        if (value != NULL) {
            checks++;
            ck_assert_msg(strncmp(value + 2, "no", 2) != 0 || strstr(value, "(ignored)") != NULL,
                          "not hardened: %s", line);
        }
        if (end == NULL)
            break;
        line = end + 1;
    }
    ck_assert_msg(checks >= 5, "hardening-check reported %d checks: " MSG_TEXT, checks, out);
    free(out);
}
END_TEST

Suite *suite_cli(void)
{
    Suite *s = suite_create("cli");
    TCase *tc = tcase_create("run");
    tcase_set_timeout(tc, 120);
    tcase_add_checked_fixture(tc, setup, teardown);
    tcase_add_test(tc, run_paper_fig5_writes_the_csv);
    tcase_add_test(tc, runs_are_byte_identical);
    tcase_add_test(tc, decimal_point_under_a_comma_locale);
    tcase_add_loop_test(tc, golden_outputs, 0, 8);
    tcase_add_test(tc, bad_input_exits_2_and_writes_nothing);
    tcase_add_test(tc, diverged_run_exits_1_and_writes_nothing);
    tcase_add_test(tc, check_prints_every_parameter_with_its_unit);
    tcase_add_test(tc, missing_renderers_still_write_the_csv);
    tcase_add_test(tc, install_and_link_the_readme_harness);
    tcase_add_test(tc, usage_and_version);
    tcase_add_test(tc, man_page_renders_and_names_every_option);
    tcase_add_test(tc, bash_completion_offers_commands_options_and_keys);
    tcase_add_test(tc, named_pages_exist_and_sources_carry_a_licence);
    tcase_add_test(tc, signals_during_run_leave_no_temporary_file);
    tcase_add_test(tc, signal_during_sweep_leaves_no_temporary_file);
    tcase_add_test(tc, signal_during_plot_leaves_no_temporary_file);
    tcase_add_test(tc, serve_log_write_failure_is_reported_at_once);
    tcase_add_test(tc, serve_log_on_a_full_disk_holds_the_lines_counted);
    /* The hardening is a property of the plain builds (double, float, fixed): a
     * sanitizer build leaves _FORTIFY_SOURCE out, as it hides accesses from ASan. */
    const char *sanitize = getenv("OMNISIM_SANITIZE");
    if (sanitize == NULL || sanitize[0] == '\0')
        tcase_add_test(tc, cli_is_built_hardened);
    suite_add_tcase(s, tc);
    return s;
}

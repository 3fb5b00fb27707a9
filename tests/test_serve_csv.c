/* SPDX-License-Identifier: MIT */
/*
 * `omnisim serve --csv FILE` end to end: the simulated truth of a served run
 * is `omnisim run`'s CSV, and the file exists only whole, only after a normal
 * stop (docs/serve.md, "The simulated truth").
 */
#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "serve_client.h"
#include "suites.h"
#include "test_util.h"

static char tmp[] = "/tmp/omnisim-serve-csv-XXXXXX";

static void setup(void)
{
    strcpy(tmp + strlen(tmp) - 6, "XXXXXX");
    make_temp_dir(tmp);
}

static void teardown(void)
{
    remove_temp_dir(tmp);
}

/* tmp/name into out. */
static void tmp_path(char *out, size_t size, const char *name)
{
    snprintf(out, size, "%s/%s", tmp, name);
}

static int exists(const char *path)
{
    struct stat info;
    return stat(path, &info) == 0;
}

/* `omnisim run paper_fig5.ini -o tmp/run --no-plots SETS`: its CSV into a malloc'ed string. */
static char *run_csv(const char *sets)
{
    char cmd[9000];
    snprintf(cmd, sizeof cmd, "'%s' run '%s/scenarios/paper_fig5.ini' -o '%s/run' --no-plots %s >/dev/null",
             cli_path(), source_root(), tmp, sets);
    ck_assert_int_eq(run_shell(cmd), 0);
    char path[4200];
    tmp_path(path, sizeof path, "run/paper_fig5.csv");
    char *text = read_whole_file(path, NULL);
    ck_assert_ptr_nonnull(text);
    return text;
}

/* The file at path is run's CSV with SETS byte for byte; if not, the first line where they part. */
static void assert_is_run_csv(const char *path, const char *sets)
{
    char *serve = read_whole_file(path, NULL);
    ck_assert_ptr_nonnull(serve);
    char *run = run_csv(sets);
    size_t k = 0, line = 1, start = 0;
    for (; serve[k] != '\0' && serve[k] == run[k]; k++)
        if (serve[k] == '\n') {
            line++;
            start = k + 1;
        }
    ck_assert_msg(serve[k] == run[k], "serve's CSV and run's part at line %zu:\nserve: %.300s\nrun:   %.300s", line,
                  serve + start, run + start);
    free(serve);
    free(run);
}

/* The strongest check: a lockstep client drives paper_fig5 as its [command]
 * does (VelocityCmd (2, 0, 0) at t = 0, then 300 Syncs: 3 s) and serve's CSV is
 * run's, byte for byte: both step the same model from the same set-point with
 * the same calls (omni_control, omni_advance_observed for the rows, omni_observe
 * for the last) and print with the same writer. While serve runs only the
 * temporary file exists; SIGTERM puts the whole file in place and leaves no
 * temporary one. */
START_TEST(lockstep_csv_is_the_run_csv)
{
    char csv[4200];
    tmp_path(csv, sizeof csv, "truth.csv");
    server s;
    const char *extra[] = {"--clock", "lockstep", "--timeout", "0", "--csv", csv, NULL};
    server_start(&s, extra);
    client c;
    client_handshake(&c, s.port);
    sleep_ms(60); /* past the hold after < rawmode > */
    client_send(&c, "< send 121 6 D0 07 00 00 00 00 >");
    char burst[13 * 50 + 1] = "";
    for (int i = 0; i < 50; i++)
        strcat(burst, "< send 80 0 >");
    for (int k = 1; k <= 6; k++) {
        client_send(&c, burst);
        char want[64];
        snprintf(want, sizeof want, "< frame 1A1 %d.%d00000 ", k / 2, k % 2 * 5); /* Status at k/2 s */
        ck_assert_msg(client_expect(&c, want, 10.0), "no Status at t = %g s", k * 0.5);
    }
    ck_assert_msg(!exists(csv), "%s exists while serve runs", csv);
    ck_assert_msg(has_temp_file(tmp), "no temporary file in %s while serve runs", tmp);
    client_close(&c);
    server_stop(&s, SIGTERM);
    ck_assert_msg(s.status == 0, "exit %d:\n" MSG_TEXT, s.status, s.summary);
    ck_assert_msg(strstr(s.summary, "stopped (SIGTERM) at t=3.000000") != NULL, MSG_TEXT, s.summary);
    ck_assert_msg(strstr(s.summary, "truth.csv (3001 rows)") != NULL, MSG_TEXT, s.summary);
    ck_assert_msg(!has_temp_file(tmp), "SIGTERM left a temporary file in %s", tmp);
    ck_assert_int_eq(count_files(tmp), 1);
    assert_is_run_csv(csv, "");
}
END_TEST

/* --duration with another output.interval, ending between two rows: the rows
 * of run's CSV at that interval, the last one at the end (serve with no
 * command is run with the set-point 0). */
START_TEST(duration_end_writes_the_rows_at_the_output_interval)
{
    char csv[4200], cmd[9000];
    tmp_path(csv, sizeof csv, "truth.csv");
    snprintf(cmd, sizeof cmd,
             "'%s' serve '%s/scenarios/paper_fig5.ini' --tcp 127.0.0.1:0 --clock fast --duration 0.505 "
             "--set output.interval=0.01 --csv '%s' 2> '%s/err.txt'",
             cli_path(), source_root(), csv, tmp);
    ck_assert_int_eq(run_shell(cmd), 0);
    char *err = read_file_in(tmp, "err.txt");
    ck_assert_msg(strstr(err, "truth.csv (52 rows)") != NULL, MSG_TEXT, err);
    free(err);
    assert_is_run_csv(csv, "--set sim.duration=0.505 --set output.interval=0.01 --set 'command.0=0 0 0'");
}
END_TEST

/* SIGINT stops the realtime server normally: the file is complete, its last
 * row at the time the summary gives. */
START_TEST(sigint_in_realtime_commits_the_file)
{
    char csv[4200];
    tmp_path(csv, sizeof csv, "truth.csv");
    server s;
    const char *extra[] = {"--clock", "realtime", "--csv", csv, NULL};
    server_start(&s, extra);
    sleep_ms(300);
    ck_assert(!exists(csv));
    server_stop(&s, SIGINT);
    ck_assert_msg(s.status == 0, "exit %d:\n" MSG_TEXT, s.status, s.summary);
    const char *at = strstr(s.summary, "stopped (SIGINT) at t=");
    ck_assert_msg(at != NULL, MSG_TEXT, s.summary);
    double t_end = atof(at + strlen("stopped (SIGINT) at t="));
    ck_assert(!has_temp_file(tmp));
    char *text = read_whole_file(csv, NULL);
    ck_assert_ptr_nonnull(text);
    size_t len = strlen(text);
    ck_assert_msg(len > 0 && text[len - 1] == '\n', "the file ends in a row cut short");
    ck_assert(strncmp(text, "t,x,y,heading,vx,vy,omega,w1,", 29) == 0);
    long rows = -1;
    for (size_t k = 0; k < len; k++)
        rows += text[k] == '\n';
    text[len - 1] = '\0';
    double t_last = atof(strrchr(text, '\n') + 1);
    ck_assert_msg(t_end > 0.0 && t_last == t_end, "last row at t = %.9g, the server stopped at %.9g", t_last,
                  t_end);
    ck_assert_int_eq(rows, lround(t_end / 0.001) + 1);
    free(text);
}
END_TEST

/* A diverging run (explicit RK4 with the armature inductance, as test_cli's
 * diverged run): exit status 1 and no file, as run leaves none. */
START_TEST(failed_session_leaves_no_file)
{
    char csv[4200];
    tmp_path(csv, sizeof csv, "truth.csv");
    server s;
    const char *extra[] = {"--clock", "lockstep", "--timeout", "0", "--set", "sim.integrator=rk4",
                           "--set", "motor.inductance=8.2e-5", "--csv", csv, NULL};
    server_start(&s, extra);
    client c;
    client_handshake(&c, s.port);
    sleep_ms(60);
    client_send(&c, "< send 121 6 D0 07 00 00 00 00 >");
    static char syncs[13 * 300 + 1];
    for (int k = 0; k < 300; k++)
        strcpy(syncs + 13 * k, "< send 80 0 >");
    client_send(&c, syncs); /* at once: the server may close before it has read them all */
    double end = now_s() + 30;
    while (now_s() < end && client_read(&c, 1.0) >= 0) /* until the server closes */
        c.len = 0;
    client_close(&c);
    server_stop(&s, 0);
    ck_assert_msg(s.status == 1, "exit %d:\n" MSG_TEXT, s.status, s.summary);
    ck_assert_msg(strstr(s.summary, "the state diverged") != NULL, MSG_TEXT, s.summary);
    ck_assert_msg(strstr(s.summary, "truth.csv: not written (the session failed)") != NULL, MSG_TEXT, s.summary);
    ck_assert_int_eq(count_files(tmp), 0);
}
END_TEST

/* A FILE that cannot be created is an error before the server listens. */
START_TEST(bad_path_is_an_error_before_serving)
{
    static const char *const paths[][2] = {
        {"/nonexistent-omnisim/truth.csv", "--csv /nonexistent-omnisim/truth.csv: cannot create: No such file"},
        {"/tmp", "--csv /tmp: cannot create: Is a directory"},
    };
    for (size_t k = 0; k < sizeof paths / sizeof paths[0]; k++) {
        char cmd[9000];
        snprintf(cmd, sizeof cmd,
                 "'%s' serve '%s/scenarios/paper_fig5.ini' --tcp 127.0.0.1:0 --clock lockstep --csv '%s' "
                 "2> '%s/err.txt'",
                 cli_path(), source_root(), paths[k][0], tmp);
        ck_assert_int_eq(run_shell(cmd), 1);
        char *err = read_file_in(tmp, "err.txt");
        ck_assert_msg(strstr(err, paths[k][1]) != NULL, MSG_TEXT, err);
        ck_assert_msg(strstr(err, "listening") == NULL, "served anyway:\n" MSG_TEXT, err);
        free(err);
    }
}
END_TEST

/* A full disk (a 64 KiB tmpfs): said at once, no file, exit status 1. */
START_TEST(full_disk_is_an_error_naming_the_file)
{
    if (geteuid() != 0) {
        skip_test("serve --csv on a full disk: mounting a small tmpfs needs root");
        return;
    }
    char full[4200], cmd[9000];
    tmp_path(full, sizeof full, "full");
    ck_assert_int_eq(mkdir(full, 0755), 0);
    snprintf(cmd, sizeof cmd, "mount -t tmpfs -o size=64k tmpfs '%s'", full);
    if (run_shell(cmd) != 0) {
        skip_test("serve --csv on a full disk: mount -t tmpfs failed");
        return;
    }
    snprintf(cmd, sizeof cmd,
             "'%s' serve '%s/scenarios/paper_fig5.ini' --tcp 127.0.0.1:0 --clock fast --duration 5 "
             "--csv '%s/truth.csv' 2> '%s/err.txt'",
             cli_path(), source_root(), full, tmp);
    int rc = run_shell(cmd);
    int left = count_files(full);
    snprintf(cmd, sizeof cmd, "umount '%s'", full);
    ck_assert_int_eq(run_shell(cmd), 0);
    ck_assert_int_eq(rc, 1);
    ck_assert_int_eq(left, 0);
    char *err = read_file_in(tmp, "err.txt");
    const char *failed = strstr(err, "/full/truth.csv: write failed: No space left on device");
    const char *stopped = strstr(err, "omnisim serve: stopped (");
    ck_assert_msg(failed != NULL && stopped != NULL && failed < stopped, "not said at once:\n" MSG_TEXT, err);
    free(err);
}
END_TEST

Suite *suite_serve_csv(void)
{
    Suite *s = suite_create("serve_csv");
    TCase *tc = tcase_create("csv");
    tcase_add_checked_fixture(tc, setup, teardown);
    tcase_add_test(tc, lockstep_csv_is_the_run_csv);
    tcase_add_test(tc, duration_end_writes_the_rows_at_the_output_interval);
    tcase_add_test(tc, sigint_in_realtime_commits_the_file);
    tcase_add_test(tc, failed_session_leaves_no_file);
    tcase_add_test(tc, bad_path_is_an_error_before_serving);
    tcase_add_test(tc, full_disk_is_an_error_naming_the_file);
    tcase_set_timeout(tc, 120);
    suite_add_tcase(s, tc);
    return s;
}

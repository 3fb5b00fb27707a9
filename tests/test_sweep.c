/* SPDX-License-Identifier: MIT */
/* `omnisim sweep` and `omnisim merge` end to end: the real binary (OMNISIM_CLI) on the
 * shipped scenarios, shortened with --set sim.duration so that the suite stays quick. */
#include <dirent.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "suites.h"
#include "test_util.h"

static char tmp[] = "/tmp/omnisim-sweep-XXXXXX";

static void setup(void)
{
    make_temp_dir(tmp);
}

static void teardown(void)
{
    remove_temp_dir(tmp);
    strcpy(tmp, "/tmp/omnisim-sweep-XXXXXX");
}

/* Runs a shell command line in the source tree, with OMNISIM standing for the CLI and TMP for
 * the test's folder; stdout and stderr into TMP/out.txt and TMP/err.txt. Returns the exit status. */
static int sh(const char *fmt, ...)
{
    char line[8192], cmd[16384];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(line, sizeof line, fmt, ap);
    va_end(ap);
    snprintf(cmd, sizeof cmd,
             "cd '%s' && OMNISIM='%s' TMP='%s' && export OMNISIM TMP && { %s ; } > '%s/out.txt' 2> '%s/err.txt'",
             source_root(), cli_path(), tmp, line, tmp, tmp);
    return run_shell(cmd);
}


static char *tmp_file(const char *name)
{
    return read_file_in(tmp, name);
}

static int count_lines(const char *text)
{
    int n = 0;
    for (; *text; text++)
        n += *text == '\n';
    return n;
}

/* The idx-th line (0 = header) into buf. */
static void line_of(const char *text, int idx, char *buf, size_t size)
{
    for (int k = 0; k < idx; k++) {
        text = strchr(text, '\n');
        ck_assert_ptr_nonnull(text);
        text++;
    }
    size_t len = strcspn(text, "\n");
    ck_assert_uint_lt(len, size);
    memcpy(buf, text, len);
    buf[len] = '\0';
}

/* Field col of a CSV line as a number. */
static double field(const char *line, int col)
{
    for (int k = 0; k < col; k++) {
        line = strchr(line, ',');
        ck_assert_ptr_nonnull(line);
        line++;
    }
    return strtod(line, NULL);
}

#define SWEEP_LINE 8192

#define SHORT "scenarios/paper_fig5.ini --set sim.duration=0.4"

static void assert_same_file(const char *a, const char *b)
{
    char *x = tmp_file(a), *y = tmp_file(b);
    ck_assert_msg(x != NULL && y != NULL, "missing %s or %s", a, b);
    ck_assert_msg(strcmp(x, y) == 0, "%s and %s differ", a, b);
    free(x);
    free(y);
}

START_TEST(grid_expansion)
{
    ck_assert_int_eq(sh("$OMNISIM sweep " SHORT " --vary controller.kp=0.1,0.2 --vary friction.mu_max=0.2:0.3:3"
                        " -j 2 -o $TMP/g"),
                     0);
    char *csv = tmp_file("g/paper_fig5-sweep.csv");
    ck_assert_ptr_nonnull(csv);
    ck_assert_int_eq(count_lines(csv), 1 + 6);
    char line[4096];
    line_of(csv, 0, line, sizeof line);
    ck_assert_msg(strncmp(line, "run,controller.kp,friction.mu_max,rise_time_vx,settling_time_vx,overshoot_vx,"
                                "steady_state_error_vx,rise_time_vy,",
                          87) == 0,
                  "%s", line);
    ck_assert_msg(
        strstr(line, ",peak_slip1,peak_slip2,peak_slip3,path_error,heading_drift,energy,peak_current,error") != NULL,
        "%s", line);
    static const char *const rows[] = {"0,0.1,0.2,", "1,0.1,0.25,", "2,0.1,0.3,",
                                       "3,0.2,0.2,", "4,0.2,0.25,", "5,0.2,0.3,"};
    for (int k = 0; k < 6; k++) {
        line_of(csv, k + 1, line, sizeof line);
        ck_assert_msg(strncmp(line, rows[k], strlen(rows[k])) == 0, "row %d: %s", k, line);
        ck_assert_msg(line[strlen(line) - 1] == ',', "row %d has no error: %s", k, line);
    }
    free(csv);
}
END_TEST

/* The values of the first varied key of every row, checked against [lo, hi]. */
static void sampled_values(const char *path, int runs, double lo, double hi, double *v)
{
    char *csv = tmp_file(path);
    ck_assert_ptr_nonnull(csv);
    ck_assert_int_eq(count_lines(csv), 1 + runs);
    char line[4096];
    for (int k = 0; k < runs; k++) {
        line_of(csv, k + 1, line, sizeof line);
        ck_assert_int_eq((int)field(line, 0), k);
        v[k] = field(line, 1);
        ck_assert_msg(v[k] >= lo && v[k] <= hi, "%g outside [%g, %g]", v[k], lo, hi);
    }
    free(csv);
}

START_TEST(sample_expansion)
{
    const int runs = 8;
    double a[8], b[8];
    ck_assert_int_eq(sh("$OMNISIM sweep " SHORT " --sample lhs --runs 8 --seed 3 --vary controller.kp=0.1:0.3"
                        " --vary friction.mu_max=0.2:0.3 -o $TMP/l1 && "
                        "$OMNISIM sweep " SHORT " --sample lhs --runs 8 --seed 3 --vary controller.kp=0.1:0.3"
                        " --vary friction.mu_max=0.2:0.3 -o $TMP/l2"),
                     0);
    assert_same_file("l1/paper_fig5-sweep.csv", "l2/paper_fig5-sweep.csv"); /* seeded: reproducible */
    sampled_values("l1/paper_fig5-sweep.csv", runs, 0.1, 0.3, a);
    int strata[8] = {0};
    for (int k = 0; k < runs; k++) {
        int s = (int)((a[k] - 0.1) / 0.2 * runs);
        ck_assert(s >= 0 && s < runs);
        strata[s]++;
    }
    for (int s = 0; s < runs; s++)
        ck_assert_msg(strata[s] == 1, "Latin hypercube: stratum %d holds %d points", s, strata[s]);

    ck_assert_int_eq(sh("$OMNISIM sweep " SHORT " --sample random --runs 8 --seed 3 --vary controller.kp=0.1:0.3"
                        " -o $TMP/r1 && "
                        "$OMNISIM sweep " SHORT " --sample random --runs 8 --seed 4 --vary controller.kp=0.1:0.3"
                        " -o $TMP/r2"),
                     0);
    sampled_values("r1/paper_fig5-sweep.csv", runs, 0.1, 0.3, a);
    sampled_values("r2/paper_fig5-sweep.csv", runs, 0.1, 0.3, b);
    int differ = 0;
    for (int k = 0; k < runs; k++)
        differ += fabs(a[k] - b[k]) > 0.0;
    ck_assert_msg(differ > 0, "another seed draws other points");
}
END_TEST

START_TEST(jobs_do_not_change_the_results)
{
    ck_assert_int_eq(sh("$OMNISIM sweep " SHORT " --vary controller.kp=0.05:0.4:9 --vary controller.ki=5,20"
                        " -j 1 -o $TMP/j1 && "
                        "$OMNISIM sweep " SHORT " --vary controller.kp=0.05:0.4:9 --vary controller.ki=5,20"
                        " -j 2 -o $TMP/j2 && "
                        "$OMNISIM sweep " SHORT " --vary controller.kp=0.05:0.4:9 --vary controller.ki=5,20"
                        " -j 5 -o $TMP/j5"),
                     0);
    assert_same_file("j1/paper_fig5-sweep.csv", "j2/paper_fig5-sweep.csv");
    assert_same_file("j1/paper_fig5-sweep.csv", "j5/paper_fig5-sweep.csv");
}
END_TEST

#define STUDY " --vary controller.kp=0.05:0.4:5 --vary friction.mu_max=0.2,0.3 "

START_TEST(shards_merged_equal_the_whole)
{
    ck_assert_int_eq(sh("$OMNISIM sweep " SHORT STUDY "-o $TMP/whole && "
                        "$OMNISIM sweep " SHORT STUDY "--shard 1/3 -j 1 -o $TMP/a && "
                        "$OMNISIM sweep " SHORT STUDY "--shard 2/3 -j 1 -o $TMP/b && "
                        "$OMNISIM sweep " SHORT STUDY "--shard 3/3 -j 1 -o $TMP/a"),
                     0);
    ck_assert_int_eq(sh("$OMNISIM merge $TMP/a"), 2); /* shard 2 is elsewhere */
    char *err = tmp_file("err.txt");
    ck_assert_msg(strstr(err, "shards 2 of 3 missing") != NULL, MSG_TEXT, err);
    free(err);
    ck_assert_int_eq(sh("$OMNISIM merge $TMP/a $TMP/b -o $TMP/merged"), 0);
    assert_same_file("whole/paper_fig5-sweep.csv", "merged/paper_fig5-sweep.csv");
}
END_TEST

/* A worker steps up to eight points together (omni_batch): points of other shapes in one batch
 * (an inductive armature takes the scalar step inside it) give the rows they give alone, in
 * their order. Alone: eight shards of one point each, a batch of one lane each. (The rows'
 * 9 digits would not show a last bit: tests/test_batch.c compares the states' bytes.) */
START_TEST(points_stepped_together_equal_points_alone)
{
#define MIXED " --vary motor.inductance=0,0.002 --vary friction.mu_max=0.2,0.6 --vary encoder.cpr=0,2000 "
    ck_assert_int_eq(sh("$OMNISIM sweep " SHORT MIXED "-j 1 -o $TMP/together"), 0);
    for (int k = 1; k <= 8; k++)
        ck_assert_int_eq(sh("$OMNISIM sweep " SHORT MIXED "--shard %d/8 -j 1 -o $TMP/alone", k), 0);
    ck_assert_int_eq(sh("$OMNISIM merge $TMP/alone -o $TMP/merged"), 0);
    assert_same_file("together/paper_fig5-sweep.csv", "merged/paper_fig5-sweep.csv");
#undef MIXED
}
END_TEST

/* A held point's run (--keep-runs), from the lanes' outputs, is `omnisim run`'s of the same
 * point, from the scalar step, byte for byte: PIDs with and without a ramp and a derivative,
 * and open loops (which are not held), in one batch. */
START_TEST(held_points_run_as_omnisim_run)
{
    ck_assert_int_eq(sh("$OMNISIM sweep " SHORT " --vary controller.type=pid,open_loop --vary command.accel_limit=0,3"
                        " --vary controller.kd=0,0.0004 --keep-runs --no-plots -o $TMP/held"),
                     0);
    int run = 0;
    for (int a = 0; a < 2; a++)
        for (int b = 0; b < 2; b++)
            for (int c = 0; c < 2; c++, run++)
                ck_assert_msg(sh("$OMNISIM run " SHORT " --set controller.type=%s --set command.accel_limit=%s "
                                 "--set controller.kd=%s --no-plots -o $TMP/one%d > /dev/null && "
                                 "cmp $TMP/one%d/paper_fig5.csv $TMP/held/runs/paper_fig5-%d.csv",
                                 a ? "open_loop" : "pid", b ? "3" : "0", c ? "0.0004" : "0", run, run, run) == 0,
                              "run %d differs", run);
}
END_TEST

/* merge of shards a (1/2) and b (2/2) after edit, an awk program applied to line 2 of shard 1,
 * must fail with exit 2 and "SHARD1:2: bad row: " then fragment. */
static void expect_merge_refuses(const char *edit, const char *fragment)
{
    ck_assert_int_eq(sh("rm -rf $TMP/c && mkdir $TMP/c && cp $TMP/b/*.csv $TMP/c/ && "
                        "awk -F, -v OFS=, '%s' $TMP/a/paper_fig5-sweep-1-of-2.csv > $TMP/c/paper_fig5-sweep-1-of-2.csv",
                        edit),
                     0);
    ck_assert_int_eq(sh("$OMNISIM merge $TMP/c -o $TMP/m"), 2);
    char *err = tmp_file("err.txt");
    char want[1200];
    snprintf(want, sizeof want, "%s/c/paper_fig5-sweep-1-of-2.csv:2: bad row: %s", tmp, fragment);
    ck_assert_msg(strstr(err, want) != NULL, "%s: stderr lacks '%s':\n" MSG_TEXT, edit, want, err);
    free(err);
    char path[600];
    snprintf(path, sizeof path, "%s/m/paper_fig5-sweep.csv", tmp);
    ck_assert_msg(access(path, F_OK) != 0, "%s: merged anyway", edit);
}

START_TEST(merge_checks_every_row)
{
    ck_assert_int_eq(sh("$OMNISIM sweep " SHORT STUDY "--shard 1/2 -j 1 -o $TMP/a && "
                        "$OMNISIM sweep " SHORT STUDY "--shard 2/2 -j 1 -o $TMP/b"),
                     0);
    ck_assert_int_eq(sh("cp $TMP/a/*.csv $TMP/b/ && $OMNISIM merge $TMP/b -o $TMP/ok"), 0); /* as written: fine */
    expect_merge_refuses("NR == 2 { $4 = \"fast\" } 1", "run 0: rise_time_vx = 'fast': not a number"); /* text */
    expect_merge_refuses("NR == 2 { NF = NF - 1 } 1", "22 fields, the header has 23");  /* a missing field */
    expect_merge_refuses("NR == 2 { $1 = \"x\" } 1", "run 'x': not a run number");    /* bad run numbers */
    expect_merge_refuses("NR == 2 { $1 = \"-2\" } 1", "run '-2': not a run number");
    expect_merge_refuses("NR == 2 { $1 = \"0.0\" } 1", "run '0.0': not a run number");
    expect_merge_refuses("NR == 2 { $NF = \"boom\" } 1", "run 0: metrics beside the error 'boom'");
    expect_merge_refuses("NR == 2 { $2 = \"\" } 1", "run 0: controller.kp is empty");
    /* a run in the wrong shard, at its line */
    ck_assert_int_eq(sh("rm -rf $TMP/c && mkdir $TMP/c && cp $TMP/b/*.csv $TMP/c/ && "
                        "awk -F, -v OFS=, 'NR == 3 { $1 = 3 } 1' $TMP/a/paper_fig5-sweep-1-of-2.csv > "
                        "$TMP/c/paper_fig5-sweep-1-of-2.csv"),
                     0);
    ck_assert_int_eq(sh("$OMNISIM merge $TMP/c -o $TMP/m"), 2);
    char *err = tmp_file("err.txt");
    ck_assert_msg(strstr(err, "paper_fig5-sweep-1-of-2.csv:3: run 3 does not belong to shard 1 of 2") != NULL,
                  MSG_TEXT, err);
    free(err);
}
END_TEST

START_TEST(resume_reruns_a_corrupt_journal_row)
{
    ck_assert_int_eq(sh("$OMNISIM sweep " SHORT " --vary controller.kp=0.1,0.2,0.3 -j 1 -o $TMP/res"), 0);
    /* run 1's row with a metric replaced by text, the hash kept: it must not be trusted */
    ck_assert_int_eq(sh("cd $TMP/res && sed '/^1\\t/s/\\(\\t1,[^,]*,[^,]*,[^,]*,\\)[^,]*/\\1fast/' "
                        "paper_fig5-sweep.journal > j && mv j paper_fig5-sweep.journal && "
                        "grep -q '1,0.2,[^,]*,[^,]*,fast,' paper_fig5-sweep.journal"),
                     0);
    ck_assert_int_eq(sh("$OMNISIM sweep " SHORT " --vary controller.kp=0.1,0.2,0.3 -j 1 -o $TMP/res"), 0);
    char *err = tmp_file("err.txt"), *out = tmp_file("out.txt");
    char want[700];
    snprintf(want, sizeof want, "%s/res/paper_fig5-sweep.journal:", tmp);
    ck_assert_msg(strstr(err, want) != NULL && strstr(err, "corrupt journal line (run 1: ") != NULL &&
                      strstr(err, "that run runs again") != NULL,
                  MSG_TEXT, err);
    ck_assert_msg(strstr(out, "ran 1 in") && strstr(out, "2 from the journal"), MSG_TEXT, out);
    free(err);
    free(out);
    ck_assert_int_eq(sh("$OMNISIM sweep " SHORT " --vary controller.kp=0.1,0.2,0.3 -j 1 -o $TMP/fresh"), 0);
    assert_same_file("res/paper_fig5-sweep.csv", "fresh/paper_fig5-sweep.csv");
}
END_TEST

START_TEST(journal_write_failure_exits_1)
{
    /* files limited to 7680 bytes: the CSV of 40 runs (7249 bytes) fits, their journal (7730)
     * does not; SIGXFSZ ignored, so that the write fails with EFBIG */
    ck_assert_int_eq(sh("trap '' XFSZ; ulimit -f 15; $OMNISIM sweep " SHORT
                        " --vary controller.kp=0.05:0.4:40 --no-plots -j 1 -o $TMP/lim"),
                     1);
    char *err = tmp_file("err.txt"), *out = tmp_file("out.txt");
    ck_assert_msg(strstr(err, "paper_fig5-sweep.journal: cannot write the journal: File too large") != NULL,
                  MSG_TEXT, err);
    ck_assert_msg(strstr(out, "40 runs; ran 40") != NULL, MSG_TEXT, out); /* the runs went on */
    free(err);
    free(out);
    char path[600];
    snprintf(path, sizeof path, "%s/lim/paper_fig5-sweep.csv", tmp);
    ck_assert_int_eq(access(path, R_OK), 0);
}
END_TEST

START_TEST(gnu_parallel_spreads_the_shards)
{
    /* Debian's GNU parallel, as docs/sweep.md shows it (scripts/install-deps.sh installs it). */
    ck_assert_msg(sh("command -v parallel") == 0,
                  "GNU parallel is not installed: run scripts/install-deps.sh (Debian package 'parallel')");
    ck_assert_int_eq(sh("$OMNISIM sweep " SHORT STUDY "-o $TMP/whole"), 0);
    ck_assert_int_eq(sh("parallel --will-cite --halt now,fail=1 $OMNISIM sweep " SHORT STUDY
                        "-j 1 --shard {}/4 -o $TMP/shards ::: 1 2 3 4 && $OMNISIM merge $TMP/shards"),
                     0);
    assert_same_file("whole/paper_fig5-sweep.csv", "shards/paper_fig5-sweep.csv");
}
END_TEST

START_TEST(resume_skips_finished_runs)
{
    ck_assert_int_eq(sh("$OMNISIM sweep " SHORT " --vary controller.kp=0.1,0.2 -o $TMP/res"), 0);
    char *out = tmp_file("out.txt");
    ck_assert_msg(strstr(out, "ran 2 in") && strstr(out, "0 from the journal"), MSG_TEXT, out);
    free(out);
    /* the same arguments again: nothing runs */
    ck_assert_int_eq(sh("$OMNISIM sweep " SHORT " --vary controller.kp=0.1,0.2 -o $TMP/res"), 0);
    out = tmp_file("out.txt");
    ck_assert_msg(strstr(out, "ran 0 in") && strstr(out, "2 from the journal"), MSG_TEXT, out);
    free(out);
    /* one more value, and a journal line cut short by a crash: only the new point runs */
    ck_assert_int_eq(sh("printf '2\\tdeadbeef\\t2,0.3,1' >> $TMP/res/paper_fig5-sweep.journal"), 0);
    ck_assert_int_eq(sh("$OMNISIM sweep " SHORT " --vary controller.kp=0.1,0.2,0.3 -o $TMP/res"), 0);
    out = tmp_file("out.txt");
    ck_assert_msg(strstr(out, "ran 1 in") && strstr(out, "2 from the journal"), MSG_TEXT, out);
    free(out);
    ck_assert_int_eq(sh("$OMNISIM sweep " SHORT " --vary controller.kp=0.1,0.2,0.3 -o $TMP/fresh"), 0);
    assert_same_file("res/paper_fig5-sweep.csv", "fresh/paper_fig5-sweep.csv");
    /* another scenario setting invalidates the journal */
    ck_assert_int_eq(sh("$OMNISIM sweep " SHORT " --set controller.ki=5 --vary controller.kp=0.1,0.2,0.3 -o $TMP/res"),
                     0);
    out = tmp_file("out.txt");
    ck_assert_msg(strstr(out, "ran 3 in") && strstr(out, "0 from the journal"), MSG_TEXT, out);
    free(out);
}
END_TEST

/* Exit 2 with the fragment on stderr, and no output folder. */
static void expect_bad(const char *args, const char *fragment)
{
    ck_assert_int_eq(sh("$OMNISIM sweep %s -o $TMP/bad", args), 2);
    char *err = tmp_file("err.txt");
    ck_assert_msg(strstr(err, fragment) != NULL, "stderr '%s' lacks '%s'", err, fragment);
    free(err);
    char path[512];
    struct stat st;
    snprintf(path, sizeof path, "%s/bad", tmp);
    ck_assert_msg(stat(path, &st) != 0, "%s: an output folder was made for bad input", args);
}

START_TEST(bad_input_is_an_error_before_anything_runs)
{
    /* the message of `omnisim run --set` for the same key */
    ck_assert_int_eq(sh("$OMNISIM run " SHORT " --set controller.kpp=1 -o $TMP/bad"), 2);
    char *run_err = tmp_file("err.txt");
    expect_bad(SHORT " --vary controller.kp=0.1 --vary controller.kpp=1,2", run_err);
    free(run_err);
    expect_bad(SHORT " --vary controller.kp=0.1,-5", "--set controller.kp=-5: kp = -5: must be >= 0");
    expect_bad(SHORT " --vary controller.kp=0.1:0.5:0", "COUNT must be a whole number");
    expect_bad(SHORT " --vary controller.kp=0.1:x:3", "bad range");
    expect_bad(SHORT " --vary controller.kp=0.1:0.5", "a grid needs START:STOP:COUNT");
    expect_bad(SHORT " --vary controller.kp=0.1:0.5:3 --sample lhs --runs 4", "with --sample give START:STOP");
    expect_bad(SHORT " --vary controller.kp=0.1,0.2 --shard 3/2", "--shard 3/2");
    expect_bad(SHORT " --vary controller.kp=0.1,0.2 --shard 0/2", "--shard 0/2");
    expect_bad(SHORT " --vary controller.kp=0.1,0.2 -j 0", "-j 0");
    expect_bad(SHORT " --vary controller.kp=0.1,0.2 --objective speed", "--objective speed: not a metric");
    expect_bad(SHORT " --sample lhs --vary controller.kp=0.1:0.2", "--runs");
    expect_bad(SHORT, "at least one --vary");
    expect_bad(SHORT " --vary kp=1,2", "SECTION.KEY");
    /* a point that only fails in combination: found before anything runs */
    expect_bad(SHORT " --vary sim.dt=0.001,0.0005 --vary controller.period=0.001,0.0015",
               "controller.period must be a whole multiple of sim.dt");
    /* the columns are the base scenario's: a value that changes the wheel count, alone (every
     * point is one of the values checked) or with another key */
    expect_bad(SHORT " --vary robot.wheels=3,4", "--set robot.wheels=4: every point of a sweep must keep");
    expect_bad(SHORT " --vary sim.seed=1,2 --vary robot.wheels=3,4",
               "--set robot.wheels=4: every point of a sweep must keep");
}
END_TEST

START_TEST(range_arithmetic_that_overflows_is_an_error)
{
    /* STOP - START beyond the largest double: the first grid value was nan */
    expect_bad(SHORT " --vary controller.kp=-1e308:1e308:3", "--vary controller.kp=-1e308:1e308:3: range too wide");
    expect_bad(SHORT " --vary controller.kp=-1.7e308:1.7e308 --sample random --runs 3",
               "--vary controller.kp=-1.7e308:1.7e308: range too wide");
    char *err = tmp_file("err.txt");
    ck_assert_msg(strstr(err, "nan") == NULL, "a nan the user never typed:\n" MSG_TEXT, err);
    free(err);
}
END_TEST

START_TEST(values_with_commas_are_separated_by_semicolons)
{
    /* friction.table holds commas: with a ';' in the list, ';' separates the values */
    ck_assert_int_eq(sh("$OMNISIM sweep " SHORT " --set friction.model=table "
                        "--vary 'friction.table=0:0, 0.1:0.5, 1:0.4; 0:0, 0.05:0.6, 1:0.5' --no-plots -o $TMP/t"),
                     0);
    char *csv = tmp_file("t/paper_fig5-sweep.csv");
    ck_assert_ptr_nonnull(csv);
    ck_assert_int_eq(count_lines(csv), 3);
    char line[SWEEP_LINE];
    line_of(csv, 1, line, sizeof line);
    ck_assert_msg(strncmp(line, "0,0:0; 0.1:0.5; 1:0.4,", 22) == 0, "%s", line); /* a CSV field: ',' as ';' */
    line_of(csv, 2, line, sizeof line);
    ck_assert_msg(strncmp(line, "1,0:0; 0.05:0.6; 1:0.5,", 23) == 0, "%s", line);
    free(csv);
    /* each point is the run of its value */
    ck_assert_int_eq(sh("$OMNISIM run " SHORT " --set friction.model=table "
                        "--set 'friction.table=0:0, 0.05:0.6, 1:0.5' --no-plots -o $TMP/r"),
                     0);
    ck_assert_int_eq(sh("$OMNISIM sweep " SHORT " --set friction.model=table "
                        "--vary 'friction.table=0:0, 0.1:0.5, 1:0.4; 0:0, 0.05:0.6, 1:0.5' --no-plots --keep-runs "
                        "-o $TMP/k && cmp $TMP/r/paper_fig5.csv $TMP/k/runs/paper_fig5-1.csv"),
                     0);
    /* a bad value is named alone; an empty one is an error */
    expect_bad(SHORT " --set friction.model=table --vary 'friction.table=0:0, 0.1:0.5; 0:0, x'",
               "--set friction.table=0:0, x: friction.table: ");
    expect_bad(SHORT " --vary 'friction.table=0:0, 0.1:0.5;;0:0, 1:0.4'", "empty value in the list");
}
END_TEST

START_TEST(a_diverged_run_is_a_row_with_its_error)
{
    /* Explicit RK4 at 1 ms with the armature inductance on is unstable (see test_cli.c). */
    ck_assert_int_eq(sh("$OMNISIM sweep " SHORT " --set sim.integrator=rk4 --vary motor.inductance=0,8.2e-5,0"
                        " --keep-runs -o $TMP/div"),
                     0);
    char *csv = tmp_file("div/paper_fig5-sweep.csv");
    ck_assert_ptr_nonnull(csv);
    char line[4096];
    line_of(csv, 2, line, sizeof line);
    ck_assert_msg(strstr(line, ",nan,") && strstr(line, "diverged at t ="), "%s", line);
    line_of(csv, 3, line, sizeof line);
    ck_assert_msg(line[strlen(line) - 1] == ',', "the run after it is fine: %s", line);
    free(csv);
    char *out = tmp_file("out.txt");
    ck_assert_msg(strstr(out, "1 failed"), MSG_TEXT, out);
    free(out);
    /* --keep-runs: the CSVs of the runs that finished */
    char path[512];
    snprintf(path, sizeof path, "%s/div/runs/paper_fig5-0.csv", tmp);
    ck_assert_int_eq(access(path, R_OK), 0);
    snprintf(path, sizeof path, "%s/div/runs/paper_fig5-1.csv", tmp);
    ck_assert_int_ne(access(path, R_OK), 0);
}
END_TEST

START_TEST(objective_prints_the_best_and_plots_a_heat_map)
{
    ck_assert_int_eq(sh("$OMNISIM sweep " SHORT STUDY "--objective energy --best 3 -o $TMP/obj"), 0);
    char *out = tmp_file("out.txt");
    ck_assert_msg(strstr(out, "best by energy"), MSG_TEXT, out);
    int listed = 0;
    for (const char *p = out; (p = strstr(p, "    run ")) != NULL; p++)
        listed++;
    ck_assert_int_eq(listed, 3);
    free(out);
    char *gp = tmp_file("obj/paper_fig5-sweep.gp");
    ck_assert_ptr_nonnull(gp);
    ck_assert_msg(strstr(gp, "with image"), "a two-key grid is a heat map:\n%s", gp);
    free(gp);
    if (sh("command -v gnuplot") == 0) {
        char path[512];
        snprintf(path, sizeof path, "%s/obj/paper_fig5-sweep.png", tmp);
        ck_assert_int_eq(access(path, R_OK), 0);
    }
}
END_TEST

START_TEST(objective_plot_cut_short_is_an_error)
{
    /* a gnuplot that exits 0 with the picture cut short, as on a full disk */
    char bin[512];
    install_fake_program(tmp, "gnuplot",
                         "eval \"$2\"\nprintf '\\211PNG\\r\\n\\032\\n\\000\\000' > \"$outfile\"\nexit 0\n", bin,
                         sizeof bin);
    ck_assert_int_eq(sh("PATH=$TMP/bin:$PATH $OMNISIM sweep " SHORT STUDY "--objective energy -o $TMP/obj"), 1);
    char *err = tmp_file("err.txt");
    ck_assert_msg(strstr(err, "paper_fig5-sweep.png: gnuplot wrote an incomplete picture") != NULL, MSG_TEXT, err);
    free(err);
    ck_assert_int_ne(sh("ls -A $TMP/obj | grep -e '\\.png' -e tmp-"), 0); /* no picture, no temporary file */
}
END_TEST

Suite *suite_sweep(void)
{
    Suite *s = suite_create("sweep");
    TCase *tc = tcase_create("end to end");
    tcase_add_checked_fixture(tc, setup, teardown);
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, grid_expansion);
    tcase_add_test(tc, sample_expansion);
    tcase_add_test(tc, jobs_do_not_change_the_results);
    tcase_add_test(tc, shards_merged_equal_the_whole);
    tcase_add_test(tc, points_stepped_together_equal_points_alone);
    tcase_add_test(tc, held_points_run_as_omnisim_run);
    tcase_add_test(tc, merge_checks_every_row);
    tcase_add_test(tc, resume_reruns_a_corrupt_journal_row);
    tcase_add_test(tc, journal_write_failure_exits_1);
    tcase_add_test(tc, gnu_parallel_spreads_the_shards);
    tcase_add_test(tc, resume_skips_finished_runs);
    tcase_add_test(tc, bad_input_is_an_error_before_anything_runs);
    tcase_add_test(tc, range_arithmetic_that_overflows_is_an_error);
    tcase_add_test(tc, values_with_commas_are_separated_by_semicolons);
    tcase_add_test(tc, a_diverged_run_is_a_row_with_its_error);
    tcase_add_test(tc, objective_prints_the_best_and_plots_a_heat_map);
    tcase_add_test(tc, objective_plot_cut_short_is_an_error);
    suite_add_tcase(s, tc);
    return s;
}

/* SPDX-License-Identifier: MIT */
/* omnisim fit, end to end through the built CLI: logs made by `omnisim run` with known
 * parameters other than the scenario's, with noise of stated sigma, subsampled at irregular
 * times with a gap and missing cells, fitted back; the statistics of the intervals over many
 * noise draws; the flags of parameters the log cannot determine; a candump log of `serve`
 * driven by a socketcand client; the fitted scenario run again; bad logs and keys. */
#include <math.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "csv/csv_read.h"
#include "serve_client.h"
#include "suites.h"
#include "test_util.h"

static char tmp[64];

static void setup(void)
{
    snprintf(tmp, sizeof tmp, "/tmp/omnisim-fit-XXXXXX");
    make_temp_dir(tmp);
}

static void teardown(void)
{
    remove_temp_dir(tmp);
}

/* Runs `omnisim ARGS` in the source folder, its output in TMP/NAME.out and NAME.err. */
static int omnisim(const char *name, const char *args)
{
    char cmd[8192];
    snprintf(cmd, sizeof cmd, "cd '%s' && '%s' %s > '%s/%s.out' 2> '%s/%s.err'", source_root(), cli_path(), args,
             tmp, name, tmp, name);
    return run_shell(cmd);
}

static char *output_of(const char *name, const char *ext)
{
    char file[128];
    snprintf(file, sizeof file, "%s.%s", name, ext);
    char *text = read_file_in(tmp, file);
    ck_assert_ptr_nonnull(text);
    return text;
}

/* ---- logs with known truth ------------------------------------------------------- */

#define TRUTH_SETS                                                                                                   \
    "--set friction.mu_max=0.3 --set friction.k=150 --set wheel.2.normal=48 --set motor.resistance=0.35"
#define FREE "friction.mu_max,friction.k,wheel.2.normal,motor.resistance"
static const char *const free_keys[4] = {"friction.mu_max", "friction.k", "wheel.2.normal", "motor.resistance"};
static const double truth[4] = {0.3, 150.0, 48.0, 0.35};

/* The logged columns and their noise. */
static const struct {
    const char *name;
    double sigma;
} logged[] = {
    {"x", 0.002},       {"y", 0.002},        {"heading", 0.003},  {"vx", 0.01},
    {"vy", 0.01},       {"omega", 0.02},     {"w1", 0.2},         {"w2", 0.2},
    {"w3", 0.2},        {"current1", 0.05},  {"current2", 0.05},  {"current3", 0.05},
};
#define LOGGED_COUNT (sizeof logged / sizeof logged[0])

static double unit_random(uint64_t *state)
{
    return ((double)(xorshift64(state) >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}

static double gaussian(uint64_t *state)
{
    const double u1 = unit_random(state), u2 = unit_random(state);
    return sqrt(-2.0 * log(u1)) * cos(2.0 * TEST_PI * u2);
}

/* The truth: carpet_drive run with the TRUTH_SETS values, a row per step, in TMP/truth/. */
static void run_truth(const char *extra)
{
    char args[2048];
    snprintf(args, sizeof args,
             "run scenarios/carpet_drive.ini -o '%s/truth' --no-plots --set output.interval=0.001 " TRUTH_SETS " %s",
             tmp, extra);
    ck_assert_int_eq(omnisim("truth", args), 0);
}

/* A log of the truth: rows 5 to 25 steps apart (and at each time in always[]), none in the gap
 * 1.8 to 2.2 s, each cell with gaussian noise of its column's sigma and missing one time in 20. With
 * commands, the columns cmd_vx, cmd_vy, cmd_omega hold commands(t). */
static void write_log(const char *path, uint64_t seed, void (*commands)(double t, double out[3]))
{
    char truth_path[256], err[512];
    snprintf(truth_path, sizeof truth_path, "%s/truth/carpet_drive.csv", tmp);
    csv_table table;
    ck_assert_msg(csv_read(truth_path, &table, err, sizeof err) == 0, "%s", err);
    long column[LOGGED_COUNT];
    for (size_t c = 0; c < LOGGED_COUNT; c++) {
        column[c] = csv_column(&table, logged[c].name);
        ck_assert_int_ge(column[c], 0);
    }
    FILE *f = fopen(path, "w");
    ck_assert_ptr_nonnull(f);
    fputs("t", f);
    for (size_t c = 0; c < LOGGED_COUNT; c++)
        fprintf(f, ",%s", logged[c].name);
    fputs(commands != NULL ? ",cmd_vx,cmd_vy,cmd_omega\n" : "\n", f);
    uint64_t state = 0x9e3779b97f4a7c15ull ^ (seed * 0x2545f4914f6cdd1dull);
    size_t next = 0;
    for (size_t r = 0; r < table.row_count; r++) {
        const double t = csv_value(&table, r, 0);
        const int always = commands != NULL && (fabs(t - 1.5) < 1e-9 || fabs(t - 3.0) < 1e-9);
        if (r != next && !always)
            continue;
        if (r == next)
            next = r + 5 + (size_t)(xorshift64(&state) % 21);
        if (t > 1.8 && t < 2.2)
            continue;
        fprintf(f, "%.3f", t);
        for (size_t c = 0; c < LOGGED_COUNT; c++) {
            const double v = csv_value(&table, r, (size_t)column[c]) + logged[c].sigma * gaussian(&state);
            if (xorshift64(&state) % 20 == 0)
                fputs(",", f);
            else
                fprintf(f, ",%.6g", v);
        }
        if (commands != NULL) {
            double cmd[3];
            commands(t, cmd);
            fprintf(f, ",%g,%g,%g", cmd[0], cmd[1], cmd[2]);
        }
        fputc('\n', f);
    }
    fclose(f);
    csv_free(&table);
}

typedef struct {
    double start[4], value[4], std_error[4], low[4], high[4];
} fit_table;

/* DIR/NAME-fit.csv, its rows in the --free order. */
static void read_table(const char *path, fit_table *t)
{
    FILE *f = fopen(path, "r");
    ck_assert_msg(f != NULL, "no %s", path);
    char line[1024];
    ck_assert_ptr_nonnull(fgets(line, sizeof line, f));
    ck_assert_str_eq(line, "parameter,start,value,stderr,ci95_low,ci95_high\n");
    for (int k = 0; k < 4; k++) {
        ck_assert_ptr_nonnull(fgets(line, sizeof line, f));
        char *comma = strchr(line, ',');
        ck_assert_ptr_nonnull(comma);
        *comma = '\0';
        ck_assert_str_eq(line, free_keys[k]);
        ck_assert_int_eq(sscanf(comma + 1, "%lf,%lf,%lf,%lf,%lf", &t->start[k], &t->value[k], &t->std_error[k],
                                &t->low[k], &t->high[k]),
                         5);
    }
    ck_assert_ptr_null(fgets(line, sizeof line, f));
    fclose(f);
}

/* Fits the log at TMP/log.csv; returns the number of parameters whose interval holds the truth. */
static int fit_and_count(const char *name, const char *extra, fit_table *t)
{
    char args[2048], path[256];
    snprintf(args, sizeof args, "fit scenarios/carpet_drive.ini --data '%s/log.csv' --free " FREE " -o '%s/%s' %s", tmp,
             tmp, name, extra);
    int rc = omnisim(name, args);
    char *err = output_of(name, "err");
    ck_assert_msg(rc == 0, "fit failed: " MSG_TEXT, err);
    free(err);
    snprintf(path, sizeof path, "%s/%s/carpet_drive-fit.csv", tmp, name);
    read_table(path, t);
    int held = 0;
    for (int k = 0; k < 4; k++)
        held += t->low[k] <= truth[k] && truth[k] <= t->high[k];
    return held;
}

START_TEST(truth_recovered_within_its_intervals)
{
    run_truth("");
    char log_path[128];
    snprintf(log_path, sizeof log_path, "%s/log.csv", tmp);
    write_log(log_path, 1, NULL);
    fit_table one, two;
    int held = fit_and_count("j1", "--no-plots", &one);
    for (int k = 0; k < 4; k++) {
        ck_assert_msg(one.low[k] <= truth[k] && truth[k] <= one.high[k], "%s = %g: its interval [%g, %g] misses %g",
                      free_keys[k], one.value[k], one.low[k], one.high[k], truth[k]);
        /* and the fit moved: the scenario's value is outside the interval */
        ck_assert_msg(one.start[k] < one.low[k] || one.start[k] > one.high[k], "%s did not move from %g",
                      free_keys[k], one.start[k]);
    }
    ck_assert_int_eq(held, 4);
    /* two workers: the same simulations, the same bytes */
    fit_and_count("j2", "--no-plots -j 2", &two);
    char *a = read_file_in(tmp, "j1/carpet_drive-fit.csv"), *b = read_file_in(tmp, "j2/carpet_drive-fit.csv");
    ck_assert_str_eq(a, b);
    free(a), free(b);
    /* the picture is drawn */
    char args[512];
    snprintf(args, sizeof args, "fit scenarios/carpet_drive.ini --data '%s/log.csv' --free friction.mu_max -o '%s/p'", tmp,
             tmp);
    ck_assert_int_eq(omnisim("picture", args), 0);
    char png[128];
    snprintf(png, sizeof png, "%s/p/carpet_drive-fit.png", tmp);
    size_t size = 0;
    char *bytes = read_whole_file(png, &size);
    ck_assert_msg(bytes != NULL && size > 20000 && memcmp(bytes, "\x89PNG", 4) == 0, "no picture at %s", png);
    free(bytes);
    ck_assert_int_eq(has_temp_file(tmp), 0);
}
END_TEST

START_TEST(intervals_hold_the_truth_over_20_noise_draws)
{
    run_truth("");
    char log_path[128];
    snprintf(log_path, sizeof log_path, "%s/log.csv", tmp);
    int held = 0, per_key[4] = {0};
    for (uint64_t seed = 100; seed < 120; seed++) {
        write_log(log_path, seed, NULL);
        fit_table t;
        held += fit_and_count("draw", "--no-plots -j 2", &t);
        for (int k = 0; k < 4; k++)
            per_key[k] += t.low[k] <= truth[k] && truth[k] <= t.high[k];
    }
    printf("fit: the 95 %% intervals held the truth in %d of 80 cases (%d, %d, %d, %d of 20 by parameter)\n", held,
           per_key[0], per_key[1], per_key[2], per_key[3]);
    ck_assert_msg(held >= 64, "the 95 %% intervals held the truth in %d of 80 cases", held);
}
END_TEST

/* The chi-square the fit printed after: "chi-square A before, B after". */
static double printed_chi_square(const char *name)
{
    char *out = output_of(name, "out");
    const char *p = strstr(out, "chi-square ");
    ck_assert_msg(p != NULL, "no chi-square in " MSG_TEXT, out);
    double before, after;
    ck_assert_int_eq(sscanf(p, "chi-square %lf before, %lf after", &before, &after), 2);
    free(out);
    return after;
}

/* The chi-square of a run's CSV (a row per step) against TMP/log.csv with the columns' sigmas. */
static double chi_square_of_run(const char *run_csv)
{
    char log_path[128], err[512];
    snprintf(log_path, sizeof log_path, "%s/log.csv", tmp);
    csv_table run, log;
    ck_assert_msg(csv_read(run_csv, &run, err, sizeof err) == 0, "%s", err);
    ck_assert_msg(csv_read_with(log_path, &log, CSV_MISSING_ALLOWED, err, sizeof err) == 0, "%s", err);
    double sum = 0.0;
    for (size_t r = 0; r < log.row_count; r++) {
        const double t = csv_value(&log, r, 0);
        const size_t row = (size_t)(t / 0.001 + 0.5);
        ck_assert_uint_lt(row, run.row_count);
        for (size_t c = 0; c < LOGGED_COUNT; c++) {
            const double measured = csv_value(&log, r, (size_t)csv_column(&log, logged[c].name));
            if (isnan(measured))
                continue;
            const double d = (csv_value(&run, row, (size_t)csv_column(&run, logged[c].name)) - measured) / logged[c].sigma;
            sum += d * d;
        }
    }
    csv_free(&run);
    csv_free(&log);
    return sum;
}

static void commands_of_other_drive(double t, double out[3])
{
    out[0] = t < 1.5 ? 1.5 : t < 3.0 ? -0.5 : 0.0;
    out[1] = t < 1.5 ? 0.5 : t < 3.0 ? 1.0 : 0.0;
    out[2] = t < 1.5 ? 0.0 : t < 3.0 ? -1.5 : 0.0;
}

START_TEST(fitted_scenario_reruns_with_the_reported_residual)
{
    run_truth("");
    char path[256], args[2048], weights[1024] = "";
    snprintf(path, sizeof path, "%s/log.csv", tmp);
    write_log(path, 7, NULL);
    for (size_t c = 0; c < LOGGED_COUNT; c++) {
        size_t len = strlen(weights);
        snprintf(weights + len, sizeof weights - len, " --weight %s=%g", logged[c].name, logged[c].sigma);
    }
    fit_table t;
    fit_and_count("fit", weights, &t);
    const double reported = printed_chi_square("fit");
    snprintf(args, sizeof args, "run '%s/fit/carpet_drive-fit.ini' -o '%s/rerun' --no-plots --set output.interval=0.001",
             tmp, tmp);
    ck_assert_int_eq(omnisim("rerun", args), 0);
    snprintf(path, sizeof path, "%s/rerun/carpet_drive-fit.csv", tmp);
    const double again = chi_square_of_run(path);
    /* the printed value has 6 digits, the CSV's 9; in the fixed-point build
     * the fit's runs take the Q31.32 kernel and the rerun the 32-bit one
     * (cli/fit/simulate.c), which differ by some 1e-6 m: 4e-4 of this
     * chi-square measured */
    ck_assert_msg(fabs(again - reported) <= TOL3(2e-5, 2e-5, 2e-3) * reported, "rerun chi-square %.9g, reported %.9g",
                  again, reported);
    /* sigmas all given: the errors are not scaled by chi-square per degree of freedom */
    char *out = output_of("fit", "out");
    ck_assert_ptr_null(strstr(out, "scaled by it"));
    free(out);
}
END_TEST

START_TEST(commands_in_the_log_replace_the_scenarios)
{
    /* the truth driven by other commands than the scenario's */
    char scenario[256], path[256], args[4096];
    snprintf(scenario, sizeof scenario, "%s/other_drive.ini", tmp);
    char *text = read_file_in(source_root(), "scenarios/carpet_drive.ini");
    ck_assert_ptr_nonnull(text);
    char *commands = strstr(text, "0 = 2 0 0");
    ck_assert_ptr_nonnull(commands);
    *commands = '\0';
    FILE *f = fopen(scenario, "w");
    ck_assert_ptr_nonnull(f);
    fprintf(f, "%s0 = 1.5 0.5 0\n1.5 = -0.5 1 -1.5\n3 = 0 0 0\n", text);
    fclose(f);
    free(text);
    snprintf(args, sizeof args,
             "run '%s' -o '%s/truth' --no-plots --set output.interval=0.001 " TRUTH_SETS " && mv '%s/truth/other_drive.csv' "
             "'%s/truth/carpet_drive.csv'",
             scenario, tmp, tmp, tmp);
    ck_assert_int_eq(omnisim("truth", args), 0);
    snprintf(path, sizeof path, "%s/log.csv", tmp);
    write_log(path, 11, commands_of_other_drive);
    fit_table t;
    ck_assert_int_eq(fit_and_count("fit", "--no-plots", &t), 4);
    /* the fitted scenario holds the log's commands and gives the fit's residual again */
    char *ini = read_file_in(tmp, "fit/carpet_drive-fit.ini");
    ck_assert_ptr_nonnull(ini);
    ck_assert_ptr_nonnull(strstr(ini, "frame = local\n0 = 1.5 0.5 0\n1.5 = -0.5 1 -1.5\n3 = 0 0 0\n"));
    ck_assert_ptr_null(strstr(ini, "0 = 2 0 0"));
    free(ini);
}
END_TEST

/* ---- what the log cannot tell ---------------------------------------------------------- */

/* TMP/NAME.ini: carpet_drive with these [command] lines. */
static void write_variant(const char *name, const char *command_lines)
{
    char path[256];
    snprintf(path, sizeof path, "%s/%s.ini", tmp, name);
    char *text = read_file_in(source_root(), "scenarios/carpet_drive.ini");
    ck_assert_ptr_nonnull(text);
    char *commands = strstr(text, "[command]");
    ck_assert_ptr_nonnull(commands);
    *commands = '\0';
    FILE *f = fopen(path, "w");
    ck_assert_ptr_nonnull(f);
    fprintf(f, "%s%s", text, command_lines);
    fclose(f);
    free(text);
}

START_TEST(unidentifiable_parameters_are_flagged)
{
    /* a gentle drive: no wheel nears the friction peak, so only mu_max * k (the curve's slope
     * at small slip) is told, not each */
    write_variant("gentle", "[command]\nframe = local\naccel_limit = 0.1\n0 = 0.3 0 0\n2 = 0 0.2 0.3\n");
    char args[2048];
    snprintf(args, sizeof args,
             "run '%s/gentle.ini' -o '%s/truth' --no-plots --set output.interval=0.001 && mv '%s/truth/gentle.csv' "
             "'%s/truth/carpet_drive.csv'",
             tmp, tmp, tmp, tmp);
    ck_assert_int_eq(omnisim("truth", args), 0);
    char path[256];
    snprintf(path, sizeof path, "%s/log.csv", tmp);
    write_log(path, 3, NULL);
    snprintf(args, sizeof args,
             "fit '%s/gentle.ini' --data '%s' --free friction.mu_max=0.05:1,friction.k=20:500 --set friction.k=150 -o "
             "'%s/g' --no-plots",
             tmp, path, tmp);
    ck_assert_int_eq(omnisim("gentle", args), 0);
    char *err = output_of("gentle", "err");
    ck_assert_msg(strstr(err, "warning: friction.k is not identifiable from this log") != NULL, MSG_TEXT, err);
    ck_assert_msg(strstr(err, "friction.mu_max and friction.k are correlated") != NULL, MSG_TEXT, err);
    free(err);

    /* standing still: nothing depends on the friction at all */
    write_variant("still", "");
    FILE *f = fopen(path, "w");
    ck_assert_ptr_nonnull(f);
    fputs("t,x,y,heading\n0,0,0,0\n0.5,0.001,-0.001,0\n1,0,0.001,0.001\n1.5,-0.001,0,0\n", f);
    fclose(f);
    snprintf(args, sizeof args, "fit '%s/still.ini' --data '%s' --free friction.mu_max -o '%s/s' --no-plots", tmp, path,
             tmp);
    ck_assert_int_eq(omnisim("still", args), 0);
    err = output_of("still", "err");
    ck_assert_msg(strstr(err, "friction.mu_max is not identifiable from this log: the Jacobian is singular") != NULL,
                  MSG_TEXT, err);
    free(err);
    char *table = read_file_in(tmp, "s/still-fit.csv");
    ck_assert_ptr_nonnull(table);
    double value = 0.0;
    const char *row = strstr(table, "friction.mu_max,0.25,");
    ck_assert_msg(row != NULL && sscanf(row, "friction.mu_max,0.25,%lf,", &value) == 1 && fabs(value - 0.25) < 1e-12 &&
                      strstr(row, ",inf,-inf,inf\n") != NULL,
                  MSG_TEXT, table);
    free(table);
}
END_TEST

START_TEST(a_parameter_at_its_bound_is_flagged)
{
    run_truth("");
    char path[256], args[2048];
    snprintf(path, sizeof path, "%s/log.csv", tmp);
    write_log(path, 5, NULL);
    snprintf(args, sizeof args,
             "fit scenarios/carpet_drive.ini --data '%s' --free friction.mu_max=0.1:0.27,wheel.2.normal -o '%s/b' "
             "--no-plots",
             path, tmp);
    ck_assert_int_eq(omnisim("bound", args), 0);
    char *err = output_of("bound", "err");
    ck_assert_msg(strstr(err, "warning: friction.mu_max = 0.27 is at its bound (0.1 to 0.27)") != NULL, MSG_TEXT, err);
    ck_assert_msg(strstr(err, "wheel.2.normal") == NULL, MSG_TEXT, err);
    free(err);
}
END_TEST

/* ---- a candump log of serve ------------------------------------------------------------ */

/* Sends VelocityCmd (vx, vy, omega). */
static void send_velocity(client *c, double vx, double vy, double omega)
{
    int16_t v[3] = {(int16_t)lround(vx * 1000), (int16_t)lround(vy * 1000), (int16_t)lround(omega * 1000)};
    char text[96];
    snprintf(text, sizeof text, "< send 121 6 %02X %02X %02X %02X %02X %02X >", v[0] & 0xFF, (v[0] >> 8) & 0xFF,
             v[1] & 0xFF, (v[1] >> 8) & 0xFF, v[2] & 0xFF, (v[2] >> 8) & 0xFF);
    client_send(c, text);
}

START_TEST(candump_log_of_serve_is_fitted_back)
{
    char log_path[128];
    snprintf(log_path, sizeof log_path, "%s/bus.log", tmp);
    server s;
    const char *extra[] = {"--clock", "lockstep", "--timeout", "0", "--log", log_path, "--set", "encoder.cpr=0", NULL};
    server_start(&s, extra);
    client c;
    client_handshake(&c, s.port);
    sleep_ms(60);
    send_velocity(&c, 2, 0, 0);
    for (int k = 1; k <= 300; k++) { /* 3 s: a Sync is a telemetry period, 10 ms */
        if (k == 150)
            send_velocity(&c, 0, 1, 1.5);
        client_send(&c, "< send 80 0 >");
        char want[64];
        snprintf(want, sizeof want, "< frame 1A1 %d.%02d0000 ", k / 100, k % 100);
        ck_assert_msg(client_expect(&c, want, 10.0), "no Status after Sync %d", k);
    }
    client_close(&c);
    server_stop(&s, SIGTERM);
    ck_assert_int_eq(s.status, 0);

    /* from other values than the served scenario's, with its --timeout as can.timeout */
    char args[2048];
    snprintf(args, sizeof args,
             "fit scenarios/paper_fig5.ini --data '%s' --set encoder.cpr=0 --set can.timeout=0 --set friction.mu_max=0.3 "
             "--set wheel.1.normal=55 --free friction.mu_max,wheel.1.normal -o '%s/c' --no-plots",
             log_path, tmp);
    int rc = omnisim("candump", args);
    char *err = output_of("candump", "err");
    ck_assert_msg(rc == 0, MSG_TEXT, err);
    free(err);
    char *table = read_file_in(tmp, "c/paper_fig5-fit.csv");
    ck_assert_ptr_nonnull(table);
    const double served[2] = {0.25, 60.43};
    const char *line = strchr(table, '\n') + 1;
    for (int k = 0; k < 2; k++) {
        double start, value, se, lo, hi;
        const char *comma = strchr(line, ',');
        ck_assert_ptr_nonnull(comma);
        ck_assert_int_eq(sscanf(comma + 1, "%lf,%lf,%lf,%lf,%lf", &start, &value, &se, &lo, &hi), 5);
        ck_assert_msg(lo <= served[k] && served[k] <= hi && fabs(value - served[k]) < 1e-3 * served[k],
                      "parameter %d: %g [%g, %g], served %g", k, value, lo, hi, served[k]);
        line = strchr(line, '\n') + 1;
    }
    free(table);
    char *out = output_of("candump", "out");
    /* the telemetry's columns, compared unrounded: the simulation is the served one */
    ck_assert_msg(strstr(out, "5400 samples in 18 columns") != NULL, MSG_TEXT, out);
    free(out);
}
END_TEST

/* ---- bad input ------------------------------------------------------------------------- */

START_TEST(bad_logs_are_errors_naming_file_and_line)
{
    static const struct {
        const char *text, *message;
    } cases[] = {
        {"time,x\n0,0\n0.1,0.01\n", "log.csv:1: no column 't'"},
        {"t,x\n0,0\n0.1,0.01\n0.1,0.02\n", "log.csv:4: time does not increase (0.1 after 0.1)"},
        {"t,x\n0,0\n0.2,0.01\n0.1,0.02\n", "log.csv:4: time goes backwards"},
        {"t,x,speed\n0,0,1\n0.1,0.01,1\n", "log.csv:1: unknown column 'speed'"},
        {"t,x,y\n0,0,0\n0.1,nan,0\n0.2,0.02,0\n", "log.csv:3: column 'x': 'nan' is not a finite number"},
        {"t,x\n0,0\n,0.01\n", "log.csv:3: column 't': '' is not a finite number"},
        {"t,x,y\n0,0,\n0.1,,0\n", "log.csv: 2 samples, not more than the 2 free parameters"},
        {"t,w4\n0,0\n0.1,0.01\n", "log.csv:1: column 'w4': the scenario's robot has 3 wheels"},
        {"t,x\n-0.1,0\n0.1,0.01\n", "log.csv:2: t = -0.1: the simulation starts at 0"},
        {"(0.000000) can0 121#D00700000000\n(0.010000) can0 141#7DF4\nx\n", "log.log:2: WheelSpeed with 2 bytes"},
        {"(0.000000) can0 121#D00700000000\n(0.010000) can0 14#7DF4\n", "log.log:2: expected an identifier"},
        {"(0.000000) can0 121#D00700000000\n", "log.log:1: no telemetry of node 1"},
        {"(-1.000000) can0 121#D00700000000\n", "log.log:1: expected (SECONDS.MICROSECONDS)"},
        {"t,x\n0,0\n0.1,0.01\n2000000,0.02\n", "log.csv:4: t = 2000000 s: more than 1e+08 steps"},
    };
    char path[256], args[1024];
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        const int candump = cases[k].text[0] == '(';
        snprintf(path, sizeof path, "%s/log.%s", tmp, candump ? "log" : "csv");
        FILE *f = fopen(path, "w");
        ck_assert_ptr_nonnull(f);
        fputs(cases[k].text, f);
        fclose(f);
        snprintf(args, sizeof args,
                 "fit scenarios/carpet_drive.ini --data '%s' --free friction.mu_max,friction.k -o '%s/o' --no-plots", path,
                 tmp);
        ck_assert_int_eq(omnisim("bad", args), 2);
        char *err = output_of("bad", "err");
        ck_assert_msg(strstr(err, cases[k].message) != NULL, "case %zu: expected '%s', got " MSG_TEXT, k,
                      cases[k].message, err);
        free(err);
    }
    char out_dir[128];
    snprintf(out_dir, sizeof out_dir, "%s/o", tmp);
    ck_assert_int_eq(count_files(out_dir), 0); /* nothing written: no folder, or an empty one */
}
END_TEST

START_TEST(bad_keys_and_options_are_usage_errors_naming_them)
{
    static const struct {
        const char *options, *message;
    } cases[] = {
        {"--free friction.mu", "--free friction.mu: not a numeric parameter of the model"},
        {"--free sim.duration", "--free sim.duration: not a numeric parameter of the model"},
        {"--free robot.wheels", "--free robot.wheels: a whole number, not fitted"},
        {"--free load.mode", "--free load.mode: not a number"},
        {"--free wheel.normal", "--free wheel.normal: not a numeric parameter"},
        {"--free wheel.4.normal", "--free wheel.4.normal: the robot has 3 wheels"},
        {"--free friction.mu_max=0.5:0.2", "LO and HI must be numbers with LO < HI"},
        {"--free friction.mu_max=0:20", "the bounds must lie within the key's range, 0 to 10"},
        {"--free friction.mu_max,friction.mu_max", "--free friction.mu_max: given twice"},
        {"--free friction.mu_max --weight speed=1", "--weight speed=1: the log"},
        {"--free friction.mu_max --weight x=0", "--weight x=0: expected COLUMN=SIGMA with SIGMA > 0"},
        {"--free friction.mu_max --starts -1", "--starts -1: expected a whole number"},
        {"--free friction.mu_max -j 0", "-j 0: expected a whole number from 1"},
        {"--free sim.dt", "--free sim.dt: the step and the controller's period set the grid"},
        {"--free friction.mu_max --weight x=1 --weight x=2", "--weight x=2: column 'x' has a --weight already"},
        {"", "fit needs the parameters to fit"},
    };
    char path[256], args[1024];
    snprintf(path, sizeof path, "%s/log.csv", tmp);
    FILE *f = fopen(path, "w");
    ck_assert_ptr_nonnull(f);
    fputs("t,x,vx\n0,0,0\n0.1,0.01,0.2\n0.2,0.04,0.4\n", f);
    fclose(f);
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        snprintf(args, sizeof args, "fit scenarios/carpet_drive.ini --data '%s' %s -o '%s/o' --no-plots", path,
                 cases[k].options, tmp);
        ck_assert_int_eq(omnisim("key", args), 2);
        char *err = output_of("key", "err");
        ck_assert_msg(strstr(err, cases[k].message) != NULL, "case %zu: expected '%s', got " MSG_TEXT, k,
                      cases[k].message, err);
        free(err);
    }
}
END_TEST

/* The fitted scenario is the file as written, its layout kept: a byte-order mark, a section in two
 * parts, comments after a value; and `omnisim run` takes it. */
START_TEST(fitted_scenario_keeps_the_files_layout)
{
    char path[256], args[2048];
    snprintf(path, sizeof path, "%s/odd.ini", tmp);
    FILE *f = fopen(path, "w");
    ck_assert_ptr_nonnull(f);
    fputs("\xef\xbb\xbf; odd but valid\n[sim]\nduration = 1\n[friction]\nmodel = atan\n[robot]\nmass = 17 # kg\n"
          "[friction]\nmu_max = 0.25 ; the carpet\n[command]\n0 = 1 0 0\n",
          f);
    fclose(f);
    snprintf(args, sizeof args, "run '%s' -o '%s/truth' --no-plots --set friction.mu_max=0.3 --set friction.k=150", path,
             tmp);
    ck_assert_int_eq(omnisim("truth", args), 0);
    snprintf(args, sizeof args,
             "fit '%s' --data '%s/truth/odd.csv' --ignore w1_set --ignore w2_set --ignore w3_set --free "
             "friction.mu_max,friction.k,robot.mass=10:30 --set 'robot.mass = 18' -o '%s/o' --no-plots",
             path, tmp, tmp);
    int rc = omnisim("odd", args);
    char *err = output_of("odd", "err");
    ck_assert_msg(rc == 0, MSG_TEXT, err);
    free(err);
    char *ini = read_file_in(tmp, "o/odd-fit.ini");
    ck_assert_ptr_nonnull(ini);
    ck_assert_msg(strncmp(ini, "; odd.ini fitted by omnisim fit", 31) == 0, MSG_TEXT, ini);
    ck_assert_msg(strstr(ini, "\nmass = ") != NULL && strstr(ini, " # kg\n") != NULL, MSG_TEXT, ini);
    const char *mu = strstr(ini, "\nmu_max = ");
    ck_assert_msg(mu != NULL && strstr(mu + 1, "\nmu_max = ") == NULL && strstr(mu, " ; the carpet\n") != NULL,
                  MSG_TEXT, ini);
    const char *k = strstr(ini, "\nk = ");
    ck_assert_msg(k != NULL && k > mu, "k goes to the last [friction]: " MSG_TEXT, ini);
    free(ini);
    snprintf(args, sizeof args, "run '%s/o/odd-fit.ini' -o '%s/rerun' --no-plots", tmp, tmp);
    ck_assert_int_eq(omnisim("rerun", args), 0);
}
END_TEST

Suite *suite_fit(void)
{
    Suite *s = suite_create("fit");
    TCase *tc = tcase_create("fit");
    tcase_add_checked_fixture(tc, setup, teardown);
    tcase_set_timeout(tc, 600);
    tcase_add_test(tc, truth_recovered_within_its_intervals);
    tcase_add_test(tc, fitted_scenario_reruns_with_the_reported_residual);
    tcase_add_test(tc, commands_in_the_log_replace_the_scenarios);
    tcase_add_test(tc, unidentifiable_parameters_are_flagged);
    tcase_add_test(tc, a_parameter_at_its_bound_is_flagged);
    tcase_add_test(tc, candump_log_of_serve_is_fitted_back);
    tcase_add_test(tc, bad_logs_are_errors_naming_file_and_line);
    tcase_add_test(tc, bad_keys_and_options_are_usage_errors_naming_them);
    tcase_add_test(tc, fitted_scenario_keeps_the_files_layout);
    suite_add_tcase(s, tc);
    /* 20 fits: a statistical check of the model and the errors, not of memory; the sanitizer
     * builds leave it out (the Makefile's test comment) */
    TCase *stats = tcase_create("fit coverage");
    tcase_add_checked_fixture(stats, setup, teardown);
    tcase_set_timeout(stats, 900);
    tcase_set_tags(stats, "fit_coverage");
    tcase_add_test(stats, intervals_hold_the_truth_over_20_noise_draws);
    suite_add_tcase(s, stats);
    return s;
}

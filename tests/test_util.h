/* SPDX-License-Identifier: MIT */
/* Shared helpers of the test suites. */
#ifndef OMNISIM_TEST_UTIL_H
#define OMNISIM_TEST_UTIL_H

#include <check.h>
#include <math.h>

#include <omnisim/omnisim.h>

#define TEST_PI 3.14159265358979323846

/* Per-build tolerance: TOL(double_tol, float_tol) is the first in the double
 * build and the second in the float and fixed-point builds. A float carries
 * 24 bits (relative rounding 6e-8), so a check exact to 1e-12 in double is
 * stated as about 1e-7 relative to the size of the value in float; checks of
 * whole runs get the float-vs-double differences measured in docs/numeric.md. */
#if defined(OMNI_NUM_FLOAT) || defined(OMNI_NUM_FIXED)
#define TOL(double_tol, float_tol) (float_tol)
#else
#define TOL(double_tol, float_tol) (double_tol)
#endif

/* Where the fixed-point build (Q31.32, -DOMNI_NUM_FIXED: an absolute
 * resolution of 2.3e-10 rather than a relative one) needs its own value;
 * elsewhere TOL gives it the float build's. */
#if defined(OMNI_NUM_FIXED)
#define TOL3(double_tol, float_tol, fixed_tol) (fixed_tol)
#else
#define TOL3(double_tol, float_tol, fixed_tol) TOL(double_tol, float_tol)
#endif

/* "%s" for a whole file or log in a failure message, cut to 3000 bytes: Check
 * refuses a message longer than its limit (4 KiB in Debian's build) and then
 * reports only an "early exit", without the message. */
#define MSG_TEXT "%.3000s"

/* The paper's robot (docs/model.md, validation case 4) on the default layout. */
void paper_params(omni_params *p);

/* A model from params, failing the test if the parameters are rejected. */
void make_model(omni_model *m, const omni_params *p);

/* make_model, then the robot at rest at t = 0 with zero inputs. */
void start_at_rest(omni_model *m, const omni_params *p, omni_state *s, omni_inputs *in);

/* A fresh folder from a mkdtemp template (e.g. "/tmp/omnisim-x-XXXXXX", which it
 * overwrites), and its removal with everything in it. */
void make_temp_dir(char *template_path);
void remove_temp_dir(const char *path);

/* The entries of a folder, hidden ones included (0 if it cannot be read). */
int count_files(const char *path);

/* Whether folder dir holds a hidden temporary output (".NAME.tmp-PID-K", util/files.h). */
int has_temp_file(const char *dir);

/* A file's bytes, NUL-terminated, in malloc'ed memory (NULL if it cannot be
 * opened); its length in *size if size is not NULL. */
char *read_whole_file(const char *path, size_t *size);

/* A file NAME in folder DIR, read as read_whole_file does. */
char *read_file_in(const char *dir, const char *name);

/* A stand-in for a program (a fake gnuplot): an executable shell script
 * DIR/bin/NAME running body after "#!/bin/sh"; DIR/bin (made if missing) in
 * bin, to put first on PATH. */
void install_fake_program(const char *dir, const char *name, const char *body, char *bin, size_t bin_size);

/* Runs a shell command, failing the test if it could not run or was killed;
 * returns its exit status. */
int run_shell(const char *cmd);

/* A script's exit status as the checks below take it: its exit code, -1 if
 * it could not run, 128 if a signal killed it. */
int run_status(const char *cmd);

/* tests/python/SCRIPT ARGS (ARGS shell-quoted by the caller) with the test
 * venv's Python (tests/python/venv.sh, which exits 77 without the venv),
 * stopped after timeout_s; returns run_status's code. */
int run_venv_python(const char *script, const char *args, int timeout_s);

/* The verdict on a script's code: 77 skips the test (the reason is in the
 * script's output), anything but 0 fails it; what names the script's check. */
void expect_script_passed(int code, const char *what);

/* xorshift64: the next of a reproducible sequence of random bits, from the
 * caller's nonzero state. */
uint64_t xorshift64(uint64_t *state);

/* Runs for duration s at a constant set-point (local frame) from rest. */
typedef struct {
    omni_state s;
    omni_outputs out;     /* at the end */
    double peak_accel_x;  /* m/s^2, largest inertial acceleration along x seen */
    double t_reach;       /* s, first time vx >= reach (or -1) */
} run_result;
int run_constant(const omni_model *m, double vx, double vy, double omega, double duration, double reach,
                 run_result *r);

/* The source tree and the built CLI (from the environment the Makefile sets). */
const char *source_root(void);
const char *cli_path(void);

/* Skips the rest of a test with a printed reason. The runner lists every skip
 * at the end; with CI=true in the environment a skip fails the test instead
 * (CI has every dependency installed, so a skip there is a defect). */
void skip_test(const char *reason);

#define ck_assert_near(x, y, tol)                                                                  \
    do {                                                                                           \
        double x_ = (x), y_ = (y), t_ = (tol);                             \
        ck_assert_msg(fabs(x_ - y_) <= t_, "%s = %.12g, expected %s = %.12g within %.3g (off by %.3g)", \
                      #x, x_, #y, y_, t_, fabs(x_ - y_));                                          \
    } while (0)

#endif

/* SPDX-License-Identifier: MIT */
/* One Check suite per module; tests/main.c runs them all.
 *
 * Tags (tcase_set_tags): "vm" marks the test case that boots the qemu VM
 * (serve/socketcan, minutes under TCG); "fmu" the FMU's binary in a C host
 * (the double builds only) and "fmpy" the FMU in FMPy (the plain double build
 * only); "fit_coverage" the 20 fits of the intervals' statistics (not the sanitizer builds); "http"
 * the live view's server against real clients (the double builds only).
 * CK_EXCLUDE_TAGS leaves them out of a run: not run and not counted, so
 * not a skip either; the Makefile's test comment says which runs do that and
 * why. */
#ifndef OMNISIM_TEST_SUITES_H
#define OMNISIM_TEST_SUITES_H

#include <check.h>

/* Each line: X(name) for a function Suite *suite_name(void) in tests/test_name.c. */
#define OMNISIM_TEST_SUITES(X) \
    X(params)                  \
    X(kinematics)              \
    X(friction)                \
    X(model)                   \
    X(control)                 \
    X(harness)                 \
    X(fixed)                   \
    X(q32)                     \
    X(qformat)                 \
    X(integrate)               \
    X(batch)                   \
    X(team)                    \
    X(validation)              \
    X(metrics)                 \
    X(scenario)                \
    X(team_scenario)           \
    X(plot)                    \
    X(cli)                     \
    X(sweep)                   \
    X(numfmt)                  \
    X(can)                     \
    X(canopen)                 \
    X(serve)                   \
    X(serve_csv)               \
    X(serve_bus)               \
    X(cia402_serve)            \
    X(cia402_python)           \
    X(fmu)                     \
    X(fit)                     \
    X(view)

#define OMNISIM_DECLARE_SUITE(name) Suite *suite_##name(void);
OMNISIM_TEST_SUITES(OMNISIM_DECLARE_SUITE)

#endif

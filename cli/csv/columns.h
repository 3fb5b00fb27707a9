/* SPDX-License-Identifier: MIT */
/* The columns of a run's CSV (README.md, "The CSV"), listed once. The writer's
 * header and rows and the reader's layout are all generated from these tables,
 * so a column is added, renamed or moved here and nowhere else.
 *
 *   t,x,y,heading,vx,vy,omega, then for each wheel i = 1..n:
 *   w{i},w{i}_set,slip{i},force{i},normal{i},current{i},voltage{i}
 *
 * Each table is an X-macro: it applies X to one row per column. */
#ifndef OMNISIM_CLI_CSV_COLUMNS_H
#define OMNISIM_CLI_CSV_COLUMNS_H

/* The first column, the nominal time (step count times the scenario's dt);
 * not a field of omni_outputs. */
#define CSV_TIME_NAME "t"
#define CSV_TIME_UNIT "s"

/* The body's columns after t: X(NAME, FIELD, INDEX, UNIT), the value being
 * omni_outputs.FIELD[INDEX]; NAME is both the header and the csv_layout member. */
#define CSV_BODY_COLUMNS(X)          \
    X(x, pose, 0, "m")               \
    X(y, pose, 1, "m")               \
    X(heading, pose, 2, "rad")       \
    X(vx, vel, 0, "m/s")             \
    X(vy, vel, 1, "m/s")             \
    X(omega, vel, 2, "rad/s")

/* Each wheel's columns, wheel after wheel: X(NAME, HEADER, FIELD, UNIT), the
 * header being printf(HEADER, i) for wheel i = 1..n and the value
 * omni_outputs.FIELD[i - 1]; NAME is the csv_layout member (an array). */
#define CSV_WHEEL_COLUMNS(X)                  \
    X(w, "w%d", wheel, "rad/s")               \
    X(w_set, "w%d_set", wheel_set, "rad/s")   \
    X(slip, "slip%d", slip, "m/s")            \
    X(force, "force%d", force, "N")           \
    X(normal, "normal%d", normal, "N")        \
    X(current, "current%d", current, "A")     \
    X(voltage, "voltage%d", voltage, "V")

/* Counts: t and the body's columns; the columns of one wheel. */
#define CSV_COUNT_ONE_(...) +1
#define CSV_BODY_COUNT (1 CSV_BODY_COLUMNS(CSV_COUNT_ONE_))
#define CSV_WHEEL_COUNT (0 CSV_WHEEL_COLUMNS(CSV_COUNT_ONE_))

#endif

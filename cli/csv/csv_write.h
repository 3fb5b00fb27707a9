/* SPDX-License-Identifier: MIT */
/* The run's CSV (csv/columns.h, README.md, "The CSV"), written under a
 * temporary name beside NAME.csv and renamed into place only when complete
 * (util/files.h, atomic_file). */
#ifndef OMNISIM_CLI_CSV_WRITE_H
#define OMNISIM_CLI_CSV_WRITE_H

#include <stddef.h>

#include <omnisim/omnisim.h>
#include <omnisim/team.h>

#include "util/files.h"

typedef struct {
    atomic_file out;
    char final_path[CLI_PATH_MAX]; /* dir/NAME.csv, for the caller's messages */
    int wheels;
    char buffer[1 << 16]; /* stdio buffer: rows are many and small */
} csv_writer;

/* Opens dir/NAME.csv for writing under a temporary name and writes the header. */
int csv_open(csv_writer *w, const char *dir, const char *name, int wheels, char *err, size_t err_size);

/* The same for the file path (`serve --csv FILE`). */
int csv_open_path(csv_writer *w, const char *path, int wheels, char *err, size_t err_size);

/* One row: the state at t and the signals just after the controller tick at t;
 * t is the nominal time, the step count times the scenario's dt. Returns 0, or
 * -1 once a write to the file has failed (the stream's error flag: rows are
 * buffered, so a failure shows when a bufferful is written); csv_commit then
 * fails too. */
int csv_row(csv_writer *w, double t, const omni_outputs *out);

/* The ball's CSV of a team run, dir/NAME.csv: t,x,y,vx,vy,spin,state
 * (docs/team.md), written and committed as the robots' are. */
int csv_ball_open(csv_writer *w, const char *dir, const char *name, char *err, size_t err_size);

/* The state column's name of an enum omni_ball_phase: resting, sliding, rolling, held. */
const char *csv_ball_state(int phase);

/* One row of the ball's CSV: the ball at t. Returns as csv_row. */
int csv_ball_row(csv_writer *w, double t, const omni_ball_state *ball);

/* Flushes, closes and renames into place; on error removes the temporary file. */
int csv_commit(csv_writer *w, char *err, size_t err_size);

/* Closes and removes the temporary file (a failed run leaves nothing behind). */
void csv_discard(csv_writer *w);

/* csv_commit of w[0..count-1], all or none: if one fails, the ones already in
 * place are removed and the rest discarded. Returns 0, or -1 with err. */
int csv_commit_all(csv_writer *w, int count, char *err, size_t err_size);

#endif

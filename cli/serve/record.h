/* SPDX-License-Identifier: MIT */
/* `omnisim serve --csv FILE`: the simulated truth as `omnisim run` writes it,
 * by run's own writer (csv/csv_write.h): the same columns and number format, a
 * row every output.interval from t = 0 and one at the end. The file is written
 * under a temporary name and renamed into place only at a normal end (util/files.h);
 * whatever else ends the session leaves no file, as a failed run leaves none.
 * A team's `--csv DIR`: the files `omnisim run -o DIR` writes, DIR/NAME-robotK.csv
 * for each robot and DIR/NAME-ball.csv, all put in place or none. */
#ifndef OMNISIM_CLI_SERVE_RECORD_H
#define OMNISIM_CLI_SERVE_RECORD_H

#include <stddef.h>
#include <stdint.h>

#include <omnisim/omnisim.h>
#include <omnisim/team.h>

#include "csv/csv_write.h"
#include "serve/plant.h"

typedef struct {
    int open;       /* --csv was given and its temporary file is being written */
    int failed;     /* a write failed: the message was printed, the temporary file removed */
    uint64_t every; /* model steps between two rows (scenario_output_every) */
    uint64_t rows;  /* rows written (to each file) */
    int files;      /* open: 1 alone; a team's robots, then the ball's */
    int robots;     /* a team's; 0 alone */
    csv_writer csv[OMNI_TEAM_MAX_ROBOTS + 1];
} serve_record;

/* Opens path's temporary file and writes the header. Returns 0, or -1 with
 * "PATH: cannot create: REASON" in err. */
int serve_record_open(serve_record *r, const char *path, const serve_plant *p, char *err,
                      size_t err_size);

/* A team's files in dir (made if missing) for robots plants, with the ball's
 * when ball. Returns 0, or -1 with the reason in err (none left open). */
int serve_record_open_team(serve_record *r, const char *dir, const char *name, const serve_plant *plants,
                           int robots, int ball, char *err, size_t err_size);

/* Whether the state at model step `step` gets a row (a multiple of every). */
static inline int serve_record_due(const serve_record *r, uint64_t step)
{
    return r->open && !r->failed && step % r->every == 0;
}

/* The row at time t. The first failed write prints its message at once and
 * removes the temporary file (the session carries on; the exit status is 1). */
void serve_record_row(serve_record *r, double t, const omni_outputs *out);

/* A team's rows at time t: each robot's signals and the ball. */
void serve_record_team_row(serve_record *r, double t, const omni_team_outputs *out);

/* Renames the file into place. Returns 0 (also when --csv was not given), or
 * -1 after printing why (a write failed, now or before). */
int serve_record_commit(serve_record *r);

/* Removes the temporary file; safe to call again, and after a commit. */
void serve_record_discard(serve_record *r);

#endif

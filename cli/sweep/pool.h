/* SPDX-License-Identifier: MIT */
/* The worker pool of a sweep: -j worker processes (fork), each fed run numbers on a pipe
 * ("RUN\n", two in flight per worker) and answering with the run's row on another
 * ("RUN\tROW\n"). The parent polls the workers, stores each row and appends it to the
 * journal; a worker that dies is reaped, the run it died in becomes a row with that error
 * (not journaled, so a rerun tries it again) and a new worker takes its place. */
#ifndef OMNISIM_CLI_SWEEP_POOL_H
#define OMNISIM_CLI_SWEEP_POOL_H

#include "sweep/study.h"

typedef struct {
    long todo;      /* runs of this shard without a row at the start */
    long done;      /* of those, runs that have a row at the end */
    int jobs;       /* worker processes (at most todo) */
    double elapsed; /* s, from the start of the pool to the last worker reaped */
    int journal_failed; /* a write to the journal failed (after the message); not written since */
} pool_summary;

/* Runs every run of this shard that has no row in rows[] (st->runs entries) on st->jobs
 * workers, storing the rows (malloc'ed) in rows[] and appending them to the journal open on
 * journal_fd (journal_path, for the message when a write fails: the runs go on unjournaled). Returns 0, or EXIT_SIM_FAILED after the message when a worker could not be
 * started or memory ran out; runs may be left without a row (sum->done < sum->todo) either way. */
int pool_run(const study *st, char **rows, int journal_fd, const char *journal_path, pool_summary *sum);

#endif

/* SPDX-License-Identifier: MIT */
/* The journal of a sweep (DIR/NAME-sweep.journal, or -K-of-N.journal for a shard): one line
 * per finished run, "RUN<TAB>HASH<TAB>ROW", appended as the rows come in. HASH covers the
 * program, the scenario's bytes, the --set options, the header and the point's values, so
 * that a rerun of the same command takes the rows of unchanged points from it (resume) and
 * runs the rest. */
#ifndef OMNISIM_CLI_SWEEP_JOURNAL_H
#define OMNISIM_CLI_SWEEP_JOURNAL_H

#include "sweep/study.h"

/* st->base_hash, from the program, st->header, the scenario file's bytes and the --set
 * options. Returns 0, or -1 with errno set when the scenario cannot be read. */
int journal_base_hash(study *st);

/* Reads the journal: rows of this shard's runs whose point is unchanged go into rows[] (of
 * st->runs entries), *loaded counts them. A missing journal is an empty one. A corrupt line
 * (not RUN<TAB>HASH<TAB>ROW, or a row that columns_check_row refuses) is a notice with
 * FILE:LINE and is ignored: its run runs again. Returns 0, or -1 when out of memory. */
int journal_read(const study *st, const char *path, char **rows, long *loaded);

/* Rewrites the journal with the rows kept (via a temporary file) and returns it open for
 * appending, or -1 with errno set. */
int journal_rewrite(const study *st, const char *path, char *const *rows);

/* Appends the line of run's row (one write, so that a crash leaves at most a line cut short,
 * which journal_read skips). Returns 0, or -1 with errno set. */
int journal_append(const study *st, int fd, long run, const char *row);

#endif

/* SPDX-License-Identifier: MIT */
/* `omnisim sweep` (parameter studies over grids and samples, with metrics, in parallel and in
 * shards) and `omnisim merge` (joins the shards); docs/sweep.md. */
#ifndef OMNISIM_CLI_SWEEP_SWEEP_H
#define OMNISIM_CLI_SWEEP_SWEEP_H

/* `omnisim sweep SCENARIO.ini --vary KEY=... ...` (argv[0] is "sweep"). Returns the exit
 * status (util/status.h): 0 done (runs that diverged are rows with their error), 1 an output
 * (the folder, the journal, the CSV, the plot) could not be written, a worker could not be
 * started or memory ran out, 2 bad usage or input (before any run). */
int cmd_sweep(int argc, char **argv);

/* `omnisim merge DIR... [-o DIR]` (argv[0] is "merge"): joins NAME-sweep-K-of-N.csv of every
 * shard into NAME-sweep.csv. Returns 0, 1 (the output folder or a file could not
 * be written, or memory ran out) or 2 (bad usage, missing or inconsistent shards). */
int cmd_merge(int argc, char **argv);

#endif

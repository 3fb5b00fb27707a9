/* SPDX-License-Identifier: MIT */
/* The subcommands of the omnisim CLI; each returns the process exit status
 * (0 success, 1 the simulation failed, 2 bad usage or input). */
#ifndef OMNISIM_CLI_COMMANDS_H
#define OMNISIM_CLI_COMMANDS_H

#include "scenario/scenario.h"
#include "util/status.h"

int cmd_run(int argc, char **argv);
int cmd_check(int argc, char **argv);

/* omnisim run of a loaded team scenario into dir (run_team.c); no_plots: --no-plots. */
int run_team(const team_scenario *ts, const char *dir, int no_plots);

#endif

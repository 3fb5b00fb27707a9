/* SPDX-License-Identifier: MIT */
/* The subcommands of the omnisim CLI; each returns the process exit status
 * (0 success, 1 the simulation failed, 2 bad usage or input). */
#ifndef OMNISIM_CLI_COMMANDS_H
#define OMNISIM_CLI_COMMANDS_H

#include "util/status.h"

int cmd_run(int argc, char **argv);
int cmd_check(int argc, char **argv);

#endif

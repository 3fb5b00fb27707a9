/* SPDX-License-Identifier: MIT */
/* The exit status of every subcommand: one policy for the whole CLI. */
#ifndef OMNISIM_CLI_UTIL_STATUS_H
#define OMNISIM_CLI_UTIL_STATUS_H

#define EXIT_DONE 0
/* The simulation failed (it diverged), or an output could not be written
 * (a folder that cannot be created, a full disk, a renderer that failed). */
#define EXIT_SIM_FAILED 1
/* Bad usage or bad input: an unknown option, a scenario or CSV with an error. */
#define EXIT_BAD_INPUT 2

#endif

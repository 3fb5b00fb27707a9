/* SPDX-License-Identifier: MIT */
/* Child processes (gnuplot): found on PATH, run in a folder, their messages kept. */
#ifndef OMNISIM_CLI_UTIL_CHILD_H
#define OMNISIM_CLI_UTIL_CHILD_H

#include <stddef.h>

/* The first executable called name in PATH (or, without PATH, where execvp
 * would look), as an absolute path, since the child may change folder.
 * Returns 0, or -1 when there is none. */
int child_find_program(const char *name, char *found, size_t found_size);

/* Runs program (an absolute path) with argv in folder dir (NULL: this one),
 * standard input and output on /dev/null; the end of what it writes to
 * standard error is kept in messages (NUL-terminated). Returns its exit status
 * (0..255), or -1 when it could not be started or died from a signal. */
int child_run(const char *program, char *const argv[], const char *dir, char *messages,
              size_t messages_size);

/* The last non-empty line of text, for a one-line message. */
void last_line(const char *text, char *line, size_t line_size);

#endif

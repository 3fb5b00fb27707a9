/* SPDX-License-Identifier: MIT */
/* Child processes (gnuplot): found on PATH, run in a folder, their messages kept. */
#ifndef OMNISIM_CLI_UTIL_CHILD_H
#define OMNISIM_CLI_UTIL_CHILD_H

#include <stddef.h>
#include <sys/types.h>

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

/* A child that runs on while the caller works: its standard input a socket the caller writes
 * commands to (a child that is gone is then an error of the write, not a SIGPIPE), its standard
 * output on /dev/null, the end of its standard error kept as child_run keeps it. */
typedef struct {
    pid_t pid;
    int input;  /* -1 once closed */
    int errors; /* its standard error, read by child_finish */
} child_process;

/* Starts program (an absolute path) with argv in folder dir (NULL: this one). Returns 0, or -1
 * when it could not be started. */
int child_start(child_process *child, const char *program, char *const argv[], const char *dir);

/* Writes text to its standard input. Returns 0, or -1 when it does not read it (it is gone). */
int child_send(child_process *child, const char *text);

/* Closes its standard input (it reads the end of file), keeps the end of what it writes to
 * standard error in messages and waits for it. Returns its exit status (0..255), or -1 when it
 * died from a signal. */
int child_finish(child_process *child, char *messages, size_t messages_size);

/* The last non-empty line of text, for a one-line message. */
void last_line(const char *text, char *line, size_t line_size);

#endif

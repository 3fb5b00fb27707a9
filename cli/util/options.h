/* SPDX-License-Identifier: MIT */
/* Command-line options, one style for every subcommand: "--name VALUE" or
 * "--name=VALUE", short aliases ("-o DIR"), "--" ends the options, and
 * "-h"/"--help" asks for the subcommand's usage. */
#ifndef OMNISIM_CLI_UTIL_OPTIONS_H
#define OMNISIM_CLI_UTIL_OPTIONS_H

typedef struct {
    const char *name;  /* "--set"; NULL ends a table */
    const char *alias; /* "-o", or NULL */
    int id;            /* > 0, returned by option_next */
    int takes_value;
} cli_option;

typedef struct {
    int argc;
    char **argv;
    int next;              /* index of the next argument */
    int options_done;      /* after "--" */
    const char *command;   /* "run", for messages */
    const char *usage;     /* printed after a usage error and for --help */
} option_reader;

#define OPTION_END 0
#define OPTION_POSITIONAL (-1) /* *value is the argument */
#define OPTION_HELP (-2)       /* the usage is printed on stdout: exit 0 */
#define OPTION_ERROR (-3)      /* the message and the usage are printed on stderr: exit 2 */

/* argv[0] is the subcommand's name. */
void option_reader_init(option_reader *r, int argc, char **argv, const char *command,
                        const char *usage);

/* The next option's id (and its value), a positional argument, the end, a
 * request for help, or an error (unknown option, missing value). */
int option_next(option_reader *r, const cli_option *options, const char **value);

/* The name of the option with this id ("?" if none). */
const char *option_name(const cli_option *options, int id);

/* A short alias with its number attached ("-j4" for "-j 4"): when the next
 * argument is alias followed by a digit, consumes it, points *value at the
 * number and returns 1; otherwise returns 0 and consumes nothing. Call it
 * before option_next. */
int option_attached_number(option_reader *r, const char *alias, const char **value);

/* Prints "omnisim: MESSAGE" and the usage on stderr; returns EXIT_BAD_INPUT. */
int option_usage_error(const option_reader *r, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

#endif

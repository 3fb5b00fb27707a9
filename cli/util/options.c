/* SPDX-License-Identifier: MIT */
/* Command-line options (options.h). */
#include "util/options.h"

#include <ctype.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "util/status.h"

void option_reader_init(option_reader *r, int argc, char **argv, const char *command,
                        const char *usage)
{
    r->argc = argc;
    r->argv = argv;
    r->next = 1;
    r->options_done = 0;
    r->command = command;
    r->usage = usage;
}

int option_usage_error(const option_reader *r, const char *format, ...)
{
    va_list args;
    fputs("omnisim: ", stderr);
    va_start(args, format);
    vfprintf(stderr, format, args);
    va_end(args);
    fputc('\n', stderr);
    if (r->usage != NULL)
        fputs(r->usage, stderr);
    return EXIT_BAD_INPUT;
}

const char *option_name(const cli_option *options, int id)
{
    for (const cli_option *o = options; o->name != NULL; o++)
        if (o->id == id)
            return o->name;
    return "?";
}

/* The option whose name or alias is arg (up to length), or NULL. */
static const cli_option *find(const cli_option *options, const char *arg, size_t length)
{
    for (const cli_option *o = options; o->name != NULL; o++) {
        if (strlen(o->name) == length && strncmp(o->name, arg, length) == 0)
            return o;
        if (o->alias != NULL && strlen(o->alias) == length && strncmp(o->alias, arg, length) == 0)
            return o;
    }
    return NULL;
}

int option_attached_number(option_reader *r, const char *alias, const char **value)
{
    size_t length = strlen(alias);
    if (r->options_done || r->next >= r->argc)
        return 0;
    const char *arg = r->argv[r->next];
    if (strncmp(arg, alias, length) != 0 || !isdigit((unsigned char)arg[length]))
        return 0;
    r->next++;
    *value = arg + length;
    return 1;
}

int option_next(option_reader *r, const cli_option *options, const char **value)
{
    *value = NULL;
    if (r->next >= r->argc)
        return OPTION_END;
    const char *arg = r->argv[r->next++];
    if (r->options_done || arg[0] != '-' || arg[1] == '\0') {
        *value = arg;
        return OPTION_POSITIONAL;
    }
    if (strcmp(arg, "--") == 0) {
        r->options_done = 1;
        return option_next(r, options, value);
    }
    const char *equals = strncmp(arg, "--", 2) == 0 ? strchr(arg, '=') : NULL;
    size_t length = equals != NULL ? (size_t)(equals - arg) : strlen(arg);
    const cli_option *o = find(options, arg, length);
    if (o == NULL && (strcmp(arg, "-h") == 0 || strcmp(arg, "--help") == 0)) {
        if (r->usage != NULL)
            fputs(r->usage, stdout);
        return OPTION_HELP;
    }
    if (o == NULL) {
        option_usage_error(r, "%s: unknown option '%s'", r->command, arg);
        return OPTION_ERROR;
    }
    if (!o->takes_value) {
        if (equals != NULL) {
            option_usage_error(r, "%s: %.*s takes no value", r->command, (int)length, arg);
            return OPTION_ERROR;
        }
        return o->id;
    }
    if (equals != NULL) {
        *value = equals + 1;
        return o->id;
    }
    if (r->next >= r->argc) {
        option_usage_error(r, "%s: %s needs a value", r->command, arg);
        return OPTION_ERROR;
    }
    *value = r->argv[r->next++];
    return o->id;
}

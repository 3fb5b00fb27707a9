/* SPDX-License-Identifier: MIT */
/* Error messages: formatted into a caller's buffer by the modules, printed
 * with the program's prefix by the subcommands. */
#ifndef OMNISIM_CLI_UTIL_MESSAGE_H
#define OMNISIM_CLI_UTIL_MESSAGE_H

#include <stddef.h>

#if defined(__GNUC__)
#define CLI_PRINTF(fmt, args) __attribute__((format(printf, fmt, args)))
#else
#define CLI_PRINTF(fmt, args)
#endif

/* snprintf into err, which may be NULL or of size 0 (then nothing is written). */
void set_error(char *err, size_t err_size, const char *format, ...) CLI_PRINTF(3, 4);

/* "omnisim: MESSAGE" on stderr; returns EXIT_BAD_INPUT, for `return usage_error(...)`. */
int usage_error(const char *format, ...) CLI_PRINTF(1, 2);

/* "omnisim: MESSAGE" on stderr; returns status, for `return fail(EXIT_..., ...)`. */
int fail(int status, const char *format, ...) CLI_PRINTF(2, 3);

#endif

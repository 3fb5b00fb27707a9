/* SPDX-License-Identifier: MIT */
/* Error messages (message.h). */
#include "util/message.h"

#include <stdarg.h>
#include <stdio.h>

#include "util/status.h"

void set_error(char *err, size_t err_size, const char *format, ...)
{
    if (err == NULL || err_size == 0)
        return;
    va_list args;
    va_start(args, format);
    vsnprintf(err, err_size, format, args);
    va_end(args);
}

static void vreport(const char *format, va_list args)
{
    fputs("omnisim: ", stderr);
    vfprintf(stderr, format, args);
    fputc('\n', stderr);
}

int usage_error(const char *format, ...)
{
    va_list args;
    va_start(args, format);
    vreport(format, args);
    va_end(args);
    return EXIT_BAD_INPUT;
}

int fail(int status, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    vreport(format, args);
    va_end(args);
    return status;
}

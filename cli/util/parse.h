/* SPDX-License-Identifier: MIT */
/* Numbers from text (options, scenario values, CSV cells), one set of rules:
 * the whole text is the number, surrounding white space allowed; nan, inf
 * and values out of the type's range are refused. */
#ifndef OMNISIM_CLI_UTIL_PARSE_H
#define OMNISIM_CLI_UTIL_PARSE_H

/* A finite double. Returns 0, or -1 (and *out unchanged) when text is not one. */
int parse_real(const char *text, double *out);

/* A decimal integer in [lo, hi]. Returns 0, or -1 (and *out unchanged). */
int parse_long(const char *text, long lo, long hi, long *out);

/* The value of a hex digit, or -1. */
static inline int hex_digit(char c)
{
    if (c >= '0' && c <= '9')
        return c - '0';
    if (c >= 'a' && c <= 'f')
        return c - 'a' + 10;
    if (c >= 'A' && c <= 'F')
        return c - 'A' + 10;
    return -1;
}

#endif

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

#endif

/* SPDX-License-Identifier: MIT */
/* Fast "%.9g": byte-identical to glibc's snprintf(buf, n, "%.9g", x) in the C
 * locale and the default rounding mode, at a small fraction of its cost. */
#ifndef OMNISIM_CLI_NUMFMT_H
#define OMNISIM_CLI_NUMFMT_H

#include <stddef.h>

/* Bytes format_g9 may write, the NUL included. */
#define FORMAT_G9_MAX 32

/* Writes x as snprintf(buf, FORMAT_G9_MAX, "%.9g", x) would (NUL-terminated, at
 * most FORMAT_G9_MAX bytes) and returns the length without the NUL. */
size_t format_g9(char *buf, double x);

/* Writes v[0], ..., v[n-1] with format_g9, separated by ',' and ended by '\n'
 * (no NUL); buf needs n * FORMAT_G9_MAX + 1 bytes. Returns the bytes written. */
size_t format_g9_row(char *buf, const double *v, size_t n);

#endif

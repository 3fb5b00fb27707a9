/* SPDX-License-Identifier: MIT */
/* An 8-bit RGB picture written as a PNG (libpng), under a temporary name renamed into place. */
#ifndef OMNISIM_CLI_PLOT_PNG_WRITE_H
#define OMNISIM_CLI_PLOT_PNG_WRITE_H

#include <stddef.h>

/* Writes rgb (width x height x 3 bytes, top row first) to path. Returns 0, or -1 with
 * "PATH: REASON" in err and nothing left behind. */
int png_write_file(const char *path, const unsigned char *rgb, int width, int height, char *err,
                   size_t err_size);

#endif

/* SPDX-License-Identifier: MIT */
/* A 5x8 pixel font (printable ASCII) for the labels of the field view: OpenGL has no text. */
#ifndef OMNISIM_CLI_PLOT_FONT_H
#define OMNISIM_CLI_PLOT_FONT_H

#define PLOT_FONT_COLUMNS 5
#define PLOT_FONT_ROWS 8     /* 7 down to the baseline, then 1 for descenders */
#define PLOT_FONT_ADVANCE 6  /* columns from one character to the next */

/* The PLOT_FONT_ROWS rows of the glyph of c, top first, bit 4 the left column;
 * characters outside printable ASCII get the glyph of '?'. */
const unsigned char *plot_font_glyph(char c);

#endif

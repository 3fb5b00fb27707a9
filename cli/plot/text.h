/* SPDX-License-Identifier: MIT */
/* The field view's labels: DejaVu Sans rendered by FreeType, anti-aliased (grey-level coverage
 * blended onto the picture). OpenGL has no text, so labels are queued while the scene is drawn
 * and put onto the averaged picture last, at its own resolution. Private to cli/plot/. */
#ifndef OMNISIM_CLI_PLOT_TEXT_H
#define OMNISIM_CLI_PLOT_TEXT_H

#include <stddef.h>

/* The font and the queued labels. */
typedef struct plot_text plot_text;

/* Opens DejaVu Sans: the file OMNISIM_FONT names if set (that one only), else Debian's
 * /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf, else where fontconfig's fc-match finds it.
 * Returns PLOT_OK, PLOT_UNAVAILABLE (no such font: err names the Debian package) or
 * PLOT_ERROR; *text is to be closed after PLOT_OK only. */
int text_open(plot_text **text, char *err, size_t err_size);
void text_close(plot_text *text);

/* Queues label (UTF-8) with its baseline at y, starting at x, size px to the em, in rgb
 * (0xRRGGBB). */
void text_label(plot_text *text, double x, double y, double size, unsigned rgb, const char *label);

/* The advance width of label at size px, as text_label draws it. */
double text_width(plot_text *text, const char *label, double size);

/* Blends the queued labels onto rgb (width x height x 3, top row first). Returns 0, or -1 when
 * more labels were queued than fit. */
int text_render(plot_text *text, unsigned char *rgb, int width, int height);

#endif

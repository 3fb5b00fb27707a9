/* SPDX-License-Identifier: MIT */
/* Drawing primitives for the field view: fills and strokes in picture pixels (origin
 * top-left, y down), on the current OSMesa context. Colours are 0xRRGGBB. */
#ifndef OMNISIM_CLI_PLOT_DRAW_H
#define OMNISIM_CLI_PLOT_DRAW_H

#include <stddef.h>

/* The picture is rendered at this many times its size; averaging each block of
 * DRAW_SUPERSAMPLE x DRAW_SUPERSAMPLE pixels is the anti-aliasing. 3x doubles the time for
 * no visible gain. */
#define DRAW_SUPERSAMPLE 2

/* The colour of what follows; alpha < 1 blends (opaque fills are much faster without). */
void set_colour(unsigned rgb, double alpha);

void fill_rect(double left, double top, double right, double bottom);
void fill_disc(double x, double y, double radius);
void fill_convex(const double *points, size_t count); /* count (x, y) pairs */

/* A ring of this width centred on the circle. */
void stroke_circle(double x, double y, double radius, double width);

/* A straight stroke with square ends, width px wide. */
void stroke_segment(double x0, double y0, double x1, double y1, double width);

/* A stroke through count points (x, y pairs) with round joins and ends; closed joins the
 * last point to the first. */
void stroke_polyline(const double *points, size_t count, double width, int closed);

/* A dashed stroke through count points (x, y pairs): dashes on px long with square ends, gaps off
 * px, running on across the points. */
void stroke_dashed(const double *points, size_t count, double width, double on, double off);

/* Drawing only inside the rectangle (left, top, width, height) of a picture this tall, until
 * draw_unclip. */
void draw_clip(int left, int top, int width, int height, int picture_height);
void draw_unclip(void);

/* Fills the clipped area (or the whole picture) with rgb. */
void draw_clear(unsigned rgb);

#endif

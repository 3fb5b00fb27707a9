/* SPDX-License-Identifier: MIT */
/* Drawing primitives for the field view, in picture pixels (origin top-left, y down), by
 * OpenGL 1.x immediate mode (draw.h). */
#include "plot/draw.h"

#include <math.h>

#include "plot/gl_loader.h"

#define DRAW_PI 3.14159265358979323846

/* Blending only for translucent colours: opaque fills are much faster without it. */
void set_colour(unsigned rgb, double alpha)
{
    if (alpha < 1.0)
        glEnable(GL_BLEND);
    else
        glDisable(GL_BLEND);
    glColor4ub((GLubyte)((rgb >> 16) & 0xffu), (GLubyte)((rgb >> 8) & 0xffu), (GLubyte)(rgb & 0xffu),
               (GLubyte)lround(255.0 * alpha));
}

void fill_rect(double left, double top, double right, double bottom)
{
    glBegin(GL_QUADS);
    glVertex2d(left, top);
    glVertex2d(right, top);
    glVertex2d(right, bottom);
    glVertex2d(left, bottom);
    glEnd();
}

/* Enough sides that a circle of this radius looks round at the render resolution. */
static int circle_sides(double radius)
{
    double sides = ceil(2.0 * DRAW_PI * radius * DRAW_SUPERSAMPLE / 6.0);
    return sides < 16.0 ? 16 : sides > 720.0 ? 720 : (int)sides;
}

void fill_disc(double x, double y, double radius)
{
    int sides = circle_sides(radius);
    glBegin(GL_TRIANGLE_FAN);
    glVertex2d(x, y);
    for (int i = 0; i <= sides; i++) {
        double angle = 2.0 * DRAW_PI * (i % sides) / sides;
        glVertex2d(x + radius * cos(angle), y + radius * sin(angle));
    }
    glEnd();
}

void stroke_circle(double x, double y, double radius, double width)
{
    int sides = circle_sides(radius + width);
    double inner = fmax(radius - 0.5 * width, 0.0), outer = radius + 0.5 * width;
    glBegin(GL_QUAD_STRIP);
    for (int i = 0; i <= sides; i++) {
        double angle = 2.0 * DRAW_PI * (i % sides) / sides;
        double c = cos(angle), s = sin(angle);
        glVertex2d(x + inner * c, y + inner * s);
        glVertex2d(x + outer * c, y + outer * s);
    }
    glEnd();
}

/* A straight stroke with square ends, width px wide. */
void stroke_segment(double x0, double y0, double x1, double y1, double width)
{
    double dx = x1 - x0, dy = y1 - y0, length = hypot(dx, dy);
    if (!(length > 0.0))
        return;
    double nx = -dy / length * 0.5 * width, ny = dx / length * 0.5 * width;
    glBegin(GL_QUADS);
    glVertex2d(x0 + nx, y0 + ny);
    glVertex2d(x1 + nx, y1 + ny);
    glVertex2d(x1 - nx, y1 - ny);
    glVertex2d(x0 - nx, y0 - ny);
    glEnd();
}

/* A stroke through points (x, y pairs) with round joins and ends. */
void stroke_polyline(const double *points, size_t count, double width, int closed)
{
    for (size_t i = 0; i + 1 < count; i++)
        stroke_segment(points[2 * i], points[2 * i + 1], points[2 * i + 2], points[2 * i + 3], width);
    if (closed && count > 2)
        stroke_segment(points[2 * count - 2], points[2 * count - 1], points[0], points[1], width);
    for (size_t i = 0; i < count; i++)
        fill_disc(points[2 * i], points[2 * i + 1], 0.5 * width);
}

void stroke_dashed(const double *points, size_t count, double width, double on, double off)
{
    double phase = 0.0; /* how far into a dash and its gap */
    for (size_t i = 0; i + 1 < count; i++) {
        double x0 = points[2 * i], y0 = points[2 * i + 1];
        double dx = points[2 * i + 2] - x0, dy = points[2 * i + 3] - y0, length = hypot(dx, dy);
        if (!(length > 0.0))
            continue;
        double done = 0.0, left = length;
        while (left > 0.0) {
            int dash = phase < on;
            double step = fmin((dash ? on : on + off) - phase, left);
            if (dash)
                stroke_segment(x0 + dx * done / length, y0 + dy * done / length, x0 + dx * (done + step) / length,
                               y0 + dy * (done + step) / length, width);
            done += step;
            left -= step;
            phase += step;
            if (phase >= on + off)
                phase = 0.0;
        }
    }
}

void fill_convex(const double *points, size_t count)
{
    glBegin(GL_POLYGON);
    for (size_t i = 0; i < count; i++)
        glVertex2d(points[2 * i], points[2 * i + 1]);
    glEnd();
}

void draw_clip(int left, int top, int width, int height, int picture_height)
{
    glEnable(GL_SCISSOR_TEST);
    glScissor(left * DRAW_SUPERSAMPLE, (picture_height - top - height) * DRAW_SUPERSAMPLE,
              width * DRAW_SUPERSAMPLE, height * DRAW_SUPERSAMPLE);
}

void draw_unclip(void)
{
    glDisable(GL_SCISSOR_TEST);
}

void draw_clear(unsigned rgb)
{
    glClearColor((float)((rgb >> 16) & 0xffu) / 255.0f, (float)((rgb >> 8) & 0xffu) / 255.0f,
                 (float)(rgb & 0xffu) / 255.0f, 1.0f);
    glClear(GL_COLOR_BUFFER_BIT);
}

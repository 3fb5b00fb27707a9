/* SPDX-License-Identifier: MIT */
/* NAME-field.png: a top view of the floor with the robot's path, rendered off-screen by OSMesa
 * (OpenGL 1.x immediate mode, no display, no GPU) and written with libpng.
 *
 * Everything is drawn in picture pixels (origin top-left, y down) and rendered at
 * DRAW_SUPERSAMPLE times the picture's size; averaging each DRAW_SUPERSAMPLE x DRAW_SUPERSAMPLE
 * block is the anti-aliasing. The labels are then blended onto the averaged picture by FreeType
 * (text.h). The same CSV gives the same bytes: nothing depends on the time, the locale or the
 * display. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "plot/draw.h"
#include "plot/field_view.h"
#include "plot/gl_loader.h"
#include "plot/png_write.h"
#include "util/message.h"

/* A current OSMesa context drawing into buffer (render_width x render_height RGBA), set up
 * for picture pixels. Returns PLOT_OK, PLOT_UNAVAILABLE or PLOT_ERROR; *context is to be
 * destroyed whenever it is not NULL. */
static int render_begin(const plot_field_view *view, unsigned char *buffer, OSMesaContext *context,
                        char *err, size_t err_size)
{
    const int render_width = view->width * DRAW_SUPERSAMPLE, render_height = view->height * DRAW_SUPERSAMPLE;
    *context = NULL;
    if (!gl_load(err, err_size))
        return PLOT_UNAVAILABLE;
    *context = OSMesaCreateContextExt(OSMESA_RGBA, 0, 0, 0, NULL);
    if (*context == NULL) {
        set_error(err, err_size, "OSMesa unavailable: no off-screen OpenGL context");
        return PLOT_UNAVAILABLE;
    }
    if (!OSMesaMakeCurrent(*context, buffer, GL_UNSIGNED_BYTE, render_width, render_height)) {
        set_error(err, err_size, "OSMesa cannot render a %dx%d picture", render_width, render_height);
        return PLOT_ERROR;
    }
    glViewport(0, 0, render_width, render_height);
    glMatrixMode(GL_PROJECTION);
    glLoadIdentity();
    glOrtho(0.0, view->width, view->height, 0.0, -1.0, 1.0); /* picture px, y down */
    glMatrixMode(GL_MODELVIEW);
    glLoadIdentity();
    glDisable(GL_DEPTH_TEST);
    glDisable(GL_DITHER);
    glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
    return PLOT_OK;
}

/* Averages each block of the rendering into rgb; OSMesa's rows run bottom-up, the PNG's
 * top-down. */
static void downsample(const unsigned char *buffer, int width, int height, unsigned char *rgb)
{
    const int render_width = width * DRAW_SUPERSAMPLE, render_height = height * DRAW_SUPERSAMPLE;
    const unsigned samples = DRAW_SUPERSAMPLE * DRAW_SUPERSAMPLE;
    for (int row = 0; row < height; row++) {
        for (int column = 0; column < width; column++) {
            unsigned sum[3] = {0, 0, 0};
            for (int dy = 0; dy < DRAW_SUPERSAMPLE; dy++) {
                size_t source_row = (size_t)(render_height - 1 - (row * DRAW_SUPERSAMPLE + dy));
                const unsigned char *source =
                    buffer + (source_row * (size_t)render_width + (size_t)(column * DRAW_SUPERSAMPLE)) * 4;
                for (int dx = 0; dx < DRAW_SUPERSAMPLE; dx++, source += 4) {
                    sum[0] += source[0];
                    sum[1] += source[1];
                    sum[2] += source[2];
                }
            }
            unsigned char *target = rgb + ((size_t)row * (size_t)width + (size_t)column) * 3;
            for (int k = 0; k < 3; k++)
                target[k] = (unsigned char)((sum[k] + samples / 2) / samples);
        }
    }
}

/* Renders the scene into rgb (width x height x 3, top row first). Returns PLOT_OK,
 * PLOT_UNAVAILABLE when OSMesa gives no context, or PLOT_ERROR. */
static int render(const field_scene *scene, unsigned char *rgb, char *err, size_t err_size)
{
    const int width = scene->view.width, height = scene->view.height;
    const int render_width = width * DRAW_SUPERSAMPLE, render_height = height * DRAW_SUPERSAMPLE;

    size_t path_count = 0;
    double *path = scene->team == NULL ? path_points(scene, &path_count) : NULL;
    /* Zeroed, so that no pixel could ever carry leftover bytes into the picture. */
    unsigned char *buffer = calloc((size_t)render_width * (size_t)render_height, 4);
    if ((scene->team == NULL && path == NULL) || buffer == NULL) {
        free(path);
        free(buffer);
        set_error(err, err_size, "out of memory for a %dx%d picture", render_width, render_height);
        return PLOT_ERROR;
    }
    OSMesaContext context;
    int result = render_begin(&scene->view, buffer, &context, err, err_size);
    if (result == PLOT_OK) {
        int drawn = 0;
        if (scene->team != NULL)
            drawn = draw_team_map(scene);
        else
            draw_map(scene, path, path_count);
        draw_legend(scene);
        glFinish();
        GLenum gl_error = glGetError();
        if (drawn != 0) {
            set_error(err, err_size, "out of memory for the team's paths");
            result = PLOT_ERROR;
        } else if (gl_error != GL_NO_ERROR) {
            set_error(err, err_size, "OpenGL error 0x%x while drawing", (unsigned)gl_error);
            result = PLOT_ERROR;
        } else {
            downsample(buffer, width, height, rgb);
            if (text_render(scene->text, rgb, width, height) != 0) {
                set_error(err, err_size, "more labels than the field view has room for");
                result = PLOT_ERROR;
            }
        }
    }
    if (context != NULL)
        OSMesaDestroyContext(context);
    free(buffer);
    free(path);
    return result;
}

static int check_geometry(const plot_geometry *geometry, int wheel_count, char *err, size_t err_size)
{
    if (geometry->wheel_count != wheel_count) {
        set_error(err, err_size, "the robot's geometry has %d wheels, the CSV %d",
                       geometry->wheel_count, wheel_count);
        return -1;
    }
    for (int i = 0; i < wheel_count; i++)
        if (!(geometry->distance[i] > 0.0 && geometry->distance[i] < 100.0 &&
              geometry->radius[i] > 0.0 && geometry->radius[i] < 100.0 &&
              isfinite(geometry->angle_deg[i]))) {
            set_error(err, err_size, "wheel %d: distance and radius must be positive", i + 1);
            return -1;
        }
    return 0;
}

int plot_field(const plot_csv *csv, const char *out_dir, const char *name,
               const plot_geometry *geometry, char *err, size_t err_size)
{
    plot_geometry fallback;
    if (geometry == NULL) {
        plot_geometry_default(&fallback, csv->layout.wheel_count);
        geometry = &fallback;
    } else if (check_geometry(geometry, csv->layout.wheel_count, err, err_size) != 0) {
        return PLOT_ERROR;
    }
    field_scene scene;
    field_scene_init(&scene, &csv->table, &csv->layout, geometry, name);
    return field_write(&scene, out_dir, name, err, err_size);
}

int field_write(field_scene *scene, const char *out_dir, const char *name, char *err, size_t err_size)
{
    int result = text_open(&scene->text, err, err_size);
    if (result != PLOT_OK)
        return result;

    char png_path[PLOT_PATH_MAX], file_name[PLOT_PATH_MAX];
    snprintf(file_name, sizeof file_name, "%s-field.png", name);
    unsigned char *rgb = NULL;
    if (path_join(png_path, sizeof png_path, out_dir, file_name) != 0) {
        set_error(err, err_size, "%s: output path too long", out_dir);
        result = PLOT_ERROR;
    } else if ((rgb = malloc((size_t)scene->view.width * (size_t)scene->view.height * 3)) == NULL) {
        set_error(err, err_size, "out of memory");
        result = PLOT_ERROR;
    } else {
        result = render(scene, rgb, err, err_size);
    }
    if (result == PLOT_OK &&
        png_write_file(png_path, rgb, scene->view.width, scene->view.height, err, err_size) != 0)
        result = PLOT_ERROR;
    free(rgb);
    text_close(scene->text);
    return result;
}

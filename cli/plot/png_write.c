/* SPDX-License-Identifier: MIT */
/* PNG files by libpng (png_write.h). */
#include "plot/png_write.h"

#include <errno.h>
#include <png.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "util/files.h"
#include "util/message.h"

typedef struct {
    char message[256];
} png_failure;

static void png_error_handler(png_structp png, png_const_charp message)
{
    png_failure *failure = png_get_error_ptr(png);
    snprintf(failure->message, sizeof failure->message, "%s", message);
    png_longjmp(png, 1);
}

static void png_warning_handler(png_structp png, png_const_charp message)
{
    (void)png;
    (void)message;
}

/* Writes an 8-bit RGB image; returns 0 or -1 with libpng's reason in failure. */
static int write_png(FILE *file, const unsigned char *rgb, int width, int height, png_failure *failure)
{
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, failure, png_error_handler,
                                              png_warning_handler);
    if (png == NULL) {
        snprintf(failure->message, sizeof failure->message, "out of memory");
        return -1;
    }
    png_infop info = png_create_info_struct(png);
    if (info == NULL) {
        png_destroy_write_struct(&png, NULL);
        snprintf(failure->message, sizeof failure->message, "out of memory");
        return -1;
    }
    if (setjmp(png_jmpbuf(png))) {
        png_destroy_write_struct(&png, &info);
        return -1;
    }
    png_init_io(png, file);
    /* Speed over the last bytes: libpng's default (zlib level 6, each row's best of five
     * filters) took 70 ms for a field view, most of its time; zlib's fastest matcher (level 3)
     * with the Up filter takes 17 ms and the file grows by a fifth to a third (64 to 89 KB). */
    png_set_compression_level(png, 3);
    png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_FILTER_UP);
    png_set_IHDR(png, info, (png_uint_32)width, (png_uint_32)height, 8, PNG_COLOR_TYPE_RGB,
                 PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_write_info(png, info);
    for (int row = 0; row < height; row++)
        png_write_row(png, rgb + (size_t)row * (size_t)width * 3);
    png_write_end(png, info);
    png_destroy_write_struct(&png, &info);
    return 0;
}

int png_write_file(const char *path, const unsigned char *rgb, int width, int height, char *err,
                   size_t err_size)
{
    char temp_path[CLI_PATH_MAX];
    int fd = temp_create(path, temp_path, sizeof temp_path);
    FILE *file = fd < 0 ? NULL : fdopen(fd, "wb");
    if (file == NULL) {
        set_error(err, err_size, "%s: %s", path, strerror(errno));
        if (fd >= 0) {
            close(fd);
            unlink(temp_path);
        }
        return -1;
    }
    png_failure failure = {""};
    if (write_png(file, rgb, width, height, &failure) != 0) {
        fclose(file);
        unlink(temp_path);
        set_error(err, err_size, "%s: %s", path, failure.message);
        return -1;
    }
    if (ferror(file) | fclose(file)) {
        unlink(temp_path);
        set_error(err, err_size, "%s: write error", path);
        return -1;
    }
    if (rename(temp_path, path) != 0) {
        set_error(err, err_size, "%s: %s", path, strerror(errno));
        unlink(temp_path);
        return -1;
    }
    return 0;
}

/* Files for the plots: paths, temporary names that are renamed at the end, messages. */
#define _XOPEN_SOURCE 700 /* realpath */

#include "plot_io.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "plot.h"

void plot_set_error(char *err, size_t err_size, const char *format, ...)
{
    if (err == NULL || err_size == 0)
        return;
    va_list args;
    va_start(args, format);
    vsnprintf(err, err_size, format, args);
    va_end(args);
}

int plot_path_join(char *out, size_t out_size, const char *dir, const char *file)
{
    size_t dir_length = strlen(dir);
    int needs_slash = dir_length > 0 && dir[dir_length - 1] != '/';
    int written = snprintf(out, out_size, "%s%s%s", dir, needs_slash ? "/" : "", file);
    return written < 0 || (size_t)written >= out_size ? -1 : 0;
}

int plot_temp_create(const char *final_path, char *temp_path, size_t temp_size)
{
    const char *slash = strrchr(final_path, '/');
    int dir_length = slash == NULL ? 0 : (int)(slash - final_path + 1);
    const char *base = slash == NULL ? final_path : slash + 1;
    for (int attempt = 0; attempt < 100; attempt++) {
        int written = snprintf(temp_path, temp_size, "%.*s.%s.tmp-%ld-%d", dir_length, final_path,
                               base, (long)getpid(), attempt);
        if (written < 0 || (size_t)written >= temp_size) {
            errno = ENAMETOOLONG;
            return -1;
        }
        int fd = open(temp_path, O_WRONLY | O_CREAT | O_EXCL, 0666);
        if (fd >= 0 || errno != EEXIST)
            return fd;
    }
    errno = EEXIST;
    return -1;
}

/* Splits an absolute, canonical path into its components in place. */
static size_t path_components(char *path, char **parts, size_t capacity)
{
    size_t count = 0;
    char *cursor = path;
    while (*cursor != '\0' && count < capacity) {
        while (*cursor == '/')
            *cursor++ = '\0';
        if (*cursor == '\0')
            break;
        parts[count++] = cursor;
        while (*cursor != '\0' && *cursor != '/')
            cursor++;
    }
    return count;
}

int plot_relative_path(const char *dir, const char *file, char *out, size_t out_size)
{
    /* Canonical forms, so that "out", "./out/" and a symlink to it all compare equal. */
    char file_dir[PLOT_PATH_MAX];
    const char *slash = strrchr(file, '/');
    const char *base = slash == NULL ? file : slash + 1;
    if (slash == NULL)
        snprintf(file_dir, sizeof file_dir, ".");
    else if (slash == file)
        snprintf(file_dir, sizeof file_dir, "/");
    else if ((size_t)(slash - file) >= sizeof file_dir)
        return -1;
    else
        snprintf(file_dir, sizeof file_dir, "%.*s", (int)(slash - file), file);

    char from[PATH_MAX], to[PATH_MAX];
    if (realpath(dir, from) == NULL || realpath(file_dir, to) == NULL)
        return -1;

    enum { max_parts = 512 };
    char *from_parts[max_parts], *to_parts[max_parts];
    size_t from_count = path_components(from, from_parts, max_parts);
    size_t to_count = path_components(to, to_parts, max_parts);
    size_t common = 0;
    while (common < from_count && common < to_count &&
           strcmp(from_parts[common], to_parts[common]) == 0)
        common++;

    size_t used = 0;
    out[0] = '\0';
    for (size_t i = common; i < from_count; i++) {
        int written = snprintf(out + used, out_size - used, "../");
        if (written < 0 || (size_t)written >= out_size - used)
            return -1;
        used += (size_t)written;
    }
    for (size_t i = common; i < to_count; i++) {
        int written = snprintf(out + used, out_size - used, "%s/", to_parts[i]);
        if (written < 0 || (size_t)written >= out_size - used)
            return -1;
        used += (size_t)written;
    }
    int written = snprintf(out + used, out_size - used, "%s", base);
    return written < 0 || (size_t)written >= out_size - used ? -1 : 0;
}

int plot_load_csv(const char *csv_path, csv_table *table, csv_layout *layout, char *err,
                  size_t err_size)
{
    if (csv_read(csv_path, table, err, err_size) != 0)
        return PLOT_BAD_CSV;
    if (csv_layout_find(table, csv_path, layout, err, err_size) != 0) {
        csv_free(table);
        return PLOT_BAD_CSV;
    }
    return 0;
}

/* SPDX-License-Identifier: MIT */
/* The plots' CSV: read once and checked, then handed to both pictures. */
#include <stddef.h>

#include "plot/plot.h"

int plot_csv_load(plot_csv *csv, const char *path, char *err, size_t err_size)
{
    csv->path = path;
    if (csv_read(path, &csv->table, err, err_size) != 0)
        return PLOT_BAD_CSV;
    if (csv_layout_find(&csv->table, path, &csv->layout, err, err_size) != 0) {
        csv_free(&csv->table);
        return PLOT_BAD_CSV;
    }
    return PLOT_OK;
}

void plot_csv_free(plot_csv *csv)
{
    csv_free(&csv->table);
}

int plot_figure_file(const char *csv_path, const char *out_dir, const char *name, char *err,
                     size_t err_size)
{
    plot_csv csv;
    int result = plot_csv_load(&csv, csv_path, err, err_size);
    if (result != PLOT_OK)
        return result;
    result = plot_figure(&csv, out_dir, name, err, err_size);
    plot_csv_free(&csv);
    return result;
}

int plot_field_file(const char *csv_path, const char *out_dir, const char *name,
                    const plot_geometry *geometry, char *err, size_t err_size)
{
    plot_csv csv;
    int result = plot_csv_load(&csv, csv_path, err, err_size);
    if (result != PLOT_OK)
        return result;
    result = plot_field(&csv, out_dir, name, geometry, err, err_size);
    plot_csv_free(&csv);
    return result;
}

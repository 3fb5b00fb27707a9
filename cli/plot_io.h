/* Files for the plots: paths, temporary names that are renamed at the end, messages. */
#ifndef OMNISIM_CLI_PLOT_IO_H
#define OMNISIM_CLI_PLOT_IO_H

#include <stddef.h>

#include "csv_read.h"

#define PLOT_PATH_MAX 4096

/* snprintf into err, which may be NULL. */
void plot_set_error(char *err, size_t err_size, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

/* dir + "/" + file into out; -1 when it does not fit. */
int plot_path_join(char *out, size_t out_size, const char *dir, const char *file);

/* Creates a new, empty, hidden file beside final_path (".BASE.tmp-PID-K"), with the
 * permissions a plain new file would get. Returns an open descriptor and its name in
 * temp_path, or -1 with errno set. */
int plot_temp_create(const char *final_path, char *temp_path, size_t temp_size);

/* The path of file relative to directory dir (both must exist), e.g. "run.csv" or
 * "../data/run.csv"; -1 when it cannot be worked out or does not fit. */
int plot_relative_path(const char *dir, const char *file, char *out, size_t out_size);

/* Reads and checks an omnisim CSV. Returns 0, or PLOT_BAD_CSV with the reason in err. */
int plot_load_csv(const char *csv_path, csv_table *table, csv_layout *layout, char *err,
                  size_t err_size);

#endif

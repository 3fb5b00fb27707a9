/* The plots' CSV, read and checked. */
#ifndef OMNISIM_CLI_PLOT_IO_H
#define OMNISIM_CLI_PLOT_IO_H

#include <stddef.h>

#include "csv/csv_read.h"
#include "util/files.h"
#include "util/message.h"

#define PLOT_PATH_MAX CLI_PATH_MAX

/* Reads and checks an omnisim CSV. Returns 0, or PLOT_BAD_CSV with the reason in err. */
int plot_load_csv(const char *csv_path, csv_table *table, csv_layout *layout, char *err,
                  size_t err_size);

#endif

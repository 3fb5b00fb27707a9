/* Files for the plots: paths, temporary names that are renamed at the end, messages. */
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

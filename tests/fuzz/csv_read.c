/* SPDX-License-Identifier: MIT */
/* The CSV reader: the input as a file, read, then its omnisim columns found. */
#include <math.h>
#include <stdlib.h>

#include "csv/csv_read.h"
#include "fuzz_util.h"

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const char *path = fuzz_scratch("csv");
    if (fuzz_write_file(path, data, size) != 0)
        return 0;
    csv_table table;
    char err[1024];
    err[0] = '\0';
    if (csv_read(path, &table, err, sizeof err) != 0) {
        if (err[0] == '\0' || table.row_count != 0 || table.column_count != 0)
            abort(); /* a refusal says why and leaves the table empty */
        return 0;
    }
    for (size_t r = 0; r < table.row_count; r++)
        for (size_t c = 0; c < table.column_count; c++)
            if (!isfinite(csv_value(&table, r, c)))
                abort(); /* only finite numbers are accepted */
    (void)csv_column(&table, "t");
    csv_layout layout;
    (void)csv_layout_find(&table, path, &layout, err, sizeof err);
    csv_free(&table);
    return 0;
}

/* SPDX-License-Identifier: MIT */
/* `omnisim serve --csv FILE` (record.h). */
#include "serve/record.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>

#include "scenario/scenario.h"

int serve_record_open(serve_record *r, const char *path, const serve_plant *p, char *err,
                      size_t err_size)
{
    r->open = r->failed = 0;
    r->rows = 0;
    r->every = scenario_output_every(p->sc, &p->m);
    if (csv_open_path(&r->csv, path, p->m.n, err, err_size) != 0)
        return -1;
    r->open = 1;
    return 0;
}

void serve_record_row(serve_record *r, double t, const omni_outputs *out)
{
    if (!r->open || r->failed)
        return;
    if (csv_row(&r->csv, t, out) == 0) {
        r->rows++;
        return;
    }
    int saved = errno;
    r->failed = 1;
    csv_discard(&r->csv);
    fprintf(stderr, "omnisim serve: --csv %s: write failed: %s; the file will not be written\n",
            r->csv.final_path, strerror(saved));
}

int serve_record_commit(serve_record *r)
{
    if (!r->open)
        return 0;
    r->open = 0;
    if (r->failed)
        return -1;
    char err[CLI_PATH_MAX + 128];
    if (csv_commit(&r->csv, err, sizeof err) != 0) {
        fprintf(stderr, "omnisim serve: --csv %s\n", err);
        return -1;
    }
    return 0;
}

void serve_record_discard(serve_record *r)
{
    if (r->open)
        csv_discard(&r->csv);
    r->open = 0;
}

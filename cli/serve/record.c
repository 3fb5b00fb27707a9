/* SPDX-License-Identifier: MIT */
/* `omnisim serve --csv FILE` (record.h). */
#include "serve/record.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>

#include "scenario/scenario.h"

#include "util/files.h"

int serve_record_open(serve_record *r, const char *path, const serve_plant *p, char *err,
                      size_t err_size)
{
    r->open = r->failed = 0;
    r->rows = 0;
    r->files = r->robots = 0;
    r->every = scenario_output_every(p->sc, &p->m);
    if (csv_open_path(&r->csv[0], path, p->m.n, err, err_size) != 0)
        return -1;
    r->files = 1;
    r->open = 1;
    return 0;
}

int serve_record_open_team(serve_record *r, const char *dir, const char *name, const serve_plant *plants,
                           int robots, int ball, char *err, size_t err_size)
{
    r->open = r->failed = 0;
    r->rows = 0;
    r->files = 0;
    r->robots = robots;
    r->every = scenario_output_every(plants[0].sc, &plants[0].m);
    if (make_dirs(dir) != 0) {
        snprintf(err, err_size, "%s: cannot create: %s", dir, strerror(errno));
        return -1;
    }
    char file[CLI_PATH_MAX];
    for (; r->files < robots + (ball != 0); r->files++) {
        const int k = r->files;
        int rc;
        if (k < robots) {
            snprintf(file, sizeof file, "%s-robot%d", name, k + 1);
            rc = csv_open(&r->csv[k], dir, file, plants[k].m.n, err, err_size);
        } else {
            snprintf(file, sizeof file, "%s-ball", name);
            rc = csv_ball_open(&r->csv[k], dir, file, err, err_size);
        }
        if (rc != 0) {
            for (int i = 0; i < k; i++)
                csv_discard(&r->csv[i]);
            r->files = 0;
            return -1;
        }
    }
    r->open = 1;
    return 0;
}

/* After a failed write: every file discarded, told once. */
static void record_failed(serve_record *r, int k)
{
    int saved = errno;
    r->failed = 1;
    for (int i = 0; i < r->files; i++)
        csv_discard(&r->csv[i]);
    fprintf(stderr, "omnisim serve: --csv %s: write failed: %s; %s\n", r->csv[k].final_path, strerror(saved),
            r->files > 1 ? "none of the files will be written" : "the file will not be written");
}

void serve_record_row(serve_record *r, double t, const omni_outputs *out)
{
    if (!r->open || r->failed)
        return;
    if (csv_row(&r->csv[0], t, out) == 0) {
        r->rows++;
        return;
    }
    record_failed(r, 0);
}

void serve_record_team_row(serve_record *r, double t, const omni_team_outputs *out)
{
    if (!r->open || r->failed)
        return;
    for (int k = 0; k < r->files; k++) {
        int rc = k < r->robots ? csv_row(&r->csv[k], t, &out->robot[k]) : csv_ball_row(&r->csv[k], t, &out->ball);
        if (rc != 0) {
            record_failed(r, k);
            return;
        }
    }
    r->rows++;
}

int serve_record_commit(serve_record *r)
{
    if (!r->open)
        return 0;
    r->open = 0;
    if (r->failed)
        return -1;
    char err[CLI_PATH_MAX + 128];
    if (csv_commit_all(r->csv, r->files, err, sizeof err) != 0) {
        fprintf(stderr, "omnisim serve: --csv %s\n", err);
        return -1;
    }
    return 0;
}

void serve_record_discard(serve_record *r)
{
    if (r->open)
        for (int k = 0; k < r->files; k++)
            csv_discard(&r->csv[k]);
    r->open = 0;
}

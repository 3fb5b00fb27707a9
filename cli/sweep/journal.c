/* SPDX-License-Identifier: MIT */
/* The journal of a sweep (journal.h). */
#include "sweep/journal.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <omnisim/omnisim.h>

#include "sweep/columns.h"
#include "sweep/points.h"
#include "util/files.h"
#include "util/parse.h"

static uint64_t fnv1a(uint64_t h, const void *data, size_t size)
{
    const unsigned char *p = data;
    for (size_t k = 0; k < size; k++) {
        h ^= p[k];
        h *= 0x100000001b3ull;
    }
    return h;
}

static uint64_t fnv1a_str(uint64_t h, const char *s)
{
    return fnv1a(h, s, strlen(s) + 1); /* the NUL separates strings */
}

/* The file's bytes into the hash (0 on success). */
static int hash_file(const char *path, uint64_t *h)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL)
        return -1;
    char buf[8192];
    size_t n;
    while ((n = fread(buf, 1, sizeof buf, f)) > 0)
        *h = fnv1a(*h, buf, n);
    int failed = ferror(f);
    fclose(f);
    return failed ? -1 : 0;
}

int journal_base_hash(study *st)
{
    st->base_hash = fnv1a_str(0xcbf29ce484222325ull, "omnisim " OMNISIM_VERSION " " OMNI_NUM_NAME);
    st->base_hash = fnv1a_str(st->base_hash, st->header);
    if (hash_file(st->path, &st->base_hash) != 0)
        return -1;
    for (size_t k = 0; k < st->set_count; k++)
        st->base_hash = fnv1a_str(st->base_hash, st->sets[k]);
    return 0;
}

static uint64_t point_hash(const study *st, long run)
{
    point_sets ps;
    point_build(st, run, &ps);
    uint64_t h = st->base_hash;
    for (int j = 0; j < st->vary_count; j++)
        h = fnv1a_str(h, ps.text[j]);
    return h;
}

/* The row of a journal line (NUL-terminated, without its newline) when it is one of this
 * shard's runs, not yet in rows[], and its point is unchanged; else NULL. A line that is not
 * one the sweep writes is corrupt: NULL with why set (the run, when it has one, runs again). */
static const char *usable_row(const study *st, char *line, char *const *rows, long *run, char *why,
                              size_t why_size)
{
    why[0] = '\0';
    char *tab1 = strchr(line, '\t');
    char *tab2 = tab1 != NULL ? strchr(tab1 + 1, '\t') : NULL;
    if (tab2 == NULL) {
        snprintf(why, why_size, "not RUN<TAB>HASH<TAB>ROW");
        return NULL;
    }
    *tab1 = *tab2 = '\0';
    if (parse_long(line, 0, SWEEP_MAX_RUNS - 1, run) != 0 || strlen(tab1 + 1) != 16 ||
        strspn(tab1 + 1, "0123456789abcdef") != 16) {
        snprintf(why, why_size, "not RUN<TAB>HASH<TAB>ROW");
        return NULL;
    }
    if (*run >= st->runs || !study_in_shard(st, *run) || rows[*run] != NULL)
        return NULL; /* another study's, another shard's, or a run journaled again */
    char want[32];
    snprintf(want, sizeof want, "%016llx", (unsigned long long)point_hash(st, *run));
    if (strcmp(tab1 + 1, want) != 0)
        return NULL; /* the point changed */
    long row_run;
    char check[200];
    if (columns_check_row(st->header, tab2 + 1, &row_run, check, sizeof check) != 0) {
        snprintf(why, why_size, "run %ld: %s", *run, check);
        return NULL;
    }
    if (row_run != *run) {
        snprintf(why, why_size, "run %ld: its row is run %ld's", *run, row_run);
        return NULL;
    }
    return tab2 + 1;
}

int journal_read(const study *st, const char *path, char **rows, long *loaded)
{
    *loaded = 0;
    FILE *f = fopen(path, "r");
    char *line = malloc(SWEEP_ROW_MAX + 64);
    int status = line == NULL ? -1 : 0;
    long lineno = 0;
    int cut = 0; /* the previous read ended without a newline: the rest of a long line */
    while (status == 0 && f != NULL && fgets(line, SWEEP_ROW_MAX + 64, f) != NULL) {
        size_t len = strlen(line);
        int whole = len > 0 && line[len - 1] == '\n';
        int continued = cut;
        cut = !whole;
        if (!continued)
            lineno++;
        if (!whole) {
            if (!feof(f) || continued) /* longer than any row: corrupt; at the end: cut short by a crash */
                fprintf(stderr, "omnisim: notice: %s:%ld: corrupt journal line (too long), ignored\n", path,
                        lineno);
            continue;
        }
        if (continued)
            continue;
        line[len - 1] = '\0';
        long run = -1;
        char why[256];
        const char *row = usable_row(st, line, rows, &run, why, sizeof why);
        if (row == NULL) {
            if (why[0] != '\0')
                fprintf(stderr, "omnisim: notice: %s:%ld: corrupt journal line (%s), ignored%s\n", path, lineno,
                        why, run >= 0 && run < st->runs ? ": that run runs again" : "");
            continue;
        }
        if ((rows[run] = strdup(row)) == NULL)
            status = -1;
        else
            (*loaded)++;
    }
    if (f != NULL)
        fclose(f);
    free(line);
    return status;
}

int journal_rewrite(const study *st, const char *path, char *const *rows)
{
    atomic_file out;
    char err[SWEEP_ERR_MAX]; /* the caller reports errno */
    if (atomic_open(&out, path, err, sizeof err) != 0)
        return -1;
    for (long run = 0; run < st->runs; run++)
        if (rows[run] != NULL)
            fprintf(out.file, "%ld\t%016llx\t%s\n", run, (unsigned long long)point_hash(st, run), rows[run]);
    if (atomic_commit(&out, err, sizeof err) != 0)
        return -1;
    return open(path, O_WRONLY | O_APPEND);
}

int journal_append(const study *st, int fd, long run, const char *row)
{
    char line[SWEEP_ROW_MAX + 64];
    int len = snprintf(line, sizeof line, "%ld\t%016llx\t%s\n", run, (unsigned long long)point_hash(st, run), row);
    if (len < 0 || (size_t)len >= sizeof line) {
        errno = EOVERFLOW;
        return -1;
    }
    return write_all(fd, line, (size_t)len);
}

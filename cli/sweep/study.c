/* SPDX-License-Identifier: MIT */
/* The study of a sweep (study.h). */
#include "sweep/study.h"

#include <stdio.h>
#include <stdlib.h>

const char sweep_usage[] =
    "usage: omnisim sweep SCENARIO.ini --vary KEY=V1,V2,...|KEY=START:STOP:COUNT ...\n"
    "                     [--sample random|lhs --runs N [--seed S]] [--set KEY=VALUE]...\n"
    "                     [-j JOBS] [--shard K/N] [-o DIR] [--keep-runs]\n"
    "                     [--objective METRIC [--best N]] [--no-plots]\n"
    "       omnisim merge DIR... [-o DIR] [--objective METRIC [--best N]] [--no-plots]\n";

int study_in_shard(const study *st, long run)
{
    return st->shard_n == 0 || run % st->shard_n == st->shard_k - 1;
}

void study_output_stem(const study *st, char *buf, size_t size)
{
    if (st->shard_n > 0)
        snprintf(buf, size, "%s/%s-sweep-%ld-of-%ld", st->dir, st->name, st->shard_k, st->shard_n);
    else
        snprintf(buf, size, "%s/%s-sweep", st->dir, st->name);
}

void vary_spec_free(vary_spec *v)
{
    for (size_t i = 0; i < v->value_count; i++)
        free(v->values[i]);
    free(v->values);
    free(v->perm);
    v->values = NULL;
    v->value_count = 0;
    v->perm = NULL;
}

void study_free(study *st)
{
    for (int j = 0; j < st->vary_count; j++)
        vary_spec_free(&st->vary[j]);
}

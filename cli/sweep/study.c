/* SPDX-License-Identifier: MIT */
/* The study of a sweep (study.h). */
#include "sweep/study.h"

#include <stdio.h>
#include <stdlib.h>

const char sweep_usage[] =
    "usage: omnisim sweep SCENARIO.ini --vary KEY=V1,V2,...|KEY=START:STOP:COUNT ...\n"
    "                     [--sample random|lhs --runs N [--seed S]] [--set KEY=VALUE]...\n"
    "                     [-j JOBS] [--shard K/N] [-o DIR] [--keep-runs]\n"
    "                     [--objective METRIC [--best N]] [--no-plots] [--progress]\n"
    "Runs the scenario once per point and writes one row of metrics per run to\n"
    "DIR/NAME-sweep.csv (docs/sweep.md).\n"
    "  --vary KEY=V1,V2,...    a varied key: its values (separated by ';' if one holds a comma)\n"
    "  --vary KEY=START:STOP:COUNT   COUNT evenly spaced values; with --sample, START:STOP\n"
    "  --sample random|lhs     --runs points drawn uniformly or as a Latin hypercube\n"
    "  --runs N                the number of sampled runs\n"
    "  --seed S                the sample's seed (default 1)\n"
    "  --set SECTION.KEY=VALUE a fixed override for every run\n"
    "  -j, --jobs JOBS         worker processes (default: the cores)\n"
    "  --shard K/N             run shard K of N only (join them with omnisim merge)\n"
    "  -o DIR                  the output folder (default out)\n"
    "  --keep-runs             keep each run's CSV in DIR/runs/\n"
    "  --objective METRIC      print the best runs by METRIC, plot it over one or two keys\n"
    "  --best N                how many best runs to print (default 5)\n"
    "  --no-plots              no objective plot\n"
    "  --progress              progress on standard error\n";

const char merge_usage[] =
    "usage: omnisim merge DIR... [-o DIR] [--objective METRIC [--best N]] [--no-plots]\n"
    "Joins the shards of a sweep found in the folders DIR... into NAME-sweep.csv, checking\n"
    "that they are of one study and complete (docs/sweep.md).\n"
    "  -o DIR                  the output folder (default: the first DIR)\n"
    "  --objective METRIC      print the best runs by METRIC, plot it over one or two keys\n"
    "  --best N                how many best runs to print (default 5)\n"
    "  --no-plots              no objective plot\n";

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
    scenario_source_free(st->source);
    st->source = NULL;
}

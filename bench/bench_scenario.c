/* SPDX-License-Identifier: MIT */
#include "bench_scenario.h"

#include <stdio.h>
#include <stdlib.h>

scenario *bench_scenario_load(const char *path)
{
    scenario *sc = malloc(sizeof *sc);
    char err[4096];
    if (sc == NULL || scenario_load(sc, path, NULL, 0, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", sc != NULL ? err : "out of memory");
        exit(2);
    }
    return sc;
}

/* SPDX-License-Identifier: MIT */
/* The sweep's --vary parser and the points it expands to: the first byte picks
 * the sampling (grid, random, Latin hypercube) and the second the number of
 * runs of a sample; each line after them is one --vary argument. Every point of
 * a study of at most a thousand is then built. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fuzz_util.h"
#include "sweep/points.h"
#include "sweep/study.h"

#define MAX_POINTS 1000

static study st;
static point_sets ps;

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    /* the usage messages, not the sanitizers' reports (those go to the descriptor) */
    FILE *null = fopen("/dev/null", "w");
    if (null != NULL)
        stderr = null;
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 2 || size > 8192)
        return 0;
    char *text = malloc(size - 1);
    if (text == NULL)
        return 0;
    memcpy(text, data + 2, size - 2);
    text[size - 2] = '\0';
    memset(&st, 0, sizeof st);
    st.sample = data[0] % 3;
    st.runs = data[1] % 64;
    st.seed = data[1];
    int status = 0;
    char *p = text;
    while (status == 0 && st.vary_count < SWEEP_MAX_KEYS && *p != '\0') {
        char *nl = strchr(p, '\n');
        if (nl != NULL)
            *nl = '\0';
        vary_spec *v = &st.vary[st.vary_count];
        status = points_parse_vary(p, v);
        if (status != 0)
            vary_spec_free(v);
        else
            st.vary_count++;
        if (nl == NULL)
            break;
        p = nl + 1;
    }
    /* large grids are real but slow to expand: the arithmetic is the same */
    int small = 1;
    for (int j = 0; j < st.vary_count; j++)
        if (st.vary[j].range && st.vary[j].count > MAX_POINTS)
            small = 0;
    if (status == 0 && small && points_expand(&st) == 0 && st.runs <= MAX_POINTS) {
        for (long run = 0; run < st.runs; run++) {
            point_build(&st, run, &ps);
            if (ps.count != (size_t)st.vary_count)
                abort();
        }
    }
    study_free(&st);
    free(text);
    return 0;
}

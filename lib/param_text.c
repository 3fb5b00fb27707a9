/* SPDX-License-Identifier: MIT */
/* The friction table's text, "slip:mu, slip:mu, ...", as scenario files,
 * --set and the FMU's String parameter write it. Kept apart from params.c so
 * that a firmware that never parses text links no strtod. */
#include <ctype.h>
#include <math.h>
#include <stdlib.h>

#include <omnisim/params.h>

/* A finite number from [start, stop) with nothing else in it but spaces
 * (strtod stops at stop: no number has a ',' or ':' in the C locale). */
static int number_in(const char *start, const char *stop, double *out)
{
    while (start < stop && isspace((unsigned char)*start))
        start++;
    if (start == stop)
        return 0;
    char *end;
    double v = strtod(start, &end);
    if (end == start || end > stop || !isfinite(v))
        return 0;
    while (end < stop && isspace((unsigned char)*end))
        end++;
    if (end != stop)
        return 0;
    *out = v;
    return 1;
}

const char *omni_param_set_table(omni_params *p, const char *text, int *item)
{
    omni_real slip[OMNI_MAX_TABLE], mu[OMNI_MAX_TABLE];
    int count = 0;
    const char *tok = text;
    for (*item = 1;; (*item)++) {
        const char *stop = tok;
        while (*stop != '\0' && *stop != ',')
            stop++;
        const char *first = tok;
        while (first < stop && isspace((unsigned char)*first))
            first++;
        if (first == stop)
            return "is empty (expected slip:mu)";
        const char *colon = first;
        while (colon < stop && *colon != ':')
            colon++;
        if (colon == stop)
            return "is not slip:mu";
        double s, m;
        if (!number_in(first, colon, &s) || !number_in(colon + 1, stop, &m))
            return "is not two numbers";
        if (count == OMNI_MAX_TABLE)
            return "is one point too many (at most 16)";
        slip[count] = omni_from_double(s);
        mu[count] = omni_from_double(m);
        count++;
        if (*stop == '\0')
            break;
        tok = stop + 1;
    }
    for (int k = 0; k < count; k++) {
        p->table_slip[k] = slip[k];
        p->table_mu[k] = mu[k];
    }
    p->table_count = count;
    *item = 0;
    return NULL;
}

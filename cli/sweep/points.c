/* SPDX-License-Identifier: MIT */
/* The points of a sweep (points.h). */
#include "sweep/points.h"

#include <ctype.h>
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "util/message.h"
#include "util/parse.h"
#include "util/random.h"
#include "util/status.h"

/* A computed value as the string the scenario gets: 15 significant digits, so that 0.1:0.5:5
 * gives 0.1, 0.2, 0.3, 0.4, 0.5. */
static void format_value(char *buf, size_t size, double v)
{
    snprintf(buf, size, "%.15g", v);
    if (strcmp(buf, "-0") == 0)
        snprintf(buf, size, "0");
}

/* ---- --vary ---------------------------------------------------------------------- */

/* START:STOP[:COUNT] (rhs) into v. */
static int parse_range(const char *arg, const char *rhs, vary_spec *v)
{
    char copy[SWEEP_VALUE_MAX];
    if (strlen(rhs) >= sizeof copy)
        return usage_error("--vary %s: range too long", arg);
    snprintf(copy, sizeof copy, "%s", rhs);
    char *parts[4];
    int n = 0;
    for (char *p = copy; n < 4;) {
        parts[n++] = p;
        char *c = strchr(p, ':');
        if (c == NULL)
            break;
        *c = '\0';
        p = c + 1;
    }
    if (n < 2 || n > 3 || parse_real(parts[0], &v->start) != 0 || parse_real(parts[1], &v->stop) != 0)
        return usage_error("--vary %s: bad range: expected START:STOP:COUNT with numbers", arg);
    if (!isfinite(v->stop - v->start)) /* every value between is START + (STOP - START) * f */
        return usage_error("--vary %s: range too wide: STOP - START is beyond the largest number (%g)", arg,
                           DBL_MAX);
    v->range = 1;
    v->count = 0;
    if (n == 3 && parse_long(parts[2], 1, SWEEP_MAX_RUNS, &v->count) != 0)
        return usage_error("--vary %s: bad range: COUNT must be a whole number from 1 to %d", arg,
                           SWEEP_MAX_RUNS);
    return 0;
}

/* V1,V2,... (rhs) into v: split on commas, blanks trimmed; split on semicolons instead when
 * there is one (V1;V2;... for values that hold commas, such as friction.table). */
static int parse_list(const char *arg, const char *rhs, vary_spec *v)
{
    char separator = strchr(rhs, ';') != NULL ? ';' : ',';
    size_t cap = 1;
    for (const char *p = rhs; *p; p++)
        cap += *p == separator;
    v->values = calloc(cap, sizeof *v->values);
    if (v->values == NULL)
        return fail(EXIT_SIM_FAILED, "out of memory");
    const char *p = rhs;
    for (;;) {
        const char *c = strchr(p, separator);
        size_t len = c != NULL ? (size_t)(c - p) : strlen(p);
        while (len > 0 && isspace((unsigned char)*p))
            p++, len--;
        while (len > 0 && isspace((unsigned char)p[len - 1]))
            len--;
        if (len == 0)
            return usage_error("--vary %s: empty value in the list", arg);
        if (len >= SWEEP_VALUE_MAX)
            return usage_error("--vary %s: value too long", arg);
        char *s = malloc(len + 1);
        if (s == NULL)
            return fail(EXIT_SIM_FAILED, "out of memory");
        memcpy(s, p, len);
        s[len] = '\0';
        v->values[v->value_count++] = s;
        if (c == NULL)
            break;
        p = c + 1;
    }
    return 0;
}

int points_parse_vary(const char *arg, vary_spec *v)
{
    const char *eq = strchr(arg, '=');
    if (eq == NULL || eq == arg)
        return usage_error("--vary %s: expected KEY=V1,V2,... or KEY=START:STOP:COUNT", arg);
    size_t klen = (size_t)(eq - arg);
    if (klen >= sizeof v->key)
        return usage_error("--vary %s: key too long", arg);
    memcpy(v->key, arg, klen);
    v->key[klen] = '\0';
    if (strchr(v->key, '.') == NULL)
        return usage_error("--vary %s: expected SECTION.KEY=... (e.g. controller.kp=0.1,0.2)", arg);
    const char *rhs = eq + 1;
    if (*rhs == '\0')
        return usage_error("--vary %s: no values", arg);
    if (strchr(rhs, ':') != NULL && strchr(rhs, ',') == NULL && strchr(rhs, ';') == NULL)
        return parse_range(arg, rhs, v);
    return parse_list(arg, rhs, v);
}

/* ---- expansion -------------------------------------------------------------------- */

/* A range's COUNT grid values as strings, the last exactly STOP. */
static int grid_values(vary_spec *v)
{
    if (v->count == 0)
        return usage_error("--vary %s=%.17g:%.17g: a grid needs START:STOP:COUNT (or use --sample)", v->key,
                           v->start, v->stop);
    v->values = calloc((size_t)v->count, sizeof *v->values);
    if (v->values == NULL)
        return fail(EXIT_SIM_FAILED, "out of memory");
    for (long i = 0; i < v->count; i++) {
        double f = v->count == 1 ? 0.0 : (double)i / (double)(v->count - 1);
        double x = i == v->count - 1 && v->count > 1 ? v->stop : v->start + (v->stop - v->start) * f;
        char buf[64];
        format_value(buf, sizeof buf, x);
        if ((v->values[i] = strdup(buf)) == NULL)
            return fail(EXIT_SIM_FAILED, "out of memory");
    }
    v->value_count = (size_t)v->count;
    return 0;
}

/* The Latin hypercube's strata of key j: a permutation of the runs, Fisher-Yates with a
 * stream of its own per key. */
static int lhs_strata(const study *st, int j, vary_spec *v)
{
    v->perm = malloc((size_t)st->runs * sizeof *v->perm);
    if (v->perm == NULL)
        return fail(EXIT_SIM_FAILED, "out of memory");
    for (long i = 0; i < st->runs; i++)
        v->perm[i] = (uint32_t)i;
    uint64_t seed = splitmix_at(st->seed ^ 0x4c48534c48534c48ull, (uint64_t)j);
    for (long i = st->runs - 1; i > 0; i--) {
        uint64_t r = splitmix_at(seed, (uint64_t)i) % (uint64_t)(i + 1);
        uint32_t t = v->perm[i];
        v->perm[i] = v->perm[r];
        v->perm[r] = t;
    }
    return 0;
}

int points_expand(study *st)
{
    if (st->sample == SAMPLE_GRID) {
        double runs = 1.0;
        for (int j = 0; j < st->vary_count; j++) {
            vary_spec *v = &st->vary[j];
            int status = v->range ? grid_values(v) : 0;
            if (status != 0)
                return status;
            runs *= (double)v->value_count;
        }
        if (runs > SWEEP_MAX_RUNS)
            return usage_error("the grid has %.0f points; at most %d", runs, SWEEP_MAX_RUNS);
        st->runs = (long)runs;
        return 0;
    }
    if (st->runs < 1)
        return usage_error("--sample needs --runs N (N >= 1)");
    for (int j = 0; j < st->vary_count; j++) {
        vary_spec *v = &st->vary[j];
        if (v->range && v->count != 0)
            return usage_error("--vary %s: with --sample give START:STOP (the COUNT is --runs)", v->key);
        int status = st->sample == SAMPLE_LHS ? lhs_strata(st, j, v) : 0;
        if (status != 0)
            return status;
    }
    return 0;
}

/* ---- one point ---------------------------------------------------------------------- */

/* The value of key j at point run, as a string. */
static void point_value(const study *st, long run, int j, char *buf, size_t size)
{
    const vary_spec *v = &st->vary[j];
    if (st->sample == SAMPLE_GRID) {
        long stride = 1;
        for (int k = st->vary_count - 1; k > j; k--)
            stride *= (long)st->vary[k].value_count;
        size_t idx = (size_t)((run / stride) % (long)v->value_count);
        snprintf(buf, size, "%s", v->values[idx]);
        return;
    }
    double u = unit_of(splitmix_at(st->seed, (uint64_t)run * SWEEP_MAX_KEYS + (uint64_t)j));
    if (st->sample == SAMPLE_LHS)
        u = ((double)v->perm[run] + u) / (double)st->runs;
    if (v->range) {
        format_value(buf, size, v->start + (v->stop - v->start) * u);
    } else {
        size_t idx = (size_t)(u * (double)v->value_count);
        if (idx >= v->value_count)
            idx = v->value_count - 1;
        snprintf(buf, size, "%s", v->values[idx]);
    }
}

void point_build(const study *st, long run, point_sets *ps)
{
    ps->count = 0;
    for (size_t k = 0; k < st->set_count; k++)
        ps->sets[ps->count++] = st->sets[k];
    for (int j = 0; j < st->vary_count; j++) {
        point_value(st, run, j, ps->value[j], sizeof ps->value[j]);
        size_t klen = strlen(st->vary[j].key), vlen = strlen(ps->value[j]); /* both fit: see the sizes */
        memcpy(ps->text[j], st->vary[j].key, klen);
        ps->text[j][klen] = '=';
        memcpy(ps->text[j] + klen + 1, ps->value[j], vlen + 1);
        ps->sets[ps->count++] = ps->text[j];
    }
}

/* ---- the checks ------------------------------------------------------------------------ */

/* The loaded point keeps the base scenario's wheel count and command frame (they fix the
 * columns). */
static int keeps_the_columns(const study *st, const scenario *sc)
{
    return sc->params.wheel_count == st->wheels &&
           (sc->command_frame == OMNI_FRAME_WHEELS) == (st->frame == OMNI_FRAME_WHEELS);
}

/* Each value of every key alone (for a sampled range its two ends) with the fixed --set
 * options. */
static int validate_values(const study *st, scenario *sc, char *err, size_t err_size)
{
    for (int j = 0; j < st->vary_count; j++) {
        const vary_spec *v = &st->vary[j];
        int sampled_range = v->range && st->sample != SAMPLE_GRID;
        char text[SWEEP_KEY_MAX + SWEEP_VALUE_MAX + 2];
        size_t checks = sampled_range ? 2 : v->value_count;
        for (size_t i = 0; i < checks; i++) {
            const char *sets[SWEEP_MAX_SETS + 1];
            for (size_t k = 0; k < st->set_count; k++)
                sets[k] = st->sets[k];
            char value[64];
            if (sampled_range)
                format_value(value, sizeof value, i == 0 ? v->start : v->stop);
            snprintf(text, sizeof text, "%s=%s", v->key, sampled_range ? value : v->values[i]);
            sets[st->set_count] = text;
            if (scenario_source_load(sc, st->source, sets, st->set_count + 1, err, err_size) != 0) {
                if (strncmp(err, "--set ", 6) == 0)
                    fprintf(stderr, "%s\n", err);
                else
                    fprintf(stderr, "%s (with --set %s)\n", err, text);
                return EXIT_BAD_INPUT;
            }
            if (!keeps_the_columns(st, sc))
                return usage_error("--set %s: every point of a sweep must keep the scenario's wheel count and "
                                   "command frame",
                                   text);
        }
    }
    return 0;
}

int points_validate(const study *st, scenario *sc, char *const *done)
{
    char err[SWEEP_ERR_MAX];
    int status = validate_values(st, sc, err, sizeof err);
    if (status != 0)
        return status;
    /* One key, every value of it loaded above: each point is one of those loads. */
    if (st->vary_count == 1 && !(st->vary[0].range && st->sample != SAMPLE_GRID))
        return 0;
    for (long run = 0; run < st->runs; run++) {
        if (!study_in_shard(st, run) || done[run] != NULL)
            continue;
        point_sets ps;
        point_build(st, run, &ps);
        if (scenario_source_load(sc, st->source, ps.sets, ps.count, err, sizeof err) != 0) {
            fprintf(stderr, "%s (run %ld:", err, run);
            for (int j = 0; j < st->vary_count; j++)
                fprintf(stderr, " --set %s", ps.text[j]);
            fputs(")\n", stderr);
            return EXIT_BAD_INPUT;
        }
        if (!keeps_the_columns(st, sc))
            return usage_error("run %ld: every point of a sweep must keep the scenario's wheel count and "
                               "command frame",
                               run);
    }
    return 0;
}

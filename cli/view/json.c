/* SPDX-License-Identifier: MIT */
/* The view's JSON documents (json.h). */
#include "view/json.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "util/parse.h"

#define PI 3.14159265358979323846

/* text as a JSON string, quotes included. */
static void write_string(FILE *out, const char *text)
{
    fputc('"', out);
    for (const unsigned char *p = (const unsigned char *)text; *p != '\0'; p++) {
        if (*p == '"' || *p == '\\')
            fprintf(out, "\\%c", *p);
        else if (*p < 0x20)
            fprintf(out, "\\u%04x", *p);
        else
            fputc(*p, out);
    }
    fputc('"', out);
}

/* Whether text has a word that is a number (a command's values, not a unit). */
static int has_number(const char *text)
{
    char word[64];
    for (const char *p = text; *p != '\0';) {
        size_t n = strcspn(p, " ");
        double v;
        snprintf(word, sizeof word, "%.*s", (int)(n < sizeof word ? n : sizeof word - 1), p);
        if (n > 0 && parse_real(word, &v) == 0)
            return 1;
        p += n;
        while (*p == ' ')
            p++;
    }
    return 0;
}

/* One line of check's printout, "KEY = REST", as a member. */
static void write_parameter(FILE *out, char *line, int *first)
{
    char *eq = strstr(line, " = ");
    if (eq == NULL || line[0] == '#')
        return;
    *eq = '\0';
    char *rest = eq + 3;
    rest[strcspn(rest, "\n")] = '\0';
    fputs(*first ? "\n    " : ",\n    ", out);
    *first = 0;
    write_string(out, line);
    fputs(": ", out);
    char number[64];
    size_t len = strcspn(rest, " ");
    double v;
    snprintf(number, sizeof number, "%.*s", (int)(len < sizeof number ? len : sizeof number - 1), rest);
    const char *unit = rest[len] == ' ' ? rest + len + 1 : "";
    if (len < sizeof number && parse_real(number, &v) == 0 && !has_number(unit)) { /* "0.227 kg m^2" */
        fprintf(out, "{\"value\": %s, \"unit\": ", number);
        write_string(out, unit);
        fputc('}', out);
    } else {
        fputs("{\"text\": ", out);
        write_string(out, rest);
        fputc('}', out);
    }
}

char *view_scenario_json(const scenario *sc)
{
    char *printed = NULL, *json = NULL;
    size_t printed_size = 0, json_size = 0;
    FILE *check = open_memstream(&printed, &printed_size);
    if (check == NULL)
        return NULL;
    scenario_print(sc, check);
    if (fclose(check) != 0) {
        free(printed);
        return NULL;
    }
    FILE *out = open_memstream(&json, &json_size);
    if (out == NULL) {
        free(printed);
        return NULL;
    }
    fputs("{\"path\": ", out);
    write_string(out, sc->path);
    fputs(", \"parameters\": {", out);
    int first = 1;
    for (char *save = NULL, *line = strtok_r(printed, "\n", &save); line != NULL; line = strtok_r(NULL, "\n", &save))
        write_parameter(out, line, &first);
    fputs("\n}}\n", out);
    free(printed);
    if (fclose(out) != 0) {
        free(json);
        return NULL;
    }
    return json;
}

void view_geometry_of(plot_geometry *g, const omni_params *p)
{
    g->wheel_count = p->wheel_count;
    for (int i = 0; i < p->wheel_count; i++) {
        g->angle_deg[i] = omni_to_double(p->wheel[i].angle) * 180.0 / PI;
        g->distance[i] = omni_to_double(p->wheel[i].distance);
        g->radius[i] = omni_to_double(p->wheel[i].radius);
    }
}

char *view_info_json(const char *mode, const char *clock, const char *name, const char *csv, double speed,
                     const plot_geometry *g, double slip_scale)
{
    char *json = NULL;
    size_t size = 0;
    FILE *out = open_memstream(&json, &size);
    if (out == NULL)
        return NULL;
    fputs("{\"mode\": ", out);
    write_string(out, mode);
    fputs(", \"clock\": ", out);
    write_string(out, clock);
    fputs(", \"name\": ", out);
    write_string(out, name);
    fputs(", \"csv\": ", out);
    write_string(out, csv);
    fprintf(out, ", \"speed\": %.9g, \"wheels\": [", speed);
    double body = 0.0;
    for (int i = 0; i < g->wheel_count; i++) {
        const double angle = g->angle_deg[i], distance = g->distance[i], radius = g->radius[i];
        fprintf(out, "%s{\"angle_deg\": %.9g, \"distance\": %.9g, \"radius\": %.9g}", i ? ", " : "", angle, distance,
                radius);
        body = fmax(body, distance + radius); /* the outline the PNG field view draws */
    }
    fprintf(out, "], \"body_radius\": %.9g, \"slip_scale\": %.9g}\n", body, slip_scale);
    if (fclose(out) != 0) {
        free(json);
        return NULL;
    }
    return json;
}

/* SPDX-License-Identifier: MIT */
/* The view's JSON documents: GET /scenario (the resolved parameters, as `omnisim check` prints
 * them) and GET /info (what the page shows: the mode, the clock, the robot's geometry). */
#ifndef OMNISIM_CLI_VIEW_JSON_H
#define OMNISIM_CLI_VIEW_JSON_H

#include "plot/plot.h"
#include "scenario/scenario.h"

/* {"path": ..., "parameters": {"sim.dt": {"value": 0.001, "unit": "s"}, ...}}: each line of
 * `omnisim check`, a value that is a number and its unit, or {"text": "..."} for the others
 * (names, tables, commands). malloc'ed; NULL when out of memory. */
char *view_scenario_json(const scenario *sc);

/* {"mode": "live"|"replay", "clock": ..., "name": ..., "csv": ..., "speed": ..., "wheels": [...],
 * "body_radius": ..., "slip_scale": ...}. malloc'ed; NULL when out of memory. */
char *view_info_json(const char *mode, const char *clock, const char *name, const char *csv, double speed,
                     const plot_geometry *g, double slip_scale);

/* The robot's layout from its parameters, as the field view draws it. */
void view_geometry_of(plot_geometry *g, const omni_params *p);

#endif

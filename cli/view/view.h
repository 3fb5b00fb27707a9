/* SPDX-License-Identifier: MIT */
/* The live view (docs/view.md): `serve --http` shows the running simulation in a browser,
 * `omnisim view NAME.csv` replays a CSV on the same page. feed.h holds the samples, http.h
 * serves them (libmicrohttpd), json.h writes /info and /scenario, page.html is the page. */
#ifndef OMNISIM_CLI_VIEW_H
#define OMNISIM_CLI_VIEW_H

/* argv[0] is "view". Returns the exit status. */
int cmd_view(int argc, char **argv);

#endif

/* SPDX-License-Identifier: MIT */
/* `omnisim view NAME.csv`: the live view's page replaying a CSV of `run` or `serve --csv`, with
 * play, pause and a time slider (docs/view.md). Serves until SIGINT or SIGTERM. */
#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "plot/plot.h"
#include "util/files.h"
#include "util/message.h"
#include "util/options.h"
#include "util/parse.h"
#include "util/status.h"
#include "view/http.h"
#include "view/json.h"
#include "view/view.h"

static const char view_usage[] =
    "usage: omnisim view NAME.csv [--http [HOST:]PORT] [--speed X]\n"
    "Serves a page that replays the CSV (of `omnisim run` or `serve --csv`) in a browser: the\n"
    "field, the robot and its path, strip charts, with play, pause and a time slider; until\n"
    "SIGINT or SIGTERM. The robot is drawn with the default layout of its wheel count, as\n"
    "`omnisim plot` draws it.\n"
    "  --http [HOST:]PORT  where to listen (default 127.0.0.1:8080; port 0 takes a free one)\n"
    "  --speed X           the replay's speed at the start (default 1)\n";

enum { OPT_HTTP = 1, OPT_SPEED };

static const cli_option view_options[] = {
    {"--http", NULL, OPT_HTTP, 1},
    {"--speed", NULL, OPT_SPEED, 1},
    {NULL, NULL, 0, 0},
};

static volatile sig_atomic_t stopped = 0;

static void on_signal(int sig)
{
    stopped = sig;
}

int cmd_view(int argc, char **argv)
{
    option_reader r;
    option_reader_init(&r, argc, argv, "view", view_usage);
    const char *csv_path = NULL, *listen = "127.0.0.1:8080", *val;
    double speed = 1.0;
    int id;
    while ((id = option_next(&r, view_options, &val)) != OPTION_END) {
        if (id == OPTION_HELP)
            return EXIT_DONE;
        if (id == OPTION_ERROR)
            return EXIT_BAD_INPUT;
        if (id == OPT_HTTP)
            listen = val;
        else if (id == OPT_SPEED && (parse_real(val, &speed) != 0 || !(speed > 0.0) || speed > 1000.0))
            return option_usage_error(&r, "view: --speed %s: a number above 0, at most 1000", val);
        else if (id == OPTION_POSITIONAL && csv_path != NULL)
            return option_usage_error(&r, "view: one CSV at a time ('%s' and '%s')", csv_path, val);
        else if (id == OPTION_POSITIONAL)
            csv_path = val;
    }
    if (csv_path == NULL)
        return option_usage_error(&r, "view: which CSV?");

    char err[CLI_PATH_MAX + 256];
    plot_csv csv;
    if (plot_csv_load(&csv, csv_path, err, sizeof err) != PLOT_OK)
        return fail(EXIT_BAD_INPUT, "%s", err);
    plot_geometry geometry;
    plot_geometry_default(&geometry, csv.layout.wheel_count);
    char name[256];
    path_stem(csv_path, name, sizeof name);
    char *info = view_info_json("replay", "", name, path_base(csv_path), speed, &geometry,
                                plot_slip_scale(&csv.table, &csv.layout));
    plot_csv_free(&csv);
    size_t size = 0;
    char *bytes = read_whole(csv_path, (size_t)1 << 30, &size); /* the page fetches it as it is */
    if (info == NULL || bytes == NULL) {
        free(info), free(bytes);
        return fail(EXIT_BAD_INPUT, "%s: %s", csv_path, bytes == NULL ? strerror(errno) : "out of memory");
    }

    /* the server's threads start with the signals blocked: they come to sigsuspend below */
    sigset_t blocked, old;
    sigemptyset(&blocked);
    sigaddset(&blocked, SIGINT);
    sigaddset(&blocked, SIGTERM);
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    signal(SIGPIPE, SIG_IGN);
    sigprocmask(SIG_BLOCK, &blocked, &old);
    view_config cfg = {"--http", listen, VIEW_MAX_VIEWERS_DEFAULT, info, NULL, bytes, size, NULL, 0};
    view_server *v = view_server_start(&cfg, err, sizeof err);
    if (v == NULL) {
        sigprocmask(SIG_SETMASK, &old, NULL);
        free(info), free(bytes);
        return fail(EXIT_BAD_INPUT, "view: %s", err);
    }
    char where[160];
    view_server_address(v, where, sizeof where);
    fprintf(stderr, "omnisim view: replaying %s on http://%s/ (SIGINT or SIGTERM ends it)\n", csv_path, where);
    fflush(stderr);
    sigset_t wait_mask = old;
    sigdelset(&wait_mask, SIGINT);
    sigdelset(&wait_mask, SIGTERM);
    while (!stopped)
        sigsuspend(&wait_mask);
    view_stats st;
    view_server_stop(v, &st);
    fprintf(stderr, "omnisim view: stopped (%s); http requests=%llu\n", stopped == SIGINT ? "SIGINT" : "SIGTERM",
            (unsigned long long)st.requests);
    sigprocmask(SIG_SETMASK, &old, NULL);
    free(info);
    free(bytes);
    return EXIT_DONE;
}

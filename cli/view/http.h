/* SPDX-License-Identifier: MIT */
/* The view's HTTP server (docs/view.md), by libmicrohttpd on threads of its own, one per
 * connection: the simulation's loop never waits for it. GET / is the page, /info what the page
 * is showing, /scenario the resolved parameters, /events the live samples as server-sent events
 * (serve), /data.csv the CSV replayed (view). At most max_viewers event streams at once; a
 * connection idle or unable to send for VIEW_IDLE_SECONDS is closed (a viewer that stops
 * reading: once VIEW_SEND_BUFFER is full); a request whose headers pass VIEW_REQUEST_BYTES is
 * refused. */
#ifndef OMNISIM_CLI_VIEW_HTTP_H
#define OMNISIM_CLI_VIEW_HTTP_H

#include <stddef.h>
#include <stdint.h>

#include "view/feed.h"

#define VIEW_IDLE_SECONDS 10
#define VIEW_REQUEST_BYTES 16384
#define VIEW_MAX_VIEWERS_DEFAULT 8
#define VIEW_SEND_BUFFER (256 * 1024) /* bytes a connection's socket holds unsent */

typedef struct {
    const char *option;        /* "--http", for messages */
    const char *listen;        /* [HOST:]PORT (HOST default 127.0.0.1) */
    int max_viewers;
    const char *info_json;     /* GET /info */
    const char *scenario_json; /* GET /scenario */
    const char *csv;           /* GET /data.csv (view): the file's bytes, or NULL */
    size_t csv_size;
    view_feed *feed;           /* GET /events (serve), or NULL */
    uint64_t history;          /* samples a new stream starts with (the charts' window), from the ring */
} view_config;

typedef struct view_server view_server;

/* Binds and starts. Returns the server, or NULL with "--http SPEC: ..." in err. */
view_server *view_server_start(const view_config *cfg, char *err, size_t err_size);

/* "HOST:PORT" it listens on. */
void view_server_address(const view_server *v, char *out, size_t size);

/* Counters, as the summary line prints them. */
typedef struct {
    uint64_t requests, viewers, refused, samples, skipped;
} view_stats;
void view_server_stats(view_server *v, view_stats *out);

/* Stops it: the event streams end (view_feed_end first, so that they send what is left),
 * every connection is closed and its thread joined; then its counters into *stats (if not NULL).
 * NULL is fine. */
void view_server_stop(view_server *v, view_stats *stats);

#endif

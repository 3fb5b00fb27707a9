/* SPDX-License-Identifier: MIT */
/* The view's HTTP server (http.h). */
#include "view/http.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/types.h>
#include <time.h>
#include <unistd.h>

#include "serve/tcp_listen.h"
#include "view/mhd_loader.h"
#include "util/message.h"

/* The page (cli/view/page.html, made into view_page[] by the build). */
extern const unsigned char view_page[];
extern const size_t view_page_size;

#define BATCH 32 /* samples copied out of the feed at a time */

struct view_server {
    struct MHD_Daemon *daemon;
    view_config cfg;
    char address[128];
    pthread_mutex_t lock; /* the counters */
    int viewers;          /* event streams open now */
    view_stats stats;
};

/* One event stream. */
typedef struct {
    view_server *server;
    uint64_t cursor;      /* the next sample to send */
    int started;          /* the path so far was sent */
    int caught_up;        /* "event: live" was sent: the backlog is out */
    int end_sent;         /* "event: end" was sent */
    char *pending;        /* formatted text not yet taken by MHD */
    size_t pending_len, pending_off;
} viewer;

static void count(view_server *v, uint64_t *counter, uint64_t by)
{
    pthread_mutex_lock(&v->lock);
    *counter += by;
    pthread_mutex_unlock(&v->lock);
}

/* w->pending := text (a copy); 0, or -1 when out of memory. */
static int set_pending(viewer *w, char *text, size_t len)
{
    w->pending = text;
    w->pending_len = len;
    w->pending_off = 0;
    return text == NULL ? -1 : 0;
}

static int pending_copy(viewer *w, const char *text)
{
    size_t len = strlen(text);
    char *copy = malloc(len);
    if (copy != NULL)
        memcpy(copy, text, len);
    return set_pending(w, copy, len);
}

/* "event: path" with the path before sample `before` (the stream's first), the points copied out
 * under the lock and formatted after it, so that the simulation never waits for the formatting. */
static int path_event(view_feed *f, uint64_t before, viewer *w)
{
    double(*points)[2] = malloc(sizeof f->path);
    if (points == NULL)
        return -1;
    pthread_mutex_lock(&f->lock);
    size_t n = 0;
    while (n < f->path_count && (uint64_t)n * f->path_stride < before)
        n++;
    memcpy(points, f->path, n * sizeof points[0]);
    pthread_mutex_unlock(&f->lock);
    char *text = malloc(64 + n * 2 * 34);
    if (text == NULL) {
        free(points);
        return -1;
    }
    size_t at = (size_t)sprintf(text, "retry: 1000\nevent: path\ndata: {\"xy\":[");
    for (size_t k = 0; k < n; k++) {
        for (int c = 0; c < 2; c++) {
            const double v = points[k][c];
            at += (size_t)(isfinite(v) ? sprintf(text + at, "%s%.6g", k || c ? "," : "", v)
                                       : sprintf(text + at, "%snull", k || c ? "," : ""));
        }
    }
    at += (size_t)sprintf(text + at, "]}\n\n");
    free(points);
    return set_pending(w, text, at);
}

static ssize_t take_pending(viewer *w, char *buf, size_t max)
{
    size_t n = w->pending_len - w->pending_off;
    if (n > max)
        n = max;
    memcpy(buf, w->pending + w->pending_off, n);
    w->pending_off += n;
    if (w->pending_off == w->pending_len) {
        free(w->pending);
        w->pending = NULL;
        w->pending_len = w->pending_off = 0;
    }
    return (ssize_t)n;
}

/* The next text of a stream into w->pending: the path so far first, then the samples as they come
 * (waiting for them on this connection's thread, never the simulation for it; a reader a ring
 * behind skips to the newest), "event: live" once caught up, a keepalive comment on a quiet
 * stream (each second: a client gone is seen at the next write), "event: end" when the feed has
 * ended. Returns 1 with text, 0 at the stream's end, -1 when out of memory. */
static int next_text(viewer *w)
{
    view_server *v = w->server;
    view_feed *f = v->cfg.feed;
    if (!w->started) {
        w->started = 1;
        return path_event(f, w->cursor, w) == 0 ? 1 : -1;
    }
    view_sample batch[BATCH];
    size_t got = 0;
    uint64_t skipped = 0;
    pthread_mutex_lock(&f->lock);
    struct timespec until;
    clock_gettime(CLOCK_REALTIME, &until);
    until.tv_sec += 1;
    f->waiting++;
    while (w->caught_up && w->cursor == f->published && !f->ended)
        if (pthread_cond_timedwait(&f->changed, &f->lock, &until) == ETIMEDOUT)
            break;
    f->waiting--;
    if (f->published - w->cursor > VIEW_RING - BATCH) { /* fell behind: the newest from here */
        skipped = f->published - 1 - w->cursor;
        w->cursor = f->published - 1;
    }
    while (got < BATCH && w->cursor < f->published)
        batch[got++] = f->ring[w->cursor++ % VIEW_RING];
    const int ended = f->ended && w->cursor == f->published;
    const int wheels = f->wheels;
    const int now_caught_up = got == 0 && !w->caught_up && w->cursor == f->published;
    pthread_mutex_unlock(&f->lock);
    if (skipped > 0)
        count(v, &v->stats.skipped, skipped);
    if (now_caught_up) { /* the page knows it shows the present from here (?snapshot stops there) */
        w->caught_up = 1;
        return pending_copy(w, "event: live\ndata: {}\n\n") == 0 ? 1 : -1;
    }
    if (got == 0 && ended) {
        if (w->end_sent)
            return 0;
        w->end_sent = 1;
        return pending_copy(w, "event: end\ndata: {}\n\n") == 0 ? 1 : -1;
    }
    if (got == 0)
        return pending_copy(w, ": keepalive\n\n") == 0 ? 1 : -1;
    char *text = malloc(got * VIEW_JSON_MAX);
    if (text == NULL)
        return -1;
    size_t at = 0;
    for (size_t k = 0; k < got; k++)
        at += view_sample_event(&batch[k], wheels, text + at);
    count(v, &v->stats.samples, got);
    return set_pending(w, text, at) == 0 ? 1 : -1;
}

/* MHD's reader of an event stream, on the connection's own thread: whatever room MHD has (its
 * buffer shares the connection's memory with the request's headers) takes the text in parts. */
static ssize_t read_events(void *cls, uint64_t pos, char *buf, size_t max)
{
    (void)pos;
    viewer *w = cls;
    if (max == 0)
        return 0;
    if (w->pending == NULL) {
        int rc = next_text(w);
        if (rc == 0)
            return MHD_CONTENT_READER_END_OF_STREAM;
        if (rc < 0)
            return MHD_CONTENT_READER_END_WITH_ERROR;
    }
    return take_pending(w, buf, max);
}

static void end_events(void *cls)
{
    viewer *w = cls;
    pthread_mutex_lock(&w->server->lock);
    w->server->viewers--;
    pthread_mutex_unlock(&w->server->lock);
    free(w->pending);
    free(w);
}

static enum MHD_Result reply(struct MHD_Connection *c, unsigned status, const char *type, const void *body,
                             size_t size)
{
    struct MHD_Response *r = MHD_create_response_from_buffer(size, (void *)(uintptr_t)body, MHD_RESPMEM_PERSISTENT);
    if (r == NULL)
        return MHD_NO;
    MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_TYPE, type);
    MHD_add_response_header(r, MHD_HTTP_HEADER_CACHE_CONTROL, "no-store");
    MHD_add_response_header(r, "X-Content-Type-Options", "nosniff");
    enum MHD_Result rc = MHD_queue_response(c, status, r);
    MHD_destroy_response(r);
    return rc;
}

static enum MHD_Result reply_text(struct MHD_Connection *c, unsigned status, const char *text)
{
    return reply(c, status, "text/plain; charset=utf-8", text, strlen(text));
}

static enum MHD_Result open_events(view_server *v, struct MHD_Connection *c)
{
    pthread_mutex_lock(&v->lock);
    const int full = v->viewers >= v->cfg.max_viewers;
    if (full)
        v->stats.refused++;
    else
        v->viewers++, v->stats.viewers++;
    pthread_mutex_unlock(&v->lock);
    if (full)
        return reply_text(c, MHD_HTTP_SERVICE_UNAVAILABLE, "too many viewers (--max-viewers)\n");
    viewer *w = calloc(1, sizeof *w);
    if (w == NULL) {
        pthread_mutex_lock(&v->lock);
        v->viewers--;
        pthread_mutex_unlock(&v->lock);
        return MHD_NO;
    }
    w->server = v;
    pthread_mutex_lock(&v->cfg.feed->lock);
    /* the charts' window before now, the path so far covering the rest */
    const uint64_t published = v->cfg.feed->published, history = v->cfg.history < VIEW_RING - BATCH ? v->cfg.history
                                                                                                      : VIEW_RING - BATCH;
    w->cursor = published > history ? published - history : 0;
    pthread_mutex_unlock(&v->cfg.feed->lock);
    struct MHD_Response *r = MHD_create_response_from_callback(MHD_SIZE_UNKNOWN, 16384, read_events,
                                                               w, end_events);
    if (r == NULL) {
        end_events(w);
        return MHD_NO;
    }
    MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_TYPE, "text/event-stream");
    MHD_add_response_header(r, MHD_HTTP_HEADER_CACHE_CONTROL, "no-store");
    enum MHD_Result rc = MHD_queue_response(c, MHD_HTTP_OK, r);
    MHD_destroy_response(r);
    return rc;
}

static enum MHD_Result handle(void *cls, struct MHD_Connection *c, const char *url, const char *method,
                              const char *version, const char *upload_data, size_t *upload_data_size, void **con_cls)
{
    (void)version;
    (void)upload_data;
    view_server *v = cls;
    if (*con_cls == NULL) { /* the headers are in; the body, if any, comes next */
        *con_cls = v;
        count(v, &v->stats.requests, 1);
        return MHD_YES;
    }
    if (*upload_data_size != 0) { /* no request here has a body */
        *upload_data_size = 0;
        return MHD_YES;
    }
    if (strcmp(method, MHD_HTTP_METHOD_GET) != 0 && strcmp(method, MHD_HTTP_METHOD_HEAD) != 0)
        return reply_text(c, MHD_HTTP_METHOD_NOT_ALLOWED, "GET only\n");
    if (strcmp(url, "/") == 0)
        return reply(c, MHD_HTTP_OK, "text/html; charset=utf-8", view_page, view_page_size);
    if (strcmp(url, "/info") == 0)
        return reply(c, MHD_HTTP_OK, "application/json", v->cfg.info_json, strlen(v->cfg.info_json));
    if (strcmp(url, "/scenario") == 0 && v->cfg.scenario_json != NULL)
        return reply(c, MHD_HTTP_OK, "application/json", v->cfg.scenario_json, strlen(v->cfg.scenario_json));
    if (strcmp(url, "/events") == 0 && v->cfg.feed != NULL)
        return open_events(v, c);
    if (strcmp(url, "/data.csv") == 0 && v->cfg.csv != NULL)
        return reply(c, MHD_HTTP_OK, "text/csv; charset=utf-8", v->cfg.csv, v->cfg.csv_size);
    return reply_text(c, MHD_HTTP_NOT_FOUND, "not found\n");
}

view_server *view_server_start(const view_config *cfg, char *err, size_t err_size)
{
    char why[512];
    if (!mhd_load(why, sizeof why)) {
        set_error(err, err_size, "%s %s: %s", cfg->option, cfg->listen, why);
        return NULL;
    }
    char host[256];
    const char *port;
    if (tcp_parse_listen_spec(cfg->option, cfg->listen, host, sizeof host, &port, err, err_size) != 0)
        return NULL;
    int fd = tcp_listen_on(cfg->option, cfg->listen, host, port, err, err_size);
    if (fd < 0)
        return NULL;
    /* the connections take this send buffer (Linux: accepted sockets inherit it): a viewer that
     * stops reading holds at most this much, and is idle, and dropped, soon after */
    int send_buffer = VIEW_SEND_BUFFER;
    setsockopt(fd, SOL_SOCKET, SO_SNDBUF, &send_buffer, sizeof send_buffer);
    view_server *v = calloc(1, sizeof *v);
    if (v == NULL || pthread_mutex_init(&v->lock, NULL) != 0) {
        free(v);
        close(fd);
        set_error(err, err_size, "%s %s: out of memory", cfg->option, cfg->listen);
        return NULL;
    }
    v->cfg = *cfg;
    tcp_bound_address(fd, v->address, sizeof v->address);
    /* a thread per connection: a stream waits on the feed in its own thread, and one client that
     * does not read blocks only its own */
    v->daemon = MHD_start_daemon(MHD_USE_THREAD_PER_CONNECTION | MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_POLL, 0,
                                 NULL, NULL, handle, v, MHD_OPTION_LISTEN_SOCKET, fd, MHD_OPTION_CONNECTION_LIMIT,
                                 (unsigned)(cfg->max_viewers + 8), MHD_OPTION_CONNECTION_TIMEOUT,
                                 (unsigned)VIEW_IDLE_SECONDS, MHD_OPTION_CONNECTION_MEMORY_LIMIT,
                                 (size_t)VIEW_REQUEST_BYTES, MHD_OPTION_THREAD_STACK_SIZE, (size_t)(256 * 1024),
                                 MHD_OPTION_END);
    if (v->daemon == NULL) {
        set_error(err, err_size, "%s %s: the HTTP server did not start", cfg->option, cfg->listen);
        pthread_mutex_destroy(&v->lock);
        free(v);
        close(fd);
        return NULL;
    }
    return v;
}

void view_server_address(const view_server *v, char *out, size_t size)
{
    snprintf(out, size, "%s", v->address);
}

void view_server_stats(view_server *v, view_stats *out)
{
    pthread_mutex_lock(&v->lock);
    *out = v->stats;
    pthread_mutex_unlock(&v->lock);
}

void view_server_stop(view_server *v, view_stats *stats)
{
    if (v == NULL)
        return;
    /* the streams send what the feed still holds and end (view_feed_end): up to 2 s for a slow
     * viewer, so that a stream that keeps up ends with the last sample, then every connection goes */
    for (int waited = 0; waited < 200; waited++) {
        pthread_mutex_lock(&v->lock);
        const int open = v->viewers;
        pthread_mutex_unlock(&v->lock);
        if (open == 0)
            break;
        struct timespec tick = {0, 10 * 1000 * 1000};
        nanosleep(&tick, NULL);
    }
    int fd = MHD_quiesce_daemon(v->daemon); /* no new connections */
    MHD_stop_daemon(v->daemon);
    if (stats != NULL)
        *stats = v->stats;
    if (fd >= 0)
        close(fd);
    pthread_mutex_destroy(&v->lock);
    free(v);
}

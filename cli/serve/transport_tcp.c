/* SPDX-License-Identifier: MIT */
/*
 * The socketcand rawmode subset over TCP: many clients on one poll() loop,
 * each with a bounded output queue, each of them a node on the simulated bus
 * it opened (one, or a team's several on one port).
 */
#include <errno.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include "serve/socketcand.h"
#include "serve/tcp_listen.h"
#include "serve/transport.h"
#include "util/clock.h"

#define MSG_MAX 160          /* longest message body kept; a valid one is < 50 */
#define RX_CHUNK 16384       /* one recv() */
#define READS_PER_POLL 8     /* recv() calls per client per poll round (fairness) */
#define HOLD_NS 50000000     /* after < rawmode > answered, hold frames back 50 ms */
#define ACCEPTS_PER_POLL 64
#define MAX_TOKENS 16

enum { C_FREE = 0, C_HELLO, C_OPEN, C_RAW };

typedef struct {
    int fd;
    int state;
    int bus;                  /* the bus opened (C_OPEN, C_RAW), 0-based */
    int dead;                 /* close at the end of this round */
    int hung_up;              /* the peer is gone: drop output, but read what it sent before */
    int blocked;              /* the last send() would have blocked */
    int64_t hold_until;       /* ns; 0 = not held */
    int64_t since;            /* ns: when it connected (eviction takes the oldest) */
    int64_t open_by;          /* ns: closed if not open by then; 0 = opened or no limit */
    int64_t msg_by;           /* ns: closed if the message begun is not ended by then; 0 = none */
    int in_msg, overlong;
    size_t msg_len;
    char msg[MSG_MAX];
    char *q;                  /* output queue: bytes [q_off, q_off + q_len) */
    size_t q_off, q_len;
} tcp_client;

struct tcp_server {
    int listen_fd;
    int bus_count;
    char bus[TCP_MAX_BUSES][TCP_BUS_NAME_MAX];
    char address[160];
    int max_clients;
    size_t queue_bytes;
    int64_t open_timeout_ns, message_timeout_ns; /* 0: no limit */
    tcp_client *clients;
    int *pfd_slot;            /* for each pollfd added: client slot, -1 the listener */
    size_t pfd_count;
    int live;
    int exposed;              /* listens on an address other hosts can reach */
    tcp_stats st;
    char rx[RX_CHUNK];
};


/* 1 if the socket listens on a loopback address only. */
static int loopback_only(int fd)
{
    struct sockaddr_storage sa;
    socklen_t sl = sizeof sa;
    memset(&sa, 0, sizeof sa);
    if (getsockname(fd, (struct sockaddr *)&sa, &sl) != 0)
        return 0;
    if (sa.ss_family == AF_INET) {
        const struct sockaddr_in *a = (const struct sockaddr_in *)&sa;
        return (ntohl(a->sin_addr.s_addr) >> 24) == 127;
    }
    if (sa.ss_family == AF_INET6) {
        const struct sockaddr_in6 *a = (const struct sockaddr_in6 *)&sa;
        static const unsigned char v4mapped[12] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0xff, 0xff};
        const unsigned char *b = a->sin6_addr.s6_addr;
        return IN6_IS_ADDR_LOOPBACK(&a->sin6_addr) ||
               (memcmp(b, v4mapped, sizeof v4mapped) == 0 && b[12] == 127);
    }
    return 0;
}

tcp_server *tcp_server_open(const char *spec, const char *const *buses, int bus_count,
                            const tcp_limits *lim, char *err, size_t err_size)
{
    if (bus_count < 1 || bus_count > TCP_MAX_BUSES) {
        snprintf(err, err_size, "%d buses: 1 to %d can be served", bus_count, TCP_MAX_BUSES);
        return NULL;
    }
    for (int b = 0; b < bus_count; b++) {
        if (buses[b][0] == '\0' || strlen(buses[b]) >= TCP_BUS_NAME_MAX ||
            strpbrk(buses[b], " \t\r\n<>") != NULL) {
            snprintf(err, err_size, "bus name \"%.80s\": 1 to %d characters, no spaces or < >", buses[b],
                     TCP_BUS_NAME_MAX - 1);
            return NULL;
        }
        for (int a = 0; a < b; a++)
            if (strcmp(buses[a], buses[b]) == 0) {
                snprintf(err, err_size, "bus name %s given twice", buses[b]);
                return NULL;
            }
    }
    int max_clients = lim->max_clients;
    size_t queue_bytes = lim->queue_bytes;
    char host[256];
    const char *port;
    if (tcp_parse_listen_spec("--tcp", spec, host, sizeof host, &port, err, err_size) != 0)
        return NULL;
    if (max_clients < 1 || queue_bytes < 256 || lim->open_timeout_ns < 0 ||
        lim->message_timeout_ns < 0) {
        snprintf(err, err_size, "bad client limits");
        return NULL;
    }
    int fd = tcp_listen_on("--tcp", spec, host, port, err, err_size);
    if (fd < 0)
        return NULL;
    tcp_server *t = calloc(1, sizeof *t);
    if (t != NULL) {
        t->clients = calloc((size_t)max_clients, sizeof *t->clients);
        t->pfd_slot = calloc((size_t)max_clients + 1, sizeof *t->pfd_slot);
    }
    if (t == NULL || t->clients == NULL || t->pfd_slot == NULL) {
        if (t != NULL) {
            free(t->clients);
            free(t->pfd_slot);
        }
        free(t);
        close(fd);
        snprintf(err, err_size, "out of memory");
        return NULL;
    }
    for (int i = 0; i < max_clients; i++)
        t->clients[i].fd = -1;
    t->listen_fd = fd;
    t->max_clients = max_clients;
    t->queue_bytes = queue_bytes;
    t->open_timeout_ns = lim->open_timeout_ns;
    t->message_timeout_ns = lim->message_timeout_ns;
    t->exposed = !loopback_only(fd);
    t->bus_count = bus_count;
    for (int b = 0; b < bus_count; b++)
        snprintf(t->bus[b], sizeof t->bus[b], "%s", buses[b]);
    tcp_bound_address(fd, t->address, sizeof t->address);
    return t;
}

const char *tcp_server_address(const tcp_server *t) { return t->address; }

int tcp_server_exposed(const tcp_server *t) { return t->exposed; }

size_t tcp_server_max_fds(const tcp_server *t) { return (size_t)t->max_clients + 1; }

static int held(const tcp_client *c, int64_t now)
{
    return c->hold_until != 0 && now < c->hold_until;
}

static void client_close(tcp_server *t, tcp_client *c);

/* 1 if bytes (or the end of the stream) wait to be read: a deadline that
 * passed while the loop was busy elsewhere is not the client's fault. */
static int input_waiting(const tcp_client *c)
{
    char b;
    return recv(c->fd, &b, 1, MSG_PEEK | MSG_DONTWAIT) >= 0;
}

/* Closes the clients whose greeting or message ran out of time. */
static void expire_clients(tcp_server *t, int64_t now)
{
    for (int i = 0; i < t->max_clients; i++) {
        tcp_client *c = &t->clients[i];
        if (c->fd < 0 || c->dead)
            continue;
        int late = (c->open_by != 0 && now >= c->open_by) || (c->msg_by != 0 && now >= c->msg_by);
        if (!late || input_waiting(c))
            continue;
        if (c->open_by != 0 && now >= c->open_by) {
            t->st.open_timeouts++;
            client_close(t, c);
        } else if (c->msg_by != 0 && now >= c->msg_by) {
            t->st.message_timeouts++;
            client_close(t, c);
        }
    }
}

size_t tcp_server_pollfds(tcp_server *t, struct pollfd *fds, int64_t now_ns)
{
    size_t n = 0;
    expire_clients(t, now_ns);
    fds[n].fd = t->listen_fd;
    fds[n].events = POLLIN;
    fds[n].revents = 0;
    t->pfd_slot[n++] = -1;
    for (int i = 0; i < t->max_clients; i++) {
        tcp_client *c = &t->clients[i];
        if (c->fd < 0)
            continue;
        if (c->hold_until != 0 && now_ns >= c->hold_until)
            c->hold_until = 0;
        fds[n].fd = c->fd;
        fds[n].events = POLLIN;
        if (c->q_len > 0 && !held(c, now_ns))
            fds[n].events |= POLLOUT;
        fds[n].revents = 0;
        t->pfd_slot[n++] = i;
    }
    t->pfd_count = n;
    return n;
}

static void client_flush(tcp_client *c, int64_t now)
{
    if (c->fd < 0 || c->dead || c->hung_up || held(c, now))
        return;
    while (c->q_len > 0) {
        ssize_t w = send(c->fd, c->q + c->q_off, c->q_len, MSG_NOSIGNAL | MSG_DONTWAIT);
        if (w > 0) {
            c->q_off += (size_t)w;
            c->q_len -= (size_t)w;
            continue;
        }
        if (w < 0 && errno == EINTR)
            continue;
        if (w < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
            c->blocked = 1;
        } else if (w < 0 && (errno == EPIPE || errno == ECONNRESET)) {
            /* Frames it sent before it closed are still to be read: a node that
             * leaves the bus has had its last frames delivered. recv() ends it. */
            c->hung_up = 1;
            c->q_off = c->q_len = 0;
        } else {
            c->dead = 1;
        }
        break;
    }
    if (c->q_len == 0)
        c->q_off = 0;
}

/* Queues len bytes whole within limit bytes of queue, or drops them (returns 0). */
static int client_push_within(tcp_server *t, tcp_client *c, const char *data, size_t len, size_t limit,
                              int64_t now)
{
    if (c->hung_up)
        return 0;
    if (c->q == NULL) {
        c->q = malloc(t->queue_bytes);
        if (c->q == NULL)
            return 0;
    }
    if (c->q_off + c->q_len + len > t->queue_bytes && c->q_off > 0) {
        memmove(c->q, c->q + c->q_off, c->q_len);
        c->q_off = 0;
    }
    if (c->q_len + len > limit && !c->blocked) {
        client_flush(c, now);
        if (c->q_off > 0) {
            memmove(c->q, c->q + c->q_off, c->q_len);
            c->q_off = 0;
        }
    }
    if (c->q_len + len > limit) {
        t->st.dropped++;
        return 0;
    }
    memcpy(c->q + c->q_off + c->q_len, data, len);
    c->q_len += len;
    return 1;
}

/* The node's own frames and the server's replies may fill the whole queue;
 * frames relayed from the other clients three quarters of it, so that a flood
 * from one client never costs another the simulator's own frames while it
 * reads (a lockstep client got fewer bytes than an undisturbed run under the
 * soak's flood: its queue was full of relayed frames). */
static int client_push(tcp_server *t, tcp_client *c, const char *data, size_t len, int64_t now)
{
    return client_push_within(t, c, data, len, t->queue_bytes, now);
}

static int client_push_relayed(tcp_server *t, tcp_client *c, const char *data, size_t len, int64_t now)
{
    return client_push_within(t, c, data, len, t->queue_bytes - t->queue_bytes / 4, now);
}

static void reply(tcp_server *t, tcp_client *c, const char *text, int64_t now)
{
    client_push(t, c, text, strlen(text), now);
}

/* A reply that must travel alone in its TCP segment: python-can reads it with
 * one recv() and compares the text. */
static void reply_alone(tcp_server *t, tcp_client *c, const char *text, int64_t now)
{
    client_flush(c, now);
    reply(t, c, text, now);
    client_flush(c, now);
}

static void client_close(tcp_server *t, tcp_client *c)
{
    if (c->fd < 0)
        return;
    if (c->in_msg && c->msg_len > 0)
        t->st.closed_mid_message++;
    close(c->fd);
    char *q = c->q;
    memset(c, 0, sizeof *c);
    c->fd = -1;
    c->q = q; /* kept for the next client of this slot */
    t->live--;
}

static void handle_message(tcp_server *t, int slot, int64_t now, serve_rx_fn fn, void *ctx)
{
    tcp_client *c = &t->clients[slot];
    char *tok[MAX_TOKENS];
    int ntok = 0;
    c->msg[c->msg_len] = '\0';
    char *p = c->msg;
    for (;;) {
        while (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n')
            *p++ = '\0';
        if (*p == '\0')
            break;
        if (ntok == MAX_TOKENS) {
            ntok = -1;
            break;
        }
        tok[ntok++] = p;
        while (*p != '\0' && *p != ' ' && *p != '\t' && *p != '\r' && *p != '\n')
            p++;
    }
    if (ntok <= 0) {
        t->st.unknown_commands++;
        reply(t, c, "< error unknown command >", now);
        return;
    }
    if (strcmp(tok[0], "send") == 0) {
        if (c->state == C_HELLO) {
            t->st.not_open++;
            reply(t, c, "< error bus not open >", now);
            return;
        }
        omni_can_frame f;
        if (socketcand_parse_send(tok, ntok, &f) != 0) {
            t->st.bad_frames++;
            reply(t, c, "< error bad frame >", now);
            return;
        }
        t->st.frames_in++;
        fn(ctx, &f, c->bus, slot);
    } else if (strcmp(tok[0], "open") == 0 && ntok == 2) {
        int bus = -1;
        for (int b = 0; b < t->bus_count && bus < 0; b++)
            if (strcmp(tok[1], t->bus[b]) == 0)
                bus = b;
        if (c->state == C_HELLO && bus >= 0) {
            c->state = C_OPEN;
            c->bus = bus;
            c->open_by = 0;
            reply_alone(t, c, "< ok >", now);
        } else {
            t->st.bad_bus++;
            reply(t, c, "< error could not open bus >", now);
        }
    } else if (strcmp(tok[0], "rawmode") == 0 && ntok == 1) {
        if (c->state == C_HELLO) {
            t->st.not_open++;
            reply(t, c, "< error bus not open >", now);
        } else {
            int was_raw = c->state == C_RAW;
            c->state = C_RAW;
            reply_alone(t, c, "< ok >", now);
            if (!was_raw)
                c->hold_until = now + HOLD_NS;
        }
    } else if (strcmp(tok[0], "echo") == 0 && ntok == 1) {
        reply(t, c, "< echo >", now);
    } else {
        t->st.unknown_commands++;
        reply(t, c, "< error unknown command >", now);
    }
}

static void handle_bytes(tcp_server *t, int slot, const char *buf, size_t n, int64_t now,
                         serve_rx_fn fn, void *ctx)
{
    tcp_client *c = &t->clients[slot];
    for (size_t i = 0; i < n && c->fd >= 0; i++) {
        char b = buf[i];
        if (!c->in_msg) {
            if (b == '<') {
                c->in_msg = 1;
                c->msg_len = 0;
                c->overlong = 0;
                if (t->message_timeout_ns > 0)
                    c->msg_by = now + t->message_timeout_ns;
            } else if (b != ' ' && b != '\t' && b != '\r' && b != '\n') {
                t->st.garbage_bytes++;
            }
        } else if (b == '<') {
            /* a message that never closed: drop it, start again here */
            t->st.garbage_bytes += c->msg_len + 1;
            c->msg_len = 0;
            c->overlong = 0;
        } else if (b == '>') {
            c->in_msg = 0;
            c->msg_by = 0;
            if (c->overlong) {
                t->st.overlong++;
                reply(t, c, "< error message too long >", now);
            } else {
                handle_message(t, slot, now, fn, ctx);
            }
            c->msg_len = 0;
        } else if (c->msg_len < MSG_MAX - 1) {
            c->msg[c->msg_len++] = b == '\0' ? '\x01' : b;
        } else {
            c->overlong = 1;
        }
    }
}

/* A free slot; when there is none, the slot of the client connected longest
 * ago that has not reached rawmode, closed to make room (a node that talks
 * on the bus is never dropped for a newcomer); -1 when all are in rawmode. */
static int free_slot(tcp_server *t)
{
    int oldest = -1;
    for (int i = 0; i < t->max_clients; i++) {
        const tcp_client *c = &t->clients[i];
        if (c->fd < 0)
            return i;
        if (c->state != C_RAW && (oldest < 0 || c->since < t->clients[oldest].since))
            oldest = i;
    }
    if (oldest >= 0) {
        t->st.evicted++;
        client_close(t, &t->clients[oldest]);
    }
    return oldest;
}

static void accept_clients(tcp_server *t, int64_t now)
{
    for (int k = 0; k < ACCEPTS_PER_POLL; k++) {
        int fd = accept(t->listen_fd, NULL, NULL);
        if (fd < 0)
            return;
        int slot = tcp_set_nonblocking(fd) == 0 ? free_slot(t) : -1;
        if (slot < 0) {
            static const char busy[] = "< error too many clients >";
            if (send(fd, busy, sizeof busy - 1, MSG_NOSIGNAL | MSG_DONTWAIT) < 0) {
                /* nothing more to tell it */
            }
            close(fd);
            t->st.refused++;
            continue;
        }
        int one = 1;
        setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
        /* a fixed kernel buffer (no autotuning up to megabytes): what a stuck
         * client can hold up is this plus its queue */
        int sndbuf = t->queue_bytes > (size_t)(1 << 20) ? 1 << 20 : (int)t->queue_bytes;
        setsockopt(fd, SOL_SOCKET, SO_SNDBUF, &sndbuf, sizeof sndbuf);
        tcp_client *c = &t->clients[slot];
        char *q = c->q;
        memset(c, 0, sizeof *c);
        c->q = q;
        c->fd = fd;
        c->state = C_HELLO;
        c->since = now;
        if (t->open_timeout_ns > 0)
            c->open_by = now + t->open_timeout_ns;
        t->live++;
        t->st.accepted++;
        if ((uint64_t)t->live > t->st.max_concurrent)
            t->st.max_concurrent = (uint64_t)t->live;
        static const char hi[] = "< hi >";
        if (send(fd, hi, sizeof hi - 1, MSG_NOSIGNAL | MSG_DONTWAIT) != (ssize_t)(sizeof hi - 1))
            c->dead = 1;
    }
}

void tcp_server_handle(tcp_server *t, const struct pollfd *fds, size_t n, int64_t now_ns,
                       serve_rx_fn fn, void *ctx)
{
    if (n > t->pfd_count)
        n = t->pfd_count;
    for (size_t k = 0; k < n; k++) {
        if (fds[k].revents == 0)
            continue;
        int slot = t->pfd_slot[k];
        if (slot < 0) {
            accept_clients(t, now_ns);
            continue;
        }
        tcp_client *c = &t->clients[slot];
        if (c->fd != fds[k].fd)
            continue;
        if (fds[k].revents & POLLOUT) {
            c->blocked = 0;
            client_flush(c, now_ns);
        }
        if (fds[k].revents & (POLLIN | POLLHUP | POLLERR)) {
            for (int r = 0; r < READS_PER_POLL && c->fd >= 0 && !c->dead; r++) {
                ssize_t got = recv(c->fd, t->rx, sizeof t->rx, MSG_DONTWAIT);
                if (got > 0) {
                    handle_bytes(t, slot, t->rx, (size_t)got, now_ns, fn, ctx);
                    if ((size_t)got < sizeof t->rx)
                        break;
                    continue;
                }
                if (got < 0 && errno == EINTR)
                    continue;
                if (got < 0 && (errno == EAGAIN || errno == EWOULDBLOCK))
                    break;
                c->dead = 1; /* end of stream or a reset */
            }
        }
    }
    for (int i = 0; i < t->max_clients; i++)
        if (t->clients[i].fd >= 0 && t->clients[i].dead)
            client_close(t, &t->clients[i]);
}

void tcp_server_send(tcp_server *t, int bus, const omni_can_frame *f, uint64_t stamp_us, int except)
{
    char text[SOCKETCAND_FRAME_MAX];
    size_t len = socketcand_format_frame(text, sizeof text, f, stamp_us);
    if (len == 0)
        return;
    int64_t now = monotonic_ns();
    for (int i = 0; i < t->max_clients; i++) {
        tcp_client *c = &t->clients[i];
        if (c->fd < 0 || c->dead || c->state != C_RAW || c->bus != bus || i == except)
            continue;
        if (except >= 0 ? client_push_relayed(t, c, text, len, now) : client_push(t, c, text, len, now))
            t->st.frames_queued++;
    }
}

void tcp_server_flush(tcp_server *t, int64_t now_ns)
{
    for (int i = 0; i < t->max_clients; i++) {
        tcp_client *c = &t->clients[i];
        if (c->fd >= 0 && c->q_len > 0 && !c->blocked)
            client_flush(c, now_ns);
    }
    for (int i = 0; i < t->max_clients; i++)
        if (t->clients[i].fd >= 0 && t->clients[i].dead)
            client_close(t, &t->clients[i]);
}

int64_t tcp_server_next_wake(const tcp_server *t)
{
    int64_t wake = -1;
    for (int i = 0; i < t->max_clients; i++) {
        const tcp_client *c = &t->clients[i];
        if (c->fd < 0)
            continue;
        int64_t at[3] = {c->q_len > 0 ? c->hold_until : 0, c->open_by, c->msg_by};
        for (int j = 0; j < 3; j++)
            if (at[j] != 0 && (wake < 0 || at[j] < wake))
                wake = at[j];
    }
    return wake;
}

int tcp_server_pending(const tcp_server *t)
{
    for (int i = 0; i < t->max_clients; i++)
        if (t->clients[i].fd >= 0 && t->clients[i].q_len > 0)
            return 1;
    return 0;
}

int tcp_server_client_bus(const tcp_server *t, int slot)
{
    if (slot < 0 || slot >= t->max_clients)
        return -1;
    const tcp_client *c = &t->clients[slot];
    return c->fd >= 0 && (c->state == C_OPEN || c->state == C_RAW) ? c->bus : -1;
}

const tcp_stats *tcp_server_stats(const tcp_server *t) { return &t->st; }

void tcp_server_close(tcp_server *t)
{
    if (t == NULL)
        return;
    for (int i = 0; i < t->max_clients; i++) {
        client_close(t, &t->clients[i]);
        free(t->clients[i].q);
    }
    close(t->listen_fd);
    free(t->clients);
    free(t->pfd_slot);
    free(t);
}

/* ---- as a serve transport ------------------------------------------------- */

static size_t tcp_max_fds(const void *impl) { return tcp_server_max_fds(impl); }

static size_t tcp_pollfds(void *impl, struct pollfd *fds, int64_t now_ns, int64_t *wake_ns)
{
    size_t n = tcp_server_pollfds(impl, fds, now_ns);
    *wake_ns = tcp_server_next_wake(impl);
    return n;
}

static void tcp_handle(void *impl, const struct pollfd *fds, size_t n, int64_t now_ns,
                       serve_rx_fn fn, void *ctx)
{
    tcp_server_handle(impl, fds, n, now_ns, fn, ctx);
    tcp_server_flush(impl, now_ns); /* replies and relayed frames go out at once */
}

static void tcp_send(void *impl, int bus, const omni_can_frame *f, uint64_t stamp_us, int except)
{
    tcp_server_send(impl, bus, f, stamp_us, except);
}

static void tcp_flush(void *impl, int64_t now_ns) { tcp_server_flush(impl, now_ns); }

static int tcp_pending(const void *impl) { return tcp_server_pending(impl); }

static void tcp_describe(const void *impl, char *buf, size_t size)
{
    const tcp_server *t = impl;
    int n = snprintf(buf, size, "listening on tcp %s bus%s %s", t->address, t->bus_count > 1 ? "es" : "",
                     t->bus[0]);
    for (int b = 1; b < t->bus_count && n >= 0 && (size_t)n < size; b++)
        n += snprintf(buf + n, size - (size_t)n, ",%s", t->bus[b]);
}

static void tcp_print_stats(const void *impl, FILE *out)
{
    const tcp_stats *t = tcp_server_stats(impl);
    fprintf(out,
            "omnisim serve: tcp accepted=%llu refused=%llu max_concurrent=%llu "
            "frames_in=%llu garbage_bytes=%llu overlong=%llu unknown_commands=%llu "
            "bad_frames=%llu not_open=%llu bad_bus=%llu closed_mid_message=%llu "
            "queued=%llu dropped=%llu open_timeouts=%llu message_timeouts=%llu "
            "evicted=%llu\n",
            (unsigned long long)t->accepted, (unsigned long long)t->refused,
            (unsigned long long)t->max_concurrent, (unsigned long long)t->frames_in,
            (unsigned long long)t->garbage_bytes, (unsigned long long)t->overlong,
            (unsigned long long)t->unknown_commands, (unsigned long long)t->bad_frames,
            (unsigned long long)t->not_open, (unsigned long long)t->bad_bus,
            (unsigned long long)t->closed_mid_message,
            (unsigned long long)t->frames_queued, (unsigned long long)t->dropped,
            (unsigned long long)t->open_timeouts, (unsigned long long)t->message_timeouts,
            (unsigned long long)t->evicted);
}

static void tcp_close(void *impl) { tcp_server_close(impl); }

static const serve_transport_ops tcp_ops = {
    .name = "tcp",
    .max_fds = tcp_max_fds,
    .pollfds = tcp_pollfds,
    .handle = tcp_handle,
    .send = tcp_send,
    .relay = tcp_send, /* to every client of the bus but the sender: they are the other nodes */
    .flush = tcp_flush,
    .pending = tcp_pending,
    .describe = tcp_describe,
    .lost = NULL,
    .print_stats = tcp_print_stats,
    .close = tcp_close,
};

int serve_transport_tcp(serve_transport *t, const char *spec, const char *const *buses, int bus_count,
                        const tcp_limits *lim, char *err, size_t err_size)
{
    t->impl = tcp_server_open(spec, buses, bus_count, lim, err, err_size);
    if (t->impl != NULL && tcp_server_exposed(t->impl))
        fprintf(stderr,
                "omnisim serve: warning: --tcp %s listens on %s: the simulator is reachable "
                "from the network, with no authentication (use 127.0.0.1 or [::1] to keep "
                "it to this machine)\n",
                spec, tcp_server_address(t->impl));
    t->ops = t->impl != NULL ? &tcp_ops : NULL;
    return t->impl != NULL ? 0 : -1;
}

/* SPDX-License-Identifier: MIT */
/* The transports of `omnisim serve`: how CAN frames reach the simulated nodes
 * and leave them. One interface (poll descriptors, read frames, send, flush),
 * two implementations behind it: TCP (socketcand's rawmode, many clients on
 * each of one or more simulated buses, all on one port) and SocketCAN
 * interfaces (vcan or real adapters, one per bus). A transport's buses are
 * numbered from 0: a team's robot k is on bus k. */
#ifndef OMNISIM_CLI_SERVE_TRANSPORT_H
#define OMNISIM_CLI_SERVE_TRANSPORT_H

#include <poll.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include <omnisim/can.h>

/* A frame arrived from a transport on bus (0-based). source: the TCP
 * client's slot, -1 otherwise. */
typedef void (*serve_rx_fn)(void *ctx, const omni_can_frame *f, int bus, int source);

/* ---- the interface ------------------------------------------------------- */

typedef struct {
    const char *name; /* "tcp", "socketcan" */
    /* How many pollfds pollfds() may add. */
    size_t (*max_fds)(const void *impl);
    /* Adds the descriptors to wait on; *wake_ns: the earliest time the
     * transport wants to be called again without I/O, or -1. */
    size_t (*pollfds)(void *impl, struct pollfd *fds, int64_t now_ns, int64_t *wake_ns);
    /* Handles what poll() reported for those descriptors: frames go to fn. */
    void (*handle)(void *impl, const struct pollfd *fds, size_t n, int64_t now_ns,
                   serve_rx_fn fn, void *ctx);
    /* Sends a frame of the node's to bus (every peer of it but except, -1: all). */
    void (*send)(void *impl, int bus, const omni_can_frame *f, uint64_t stamp_us, int except);
    /* A frame from peer source on bus, passed on to that bus's other peers as
     * a bus would (NULL where the bus itself does it, as SocketCAN's). */
    void (*relay)(void *impl, int bus, const omni_can_frame *f, uint64_t stamp_us, int source);
    /* Writes what is queued, as far as the peers take it (NULL: nothing queues). */
    void (*flush)(void *impl, int64_t now_ns);
    /* 1 while something is still queued (NULL: never). */
    int (*pending)(const void *impl);
    /* "tcp 127.0.0.1:29536 bus can0" ("buses can0,can1"), for the start-up line. */
    void (*describe)(const void *impl, char *buf, size_t size);
    /* 1 once the transport can no longer work (an interface was removed):
     * the session stops with exit status 1 (NULL: never). */
    int (*lost)(const void *impl);
    /* The counters, one "omnisim serve: NAME key=value ..." line. */
    void (*print_stats)(const void *impl, FILE *out);
    void (*close)(void *impl);
} serve_transport_ops;

typedef struct {
    const serve_transport_ops *ops;
    void *impl;
} serve_transport;

typedef struct tcp_limits tcp_limits;

/* The TCP transport on "[HOST:]PORT" with bus_count buses named buses[]
 * (see tcp_server_open); warns on stderr when the address is not a loopback one. */
int serve_transport_tcp(serve_transport *t, const char *spec, const char *const *buses, int bus_count,
                        const tcp_limits *lim, char *err, size_t err_size);
/* The SocketCAN transport on count interfaces, bus k on ifaces[k] (see socketcan_open). */
int serve_transport_socketcan(serve_transport *t, const char *const *ifaces, int count, char *err,
                              size_t err_size);
/* Closes the transport (safe on one that never opened). */
static inline void serve_transport_close(serve_transport *t)
{
    if (t->ops != NULL)
        t->ops->close(t->impl);
    t->ops = NULL;
    t->impl = NULL;
}

/* ---- TCP: socketcand rawmode -------------------------------------------- */

typedef struct tcp_server tcp_server;

/* What one client may hold: a slot, a queue, time. */
struct tcp_limits {
    int max_clients;          /* slots */
    size_t queue_bytes;       /* output queue per client */
    int64_t open_timeout_ns;  /* from connect to < open BUS >; 0: no limit */
    int64_t message_timeout_ns; /* from a message's '<' to its '>'; 0: no limit */
};

typedef struct {
    uint64_t accepted, refused, max_concurrent, closed_mid_message;
    uint64_t garbage_bytes;   /* bytes outside < ... > */
    uint64_t overlong;        /* messages longer than the limit */
    uint64_t unknown_commands;
    uint64_t bad_frames;      /* < send > that did not parse */
    uint64_t not_open;        /* < send > before < open > */
    uint64_t bad_bus;         /* < open > of a bus not served, or a second < open > */
    uint64_t frames_in;       /* well-formed < send > */
    uint64_t frames_queued;   /* frames queued to clients */
    uint64_t dropped;         /* frames or replies a full queue did not take */
    uint64_t open_timeouts;   /* closed: no < open BUS > in time */
    uint64_t message_timeouts; /* closed: a message not finished in time */
    uint64_t evicted;         /* closed to make room: oldest not in rawmode, all slots taken */
} tcp_stats;

#define TCP_MAX_BUSES 8
#define TCP_BUS_NAME_MAX 64 /* bytes of a bus name, its '\0' included */

/* Listens on "[HOST:]PORT" (HOST default 127.0.0.1, "[::1]:PORT" for IPv6;
 * PORT 0 picks a free one). buses: the bus_count (1..TCP_MAX_BUSES) distinct
 * names < open > accepts; a client is a node on the one it opened, and the
 * slots, queues and limits are the server's, shared by all buses. When every slot
 * is taken, a newcomer takes the slot of the oldest client not in rawmode
 * (closed, counted as evicted), or is refused if all are in rawmode.
 * Returns NULL with a message in err. */
tcp_server *tcp_server_open(const char *spec, const char *const *buses, int bus_count,
                            const tcp_limits *lim, char *err, size_t err_size);
/* "HOST:PORT" actually bound. */
const char *tcp_server_address(const tcp_server *t);
/* 1 if it listens on an address that is not loopback (0.0.0.0, [::], a LAN address). */
int tcp_server_exposed(const tcp_server *t);
/* Adds the server's descriptors to fds (room for tcp_server_max_fds()). */
size_t tcp_server_max_fds(const tcp_server *t);
size_t tcp_server_pollfds(tcp_server *t, struct pollfd *fds, int64_t now_ns);
/* Handles what poll() reported for the descriptors tcp_server_pollfds() added. */
void tcp_server_handle(tcp_server *t, const struct pollfd *fds, size_t n, int64_t now_ns,
                       serve_rx_fn fn, void *ctx);
/* Queues a frame for every client in rawmode on bus (0-based) except slot
 * `except` (-1: all of them). */
void tcp_server_send(tcp_server *t, int bus, const omni_can_frame *f, uint64_t stamp_us, int except);
/* The bus (0-based) client slot opened, or -1. */
int tcp_server_client_bus(const tcp_server *t, int slot);
/* Writes what the clients' queues hold, as far as their sockets take it. */
void tcp_server_flush(tcp_server *t, int64_t now_ns);
/* Earliest time a held client becomes writable or a client's time limit
 * ends (tcp_server_pollfds closes those), or -1. */
int64_t tcp_server_next_wake(const tcp_server *t);
/* 1 if some client still has queued bytes. */
int tcp_server_pending(const tcp_server *t);
const tcp_stats *tcp_server_stats(const tcp_server *t);
void tcp_server_close(tcp_server *t);

/* ---- SocketCAN ---------------------------------------------------------- */

typedef struct socketcan socketcan;

#define SOCKETCAN_MAX_BUSES 8

typedef struct {
    uint64_t frames_in, frames_out, rtr_in, dropped, read_errors, ignored;
    uint64_t link_downs;      /* times the interface was found down */
} socketcan_stats;

socketcan *socketcan_open(const char *iface, char *err, size_t err_size);
int socketcan_fd(const socketcan *c);
/* Reads what is waiting (bounded per call); frames go to fn as bus's. */
void socketcan_handle(socketcan *c, short revents, int bus, serve_rx_fn fn, void *ctx);
/* Sends a frame; a full transmit queue drops it (counted). While the
 * interface is down (ENETDOWN) frames are dropped and counted; the change
 * both ways is told once on stderr. */
void socketcan_send(socketcan *c, const omni_can_frame *f);
/* 1 once the interface is gone (removed: ENODEV, ENXIO); it never comes back
 * to this socket. */
int socketcan_lost(const socketcan *c);
const socketcan_stats *socketcan_get_stats(const socketcan *c);
void socketcan_close(socketcan *c);

#endif

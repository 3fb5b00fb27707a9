/* The transports and recorders behind `omnisim serve` (internal to the CLI). */
#ifndef OMNISIM_CLI_SERVE_IO_H
#define OMNISIM_CLI_SERVE_IO_H

#include <poll.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include <omnisim/can.h>

/* A frame arrived from a transport. source: the TCP client's slot, -1 otherwise. */
typedef void (*serve_rx_fn)(void *ctx, const omni_can_frame *f, int source);

/* Wall-clock time, CLOCK_MONOTONIC, ns. */
int64_t serve_now_ns(void);

/* ---- DBC ---------------------------------------------------------------- */

/* Writes the DBC file of the profile for node (the shipped omnisim.dbc is node 1). */
void can_dbc_write(FILE *out, unsigned node);

/* ---- candump log -------------------------------------------------------- */

typedef struct {
    FILE *f;
    char iface[64];
    uint64_t lines;
} candump_log;

/* Opens path for writing (truncates). Returns 0, or -1 with a message in err. */
int candump_log_open(candump_log *log, const char *path, const char *iface, char *err,
                     size_t err_size);
/* One line: "(SECONDS.MICROSECONDS) IFACE ID#DATA", stamp in microseconds. */
void candump_log_frame(candump_log *log, const omni_can_frame *f, uint64_t stamp_us);
/* Formats "ID#DATA" (candump's compact form) into buf (at least 32 bytes). */
void candump_format(char *buf, size_t size, const omni_can_frame *f);
/* Flushes and closes; returns 0, or -1 if a write failed. */
int candump_log_close(candump_log *log);

/* ---- TCP: socketcand rawmode -------------------------------------------- */

typedef struct tcp_server tcp_server;

typedef struct {
    uint64_t accepted, refused, max_concurrent, closed_mid_message;
    uint64_t garbage_bytes;   /* bytes outside < ... > */
    uint64_t overlong;        /* messages longer than the limit */
    uint64_t unknown_commands;
    uint64_t bad_frames;      /* < send > that did not parse */
    uint64_t not_open;        /* < send > before < open > */
    uint64_t bad_bus;         /* < open > of another bus */
    uint64_t frames_in;       /* well-formed < send > */
    uint64_t frames_queued;   /* frames queued to clients */
    uint64_t dropped;         /* frames or replies a full queue did not take */
} tcp_stats;

/* Listens on "[HOST:]PORT" (HOST default 127.0.0.1, "[::1]:PORT" for IPv6;
 * PORT 0 picks a free one). bus: the name < open > accepts. Returns NULL with
 * a message in err. */
tcp_server *tcp_server_open(const char *spec, const char *bus, int max_clients,
                            size_t queue_bytes, char *err, size_t err_size);
/* "HOST:PORT" actually bound. */
const char *tcp_server_address(const tcp_server *t);
/* Adds the server's descriptors to fds (room for tcp_server_max_fds()). */
size_t tcp_server_max_fds(const tcp_server *t);
size_t tcp_server_pollfds(tcp_server *t, struct pollfd *fds, int64_t now_ns);
/* Handles what poll() reported for the descriptors tcp_server_pollfds() added. */
void tcp_server_handle(tcp_server *t, const struct pollfd *fds, size_t n, int64_t now_ns,
                       serve_rx_fn fn, void *ctx);
/* Queues a frame for every client in rawmode except slot `except` (-1: all). */
void tcp_server_send(tcp_server *t, const omni_can_frame *f, uint64_t stamp_us, int except);
/* Writes what the clients' queues hold, as far as their sockets take it. */
void tcp_server_flush(tcp_server *t, int64_t now_ns);
/* Earliest time a held client becomes writable, or -1. */
int64_t tcp_server_next_wake(const tcp_server *t);
/* 1 if some client still has queued bytes. */
int tcp_server_pending(const tcp_server *t);
const tcp_stats *tcp_server_stats(const tcp_server *t);
void tcp_server_close(tcp_server *t);

/* ---- SocketCAN ---------------------------------------------------------- */

typedef struct socketcan socketcan;

typedef struct {
    uint64_t frames_in, frames_out, rtr_in, dropped, read_errors, ignored;
} socketcan_stats;

socketcan *socketcan_open(const char *iface, char *err, size_t err_size);
int socketcan_fd(const socketcan *c);
/* Reads what is waiting (bounded per call). */
void socketcan_handle(socketcan *c, short revents, serve_rx_fn fn, void *ctx);
/* Sends a frame; a full transmit queue drops it (counted). */
void socketcan_send(socketcan *c, const omni_can_frame *f);
const socketcan_stats *socketcan_get_stats(const socketcan *c);
void socketcan_close(socketcan *c);

#endif

/* SPDX-License-Identifier: MIT */
/*
 * What the `omnisim serve` benchmarks share (bench_client.c): the clock, the
 * server as a child process on 127.0.0.1 (its port, its stderr summary) and
 * a raw socketcand client (the greeting and rawmode, sending, reading).
 */
#ifndef OMNISIM_BENCH_CLIENT_H
#define OMNISIM_BENCH_CLIENT_H

#include <stddef.h>
#include <sys/types.h>

/* Once, from main: the program's name (for die), the omnisim binary and the scenario. */
void bench_init(const char *prog, const char *cli, const char *ini);

void sleep_us(long us);
double now_s(void); /* monotonic, in seconds */
void die(const char *what); /* "PROG: WHAT" on stderr, exit status 1 */
int cmp_double(const void *a, const void *b); /* for qsort, ascending */

/* ---- the server -------------------------------------------------------- */

typedef struct {
    pid_t pid;
    int port;
    char err_path[64];
    char summary[16384]; /* its stderr, once it has exited */
} server;

/* Starts `omnisim serve INI --tcp 127.0.0.1:0 EXTRA...` (extra: up to 26
 * arguments, NULL-terminated) with its stderr in a file and waits up to 10 s
 * for its "listening" line. 0 when it listens (s->port), -1 when it exited
 * first (its stderr in s->summary); dies when it does neither. */
int server_start(server *s, const char *const *extra);

/* Sends it sig (nothing when 0), waits for it to exit and reads its stderr
 * into s->summary. */
void server_stop(server *s, int sig);

/* The number after " KEY=" in the summary; NAN if there is none. */
double summary_value(const server *s, const char *key);

/* ---- the client: socketcand rawmode ------------------------------------ */

typedef struct {
    int fd;
    char buf[1 << 17]; /* what came and is not taken yet, '\0'-terminated */
    size_t len;
    int drop_when_full; /* read_some on a full buffer: empties it (1) or dies (0) */
} conn;

void send_all(conn *c, const char *text, size_t len);
void send_str(conn *c, const char *text);

/* One poll and one recv, appended to c->buf; 0 on timeout. */
int read_some(conn *c, int timeout_ms);

/* Reads until text has come (10 s at most), then empties the buffer. */
void expect_text(conn *c, const char *text);

/* Clears *c, connects to the server's port (TCP_NODELAY), opens can0 in
 * rawmode and then sleeps 60 ms. */
void handshake(conn *c, int port);

#endif

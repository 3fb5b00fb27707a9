/* SPDX-License-Identifier: MIT */
/* What the serve suites share: the built CLI's `omnisim serve` as a child
 * process on loopback, and a socketcand client that speaks to it. */
#ifndef OMNISIM_TEST_SERVE_CLIENT_H
#define OMNISIM_TEST_SERVE_CLIENT_H

#include <stddef.h>
#include <sys/types.h>

/* CLOCK_MONOTONIC in seconds; a sleep of ms milliseconds. */
double now_s(void);
void sleep_ms(int ms);

/* ---- the server process ---- */

typedef struct {
    pid_t pid;
    int port;
    char err_path[64];
    char summary[16384];
    int status;
} server;

/* Starts `omnisim serve paper_fig5.ini --tcp 127.0.0.1:0 EXTRA...` (extra: NULL-terminated,
 * or NULL) and waits for its "listening" line; the port it took in s->port. */
void server_start(server *s, const char *const *extra);
/* The same with scenarios/NAME. */
void server_start_scenario(server *s, const char *name, const char *const *extra);

/* Waits for the server to exit (after sig, if not 0), reads its summary. */
void server_stop(server *s, int sig);

/* The value of "key=" in the summary line that starts with "omnisim serve: group". */
double summary_value(const server *s, const char *group, const char *key);

/* ---- a socketcand client ---- */

typedef struct {
    int fd;
    char buf[1 << 16];
    size_t len;
} client;

/* Set: the next clients connect with a 4 KiB receive buffer (a stuck client
 * whose kernel buffer fills soon). */
extern int client_small_rcvbuf;

/* Connects to the loopback port; 0, or -1 if refused. */
int client_connect(client *c, int port);
void client_send(client *c, const char *text);
/* Reads what arrives within timeout; returns bytes read, 0 on timeout, -1 at EOF. */
ssize_t client_read(client *c, double timeout);
/* Reads until text appears (then drops everything up to and with it); 1 if it did. */
int client_expect(client *c, const char *text, double timeout);
/* Exactly one message in the next read (hi and ok travel alone). */
void client_expect_alone(client *c, const char *text);
/* Connects, then < open can0 > and < rawmode >, each answered alone. */
void client_handshake(client *c, int port);
void client_close(client *c);

#endif

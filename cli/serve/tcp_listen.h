/* SPDX-License-Identifier: MIT */
/* The TCP server's listening socket: "[HOST:]PORT" parsed, bound and named. */
#ifndef OMNISIM_CLI_SERVE_TCP_LISTEN_H
#define OMNISIM_CLI_SERVE_TCP_LISTEN_H

#include <stddef.h>

/* O_NONBLOCK on fd; 0, or -1 with errno. */
int tcp_set_nonblocking(int fd);

/* "[HOST:]PORT" into host and port (HOST default 127.0.0.1; "[::1]:PORT" for
 * IPv6; PORT 0 to 65535). Returns 0, or -1 with "OPTION SPEC: ..." in err (option: "--tcp"). */
int tcp_parse_listen_spec(const char *option, const char *spec, char *host, size_t host_size, const char **port,
                          char *err, size_t err_size);

/* A non-blocking listening socket on host:port, or -1 with a message in err. */
int tcp_listen_on(const char *option, const char *spec, const char *host, const char *port, char *err, size_t err_size);

/* "HOST:PORT" (or "[HOST]:PORT") that fd is bound to. */
void tcp_bound_address(int fd, char *out, size_t out_size);

#endif

/* SPDX-License-Identifier: MIT */
/* The TCP server's listening socket (tcp_listen.h). */
#include "serve/tcp_listen.h"

#include <errno.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <stdio.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include "util/parse.h"

int tcp_set_nonblocking(int fd)
{
    int fl = fcntl(fd, F_GETFL, 0);
    return fl < 0 ? -1 : fcntl(fd, F_SETFL, fl | O_NONBLOCK);
}

/* "[HOST:]PORT" into host and port (HOST default 127.0.0.1; "[::1]:PORT"). */
int tcp_parse_listen_spec(const char *option, const char *spec, char *host, size_t host_size, const char **port,
                             char *err, size_t err_size)
{
    snprintf(host, host_size, "127.0.0.1");
    *port = spec;
    const char *colon = strrchr(spec, ':');
    if (colon != NULL) {
        size_t len = (size_t)(colon - spec);
        const char *h = spec;
        if (len >= 2 && h[0] == '[' && h[len - 1] == ']') {
            h++;
            len -= 2;
        }
        if (len == 0 || len >= host_size) {
            snprintf(err, err_size, "%s %s: bad host", option, spec);
            return -1;
        }
        memcpy(host, h, len);
        host[len] = '\0';
        *port = colon + 1;
    }
    long pn;
    if (**port == '\0' || parse_long(*port, 0, 65535, &pn) != 0) {
        snprintf(err, err_size, "%s %s: bad port", option, spec);
        return -1;
    }
    return 0;
}

/* A non-blocking listening socket on host:port, or -1 with a message in err. */
int tcp_listen_on(const char *option, const char *spec, const char *host, const char *port, char *err,
                     size_t err_size)
{
    struct addrinfo hints, *res = NULL;
    memset(&hints, 0, sizeof hints);
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_STREAM;
    hints.ai_flags = AI_PASSIVE | AI_NUMERICSERV;
    int gai = getaddrinfo(host, port, &hints, &res);
    if (gai != 0) {
        snprintf(err, err_size, "%s %s: %s", option, spec, gai_strerror(gai));
        return -1;
    }
    int fd = -1;
    int saved = 0;
    for (struct addrinfo *ai = res; ai != NULL; ai = ai->ai_next) {
        fd = socket(ai->ai_family, ai->ai_socktype, ai->ai_protocol);
        if (fd < 0) {
            saved = errno;
            continue;
        }
        int one = 1;
        setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
        if (bind(fd, ai->ai_addr, ai->ai_addrlen) == 0 && listen(fd, 64) == 0 &&
            tcp_set_nonblocking(fd) == 0)
            break;
        saved = errno;
        close(fd);
        fd = -1;
    }
    freeaddrinfo(res);
    if (fd < 0)
        snprintf(err, err_size, "%s %s: %s", option, spec, strerror(saved));
    return fd;
}

/* "HOST:PORT" (or "[HOST]:PORT") that fd is bound to. */
void tcp_bound_address(int fd, char *out, size_t out_size)
{
    struct sockaddr_storage sa;
    socklen_t sl = sizeof sa;
    char hbuf[128] = "?", pbuf[16] = "?";
    memset(&sa, 0, sizeof sa);
    if (getsockname(fd, (struct sockaddr *)&sa, &sl) == 0)
        getnameinfo((struct sockaddr *)&sa, sl, hbuf, sizeof hbuf, pbuf, sizeof pbuf,
                    NI_NUMERICHOST | NI_NUMERICSERV);
    snprintf(out, out_size, sa.ss_family == AF_INET6 ? "[%s]:%s" : "%s:%s", hbuf, pbuf);
}


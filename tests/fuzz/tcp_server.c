/* SPDX-License-Identifier: MIT */
/* The TCP server's message handling, through a real loopback connection: one
 * client per input connects, sends the input and half-closes; the server reads,
 * answers and relays each frame it accepts back to the bus (as serve does),
 * until it has closed the connection. The client reads every answer. */
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include "fuzz_util.h"
#include "serve/transport.h"
#include "util/clock.h"

#define MAX_CLIENTS 4
#define QUEUE_BYTES 4096

static tcp_server *server;
static struct sockaddr_in address;
static uint64_t frames;

static void on_frame(void *ctx, const omni_can_frame *f, int bus, int source)
{
    tcp_server *t = ctx;
    if (f->dlc > 8)
        abort();
    frames++;
    tcp_server_send(t, bus, f, frames, source); /* to the others */
    tcp_server_send(t, bus, f, frames, -1);     /* and a node's answer to all */
}

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    char err[256];
    /* no time limits: an input is one burst, and wall time must not decide what happens */
    const tcp_limits limits = {MAX_CLIENTS, QUEUE_BYTES, 0, 0};
    static const char *const buses[2] = {"can0", "can1"};
    server = tcp_server_open("127.0.0.1:0", buses, 2, &limits, err, sizeof err);
    if (server == NULL)
        return 1;
    const char *a = tcp_server_address(server); /* "127.0.0.1:PORT" */
    const char *colon = strrchr(a, ':');
    memset(&address, 0, sizeof address);
    address.sin_family = AF_INET;
    address.sin_port = htons((uint16_t)atoi(colon + 1));
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    return 0;
}

/* One round of the server's poll loop, without waiting. */
static void server_round(void)
{
    struct pollfd fds[MAX_CLIENTS + 1];
    int64_t now = monotonic_ns();
    size_t n = tcp_server_pollfds(server, fds, now);
    if (poll(fds, n, 0) < 0)
        return;
    tcp_server_handle(server, fds, n, now, on_frame, server);
    tcp_server_flush(server, now);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (server == NULL || size > 65536)
        return 0;
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    if (fd < 0)
        return 0;
    if (connect(fd, (const struct sockaddr *)&address, sizeof address) != 0) {
        close(fd);
        return 0;
    }
    size_t sent = 0;
    int closed = 0, half_closed = 0;
    char buf[4096];
    for (int round = 0; round < 10000 && !closed; round++) {
        if (sent < size) {
            ssize_t w = send(fd, data + sent, size - sent, MSG_DONTWAIT | MSG_NOSIGNAL);
            if (w > 0)
                sent += (size_t)w;
        } else if (!half_closed) {
            shutdown(fd, SHUT_WR);
            half_closed = 1;
        }
        server_round();
        for (;;) {
            ssize_t r = recv(fd, buf, sizeof buf, MSG_DONTWAIT);
            if (r == 0)
                closed = 1;
            if (r <= 0)
                break;
        }
    }
    close(fd);
    server_round(); /* the slot freed */
    return 0;
}

/* SPDX-License-Identifier: MIT */
/* The live view's HTTP server (cli/view/http.c on libmicrohttpd), through a real loopback
 * connection: one client per input connects, sends the input, half-closes and reads what comes
 * back until the server closes (an /events stream ends: the feed has ended). The server and its
 * feed, with a few samples published, live across inputs, as in serve. */
#include <arpa/inet.h>
#include <netinet/in.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include "fuzz_util.h"
#include "view/http.h"

static view_feed feed;
static view_server *server;
static struct sockaddr_in address;
static const char info[] = "{\"mode\": \"live\"}";
static const char scenario_json[] = "{\"path\": \"fuzz.ini\", \"parameters\": {}}";

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    if (view_feed_init(&feed, 3) != 0)
        abort();
    view_sample s;
    memset(&s, 0, sizeof s);
    for (int k = 0; k < 40; k++) {
        s.t = 0.001 * k;
        s.pose[0] = 0.01 * k;
        view_feed_publish(&feed, &s);
    }
    view_feed_end(&feed); /* streams send the samples and end: an input is one exchange */
    char err[256];
    const view_config cfg = {"--http", "127.0.0.1:0", 4, info, scenario_json, "t,x\n0,0\n", 8, &feed, 100};
    server = view_server_start(&cfg, err, sizeof err);
    if (server == NULL)
        return 1;
    char where[128];
    view_server_address(server, where, sizeof where);
    memset(&address, 0, sizeof address);
    address.sin_family = AF_INET;
    address.sin_port = htons((uint16_t)atoi(strrchr(where, ':') + 1));
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    if (fd < 0)
        return 0;
    struct timeval tv = {2, 0}; /* a reply comes at once, or the server holds the connection */
    setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    if (connect(fd, (struct sockaddr *)&address, sizeof address) != 0) {
        close(fd);
        return 0;
    }
    for (size_t sent = 0; sent < size;) {
        ssize_t n = send(fd, data + sent, size - sent, MSG_NOSIGNAL);
        if (n <= 0)
            break;
        sent += (size_t)n;
    }
    shutdown(fd, SHUT_WR);
    char buf[65536];
    while (recv(fd, buf, sizeof buf, 0) > 0)
        ;
    close(fd);
    return 0;
}

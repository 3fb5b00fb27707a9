/* SPDX-License-Identifier: MIT */
/* The `omnisim serve` process and the socketcand client of the serve benchmarks (bench_client.h). */
#include "bench_client.h"

#include <math.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

static const char *prog = "omnisim-bench", *cli, *ini;

void bench_init(const char *prog_name, const char *cli_path, const char *ini_path)
{
    prog = prog_name;
    cli = cli_path;
    ini = ini_path;
}

void sleep_us(long us)
{
    struct timespec ts = {us / 1000000, (us % 1000000) * 1000};
    nanosleep(&ts, NULL);
}

double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

void die(const char *what)
{
    fprintf(stderr, "%s: %s\n", prog, what);
    exit(1);
}

int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

/* ---- the server -------------------------------------------------------- */

static void read_summary(server *s)
{
    FILE *f = fopen(s->err_path, "r");
    size_t n = f != NULL ? fread(s->summary, 1, sizeof s->summary - 1, f) : 0;
    s->summary[n] = '\0';
    if (f != NULL)
        fclose(f);
    unlink(s->err_path);
}

int server_start(server *s, const char *const *extra)
{
    memset(s, 0, sizeof *s);
    snprintf(s->err_path, sizeof s->err_path, "/tmp/omnisim-bench-XXXXXX");
    int fd = mkstemp(s->err_path);
    if (fd < 0)
        die("mkstemp");
    const char *argv[32] = {cli, "serve", ini, "--tcp", "127.0.0.1:0"};
    int argc = 5;
    for (int i = 0; extra[i] != NULL && argc < 31; i++)
        argv[argc++] = extra[i];
    argv[argc] = NULL;
    s->pid = fork();
    if (s->pid < 0)
        die("fork");
    if (s->pid == 0) {
        dup2(fd, 2);
        execv(argv[0], (char *const *)argv);
        _exit(127);
    }
    close(fd);
    for (int i = 0; i < 1000 && s->port == 0; i++) {
        FILE *f = fopen(s->err_path, "r");
        char line[512];
        while (f != NULL && fgets(line, sizeof line, f) != NULL) {
            const char *p = strstr(line, "listening on tcp 127.0.0.1:");
            if (p != NULL)
                s->port = atoi(p + strlen("listening on tcp 127.0.0.1:"));
        }
        if (f != NULL)
            fclose(f);
        if (s->port != 0)
            break;
        int st;
        if (waitpid(s->pid, &st, WNOHANG) == s->pid) {
            read_summary(s);
            return -1;
        }
        sleep_us(10000);
    }
    if (s->port == 0)
        die("serve did not start");
    return 0;
}

void server_stop(server *s, int sig)
{
    if (sig)
        kill(s->pid, sig);
    int st;
    waitpid(s->pid, &st, 0);
    read_summary(s);
}

double summary_value(const server *s, const char *key)
{
    char pat[64];
    snprintf(pat, sizeof pat, " %s=", key);
    const char *p = strstr(s->summary, pat);
    return p != NULL ? atof(p + strlen(pat)) : (double)NAN;
}

/* ---- the client: socketcand rawmode ------------------------------------ */

void send_all(conn *c, const char *text, size_t len)
{
    size_t off = 0;
    while (off < len) {
        ssize_t w = send(c->fd, text + off, len - off, MSG_NOSIGNAL);
        if (w <= 0)
            die("send");
        off += (size_t)w;
    }
}

void send_str(conn *c, const char *text) { send_all(c, text, strlen(text)); }

int read_some(conn *c, int timeout_ms)
{
    struct pollfd p = {c->fd, POLLIN, 0};
    if (poll(&p, 1, timeout_ms) <= 0)
        return 0;
    if (c->len >= sizeof c->buf - 1) {
        if (!c->drop_when_full)
            die("receive buffer full (a message without '>')");
        c->len = 0;
    }
    ssize_t r = recv(c->fd, c->buf + c->len, sizeof c->buf - 1 - c->len, 0);
    if (r <= 0)
        die("connection closed");
    c->len += (size_t)r;
    c->buf[c->len] = '\0';
    return 1;
}

void expect_text(conn *c, const char *text)
{
    double end = now_s() + 10;
    while (strstr(c->buf, text) == NULL) {
        if (now_s() > end)
            die("timeout in the handshake");
        read_some(c, 100);
    }
    c->len = 0;
    c->buf[0] = '\0';
}

void handshake(conn *c, int port)
{
    memset(c, 0, sizeof *c);
    c->fd = socket(AF_INET, SOCK_STREAM, 0);
    struct sockaddr_in a;
    memset(&a, 0, sizeof a);
    a.sin_family = AF_INET;
    a.sin_port = htons((uint16_t)port);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (connect(c->fd, (struct sockaddr *)&a, sizeof a) != 0)
        die("connect");
    int one = 1;
    setsockopt(c->fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    expect_text(c, "< hi >");
    send_str(c, "< open can0 >");
    expect_text(c, "< ok >");
    send_str(c, "< rawmode >");
    expect_text(c, "< ok >");
    sleep_us(60000);
}

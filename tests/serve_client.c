/* SPDX-License-Identifier: MIT */
/* The `omnisim serve` process and socketcand clients of the serve suites (serve_client.h). */
#include "serve_client.h"

#include <errno.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "test_util.h"

double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

void sleep_ms(int ms)
{
    struct timespec ts = {ms / 1000, (long)(ms % 1000) * 1000000L};
    nanosleep(&ts, NULL);
}

/* ---- the server process --------------------------------------------------- */

/* Starts `omnisim serve paper_fig5.ini --tcp 127.0.0.1:0 EXTRA...` and waits for
 * its "listening" line. */
void server_start(server *s, const char *const *extra)
{
    server_start_scenario(s, "paper_fig5.ini", extra);
}

void server_start_scenario(server *s, const char *name, const char *const *extra)
{
    memset(s, 0, sizeof *s);
    snprintf(s->err_path, sizeof s->err_path, "/tmp/omnisim-serve-XXXXXX");
    int fd = mkstemp(s->err_path);
    ck_assert_int_ge(fd, 0);
    char ini[4096];
    snprintf(ini, sizeof ini, "%s/scenarios/%s", source_root(), name);
    const char *argv[40] = {cli_path(), "serve", ini, "--tcp", "127.0.0.1:0"};
    int argc = 5;
    for (int i = 0; extra != NULL && extra[i] != NULL && argc < 39; i++)
        argv[argc++] = extra[i];
    argv[argc] = NULL;
    s->pid = fork();
    ck_assert_int_ge(s->pid, 0);
    if (s->pid == 0) {
        dup2(fd, 2);
        int null = open("/dev/null", O_RDWR);
        dup2(null, 0);
        dup2(null, 1);
        execv(argv[0], (char *const *)argv);
        _exit(127);
    }
    close(fd);
    for (int i = 0; i < 1000 && s->port == 0; i++) {
        FILE *f = fopen(s->err_path, "r");
        if (f != NULL) {
            char line[512];
            while (fgets(line, sizeof line, f) != NULL) {
                const char *p = strstr(line, "listening on tcp 127.0.0.1:");
                if (p != NULL)
                    s->port = atoi(p + strlen("listening on tcp 127.0.0.1:"));
            }
            fclose(f);
        }
        if (s->port == 0) {
            int st;
            if (waitpid(s->pid, &st, WNOHANG) == s->pid)
                ck_abort_msg("serve exited at start");
            sleep_ms(10);
        }
    }
    ck_assert_msg(s->port > 0, "serve did not start listening");
}

/* Waits for the server to exit (after sig, if not 0), reads its summary. */
void server_stop(server *s, int sig)
{
    if (sig != 0)
        kill(s->pid, sig);
    int st = 0;
    double end = now_s() + 20;
    pid_t r = 0;
    while ((r = waitpid(s->pid, &st, WNOHANG)) == 0 && now_s() < end)
        sleep_ms(10);
    if (r != s->pid) {
        kill(s->pid, SIGKILL);
        waitpid(s->pid, &st, 0);
        ck_abort_msg("serve did not stop");
    }
    s->status = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    FILE *f = fopen(s->err_path, "r");
    ck_assert_ptr_nonnull(f);
    size_t n = fread(s->summary, 1, sizeof s->summary - 1, f);
    s->summary[n] = '\0';
    fclose(f);
    unlink(s->err_path);
}

/* The value of "key=" in the summary line that starts with "omnisim serve: group". */
double summary_value(const server *s, const char *group, const char *key)
{
    char head[64], pat[64];
    snprintf(head, sizeof head, "omnisim serve: %s ", group);
    snprintf(pat, sizeof pat, " %s=", key);
    const char *line = strstr(s->summary, head);
    ck_assert_msg(line != NULL, "no '%s' line in:\n" MSG_TEXT, group, s->summary);
    const char *eol = strchr(line, '\n');
    const char *p = strstr(line, pat);
    ck_assert_msg(p != NULL && (eol == NULL || p < eol), "no %s in:\n" MSG_TEXT, key, s->summary);
    return atof(p + strlen(pat));
}

/* ---- a socketcand client --------------------------------------------------- */

int client_small_rcvbuf = 0;

int client_connect(client *c, int port)
{
    memset(c, 0, sizeof *c);
    c->fd = socket(AF_INET, SOCK_STREAM, 0);
    ck_assert_int_ge(c->fd, 0);
    if (client_small_rcvbuf) { /* a stuck client whose kernel buffer fills soon */
        int sz = 4096;
        setsockopt(c->fd, SOL_SOCKET, SO_RCVBUF, &sz, sizeof sz);
    }
    struct sockaddr_in a;
    memset(&a, 0, sizeof a);
    a.sin_family = AF_INET;
    a.sin_port = htons((uint16_t)port);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (connect(c->fd, (struct sockaddr *)&a, sizeof a) != 0)
        return -1;
    int one = 1;
    setsockopt(c->fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    return 0;
}

void client_send(client *c, const char *text)
{
    size_t len = strlen(text), off = 0;
    while (off < len) {
        ssize_t w = send(c->fd, text + off, len - off, MSG_NOSIGNAL);
        ck_assert_msg(w > 0, "send: %s", strerror(errno));
        off += (size_t)w;
    }
}

/* Reads what arrives within timeout; returns bytes read, 0 on timeout, -1 at EOF. */
ssize_t client_read(client *c, double timeout)
{
    struct pollfd p = {c->fd, POLLIN, 0};
    if (poll(&p, 1, (int)(timeout * 1000)) <= 0)
        return 0;
    if (c->len >= sizeof c->buf - 1)
        c->len = 0; /* a test that reads a lot only scans */
    ssize_t r = recv(c->fd, c->buf + c->len, sizeof c->buf - 1 - c->len, 0);
    if (r <= 0)
        return -1;
    c->len += (size_t)r;
    c->buf[c->len] = '\0';
    return r;
}

/* Reads until text appears (then drops everything up to and with it); 1 if it did. */
int client_expect(client *c, const char *text, double timeout)
{
    double end = now_s() + timeout;
    for (;;) {
        c->buf[c->len] = '\0';
        char *p = strstr(c->buf, text);
        if (p != NULL) {
            size_t used = (size_t)(p - c->buf) + strlen(text);
            memmove(c->buf, c->buf + used, c->len - used);
            c->len -= used;
            return 1;
        }
        if (c->len > sizeof c->buf / 2) { /* keep the tail only */
            size_t keep = strlen(text);
            memmove(c->buf, c->buf + c->len - keep, keep);
            c->len = keep;
        }
        double left = end - now_s();
        if (left <= 0 || client_read(c, left) < 0)
            return 0;
    }
}

/* Exactly one message in the next read (hi and ok travel alone). */
void client_expect_alone(client *c, const char *text)
{
    c->len = 0;
    ck_assert_int_gt(client_read(c, 5.0), 0);
    ck_assert_str_eq(c->buf, text);
    c->len = 0;
}

void client_handshake(client *c, int port)
{
    ck_assert_int_eq(client_connect(c, port), 0);
    client_expect_alone(c, "< hi >");
    client_send(c, "< open can0 >");
    client_expect_alone(c, "< ok >");
    client_send(c, "< rawmode >");
    client_expect_alone(c, "< ok >");
}

void client_close(client *c)
{
    if (c->fd >= 0)
        close(c->fd);
    c->fd = -1;
}

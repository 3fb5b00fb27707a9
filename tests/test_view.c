/* SPDX-License-Identifier: MIT */
/* The live view (docs/view.md): /events against serve --csv with python-can driving in lockstep,
 * the rate in realtime, headless Chromium's screenshots of the live and replay pages
 * (tests/python/view_check.py); and hostile HTTP clients (headers too long, slow-loris, too many
 * connections and viewers) that are refused or time out while the simulation keeps its pace. */
#include <arpa/inet.h>
#include <errno.h>
#include <netinet/in.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include "serve_client.h"
#include "suites.h"
#include "test_util.h"
#include "view/http.h"

/* view_check.py MODE in the test venv (tests/python/venv.sh). */
static void python_check(const char *mode, const char *what)
{
    char args[8400];
    snprintf(args, sizeof args, "'%s' '%s' %s", cli_path(), source_root(), mode);
    expect_script_passed(run_venv_python("view_check.py", args, 600), what);
}

START_TEST(events_equal_the_csv_in_lockstep)
{
    python_check("lockstep", "/events against serve --csv with python-can");
}
END_TEST

START_TEST(events_rate_in_realtime)
{
    python_check("rate", "the live view's rate in realtime");
}
END_TEST

START_TEST(chromium_shows_the_robot_where_the_csv_has_it)
{
    python_check("browser", "headless Chromium on the live and replay pages");
}
END_TEST

/* ---- hostile clients ------------------------------------------------------------------- */

/* The live view's port, from the server's messages. */
static int http_port(const server *s)
{
    FILE *f = fopen(s->err_path, "r");
    ck_assert_ptr_nonnull(f);
    char line[512];
    int port = 0;
    while (port == 0 && fgets(line, sizeof line, f) != NULL) {
        const char *p = strstr(line, "live view on http://127.0.0.1:");
        if (p != NULL)
            port = atoi(p + strlen("live view on http://127.0.0.1:"));
    }
    fclose(f);
    ck_assert_int_gt(port, 0);
    return port;
}

static int connect_to(int port)
{
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    ck_assert_int_ge(fd, 0);
    struct sockaddr_in a = {0};
    a.sin_family = AF_INET;
    a.sin_port = htons((uint16_t)port);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    struct timeval tv = {5, 0};
    setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    ck_assert_int_eq(connect(fd, (struct sockaddr *)&a, sizeof a), 0);
    return fd;
}

static void send_text(int fd, const char *text, size_t len)
{
    while (len > 0) {
        ssize_t n = send(fd, text, len, MSG_NOSIGNAL);
        if (n <= 0)
            return; /* the server closed it: that is for the caller to see */
        text += n;
        len -= (size_t)n;
    }
}

#define send_literal(fd, text) send_text(fd, text, sizeof text - 1)

/* What the server answers before it closes or goes quiet (5 s), NUL-terminated. */
static size_t answer(int fd, char *buf, size_t size)
{
    size_t used = 0;
    for (;;) {
        ssize_t n = recv(fd, buf + used, size - 1 - used, 0);
        if (n <= 0)
            break;
        used += (size_t)n;
        if (used == size - 1 || strstr(buf, "\r\n\r\n") != NULL)
            break;
    }
    buf[used] = '\0';
    return used;
}

/* One GET; the status line's code, or 0 when the server closed without one. */
static int get_status(int port, const char *path)
{
    int fd = connect_to(port);
    char req[256], buf[4096];
    snprintf(req, sizeof req, "GET %s HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n", path);
    send_text(fd, req, strlen(req));
    answer(fd, buf, sizeof buf);
    close(fd);
    int code = 0;
    sscanf(buf, "HTTP/1.1 %d", &code);
    return code;
}

/* Whether the server closed fd (within 5 s). */
static int closed_by_server(int fd)
{
    char c;
    ssize_t n = recv(fd, &c, 1, 0);
    return n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK);
}

/* The lockstep simulation answers every Sync with its Status, in time, while this goes on. */
static void syncs_answered(client *c, int *k, int count)
{
    for (int i = 0; i < count; i++, (*k)++) {
        client_send(c, "< send 80 0 >");
        char want[64];
        snprintf(want, sizeof want, "< frame 1A1 %d.%02d0000 ", (*k + 1) / 100, (*k + 1) % 100);
        ck_assert_msg(client_expect(c, want, 5.0), "Sync %d went unanswered", *k + 1);
    }
}

START_TEST(hostile_clients_are_refused_or_time_out)
{
    server s;
    const char *extra[] = {"--clock", "lockstep", "--timeout", "0", "--http", "127.0.0.1:0", NULL};
    server_start(&s, extra);
    const int port = http_port(&s);
    client c;
    client_handshake(&c, s.port);
    int k = 0;
    syncs_answered(&c, &k, 10);

    /* headers past the request limit: refused, never a page */
    int fd = connect_to(port);
    size_t big = VIEW_REQUEST_BYTES + 4096;
    char *req = malloc(big + 64);
    ck_assert_ptr_nonnull(req);
    int at = sprintf(req, "GET / HTTP/1.1\r\nHost: x\r\nX-Long: ");
    memset(req + at, 'a', big);
    memcpy(req + at + big, "\r\n\r\n", 5);
    send_text(fd, req, strlen(req));
    free(req);
    char buf[4096];
    answer(fd, buf, sizeof buf);
    int code = 0;
    sscanf(buf, "HTTP/1.1 %d", &code);
    ck_assert_msg(code == 431 || code == 413 || code == 400 || code == 0, "a %zu-byte header got %d", big, code);
    close(fd);
    syncs_answered(&c, &k, 10);

    /* the wrong method, a path that is not there */
    int post = connect_to(port);
    send_literal(post, "POST / HTTP/1.1\r\nHost: x\r\nContent-Length: 3\r\nConnection: close\r\n\r\nabc");
    answer(post, buf, sizeof buf);
    ck_assert_msg(strncmp(buf, "HTTP/1.1 405", 12) == 0, "POST: " MSG_TEXT, buf);
    close(post);
    ck_assert_int_eq(get_status(port, "/nothing"), 404);

    /* a viewer that stops reading: a small receive buffer that fills, then nothing taken */
    int stalled = socket(AF_INET, SOCK_STREAM, 0);
    ck_assert_int_ge(stalled, 0);
    int small = 4096;
    setsockopt(stalled, SOL_SOCKET, SO_RCVBUF, &small, sizeof small);
    struct sockaddr_in to = {0};
    to.sin_family = AF_INET;
    to.sin_port = htons((uint16_t)port);
    to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ck_assert_int_eq(connect(stalled, (struct sockaddr *)&to, sizeof to), 0);
    send_literal(stalled, "GET /events HTTP/1.1\r\nHost: x\r\n\r\n");
    syncs_answered(&c, &k, 300); /* 3000 samples, 1.2 MB: more than the buffers take */
    const double stalled_since = now_s();

    /* slow-loris: half a request each, more connections than the server takes */
    enum { LORIS = VIEW_MAX_VIEWERS_DEFAULT + 8 + 6 };
    int loris[LORIS], refused = 0;
    for (int i = 0; i < LORIS; i++) {
        loris[i] = connect_to(port);
        send_literal(loris[i], "GET / HTTP/1.1\r\nHost: x\r\n");
    }
    sleep_ms(300);
    for (int i = 0; i < LORIS; i++) {
        struct timeval quick = {0, 200000};
        setsockopt(loris[i], SOL_SOCKET, SO_RCVTIMEO, &quick, sizeof quick);
        refused += closed_by_server(loris[i]);
    }
    ck_assert_msg(refused >= 6, "%d of %d half-open connections refused beyond the limit", refused, LORIS);
    syncs_answered(&c, &k, 20);
    /* ... and the rest time out: closed within the idle limit, while the simulation goes on */
    const double start = now_s();
    int open = LORIS - refused;
    while (open > 0 && now_s() - start < VIEW_IDLE_SECONDS + 5) {
        syncs_answered(&c, &k, 5);
        open = 0;
        for (int i = 0; i < LORIS; i++) {
            struct timeval quick = {0, 1000};
            setsockopt(loris[i], SOL_SOCKET, SO_RCVTIMEO, &quick, sizeof quick);
            open += !closed_by_server(loris[i]);
        }
    }
    ck_assert_msg(open == 0, "%d slow-loris connections still open after %.1f s", open, now_s() - start);
    /* the stalled viewer was dropped too (its buffers filled, and then it was idle): what it holds,
     * then the end */
    while (now_s() - stalled_since < VIEW_IDLE_SECONDS + 3)
        syncs_answered(&c, &k, 5);
    struct timeval slow = {1, 0};
    setsockopt(stalled, SOL_SOCKET, SO_RCVTIMEO, &slow, sizeof slow);
    size_t held = 0;
    ssize_t got;
    while ((got = recv(stalled, buf, sizeof buf, 0)) > 0)
        held += (size_t)got;
    ck_assert_msg(got == 0, "the stalled viewer is still connected (%zu bytes read, then %s)", held,
                  got < 0 ? strerror(errno) : "?");
    close(stalled);
    for (int i = 0; i < LORIS; i++)
        close(loris[i]);
    int status = 0; /* the server's threads let go of the closed ones, then it takes new clients */
    for (int tries = 0; tries < 40 && status != 200; tries++, sleep_ms(50))
        status = get_status(port, "/info");
    ck_assert_int_eq(status, 200);

    /* a stream whose request's headers nearly fill the connection's memory still gets its samples */
    int padded = connect_to(port);
    char *pad = malloc(VIEW_REQUEST_BYTES);
    ck_assert_ptr_nonnull(pad);
    int used = sprintf(pad, "GET /events HTTP/1.1\r\nHost: x\r\nX-Pad: ");
    memset(pad + used, 'p', VIEW_REQUEST_BYTES - 1500 - (size_t)used);
    strcpy(pad + VIEW_REQUEST_BYTES - 1500, "\r\n\r\n");
    send_text(padded, pad, strlen(pad));
    free(pad);
    syncs_answered(&c, &k, 10);
    char stream[65536];
    size_t have = 0;
    const double until = now_s() + 5;
    while (now_s() < until && have < sizeof stream - 1) {
        ssize_t n = recv(padded, stream + have, sizeof stream - 1 - have, 0);
        if (n <= 0)
            break;
        have += (size_t)n;
        stream[have] = '\0';
        if (strstr(stream, "data: {\"t\"") != NULL)
            break;
    }
    stream[have] = '\0';
    ck_assert_msg(strstr(stream, "data: {\"t\"") != NULL, "no sample on a stream with long headers: %.300s", stream);
    close(padded);

    /* /scenario: numbers with their units, a unit with spaces too */
    int sc = connect_to(port);
    send_literal(sc, "GET /scenario HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n");
    char doc[65536];
    size_t doc_len = 0;
    for (ssize_t n; (n = recv(sc, doc + doc_len, sizeof doc - 1 - doc_len, 0)) > 0;)
        doc_len += (size_t)n;
    doc[doc_len] = '\0';
    close(sc);
    ck_assert_msg(strstr(doc, "\"robot.inertia\": {\"value\": 0.227, \"unit\": \"kg m^2\"}") != NULL &&
                      strstr(doc, "\"friction.model\": {\"text\": \"atan\"}") != NULL,
                  "/scenario: %.600s", doc);

    /* viewers past --max-viewers: 503. The padded stream above counts as a
     * viewer until the server's next write to it finds it closed, which on a
     * loaded machine can come after the first of these: a 503 is retried
     * while the simulation steps on, for up to 3 s (a count that leaked
     * would stay). */
    int viewers[VIEW_MAX_VIEWERS_DEFAULT];
    for (int i = 0; i < VIEW_MAX_VIEWERS_DEFAULT; i++) {
        const double since = now_s();
        for (;;) {
            viewers[i] = connect_to(port);
            send_literal(viewers[i], "GET /events HTTP/1.1\r\nHost: x\r\n\r\n");
            answer(viewers[i], buf, sizeof buf);
            if (strncmp(buf, "HTTP/1.1 503", 12) != 0 || now_s() - since > 3.0)
                break;
            close(viewers[i]);
            syncs_answered(&c, &k, 5);
        }
        ck_assert_msg(strncmp(buf, "HTTP/1.1 200", 12) == 0, "viewer %d: " MSG_TEXT, i, buf);
    }
    ck_assert_int_eq(get_status(port, "/events"), 503);
    syncs_answered(&c, &k, 20);
    for (int i = 0; i < VIEW_MAX_VIEWERS_DEFAULT; i++)
        close(viewers[i]);

    client_close(&c);
    server_stop(&s, SIGTERM);
    ck_assert_int_eq(s.status, 0);
    ck_assert_int_ge((long)summary_value(&s, "http", "refused"), 1);
}
END_TEST

/* Without libmicrohttpd, --http is an error that says so, and every other command still runs
 * (the library is opened only for --http). */
START_TEST(without_libmicrohttpd_http_says_so)
{
    char dir[] = "/tmp/omnisim-view-XXXXXX";
    make_temp_dir(dir);
    char cmd[4096];
    snprintf(cmd, sizeof cmd,
             "cd '%s' && OMNISIM_MICROHTTPD=/nonexistent/libmicrohttpd.so '%s' serve scenarios/paper_fig5.ini --tcp "
             "127.0.0.1:0 --http 127.0.0.1:0 --duration 0.1 --clock fast 2> '%s/err.txt'",
             source_root(), cli_path(), dir);
    ck_assert_int_eq(run_shell(cmd), 2);
    char *err = read_file_in(dir, "err.txt");
    ck_assert_ptr_nonnull(err);
    ck_assert_msg(strstr(err, "--http 127.0.0.1:0: libmicrohttpd unavailable") != NULL, MSG_TEXT, err);
    free(err);
    snprintf(cmd, sizeof cmd,
             "cd '%s' && OMNISIM_MICROHTTPD=/nonexistent/libmicrohttpd.so '%s' serve scenarios/paper_fig5.ini --tcp "
             "127.0.0.1:0 --duration 0.1 --clock fast 2> /dev/null",
             source_root(), cli_path());
    ck_assert_int_eq(run_shell(cmd), 0);
    remove_temp_dir(dir);
}
END_TEST

Suite *suite_view(void)
{
    Suite *s = suite_create("view");
    TCase *tc = tcase_create("view");
    tcase_set_timeout(tc, 600);
    tcase_set_tags(tc, "http");
    tcase_add_test(tc, events_equal_the_csv_in_lockstep);
    tcase_add_test(tc, events_rate_in_realtime);
    tcase_add_test(tc, chromium_shows_the_robot_where_the_csv_has_it);
    tcase_add_test(tc, hostile_clients_are_refused_or_time_out);
    tcase_add_test(tc, without_libmicrohttpd_http_says_so);
    suite_add_tcase(s, tc);
    return s;
}

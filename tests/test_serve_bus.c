/* SPDX-License-Identifier: MIT */
/* The TCP transport with several buses on one port (a team's robots on can0,
 * can1, ...): a server on a thread of its own, driven as serve drives it
 * (poll, handle, flush), whose "nodes" relay what a client sends to the
 * others of its bus and answer a frame 7F0 on that bus alone; socketcand
 * clients on the test's thread. */
#include <check.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "serve/transport.h"
#include "suites.h"
#include "serve_client.h"
#include "test_util.h"
#include "util/clock.h"

#define MAX_CLIENTS 8

typedef struct {
    tcp_server *t;
    pthread_t thread;
    pthread_mutex_t lock;
    int stop;
    int port;
    uint64_t frames[TCP_MAX_BUSES]; /* frames the nodes got, per bus */
    int wrong_source;               /* a frame whose client is on another bus */
} bus_server;

static void on_frame(void *ctx, const omni_can_frame *f, int bus, int source)
{
    bus_server *s = ctx;
    if (tcp_server_client_bus(s->t, source) != bus)
        s->wrong_source++;
    s->frames[bus]++;
    tcp_server_send(s->t, bus, f, 0, source); /* the other nodes of the bus */
    if (f->id == 0x7F0) {
        /* the bus's own node answers, to its bus's clients alone */
        omni_can_frame r;
        memset(&r, 0, sizeof r);
        r.id = 0x100u + (uint32_t)bus;
        r.dlc = 1;
        r.data[0] = (uint8_t)bus;
        tcp_server_send(s->t, bus, &r, 0, -1);
    }
}

static void *serve_thread(void *arg)
{
    bus_server *s = arg;
    struct pollfd fds[MAX_CLIENTS + 1];
    for (;;) {
        pthread_mutex_lock(&s->lock);
        int stop = s->stop;
        pthread_mutex_unlock(&s->lock);
        if (stop)
            break;
        size_t n = tcp_server_pollfds(s->t, fds, monotonic_ns());
        if (poll(fds, (nfds_t)n, 5) > 0)
            tcp_server_handle(s->t, fds, n, monotonic_ns(), on_frame, s);
        tcp_server_flush(s->t, monotonic_ns());
    }
    return NULL;
}

static void bus_server_start(bus_server *s, const char *const *buses, int count)
{
    memset(s, 0, sizeof *s);
    char err[256];
    const tcp_limits lim = {MAX_CLIENTS, 1 << 16, 0, 0};
    s->t = tcp_server_open("127.0.0.1:0", buses, count, &lim, err, sizeof err);
    ck_assert_msg(s->t != NULL, "%s", err);
    const char *colon = strrchr(tcp_server_address(s->t), ':');
    s->port = atoi(colon + 1);
    pthread_mutex_init(&s->lock, NULL);
    ck_assert_int_eq(pthread_create(&s->thread, NULL, serve_thread, s), 0);
}

/* Stops the thread; the server stays open for its statistics. */
static void bus_server_stop(bus_server *s)
{
    pthread_mutex_lock(&s->lock);
    s->stop = 1;
    pthread_mutex_unlock(&s->lock);
    pthread_join(s->thread, NULL);
    pthread_mutex_destroy(&s->lock);
}

static void open_bus(client *c, int port, const char *bus)
{
    char text[96];
    ck_assert_int_eq(client_connect(c, port), 0);
    client_expect_alone(c, "< hi >");
    snprintf(text, sizeof text, "< open %s >", bus);
    client_send(c, text);
    client_expect_alone(c, "< ok >");
    client_send(c, "< rawmode >");
    client_expect_alone(c, "< ok >");
}

/* Reads until text arrives; 1 if it did with no forbidden before it (then
 * everything up to and with it is dropped). */
static int expect_without(client *c, const char *text, const char *forbidden, double timeout)
{
    double end = now_s() + timeout;
    for (;;) {
        char *p = strstr(c->buf, text);
        if (p != NULL) {
            *p = '\0';
            int clean = strstr(c->buf, forbidden) == NULL;
            size_t used = (size_t)(p - c->buf) + strlen(text);
            memmove(c->buf, c->buf + used, c->len - used + 1);
            c->len -= used;
            return clean;
        }
        double left = end - now_s();
        if (left <= 0 || client_read(c, left) < 0)
            return 0;
    }
}

static client a0, b0, a1, lone;

/* Frames stay on their bus: a client's to the others of its bus and its
 * node, a node's to its bus's clients. */
START_TEST(test_bus_isolation)
{
    static const char *const buses[] = {"can0", "can1", "can2"};
    bus_server s;
    bus_server_start(&s, buses, 3);
    open_bus(&a0, s.port, "can0");
    open_bus(&b0, s.port, "can0");
    open_bus(&a1, s.port, "can1");
    sleep_ms(80); /* past the hold after rawmode */

    client_send(&a0, "< send 123 2 11 22 >");
    ck_assert(client_expect(&b0, "< frame 123 0.000000 1122 >", 5.0));
    client_send(&a1, "< send 321 1 33 >");
    /* the answer of bus 1's node follows what a leak would have queued before it */
    client_send(&a1, "< send 7F0 0 >");
    ck_assert_msg(expect_without(&a1, "< frame 101 0.000000 01 >", "frame 123", 5.0),
                  "can1's client got can0's frame, or not its node's answer");
    client_send(&a0, "< send 7F0 0 >");
    ck_assert_msg(expect_without(&b0, "< frame 101", "frame 321", 0.2) == 0, "can0 got can1's node's answer");
    ck_assert(expect_without(&a0, "< frame 100 0.000000 00 >", "frame 321", 5.0));
    ck_assert(expect_without(&b0, "< frame 100 0.000000 00 >", "frame 321", 5.0));
    ck_assert_msg(strstr(b0.buf, "frame 101") == NULL && strstr(b0.buf, "frame 321") == NULL, "%s", b0.buf);
    /* a1 is alone on can1: nothing of bus 0's after its node's answer */
    ck_assert_int_eq((int)client_read(&a1, 0.2), 0);
    client_close(&a0);
    client_close(&b0);
    client_close(&a1);
    bus_server_stop(&s);
    ck_assert_int_eq((int)s.frames[0], 2);
    ck_assert_int_eq((int)s.frames[1], 2);
    ck_assert_int_eq((int)s.frames[2], 0);
    ck_assert_int_eq(s.wrong_source, 0);
    const tcp_stats *st = tcp_server_stats(s.t);
    ck_assert_int_eq((int)st->frames_in, 4);
    ck_assert_int_eq((int)st->bad_bus, 0);
    tcp_server_close(s.t);
}
END_TEST

/* A bus that is not served, or a second < open >, gets socketcand's error
 * and leaves the client as it was. */
START_TEST(test_bad_bus_names)
{
    static const char *const buses[] = {"can0", "can1"};
    bus_server s;
    bus_server_start(&s, buses, 2);
    ck_assert_int_eq(client_connect(&lone, s.port), 0);
    client_expect_alone(&lone, "< hi >");
    client_send(&lone, "< open can2 >");
    ck_assert(client_expect(&lone, "< error could not open bus >", 5.0));
    client_send(&lone, "< open CAN1 >");
    ck_assert(client_expect(&lone, "< error could not open bus >", 5.0));
    client_send(&lone, "< open can1 can0 >");
    ck_assert(client_expect(&lone, "< error unknown command >", 5.0));
    client_send(&lone, "< send 123 0 >");
    ck_assert(client_expect(&lone, "< error bus not open >", 5.0));
    lone.len = 0;
    client_send(&lone, "< open can1 >");
    client_expect_alone(&lone, "< ok >");
    client_send(&lone, "< open can0 >"); /* once open, on that bus for good */
    ck_assert(client_expect(&lone, "< error could not open bus >", 5.0));
    lone.len = 0;
    client_send(&lone, "< rawmode >");
    client_expect_alone(&lone, "< ok >");
    sleep_ms(80);
    client_send(&lone, "< send 7F0 0 >");
    ck_assert(client_expect(&lone, "< frame 101 0.000000 01 >", 5.0));
    client_close(&lone);
    bus_server_stop(&s);
    const tcp_stats *st = tcp_server_stats(s.t);
    ck_assert_int_eq((int)st->bad_bus, 3);
    ck_assert_int_eq((int)st->not_open, 1);
    ck_assert_int_eq((int)s.frames[0], 0);
    ck_assert_int_eq((int)s.frames[1], 1);
    tcp_server_close(s.t);
}
END_TEST

/* The buses a server is given: 1..8 distinct names a client can send. */
START_TEST(test_bus_list_checked)
{
    char err[256];
    const tcp_limits lim = {4, 4096, 0, 0};
    static const char *const twice[] = {"can0", "can1", "can0"};
    static const char *const spaced[] = {"can0", "can 1"};
    static const char *const empty[] = {""};
    static const char *const nine[] = {"a", "b", "c", "d", "e", "f", "g", "h", "i"};
    ck_assert(tcp_server_open("127.0.0.1:0", twice, 3, &lim, err, sizeof err) == NULL);
    ck_assert_msg(strstr(err, "can0 given twice") != NULL, "%s", err);
    ck_assert(tcp_server_open("127.0.0.1:0", spaced, 2, &lim, err, sizeof err) == NULL);
    ck_assert(tcp_server_open("127.0.0.1:0", empty, 1, &lim, err, sizeof err) == NULL);
    ck_assert(tcp_server_open("127.0.0.1:0", nine, 9, &lim, err, sizeof err) == NULL);
    ck_assert(tcp_server_open("127.0.0.1:0", nine, 0, &lim, err, sizeof err) == NULL);
    tcp_server *t = tcp_server_open("127.0.0.1:0", nine, 8, &lim, err, sizeof err);
    ck_assert_msg(t != NULL, "%s", err);
    ck_assert_int_eq(tcp_server_client_bus(t, 0), -1);
    ck_assert_int_eq(tcp_server_client_bus(t, 99), -1);
    tcp_server_close(t);
}
END_TEST

/* A team's buses on the command line: one per robot, and what takes one
 * robot refused, each with its reason (exit 2); --bus names a team's TCP
 * buses; --csv DIR writes the files `omnisim run -o DIR` writes, with the
 * same headers. */
START_TEST(test_team_command_line)
{
    static const struct {
        const char *args, *says;
    } bad[] = {
        {"--can vcan0", "--can vcan0: 1 interface for a team of 2 robots"},
        {"--can vcan0,vcan1,vcan2", "3 interfaces for a team of 2 robots"},
        {"--can vcan0,,vcan1", "1 to 8 names"},
        {"--tcp 127.0.0.1:0 --bus can0", "--bus can0: 1 bus for a team of 2 robots"},
        {"--tcp 127.0.0.1:0 --bus a,a", "bus name a given twice"},
        {"--tcp 127.0.0.1:0 --http 127.0.0.1:0", "--http takes one robot"},
    };
    char cmd[4096];
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        snprintf(cmd, sizeof cmd, "'%s' serve '%s/scenarios/team_pass.ini' %s --duration 0.1 2>&1 | grep -qF -- '%s'",
                 cli_path(), source_root(), bad[i].args, bad[i].says);
        ck_assert_msg(run_shell(cmd) == 0, "serve %s does not say \"%s\"", bad[i].args, bad[i].says);
        snprintf(cmd, sizeof cmd, "'%s' serve '%s/scenarios/team_pass.ini' %s --duration 0.1 2>/dev/null",
                 cli_path(), source_root(), bad[i].args);
        ck_assert_msg(run_shell(cmd) == 2, "exit status of serve %s", bad[i].args);
    }
    /* one robot: a list of interfaces is a team's */
    snprintf(cmd, sizeof cmd, "'%s' serve '%s/scenarios/paper_fig5.ini' --can vcan0,vcan1 2>&1 | "
             "grep -qF 'a list of interfaces is for a team scenario'", cli_path(), source_root());
    ck_assert_int_eq(run_shell(cmd), 0);
    /* named buses, a lockstep run of no Syncs that ends at once on SIGTERM */
    char dir[] = "/tmp/omnisim-team-csv-XXXXXX";
    ck_assert_ptr_nonnull(mkdtemp(dir));
    snprintf(cmd, sizeof cmd, "'%s' serve '%s/scenarios/team_pass.ini' --tcp 127.0.0.1:0 --bus left,right "
             "--clock lockstep --csv '%s/serve' 2>&1 & pid=$!; sleep 0.5; kill -TERM $pid; wait $pid",
             cli_path(), source_root(), dir);
    FILE *f = popen(cmd, "r");
    ck_assert(f != NULL);
    char out[8192];
    size_t n = fread(out, 1, sizeof out - 1, f);
    out[n] = '\0';
    ck_assert_int_eq(pclose(f), 0);
    ck_assert_msg(strstr(out, " buses left,right team of 2 robots, each profile omnisim node 1, clock lockstep") != NULL,
                  "%s", out);
    ck_assert_msg(strstr(out, "omnisim serve: robot2 final x=3 y=0 ") != NULL, "%s", out);
    ck_assert_msg(strstr(out, "omnisim serve: ball x=0 y=0 vx=0 vy=0 phase=resting holder=0") != NULL, "%s", out);
    ck_assert_msg(strstr(out, "/serve/team_pass-ball.csv (1 rows)") != NULL, "%s", out);
    snprintf(cmd, sizeof cmd, "cd '%s' && '%s' run '%s/scenarios/team_pass.ini' -o run --no-plots >/dev/null && "
             "for f in robot1 robot2 ball; do [ \"$(head -1 run/team_pass-$f.csv)\" = \"$(head -1 serve/team_pass-$f.csv)\" ] "
             "|| exit 1; done; [ $(wc -l <serve/team_pass-robot2.csv) -eq 2 ] && "
             "head -2 run/team_pass-robot2.csv | cmp -s - serve/team_pass-robot2.csv && rm -r run serve",
             dir, cli_path(), source_root());
    ck_assert_msg(run_shell(cmd) == 0, "serve --csv DIR is not what omnisim run writes at t = 0 (%s)", dir);
    rmdir(dir);
}
END_TEST

/* CiA 402 in a team: the first drive's 0x2101 on can1 fires robot 2's kicker
 * once at the next step (no ball within its reach) and reads 0 after; its
 * 0x2100 turns the dribbler on; robot 1 on can0 hears none of it. */
START_TEST(test_cia402_team_kick)
{
    server s;
    const char *extra[] = {"--clock", "lockstep", "--profile", "cia402", NULL};
    server_start_scenario(&s, "team_pass.ini", extra);
    open_bus(&a0, s.port, "can0");
    open_bus(&a1, s.port, "can1");
    sleep_ms(80);
    client_send(&a1, "< send 601 8 2F 00 21 00 01 00 00 00 >"); /* 0x2100 = 1 */
    ck_assert(client_expect(&a1, "< frame 581 0.000000 6000210000000000 >", 5.0));
    client_send(&a1, "< send 601 8 2B 01 21 00 90 01 00 00 >"); /* 0x2101 = 400 mN s */
    ck_assert(client_expect(&a1, "< frame 581 0.000000 6001210000000000 >", 5.0));
    client_send(&a1, "< send 601 8 40 01 21 00 00 00 00 00 >");
    ck_assert(client_expect(&a1, "< frame 581 0.000000 4B01210090010000 >", 5.0));
    client_send(&a1, "< send 80 0 >"); /* one can.period: the kick is taken */
    client_send(&a1, "< send 601 8 40 01 21 00 00 00 00 00 >");
    ck_assert(client_expect(&a1, "< frame 581 0.010000 4B01210000000000 >", 5.0));
    client_send(&a1, "< send 601 8 40 00 21 00 00 00 00 00 >");
    ck_assert(client_expect(&a1, "< frame 581 0.010000 4F00210001000000 >", 5.0));
    /* robot 1's dribbler is off, and its bus got none of can1's SDO answers */
    client_send(&a0, "< send 601 8 40 00 21 00 00 00 00 00 >");
    ck_assert_msg(expect_without(&a0, "< frame 581 0.010000 4F00210000000000 >", "6000210000000000", 5.0),
                  "can0 heard can1's SDO, or robot 1's dribbler is on");
    ck_assert_msg(strstr(a0.buf, "4B0121") == NULL, "%s", a0.buf);
    client_close(&a0);
    client_close(&a1);
    server_stop(&s, SIGTERM);
    ck_assert_int_eq(s.status, 0);
    ck_assert_msg(strstr(s.summary, "omnisim serve: robot2 kicker kicked=0 no_ball=1 charging=0") != NULL,
                  "%s", s.summary);
    ck_assert_msg(strstr(s.summary, "omnisim serve: robot1 kicker kicked=0 no_ball=0 charging=0") != NULL,
                  "%s", s.summary);
    ck_assert_int_eq((int)summary_value(&s, "robot2 can", "sdo_requests"), 5);
    ck_assert_int_eq((int)summary_value(&s, "robot1 can", "sdo_requests"), 1);
}
END_TEST

/* python-can (the venv's, tests/python/requirements.txt) drives a team of
 * two on can0 and can1 through `omnisim serve` (tests/python/pycan_team.py). */
START_TEST(test_python_can_team)
{
    char args[8400];
    snprintf(args, sizeof args, "'%s' '%s'", cli_path(), source_root());
    expect_script_passed(run_venv_python("pycan_team.py", args, 120), "python-can team over socketcand");
}
END_TEST

Suite *suite_serve_bus(void)
{
    Suite *s = suite_create("serve_bus");
    TCase *tc = tcase_create("tcp");
    tcase_set_timeout(tc, 30);
    tcase_add_test(tc, test_bus_isolation);
    tcase_add_test(tc, test_bad_bus_names);
    tcase_add_test(tc, test_bus_list_checked);
    tcase_add_test(tc, test_team_command_line);
    tcase_add_test(tc, test_cia402_team_kick);
    suite_add_tcase(s, tc);
    tc = tcase_create("python_can");
    tcase_set_timeout(tc, 240);
    tcase_add_test(tc, test_python_can_team);
    suite_add_tcase(s, tc);
    return s;
}

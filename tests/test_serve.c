/* SPDX-License-Identifier: MIT */
/*
 * `omnisim serve` end to end: the built CLI (OMNISIM_CLI) on loopback, driven
 * by socketcand clients written here and by python-can (tests/python/), and
 * the SocketCAN backend in a VM (tests/vcan/vm-run).
 */
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "serve_client.h"
#include "suites.h"
#include "test_util.h"

/* A Request for the node 1 Status (0x1A1) is answered with its frame. */
static void assert_serves(int port)
{
    client c;
    client_handshake(&c, port);
    client_send(&c, "< send 1F1 1 A1 >< echo >");
    ck_assert_msg(client_expect(&c, "< frame 1A1 ", 5.0), "no Status after a Request");
    ck_assert(client_expect(&c, "< echo >", 5.0));
    client_close(&c);
}

/* ---- tests --------------------------------------------------------------- */

/* A realtime server that cannot keep up (a step of 0.1 us, ten million
 * steps a second asked of it; 1 us in the sanitizers' slower builds, so
 * that a tick stays a few ms of work) still reads the bus on every tick,
 * late or not: its Requests are answered within a tick or so, not when the
 * clock resyncs (200 ms behind). And where it was granted SCHED_FIFO (root),
 * it gives the priority up, saying so, rather than take a whole CPU. */
START_TEST(test_realtime_behind)
{
    const char *sanitized = getenv("OMNISIM_SANITIZE");
    const char *dt = sanitized != NULL && sanitized[0] != '\0' ? "sim.dt=0.000001" : "sim.dt=0.0000001";
    server s;
    const char *extra[] = {"--clock", "realtime", "--timeout", "0", "--set", dt,
                           "--set", "can.period=10", NULL};
    server_start(&s, extra);
    client c;
    client_handshake(&c, s.port);
    sleep_ms(1200); /* past the start-up second */
    double waits[10];
    for (int k = 0; k < 10; k++) {
        c.len = 0;
        double t0 = now_s();
        client_send(&c, "< send 1F1 1 71 >"); /* Request Pose; no periodic telemetry */
        ck_assert_msg(client_expect(&c, "< frame 171 ", 5.0), "no Pose after Request %d", k);
        waits[k] = now_s() - t0;
        sleep_ms(50);
    }
    client_close(&c);
    server_stop(&s, SIGTERM);
    ck_assert_int_eq(s.status, 0);
    for (int i = 1; i < 10; i++) /* sort, for the median */
        for (int j = i; j > 0 && waits[j] < waits[j - 1]; j--) {
            double w = waits[j];
            waits[j] = waits[j - 1];
            waits[j - 1] = w;
        }
    double ticks = summary_value(&s, "realtime", "ticks");
    double overruns = summary_value(&s, "realtime", "overruns");
    double wall = 0;
    const char *after = strstr(s.summary, " after ");
    ck_assert_msg(after != NULL && sscanf(after, " after %lf s (wall)", &wall) == 1 && ticks > 0,
                  "no wall time or ticks in the summary:\n%s", s.summary);
    ck_assert_msg(2 * overruns > ticks, "the server kept up (%g of %g ticks late):\n%s", overruns,
                  ticks, s.summary);
    double tick = wall / ticks; /* the wall time of a tick's work */
    ck_assert_msg(waits[5] < 0.05 + 3 * tick && waits[5] < 0.15,
                  "Requests answered in %.0f ms (median) while behind, ticks of %.1f ms", waits[5] * 1e3,
                  tick * 1e3);
    if (strstr(s.summary, "priority=normal") != NULL) {
        ck_assert(strstr(s.summary, "SCHED_FIFO) is given up") == NULL);
        printf("realtime behind: Requests answered in %.1f ms (median); SCHED_FIFO not granted here "
               "(not root), so nothing to give up\n", waits[5] * 1e3);
    } else {
        ck_assert_msg(strstr(s.summary, "priority=fifo-dropped") != NULL &&
                          strstr(s.summary, "SCHED_FIFO) is given up") != NULL,
                      "SCHED_FIFO kept while behind:\n%s", s.summary);
    }
}
END_TEST

START_TEST(test_protocol_strings)
{
    server s;
    const char *extra[] = {"--clock", "lockstep", NULL};
    server_start(&s, extra);
    client c;
    ck_assert_int_eq(client_connect(&c, s.port), 0);
    client_expect_alone(&c, "< hi >");
    client_send(&c, "< send 121 6 D0 07 00 00 00 00 >");
    ck_assert(client_expect(&c, "< error ", 5.0)); /* not open yet */
    client_send(&c, "< open can1 >");
    ck_assert(client_expect(&c, "< error could not open bus >", 5.0));
    c.len = 0;
    client_send(&c, "< open can0 >");
    client_expect_alone(&c, "< ok >");
    client_send(&c, "< rawmode >");
    client_expect_alone(&c, "< ok >");
    client_send(&c, "< echo >");
    ck_assert(client_expect(&c, "< echo >", 5.0));
    client_send(&c, "< bcmmode >");
    ck_assert(client_expect(&c, "< error ", 5.0));

    /* a second client sees the first one's frames (bus semantics), unpadded input */
    client d;
    client_handshake(&d, s.port);
    sleep_ms(80); /* past the hold after rawmode */
    client_send(&c, "< send 7 2 a b >");
    ck_assert_msg(client_expect(&d, "< frame 007 0.000000 0A0B >", 5.0), "no relayed frame");
    client_send(&d, "< send 1F1 1 71 >"); /* Request Pose */
    ck_assert(client_expect(&d, "< frame 171 0.000000 000000000000 >", 5.0));
    ck_assert(client_expect(&c, "< frame 1F1 0.000000 71 >", 5.0));
    ck_assert(client_expect(&c, "< frame 171 0.000000 000000000000 >", 5.0));
    client_send(&c, "< send 80 0 >"); /* one Sync: 10 ms, the telemetry burst */
    ck_assert(client_expect(&d, "< frame 080 0.000000  >", 5.0));
    ck_assert(client_expect(&d, "< frame 141 0.010000 ", 5.0));
    ck_assert(client_expect(&d, "< frame 1A1 0.010000 0A0000000", 5.0));
    client_send(&c, "< send 00000121 6 D0 07 00 00 00 00 >");
    ck_assert(client_expect(&d, "< frame 00000121 0.010000 D00700000000 >", 5.0));
    client_close(&c);
    client_close(&d);
    server_stop(&s, SIGINT);
    ck_assert_int_eq(s.status, 0);
    ck_assert(strstr(s.summary, "stopped (SIGINT)") != NULL);
    ck_assert_int_eq((int)summary_value(&s, "can", "extended"), 1);
    ck_assert_int_eq((int)summary_value(&s, "can", "unknown_id"), 1);
    ck_assert_int_eq((int)summary_value(&s, "tcp", "not_open"), 1);
    ck_assert_int_eq((int)summary_value(&s, "tcp", "bad_bus"), 1);
}
END_TEST

typedef struct {
    char *bytes;
    size_t len;
} blob;

/* Drives a lockstep server: VelocityCmd (2, 0, 0), then `syncs` Syncs, one at
 * a time, and a Request every 50; returns every byte received. */
static blob lockstep_session(int syncs, const char *log_path)
{
    server s;
    const char *extra[] = {"--clock", "lockstep", "--timeout", "0", "--log", log_path, NULL};
    server_start(&s, extra);
    client c;
    client_handshake(&c, s.port);
    blob out = {malloc(1 << 22), 0};
    ck_assert_ptr_nonnull(out.bytes);
    sleep_ms(60);
    client_send(&c, "< send 121 6 D0 07 00 00 00 00 >");
    for (int k = 1; k <= syncs; k++) {
        client_send(&c, k % 50 == 0 ? "< send 80 0 >< send 1F1 1 71 >" : "< send 80 0 >");
        char want[64];
        snprintf(want, sizeof want, "< frame 1A1 %d.%02d0000 ", k / 100, k % 100);
        int need = k % 50 == 0 ? 2 : 1; /* the Request's Pose comes after the Status */
        double end = now_s() + 10;
        while (now_s() < end) {
            c.buf[c.len] = '\0';
            char *p = strstr(c.buf, want);
            if (p != NULL && (need == 1 || strstr(p, "< frame 171 ") != NULL)) {
                char *stop = need == 1 ? strchr(p, '>') : strchr(strstr(p, "< frame 171 "), '>');
                if (stop != NULL) {
                    size_t used = (size_t)(stop - c.buf) + 1;
                    ck_assert(out.len + used < (1u << 22));
                    memcpy(out.bytes + out.len, c.buf, used);
                    out.len += used;
                    memmove(c.buf, c.buf + used, c.len - used);
                    c.len -= used;
                    break;
                }
            }
            ck_assert_int_ge(client_read(&c, 5.0), 0);
        }
        ck_assert_msg(now_s() < end, "no telemetry after Sync %d", k);
    }
    client_close(&c);
    server_stop(&s, SIGTERM);
    ck_assert_int_eq(s.status, 0);
    ck_assert_int_eq((int)summary_value(&s, "tcp", "dropped"), 0);
    return out;
}

/* "(12.340000) can0 171#..." lines of a candump log: pose at each Pose frame. */
static int read_poses(const char *log_path, double t[], double pose[][3], int max)
{
    FILE *f = fopen(log_path, "r");
    ck_assert_ptr_nonnull(f);
    char line[256];
    int n = 0;
    while (fgets(line, sizeof line, f) != NULL && n < max) {
        double ts;
        char hex[64];
        if (sscanf(line, "(%lf) can0 171#%63s", &ts, hex) != 2 || strlen(hex) != 12)
            continue;
        int16_t v[3];
        for (int i = 0; i < 3; i++) {
            unsigned lo, hi;
            sscanf(hex + 4 * i, "%2x%2x", &lo, &hi);
            v[i] = (int16_t)(uint16_t)(lo | hi << 8);
        }
        t[n] = ts;
        pose[n][0] = v[0] * 1e-3;
        pose[n][1] = v[1] * 1e-3;
        pose[n][2] = v[2] * 1e-4;
        n++;
    }
    fclose(f);
    return n;
}

START_TEST(test_lockstep_determinism)
{
    const int syncs = 300; /* 3 s */
    char log1[] = "/tmp/omnisim-lock1-XXXXXX", log2[] = "/tmp/omnisim-lock2-XXXXXX";
    close(mkstemp(log1));
    close(mkstemp(log2));
    blob a = lockstep_session(syncs, log1);
    blob b = lockstep_session(syncs, log2);
    ck_assert_uint_gt(a.len, (size_t)syncs * 7 * 20);
    ck_assert_uint_eq(a.len, b.len);
    ck_assert_msg(memcmp(a.bytes, b.bytes, a.len) == 0, "two lockstep runs differ");
    free(a.bytes);
    free(b.bytes);
    char cmd[9000];
    snprintf(cmd, sizeof cmd, "cmp -s '%s' '%s'", log1, log2);
    ck_assert_msg(system(cmd) == 0, "the two candump logs differ");

    /* the same trajectory as `omnisim run` with [command] 0 = 2 0 0 */
    char dir[] = "/tmp/omnisim-runref-XXXXXX";
    ck_assert_ptr_nonnull(mkdtemp(dir));
    snprintf(cmd, sizeof cmd, "'%s' run '%s/scenarios/paper_fig5.ini' -o '%s' --no-plots >/dev/null",
             cli_path(), source_root(), dir);
    ck_assert_int_eq(system(cmd), 0);
    char csv[4200];
    snprintf(csv, sizeof csv, "%s/paper_fig5.csv", dir);
    FILE *f = fopen(csv, "r");
    ck_assert_ptr_nonnull(f);
    static double t[400], pose[400][3];
    int n = read_poses(log1, t, pose, 400);
    ck_assert_int_eq(n, syncs + syncs / 50); /* periodic, plus the requested ones */
    char line[4096];
    ck_assert_ptr_nonnull(fgets(line, sizeof line, f)); /* header */
    int k = 0, matched = 0;
    while (fgets(line, sizeof line, f) != NULL && k < n) {
        double rt, x, y, h;
        if (sscanf(line, "%lf,%lf,%lf,%lf", &rt, &x, &y, &h) != 4)
            continue;
        /* (both are step counts times the scenario's decimal dt, in every build) */
        const double t_tol = 1e-9;
        while (k < n && t[k] < rt - t_tol)
            k++;
        if (k < n && fabs(t[k] - rt) < t_tol) {
            ck_assert_msg(fabs(pose[k][0] - x) <= 0.00051 && fabs(pose[k][1] - y) <= 0.00051 &&
                              fabs(pose[k][2] - h) <= 0.000051,
                          "t=%g: serve pose (%g %g %g), run (%g %g %g)", rt, pose[k][0],
                          pose[k][1], pose[k][2], x, y, h);
            matched++;
        }
    }
    fclose(f);
    ck_assert_int_ge(matched, syncs - 1);
    unlink(log1);
    unlink(log2);
    unlink(csv);
    rmdir(dir);
}
END_TEST

/* The summary's final state equals the CSV's last row (full precision). */
START_TEST(test_lockstep_final_state)
{
    server s;
    const char *extra[] = {"--clock", "lockstep", "--timeout", "0", "--duration", "1.5", NULL};
    server_start(&s, extra);
    client c;
    client_handshake(&c, s.port);
    client_send(&c, "< send 121 6 D0 07 00 00 00 00 >");
    char burst[20 * 16 + 1] = "";
    for (int i = 0; i < 16; i++)
        strcat(burst, "< send 80 0 >");
    for (int i = 0; i < 10; i++) { /* 160 Syncs; the server stops at 1.5 s by itself */
        client_send(&c, burst);
        client_expect(&c, "< frame 1A1 ", 5.0);
    }
    /* Read on until the server closes: closing with telemetry unread would
     * reset the connection and drop Syncs the server has not read yet. */
    double end = now_s() + 60, left;
    ssize_t got = 0;
    while ((left = end - now_s()) > 0 && (got = client_read(&c, left)) > 0)
        c.len = 0;
    ck_assert_msg(got < 0, "the server did not close the connection at t = 1.5 s");
    client_close(&c);
    server_stop(&s, 0);
    ck_assert_int_eq(s.status, 0);
    ck_assert(strstr(s.summary, "stopped (duration reached) at t=1.500000") != NULL);

    char dir[] = "/tmp/omnisim-runref-XXXXXX";
    ck_assert_ptr_nonnull(mkdtemp(dir));
    char cmd[9000];
    snprintf(cmd, sizeof cmd,
             "'%s' run '%s/scenarios/paper_fig5.ini' -o '%s' --no-plots --set sim.duration=1.5 "
             ">/dev/null && tail -n 1 '%s/paper_fig5.csv' | cut -d, -f2-7 > '%s/last'; "
             "rm -f '%s/paper_fig5.csv'",
             cli_path(), source_root(), dir, dir, dir, dir);
    ck_assert_int_eq(system(cmd), 0);
    snprintf(cmd, sizeof cmd, "%s/last", dir);
    FILE *f = fopen(cmd, "r");
    ck_assert_ptr_nonnull(f);
    double r[6];
    ck_assert_int_eq(fscanf(f, "%lf,%lf,%lf,%lf,%lf,%lf", &r[0], &r[1], &r[2], &r[3], &r[4], &r[5]),
                     6);
    fclose(f);
    unlink(cmd);
    rmdir(dir);
    const char *keys[6] = {"x", "y", "heading", "vx", "vy", "omega"};
    for (int i = 0; i < 6; i++) {
        double v = summary_value(&s, "final", keys[i]);
        ck_assert_msg(fabs(v - r[i]) <= 1e-7 * (1 + fabs(r[i])), "%s: serve %.9g, run %.9g",
                      keys[i], v, r[i]);
    }
}
END_TEST

/* A client that sends its last Syncs and closes at once, its own receive
 * buffer full (so its kernel resets the connection), while the server has
 * telemetry queued for it: the server still acts on every frame that arrived
 * before the reset. SIGSTOP makes the server see data and reset together. */
START_TEST(test_frames_before_reset_are_read)
{
    server s;
    const char *extra[] = {"--clock", "lockstep", "--timeout", "0", "--duration", "5",
                           "--queue", "4096", NULL};
    server_start(&s, extra);
    client c;
    client_small_rcvbuf = 1; /* never read: the kernel's buffers and the server's queue fill */
    client_handshake(&c, s.port);
    client_small_rcvbuf = 0;
    sleep_ms(100); /* past the hold after < rawmode > */
    client_send(&c, "< send 121 6 D0 07 00 00 00 00 >");
    char burst[20 * 13 + 1] = "";
    for (int i = 0; i < 20; i++)
        strcat(burst, "< send 80 0 >");
    for (int i = 0; i < 24; i++) { /* to t = 4.8 s */
        client_send(&c, burst);
        sleep_ms(10);
    }
    sleep_ms(300);
    ck_assert_int_eq(kill(s.pid, SIGSTOP), 0);
    client_send(&c, burst); /* to t = 5.0 s, where the server stops */
    client_close(&c);
    sleep_ms(200);
    ck_assert_int_eq(kill(s.pid, SIGCONT), 0);
    server_stop(&s, 0);
    ck_assert_int_eq(s.status, 0);
    ck_assert_msg(summary_value(&s, "tcp", "dropped") > 0, "the queue never filled:\n" MSG_TEXT,
                  s.summary);
    ck_assert_msg(strstr(s.summary, "stopped (duration reached) at t=5.000000") != NULL,
                  MSG_TEXT, s.summary);
}
END_TEST

START_TEST(test_watchdog)
{
    server s;
    const char *extra[] = {"--clock", "lockstep", "--timeout", "0.2", NULL};
    server_start(&s, extra);
    client c;
    client_handshake(&c, s.port);
    client_send(&c, "< send 121 6 D0 07 00 00 00 00 >");
    for (int k = 1; k <= 60; k++) {
        client_send(&c, "< send 80 0 >");
        ck_assert(client_expect(&c, "< frame 1A1 ", 5.0));
    }
    client_close(&c);
    server_stop(&s, SIGTERM);
    ck_assert_int_eq(s.status, 0);
    ck_assert_int_eq((int)summary_value(&s, "can", "watchdog_trips"), 1);
    /* after the trip at 0.2 s the PID brings the wheels back to rest */
    ck_assert_double_lt(fabs(summary_value(&s, "final", "vx")), 0.3);
}
END_TEST

static void random_bytes(char *buf, size_t n, unsigned *seed)
{
    for (size_t i = 0; i < n; i++) {
        *seed = *seed * 1103515245u + 12345u;
        buf[i] = (char)(*seed >> 16);
    }
}

START_TEST(test_abuse)
{
    server s;
    const char *extra[] = {"--clock", "realtime", NULL};
    server_start(&s, extra);
    unsigned seed = 42;
    char junk[4096];

    /* random bytes before the handshake: the client can still open */
    client c;
    ck_assert_int_eq(client_connect(&c, s.port), 0);
    client_expect_alone(&c, "< hi >");
    random_bytes(junk, sizeof junk - 1, &seed);
    junk[sizeof junk - 1] = '\0';
    for (size_t i = 0; i < sizeof junk - 1; i++)
        if (junk[i] == '\0')
            junk[i] = 'x';
    client_send(&c, junk);
    client_send(&c, "< open can0 >");
    ck_assert(client_expect(&c, "< ok >", 5.0));
    client_send(&c, "< rawmode >");
    ck_assert(client_expect(&c, "< ok >", 5.0));
    /* ... and after it */
    client_send(&c, junk);
    client_send(&c, "< send 1F1 1 A1 >");
    ck_assert(client_expect(&c, "< frame 1A1 ", 5.0));
    client_close(&c);
    assert_serves(s.port);

    /* one message split byte by byte */
    client_handshake(&c, s.port);
    const char *req = "< send 1F1 1 71 >";
    for (const char *p = req; *p != '\0'; p++) {
        char one[2] = {*p, '\0'};
        client_send(&c, one);
        sleep_ms(2);
    }
    ck_assert(client_expect(&c, "< frame 171 ", 5.0));

    /* overlong, bad hex, wrong DLC, unknown and extended IDs */
    char longmsg[3000] = "< send ";
    memset(longmsg + 7, 'A', 2000);
    strcpy(longmsg + 2007, " >");
    client_send(&c, longmsg);
    ck_assert(client_expect(&c, "< error message too long >", 5.0));
    client_send(&c, "< send 12G 1 00 >");
    ck_assert(client_expect(&c, "< error bad frame >", 5.0));
    client_send(&c, "< send 121 6 ZZ 00 00 00 00 00 >");
    ck_assert(client_expect(&c, "< error bad frame >", 5.0));
    client_send(&c, "< send 121 9 00 00 00 00 00 00 00 00 00 >");
    ck_assert(client_expect(&c, "< error bad frame >", 5.0));
    client_send(&c, "< send 121 3 00 00 >"); /* DLC and bytes disagree */
    ck_assert(client_expect(&c, "< error bad frame >", 5.0));
    client_send(&c, "< send 121 2 00 00 >< send 111 6 0 0 0 0 0 0 >< send 131 0 >");
    client_send(&c, "< send 555 1 00 >< send 7FF 0 >< send 1FFFFFFF 1 00 >< send 00000121 0 >");
    client_send(&c, "< frobnicate >< >");
    client_send(&c, "< send 1F1 1 A1 >");
    ck_assert(client_expect(&c, "< frame 1A1 ", 5.0));
    client_close(&c);
    assert_serves(s.port);

    /* clients that vanish mid-message, politely and with a reset */
    for (int k = 0; k < 4; k++) {
        client_handshake(&c, s.port);
        client_send(&c, "< send 121 6 D0 0");
        if (k % 2) {
            struct linger lg = {1, 0};
            setsockopt(c.fd, SOL_SOCKET, SO_LINGER, &lg, sizeof lg);
        }
        client_close(&c);
    }
    sleep_ms(50);
    assert_serves(s.port);

    /* 16 clients, half of them never read */
    client many[16];
    for (int i = 0; i < 16; i++) {
        client_small_rcvbuf = i % 2;
        client_handshake(&many[i], s.port);
    }
    client_small_rcvbuf = 0;
    double end = now_s() + 1.5;
    int got[16] = {0};
    while (now_s() < end) {
        for (int i = 0; i < 16; i += 2) {
            ssize_t r;
            while ((r = client_read(&many[i], 0.0)) > 0) {
                for (char *p = many[i].buf; (p = strstr(p, "< frame 1A1 ")) != NULL; p++)
                    got[i]++;
                many[i].len = 0;
            }
        }
        client_send(&many[1], "< send 121 6 D0 07 00 00 00 00 >");
        sleep_ms(1);
    }
    for (int i = 0; i < 16; i += 2)
        ck_assert_msg(got[i] >= 100, "reading client %d got %d Status frames in 1.5 s", i, got[i]);
    for (int i = 0; i < 16; i += 2)
        client_close(&many[i]);
    assert_serves(s.port);

    /* a flood of 100,000 frames from one client */
    char rss_path[64];
    snprintf(rss_path, sizeof rss_path, "/proc/%d/status", (int)s.pid);
    client_handshake(&c, s.port);
    static char flood[100 * 34 + 1];
    flood[0] = '\0';
    for (int i = 0; i < 100; i++)
        strcat(flood, "< send 121 6 E8 03 00 00 00 00 >");
    for (int k = 0; k < 1000; k++) {
        client_send(&c, flood);
        while (client_read(&c, 0.0) > 0)
            c.len = 0;
    }
    client_send(&c, "< echo >"); /* answered once all the flood is parsed */
    ck_assert(client_expect(&c, "< echo >", 30.0));
    client_close(&c);
    for (int i = 1; i < 16; i += 2) /* the stuck ones saw the flood, or what fit */
        client_close(&many[i]);
    assert_serves(s.port);

    FILE *f = fopen(rss_path, "r");
    ck_assert_ptr_nonnull(f);
    char line[256];
    long hwm_kb = -1;
    while (fgets(line, sizeof line, f) != NULL)
        if (strncmp(line, "VmHWM:", 6) == 0)
            hwm_kb = atol(line + 6);
    fclose(f);
    ck_assert_msg(hwm_kb > 0 && hwm_kb < 600 * 1024, "serve peak memory %ld kB", hwm_kb);

    server_stop(&s, SIGTERM);
    ck_assert_int_eq(s.status, 0);
    ck_assert(strstr(s.summary, "stopped (SIGTERM)") != NULL);
    ck_assert_double_gt(summary_value(&s, "tcp", "garbage_bytes"), 1000);
    ck_assert_double_ge(summary_value(&s, "tcp", "overlong"), 1);
    ck_assert_double_ge(summary_value(&s, "tcp", "bad_frames"), 4);
    ck_assert_double_ge(summary_value(&s, "tcp", "unknown_commands"), 2);
    ck_assert_double_ge(summary_value(&s, "tcp", "closed_mid_message"), 4);
    ck_assert_double_gt(summary_value(&s, "tcp", "dropped"), 0);
    ck_assert_double_ge(summary_value(&s, "tcp", "accepted"), 25);
    ck_assert_double_ge(summary_value(&s, "tcp", "frames_in"), 100000);
    ck_assert_double_ge(summary_value(&s, "can", "wrong_length"), 3);
    ck_assert_double_ge(summary_value(&s, "can", "unknown_id"), 2);
    ck_assert_double_ge(summary_value(&s, "can", "extended"), 2);
    ck_assert_double_ge(summary_value(&s, "can", "commands"), 100000);
}
END_TEST

START_TEST(test_too_many_clients)
{
    server s;
    const char *extra[] = {"--clock", "lockstep", "--max-clients", "4", NULL};
    server_start(&s, extra);
    client c[5];
    for (int i = 0; i < 4; i++)
        client_handshake(&c[i], s.port);
    ck_assert_int_eq(client_connect(&c[4], s.port), 0);
    ck_assert(client_expect(&c[4], "< error too many clients >", 5.0));
    client_close(&c[4]);
    client_close(&c[0]);
    sleep_ms(50);
    assert_serves(s.port);
    for (int i = 1; i < 4; i++)
        client_close(&c[i]);
    server_stop(&s, SIGTERM);
    ck_assert_int_eq(s.status, 0);
    ck_assert_int_eq((int)summary_value(&s, "tcp", "refused"), 1);
}
END_TEST


/* A client that floods the bus costs a client that reads none of the node's
 * own frames: relayed frames fill at most three quarters of a client's queue.
 * (The soak found it: under its flood, a lockstep client got 16 080 fewer
 * bytes than an undisturbed run, its queue full of relayed frames.) */
START_TEST(test_flood_leaves_room_for_the_nodes_frames)
{
    server s;
    const char *extra[] = {"--clock", "lockstep", "--timeout", "0", "--queue", "4096", NULL};
    server_start(&s, extra);
    client reader, flooder;
    client_small_rcvbuf = 1; /* small kernel buffers: the server's queue is what fills */
    client_handshake(&reader, s.port);
    client_small_rcvbuf = 0;
    client_handshake(&flooder, s.port);
    static char burst[1000 * 40 + 1];
    size_t used = 0;
    for (int k = 0; k < 1000; k++) /* node 15's VelocityCmd: relayed, ignored by node 1 */
        used += (size_t)snprintf(burst + used, sizeof burst - used, "< send 12F 6 %02X 00 00 00 00 00 >", k & 0xff);
    const int syncs = 40;
    int twists = 0;
    for (int k = 0; k < syncs; k++) {
        client_send(&flooder, burst);
        sleep_ms(30); /* the burst relayed: the reader's queue full of it */
        client_send(&reader, "< send 80 0 >< echo >");
        char seen[1 << 16];
        size_t seen_len = 0;
        double end = now_s() + 10.0;
        while (now_s() < end) {
            ssize_t got = client_read(&reader, end - now_s());
            ck_assert_msg(got >= 0, "the server closed the reader");
            if (seen_len + reader.len < sizeof seen) {
                memcpy(seen + seen_len, reader.buf, reader.len);
                seen_len += reader.len;
                seen[seen_len] = '\0';
            }
            reader.len = 0;
            if (strstr(seen, "< echo >") != NULL)
                break;
        }
        ck_assert_msg(strstr(seen, "< echo >") != NULL, "Sync %d: no echo within 10 s", k);
        twists += strstr(seen, "< frame 181 ") != NULL;
    }
    client_close(&flooder);
    client_close(&reader);
    server_stop(&s, SIGTERM);
    ck_assert_msg(summary_value(&s, "tcp", "dropped") > 0, "the flood never filled the reader's queue: the test "
                  "did not test");
    ck_assert_msg(twists == syncs, "%d of %d Syncs got their Twist to the reader under the flood", twists, syncs);
}
END_TEST

/* Waits up to timeout for the server to close c; the seconds it took, or -1. */
static double closed_within(client *c, double timeout)
{
    double start = now_s(), end = start + timeout;
    while (now_s() < end)
        if (client_read(c, end - now_s()) < 0)
            return now_s() - start;
    return -1.0;
}

/* 32 connections that never send a byte hold every slot (the default
 * --max-clients 32); a real client still gets in (the oldest silent one makes
 * room) and is served; the clients in rawmode are never the ones dropped. */
START_TEST(test_silent_clients_do_not_lock_out)
{
    server s;
    const char *extra[] = {"--clock", "lockstep", "--open-timeout", "60", NULL};
    server_start(&s, extra);
    client *silent = calloc(40, sizeof *silent);
    ck_assert_ptr_nonnull(silent);
    for (int i = 0; i < 32; i++) {
        ck_assert_int_eq(client_connect(&silent[i], s.port), 0);
        client_expect_alone(&silent[i], "< hi >");
    }
    assert_serves(s.port);
    /* a node in rawmode, then 32 more silent ones: the node stays */
    client node;
    client_handshake(&node, s.port);
    for (int i = 32; i < 40; i++) {
        ck_assert_int_eq(client_connect(&silent[i], s.port), 0);
        client_expect_alone(&silent[i], "< hi >");
    }
    client_send(&node, "< send 1F1 1 A1 >");
    ck_assert_msg(client_expect(&node, "< frame 1A1 ", 5.0), "the node in rawmode was dropped");
    /* the first silent ones were closed to make room */
    ck_assert_double_ge(closed_within(&silent[0], 2.0), 0.0);
    client_close(&node);
    for (int i = 0; i < 40; i++)
        client_close(&silent[i]);
    free(silent);
    server_stop(&s, SIGTERM);
    ck_assert_int_eq(s.status, 0);
    ck_assert_int_eq((int)summary_value(&s, "tcp", "evicted"), 9); /* 1 + 8 */
    ck_assert_int_eq((int)summary_value(&s, "tcp", "refused"), 0);
    ck_assert_int_eq((int)summary_value(&s, "tcp", "open_timeouts"), 0);
}
END_TEST

/* A client that does not open the bus within --open-timeout is closed; one
 * that did is not, however long it then stays quiet. */
START_TEST(test_open_timeout)
{
    server s;
    const char *extra[] = {"--clock", "lockstep", "--open-timeout", "0.5", NULL};
    server_start(&s, extra);
    client quiet, opened;
    ck_assert_int_eq(client_connect(&quiet, s.port), 0);
    client_handshake(&opened, s.port);
    double t = closed_within(&quiet, 5.0);
    ck_assert_msg(t >= 0.3, "silent client closed after %.3f s (-1: never)", t);
    sleep_ms(700);
    client_send(&opened, "< send 1F1 1 A1 >");
    ck_assert_msg(client_expect(&opened, "< frame 1A1 ", 5.0), "the open client was closed");
    client_close(&quiet);
    client_close(&opened);
    server_stop(&s, SIGTERM);
    ck_assert_int_eq(s.status, 0);
    ck_assert_int_eq((int)summary_value(&s, "tcp", "open_timeouts"), 1);
    ck_assert_int_eq((int)summary_value(&s, "tcp", "message_timeouts"), 0);
}
END_TEST

/* Slow loris: a message sent a byte at a time, slower than --message-timeout
 * allows, closes the client; the realtime clock keeps its pace meanwhile. */
START_TEST(test_slow_message_closed)
{
    static const char *const clocks[] = {"lockstep", "realtime"};
    for (int k = 0; k < 2; k++) {
        server s;
        const char *extra[] = {"--clock", clocks[k], "--message-timeout", "1", NULL};
        server_start(&s, extra);
        client c;
        client_handshake(&c, s.port);
        const char *msg = "< send 1F1 1 A1 >";
        double start = now_s(), closed = -1.0;
        for (size_t i = 0; msg[i] != '\0' && closed < 0; i++) {
            char one[2] = {msg[i], '\0'};
            if (send(c.fd, one, 1, MSG_NOSIGNAL) != 1)
                break;
            struct pollfd p = {c.fd, POLLIN, 0};
            double until = now_s() + 0.25;
            while (closed < 0 && now_s() < until && poll(&p, 1, 50) >= 0)
                if ((p.revents & (POLLIN | POLLHUP)) && recv(c.fd, c.buf, sizeof c.buf, 0) <= 0)
                    closed = now_s() - start;
        }
        ck_assert_msg(closed >= 0.8 && closed < 3.0, "%s: closed after %.3f s (-1: never)",
                      clocks[k], closed);
        client_close(&c);
        assert_serves(s.port);
        server_stop(&s, SIGTERM);
        ck_assert_int_eq(s.status, 0);
        ck_assert_int_eq((int)summary_value(&s, "tcp", "message_timeouts"), 1);
        ck_assert_int_eq((int)summary_value(&s, "tcp", "closed_mid_message"), 1);
    }
}
END_TEST

/* Listening beyond loopback says so; loopback does not. */
START_TEST(test_exposed_warning)
{
    char cmd[9000];
    const char *cli = cli_path(), *root = source_root();
    static const char *const spec[] = {"0.0.0.0:0", "[::]:0", "127.0.0.1:0", "[::1]:0"};
    for (int i = 0; i < 4; i++) {
        snprintf(cmd, sizeof cmd,
                 "'%s' serve '%s/scenarios/paper_fig5.ini' --tcp '%s' --clock fast --duration 0.01 "
                 "2>&1 >/dev/null | grep -q 'warning: --tcp .* reachable from the network'",
                 cli, root, spec[i]);
        int rc = run_status(cmd);
        if (i == 1 && rc != 0 && run_status("test -e /proc/net/if_inet6") != 0)
            continue; /* no IPv6 here */
        ck_assert_msg(rc == (i < 2 ? 0 : 1), "warning for --tcp %s: grep exit %d", spec[i], rc);
    }
}
END_TEST

START_TEST(test_usage)
{
    char cmd[9000];
    const char *cli = cli_path(), *root = source_root();
    const char *bad[] = {
        "",                                        /* no transport */
        "--tcp 1 --can vcan0",                     /* both */
        "--tcp 127.0.0.1:0 --clock slow",
        "--tcp 127.0.0.1:0 --node 16",
        "--tcp 127.0.0.1:0 --speed 0",
        "--tcp 127.0.0.1:0 --period -1",
        "--tcp 127.0.0.1:0 --frobnicate 1",
        "--tcp 127.0.0.1:99999",
        "--tcp 127.0.0.1:0 --set robot.mass=-1",
        "--tcp 127.0.0.1:0 --duration 1e300",     /* more steps than a count holds */
        "--tcp 127.0.0.1:0 --open-timeout -1",
        "--tcp 127.0.0.1:0 --open-timeout 1e300",
        "--tcp 127.0.0.1:0 --message-timeout nan",
        "--tcp 127.0.0.1:0 --message-timeout x",
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        snprintf(cmd, sizeof cmd, "'%s' serve '%s/scenarios/paper_fig5.ini' %s 2>/dev/null",
                 cli, root, bad[i]);
        ck_assert_msg(run_status(cmd) == 2, "exit status of: serve %s", bad[i]);
    }
    snprintf(cmd, sizeof cmd, "'%s' serve --tcp 127.0.0.1:0 2>/dev/null", cli);
    ck_assert_int_eq(run_status(cmd), 2);
    snprintf(cmd, sizeof cmd, "'%s' serve --help >/dev/null", cli);
    ck_assert_int_eq(run_status(cmd), 0);
}
END_TEST

START_TEST(test_dbc_generated)
{
    char cmd[9000];
    snprintf(cmd, sizeof cmd, "'%s' serve --dbc | cmp -s - '%s/omnisim.dbc'", cli_path(),
             source_root());
    ck_assert_msg(run_status(cmd) == 0, "omnisim.dbc is not what `omnisim serve --dbc` writes");
    snprintf(cmd, sizeof cmd, "'%s' serve --dbc --node 3 | grep -q '^BO_ 291 VelocityCmd: 6 '",
             cli_path());
    ck_assert_int_eq(run_status(cmd), 0);
}
END_TEST

/* Runs a script, passes on 0, reports SKIP on 77. */

START_TEST(test_python_can_debian)
{
    char cmd[9000];
    snprintf(cmd, sizeof cmd, "timeout 120 /usr/bin/python3 '%s/tests/python/pycan_fig5.py' '%s' '%s'",
             source_root(), cli_path(), source_root());
    expect_script_passed(run_status(cmd), "python-can 4.1 (Debian) over socketcand");
}
END_TEST

START_TEST(test_python_can_pypi)
{
    char args[8400];
    snprintf(args, sizeof args, "'%s' '%s'", cli_path(), source_root());
    expect_script_passed(run_venv_python("pycan_fig5.py", args, 120), "current python-can (PyPI venv) over socketcand");
}
END_TEST

START_TEST(test_vcan_vm)
{
    char cmd[9000];
    snprintf(cmd, sizeof cmd,
             "cd '%s' && { tests/python/venv.sh . >/dev/null; true; } && "
             "OMNISIM_CLI='%s' timeout 1800 tests/vcan/vm-run --timeout 800 -- "
             "sh tests/python/serve_vcan.sh '%s'",
             source_root(), cli_path(), cli_path());
    expect_script_passed(run_status(cmd), "SocketCAN backend on vcan0 in a VM");
}
END_TEST

Suite *suite_serve(void)
{
    Suite *s = suite_create("serve");
    TCase *tc = tcase_create("tcp");
    tcase_add_test(tc, test_usage);
    tcase_add_test(tc, test_dbc_generated);
    tcase_add_test(tc, test_protocol_strings);
    tcase_add_test(tc, test_lockstep_determinism);
    tcase_add_test(tc, test_lockstep_final_state);
    tcase_add_test(tc, test_realtime_behind);
    tcase_add_test(tc, test_frames_before_reset_are_read);
    tcase_add_test(tc, test_watchdog);
    tcase_add_test(tc, test_too_many_clients);
    tcase_add_test(tc, test_flood_leaves_room_for_the_nodes_frames);
    tcase_add_test(tc, test_abuse);
    tcase_add_test(tc, test_silent_clients_do_not_lock_out);
    tcase_add_test(tc, test_open_timeout);
    tcase_add_test(tc, test_slow_message_closed);
    tcase_add_test(tc, test_exposed_warning);
    tcase_set_timeout(tc, 180);
    suite_add_tcase(s, tc);
    tc = tcase_create("python_can");
    tcase_add_test(tc, test_python_can_debian);
    tcase_add_test(tc, test_python_can_pypi);
    tcase_set_timeout(tc, 500);
    suite_add_tcase(s, tc);
    tc = tcase_create("socketcan");
    tcase_set_tags(tc, "vm"); /* the qemu VM: which runs of make test have it, see the Makefile */
    tcase_add_test(tc, test_vcan_vm);
    tcase_set_timeout(tc, 1900); /* (it may wait for the other run's VM first) */
    suite_add_tcase(s, tc);
    return s;
}

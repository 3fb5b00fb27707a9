/* SPDX-License-Identifier: MIT */
/*
 * Benchmarks of `omnisim serve` over loopback TCP:
 *   - command-to-telemetry latency: a VelocityCmd written to the first
 *     WheelSpeed frame that reflects it (lockstep and fast clocks);
 *   - realtime tick lateness over 10 s (the server's own p50/p99/max);
 *   - frames/s the server takes in with 1 and with 16 clients.
 *
 *   omnisim-bench-serve OMNISIM SCENARIO.ini [--quick]
 */
#include <fcntl.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include "bench_client.h"

/* Finds complete WheelSpeed frames in the buffer, returns wheel 1 (rad/s) of
 * the last one and consumes everything complete; (double)NAN if none. */
static double take_wheel1(conn *c, int *frames)
{
    double w = (double)NAN;
    char *p = c->buf, *last_end = c->buf;
    char *f;
    while ((f = strstr(p, "< frame 141 ")) != NULL) {
        char *end = strchr(f, '>');
        if (end == NULL)
            break;
        char *data = strchr(f + 12, ' ');
        if (data != NULL && data < end) {
            unsigned lo, hi;
            if (sscanf(data + 1, "%2x%2x", &lo, &hi) == 2) {
                w = (int16_t)(uint16_t)(lo | hi << 8) * 0.01;
                if (frames != NULL)
                    (*frames)++;
            }
        }
        p = end + 1;
        last_end = p;
    }
    char *tail = strrchr(c->buf, '>');
    if (tail != NULL && tail + 1 > last_end)
        last_end = tail + 1;
    size_t used = (size_t)(last_end - c->buf);
    memmove(c->buf, last_end, c->len - used);
    c->len -= used;
    c->buf[c->len] = '\0';
    return w;
}

static void report_latency(const char *name, double *lat, int n, int reflected)
{
    qsort(lat, (size_t)n, sizeof *lat, cmp_double);
    printf("serve latency %-8s VelocityCmd -> WheelSpeed reflecting it: p50 %.0f us, p99 %.0f us, "
           "max %.0f us (%d trials, %d reflected in the first frame)\n",
           name, lat[n / 2] * 1e6, lat[(int)(0.99 * (n - 1))] * 1e6, lat[n - 1] * 1e6, n,
           reflected);
}

/* Wheel 1 of the default layout turns at -vx/r * sin(60 deg): negative for vx > 0. */
static const char *vel_cmd(int positive)
{
    return positive ? "< send 121 6 E8 03 00 00 00 00 >" : "< send 121 6 18 FC 00 00 00 00 >";
}

static void bench_latency_lockstep(int trials)
{
    server s;
    const char *extra[] = {"--clock", "lockstep", "--timeout", "0", NULL};
    if (server_start(&s, extra) != 0)
        die("serve did not start");
    conn *c = calloc(1, sizeof *c);
    handshake(c, s.port);
    c->drop_when_full = 1;
    double *lat = calloc((size_t)trials, sizeof *lat);
    int reflected = 0;
    double w_prev = 0;
    for (int k = 0; k < trials; k++) {
        int positive = k % 2 == 0;
        /* settle: 30 Syncs (0.3 s) */
        for (int i = 0; i < 30; i++) {
            send_str(c, "< send 80 0 >");
            double w = (double)NAN;
            while (isnan(w)) {
                read_some(c, 1000);
                w = take_wheel1(c, NULL);
            }
            w_prev = w;
        }
        char msg[80];
        snprintf(msg, sizeof msg, "%s< send 80 0 >", vel_cmd(positive));
        double t0 = now_s();
        send_str(c, msg);
        double w = (double)NAN;
        while (isnan(w)) {
            read_some(c, 1000);
            w = take_wheel1(c, NULL);
        }
        lat[k] = now_s() - t0;
        if (positive ? w < w_prev - 0.05 : w > w_prev + 0.05)
            reflected++;
        w_prev = w;
    }
    report_latency("lockstep", lat, trials, reflected);
    close(c->fd);
    server_stop(&s, SIGTERM);
    free(lat);
    free(c);
}

static void bench_latency_fast(int trials)
{
    server s;
    const char *extra[] = {"--clock", "fast", "--timeout", "0", NULL};
    if (server_start(&s, extra) != 0)
        die("serve did not start");
    conn *c = calloc(1, sizeof *c);
    handshake(c, s.port);
    c->drop_when_full = 1;
    double *lat = calloc((size_t)trials, sizeof *lat);
    int done = 0, reflected = 0;
    for (int k = 0; k < trials; k++) {
        int positive = k % 2 == 0;
        /* settle for 50 ms of wall time (many seconds simulated), reading all */
        double end = now_s() + 0.05;
        double w_prev = (double)NAN;
        while (now_s() < end) {
            read_some(c, 5);
            double w = take_wheel1(c, NULL);
            if (!isnan(w))
                w_prev = w;
        }
        double t0 = now_s();
        send_str(c, vel_cmd(positive));
        int frames = 0;
        double deadline = t0 + 2.0;
        for (;;) {
            read_some(c, 5);
            /* look at each frame in order: the first that moves towards the new set-point */
            char *p = c->buf, *f;
            int hit = 0;
            while ((f = strstr(p, "< frame 141 ")) != NULL && strchr(f, '>') != NULL) {
                char *data = strchr(f + 12, ' ');
                unsigned lo, hi;
                if (data != NULL && sscanf(data + 1, "%2x%2x", &lo, &hi) == 2) {
                    double w = (int16_t)(uint16_t)(lo | hi << 8) * 0.01;
                    frames++;
                    if (!isnan(w_prev) && (positive ? w < w_prev - 0.05 : w > w_prev + 0.05)) {
                        hit = 1;
                        break;
                    }
                    w_prev = w;
                }
                p = strchr(f, '>') + 1;
            }
            size_t used = (size_t)(p - c->buf);
            memmove(c->buf, p, c->len - used);
            c->len -= used;
            c->buf[c->len] = '\0';
            if (hit) {
                lat[done++] = now_s() - t0;
                if (frames == 1)
                    reflected++;
                break;
            }
            if (now_s() > deadline)
                break;
        }
    }
    if (done > 0)
        report_latency("fast", lat, done, reflected);
    close(c->fd);
    server_stop(&s, SIGTERM);
    free(lat);
    free(c);
}

static void bench_jitter(double seconds)
{
    server s;
    char dur[32];
    snprintf(dur, sizeof dur, "%g", seconds);
    const char *extra[] = {"--clock", "realtime", "--duration", dur, NULL};
    if (server_start(&s, extra) != 0)
        die("serve did not start");
    server_stop(&s, 0);
    printf("serve realtime tick lateness over %g s: p50 %.0f us, p99 %.0f us, max %.0f us, "
           "%.0f ticks, %.0f overruns\n",
           seconds, summary_value(&s, "late_p50_us"), summary_value(&s, "late_p99_us"),
           summary_value(&s, "late_max_us"), summary_value(&s, "ticks"),
           summary_value(&s, "overruns"));
}

/* nclients clients each write `per` VelocityCmd frames as fast as the socket
 * takes them (reading and discarding what comes), then a Request; the rate is
 * all frames over the time until the last Request is answered. */
static void bench_throughput(int nclients, long per)
{
    server s;
    /* lockstep: no periodic telemetry, so the clients' reading is only the relay */
    const char *extra[] = {"--clock", "lockstep", "--timeout", "0", NULL};
    if (server_start(&s, extra) != 0)
        die("serve did not start");
    conn *c = calloc((size_t)nclients, sizeof *c);
    for (int i = 0; i < nclients; i++)
        handshake(&c[i], s.port);
    enum { BATCH = 200 };
    static char batch[BATCH * 34 + 32];
    batch[0] = '\0';
    for (int i = 0; i < BATCH; i++)
        strcat(batch, "< send 121 6 E8 03 00 00 00 00 >");
    size_t blen = strlen(batch);
    long *sent = calloc((size_t)nclients, sizeof *sent);
    int *answered = calloc((size_t)nclients, sizeof *answered);
    size_t *off = calloc((size_t)nclients, sizeof *off);
    struct pollfd *p = calloc((size_t)nclients, sizeof *p);
    for (int i = 0; i < nclients; i++) {
        fcntl(c[i].fd, F_SETFL, fcntl(c[i].fd, F_GETFL, 0) | O_NONBLOCK);
        memset(c[i].buf, ' ', 8);
    }
    int left = nclients;
    double t0 = now_s(), deadline = t0 + 60;
    static char sink[1 << 16];
    while (left > 0 && now_s() < deadline) {
        for (int i = 0; i < nclients; i++) {
            p[i].fd = c[i].fd;
            p[i].events = POLLIN | (sent[i] < per ? POLLOUT : 0);
        }
        poll(p, (nfds_t)nclients, 100);
        for (int i = 0; i < nclients; i++) {
            if ((p[i].revents & POLLOUT) && sent[i] < per) {
                ssize_t w = send(c[i].fd, batch + off[i], blen - off[i], MSG_NOSIGNAL);
                if (w > 0) {
                    off[i] += (size_t)w;
                    if (off[i] == blen) {
                        off[i] = 0;
                        sent[i] += BATCH;
                        if (sent[i] >= per)
                            send_str(&c[i], "< echo >"); /* answered to this client only */
                    }
                }
            }
            if (p[i].revents & POLLIN) {
                /* keep the last bytes of the previous read: "< echo >" may straddle */
                memcpy(sink, c[i].buf, 8);
                ssize_t r = recv(c[i].fd, sink + 8, sizeof sink - 9, 0);
                if (r > 0) {
                    sink[8 + r] = '\0';
                    if (sent[i] >= per && !answered[i] && strstr(sink, "< echo >") != NULL) {
                        answered[i] = 1;
                        left--;
                    }
                    memcpy(c[i].buf, sink + r, 8);
                }
            }
        }
    }
    double el = now_s() - t0;
    for (int i = 0; i < nclients; i++)
        close(c[i].fd);
    server_stop(&s, SIGTERM);
    double in = summary_value(&s, "frames_in");
    printf("serve TCP frames in with %2d client%s: %.0f frames/s (%.0f frames in %.2f s; "
           "queued out %.0f, dropped %.0f)\n",
           nclients, nclients == 1 ? " " : "s", in / el, in, el, summary_value(&s, "queued"),
           summary_value(&s, "dropped"));
    free(c);
    free(sent);
    free(answered);
    free(off);
    free(p);
}

int main(int argc, char **argv)
{
    if (argc < 3) {
        fprintf(stderr, "usage: omnisim-bench-serve OMNISIM SCENARIO.ini [--quick]\n");
        return 2;
    }
    bench_init("omnisim-bench-serve", argv[1], argv[2]);
    int quick = argc > 3 && strcmp(argv[3], "--quick") == 0;
    signal(SIGPIPE, SIG_IGN);
    bench_latency_lockstep(quick ? 20 : 200);
    bench_latency_fast(quick ? 10 : 100);
    bench_jitter(quick ? 2.0 : 10.0);
    bench_throughput(1, quick ? 100000 : 400000);
    bench_throughput(16, quick ? 10000 : 40000);
    return 0;
}

/* SPDX-License-Identifier: MIT */
/*
 * Benchmarks of `omnisim serve --profile cia402` over loopback TCP, with a raw
 * socketcand client (one poll and one recv per wake-up, frames parsed in
 * place, no allocation per frame), so that the client does not hide the
 * server's numbers behind its own:
 *   - SDO round trip (expedited upload of 0x6041): p50, p99, max, in each
 *     clock (realtime, fast, lockstep); target p99 < 2 ms;
 *   - SYNC to TPDO latency (TPDO1 of node 1 synchronous, transmission type 1)
 *     in each clock;
 *   - lockstep throughput: SYNC periods per second with three drives and
 *     four synchronous TPDOs each (12 frames a period), strictly one SYNC at
 *     a time and with four in flight; target >= 5000 periods/s.
 *
 *   omnisim-bench-cia402 OMNISIM SCENARIO.ini [--quick]
 *
 * Prints one line per measurement and whether each target is met; exits 0
 * (the targets are reported, not enforced), 1 when a measurement could not
 * be made.
 */
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "bench_client.h"

#define NODE 1      /* --node: the wheels are nodes 1, 2, 3 */
#define DRIVES 3

/* ---- the server -------------------------------------------------------- */

/* serve --profile cia402 --node NODE in that clock: 0 when it listens, -1
 * when it exited first (its stderr in s->summary). */
static int cia402_start(server *s, const char *clock)
{
    char node[8];
    snprintf(node, sizeof node, "%d", NODE);
    const char *extra[] = {"--profile", "cia402", "--node", node, "--clock", clock,
                           "--timeout", "0", NULL};
    return server_start(s, extra);
}

/* ---- the client: socketcand rawmode ------------------------------------ */

typedef struct {
    unsigned id;
    int len;
    uint8_t data[8];
} frame;

static int hexval(char ch)
{
    if (ch >= '0' && ch <= '9')
        return ch - '0';
    if (ch >= 'a' && ch <= 'f')
        return ch - 'a' + 10;
    if (ch >= 'A' && ch <= 'F')
        return ch - 'A' + 10;
    return -1;
}

/* Takes the complete messages from the buffer; every "< frame ID SEC DATA >"
 * goes to fn (which returns nonzero to stop there). Returns what fn returned. */
typedef int (*frame_fn)(const frame *f, void *ctx);

static int take_frames(conn *c, frame_fn fn, void *ctx)
{
    char *p = c->buf, *end = c->buf + c->len;
    int stop = 0;
    while (!stop) {
        char *lt = memchr(p, '<', (size_t)(end - p));
        if (lt == NULL) {
            p = end;
            break;
        }
        char *gt = memchr(lt, '>', (size_t)(end - lt));
        if (gt == NULL) {
            p = lt;
            break;
        }
        if (gt - lt > 9 && memcmp(lt, "< frame ", 8) == 0) {
            frame f = {0, 0, {0}};
            char *q = lt + 8;
            while (q < gt && hexval(*q) >= 0)
                f.id = f.id << 4 | (unsigned)hexval(*q++);
            q++;
            while (q < gt && *q != ' ')
                q++; /* the time stamp */
            q++;
            while (q + 1 < gt && hexval(q[0]) >= 0 && hexval(q[1]) >= 0 && f.len < 8) {
                f.data[f.len++] = (uint8_t)(hexval(q[0]) << 4 | hexval(q[1]));
                q += 2;
            }
            stop = fn(&f, ctx);
        }
        p = gt + 1;
    }
    size_t used = (size_t)(p - c->buf);
    memmove(c->buf, p, c->len - used);
    c->len -= used;
    c->buf[c->len] = '\0';
    return stop;
}

static int ignore_frame(const frame *f, void *ctx)
{
    (void)f;
    (void)ctx;
    return 0;
}

/* Reads and throws away what comes for ms milliseconds. */
static void drain(conn *c, int ms)
{
    double end = now_s() + ms * 1e-3;
    while (now_s() < end) {
        read_some(c, 1);
        take_frames(c, ignore_frame, NULL);
    }
}

/* ---- SDO ----------------------------------------------------------------- */

typedef struct {
    unsigned cob;
    uint16_t index;
    uint8_t sub;
    frame answer;
} sdo_wait;

static int sdo_match(const frame *f, void *ctx)
{
    sdo_wait *w = ctx;
    if (f->id != w->cob || f->len != 8)
        return 0;
    if ((unsigned)(f->data[1] | f->data[2] << 8) != w->index || f->data[3] != w->sub)
        return 0;
    w->answer = *f;
    return 1;
}

/* One SDO request; the answer's command byte, or -1 on timeout. *abort gets
 * the abort code of an abort. */
static int sdo_request(conn *c, int node, uint8_t cmd, uint16_t index, uint8_t sub, uint32_t value,
                       uint32_t *abort_code)
{
    char msg[96];
    snprintf(msg, sizeof msg, "< send %X 8 %02X %02X %02X %02X %02X %02X %02X %02X >", 0x600u + (unsigned)node,
             cmd, index & 0xFFu, index >> 8, sub, value & 0xFFu, (value >> 8) & 0xFFu,
             (value >> 16) & 0xFFu, value >> 24);
    sdo_wait w = {0x580u + (unsigned)node, index, sub, {0, 0, {0}}};
    send_str(c, msg);
    double end = now_s() + 2.0;
    while (!take_frames(c, sdo_match, &w)) {
        if (now_s() > end)
            return -1;
        read_some(c, 100);
    }
    if (abort_code != NULL)
        *abort_code = (uint32_t)w.answer.data[4] | (uint32_t)w.answer.data[5] << 8 |
                      (uint32_t)w.answer.data[6] << 16 | (uint32_t)w.answer.data[7] << 24;
    return w.answer.data[0];
}

static void sdo_write(conn *c, int node, uint16_t index, uint8_t sub, int bytes, uint32_t value)
{
    static const uint8_t cmd[5] = {0, 0x2F, 0x2B, 0x27, 0x23};
    uint32_t code = 0;
    int r = sdo_request(c, node, cmd[bytes], index, sub, value, &code);
    if (r != 0x60) {
        char msg[128];
        if (r == 0x80)
            snprintf(msg, sizeof msg, "SDO write 0x%04X:%02X on node %d aborted 0x%08X", index, sub, node,
                     code);
        else
            snprintf(msg, sizeof msg, "SDO write 0x%04X:%02X on node %d: answer %d", index, sub, node, r);
        die(msg);
    }
}

static void nmt(conn *c, int command, int node)
{
    char msg[64];
    snprintf(msg, sizeof msg, "< send 000 2 %02X %02X >", command, node);
    send_str(c, msg);
}

/* TPDO k (1..4) of a node: its transmission type, or disabled (type < 0). */
static void tpdo_config(conn *c, int node, int k, int type)
{
    uint32_t cob = 0x80u + 0x100u * (uint32_t)k + (uint32_t)node;
    uint16_t com = (uint16_t)(0x1800 + k - 1);
    sdo_write(c, node, com, 1, 4, cob | 0x80000000u);
    if (type < 0)
        return;
    sdo_write(c, node, com, 2, 1, (uint32_t)type);
    sdo_write(c, node, com, 1, 4, cob);
}

static double pct(const double *sorted, int n, double p)
{
    return sorted[(int)(p * (n - 1) + 0.5)];
}

static int targets_missed;

static void bench_sdo(const char *clock, int operational, int trials)
{
    server s;
    if (cia402_start(&s, clock) != 0)
        die("serve --profile cia402 did not start");
    conn *c = calloc(1, sizeof *c);
    handshake(c, s.port);
    int fast = strcmp(clock, "fast") == 0;
    if (fast) /* heartbeats every 100 ms of simulated time come a thousand times faster */
        for (int n = NODE; n < NODE + DRIVES; n++)
            sdo_write(c, n, 0x1017, 0, 2, 0);
    if (operational)
        nmt(c, 0x01, 0);
    drain(c, 100);
    double *lat = calloc((size_t)trials, sizeof *lat);
    int lost = 0;
    for (int k = 0; k < trials; k++) {
        double t0 = now_s();
        int r = sdo_request(c, NODE, 0x40, 0x6041, 0, 0, NULL);
        lat[k] = now_s() - t0;
        if (r != 0x4B)
            lost++;
        if (strcmp(clock, "realtime") == 0 && k % 16 == 15)
            drain(c, 1); /* as a master does between cycles */
    }
    qsort(lat, (size_t)trials, sizeof *lat, cmp_double);
    double p99 = pct(lat, trials, 0.99);
    int met = p99 < 2e-3 && lost == 0;
    targets_missed += !met;
    printf("cia402 SDO round trip   %-8s %-16s p50 %6.0f us, p99 %6.0f us, max %6.0f us "
           "(%d uploads of 0x6041, %d not answered): target p99 < 2 ms %s\n",
           clock, operational ? "(OPERATIONAL)" : fast ? "(pre-op, no hb)" : "(PRE-OPERATIONAL)",
           pct(lat, trials, 0.5) * 1e6, p99 * 1e6, lat[trials - 1] * 1e6, trials, lost,
           met ? "met" : "NOT MET");
    close(c->fd);
    server_stop(&s, SIGTERM);
    free(lat);
    free(c);
}

/* ---- SYNC to TPDO ---------------------------------------------------------- */

typedef struct {
    unsigned cob;
    int seen;
} tpdo_wait;

static int tpdo_match(const frame *f, void *ctx)
{
    tpdo_wait *w = ctx;
    if (f->id == w->cob)
        w->seen++;
    return w->seen > 0;
}

static void bench_sync_tpdo(const char *clock, int trials)
{
    server s;
    if (cia402_start(&s, clock) != 0)
        die("serve --profile cia402 did not start");
    conn *c = calloc(1, sizeof *c);
    handshake(c, s.port);
    for (int n = NODE; n < NODE + DRIVES; n++)
        sdo_write(c, n, 0x1017, 0, 2, 0); /* no heartbeats: only the TPDO comes back */
    tpdo_config(c, NODE, 1, 1);
    for (int k = 2; k <= 4; k++)
        tpdo_config(c, NODE, k, -1);
    nmt(c, 0x01, NODE); /* node 1 operational, the others pre-operational: no PDOs of theirs */
    drain(c, 50);
    double *lat = calloc((size_t)trials, sizeof *lat);
    int lost = 0, realtime = strcmp(clock, "realtime") == 0;
    for (int k = 0; k < trials; k++) {
        tpdo_wait w = {0x180u + NODE, 0};
        double t0 = now_s();
        send_str(c, "< send 80 0 >");
        double end = t0 + 1.0;
        while (!take_frames(c, tpdo_match, &w) && now_s() < end)
            read_some(c, 50);
        lat[k] = now_s() - t0;
        if (w.seen == 0)
            lost++;
        if (realtime)
            drain(c, 2); /* SYNCs 2 ms apart or more, as a master's cycle */
    }
    qsort(lat, (size_t)trials, sizeof *lat, cmp_double);
    printf("cia402 SYNC -> TPDO1    %-8s p50 %6.0f us, p99 %6.0f us, max %6.0f us (%d SYNCs, %d unanswered)\n",
           clock, pct(lat, trials, 0.5) * 1e6, pct(lat, trials, 0.99) * 1e6, lat[trials - 1] * 1e6, trials,
           lost);
    if (lost != 0)
        targets_missed++;
    close(c->fd);
    server_stop(&s, SIGTERM);
    free(lat);
    free(c);
}

/* ---- lockstep throughput ------------------------------------------------------- */

typedef struct {
    long tpdos;
    long other;
} count_ctx;

static int count_tpdo(const frame *f, void *ctx)
{
    count_ctx *k = ctx;
    unsigned fn = f->id & 0x780u, node = f->id & 0x7Fu;
    if ((fn == 0x180 || fn == 0x280 || fn == 0x380 || fn == 0x480) && node >= NODE &&
        node < NODE + DRIVES)
        k->tpdos++;
    else
        k->other++;
    return 0;
}

static void bench_throughput(int window, double seconds)
{
    server s;
    if (cia402_start(&s, "lockstep") != 0)
        die("serve --profile cia402 did not start");
    conn *c = calloc(1, sizeof *c);
    handshake(c, s.port);
    for (int n = NODE; n < NODE + DRIVES; n++)
        for (int k = 1; k <= 4; k++)
            tpdo_config(c, n, k, 1);
    nmt(c, 0x01, 0);
    /* one SYNC first: it brings the 12 TPDOs, so the setup is known to be done */
    count_ctx k = {0, 0};
    enum { PER = 4 * DRIVES };
    long sent = 0;
    double t0 = now_s(), end = t0 + seconds, deadline = t0 + seconds + 10;
    static char batch[64 * 16];
    batch[0] = '\0';
    for (int i = 0; i < window; i++)
        strcat(batch, "< send 80 0 >");
    send_str(c, batch);
    sent = window;
    long done = 0;
    while (now_s() < deadline) {
        if (!read_some(c, 1000))
            break;
        take_frames(c, count_tpdo, &k);
        long now_done = k.tpdos / PER;
        /* keep `window` SYNCs in flight until the time is up, then let them land */
        while (now_done > done) {
            done++;
            if (now_s() < end) {
                send_str(c, "< send 80 0 >");
                sent++;
            }
        }
        if (now_s() >= end && done >= sent)
            break;
    }
    double el = now_s() - t0;
    close(c->fd);
    server_stop(&s, SIGTERM);
    double rate = (double)done / el;
    int met = rate >= 5000 && k.tpdos == sent * PER;
    if (window == 1)
        targets_missed += !met;
    printf("cia402 lockstep         %d SYNC%s in flight: %7.0f SYNC periods/s (%ld periods in %.2f s, "
           "%ld TPDOs = %ld x 12, %ld other frames; server dropped %.0f): target >= 5000/s %s\n",
           window, window == 1 ? " " : "s", rate, done, el, k.tpdos, k.tpdos / PER, k.other,
           summary_value(&s, "dropped"), met ? "met" : "NOT MET");
    free(c);
}

int main(int argc, char **argv)
{
    if (argc < 3) {
        fprintf(stderr, "usage: omnisim-bench-cia402 OMNISIM SCENARIO.ini [--quick]\n");
        return 2;
    }
    bench_init("omnisim-bench-cia402", argv[1], argv[2]);
    int quick = argc > 3 && strcmp(argv[3], "--quick") == 0;
    signal(SIGPIPE, SIG_IGN);
    server probe;
    if (cia402_start(&probe, "lockstep") != 0) {
        char *nl = strchr(probe.summary, '\n');
        if (nl != NULL)
            *nl = '\0';
        printf("cia402 benchmarks: not run, serve --profile cia402 does not start here (%s)\n",
               probe.summary);
        return 1;
    }
    server_stop(&probe, SIGTERM);
    int trials = quick ? 200 : 2000;
    bench_sdo("realtime", 0, trials);
    bench_sdo("realtime", 1, trials);
    bench_sdo("fast", 0, trials);
    bench_sdo("lockstep", 0, trials);
    bench_sync_tpdo("realtime", quick ? 100 : 1000);
    bench_sync_tpdo("fast", quick ? 200 : 2000);
    bench_sync_tpdo("lockstep", quick ? 200 : 2000);
    bench_throughput(1, quick ? 1.0 : 3.0);
    bench_throughput(4, quick ? 1.0 : 3.0);
    printf("cia402 benchmarks: %s\n", targets_missed ? "a target was NOT met" : "every target met");
    return 0;
}

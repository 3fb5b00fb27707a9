/* SPDX-License-Identifier: MIT */
/*
 * `omnisim serve --profile cia402` end to end: the built CLI on loopback with
 * three CiA 402 drives (paper_fig5.ini: nodes 1, 2, 3), driven by the raw
 * socketcand client of tests/serve_util.c with hand-made CANopen frames; and
 * the EDS file against `omnisim serve --eds`.
 */
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "serve_client.h"
#include "suites.h"
#include "test_util.h"

/* ---- frames ------------------------------------------------------------------ */

/* Waits for the next frame with COB-ID id; its data as the server writes it
 * (contiguous hex, "" for none) into data, its stamp into *stamp. 1 if it came. */
static int expect_frame(client *c, unsigned id, char *data, size_t size, double *stamp,
                        double timeout)
{
    char head[32];
    snprintf(head, sizeof head, "< frame %03X ", id);
    if (!client_expect(c, head, timeout))
        return 0;
    double end = now_s() + timeout;
    c->buf[c->len] = '\0';
    while (strchr(c->buf, '>') == NULL) {
        if (now_s() >= end || client_read(c, end - now_s()) < 0)
            return 0;
        c->buf[c->len] = '\0';
    }
    char *close = strchr(c->buf, '>');
    double t = 0.0;
    char hex[40] = "";
    sscanf(c->buf, "%lf %39[0-9A-F]", &t, hex);
    snprintf(data, size, "%s", hex);
    if (stamp != NULL)
        *stamp = t;
    size_t used = (size_t)(close - c->buf) + 1;
    memmove(c->buf, c->buf + used, c->len - used);
    c->len -= used;
    c->buf[c->len] = '\0';
    return 1;
}

/* "< send ID N B0 B1 ... >" of bytes. */
static void send_frame(client *c, unsigned id, const uint8_t *b, int n)
{
    char msg[96];
    int k = snprintf(msg, sizeof msg, "< send %X %d", id, n);
    for (int i = 0; i < n; i++)
        k += snprintf(msg + k, sizeof msg - (size_t)k, " %02X", b[i]);
    snprintf(msg + k, sizeof msg - (size_t)k, " >");
    client_send(c, msg);
}

/* An SDO request to node; the server's answer (16 hex digits) into reply. */
static void sdo_exchange(client *c, unsigned node, const uint8_t req[8], char reply[40])
{
    send_frame(c, 0x600u + node, req, 8);
    ck_assert_msg(expect_frame(c, 0x580u + node, reply, 40, NULL, 5.0), "node %u: no SDO answer",
                  node);
}

/* An expedited upload of index:sub from node: the answer's 16 hex digits. */
static void sdo_upload(client *c, unsigned node, unsigned index, unsigned sub, char reply[40])
{
    uint8_t req[8] = {0x40, (uint8_t)index, (uint8_t)(index >> 8), (uint8_t)sub, 0, 0, 0, 0};
    sdo_exchange(c, node, req, reply);
}

/* An expedited download of a size-byte value, which must be acknowledged. */
static void sdo_download(client *c, unsigned node, unsigned index, unsigned sub, uint32_t value,
                         int size)
{
    static const uint8_t command[5] = {0, 0x2F, 0x2B, 0x27, 0x23};
    uint8_t req[8] = {command[size], (uint8_t)index, (uint8_t)(index >> 8), (uint8_t)sub,
                      (uint8_t)value, (uint8_t)(value >> 8), (uint8_t)(value >> 16),
                      (uint8_t)(value >> 24)};
    char reply[40], want[40];
    sdo_exchange(c, node, req, reply);
    snprintf(want, sizeof want, "60%02X%02X%02X00000000", index & 0xFFu, index >> 8, sub);
    ck_assert_msg(strcmp(reply, want) == 0, "node %u: download %04X:%02X = %u: answer %s", node,
                  index, sub, value, reply);
}

static void nmt(client *c, uint8_t command, uint8_t node)
{
    uint8_t b[2] = {command, node};
    send_frame(c, 0, b, 2);
}

/* Shutdown, switch on, enable operation: OPERATION ENABLED. */
static void enable(client *c, unsigned node)
{
    sdo_download(c, node, 0x6040, 0, 0x06, 2);
    sdo_download(c, node, 0x6040, 0, 0x07, 2);
    sdo_download(c, node, 0x6040, 0, 0x0F, 2);
}

/* The statusword of a node as its SDO answer's data says it ("4B416000xxxx0000"). */
static void statusword(client *c, unsigned node, char out[40])
{
    sdo_upload(c, node, 0x6041, 0, out);
    ck_assert_msg(strncmp(out, "4B416000", 8) == 0, "node %u: 0x6041 upload answered %s", node,
                  out);
}

static server start_cia402(const char *const *more)
{
    const char *extra[24] = {"--profile", "cia402", "--clock", "lockstep", "--timeout", "0"};
    int n = 6;
    for (int i = 0; more != NULL && more[i] != NULL && n < 23; i++)
        extra[n++] = more[i];
    extra[n] = NULL;
    server s;
    server_start(&s, extra);
    return s;
}

/* ---- tests ------------------------------------------------------------------- */

/* Each drive sends its boot-up frame when serving starts (the log has them at
 * t = 0; no client is connected yet), and again after an NMT reset node. */
START_TEST(test_boot_up)
{
    char log[] = "/tmp/omnisim-co-boot-XXXXXX";
    close(mkstemp(log));
    const char *more[] = {"--log", log, NULL};
    server s = start_cia402(more);
    client c;
    client_handshake(&c, s.port);
    sleep_ms(80); /* past the hold after rawmode */
    nmt(&c, 0x81, 0); /* reset node, all */
    char data[40];
    for (unsigned node = 1; node <= 3; node++) {
        ck_assert_msg(expect_frame(&c, 0x700u + node, data, sizeof data, NULL, 5.0),
                      "no boot-up of node %u after reset node", node);
        ck_assert_str_eq(data, "00");
    }
    /* stopped drives ignore SYNCs, the clock does not: 10 SYNCs, 100 ms, a heartbeat */
    nmt(&c, 0x02, 0);
    for (int k = 0; k < 10; k++)
        client_send(&c, "< send 80 0 >");
    double t = 0.0;
    for (unsigned node = 1; node <= 3; node++) {
        ck_assert_msg(expect_frame(&c, 0x700u + node, data, sizeof data, &t, 5.0),
                      "no heartbeat of node %u", node);
        ck_assert_msg(strcmp(data, "04") == 0 && t > 0.0999 && t < 0.1001,
                      "node %u: heartbeat %s at %g s", node, data, t);
    }
    client_close(&c);
    server_stop(&s, SIGTERM);
    ck_assert_int_eq(s.status, 0);
    ck_assert_msg(strstr(s.summary, "profile cia402 nodes 1-3 clock lockstep") != NULL, MSG_TEXT,
                  s.summary);
    char *text = read_whole_file(log, NULL);
    ck_assert_ptr_nonnull(text);
    ck_assert_msg(strncmp(text,
                          "(0.000000) can0 701#00\n(0.000000) can0 702#00\n(0.000000) can0 703#00\n",
                          strlen("(0.000000) can0 701#00\n") * 3) == 0,
                  "the log does not start with the boot-ups:\n" MSG_TEXT, text);
    free(text);
    unlink(log);
    ck_assert_int_eq((int)summary_value(&s, "node 2", "nmt_commands"), 2);
}
END_TEST

START_TEST(test_device_type)
{
    server s = start_cia402(NULL);
    client c;
    client_handshake(&c, s.port);
    char reply[40];
    for (unsigned node = 1; node <= 3; node++) {
        sdo_upload(&c, node, 0x1000, 0, reply);
        ck_assert_str_eq(reply, "4300100092010200"); /* 0x00020192, 4 bytes */
    }
    sdo_upload(&c, 2, 0x1018, 4, reply); /* serial number = node id */
    ck_assert_str_eq(reply, "4318100402000000");
    client_close(&c);
    server_stop(&s, SIGTERM);
    ck_assert_int_eq(s.status, 0);
    ck_assert_int_eq((int)summary_value(&s, "can", "sdo_requests"), 4);
    ck_assert_int_eq((int)summary_value(&s, "can", "sdo_aborts"), 0);
}
END_TEST

/* Malformed and foreign frames are counted and answered as CiA 301 says,
 * and change no other node's state: node 1 OPERATIONAL and OPERATION
 * ENABLED, node 2 PRE-OPERATIONAL and READY TO SWITCH ON, node 3 as it
 * booted; their statuswords and heartbeats are the same afterwards. */
START_TEST(test_bad_frames)
{
    server s = start_cia402(NULL);
    client c;
    client_handshake(&c, s.port);
    sleep_ms(80);
    nmt(&c, 0x01, 1); /* start node 1 */
    enable(&c, 1);
    sdo_download(&c, 2, 0x6040, 0, 0x06, 2); /* node 2: shutdown */
    char before[3][40], after[3][40], data[40];
    for (unsigned node = 1; node <= 3; node++)
        statusword(&c, node, before[node - 1]);
    ck_assert_str_ne(before[0], before[1]);
    ck_assert_str_ne(before[1], before[2]);

    /* wrong lengths: an NMT of one byte, an SDO of seven, a SYNC of two (EMCY 0x8240) */
    client_send(&c, "< send 0 1 01 >< send 602 7 40 41 60 00 00 00 00 >");
    client_send(&c, "< send 80 2 00 00 >");
    for (unsigned node = 1; node <= 3; node++) {
        ck_assert_msg(expect_frame(&c, 0x80u + node, data, sizeof data, NULL, 5.0),
                      "node %u: no EMCY for a SYNC of 2 bytes", node);
        ck_assert_msg(strncmp(data, "4082", 4) == 0 && strlen(data) == 16, "node %u: EMCY %s",
                      node, data);
    }
    /* unknown COB-IDs, an extended ID, a node that is not there */
    client_send(&c, "< send 555 1 00 >< send 7FF 0 >< send 00000602 8 40 00 10 00 00 00 00 00 >");
    client_send(&c, "< send 604 8 40 00 10 00 00 00 00 00 >");
    /* SDO command specifiers that mean nothing: abort 0x05040001 */
    uint8_t garbage[8] = {0xE0, 0x00, 0x10, 0x00, 0, 0, 0, 0};
    sdo_exchange(&c, 2, garbage, data);
    ck_assert_str_eq(data, "8000100001000405");
    garbage[0] = 0xA5; /* a block transfer's command: not offered */
    sdo_exchange(&c, 3, garbage, data);
    ck_assert_msg(strncmp(data, "80", 2) == 0, "node 3 answered %s", data);
    /* an RPDO shorter than its mapping (RPDO4: 0x6040 and 0x60FF, 6 bytes): EMCY 0x8210 */
    client_send(&c, "< send 501 2 00 00 >");
    ck_assert(expect_frame(&c, 0x081, data, sizeof data, NULL, 5.0));
    ck_assert_msg(strncmp(data, "1082", 4) == 0, "node 1: EMCY %s", data);
    /* an RPDO to a node in PRE-OPERATIONAL, NMT commands for nodes that are not there */
    client_send(&c, "< send 202 1 00 >");
    nmt(&c, 0x02, 5);
    nmt(&c, 0x81, 7);
    nmt(&c, 0x80, 4);

    for (unsigned node = 1; node <= 3; node++)
        statusword(&c, node, after[node - 1]);
    for (int i = 0; i < 3; i++)
        ck_assert_msg(strcmp(before[i], after[i]) == 0, "node %d: statusword %s, then %s", i + 1,
                      before[i], after[i]);
    /* the NMT states, from the heartbeats (every 100 ms of simulated time) */
    for (int k = 0; k < 12; k++)
        client_send(&c, "< send 80 0 >");
    static const char *const hb[3] = {"05", "7F", "7F"};
    for (unsigned node = 1; node <= 3; node++) {
        ck_assert_msg(expect_frame(&c, 0x700u + node, data, sizeof data, NULL, 5.0),
                      "no heartbeat of node %u", node);
        ck_assert_msg(strcmp(data, hb[node - 1]) == 0, "node %u: heartbeat %s", node, data);
    }
    client_close(&c);
    server_stop(&s, SIGTERM);
    ck_assert_int_eq(s.status, 0);
    ck_assert_double_ge(summary_value(&s, "can", "wrong_length"), 3);
    ck_assert_double_ge(summary_value(&s, "can", "rx_errors"), 3);
    ck_assert_double_ge(summary_value(&s, "can", "foreign"), 7);
    ck_assert_double_ge(summary_value(&s, "can", "sdo_aborts"), 2);
    ck_assert_int_eq((int)summary_value(&s, "node 1", "faults"), 0);
    ck_assert_int_eq((int)summary_value(&s, "node 2", "nmt_commands"), 0);
    ck_assert_int_eq((int)summary_value(&s, "node 3", "sdo_requests"), 3);
}
END_TEST

typedef struct {
    char *bytes;
    size_t len;
} blob;

/* Everything the client receives until text, appended to out. */
static void read_until(client *c, const char *text, blob *out)
{
    double end = now_s() + 10;
    for (;;) {
        c->buf[c->len] = '\0';
        char *p = strstr(c->buf, text);
        if (p != NULL) {
            size_t used = (size_t)(p - c->buf) + strlen(text);
            ck_assert(out->len + used < (1u << 22));
            memcpy(out->bytes + out->len, c->buf, used);
            out->len += used;
            memmove(c->buf, c->buf + used, c->len - used);
            c->len -= used;
            return;
        }
        ck_assert_msg(now_s() < end && client_read(c, end - now_s()) >= 0, "no '%s'", text);
    }
}

/* A master's session in lockstep: all nodes started and enabled in PV mode
 * with their targets, TPDO3 (statusword, position) of node 1 made synchronous
 * (every SYNC), then syncs SYNCs, each read to an echo; every byte received. */
static blob lockstep_transcript(int syncs)
{
    server s = start_cia402(NULL);
    client c;
    client_handshake(&c, s.port);
    sleep_ms(80);
    blob out = {malloc(1 << 22), 0};
    ck_assert_ptr_nonnull(out.bytes);
    nmt(&c, 0x01, 0);
    static const int32_t rpm[3] = {-3000, 3000, 0};
    for (unsigned node = 1; node <= 3; node++) {
        enable(&c, node);
        uint8_t b[6] = {0x0F, 0x00, (uint8_t)rpm[node - 1], (uint8_t)(rpm[node - 1] >> 8),
                        (uint8_t)(rpm[node - 1] >> 16), (uint8_t)((uint32_t)rpm[node - 1] >> 24)};
        send_frame(&c, 0x500u + node, b, 6); /* RPDO4: controlword, target velocity */
    }
    sdo_download(&c, 1, 0x1802, 1, 0x80000381u, 4); /* TPDO3 off, type 1, on */
    sdo_download(&c, 1, 0x1802, 2, 1, 1);
    sdo_download(&c, 1, 0x1802, 1, 0x00000381u, 4);
    client_send(&c, "< echo >");
    read_until(&c, "< echo >", &out);
    for (int k = 1; k <= syncs; k++) {
        client_send(&c, "< send 80 0 >< echo >");
        size_t from = out.len;
        read_until(&c, "< echo >", &out);
        /* TPDO3 answers the SYNC once, with the state after its 10 ms */
        char want[48];
        snprintf(want, sizeof want, "< frame 381 %d.%02d0000 ", k / 100, k % 100);
        out.bytes[out.len] = '\0';
        const char *first = strstr(out.bytes + from, "< frame 381 ");
        ck_assert_msg(first != NULL && strncmp(first, want, strlen(want)) == 0 &&
                          strstr(first + 1, "< frame 381 ") == NULL,
                      "SYNC %d: not one '%s' in " MSG_TEXT, k, want, out.bytes + from);
    }
    client_close(&c);
    server_stop(&s, SIGTERM);
    ck_assert_int_eq(s.status, 0);
    ck_assert_int_eq((int)summary_value(&s, "tcp", "dropped"), 0);
    ck_assert_int_eq((int)summary_value(&s, "can", "faults"), 0);
    ck_assert_int_eq((int)summary_value(&s, "node 1", "syncs"), syncs);
    ck_assert_msg(summary_value(&s, "final", "vx") > 0.5, "the robot did not move:\n" MSG_TEXT,
                  s.summary);
    return out;
}

START_TEST(test_lockstep_determinism)
{
    const int syncs = 150; /* 1.5 s */
    blob a = lockstep_transcript(syncs);
    blob b = lockstep_transcript(syncs);
    ck_assert_uint_gt(a.len, (size_t)syncs * 60);
    ck_assert_uint_eq(a.len, b.len);
    ck_assert_msg(memcmp(a.bytes, b.bytes, a.len) == 0, "two lockstep runs differ");
    free(a.bytes);
    free(b.bytes);
}
END_TEST

/* A simulation that diverges: every drive sends EMCY 0x6100, then serve ends
 * with exit status 1. (Explicit RK4 at 1 ms with the armature inductance on is
 * unstable once the motors are driven: see test_cli.c.) */
START_TEST(test_diverged)
{
    const char *more[] = {"--set", "sim.integrator=rk4", "--set", "motor.inductance=8.2e-5", NULL};
    server s = start_cia402(more);
    client c;
    client_handshake(&c, s.port);
    sleep_ms(80);
    nmt(&c, 0x01, 0);
    for (unsigned node = 1; node <= 3; node++) {
        enable(&c, node);
        sdo_download(&c, node, 0x60FF, 0, 3000, 4);
    }
    char burst[16 * 13 + 1] = "";
    for (int i = 0; i < 16; i++)
        strcat(burst, "< send 80 0 >");
    int emcys = 0;
    char data[40];
    for (int k = 0; k < 40 && emcys == 0; k++) {
        client_send(&c, burst);
        client_send(&c, "< echo >");
        if (client_expect(&c, "< frame 081 ", 5.0)) {
            emcys = 1;
            break;
        }
    }
    ck_assert_msg(emcys, "the simulation did not diverge (or no EMCY came)");
    client_close(&c);
    server_stop(&s, 0);
    ck_assert_int_eq(s.status, 1);
    ck_assert_msg(strstr(s.summary, "the state diverged") != NULL, MSG_TEXT, s.summary);
    for (int node = 1; node <= 3; node++) {
        char group[24];
        snprintf(group, sizeof group, "node %d", node);
        ck_assert_int_eq((int)summary_value(&s, group, "faults"), 1);
        ck_assert_int_ge((int)summary_value(&s, group, "emcys"), 1);
    }
    (void)data;
}
END_TEST

/* omnisim.eds is what `omnisim serve --eds` writes; the CLI's checks of
 * --profile, --node and --eds. */
START_TEST(test_eds_and_usage)
{
    char cmd[9000];
    const char *cli = cli_path(), *root = source_root();
    snprintf(cmd, sizeof cmd, "'%s' serve --eds | cmp -s - '%s/omnisim.eds'", cli, root);
    ck_assert_msg(run_shell(cmd) == 0, "omnisim.eds is not what `omnisim serve --eds` writes");
    snprintf(cmd, sizeof cmd, "'%s' serve --eds --node 5 | grep -q '^NodeID=5$'", cli);
    ck_assert_int_eq(run_shell(cmd), 0);
    snprintf(cmd, sizeof cmd,
             "'%s' serve '%s/scenarios/paper_fig5.ini' --tcp 127.0.0.1:0 --profile bogus 2>&1 "
             ">/dev/null | grep -q 'bogus'",
             cli, root);
    ck_assert_msg(run_shell(cmd) == 0, "--profile bogus: the message does not name it");
    const char *bad[] = {
        "--profile bogus",
        "--profile cia402 --node 0",
        "--profile cia402 --node 126", /* nodes 126, 127, 128 */
        "--profile cia402 --node 128",
        "--profile cia402 --set can.node=0",
        "--node 16", /* the omnisim profile's range */
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        snprintf(cmd, sizeof cmd,
                 "'%s' serve '%s/scenarios/paper_fig5.ini' --tcp 127.0.0.1:0 --clock fast "
                 "--duration 0.01 %s 2>/dev/null",
                 cli, root, bad[i]);
        ck_assert_msg(run_shell(cmd) == 2, "exit status of: serve %s", bad[i]);
    }
    static const char *const bad_eds[] = {"--eds --node 0", "--eds --node 128", "--eds --dbc"};
    for (size_t i = 0; i < sizeof bad_eds / sizeof bad_eds[0]; i++) {
        snprintf(cmd, sizeof cmd, "'%s' serve %s >/dev/null 2>&1", cli, bad_eds[i]);
        ck_assert_msg(run_shell(cmd) == 2, "exit status of: serve %s", bad_eds[i]);
    }
    /* the highest first node that fits, in the fast clock for a moment */
    snprintf(cmd, sizeof cmd,
             "'%s' serve '%s/scenarios/paper_fig5.ini' --tcp 127.0.0.1:0 --clock fast "
             "--duration 0.01 --profile cia402 --node 125 2>&1 | grep -q 'nodes 125-127'",
             cli, root);
    ck_assert_int_eq(run_shell(cmd), 0);
}
END_TEST

Suite *suite_cia402_serve(void)
{
    Suite *s = suite_create("cia402_serve");
    TCase *tc = tcase_create("tcp");
    tcase_add_test(tc, test_eds_and_usage);
    tcase_add_test(tc, test_boot_up);
    tcase_add_test(tc, test_device_type);
    tcase_add_test(tc, test_bad_frames);
    tcase_add_test(tc, test_lockstep_determinism);
    tcase_add_test(tc, test_diverged);
    tcase_set_timeout(tc, 180);
    suite_add_tcase(s, tc);
    return s;
}

/* SPDX-License-Identifier: MIT */
/* A CAN_RAW socket on a SocketCAN interface (vcan or real hardware); as a
 * serve transport, one such socket per bus. */
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>

#include "serve/transport.h"

#define READS_PER_POLL 256

struct socketcan {
    int fd;
    char iface[IF_NAMESIZE];
    int down;                 /* ENETDOWN seen, no frame through since */
    int lost;                 /* the interface was removed */
    socketcan_stats st;
};

/* An error of read() or write(): the interface down or gone is told once. */
static void link_error(socketcan *c, int err)
{
    if (err == ENODEV || err == ENXIO) {
        if (!c->lost)
            fprintf(stderr, "omnisim serve: --can %s: the interface is gone (%s): stopping\n",
                    c->iface, strerror(err));
        c->lost = 1;
    } else if (err == ENETDOWN && !c->down) {
        c->down = 1;
        c->st.link_downs++;
        fprintf(stderr,
                "omnisim serve: --can %s: the interface is down (%s): frames to it are "
                "dropped until it is up again\n",
                c->iface, strerror(err));
        fflush(stderr);
    }
}

/* A frame went through: the interface is up. */
static void link_ok(socketcan *c)
{
    if (c->down) {
        c->down = 0;
        fprintf(stderr, "omnisim serve: --can %s: the interface is up again\n", c->iface);
        fflush(stderr);
    }
}

socketcan *socketcan_open(const char *iface, char *err, size_t err_size)
{
    if (strlen(iface) >= IF_NAMESIZE) {
        snprintf(err, err_size, "--can %s: interface name too long", iface);
        return NULL;
    }
    int fd = socket(PF_CAN, SOCK_RAW, CAN_RAW);
    if (fd < 0) {
        snprintf(err, err_size, "--can %s: CAN socket: %s%s", iface, strerror(errno),
                 errno == EAFNOSUPPORT ? " (this kernel has no SocketCAN)" : "");
        return NULL;
    }
    unsigned idx = if_nametoindex(iface);
    if (idx == 0) {
        snprintf(err, err_size, "--can %s: no such interface", iface);
        close(fd);
        return NULL;
    }
    struct sockaddr_can addr;
    memset(&addr, 0, sizeof addr);
    addr.can_family = AF_CAN;
    addr.can_ifindex = (int)idx;
    int fl = fcntl(fd, F_GETFL, 0);
    if (bind(fd, (struct sockaddr *)&addr, sizeof addr) != 0 || fl < 0 ||
        fcntl(fd, F_SETFL, fl | O_NONBLOCK) != 0) {
        snprintf(err, err_size, "--can %s: %s", iface, strerror(errno));
        close(fd);
        return NULL;
    }
    socketcan *c = calloc(1, sizeof *c);
    if (c == NULL) {
        close(fd);
        snprintf(err, err_size, "out of memory");
        return NULL;
    }
    c->fd = fd;
    snprintf(c->iface, sizeof c->iface, "%s", iface);
    return c;
}

int socketcan_fd(const socketcan *c) { return c->fd; }

void socketcan_handle(socketcan *c, short revents, int bus, serve_rx_fn fn, void *ctx)
{
    if (!(revents & (POLLIN | POLLERR | POLLHUP)))
        return;
    for (int k = 0; k < READS_PER_POLL; k++) {
        struct can_frame cf;
        ssize_t got = read(c->fd, &cf, sizeof cf);
        if (got < 0) {
            if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
                c->st.read_errors++;
                link_error(c, errno);
            }
            return;
        }
        link_ok(c);
        if ((size_t)got != sizeof cf || (cf.can_id & CAN_ERR_FLAG)) {
            c->st.ignored++;
            continue;
        }
        omni_can_frame f;
        memset(&f, 0, sizeof f);
        if (cf.can_id & CAN_EFF_FLAG) {
            f.flags |= OMNI_CAN_FLAG_EXT;
            f.id = cf.can_id & CAN_EFF_MASK;
        } else {
            f.id = cf.can_id & CAN_SFF_MASK;
        }
        f.dlc = cf.can_dlc > 8 ? 8 : cf.can_dlc;
        if (cf.can_id & CAN_RTR_FLAG) {
            f.flags |= OMNI_CAN_FLAG_RTR;
            c->st.rtr_in++;
        } else {
            memcpy(f.data, cf.data, f.dlc);
        }
        c->st.frames_in++;
        fn(ctx, &f, bus, -1);
    }
}

void socketcan_send(socketcan *c, const omni_can_frame *f)
{
    struct can_frame cf;
    memset(&cf, 0, sizeof cf);
    cf.can_id = (f->flags & OMNI_CAN_FLAG_EXT) ? (f->id & CAN_EFF_MASK) | CAN_EFF_FLAG
                                               : f->id & CAN_SFF_MASK;
    if (f->flags & OMNI_CAN_FLAG_RTR)
        cf.can_id |= CAN_RTR_FLAG;
    cf.can_dlc = f->dlc > 8 ? 8 : f->dlc;
    memcpy(cf.data, f->data, cf.can_dlc);
    int err = 0;
    for (int tries = 0; tries < 2; tries++) {
        ssize_t w = write(c->fd, &cf, sizeof cf);
        if (w == (ssize_t)sizeof cf) {
            c->st.frames_out++;
            link_ok(c);
            return;
        }
        err = w < 0 ? errno : 0;
        if (err != EINTR)
            break;
    }
    if (err != 0 && err != ENOBUFS && err != EAGAIN && err != EWOULDBLOCK)
        link_error(c, err);
    c->st.dropped++; /* ENOBUFS / EAGAIN: the transmit queue is full */
}

const socketcan_stats *socketcan_get_stats(const socketcan *c) { return &c->st; }

int socketcan_lost(const socketcan *c) { return c->lost; }

void socketcan_close(socketcan *c)
{
    if (c == NULL)
        return;
    close(c->fd);
    free(c);
}

/* ---- as a serve transport ------------------------------------------------- */

/* Bus k on interface k. */
typedef struct {
    int count;
    socketcan *bus[SOCKETCAN_MAX_BUSES];
} socketcan_set;

static size_t can_max_fds(const void *impl) { return (size_t)((const socketcan_set *)impl)->count; }

static size_t can_pollfds(void *impl, struct pollfd *fds, int64_t now_ns, int64_t *wake_ns)
{
    (void)now_ns;
    const socketcan_set *set = impl;
    for (int k = 0; k < set->count; k++) {
        fds[k].fd = socketcan_fd(set->bus[k]);
        fds[k].events = POLLIN;
        fds[k].revents = 0;
    }
    *wake_ns = -1;
    return (size_t)set->count;
}

static void can_handle(void *impl, const struct pollfd *fds, size_t n, int64_t now_ns,
                       serve_rx_fn fn, void *ctx)
{
    (void)now_ns;
    socketcan_set *set = impl;
    for (int k = 0; k < set->count && (size_t)k < n; k++)
        socketcan_handle(set->bus[k], fds[k].revents, k, fn, ctx);
}

static void can_send(void *impl, int bus, const omni_can_frame *f, uint64_t stamp_us, int except)
{
    (void)stamp_us;
    (void)except;
    socketcan_set *set = impl;
    if (bus >= 0 && bus < set->count)
        socketcan_send(set->bus[bus], f);
}

static void can_describe(const void *impl, char *buf, size_t size)
{
    const socketcan_set *set = impl;
    int n = snprintf(buf, size, "on SocketCAN %s", set->bus[0]->iface);
    for (int k = 1; k < set->count && n >= 0 && (size_t)n < size; k++)
        n += snprintf(buf + n, size - (size_t)n, ",%s", set->bus[k]->iface);
}

/* One line per interface; with one, as it always was (no name). */
static void can_print_stats(const void *impl, FILE *out)
{
    const socketcan_set *set = impl;
    for (int k = 0; k < set->count; k++) {
        const socketcan_stats *c = socketcan_get_stats(set->bus[k]);
        fprintf(out,
                "omnisim serve: socketcan%s%s frames_in=%llu rtr_in=%llu frames_out=%llu "
                "dropped=%llu read_errors=%llu ignored=%llu link_downs=%llu\n",
                set->count > 1 ? " iface=" : "", set->count > 1 ? set->bus[k]->iface : "",
                (unsigned long long)c->frames_in, (unsigned long long)c->rtr_in,
                (unsigned long long)c->frames_out, (unsigned long long)c->dropped,
                (unsigned long long)c->read_errors, (unsigned long long)c->ignored,
                (unsigned long long)c->link_downs);
    }
}

static int can_lost(const void *impl)
{
    const socketcan_set *set = impl;
    for (int k = 0; k < set->count; k++)
        if (socketcan_lost(set->bus[k]))
            return 1;
    return 0;
}

static void can_close(void *impl)
{
    socketcan_set *set = impl;
    for (int k = 0; k < set->count; k++)
        socketcan_close(set->bus[k]);
    free(set);
}

static const serve_transport_ops socketcan_ops = {
    .name = "socketcan",
    .max_fds = can_max_fds,
    .pollfds = can_pollfds,
    .handle = can_handle,
    .send = can_send,
    .relay = NULL, /* the kernel delivers every frame to every socket on the bus */
    .flush = NULL,
    .pending = NULL,
    .describe = can_describe,
    .lost = can_lost,
    .print_stats = can_print_stats,
    .close = can_close,
};

int serve_transport_socketcan(serve_transport *t, const char *const *ifaces, int count, char *err,
                              size_t err_size)
{
    t->ops = NULL;
    t->impl = NULL;
    if (count < 1 || count > SOCKETCAN_MAX_BUSES) {
        snprintf(err, err_size, "--can: %d interfaces: 1 to %d can be served", count, SOCKETCAN_MAX_BUSES);
        return -1;
    }
    for (int k = 0; k < count; k++)
        for (int j = 0; j < k; j++)
            if (strcmp(ifaces[j], ifaces[k]) == 0) {
                snprintf(err, err_size, "--can: interface %s given twice (each robot needs a bus of its own)",
                         ifaces[k]);
                return -1;
            }
    socketcan_set *set = calloc(1, sizeof *set);
    if (set == NULL) {
        snprintf(err, err_size, "out of memory");
        return -1;
    }
    for (set->count = 0; set->count < count; set->count++) {
        set->bus[set->count] = socketcan_open(ifaces[set->count], err, err_size);
        if (set->bus[set->count] == NULL) {
            can_close(set);
            return -1;
        }
    }
    t->impl = set;
    t->ops = &socketcan_ops;
    return 0;
}

/* A CAN_RAW socket on a SocketCAN interface (vcan or real hardware). */
#include <errno.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>

#include "serve_io.h"

#define READS_PER_POLL 256

struct socketcan {
    int fd;
    socketcan_stats st;
};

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
    return c;
}

int socketcan_fd(const socketcan *c) { return c->fd; }

void socketcan_handle(socketcan *c, short revents, serve_rx_fn fn, void *ctx)
{
    if (!(revents & (POLLIN | POLLERR | POLLHUP)))
        return;
    for (int k = 0; k < READS_PER_POLL; k++) {
        struct can_frame cf;
        ssize_t got = read(c->fd, &cf, sizeof cf);
        if (got < 0) {
            if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)
                c->st.read_errors++;
            return;
        }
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
        fn(ctx, &f, -1);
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
    for (int tries = 0; tries < 2; tries++) {
        ssize_t w = write(c->fd, &cf, sizeof cf);
        if (w == (ssize_t)sizeof cf) {
            c->st.frames_out++;
            return;
        }
        if (!(w < 0 && errno == EINTR))
            break;
    }
    c->st.dropped++; /* ENOBUFS / EAGAIN: the transmit queue is full */
}

const socketcan_stats *socketcan_get_stats(const socketcan *c) { return &c->st; }

void socketcan_close(socketcan *c)
{
    if (c == NULL)
        return;
    close(c->fd);
    free(c);
}

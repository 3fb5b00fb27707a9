/* SPDX-License-Identifier: MIT */
/* The worker processes of a fit (pool.h). */
#include "fit/pool.h"

#include <errno.h>
#include <poll.h>
#include <signal.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "util/files.h"
#include "util/message.h"

/* A reply: the point's index, whether it failed and why, then m residuals. */
typedef struct {
    uint32_t index;
    int32_t failed;
    char why[FIT_ERR_MAX];
} reply_head;

static void worker_loop(const fit_pool *pool, int in, int out)
{
    const size_t n = pool->n, m = pool->m;
    const size_t request_size = sizeof(uint32_t) + n * sizeof(double);
    const size_t reply_size = sizeof(reply_head) + m * sizeof(double);
    char *request = malloc(request_size), *reply = malloc(reply_size);
    if (request == NULL || reply == NULL)
        _exit(3);
    while (read_all(in, request, request_size) == 0) {
        reply_head head;
        memset(&head, 0, sizeof head);
        memcpy(&head.index, request, sizeof head.index);
        double p[FIT_MAX_FREE];
        memcpy(p, request + sizeof(uint32_t), n * sizeof(double));
        double *r = (double *)(void *)(reply + sizeof head);
        head.failed = fit_sim_residuals(pool->fs, p, r, head.why, sizeof head.why) != 0;
        memcpy(reply, &head, sizeof head);
        if (write_all(out, reply, reply_size) != 0)
            _exit(3);
    }
    _exit(0);
}

int fit_pool_start(fit_pool *pool, int jobs, fit_sim *fs, char *err, size_t err_size)
{
    pool->jobs = 0;
    pool->fs = fs;
    pool->n = fs->pb->free_count;
    pool->m = fs->pb->log.sample_count;
    if (jobs <= 1)
        return 0;
    if (jobs > FIT_MAX_JOBS)
        jobs = FIT_MAX_JOBS;
    signal(SIGPIPE, SIG_IGN); /* a dead worker is an EPIPE here, not our death */
    for (int k = 0; k < jobs; k++) {
        int down[2], up[2];
        if (pipe(down) != 0) {
            set_error(err, err_size, "cannot start the workers: %s", strerror(errno));
            return -1;
        }
        if (pipe(up) != 0) {
            set_error(err, err_size, "cannot start the workers: %s", strerror(errno));
            close(down[0]);
            close(down[1]);
            return -1;
        }
        fflush(NULL);
        pid_t pid = fork();
        if (pid < 0) {
            set_error(err, err_size, "cannot start the workers: %s", strerror(errno));
            close(down[0]), close(down[1]), close(up[0]), close(up[1]);
            return -1;
        }
        if (pid == 0) {
            signal(SIGPIPE, SIG_DFL);
            for (int j = 0; j < pool->jobs; j++) /* the other workers' pipes */
                close(pool->to[j]), close(pool->from[j]);
            close(down[1]);
            close(up[0]);
            worker_loop(pool, down[0], up[1]);
        }
        close(down[0]);
        close(up[1]);
        pool->pid[k] = pid;
        pool->to[k] = down[1];
        pool->from[k] = up[0];
        pool->jobs = k + 1;
    }
    return 0;
}

int fit_pool_eval(fit_pool *pool, size_t count, const double *points, double *results, int *failed,
                  char (*why)[FIT_ERR_MAX], char *err, size_t err_size)
{
    const size_t n = pool->n, m = pool->m;
    if (pool->jobs == 0) {
        for (size_t k = 0; k < count; k++)
            failed[k] = fit_sim_residuals(pool->fs, points + k * n, results + k * m, why[k], FIT_ERR_MAX) != 0;
        return 0;
    }
    /* Point k goes to worker k % jobs; the requests are small, the pipes take them all at once. */
    const size_t request_size = sizeof(uint32_t) + n * sizeof(double);
    char request[sizeof(uint32_t) + FIT_MAX_FREE * sizeof(double)];
    size_t expected[FIT_MAX_JOBS] = {0};
    for (size_t k = 0; k < count; k++) {
        const int w = (int)(k % (size_t)pool->jobs);
        uint32_t index = (uint32_t)k;
        memcpy(request, &index, sizeof index);
        memcpy(request + sizeof index, points + k * n, n * sizeof(double));
        if (write_all(pool->to[w], request, request_size) != 0) {
            set_error(err, err_size, "a worker is gone: %s", strerror(errno));
            return -1;
        }
        expected[w]++;
    }
    /* The replies as they come, from whichever worker has one. */
    size_t outstanding = count;
    while (outstanding > 0) {
        struct pollfd fds[FIT_MAX_JOBS];
        int which[FIT_MAX_JOBS], nfds = 0;
        for (int w = 0; w < pool->jobs; w++)
            if (expected[w] > 0) {
                fds[nfds] = (struct pollfd){pool->from[w], POLLIN, 0};
                which[nfds++] = w;
            }
        if (poll(fds, (nfds_t)nfds, -1) < 0) {
            if (errno == EINTR)
                continue;
            set_error(err, err_size, "poll: %s", strerror(errno));
            return -1;
        }
        for (int j = 0; j < nfds; j++) {
            if (fds[j].revents == 0)
                continue;
            const int w = which[j];
            reply_head head;
            if (read_all(pool->from[w], &head, sizeof head) != 0 || head.index >= count ||
                read_all(pool->from[w], results + (size_t)head.index * m, m * sizeof(double)) != 0) {
                set_error(err, err_size, "a worker died (process %ld)", (long)pool->pid[w]);
                return -1;
            }
            failed[head.index] = head.failed != 0;
            memcpy(why[head.index], head.why, FIT_ERR_MAX);
            why[head.index][FIT_ERR_MAX - 1] = '\0';
            expected[w]--;
            outstanding--;
        }
    }
    return 0;
}

void fit_pool_stop(fit_pool *pool)
{
    for (int w = 0; w < pool->jobs; w++) {
        close(pool->to[w]); /* EOF: the worker ends */
        close(pool->from[w]);
    }
    for (int w = 0; w < pool->jobs; w++)
        waitpid(pool->pid[w], NULL, 0);
    pool->jobs = 0;
}

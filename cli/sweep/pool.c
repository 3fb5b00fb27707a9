/* SPDX-License-Identifier: MIT */
/* The worker pool of a sweep (pool.h). */
#define _XOPEN_SOURCE 700

#include "sweep/pool.h"

#include <errno.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include "sweep/columns.h"
#include "sweep/journal.h"
#include "sweep/points.h"
#include "sweep/run_point.h"
#include "util/clock.h"
#include "util/files.h"
#include "util/message.h"
#include "util/status.h"

/* Runs in flight per worker: a batch to work on and one queued behind it. */
#define IN_FLIGHT (2 * POINTS_AT_ONCE)

typedef struct {
    pid_t pid;     /* 0: none (not started, or reaped) */
    int task_fd;   /* parent writes "RUN\n"; -1 once closed */
    int result_fd; /* worker writes "RUN\tROW\n" */
    long inflight[IN_FLIGHT]; /* oldest first: the rows come back in this order */
    int inflight_count;
    int solo; /* runs one point at a time (after a worker died with several in flight) */
    char buf[2 * SWEEP_ROW_MAX + 64];
    size_t used;
} worker;

typedef struct {
    const study *st;
    char **rows;
    int journal_fd; /* -1 once a write to it failed */
    const char *journal_path;
    int journal_failed;
    worker *ws;
    int jobs;
    long *queue; /* the runs to do, in order; queue[next..todo) not handed out yet */
    long todo, next, done;
    int alive;
    int status;
} pool;

/* ---- the worker process ------------------------------------------------------------ */

/* The next run number from the task pipe; 0, or -1 at its end. */
static int read_task(int fd, char *in, size_t in_size, size_t *have, long *run)
{
    for (;;) {
        char *nl = memchr(in, '\n', *have);
        if (nl != NULL) {
            *nl = '\0';
            *run = strtol(in, NULL, 10);
            size_t consumed = (size_t)(nl - in) + 1;
            memmove(in, in + consumed, *have - consumed);
            *have -= consumed;
            return 0;
        }
        if (*have == in_size)
            _exit(3);
        ssize_t n = read(fd, in + *have, in_size - *have);
        if (n < 0 && errno == EINTR)
            continue;
        if (n <= 0)
            return -1;
        *have += (size_t)n;
    }
}

/* Whether the task pipe has more to read right now. */
static int task_waiting(int fd)
{
    struct pollfd pfd = {fd, POLLIN, 0};
    return poll(&pfd, 1, 0) > 0 && (pfd.revents & POLLIN);
}

static void worker_main(const study *st, int task_fd, int result_fd, int solo)
{
    point_runner w;
    if (point_runner_init(&w, st) != 0)
        _exit(3);
    char in[32 * IN_FLIGHT];
    size_t have = 0;
    long runs[POINTS_AT_ONCE];
    static char rows[POINTS_AT_ONCE][SWEEP_ROW_MAX];
    static char msg[POINTS_AT_ONCE * (SWEEP_ROW_MAX + 64)]; /* a batch's rows in one write: one wakeup of the parent */
    const int most = solo ? 1 : POINTS_AT_ONCE;
    while (read_task(task_fd, in, sizeof in, &have, &runs[0]) == 0) {
        /* the runs already sent join the first: a batch (the results do not depend on it) */
        int count = 1;
        while (count < most && (memchr(in, '\n', have) != NULL || task_waiting(task_fd)) &&
               read_task(task_fd, in, sizeof in, &have, &runs[count]) == 0)
            count++;
        run_points(st, &w, runs, count, &rows[0][0], sizeof rows[0]);
        size_t used = 0;
        for (int p = 0; p < count; p++) {
            int len = snprintf(msg + used, sizeof msg - used, "%ld\t%s\n", runs[p], rows[p]);
            if (len < 0 || (size_t)len >= sizeof msg - used) {
                point_runner_free(&w);
                _exit(0);
            }
            used += (size_t)len;
        }
        if (write_all(result_fd, msg, used) != 0) {
            point_runner_free(&w);
            _exit(0);
        }
    }
    point_runner_free(&w);
    _exit(0);
}

/* ---- starting, feeding and reaping workers ----------------------------------------------- */

static int spawn(pool *p, int index)
{
    int task[2], result[2];
    if (pipe(task) != 0)
        return -1;
    if (pipe(result) != 0) {
        close(task[0]);
        close(task[1]);
        return -1;
    }
    fflush(stdout);
    fflush(stderr);
    pid_t pid = fork();
    if (pid < 0) {
        close(task[0]);
        close(task[1]);
        close(result[0]);
        close(result[1]);
        return -1;
    }
    if (pid == 0) {
        for (int k = 0; k < p->jobs; k++)
            if (k != index && p->ws[k].pid > 0) {
                close(p->ws[k].task_fd);
                close(p->ws[k].result_fd);
            }
        close(task[1]);
        close(result[0]);
        signal(SIGPIPE, SIG_DFL);
        worker_main(p->st, task[0], result[1], p->ws[index].solo);
    }
    close(task[0]);
    close(result[1]);
    worker *w = &p->ws[index];
    w->pid = pid;
    w->task_fd = task[1];
    w->result_fd = result[0];
    w->inflight_count = 0;
    w->used = 0;
    return 0;
}

static int send_task(worker *w, long run)
{
    char line[32];
    int len = snprintf(line, sizeof line, "%ld\n", run);
    if (write_all(w->task_fd, line, (size_t)len) != 0)
        return -1;
    w->inflight[w->inflight_count++] = run;
    return 0;
}

/* Up to count more runs from the queue to w. */
static void feed(pool *p, worker *w, int count)
{
    for (int q = 0; q < count && p->next < p->todo; q++)
        if (w->inflight_count < (w->solo ? 2 : IN_FLIGHT) && send_task(w, p->queue[p->next]) == 0)
            p->next++;
}

/* Every worker started, and IN_FLIGHT runs per worker (a batch to work on, one queued),
 * dealt round the workers. */
static void start_workers(pool *p)
{
    for (int k = 0; k < p->jobs; k++) {
        if (spawn(p, k) != 0) {
            fprintf(stderr, "omnisim: cannot start a worker process: %s\n", strerror(errno));
            p->status = EXIT_SIM_FAILED;
            break;
        }
    }
    for (int q = 0; q < IN_FLIGHT; q++)
        for (int k = 0; k < p->jobs; k++)
            if (p->ws[k].pid > 0)
                feed(p, &p->ws[k], 1);
    p->alive = 0;
    for (int k = 0; k < p->jobs; k++)
        p->alive += p->ws[k].pid > 0;
}

/* The complete lines in w's buffer: each the row of its oldest run in flight. */
static void take_rows(pool *p, worker *w)
{
    char *nl;
    while ((nl = memchr(w->buf, '\n', w->used)) != NULL) {
        *nl = '\0';
        char *tab = strchr(w->buf, '\t');
        long run = strtol(w->buf, NULL, 10);
        if (tab != NULL && w->inflight_count > 0 && w->inflight[0] == run) {
            p->rows[run] = strdup(tab + 1);
            if (p->journal_fd >= 0 && journal_append(p->st, p->journal_fd, run, tab + 1) != 0) {
                fprintf(stderr, "omnisim: %s: cannot write the journal: %s; the sweep goes on without it "
                        "(exit status 1)\n", p->journal_path, strerror(errno));
                p->journal_fd = -1;
                p->journal_failed = 1;
            }
            p->done++;
            memmove(&w->inflight[0], &w->inflight[1], (size_t)(w->inflight_count - 1) * sizeof w->inflight[0]);
            w->inflight_count--;
            feed(p, w, 1);
        }
        size_t consumed = (size_t)(nl - w->buf) + 1;
        memmove(w->buf, w->buf + consumed, w->used - consumed);
        w->used -= consumed;
    }
}

/* Worker k is gone: reaped. Alone in a run, the run it died in is a row with that
 * error; with several runs in flight (a batch) the culprit is not known: they are handed
 * out again and its replacement runs one point at a time, so that a run that kills the
 * worker again is found. While runs remain a new worker takes its place. */
static void reap(pool *p, int k)
{
    worker *w = &p->ws[k];
    close(w->result_fd);
    if (w->task_fd >= 0)
        close(w->task_fd);
    int wstatus = 0;
    waitpid(w->pid, &wstatus, 0);
    w->pid = 0;
    p->alive--;
    if (w->inflight_count > 0 && !w->solo) {
        for (int q = w->inflight_count - 1; q >= 0; q--)
            p->queue[--p->next] = w->inflight[q]; /* hand them out again, in order */
        w->inflight_count = 0;
        w->solo = 1;
    } else if (w->inflight_count > 0) {
        long run = w->inflight[0];
        point_sets ps;
        char row[SWEEP_ROW_MAX], why[128];
        point_build(p->st, run, &ps);
        if (WIFSIGNALED(wstatus))
            snprintf(why, sizeof why, "the worker died from signal %d in this run", WTERMSIG(wstatus));
        else
            snprintf(why, sizeof why, "the worker exited with status %d in this run",
                     WIFEXITED(wstatus) ? WEXITSTATUS(wstatus) : -1);
        columns_format_row(p->st, run, &ps, NULL, why, row, sizeof row);
        p->rows[run] = strdup(row); /* not journaled: a rerun tries it again */
        p->done++;
        for (int q = w->inflight_count - 1; q >= 1; q--)
            p->queue[--p->next] = w->inflight[q]; /* hand them out again */
        w->inflight_count = 0;
    }
    if (p->next < p->todo) {
        if (spawn(p, k) == 0) {
            p->alive++;
            feed(p, w, w->solo ? 2 : IN_FLIGHT);
        } else {
            fprintf(stderr, "omnisim: cannot restart a worker process: %s\n", strerror(errno));
            p->status = EXIT_SIM_FAILED;
        }
    }
}

/* One round of the loop: idle workers told there is no more work, then whatever the
 * workers have written read. Returns 0, or -1 when poll failed. */
static int poll_round(pool *p, struct pollfd *fds)
{
    for (int k = 0; k < p->jobs; k++) { /* no more work: an idle worker sees EOF and exits */
        worker *w = &p->ws[k];
        if (w->pid > 0 && w->task_fd >= 0 && w->inflight_count == 0 && p->next >= p->todo) {
            close(w->task_fd);
            w->task_fd = -1;
        }
    }
    for (int k = 0; k < p->jobs; k++) {
        fds[k].fd = p->ws[k].pid > 0 ? p->ws[k].result_fd : -1;
        fds[k].events = POLLIN;
        fds[k].revents = 0;
    }
    if (poll(fds, (nfds_t)p->jobs, 1000) < 0)
        return errno == EINTR ? 0 : -1;
    for (int k = 0; k < p->jobs; k++) {
        worker *w = &p->ws[k];
        if (w->pid <= 0 || !(fds[k].revents & (POLLIN | POLLHUP | POLLERR)))
            continue;
        ssize_t n = read(w->result_fd, w->buf + w->used, sizeof w->buf - w->used);
        if (n < 0 && errno == EINTR)
            continue;
        if (n > 0) {
            w->used += (size_t)n;
            take_rows(p, w);
        } else {
            reap(p, k);
        }
    }
    return 0;
}

/* Workers still running (the loop was cut short) stopped and reaped. */
static void stop_workers(pool *p)
{
    for (int k = 0; k < p->jobs; k++)
        if (p->ws[k].pid > 0) {
            kill(p->ws[k].pid, SIGTERM);
            waitpid(p->ws[k].pid, NULL, 0);
            p->ws[k].pid = 0;
        }
}

int pool_run(const study *st, char **rows, int journal_fd, const char *journal_path, pool_summary *sum)
{
    pool p = {st, rows, journal_fd, journal_path, 0, NULL, 0, NULL, 0, 0, 0, 0, 0};
    p.queue = malloc((size_t)st->runs * sizeof *p.queue);
    if (p.queue == NULL)
        return fail(EXIT_SIM_FAILED, "out of memory");
    for (long run = 0; run < st->runs; run++)
        if (study_in_shard(st, run) && rows[run] == NULL)
            p.queue[p.todo++] = run;
    p.jobs = st->jobs < p.todo ? st->jobs : (int)p.todo;
    double started = monotonic_seconds(), last_report = started;
    p.ws = calloc((size_t)(p.jobs > 0 ? p.jobs : 1), sizeof *p.ws);
    struct pollfd *fds = calloc((size_t)(p.jobs > 0 ? p.jobs : 1), sizeof *fds);
    if (p.ws == NULL) {
        free(fds);
        free(p.queue);
        return fail(EXIT_SIM_FAILED, "out of memory");
    }
    signal(SIGPIPE, SIG_IGN);
    start_workers(&p);
    while (p.alive > 0 && fds != NULL && poll_round(&p, fds) == 0) {
        double now = monotonic_seconds();
        if (st->progress && now - last_report >= 2.0) {
            fprintf(stderr, "omnisim: sweep %s: %ld of %ld runs\n", st->name, p.done, p.todo);
            last_report = now;
        }
    }
    sum->todo = p.todo;
    sum->done = p.done;
    sum->jobs = p.jobs;
    sum->journal_failed = p.journal_failed;
    sum->elapsed = monotonic_seconds() - started;
    stop_workers(&p);
    free(fds);
    free(p.ws);
    free(p.queue);
    return p.status;
}

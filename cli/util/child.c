/* SPDX-License-Identifier: MIT */
/* Child processes (child.h). */
#define _XOPEN_SOURCE 700 /* realpath */

#include "util/child.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include "util/files.h"

/* Without PATH, look where execvp would. */
#define DEFAULT_PATH "/usr/local/bin:/usr/bin:/bin"

int child_find_program(const char *name, char *found, size_t found_size)
{
    const char *path = getenv("PATH");
    if (path == NULL)
        path = DEFAULT_PATH;
    while (*path != '\0') {
        const char *end = strchr(path, ':');
        size_t length = end == NULL ? strlen(path) : (size_t)(end - path);
        char candidate[CLI_PATH_MAX];
        /* An empty entry means the current folder, as for execvp. */
        int written = snprintf(candidate, sizeof candidate, "%.*s%s%s", (int)length, path,
                               length == 0 ? "./" : "/", name);
        struct stat info;
        char resolved[PATH_MAX];
        if (written > 0 && (size_t)written < sizeof candidate && stat(candidate, &info) == 0 &&
            S_ISREG(info.st_mode) && access(candidate, X_OK) == 0 &&
            realpath(candidate, resolved) != NULL && strlen(resolved) < found_size) {
            memcpy(found, resolved, strlen(resolved) + 1);
            return 0;
        }
        if (end == NULL)
            break;
        path = end + 1;
    }
    return -1;
}

void last_line(const char *text, char *line, size_t line_size)
{
    const char *end = text + strlen(text);
    while (end > text && (end[-1] == '\n' || end[-1] == '\r' || end[-1] == ' '))
        end--;
    const char *start = end;
    while (start > text && start[-1] != '\n')
        start--;
    snprintf(line, line_size, "%.*s", (int)(end - start), start);
}

/* In the child: only async-signal-safe calls between fork and exec. Standard input is in_fd, or
 * /dev/null when it is -1. */
static void exec_child(const char *program, char *const argv[], const char *dir, int in_fd, int err_fd)
{
    static const char exec_failed[] = "cannot start the program\n";
    int null_fd = open("/dev/null", O_RDWR);
    if (null_fd >= 0) {
        dup2(in_fd >= 0 ? in_fd : null_fd, STDIN_FILENO);
        dup2(null_fd, STDOUT_FILENO);
    }
    dup2(err_fd, STDERR_FILENO);
    if (dir == NULL || chdir(dir) == 0)
        execv(program, argv);
    if (write(STDERR_FILENO, exec_failed, sizeof exec_failed - 1) < 0)
        _exit(127);
    _exit(127);
}

/* Reads fd to its end, keeping the last capacity bytes (the error comes last). */
static void read_tail(int fd, char *messages, size_t messages_size)
{
    size_t capacity = messages_size - 1, used = 0;
    for (;;) {
        if (used == capacity) {
            size_t keep = capacity / 2;
            memmove(messages, messages + (used - keep), keep);
            used = keep;
        }
        ssize_t got = read(fd, messages + used, capacity - used);
        if (got < 0 && errno == EINTR)
            continue;
        if (got <= 0)
            break;
        used += (size_t)got;
    }
    messages[used] = '\0';
}

int child_run(const char *program, char *const argv[], const char *dir, char *messages,
              size_t messages_size)
{
    int pipe_fds[2];
    if (pipe(pipe_fds) != 0)
        return -1;
    fflush(NULL); /* nothing buffered is written twice */
    pid_t child = fork();
    if (child < 0) {
        close(pipe_fds[0]);
        close(pipe_fds[1]);
        return -1;
    }
    if (child == 0) {
        close(pipe_fds[0]);
        exec_child(program, argv, dir, -1, pipe_fds[1]);
    }
    close(pipe_fds[1]);
    read_tail(pipe_fds[0], messages, messages_size);
    close(pipe_fds[0]);
    int status = 0;
    while (waitpid(child, &status, 0) < 0)
        if (errno != EINTR)
            return -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

int child_start(child_process *child, const char *program, char *const argv[], const char *dir)
{
    int input[2], errors[2];
    child->pid = -1;
    child->input = child->errors = -1;
    if (socketpair(AF_UNIX, SOCK_STREAM, 0, input) != 0)
        return -1;
    if (pipe(errors) != 0) {
        close(input[0]);
        close(input[1]);
        return -1;
    }
    /* Not inherited by children started later: one holding this child's input open would keep it
     * from ever reading the end of it. */
    fcntl(input[0], F_SETFD, FD_CLOEXEC);
    fcntl(errors[0], F_SETFD, FD_CLOEXEC);
    fflush(NULL); /* nothing buffered is written twice */
    pid_t pid = fork();
    if (pid == 0) {
        close(input[0]);
        close(errors[0]);
        exec_child(program, argv, dir, input[1], errors[1]);
    }
    close(input[1]);
    close(errors[1]);
    if (pid < 0) {
        close(input[0]);
        close(errors[0]);
        return -1;
    }
    child->pid = pid;
    child->input = input[0];
    child->errors = errors[0];
    return 0;
}

int child_send(child_process *child, const char *text)
{
    size_t length = strlen(text), sent = 0;
    while (child->input >= 0 && sent < length) {
        ssize_t n = send(child->input, text + sent, length - sent, MSG_NOSIGNAL);
        if (n < 0 && errno == EINTR)
            continue;
        if (n <= 0)
            return -1;
        sent += (size_t)n;
    }
    return sent == length ? 0 : -1;
}

int child_finish(child_process *child, char *messages, size_t messages_size)
{
    if (child->input >= 0)
        close(child->input);
    child->input = -1;
    read_tail(child->errors, messages, messages_size);
    close(child->errors);
    child->errors = -1;
    int status = 0;
    while (waitpid(child->pid, &status, 0) < 0)
        if (errno != EINTR)
            return -1;
    child->pid = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

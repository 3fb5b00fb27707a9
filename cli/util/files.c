/* SPDX-License-Identifier: MIT */
/* Paths, folders and the atomic write (files.h). */
#define _XOPEN_SOURCE 700 /* realpath */

#include "util/files.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "util/message.h"

int make_dirs(const char *dir)
{
    char partial[CLI_PATH_MAX];
    size_t length = strlen(dir);
    if (length == 0 || length >= sizeof partial) {
        errno = length == 0 ? ENOENT : ENAMETOOLONG;
        return -1;
    }
    memcpy(partial, dir, length + 1);
    for (size_t i = 1; i <= length; i++) {
        if (partial[i] != '/' && partial[i] != '\0')
            continue;
        char kept = partial[i];
        partial[i] = '\0';
        struct stat info;
        if (stat(partial, &info) != 0) {
            if (mkdir(partial, 0777) != 0 && errno != EEXIST)
                return -1;
        } else if (!S_ISDIR(info.st_mode)) {
            errno = ENOTDIR;
            return -1;
        }
        partial[i] = kept;
    }
    return 0;
}

int path_join(char *out, size_t out_size, const char *dir, const char *file)
{
    size_t dir_length = strlen(dir);
    int needs_slash = dir_length > 0 && dir[dir_length - 1] != '/';
    int written = snprintf(out, out_size, "%s%s%s", dir, needs_slash ? "/" : "", file);
    return written < 0 || (size_t)written >= out_size ? -1 : 0;
}

const char *path_base(const char *path)
{
    const char *slash = strrchr(path, '/');
    return slash == NULL ? path : slash + 1;
}

int path_stem(const char *path, char *out, size_t out_size)
{
    const char *base = path_base(path);
    const char *dot = strrchr(base, '.');
    size_t length = dot == NULL || dot == base ? strlen(base) : (size_t)(dot - base);
    if (length >= out_size)
        return -1;
    memcpy(out, base, length);
    out[length] = '\0';
    return 0;
}

/* Splits an absolute, canonical path into its components in place. */
static size_t path_components(char *path, char **parts, size_t capacity)
{
    size_t count = 0;
    char *cursor = path;
    while (*cursor != '\0' && count < capacity) {
        while (*cursor == '/')
            *cursor++ = '\0';
        if (*cursor == '\0')
            break;
        parts[count++] = cursor;
        while (*cursor != '\0' && *cursor != '/')
            cursor++;
    }
    return count;
}

int path_relative(const char *dir, const char *file, char *out, size_t out_size)
{
    /* Canonical forms, so that "out", "./out/" and a symlink to it all compare equal. */
    char file_dir[CLI_PATH_MAX];
    const char *slash = strrchr(file, '/');
    const char *base = slash == NULL ? file : slash + 1;
    if (slash == NULL)
        snprintf(file_dir, sizeof file_dir, ".");
    else if (slash == file)
        snprintf(file_dir, sizeof file_dir, "/");
    else if ((size_t)(slash - file) >= sizeof file_dir)
        return -1;
    else
        snprintf(file_dir, sizeof file_dir, "%.*s", (int)(slash - file), file);

    char from[PATH_MAX], to[PATH_MAX];
    if (realpath(dir, from) == NULL || realpath(file_dir, to) == NULL)
        return -1;

    enum { max_parts = 512 };
    char *from_parts[max_parts], *to_parts[max_parts];
    size_t from_count = path_components(from, from_parts, max_parts);
    size_t to_count = path_components(to, to_parts, max_parts);
    size_t common = 0;
    while (common < from_count && common < to_count &&
           strcmp(from_parts[common], to_parts[common]) == 0)
        common++;

    size_t used = 0;
    out[0] = '\0';
    for (size_t i = common; i < from_count; i++) {
        int written = snprintf(out + used, out_size - used, "../");
        if (written < 0 || (size_t)written >= out_size - used)
            return -1;
        used += (size_t)written;
    }
    for (size_t i = common; i < to_count; i++) {
        int written = snprintf(out + used, out_size - used, "%s/", to_parts[i]);
        if (written < 0 || (size_t)written >= out_size - used)
            return -1;
        used += (size_t)written;
    }
    int written = snprintf(out + used, out_size - used, "%s", base);
    return written < 0 || (size_t)written >= out_size - used ? -1 : 0;
}

int write_all(int fd, const void *data, size_t size)
{
    const char *p = data;
    while (size > 0) {
        ssize_t n = write(fd, p, size);
        if (n < 0 && errno == EINTR)
            continue;
        if (n <= 0)
            return -1;
        p += n;
        size -= (size_t)n;
    }
    return 0;
}

int read_all(int fd, void *data, size_t size)
{
    char *p = data;
    while (size > 0) {
        ssize_t n = read(fd, p, size);
        if (n < 0 && errno == EINTR)
            continue;
        if (n <= 0)
            return -1;
        p += n;
        size -= (size_t)n;
    }
    return 0;
}

char *read_whole(const char *path, size_t max, size_t *size)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL)
        return NULL;
    size_t capacity = 4096, used = 0;
    char *buf = malloc(capacity + 1);
    while (buf != NULL) {
        used += fread(buf + used, 1, capacity - used, f);
        if (used < capacity || capacity >= max)
            break;
        char *grown = realloc(buf, 2 * capacity + 1);
        if (grown == NULL) {
            free(buf);
            buf = NULL;
            break;
        }
        buf = grown;
        capacity *= 2;
    }
    int saved = ferror(f) ? EIO : ENOMEM;
    if (buf != NULL && (ferror(f) || (used == capacity && capacity >= max && fgetc(f) != EOF))) {
        saved = ferror(f) ? EIO : EFBIG;
        free(buf);
        buf = NULL;
    }
    fclose(f);
    if (buf == NULL) {
        errno = saved;
        return NULL;
    }
    buf[used] = '\0';
    *size = used;
    return buf;
}

/* ---- the temporary files alive, removed on a fatal signal -------------------------------- */

/* Each slot: a temporary path of process owner, valid while used is 1. A slot is filled
 * (path, owner, then used) and emptied (used first) outside the handler, so the handler
 * only ever reads complete paths; workers forked by the process inherit the table and
 * remove only their own. */
static struct {
    volatile sig_atomic_t used;
    pid_t owner;
    char path[CLI_PATH_MAX + 64];
} temp_live[TEMP_LIVE_MAX];

static volatile sig_atomic_t temp_handlers_installed = 0;

static void temp_on_signal(int sig)
{
    int saved = errno;
    pid_t self = getpid();
    for (size_t k = 0; k < TEMP_LIVE_MAX; k++)
        if (temp_live[k].used && temp_live[k].owner == self)
            unlink(temp_live[k].path);
    errno = saved;
    raise(sig); /* the action is the default again (SA_RESETHAND): on return it ends the process */
}

/* The handler for SIGINT, SIGTERM and SIGHUP, where their action is still the default (a
 * command with handlers of its own, such as serve, keeps them). */
static void temp_install_handlers(void)
{
    static const int signals[] = {SIGINT, SIGTERM, SIGHUP};
    if (temp_handlers_installed)
        return;
    temp_handlers_installed = 1;
    for (size_t k = 0; k < sizeof signals / sizeof signals[0]; k++) {
        struct sigaction old, sa;
        if (sigaction(signals[k], NULL, &old) != 0 || old.sa_handler != SIG_DFL)
            continue;
        memset(&sa, 0, sizeof sa);
        sa.sa_handler = temp_on_signal;
        sigemptyset(&sa.sa_mask);
        sigaddset(&sa.sa_mask, SIGINT);
        sigaddset(&sa.sa_mask, SIGTERM);
        sigaddset(&sa.sa_mask, SIGHUP);
        sa.sa_flags = (int)SA_RESETHAND;
        sigaction(signals[k], &sa, NULL);
    }
}

int temp_register(const char *temp_path)
{
    size_t length = strlen(temp_path);
    if (length >= sizeof temp_live[0].path)
        return -1;
    temp_install_handlers();
    pid_t self = getpid();
    size_t free_slot = TEMP_LIVE_MAX;
    for (size_t k = 0; k < TEMP_LIVE_MAX; k++) {
        if (temp_live[k].used && temp_live[k].owner == self && strcmp(temp_live[k].path, temp_path) == 0)
            return 0;
        if (temp_live[k].used && temp_live[k].owner == self && access(temp_live[k].path, F_OK) != 0 &&
            errno == ENOENT)
            temp_live[k].used = 0; /* renamed or removed without temp_forget */
        if ((!temp_live[k].used || temp_live[k].owner != self) && free_slot == TEMP_LIVE_MAX)
            free_slot = k;
    }
    if (free_slot == TEMP_LIVE_MAX)
        return -1;
    temp_live[free_slot].used = 0;
    memcpy(temp_live[free_slot].path, temp_path, length + 1);
    temp_live[free_slot].owner = self;
    temp_live[free_slot].used = 1;
    return 0;
}

void temp_forget(const char *temp_path)
{
    pid_t self = getpid();
    for (size_t k = 0; k < TEMP_LIVE_MAX; k++)
        if (temp_live[k].used && temp_live[k].owner == self && strcmp(temp_live[k].path, temp_path) == 0)
            temp_live[k].used = 0;
}

void temp_remove(const char *temp_path)
{
    unlink(temp_path);
    temp_forget(temp_path);
}

size_t temp_live_count(void)
{
    size_t n = 0;
    pid_t self = getpid();
    for (size_t k = 0; k < TEMP_LIVE_MAX; k++)
        n += temp_live[k].used && temp_live[k].owner == self;
    return n;
}

int temp_create(const char *final_path, char *temp_path, size_t temp_size)
{
    const char *base = path_base(final_path);
    int dir_length = (int)(base - final_path);
    for (int attempt = 0; attempt < 100; attempt++) {
        int written = snprintf(temp_path, temp_size, "%.*s.%s.tmp-%ld-%d", dir_length, final_path,
                               base, (long)getpid(), attempt);
        if (written < 0 || (size_t)written >= temp_size) {
            errno = ENAMETOOLONG;
            return -1;
        }
        /* the signals held from the file's creation to its registration, so that none
         * comes between */
        sigset_t fatal, saved;
        temp_install_handlers();
        sigemptyset(&fatal);
        sigaddset(&fatal, SIGINT);
        sigaddset(&fatal, SIGTERM);
        sigaddset(&fatal, SIGHUP);
        sigprocmask(SIG_BLOCK, &fatal, &saved);
        int fd = open(temp_path, O_WRONLY | O_CREAT | O_EXCL, 0666);
        int open_errno = errno;
        if (fd >= 0)
            temp_register(temp_path); /* a full table: still created, only not removed on a signal */
        sigprocmask(SIG_SETMASK, &saved, NULL);
        errno = open_errno;
        if (fd >= 0 || errno != EEXIST)
            return fd;
    }
    errno = EEXIST;
    return -1;
}

int atomic_open(atomic_file *a, const char *final_path, char *err, size_t err_size)
{
    a->file = NULL;
    a->temp_path[0] = '\0';
    if (snprintf(a->final_path, sizeof a->final_path, "%s", final_path) >= (int)sizeof a->final_path) {
        set_error(err, err_size, "%.200s...: path too long", final_path);
        return -1;
    }
    struct stat info;
    if (stat(final_path, &info) == 0 && S_ISDIR(info.st_mode)) { /* the rename would fail at the end */
        set_error(err, err_size, "%s: cannot create: %s", final_path, strerror(EISDIR));
        return -1;
    }
    int fd = temp_create(final_path, a->temp_path, sizeof a->temp_path);
    if (fd >= 0 && (a->file = fdopen(fd, "w")) == NULL)
        close(fd);
    if (a->file == NULL) {
        set_error(err, err_size, "%s: cannot create: %s", final_path, strerror(errno));
        if (fd >= 0)
            temp_remove(a->temp_path);
        a->temp_path[0] = '\0';
        return -1;
    }
    return 0;
}

int temp_commit(const char *temp_path, const char *final_path, char *err, size_t err_size)
{
    if (rename(temp_path, final_path) != 0) {
        set_error(err, err_size, "%s: cannot rename into place: %s", final_path, strerror(errno));
        temp_remove(temp_path);
        return -1;
    }
    temp_forget(temp_path);
    return 0;
}

int atomic_commit(atomic_file *a, char *err, size_t err_size)
{
    int failed = a->file == NULL || ferror(a->file);
    int saved = errno;
    if (a->file != NULL && fclose(a->file) != 0) {
        failed = 1;
        saved = errno;
    }
    a->file = NULL;
    if (failed) {
        set_error(err, err_size, "%s: write error: %s", a->final_path, strerror(saved));
        atomic_discard(a);
        return -1;
    }
    int rc = temp_commit(a->temp_path, a->final_path, err, err_size);
    a->temp_path[0] = '\0';
    return rc;
}

void atomic_discard(atomic_file *a)
{
    if (a->file != NULL)
        fclose(a->file);
    a->file = NULL;
    if (a->temp_path[0] != '\0')
        temp_remove(a->temp_path);
    a->temp_path[0] = '\0';
}

int png_file_complete(const char *path)
{
    static const unsigned char signature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    static const unsigned char iend[12] = {0, 0, 0, 0, 'I', 'E', 'N', 'D', 0xae, 0x42, 0x60, 0x82};
    unsigned char head[8], tail[12];
    FILE *f = fopen(path, "rb");
    if (f == NULL)
        return 0;
    int complete = fread(head, 1, sizeof head, f) == sizeof head && memcmp(head, signature, sizeof head) == 0 &&
                   fseek(f, -(long)sizeof tail, SEEK_END) == 0 && fread(tail, 1, sizeof tail, f) == sizeof tail &&
                   memcmp(tail, iend, sizeof tail) == 0;
    fclose(f);
    return complete;
}

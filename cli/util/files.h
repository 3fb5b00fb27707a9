/* SPDX-License-Identifier: MIT */
/* Paths, folders and the atomic write: every output of the CLI is written
 * under a hidden temporary name beside its final path (".BASE.tmp-PID-K") and
 * renamed into place only when complete, so that a failure never leaves a
 * half-written file under the real name. */
#ifndef OMNISIM_CLI_UTIL_FILES_H
#define OMNISIM_CLI_UTIL_FILES_H

#include <stddef.h>
#include <stdio.h>

#define CLI_PATH_MAX 4096

/* mkdir -p: dir and every missing folder on the way. Returns 0, or -1 with
 * errno set (ENOTDIR when a part exists and is not a folder). */
int make_dirs(const char *dir);

/* dir + "/" + file into out (no doubled slash); -1 when it does not fit. */
int path_join(char *out, size_t out_size, const char *dir, const char *file);

/* The part of path after its last '/'. */
const char *path_base(const char *path);

/* The base name without its last extension ("scenarios/paper_fig5.ini" ->
 * "paper_fig5"); -1 when it does not fit. */
int path_stem(const char *path, char *out, size_t out_size);

/* The path of file relative to folder dir (both must exist), e.g. "run.csv"
 * or "../data/run.csv"; -1 when it cannot be worked out or does not fit. */
int path_relative(const char *dir, const char *file, char *out, size_t out_size);

/* Writes all of data to fd (a pipe, or a file opened with O_APPEND: one
 * write per call while the system takes it whole), retrying after a signal.
 * Returns 0, or -1 with errno set. */
int write_all(int fd, const void *data, size_t size);

/* Reads exactly size bytes from fd (a pipe), retrying after a signal. Returns 0, or -1 at
 * the end of the input or on an error. */
int read_all(int fd, void *data, size_t size);

/* The whole of the file at path, malloc'ed (a NUL after its size bytes), at most max bytes.
 * Returns it, or NULL with errno set (EFBIG when it is larger). */
char *read_whole(const char *path, size_t max, size_t *size);

/* Creates a new, empty temporary file beside final_path, with the permissions
 * a plain new file would get. Returns an open descriptor and its name in
 * temp_path, or -1 with errno set. For outputs that a child process writes. */
int temp_create(const char *final_path, char *temp_path, size_t temp_size);

/* The temporary files alive are listed (at most TEMP_LIVE_MAX at a time, per process), and
 * SIGINT, SIGTERM or SIGHUP (where their action is the default when the first is created)
 * removes them, then ends the process by the signal. temp_create registers its file;
 * temp_commit, atomic_commit and atomic_discard forget it. */
#define TEMP_LIVE_MAX 32

/* Adds temp_path to the list (the handlers installed on the first call). Returns 0, or -1
 * when the list is full or the path too long (the file is then not removed on a signal). */
int temp_register(const char *temp_path);

/* Takes temp_path off the list (after it was renamed into place or removed). */
void temp_forget(const char *temp_path);

/* Removes the file temp_path and takes it off the list. */
void temp_remove(const char *temp_path);

/* The number of temporary files of this process on the list. */
size_t temp_live_count(void);

/* An output file being written under its temporary name. */
typedef struct {
    FILE *file;
    char final_path[CLI_PATH_MAX];
    char temp_path[CLI_PATH_MAX + 64];
} atomic_file;

/* Opens the temporary file of final_path for writing. Returns 0, or -1 with
 * "PATH: cannot create: REASON" in err (a final_path that is a folder included:
 * the rename into place would fail). */
int atomic_open(atomic_file *a, const char *final_path, char *err, size_t err_size);

/* Flushes and closes, checking every write, then renames into place. On any
 * error removes the temporary file and returns -1 with the reason in err. */
int atomic_commit(atomic_file *a, char *err, size_t err_size);

/* Closes and removes the temporary file (safe after a failed commit). */
void atomic_discard(atomic_file *a);

/* Renames temp_path to final_path, or removes it. Returns 0, or -1 with
 * "FINAL: cannot rename into place: REASON" in err. */
int temp_commit(const char *temp_path, const char *final_path, char *err, size_t err_size);

/* Whether path holds a whole PNG as a program wrote it: the signature at its start and the
 * IEND chunk at its end (a picture cut short by a full disk has not). 1 or 0. */
int png_file_complete(const char *path);

#endif

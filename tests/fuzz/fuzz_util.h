/* SPDX-License-Identifier: MIT */
/* Shared by the fuzz harnesses: the fuzz input written to a scratch file, for
 * the readers that take a path. */
#ifndef OMNISIM_FUZZ_UTIL_H
#define OMNISIM_FUZZ_UTIL_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerInitialize(int *argc, char ***argv);

/* A scratch file of this process (omnisim-fuzz-NAME.PID in /dev/shm, else TMPDIR or
 * /tmp), removed at exit. */
static inline char *fuzz_path_(void)
{
    static char path[256];
    return path;
}

static inline void fuzz_remove_(void)
{
    if (fuzz_path_()[0] != '\0')
        unlink(fuzz_path_());
}

static inline const char *fuzz_scratch(const char *name)
{
    char *fuzz_path = fuzz_path_();
    if (fuzz_path[0] == '\0') {
        /* memory: a file on disk costs more than the parse (16 times, for a CSV) */
        const char *dir = getenv("TMPDIR");
        if (access("/dev/shm", W_OK) == 0)
            dir = "/dev/shm";
        else if (dir == NULL || dir[0] == '\0')
            dir = "/tmp";
        snprintf(fuzz_path, 256, "%s/omnisim-fuzz-%s.%ld", dir, name, (long)getpid());
        atexit(fuzz_remove_);
    }
    return fuzz_path;
}

/* Writes size bytes of data to path; 0, or -1 if it could not. */
static inline int fuzz_write_file(const char *path, const uint8_t *data, size_t size)
{
    FILE *f = fopen(path, "wb");
    if (f == NULL)
        return -1;
    int ok = fwrite(data, 1, size, f) == size;
    return fclose(f) == 0 && ok ? 0 : -1;
}

#endif

/* SPDX-License-Identifier: MIT */
/* The test runner: every module's suite. Extra arguments name suites to run alone.
 * Environment: OMNISIM_CLI (the built CLI), OMNISIM_ROOT (the source tree), and
 * Check's own: CK_EXCLUDE_TAGS (test cases left out, suites.h), CK_RUN_SUITE, CK_RUN_CASE. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "suites.h"

typedef struct {
    const char *name;
    Suite *(*make)(void);
} suite_entry;

#define OMNISIM_SUITE_ENTRY(name) {#name, suite_##name},
static const suite_entry all_suites[] = {OMNISIM_TEST_SUITES(OMNISIM_SUITE_ENTRY)};

static int wanted(const char *name, int argc, char **argv)
{
    if (argc <= 1)
        return 1;
    for (int i = 1; i < argc; i++)
        if (strcmp(argv[i], name) == 0)
            return 1;
    return 0;
}

int main(int argc, char **argv)
{
    SRunner *runner = NULL;
    for (size_t i = 0; i < sizeof all_suites / sizeof all_suites[0]; i++) {
        if (!wanted(all_suites[i].name, argc, argv))
            continue;
        if (runner == NULL)
            runner = srunner_create(all_suites[i].make());
        else
            srunner_add_suite(runner, all_suites[i].make());
    }
    if (runner == NULL) {
        fprintf(stderr, "run-tests: no suite matches\n");
        return 2;
    }
    /* Skipped tests note their reason in a file (they run in child processes). */
    char skip_log[] = "/tmp/omnisim-skips-XXXXXX";
    int fd = mkstemp(skip_log);
    if (fd >= 0) {
        close(fd);
        setenv("OMNISIM_SKIP_LOG", skip_log, 1);
    }
    const char *excluded = getenv("CK_EXCLUDE_TAGS");
    if (excluded != NULL && excluded[strspn(excluded, " ")] != '\0')
        printf("Test cases tagged %s are not run here (CK_EXCLUDE_TAGS; suites.h)\n", excluded);
    srunner_run_all(runner, CK_NORMAL);
    int failed = srunner_ntests_failed(runner), run = srunner_ntests_run(runner);
    srunner_free(runner);
    int skipped = 0;
    if (fd >= 0) {
        FILE *f = fopen(skip_log, "r");
        char line[1024];
        while (f != NULL && fgets(line, sizeof line, f) != NULL) {
            if (skipped++ == 0)
                printf("Skipped (counted as passed above, not run):\n");
            printf("  - %s", line);
        }
        if (f != NULL)
            fclose(f);
        unlink(skip_log);
    }
    printf("%d passed, %d failed, %d skipped\n", run - failed - skipped, failed, skipped);
    return failed == 0 ? EXIT_SUCCESS : EXIT_FAILURE;
}

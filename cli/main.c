/* omnisim: the command line. */
#include <stdio.h>
#include <string.h>

#include <omnisim/omnisim.h>

#include "commands.h"
#include "plot/plot.h"
#include "serve.h"
#include "sweep.h"

static const char usage[] =
    "usage:\n"
    "  omnisim run SCENARIO.ini [-o DIR] [--set SECTION.KEY=VALUE]... [--no-plots]\n"
    "  omnisim serve SCENARIO.ini (--tcp [HOST:]PORT | --can IFACE) [--clock realtime|fast|lockstep]\n"
    "                [--speed X] [--node N] [--duration S] [--log FILE]\n"
    "  omnisim check SCENARIO.ini [--set SECTION.KEY=VALUE]...\n"
    "  omnisim plot NAME.csv [-o DIR]\n"
    "  omnisim sweep SCENARIO.ini --vary KEY=V1,V2,...|KEY=START:STOP:COUNT ... [--sample random|lhs --runs N]\n"
    "                [-j JOBS] [--shard K/N] [-o DIR] [--keep-runs] [--objective METRIC] (docs/sweep.md)\n"
    "  omnisim merge DIR... [-o DIR]\n"
    "  omnisim --help | --version\n"
    "\n"
    "run writes DIR/NAME.csv (and NAME.png, NAME.gp, NAME-field.png); DIR defaults to out.\n"
    "Exit status: 0 success, 1 the simulation failed, 2 bad usage or input.\n";

int main(int argc, char **argv)
{
    if (argc < 2) {
        fputs(usage, stderr);
        return EXIT_BAD_INPUT;
    }
    const char *cmd = argv[1];
    if (strcmp(cmd, "--help") == 0 || strcmp(cmd, "-h") == 0 || strcmp(cmd, "help") == 0) {
        fputs(usage, stdout);
        return 0;
    }
    if (strcmp(cmd, "--version") == 0) {
        printf("omnisim %s (%s model)\n", OMNISIM_VERSION, OMNI_NUM_NAME);
        return 0;
    }
    if (strcmp(cmd, "run") == 0)
        return cmd_run(argc - 1, argv + 1);
    if (strcmp(cmd, "check") == 0)
        return cmd_check(argc - 1, argv + 1);
    if (strcmp(cmd, "plot") == 0)
        return cmd_plot(argc - 1, argv + 1);
    if (strcmp(cmd, "serve") == 0)
        return cmd_serve(argc - 1, argv + 1);
    if (strcmp(cmd, "sweep") == 0)
        return cmd_sweep(argc - 1, argv + 1);
    if (strcmp(cmd, "merge") == 0)
        return cmd_merge(argc - 1, argv + 1);
    fprintf(stderr, "omnisim: unknown command '%s'\n%s", cmd, usage);
    return EXIT_BAD_INPUT;
}

/* SPDX-License-Identifier: MIT */
/* omnisim: the command line. Each subcommand is a row of one table. */
#include <stdio.h>
#include <string.h>

#include <omnisim/omnisim.h>

#include "commands.h"
#include "fit/fit.h"
#include "plot/plot.h"
#include "serve/serve.h"
#include "sweep/sweep.h"
#include "util/status.h"
#include "view/view.h"

typedef struct {
    const char *name;
    int (*run)(int argc, char **argv); /* argv[0] is the subcommand's name */
    const char *synopsis;
} command;

static const command commands[] = {
    {"run", cmd_run, "omnisim run SCENARIO.ini [-o DIR] [--set SECTION.KEY=VALUE]... [--no-plots]"},
    {"serve", cmd_serve,
     "omnisim serve SCENARIO.ini (--tcp [HOST:]PORT | --can IFACE) [--clock realtime|fast|lockstep]\n"
     "                [--speed X] [--node N] [--duration S] [--log FILE] [--http [HOST:]PORT]"},
    {"check", cmd_check, "omnisim check SCENARIO.ini [--set SECTION.KEY=VALUE]..."},
    {"plot", cmd_plot, "omnisim plot NAME.csv [-o DIR]"},
    {"sweep", cmd_sweep,
     "omnisim sweep SCENARIO.ini --vary KEY=V1,V2,...|KEY=START:STOP:COUNT ... [--sample random|lhs --runs N]\n"
     "                [-j JOBS] [--shard K/N] [-o DIR] [--keep-runs] [--objective METRIC] (docs/sweep.md)"},
    {"merge", cmd_merge, "omnisim merge DIR... [-o DIR]"},
    {"view", cmd_view, "omnisim view NAME.csv [--http [HOST:]PORT] [--speed X] (docs/view.md)"},
    {"fit", cmd_fit,
     "omnisim fit SCENARIO.ini --data LOG.csv|LOG.log --free KEY[=LO:HI][,KEY...] [--set K=V]...\n"
     "                [--weight COLUMN=SIGMA]... [--ignore COLUMN]... [--starts N] [-j N] [-o DIR] [--no-plots]\n"
     "                (docs/fit.md)"},
};

#define COMMAND_COUNT (sizeof commands / sizeof commands[0])

static void print_usage(FILE *out)
{
    fputs("usage:\n", out);
    for (size_t k = 0; k < COMMAND_COUNT; k++)
        fprintf(out, "  %s\n", commands[k].synopsis);
    fputs("  omnisim --help | --version\n"
          "\n"
          "run writes DIR/NAME.csv (and NAME.png, NAME.gp, NAME-field.png); DIR defaults to out.\n"
          "omnisim COMMAND --help shows a command's options.\n"
          "Exit status: 0 success, 1 the simulation failed or an output could not be written,\n"
          "2 bad usage or input.\n",
          out);
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        print_usage(stderr);
        return EXIT_BAD_INPUT;
    }
    const char *name = argv[1];
    if (strcmp(name, "help") == 0 && argc >= 3) { /* omnisim help COMMAND */
        for (size_t k = 0; k < COMMAND_COUNT; k++)
            if (strcmp(argv[2], commands[k].name) == 0) {
                char help[] = "--help";
                char *args[] = {argv[2], help, NULL};
                return commands[k].run(2, args);
            }
        fprintf(stderr, "omnisim: unknown command '%s'\n", argv[2]);
        return EXIT_BAD_INPUT;
    }
    if (strcmp(name, "--help") == 0 || strcmp(name, "-h") == 0 || strcmp(name, "help") == 0) {
        print_usage(stdout);
        return EXIT_DONE;
    }
    if (strcmp(name, "--version") == 0) {
        printf("omnisim %s (%s model)\n", OMNISIM_VERSION, OMNI_NUM_NAME);
        return EXIT_DONE;
    }
    for (size_t k = 0; k < COMMAND_COUNT; k++)
        if (strcmp(name, commands[k].name) == 0)
            return commands[k].run(argc - 1, argv + 1);
    fprintf(stderr, "omnisim: unknown command '%s'\n", name);
    print_usage(stderr);
    return EXIT_BAD_INPUT;
}

/*
 * omnicaster: the host command line (README.md, SPEC section 6). The
 * subcommands and their usage texts are in commands.c.
 */
#include <stdio.h>
#include <string.h>

#include "cli.h"
#include "commands.h"
#include "oclog.h"
#include "protocol.h"
#include "version.h"

static void usage(FILE *out)
{
    fputs("usage: omnicaster COMMAND [OPTIONS]   (omnicaster COMMAND --help: its options)\n"
          "commands:\n",
          out);
    for (size_t i = 0; i < commands_n; i++) {
        fprintf(out, "  %-10s %s\n", commands[i].name, commands[i].summary);
    }
    fputs("  help       this text\n"
          "  --version  the build's commit, link protocol and log format\n",
          out);
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        cli_error("no command given (try 'omnicaster help')");
        return CLI_BAD_INPUT;
    }
    if (strcmp(argv[1], "help") == 0 || strcmp(argv[1], "--help") == 0) {
        usage(stdout);
        return CLI_OK;
    }
    if (strcmp(argv[1], "--version") == 0) {
        /* No release numbers: the commit it was built from is the version. */
        printf("omnicaster git=%s protocol=%u log_format=%u\n", OMNICASTER_GIT,
               (unsigned)PROTO_VERSION, (unsigned)OCLOG_VERSION);
        return CLI_OK;
    }
    const struct command *command = commands_find(argv[1]);
    if (command == NULL) {
        cli_error("unknown command '%.64s' (try 'omnicaster help')", argv[1]);
        return CLI_BAD_INPUT;
    }
    for (int i = 2; i < argc; i++) {
        if (strcmp(argv[i], "--help") == 0) {
            fputs(command->usage, stdout);
            return CLI_OK;
        }
    }
    return command->run(argc - 2, argv + 2);
}

/*
 * omnicaster: the host command line (README.md, SPEC section 6).
 */
#include <stdio.h>
#include <string.h>

#include "cli.h"

static const struct {
    const char *name;
    int (*run)(int argc, char **argv);
    const char *summary;
} commands[] = {
    {"dynamics", cmd_dynamics, "I_uu, h, T, joint rates and torques for CSV states on stdin"},
    {"impulse", cmd_impulse, "collision impulse over 360 normal directions"},
    {"collide", cmd_collide, "the MuJoCo robot into a wall against the impulse model"},
    {"bench", cmd_bench, "closed form against the oracle, ns per evaluation"},
    {"sim", cmd_sim, "the controller against the simulated robot"},
    {"hil", cmd_hil, "the firmware (QEMU or a board) against the simulated robot, logged"},
    {"record", cmd_record, "a board's telemetry stream into a log"},
    {"info", cmd_info, "a board's identity and the fault record of a crashed boot"},
    {"replay", cmd_replay, "a log through the host's control step, compared bit for bit"},
    {"paper", cmd_paper, "the paper's section 5 figures (PNG, CSV) and DIR/index.md"},
    {"size", cmd_size, "actuator sizing: torque, speed and power per driven joint"},
};

static void usage(FILE *out)
{
    fputs("usage: omnicaster COMMAND [OPTIONS]\ncommands:\n", out);
    for (size_t i = 0; i < sizeof(commands) / sizeof(commands[0]); i++) {
        fprintf(out, "  %-10s %s\n", commands[i].name, commands[i].summary);
    }
    fputs("  help       this text\n", out);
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
    for (size_t i = 0; i < sizeof(commands) / sizeof(commands[0]); i++) {
        if (strcmp(argv[1], commands[i].name) == 0) {
            return commands[i].run(argc - 2, argv + 2);
        }
    }
    cli_error("unknown command '%.64s' (try 'omnicaster help')", argv[1]);
    return CLI_BAD_INPUT;
}

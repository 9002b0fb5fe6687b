/*
 * omnicaster replay LOG [--check]
 * Every logged input through the host build of ctl_step(), every output
 * compared bit for bit (docs/log-format.md).
 */
#include <stdio.h>
#include <string.h>

#include "cli.h"
#include "replay.h"

int cmd_replay(int argc, char **argv)
{
    const char *path = NULL;
    bool check = false;
    for (int i = 0; i < argc; i++) {
        if (strcmp(argv[i], "--check") == 0) {
            check = true;
        } else if (argv[i][0] == '-' || path != NULL) {
            cli_error("replay: unexpected '%.64s' (omnicaster replay --help)", argv[i]);
            return CLI_BAD_INPUT;
        } else {
            path = argv[i];
        }
    }
    if (path == NULL) {
        cli_error("replay: no log given (omnicaster replay --help)");
        return CLI_BAD_INPUT;
    }
    struct replay_result r;
    const int status = replay_file(path, &r);
    if (status < 0) {
        cli_error("replay: %s", r.problem);
        return CLI_BAD_INPUT;
    }
    if (status > 0) {
        fprintf(stderr, "omnicaster: replay: warning: %s; the %ld steps before it were replayed\n",
                r.problem, r.steps);
    }
    printf("replay: steps=%ld mismatches=%ld", r.steps, r.mismatches);
    if (r.mismatches > 0) {
        printf(" first_mismatch_step=%ld field=%s %s", r.first_mismatch_step, r.first_field,
               r.first_detail);
    }
    if (r.frames > 0) {
        printf(" frames=%ld", r.frames);
    }
    if (r.boots > 0) {
        printf(" boots=%ld", r.boots);
    }
    printf("\n");
    if (status > 0) {
        return CLI_BAD_INPUT;
    }
    return check && r.mismatches > 0 ? CLI_DIFFERENCE : CLI_OK;
}

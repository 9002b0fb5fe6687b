/*
 * Shared pieces of the omnicaster host command line: exit codes, error
 * messages, option values and the robot from --params.
 */
#ifndef OMNICASTER_CLI_H
#define OMNICASTER_CLI_H

#include <stdbool.h>

#include "params_file.h"
#include "robot.h"

enum cli_exit {
    CLI_OK = 0,         /**< success */
    CLI_DIFFERENCE = 1, /**< a check found a difference */
    CLI_BAD_INPUT = 2,  /**< bad input or usage; one line on stderr says where */
};

/** Print "omnicaster: MESSAGE" as one line on stderr. */
void cli_error(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

/**
 * The robot of --params @p path (NULL: SPEC defaults) as a model with or
 * without wheel dynamics. @return false after printing the error.
 */
bool cli_load_model(const char *path, bool wheel_dynamics, struct params_set *params,
                    struct robot_model *model);

/** Parse "full" or "platform" (the --model option). @return false if neither. */
bool cli_parse_model(const char *text, bool *wheel_dynamics);

/** Parse exactly @p n comma-separated finite numbers. */
bool cli_parse_list(const char *text, float *values, int n);

/**
 * Parse --initial-phi's three steering angles, degrees, each in [-360, 360]
 * (a turn either way covers every start). @return false otherwise.
 */
bool cli_parse_initial_phi(const char *text, float deg[3]);

/** Parse one finite number. */
bool cli_parse_number(const char *text, float *value);

/**
 * The name of controller mode @p mode (enum ctl_mode): idle, hold, trajectory,
 * velocity, stopping, homing; "none" for a fault record's 255 (no tick ran),
 * "unknown" past the last.
 */
const char *cli_mode_name(unsigned mode);

/**
 * The name of the main loop's stage @p stage in a fault record (APP_STAGE_*,
 * hal/app.h): init, rx, frame, send, feed, asleep; none for 0 (before
 * app_init()), unknown past the last.
 */
const char *cli_stage_name(unsigned stage);

/** The name of a fault record's kind: exception (1), watchdog (2), else unknown. */
const char *cli_record_kind_name(unsigned kind);

/** Subcommands: argc/argv after the subcommand name. Return a cli_exit code. */
int cmd_dynamics(int argc, char **argv);
int cmd_impulse(int argc, char **argv);
int cmd_collide(int argc, char **argv);
int cmd_bench(int argc, char **argv);
int cmd_sim(int argc, char **argv);
int cmd_hil(int argc, char **argv);
int cmd_record(int argc, char **argv);
int cmd_info(int argc, char **argv);
int cmd_replay(int argc, char **argv);
int cmd_export(int argc, char **argv);
int cmd_paper(int argc, char **argv);
int cmd_size(int argc, char **argv);

#endif /* OMNICASTER_CLI_H */

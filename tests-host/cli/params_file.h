/*
 * The robot parameter file (SPEC section 3): text, one "key = value" a line,
 * '#' starts a comment, absent keys keep the defaults. Keys are listed in
 * docs/params.md.
 */
#ifndef OMNICASTER_PARAMS_FILE_H
#define OMNICASTER_PARAMS_FILE_H

#include <stddef.h>
#include <stdio.h>

#include "actuator.h"
#include "robot.h"

/** Everything a parameter file sets: the mechanics and the actuators. */
struct params_set {
    struct robot_params robot; /**< rotor fields derived from act (J N^2) */
    struct actuator_params act;
};

/** The SPEC section 3 robot and the documented actuator defaults. */
void params_file_defaults(struct params_set *set);

/**
 * Read @p in (named @p path in messages) over the values already in @p set.
 * @param err      receives a one-line message "PATH:LINE: reason" on failure
 * @return 0 on success (set updated, rotor inertias reflected), -1 on a
 *         malformed line, unknown or duplicate key, bad number or a
 *         non-physical robot (the message names the line that set the
 *         offending value; @p set is then unchanged).
 */
int params_file_read(FILE *in, const char *path, struct params_set *set, char *err,
                     size_t err_size);

/** Open and read @p path; see params_file_read(). */
int params_file_load(const char *path, struct params_set *set, char *err, size_t err_size);

/** Key of index @p i, NULL past the last one. */
const char *params_file_key(size_t i);

/** The field that key @p i sets in @p set (NULL past the last key). */
float *params_file_field(struct params_set *set, size_t i);

#endif /* OMNICASTER_PARAMS_FILE_H */

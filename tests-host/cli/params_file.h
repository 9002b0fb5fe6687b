/*
 * The robot parameter file (SPEC section 3): text, one "key = value" a line,
 * '#' starts a comment, absent keys keep the defaults. Keys are listed in
 * docs/params.md.
 */
#ifndef OMNICASTER_PARAMS_FILE_H
#define OMNICASTER_PARAMS_FILE_H

#include <stddef.h>
#include <stdio.h>

#include "robot.h"

/**
 * Read @p in (named @p path in messages) over the defaults in @p params.
 * @param err      receives a one-line message "PATH:LINE: reason" on failure
 * @return 0 on success, -1 on a malformed line, unknown or duplicate key,
 *         bad number or a non-physical robot (the message names the line that
 *         set the offending value).
 */
int params_file_read(FILE *in, const char *path, struct robot_params *params, char *err,
                     size_t err_size);

/** Open and read @p path; see params_file_read(). */
int params_file_load(const char *path, struct robot_params *params, char *err, size_t err_size);

/** Number of keys a parameter file knows, and the key of index @p i (NULL past the end). */
const char *params_file_key(size_t i);

#endif /* OMNICASTER_PARAMS_FILE_H */

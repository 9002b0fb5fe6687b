/*
 * Log replay: every logged input through the host build of ctl_step(),
 * every output compared bit for bit with the logged one.
 */
#ifndef OMNICASTER_REPLAY_H
#define OMNICASTER_REPLAY_H

#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>

struct replay_result {
    long steps;
    long mismatches;
    long first_mismatch_step; /**< -1: none */
    char first_field[48];     /**< the first field that differed there */
    char first_detail[160];   /**< its element (motor, joint, axis), both values, difference */
    long frames;              /**< OCLOG_RECORD_FRAME records (a recorded telemetry stream) */
    long boots;               /**< OCLOG_RECORD_BOOT records: board resets within the run */
    bool truncated;           /**< the file ended inside a record: the prefix was replayed */
    bool damaged;             /**< a record failed its checksum: replayed up to it */
    char problem[200];        /**< what was wrong with the file, naming the byte offset */
};

/**
 * Replay @p path. @return 0 when the file was read to its end (mismatches
 * are in @p r), 1 when it was truncated or damaged after a valid prefix
 * (replayed; r->problem says where), -1 when it could not be read at all.
 */
int replay_file(const char *path, struct replay_result *r);

/** The same from an open stream; @p path names it in messages. */
int replay_stream(FILE *f, const char *path, struct replay_result *r);

#endif /* OMNICASTER_REPLAY_H */

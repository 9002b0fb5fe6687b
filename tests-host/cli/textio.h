/*
 * Line and number reading for the host tools: every limit is explicit and
 * every failure is reported, never undefined behaviour.
 */
#ifndef OMNICASTER_TEXTIO_H
#define OMNICASTER_TEXTIO_H

#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>

#define TEXTIO_LINE_MAX 1024

enum textio_status {
    TEXTIO_LINE = 0, /**< a line was read (without its newline, CR stripped) */
    TEXTIO_EOF,      /**< nothing left */
    TEXTIO_TOO_LONG, /**< longer than TEXTIO_LINE_MAX - 1 bytes; the rest of it was skipped */
    TEXTIO_NUL,      /**< the line holds a NUL byte */
    TEXTIO_ERROR,    /**< the stream reported a read error */
};

/**
 * Read one line into @p buf (TEXTIO_LINE_MAX bytes), counting lines in
 * @p line_no (incremented for every line started).
 */
enum textio_status textio_read_line(FILE *in, char buf[TEXTIO_LINE_MAX], long *line_no);

/**
 * Parse @p text (surrounding blanks allowed, nothing else) as a finite number
 * that fits a float. @return false otherwise.
 */
bool textio_parse_float(const char *text, float *value);

/** Same as textio_parse_float() but keeps double precision. */
bool textio_parse_double(const char *text, double *value);

/**
 * Split @p line in place at commas into at most @p max fields.
 * @return the number of fields found (max + 1 when there are more than @p max).
 */
size_t textio_split(char *line, char sep, char **fields, size_t max);

/** Strip leading and trailing blanks in place; returns the start. */
char *textio_trim(char *text);

#endif /* OMNICASTER_TEXTIO_H */

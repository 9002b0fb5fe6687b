#include "textio.h"

#include <ctype.h>
#include <errno.h>
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

enum textio_status textio_read_line(FILE *in, char buf[TEXTIO_LINE_MAX], long *line_no)
{
    size_t len = 0;
    bool too_long = false;
    bool has_nul = false;
    int ch = getc(in);
    if (ch == EOF) {
        return ferror(in) ? TEXTIO_ERROR : TEXTIO_EOF;
    }
    (*line_no)++;
    while (ch != EOF && ch != '\n') {
        if (ch == '\0') {
            has_nul = true;
        }
        if (len < TEXTIO_LINE_MAX - 1) {
            buf[len++] = (char)ch;
        } else {
            too_long = true;
        }
        ch = getc(in);
    }
    if (ch == EOF && ferror(in)) {
        return TEXTIO_ERROR;
    }
    if (len > 0 && buf[len - 1] == '\r') {
        len--;
    }
    buf[len] = '\0';
    if (too_long) {
        return TEXTIO_TOO_LONG;
    }
    return has_nul ? TEXTIO_NUL : TEXTIO_LINE;
}

char *textio_trim(char *text)
{
    while (*text == ' ' || *text == '\t') {
        text++;
    }
    size_t len = strlen(text);
    while (len > 0 && (text[len - 1] == ' ' || text[len - 1] == '\t')) {
        text[--len] = '\0';
    }
    return text;
}

bool textio_parse_double(const char *text, double *value)
{
    while (*text == ' ' || *text == '\t') {
        text++;
    }
    /* strtod would accept hex floats, "nan" and "inf": allow plain decimals only. */
    for (const char *p = text; *p != '\0'; p++) {
        if (!(isdigit((unsigned char)*p) || *p == '.' || *p == '-' || *p == '+' || *p == 'e' ||
              *p == 'E' || *p == ' ' || *p == '\t')) {
            return false;
        }
    }
    if (*text == '\0') {
        return false;
    }
    char *end = NULL;
    errno = 0;
    const double v = strtod(text, &end);
    if (end == text || errno == ERANGE || !isfinite(v)) {
        return false;
    }
    while (*end == ' ' || *end == '\t') {
        end++;
    }
    if (*end != '\0') {
        return false;
    }
    *value = v;
    return true;
}

bool textio_parse_float(const char *text, float *value)
{
    double v;
    if (!textio_parse_double(text, &v) || fabs(v) > (double)FLT_MAX) {
        return false;
    }
    *value = (float)v;
    return true;
}

size_t textio_split(char *line, char sep, char **fields, size_t max)
{
    size_t n = 0;
    char *start = line;
    for (;;) {
        char *next = strchr(start, sep);
        if (n == max) {
            return max + 1;
        }
        fields[n++] = start;
        if (next == NULL) {
            return n;
        }
        *next = '\0';
        start = next + 1;
    }
}

#include "params_file.h"

#include <errno.h>
#include <stdbool.h>
#include <string.h>

#include "textio.h"

/* Keys in robot_params declaration order (robot_params_check()'s field index). */
static const char *const keys[] = {
    "l",
    "a",
    "b",
    "r",
    "d",
    "h",
    "p",
    "m_wheel",
    "m_link",
    "m_platform",
    "I_wheel_axle",
    "I_wheel_z",
    "I_link_z",
    "I_platform_z",
    "rotor_drive",
    "rotor_steer",
};

#define NKEYS (sizeof(keys) / sizeof(keys[0]))
_Static_assert(NKEYS == sizeof(struct robot_params) / sizeof(float), "one key per field");

const char *params_file_key(size_t i)
{
    return i < NKEYS ? keys[i] : NULL;
}

static const char *status_text(enum robot_params_status status)
{
    switch (status) {
    case ROBOT_PARAMS_NOT_FINITE:
        return "value is not finite";
    case ROBOT_PARAMS_NOT_POSITIVE:
        return "value must be greater than zero";
    case ROBOT_PARAMS_NEGATIVE:
        return "value must not be negative";
    case ROBOT_PARAMS_BAD_GEOMETRY:
        return "p must lie between 0 and d (link centre of mass on the offset link)";
    case ROBOT_PARAMS_OK:
        break;
    }
    return "invalid value";
}

int params_file_read(FILE *in, const char *path, struct robot_params *params, char *err,
                     size_t err_size)
{
    float values[NKEYS];
    long set_on_line[NKEYS] = {0};
    memcpy(values, params, sizeof(values));
    char buf[TEXTIO_LINE_MAX];
    long line_no = 0;
    for (;;) {
        const enum textio_status st = textio_read_line(in, buf, &line_no);
        if (st == TEXTIO_EOF) {
            break;
        }
        if (st == TEXTIO_ERROR) {
            snprintf(err, err_size, "%s:%ld: read error", path, line_no);
            return -1;
        }
        if (st == TEXTIO_TOO_LONG || st == TEXTIO_NUL) {
            snprintf(err, err_size, "%s:%ld: %s", path, line_no,
                     st == TEXTIO_NUL ? "NUL byte in line" : "line too long");
            return -1;
        }
        char *hash = strchr(buf, '#');
        if (hash != NULL) {
            *hash = '\0';
        }
        char *line = textio_trim(buf);
        if (*line == '\0') {
            continue;
        }
        char *eq = strchr(line, '=');
        if (eq == NULL) {
            snprintf(err, err_size, "%s:%ld: expected 'key = value'", path, line_no);
            return -1;
        }
        *eq = '\0';
        const char *key = textio_trim(line);
        const char *value_text = textio_trim(eq + 1);
        size_t k = 0;
        while (k < NKEYS && strcmp(keys[k], key) != 0) {
            k++;
        }
        if (k == NKEYS) {
            snprintf(err, err_size, "%s:%ld: unknown key '%.64s'", path, line_no, key);
            return -1;
        }
        if (set_on_line[k] != 0) {
            snprintf(err, err_size, "%s:%ld: key '%s' already set on line %ld", path, line_no, key,
                     set_on_line[k]);
            return -1;
        }
        if (!textio_parse_float(value_text, &values[k])) {
            snprintf(err, err_size, "%s:%ld: '%s' needs a finite number, got '%.64s'", path,
                     line_no, key, value_text);
            return -1;
        }
        set_on_line[k] = line_no;
    }
    struct robot_params candidate;
    memcpy(&candidate, values, sizeof(candidate));
    int bad = -1;
    const enum robot_params_status status = robot_params_check(&candidate, &bad);
    if (status != ROBOT_PARAMS_OK) {
        const size_t k = (bad >= 0 && (size_t)bad < NKEYS) ? (size_t)bad : 0;
        if (set_on_line[k] != 0) {
            snprintf(err, err_size, "%s:%ld: '%s': %s", path, set_on_line[k], keys[k],
                     status_text(status));
        } else {
            snprintf(err, err_size, "%s: '%s' (default): %s", path, keys[k], status_text(status));
        }
        return -1;
    }
    *params = candidate;
    return 0;
}

int params_file_load(const char *path, struct robot_params *params, char *err, size_t err_size)
{
    FILE *in = fopen(path, "r");
    if (in == NULL) {
        snprintf(err, err_size, "%s: cannot open: %s", path, strerror(errno));
        return -1;
    }
    const int rc = params_file_read(in, path, params, err, err_size);
    fclose(in);
    return rc;
}

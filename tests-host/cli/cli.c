#include "cli.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "ctl.h"
#include "params_file.h"
#include "textio.h"

void cli_error(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs("omnicaster: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
}

bool cli_load_model(const char *path, bool wheel_dynamics, struct params_set *params,
                    struct robot_model *model)
{
    params_file_defaults(params);
    if (path != NULL) {
        char err[512];
        if (params_file_load(path, params, err, sizeof(err)) != 0) {
            cli_error("%s", err);
            return false;
        }
    }
    if (robot_model_init(model, &params->robot, wheel_dynamics) != ROBOT_PARAMS_OK) {
        cli_error("%s: parameters rejected", path != NULL ? path : "defaults");
        return false;
    }
    return true;
}

bool cli_parse_model(const char *text, bool *wheel_dynamics)
{
    if (strcmp(text, "full") == 0) {
        *wheel_dynamics = true;
        return true;
    }
    if (strcmp(text, "platform") == 0) {
        *wheel_dynamics = false;
        return true;
    }
    return false;
}

bool cli_parse_number(const char *text, float *value)
{
    return textio_parse_float(text, value);
}

bool cli_parse_list(const char *text, float *values, int n)
{
    char buf[TEXTIO_LINE_MAX];
    if (strlen(text) >= sizeof(buf)) {
        return false;
    }
    strcpy(buf, text);
    char *fields[8];
    if (n > 8 || textio_split(buf, ',', fields, (size_t)n) != (size_t)n) {
        return false;
    }
    for (int i = 0; i < n; i++) {
        if (!textio_parse_float(fields[i], &values[i])) {
            return false;
        }
    }
    return true;
}

bool cli_parse_initial_phi(const char *text, float deg[3])
{
    if (!cli_parse_list(text, deg, 3)) {
        return false;
    }
    for (int k = 0; k < 3; k++) {
        if (!(deg[k] >= -360.0f && deg[k] <= 360.0f)) {
            return false;
        }
    }
    return true;
}

const char *cli_mode_name(unsigned mode)
{
    static const char *const names[] = {
        [CTL_MODE_IDLE] = "idle",
        [CTL_MODE_HOLD] = "hold",
        [CTL_MODE_TRAJECTORY] = "trajectory",
        [CTL_MODE_VELOCITY] = "velocity",
        [CTL_MODE_STOPPING] = "stopping",
        [CTL_MODE_HOMING] = "homing",
    };
    if (mode == 255u) {
        return "none"; /* a fault record's: no tick ran */
    }
    return mode < sizeof(names) / sizeof(names[0]) ? names[mode] : "unknown";
}

const char *cli_stage_name(unsigned stage)
{
    /* APP_STAGE_* (hal/app.h); 0 before app_init(). */
    static const char *const names[] = {"none", "init", "rx", "frame", "send", "feed", "asleep"};
    return stage < sizeof(names) / sizeof(names[0]) ? names[stage] : "unknown";
}

const char *cli_record_kind_name(unsigned kind)
{
    return kind == 1u ? "exception" : kind == 2u ? "watchdog" : "unknown";
}

#include "params_file.h"

#include <errno.h>
#include <stdbool.h>
#include <string.h>

#include "textio.h"

#define ROBOT(field) offsetof(struct params_set, robot.field)
#define ACT(field)   offsetof(struct params_set, act.field)

/*
 * Every key, the float it sets (docs/params.md) and, for the robot's keys,
 * the largest value a caster robot has: well above any wheeled platform a
 * person could lift onto a bench, far below what a slip of the unit (mm for
 * m) gives. The actuator keys have actuator_params_check()'s bounds (max 0).
 */
static const struct {
    const char *key;
    size_t offset;
    float max;
    const char *unit;
} keys[] = {
    {"l", ROBOT(l_m), 2.0f, "m"},
    {"a", ROBOT(a_m), 2.0f, "m"},
    {"b", ROBOT(b_m), 2.0f, "m"},
    {"r", ROBOT(r_m), 0.5f, "m"},
    {"d", ROBOT(d_m), 0.5f, "m"},
    {"h", ROBOT(h_m), 1.0f, "m"},
    {"p", ROBOT(p_m), 0.5f, "m"},
    {"m_wheel", ROBOT(m_wheel_kg), 50.0f, "kg"},
    {"m_link", ROBOT(m_link_kg), 50.0f, "kg"},
    {"m_platform", ROBOT(m_platform_kg), 1000.0f, "kg"},
    {"I_wheel_axle", ROBOT(i_wheel_axle_kgm2), 10.0f, "kg m^2"},
    {"I_wheel_z", ROBOT(i_wheel_z_kgm2), 10.0f, "kg m^2"},
    {"I_link_z", ROBOT(i_link_z_kgm2), 10.0f, "kg m^2"},
    {"I_platform_z", ROBOT(i_platform_z_kgm2), 1000.0f, "kg m^2"},
    {"bus_voltage", ACT(bus_voltage_v), 0.0f, NULL},
    {"motor_kt", ACT(motor_kt_nm_a), 0.0f, NULL},
    {"motor_resistance", ACT(motor_resistance_ohm), 0.0f, NULL},
    {"motor_inductance", ACT(motor_inductance_h), 0.0f, NULL},
    {"motor_rotor_inertia", ACT(motor_rotor_inertia_kgm2), 0.0f, NULL},
    {"drive_gear_ratio", ACT(drive_gear_ratio), 0.0f, NULL},
    {"steer_gear_ratio", ACT(steer_gear_ratio), 0.0f, NULL},
    {"drive_viscous", ACT(drive_viscous_nm_s), 0.0f, NULL},
    {"drive_coulomb", ACT(drive_coulomb_nm), 0.0f, NULL},
    {"steer_viscous", ACT(steer_viscous_nm_s), 0.0f, NULL},
    {"steer_coulomb", ACT(steer_coulomb_nm), 0.0f, NULL},
    {"counts_per_motor_rev", ACT(counts_per_motor_rev), 0.0f, NULL},
    {"steer_index1", ACT(steer_index_rad[0]), 0.0f, NULL},
    {"steer_index2", ACT(steer_index_rad[1]), 0.0f, NULL},
    {"steer_index3", ACT(steer_index_rad[2]), 0.0f, NULL},
    {"duty_max", ACT(duty_max), 0.0f, NULL},
    {"drive_torque_max", ACT(drive_torque_max_nm), 0.0f, NULL},
    {"steer_torque_max", ACT(steer_torque_max_nm), 0.0f, NULL},
};

#define NKEYS (sizeof(keys) / sizeof(keys[0]))
/* The two rotor fields of robot_params are derived, not keys. */
_Static_assert(NKEYS + 2 == sizeof(struct params_set) / sizeof(float), "one key per field");

const char *params_file_key(size_t i)
{
    return i < NKEYS ? keys[i].key : NULL;
}

float *params_file_field(struct params_set *set, size_t i)
{
    return i < NKEYS ? (float *)(void *)((unsigned char *)set + keys[i].offset) : NULL;
}

void params_file_defaults(struct params_set *set)
{
    robot_params_default(&set->robot);
    actuator_params_default(&set->act);
    actuator_reflect_rotors(&set->act, &set->robot);
}

/* The key whose field sits at @p offset, or NKEYS. */
static size_t key_at(size_t offset)
{
    size_t k = 0;
    while (k < NKEYS && keys[k].offset != offset) {
        k++;
    }
    return k;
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

/* The first key above its plausible bound, or NKEYS. */
static size_t implausible_key(struct params_set *set)
{
    for (size_t k = 0; k < NKEYS; k++) {
        if (keys[k].max > 0.0f && *params_file_field(set, k) > keys[k].max) {
            return k;
        }
    }
    return NKEYS;
}

/*
 * A file that changes the wheel (its mass or radius) must say its inertias
 * too: the defaults belong to the default wheel. True (with the message)
 * when one of them is missing.
 */
static bool missing_wheel_inertia(const struct params_set *set, const long set_on_line[NKEYS],
                                  char *err, size_t err_size, const char *path)
{
    const size_t r = key_at(ROBOT(r_m)), m = key_at(ROBOT(m_wheel_kg));
    const size_t axle = key_at(ROBOT(i_wheel_axle_kgm2)), z = key_at(ROBOT(i_wheel_z_kgm2));
    const size_t why = set_on_line[m] != 0 ? m : r;
    const bool have_axle = set_on_line[axle] != 0, have_z = set_on_line[z] != 0;
    if (set_on_line[why] == 0 || (have_axle && have_z)) {
        return false;
    }
    const double mr2 =
        (double)set->robot.m_wheel_kg * (double)set->robot.r_m * (double)set->robot.r_m;
    const char *missing = have_z      ? "'I_wheel_axle'"
                          : have_axle ? "'I_wheel_z'"
                                      : "'I_wheel_axle' and 'I_wheel_z'";
    snprintf(err, err_size,
             "%s:%ld: '%s' set without %s (a uniform disc of this mass and radius: "
             "I_wheel_axle = m r^2/2 = %.4g, I_wheel_z = m r^2/4 = %.4g)",
             path, set_on_line[why], keys[why].key, missing, mr2 / 2.0, mr2 / 4.0);
    return true;
}

static int reject(char *err, size_t err_size, const char *path, const long set_on_line[NKEYS],
                  size_t k, const char *reason)
{
    if (k < NKEYS && set_on_line[k] != 0) {
        snprintf(err, err_size, "%s:%ld: '%s': %s", path, set_on_line[k], keys[k].key, reason);
    } else if (k < NKEYS) {
        snprintf(err, err_size, "%s: '%s' (default): %s", path, keys[k].key, reason);
    } else {
        snprintf(err, err_size, "%s: %s", path, reason);
    }
    return -1;
}

int params_file_read(FILE *in, const char *path, struct params_set *set, char *err, size_t err_size)
{
    struct params_set candidate = *set;
    long set_on_line[NKEYS] = {0};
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
        while (k < NKEYS && strcmp(keys[k].key, key) != 0) {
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
        if (!textio_parse_float(value_text, params_file_field(&candidate, k))) {
            snprintf(err, err_size, "%s:%ld: '%s' needs a finite number, got '%.64s'", path,
                     line_no, key, value_text);
            return -1;
        }
        set_on_line[k] = line_no;
    }
    int bad = -1;
    if (!actuator_params_check(&candidate.act, &bad)) {
        return reject(err, err_size, path, set_on_line,
                      key_at(offsetof(struct params_set, act) + (size_t)bad * sizeof(float)),
                      "out of range (see docs/params.md)");
    }
    actuator_reflect_rotors(&candidate.act, &candidate.robot);
    const enum robot_params_status status = robot_params_check(&candidate.robot, &bad);
    if (status != ROBOT_PARAMS_OK) {
        return reject(err, err_size, path, set_on_line,
                      key_at(offsetof(struct params_set, robot) + (size_t)bad * sizeof(float)),
                      status_text(status));
    }
    const size_t implausible = implausible_key(&candidate);
    if (implausible < NKEYS) {
        char reason[160];
        snprintf(reason, sizeof(reason), "%g %s is not plausible (at most %g %s, docs/params.md)",
                 (double)*params_file_field(&candidate, implausible), keys[implausible].unit,
                 (double)keys[implausible].max, keys[implausible].unit);
        return reject(err, err_size, path, set_on_line, implausible, reason);
    }
    if (missing_wheel_inertia(&candidate, set_on_line, err, err_size, path)) {
        return -1;
    }
    *set = candidate;
    return 0;
}

int params_file_load(const char *path, struct params_set *set, char *err, size_t err_size)
{
    FILE *in = fopen(path, "r");
    if (in == NULL) {
        snprintf(err, err_size, "%s: cannot open: %s", path, strerror(errno));
        return -1;
    }
    const int rc = params_file_read(in, path, set, err, err_size);
    fclose(in);
    return rc;
}

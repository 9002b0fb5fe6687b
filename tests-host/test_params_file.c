/*
 * The parameter file reader: defaults, every key, and a one-line error naming
 * the line for each kind of bad input.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdbool.h>
#include <string.h>

#include <cmocka.h>

#include "params_file.h"

/* Reads @p text as a parameter file named "t.params"; returns the reader's code. */
static int read_text(const char *text, size_t len, struct params_set *params, char *err,
                     size_t err_size)
{
    FILE *in = fmemopen((void *)text, len, "r");
    assert_non_null(in);
    params_file_defaults(params);
    err[0] = '\0';
    const int rc = params_file_read(in, "t.params", params, err, err_size);
    fclose(in);
    return rc;
}

static int read_str(const char *text, struct params_set *params, char *err)
{
    return read_text(text, strlen(text), params, err, 256);
}

static void empty_file_keeps_the_spec_defaults(void **state)
{
    (void)state;
    struct params_set params, defaults;
    char err[256];
    params_file_defaults(&defaults);
    assert_int_equal(read_str("# nothing but a comment\n\n   \n", &params, err), 0);
    assert_memory_equal(&params, &defaults, sizeof(params));
    assert_float_equal(defaults.robot.m_platform_kg, 5.0f, 0.0f);
    assert_float_equal(defaults.robot.p_m, 0.0125f, 0.0f);
    /* Added keys leave the SPEC table's dynamics unchanged: no rotor, no friction. */
    assert_float_equal(defaults.robot.rotor_drive_kgm2, 0.0f, 0.0f);
    assert_float_equal(defaults.robot.rotor_steer_kgm2, 0.0f, 0.0f);
    assert_float_equal(defaults.act.drive_viscous_nm_s + defaults.act.drive_coulomb_nm, 0.0f, 0.0f);
    assert_float_equal(defaults.act.steer_viscous_nm_s + defaults.act.steer_coulomb_nm, 0.0f, 0.0f);
}

static void every_key_sets_its_field(void **state)
{
    (void)state;
    for (size_t k = 0; params_file_key(k) != NULL; k++) {
        char text[192];
        /* 0.02 is physical for every field (p = 0.02 <= d = 0.025, d = 0.02 >= p), 1000 for counts.
         */
        const bool counts = strcmp(params_file_key(k), "counts_per_motor_rev") == 0;
        const float value = counts ? 1000.0f : 0.02f;
        /* A new wheel comes with its inertias (a thin disc of 0.5 kg, 0.025 m). */
        const bool wheel =
            strcmp(params_file_key(k), "r") == 0 || strcmp(params_file_key(k), "m_wheel") == 0;
        snprintf(text, sizeof(text), "  %s = %g   # set one\n%s", params_file_key(k), (double)value,
                 wheel ? "I_wheel_axle = 1.5625e-4\nI_wheel_z = 7.8125e-5\n" : "");
        struct params_set params;
        char err[256];
        if (read_str(text, &params, err) != 0) {
            fail_msg("key %s: %s", params_file_key(k), err);
        }
        assert_float_equal(*params_file_field(&params, k), value, 0.0f);
    }
    assert_null(params_file_field(NULL, 1000));
}

static void rotor_inertia_is_reflected_through_the_gears(void **state)
{
    (void)state;
    struct params_set params;
    char err[256];
    assert_int_equal(read_str("motor_rotor_inertia = 4e-6\ndrive_gear_ratio = 10\n", &params, err),
                     0);
    assert_float_equal(params.robot.rotor_drive_kgm2, 4e-4f, 1e-10f);
    assert_float_equal(params.robot.rotor_steer_kgm2, 4e-6f * 50.0f * 50.0f, 1e-9f);
}

static void errors_name_the_line(void **state)
{
    (void)state;
    static const struct {
        const char *text;
        const char *want;
    } cases[] = {
        {"r = 0.03\nbogus = 1\n", "t.params:2: unknown key 'bogus'"},
        {"r 0.03\n", "t.params:1: expected 'key = value'"},
        {"\n\nm_wheel = -0.5\n", "t.params:3: 'm_wheel': value must not be negative"},
        {"d = 0\n", "t.params:1: 'd': value must be greater than zero"},
        {"r = 0.0\n", "t.params:1: 'r': value must be greater than zero"},
        {"r = nan\n", "t.params:1: 'r' needs a finite number"},
        {"r = 1e999\n", "t.params:1: 'r' needs a finite number"},
        {"r = 0.02 0.03\n", "t.params:1: 'r' needs a finite number"},
        {"r =\n", "t.params:1: 'r' needs a finite number"},
        {"r = 0x10\n", "t.params:1: 'r' needs a finite number"},
        {"r = 0.02\nr = 0.03\n", "t.params:2: key 'r' already set on line 1"},
        {"p = 0.03\n", "t.params:1: 'p': p must lie between 0 and d"},
        {"bus_voltage = 0\n", "t.params:1: 'bus_voltage': out of range"},
        {"counts_per_motor_rev = 1000.5\n", "t.params:1: 'counts_per_motor_rev': out of range"},
        {"counts_per_motor_rev = 9e9\n", "t.params:1: 'counts_per_motor_rev': out of range"},
        {"duty_max = 1\n", "t.params:1: 'duty_max': out of range"},
        {"drive_coulomb = -0.1\n", "t.params:1: 'drive_coulomb': out of range"},
        {"m_platform = 1e39\n", "t.params:1: 'm_platform' needs a finite number"},
        {"I_wheel_axle = 1e-4\nI_wheel_z = 5e-5\nr = 40\n",
         "t.params:3: 'r': 40 m is not plausible (at most 0.5 m, docs/params.md)"},
        {"m_platform = 5000\n",
         "t.params:1: 'm_platform': 5000 kg is not plausible (at most 1000 kg"},
        {"# heavier wheels\nm_wheel = 1\n",
         "t.params:2: 'm_wheel' set without 'I_wheel_axle' and 'I_wheel_z' (a uniform disc of "
         "this mass and radius: I_wheel_axle = m r^2/2 = 0.0003125, I_wheel_z = m r^2/4 = "
         "0.0001563)"},
        {"r = 0.03\nI_wheel_axle = 2e-4\n", "t.params:1: 'r' set without 'I_wheel_z'"},
        {"r = 0.03\nI_wheel_z = 1e-4\n", "t.params:1: 'r' set without 'I_wheel_axle'"},
    };
    for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
        struct params_set params, defaults;
        char err[256];
        params_file_defaults(&defaults);
        const int rc = read_str(cases[i].text, &params, err);
        if (rc != -1 || strncmp(err, cases[i].want, strlen(cases[i].want)) != 0) {
            fail_msg("case %zu: rc %d, message '%s', want '%s'", i, rc, err, cases[i].want);
        }
        assert_null(strchr(err, '\n'));
        /* Nothing of a rejected file is applied. */
        assert_memory_equal(&params, &defaults, sizeof(params));
    }
}

static void long_lines_and_nul_bytes_are_rejected(void **state)
{
    (void)state;
    static char text[5000];
    memset(text, 'x', sizeof(text) - 2);
    text[sizeof(text) - 2] = '\n';
    struct params_set params;
    char err[256];
    assert_int_equal(read_text(text, sizeof(text) - 1, &params, err, sizeof(err)), -1);
    assert_string_equal(err, "t.params:1: line too long");
    static const char with_nul[] = "r = 0.02\nd = 0.0\0002\n";
    assert_int_equal(read_text(with_nul, sizeof(with_nul) - 1, &params, err, sizeof(err)), -1);
    assert_string_equal(err, "t.params:2: NUL byte in line");
}

static void crlf_and_missing_final_newline_are_accepted(void **state)
{
    (void)state;
    struct params_set params;
    char err[256];
    assert_int_equal(read_str("h = 0.03\r\nd = 0.04", &params, err), 0);
    assert_float_equal(params.robot.h_m, 0.03f, 0.0f);
    assert_float_equal(params.robot.d_m, 0.04f, 0.0f);
}

static void missing_file_is_reported(void **state)
{
    (void)state;
    struct params_set params;
    char err[256];
    params_file_defaults(&params);
    assert_int_equal(params_file_load("/nonexistent/x.params", &params, err, sizeof(err)), -1);
    assert_non_null(strstr(err, "/nonexistent/x.params: cannot open"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(empty_file_keeps_the_spec_defaults),
        cmocka_unit_test(every_key_sets_its_field),
        cmocka_unit_test(rotor_inertia_is_reflected_through_the_gears),
        cmocka_unit_test(errors_name_the_line),
        cmocka_unit_test(long_lines_and_nul_bytes_are_rejected),
        cmocka_unit_test(crlf_and_missing_final_newline_are_accepted),
        cmocka_unit_test(missing_file_is_reported),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

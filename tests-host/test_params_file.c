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
#include <string.h>

#include <cmocka.h>

#include "params_file.h"

/* Reads @p text as a parameter file named "t.params"; returns the reader's code. */
static int read_text(const char *text, size_t len, struct robot_params *params, char *err,
                     size_t err_size)
{
    FILE *in = fmemopen((void *)text, len, "r");
    assert_non_null(in);
    robot_params_default(params);
    err[0] = '\0';
    const int rc = params_file_read(in, "t.params", params, err, err_size);
    fclose(in);
    return rc;
}

static int read_str(const char *text, struct robot_params *params, char *err)
{
    return read_text(text, strlen(text), params, err, 256);
}

static void empty_file_keeps_the_spec_defaults(void **state)
{
    (void)state;
    struct robot_params params, defaults;
    char err[256];
    robot_params_default(&defaults);
    assert_int_equal(read_str("# nothing but a comment\n\n   \n", &params, err), 0);
    assert_memory_equal(&params, &defaults, sizeof(params));
    assert_float_equal(defaults.m_platform_kg, 5.0f, 0.0f);
    assert_float_equal(defaults.p_m, 0.0125f, 0.0f);
    assert_float_equal(defaults.rotor_drive_kgm2, 0.0f, 0.0f);
}

static void every_key_sets_its_field(void **state)
{
    (void)state;
    for (size_t k = 0; params_file_key(k) != NULL; k++) {
        char text[128];
        /* 0.02 is physical for every field (p = 0.02 <= d = 0.025, d = 0.02 >= p). */
        snprintf(text, sizeof(text), "  %s = 0.02   # set one\n", params_file_key(k));
        struct robot_params params;
        char err[256];
        assert_int_equal(read_str(text, &params, err), 0);
        float values[sizeof(params) / sizeof(float)];
        memcpy(values, &params, sizeof(values));
        assert_float_equal(values[k], 0.02f, 0.0f);
    }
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
        {"m_platform = 1e39\n", "t.params:1: 'm_platform' needs a finite number"},
    };
    for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
        struct robot_params params, defaults;
        char err[256];
        robot_params_default(&defaults);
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
    struct robot_params params;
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
    struct robot_params params;
    char err[256];
    assert_int_equal(read_str("r = 0.03\r\nd = 0.04", &params, err), 0);
    assert_float_equal(params.r_m, 0.03f, 0.0f);
    assert_float_equal(params.d_m, 0.04f, 0.0f);
}

static void missing_file_is_reported(void **state)
{
    (void)state;
    struct robot_params params;
    char err[256];
    robot_params_default(&params);
    assert_int_equal(params_file_load("/nonexistent/x.params", &params, err, sizeof(err)), -1);
    assert_non_null(strstr(err, "/nonexistent/x.params: cannot open"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(empty_file_keeps_the_spec_defaults),
        cmocka_unit_test(every_key_sets_its_field),
        cmocka_unit_test(errors_name_the_line),
        cmocka_unit_test(long_lines_and_nul_bytes_are_rejected),
        cmocka_unit_test(crlf_and_missing_final_newline_are_accepted),
        cmocka_unit_test(missing_file_is_reported),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

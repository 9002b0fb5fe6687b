/*
 * The setpoint and gain checks (control/ctl_check.c) on the default robot.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "ctl_check.h"
#include "kinematics.h"

static struct ctl_config config;

static int setup(void **state)
{
    (void)state;
    struct robot_params robot;
    struct actuator_params act;
    robot_params_default(&robot);
    actuator_params_default(&act);
    actuator_reflect_rotors(&act, &robot);
    assert_true(ctl_config_default(&config, &robot, &act, true));
    return 0;
}

static void velocities_are_checked_as_vectors_against_each_motor(void **state)
{
    (void)state;
    unsigned motor = 99;
    float rate = 0.0f, limit = 0.0f;
    /* Before: each axis alone was within its limit, and (1, 1, 2) was taken
     * and saturated. Drive 1's anchor moves at |(1.1, 0.83)| = 1.38 m/s. */
    const float fast[3] = {1.0f, 1.0f, 2.0f};
    assert_int_equal(ctl_velocity_check(&config, fast, &motor, &rate, &limit),
                     CTL_CHECK_OVER_SPEED);
    assert_int_equal(motor, ACTUATOR_DRIVE1);
    assert_float_equal(rate, 1.376f / 0.025f, 0.5f); /* |v_A| / r, w d small beside it */
    /* 0.85 of the no-load speed at duty 0.95: 24 V / (0.0235 V s * 19) */
    assert_float_equal(limit, 0.85f * 0.95f * 24.0f / (0.0235f * 19.0f), 1e-3f);
    const float ok[][3] = {{0.5f, 0.0f, 0.0f}, {0.0f, 0.3f, 0.0f},      {0.3f, 0.2f, 0.5f},
                           {0.1f, 0.0f, 2.0f}, {-1.0f, -0.002f, -0.5f}, {0.0f, 0.0f, 0.0f}};
    for (size_t i = 0; i < sizeof(ok) / sizeof(ok[0]); i++) {
        assert_int_equal(ctl_velocity_check(&config, ok[i], NULL, NULL, NULL), CTL_CHECK_OK);
    }
    const float over[][3] = {{1.0f, 1.0f, 2.0f}, {-1.0f, 0.5f, -2.0f}, {1.0f, 0.7f, 0.0f}};
    for (size_t i = 0; i < sizeof(over) / sizeof(over[0]); i++) {
        assert_int_equal(ctl_velocity_check(&config, over[i], NULL, NULL, NULL),
                         CTL_CHECK_OVER_SPEED);
    }
    /* Pure rotation at 2 rad/s: caster 3's anchor (0, 0.1) moves 0.2 m/s, well within. */
    const float spin[3] = {0.0f, 0.0f, 2.0f};
    assert_int_equal(ctl_velocity_check(&config, spin, NULL, NULL, NULL), CTL_CHECK_OK);
    /* Per axis and finiteness as before. */
    const float nan3[3] = {NAN, 0.0f, 0.0f};
    const float axis[3] = {1.5f, 0.0f, 0.0f};
    assert_int_equal(ctl_velocity_check(&config, nan3, NULL, NULL, NULL), CTL_CHECK_BAD_VALUE);
    assert_int_equal(ctl_velocity_check(&config, axis, NULL, NULL, NULL), CTL_CHECK_BAD_VALUE);
}

static void the_steady_steering_angle_is_trailing_with_no_steering_rate(void **state)
{
    (void)state;
    /* Along (1, 1) / sqrt 2 all three anchors move at |v|: the drive rate is |v| / r. */
    unsigned motor = 99;
    float rate = 0.0f, limit = 0.0f;
    const float v[3] = {0.8f, 0.8f, 0.0f};
    assert_int_equal(ctl_velocity_check(&config, v, &motor, &rate, &limit), CTL_CHECK_OVER_SPEED);
    assert_int_equal(motor, ACTUATOR_DRIVE1);
    assert_float_equal(rate, 1.1313709f / 0.025f, 1e-3f);
    const float slower[3] = {0.7f, 0.7f, 0.0f}; /* 39.6 rad/s, below 43.4 */
    assert_int_equal(ctl_velocity_check(&config, slower, NULL, NULL, NULL), CTL_CHECK_OK);
    /* Turning: the steering motors stay well inside (no steering rate in a
     * steady turn), the drives carry it. */
    const float turn[3] = {0.5f, 0.0f, 1.0f};
    assert_int_equal(ctl_velocity_check(&config, turn, NULL, NULL, NULL), CTL_CHECK_OK);
}

static void gains_must_make_a_well_damped_loop_slower_than_the_rate(void **state)
{
    (void)state;
    const float kp_def[3] = {100.0f, 100.0f, 100.0f};
    const float kv_def[3] = {20.0f, 20.0f, 20.0f};
    unsigned axis = 99;
    assert_int_equal(ctl_gains_check(kp_def, kv_def, 1000.0f, &axis), CTL_CHECK_OK);
    /* Before: kp = 400, kv = 0 was taken and oscillated at 53 mm; kp = kv = 0
     * went 367 mm off. */
    const float kp400[3] = {400.0f, 100.0f, 100.0f};
    const float kv0[3] = {0.0f, 20.0f, 20.0f};
    assert_int_equal(ctl_gains_check(kp400, kv0, 1000.0f, &axis), CTL_CHECK_GAIN_RANGE);
    assert_int_equal(axis, 0);
    const float kp0[3] = {100.0f, 0.0f, 100.0f};
    const float kvz[3] = {20.0f, 0.0f, 20.0f};
    assert_int_equal(ctl_gains_check(kp0, kvz, 1000.0f, &axis), CTL_CHECK_GAIN_RANGE);
    assert_int_equal(axis, 1);
    /* zeta = kv / (2 sqrt(kp)): 0.5 is the least taken. */
    const float kv_half[3] = {20.0f, 20.0f, 10.0f};
    const float kv_less[3] = {20.0f, 20.0f, 9.99f};
    assert_int_equal(ctl_gains_check(kp_def, kv_half, 1000.0f, &axis), CTL_CHECK_OK);
    assert_int_equal(ctl_gains_check(kp_def, kv_less, 1000.0f, &axis), CTL_CHECK_UNDERDAMPED);
    assert_int_equal(axis, 2);
    const float kv10[3] = {10.0f, 10.0f, 10.0f};
    assert_int_equal(ctl_gains_check(kp400, kv10, 1000.0f, &axis), CTL_CHECK_UNDERDAMPED);
    /* sqrt(kp) at most 2 pi f / 10: 628 rad/s at 1 kHz, 314 at 500 Hz. */
    const float kp_fast[3] = {160000.0f, 160000.0f, 160000.0f}; /* 400 rad/s */
    const float kv_fast[3] = {800.0f, 800.0f, 800.0f};          /* damping ratio 1 */
    assert_int_equal(ctl_gains_check(kp_fast, kv_fast, 1000.0f, &axis), CTL_CHECK_OK);
    assert_int_equal(ctl_gains_check(kp_fast, kv_fast, 500.0f, &axis), CTL_CHECK_TOO_FAST);
    const float kp_nan[3] = {NAN, 100.0f, 100.0f};
    assert_int_equal(ctl_gains_check(kp_nan, kv_def, 1000.0f, &axis), CTL_CHECK_GAIN_RANGE);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(velocities_are_checked_as_vectors_against_each_motor, setup),
        cmocka_unit_test_setup(the_steady_steering_angle_is_trailing_with_no_steering_rate, setup),
        cmocka_unit_test_setup(gains_must_make_a_well_damped_loop_slower_than_the_rate, setup),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

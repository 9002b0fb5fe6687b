/*
 * Checks of what a host asks before the control step gets it: a velocity
 * setpoint against the motors' speed limits, and feedback gains against
 * the loop they make. Pure functions of the configuration; the firmware's
 * main loop (hal/app.c) calls them before it posts a command, never the
 * control tick (they are not in its budget), and `omnicaster sim` before it
 * runs.
 */
#ifndef OMNICASTER_CTL_CHECK_H
#define OMNICASTER_CTL_CHECK_H

#include <stdbool.h>
#include <stdint.h>

#include "ctl.h"

/** What a check found. */
enum ctl_check {
    CTL_CHECK_OK = 0,
    CTL_CHECK_BAD_VALUE = 1,   /**< not finite, or beyond the per-axis velocity limits */
    CTL_CHECK_OVER_SPEED = 2,  /**< a powered motor above its speed limit */
    CTL_CHECK_GAIN_RANGE = 3,  /**< a gain <= 0 or not finite */
    CTL_CHECK_UNDERDAMPED = 4, /**< kv / (2 sqrt(kp)) below CTL_CHECK_DAMPING_MIN */
    CTL_CHECK_TOO_FAST = 5,    /**< sqrt(kp) above 2 pi f / 10 (628 rad/s at 1 kHz) */
};

/**
 * Share of each motor's no-load speed at duty_max a steady setpoint may use:
 * the rest of the duty is the law's, for torque. 0.85 leaves 15 % of 0.95 of
 * the 24 V bus, 3.4 V, 1.8 A through 1.9 ohm: 0.8 N m at a drive wheel with
 * the default motors (docs/hardware.md).
 */
#define CTL_CHECK_SPEED_MARGIN 0.85f
/** The least damping ratio kv / (2 sqrt(kp)) of a gain set. */
#define CTL_CHECK_DAMPING_MIN 0.5f

/**
 * The body velocity @p v (m/s, m/s, rad/s) as a steady setpoint, checked as a
 * vector: each caster's joint rates through the inverse kinematics at its
 * steady-state steering angle (trailing, no lateral slip), against each
 * powered motor's speed limit (CTL_CHECK_SPEED_MARGIN of the actuator model's
 * no-load speed at duty_max). Also the per-axis limits and finiteness.
 * @param motor     the first motor over its limit (motor order), when OVER_SPEED
 * @param rate_rad_s its joint rate, and @p limit_rad_s its limit (either may be NULL)
 */
enum ctl_check ctl_velocity_check(const struct ctl_config *config, const float v[3],
                                  unsigned *motor, float *rate_rad_s, float *limit_rad_s);

/**
 * Gains @p kp_1_s2 and @p kv_1_s (x, y, heading) checked for the loop they
 * make at @p rate_hz: each axis a mass with e'' + kv e' + kp e = 0, so
 * kp > 0 and kv > 0 (finite), a damping ratio kv / (2 sqrt(kp)) of at least
 * CTL_CHECK_DAMPING_MIN, and a natural frequency sqrt(kp) of at most
 * 2 pi rate_hz / 10, a tenth of the control rate in rad/s (628 rad/s at 1 kHz).
 * @param axis  the first axis that fails (may be NULL)
 */
enum ctl_check ctl_gains_check(const float kp_1_s2[3], const float kv_1_s[3], float rate_hz,
                               unsigned *axis);

#endif /* OMNICASTER_CTL_CHECK_H */

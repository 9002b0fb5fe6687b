/*
 * Setpoint and gain checks (ctl_check.h).
 */
#include "ctl_check.h"

#include <stddef.h>

#include "fmath.h"
#include "kinematics.h"

static bool finite(float x)
{
    return x == x && x - x == 0.0f; /* not NaN, not infinite */
}

/*
 * The steady state of a trailing caster (kinematics.h: its rows). At the
 * anchor A_i the platform moves at v_A = (vx - w ay, vy + w ax); with the
 * wheel's rolling direction e = (cos phi, -sin phi) and the link's normal
 * n = (-sin phi, -cos phi), the joint rates are
 *     theta_dot = e . v_A / r,   eta_dot = n . v_A / d,   phi_dot = w - eta_dot.
 * A steady setpoint holds phi still in the body frame (phi_dot = 0), so
 * n . v_A = d w; and no lateral slip leaves the rest of v_A to the rolling
 * direction: e . v_A = -sqrt(|v_A|^2 - (d w)^2), negative when trailing (at
 * phi = 90 degrees, e = (0, -1): trailing for motion along +y, as the
 * simulator starts). Those two dot products give cos phi and sin phi, and the
 * inverse Jacobian at that phi gives the rates (theta_dot as above, phi_dot
 * zero up to rounding). When |v_A| < d |w| no trailing steady state exists:
 * the caster swivels round and passes every phi, so the rates are bounded by
 * their largest over phi: |theta_dot| <= |v_A| / r, |phi_dot| <= |w| + |v_A| / d.
 */
static void steady_rates(const struct robot_model *model, const float v[3], unsigned chain,
                         float *theta_dot, float *phi_dot)
{
    const float ax = model->anchor_x_m[chain];
    const float ay = model->anchor_y_m[chain];
    const float vx = v[0] - v[2] * ay;
    const float vy = v[1] + v[2] * ax;
    const float v2 = vx * vx + vy * vy;
    const float dw = model->d_m * v[2];
    if (v2 <= dw * dw) {
        const float speed = fmath_sqrtf(v2);
        *theta_dot = speed * model->inv_r_1_m;
        *phi_dot = fmath_absf(v[2]) + speed * model->inv_d_1_m;
        return;
    }
    const float ev = -fmath_sqrtf(v2 - dw * dw); /* e . v_A */
    const float nv = dw;                         /* n . v_A */
    /* e . v = c vx - s vy and n . v = -s vx - c vy, solved for (c, s). */
    struct kin_trig trig = {{0.0f, 0.0f, 0.0f}, {1.0f, 1.0f, 1.0f}};
    trig.cos_phi[chain] = (ev * vx - nv * vy) / v2;
    trig.sin_phi[chain] = (-ev * vy - nv * vx) / v2;
    float g_inv[3][3];
    kin_inverse_jacobian(model, &trig, chain, g_inv);
    *theta_dot = fmath_absf(g_inv[KIN_THETA][0] * v[0] + g_inv[KIN_THETA][1] * v[1] +
                            g_inv[KIN_THETA][2] * v[2]);
    *phi_dot =
        fmath_absf(g_inv[KIN_PHI][0] * v[0] + g_inv[KIN_PHI][1] * v[1] + g_inv[KIN_PHI][2] * v[2]);
}

enum ctl_check ctl_velocity_check(const struct ctl_config *config, const float v[3],
                                  unsigned *motor, float *rate_rad_s, float *limit_rad_s)
{
    for (int a = 0; a < 3; a++) {
        if (!finite(v[a]) || !(fmath_absf(v[a]) <= config->velocity_limits.vel_max[a])) {
            return CTL_CHECK_BAD_VALUE;
        }
    }
    const struct actuator_model *m = &config->motor;
    /* The powered motors, in motor order: drive 1, steer 1, drive 2, steer 2. */
    for (unsigned k = 0; k < ACTUATOR_NPOWERED; k++) {
        float theta_dot, phi_dot;
        steady_rates(&config->model, v, k / 2u, &theta_dot, &phi_dot);
        const float rate = (k % 2u) == 0u ? theta_dot : phi_dot;
        /* No-load speed at duty_max: duty_max / (Kt N / V_bus). */
        const float limit = CTL_CHECK_SPEED_MARGIN * m->duty_max / m->emf_duty_s_rad[k];
        if (!(rate <= limit)) {
            if (motor != NULL) {
                *motor = k;
            }
            if (rate_rad_s != NULL) {
                *rate_rad_s = rate;
            }
            if (limit_rad_s != NULL) {
                *limit_rad_s = limit;
            }
            return CTL_CHECK_OVER_SPEED;
        }
    }
    return CTL_CHECK_OK;
}

enum ctl_check ctl_gains_check(const float kp_1_s2[3], const float kv_1_s[3], float rate_hz,
                               unsigned *axis)
{
    /* sqrt(kp) <= w_max and kv / (2 sqrt(kp)) >= zeta: compared squared, no root.
     * w_max is a tenth of the control rate in rad/s, 2 pi f / 10: 628 rad/s at
     * 1 kHz, where the loop turns 0.63 rad a step (docs/protocol.md). */
    const float w_max = 2.0f * 3.14159265f * rate_hz / 10.0f;
    for (unsigned a = 0; a < 3u; a++) {
        const float kp = kp_1_s2[a];
        const float kv = kv_1_s[a];
        enum ctl_check r = CTL_CHECK_OK;
        if (!finite(kp) || !finite(kv) || !(kp > 0.0f) || !(kv > 0.0f)) {
            r = CTL_CHECK_GAIN_RANGE;
        } else if (kv * kv < 4.0f * CTL_CHECK_DAMPING_MIN * CTL_CHECK_DAMPING_MIN * kp) {
            r = CTL_CHECK_UNDERDAMPED;
        } else if (kp > w_max * w_max) {
            r = CTL_CHECK_TOO_FAST;
        }
        if (r != CTL_CHECK_OK) {
            if (axis != NULL) {
                *axis = a;
            }
            return r;
        }
    }
    return CTL_CHECK_OK;
}

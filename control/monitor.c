/*
 * Fault detection (monitor.h, docs/safety.md).
 */
#include "monitor.h"

#include <stddef.h>

/* pi and 2 pi as the nearest floats. */
#define MONITOR_PI_RAD     3.14159265f
#define MONITOR_TWO_PI_RAD 6.28318531f

#include "fmath.h"

void monitor_config_default(struct monitor_config *config, const struct actuator_params *act,
                            const struct estimator_config *est)
{
    /* The fastest a joint can turn: the motor's no-load speed at the bus
     * voltage, through its gear, with 50 % margin (a passive joint pushed). */
    const float no_load_motor_rad_s = act->bus_voltage_v / act->motor_kt_nm_a;
    for (unsigned k = 0; k < ACTUATOR_NJOINT; k++) {
        const float counts_per_rad = 1.0f / est->rad_per_count[k];
        const float joint_rad_s = 1.5f * no_load_motor_rad_s / actuator_gear_ratio(act, k);
        config->max_delta_counts[k] = joint_rad_s * counts_per_rad;
        /* 20000 rad/s^2: above what a wheel spinning free (slipping or lifted) reaches
         * at full torque, 2 N m on 1.6e-4 kg m^2 = 12800 rad/s^2 for the default robot. */
        config->max_accel_counts_s2[k] = 20000.0f * counts_per_rad;
    }
    config->delta_margin_counts = 8.0f;
    config->stuck_rate_rad_s = 0.5f;
    config->stuck_time_s = 0.02f;
    config->stall_torque_nm[0] = 0.5f * act->drive_torque_max_nm;
    config->stall_torque_nm[1] = 0.5f * act->steer_torque_max_nm;
    config->stall_torque_nm[2] = config->stall_torque_nm[0];
    config->stall_torque_nm[3] = config->stall_torque_nm[1];
    config->stall_rate_rad_s = 0.1f;
    config->stall_time_s = 0.1f;
    config->residual_max_m_s = 0.05f;
    config->residual_time_s = 0.05f;
    config->index_tolerance_counts = 0.035f / est->rad_per_count[1]; /* 2 degrees */
    config->index_band_rad = 0.07f;
    for (unsigned i = 0; i < 3; i++) {
        config->steer_counts_per_rev[i] = (float)est->counts_per_rev[2u * i + 1u];
        config->index_rad[i] = est->steer_index_rad[i];
    }
    config->index_missing_max = 2u;
    config->saturation_scale = 0.5f;
    config->saturation_time_s = 2.0f;
    config->link_timeout_s = 0.1f;
}

void monitor_init(struct monitor *m, const uint16_t counts[ACTUATOR_NJOINT])
{
    for (unsigned k = 0; k < ACTUATOR_NJOINT; k++) {
        m->last_counts[k] = counts[k];
        m->last_delta[k] = 0;
        m->stuck_s[k] = 0.0f;
    }
    for (unsigned k = 0; k < ACTUATOR_NPOWERED; k++) {
        m->stall_s[k] = 0.0f;
    }
    for (unsigned i = 0; i < 3; i++) {
        m->index_side[i] = 0;
        m->index_seen[i] = false;
        m->index_missing[i] = 0u;
    }
    m->limits_dt_s = 0.0f;
    m->residual_s = 0.0f;
    m->saturation_s = 0.0f;
    m->link_s = 0.0f;
    m->link_armed = false;
}

/* A timer that runs while @p condition holds; true once it passes @p limit_s. */
static bool persists(float *timer_s, bool condition, float dt_s, float limit_s)
{
    *timer_s = condition ? *timer_s + dt_s : 0.0f;
    return *timer_s >= limit_s;
}

uint32_t monitor_inputs(struct monitor *m, const struct monitor_config *c,
                        const uint16_t counts[ACTUATOR_NJOINT], uint8_t flags, float dt_s)
{
    uint32_t faults = 0u;
    if (dt_s != m->limits_dt_s) {
        /* The count limits of this period, in whole counts (a step's work is integer). */
        m->limits_dt_s = dt_s;
        for (unsigned k = 0; k < ACTUATOR_NJOINT; k++) {
            m->jump_max[k] = (int32_t)(c->max_delta_counts[k] * dt_s + c->delta_margin_counts);
            m->reversal_max[k] =
                (int32_t)(c->max_accel_counts_s2[k] * dt_s * dt_s + c->delta_margin_counts);
        }
    }
    for (unsigned k = 0; k < ACTUATOR_NJOINT; k++) {
        /* Wrap-safe: the 16-bit difference is the motion (far below 32768 a step). */
        const int32_t delta = (int32_t)(int16_t)(uint16_t)(counts[k] - m->last_counts[k]);
        const int32_t last = m->last_delta[k];
        const int32_t jump = delta < 0 ? -delta : delta;
        const int32_t change = delta - last < 0 ? last - delta : delta - last;
        /* A reversal faster than any motor can brake is a sign flip, not motion. A
         * sudden stop is not tested here: a frozen counter is the stuck check's,
         * a jammed joint the stall check's. */
        const bool reversal = delta != 0 && last != 0 && (delta ^ last) < 0;
        if (jump > m->jump_max[k] || (reversal && change > m->reversal_max[k])) {
            faults |= MONITOR_FAULT_GLITCH;
        }
        m->stuck_s[k] = delta == 0 ? m->stuck_s[k] : 0.0f;
        m->last_delta[k] = delta;
        m->last_counts[k] = counts[k];
    }
    if ((flags & MONITOR_INPUT_ESTOP) != 0u) {
        faults |= MONITOR_FAULT_ESTOP;
    }
    if ((flags & MONITOR_INPUT_HEARTBEAT) != 0u) {
        m->link_armed = true;
        m->link_s = 0.0f;
    } else if (m->link_armed) {
        m->link_s += dt_s;
        if (m->link_s > c->link_timeout_s) {
            faults |= MONITOR_FAULT_LINK;
        }
    }
    return faults;
}

uint32_t monitor_estimate(struct monitor *m, const struct monitor_config *c,
                          const struct estimator *est, const int32_t offset_before[3],
                          const bool homed_before[3], uint8_t index_flags, float dt_s)
{
    uint32_t faults = 0u;
    for (unsigned i = 0; i < 3; i++) {
        const unsigned k = 2u * i + 1u; /* the steering joint of chain i */
        const bool index = (index_flags & (1u << k)) != 0u;
        if (!homed_before[i]) {
            m->index_side[i] = 0;
            continue;
        }
        if (index) {
            /* The estimator re-homes on every index: an offset that moved is a count slip. */
            const float n = c->steer_counts_per_rev[i];
            float moved = fmath_absf((float)(est->steer_offset_counts[i] - offset_before[i]));
            moved = fmath_minf(moved, n - moved); /* offsets wrap at one turn */
            if (moved > c->index_tolerance_counts) {
                faults |= MONITOR_FAULT_INDEX;
            }
            m->index_seen[i] = true;
            m->index_missing[i] = 0u;
        }
        /* Which side of the index angle, with a band of twice the tolerance around it
         * (no flicker when the steering rests on the index): a change of side is a pass. */
        /* phi is in [-pi, pi): one turn added or taken wraps the difference. */
        float rel = est->phi_rad[i] - c->index_rad[i];
        rel = rel >= MONITOR_PI_RAD ? rel - MONITOR_TWO_PI_RAD
                                    : (rel < -MONITOR_PI_RAD ? rel + MONITOR_TWO_PI_RAD : rel);
        const int8_t side = rel > c->index_band_rad ? 1 : rel < -c->index_band_rad ? -1 : 0;
        if (side != 0 && fmath_absf(rel) < 1.0f) { /* far from the +-pi seam */
            if (m->index_side[i] != 0 && side != m->index_side[i]) {
                if (!m->index_seen[i] && ++m->index_missing[i] >= c->index_missing_max) {
                    faults |= MONITOR_FAULT_INDEX;
                }
                m->index_seen[i] = false;
            }
            m->index_side[i] = side;
        }
    }
    /* Until every steering angle is known the fit's residual means nothing. */
    const bool all_homed = est->steer_homed[0] && est->steer_homed[1] && est->steer_homed[2];
    if (persists(&m->residual_s, all_homed && est->residual_m_s > c->residual_max_m_s, dt_s,
                 c->residual_time_s)) {
        faults |= MONITOR_FAULT_RESIDUAL;
    }
    if (!est->valid) {
        faults |= MONITOR_FAULT_NAN; /* the fit failed: a non-finite input or state */
    }
    /* A NaN or an infinity anywhere makes the sum non-finite (inf - inf is NaN). */
    float sum = 0.0f;
    for (unsigned a = 0; a < 3; a++) {
        sum += est->nu[a] + est->pose[a] + est->phi_rad[a];
    }
    if (!fmath_isfinitef(sum)) {
        faults |= MONITOR_FAULT_NAN;
    }
    return faults;
}

uint32_t monitor_outputs(struct monitor *m, const struct monitor_config *c,
                         const struct estimator *est, const float *fit_rate_rad_s,
                         const float torque_nm[ACTUATOR_NPOWERED], const float *values, unsigned n,
                         float limit_scale, float dt_s)
{
    uint32_t faults = 0u;
    float sum = 0.0f;
    for (unsigned i = 0; i < n; i++) {
        sum += values[i];
    }
    if (!fmath_isfinitef(sum)) {
        faults |= MONITOR_FAULT_NAN;
    }
    if (persists(&m->saturation_s, limit_scale < c->saturation_scale, dt_s, c->saturation_time_s)) {
        faults |= MONITOR_FAULT_SATURATION;
    }
    if (fit_rate_rad_s == NULL) {
        for (unsigned k = 0; k < ACTUATOR_NJOINT; k++) {
            m->stuck_s[k] = 0.0f;
        }
        for (unsigned k = 0; k < ACTUATOR_NPOWERED; k++) {
            m->stall_s[k] = 0.0f;
        }
        return faults;
    }
    for (unsigned k = 0; k < ACTUATOR_NJOINT; k++) {
        /* Still counter (monitor_inputs reset the timer on any motion) while the fit
         * of the other five says this joint turns. */
        const bool frozen =
            m->last_delta[k] == 0 && fmath_absf(fit_rate_rad_s[k]) > c->stuck_rate_rad_s;
        if (persists(&m->stuck_s[k], frozen, dt_s, c->stuck_time_s)) {
            faults |= MONITOR_FAULT_STUCK;
        }
    }
    for (unsigned k = 0; k < ACTUATOR_NPOWERED; k++) {
        const bool stalled = fmath_absf(torque_nm[k]) >= c->stall_torque_nm[k] &&
                             fmath_absf(est->joint_rate_rad_s[k]) < c->stall_rate_rad_s;
        if (persists(&m->stall_s[k], stalled, dt_s, c->stall_time_s)) {
            faults |= MONITOR_FAULT_STALL;
        }
    }
    return faults;
}

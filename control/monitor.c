/*
 * Fault detection (monitor.h, docs/safety.md).
 */
#include "monitor.h"

#include <stddef.h>

#include "fmath.h"

/* The index watch follows the side of the index angle within this much of it (monitor_index). */
#define MONITOR_INDEX_WATCH_RAD 1.0f

void monitor_config_default(struct monitor_config *config, const struct actuator_params *act,
                            const struct estimator_config *est)
{
    /* The fastest a joint can turn: the motor's no-load speed at the bus
     * voltage, through its gear, with 50 % margin (a passive joint pushed). */
    const float no_load_motor_rad_s = act->bus_voltage_v / act->motor_kt_nm_a;
    for (unsigned k = 0; k < ACTUATOR_NJOINT; k++) {
        const float counts_per_rad = 1.0f / est->rad_per_count[k];
        const float joint_rad_s = 1.5f * no_load_motor_rad_s / actuator_gear_ratio(act, k);
        config->max_rate_counts_s[k] = joint_rad_s * counts_per_rad;
        /* 20000 rad/s^2: above what a wheel spinning free (slipping or lifted) reaches
         * at full torque, 2 N m on 1.6e-4 kg m^2 = 12800 rad/s^2 for the default robot. */
        config->max_accel_counts_s2[k] = 20000.0f * counts_per_rad;
    }
    config->delta_margin_counts = 8.0f;
    config->stuck_rate_rad_s = 0.5f;
    config->stuck_time_s = 0.02f;
    config->stall_torque_nm[0] = 0.1f * act->drive_torque_max_nm;
    config->stall_torque_nm[1] = 0.5f * act->steer_torque_max_nm;
    config->stall_torque_nm[2] = config->stall_torque_nm[0];
    config->stall_torque_nm[3] = config->stall_torque_nm[1];
    config->stall_rate_rad_s = 0.5f;
    config->stall_time_s = 0.05f;
    config->residual_max_m_s = 0.05f;
    config->residual_time_s = 0.05f;
    config->index_tolerance_counts = 0.035f / est->rad_per_count[1]; /* 2 degrees */
    config->index_band_rad = 0.07f;
    config->index_missing_max = 2u;
    config->saturation_scale = 0.5f;
    config->saturation_time_s = 2.0f;
    config->link_timeout_s = 0.1f;
    config->moving_speed_m_s = 0.01f;
    config->moving_rate_rad_s = 0.05f;
    config->drive_index_counts = (int32_t)act->counts_per_motor_rev; /* an index a motor turn */
    config->drive_index_tolerance = 4;
    config->following_max_m = 0.02f;
    config->following_max_rad = 0.05f;
    config->following_time_s = 0.1f;
    config->obstacle_speed_m_s = 0.005f;
    config->obstacle_rate_rad_s = 0.02f;
    config->obstacle_time_s = 0.05f;
}

/* Periods in @p time_s, rounded to the nearest, at least one. */
static uint32_t steps_of(float time_s, float dt_s)
{
    const uint32_t n = (uint32_t)(time_s / dt_s + 0.5f);
    return n > 0u ? n : 1u;
}

void monitor_init(struct monitor *m, const struct estimator *est)
{
    for (unsigned k = 0; k < ACTUATOR_NJOINT; k++) {
        m->last_delta[k] = 0;
        m->stuck_count[k] = est->joint[k].last_count;
        m->stuck_steps[k] = 0u;
        m->drive_index_count[k] = 0u;
        m->drive_latch[k] = 0u;
    }
    for (unsigned k = 0; k < ACTUATOR_NPOWERED; k++) {
        m->stall_steps[k] = 0u;
    }
    m->limits.dt_s = 0.0f; /* made by the first step */
    m->residual_steps = 0u;
    m->saturation_steps = 0u;
    m->frozen_steps = 0u;
    m->following_steps = 0u;
    m->obstacle_steps = 0u;
    m->still_mask = 0u;
    m->on_path = false;
    m->held = false;
    m->drive_index_seen = 0u;
    m->drive_pulsed = 0u;
    m->link_count = 0u;                 /* not armed */
    m->slot = MONITOR_ROUND_STEPS - 1u; /* the first step takes the first slot */
    m->watch_chain = 0u;
    m->all_homed = true;
    for (unsigned i = 0; i < 3; i++) {
        struct monitor_index *x = &m->index[i];
        x->offset_counts = est->steer_offset_counts[i];
        x->side = 0;
        x->homed = est->steer_homed[i];
        x->seen = false;
        x->missing = 0u;
        if (!x->homed) {
            m->all_homed = false;
        }
    }
}

/*
 * A slow check's timer, run once a round: the condition seen now is taken to
 * hold for the round it ends, so the timer counts that round's periods; true
 * once they reach @p limit.
 */
static bool persists(uint32_t *steps, bool condition, uint32_t limit)
{
    if (!condition) {
        *steps = 0u;
        return false; /* limit is at least 1 (steps_of()) */
    }
    uint32_t n = *steps;
    if (n < limit) {
        n += MONITOR_ROUND_STEPS; /* saturates at the limit plus a round: never wraps */
        *steps = n;
    }
    return n >= limit;
}

static void make_limits(struct monitor_limits *l, const struct monitor_config *config, float dt_s)
{
    l->dt_s = dt_s;
    for (unsigned k = 0; k < ACTUATOR_NJOINT; k++) {
        /* The count limits of this period, in whole counts (a step's work is integer). */
        const int32_t jump =
            (int32_t)(config->max_rate_counts_s[k] * dt_s + config->delta_margin_counts);
        /* A difference of two 16-bit readings is at most 2^15 in size: its square
         * fits, and so does that of any limit that matters. */
        l->jump_max_counts2[k] = jump < 0 ? -1 : jump >= 32768 ? 32768 * 32768 : jump * jump;
        l->reversal_max_counts[k] =
            (int32_t)(config->max_accel_counts_s2[k] * dt_s * dt_s + config->delta_margin_counts);
    }
    /* A move of m whole counts is over a tolerance t where m > floor(t) (t >= 0): the
     * step compares integers. */
    const float tol = config->index_tolerance_counts;
    l->index_tolerance_counts = tol < 0.0f                           ? -1
                                : tol >= 0.0f && tol < 1073741824.0f ? (int32_t)tol
                                                                     : INT32_MAX;
    l->stuck_steps = steps_of(config->stuck_time_s, dt_s);
    l->stall_steps = steps_of(config->stall_time_s, dt_s);
    l->residual_steps = steps_of(config->residual_time_s, dt_s);
    l->saturation_steps = steps_of(config->saturation_time_s, dt_s);
    l->link_steps = steps_of(config->link_timeout_s, dt_s);
    l->following_steps = steps_of(config->following_time_s, dt_s);
    l->obstacle_steps = steps_of(config->obstacle_time_s, dt_s);
}

/*
 * The index pulse of chain @p i: the estimator re-homes on every one and
 * puts the steering offset where the pulse says. The offset of a chain
 * homed before and now must not have moved by more than the tolerance:
 * both offsets are in [0, n), so it moved by min(|d|, n - |d|) counts
 * around the turn. all_homed follows the homed flags.
 */
static uint32_t index_pulse(struct monitor *m, const struct estimator_config *est_config,
                            const struct estimator *est, unsigned i)
{
    struct monitor_index *x = &m->index[i];
    const int32_t offset = est->steer_offset_counts[i];
    const bool homed = est->steer_homed[i];
    uint32_t faults = 0u;
    if (x->homed) {
        const int32_t n = est_config->counts_per_rev[2u * i + 1u];
        const int32_t d =
            offset > x->offset_counts ? offset - x->offset_counts : x->offset_counts - offset;
        const int32_t moved = d < n - d ? d : n - d;
        if (moved > m->limits.index_tolerance_counts) {
            faults |= MONITOR_FAULT_INDEX;
        }
        x->seen = true;
        x->missing = 0u;
    } else if (homed) {
        x->side = 0; /* the first pulse homes: the side is found from this step on */
    }
    x->offset_counts = offset;
    if (homed != x->homed) {
        /* Homed by its first pulse, or no longer (an estimator started anew). */
        x->homed = homed;
        m->all_homed = m->index[0].homed && m->index[1].homed && m->index[2].homed;
    }
    return faults;
}

/*
 * Which side of its index angle the steering of a homed chain @p i is on:
 * +1 or -1 beyond the band and within 1 rad of the index, 0 elsewhere (in
 * the band no side is taken, so that a steering resting on the index does
 * not flicker). A change of side is a pass; a pass without a pulse since
 * the last is counted, and too many in a row is a fault.
 */
static uint32_t index_watch(struct monitor_index *x, const struct monitor_config *config,
                            const struct estimator_config *est_config, const struct estimator *est,
                            unsigned i)
{
    const float rel_rad =
        fmath_wrap_pi(estimator_phi_rad(est, est_config, i) - est_config->steer_index_rad[i]);
    const float dist_rad = fmath_absf(rel_rad);
    if (dist_rad <= config->index_band_rad || dist_rad >= MONITOR_INDEX_WATCH_RAD) {
        return 0u; /* in the band, or far from the index: no side */
    }
    const int8_t side = rel_rad > 0.0f ? 1 : -1;
    if (side == x->side) {
        return 0u;
    }
    uint32_t faults = 0u;
    if (x->side != 0) {
        if (!x->seen && ++x->missing >= config->index_missing_max) {
            faults |= MONITOR_FAULT_INDEX;
        }
        x->seen = false;
    }
    x->side = side;
    return faults;
}

/*
 * The count check of drive joint @p k, once a round in its slot: the
 * counter latched at its index pulses (one a motor turn) moves by whole
 * turns of n counts between two pulses, forward or back, so the difference
 * of the latest latch from the one the last check saw is a multiple of n;
 * off by more than the tolerance, counts were lost (or gained). The
 * difference of two 16-bit latches is right within 2^15 counts (8 turns of
 * 4096; the fastest motor, 1.5 times its no-load speed, turns 1.6 in a round
 * at 1 kHz, 3.2 at 500 Hz) and taken modulo a turn, so the pulses of a round
 * may be any number. Called in the slot only when the drive had a pulse since
 * its last check (drive_pulsed); out of line, as it is rare: 4 to 6
 * instructions less in the worst steps (docs/step-cost.md).
 */
static __attribute__((noinline)) uint32_t
drive_count_check(struct monitor *m, const struct monitor_config *config, unsigned k)
{
    const uint8_t bit = (uint8_t)(1u << k);
    m->drive_pulsed &= (uint8_t)~bit;
    /* The latch this check compares with becomes the next check's. */
    const uint16_t latch = m->drive_latch[k];
    const uint16_t before = m->drive_index_count[k];
    const bool had_one = (m->drive_index_seen & bit) != 0u;
    m->drive_index_count[k] = latch;
    m->drive_index_seen |= bit;
    const int32_t n = config->drive_index_counts;
    if (!had_one || n <= 0) {
        return 0u;
    }
    /* The wrap-safe difference of two 16-bit latches, then its distance from a whole turn. */
    int32_t r = (int16_t)(uint16_t)(latch - before) % n;
    r = r < 0 ? -r : r;
    const int32_t off = 2 * r < n ? r : n - r;
    return off > config->drive_index_tolerance ? MONITOR_FAULT_COUNT : 0u;
}

uint32_t monitor_estimate(struct monitor *m, const struct monitor_config *config,
                          const struct estimator_config *est_config, const struct estimator *est,
                          uint8_t flags, uint8_t index_flags,
                          const uint16_t index_counts[ACTUATOR_NJOINT], float dt_s)
{
    struct monitor_limits *l = &m->limits;
    if (dt_s != l->dt_s) {
        make_limits(l, config, dt_s);
    }
    /* This step's slot of the slow checks' round. */
    const unsigned slot = m->slot == MONITOR_ROUND_STEPS - 1u ? 0u : m->slot + 1u;
    m->slot = (uint8_t)slot;
    /* Each limit minus what it bounds, or-ed: negative once any value is over its limit. */
    int32_t margin = 0;
    for (unsigned k = 0; k < ACTUATOR_NJOINT; k++) {
        /* The estimator's wrap-safe difference of this step's 16-bit counter reading. */
        const int32_t delta = est->delta_counts[k];
        const int32_t last = m->last_delta[k];
        m->last_delta[k] = delta;
        /* |delta| above the limit: its square above the squared limit. */
        margin |= l->jump_max_counts2[k] - delta * delta;
        /* A reversal faster than any motor can brake is a sign flip, not motion: both
         * steps non-zero with different signs. A sudden stop is not tested here: a
         * frozen counter is the stuck check's, a jammed joint the stall check's. */
        if ((delta ^ last) < 0 && delta != 0 && last != 0) {
            const int32_t change = delta - last;
            margin |= l->reversal_max_counts[k] - (change < 0 ? -change : change);
        }
    }
    uint32_t faults = margin < 0 ? MONITOR_FAULT_GLITCH : 0u;
    if ((flags & MONITOR_INPUT_ESTOP) != 0u) {
        faults |= MONITOR_FAULT_ESTOP;
    }
    if ((flags & MONITOR_INPUT_HEARTBEAT) != 0u) {
        m->link_count = 1u; /* armed, no period of silence */
    } else {
        /* persists() on the periods n = link_count - 1, armed only (0 - 1 is above every
         * limit: not armed never counts nor times out). A counter a step, as cheap as
         * a round's: the link is not in the round. */
        uint32_t n1 = m->link_count;
        if (n1 - 1u < l->link_steps) {
            n1++; /* saturates at the limit: never wraps */
            m->link_count = n1;
        }
        if (n1 > l->link_steps) {
            faults |= MONITOR_FAULT_LINK;
        }
    }
    /* The index pulses: the steering's (bits 1, 3, 5) are rare, one a turn; the drives'
     * (bits 0, 2, 4) come once a motor turn. */
    if ((index_flags & 0x2au) != 0u) {
        for (unsigned i = 0; i < 3; i++) {
            if ((index_flags & (1u << (2u * i + 1u))) != 0u) {
                faults |= index_pulse(m, est_config, est, i);
            }
        }
    }
    /* A drive's pulse is latched here and checked in its slot (drive_count_check()). */
    const unsigned drives = index_flags & 0x15u;
    if (drives != 0u) {
        for (unsigned k = 0; k < ACTUATOR_NJOINT; k += 2u) {
            if ((drives & (1u << k)) != 0u) {
                m->drive_latch[k] = index_counts[k];
            }
        }
        m->drive_pulsed |= (uint8_t)drives;
    }
    /* The index sides, one chain a step in turn (struct monitor's watch_chain). */
    const unsigned watched = m->watch_chain;
    m->watch_chain = (uint8_t)(watched == 2u ? 0u : watched + 1u);
    if (m->index[watched].homed) {
        faults |= index_watch(&m->index[watched], config, est_config, est, watched);
    }
    /*
     * The fit checks its result: a non-finite input or state leaves valid false
     * (and nu zero), and a non-finite displacement leaves the pose as it was.
     * The steering angles are whole counts times a constant: always finite.
     * The pose is kept state (its start, its sums): a NaN or an infinity in it
     * makes the sum non-finite (inf - inf is NaN).
     */
    if (!est->valid) {
        faults |= MONITOR_FAULT_NAN;
    }
    if (!fmath_isfinitef(est->pose[0] + est->pose[1] + est->pose[2])) {
        faults |= MONITOR_FAULT_NAN;
    }
    /* Until every steering angle is known the fit's residual means nothing. */
    if (slot == MONITOR_SLOT_RESIDUAL &&
        persists(&m->residual_steps, m->all_homed && est->residual_m_s > config->residual_max_m_s,
                 l->residual_steps)) {
        faults |= MONITOR_FAULT_RESIDUAL;
    }
    return faults;
}

/*
 * The stuck check of joint @p k, once a round: a counter that reads as it did
 * at the last check stood still for the whole round; stuck while the fit of
 * all six says the joint turns, the wheel (theta_dot) or the steering
 * (phi_dot) rate of its chain. @p armed: the motors run and every steering is
 * homed (before, the fit's prediction is no reference).
 */
static uint32_t stuck_check(struct monitor *m, const struct monitor_config *config,
                            const struct estimator *est, bool armed, unsigned k)
{
    const uint16_t count = est->joint[k].last_count;
    const float fit_rad_s = est->chain_rates[k >> 1][1u + (k & 1u)];
    const bool still = count == m->stuck_count[k];
    const bool frozen = armed && still && fmath_absf(fit_rad_s) > config->stuck_rate_rad_s;
    m->stuck_count[k] = count;
    m->still_mask = (uint8_t)((m->still_mask & ~(1u << k)) | ((unsigned)still << k));
    return persists(&m->stuck_steps[k], frozen, m->limits.stuck_steps) ? MONITOR_FAULT_STUCK : 0u;
}

/*
 * The stall check of motor @p k, once a round: driven hard, barely turning,
 * while the platform is not held (a held platform stalls every motor: that
 * is the obstacle check's, which runs earlier in the round). A drive is
 * stalled only where the reference's motion turns it (its row of the
 * inverse Jacobian, g_theta, times the reference's body velocity): a start
 * across a wheel's plane pushes a drive that does not roll yet.
 */
static uint32_t stall_check(struct monitor *m, const struct monitor_config *config,
                            const struct estimator *est, bool armed,
                            const float torque_nm[ACTUATOR_NPOWERED],
                            const struct trajectory_point *ref, unsigned k)
{
    bool stalled = armed && !m->held && fmath_absf(torque_nm[k]) >= config->stall_torque_nm[k] &&
                   fmath_absf(est->joint_rate_rad_s[k]) < config->stall_rate_rad_s;
    if (stalled && (k & 1u) == 0u) {
        const float *v = ref->vel;
        const float s = est->sin_heading;
        const float c = est->cos_heading;
        const float *g = est->geom.g_theta[k >> 1];
        const float wheel_rad_s =
            g[0] * (c * v[0] + s * v[1]) + g[1] * (c * v[1] - s * v[0]) + g[2] * v[2];
        stalled = fmath_absf(wheel_rad_s) >= 2.0f * config->stall_rate_rad_s;
    }
    return persists(&m->stall_steps[k], stalled, m->limits.stall_steps) ? MONITOR_FAULT_STALL : 0u;
}

/* The reference moves: faster than the monitor's moving_speed_m_s or moving_rate_rad_s. */
static bool ref_moving(const struct monitor_config *config, const struct trajectory_point *ref)
{
    const float *v = ref->vel;
    const float vmin = config->moving_speed_m_s;
    return v[0] * v[0] + v[1] * v[1] > vmin * vmin || fmath_absf(v[2]) > config->moving_rate_rad_s;
}

/*
 * Every counter still at its last stuck check (each a round after the one
 * before) while the motors run and the reference moves: the encoders (their
 * shared supply) are lost, since a platform that moves turns some joint.
 * Once a round, after the last joint's stuck check.
 */
static uint32_t frozen_check(struct monitor *m, const struct monitor_config *config, bool armed,
                             const struct trajectory_point *ref)
{
    const bool frozen = armed && m->still_mask == 0x3fu && ref_moving(config, ref);
    return persists(&m->frozen_steps, frozen, m->limits.stuck_steps) ? MONITOR_FAULT_FROZEN : 0u;
}

/*
 * The following error, once a round: the pose off the reference, world
 * frame. Both headings are in [-pi, pi), so their difference d is within
 * 2 pi, and the wrapped error is over the limit e where e < |d| < 2 pi - e.
 */
static uint32_t following_check(struct monitor *m, const struct monitor_config *config,
                                const struct estimator *est, bool armed,
                                const struct trajectory_point *ref)
{
    const float ex = ref->pose[0] - est->pose[0];
    const float ey = ref->pose[1] - est->pose[1];
    const float emax = config->following_max_m;
    const float dh = fmath_absf(ref->pose[2] - est->pose[2]);
    const float hmax = config->following_max_rad;
    const bool off =
        armed && (ex * ex + ey * ey > emax * emax || (dh > hmax && dh < FMATH_TWO_PI - hmax));
    return persists(&m->following_steps, off, m->limits.following_steps) ? MONITOR_FAULT_FOLLOWING
                                                                         : 0u;
}

/*
 * Effort without motion, once a round: the motors drive and the reference
 * moves, but the platform moves at less than a quarter of its speed and
 * turn rate, plus a margin (obstacle_speed_m_s, obstacle_rate_rad_s): an
 * obstacle, or a person holding it. A start, a stop or a reversal follows
 * its reference far closer than that; a jammed wheel leaves the platform
 * about half its speed (the stall check's).
 */
static uint32_t obstacle_check(struct monitor *m, const struct monitor_config *config,
                               const struct estimator *est, bool armed,
                               const struct trajectory_point *ref)
{
    const float *nu = est->nu;
    const float *v = ref->vel;
    const float vmax = 0.25f * fmath_sqrtf(v[0] * v[0] + v[1] * v[1]) + config->obstacle_speed_m_s;
    const float wmax = 0.25f * fmath_absf(v[2]) + config->obstacle_rate_rad_s;
    const bool held = armed && ref_moving(config, ref) &&
                      nu[0] * nu[0] + nu[1] * nu[1] < vmax * vmax && fmath_absf(nu[2]) < wmax;
    m->held = held;
    return persists(&m->obstacle_steps, held, m->limits.obstacle_steps) ? MONITOR_FAULT_OBSTACLE
                                                                        : 0u;
}

uint32_t monitor_outputs(struct monitor *m, const struct monitor_config *config,
                         const struct estimator *est, bool motors_on,
                         const float torque_nm[ACTUATOR_NPOWERED], bool outputs_finite,
                         float limit_scale, const struct trajectory_point *ref)
{
    uint32_t faults = 0u;
    if (!outputs_finite) {
        faults |= MONITOR_FAULT_NAN;
    }
    const unsigned slot = m->slot;
    const bool armed = motors_on && m->all_homed;
    if (slot < MONITOR_SLOT_STALL) {
        faults |= stuck_check(m, config, est, armed, slot);
    } else {
        if (slot - MONITOR_SLOT_COUNT < 3u) {
            const unsigned k = 2u * (slot - MONITOR_SLOT_COUNT);
            if ((m->drive_pulsed & (1u << k)) != 0u) {
                faults |= drive_count_check(m, config, k);
            }
        }
        faults |= stall_check(m, config, est, armed, torque_nm, ref, slot - MONITOR_SLOT_STALL);
    }
    switch (slot) {
    case MONITOR_SLOT_SATURATION:
        if (persists(&m->saturation_steps, limit_scale < config->saturation_scale,
                     m->limits.saturation_steps)) {
            faults |= MONITOR_FAULT_SATURATION;
        }
        break;
    case MONITOR_SLOT_FOLLOWING:
        /* Along a path only: not in the velocity mode, whose starts swivel the casters
         * (docs/safety.md). Homing's swivel has a steering not yet homed: not armed. */
        faults |= following_check(m, config, est, armed && m->on_path, ref);
        break;
    case MONITOR_SLOT_OBSTACLE:
        faults |= obstacle_check(m, config, est, armed, ref);
        break;
    case MONITOR_SLOT_FROZEN:
        faults |= frozen_check(m, config, armed, ref);
        break;
    default:
        break;
    }
    return faults;
}

void monitor_link_open(struct monitor *m, struct monitor_config *config, float timeout_s)
{
    config->link_timeout_s = timeout_s;
    if (m->limits.dt_s > 0.0f) {
        m->limits.link_steps = steps_of(timeout_s, m->limits.dt_s);
    }
    m->link_count = 1u; /* armed, no period of silence */
}

void monitor_rest_init(struct monitor *m)
{
    m->rest_s = MONITOR_REST_TIME_S;
    m->at_rest = true;
}

bool monitor_rest(struct monitor *m, const struct estimator *est, uint8_t flags, float dt_s)
{
    if (m->slot == MONITOR_SLOT_REST) {
        const float *nu = est->nu;
        const float *rate = est->joint_rate_rad_s;
        const float v2 = nu[0] * nu[0] + nu[1] * nu[1];
        /* Written so that a NaN fails each comparison: not still. */
        const bool still = v2 < MONITOR_REST_SPEED_M_S * MONITOR_REST_SPEED_M_S &&
                           fmath_absf(nu[2]) < MONITOR_REST_RATE_RAD_S &&
                           fmath_absf(rate[ACTUATOR_STEER1]) < MONITOR_REST_STEER_RAD_S &&
                           fmath_absf(rate[ACTUATOR_STEER2]) < MONITOR_REST_STEER_RAD_S &&
                           fmath_absf(rate[ACTUATOR_STEER3]) < MONITOR_REST_STEER_RAD_S;
        /* A round is MONITOR_ROUND_STEPS periods; half a period's slack for float sums. */
        const float round_s = dt_s * (float)MONITOR_ROUND_STEPS;
        float t = still ? m->rest_s + round_s : 0.0f;
        t = t < MONITOR_REST_TIME_S ? t : MONITOR_REST_TIME_S;
        m->rest_s = t;
        m->at_rest = t >= MONITOR_REST_TIME_S - 0.5f * dt_s;
    }
    return m->at_rest && (flags & MONITOR_INPUT_ESTOP) == 0u;
}

#include "estimator.h"

#include <stddef.h>

#include "fmath.h"

/* The fit takes the rates in the motor order: chain i's wheel, then its steering. */
_Static_assert(ACTUATOR_DRIVE1 == 0 && ACTUATOR_STEER1 == 1 && ACTUATOR_DRIVE2 == 2 &&
                   ACTUATOR_STEER2 == 3 && ACTUATOR_DRIVE3 == 4 && ACTUATOR_STEER3 == 5,
               "joint k = 2 chain + (steering ? 1 : 0)");

#define TWO_PI_F 6.28318530718f
#define PI_F     3.14159265359f

/* x modulo n into [0, n). */
static int32_t wrap_counts(int32_t x, int32_t n)
{
    int32_t r = x % n;
    return r < 0 ? r + n : r;
}

/*
 * Signed difference of two 16-bit counter readings: the counters wrap. The
 * conversion to int16_t is modulo 2^16 (implementation-defined; GCC and
 * Clang define it so): one sign extension.
 */
static int32_t counter_delta(uint16_t now, uint16_t before)
{
    return (int32_t)(int16_t)(uint16_t)(now - before);
}

/* The count whose interval [c, c + 1) holds @p counts_f (|counts_f| < 2^31). */
static int32_t floor_counts(float counts_f)
{
    const int32_t c = (int32_t)counts_f; /* truncates toward zero */
    return ((float)c > counts_f) ? c - 1 : c;
}

/* wrap_counts() with one test where @p x is in [0, n) already (most steps). */
static int32_t wrap_near(int32_t x, int32_t n)
{
    return (uint32_t)x < (uint32_t)n ? x : wrap_counts(x, n);
}

void estimator_configure(struct estimator_config *config, const struct actuator_params *act,
                         float bandwidth_rad_s)
{
    for (unsigned k = 0; k < ACTUATOR_NJOINT; k++) {
        const float cpr = actuator_counts_per_joint_rev(act, k);
        config->counts_per_rev[k] = (int32_t)cpr;
        config->quarter_counts[k] =
            config->counts_per_rev[k] % 4 == 0 ? config->counts_per_rev[k] / 4 : 0;
        config->rad_per_count[k] = TWO_PI_F / cpr;
    }
    for (unsigned i = 0; i < ROBOT_NCHAIN; i++) {
        config->steer_index_rad[i] = act->steer_index_rad[i];
    }
    config->observer_bandwidth_rad_s = bandwidth_rad_s;
    config->steer_weight = ESTIMATOR_STEER_WEIGHT;
}

/*
 * Steering angle of chain @p i from its count and offset, in [-pi, pi), and
 * the quarter turns and remainder of the same angle for its sine and cosine:
 * angle = quadrant pi/2 + remainder, |remainder| <= pi/4 + half a count.
 * Without a whole number of counts per quarter turn, quadrant is 4 and the
 * remainder the angle itself (to be reduced by fmath_sincosf()).
 */
static float steer_angle(const struct estimator *est, const struct estimator_config *config,
                         unsigned i, uint32_t *quadrant, float *remainder_rad)
{
    const unsigned k = 2u * i + 1u;
    const int32_t n = config->counts_per_rev[k];
    /* Both terms lie in [0, n). */
    int32_t c = est->joint[k].pos_counts + est->steer_offset_counts[i];
    c = c >= n ? c - n : c;
    /*
     * A count c means the angle lies in [c, c + 1) counts: its centre is the
     * unbiased estimate (the interval's start would bias every caster's
     * rolling direction by half a count, a drift of 3e-5 of the distance).
     */
    const float rad_per_count = config->rad_per_count[k];
    const float a = ((float)c + 0.5f) * rad_per_count;
    const int32_t quarter = config->quarter_counts[k];
    if (quarter != 0) {
        /* The nearest whole quarter turn, in integers: exact. */
        const int32_t half_quarter = quarter / 2;
        const int32_t q = (c + half_quarter) / quarter;
        *quadrant = (uint32_t)q & 3u; /* q is 4 just below a whole turn */
        *remainder_rad = ((float)(c - q * quarter) + 0.5f) * rad_per_count;
    } else {
        *quadrant = 4u;
        *remainder_rad = a;
    }
    return a >= PI_F ? a - TWO_PI_F : a;
}

/* The sines and cosines of the steering angles that steer_angle() gave. */
static void steer_trig(struct kin_trig *trig, const float phi_rad[ROBOT_NCHAIN],
                       const uint32_t quadrant[ROBOT_NCHAIN],
                       const float remainder_rad[ROBOT_NCHAIN])
{
    if (quadrant[0] < 4u && quadrant[1] < 4u && quadrant[2] < 4u) {
        fmath_sincos_quadrant3(remainder_rad, quadrant, trig->sin_phi, trig->cos_phi);
    } else {
        kin_trig_from_phi(trig, phi_rad);
    }
}

void estimator_init(struct estimator *est, const struct estimator_config *config,
                    const uint16_t counts[ACTUATOR_NJOINT], const float pose[3],
                    const float known_phi_rad[ROBOT_NCHAIN])
{
    for (unsigned k = 0; k < ACTUATOR_NJOINT; k++) {
        est->joint[k].last_count = counts[k];
        est->joint[k].pos_counts = 0;
        est->joint[k].est_lead_counts = 0.0f;
        est->joint[k].est_vel_counts_s = 0.0f;
        est->joint_rate_rad_s[k] = 0.0f;
        est->delta_counts[k] = 0;
    }
    uint32_t quadrant[ROBOT_NCHAIN];
    float remainder_rad[ROBOT_NCHAIN];
    for (unsigned i = 0; i < ROBOT_NCHAIN; i++) {
        const unsigned k = 2u * i + 1u;
        if (known_phi_rad != NULL) {
            /* Offset that makes the present position read known_phi. */
            const int32_t c =
                floor_counts(fmath_wrap_pi(known_phi_rad[i]) / config->rad_per_count[k]);
            est->steer_offset_counts[i] = wrap_counts(c, config->counts_per_rev[k]);
            est->steer_homed[i] = true;
        } else {
            est->steer_offset_counts[i] = 0;
            est->steer_homed[i] = false;
        }
        est->phi_rad[i] = steer_angle(est, config, i, &quadrant[i], &remainder_rad[i]);
    }
    steer_trig(&est->trig, est->phi_rad, quadrant, remainder_rad);
    est->gains_dt_s = 0.0f;
    for (int a = 0; a < 3; a++) {
        for (unsigned i = 0; i < ROBOT_NCHAIN; i++) {
            est->chain_rates[i][a] = 0.0f;
        }
        est->nu[a] = 0.0f;
        est->pose[a] = pose[a];
        est->pose_carry[a] = 0.0f;
    }
    est->pose[2] = fmath_wrap_pi(pose[2]);
    fmath_sincosf(est->pose[2], &est->sin_heading, &est->cos_heading);
    est->residual_m_s = 0.0f;
    est->valid = true;
}

/*
 * sin and cos of the heading turned by half of @p turn_rad (this step's
 * rotation), the odometry's midpoint: the kept sin/cos of the heading turned
 * by the series of the half angle h, cos h = 1 - h^2/2, sin h = h - h^3/6,
 * within 4.2e-10 of the exact values for |h| <= 0.01 rad (10 rad/s at 1 kHz);
 * a larger step takes fmath_sincosf().
 */
static void midpoint_trig(const struct estimator *est, float turn_rad, float *sin_out,
                          float *cos_out)
{
    const float h = 0.5f * turn_rad;
    if (!(fmath_absf(h) <= 0.01f)) {
        fmath_sincosf(est->pose[2] + h, sin_out, cos_out);
        return;
    }
    const float h2 = h * h;
    const float ch = 1.0f - 0.5f * h2;
    const float sh = h - h * h2 * (1.0f / 6.0f);
    *sin_out = est->sin_heading * ch + est->cos_heading * sh;
    *cos_out = est->cos_heading * ch - est->sin_heading * sh;
}

/* An index pulse fixes the offset: the latched count is steer_index_rad. */
static void home_on_index(struct estimator *est, const struct estimator_config *config, unsigned i,
                          uint16_t count_now, uint16_t index_count)
{
    const unsigned k = 2u * i + 1u;
    const int32_t n = config->counts_per_rev[k];
    const int32_t pos_at_index =
        wrap_counts(est->joint[k].pos_counts - counter_delta(count_now, index_count), n);
    const int32_t index_c =
        floor_counts(fmath_wrap_pi(config->steer_index_rad[i]) / config->rad_per_count[k]);
    est->steer_offset_counts[i] = wrap_counts(index_c - pos_at_index, n);
    est->steer_homed[i] = true;
}

void estimator_update(struct estimator *est, const struct estimator_config *config,
                      const struct robot_model *model, const uint16_t counts[ACTUATOR_NJOINT],
                      uint8_t index_flags, const uint16_t index_counts[ACTUATOR_NJOINT], float dt_s)
{
    if (dt_s != est->gains_dt_s) {
        /*
         * The observer is stable for w_n dt < 1; keep w_n dt <= 0.35 at slow
         * rates (350 rad/s at 1 kHz, 175 at 500 Hz) and the configured w_n above.
         */
        const float wn = fmath_minf(config->observer_bandwidth_rad_s, ESTIMATOR_MAX_WN_DT / dt_s);
        est->gains_dt_s = dt_s;
        est->obs_keep = 1.0f - 2.0f * wn * dt_s;
        est->obs_vel_gain = wn * wn * dt_s;
    }
    const float keep = est->obs_keep;
    const float k_vel = est->obs_vel_gain;
    float step_rad[ACTUATOR_NJOINT];
    for (unsigned k = 0; k < ACTUATOR_NJOINT; k++) {
        struct estimator_joint *j = &est->joint[k];
        const int32_t delta = counter_delta(counts[k], j->last_count);
        j->last_count = counts[k];
        est->delta_counts[k] = delta;
        if (k % 2u == 1u) {
            /* Only the steering angles are read from the position (steer_angle()). */
            j->pos_counts = wrap_near(j->pos_counts + delta, config->counts_per_rev[k]);
        }
        const float delta_f = (float)delta;
        step_rad[k] = delta_f * config->rad_per_count[k];

        /*
         * Tracking observer, relative to the measured count: predict, then
         * correct by the count error e = -predicted lead (gains 2 w_n dt and
         * w_n^2 dt).
         */
        const float lead = j->est_lead_counts + dt_s * j->est_vel_counts_s - delta_f;
        j->est_lead_counts = keep * lead;
        j->est_vel_counts_s -= k_vel * lead;
        est->joint_rate_rad_s[k] = j->est_vel_counts_s * config->rad_per_count[k];
    }
    uint32_t quadrant[ROBOT_NCHAIN];
    float remainder_rad[ROBOT_NCHAIN];
    for (unsigned i = 0; i < ROBOT_NCHAIN; i++) {
        const unsigned k = 2u * i + 1u;
        if ((index_flags & (1u << k)) != 0u) {
            home_on_index(est, config, i, counts[k], index_counts[k]);
        }
        est->phi_rad[i] = steer_angle(est, config, i, &quadrant[i], &remainder_rad[i]);
    }
    steer_trig(&est->trig, est->phi_rad, quadrant, remainder_rad);
    kin_geometry_build(model, &est->trig, &est->geom);

    struct kin_ls ls;
    /*
     * While homing, a caster whose angle is not yet known would poison the
     * fit: leave it out once the other two are known.
     */
    const unsigned n_homed = (unsigned)est->steer_homed[0] + (unsigned)est->steer_homed[1] +
                             (unsigned)est->steer_homed[2];
    kin_ls_prepare(model, &est->geom, config->steer_weight, n_homed == 2u ? est->steer_homed : NULL,
                   &ls);
    /*
     * Odometry from the exact count increments (no observer lag): the same
     * least squares gives the body-frame displacement of this step, applied
     * at the midpoint heading. Rates and increments are in the motor order
     * (actuator.h), wheel and steering of each chain, as the fit takes them.
     */
    float disp[3];
    bool disp_ok;
    est->valid = kin_ls_solve_pair(&ls, est->joint_rate_rad_s, est->nu, &est->residual_m_s,
                                   est->chain_rates, step_rad, disp, &disp_ok);
    if (disp_ok) {
        float s, c;
        midpoint_trig(est, disp[2], &s, &c);
        fmath_accumulate(&est->pose[0], &est->pose_carry[0], c * disp[0] - s * disp[1]);
        fmath_accumulate(&est->pose[1], &est->pose_carry[1], s * disp[0] + c * disp[1]);
        fmath_accumulate(&est->pose[2], &est->pose_carry[2], disp[2]);
        const float wrapped = fmath_wrap_pi(est->pose[2]);
        if (wrapped != est->pose[2]) {
            /* A whole turn is removed; the compensation stays with the fraction. */
            est->pose[2] = wrapped;
        }
        fmath_sincosf(est->pose[2], &est->sin_heading, &est->cos_heading);
    } else {
        est->valid = false;
    }
}

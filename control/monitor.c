/*
 * Fault detection (monitor.h, docs/safety.md).
 */
#include "monitor.h"

#include <stddef.h>

/* Binary angle units (2^30 to the turn) per radian: 2^30 / (2 pi). */
#define MONITOR_BAM30_PER_RAD 170891318.9f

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
        config->steer_rad_per_count[i] = est->rad_per_count[2u * i + 1u];
        config->index_rad[i] = est->steer_index_rad[i];
    }
    config->index_missing_max = 2u;
    config->saturation_scale = 0.5f;
    config->saturation_time_s = 2.0f;
    config->link_timeout_s = 0.1f;
}

/*
 * Binary angle of @p rad (|rad| < 4 pi): 2^30 to the turn from the float,
 * shifted to 2^32 so that the sum or difference of two wraps by itself.
 */
static uint32_t bam_of(float rad)
{
    return (uint32_t)(int32_t)(rad * MONITOR_BAM30_PER_RAD) << 2;
}

/* Periods in @p time_s, rounded to the nearest, at least one. */
static uint32_t steps_of(float time_s, float dt_s)
{
    const uint32_t n = (uint32_t)(time_s / dt_s + 0.5f);
    return n > 0u ? n : 1u;
}

/* Binary angle of the steering count @p c (monitor.h). */
static uint32_t bam_of_count(int32_t c, float rad_per_count)
{
    return bam_of(estimator_count_angle_rad(c, rad_per_count));
}

/*
 * The first count c in [0, n) whose binary angle, from that of count 0, is
 * at least @p from (n if none): they grow with c through the turn (monitor.h).
 */
static int32_t first_count_from(uint32_t from, uint32_t bam0, int32_t n, float rad_per_count)
{
    int32_t lo = 0;
    int32_t hi = n;
    while (lo < hi) {
        const int32_t mid = lo + (hi - lo) / 2;
        if (bam_of_count(mid, rad_per_count) - bam0 >= from) {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    return lo;
}

/*
 * The count scale K of a joint of @p n counts a turn (monitor.h): the largest
 * K with n K <= 2^32, so that the scaled counts c K of [0, n) keep their order.
 */
static uint32_t count_scale_of(int32_t n)
{
    if (n <= 1) {
        return UINT32_MAX;
    }
    /* In 32 bits (no 64-bit division in the firmware): 2^32 = q n + r + 1
     * with q, r of (2^32 - 1) / n, so floor(2^32 / n) is q, or q + 1 where
     * r + 1 = n. */
    const uint32_t un = (uint32_t)n;
    const uint32_t q = UINT32_MAX / un;
    return UINT32_MAX - q * un == un - 1u ? q + 1u : q;
}

/*
 * The window of the @p width counts from @p first of a joint of @p n counts
 * a turn with count scale @p scale: c is in it where (last - c K) < width
 * (monitor_window). The j-th count of the run, c = first + j modulo n, scales
 * to j K from first K, plus the turn's gap 2^32 - n K once it has wrapped: a
 * value that grows with j and stays below 2^32 - K. The run's members are
 * the j below width: their values are below that of j = width, the window's
 * width; last puts the value of c at width - 1 - it (modulo 2^32), which is
 * below width for the members and at least width - 1 + K for the others.
 */
static struct monitor_window window_scaled(int32_t first, uint32_t width, int32_t n, uint32_t scale)
{
    /* 2^32 - n K, with n K <= 2^32: its negation modulo 2^32 (0 where n K = 2^32). */
    const uint32_t gap = 0u - (uint32_t)n * scale;
    struct monitor_window w;
    if (width >= (uint32_t)n) {
        w.width = UINT32_MAX; /* the whole turn: every value is below 2^32 - K */
    } else {
        const uint32_t j = width;
        w.width = j * scale + ((uint32_t)first + j >= (uint32_t)n ? gap : 0u);
    }
    w.last = (uint32_t)first * scale + w.width - 1u;
    return w;
}

/*
 * The counts of a joint of @p n counts a turn whose binary angle b has
 * b - start_bam < width_bam: from where the angles reach start_bam to where
 * they reach its end, modulo the turn.
 */
static struct monitor_window window_of(uint32_t start_bam, uint32_t width_bam, int32_t n,
                                       float rad_per_count)
{
    const uint32_t bam0 = bam_of_count(0, rad_per_count);
    const uint32_t from = start_bam - bam0;
    const uint32_t to = from + width_bam;
    const int32_t first = first_count_from(from, bam0, n, rad_per_count);
    const int32_t end = first_count_from(to, bam0, n, rad_per_count);
    const int32_t start = first < n ? first : 0;
    uint32_t width;
    if (width_bam == 0u) {
        width = 0u;
    } else if (to >= from) {
        width = (uint32_t)(end - first);
    } else {
        /* The window holds the binary angle of count 0: it wraps. */
        width = (uint32_t)(n - first + end);
    }
    return window_scaled(start, width, n, count_scale_of(n));
}

/* Whether the count @p c, in [0, n), is in @p w of a joint of count scale @p scale. */
static bool in_window(int32_t c, const struct monitor_window *w, uint32_t scale)
{
    return w->last - (uint32_t)c * scale < w->width; /* one multiply-subtract */
}

/*
 * For a count tolerance @p tol, the whole number w such that, for every whole
 * count m >= 0, m > w exactly when m > tol: floor(tol) within the int32
 * range; INT32_MAX (never) for NaN, as no count compares above it.
 */
static int32_t whole_counts_below(float tol)
{
    if (tol != tol || tol >= 2147483520.0f) {
        return INT32_MAX; /* NaN, or beyond any count */
    }
    if (tol < 0.0f) {
        return -1; /* every count is above */
    }
    return (int32_t)tol; /* truncation is the floor for tol >= 0 */
}

/*
 * The slip test of @p x, of @p n counts a turn, for the whole-count tolerance
 * @p tol (whole_counts_below()): |d| in [tol + 1, n - tol - 1] (monitor_index).
 */
static void make_slip_test(struct monitor_index *x, int32_t n, int32_t tol)
{
    if (tol < 0) {
        x->slip_low = 0u;
        x->slip_span = UINT32_MAX; /* every |d| < n <= 2^31 is below it */
        return;
    }
    x->slip_low = (uint32_t)tol + 1u;
    /* n - 2 tol - 1 counts where that is positive (no overflow: 2 tol < n - 1). */
    x->slip_span = tol < n && n - 1 - tol > tol ? (uint32_t)(n - 1 - tol - tol) : 0u;
}

/* Watch the whole of (-1 rad, +1 rad) around the index: the side is not known. */
static void index_watch_unknown(struct monitor_index *x)
{
    x->side = 0;
    x->watch = x->both;
}

void monitor_init(struct monitor *m, const struct monitor_config *c, const struct estimator *est)
{
    for (unsigned k = 0; k < ACTUATOR_NJOINT; k++) {
        m->last_delta[k] = 0;
        m->stuck_steps[k] = 0u;
    }
    for (unsigned k = 0; k < ACTUATOR_NPOWERED; k++) {
        m->stall_steps[k] = 0u;
    }
    m->timers_running = false;
    m->still_fast = false;
    m->limits.dt_s = 0.0f; /* made by the first step */
    m->residual_steps = 0u;
    m->saturation_steps = 0u;
    m->link_count = 0u; /* not armed */
    /* Open intervals: the first binary angle past the band, up to the last short of 1 rad. */
    const uint32_t band_bam = bam_of(c->index_band_rad);
    const uint32_t one_bam = bam_of(1.0f);
    const uint32_t side_pos_bam = band_bam + 1u;
    const uint32_t side_neg_bam = 1u - one_bam;
    const uint32_t side_w_bam = one_bam - band_bam - 1u;
    m->all_homed = true;
    for (unsigned i = 0; i < 3; i++) {
        struct monitor_index *x = &m->index[i];
        const uint32_t index_bam = bam_of(fmath_wrap_pi(c->index_rad[i]));
        const int32_t n = (int32_t)c->steer_counts_per_rev[i];
        const float rad_per_count = c->steer_rad_per_count[i];
        x->counts_per_rev = n;
        x->count_scale = count_scale_of(n);
        x->pos = window_of(index_bam + side_pos_bam, side_w_bam, n, rad_per_count);
        x->neg = window_of(index_bam + side_neg_bam, side_w_bam, n, rad_per_count);
        x->both = window_of(index_bam + side_neg_bam, side_w_bam + (side_pos_bam - side_neg_bam), n,
                            rad_per_count);
        x->offset_counts = est->steer_offset_counts[i];
        make_slip_test(x, n, whole_counts_below(c->index_tolerance_counts));
        x->homed = est->steer_homed[i];
        x->seen = false;
        x->missing = 0u;
        index_watch_unknown(x);
        if (!x->homed) {
            x->watch.width = 0u; /* not before the chain is homed */
            m->all_homed = false;
        }
    }
}

/* A timer of periods while @p condition holds; true once it reaches @p limit. */
static bool persists(uint32_t *steps, bool condition, uint32_t limit)
{
    if (!condition) {
        *steps = 0u;
        return false; /* limit is at least 1 (steps_of()) */
    }
    uint32_t n = *steps;
    if (n < limit) {
        n++; /* saturates at the limit: never wraps */
        *steps = n;
    }
    return n >= limit;
}

/*
 * The bits of @p x shifted left by one, the sign dropped: for every |x| that
 * is not NaN in the order of |x| (NaN is above every other).
 */
static uint32_t abs_bits2(float x)
{
    union {
        float f;
        uint32_t u;
    } b; /* C11 defines reading the other member (6.5.2.3, footnote 95) */
    b.f = x;
    return b.u << 1;
}

static void make_limits(struct monitor_limits *l, const struct monitor_config *c, float dt_s)
{
    l->dt_s = dt_s;
    for (unsigned k = 0; k < ACTUATOR_NJOINT; k++) {
        /* The count limits of this period, in whole counts (a step's work is integer). */
        const int32_t jump = (int32_t)(c->max_delta_counts[k] * dt_s + c->delta_margin_counts);
        /* A difference of two 16-bit readings is at most 2^15 in size: its square
         * fits, and so does that of any limit that matters. */
        l->jump_max_counts2[k] = jump < 0 ? -1 : jump >= 32768 ? 32768 * 32768 : jump * jump;
        l->reversal_max_counts[k] =
            (int32_t)(c->max_accel_counts_s2[k] * dt_s * dt_s + c->delta_margin_counts);
    }
    /* Integer bounds (monitor_limits): a limit below zero, or NaN, makes a bound of
     * zero, which no value is below. */
    const float stuck_rate = c->stuck_rate_rad_s;
    l->stuck_rate_bound = stuck_rate >= 0.0f ? abs_bits2(stuck_rate) + 1u : 0u;
    for (unsigned k = 0; k < ACTUATOR_NPOWERED; k++) {
        const float level = c->stall_torque_nm[k];
        l->stall_torque_bound[k] = level >= 0.0f ? abs_bits2(level) : 0u;
    }
    l->residual_max_m_s = c->residual_max_m_s;
    l->saturation_scale = c->saturation_scale;
    l->stuck_steps = steps_of(c->stuck_time_s, dt_s);
    l->stall_steps = steps_of(c->stall_time_s, dt_s);
    l->residual_steps = steps_of(c->residual_time_s, dt_s);
    l->saturation_steps = steps_of(c->saturation_time_s, dt_s);
    l->link_steps = steps_of(c->link_timeout_s, dt_s);
}

/* The slip test of @p x at a pulse that puts its offset at @p offset (monitor_index). */
static bool index_slipped(const struct monitor_index *x, int32_t offset)
{
    /* Both offsets in [0, n): whole counts, exact, |d| < n. */
    const int32_t d = offset - x->offset_counts;
    const uint32_t moved = (uint32_t)(d < 0 ? -d : d);
    return moved - x->slip_low < x->slip_span;
}

/*
 * The index pulse of chain @p i, with the step's @p faults so far: the
 * estimator re-homes on every one, so an offset that moved is a count slip.
 * all_homed follows the homed flags.
 */
static uint32_t index_pulse(struct monitor *m, const struct estimator *est, unsigned i,
                            uint32_t faults)
{
    struct monitor_index *x = &m->index[i];
    const int32_t offset = est->steer_offset_counts[i];
    const bool homed = est->steer_homed[i];
    if ((unsigned)x->homed + (unsigned)homed == 2u) {
        /* Homed before and still (every pulse after the first): the flags stay. */
        if (index_slipped(x, offset)) {
            faults |= MONITOR_FAULT_INDEX;
        }
        x->seen = true;
        x->missing = 0u;
        x->offset_counts = offset;
        return faults;
    }
    if (!x->homed) {
        x->offset_counts = offset;
        if (homed) {
            /* The first pulse homes: its side from this step on. */
            index_watch_unknown(x);
            x->homed = true;
            m->all_homed = m->index[0].homed && m->index[1].homed && m->index[2].homed;
        }
        return faults;
    }
    /* Homed before but no longer (an estimator started anew): the pulse counts, then not. */
    if (index_slipped(x, offset)) {
        faults |= MONITOR_FAULT_INDEX;
    }
    x->seen = true;
    x->missing = 0u;
    x->offset_counts = offset;
    x->homed = false;
    m->all_homed = false;
    return faults;
}

/*
 * The steering count @p count of chain @p x entered its watched window:
 * which side of the index angle it is on now, with a band of twice the
 * tolerance around it (no flicker when the steering rests on the index);
 * a change of side is a pass, and a pass without a pulse is counted.
 */
static uint32_t index_side_event(const struct monitor_config *c, struct monitor_index *x,
                                 int32_t count)
{
    const uint32_t scale = x->count_scale;
    const int8_t side = in_window(count, &x->pos, scale)   ? 1
                        : in_window(count, &x->neg, scale) ? -1
                                                           : 0;
    uint32_t faults = 0u;
    if (side == 0) {
        return 0u; /* in the band: the unknown side's window only */
    }
    if (x->side != 0 && side != x->side) {
        if (!x->seen && ++x->missing >= c->index_missing_max) {
            faults |= MONITOR_FAULT_INDEX;
        }
        x->seen = false;
    }
    x->side = side;
    /* From now on only the other side's window can change it. */
    x->watch = side > 0 ? x->neg : x->pos;
    return faults;
}

uint32_t monitor_estimate(struct monitor *m, const struct monitor_config *c,
                          const struct estimator *est, uint8_t flags, uint8_t index_flags,
                          float dt_s)
{
    struct monitor_limits *l = &m->limits;
    if (dt_s != l->dt_s) {
        make_limits(l, c, dt_s);
    }
    /* Each limit minus what it bounds, or-ed: negative once any value is over its limit. */
    int32_t margin = 0;
    bool still_fast = false;
    for (unsigned k = 0; k < ACTUATOR_NJOINT; k++) {
        /* The estimator's wrap-safe difference of this step's 16-bit counter reading. */
        const int32_t delta = est->delta_counts[k];
        const int32_t last = m->last_delta[k];
        m->last_delta[k] = delta;
        /* |delta| above the limit: its square above the squared limit (one multiply-subtract). */
        margin |= l->jump_max_counts2[k] - delta * delta;
        /* A reversal faster than any motor can brake is a sign flip, not motion: both
         * steps non-zero with different signs, tested in that order since signs that
         * differ are rare. A sudden stop is not tested here: a frozen counter is the
         * stuck check's, a jammed joint the stall check's. */
        if ((delta ^ last) < 0 && delta != 0 && last != 0) {
            const int32_t change = delta - last;
            margin |= l->reversal_max_counts[k] - (change < 0 ? -change : change);
        }
        /* The stuck check's pre-test for monitor_outputs(), here where the count is at
         * hand: a still counter whose fit rate may be above the stuck rate. */
        if (delta == 0) {
            const float fit_rad_s = est->chain_rates[k >> 1][1u + (k & 1u)];
            still_fast |= abs_bits2(fit_rad_s) >= l->stuck_rate_bound;
        }
    }
    m->still_fast = still_fast;
    uint32_t faults = margin < 0 ? MONITOR_FAULT_GLITCH : 0u;
    if ((flags & MONITOR_INPUT_ESTOP) != 0u) {
        faults |= MONITOR_FAULT_ESTOP;
    }
    if ((flags & MONITOR_INPUT_HEARTBEAT) != 0u) {
        m->link_count = 1u; /* armed, no period of silence */
    } else {
        /* persists() on the periods n = link_count - 1, armed only (0 - 1 is above every
         * limit: not armed never counts nor times out). */
        uint32_t n1 = m->link_count;
        if (n1 - 1u < l->link_steps) {
            n1++; /* saturates at the limit: never wraps */
            m->link_count = n1;
        }
        if (n1 > l->link_steps) {
            faults |= MONITOR_FAULT_LINK;
        }
    }
    /* Bits 1, 3, 5: the steering joints' index pulses (rare: one a turn). */
    if ((index_flags & 0x2au) != 0u) {
        for (unsigned i = 0; i < 3; i++) {
            if ((index_flags & (1u << (2u * i + 1u))) != 0u) {
                faults = index_pulse(m, est, i, faults);
            }
        }
    }
    for (unsigned i = 0; i < 3; i++) {
        struct monitor_index *x = &m->index[i];
        const int32_t count = est->steer_count[i];
        if (in_window(count, &x->watch, x->count_scale)) {
            faults |= index_side_event(c, x, count);
        }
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
    const float pose_sum = est->pose[0] + est->pose[1] + est->pose[2];
    /*
     * The residual and the pose in one compare first: pose_sum times 0 is +-0
     * for a finite sum and NaN else, and adding +-0 to a residual that is not
     * NaN leaves how it compares. At most the level, then, the sum is finite
     * and the residual not above its level: the timer stops (most steps);
     * otherwise both tests as they are.
     */
    if (est->residual_m_s + pose_sum * 0.0f <= l->residual_max_m_s) {
        m->residual_steps = 0u;
    } else {
        /* Until every steering angle is known the fit's residual means nothing. */
        if (persists(&m->residual_steps, m->all_homed && est->residual_m_s > l->residual_max_m_s,
                     l->residual_steps)) {
            faults |= MONITOR_FAULT_RESIDUAL;
        }
        if (!fmath_isfinitef(pose_sum)) {
            faults |= MONITOR_FAULT_NAN;
        }
    }
    return faults;
}

/*
 * Whether no stuck or stall condition can hold: every counter that stood
 * still has a fit rate at most the stuck rate (monitor_estimate() found no
 * still_fast), and every |torque| is below its stall level (a NaN is neither:
 * joint_checks() decides).
 */
static bool joints_quiet(const struct monitor *m, const float torque_nm[ACTUATOR_NPOWERED])
{
    const struct monitor_limits *l = &m->limits;
    if (m->still_fast) {
        return false;
    }
    for (unsigned k = 0; k < ACTUATOR_NPOWERED; k++) {
        if (abs_bits2(torque_nm[k]) >= l->stall_torque_bound[k]) {
            return false;
        }
    }
    return true;
}

/* The stuck and stall timers of one step with the motors on and every steering homed. */
static uint32_t joint_checks(struct monitor *m, const struct monitor_config *c,
                             const struct estimator *est, const float torque_nm[ACTUATOR_NPOWERED])
{
    const struct monitor_limits *l = &m->limits;
    uint32_t faults = 0u;
    uint32_t running = 0u;
    for (unsigned k = 0; k < ACTUATOR_NJOINT; k++) {
        /* Still counter while the fit of all six says this joint turns: the wheel
         * (theta_dot) or the steering (phi_dot) rate of its chain. */
        const float fit_rad_s = est->chain_rates[k >> 1][1u + (k & 1u)];
        const bool frozen =
            est->delta_counts[k] == 0 && fmath_absf(fit_rad_s) > c->stuck_rate_rad_s;
        if (persists(&m->stuck_steps[k], frozen, l->stuck_steps)) {
            faults |= MONITOR_FAULT_STUCK;
        }
        running |= m->stuck_steps[k];
    }
    for (unsigned k = 0; k < ACTUATOR_NPOWERED; k++) {
        const bool stalled = fmath_absf(torque_nm[k]) >= c->stall_torque_nm[k] &&
                             fmath_absf(est->joint_rate_rad_s[k]) < c->stall_rate_rad_s;
        if (persists(&m->stall_steps[k], stalled, l->stall_steps)) {
            faults |= MONITOR_FAULT_STALL;
        }
        running |= m->stall_steps[k];
    }
    m->timers_running = running != 0u;
    return faults;
}

uint32_t monitor_outputs(struct monitor *m, const struct monitor_config *c,
                         const struct estimator *est, bool motors_on,
                         const float torque_nm[ACTUATOR_NPOWERED], float output_sum,
                         float limit_scale)
{
    const struct monitor_limits *l = &m->limits;
    uint32_t faults = 0u;
    if (!fmath_isfinitef(output_sum)) {
        faults |= MONITOR_FAULT_NAN;
    }
    if (persists(&m->saturation_steps, limit_scale < l->saturation_scale, l->saturation_steps)) {
        faults |= MONITOR_FAULT_SATURATION;
    }
    if (!motors_on || !m->all_homed) {
        if (m->timers_running) {
            for (unsigned k = 0; k < ACTUATOR_NJOINT; k++) {
                m->stuck_steps[k] = 0u;
            }
            for (unsigned k = 0; k < ACTUATOR_NPOWERED; k++) {
                m->stall_steps[k] = 0u;
            }
            m->timers_running = false;
        }
        return faults;
    }
    /* With no timer running, a step in which every counter moved and every torque is
     * below its stall level can start none: nothing to do (most steps). */
    if (m->timers_running || !joints_quiet(m, torque_nm)) {
        faults |= joint_checks(m, c, est, torque_nm);
    }
    return faults;
}

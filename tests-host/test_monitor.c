/*
 * Fault detection (control/monitor.c): each detector fires on its fault
 * and stays quiet on the motion next to it.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "ctl.h"
#include "monitor.h"

struct fixture {
    struct actuator_params act;
    struct estimator_config est_cfg;
    struct monitor_config cfg;
    struct monitor m;
    struct estimator est;
    uint16_t counts[6];
    uint16_t index_counts[6];    /**< the latches given with the index flags */
    struct trajectory_point ref; /**< the reference monitor_outputs() is given (at rest) */
};

static void make(struct fixture *f)
{
    memset(f, 0, sizeof(*f));
    actuator_params_default(&f->act);
    estimator_configure(&f->est_cfg, &f->act, 700.0f);
    monitor_config_default(&f->cfg, &f->act, &f->est_cfg);
    for (int k = 0; k < 6; k++) {
        f->counts[k] = (uint16_t)(1000u * (unsigned)k);
        f->est.joint[k].last_count = f->counts[k];
    }
    f->est.valid = true;
    f->est.cos_heading = 1.0f; /* heading 0 */
    for (int i = 0; i < 3; i++) {
        f->est.steer_homed[i] = true;
    }
    monitor_init(&f->m, &f->est);
    /* The 1 ms limits, as a step's monitor_estimate() makes them before monitor_outputs(). */
    (void)monitor_estimate(&f->m, &f->cfg, &f->est_cfg, &f->est, 0, 0, f->index_counts, 1e-3f);
}

/* The estimator's count differences of this step (estimator_update()), from f->counts. */
static void take_counts(struct fixture *f)
{
    for (int k = 0; k < 6; k++) {
        f->est.delta_counts[k] =
            (int32_t)(int16_t)(uint16_t)(f->counts[k] - f->est.joint[k].last_count);
        f->est.joint[k].last_count = f->counts[k];
    }
}

/*
 * Whether a slow check's fault found at step @p detect (steps from the start
 * of its condition) is within a round of its time of @p time_steps: a check
 * counts a round when its slot comes, so a condition seen in its slot counts
 * for the round before it (at most a round early), and a counter's stillness
 * is counted in whole rounds (at most a round late).
 */
static bool within_a_round(int detect, int time_steps)
{
    const int round = (int)MONITOR_ROUND_STEPS;
    return detect > time_steps - round && detect < time_steps + round;
}

/* One 1 ms step of the checks before the control law, with @p flags and @p index_flags. */
static uint32_t estimate(struct fixture *f, uint8_t flags, uint8_t index_flags)
{
    take_counts(f);
    return monitor_estimate(&f->m, &f->cfg, &f->est_cfg, &f->est, flags, index_flags,
                            f->index_counts, 1e-3f);
}

/* One 1 ms step with every joint moving @p per_step counts. */
static uint32_t step_inputs(struct fixture *f, int per_step, uint8_t flags)
{
    for (int k = 0; k < 6; k++) {
        f->counts[k] = (uint16_t)(f->counts[k] + per_step);
    }
    return estimate(f, flags, 0);
}

static void fast_steady_motion_and_counter_wrap_are_no_glitch(void **state)
{
    (void)state;
    struct fixture f;
    make(&f);
    /* 300 counts a step (24 rad/s on a drive joint) for 1000 steps: many wraps of 65536. */
    for (int i = 0; i < 1000; i++) {
        assert_int_equal(step_inputs(&f, 300, 0), 0);
    }
    /* Braking hard to a stop and reversing slowly are real motion too. */
    assert_int_equal(step_inputs(&f, 0, 0), 0);
    assert_int_equal(step_inputs(&f, -20, 0), 0);
}

static void a_jump_or_an_instant_reversal_is_a_glitch(void **state)
{
    (void)state;
    struct fixture f;
    make(&f);
    for (int i = 0; i < 10; i++) {
        (void)step_inputs(&f, 300, 0);
    }
    f.counts[0] = (uint16_t)(f.counts[0] + 20000u);
    assert_true((step_inputs(&f, 300, 0) & MONITOR_FAULT_GLITCH) != 0u);
    make(&f);
    for (int i = 0; i < 10; i++) {
        (void)step_inputs(&f, 300, 0);
    }
    assert_true((step_inputs(&f, -300, 0) & MONITOR_FAULT_GLITCH) != 0u); /* a sign flip */
}

static void a_jump_is_a_difference_above_the_limit_of_its_period(void **state)
{
    (void)state;
    struct fixture f;
    make(&f);
    f.cfg.max_rate_counts_s[5] = 4e7f; /* a limit above any 16-bit difference at 2 ms */
    const float dt_s[3] = {1e-4f, 1e-3f, 2e-3f};
    for (int r = 0; r < 3; r++) {
        for (unsigned k = 0; k < 6; k++) {
            const int32_t jump =
                (int32_t)(f.cfg.max_rate_counts_s[k] * dt_s[r] + f.cfg.delta_margin_counts);
            /* Every difference of two 16-bit readings, from rest (no reversal). */
            for (int32_t d = -32768; d <= 32767; d++) {
                memset(f.est.delta_counts, 0, sizeof(f.est.delta_counts));
                memset(f.m.last_delta, 0, sizeof(f.m.last_delta));
                f.est.delta_counts[k] = d;
                const uint32_t faults = monitor_estimate(&f.m, &f.cfg, &f.est_cfg, &f.est, 0, 0,
                                                         f.index_counts, dt_s[r]);
                assert_int_equal((faults & MONITOR_FAULT_GLITCH) != 0u, d > jump || d < -jump);
            }
        }
    }
}

static void link_loss_counts_from_the_last_heartbeat_once_armed(void **state)
{
    (void)state;
    struct fixture f;
    make(&f);
    /* Never armed: silence is no fault. */
    for (int i = 0; i < 500; i++) {
        assert_int_equal(step_inputs(&f, 0, 0), 0);
    }
    assert_int_equal(step_inputs(&f, 0, MONITOR_INPUT_HEARTBEAT), 0);
    int detect = -1;
    for (int i = 1; i <= 200 && detect < 0; i++) {
        if ((step_inputs(&f, 0, 0) & MONITOR_FAULT_LINK) != 0u) {
            detect = i;
        }
    }
    /* The timeout is 100 ms: 100 periods of silence. */
    assert_int_equal(detect, 100);
}

static void a_persistence_timer_saturates_and_never_wraps(void **state)
{
    (void)state;
    struct fixture f;
    make(&f);
    (void)step_inputs(&f, 0, MONITOR_INPUT_HEARTBEAT);
    /* Far beyond the limit the fault stays, and the timer holds at its limit. */
    for (int i = 1; i <= 200000; i++) {
        const uint32_t found = step_inputs(&f, 0, 0);
        if (i >= 100) {
            assert_true((found & MONITOR_FAULT_LINK) != 0u);
        }
    }
    assert_int_equal(f.m.link_count, f.m.limits.link_steps + 1u); /* 1 + the periods */
    /* Even from the largest count a timer can hold. */
    f.m.link_count = UINT32_MAX;
    assert_true((step_inputs(&f, 0, 0) & MONITOR_FAULT_LINK) != 0u);
    assert_int_equal(f.m.link_count, UINT32_MAX);
    /* A heartbeat clears it. */
    assert_int_equal(step_inputs(&f, 0, MONITOR_INPUT_HEARTBEAT), 0);
    assert_int_equal(f.m.link_count, 1u);
}

static void the_times_are_whole_periods_at_every_rate(void **state)
{
    (void)state;
    struct fixture f;
    make(&f);
    const float dt_s[3] = {1e-4f, 5e-4f, 2e-3f};
    const uint32_t stuck[3] = {200u, 40u, 10u};            /* 20 ms */
    const uint32_t saturation[3] = {20000u, 4000u, 1000u}; /* 2 s */
    for (int r = 0; r < 3; r++) {
        (void)monitor_estimate(&f.m, &f.cfg, &f.est_cfg, &f.est, 0, 0, f.index_counts, dt_s[r]);
        assert_int_equal(f.m.limits.stuck_steps, stuck[r]);
        assert_int_equal(f.m.limits.saturation_steps, saturation[r]);
    }
}

/* The estimator's count of the steering angle @p phi_rad of chain 0, [0, counts_per_rev). */
static int32_t count_of(const struct fixture *f, float phi_rad)
{
    const int32_t n = f->est_cfg.counts_per_rev[1];
    int32_t c = (int32_t)floorf(phi_rad / f->est_cfg.rad_per_count[1]) % n;
    return c < 0 ? c + n : c;
}

/* Like make(), with steering 0's index pulse at @p index_rad. */
static void make_index_at(struct fixture *f, float index_rad)
{
    make(f);
    f->est_cfg.steer_index_rad[0] = index_rad;
    f->est.steer_count[0] = count_of(f, index_rad);
    monitor_init(&f->m, &f->est);
}

static void estop_input_is_a_fault_at_once(void **state)
{
    (void)state;
    struct fixture f;
    make(&f);
    assert_int_equal(step_inputs(&f, 10, 0), 0);
    assert_true((step_inputs(&f, 10, MONITOR_INPUT_ESTOP) & MONITOR_FAULT_ESTOP) != 0u);
}

/*
 * The fit's joint rates @p fit of the steps from the next estimate() on, as
 * the estimator gives them to both of a step's checks (monitor_estimate()
 * takes the stuck check's pre-test from them).
 */
static void set_fit(struct fixture *f, const float fit[6])
{
    for (int i = 0; i < 3; i++) {
        f->est.chain_rates[i][1] = fit[2 * i];
        f->est.chain_rates[i][2] = fit[2 * i + 1];
    }
}

/* The checks after the control law: @p fit, the fit's joint rates (set_fit()), NULL with
 * the motors off. */
static uint32_t outputs(struct fixture *f, const float fit[6], const float tau[4], bool finite)
{
    if (fit != NULL) {
        for (int i = 0; i < 3; i++) {
            assert_memory_equal(&f->est.chain_rates[i][1], &fit[2 * i], 2 * sizeof(float));
        }
    }
    return monitor_outputs(&f->m, &f->cfg, &f->est, fit != NULL, tau, finite, 1.0f, &f->ref);
}

static void a_still_counter_the_fit_says_turns_is_stuck_after_its_time(void **state)
{
    (void)state;
    struct fixture f;
    make(&f);
    const float fit[6] = {5.0f, 0, 5.0f, 0, 5.0f, 0};
    const float tau[4] = {0, 0, 0, 0};
    set_fit(&f, fit);
    int detect = -1;
    for (int i = 1; i <= 100 && detect < 0; i++) {
        for (int k = 1; k < 6; k++) {
            f.counts[k] = (uint16_t)(f.counts[k] + 60);
        }
        (void)estimate(&f, 0, 0); /* joint 0 never moves */
        if ((outputs(&f, fit, tau, true) & MONITOR_FAULT_STUCK) != 0u) {
            detect = i;
        }
    }
    assert_true(within_a_round(detect, 20)); /* stuck_time_s = 20 ms */
    /* The motors off (no fit passed): never stuck. */
    make(&f);
    for (int i = 0; i < 100; i++) {
        (void)estimate(&f, 0, 0);
        assert_int_equal(outputs(&f, NULL, tau, true), 0);
    }
    /* Nor before every steering angle is known. */
    f.est.steer_homed[1] = false;
    monitor_init(&f.m, &f.est);
    set_fit(&f, fit);
    for (int i = 0; i < 100; i++) {
        (void)estimate(&f, 0, 0);
        assert_int_equal(outputs(&f, fit, tau, true), 0);
    }
}

static void hard_torque_without_motion_is_a_stall(void **state)
{
    (void)state;
    struct fixture f;
    make(&f);
    const float fit[6] = {0, 0, 0, 0, 0, 0};
    float tau[4] = {0.9f * f.act.drive_torque_max_nm, 0, 0, 0};
    /* The reference moves along drive 1's wheel: 0.1 m/s on a wheel of 25 mm, 4 rad/s;
     * the platform at half of it (not held: an obstacle's, below). */
    f.ref.vel[1] = 0.1f;
    f.est.nu[1] = 0.05f;
    f.est.geom.g_theta[0][1] = 40.0f;
    int detect = -1;
    for (int i = 1; i <= 300 && detect < 0; i++) {
        (void)estimate(&f, 0, 0);
        if ((outputs(&f, fit, tau, true) & MONITOR_FAULT_STALL) != 0u) {
            detect = i;
        }
    }
    const int stall_steps = (int)(f.cfg.stall_time_s * 1e3f + 0.5f);
    assert_true(within_a_round(detect, stall_steps));
    /* The platform held: the obstacle check's, no stall. */
    make(&f);
    f.ref.vel[1] = 0.1f;
    f.est.geom.g_theta[0][1] = 40.0f;
    for (int i = 0; i < 300; i++) {
        (void)estimate(&f, 0, 0);
        assert_int_equal(outputs(&f, fit, tau, true) & MONITOR_FAULT_STALL, 0);
    }
    /* The same torque with the reference across the wheel (it need not roll): no stall. */
    make(&f);
    f.ref.vel[0] = 0.1f;
    f.est.nu[0] = 0.05f;
    f.est.geom.g_theta[0][1] = 40.0f;
    for (int i = 0; i < 300; i++) {
        (void)estimate(&f, 0, 0);
        assert_int_equal(outputs(&f, fit, tau, true) & MONITOR_FAULT_STALL, 0);
    }
    /* The same torque with the joint turning: no stall. */
    make(&f);
    f.ref.vel[1] = 0.1f;
    f.est.nu[1] = 0.1f;
    f.est.geom.g_theta[0][1] = 40.0f;
    f.est.joint_rate_rad_s[0] = 2.0f;
    for (int i = 0; i < 300; i++) {
        (void)estimate(&f, 0, 0);
        assert_int_equal(outputs(&f, fit, tau, true) & MONITOR_FAULT_STALL, 0);
    }
}

/* A step in which joints 1 to 5 move 60 counts and joint 0 @p joint0 counts. */
static uint32_t estimate_moving(struct fixture *f, unsigned joint0)
{
    f->counts[0] = (uint16_t)(f->counts[0] + joint0);
    for (int k = 1; k < 6; k++) {
        f->counts[k] = (uint16_t)(f->counts[k] + 60u);
    }
    return estimate(f, 0, 0);
}

static void a_stuck_or_stall_timer_starts_again_after_its_condition_breaks(void **state)
{
    (void)state;
    struct fixture f;
    make(&f);
    const float fit[6] = {5.0f, 0, 5.0f, 0, 5.0f, 0};
    const float tau[4] = {0, 0, 0, 0};
    set_fit(&f, fit);
    /* Joint 0 still for 15 steps, one step of motion, then still again: 20 more. */
    for (int i = 0; i < 15; i++) {
        (void)estimate_moving(&f, 0u);
        assert_int_equal(outputs(&f, fit, tau, true), 0);
    }
    (void)estimate_moving(&f, 5u);
    assert_int_equal(outputs(&f, fit, tau, true), 0);
    int detect = -1;
    for (int i = 1; i <= 100 && detect < 0; i++) {
        (void)estimate_moving(&f, 0u);
        if ((outputs(&f, fit, tau, true) & MONITOR_FAULT_STUCK) != 0u) {
            detect = i;
        }
    }
    assert_true(within_a_round(detect, 20));
    /* The motors off for a round clears it too: 20 more from their start. */
    make(&f);
    set_fit(&f, fit);
    for (int i = 0; i < 15; i++) {
        (void)estimate_moving(&f, 0u);
        assert_int_equal(outputs(&f, fit, tau, true), 0);
    }
    for (unsigned i = 0; i < MONITOR_ROUND_STEPS; i++) {
        (void)estimate_moving(&f, 0u);
        assert_int_equal(outputs(&f, NULL, tau, true), 0);
    }
    detect = -1;
    for (int i = 1; i <= 100 && detect < 0; i++) {
        (void)estimate_moving(&f, 0u);
        if ((outputs(&f, fit, tau, true) & MONITOR_FAULT_STUCK) != 0u) {
            detect = i;
        }
    }
    assert_true(within_a_round(detect, 20));
    /* A stall: half its time at the level, a round below it, then its whole time to the
     * fault. */
    make(&f);
    const int stall_steps = (int)(f.cfg.stall_time_s * 1e3f + 0.5f);
    const float still[6] = {0, 0, 0, 0, 0, 0};
    float hard[4] = {0, 0, 0, f.cfg.stall_torque_nm[3]}; /* at the level: counts */
    for (int i = 0; i < stall_steps / 2; i++) {
        (void)estimate(&f, 0, 0);
        assert_int_equal(outputs(&f, still, hard, true), 0);
    }
    float below[4] = {0, 0, 0, -nextafterf(f.cfg.stall_torque_nm[3], 0.0f)};
    for (unsigned i = 0; i < MONITOR_ROUND_STEPS; i++) {
        (void)estimate(&f, 0, 0);
        assert_int_equal(outputs(&f, still, below, true), 0);
    }
    detect = -1;
    for (int i = 1; i <= 300 && detect < 0; i++) {
        (void)estimate(&f, 0, 0);
        if ((outputs(&f, still, hard, true) & MONITOR_FAULT_STALL) != 0u) {
            detect = i;
        }
    }
    assert_true(within_a_round(detect, stall_steps));
}

static void a_still_counter_at_the_stuck_rate_or_a_nan_torque_is_no_fault(void **state)
{
    (void)state;
    struct fixture f;
    make(&f);
    /* The fit exactly at the stuck rate is not faster than it; a NaN rate never is. */
    const float at_rate[6] = {f.cfg.stuck_rate_rad_s, -f.cfg.stuck_rate_rad_s, NAN, 0, 0, 0};
    const float nan_tau[4] = {NAN, 0, 0, 0};
    set_fit(&f, at_rate);
    for (int i = 0; i < 100; i++) {
        (void)estimate(&f, 0, 0);
        assert_int_equal(outputs(&f, at_rate, nan_tau, true), 0);
    }
    for (int k = 0; k < 6; k++) {
        assert_int_equal(f.m.stuck_steps[k], 0u);
    }
    /* Just above the rate: stuck (within its time and a round). */
    const float above[6] = {nextafterf(f.cfg.stuck_rate_rad_s, 1.0f), 0, 0, 0, 0, 0};
    uint32_t found = 0u;
    set_fit(&f, above);
    for (unsigned i = 0; i < 20u + MONITOR_ROUND_STEPS; i++) {
        (void)estimate(&f, 0, 0);
        found = outputs(&f, above, nan_tau, true);
    }
    assert_true((found & MONITOR_FAULT_STUCK) != 0u);
}

static void nan_anywhere_is_a_fault(void **state)
{
    (void)state;
    struct fixture f;
    make(&f);
    const float tau[4] = {0, 0, 0, 0};
    assert_true((outputs(&f, NULL, tau, false) & MONITOR_FAULT_NAN) != 0u);
    /* A non-finite fit is the estimator's valid flag (nu stays finite: zero). */
    f.est.pose[0] = NAN;
    assert_true((estimate(&f, 0, 0) & MONITOR_FAULT_NAN) != 0u);
    f.est.pose[0] = 0.0f;
    f.est.pose[2] = -INFINITY;
    assert_true((estimate(&f, 0, 0) & MONITOR_FAULT_NAN) != 0u);
    f.est.pose[2] = 0.0f;
    f.est.valid = false;
    assert_true((estimate(&f, 0, 0) & MONITOR_FAULT_NAN) != 0u);
}

static void residual_must_persist_and_counts_only_when_homed(void **state)
{
    (void)state;
    struct fixture f;
    make(&f);
    f.est.residual_m_s = 0.2f;
    int detect = -1;
    for (int i = 1; i <= 100 && detect < 0; i++) {
        if ((estimate(&f, 0, 0) & MONITOR_FAULT_RESIDUAL) != 0u) {
            detect = i;
        }
    }
    assert_true(within_a_round(detect, 50)); /* residual_time_s = 50 ms */
    make(&f);
    f.est.residual_m_s = 0.2f;
    f.est.steer_homed[2] = false;
    monitor_init(&f.m, &f.est);
    for (int i = 0; i < 100; i++) {
        assert_int_equal(estimate(&f, 0, 0), 0);
    }
    /* Homed by its index pulse: from then on it counts. */
    f.est.steer_homed[2] = true;
    (void)estimate(&f, 0, 1u << 5);
    detect = -1;
    for (int i = 1; i <= 100 && detect < 0; i++) {
        if ((estimate(&f, 0, 0) & MONITOR_FAULT_RESIDUAL) != 0u) {
            detect = i;
        }
    }
    assert_true(within_a_round(detect + 1, 50)); /* the index step counted too */
    /* A NaN pose neither stops the residual timer nor hides it, a NaN residual is not
     * above the level, and at the level is not above it either. */
    make(&f);
    f.est.residual_m_s = 0.2f;
    f.est.pose[1] = NAN;
    for (unsigned i = 1; i <= 50u - MONITOR_ROUND_STEPS; i++) {
        assert_int_equal(estimate(&f, 0, 0), MONITOR_FAULT_NAN);
    }
    f.est.pose[1] = 0.0f;
    uint32_t found = 0u;
    for (unsigned i = 0; i < MONITOR_ROUND_STEPS; i++) {
        found |= estimate(&f, 0, 0);
    }
    assert_int_equal(found, MONITOR_FAULT_RESIDUAL); /* within its 50 periods */
    f.est.residual_m_s = NAN;
    for (unsigned i = 0; i < MONITOR_ROUND_STEPS; i++) {
        assert_int_equal(estimate(&f, 0, 0), 0);
    }
    assert_int_equal(f.m.residual_steps, 0u);
    f.est.residual_m_s = f.cfg.residual_max_m_s;
    for (unsigned i = 0; i < MONITOR_ROUND_STEPS; i++) {
        assert_int_equal(estimate(&f, 0, 0), 0);
    }
    assert_int_equal(f.m.residual_steps, 0u);
}

/* Swing steering 0 through @p index_rad with amplitude 0.5 rad; the passes until a fault. */
static int passes_until_index_fault(struct fixture *f, float index_rad)
{
    int passes = 0;
    float rel_before = 0.0f;
    for (int i = 0; i < 4000; i++) {
        const float rel = 0.5f * sinf(0.005f * (float)i); /* swings through the index */
        if ((rel_before < 0.0f) != (rel < 0.0f)) {
            passes++;
        }
        rel_before = rel;
        f->est.steer_count[0] = count_of(f, index_rad + rel); /* across the count's wrap too */
        if ((estimate(f, 0, 0) & MONITOR_FAULT_INDEX) != 0u) {
            return passes;
        }
    }
    return -1;
}

static void an_index_off_its_angle_or_missing_twice_is_a_fault(void **state)
{
    (void)state;
    struct fixture f;
    make(&f);
    const int32_t off[3] = {100, 100, 100};
    memcpy(f.est.steer_offset_counts, off, sizeof(off));
    monitor_init(&f.m, &f.est);
    /* The index where the count puts it (offset unchanged): fine. */
    assert_int_equal(estimate(&f, 0, 1u << 1), 0);
    /* Ten degrees off: a slipped count. */
    f.est.steer_offset_counts[0] = 100 + (int32_t)(0.17f / f.est_cfg.rad_per_count[1]);
    assert_true((estimate(&f, 0, 1u << 1) & MONITOR_FAULT_INDEX) != 0u);
    /* Two degrees is within the tolerance, also across the wrap of the offset. */
    make(&f);
    f.est.steer_offset_counts[1] = 5;
    monitor_init(&f.m, &f.est);
    f.est.steer_offset_counts[1] = f.est_cfg.counts_per_rev[3] - 5;
    assert_int_equal(estimate(&f, 0, 1u << 3), 0);
    /* The first pulse homes: no offset to compare with. */
    make(&f);
    f.est.steer_homed[2] = false;
    monitor_init(&f.m, &f.est);
    f.est.steer_homed[2] = true;
    f.est.steer_offset_counts[2] = 12345;
    assert_int_equal(estimate(&f, 0, 1u << 5), 0);
    assert_int_equal(estimate(&f, 0, 1u << 5), 0);
    /* Passing the index angle back and forth without a pulse: the second pass, also
     * across the count's wrap (at angle 0). */
    make(&f);
    assert_int_equal(passes_until_index_fault(&f, 0.0f), 2);
    /* The same with the index next to the +-pi seam of the steering angle. */
    make_index_at(&f, 3.0f);
    assert_int_equal(passes_until_index_fault(&f, 3.0f), 2);
    /* A pulse at each pass: no fault. */
    make(&f);
    float phi_before = 0.0f;
    for (int i = 0; i < 4000; i++) {
        const float phi = 0.5f * sinf(0.005f * (float)i);
        const bool pulse = (phi_before < 0.0f) != (phi < 0.0f);
        phi_before = phi;
        f.est.steer_count[0] = count_of(&f, phi);
        assert_int_equal(estimate(&f, 0, pulse ? 1u << 1 : 0u), 0);
    }
    /* Not homed: no side, no passes. */
    make(&f);
    f.est.steer_homed[0] = false;
    monitor_init(&f.m, &f.est);
    assert_int_equal(passes_until_index_fault(&f, 0.0f), -1);
}

/*
 * The index watch finds one chain's side a step, in turn: a steering turning
 * at its fastest (30 rad/s at the slowest rate, 2 ms: 0.06 rad a step) has
 * every side seen. With a pulse at each crossing of the index no fault; with
 * none the second change of side (at the index, then at the far side) is one.
 */
static void a_steering_turning_at_its_fastest_has_every_side_seen(void **state)
{
    (void)state;
    struct fixture f;
    const float step_rad = 30.0f * 2e-3f;
    for (int pulses = 0; pulses < 2; pulses++) {
        make(&f);
        int fault_step = -1;
        for (int i = 0; i < 1000 && fault_step < 0; i++) {
            const float phi = -0.5f + step_rad * (float)i;
            const float before = remainderf(phi - step_rad, 6.2831853f);
            const float now = remainderf(phi, 6.2831853f);
            const bool crossed = before < 0.0f && now >= 0.0f;
            f.est.steer_count[0] = count_of(&f, phi);
            if ((estimate(&f, 0, pulses != 0 && crossed ? 1u << 1 : 0u) & MONITOR_FAULT_INDEX) !=
                0u) {
                fault_step = i;
            }
        }
        if (pulses != 0) {
            assert_int_equal(fault_step, -1);
        } else {
            /* From -0.5 rad past the index and round to 1 rad short of it again. */
            const int far_side = (int)((6.2831853f - 1.0f + 0.5f) / step_rad);
            assert_true(fault_step >= far_side - 1 && fault_step <= far_side + 3);
        }
    }
}

static void a_fault_stops_the_controller_and_latches_until_cleared(void **state)
{
    (void)state;
    struct robot_params robot;
    robot_params_default(&robot);
    struct actuator_params act;
    actuator_params_default(&act);
    static struct ctl_config cfg;
    assert_true(ctl_config_default(&cfg, &robot, &act, true));
    static struct ctl ctl;
    const uint16_t counts[6] = {0, 0, 0, 0, 0, 0};
    const float pose[3] = {0, 0, 0};
    const float phi[3] = {1.5707964f, 1.5707964f, 1.5707964f};
    ctl_init(&ctl, &cfg, counts, pose, phi);
    struct ctl_inputs in;
    memset(&in, 0, sizeof(in));
    in.command.seq = 1;
    in.command.kind = CTL_CMD_HOLD;
    struct ctl_outputs out;
    ctl_step(&ctl, &in, 1e-3f, &out);
    assert_int_equal(out.mode, CTL_MODE_HOLD);
    in.flags = MONITOR_INPUT_ESTOP;
    ctl_step(&ctl, &in, 1e-3f, &out);
    assert_int_equal(out.mode, CTL_MODE_IDLE);
    assert_true((out.faults & MONITOR_FAULT_ESTOP) != 0u);
    for (int k = 0; k < 4; k++) {
        assert_float_equal(out.duty[k], 0.0f, 0.0f);
    }
    /* Motion refused while latched; the clear works once the input is released. */
    in.flags = 0;
    in.command.seq = 2;
    ctl_step(&ctl, &in, 1e-3f, &out);
    assert_int_equal(out.command_status, CTL_COMMAND_REJECTED_MODE);
    in.command.seq = 3;
    in.command.kind = CTL_CMD_CLEAR_FAULT;
    ctl_step(&ctl, &in, 1e-3f, &out);
    assert_int_equal(out.faults, 0u);
    in.command.seq = 4;
    in.command.kind = CTL_CMD_HOLD;
    ctl_step(&ctl, &in, 1e-3f, &out);
    assert_int_equal(out.mode, CTL_MODE_HOLD);
}

/* xorshift32: a fixed sequence of test values. */
static uint32_t next_value(uint32_t *x)
{
    *x ^= *x << 13;
    *x ^= *x >> 17;
    *x ^= *x << 5;
    return *x;
}

/* The whole-count tolerance of @p tol as docs/safety.md defines the slip: counts above it. */
static int64_t tolerance_whole(float tol)
{
    if (tol != tol || tol >= 2147483520.0f) {
        return INT32_MAX;
    }
    return tol < 0.0f ? -1 : (int64_t)tol;
}

static void an_index_pulse_is_a_slip_where_the_offset_moved_more_than_the_tolerance(void **state)
{
    (void)state;
    struct fixture f;
    make(&f);
    const int32_t turns[6] = {f.est_cfg.counts_per_rev[1], 100, 8, 7, 2, 1};
    uint32_t seed = 99u;
    for (int t = 0; t < 6; t++) {
        const int32_t n = turns[t];
        const float half = 0.5f * (float)n;
        const float tols[14] = {-1.0f,    -0.5f,       0.0f,        0.5f, 1.0f,
                                2.9f,     half - 1.0f, half - 0.5f, half, half + 0.5f,
                                (float)n, 1e12f,       (float)NAN,  35.0f};
        for (int j = 0; j < 14; j++) {
            make(&f);
            f.cfg.index_tolerance_counts = tols[j];
            for (unsigned i = 0; i < 3; i++) {
                f.est_cfg.counts_per_rev[2u * i + 1u] = n;
                f.est_cfg.rad_per_count[2u * i + 1u] = 6.2831853f / (float)n;
            }
            const int64_t tol = tolerance_whole(tols[j]);
            const int pairs = n <= 8 ? n * n : 400;
            for (int p = 0; p < pairs; p++) {
                const unsigned i = (unsigned)p % 3u;
                const int32_t before = n <= 8 ? p / n : (int32_t)(next_value(&seed) % (uint32_t)n);
                int32_t after = n <= 8 ? p % n : (int32_t)(next_value(&seed) % (uint32_t)n);
                if (n > 8 && p % 4 == 0) {
                    /* Near the tolerance either way, and across the offset's wrap. */
                    const int32_t near = (int32_t)(next_value(&seed) % 5u) - 2 +
                                         (int32_t)(tol < 0   ? 0
                                                   : tol > n ? n
                                                             : tol);
                    after =
                        (int32_t)(((int64_t)before + (p % 8 == 0 ? near : -near) + 2 * (int64_t)n) %
                                  n);
                }
                f.est.steer_offset_counts[i] = before;
                monitor_init(&f.m, &f.est);
                f.est.steer_offset_counts[i] = after;
                const uint32_t faults = estimate(&f, 0, (uint8_t)(1u << (2u * i + 1u)));
                int64_t moved = after - before;
                moved = moved < 0 ? -moved : moved;
                moved = n - moved < moved ? n - moved : moved;
                assert_int_equal((faults & MONITOR_FAULT_INDEX) != 0u, moved > tol);
                assert_int_equal(f.m.index[i].offset_counts, after);
                assert_true(f.m.index[i].seen);
                assert_int_equal(f.m.index[i].missing, 0);
                assert_true(f.m.index[i].homed);
                assert_true(f.m.all_homed);
            }
        }
    }
}

/* The monitor's index state of one chain as the pulses leave it (no side events). */
struct index_model {
    int32_t offset;
    bool homed, seen, side_reset;
    uint8_t missing;
};

static void the_homed_flags_and_all_homed_follow_the_estimator_at_each_pulse(void **state)
{
    (void)state;
    struct fixture f;
    uint32_t seed = 7u;
    for (int run = 0; run < 200; run++) {
        make(&f);
        struct index_model ref[3];
        for (unsigned i = 0; i < 3; i++) {
            f.est.steer_homed[i] = (next_value(&seed) & 1u) != 0u;
            f.est.steer_offset_counts[i] = (int32_t)(next_value(&seed) % 1000u);
            /* Far from the index angle: no side event. */
            f.est_cfg.steer_index_rad[i] = 0.0f;
            f.est.steer_count[i] = count_of(&f, 3.0f);
            ref[i] = (struct index_model){f.est.steer_offset_counts[i], f.est.steer_homed[i], false,
                                          false, 0u};
        }
        monitor_init(&f.m, &f.est);
        for (int step = 0; step < 30; step++) {
            const uint32_t r = next_value(&seed);
            const uint8_t index_flags = (uint8_t)(r & 0x3fu);
            for (unsigned i = 0; i < 3; i++) {
                if ((index_flags & (1u << (2u * i + 1u))) == 0u) {
                    continue;
                }
                /* Mostly homed by the pulse; at times not (an estimator started anew). */
                f.est.steer_homed[i] = ((r >> (8u + i)) & 7u) != 0u;
                f.est.steer_offset_counts[i] =
                    ((r >> 16) & 1u) != 0u ? ref[i].offset : (int32_t)(next_value(&seed) % 1000u);
            }
            uint32_t want = 0u;
            for (unsigned i = 0; i < 3; i++) {
                if ((index_flags & (1u << (2u * i + 1u))) == 0u) {
                    continue;
                }
                struct index_model *x = &ref[i];
                if (x->homed) {
                    int32_t moved = f.est.steer_offset_counts[i] - x->offset;
                    moved = moved < 0 ? -moved : moved;
                    const int32_t around = f.est_cfg.counts_per_rev[2u * i + 1u] - moved;
                    moved = around < moved ? around : moved;
                    if ((float)moved > f.cfg.index_tolerance_counts) {
                        want |= MONITOR_FAULT_INDEX;
                    }
                    x->seen = true;
                    x->missing = 0u;
                } else if (f.est.steer_homed[i]) {
                    x->side_reset = true;
                }
                x->offset = f.est.steer_offset_counts[i];
                x->homed = f.est.steer_homed[i];
            }
            const uint32_t faults = estimate(&f, 0, index_flags);
            assert_int_equal(faults & MONITOR_FAULT_INDEX, want);
            for (unsigned i = 0; i < 3; i++) {
                const struct monitor_index *x = &f.m.index[i];
                assert_int_equal(x->offset_counts, ref[i].offset);
                assert_int_equal(x->homed, ref[i].homed);
                assert_int_equal(x->seen, ref[i].seen);
                assert_int_equal(x->missing, ref[i].missing);
                if (ref[i].side_reset) {
                    assert_int_equal(x->side, 0);
                    ref[i].side_reset = false;
                }
            }
            assert_int_equal(f.m.all_homed, ref[0].homed && ref[1].homed && ref[2].homed);
        }
    }
}

/* One 1 ms step of both halves with the motors on, all steering homed, no torque. */
static uint32_t step_both(struct fixture *f, uint8_t index_flags)
{
    const float fit[6] = {0, 0, 0, 0, 0, 0};
    const float tau[4] = {0, 0, 0, 0};
    set_fit(f, fit);
    const uint32_t early = estimate(f, 0, index_flags);
    f->m.on_path = true; /* as ctl.c sets it for a path */
    return early | outputs(f, fit, tau, true);
}

static void every_counter_still_while_the_reference_moves_is_frozen(void **state)
{
    (void)state;
    struct fixture f;
    make(&f);
    f.ref.vel[1] = 0.1f; /* the reference moves at 0.1 m/s */
    int detect = -1;
    for (int i = 1; i <= 200 && detect < 0; i++) {
        if ((step_both(&f, 0) & MONITOR_FAULT_FROZEN) != 0u) {
            detect = i;
        }
    }
    /* stuck_time_s, and up to a round more: the six checks of a round see the stillness */
    const int frozen_steps = (int)(f.cfg.stuck_time_s * 1e3f + 0.5f);
    assert_true(detect > frozen_steps - (int)MONITOR_ROUND_STEPS &&
                detect <= frozen_steps + 2 * (int)MONITOR_ROUND_STEPS);
    /* One counter moving a count a round: no fault. */
    make(&f);
    f.ref.vel[1] = 0.1f;
    for (int i = 1; i <= 200; i++) {
        if (i % (int)MONITOR_ROUND_STEPS == 0) {
            f.counts[4]++;
        }
        assert_int_equal(step_both(&f, 0) & MONITOR_FAULT_FROZEN, 0);
    }
    /* Every counter still with the reference slower than the limit: at rest, no fault. */
    make(&f);
    f.ref.vel[0] = 0.5f * f.cfg.moving_speed_m_s;
    f.ref.vel[2] = 0.5f * f.cfg.moving_rate_rad_s;
    for (int i = 1; i <= 200; i++) {
        assert_int_equal(step_both(&f, 0), 0);
    }
}

/* A pulse of drive joint @p k latching @p latch, then a round: the faults of the round. */
static uint32_t drive_pulse_round(struct fixture *f, unsigned k, uint16_t latch)
{
    f->index_counts[k] = latch;
    uint32_t faults = step_both(f, (uint8_t)(1u << k));
    for (unsigned i = 1; i < MONITOR_ROUND_STEPS; i++) {
        faults |= step_both(f, 0);
    }
    return faults;
}

static void a_drive_index_off_a_whole_turn_of_counts_is_a_count_loss(void **state)
{
    (void)state;
    struct fixture f;
    make(&f);
    const int32_t n = f.cfg.drive_index_counts;
    const int32_t tol = f.cfg.drive_index_tolerance;
    assert_int_equal(n, (int32_t)f.act.counts_per_motor_rev);
    /* Drive 2 (joint 2): a turn forward, a turn back, the same index again, two and three
     * turns in a round, at the tolerance: no fault; the latch wraps at 65536. */
    const int32_t fine[] = {n, -n, 0, 2 * n, -3 * n, n + tol, -n - tol, n - tol, tol, -tol};
    uint16_t latch = 65000u;
    assert_int_equal(drive_pulse_round(&f, 2, latch), 0); /* the first: nothing to compare */
    for (size_t i = 0; i < sizeof(fine) / sizeof(fine[0]); i++) {
        latch = (uint16_t)(latch + (uint16_t)fine[i]);
        assert_int_equal(drive_pulse_round(&f, 2, latch), 0);
    }
    /* A turn one count more than the tolerance short. */
    latch = (uint16_t)(latch + (uint16_t)(n - tol - 1));
    assert_int_equal(drive_pulse_round(&f, 2, latch), MONITOR_FAULT_COUNT);
    /* Drive 1 (joint 0) and drive 3 (joint 4), 1 % short: 41 counts of 4096, and a pulse
     * that came between two checks is compared at the next. */
    for (unsigned k = 0; k < 6; k += 4) {
        make(&f);
        assert_int_equal(drive_pulse_round(&f, k, 100u), 0);
        assert_int_equal(drive_pulse_round(&f, k, (uint16_t)(100 + n)), 0);
        f.index_counts[k] = (uint16_t)(100 + 2 * n);
        assert_int_equal(step_both(&f, (uint8_t)(1u << k)) & MONITOR_FAULT_COUNT, 0);
        assert_int_equal(drive_pulse_round(&f, k, (uint16_t)(100 + 3 * n - 41)),
                         MONITOR_FAULT_COUNT);
    }
}

static void the_pose_off_the_reference_for_its_time_is_a_following_error(void **state)
{
    (void)state;
    struct fixture f;
    const int following_steps = (int)(0.1f * 1e3f + 0.5f);
    /* Position (norm of x and y) just over, heading just over (either side of pi). */
    const float off[][3] = {{0.015f, 0.0141f, 0.0f},
                            {0.0f, 0.0f, 0.051f},
                            {0.0f, 0.0f, -0.051f},
                            {0.0f, 0.0f, 6.2f}}; /* -pi+... against pi-...: 0.083 rad */
    for (size_t c = 0; c < sizeof(off) / sizeof(off[0]); c++) {
        make(&f);
        assert_float_equal(f.cfg.following_time_s, 0.1f, 0.0f);
        f.ref.pose[0] = off[c][0];
        f.ref.pose[1] = off[c][1];
        f.ref.pose[2] = c == 3 ? 3.1f : off[c][2];
        f.est.pose[2] = c == 3 ? -3.1f : 0.0f;
        int detect = -1;
        for (int i = 1; i <= 300 && detect < 0; i++) {
            if ((step_both(&f, 0) & MONITOR_FAULT_FOLLOWING) != 0u) {
                detect = i;
            }
        }
        assert_true(within_a_round(detect, following_steps));
    }
    /* Just within: 0.02 m as 0.012, 0.016; 0.049 rad; across pi 0.049 rad. */
    const float within[][4] = {
        {0.012f, 0.0159f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.049f, 0.0f}, {0.0f, 0.0f, 3.1166f, -3.1416f}};
    for (size_t c = 0; c < sizeof(within) / sizeof(within[0]); c++) {
        make(&f);
        f.ref.pose[0] = within[c][0];
        f.ref.pose[1] = within[c][1];
        f.ref.pose[2] = within[c][2];
        f.est.pose[2] = within[c][3];
        for (int i = 1; i <= 300; i++) {
            assert_int_equal(step_both(&f, 0), 0);
        }
    }
    /* Off, but not on a path (the velocity mode), or a steering not homed: no fault. */
    make(&f);
    f.ref.pose[0] = 0.1f;
    const float fit[6] = {0, 0, 0, 0, 0, 0};
    const float tau[4] = {0, 0, 0, 0};
    for (int i = 1; i <= 300; i++) {
        (void)estimate(&f, 0, 0);
        assert_int_equal(outputs(&f, fit, tau, true), 0);
    }
    make(&f);
    f.ref.pose[0] = 0.1f;
    f.est.steer_homed[1] = false;
    f.m.index[1].homed = false;
    f.m.all_homed = false;
    for (int i = 1; i <= 300; i++) {
        assert_int_equal(step_both(&f, 0), 0);
    }
}

static void the_platform_standing_while_the_reference_moves_is_an_obstacle(void **state)
{
    (void)state;
    struct fixture f;
    make(&f);
    /* At 0.1 m/s: held below a quarter of it plus the margin. */
    const float limit = 0.25f * 0.1f + f.cfg.obstacle_speed_m_s;
    f.ref.vel[0] = 0.1f;
    f.est.nu[0] = 0.9f * limit;
    int detect = -1;
    for (int i = 1; i <= 300 && detect < 0; i++) {
        f.counts[0]++; /* the counters move a little (a spring): not frozen */
        if ((step_both(&f, 0) & MONITOR_FAULT_OBSTACLE) != 0u) {
            detect = i;
        }
    }
    assert_true(within_a_round(detect, (int)(f.cfg.obstacle_time_s * 1e3f + 0.5f)));
    /* Turning faster than the margin, though the reference does not: it moves, no fault. */
    make(&f);
    f.ref.vel[0] = 0.1f;
    f.est.nu[2] = 1.1f * f.cfg.obstacle_rate_rad_s;
    for (int i = 1; i <= 300; i++) {
        f.counts[0]++;
        assert_int_equal(step_both(&f, 0), 0);
    }
    /* Moving at more than the limit, or a reference at rest: no fault. */
    make(&f);
    f.ref.vel[0] = 0.1f;
    f.est.nu[0] = 1.1f * limit;
    for (int i = 1; i <= 300; i++) {
        f.counts[0]++;
        assert_int_equal(step_both(&f, 0), 0);
    }
    make(&f);
    for (int i = 1; i <= 300; i++) {
        f.counts[0]++;
        assert_int_equal(step_both(&f, 0), 0);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(fast_steady_motion_and_counter_wrap_are_no_glitch),
        cmocka_unit_test(a_jump_or_an_instant_reversal_is_a_glitch),
        cmocka_unit_test(a_jump_is_a_difference_above_the_limit_of_its_period),
        cmocka_unit_test(link_loss_counts_from_the_last_heartbeat_once_armed),
        cmocka_unit_test(a_persistence_timer_saturates_and_never_wraps),
        cmocka_unit_test(the_times_are_whole_periods_at_every_rate),
        cmocka_unit_test(estop_input_is_a_fault_at_once),
        cmocka_unit_test(a_still_counter_the_fit_says_turns_is_stuck_after_its_time),
        cmocka_unit_test(hard_torque_without_motion_is_a_stall),
        cmocka_unit_test(a_stuck_or_stall_timer_starts_again_after_its_condition_breaks),
        cmocka_unit_test(a_still_counter_at_the_stuck_rate_or_a_nan_torque_is_no_fault),
        cmocka_unit_test(nan_anywhere_is_a_fault),
        cmocka_unit_test(residual_must_persist_and_counts_only_when_homed),
        cmocka_unit_test(an_index_off_its_angle_or_missing_twice_is_a_fault),
        cmocka_unit_test(a_steering_turning_at_its_fastest_has_every_side_seen),
        cmocka_unit_test(a_fault_stops_the_controller_and_latches_until_cleared),
        cmocka_unit_test(an_index_pulse_is_a_slip_where_the_offset_moved_more_than_the_tolerance),
        cmocka_unit_test(the_homed_flags_and_all_homed_follow_the_estimator_at_each_pulse),
        cmocka_unit_test(every_counter_still_while_the_reference_moves_is_frozen),
        cmocka_unit_test(a_drive_index_off_a_whole_turn_of_counts_is_a_count_loss),
        cmocka_unit_test(the_pose_off_the_reference_for_its_time_is_a_following_error),
        cmocka_unit_test(the_platform_standing_while_the_reference_moves_is_an_obstacle),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

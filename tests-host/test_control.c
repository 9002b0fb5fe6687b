/*
 * control/: estimator (simulated encoders with wrap, reversal and index),
 * trajectories, the motor model, commands and limits of the control step.
 */
#include <float.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "actuator.h"
#include "ctl.h"
#include "distribution.h"
#include "estimator.h"
#include "rng.h"
#include "trajectory.h"

/* A simulated encoder: 16-bit counter of floor(motor angle * counts per rad). */
static uint16_t encoder_count(double joint_rad, double gear, double counts_per_motor_rev,
                              uint16_t offset)
{
    const double c = floor(joint_rad * gear * counts_per_motor_rev / (2.0 * M_PI));
    const long long wrapped = ((long long)c % 65536 + 65536) % 65536;
    return (uint16_t)((wrapped + offset) % 65536);
}

struct fixture {
    struct actuator_params act;
    struct estimator_config cfg;
    struct robot_model model;
};

static void make_fixture(struct fixture *f)
{
    struct robot_params robot;
    robot_params_default(&robot);
    actuator_params_default(&f->act);
    assert_int_equal(robot_model_init(&f->model, &robot, true), ROBOT_PARAMS_OK);
    estimator_configure(&f->cfg, &f->act, 190.0f);
}

static void wheel_through_many_counter_wraps_has_no_estimate_jump(void **state)
{
    (void)state;
    struct fixture f;
    make_fixture(&f);
    const double gear = f.act.drive_gear_ratio, cpr = f.act.counts_per_motor_rev;
    const double steer_gear = f.act.steer_gear_ratio;
    const double rate = 40.0;      /* rad/s at the wheel: 1 m/s */
    const double steer_rate = 4.0; /* rad/s of steering 1, which keeps its position */
    const float dt = 1e-3f;
    uint16_t counts[6];
    for (int k = 0; k < 6; k++) {
        counts[k] = encoder_count(0.0, k == 1 ? steer_gear : gear, cpr, (uint16_t)(60000 + k));
    }
    struct estimator est;
    const float pose[3] = {0, 0, 0}, phi[3] = {0, 0, 0};
    estimator_init(&est, &f.cfg, counts, pose, phi);
    const uint16_t idx[6] = {0};
    long wraps = 0, steer_wraps = 0;
    uint16_t prev = counts[0], steer_prev = counts[1];
    double worst_rate_err = 0.0, angle = 0.0, steer_angle = 0.0;
    for (int step = 1; step <= 20000; step++) {
        /* Drive 1 and steering 1 turn forward 10 s, then backward 10 s; the rest at rest. */
        angle += (step <= 10000 ? rate : -rate) * (double)dt;
        steer_angle += (step <= 10000 ? steer_rate : -steer_rate) * (double)dt;
        counts[0] = encoder_count(angle, gear, cpr, 60000);
        counts[1] = encoder_count(steer_angle, steer_gear, cpr, 60001);
        if ((step <= 10000 && counts[0] < prev) || (step > 10000 && counts[0] > prev)) {
            wraps++;
        }
        if ((step <= 10000 && counts[1] < steer_prev) || (step > 10000 && counts[1] > steer_prev)) {
            steer_wraps++;
        }
        prev = counts[0];
        steer_prev = counts[1];
        estimator_update(&est, &f.cfg, &f.model, counts, 0, idx, dt);
        /* Past the observer's transient (and away from the reversal) the rate is steady. */
        if ((step > 200 && step <= 10000) || step > 10200) {
            const double want = step <= 10000 ? rate : -rate;
            worst_rate_err = fmax(worst_rate_err, fabs((double)est.joint_rate_rad_s[0] - want));
        }
        /* The steering position is the count modulo one turn: never out of range. */
        assert_true(est.joint[1].pos_counts >= 0 &&
                    est.joint[1].pos_counts < f.cfg.counts_per_rev[1]);
    }
    print_message("%ld and %ld 16-bit wraps; max rate error %.3g rad/s at 40 rad/s\n", wraps,
                  steer_wraps, worst_rate_err);
    assert_true(wraps >= 40);
    assert_true(steer_wraps >= 20);
    /* One count per step of quantization at 1 kHz is 0.08 rad/s; the observer filters it. */
    assert_true(worst_rate_err < 0.05);
    /* Back at the start angle (to rounding): no count was lost over the wraps. */
    const int32_t pos = est.joint[1].pos_counts;
    assert_true(pos == 0 || pos == f.cfg.counts_per_rev[1] - 1);
}

/*
 * The steering sin/cos come from the integer count (whole quarter turns and a
 * remainder, or the table built from them): within 1.5e-7 of the double
 * sin/cos of the count's centre over turns of every steering joint, for a
 * count per turn divisible by 4; one that is not takes the float angle
 * through fmath_sincosf(), within 4e-7.
 */
static void steering_trig_from_counts_matches_double(void **state)
{
    (void)state;
    /* 204800 a steering turn (the table), 409600 (too many for it: integer quarter turns
     * and the polynomials) and 204750 (no whole quarter turn: the float angle). */
    const float motor_counts[3] = {4096.0f, 8192.0f, 4095.0f};
    for (int variant = 0; variant < 3; variant++) {
        struct fixture f;
        make_fixture(&f);
        f.act.counts_per_motor_rev = motor_counts[variant];
        estimator_configure(&f.cfg, &f.act, 190.0f);
        const int32_t n = f.cfg.counts_per_rev[1];
        assert_int_equal(f.cfg.quarter_counts[1], variant < 2 ? n / 4 : 0);
        assert_int_equal(f.cfg.steer_trig.counts_per_rev, variant == 0 ? n : 0);
        uint16_t counts[6] = {0, 0, 0, 0, 0, 0};
        const float pose[3] = {0, 0, 0}, phi[3] = {0.0f, 2.0f, -1.0f};
        struct estimator est;
        estimator_init(&est, &f.cfg, counts, pose, phi);
        const uint16_t idx[6] = {0};
        double worst = 0.0;
        /* 3 steering turns in steps of 997 counts, each joint from its own start. */
        for (int step = 0; step < 3 * n / 997; step++) {
            for (int i = 0; i < 3; i++) {
                counts[2 * i + 1] = (uint16_t)(counts[2 * i + 1] + 997u);
            }
            estimator_update(&est, &f.cfg, &f.model, counts, 0, idx, 1e-3f);
            for (int i = 0; i < 3; i++) {
                const int32_t c =
                    (est.joint[2 * i + 1].pos_counts + est.steer_offset_counts[i]) % n;
                const double a = ((double)c + 0.5) * 2.0 * M_PI / (double)n;
                worst = fmax(worst, fabs((double)est.trig.sin_phi[i] - sin(a)));
                worst = fmax(worst, fabs((double)est.trig.cos_phi[i] - cos(a)));
                assert_int_equal(est.steer_count[i], c);
                assert_true(fabs((double)estimator_phi_rad(&est, &f.cfg, (unsigned)i) -
                                 remainder(a, 2.0 * M_PI)) < 4e-7);
            }
        }
        print_message("%d counts a turn: steering sin/cos max error %.3g\n", n, worst);
        /* The fallback reduces the rounded float angle: up to half its ulp near pi more. */
        assert_true(worst < (variant < 2 ? 1.5e-7 : 4e-7));
    }
}

static void steering_index_homes_the_absolute_angle(void **state)
{
    (void)state;
    struct fixture f;
    make_fixture(&f);
    f.act.steer_index_rad[1] = 0.7f;
    estimator_configure(&f.cfg, &f.act, 190.0f);
    const double gear = f.act.steer_gear_ratio, cpr = f.act.counts_per_motor_rev;
    /* Power-up at an unknown steering angle 0.3 rad with an arbitrary counter value. */
    double phi2 = 0.3;
    uint16_t counts[6] = {0, 0, 0, encoder_count(phi2, gear, cpr, 12345), 0, 0};
    const uint16_t base = (uint16_t)(counts[3] - encoder_count(phi2, gear, cpr, 0));
    struct estimator est;
    const float pose[3] = {0, 0, 0};
    estimator_init(&est, &f.cfg, counts, pose, NULL);
    assert_false(est.steer_homed[1]);
    uint16_t idx[6] = {0};
    for (int step = 0; step < 1000 && !est.steer_homed[1]; step++) {
        const double before = phi2;
        phi2 += 0.001; /* 1 rad/s */
        counts[3] = encoder_count(phi2, gear, cpr, base);
        uint8_t flags = 0;
        if (before < 0.7 && phi2 >= 0.7) {
            flags = 1u << 3;
            idx[3] = encoder_count(0.7, gear, cpr, base);
        }
        estimator_update(&est, &f.cfg, &f.model, counts, flags, idx, 1e-3f);
    }
    assert_true(est.steer_homed[1]);
    const double step_rad = 2.0 * M_PI / (gear * cpr);
    print_message("after homing: phi2 %.6f, true %.6f (one count %.2g rad)\n",
                  (double)estimator_phi_rad(&est, &f.cfg, 1), phi2, step_rad);
    assert_true(fabs((double)estimator_phi_rad(&est, &f.cfg, 1) - phi2) <= step_rad);
}

static void trajectory_is_the_papers_quintic_from_rest_to_rest(void **state)
{
    (void)state;
    struct trajectory_path path;
    const float start[3] = {0, 0, 0};
    trajectory_paper(&path, TRAJECTORY_CIRCLE, start);
    struct trajectory_point p0, p1, ph;
    trajectory_eval(&path, 0.0f, &p0);
    trajectory_eval(&path, 60.0f, &p1);
    trajectory_eval(&path, 30.0f, &ph);
    for (int a = 0; a < 3; a++) {
        assert_float_equal(p0.vel[a], 0.0f, 1e-6f);
        assert_float_equal(p1.vel[a], 0.0f, 1e-5f);
        assert_float_equal(p0.accel[a], 0.0f, 1e-6f);
    }
    assert_float_equal(p1.pose[2], 2.0f * (float)M_PI, 1e-5f);
    /* Eq. (61) at t = 30 s: a3 t^3 + a4 t^4 + a5 t^5 = pi. */
    const double t = 30.0;
    const double beta = 20 * M_PI / pow(60, 3) * pow(t, 3) - 30 * M_PI / pow(60, 4) * pow(t, 4) +
                        12 * M_PI / pow(60, 5) * pow(t, 5);
    assert_float_equal(ph.pose[2], (float)beta, 1e-5f);
    /* C = (R (cos beta - 1), R sin beta) and the motion is along the body +y axis. */
    assert_float_equal(ph.pose[0], (float)(5.0 * (cos(beta) - 1.0)), 1e-5f);
    const float c = cosf(ph.pose[2]), s = sinf(ph.pose[2]);
    const float body_vx = c * ph.vel[0] + s * ph.vel[1];
    assert_float_equal(body_vx, 0.0f, 1e-5f);
    assert_true(-s * ph.vel[0] + c * ph.vel[1] > 0.9f);
}

static void trajectory_derivatives_match_central_differences(void **state)
{
    (void)state;
    struct trajectory_path path;
    const float start[3] = {1.0f, -2.0f, 0.5f};
    trajectory_paper(&path, TRAJECTORY_ELLIPSE, start);
    double worst_v = 0.0, worst_a = 0.0;
    for (int k = 1; k < 300; k++) {
        const float t = 0.1f * (float)k, h = 0.01f;
        struct trajectory_point pm, p, pp;
        trajectory_eval(&path, t - h, &pm);
        trajectory_eval(&path, t, &p);
        trajectory_eval(&path, t + h, &pp);
        for (int a = 0; a < 3; a++) {
            worst_v = fmax(worst_v, fabs((double)((pp.pose[a] - pm.pose[a]) / (2 * h) - p.vel[a])));
            worst_a = fmax(worst_a, fabs((double)((pp.vel[a] - pm.vel[a]) / (2 * h) - p.accel[a])));
        }
    }
    print_message("ellipse: max |dpose/dt - vel| %.3g, max |dvel/dt - accel| %.3g\n", worst_v,
                  worst_a);
    assert_true(worst_v < 2e-3);
    assert_true(worst_a < 2e-3);
}

static void velocity_setpoint_respects_acceleration_and_jerk_limits(void **state)
{
    (void)state;
    const struct trajectory_limits lim = {
        {1.0f, 1.0f, 2.0f}, {1.0f, 1.0f, 4.0f}, {5.0f, 5.0f, 20.0f}};
    struct trajectory_velocity v;
    memset(&v, 0, sizeof(v));
    const float target[3] = {0.8f, -0.5f, 2.0f}; /* w at its limit */
    const float dt = 1e-3f;
    float prev_a[3] = {0, 0, 0};
    for (int step = 0; step < 5000; step++) {
        trajectory_velocity_step(&v, target, &lim, dt);
        for (int a = 0; a < 3; a++) {
            assert_true(fabsf(v.accel[a]) <= lim.accel_max[a] * 1.0001f);
            /* Jerk is bounded except where the ramp lands on its goal. */
            if (v.accel[a] != 0.0f) {
                assert_true(fabsf(v.accel[a] - prev_a[a]) <= lim.jerk_max[a] * dt * 1.001f);
            }
            prev_a[a] = v.accel[a];
        }
    }
    assert_float_equal(v.vel[0], 0.8f, 1e-6f);
    assert_float_equal(v.vel[1], -0.5f, 1e-6f);
    assert_float_equal(v.vel[2], 2.0f, 1e-6f);
}

static void velocity_generator_reports_settled_exactly_when_at_rest_on_its_goal(void **state)
{
    (void)state;
    const struct trajectory_limits lim = {
        {1.0f, 1.0f, 2.0f}, {1.0f, 1.0f, 4.0f}, {5.0f, 5.0f, 20.0f}};
    const float goals[4][3] = {
        {0.8f, -0.5f, 1.5f}, {0.0f, 0.0f, 0.0f}, {-1.0f, 1e-7f, -2.0f}, {0.3f, 0.3f, 0.0f}};
    for (int rate = 0; rate < 2; rate++) {
        const float dt = rate == 0 ? 1e-3f : 1e-4f;
        struct trajectory_velocity a;
        memset(&a, 0, sizeof(a));
        const int per_goal = (int)(5.0f / dt); /* 5 s each */
        int settled_steps = 0;
        for (int step = 0; step < 4 * per_goal; step++) {
            const float *goal = goals[step / per_goal];
            const bool sa = trajectory_velocity_step(&a, goal, &lim, dt);
            bool at_rest = true;
            for (int k = 0; k < 3; k++) {
                at_rest = at_rest && a.vel[k] == goal[k] && a.accel[k] == 0.0f;
            }
            assert_int_equal(sa, at_rest);
            settled_steps += sa ? 1 : 0;
        }
        assert_true(settled_steps > 2 * per_goal); /* each goal is reached within 2.5 s */
    }
}

/*
 * One generator step checked against its documented properties, per axis:
 * acceleration within its limit; its change within one jerk step (and the
 * rounding of a + j dt) except on the step that lands; never a step past the
 * goal; settled exactly when every axis is at its goal and still. Returns the
 * step's result.
 */
static bool checked_velocity_step(struct trajectory_velocity *v, const float goal[3],
                                  const struct trajectory_limits *lim, float dt)
{
    const struct trajectory_velocity before = *v;
    const bool settled = trajectory_velocity_step(v, goal, lim, dt);
    bool at_rest = true;
    for (int a = 0; a < 3; a++) {
        assert_true(fabsf(v->accel[a]) <= lim->accel_max[a]);
        const bool landed = v->accel[a] == 0.0f && v->vel[a] == goal[a];
        const double da = fabs((double)v->accel[a] - (double)before.accel[a]);
        const double round =
            (double)FLT_EPSILON * fmax(fabs((double)v->accel[a]), fabs((double)before.accel[a]));
        if (!landed && da > (double)(lim->jerk_max[a] * dt) * (1.0 + 1e-6) + round) {
            fail_msg("axis %d: acceleration %.9g -> %.9g, more than a jerk step %.9g", a,
                     (double)before.accel[a], (double)v->accel[a], (double)(lim->jerk_max[a] * dt));
        }
        if ((before.vel[a] < goal[a] && v->vel[a] > goal[a]) ||
            (before.vel[a] > goal[a] && v->vel[a] < goal[a])) {
            fail_msg("axis %d: stepped past the goal %.9g: %.9g -> %.9g", a, (double)goal[a],
                     (double)before.vel[a], (double)v->vel[a]);
        }
        at_rest = at_rest && landed;
    }
    assert_int_equal(settled, at_rest);
    return settled;
}

static void velocity_generator_keeps_its_limits_for_goals_changed_mid_ramp(void **state)
{
    (void)state;
    struct rng rng;
    rng_seed(&rng, 2024);
    for (int trial = 0; trial < 60; trial++) {
        struct trajectory_limits lim;
        for (int a = 0; a < 3; a++) {
            lim.vel_max[a] = (float)rng_uniform(&rng, 0.1, 3.0);
            lim.accel_max[a] = (float)rng_uniform(&rng, 0.05, 5.0);
            lim.jerk_max[a] = (float)rng_uniform(&rng, 1.0, 50.0);
        }
        const float dt = (float)rng_uniform(&rng, 1e-4, 2e-3); /* ctl_step's range */
        struct trajectory_velocity v;
        memset(&v, 0, sizeof(v));
        float goal[3] = {0.0f, 0.0f, 0.0f};
        for (int change = 0; change < 8; change++) {
            for (int a = 0; a < 3; a++) {
                const double pick = rng_uniform(&rng, 0.0, 1.0);
                if (pick < 0.15) {
                    goal[a] = v.vel[a]; /* the velocity as it is, maybe accelerating */
                } else if (pick < 0.25) {
                    goal[a] = fminf(nextafterf(v.vel[a], INFINITY), lim.vel_max[a]);
                } else if (pick < 0.35) {
                    goal[a] = 0.0f;
                } else {
                    goal[a] = (float)rng_uniform(&rng, -1.0, 1.0) * lim.vel_max[a];
                }
            }
            const int steps = (int)(rng_uniform(&rng, 0.0, 1.5) / (double)dt);
            for (int k = 0; k < steps; k++) {
                (void)checked_velocity_step(&v, goal, &lim, dt);
            }
        }
        /* The last goal, held: reached (the slowest here takes about 8 s). */
        bool settled = false;
        for (int k = 0; k < (int)(20.0f / dt) && !settled; k++) {
            settled = checked_velocity_step(&v, goal, &lim, dt);
        }
        assert_true(settled);
    }
}

static void velocity_generator_at_its_goal_but_accelerating_eases_off_within_its_jerk(void **state)
{
    (void)state;
    const struct trajectory_limits lim = {
        {1.0f, 1.0f, 2.0f}, {1.0f, 1.0f, 4.0f}, {5.0f, 5.0f, 20.0f}};
    const float dt = 1e-3f;
    /* At the goal on every axis, accelerating through it: away and back, each
     * step within the jerk limit, then settled on the goal. */
    struct trajectory_velocity v = {{0.3f, -0.2f, 0.5f}, {0.8f, -0.6f, 2.5e-3f}};
    const float goal[3] = {0.3f, -0.2f, 0.5f};
    float peak = 0.0f;
    bool settled = checked_velocity_step(&v, goal, &lim, dt);
    assert_false(settled);
    assert_float_equal(v.accel[0], 0.8f - 5e-3f, 1e-7f);
    assert_float_equal(v.accel[1], -0.6f + 5e-3f, 1e-7f);
    assert_true(v.accel[2] == 0.0f && v.vel[2] == goal[2]); /* within a jerk step: landed */
    int k = 1;
    for (; k < 5000 && !settled; k++) {
        settled = checked_velocity_step(&v, goal, &lim, dt);
        peak = fmaxf(peak, v.vel[0] - goal[0]);
    }
    assert_true(settled);
    print_message("at the goal at 0.8 m/s^2: %d steps to settle, %.4f m/s past it at most\n", k,
                  (double)peak);
    assert_true(peak > 0.05f && peak < 0.1f); /* about 0.8^2 / (2 * 5) = 0.064 */
}

static void motor_model_inverts_the_dc_motor_equation(void **state)
{
    (void)state;
    struct actuator_params act;
    actuator_params_default(&act);
    /* V = R i + Kt N omega, i = tau / (N Kt): drive joint at 30 rad/s delivering 0.2 N m. */
    const float tau = 0.2f, omega = 30.0f;
    const float n = act.drive_gear_ratio, kt = act.motor_kt_nm_a;
    const float want =
        (act.motor_resistance_ohm * tau / (n * kt) + kt * n * omega) / act.bus_voltage_v;
    assert_float_equal(actuator_duty(&act, ACTUATOR_DRIVE1, tau, omega), want, 1e-6f);
    /* The steering joints use their own gear. */
    const float ns = act.steer_gear_ratio;
    assert_float_equal(actuator_duty(&act, ACTUATOR_STEER2, 0.0f, 1.0f),
                       kt * ns / act.bus_voltage_v, 1e-6f);
    assert_float_equal(actuator_friction_nm(&act, ACTUATOR_DRIVE3, 5.0f), 0.0f, 0.0f);
}

/* A control step at rest with a given command; returns the outputs. */
static void step_with(struct ctl *ctl, const struct ctl_command *cmd, struct ctl_outputs *out)
{
    struct ctl_inputs in;
    memset(&in, 0, sizeof(in));
    for (int k = 0; k < 6; k++) {
        in.counts[k] = ctl->est.joint[k].last_count;
    }
    in.command = *cmd;
    ctl_step(ctl, &in, 1e-3f, out);
    ctl_telemetry(ctl, &out->telemetry);
}

/* A controller of the default robot at rest at the origin, with @p act. */
static void make_ctl(struct ctl *ctl, struct ctl_config *cfg, const struct actuator_params *act,
                     const float *known_phi)
{
    struct robot_params robot;
    robot_params_default(&robot);
    assert_true(ctl_config_default(cfg, &robot, act, true));
    const uint16_t counts[6] = {1, 2, 3, 4, 5, 6};
    const float pose[3] = {0, 0, 0};
    ctl_init(ctl, cfg, counts, pose, known_phi);
}

/* make_ctl() with the default actuators, every steering angle known (90 degrees). */
static void make_default_ctl(struct ctl *ctl, struct ctl_config *cfg)
{
    struct actuator_params act;
    actuator_params_default(&act);
    const float phi[3] = {1.57f, 1.57f, 1.57f};
    make_ctl(ctl, cfg, &act, phi);
}

/*
 * A value the step computed that is not finite (here the law's force, from a
 * NaN gain) is a NaN fault: the motors off in the very step that computed it.
 */
static void a_non_finite_output_turns_the_motors_off_in_its_step(void **state)
{
    (void)state;
    static struct ctl_config cfg;
    struct ctl ctl;
    make_default_ctl(&ctl, &cfg);
    struct ctl_outputs out;
    struct ctl_command cmd = {0};
    cmd.seq = 1;
    cmd.kind = CTL_CMD_HOLD;
    step_with(&ctl, &cmd, &out);
    assert_int_equal(out.mode, CTL_MODE_HOLD);
    assert_int_equal(out.faults, 0u);
    cfg.gains.kp_1_s2[0] = NAN;
    step_with(&ctl, &cmd, &out);
    assert_int_equal(out.faults, MONITOR_FAULT_NAN);
    assert_int_equal(out.mode, CTL_MODE_IDLE);
    for (int m = 0; m < 4; m++) {
        assert_float_equal(out.duty[m], 0.0f, 0.0f);
        assert_float_equal(out.telemetry.torque_nm[m], 0.0f, 0.0f);
    }
}

static void out_of_range_commands_are_rejected_and_change_nothing(void **state)
{
    (void)state;
    static struct ctl_config cfg;
    struct ctl ctl;
    make_default_ctl(&ctl, &cfg);
    struct ctl_outputs out;
    struct ctl_command cmd = {0};
    cmd.seq = 1;
    cmd.kind = CTL_CMD_VELOCITY;
    cmd.velocity[0] = 5.0f; /* beyond 1 m/s */
    step_with(&ctl, &cmd, &out);
    assert_int_equal(out.command_status, CTL_COMMAND_REJECTED_VALUE);
    assert_int_equal(out.mode, CTL_MODE_IDLE);
    cmd.seq = 2;
    cmd.velocity[0] = NAN;
    step_with(&ctl, &cmd, &out);
    assert_int_equal(out.command_status, CTL_COMMAND_REJECTED_VALUE);
    cmd.seq = 3;
    cmd.kind = 77;
    step_with(&ctl, &cmd, &out);
    assert_int_equal(out.command_status, CTL_COMMAND_REJECTED_KIND);
    cmd.seq = 4;
    cmd.kind = CTL_CMD_TRAJECTORY;
    cmd.trajectory = TRAJECTORY_CIRCLE;
    cmd.semi_x_m = 5.0f;
    cmd.semi_y_m = 5.0f;
    cmd.period_s = 0.5f; /* below 1 s */
    step_with(&ctl, &cmd, &out);
    assert_int_equal(out.command_status, CTL_COMMAND_REJECTED_VALUE);
    assert_int_equal(out.mode, CTL_MODE_IDLE);
    for (int m = 0; m < 4; m++) {
        assert_float_equal(out.duty[m], 0.0f, 0.0f);
    }
    /* A valid one is taken once: the same seq again is no new command. */
    cmd.seq = 5;
    cmd.period_s = 60.0f;
    step_with(&ctl, &cmd, &out);
    assert_int_equal(out.command_status, CTL_COMMAND_ACCEPTED);
    assert_int_equal(out.mode, CTL_MODE_TRAJECTORY);
    cmd.kind = CTL_CMD_IDLE;
    step_with(&ctl, &cmd, &out);
    assert_int_equal(out.mode, CTL_MODE_TRAJECTORY);
}

static void command_checks_refuse_nan_and_infinity_and_take_the_bounds(void **state)
{
    (void)state;
    static struct ctl_config cfg;
    struct ctl ctl;
    make_default_ctl(&ctl, &cfg);
    struct ctl_outputs out;
    struct ctl_command cmd = {0};
    const float bad[5] = {NAN, -NAN, INFINITY, -INFINITY, -0.0f};
    uint32_t seq = 1;
    for (int field = 0; field < 3; field++) {
        for (int k = 0; k < 5; k++) {
            cmd.seq = seq++;
            cmd.kind = CTL_CMD_TRAJECTORY;
            cmd.trajectory = TRAJECTORY_ELLIPSE;
            cmd.semi_x_m = field == 0 ? bad[k] : 0.1f;
            cmd.semi_y_m = field == 1 ? bad[k] : 50.0f;
            cmd.period_s = field == 2 ? bad[k] : 3600.0f;
            step_with(&ctl, &cmd, &out);
            assert_int_equal(out.command_status, CTL_COMMAND_REJECTED_VALUE);
            cmd.seq = seq++;
            cmd.kind = CTL_CMD_VELOCITY;
            memset(cmd.velocity, 0, sizeof(cmd.velocity));
            cmd.velocity[field] = bad[k];
            step_with(&ctl, &cmd, &out);
            assert_int_equal(out.command_status,
                             k == 4 ? CTL_COMMAND_ACCEPTED : CTL_COMMAND_REJECTED_VALUE);
            cmd.seq = seq++;
            cmd.kind = CTL_CMD_STOP;
            for (int n = 0; n < 3 && out.mode != CTL_MODE_HOLD; n++) {
                step_with(&ctl, &cmd, &out);
            }
            cmd.seq = seq++;
            cmd.kind = CTL_CMD_IDLE;
            step_with(&ctl, &cmd, &out);
        }
    }
    /* The bounds themselves are taken: +-vel_max and the path's limits. */
    cmd.seq = seq++;
    cmd.kind = CTL_CMD_VELOCITY;
    cmd.velocity[0] = -cfg.velocity_limits.vel_max[0];
    cmd.velocity[1] = cfg.velocity_limits.vel_max[1];
    cmd.velocity[2] = -cfg.velocity_limits.vel_max[2];
    step_with(&ctl, &cmd, &out);
    assert_int_equal(out.command_status, CTL_COMMAND_ACCEPTED);
    cmd.seq = seq++;
    cmd.kind = CTL_CMD_IDLE;
    step_with(&ctl, &cmd, &out);
    /* A path from a turned start: its frame is the estimator's sin/cos, as prepare gives. */
    ctl.est.pose[2] = -2.5f;
    cmd.seq = seq; /* the last command of the test */
    cmd.kind = CTL_CMD_TRAJECTORY;
    cmd.semi_x_m = 0.1f;
    cmd.semi_y_m = 50.0f;
    cmd.period_s = 3600.0f;
    step_with(&ctl, &cmd, &out);
    assert_int_equal(out.command_status, CTL_COMMAND_ACCEPTED);
    assert_int_equal(out.mode, CTL_MODE_TRAJECTORY);
    struct trajectory_path path = ctl.path;
    trajectory_prepare(&path);
    assert_memory_equal(&path, &ctl.path, sizeof(path));
    assert_float_equal(ctl.path.start[2], -2.5f, 0.0f);
}

static void unhomed_robot_refuses_to_move(void **state)
{
    (void)state;
    struct actuator_params act;
    actuator_params_default(&act);
    static struct ctl_config cfg;
    struct ctl ctl;
    make_ctl(&ctl, &cfg, &act, NULL);
    struct ctl_outputs out;
    struct ctl_command cmd = {0};
    cmd.seq = 1;
    cmd.kind = CTL_CMD_VELOCITY;
    cmd.velocity[1] = 0.2f;
    step_with(&ctl, &cmd, &out);
    assert_int_equal(out.command_status, CTL_COMMAND_REJECTED_MODE);
    assert_int_equal(out.status & CTL_STATUS_HOMED, 0);
}

static void homing_that_never_sees_an_index_times_out_with_motors_off(void **state)
{
    (void)state;
    struct actuator_params act;
    actuator_params_default(&act);
    static struct ctl_config cfg;
    struct ctl ctl;
    make_ctl(&ctl, &cfg, &act, NULL);
    struct ctl_outputs out;
    struct ctl_command cmd = {0};
    cmd.seq = 1;
    cmd.kind = CTL_CMD_HOME;
    step_with(&ctl, &cmd, &out);
    assert_int_equal(out.command_status, CTL_COMMAND_ACCEPTED);
    assert_int_equal(out.mode, CTL_MODE_HOMING);
    /* While homing, a trajectory is refused. */
    cmd.seq = 2;
    cmd.kind = CTL_CMD_TRAJECTORY;
    cmd.semi_x_m = cmd.semi_y_m = 5.0f;
    cmd.period_s = 60.0f;
    step_with(&ctl, &cmd, &out);
    assert_int_equal(out.command_status, CTL_COMMAND_REJECTED_MODE);
    /* The encoders never move (a jammed caster): the phase times out. */
    const int steps = (int)(cfg.homing.phase_timeout_s / 1e-3f) + 10;
    for (int k = 0; k < steps && out.mode == CTL_MODE_HOMING; k++) {
        step_with(&ctl, &cmd, &out);
    }
    assert_int_equal(out.mode, CTL_MODE_IDLE);
    assert_true((out.faults & CTL_FAULT_HOMING_TIMEOUT) != 0u);
    for (int m = 0; m < 4; m++) {
        assert_float_equal(out.duty[m], 0.0f, 0.0f);
    }
    /* The fault latches until a clear, which is taken only with the motors off. */
    step_with(&ctl, &cmd, &out);
    assert_true((out.faults & CTL_FAULT_HOMING_TIMEOUT) != 0u);
    cmd.seq = 3;
    cmd.kind = CTL_CMD_CLEAR_FAULT;
    step_with(&ctl, &cmd, &out);
    assert_int_equal(out.command_status, CTL_COMMAND_ACCEPTED);
    assert_int_equal(out.faults, 0u);
    cmd.seq = 4;
    cmd.kind = CTL_CMD_HOME;
    step_with(&ctl, &cmd, &out);
    assert_int_equal(out.mode, CTL_MODE_HOMING);
    cmd.seq = 5;
    cmd.kind = CTL_CMD_CLEAR_FAULT;
    step_with(&ctl, &cmd, &out);
    assert_int_equal(out.command_status, CTL_COMMAND_REJECTED_MODE);
    assert_int_equal(out.mode, CTL_MODE_HOMING);
}

static void saturated_command_keeps_its_direction(void **state)
{
    (void)state;
    /* A pose error far beyond what the motors deliver: scaled, not clipped. */
    struct actuator_params act;
    actuator_params_default(&act);
    act.drive_torque_max_nm = 0.05f; /* make the torque limit bind */
    static struct ctl_config cfg;
    struct ctl ctl;
    const float phi[3] = {1.5707964f, 1.5707964f, 1.5707964f};
    make_ctl(&ctl, &cfg, &act, phi);
    cfg.gains.kp_1_s2[1] = 1e4f; /* a large pose error demand */
    struct ctl_outputs out;
    struct ctl_command cmd = {0};
    cmd.seq = 1;
    cmd.kind = CTL_CMD_HOLD;
    step_with(&ctl, &cmd, &out);
    ctl.ref_pose[1] = 0.04f; /* 4 cm behind */
    step_with(&ctl, &cmd, &out);
    assert_true((out.status & CTL_STATUS_SATURATED) != 0u);
    assert_true(out.telemetry.limit_scale < 1.0f && out.telemetry.limit_scale > 0.0f);
    /* Every torque was scaled by the same factor: |tau_k| <= limit and the ratios unchanged. */
    double biggest = 0.0;
    for (int m = 0; m < 4; m++) {
        const double lim = (m & 1) ? act.steer_torque_max_nm : act.drive_torque_max_nm;
        assert_true(fabs((double)out.telemetry.torque_nm[m]) <= lim * 1.0001);
        biggest = fmax(biggest, fabs((double)out.telemetry.torque_nm[m]) / lim);
        assert_true(fabs((double)out.duty[m]) <= (double)act.duty_max);
    }
    assert_true(biggest > 0.999);
    /* The scaled torques produce the demanded force times the scale: direction kept. */
    const float scale = out.telemetry.limit_scale;
    struct distribution_map map;
    struct kin_jacobians jac;
    kin_jacobians_build(&cfg.model, &ctl.est.trig, &jac);
    assert_true(distribution_build(&jac, &map));
    for (int a = 0; a < 3; a++) {
        double back = 0.0;
        for (int m = 0; m < 4; m++) {
            back += (double)map.g_a[m][a] * (double)out.telemetry.torque_nm[m];
        }
        assert_true(fabs(back - (double)(scale * out.telemetry.force[a])) <
                    1e-4 * fabs((double)out.telemetry.force[1]) + 1e-6);
    }
    assert_true(out.telemetry.force[1] > 0.0f);
}

/* The wrapped difference a - b in (-pi, pi]. */
static double angle_diff(double a, double b)
{
    return remainder(a - b, 2.0 * M_PI);
}

static void reference_heading_stays_wrapped_as_the_estimators(void **state)
{
    (void)state;
    static struct ctl_config cfg;
    struct ctl ctl;
    make_default_ctl(&ctl, &cfg);
    /* No plant: the counters stand while the reference turns and the motors push, which
     * the frozen-encoder, obstacle and stall checks would stop; this test is about the
     * reference alone. */
    cfg.monitor.moving_rate_rad_s = 1e9f;
    cfg.monitor.stall_rate_rad_s = 0.0f;
    struct ctl_outputs out;
    struct ctl_command cmd = {0};
    /* A velocity setpoint turning at 2 rad/s from just below pi: across pi. */
    cmd.seq = 1;
    cmd.kind = CTL_CMD_VELOCITY;
    cmd.velocity[2] = 2.0f;
    for (int k = 0; k < 600; k++) {
        step_with(&ctl, &cmd, &out);
    }
    assert_int_equal(out.mode, CTL_MODE_VELOCITY);
    ctl.ref_pose[2] = 3.1f;
    double before = 3.1, turned = 0.0;
    for (int k = 0; k < 100; k++) {
        step_with(&ctl, &cmd, &out);
        const double h = (double)ctl.ref.pose[2];
        assert_true(h >= -M_PI && h < M_PI);
        turned += angle_diff(h, before);
        assert_true(fabs(angle_diff(h, before) - 1e-3 * (double)ctl.velocity.vel[2]) < 1e-6);
        before = h;
    }
    assert_true(turned > 0.15 && ctl.ref.pose[2] < 0.0f); /* crossed */
    /* A lap of a path: start + s up to start + 2 pi, kept in [-pi, pi), ends at the
     * start. No feedback: the robot stands, so only the feedforward's small
     * torques, which keep the monitor content. */
    make_default_ctl(&ctl, &cfg);
    for (int a = 0; a < 3; a++) {
        cfg.gains.kp_1_s2[a] = 0.0f;
        cfg.gains.kv_1_s[a] = 0.0f;
    }
    /* The robot stands while the path goes round: the frozen-encoder, obstacle and
     * following-error checks are for a robot that should move, not for this one. */
    cfg.monitor.moving_speed_m_s = 1e9f;
    cfg.monitor.moving_rate_rad_s = 1e9f;
    cfg.monitor.following_max_m = 1e3f;
    cfg.monitor.following_max_rad = 4.0f; /* above pi: no heading is off */
    ctl.est.pose[2] = 0.5f;
    cmd.seq = 2;
    cmd.kind = CTL_CMD_TRAJECTORY;
    cmd.trajectory = TRAJECTORY_CIRCLE;
    cmd.semi_x_m = cmd.semi_y_m = 0.1f;
    cmd.period_s = 30.0f;
    struct trajectory_path path;
    const float start[3] = {0.0f, 0.0f, 0.5f};
    trajectory_paper(&path, TRAJECTORY_CIRCLE, start);
    path.semi_x_m = path.semi_y_m = 0.1f;
    path.period_s = 30.0f;
    trajectory_prepare(&path);
    bool wrapped = false;
    for (int k = 1; k <= 30000; k++) {
        ctl.est.pose[2] = 0.5f; /* the robot stands; the estimate is where it started */
        step_with(&ctl, &cmd, &out);
        const double h = (double)ctl.ref.pose[2];
        assert_true(h >= -M_PI && h < M_PI);
        struct trajectory_point p;
        trajectory_eval(&path, 1e-3f * (float)k, &p);
        assert_true(fabs(angle_diff(h, (double)p.pose[2])) < 1e-5);
        wrapped = wrapped || h < 0.0;
    }
    assert_true(wrapped);
    step_with(&ctl, &cmd, &out);
    assert_int_equal(out.mode, CTL_MODE_HOLD);
    assert_float_equal(ctl.ref_pose[2], 0.5f, 1e-5f);
}

/* Torques of 20 steps accelerating from rest, with one null-space choice. */
static void accelerate(float d_m, bool least_force, float tau[4], float force[3])
{
    struct robot_params robot;
    robot_params_default(&robot);
    robot.d_m = d_m;
    struct actuator_params act;
    actuator_params_default(&act);
    static struct ctl_config cfg;
    assert_true(ctl_config_default(&cfg, &robot, &act, true));
    cfg.least_floor_force = least_force;
    static struct ctl ctl;
    const uint16_t counts[6] = {1, 2, 3, 4, 5, 6};
    const float pose[3] = {0, 0, 0};
    const float phi[3] = {0.3f, 1.2f, 2.0f}; /* a generic steering pose */
    ctl_init(&ctl, &cfg, counts, pose, phi);
    struct ctl_command cmd = {0};
    cmd.seq = 1;
    cmd.kind = CTL_CMD_VELOCITY;
    cmd.velocity[0] = 0.2f;
    cmd.velocity[1] = 0.1f;
    cmd.velocity[2] = 0.3f;
    struct ctl_outputs out;
    for (int k = 0; k < 20; k++) {
        step_with(&ctl, &cmd, &out);
    }
    memcpy(tau, out.telemetry.torque_nm, 4 * sizeof(float));
    memcpy(force, out.telemetry.force, 3 * sizeof(float));
}

/* Duties and torques of 30 steps accelerating from rest with @p act, the gear
 * friction's skip forced off when @p general_path. */
static void accelerate_with(const struct actuator_params *act, bool general_path, float duty[30][4],
                            float tau[30][4], bool *frictionless)
{
    struct robot_params robot;
    robot_params_default(&robot);
    static struct ctl_config cfg;
    assert_true(ctl_config_default(&cfg, &robot, act, true));
    *frictionless = cfg.motor.frictionless;
    if (general_path) {
        cfg.motor.frictionless = false;
    }
    static struct ctl ctl;
    const uint16_t counts[6] = {1, 2, 3, 4, 5, 6};
    const float pose[3] = {0, 0, 0};
    const float phi[3] = {0.3f, 1.2f, 2.0f};
    ctl_init(&ctl, &cfg, counts, pose, phi);
    struct ctl_command cmd = {0};
    cmd.seq = 1;
    cmd.kind = CTL_CMD_VELOCITY;
    cmd.velocity[0] = 0.2f;
    cmd.velocity[1] = -0.1f;
    cmd.velocity[2] = 0.4f;
    struct ctl_inputs in = {0};
    in.command = cmd;
    struct ctl_outputs out;
    for (int k = 0; k < 30; k++) {
        /* Every joint turns by a count a step: rates at which friction acts. */
        for (int j = 0; j < 6; j++) {
            in.counts[j] = (uint16_t)(ctl.est.joint[j].last_count + 1u);
        }
        ctl_step(&ctl, &in, 1e-3f, &out);
        ctl_telemetry(&ctl, &out.telemetry);
        memcpy(duty[k], out.duty, sizeof(out.duty));
        memcpy(tau[k], out.telemetry.torque_nm, sizeof(out.telemetry.torque_nm));
    }
}

static void gear_friction_is_left_out_only_where_it_is_zero(void **state)
{
    (void)state;
    static float duty_a[30][4], tau_a[30][4], duty_b[30][4], tau_b[30][4];
    bool frictionless;
    struct actuator_params act;
    actuator_params_default(&act);
    /* The default actuators have none: the skip gives what the friction terms give. */
    accelerate_with(&act, false, duty_a, tau_a, &frictionless);
    assert_true(frictionless);
    accelerate_with(&act, true, duty_b, tau_b, &frictionless);
    double moving = 0.0;
    for (int k = 0; k < 30; k++) {
        for (int m = 0; m < 4; m++) {
            assert_true(duty_a[k][m] == duty_b[k][m]);
            assert_true(tau_a[k][m] == tau_b[k][m]);
            moving += fabs((double)tau_a[k][m]);
        }
    }
    assert_true(moving > 1e-3); /* the motors did work */
    /* Any coefficient makes the step compensate it. */
    act.steer_viscous_nm_s = 0.01f;
    accelerate_with(&act, false, duty_b, tau_b, &frictionless);
    assert_false(frictionless);
    double diff = 0.0;
    for (int m = 0; m < 4; m++) {
        assert_true(isfinite(tau_b[29][m]));
        diff += fabs((double)tau_b[29][m] - (double)tau_a[29][m]);
    }
    assert_true(diff > 1e-6);
    actuator_params_default(&act);
    act.drive_coulomb_nm = 0.01f;
    accelerate_with(&act, false, duty_b, tau_b, &frictionless);
    assert_false(frictionless);
}

static void least_floor_force_lowers_the_floor_forces_for_the_same_force(void **state)
{
    (void)state;
    float tau_mn[4], tau_lf[4], f_mn[3], f_lf[3];
    /* d = 2 r: the floor force of a steering torque is tau / d, of a drive tau / r. */
    accelerate(0.05f, false, tau_mn, f_mn);
    accelerate(0.05f, true, tau_lf, f_lf);
    const double r = 0.025, d = 0.05;
    double floor_mn = 0.0, floor_lf = 0.0, diff = 0.0;
    for (int k = 0; k < 4; k++) {
        const double w = (k % 2 == 0) ? 1.0 / r : 1.0 / d;
        floor_mn += (w * (double)tau_mn[k]) * (w * (double)tau_mn[k]);
        floor_lf += (w * (double)tau_lf[k]) * (w * (double)tau_lf[k]);
        diff += fabs((double)tau_mn[k] - (double)tau_lf[k]);
    }
    for (int a = 0; a < 3; a++) {
        assert_float_equal(f_mn[a], f_lf[a], 1e-6f * (1.0f + fabsf(f_mn[a]))); /* same force */
    }
    assert_true(diff > 1e-4);                /* a different split ... */
    assert_true(floor_lf < 0.99 * floor_mn); /* ... with smaller floor forces */
    /* With r = d (the default robot) the two choices are the same. */
    accelerate(0.025f, false, tau_mn, f_mn);
    accelerate(0.025f, true, tau_lf, f_lf);
    for (int k = 0; k < 4; k++) {
        assert_float_equal(tau_lf[k], tau_mn[k], 1e-5f * (1.0f + fabsf(tau_mn[k])));
    }
}

/* xorshift32: a fixed sequence of test values. */
static uint32_t index_test_next(uint32_t *x)
{
    *x ^= *x << 13;
    *x ^= *x >> 17;
    *x ^= *x << 5;
    return *x;
}

/* x modulo n into [0, n), in 64 bits. */
static int32_t index_test_wrap(int64_t x, int32_t n)
{
    const int64_t r = x % n;
    return (int32_t)(r < 0 ? r + n : r);
}

static void
index_pulses_set_the_offset_from_the_latch_and_fit_one_out_from_the_homed_count(void **state)
{
    (void)state;
    struct fixture f;
    make_fixture(&f);
    /* The default steering's count and small ones, where a step's counts since the
     * latch exceed a turn (the exact modulo). */
    const int32_t turns[4] = {f.cfg.counts_per_rev[1], 1000, 7, 1};
    uint32_t seed = 12345u;
    for (int t = 0; t < 4; t++) {
        struct estimator_config cfg = f.cfg;
        const int32_t n = turns[t];
        for (unsigned i = 0; i < 3; i++) {
            cfg.counts_per_rev[2u * i + 1u] = n;
            cfg.steer_index_count[i] = index_test_wrap((int64_t)index_test_next(&seed), n);
        }
        for (int run = 0; run < 40; run++) {
            uint16_t counts[6];
            for (int k = 0; k < 6; k++) {
                counts[k] = (uint16_t)index_test_next(&seed);
            }
            struct estimator est;
            const float pose[3] = {0, 0, 0};
            estimator_init(&est, &f.cfg, counts, pose, NULL);
            for (int step = 0; step < 60; step++) {
                int32_t before[6], moved[6];
                for (int k = 0; k < 6; k++) {
                    before[k] = est.joint[k].pos_counts;
                    /* Mostly a few counts a step, at times the extremes of a 16-bit delta. */
                    const uint32_t r = index_test_next(&seed);
                    const int32_t move =
                        (r & 7u) == 0u ? (int32_t)(int16_t)(r >> 16) : (int32_t)(r % 41u) - 20;
                    counts[k] = (uint16_t)(counts[k] + (uint16_t)move);
                    moved[k] = (int16_t)(uint16_t)move;
                }
                uint16_t latch[6];
                for (int k = 0; k < 6; k++) {
                    const uint32_t r = index_test_next(&seed);
                    const uint16_t back[4] = {(uint16_t)(r % 9u), 0x8000u, 0x7fffu,
                                              (uint16_t)(r >> 16)};
                    latch[k] = (uint16_t)(counts[k] - back[(r >> 8) % 4u]);
                }
                const uint8_t flags = (uint8_t)(index_test_next(&seed) & 0x3fu);
                bool homed[3];
                int32_t offset[3];
                for (unsigned i = 0; i < 3; i++) {
                    homed[i] = est.steer_homed[i];
                    offset[i] = est.steer_offset_counts[i];
                }
                estimator_update(&est, &cfg, &f.model, counts, flags, latch, 1e-3f);
                unsigned n_homed = 0u;
                for (unsigned i = 0; i < 3; i++) {
                    const unsigned k = 2u * i + 1u;
                    /* The position after this step's count (pos_counts), back to the latch. */
                    const int32_t pos = est.joint[k].pos_counts;
                    assert_int_equal(pos, index_test_wrap((int64_t)before[k] + moved[k], n));
                    if ((flags & (1u << k)) != 0u) {
                        const int32_t at_index = index_test_wrap(
                            (int64_t)pos - (int16_t)(uint16_t)(counts[k] - latch[k]), n);
                        offset[i] =
                            index_test_wrap((int64_t)cfg.steer_index_count[i] - at_index, n);
                        homed[i] = true;
                    }
                    assert_int_equal(est.steer_offset_counts[i], offset[i]);
                    assert_int_equal(est.steer_homed[i], homed[i]);
                    assert_int_equal(est.steer_count[i],
                                     index_test_wrap((int64_t)pos + offset[i], n));
                    n_homed += homed[i] ? 1u : 0u;
                }
                assert_int_equal(est.fit_one_out, n_homed == 2u);
            }
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(wheel_through_many_counter_wraps_has_no_estimate_jump),
        cmocka_unit_test(steering_trig_from_counts_matches_double),
        cmocka_unit_test(steering_index_homes_the_absolute_angle),
        cmocka_unit_test(trajectory_is_the_papers_quintic_from_rest_to_rest),
        cmocka_unit_test(trajectory_derivatives_match_central_differences),
        cmocka_unit_test(velocity_setpoint_respects_acceleration_and_jerk_limits),
        cmocka_unit_test(velocity_generator_reports_settled_exactly_when_at_rest_on_its_goal),
        cmocka_unit_test(velocity_generator_keeps_its_limits_for_goals_changed_mid_ramp),
        cmocka_unit_test(velocity_generator_at_its_goal_but_accelerating_eases_off_within_its_jerk),
        cmocka_unit_test(motor_model_inverts_the_dc_motor_equation),
        cmocka_unit_test(a_non_finite_output_turns_the_motors_off_in_its_step),
        cmocka_unit_test(out_of_range_commands_are_rejected_and_change_nothing),
        cmocka_unit_test(command_checks_refuse_nan_and_infinity_and_take_the_bounds),
        cmocka_unit_test(unhomed_robot_refuses_to_move),
        cmocka_unit_test(homing_that_never_sees_an_index_times_out_with_motors_off),
        cmocka_unit_test(saturated_command_keeps_its_direction),
        cmocka_unit_test(reference_heading_stays_wrapped_as_the_estimators),
        cmocka_unit_test(least_floor_force_lowers_the_floor_forces_for_the_same_force),
        cmocka_unit_test(gear_friction_is_left_out_only_where_it_is_zero),
        cmocka_unit_test(
            index_pulses_set_the_offset_from_the_latch_and_fit_one_out_from_the_homed_count),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

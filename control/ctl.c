#include "ctl.h"

#include <stddef.h>

#include "dynamics.h"
#include "fmath.h"
#include "kinematics.h"

/* Default observer bandwidth and feedback (docs/control.md). */
#define OBSERVER_BANDWIDTH_RAD_S 700.0f /* 111 Hz, lowered at slow rates (estimator.c) */
#define FEEDBACK_RAD_S           10.0f  /* closed-loop natural frequency, critically damped */

bool ctl_config_default(struct ctl_config *config, const struct robot_params *robot,
                        const struct actuator_params *act, bool wheel_dynamics)
{
    int bad = 0;
    if (!actuator_params_check(act, &bad) ||
        robot_model_init(&config->model, robot, wheel_dynamics) != ROBOT_PARAMS_OK) {
        return false;
    }
    config->act = *act;
    actuator_model_init(act, &config->motor);
    estimator_configure(&config->est, act, OBSERVER_BANDWIDTH_RAD_S);
    for (int a = 0; a < 3; a++) {
        config->gains.kp_1_s2[a] = FEEDBACK_RAD_S * FEEDBACK_RAD_S;
        config->gains.kv_1_s[a] = 2.0f * FEEDBACK_RAD_S;
    }
    config->gains.pos_error_max_m = 0.05f;
    config->gains.heading_error_max_rad = 0.2f;
    for (int a = 0; a < 2; a++) {
        config->velocity_limits.vel_max[a] = 1.0f;
        config->velocity_limits.accel_max[a] = 1.0f;
        config->velocity_limits.jerk_max[a] = 5.0f;
    }
    config->velocity_limits.vel_max[2] = 2.0f;
    config->velocity_limits.accel_max[2] = 4.0f;
    config->velocity_limits.jerk_max[2] = 20.0f;
    config->stop_limits = config->velocity_limits;
    config->stop_limits.accel_max[0] = 1.0f;
    config->stop_limits.accel_max[1] = 1.0f;
    config->stop_limits.accel_max[2] = 3.0f;
    config->homing.steer_rate_rad_s = 1.0f;
    config->homing.rate_gain_nm_s = 0.1f;
    config->homing.circle_radius_m = 0.03f;
    config->homing.circle_rate_rad_s = 1.5f;
    config->homing.phase_timeout_s = 20.0f;
    monitor_config_default(&config->monitor, act, &config->est);
    config->fault_hold_s = 0.2f;
    config->least_floor_force = false;
    return true;
}

static void set_hold(struct ctl *ctl, const float pose[3])
{
    ctl->mode = CTL_MODE_HOLD;
    for (int a = 0; a < 3; a++) {
        ctl->ref_pose[a] = pose[a];
        ctl->ref_pose_carry[a] = 0.0f;
        ctl->velocity.vel[a] = 0.0f;
        ctl->velocity.accel[a] = 0.0f;
    }
}

void ctl_init(struct ctl *ctl, const struct ctl_config *config,
              const uint16_t counts[ACTUATOR_NJOINT], const float pose[3],
              const float known_phi_rad[ROBOT_NCHAIN])
{
    ctl->config = config;
    estimator_init(&ctl->est, &config->est, counts, pose, known_phi_rad);
    set_hold(ctl, pose);
    ctl->mode = CTL_MODE_IDLE;
    ctl->last_seq = 0;
    ctl->command_status = CTL_COMMAND_ACCEPTED;
    ctl->path_time_s = 0.0f;
    ctl->path_time_carry = 0.0f;
    ctl->path_rate = 0.0f;
    ctl->stop_from_trajectory = false;
    ctl->homing_phase = 0;
    ctl->homing_time_s = 0.0f;
    ctl->homing_time_carry = 0.0f;
    ctl->faults = 0u;
    monitor_init(&ctl->monitor, &ctl->est);
    monitor_rest_init(&ctl->monitor);
    ctl->fault_hold_timer_s = 0.0f;
    ctl->limit_scale = 1.0f;
    for (unsigned k = 0; k < ACTUATOR_NPOWERED; k++) {
        ctl->torque_nm[k] = 0.0f;
    }
    for (int a = 0; a < 3; a++) {
        ctl->force[a] = 0.0f;
        ctl->homing_start[a] = pose[a];
        ctl->velocity_target[a] = 0.0f;
        ctl->ref.pose[a] = pose[a];
        ctl->ref.vel[a] = 0.0f;
        ctl->ref.accel[a] = 0.0f;
    }
}

/* Every steering angle is known (homed on its index). */
static bool homed(const struct ctl *ctl)
{
    return ctl->est.steer_homed[0] && ctl->est.steer_homed[1] && ctl->est.steer_homed[2];
}

/* x in [lo, hi]; a NaN is not. */
static bool in_range(float x, float lo, float hi)
{
    return x >= lo && x <= hi;
}

/* A controlled stop: along the path, or the velocity ramped to zero; homing has
 * no path to stop along, so it ends with the motors off. */
static void begin_stop(struct ctl *ctl)
{
    switch (ctl->mode) {
    case CTL_MODE_VELOCITY:
        ctl->mode = CTL_MODE_STOPPING;
        ctl->stop_from_trajectory = false;
        for (int a = 0; a < 3; a++) {
            ctl->velocity_target[a] = 0.0f;
        }
        break;
    case CTL_MODE_TRAJECTORY:
        ctl->mode = CTL_MODE_STOPPING;
        ctl->stop_from_trajectory = true;
        break;
    case CTL_MODE_HOMING:
        ctl->mode = CTL_MODE_IDLE;
        break;
    case CTL_MODE_IDLE:
    case CTL_MODE_HOLD:
    case CTL_MODE_STOPPING:
        break; /* at rest, or stopping already */
    }
}

/* Faults found this step: latch them and react (docs/safety.md). */
static void react(struct ctl *ctl, uint32_t found)
{
    if (found == 0u) {
        return;
    }
    ctl->faults |= found;
    if ((found & MONITOR_FAULTS_IMMEDIATE) != 0u) {
        ctl->mode = CTL_MODE_IDLE;
    } else {
        begin_stop(ctl);
    }
}

/* Apply a new command; every check happens before anything changes. */
static enum ctl_command_status apply_command(struct ctl *ctl, const struct ctl_command *cmd)
{
    if (cmd->kind == CTL_CMD_STOP) {
        begin_stop(ctl); /* in every mode, with faults too: first, the one to be quick */
        return CTL_COMMAND_ACCEPTED;
    }
    if (ctl->faults != 0u && cmd->kind != CTL_CMD_IDLE && cmd->kind != CTL_CMD_CLEAR_FAULT &&
        cmd->kind != CTL_CMD_NONE) {
        return cmd->kind <= CTL_CMD_CLEAR_FAULT ? CTL_COMMAND_REJECTED_MODE
                                                : CTL_COMMAND_REJECTED_KIND;
    }
    const struct ctl_config *cfg = ctl->config;
    const bool moving = ctl->mode == CTL_MODE_TRAJECTORY || ctl->mode == CTL_MODE_VELOCITY ||
                        ctl->mode == CTL_MODE_STOPPING || ctl->mode == CTL_MODE_HOMING;
    switch (cmd->kind) {
    case CTL_CMD_NONE:
        return CTL_COMMAND_ACCEPTED;
    case CTL_CMD_IDLE:
        ctl->mode = CTL_MODE_IDLE;
        return CTL_COMMAND_ACCEPTED;
    case CTL_CMD_HOLD:
        if (moving) {
            return CTL_COMMAND_REJECTED_MODE; /* stop first: holding would jerk to a halt */
        }
        set_hold(ctl, ctl->est.pose);
        return CTL_COMMAND_ACCEPTED;
    case CTL_CMD_TRAJECTORY:
        if (!in_range(cmd->semi_x_m, 0.1f, 50.0f) || !in_range(cmd->semi_y_m, 0.1f, 50.0f) ||
            !in_range(cmd->period_s, 1.0f, 3600.0f) ||
            (cmd->trajectory != TRAJECTORY_CIRCLE && cmd->trajectory != TRAJECTORY_ELLIPSE)) {
            return CTL_COMMAND_REJECTED_VALUE;
        }
        if (moving || !homed(ctl)) {
            return CTL_COMMAND_REJECTED_MODE;
        }
        ctl->path.kind = (enum trajectory_kind)cmd->trajectory;
        ctl->path.semi_x_m = cmd->semi_x_m;
        ctl->path.semi_y_m = cmd->trajectory == TRAJECTORY_CIRCLE ? cmd->semi_x_m : cmd->semi_y_m;
        ctl->path.period_s = cmd->period_s;
        for (int a = 0; a < 3; a++) {
            ctl->path.start[a] = ctl->est.pose[a];
        }
        /* The estimator's sin/cos of its heading, made with the heading this
         * step (a step whose estimate failed goes IDLE). */
        trajectory_prepare_sincos(&ctl->path, ctl->est.sin_heading, ctl->est.cos_heading);
        ctl->path_time_s = 0.0f;
        ctl->path_time_carry = 0.0f;
        ctl->path_rate = 1.0f;
        ctl->mode = CTL_MODE_TRAJECTORY;
        ctl->monitor.on_path = true; /* the following error is checked along a path */
        return CTL_COMMAND_ACCEPTED;
    case CTL_CMD_VELOCITY:
        for (int a = 0; a < 3; a++) {
            /* |v| within vmax; a NaN is not */
            if (!(fmath_absf(cmd->velocity[a]) <= cfg->velocity_limits.vel_max[a])) {
                return CTL_COMMAND_REJECTED_VALUE;
            }
        }
        if (ctl->mode == CTL_MODE_TRAJECTORY || ctl->mode == CTL_MODE_STOPPING || !homed(ctl)) {
            return CTL_COMMAND_REJECTED_MODE;
        }
        if (ctl->mode != CTL_MODE_VELOCITY) {
            set_hold(ctl, ctl->est.pose);
            ctl->mode = CTL_MODE_VELOCITY;
        }
        for (int a = 0; a < 3; a++) {
            ctl->velocity_target[a] = cmd->velocity[a];
        }
        ctl->monitor.on_path = false;
        return CTL_COMMAND_ACCEPTED;
    case CTL_CMD_HOME:
        if (moving) {
            return CTL_COMMAND_REJECTED_MODE;
        }
        ctl->mode = CTL_MODE_HOMING;
        ctl->homing_phase = 0;
        ctl->homing_time_s = 0.0f;
        ctl->homing_time_carry = 0.0f;
        ctl->monitor.on_path = false;
        return CTL_COMMAND_ACCEPTED;
    case CTL_CMD_CLEAR_FAULT:
        if (ctl->mode != CTL_MODE_IDLE) {
            return CTL_COMMAND_REJECTED_MODE; /* re-arming only with the motors off */
        }
        ctl->faults = 0u;
        ctl->fault_hold_timer_s = 0.0f;
        return CTL_COMMAND_ACCEPTED;
    default:
        return CTL_COMMAND_REJECTED_KIND;
    }
}

/*
 * Reference of the velocity generator: integrate the body-frame setpoint.
 * Returns true when the generator is at its target and still. The target is
 * within the limits: a range-checked command or the zero of a stop.
 */
static bool velocity_reference(struct ctl *ctl, const struct trajectory_limits *limits, float dt_s)
{
    const bool settled =
        trajectory_velocity_step(&ctl->velocity, ctl->velocity_target, limits, dt_s);
    const float *v = ctl->velocity.vel;
    const float *a = ctl->velocity.accel;
    /* The new heading first: the world velocity turned back by half the step is the midpoint's. */
    const float turn = dt_s * v[2];
    fmath_accumulate(&ctl->ref_pose[2], &ctl->ref_pose_carry[2], turn);
    /* Kept in [-pi, pi) as the estimator's heading; the compensation stays with the fraction. */
    ctl->ref_pose[2] = fmath_wrap_pi(ctl->ref_pose[2]);
    float s, c;
    fmath_sincosf_near(ctl->ref_pose[2], &s, &c);
    /* World velocity and acceleration of a body-frame velocity: R v, R (a + w x v). */
    const float vx = c * v[0] - s * v[1];
    const float vy = s * v[0] + c * v[1];
    const float ax = a[0] - v[2] * v[1];
    const float ay = a[1] + v[2] * v[0];
    /*
     * The step's displacement: the velocity at the midpoint heading, R(-h) R v
     * with h = dt w / 2 (planar turns commute).
     */
    float sh, ch;
    fmath_sincosf_near(0.5f * turn, &sh, &ch);
    fmath_accumulate(&ctl->ref_pose[0], &ctl->ref_pose_carry[0], dt_s * (ch * vx + sh * vy));
    fmath_accumulate(&ctl->ref_pose[1], &ctl->ref_pose_carry[1], dt_s * (ch * vy - sh * vx));
    for (int k = 0; k < 3; k++) {
        ctl->ref.pose[k] = ctl->ref_pose[k];
    }
    ctl->ref.vel[0] = vx;
    ctl->ref.vel[1] = vy;
    ctl->ref.vel[2] = v[2];
    ctl->ref.accel[0] = c * ax - s * ay;
    ctl->ref.accel[1] = s * ax + c * ay;
    ctl->ref.accel[2] = a[2];
    return settled;
}

/*
 * Path time advances with the step, compensated: a float time near 60 s
 * rounds each 0.1 ms step by up to 2 %, which would run the reference at a
 * speed its own velocity does not match (1 mm of tracking error at 10 kHz
 * before this).
 */
static void path_time_advance(struct ctl *ctl, float dt_s)
{
    fmath_accumulate(&ctl->path_time_s, &ctl->path_time_carry, dt_s);
}

/* Reference of a running path (kappa = 1, kappa_dot = 0): the path's point as it is. */
static void path_reference_running(struct ctl *ctl, float dt_s)
{
    path_time_advance(ctl, dt_s);
    trajectory_eval(&ctl->path, ctl->path_time_s, &ctl->ref);
    ctl->ref.pose[2] = fmath_wrap_pi(ctl->ref.pose[2]); /* as the estimator's heading */
    for (int a = 0; a < 3; a++) {
        ctl->ref_pose[a] = ctl->ref.pose[a];
    }
}

/* Reference of a path at path time tau advancing at rate kappa (d kappa/dt = kappa_dot). */
static void path_reference(struct ctl *ctl, float kappa_dot, float dt_s)
{
    path_time_advance(ctl, ctl->path_rate * dt_s);
    struct trajectory_point p;
    trajectory_eval(&ctl->path, ctl->path_time_s, &p);
    p.pose[2] = fmath_wrap_pi(p.pose[2]);
    const float k = ctl->path_rate;
    for (int a = 0; a < 3; a++) {
        ctl->ref.pose[a] = p.pose[a];
        ctl->ref.vel[a] = k * p.vel[a];
        ctl->ref.accel[a] = k * k * p.accel[a] + kappa_dot * p.vel[a];
        ctl->ref_pose[a] = p.pose[a];
    }
}

static void hold_reference(struct ctl *ctl)
{
    for (int a = 0; a < 3; a++) {
        ctl->ref.pose[a] = ctl->ref_pose[a];
        ctl->ref.vel[a] = 0.0f;
        ctl->ref.accel[a] = 0.0f;
    }
}

/*
 * Homing (docs/control.md): phases 0 and 1 swivel caster 1, then caster 2,
 * with a rate servo on the (relative) steering encoder until its index
 * fires; phase 2, with two casters known, translates the platform on a small
 * circle without turning it, which swivels caster 3 through a full turn and
 * across its index. Then HOLD.
 */
static void homing_advance(struct ctl *ctl, float dt_s)
{
    fmath_accumulate(&ctl->homing_time_s, &ctl->homing_time_carry, dt_s);
    while (ctl->homing_phase < 3u && ctl->est.steer_homed[ctl->homing_phase]) {
        ctl->homing_phase++;
        ctl->homing_time_s = 0.0f;
        ctl->homing_time_carry = 0.0f;
        for (int a = 0; a < 3; a++) {
            ctl->homing_start[a] = ctl->est.pose[a];
        }
    }
    if (ctl->homing_phase >= 3u) {
        set_hold(ctl, ctl->est.pose);
        return;
    }
    if (ctl->homing_time_s > ctl->config->homing.phase_timeout_s) {
        ctl->faults |= CTL_FAULT_HOMING_TIMEOUT;
        ctl->mode = CTL_MODE_IDLE;
    }
}

/* Phase 2's reference: a circle of translation, started smoothly over 1 s. */
static void homing_reference(struct ctl *ctl)
{
    const float rho = ctl->config->homing.circle_radius_m;
    const float omega = ctl->config->homing.circle_rate_rad_s;
    const float ramp_s = 1.0f;
    const float time_s = ctl->homing_time_s;
    float th, th_dot, th_ddot;
    if (time_s < ramp_s) {
        th = 0.5f * omega * time_s * time_s / ramp_s;
        th_dot = omega * time_s / ramp_s;
        th_ddot = omega / ramp_s;
    } else {
        th = omega * (time_s - 0.5f * ramp_s);
        th_dot = omega;
        th_ddot = 0.0f;
    }
    float s, c;
    fmath_sincosf_near(th, &s, &c);
    ctl->ref.pose[0] = ctl->homing_start[0] + rho * (c - 1.0f);
    ctl->ref.pose[1] = ctl->homing_start[1] + rho * s;
    ctl->ref.pose[2] = ctl->homing_start[2];
    ctl->ref.vel[0] = -rho * s * th_dot;
    ctl->ref.vel[1] = rho * c * th_dot;
    ctl->ref.vel[2] = 0.0f;
    ctl->ref.accel[0] = -rho * (s * th_ddot + c * th_dot * th_dot);
    ctl->ref.accel[1] = rho * (c * th_ddot - s * th_dot * th_dot);
    ctl->ref.accel[2] = 0.0f;
}

/* Phases 0 and 1: drive motors torque-free, one caster swivels, the other holds its rate at 0. */
static void homing_swivel(const struct ctl *ctl, float tau[ACTUATOR_NPOWERED],
                          float duty[ACTUATOR_NPOWERED])
{
    const struct actuator_params *act = &ctl->config->act;
    const float *rate = ctl->est.joint_rate_rad_s;
    for (unsigned k = 0; k < ACTUATOR_NPOWERED; k++) {
        float torque_nm = 0.0f;
        if ((k & 1u) != 0u) {
            const bool active = (k >> 1) == ctl->homing_phase;
            const float target = active ? ctl->config->homing.steer_rate_rad_s : 0.0f;
            torque_nm = fmath_clampf(ctl->config->homing.rate_gain_nm_s * (target - rate[k]),
                                     -act->steer_torque_max_nm, act->steer_torque_max_nm);
        }
        tau[k] = torque_nm;
        duty[k] =
            fmath_clampf(actuator_duty(act, k, torque_nm, rate[k]), -act->duty_max, act->duty_max);
    }
}

/*
 * The rate at which a path's stop takes kappa down: the reference's velocity
 * is kappa v(tau), so at d kappa/dt = -a / |v| it slows at a (m/s^2); the
 * smaller of the rates of the speed and of the turn, each at its limit
 * (ctl_config.stop_limits). From the last step's reference velocity, kappa
 * v: a / |v| = a kappa / |kappa v|. A path at rest on both stops at once.
 */
static float stop_rate_1_s2(const struct ctl *ctl)
{
    const float *v = ctl->ref.vel;
    const float *a = ctl->config->stop_limits.accel_max;
    const float speed = fmath_sqrtf(v[0] * v[0] + v[1] * v[1]);
    const float turn = fmath_absf(v[2]);
    /* the first limit reached: a_lin / speed against a_ang / turn, without dividing twice */
    const bool turn_first = a[0] * turn > a[2] * speed; /* then turn > 0 */
    const float num = turn_first ? a[2] : a[0];
    const float den = turn_first ? turn : speed;
    return den > 0.0f ? num * ctl->path_rate / den : 1e9f;
}

static void update_reference(struct ctl *ctl, float dt_s)
{
    switch (ctl->mode) {
    case CTL_MODE_TRAJECTORY:
        path_reference_running(ctl, dt_s); /* path_rate is 1 until a stop */
        if (ctl->path_time_s >= ctl->path.period_s) {
            set_hold(ctl, ctl->ref_pose);
        }
        break;
    case CTL_MODE_VELOCITY:
        (void)velocity_reference(ctl, &ctl->config->velocity_limits, dt_s);
        break;
    case CTL_MODE_STOPPING:
        if (ctl->stop_from_trajectory) {
            float kappa_dot;
            ctl->path_rate =
                trajectory_stop_scale(ctl->path_rate, stop_rate_1_s2(ctl), dt_s, &kappa_dot);
            path_reference(ctl, kappa_dot, dt_s);
            if (ctl->path_rate == 0.0f || ctl->path_time_s >= ctl->path.period_s) {
                set_hold(ctl, ctl->ref_pose);
            }
        } else {
            /* The target is zero: settled is every velocity and acceleration zero. */
            if (velocity_reference(ctl, &ctl->config->stop_limits, dt_s)) {
                set_hold(ctl, ctl->ref_pose);
            }
        }
        break;
    case CTL_MODE_HOMING:
        homing_advance(ctl, dt_s);
        if (ctl->mode == CTL_MODE_HOMING && ctl->homing_phase == 2u) {
            homing_reference(ctl);
        } else {
            hold_reference(ctl); /* swivelling, or just done (HOLD) or failed (IDLE) */
        }
        break;
    case CTL_MODE_HOLD:
    case CTL_MODE_IDLE:
        hold_reference(ctl);
        break;
    }
    /* A path or a stop that just ended entered HOLD: hold from this step on. */
    if (ctl->mode == CTL_MODE_HOLD) {
        hold_reference(ctl);
    }
}

/*
 * The law: commanded body acceleration from world-frame errors, then the
 * operational force @p force = I_uu nu_dot_cmd + h.
 */
static void control_law(const struct ctl *ctl, float force[3])
{
    const struct ctl_gains *g = &ctl->config->gains;
    const float *pose = ctl->est.pose;
    const float *nu = ctl->est.nu;
    const float s = ctl->est.sin_heading;
    const float c = ctl->est.cos_heading;

    float ex = ctl->ref.pose[0] - pose[0];
    float ey = ctl->ref.pose[1] - pose[1];
    /* Compared squared: the root only when the error is limited. */
    const float e_sq = ex * ex + ey * ey;
    if (e_sq > g->pos_error_max_m * g->pos_error_max_m) {
        const float k = g->pos_error_max_m / fmath_sqrtf(e_sq);
        ex *= k;
        ey *= k;
    }
    const float eh =
        fmath_clamp_symf(fmath_wrap_pi(ctl->ref.pose[2] - pose[2]), g->heading_error_max_rad);
    /* Present velocity in the world frame. */
    const float vx_w = c * nu[0] - s * nu[1];
    const float vy_w = s * nu[0] + c * nu[1];
    const float ax_w =
        ctl->ref.accel[0] + g->kv_1_s[0] * (ctl->ref.vel[0] - vx_w) + g->kp_1_s2[0] * ex;
    const float ay_w =
        ctl->ref.accel[1] + g->kv_1_s[1] * (ctl->ref.vel[1] - vy_w) + g->kp_1_s2[1] * ey;
    const float alpha =
        ctl->ref.accel[2] + g->kv_1_s[2] * (ctl->ref.vel[2] - nu[2]) + g->kp_1_s2[2] * eh;
    /* Body-frame components: a_body = nu_dot + w x v. */
    const float nu_dot[3] = {c * ax_w + s * ay_w + nu[2] * nu[1],
                             -s * ax_w + c * ay_w - nu[2] * nu[0], alpha};
    dyn_force_geometry(&ctl->config->model, &ctl->est.geom, nu, ctl->est.chain_rates, nu_dot,
                       force);
}

/*
 * The motors' torques @p tau_dist (plus their own gear friction where
 * @p friction) to duties, with one scale factor that keeps every motor within
 * its torque and duty limits; returns the scale.
 */
static inline __attribute__((always_inline)) float
limit_to_duties(const struct actuator_model *mot, const float tau_dist[DISTRIBUTION_NMOTOR],
                const float *rate, bool friction, float tau_out[ACTUATOR_NPOWERED],
                float duty_out[ACTUATOR_NPOWERED])
{
    const float duty_max = mot->duty_max;
    float tau[ACTUATOR_NPOWERED], gain[ACTUATOR_NPOWERED], offset[ACTUATOR_NPOWERED];
    float scale = 1.0f;
    for (unsigned k = 0; k < ACTUATOR_NPOWERED; k++) {
        const float omega = rate[k];
        /* The motor also overcomes its own gear's friction. */
        tau[k] = friction ? tau_dist[k] - actuator_friction_of(mot->viscous_nm_s[k],
                                                               mot->coulomb_nm[k], omega)
                          : tau_dist[k];
        /* actuator_duty_affine() with its constants derived once */
        gain[k] = mot->duty_per_nm[k];
        offset[k] = mot->emf_duty_s_rad[k] * omega;
        const float tau_max = mot->torque_max_nm[k];
        const float mag = fmath_absf(tau[k]);
        if (mag * scale > tau_max) {
            scale = tau_max / mag;
        }
        /*
         * Largest s with |offset + s d_tau| <= duty_max, computed only where
         * the torque pushes the duty over at the present scale; none if the
         * back-EMF alone is over. A NaN passes unlimited: the monitor turns
         * the motors off for it.
         */
        const float d_tau = gain[k] * tau[k];
        const float duty_scaled = offset[k] + scale * d_tau;
        /* Within the limit (most steps): one test for both sides. */
        if (fmath_absf(duty_scaled) > duty_max) {
            if (d_tau > 0.0f && duty_scaled > duty_max) {
                scale = fmath_minf(scale, fmath_maxf(0.0f, (duty_max - offset[k]) / d_tau));
            } else if (d_tau < 0.0f && duty_scaled < -duty_max) {
                scale = fmath_minf(scale, fmath_maxf(0.0f, (-duty_max - offset[k]) / d_tau));
            }
        }
    }
    for (unsigned k = 0; k < ACTUATOR_NPOWERED; k++) {
        const float limited = tau[k] * scale;
        tau_out[k] = limited;
        duty_out[k] = fmath_clamp_symf(offset[k] + gain[k] * limited, duty_max);
    }
    return scale;
}

/*
 * Operational force @p force to duties: passive-joint friction taken out of
 * it, distribution, own friction added, motor model, then one scale factor
 * that keeps every motor within its torque and duty limits.
 */
static inline __attribute__((always_inline)) float drive(const struct ctl *ctl,
                                                         const float force[3],
                                                         float tau_out[ACTUATOR_NPOWERED],
                                                         float duty_out[ACTUATOR_NPOWERED])
{
    const struct ctl_config *cfg = ctl->config;
    const struct actuator_model *mot = &cfg->motor;
    const float *rate = ctl->est.joint_rate_rad_s;

    const struct kin_geometry *geom = &ctl->est.geom;
    /* The force the motors deliver: @p force plus what the passive joints' friction takes. */
    float motor_force[3] = {force[0], force[1], force[2]};
    if (!mot->frictionless) {
        /* Wheel 3's gear friction acts on the platform through chain 3's rows. */
        const float *g3_theta = geom->g_theta[2];
        const float *g3_eta = geom->g_eta[2];
        const float f_theta3 =
            actuator_friction_of(mot->viscous_nm_s[ACTUATOR_DRIVE3],
                                 mot->coulomb_nm[ACTUATOR_DRIVE3], rate[ACTUATOR_DRIVE3]);
        const float f_phi3 =
            actuator_friction_of(mot->viscous_nm_s[ACTUATOR_STEER3],
                                 mot->coulomb_nm[ACTUATOR_STEER3], rate[ACTUATOR_STEER3]);
        /* g_phi = e_z - g_eta */
        motor_force[0] = force[0] - g3_theta[0] * f_theta3 + g3_eta[0] * f_phi3;
        motor_force[1] = force[1] - g3_theta[1] * f_theta3 + g3_eta[1] * f_phi3;
        motor_force[2] = force[2] - g3_theta[2] * f_theta3 - (1.0f - g3_eta[2]) * f_phi3;
    }
    float tau_dist[DISTRIBUTION_NMOTOR] = {0.0f, 0.0f, 0.0f, 0.0f};
    if (!cfg->least_floor_force) {
        (void)distribution_min_norm(geom, motor_force, tau_dist);
    } else {
        struct distribution_map map;
        if (distribution_prepare(geom, true, &map)) {
            distribution_apply(&map, motor_force, 0.0f, tau_dist);
            /* The quasi-static floor forces are tau/r (drive) and tau/d (steering):
             * the null component null_share minimising sum (w tau)^2, w = 1/r or 1/d. */
            const float wr = cfg->model.inv_r_1_m * cfg->model.inv_r_1_m;
            const float wd = cfg->model.inv_d_1_m * cfg->model.inv_d_1_m;
            const float w[DISTRIBUTION_NMOTOR] = {wr, wd, wr, wd};
            float num = 0.0f, den = 0.0f;
            for (unsigned k = 0; k < DISTRIBUTION_NMOTOR; k++) {
                num += w[k] * map.null_dir[k] * tau_dist[k];
                den += w[k] * map.null_dir[k] * map.null_dir[k];
            }
            const float null_share = den > 0.0f ? -num / den : 0.0f;
            for (unsigned k = 0; k < DISTRIBUTION_NMOTOR; k++) {
                tau_dist[k] += null_share * map.null_dir[k];
            }
        }
    }

    /* A copy without the friction terms, zeros for the default actuators: 60 instructions
     * less in the worst step (docs/step-cost.md). */
    return mot->frictionless ? limit_to_duties(mot, tau_dist, rate, false, tau_out, duty_out)
                             : limit_to_duties(mot, tau_dist, rate, true, tau_out, duty_out);
}

/*
 * Whether every value the step computed, the operational force, the joint
 * torques and the duties, is finite: a NaN or an infinity in any of them
 * makes their sum non-finite (so would a sum beyond the float range, which
 * no sane output reaches).
 */
static bool outputs_finite(const float force[3], const float tau[ACTUATOR_NPOWERED],
                           const float duty[ACTUATOR_NPOWERED])
{
    float sum = force[0] + force[1] + force[2];
    for (unsigned k = 0; k < ACTUATOR_NPOWERED; k++) {
        sum += tau[k];
    }
    for (unsigned k = 0; k < ACTUATOR_NPOWERED; k++) {
        sum += duty[k];
    }
    return fmath_isfinitef(sum);
}

void ctl_step(struct ctl *ctl, const struct ctl_inputs *inputs, float dt_s,
              struct ctl_outputs *outputs)
{
    const struct ctl_config *cfg = ctl->config;
    if ((inputs->flags & MONITOR_INPUT_TEST_NAN) != 0u) {
        ctl->est.joint_rate_rad_s[0] = __builtin_nanf(""); /* the observer's velocity state */
    }
    estimator_update(&ctl->est, &cfg->est, &cfg->model, inputs->counts, inputs->index_flags,
                     inputs->index_counts, dt_s);
    const uint32_t found =
        monitor_estimate(&ctl->monitor, &cfg->monitor, &cfg->est, &ctl->est, inputs->flags,
                         inputs->index_flags, inputs->index_counts, dt_s);
    if (inputs->command.seq != ctl->last_seq) {
        ctl->last_seq = inputs->command.seq;
        ctl->command_status = (uint8_t)apply_command(ctl, &inputs->command);
    }
    react(ctl, found); /* a fault found now overrides this step's command */
    update_reference(ctl, dt_s);
    if (ctl->faults != 0u && ctl->mode == CTL_MODE_HOLD) {
        /* The end of a fault's controlled stop: hold a moment, then off. */
        ctl->fault_hold_timer_s += dt_s;
        if (ctl->fault_hold_timer_s >= cfg->fault_hold_s) {
            ctl->mode = CTL_MODE_IDLE;
        }
    }

    const bool all_homed = homed(ctl);
    uint32_t status = all_homed ? CTL_STATUS_HOMED : 0u;
    if (monitor_rest(&ctl->monitor, &ctl->est, inputs->flags, dt_s)) {
        status |= CTL_STATUS_AT_REST;
    }
    /* The joint torques are kept for the telemetry (ctl_telemetry()). */
    float *tau = ctl->torque_nm;
    float scale = 1.0f;
    if (!ctl->est.valid) {
        ctl->faults |= CTL_FAULT_ESTIMATE;
        ctl->mode = CTL_MODE_IDLE;
    }
    if (ctl->mode == CTL_MODE_IDLE) {
        for (unsigned k = 0; k < ACTUATOR_NPOWERED; k++) {
            tau[k] = 0.0f;
            outputs->duty[k] = 0.0f;
        }
        for (int a = 0; a < 3; a++) {
            ctl->force[a] = 0.0f;
        }
    } else if (ctl->mode == CTL_MODE_HOMING && ctl->homing_phase < 2u) {
        homing_swivel(ctl, tau, outputs->duty);
        for (int a = 0; a < 3; a++) {
            ctl->force[a] = 0.0f;
        }
    } else {
        /* The estimator's geometry and joint rates serve the law and the drive. */
        float force[3];
        control_law(ctl, force);
        for (int a = 0; a < 3; a++) {
            ctl->force[a] = force[a];
        }
        scale = drive(ctl, force, tau, outputs->duty);
        if (scale < 1.0f) {
            status |= CTL_STATUS_SATURATED;
        }
    }
    /* While the motors run, the encoders and motors must agree with the fit. */
    const uint32_t late =
        monitor_outputs(&ctl->monitor, &cfg->monitor, &ctl->est, ctl->mode != CTL_MODE_IDLE, tau,
                        outputs_finite(ctl->force, tau, outputs->duty), scale, &ctl->ref);
    react(ctl, late);
    if ((late & MONITOR_FAULTS_IMMEDIATE) != 0u) {
        for (unsigned k = 0; k < ACTUATOR_NPOWERED; k++) {
            outputs->duty[k] = 0.0f; /* this very step */
            tau[k] = 0.0f;
        }
    }
    outputs->mode = (uint8_t)ctl->mode;
    outputs->command_status = ctl->command_status;
    outputs->status = status;
    outputs->faults = ctl->faults;
    ctl->limit_scale = scale;
}

void ctl_telemetry(const struct ctl *ctl, struct ctl_telemetry *tm)
{
    for (int a = 0; a < 3; a++) {
        tm->pose_est[a] = ctl->est.pose[a];
        tm->pose_des[a] = ctl->ref.pose[a];
        tm->nu_est[a] = ctl->est.nu[a];
        tm->phi_rad[a] = estimator_phi_rad(&ctl->est, &ctl->config->est, (unsigned)a);
        tm->force[a] = ctl->force[a];
    }
    tm->pose_des[2] = fmath_wrap_pi(ctl->ref.pose[2]);
    tm->residual_m_s = ctl->est.residual_m_s;
    for (unsigned k = 0; k < ACTUATOR_NPOWERED; k++) {
        tm->torque_nm[k] = ctl->torque_nm[k];
    }
    tm->limit_scale = ctl->limit_scale;
}

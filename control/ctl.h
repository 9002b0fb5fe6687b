/*
 * The control step: the one pure function that the firmware's control
 * interrupt, the host simulation, QEMU and log replay all call.
 *
 *   raw counts, index flags, command  ->  estimate -> reference -> law
 *   -> distribution -> motor model -> limits  ->  four duties, mode, telemetry
 *
 * The law is operational-space computed torque in the body frame,
 *   T = I_uu(phi) (nu_dot_d + Kv e_v + Kp e_p) + h(phi, nu),
 * with the pose and velocity errors formed in the world frame and rotated
 * into the present body frame, so they stay right while the platform turns
 * (docs/control.md). No hardware, no globals, no allocation: everything the
 * step knows comes in through struct ctl_inputs and goes out through
 * struct ctl_outputs.
 */
#ifndef OMNICASTER_CTL_H
#define OMNICASTER_CTL_H

#include <stdbool.h>
#include <stdint.h>

#include "actuator.h"
#include "distribution.h"
#include "estimator.h"
#include "monitor.h"
#include "robot.h"
#include "trajectory.h"

/** Operating mode. */
enum ctl_mode {
    CTL_MODE_IDLE = 0,       /**< motors off (zero duty) */
    CTL_MODE_HOLD = 1,       /**< hold the pose where the mode was entered */
    CTL_MODE_TRAJECTORY = 2, /**< follow a circle or ellipse from the pose at the start */
    CTL_MODE_VELOCITY = 3,   /**< follow a body-velocity setpoint (jerk limited) */
    CTL_MODE_STOPPING = 4,   /**< decelerate along the present motion, then hold */
    CTL_MODE_HOMING = 5,     /**< find the absolute steering angles (docs/control.md) */
};

/** What a command asks for. */
enum ctl_command_kind {
    CTL_CMD_NONE = 0,
    CTL_CMD_IDLE = 1,
    CTL_CMD_HOLD = 2,
    CTL_CMD_TRAJECTORY = 3,
    CTL_CMD_VELOCITY = 4,
    CTL_CMD_STOP = 5,
    CTL_CMD_HOME = 6,
    CTL_CMD_CLEAR_FAULT = 7, /**< clear the latched faults; only in IDLE (motors off) */
};

/** Result of the last command, in ctl_outputs.command_status. */
enum ctl_command_status {
    CTL_COMMAND_ACCEPTED = 0,
    CTL_COMMAND_REJECTED_VALUE = 1, /**< a value out of range or not finite */
    CTL_COMMAND_REJECTED_MODE = 2,  /**< not allowed now (for example not homed) */
    CTL_COMMAND_REJECTED_KIND = 3,  /**< unknown command */
};

/**
 * The present command. A command is taken once, when @c seq changes; the
 * same seq again is no new command.
 */
struct ctl_command {
    uint32_t seq;
    uint8_t kind;       /**< enum ctl_command_kind */
    uint8_t trajectory; /**< enum trajectory_kind, for CTL_CMD_TRAJECTORY */
    float semi_x_m;     /**< trajectory size (R, or A), 0.1..50 m */
    float semi_y_m;     /**< (R, or B), 0.1..50 m */
    float period_s;     /**< 1..3600 s */
    float velocity[3];  /**< for CTL_CMD_VELOCITY: body frame m/s, m/s, rad/s */
};

/** Everything the step reads. */
struct ctl_inputs {
    uint16_t counts[ACTUATOR_NJOINT];       /**< raw counters, motor order */
    uint8_t index_flags;                    /**< bit k: index on joint k since last step */
    uint16_t index_counts[ACTUATOR_NJOINT]; /**< counter latched at the index */
    uint8_t flags; /**< MONITOR_INPUT_*: a heartbeat or command arrived, the e-stop input */
    struct ctl_command command;
};

/**
 * Telemetry the step wants logged: gathered from the controller's state by
 * ctl_telemetry() when somebody reports it (telemetry frames, HIL outputs,
 * logs), not in every control step.
 */
struct ctl_telemetry {
    float pose_est[3];                  /**< odometry X, Y (m), beta (rad) */
    float pose_des[3];                  /**< reference X, Y (m), heading (rad, wrapped) */
    float nu_est[3];                    /**< body velocity */
    float phi_rad[3];                   /**< steering angles */
    float residual_m_s;                 /**< least-squares residual */
    float force[3];                     /**< operational force commanded (N, N, N m) */
    float torque_nm[ACTUATOR_NPOWERED]; /**< joint torques after limits */
    float limit_scale;                  /**< 1 = unlimited, < 1 = the whole command scaled down */
};

/** Everything the step writes. */
struct ctl_outputs {
    float duty[ACTUATOR_NPOWERED];  /**< signed duty, |duty| <= duty_max; sign = direction */
    uint8_t mode;                   /**< enum ctl_mode */
    uint8_t command_status;         /**< enum ctl_command_status of the last command */
    uint32_t status;                /**< CTL_STATUS_* bits: this step's condition */
    uint32_t faults;                /**< CTL_FAULT_* bits: what stopped the motors, latched */
    struct ctl_telemetry telemetry; /**< not written by ctl_step(): ctl_telemetry() fills it */
};

#define CTL_STATUS_HOMED     (1u << 0) /**< all three steering angles are absolute */
#define CTL_STATUS_SATURATED (1u << 1) /**< the command was scaled to a limit this step */
#define CTL_STATUS_AT_REST   (1u << 2) /**< at rest (monitor_rest()): motion may start */

/*
 * Faults latch until a CLEAR_FAULT command given in IDLE; while one is set,
 * only IDLE, STOP and CLEAR_FAULT are taken. Bits 2-14 are monitor.h's
 * MONITOR_FAULT_*; the reaction to each is in docs/safety.md: motors off at
 * once (IDLE), or a controlled stop along the path, a short hold, then off.
 */
#define CTL_FAULT_ESTIMATE       (1u << 0) /**< the fit failed (non-finite input): off */
#define CTL_FAULT_HOMING_TIMEOUT (1u << 1) /**< a homing phase took over its timeout: off */

/** Feedback gains: per axis x, y (world, m) and heading (rad). */
struct ctl_gains {
    float kp_1_s2[3];
    float kv_1_s[3];
    float pos_error_max_m; /**< pose error is limited to this before the law */
    float heading_error_max_rad;
};

/** Constant configuration: model, actuators, gains, limits. */
struct ctl_config {
    struct robot_model model;    /**< the controller's model (full or platform only) */
    struct actuator_model motor; /**< derived from act */
    struct ctl_gains gains;
    struct trajectory_limits velocity_limits;
    /**
     * The controlled stop's limits (STOP, and the faults that stop): accel_max
     * the deceleration, 1 m/s^2 on x and y and 3 rad/s^2 on the heading by
     * default. A path slows along itself at the first of accel_max[0] on the
     * speed and accel_max[2] on the turn rate; a velocity setpoint ramps to
     * zero on each body axis with these limits (jerk_max as the velocity
     * mode's), docs/control.md.
     */
    struct trajectory_limits stop_limits;
    float fault_hold_s; /**< after a fault's controlled stop, hold this long, then off */
    /**
     * The null-space choice of the four-motor distribution: false (default)
     * minimum norm; true the least sum of squared floor forces, drive torque / r
     * and steering torque / d (the internal-force regulation, docs/control.md).
     * The two coincide when r = d, as on the default robot.
     */
    bool least_floor_force;
    struct {
        float steer_rate_rad_s;  /**< swivel rate of casters 1 and 2 while homing */
        float rate_gain_nm_s;    /**< steering rate servo, N m per rad/s */
        float circle_radius_m;   /**< translation circle that swivels caster 3 */
        float circle_rate_rad_s; /**< its angular rate */
        float phase_timeout_s;   /**< a phase that takes longer fails the homing */
    } homing;
    struct actuator_params act;
    struct monitor_config monitor;
    struct estimator_config est;
};

/** Mutable state of the step. */
struct ctl {
    const struct ctl_config *config;
    struct estimator est;
    enum ctl_mode mode;
    uint32_t last_seq;
    uint8_t command_status;
    struct trajectory_path path;
    float path_time_s;
    float path_time_carry; /**< Kahan compensation of path_time_s (fmath_accumulate) */
    float path_rate;       /**< kappa: path seconds per second (1 while running) */
    struct trajectory_velocity velocity;
    float velocity_target[3];
    float ref_pose[3]; /**< HOLD / VELOCITY reference pose (heading in [-pi, pi), as est's) */
    float ref_pose_carry[3];
    struct trajectory_point ref; /**< this step's reference, heading as ref_pose's */
    bool stop_from_trajectory;
    uint8_t homing_phase; /**< 0, 1: swivel caster 1, 2; 2: circle for caster 3 */
    float homing_time_s;  /**< time in the present phase */
    float homing_time_carry;
    float homing_start[3];
    uint32_t faults; /**< CTL_FAULT_* latched */
    struct monitor monitor;
    float fault_hold_timer_s;
    /* The last step's command, for ctl_telemetry(). */
    float force[3];                     /**< operational force (N, N, N m) */
    float torque_nm[ACTUATOR_NPOWERED]; /**< joint torques after limits */
    float limit_scale;                  /**< 1 = unlimited */
};

/**
 * Fill @p config for the robot @p robot (already including reflected rotor
 * inertias, see actuator_reflect_rotors()) and actuators @p act, with the
 * documented default gains and limits (docs/control.md).
 * @param wheel_dynamics false: the controller's model is the platform only
 * @return false if the parameters do not check.
 * Context: init.
 */
bool ctl_config_default(struct ctl_config *config, const struct robot_params *robot,
                        const struct actuator_params *act, bool wheel_dynamics);

/**
 * Start in CTL_MODE_IDLE with the first counter reading @p counts and the
 * robot at rest at @p pose. @p known_phi_rad: see estimator_init().
 * Context: init.
 */
void ctl_init(struct ctl *ctl, const struct ctl_config *config,
              const uint16_t counts[ACTUATOR_NJOINT], const float pose[3],
              const float known_phi_rad[ROBOT_NCHAIN]);

/**
 * One control period of @p dt_s (1e-4..2e-3 s). Pure apart from @p ctl.
 * Context: the control interrupt; bounded time, never blocks.
 */
void ctl_step(struct ctl *ctl, const struct ctl_inputs *inputs, float dt_s,
              struct ctl_outputs *outputs);

/**
 * The telemetry of the last ctl_step() (of ctl_init() before any). Whoever
 * reports a step calls it after that step and before the next.
 * Context: any, with the control step held off while it runs.
 */
void ctl_telemetry(const struct ctl *ctl, struct ctl_telemetry *tm);

#endif /* OMNICASTER_CTL_H */

/*
 * Closed loop on the host: the control step of control/ against the plant
 * (the oracle run forward with motors and encoders), one control period at a
 * time, exactly as the firmware's interrupt would run it.
 */
#ifndef OMNICASTER_SIM_H
#define OMNICASTER_SIM_H

#include <stdbool.h>
#include <stdio.h>

#include "ctl.h"
#include "params_file.h"
#include "simplant.h"
#include "trajectory.h"

/** Fault injection (--inject KIND@SECONDS). */
enum sim_inject {
    SIM_INJECT_NONE = 0,
    SIM_INJECT_ENCODER_GLITCH,  /**< drive 1's counter jumps by 20000 counts for one sample */
    SIM_INJECT_ENCODER_STUCK,   /**< drive 1's counter freezes */
    SIM_INJECT_LINK_LOSS,       /**< the heartbeats (every 20 ms) stop */
    SIM_INJECT_ESTOP,           /**< the e-stop input goes active */
    SIM_INJECT_MOTOR_STALL,     /**< drive 1 jams (a 100 N m brake; exact plant) */
    SIM_INJECT_NAN,             /**< a NaN in the control step's state */
    SIM_INJECT_ENCODERS_FROZEN, /**< all six counters hold (the encoders' supply lost) */
    SIM_INJECT_OPEN_LEAD,       /**< drive 1's winding open: no current, no torque (exact plant) */
    SIM_INJECT_OBSTACLE,        /**< the platform held where it is: a stiff spring-damper (exact) */
    SIM_INJECT_COUNT_LOSS,      /**< drive 1's counter drops one count in every 100 */
};

struct sim_options {
    enum trajectory_kind trajectory;
    float duration_s;               /**< <= 0: the trajectory's period plus 1 s of hold */
    float period_s;                 /**< <= 0: the paper's period (60 s circle, 30 s ellipse) */
    bool home;                      /**< start unhomed and home first */
    bool velocity_mode;             /**< follow velocity[] instead of the trajectory */
    float velocity[3];              /**< body-frame setpoint (m/s, m/s, rad/s) */
    bool have_initial_phi;          /**< false: (90, 90, 90) deg, or (40, 200, 298) deg with home */
    double initial_phi_rad[3];      /**< the plant's steering angles at the start */
    float stop_at_s;                /**< > 0: send the stop command at this time */
    float rate_hz;                  /**< control rate, 100..20000 */
    bool controller_wheel_dynamics; /**< false: the controller uses the platform-only model */
    struct params_set plant;        /**< the robot that is simulated */
    struct params_set controller;   /**< the robot the controller believes in */
    double plant_substep_s;         /**< RK4 substep, at most 1e-4 */
    enum simplant_kind plant_kind;  /**< exact (default) or MuJoCo */
    double mujoco_timestep_s;       /**< MuJoCo's step, at most 1e-3; default 2.5e-4 */
    float wheel_slip_at_s;          /**< > 0: at this time wheel_slip_wheel loses grip (MuJoCo) */
    int wheel_slip_wheel;           /**< 0..2 */
    float wheel_slip_friction;      /**< its friction coefficient from then on */
    FILE *csv;                      /**< per-tick log, or NULL */
    /*
     * Where the control step runs: NULL, ctl_step() on the host; otherwise
     * these (the firmware over its link: omnicaster hil, tests-host/cli/hil.c).
     * remote_start gets the first sample's counts and the controller's start
     * (phi NULL: unknown, home first); remote_step returns the duties as applied.
     * Each returns 0, or -1 to end the run (sim_result.remote_failed).
     */
    int (*remote_start)(void *ctx, const uint16_t counts[6], const float pose[3],
                        const float *phi_rad);
    int (*remote_step)(void *ctx, const struct ctl_inputs *in, float dt_s, struct ctl_outputs *out);
    void *remote_ctx;
    float
        remote_latency_s; /**< the link's delay to the remote step (a command takes effect later) */
    int encoder_noise_counts; /**< > 0: each count jitters uniformly within +-N (seeded) */
    bool least_floor_force;   /**< the controller's null-space choice (ctl_config) */
    enum sim_inject inject;   /**< a fault injected at inject_at_s (docs/safety.md) */
    bool progress; /**< a progress line on stderr twice a second (set when it is a terminal) */
    float inject_at_s;
};

/* Residual (m/s) that counts as detected slip: 7.5 times the nominal runs' largest. */
#define SIM_SLIP_RESIDUAL_M_S 2e-3

struct sim_result {
    double rms_pos_mm, max_pos_mm; /**< true position against the reference */
    double rms_heading_mrad, max_heading_mrad;
    double max_duty;
    double final_pos_mm;           /**< position error at the last step */
    double final_speed_m_s;        /**< true platform speed at the last step */
    double final_nu[3];            /**< true body velocity at the last step */
    double final_steer_rate_rad_s; /**< largest true steering rate at the last step */
    int final_mode;
    double homing_s;           /**< time the homing took */
    double homing_phi_err_rad; /**< largest steering-angle error right after homing */
    bool homing_failed;        /**< enum ctl_mode at the last step */
    double max_residual_m_s;
    long steps;
    long saturated_steps;
    bool plant_failed;                 /**< the plant could not integrate (non-finite state) */
    double rms_slip_m_s, max_slip_m_s; /**< the plant's true slip (0 on the exact plant) */
    double rms_residual_m_s;           /**< the estimator's least-squares residual */
    double slip_detected_s; /**< wheel-slip fault to residual > SIM_SLIP_RESIDUAL_M_S; -1: never */
    char plant_error[160];  /**< why the plant did not start, if it did not */
    bool remote_failed;     /**< the remote control step gave up (link, board) */
    uint32_t faults;        /**< the controller's latched faults at the end */
    uint32_t first_fault;   /**< the fault bits that appeared first after the injection */
    double detect_ms;       /**< from the injection to the first new fault; -1: none */
    double zero_duty_ms;    /**< from the injection until every duty is zero for good; -1: never */
    const char
        *fault_name; /**< set by a caller that judged the fault itself (a board's), or NULL */
};

/** Defaults: paper circle, 1 kHz, full model, SPEC robot for both sides. */
void sim_options_default(struct sim_options *options);

/**
 * Run the closed loop. @return 0, or -1 if the controller's config does not
 * check or the plant does not start (then result->plant_error says why).
 */
int sim_run(const struct sim_options *options, struct sim_result *result);

/** The kinds --inject takes, for the usage texts. */
#define SIM_INJECT_KINDS                                                                           \
    "encoder-glitch, encoder-stuck, encoders-frozen, count-loss, link-loss, estop, motor-stall, "  \
    "open-lead, obstacle, nan"

/** Parse "KIND@SECONDS" (--inject). @return false if it is not one. */
bool sim_parse_inject(const char *text, struct sim_options *options);

/** The name of the lowest fault bit of @p faults ("none" for 0), as --inject names them. */
const char *sim_fault_name(uint32_t faults);

/** Print the result: line of sim and hil (@p extra appended, may be ""). */
void sim_print_result(const struct sim_options *options, const struct sim_result *result,
                      const char *extra);

/** Multiply every mass and inertia of @p set by @p factor (controller mismatch studies). */
void sim_scale_inertia(struct params_set *set, float factor);

#endif /* OMNICASTER_SIM_H */

/*
 * Fault detection of the control step (docs/safety.md): the checks that
 * need no hardware, so that the firmware, the host simulation, QEMU and log
 * replay all detect the same faults at the same step. ctl_step() calls it;
 * the firmware adds what only it can see (control-tick overrun).
 */
#ifndef OMNICASTER_MONITOR_H
#define OMNICASTER_MONITOR_H

#include <stdbool.h>
#include <stdint.h>

#include "actuator.h"
#include "estimator.h"

/* Fault bits, as in ctl_outputs.faults (ctl.h adds the controller's own). */
#define MONITOR_FAULT_GLITCH     (1u << 2)  /**< an encoder jumped: impossible speed or reversal */
#define MONITOR_FAULT_STUCK      (1u << 3)  /**< an encoder stood still while the fit moved it */
#define MONITOR_FAULT_INDEX      (1u << 4)  /**< an index pulse off its angle, or missing */
#define MONITOR_FAULT_RESIDUAL   (1u << 5)  /**< the six encoders disagree (slip) for too long */
#define MONITOR_FAULT_NAN        (1u << 6)  /**< a NaN or infinity in the step's state or outputs */
#define MONITOR_FAULT_SATURATION (1u << 7)  /**< the command scaled down hard for too long */
#define MONITOR_FAULT_LINK       (1u << 8)  /**< no command or heartbeat within the timeout */
#define MONITOR_FAULT_ESTOP      (1u << 9)  /**< the e-stop input */
#define MONITOR_FAULT_STALL      (1u << 10) /**< a motor driven hard but not turning */

/** Faults after which the estimate cannot be trusted, or the motors must not run: off now. */
#define MONITOR_FAULTS_IMMEDIATE                                                                   \
    (MONITOR_FAULT_GLITCH | MONITOR_FAULT_STUCK | MONITOR_FAULT_NAN | MONITOR_FAULT_ESTOP |        \
     MONITOR_FAULT_STALL)
/** Faults with a trustworthy estimate: a controlled stop along the path, then off. */
#define MONITOR_FAULTS_STOP                                                                        \
    (MONITOR_FAULT_INDEX | MONITOR_FAULT_RESIDUAL | MONITOR_FAULT_SATURATION | MONITOR_FAULT_LINK)

/* ctl_inputs.flags */
#define MONITOR_INPUT_HEARTBEAT 0x01u /**< a command or heartbeat arrived since the last step */
#define MONITOR_INPUT_ESTOP     0x02u /**< the e-stop input is active */
/**
 * Fault injection only (omnicaster sim/hil --inject nan): the step's state
 * is corrupted with a NaN before it runs. The firmware passes it on only in
 * hardware-in-the-loop mode, from the host's sample.
 */
#define MONITOR_INPUT_TEST_NAN 0x80u

struct monitor_config {
    float max_delta_counts[ACTUATOR_NJOINT];    /**< per second: fastest possible joint, counts/s */
    float max_accel_counts_s2[ACTUATOR_NJOINT]; /**< largest possible change of it, counts/s^2 */
    float delta_margin_counts; /**< added to both (quantization, sampling jitter) */
    float stuck_rate_rad_s;    /**< a joint the fit turns faster than this must count */
    float stuck_time_s;
    float stall_torque_nm[ACTUATOR_NPOWERED]; /**< |torque| at or above this ... */
    float stall_rate_rad_s;                   /**< ... with the joint slower than this ... */
    float stall_time_s;                       /**< ... for this long: stalled */
    float residual_max_m_s;
    float residual_time_s;
    float index_tolerance_counts; /**< an index this far from where the count puts it */
    float steer_counts_per_rev[3];
    float steer_rad_per_count[3]; /**< the estimator's (its counts' angles) */
    float index_rad[3];           /**< steering angle of each index pulse */
    float index_band_rad;         /**< half-width of the band around it (no flicker) */
    uint8_t index_missing_max;    /**< index angle passed this many times without a pulse */
    float saturation_scale;       /**< limit_scale below this ... */
    float saturation_time_s;      /**< ... for this long */
    float link_timeout_s;         /**< after the first heartbeat */
};

/** The limits in the units a step works in, made when the period changes. */
struct monitor_limits {
    float dt_s; /**< the period they were made for (0: not yet made) */
    /** the largest step of each joint, in counts, squared: a counter difference d is
     * a jump where d d is above it (-1: every d; at most 2^30, above every d d) */
    int32_t jump_max_counts2[ACTUATOR_NJOINT];
    int32_t reversal_max_counts[ACTUATOR_NJOINT];
    /* Each time of monitor_config in periods, rounded to the nearest, at least 1. */
    uint32_t stuck_steps;
    uint32_t stall_steps;
    uint32_t residual_steps;
    uint32_t saturation_steps;
    uint32_t link_steps;
    /*
     * Bounds of the integer pre-test of the stuck and stall checks, on a float's
     * bits shifted left by one (its magnitude's order): |fit rate| <= stuck rate
     * where below stuck_rate_bound, |torque| < stall level where below its
     * stall_torque_bound; a NaN is below neither.
     */
    uint32_t stuck_rate_bound;
    uint32_t stall_torque_bound[ACTUATOR_NPOWERED];
    /* Copies of monitor_config's, next to the rest of a step's (fewer address computations). */
    float residual_max_m_s;
    float saturation_scale;
};

/*
 * The index-side check's windows are defined in binary angles, 2^32 to the
 * turn, so that a difference to the index angle wraps at +-pi by itself; a
 * steering count's binary angle is that of its angle (estimator_count_angle_rad()).
 * The binary angles grow with the count through one turn, so a window's
 * counts are one run of counts modulo the turn: made once from the binary
 * angles, they let a step test the estimator's count as it is. A step scales
 * the count c, in [0, n), by the chain's count_scale K = floor(2^32 / n): the
 * scaled counts keep their order through the turn, so that the run is one
 * range of 32-bit values modulo 2^32, and c is in the window where
 * last - c K < width (unsigned, modulo 2^32; monitor.c's window_scaled()).
 */
struct monitor_window {
    uint32_t last;  /**< width - 1 above the scaled first count (modulo 2^32) ... */
    uint32_t width; /**< ... and the scaled value, from the first count's, just past the
                         run (0: no count) */
};

struct monitor_index {
    struct monitor_window watch; /**< the counts that change the side; none while not homed */
    int32_t counts_per_rev;      /**< of the steering joint, n */
    uint32_t count_scale;        /**< K = floor(2^32 / n) (monitor_window) */
    int32_t offset_counts;       /**< the steering offset after the last index pulse */
    /*
     * The slip test on the difference d of two offsets, |d| < n: the offset moved by
     * min(|d|, n - |d|) counts, a slip where that is above index_tolerance_counts
     * in whole counts T (monitor.c's whole_counts_below()), which is where |d| is in
     * [T + 1, n - T - 1]: where |d| - slip_low < slip_span (unsigned).
     */
    uint32_t slip_low;  /**< T + 1 */
    uint32_t slip_span; /**< the run's length (0: no slip, UINT32_MAX: every pulse) */
    int8_t side;        /**< -1, +1: which side of the index angle; 0 unknown */
    bool homed;         /**< the estimator's homed flag after the last index pulse */
    bool seen;          /**< an index pulse since the last pass */
    uint8_t missing;    /**< passes in a row without a pulse */
    /* The side windows, from the index angle: (+band, +1 rad), (-1 rad, -band), and
     * both with the band between (the side not known). */
    struct monitor_window pos, neg, both;
};

struct monitor {
    struct monitor_limits limits;
    int32_t last_delta[ACTUATOR_NJOINT]; /**< the estimator's delta_counts of the last step */
    /* Persistence timers: periods in a row with the condition (saturate at the limit). */
    uint32_t stuck_steps[ACTUATOR_NJOINT];
    uint32_t stall_steps[ACTUATOR_NPOWERED];
    uint32_t residual_steps;
    uint32_t saturation_steps;
    /** the link timer: 0 before the first heartbeat (not armed), then 1 + the periods
     * since the last one, up to 1 + limits.link_steps */
    uint32_t link_count;
    bool timers_running; /**< a stuck_steps or stall_steps is not zero */
    /** this step's: a counter stood still while |its fit rate| may be above the stuck
     * rate (stuck_rate_bound; set by monitor_estimate(), read by monitor_outputs()) */
    bool still_fast;
    bool all_homed; /**< every steering angle known (changes only at an index pulse) */
    struct monitor_index index[3];
};

/** Defaults from the actuators (docs/safety.md gives each value and why). Context: init. */
void monitor_config_default(struct monitor_config *config, const struct actuator_params *act,
                            const struct estimator_config *est);

/**
 * Start from the estimator @p est just initialised (its steering offsets
 * and homed flags; no motion before its first step), with the
 * configuration @p c the steps will be given (index angles and band).
 * Context: init.
 */
void monitor_init(struct monitor *m, const struct monitor_config *c, const struct estimator *est);

/**
 * Everything before the control law, called after estimator_update(): the
 * counts (glitches, from the estimator's delta_counts of this step), the
 * input flags (e-stop, link), index consistency, the residual and a
 * non-finite estimate. For the index check the monitor
 * keeps each steering offset and homed flag as of the chain's last index
 * pulse (the estimator changes them there only) and compares at the next.
 * @param flags       MONITOR_INPUT_* of this step
 * @param index_flags bit k: joint k's index fired (as given to the estimator)
 * @param dt_s        control period, 1e-4..2e-3 s
 * @return MONITOR_FAULT_* found. Context: the control step.
 */
uint32_t monitor_estimate(struct monitor *m, const struct monitor_config *c,
                          const struct estimator *est, uint8_t flags, uint8_t index_flags,
                          float dt_s);

/**
 * The step's outputs: non-finite values, persistent saturation, and, while
 * the motors run, stuck encoders (against the estimator's chain_rates, the
 * least-squares fit of all six encoders) and stalled motors.
 * @param motors_on    the motors run (not IDLE); the stuck and stall checks
 *                     both also wait for every steering angle to be homed
 *                     (for the stuck check the fit's prediction is no
 *                     reference before)
 * @param torque_nm    the joint torques after limits
 * @param output_sum   the sum of every value the step computed (operational
 *                     force, torques, duties): not finite if any of them is not
 * @param limit_scale  the drive's scale, 1 = unlimited
 * The period is the one monitor_estimate() was given this step, and @p est
 * the estimator it was given, unchanged since (the stuck check's pre-test on
 * the counts and the fit is monitor_estimate()'s).
 * @return MONITOR_FAULT_* found. Context: the control step.
 */
uint32_t monitor_outputs(struct monitor *m, const struct monitor_config *c,
                         const struct estimator *est, bool motors_on,
                         const float torque_nm[ACTUATOR_NPOWERED], float output_sum,
                         float limit_scale);

#endif /* OMNICASTER_MONITOR_H */

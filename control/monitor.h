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
    float index_rad[3];        /**< steering angle of each index pulse */
    float index_band_rad;      /**< half-width of the band around it (no flicker) */
    uint8_t index_missing_max; /**< index angle passed this many times without a pulse */
    float saturation_scale;    /**< limit_scale below this ... */
    float saturation_time_s;   /**< ... for this long */
    float link_timeout_s;      /**< after the first heartbeat */
};

struct monitor {
    uint16_t last_counts[ACTUATOR_NJOINT];
    int32_t last_delta[ACTUATOR_NJOINT];
    float limits_dt_s; /**< the period the limits below were made for */
    int32_t jump_max[ACTUATOR_NJOINT];
    int32_t reversal_max[ACTUATOR_NJOINT];
    float stuck_s[ACTUATOR_NJOINT];
    float stall_s[ACTUATOR_NPOWERED];
    float residual_s;
    float saturation_s;
    float link_s;
    bool link_armed;
    int8_t index_side[3]; /**< -1, +1: which side of the index angle; 0 unknown */
    bool index_seen[3];   /**< an index pulse since the last pass */
    uint8_t index_missing[3];
};

/** Defaults from the actuators (docs/safety.md gives each value and why). Context: init. */
void monitor_config_default(struct monitor_config *config, const struct actuator_params *act,
                            const struct estimator_config *est);

/** Start from the first counter reading. Context: init. */
void monitor_init(struct monitor *m, const uint16_t counts[ACTUATOR_NJOINT]);

/**
 * The raw counts and input flags, before the estimator sees them: glitches,
 * e-stop, link. @return MONITOR_FAULT_* found. Context: the control step.
 */
uint32_t monitor_inputs(struct monitor *m, const struct monitor_config *c,
                        const uint16_t counts[ACTUATOR_NJOINT], uint8_t flags, float dt_s);

/**
 * The estimate after the estimator: index consistency (@p offset_before and
 * @p homed_before are the steering offsets and homed flags before this
 * step's update), residual, non-finite state. Context: the control step.
 */
uint32_t monitor_estimate(struct monitor *m, const struct monitor_config *c,
                          const struct estimator *est, const int32_t offset_before[3],
                          const bool homed_before[3], uint8_t index_flags, float dt_s);

/**
 * The step's outputs: non-finite values, persistent saturation, and, while
 * the motors run, stuck encoders and stalled motors. @p fit_rate_rad_s: each
 * joint's rate as the least-squares fit of all six encoders says (NULL when
 * the motors are off). Context: the control step.
 */
uint32_t monitor_outputs(struct monitor *m, const struct monitor_config *c,
                         const struct estimator *est, const float *fit_rate_rad_s,
                         const float torque_nm[ACTUATOR_NPOWERED], const float *values, unsigned n,
                         float limit_scale, float dt_s);

#endif /* OMNICASTER_MONITOR_H */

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
#include "trajectory.h"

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
#define MONITOR_FAULT_FROZEN     (1u << 11) /**< every counter still while the reference moves */
#define MONITOR_FAULT_COUNT      (1u << 12) /**< a drive's counts between index pulses are off */
#define MONITOR_FAULT_FOLLOWING  (1u << 13) /**< the pose too far from the reference too long */
#define MONITOR_FAULT_OBSTACLE   (1u << 14) /**< the platform stands while the reference moves */

/** Faults after which the estimate cannot be trusted, or the motors must not run: off now. */
#define MONITOR_FAULTS_IMMEDIATE                                                                   \
    (MONITOR_FAULT_GLITCH | MONITOR_FAULT_STUCK | MONITOR_FAULT_NAN | MONITOR_FAULT_ESTOP |        \
     MONITOR_FAULT_STALL | MONITOR_FAULT_FROZEN | MONITOR_FAULT_OBSTACLE)
/** Faults with a trustworthy estimate: a controlled stop along the path, then off. */
#define MONITOR_FAULTS_STOP                                                                        \
    (MONITOR_FAULT_INDEX | MONITOR_FAULT_RESIDUAL | MONITOR_FAULT_SATURATION |                     \
     MONITOR_FAULT_LINK | MONITOR_FAULT_COUNT | MONITOR_FAULT_FOLLOWING)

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
    float max_rate_counts_s[ACTUATOR_NJOINT];   /**< fastest possible joint, counts/s */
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
    float index_band_rad;         /**< half-width of the band around it (no flicker) */
    uint8_t index_missing_max;    /**< index angle passed this many times without a pulse */
    float saturation_scale;       /**< limit_scale below this ... */
    float saturation_time_s;      /**< ... for this long */
    float link_timeout_s;         /**< after the first heartbeat */
    /** the reference moves faster than these: then every counter still for stuck_time_s is
     * frozen encoders, and the platform standing for obstacle_time_s an obstacle */
    float moving_speed_m_s;
    float moving_rate_rad_s;
    int32_t drive_index_counts;    /**< counts from one drive index pulse to the next */
    int32_t drive_index_tolerance; /**< counts off that are a count loss */
    float following_max_m;         /**< position error (world, norm) above this ... */
    float following_max_rad;       /**< ... or heading error above this ... */
    float following_time_s;        /**< ... for this long */
    /** with the platform slower than a quarter of the reference's speed plus the first and
     * a quarter of its turn rate plus the second: held (an obstacle) */
    float obstacle_speed_m_s;
    float obstacle_rate_rad_s;
    float obstacle_time_s; /**< ... for this long */
};

/** The limits in the units a step works in, made when the period changes. */
struct monitor_limits {
    float dt_s; /**< the period they were made for (0: not yet made) */
    /** the largest step of each joint, in counts, squared: a counter difference d is
     * a jump where d d is above it (-1: every d; at most 2^30, above every d d) */
    int32_t jump_max_counts2[ACTUATOR_NJOINT];
    int32_t reversal_max_counts[ACTUATOR_NJOINT];
    /** index_tolerance_counts in whole counts: a steering offset that moved by more
     * counts than this moved by more than the tolerance (-1: any move, a negative
     * tolerance; INT32_MAX: none, a NaN or one above every move) */
    int32_t index_tolerance_counts;
    /* Each time of monitor_config in periods, rounded to the nearest, at least 1. */
    uint32_t stuck_steps;
    uint32_t stall_steps;
    uint32_t residual_steps;
    uint32_t saturation_steps;
    uint32_t link_steps;
    uint32_t following_steps;
    uint32_t obstacle_steps;
};

/*
 * The index watch of one steering chain. Its index pulse fires at the
 * estimator's steer_index_rad; the estimator re-homes on every pulse, so an
 * offset that moved since the last pulse is a count slip. Between pulses the
 * monitor follows which side of the index angle the steering is on (within
 * 1 rad of it, beyond a band against flicker): a change of side is a pass,
 * and a pass without a pulse is counted.
 */
struct monitor_index {
    int32_t offset_counts; /**< the steering offset after the last index pulse */
    int8_t side;           /**< -1, +1: which side of the index angle; 0 unknown */
    bool homed;            /**< the estimator's homed flag after the last index pulse */
    bool seen;             /**< an index pulse since the last pass */
    uint8_t missing;       /**< passes in a row without a pulse */
};

/*
 * The slow checks' round (docs/safety.md): the checks whose times are tens of
 * milliseconds and more run in one slot of a round of MONITOR_ROUND_STEPS
 * steps, and each counts the round's periods when it runs. Glitch, e-stop,
 * NaN, the link (a counter) and the index pulses stay in every step. A slot
 * holds one joint's check, so that no step carries all of them:
 *
 *   slot   0 .. 5             6 .. 9                      0           1
 *          stuck, joint 0..5  stall, powered joint 0..3   saturation  residual
 *
 *   slot   2          3      5                6 .. 8              9
 *          obstacle   rest   following error  count, drive 1..3   frozen (all six still)
 *
 * The obstacle comes before the stall checks (a held platform is no stall),
 * the frozen check after the six stuck checks whose stillness it reads; the
 * rest sit where the worst step (a STOP during a velocity ramp) costs least
 * (docs/step-cost.md).
 *
 * Ten steps: the default times at 1 kHz (20 ms, 50 ms, 100 ms, 2 s) are
 * whole rounds, and each fault comes within a round of its time (a count
 * loss within a round of the index pulse that shows it).
 */
#define MONITOR_ROUND_STEPS     10u
#define MONITOR_SLOT_STALL      6u /**< 6..9: the stall checks of the powered joints 0..3 */
#define MONITOR_SLOT_SATURATION 0u
#define MONITOR_SLOT_RESIDUAL   1u
#define MONITOR_SLOT_COUNT      6u /**< 6..8: the count checks of drives 1..3 */
#define MONITOR_SLOT_FOLLOWING  5u
#define MONITOR_SLOT_OBSTACLE   2u
#define MONITOR_SLOT_FROZEN     9u /**< after the round's stuck checks (slots 0..5) */
_Static_assert(MONITOR_SLOT_STALL == ACTUATOR_NJOINT &&
                   MONITOR_ROUND_STEPS == ACTUATOR_NJOINT + ACTUATOR_NPOWERED,
               "a stuck slot per joint, then a stall slot per powered joint");

struct monitor {
    struct monitor_limits limits;
    int32_t last_delta[ACTUATOR_NJOINT]; /**< the estimator's delta_counts of the last step */
    /** each counter's raw reading at the last stuck check: a counter that reads the
     * same a round later stood still for the whole round */
    uint16_t stuck_count[ACTUATOR_NJOINT];
    /* Persistence timers: periods with the condition, a round at a time (saturate at the
     * limit plus a round). */
    uint32_t stuck_steps[ACTUATOR_NJOINT];
    uint32_t stall_steps[ACTUATOR_NPOWERED];
    uint32_t residual_steps;
    uint32_t saturation_steps;
    uint32_t frozen_steps;
    uint32_t following_steps;
    uint32_t obstacle_steps;
    uint8_t still_mask; /**< bit k: joint k's counter still at its last stuck check */
    /** the controller follows a path, its stop or the hold after it (ctl.c sets it with
     * each motion command): the following error is checked there only */
    bool on_path;
    bool held; /**< the obstacle check's condition at its last run (the stall check waits) */
    /** each drive's counter at its index pulse as the last count check saw it; bit k of
     * drive_index_seen: drive joint k had one since the start */
    uint16_t drive_index_count[ACTUATOR_NJOINT];
    uint8_t drive_index_seen;
    /** each drive's counter latched at its latest index pulse, and bit k of drive_pulsed:
     * joint k had one since its last count check */
    uint16_t drive_latch[ACTUATOR_NJOINT];
    uint8_t drive_pulsed;
    /** the link timer, counted every step: 0 before the first heartbeat (not armed),
     * then 1 + the periods since the last one, up to 1 + limits.link_steps */
    uint32_t link_count;
    bool all_homed; /**< every steering angle known (changes only at an index pulse) */
    uint8_t slot;   /**< this step's slot of the round (set by monitor_estimate()) */
    /**
     * The chain whose index side this step finds, 0, 1, 2 in turn: a side is a
     * turn of the steering of 1 rad less the band (0.93 rad by default), and a
     * steering joint turns at most 30 rad/s (1.5 times the motor's no-load speed
     * through the 50:1 gear), 0.18 rad in three periods of 2 ms: no side is missed.
     */
    uint8_t watch_chain;
    struct monitor_index index[3];
    /* The rest check (monitor_rest()): its own fields, at the end. */
    float rest_s; /**< time at rest so far, a round at a time (saturates at the limit) */
    bool at_rest; /**< rest_s has reached MONITOR_REST_TIME_S */
};

/** Defaults from the actuators (docs/safety.md gives each value and why). Context: init. */
void monitor_config_default(struct monitor_config *config, const struct actuator_params *act,
                            const struct estimator_config *est);

/**
 * Start from the estimator @p est just initialised (its steering offsets
 * and homed flags; no motion before its first step). Context: init.
 */
void monitor_init(struct monitor *m, const struct estimator *est);

/**
 * Everything before the control law, called after estimator_update(), once
 * a step: the counts (glitches, from the estimator's delta_counts of this
 * step), the input flags (e-stop, link), index consistency,
 * the residual in its slot and a non-finite estimate. It starts the step's
 * slot of the round (struct monitor's slot). For the index check the monitor
 * keeps each steering offset and homed flag as of the chain's last index
 * pulse (the estimator changes them there only) and compares at the next.
 * @param config      the monitor's limits and times
 * @param est_config  the estimator's configuration @p est runs with (its
 *                    counts per turn and index angles)
 * @param flags       MONITOR_INPUT_* of this step
 * @param index_flags bit k: joint k's index fired (as given to the estimator)
 * @param index_counts the counter latched at each index that fired (a drive's
 *                    is kept for its count check in the round)
 * @param dt_s        control period, 1e-4..2e-3 s
 * @return MONITOR_FAULT_* found. Context: the control step.
 */
uint32_t monitor_estimate(struct monitor *m, const struct monitor_config *config,
                          const struct estimator_config *est_config, const struct estimator *est,
                          uint8_t flags, uint8_t index_flags,
                          const uint16_t index_counts[ACTUATOR_NJOINT], float dt_s);

/**
 * The step's outputs: non-finite values, and in their slots of the round
 * persistent saturation and, while the motors run, stuck encoders (against
 * the estimator's chain_rates, the least-squares fit of all six encoders),
 * stalled motors, frozen encoders, an obstacle, the following error (on a
 * path, monitor.on_path) and the drives' counts between index pulses.
 * @param motors_on       the motors run (not IDLE); the stuck and stall checks
 *                        both also wait for every steering angle to be homed
 *                        (for the stuck check the fit's prediction is no
 *                        reference before)
 * @param torque_nm       the joint torques after limits
 * @param outputs_finite  every value the step computed (operational force,
 *                        torques, duties) is finite
 * @param limit_scale     the drive's scale, 1 = unlimited
 * @param ref             this step's reference (its pose against the estimate:
 *                        the following error; its velocity: frozen encoders)
 * The period and the slot are those of this step's monitor_estimate(), and
 * @p est the estimator it was given, unchanged since.
 * @return MONITOR_FAULT_* found. Context: the control step.
 */
uint32_t monitor_outputs(struct monitor *m, const struct monitor_config *config,
                         const struct estimator *est, bool motors_on,
                         const float torque_nm[ACTUATOR_NPOWERED], bool outputs_finite,
                         float limit_scale, const struct trajectory_point *ref);

/**
 * A session opens (docs/protocol.md): the link timeout becomes @p timeout_s
 * (in @p config and, when they are made, in the limits: no step remakes
 * them), and the link timer arms with no period of silence.
 * Context: main, with the control step held off.
 */
void monitor_link_open(struct monitor *m, struct monitor_config *config, float timeout_s);

/*
 * Rest (docs/safety.md): the estimated body speed below 5 mm/s and 0.02 rad/s
 * and every steering rate below 0.05 rad/s, for 200 ms, with the e-stop
 * released. Motion commands and CLEAR_FAULT are taken only at rest.
 */
#define MONITOR_REST_SPEED_M_S   0.005f
#define MONITOR_REST_RATE_RAD_S  0.02f
#define MONITOR_REST_STEER_RAD_S 0.05f
#define MONITOR_REST_TIME_S      0.2f
#define MONITOR_SLOT_REST        3u /**< the round's slot of the rest check */

/**
 * Start the rest check at rest, as ctl_init() declares the robot (the
 * estimator starts from rest): the first round that sees motion ends it.
 * Context: init.
 */
void monitor_rest_init(struct monitor *m);

/**
 * The rest check of this step: the estimator's velocities once a round (slot
 * MONITOR_SLOT_REST of this step's monitor_estimate()), the e-stop input
 * (@p flags, MONITOR_INPUT_ESTOP) every step. A NaN is not rest.
 * @return true at rest. Context: the control step.
 */
bool monitor_rest(struct monitor *m, const struct estimator *est, uint8_t flags, float dt_s);

#endif /* OMNICASTER_MONITOR_H */

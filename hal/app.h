/*
 * The firmware application: init, the main loop and the control-interrupt
 * glue between hal/ and ctl_step(). It uses hal.h only, so the same file
 * runs on the robot's board, on the QEMU board and against the host fake.
 *
 *   control tick (hal interrupt) -> app_control_tick():
 *       encoders -> ctl_step (in place in struct app) -> limits and faults -> motors
 *   main loop -> app_poll():
 *       link bytes -> frames -> commands (mailbox) ; telemetry, HIL output,
 *       status, acks out (read from the tick's state under the lock) ;
 *       watchdog fed only when a control tick ran since the last feed
 */
#ifndef OMNICASTER_APP_H
#define OMNICASTER_APP_H

#include <stdbool.h>
#include <stdint.h>

#include "ctl.h"
#include "hal.h"
#include "protocol.h"

/* Firmware faults (app_faults). All latch until PROTO_CLEAR_FAULT with the
 * robot in IDLE and at rest, and refuse motion until then; APP_FAULTS_MOTOR_OFF also
 * switch the motors off at once; APP_FAULT_CLOCK is a warning only. */
#define APP_FAULT_OVERRUN    (1u << 0)  /**< a control tick ran late (missed its period) */
#define APP_FAULT_ESTOP      (1u << 1)  /**< the e-stop input was active */
#define APP_FAULT_CTL        (1u << 2)  /**< the controller latched a fault (ctl_faults) */
#define APP_FAULT_TICK       (1u << 3)  /**< the control tick could not be started */
#define APP_FAULT_PREV_CRASH (1u << 8)  /**< the last boot ended in a fault handler */
#define APP_FAULT_WATCHDOG   (1u << 9)  /**< the last boot ended in a watchdog reset */
#define APP_FAULT_CLOCK      (1u << 16) /**< not on the crystal (HAL_BOARD_CLOCK_*) */

/* A controller fault (APP_FAULT_CTL) is the controller's to react to: motors off
 * at once, or a controlled stop first (docs/safety.md); the board does not cut
 * across that stop, it only refuses new motion until the clear. */
#define APP_FAULTS_MOTOR_OFF (APP_FAULT_OVERRUN | APP_FAULT_ESTOP | APP_FAULT_TICK)
#define APP_FAULTS_NO_MOTION                                                                       \
    (APP_FAULTS_MOTOR_OFF | APP_FAULT_CTL | APP_FAULT_PREV_CRASH | APP_FAULT_WATCHDOG)

#define APP_RATE_MIN_HZ             HAL_TICK_MIN_HZ
#define APP_RATE_MAX_HZ             HAL_TICK_MAX_HZ
#define APP_RATE_DEFAULT_HZ         1000u
#define APP_TELEMETRY_DEFAULT_TICKS 20u /**< 50 Hz at 1 kHz */
#define APP_TELEMETRY_MAX_TICKS     10000u
#define APP_GAIN_KP_MAX_1_S2        400.0f
#define APP_GAIN_KV_MAX_1_S         80.0f
/** Watchdog timeout, at least this many control periods at the fastest LSI. */
#define APP_WATCHDOG_PERIODS 8u
/** ...and never below this, so that a long main-loop pass (a frame) is covered. */
#define APP_WATCHDOG_MIN_US 2000u
/** In a HIL session the tick runs once per host sample: the watchdog waits
 * 100 ms at the fastest LSI (up to 276 ms at the slowest), twice the 50 ms a
 * USB-serial adapter adds between two samples. */
#define APP_WATCHDOG_HIL_US 100000u
/** The main loop's stages, as the breadcrumbs have them (hal_breadcrumbs). */
#define APP_STAGE_INIT  1u /**< init, before the loop */
#define APP_STAGE_RX    2u /**< reading and parsing link bytes */
#define APP_STAGE_FRAME 3u /**< handling a frame */
#define APP_STAGE_SEND  4u /**< HIL output, acks, reports, telemetry, status */
#define APP_STAGE_FEED  5u /**< the watchdog's feed */
#define APP_STAGE_IDLE  6u /**< asleep until the next interrupt */
/** Link bytes parsed per main-loop pass at most. */
#define APP_RX_BYTES_PER_POLL 512u
/** Cycle statistics window (ticks); a power of two. */
#define APP_CYCLE_WINDOW 1024u

/** The firmware's control rate: a build-time choice (make CONTROL_RATE_HZ=N). */
#ifndef APP_CONTROL_RATE_HZ
#define APP_CONTROL_RATE_HZ APP_RATE_DEFAULT_HZ
#endif
_Static_assert(APP_CONTROL_RATE_HZ >= APP_RATE_MIN_HZ && APP_CONTROL_RATE_HZ <= APP_RATE_MAX_HZ &&
                   1000000 % APP_CONTROL_RATE_HZ == 0,
               "control rate: 1..10 kHz, a divisor of 1 MHz");

/** Application state; one instance (app_instance()). */
struct app {
    /* Set by app_init(). */
    uint32_t rate_hz;
    float dt_s;
    uint32_t param_hash;
    uint8_t board_id;
    struct hal_breadcrumbs *crumbs; /**< written by the tick and the main loop as they go */

    /* Main loop -> tick: the command mailbox, under hal_lock_tick(). */
    struct ctl_command mailbox; /**< seq counts commands from the link */
    volatile bool heard;        /**< a heartbeat or command frame arrived since the last tick */

    /* Tick -> main loop. */
    volatile uint32_t tick_count;
    volatile uint32_t faults;             /**< APP_FAULT_*; written by the tick only (after init) */
    volatile uint32_t mailbox_done_seq;   /**< the last mailbox seq the tick took (and done) */
    volatile uint8_t mailbox_done_status; /**< its enum ctl_command_status */
    volatile uint8_t mailbox_done_reason; /**< its enum proto_reason when refused */
    uint32_t overruns;
    /* The last step in place: ctl_step() reads in and writes out here, so the
     * tick copies neither; the main loop reads them under hal_lock_tick()
     * (the HIL output, the telemetry), which a step never interrupts half
     * done. In HIL mode the main loop writes the sample's counts into in. */
    struct ctl_inputs in;
    struct ctl_outputs out;
    bool motors_on;   /**< that step let the motors run (applied duties: out.duty, else zero) */
    bool command_set; /**< that step took in.command (else none; in.command is kept for its seq) */
    uint32_t cycles_last;
    uint32_t cycles_max;
    uint32_t cycles_mean;
    uint32_t cycles_sum;
    uint32_t cycles_n;

    /* Hardware in the loop (docs/protocol.md): samples from the link replace
     * the encoders, each one triggers exactly one step. */
    bool hil;                       /**< set by PROTO_HIL_START, until PROTO_HIL_STOP or reset */
    bool hil_init_pending;          /**< restart the controller at the next sample */
    uint32_t hil_step;              /**< main -> tick, under the lock: the sample's step... */
    uint8_t hil_flags;              /**< ...and PROTO_HIL_FLAG_* (its counts go into in) */
    uint32_t hil_output_step;       /**< tick -> main: the step number of in and out */
    volatile bool hil_output_ready; /**< a step ran on a sample: its output is to be sent */
    struct proto_hil_start hil_start;

    struct ctl ctl;

    /* Main loop only. */
    struct proto_parser parser;
    uint8_t tx_seq;
    uint32_t telemetry_ticks; /**< ticks between TELEMETRY frames, 0: none (SET_TELEMETRY) */
    uint32_t last_telemetry_tick;
    uint32_t last_status_tick;
    uint32_t last_fed_tick;
    uint32_t rx_rejected;
    uint32_t tx_dropped;
    bool ack_pending;
    bool ack_stop; /**< the command in the mailbox is a STOP or IDLE */
    uint8_t ack_type;
    uint8_t ack_frame_seq;
    uint32_t ack_cmd_seq;
    bool fault_report_pending;
    struct proto_fault_report fault_report; /**< the fault record at init; sent until cleared */

    struct ctl_config config; /**< gains change only under hal_lock_tick() */

    /* The host's session (docs/protocol.md, Sessions): main loop only. */
    uint32_t session_id;         /**< 0: none open */
    uint32_t session_seq;        /**< the last cmd_seq accepted in it */
    uint16_t command_timeout_ms; /**< its command timeout (the monitor's link timeout) */
    uint32_t session_opens;      /**< since boot, mixed into every id */
    uint32_t rx_stale;           /**< frames with a cmd_seq not above the last accepted */
    uint32_t rx_foreign;         /**< frames of another session */
    /* The frame being handled, for its ACK. */
    uint8_t rx_type;
    uint8_t rx_frame_seq;
    uint32_t rx_cmd_seq;
};

/** The one instance. */
struct app *app_instance(void);

/**
 * Set up the controller (default robot, docs/params.md), counters and
 * state at @p rate_hz, and attach the control tick to this instance
 * (hal_tick_attach()). @p board_id goes into PROTO_INFO. @p reset_cause,
 * @p board_faults: HAL_RESET_*, HAL_BOARD_*; @p crash: the fault record while
 * one is held (hal_fault_record_read(): an exception or a watchdog reset of an
 * earlier boot, not cleared since), else NULL: APP_FAULT_PREV_CRASH and
 * APP_FAULT_WATCHDOG come from its kinds, and it is reported until a clear.
 * @return false if the rate is out of range or the parameters do not check.
 * Context: init (before the tick starts).
 */
bool app_init(struct app *app, uint32_t rate_hz, uint8_t board_id, uint32_t reset_cause,
              uint32_t board_faults, const struct hal_fault_record *crash);

/** One control period. Context: the control tick interrupt; never blocks. */
void app_control_tick(struct app *app);

/** The firmware's entry (from the reset handler): init, then the main loop forever. */
__attribute__((noreturn)) void app_main(void);

/** One pass of the main loop: link in, frames out, watchdog. Context: main; never blocks. */
void app_poll(struct app *app);

#endif /* OMNICASTER_APP_H */

/*
 * The robot's hardware interface: encoders, motors, control tick, serial
 * link, watchdog, e-stop, cycle counter. One implementation per board
 * (hal/f407/ for the robot's STM32F407 board, hal/qemu/ for QEMU, both on
 * hal/cortex_m.c; a fake in tests-host/ for the host tests); the Makefile
 * picks one at link time. The application (hal/app.c) sees the hardware only
 * through this header.
 *
 * Calling contexts: "init" = before hal_tick_start(); "tick" = the control
 * interrupt (the handler given to hal_tick_attach()); "main" = the main loop.
 */
#ifndef OMNICASTER_HAL_H
#define OMNICASTER_HAL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/** Encoders, in motor order: drive1, steer1, drive2, steer2, drive3, steer3. */
#define HAL_NJOINT 6u
#define HAL_NMOTOR 4u /**< powered motors: drive1, steer1, drive2, steer2 */

/** Board condition bits (hal_board_faults()). */
#define HAL_BOARD_CLOCK_HSI    (1u << 0) /**< the crystal did not start: running on HSI */
#define HAL_BOARD_CLOCK_NO_PLL (1u << 1) /**< the PLL did not lock: 16 MHz */
#define HAL_BOARD_TICK_RATE    (1u << 2) /**< the asked control rate is not possible */

/** Reset cause bits (hal_reset_cause()). */
#define HAL_RESET_POWER    (1u << 0)
#define HAL_RESET_PIN      (1u << 1)
#define HAL_RESET_SOFTWARE (1u << 2) /**< includes the reset after a recorded fault */
#define HAL_RESET_WATCHDOG (1u << 3)
#define HAL_RESET_OTHER    (1u << 4)

/** The control tick's rates, Hz (hal_tick_start()). */
#define HAL_TICK_MIN_HZ 1000u
#define HAL_TICK_MAX_HZ 10000u

/** The control tick's handler: runs in the tick's interrupt with the @p ctx it was given. */
typedef void (*hal_tick_fn)(void *ctx);

/** What ended a boot (hal_fault_record's kind, and bits of kinds). */
#define HAL_FAULT_EXCEPTION 1u /**< a fault handler (startup/fault.c) */
#define HAL_FAULT_WATCHDOG  2u /**< a watchdog reset, recorded at the next boot */

/**
 * Where the tick and the main loop were, written cheaply as they go (two
 * words a tick, one a main-loop stage) into memory that survives a reset, so
 * that a watchdog reset can say where the board hung. Each boot starts them
 * afresh (HAL_CRUMB_NO_TICK, step 0, stage 0) once the record has taken them.
 */
struct hal_breadcrumbs {
    volatile uint32_t tick_step; /**< the last tick's count (app tick_count before it) */
    volatile uint8_t tick_mode;  /**< the last tick's controller mode (HAL_CRUMB_NO_TICK: none) */
    volatile uint8_t main_stage; /**< the main loop's last stage (APP_STAGE_*) */
    uint8_t reserved[2];
};
#define HAL_CRUMB_NO_TICK 0xFFu

/**
 * The fault record: what ended a boot, kept across any number of resets
 * until hal_fault_record_clear() (hal_fault_record_read()).
 */
struct hal_fault_record {
    uint32_t boot_count;  /**< hal_boot_count() when read: this boot */
    uint32_t fault_count; /**< faults (exceptions and watchdog resets) recorded since power-on */
    uint32_t exception;   /**< exception number: 3 HardFault, 4 MemManage, 5 BusFault, ...; 0 for
                               a watchdog reset */
    uint32_t r0, r1, r2, r3, r12, lr, pc, xpsr; /**< the registers stacked at the fault */
    uint32_t cfsr, hfsr, mmfar, bfar;           /**< fault status and address registers */
    uint32_t kind;                              /**< HAL_FAULT_* of the newest fault recorded */
    uint32_t kinds;        /**< HAL_FAULT_* bits of every fault since the last clear */
    uint32_t crashed_boot; /**< the boot (hal_boot_count()) the newest fault ended */
    uint32_t tick_step;    /**< its breadcrumbs at the fault: the last tick's count, */
    uint32_t tick_mode;    /**< its mode (HAL_CRUMB_NO_TICK: no tick had run), */
    uint32_t main_stage;   /**< the main loop's last stage */
};

/**
 * Clocks, pins, timers, link and e-stop input; motor drivers disabled, PWM
 * at zero, no interrupt yet. Context: init.
 */
void hal_init(void);

/**
 * Name the control tick's handler: @p fn(@p ctx) runs in the tick's
 * interrupt once hal_tick_start() has started it, or at each
 * hal_tick_trigger(). Context: init, before hal_tick_start().
 */
void hal_tick_attach(hal_tick_fn fn, void *ctx);

/**
 * Start the control tick at @p rate_hz (HAL_TICK_MIN_HZ..HAL_TICK_MAX_HZ, a
 * divisor of 1 MHz): the attached handler runs in its interrupt from then on.
 * @return false (no tick, HAL_BOARD_TICK_RATE set) for an impossible rate.
 * Context: init; or main after hal_tick_stop(), to start it again (HIL_STOP).
 */
bool hal_tick_start(uint32_t rate_hz);

/**
 * Stop the periodic tick: from now on the control step runs only when
 * hal_tick_trigger() asks (hardware-in-the-loop, one step per sample).
 * Context: main.
 */
void hal_tick_stop(void);

/**
 * Run the control tick once, as soon as nothing more urgent runs (it pends
 * the tick's interrupt; with the tick's priority above the main loop it has
 * run when this returns, unless the caller holds hal_lock_tick()).
 * Context: main.
 */
void hal_tick_trigger(void);

/**
 * True when the tick that is running now was late: the next period had
 * already begun when it finished (a missed tick). Context: tick, at its end.
 */
bool hal_tick_overrun(void);

/**
 * Snapshot the six counters into @p counts and take the index latches:
 * bit k of @p index_flags says joint k's index was seen since the last call,
 * @p index_counts[k] is its latched counter (0 without an index). Written
 * straight into the control step's inputs, no copy between. Context: tick.
 */
void hal_encoders_read(uint16_t counts[HAL_NJOINT], uint8_t *index_flags,
                       uint16_t index_counts[HAL_NJOINT]);

/**
 * Set the four signed duties (-1..1; sign = direction) and enable the motor
 * drivers until the next tick (on the F407, one pulse of the dynamic enable).
 * Refused (everything off) while the e-stop input is active or latched, and
 * while hal_hil_power_hold() holds the power stage.
 * Context: tick.
 */
void hal_motors_write(const float duty[HAL_NMOTOR]);

/**
 * Hold the power stage off (@p hold true) or let it run again: while held,
 * hal_motors_write() writes zero compares and gives the drivers no enable,
 * whatever duties it is given (a HIL session: the motors are the host's
 * simulation). Context: main, with the tick not running (HIL_START, HIL_STOP).
 */
void hal_hil_power_hold(bool hold);

/** Zero duty and drivers disabled. Context: any. */
void hal_motors_off(void);

/**
 * Motors off from a fault handler: registers only, no state, no locks.
 * Context: fault handlers, any priority.
 */
void hal_motors_emergency_off(void);

/**
 * True while the e-stop input asks for the drivers off, and from any opening
 * of it, however short, until hal_estop_release(): the board latches each edge
 * in its e-stop interrupt, so an opening between two ticks is not lost.
 * Context: any.
 */
bool hal_estop_active(void);

/**
 * Release the e-stop latch if the input is closed now. @return true when it
 * is (hal_estop_active() is false until the next opening), false while the
 * loop is still open. Context: tick (the application's CLEAR_FAULT).
 */
bool hal_estop_release(void);

/** Copy up to @p max received link bytes into @p out. Context: main; never blocks. */
size_t hal_link_read(uint8_t *out, size_t max);

/** Receive overruns on the link since boot (bytes the board lost before parsing). Context: main. */
uint32_t hal_link_rx_overruns(void);

/** Queue @p len bytes on the link, all or nothing. Context: main; never blocks. */
bool hal_link_write(const uint8_t *data, size_t len);

/**
 * Start the watchdog with at least @p timeout_min_us, or give the running one
 * that timeout (it cannot be stopped). Context: init; main for a HIL session's.
 */
void hal_watchdog_start(uint32_t timeout_min_us);

/** Reload the watchdog. Context: main. */
void hal_watchdog_feed(void);

/** Free-running CPU cycle counter (0 where the board has none). Context: any. */
uint32_t hal_cycles(void);

/** Board identity for PROTO_INFO: 1 = STM32F407 robot board, 2 = QEMU netduinoplus2. */
uint8_t hal_board_id(void);

/** Core clock, Hz. */
uint32_t hal_cpu_hz(void);

/** HAL_BOARD_* bits. */
uint32_t hal_board_faults(void);

/** HAL_RESET_* bits of this boot. */
uint32_t hal_reset_cause(void);

/** Bytes of the stack never written since reset (painted-stack high-water mark). */
uint32_t hal_stack_free_bytes(void);

/** Boots since power-on, this one included (1 at the first). Context: any. */
uint32_t hal_boot_count(void);

/**
 * Read the fault record: true and @p out filled while a fault (an exception,
 * or a watchdog reset) is recorded and not cleared, however many resets came
 * since; the record stays. Context: init, main.
 */
bool hal_fault_record_read(struct hal_fault_record *out);

/** Forget the fault record (a CLEAR_FAULT was taken). Context: tick. */
void hal_fault_record_clear(void);

/** The breadcrumbs, for the tick and the main loop to write. Context: init. */
struct hal_breadcrumbs *hal_breadcrumbs(void);

/**
 * Mask the control tick (and everything less urgent) for a short copy of
 * data shared with it; returns the previous mask. Context: main.
 */
uint32_t hal_lock_tick(void);
void hal_unlock_tick(uint32_t saved);

/** Sleep until the next interrupt. Context: main. */
void hal_idle(void);

#endif /* OMNICASTER_HAL_H */

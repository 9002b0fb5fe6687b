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

/** What a fault handler recorded before the reset that ended its boot (hal_fault_record_take()). */
struct hal_fault_record {
    uint32_t boot_count;  /**< hal_boot_count() when taken: the boot after the fault's */
    uint32_t fault_count; /**< faults recorded since power-on */
    uint32_t exception;   /**< exception number: 3 HardFault, 4 MemManage, 5 BusFault, ... */
    uint32_t r0, r1, r2, r3, r12, lr, pc, xpsr; /**< the registers stacked at the fault */
    uint32_t cfsr, hfsr, mmfar, bfar;           /**< fault status and address registers */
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
 * drivers. Refused (everything off) while the e-stop input is active.
 * Context: tick.
 */
void hal_motors_write(const float duty[HAL_NMOTOR]);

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

/** Queue @p len bytes on the link, all or nothing. Context: main; never blocks. */
bool hal_link_write(const uint8_t *data, size_t len);

/** Start the watchdog with at least @p timeout_min_us. Context: init. */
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
 * Take the fault record the last boot left, once: true and @p out filled
 * when that boot ended in a fault handler and its record was not taken
 * before (it is marked taken), else false. Context: init.
 */
bool hal_fault_record_take(struct hal_fault_record *out);

/**
 * Mask the control tick (and everything less urgent) for a short copy of
 * data shared with it; returns the previous mask. Context: main.
 */
uint32_t hal_lock_tick(void);
void hal_unlock_tick(uint32_t saved);

/** Sleep until the next interrupt. Context: main. */
void hal_idle(void);

#endif /* OMNICASTER_HAL_H */

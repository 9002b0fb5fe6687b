/*
 * The host fake of hal.h for the application's tests: every input is a
 * variable the test sets, every output is recorded.
 */
#ifndef OMNICASTER_FAKE_HAL_H
#define OMNICASTER_FAKE_HAL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "hal.h"

#define FAKE_HAL_LINK_BYTES 65536u

/** What hal_encoders_read() returns. */
struct fake_hal_encoders {
    uint16_t counts[HAL_NJOINT];
    uint8_t index_flags; /**< cleared after each read */
    uint16_t index_counts[HAL_NJOINT];
};

struct fake_hal {
    struct fake_hal_encoders sample;
    bool estop;         /**< the e-stop input, open */
    bool estop_latched; /**< the board's latch: set by an opening, cleared by hal_estop_release() */
    bool overrun;       /**< hal_tick_overrun() */
    uint32_t cycles;    /**< hal_cycles(); advanced by cycles_per_call each call */
    uint32_t cycles_per_call;
    float duty[HAL_NMOTOR]; /**< last written */
    bool drivers_enabled;
    unsigned motor_writes;
    unsigned motor_offs;
    bool hil_hold;                   /**< hal_hil_power_hold()'s state */
    unsigned hil_hold_calls;         /**< its calls */
    unsigned held_writes;            /**< hal_motors_write() calls refused by the hold */
    uint8_t rx[FAKE_HAL_LINK_BYTES]; /**< bytes the board will receive */
    size_t rx_len, rx_pos;
    uint8_t tx[FAKE_HAL_LINK_BYTES]; /**< bytes the board sent */
    size_t tx_len;
    size_t tx_room; /**< refuse writes beyond this many bytes in total */
    unsigned feeds;
    uint32_t watchdog_timeout_us;
    int lock_depth;
    unsigned locks;
    uint32_t reset_cause;
    uint32_t board_faults;
    bool tick_stopped;
    unsigned triggers;
    hal_tick_fn tick; /**< hal_tick_attach(): hal_tick_trigger() runs it at once */
    void *tick_ctx;
    uint32_t boot_count;            /**< hal_boot_count() */
    struct hal_fault_record record; /**< hal_fault_record_read() while record_held */
    bool record_held;
    unsigned record_clears;        /**< hal_fault_record_clear() calls */
    struct hal_breadcrumbs crumbs; /**< hal_breadcrumbs() */
};

extern struct fake_hal fake_hal;

/** Back to power-on: everything zero, link room unlimited. */
void fake_hal_reset(void);

/** Append @p len bytes to what the board will receive. */
void fake_hal_receive(const uint8_t *data, size_t len);

#endif /* OMNICASTER_FAKE_HAL_H */

#include "fake_hal.h"

#include <string.h>

struct fake_hal fake_hal;

void fake_hal_reset(void)
{
    memset(&fake_hal, 0, sizeof(fake_hal));
    fake_hal.tx_room = FAKE_HAL_LINK_BYTES;
}

void fake_hal_receive(const uint8_t *data, size_t len)
{
    if (fake_hal.rx_len + len <= FAKE_HAL_LINK_BYTES) {
        memcpy(&fake_hal.rx[fake_hal.rx_len], data, len);
        fake_hal.rx_len += len;
    }
}

void hal_init(void)
{
}

void hal_tick_attach(hal_tick_fn fn, void *ctx)
{
    fake_hal.tick = fn;
    fake_hal.tick_ctx = ctx;
}

bool hal_tick_start(uint32_t rate_hz)
{
    const bool ok = rate_hz >= HAL_TICK_MIN_HZ && rate_hz <= HAL_TICK_MAX_HZ;
    if (ok) {
        fake_hal.tick_stopped = false; /* the periodic tick runs (again: HIL_STOP) */
    }
    return ok;
}

void hal_tick_stop(void)
{
    fake_hal.tick_stopped = true;
}

void hal_tick_trigger(void)
{
    /* The tick pre-empts the main loop at once, as on the board. */
    fake_hal.triggers++;
    if (fake_hal.tick != NULL) {
        fake_hal.tick(fake_hal.tick_ctx);
    }
}

bool hal_tick_overrun(void)
{
    return fake_hal.overrun;
}

void hal_encoders_read(uint16_t counts[HAL_NJOINT], uint8_t *index_flags,
                       uint16_t index_counts[HAL_NJOINT])
{
    memcpy(counts, fake_hal.sample.counts, sizeof(fake_hal.sample.counts));
    *index_flags = fake_hal.sample.index_flags;
    memcpy(index_counts, fake_hal.sample.index_counts, sizeof(fake_hal.sample.index_counts));
    fake_hal.sample.index_flags = 0u;
}

void hal_motors_write(const float duty[HAL_NMOTOR])
{
    if (fake_hal.hil_hold) {
        fake_hal.held_writes++; /* as the boards: zero compares, no enable */
        hal_motors_off();
        return;
    }
    if (hal_estop_active()) {
        hal_motors_off();
        return;
    }
    memcpy(fake_hal.duty, duty, sizeof(fake_hal.duty));
    fake_hal.drivers_enabled = true;
    fake_hal.motor_writes++;
}

void hal_motors_off(void)
{
    memset(fake_hal.duty, 0, sizeof(fake_hal.duty));
    fake_hal.drivers_enabled = false;
    fake_hal.motor_offs++;
}

void hal_hil_power_hold(bool hold)
{
    fake_hal.hil_hold = hold;
    fake_hal.hil_hold_calls++;
    if (hold) {
        hal_motors_off();
    }
}

void hal_motors_emergency_off(void)
{
    hal_motors_off();
}

/* As the board: the input latches (a test may also set estop_latched alone,
 * as the board's e-stop interrupt does for an opening between two ticks). */
bool hal_estop_active(void)
{
    if (fake_hal.estop) {
        fake_hal.estop_latched = true;
    }
    return fake_hal.estop_latched;
}

bool hal_estop_release(void)
{
    fake_hal.estop_latched = fake_hal.estop;
    return !fake_hal.estop;
}

size_t hal_link_read(uint8_t *out, size_t max)
{
    size_t n = fake_hal.rx_len - fake_hal.rx_pos;
    n = n < max ? n : max;
    memcpy(out, &fake_hal.rx[fake_hal.rx_pos], n);
    fake_hal.rx_pos += n;
    return n;
}

uint32_t hal_link_rx_overruns(void)
{
    return fake_hal.rx_overruns;
}

bool hal_link_write(const uint8_t *data, size_t len)
{
    if (fake_hal.tx_len + len > fake_hal.tx_room) {
        return false;
    }
    memcpy(&fake_hal.tx[fake_hal.tx_len], data, len);
    fake_hal.tx_len += len;
    return true;
}

void hal_watchdog_start(uint32_t timeout_min_us)
{
    fake_hal.watchdog_timeout_us = timeout_min_us;
}

void hal_watchdog_feed(void)
{
    fake_hal.feeds++;
}

uint32_t hal_cycles(void)
{
    fake_hal.cycles += fake_hal.cycles_per_call;
    return fake_hal.cycles;
}

uint8_t hal_board_id(void)
{
    return 0u;
}

uint32_t hal_cpu_hz(void)
{
    return 168000000u;
}

uint32_t hal_board_faults(void)
{
    return fake_hal.board_faults;
}

uint32_t hal_reset_cause(void)
{
    return fake_hal.reset_cause;
}

uint32_t hal_stack_free_bytes(void)
{
    return 4096u;
}

uint32_t hal_boot_count(void)
{
    return fake_hal.boot_count;
}

bool hal_fault_record_read(struct hal_fault_record *out)
{
    /* app_main() does not run on the host: the tests give app_init() the
     * record themselves, and read it back here to see it kept. */
    if (!fake_hal.record_held) {
        return false;
    }
    *out = fake_hal.record;
    return true;
}

void hal_fault_record_clear(void)
{
    fake_hal.record_held = false;
    fake_hal.record_clears++;
}

struct hal_breadcrumbs *hal_breadcrumbs(void)
{
    return &fake_hal.crumbs;
}

uint32_t hal_lock_tick(void)
{
    fake_hal.lock_depth++;
    fake_hal.locks++;
    return (uint32_t)fake_hal.lock_depth;
}

void hal_unlock_tick(uint32_t saved)
{
    (void)saved;
    fake_hal.lock_depth--;
}

void hal_idle(void)
{
}

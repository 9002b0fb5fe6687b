/*
 * hal.h for QEMU's netduinoplus2 (board.h says what is emulated and what not).
 */
#include "board.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "cortex_m.h"
#include "hal.h"
#include "irqs_stm32f407.h"
#include "rcc.h"
#include "semihost.h"
#include "tim.h"

/* Checked against the vector table by check_firmware.sh, as on the F407. */
__attribute__((section(".board_irqs"), used)) static const struct board_irq board_irqs[] = {
    {BOARD_IRQ_TIM7, BOARD_PRIO_TICK, {0, 0}},
};

static const struct cortex_m_board board_core = {
    .id = BOARD_ID, .tick_irq = BOARD_IRQ_TIM7, .tick_prio = BOARD_PRIO_TICK};

static struct {
    int link_in;
    int link_out;
} board;

void hal_init(void)
{
    /* A few polls are enough to learn that nothing answers. */
    struct rcc_clocks clocks;
    rcc_clock_init(1000u, &clocks);
    /* TIM2 free-running over 32 bits: the instruction counter under -icount. */
    TIM2->PSC = 0u;
    TIM2->ARR = 0xFFFFFFFFu;
    TIM2->EGR = TIM_EGR_UG;
    TIM2->CR1 = TIM_CR1_CEN;
    board.link_in = semihost_open(":tt", SEMIHOST_MODE_READ);
    board.link_out = semihost_open(":tt", SEMIHOST_MODE_WRITE);
    cortex_m_init(&board_core, &clocks, 0u); /* QEMU keeps no reset flags */
}

bool hal_tick_start(uint32_t rate_hz)
{
    if (rate_hz < HAL_TICK_MIN_HZ || rate_hz > HAL_TICK_MAX_HZ) {
        cortex_m_board_fault(HAL_BOARD_TICK_RATE);
        return false;
    }
    /* No timer: the tick's interrupt runs when a sample pends it. */
    cortex_m_irqs_enable();
    return true;
}

void hal_tick_stop(void)
{
}

bool hal_tick_overrun(void)
{
    return false; /* steps run on demand: none can be late */
}

void tim7_isr(void)
{
    cortex_m_tick();
}

void hal_encoders_read(uint16_t counts[HAL_NJOINT], uint8_t *index_flags,
                       uint16_t index_counts[HAL_NJOINT])
{
    /* No encoders: samples come by link. */
    for (unsigned k = 0; k < HAL_NJOINT; k++) {
        counts[k] = 0u;
        index_counts[k] = 0u;
    }
    *index_flags = 0u;
}

void hal_motors_write(const float duty[HAL_NMOTOR])
{
    (void)duty; /* the duties go back in PROTO_HIL_OUTPUT */
}

void hal_motors_off(void)
{
}

void hal_motors_emergency_off(void)
{
}

void hal_hil_power_hold(bool hold)
{
    (void)hold; /* no power stage: every duty goes back in PROTO_HIL_OUTPUT only */
}

bool hal_estop_active(void)
{
    return false; /* the simulated e-stop is a flag of each sample */
}

bool hal_estop_release(void)
{
    return true; /* no e-stop input, nothing latched */
}

size_t hal_link_read(uint8_t *out, size_t max)
{
    const size_t n = semihost_read(board.link_in, out, max);
    if (n == 0u) {
        semihost_exit(0u); /* the host closed the link: the run is over */
    }
    return n;
}

bool hal_link_write(const uint8_t *data, size_t len)
{
    return semihost_write(board.link_out, data, len) != 0;
}

void hal_watchdog_start(uint32_t timeout_min_us)
{
    (void)timeout_min_us; /* QEMU has no IWDG */
}

void hal_watchdog_feed(void)
{
}

uint32_t hal_cycles(void)
{
    return TIM2->CNT;
}

void hal_idle(void)
{
    /* The link read blocks until the host sends: nothing to wait for here. */
}

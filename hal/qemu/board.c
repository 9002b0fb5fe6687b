/*
 * hal.h for QEMU's netduinoplus2 (board.h says what is emulated and what not).
 */
#include "board.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "app.h"
#include "cortex.h"
#include "fault_record.h"
#include "hal.h"
#include "irqs_stm32f407.h"
#include "rcc.h"
#include "semihost.h"
#include "startup.h"
#include "tim.h"

/* Checked against the vector table by check_firmware.sh, as on the F407. */
__attribute__((section(".board_irqs"), used)) static const struct board_irq board_irqs[] = {
    {BOARD_IRQ_TIM7, BOARD_PRIO_TICK, {0, 0}},
};

static struct {
    struct rcc_clocks clocks;
    uint32_t board_faults;
    int link_in;
    int link_out;
} board;

void hal_init(void)
{
    /* A few polls are enough to learn that nothing answers. */
    rcc_clock_init(1000u, &board.clocks);
    if (board.clocks.source != RCC_SOURCE_HSE_PLL) {
        board.board_faults |= HAL_BOARD_CLOCK_HSI;
    }
    if (board.clocks.source == RCC_SOURCE_HSI) {
        board.board_faults |= HAL_BOARD_CLOCK_NO_PLL;
    }
    /* TIM2 free-running over 32 bits: the instruction counter under -icount. */
    TIM2->PSC = 0u;
    TIM2->ARR = 0xFFFFFFFFu;
    TIM2->EGR = TIM_EGR_UG;
    TIM2->CR1 = TIM_CR1_CEN;
    board.link_in = semihost_open(":tt", SEMIHOST_MODE_READ);
    board.link_out = semihost_open(":tt", SEMIHOST_MODE_WRITE);
    SCB->SHCSR |= SCB_SHCSR_MEMFAULTENA | SCB_SHCSR_BUSFAULTENA | SCB_SHCSR_USGFAULTENA;
    /* An overflow faults in the 1 KiB guard below the stack (linker script). */
    cortex_mpu_guard(0u, (uint32_t)(uintptr_t)_stack_guard, 10u);
    startup_boot_hook(fault_record_noinit.boot_count);
}

bool hal_tick_start(uint32_t rate_hz)
{
    if (rate_hz < APP_RATE_MIN_HZ || rate_hz > APP_RATE_MAX_HZ) {
        board.board_faults |= HAL_BOARD_TICK_RATE;
        return false;
    }
    /* No timer: the tick's interrupt runs when a sample pends it. */
    for (size_t i = 0; i < sizeof(board_irqs) / sizeof(board_irqs[0]); i++) {
        cortex_irq_enable(board_irqs[i].irq, board_irqs[i].prio);
    }
    return true;
}

void hal_tick_stop(void)
{
}

void hal_tick_trigger(void)
{
    cortex_irq_pend(BOARD_IRQ_TIM7);
    cortex_dsb_isb();
}

bool hal_tick_overrun(void)
{
    return false; /* steps run on demand: none can be late */
}

void tim7_isr(void)
{
    app_control_tick(app_instance());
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

bool hal_estop_active(void)
{
    return false; /* the simulated e-stop is a flag of each sample */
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

uint8_t hal_board_id(void)
{
    return BOARD_ID;
}

uint32_t hal_cpu_hz(void)
{
    return board.clocks.sysclk_hz;
}

uint32_t hal_board_faults(void)
{
    return board.board_faults;
}

uint32_t hal_reset_cause(void)
{
    return 0u;
}

uint32_t hal_stack_free_bytes(void)
{
    return startup_stack_free_bytes();
}

uint32_t hal_lock_tick(void)
{
    return cortex_basepri_raise(BOARD_PRIO_TICK);
}

void hal_unlock_tick(uint32_t saved)
{
    cortex_basepri_restore(saved);
}

void hal_idle(void)
{
    /* The link read blocks until the host sends: nothing to wait for here. */
}

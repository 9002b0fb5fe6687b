/*
 * The boards' shared part (cortex_m.h): what hal.h asks of the Cortex-M core
 * and of startup's records, the same on every board of this family.
 */
#include "cortex_m.h"

#include <stdbool.h>
#include <stdint.h>

#include "cortex.h"
#include "fault_record.h"
#include "hal.h"

/* Linker script: the stack and its guard, every board's .board_irqs table. */
extern uint32_t _stack_guard[], _stack_bottom[], _stack_top[];
extern const struct board_irq board_irqs_start[], board_irqs_end[];

/* Until the application attaches its handler, a tick does nothing. */
static void tick_none(void *ctx)
{
    (void)ctx;
}

static struct {
    hal_tick_fn tick;
    void *tick_ctx;
    struct cortex_m_board board;
    uint32_t cpu_hz;
    uint32_t board_faults;
    uint32_t reset_cause;
} cm = {.tick = tick_none};

/* A watchdog reset ended the last boot: its record, from the breadcrumbs that
 * boot left (the reset handler has kept the record valid and counted this
 * boot). Then this boot's breadcrumbs start afresh. */
static void record_watchdog(uint32_t reset_cause)
{
    struct fault_record *r = &fault_record_noinit;
    struct hal_fault_record *f = &r->fault;
    if ((reset_cause & HAL_RESET_WATCHDOG) != 0u) {
        const uint32_t boot = f->boot_count;
        const uint32_t faults = f->fault_count + 1u;
        const uint32_t kinds = f->kinds | HAL_FAULT_WATCHDOG;
        *f = (struct hal_fault_record){0};
        f->boot_count = boot;
        f->fault_count = faults;
        f->kind = HAL_FAULT_WATCHDOG;
        f->kinds = kinds;
        f->crashed_boot = boot - 1u;
        fault_record_crumbs(f);
        r->held = 1u;
        r->check = fault_record_check(r);
    }
    breadcrumbs_noinit.tick_step = 0u;
    breadcrumbs_noinit.tick_mode = HAL_CRUMB_NO_TICK;
    breadcrumbs_noinit.main_stage = 0u;
}

void cortex_m_init(const struct cortex_m_board *board, const struct rcc_clocks *clocks,
                   uint32_t reset_cause)
{
    cm.board = *board;
    cm.cpu_hz = clocks->sysclk_hz;
    cm.reset_cause = reset_cause;
    if (clocks->source != RCC_SOURCE_HSE_PLL) {
        cm.board_faults |= HAL_BOARD_CLOCK_HSI;
    }
    if (clocks->source == RCC_SOURCE_HSI) {
        cm.board_faults |= HAL_BOARD_CLOCK_NO_PLL;
    }
    /* Faults get their own handlers; divide by zero traps. */
    SCB->SHCSR |= SCB_SHCSR_MEMFAULTENA | SCB_SHCSR_BUSFAULTENA | SCB_SHCSR_USGFAULTENA;
    SCB->CCR |= SCB_CCR_DIV_0_TRP;
    /* An overflow faults in the 1 KiB guard below the stack (linker script). */
    cortex_mpu_guard(0u, (uint32_t)(uintptr_t)_stack_guard, 10u);
    record_watchdog(reset_cause);
    cortex_m_boot_hook(fault_record_noinit.fault.boot_count);
}

void cortex_m_board_fault(uint32_t bits)
{
    cm.board_faults |= bits;
}

void cortex_m_irqs_enable(void)
{
    /* Linker symbols mark addresses, not objects: count the table by its addresses. */
    const uintptr_t n =
        ((uintptr_t)board_irqs_end - (uintptr_t)board_irqs_start) / sizeof(struct board_irq);
    for (uintptr_t i = 0; i < n; i++) {
        cortex_irq_enable(board_irqs_start[i].irq, board_irqs_start[i].prio);
    }
}

void cortex_m_tick(void)
{
    cm.tick(cm.tick_ctx);
}

__attribute__((weak)) void cortex_m_boot_hook(uint32_t boot_count)
{
    (void)boot_count;
}

void hal_tick_attach(hal_tick_fn fn, void *ctx)
{
    cm.tick_ctx = ctx;
    cm.tick = fn;
}

void hal_tick_trigger(void)
{
    cortex_irq_pend(cm.board.tick_irq);
    cortex_dsb_isb(); /* the tick runs here, before the caller goes on */
}

uint8_t hal_board_id(void)
{
    return cm.board.id;
}

uint32_t hal_cpu_hz(void)
{
    return cm.cpu_hz;
}

uint32_t hal_board_faults(void)
{
    return cm.board_faults;
}

uint32_t hal_reset_cause(void)
{
    return cm.reset_cause;
}

uint32_t hal_stack_free_bytes(void)
{
    const uint32_t *w = _stack_bottom;
    const uintptr_t words = ((uintptr_t)_stack_top - (uintptr_t)_stack_bottom) / 4u;
    uintptr_t n = 0;
    while (n < words && w[n] == CORTEX_M_STACK_PAINT) {
        n++;
    }
    return (uint32_t)(4u * n);
}

uint32_t hal_lock_tick(void)
{
    return cortex_basepri_raise(cm.board.tick_prio);
}

void hal_unlock_tick(uint32_t saved)
{
    cortex_basepri_restore(saved);
}

uint32_t hal_boot_count(void)
{
    return fault_record_noinit.fault.boot_count;
}

bool hal_fault_record_read(struct hal_fault_record *out)
{
    const struct fault_record *r = &fault_record_noinit;
    if (r->magic != FAULT_RECORD_MAGIC || r->check != fault_record_check(r) || r->held == 0u) {
        return false;
    }
    *out = r->fault;
    return true;
}

void hal_fault_record_clear(void)
{
    struct fault_record *r = &fault_record_noinit;
    if (r->magic != FAULT_RECORD_MAGIC || r->check != fault_record_check(r)) {
        return; /* nothing valid to clear: the reset handler starts it afresh */
    }
    r->held = 0u;
    r->fault.kinds = 0u;
    r->check = fault_record_check(r);
}

struct hal_breadcrumbs *hal_breadcrumbs(void)
{
    return &breadcrumbs_noinit;
}

/*
 * Independent watchdog (RM0090 section 21) and its debug freeze.
 */
#ifndef OMNICASTER_DRIVERS_IWDG_H
#define OMNICASTER_DRIVERS_IWDG_H

#include <stdint.h>

#include "mmio.h"

struct iwdg_regs {
    volatile uint32_t KR;
    volatile uint32_t PR;
    volatile uint32_t RLR;
    volatile uint32_t SR;
};
DRIVERS_CHECK_OFFSET(struct iwdg_regs, SR, 0x0C);

struct dbgmcu_regs {
    volatile uint32_t IDCODE;
    volatile uint32_t CR;
    volatile uint32_t APB1_FZ;
    volatile uint32_t APB2_FZ;
};
DRIVERS_CHECK_OFFSET(struct dbgmcu_regs, APB2_FZ, 0x0C);

#define IWDG   ((struct iwdg_regs *)0x40003000u)
#define DBGMCU ((struct dbgmcu_regs *)0xE0042000u)

#define IWDG_KR_RELOAD 0xAAAAu
#define IWDG_KR_UNLOCK 0x5555u
#define IWDG_KR_START  0xCCCCu

#define DBGMCU_APB1_FZ_TIM7_STOP (1u << 5)
#define DBGMCU_APB1_FZ_IWDG_STOP (1u << 12)

/** LSI frequency range of the STM32F407 datasheet (RC oscillator, not trimmed). */
#define IWDG_LSI_MIN_HZ 17000u
#define IWDG_LSI_MAX_HZ 47000u

/**
 * Start the watchdog with a timeout of at least @p timeout_min_us at the
 * fastest LSI (prescaler /4); frozen while a debugger halts the core.
 * @return the reload value used (1..4095). Once started it cannot be stopped;
 * called again, it takes the new timeout (after any update in progress).
 * Context: init, or main to re-program it. The waits for the register updates
 * are bounded.
 */
uint32_t iwdg_start(uint32_t timeout_min_us);

/** Reload the counter. Context: main loop. */
static inline void iwdg_feed(void)
{
    IWDG->KR = IWDG_KR_RELOAD;
}

#endif /* OMNICASTER_DRIVERS_IWDG_H */

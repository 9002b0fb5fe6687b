/*
 * External interrupt lines and their port selection (RM0090 sections 9, 12).
 */
#ifndef OMNICASTER_DRIVERS_EXTI_H
#define OMNICASTER_DRIVERS_EXTI_H

#include <stdbool.h>
#include <stdint.h>

#include "mmio.h"

struct exti_regs {
    volatile uint32_t IMR;
    volatile uint32_t EMR;
    volatile uint32_t RTSR;
    volatile uint32_t FTSR;
    volatile uint32_t SWIER;
    volatile uint32_t PR;
};
DRIVERS_CHECK_OFFSET(struct exti_regs, PR, 0x14);

struct syscfg_regs {
    volatile uint32_t MEMRMP;
    volatile uint32_t PMC;
    volatile uint32_t EXTICR[4];
    uint32_t reserved[2];
    volatile uint32_t CMPCR;
};
DRIVERS_CHECK_OFFSET(struct syscfg_regs, EXTICR, 0x08);
DRIVERS_CHECK_OFFSET(struct syscfg_regs, CMPCR, 0x20);

#define EXTI   ((struct exti_regs *)0x40013C00u)
#define SYSCFG ((struct syscfg_regs *)0x40013800u)

/**
 * Route pin @p line (0..15) of port number @p port (0 = A .. 4 = E) to its
 * EXTI line, interrupt on the rising and/or falling edge.
 */
void exti_line_init(unsigned line, unsigned port, bool rising, bool falling);

/** Lines pending among @p mask, cleared. Context: the EXTI interrupt. */
static inline uint32_t exti_take_pending(uint32_t mask)
{
    const uint32_t pending = EXTI->PR & mask;
    EXTI->PR = pending;
    return pending;
}

#endif /* OMNICASTER_DRIVERS_EXTI_H */

/*
 * General-purpose and advanced timers (RM0090 sections 17-20): quadrature
 * encoder mode, PWM output and the periodic tick.
 */
#ifndef OMNICASTER_DRIVERS_TIM_H
#define OMNICASTER_DRIVERS_TIM_H

#include <stdbool.h>
#include <stdint.h>

#include "mmio.h"

struct tim_regs {
    volatile uint32_t CR1;
    volatile uint32_t CR2;
    volatile uint32_t SMCR;
    volatile uint32_t DIER;
    volatile uint32_t SR;
    volatile uint32_t EGR;
    volatile uint32_t CCMR1;
    volatile uint32_t CCMR2;
    volatile uint32_t CCER;
    volatile uint32_t CNT;
    volatile uint32_t PSC;
    volatile uint32_t ARR;
    volatile uint32_t RCR;
    volatile uint32_t CCR[4];
    volatile uint32_t BDTR;
    volatile uint32_t DCR;
    volatile uint32_t DMAR;
    volatile uint32_t OR;
};
DRIVERS_CHECK_OFFSET(struct tim_regs, SR, 0x10);
DRIVERS_CHECK_OFFSET(struct tim_regs, CCMR1, 0x18);
DRIVERS_CHECK_OFFSET(struct tim_regs, CCER, 0x20);
DRIVERS_CHECK_OFFSET(struct tim_regs, CNT, 0x24);
DRIVERS_CHECK_OFFSET(struct tim_regs, ARR, 0x2C);
DRIVERS_CHECK_OFFSET(struct tim_regs, CCR, 0x34);
DRIVERS_CHECK_OFFSET(struct tim_regs, BDTR, 0x44);
DRIVERS_CHECK_OFFSET(struct tim_regs, OR, 0x50);

#define TIM2  ((struct tim_regs *)0x40000000u)
#define TIM3  ((struct tim_regs *)0x40000400u)
#define TIM4  ((struct tim_regs *)0x40000800u)
#define TIM5  ((struct tim_regs *)0x40000C00u)
#define TIM7  ((struct tim_regs *)0x40001400u)
#define TIM12 ((struct tim_regs *)0x40001800u)
#define TIM1  ((struct tim_regs *)0x40010000u)
#define TIM8  ((struct tim_regs *)0x40010400u)
#define TIM9  ((struct tim_regs *)0x40014000u)

#define TIM_CR1_CEN      (1u << 0)
#define TIM_CR1_URS      (1u << 2)
#define TIM_CR1_ARPE     (1u << 7)
#define TIM_SMCR_SMS_ENC (3u << 0) /**< encoder mode 3: count on both edges of both inputs */
#define TIM_DIER_UIE     (1u << 0)
#define TIM_SR_UIF       (1u << 0)
#define TIM_EGR_UG       (1u << 0)
#define TIM_BDTR_MOE     (1u << 15)

/** Quadrature decoding of CH1/CH2 with input filter @p filter (0..15), 16-bit wrap. */
void tim_encoder_init(struct tim_regs *tim, uint8_t filter);

/**
 * Edge-aligned PWM on CH1 and CH2 at @p pwm_hz from a timer clock of
 * @p tim_clk_hz, both at zero duty. @p advanced: TIM1/TIM8 main output enable.
 * @return the counts of one period (ARR + 1).
 */
uint32_t tim_pwm_init(struct tim_regs *tim, uint32_t tim_clk_hz, uint32_t pwm_hz, bool advanced);

/** Set the compare value of channel @p ch (0..3). Context: any. */
static inline void tim_pwm_set(struct tim_regs *tim, unsigned ch, uint32_t compare)
{
    tim->CCR[ch] = compare;
}

/** Periodic update interrupt at @p rate_hz from @p tim_clk_hz (1 MHz count). */
bool tim_tick_init(struct tim_regs *tim, uint32_t tim_clk_hz, uint32_t rate_hz);

#endif /* OMNICASTER_DRIVERS_TIM_H */

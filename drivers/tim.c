#include "tim.h"

void tim_encoder_init(struct tim_regs *tim, uint8_t filter)
{
    tim->CR1 = 0u;
    tim->SMCR = TIM_SMCR_SMS_ENC;
    /* CC1S = CC2S = 01: IC1 on TI1, IC2 on TI2, each with the digital filter. */
    const uint32_t f = (uint32_t)filter & 15u;
    tim->CCMR1 = (1u << 0) | (f << 4) | (1u << 8) | (f << 12);
    tim->CCER = 0u; /* non-inverted inputs */
    tim->PSC = 0u;
    tim->ARR = 0xFFFFu; /* 16-bit wrap on the 32-bit TIM2/TIM5 too: one count width for all */
    tim->CNT = 0u;
    tim->CR1 = TIM_CR1_CEN;
}

uint32_t tim_pwm_init(struct tim_regs *tim, uint32_t tim_clk_hz, uint32_t pwm_hz, bool advanced)
{
    const uint32_t period = tim_clk_hz / pwm_hz;
    tim->CR1 = TIM_CR1_ARPE;
    tim->PSC = 0u;
    tim->ARR = period - 1u;
    tim->CCR[0] = 0u;
    tim->CCR[1] = 0u;
    /* OCxM = 110 (PWM mode 1) with preload, both channels. */
    tim->CCMR1 = (6u << 4) | (1u << 3) | (6u << 12) | (1u << 11);
    tim->CCER = (1u << 0) | (1u << 4);
    if (advanced) {
        tim->BDTR = TIM_BDTR_MOE;
    }
    tim->EGR = TIM_EGR_UG;
    tim->CR1 = TIM_CR1_ARPE | TIM_CR1_CEN;
    return period;
}

bool tim_tick_init(struct tim_regs *tim, uint32_t tim_clk_hz, uint32_t rate_hz)
{
    const uint32_t psc = tim_clk_hz / 1000000u;
    if (psc == 0u || rate_hz == 0u || 1000000u % rate_hz != 0u) {
        return false;
    }
    tim->CR1 = TIM_CR1_URS; /* only counter overflow raises the update interrupt */
    tim->PSC = psc - 1u;
    tim->ARR = 1000000u / rate_hz - 1u;
    tim->EGR = TIM_EGR_UG;
    tim->SR = 0u;
    tim->DIER = TIM_DIER_UIE;
    tim->CR1 = TIM_CR1_URS | TIM_CR1_ARPE | TIM_CR1_CEN;
    return true;
}

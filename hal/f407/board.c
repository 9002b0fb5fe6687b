/*
 * hal.h for the robot's STM32F407 board; the pin map is in board.h and
 * docs/board.md.
 */
#include "board.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "cortex.h"
#include "cortex_m.h"
#include "exti.h"
#include "gpio.h"
#include "hal.h"
#include "irqs_stm32f407.h"
#include "iwdg.h"
#include "rcc.h"
#include "tim.h"
#include "usart.h"

#define USART3 ((struct usart_regs *)0x40004800u)

/* Encoder timers in motor order, with their CH1, CH2 and CH3 (index) pins. */
static struct tim_regs *const enc_tim[HAL_NJOINT] = {TIM1, TIM8, TIM2, TIM3, TIM4, TIM5};
static const struct {
    struct gpio_pin a, b, index;
    uint8_t af;
} enc_pins[HAL_NJOINT] = {
    {{GPIOE, 9}, {GPIOE, 11}, {GPIOE, 13}, 1}, /* TIM1 */
    {{GPIOC, 6}, {GPIOC, 7}, {GPIOC, 8}, 3},   /* TIM8 */
    {{GPIOA, 15}, {GPIOB, 3}, {GPIOB, 10}, 1}, /* TIM2 */
    {{GPIOB, 4}, {GPIOB, 5}, {GPIOB, 0}, 2},   /* TIM3 */
    {{GPIOB, 6}, {GPIOB, 7}, {GPIOB, 8}, 2},   /* TIM4 */
    {{GPIOA, 0}, {GPIOA, 1}, {GPIOA, 2}, 2},   /* TIM5 */
};

/* Motors: PWM timer and channel, direction pin (all on port D: hal_motors_write()
 * switches them and the enable, PD4, in one write). */
static const struct {
    struct tim_regs *tim;
    uint8_t ch;
    struct gpio_pin pwm;
    uint8_t af;
    struct gpio_pin dir;
} motors[HAL_NMOTOR] = {
    {TIM9, 0, {GPIOE, 5}, 3, {GPIOD, 0}},
    {TIM9, 1, {GPIOE, 6}, 3, {GPIOD, 1}},
    {TIM12, 0, {GPIOB, 14}, 9, {GPIOD, 2}},
    {TIM12, 1, {GPIOB, 15}, 9, {GPIOD, 3}},
};

static const struct gpio_pin pin_driver_enable = {GPIOD, 4}; /* high: drivers on */
static const struct gpio_pin pin_estop = {GPIOE, 4};         /* high: e-stop (loop open) */
static const struct gpio_pin pin_led_ok = {GPIOD, 12};
static const struct gpio_pin pin_led_fault = {GPIOD, 14};
static const struct gpio_pin pin_link_tx = {GPIOD, 8};
static const struct gpio_pin pin_link_rx = {GPIOD, 9};

/* Every interrupt this board enables; tests-host/scripts/check_firmware.sh
 * checks that each has its own handler in the vector table. */
__attribute__((section(".board_irqs"), used)) static const struct board_irq board_irqs[] = {
    {BOARD_IRQ_EXTI4, BOARD_PRIO_ESTOP, {0, 0}},
    {BOARD_IRQ_TIM7, BOARD_PRIO_TICK, {0, 0}},
    {BOARD_IRQ_USART3, BOARD_PRIO_LINK, {0, 0}},
};

static const struct cortex_m_board board_core = {
    .id = BOARD_ID, .tick_irq = BOARD_IRQ_TIM7, .tick_prio = BOARD_PRIO_TICK};

static struct {
    struct rcc_clocks clocks;
    float pwm_steps[HAL_NMOTOR]; /* compare steps of a PWM period (ARR + 1): full duty */
    volatile bool estop;         /* latched by the e-stop interrupt until hal_estop_release() */
    bool hil_hold; /* a HIL session: the power stage held off (hal_hil_power_hold()) */
    struct usart link;
} board;

static uint32_t reset_cause_from(uint32_t csr)
{
    uint32_t cause = 0u;
    if ((csr & (RCC_CSR_PORRSTF | RCC_CSR_BORRSTF)) != 0u) {
        cause |= HAL_RESET_POWER;
    }
    if ((csr & RCC_CSR_IWDGRSTF) != 0u) {
        cause |= HAL_RESET_WATCHDOG;
    }
    if ((csr & RCC_CSR_SFTRSTF) != 0u) {
        cause |= HAL_RESET_SOFTWARE;
    }
    if ((csr & (RCC_CSR_WWDGRSTF | RCC_CSR_LPWRRSTF)) != 0u) {
        cause |= HAL_RESET_OTHER;
    }
    if (cause == 0u && (csr & RCC_CSR_PINRSTF) != 0u) {
        cause = HAL_RESET_PIN; /* every reset also sets PINRSTF: only alone is it the pin */
    }
    return cause;
}

void hal_init(void)
{
    /* Drivers off before anything else can go wrong. */
    RCC->AHB1ENR |= RCC_AHB1ENR_GPIOAEN | RCC_AHB1ENR_GPIOBEN | RCC_AHB1ENR_GPIOCEN |
                    RCC_AHB1ENR_GPIODEN | RCC_AHB1ENR_GPIOEEN | RCC_AHB1ENR_CCMDATARAMEN |
                    RCC_AHB1ENR_DMA1EN;
    gpio_output(pin_driver_enable, false);

    const uint32_t reset_cause = reset_cause_from(rcc_take_reset_flags());
    rcc_clock_init(200000u, &board.clocks);
    cortex_m_init(&board_core, &board.clocks, reset_cause);
    cortex_cycle_counter_start();

    RCC->APB1ENR |= RCC_APB1ENR_TIM2EN | RCC_APB1ENR_TIM3EN | RCC_APB1ENR_TIM4EN |
                    RCC_APB1ENR_TIM5EN | RCC_APB1ENR_TIM7EN | RCC_APB1ENR_TIM12EN |
                    (1u << 18); /* USART3EN */
    RCC->APB2ENR |=
        RCC_APB2ENR_TIM1EN | RCC_APB2ENR_TIM8EN | RCC_APB2ENR_TIM9EN | RCC_APB2ENR_SYSCFGEN;

    for (unsigned k = 0; k < HAL_NJOINT; k++) {
        gpio_alternate(enc_pins[k].a, enc_pins[k].af, GPIO_PULL_UP);
        gpio_alternate(enc_pins[k].b, enc_pins[k].af, GPIO_PULL_UP);
        gpio_alternate(enc_pins[k].index, enc_pins[k].af, GPIO_PULL_DOWN);
        struct tim_regs *t = enc_tim[k];
        tim_encoder_init(t, BOARD_ENCODER_FILTER);
        /* CH3 captures the counter on the index's rising edge, in hardware:
         * CC3S = 01 (TI3), same filter, CC3E. */
        t->CCMR2 = (1u << 0) | ((uint32_t)BOARD_ENCODER_FILTER << 4);
        t->CCER |= 1u << 8;
        t->SR = 0u;
    }

    for (unsigned m = 0; m < HAL_NMOTOR; m++) {
        gpio_output(motors[m].dir, false);
        gpio_alternate(motors[m].pwm, motors[m].af, GPIO_PULL_DOWN);
    }
    const uint32_t p9 = tim_pwm_init(TIM9, board.clocks.tim_apb2_hz, BOARD_PWM_HZ, false);
    const uint32_t p12 = tim_pwm_init(TIM12, board.clocks.tim_apb1_hz, BOARD_PWM_HZ, false);
    const uint32_t periods[HAL_NMOTOR] = {p9, p9, p12, p12};
    for (unsigned m = 0; m < HAL_NMOTOR; m++) {
        board.pwm_steps[m] = (float)periods[m];
    }

    gpio_input(pin_estop, GPIO_PULL_UP);
    exti_line_init(4u, 4u /* port E */, true, true);
    board.estop = gpio_read(pin_estop);

    gpio_output(pin_led_ok, false);
    gpio_output(pin_led_fault, hal_board_faults() != 0u);

    gpio_alternate(pin_link_tx, 7u, GPIO_PULL_NONE);
    gpio_alternate(pin_link_rx, 7u, GPIO_PULL_UP);
    usart_init(&board.link, USART3, board.clocks.pclk1_hz, BOARD_LINK_BAUD, &DMA1->S[1], 4u);
}

bool hal_tick_start(uint32_t rate_hz)
{
    if (rate_hz < HAL_TICK_MIN_HZ || rate_hz > HAL_TICK_MAX_HZ ||
        !tim_tick_init(TIM7, board.clocks.tim_apb1_hz, rate_hz)) {
        cortex_m_board_fault(HAL_BOARD_TICK_RATE);
        return false;
    }
    cortex_m_irqs_enable();
    gpio_write(pin_led_ok, true);
    return true;
}

void hal_tick_stop(void)
{
    TIM7->DIER = 0u;
    TIM7->CR1 &= ~TIM_CR1_CEN;
    TIM7->SR = 0u;
}

bool hal_tick_overrun(void)
{
    return (TIM7->SR & TIM_SR_UIF) != 0u;
}

void hal_encoders_read(uint16_t counts[HAL_NJOINT], uint8_t *index_flags,
                       uint16_t index_counts[HAL_NJOINT])
{
    /* The six counters first, back to back: a few bus cycles apart. */
    for (unsigned k = 0; k < HAL_NJOINT; k++) {
        counts[k] = (uint16_t)enc_tim[k]->CNT;
    }
    uint8_t flags = 0u;
    for (unsigned k = 0; k < HAL_NJOINT; k++) {
        index_counts[k] = 0u;
        if ((enc_tim[k]->SR & (1u << 3)) != 0u) { /* CC3IF; reading CCR3 clears it */
            index_counts[k] = (uint16_t)enc_tim[k]->CCR[2];
            flags |= (uint8_t)(1u << k);
        }
    }
    *index_flags = flags;
}

void hal_motors_write(const float duty[HAL_NMOTOR])
{
    if (board.hil_hold || board.estop || gpio_read(pin_estop)) {
        hal_motors_off();
        return;
    }
    /* The dynamic enable (docs/board.md): PD4's rising edge retriggers the
     * driver board's monostable, which holds the drivers on for 1.5 ms; the
     * pulse lasts while the compares are written and ends with the direction
     * write. Checked and raised with interrupts masked (three instructions):
     * an e-stop that came after the check above gives no edge. */
    cortex_irq_disable_all();
    const bool stopped = board.estop;
    if (!stopped) {
        GPIOD->BSRR = 1u << pin_driver_enable.pin;
    }
    cortex_irq_enable_all();
    /* Motor m's direction is PD<m>: one write of port D's set/reset register
     * switches the four directions and ends the enable pulse. */
    uint32_t port_d = 1u << (pin_driver_enable.pin + 16u);
    for (unsigned m = 0; m < HAL_NMOTOR; m++) {
        float d = duty[m];
        d = d > 1.0f ? 1.0f : d;
        d = d < -1.0f ? -1.0f : d;
        d = d == d ? d : 0.0f; /* NaN: off */
        const bool reverse = d < 0.0f;
        port_d |= reverse ? 1u << motors[m].dir.pin : 1u << (motors[m].dir.pin + 16u);
        /* Rounded to the nearest compare step: truncation would bias every
         * duty down by half a step (measured on the emulated board: 14 %
         * more tracking error on the circle, docs/f407emu.md). */
        tim_pwm_set(motors[m].tim, motors[m].ch,
                    (uint32_t)((reverse ? -d : d) * board.pwm_steps[m] + 0.5f));
    }
    GPIOD->BSRR = port_d;
    /* An e-stop during the compares' writes: its handler's zeros may have been
     * written over. Off again; no edge follows until the latch is released. */
    if (board.estop) {
        hal_motors_emergency_off();
    }
}

void hal_motors_off(void)
{
    gpio_write(pin_driver_enable, false);
    for (unsigned m = 0; m < HAL_NMOTOR; m++) {
        tim_pwm_set(motors[m].tim, motors[m].ch, 0u);
    }
}

void hal_motors_emergency_off(void)
{
    /* Registers only: driver enable low (PD4), every compare to zero. */
    GPIOD->BSRR = 1u << (4u + 16u);
    TIM9->CCR[0] = 0u;
    TIM9->CCR[1] = 0u;
    TIM12->CCR[0] = 0u;
    TIM12->CCR[1] = 0u;
}

void hal_hil_power_hold(bool hold)
{
    board.hil_hold = hold;
    if (hold) {
        hal_motors_off();
    }
}

bool hal_estop_active(void)
{
    return board.estop || gpio_read(pin_estop);
}

/* An e-stop edge: drivers off at once, in the interrupt, and latched. Either
 * edge does it: an opening shorter than this interrupt's latency may be
 * closed again when the pin is read here. Only hal_estop_release() clears it. */
void exti4_isr(void)
{
    (void)exti_take_pending(1u << 4);
    hal_motors_emergency_off();
    board.estop = true;
}

bool hal_estop_release(void)
{
    board.estop = false;
    if (gpio_read(pin_estop)) {
        board.estop = true; /* still open (or open again): the latch stays */
        return false;
    }
    return true;
}

void tim7_isr(void)
{
    TIM7->SR = ~TIM_SR_UIF;
    cortex_m_tick();
}

void usart3_isr(void)
{
    usart_tx_irq(&board.link);
}

size_t hal_link_read(uint8_t *out, size_t max)
{
    return usart_read(&board.link, out, max);
}

bool hal_link_write(const uint8_t *data, size_t len)
{
    return usart_write(&board.link, data, len);
}

void hal_watchdog_start(uint32_t timeout_min_us)
{
    (void)iwdg_start(timeout_min_us);
}

void hal_watchdog_feed(void)
{
    iwdg_feed();
}

uint32_t hal_cycles(void)
{
    return cortex_cycles();
}

void hal_idle(void)
{
    cortex_wfi();
}

/*
 * GPIO ports (RM0090 section 8).
 */
#ifndef OMNICASTER_DRIVERS_GPIO_H
#define OMNICASTER_DRIVERS_GPIO_H

#include <stdbool.h>
#include <stdint.h>

#include "mmio.h"

struct gpio_regs {
    volatile uint32_t MODER;
    volatile uint32_t OTYPER;
    volatile uint32_t OSPEEDR;
    volatile uint32_t PUPDR;
    volatile uint32_t IDR;
    volatile uint32_t ODR;
    volatile uint32_t BSRR;
    volatile uint32_t LCKR;
    volatile uint32_t AFR[2];
};
DRIVERS_CHECK_OFFSET(struct gpio_regs, IDR, 0x10);
DRIVERS_CHECK_OFFSET(struct gpio_regs, BSRR, 0x18);
DRIVERS_CHECK_OFFSET(struct gpio_regs, AFR, 0x20);

#define GPIOA ((struct gpio_regs *)0x40020000u)
#define GPIOB ((struct gpio_regs *)0x40020400u)
#define GPIOC ((struct gpio_regs *)0x40020800u)
#define GPIOD ((struct gpio_regs *)0x40020C00u)
#define GPIOE ((struct gpio_regs *)0x40021000u)

enum gpio_mode {
    GPIO_MODE_INPUT = 0,
    GPIO_MODE_OUTPUT = 1,
    GPIO_MODE_AF = 2,
    GPIO_MODE_ANALOG = 3
};
enum gpio_pull { GPIO_PULL_NONE = 0, GPIO_PULL_UP = 1, GPIO_PULL_DOWN = 2 };

/** One pin: port and number 0..15. */
struct gpio_pin {
    struct gpio_regs *port;
    uint8_t pin;
};

/** Push-pull output at high speed, driven to @p level before it becomes an output. */
void gpio_output(struct gpio_pin pin, bool level);
/** Input with @p pull. */
void gpio_input(struct gpio_pin pin, enum gpio_pull pull);
/** Alternate function @p af (0..15), push-pull, high speed, with @p pull. */
void gpio_alternate(struct gpio_pin pin, uint8_t af, enum gpio_pull pull);

/** Atomic set or reset through BSRR. Context: any, ISR-safe. */
static inline void gpio_write(struct gpio_pin pin, bool level)
{
    pin.port->BSRR = level ? (1u << pin.pin) : (1u << (pin.pin + 16u));
}

static inline bool gpio_read(struct gpio_pin pin)
{
    return (pin.port->IDR & (1u << pin.pin)) != 0u;
}

#endif /* OMNICASTER_DRIVERS_GPIO_H */

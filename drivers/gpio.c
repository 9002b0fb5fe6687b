#include "gpio.h"

static void set_mode(struct gpio_pin pin, enum gpio_mode mode, enum gpio_pull pull)
{
    const uint32_t shift = 2u * pin.pin;
    mmio_modify(&pin.port->PUPDR, 3u << shift, (uint32_t)pull << shift);
    mmio_modify(&pin.port->OSPEEDR, 3u << shift, 2u << shift);
    pin.port->OTYPER &= ~(1u << pin.pin);
    mmio_modify(&pin.port->MODER, 3u << shift, (uint32_t)mode << shift);
}

void gpio_output(struct gpio_pin pin, bool level)
{
    gpio_write(pin, level);
    set_mode(pin, GPIO_MODE_OUTPUT, GPIO_PULL_NONE);
}

void gpio_input(struct gpio_pin pin, enum gpio_pull pull)
{
    set_mode(pin, GPIO_MODE_INPUT, pull);
}

void gpio_alternate(struct gpio_pin pin, uint8_t af, enum gpio_pull pull)
{
    const uint32_t reg = pin.pin / 8u;
    const uint32_t shift = 4u * (pin.pin % 8u);
    mmio_modify(&pin.port->AFR[reg], 15u << shift, (uint32_t)af << shift);
    set_mode(pin, GPIO_MODE_AF, pull);
}

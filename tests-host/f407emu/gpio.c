/*
 * GPIO ports A-E (RM0090 section 8). A pin's level is the chip's output (ODR,
 * push-pull or open-drain), else what the plant drives, else the pull-up or
 * pull-down. Levels reach the timers' channel inputs only through the
 * alternate function of the datasheet's map (below), and reach EXTI line n
 * from the port SYSCFG_EXTICR selects (exti.c). Every level change is
 * delivered at once, so a pulse of any length gives its two edges.
 */
#include "chip.h"

#define GPIO_MODER   0x00u
#define GPIO_OTYPER  0x04u
#define GPIO_OSPEEDR 0x08u
#define GPIO_PUPDR   0x0cu
#define GPIO_IDR     0x10u
#define GPIO_ODR     0x14u
#define GPIO_BSRR    0x18u
#define GPIO_LCKR    0x1cu
#define GPIO_AFRL    0x20u
#define GPIO_AFRH    0x24u
#define GPIO_LCKK    (1u << 16)

/*
 * The timer channels of the datasheet's alternate-function map (DS8626
 * table 9) on the pins the board wires to encoders and power stages. The
 * plant drives no other pin, so no other route can carry a signal.
 */
static const struct {
    uint8_t port, pin, af, timer_no, ch;
} tim_routes[] = {
    {4, 9, 1, 1, 0},  {4, 11, 1, 1, 1}, {4, 13, 1, 1, 2}, /* PE9/11/13: TIM1_CH1/2/3 */
    {2, 6, 3, 8, 0},  {2, 7, 3, 8, 1},  {2, 8, 3, 8, 2},  /* PC6/7/8: TIM8_CH1/2/3 */
    {0, 15, 1, 2, 0}, {1, 3, 1, 2, 1},  {1, 10, 1, 2, 2}, /* PA15, PB3, PB10: TIM2_CH1/2/3 */
    {1, 4, 2, 3, 0},  {1, 5, 2, 3, 1},  {1, 0, 2, 3, 2},  /* PB4/5/0: TIM3_CH1/2/3 */
    {1, 6, 2, 4, 0},  {1, 7, 2, 4, 1},  {1, 8, 2, 4, 2},  /* PB6/7/8: TIM4_CH1/2/3 */
    {0, 0, 2, 5, 0},  {0, 1, 2, 5, 1},  {0, 2, 2, 5, 2},  /* PA0/1/2: TIM5_CH1/2/3 */
};

static unsigned pin_mode(const struct gpio *g, unsigned pin)
{
    return (g->moder >> (2u * pin)) & 0x3u;
}

/* The level outside the chip's driver: the plant's, else a pull (board, then internal). */
static bool external_level(const struct gpio *g, unsigned pin)
{
    const uint16_t bit = (uint16_t)(1u << pin);
    if ((g->ext_driven & bit) != 0u) {
        return (g->ext_level & bit) != 0u;
    }
    if ((g->ext_pull_down & bit) != 0u) {
        return false;
    }
    return ((g->pupdr >> (2u * pin)) & 0x3u) == 1u;
}

bool gpio_pin_level(const struct gpio *g, unsigned pin)
{
    if (pin > 15u) {
        return false;
    }
    if (pin_mode(g, pin) == 1u) {
        const bool high = (g->odr & (1u << pin)) != 0u;
        const bool open_drain = (g->otyper & (1u << pin)) != 0u;
        return open_drain ? high && external_level(g, pin) : high;
    }
    return external_level(g, pin);
}

bool gpio_pin_af(const struct gpio *g, unsigned pin, unsigned af)
{
    return pin <= 15u && pin_mode(g, pin) == 2u &&
           ((g->afr[pin / 8u] >> (4u * (pin % 8u))) & 0xfu) == af;
}

bool gpio_pin_output(const struct gpio *g, unsigned pin)
{
    return pin <= 15u && pin_mode(g, pin) == 1u;
}

void gpio_update(struct gpio *g)
{
    struct emu_chip *chip = g->b.chip;
    uint16_t level = 0;
    for (unsigned pin = 0; pin < 16u; pin++) {
        if (gpio_pin_level(g, pin)) {
            level = (uint16_t)(level | (1u << pin));
        }
    }
    const uint16_t changed = (uint16_t)(level ^ g->level);
    g->level = level;
    if ((changed & level) != 0u) {
        chip_board_pins_rose(chip, g->port, (uint16_t)(changed & level));
    }
    for (unsigned pin = 0; pin < 16u; pin++) {
        if ((changed & (1u << pin)) != 0u && syscfg_exti_port(&chip->syscfg, pin) == g->port) {
            exti_line_edge(&chip->exti, pin, (level & (1u << pin)) != 0u);
        }
    }
    for (size_t i = 0; i < sizeof(tim_routes) / sizeof(tim_routes[0]); i++) {
        if (tim_routes[i].port != g->port) {
            continue;
        }
        const unsigned pin = tim_routes[i].pin;
        const bool routed = gpio_pin_af(g, pin, tim_routes[i].af) && (level & (1u << pin)) != 0u;
        tim_input(chip_tim(chip, tim_routes[i].timer_no), tim_routes[i].ch, routed);
    }
}

/* @p new_value with the fields of locked pins (LCKR) kept from @p old; @p bits per pin. */
static uint32_t keep_locked(const struct gpio *g, uint32_t old, uint32_t new_value, unsigned bits,
                            unsigned first_pin)
{
    if (!g->locked) {
        return new_value;
    }
    const uint32_t field = (1u << bits) - 1u;
    for (unsigned i = 0; i < 32u / bits; i++) {
        if ((g->lckr & (1u << (first_pin + i))) != 0u) {
            const uint32_t m = field << (bits * i);
            new_value = (new_value & ~m) | (old & m);
        }
    }
    return new_value;
}

static bool gpio_read32(struct chip_block *b, uint32_t offset, uint32_t *value)
{
    struct gpio *g = (struct gpio *)b;
    switch (offset) {
    case GPIO_MODER:
        *value = g->moder;
        return true;
    case GPIO_OTYPER:
        *value = g->otyper;
        return true;
    case GPIO_OSPEEDR:
        *value = g->ospeedr;
        return true;
    case GPIO_PUPDR:
        *value = g->pupdr;
        return true;
    case GPIO_IDR:
        *value = g->level;
        return true;
    case GPIO_ODR:
        *value = g->odr;
        return true;
    case GPIO_BSRR:
        *value = 0;
        return true; /* write-only */
    case GPIO_LCKR:
        /* The lock sequence ends with a read: the lock holds from here until reset. */
        if (g->lck_seq == 3u) {
            g->locked = true;
            g->lckr |= GPIO_LCKK;
            g->lck_seq = 0;
        }
        *value = g->lckr;
        return true;
    case GPIO_AFRL:
        *value = g->afr[0];
        return true;
    case GPIO_AFRH:
        *value = g->afr[1];
        return true;
    default:
        return false;
    }
}

static bool gpio_write32(struct chip_block *b, uint32_t offset, uint32_t value, uint32_t mask)
{
    struct gpio *g = (struct gpio *)b;
    const uint32_t v = value & mask;
    switch (offset) {
    case GPIO_MODER:
        g->moder = keep_locked(g, g->moder, (g->moder & ~mask) | v, 2, 0);
        break;
    case GPIO_OTYPER:
        g->otyper = keep_locked(g, g->otyper, (g->otyper & ~mask) | v, 1, 0) & 0xffffu;
        break;
    case GPIO_OSPEEDR:
        g->ospeedr = keep_locked(g, g->ospeedr, (g->ospeedr & ~mask) | v, 2, 0);
        break;
    case GPIO_PUPDR:
        g->pupdr = keep_locked(g, g->pupdr, (g->pupdr & ~mask) | v, 2, 0);
        break;
    case GPIO_IDR:
        return false; /* read-only: writing it is a firmware bug */
    case GPIO_ODR:
        g->odr = ((g->odr & ~mask) | v) & 0xffffu;
        break;
    case GPIO_BSRR:
        /* Set wins over reset when both bits of a pin are written 1 (RM0090 8.4.7). */
        g->odr = ((g->odr & ~(v >> 16)) | (v & 0xffffu)) & 0xffffu;
        break;
    case GPIO_LCKR: {
        const uint32_t w = (g->lckr & ~mask) | v;
        const bool lckk = (w & GPIO_LCKK) != 0u;
        if (g->locked) {
            break;
        }
        if (g->lck_seq == 0u && lckk) {
            g->lckr = w & 0xffffu;
            g->lck_seq = 1;
        } else if (g->lck_seq == 1u && !lckk && (w & 0xffffu) == g->lckr) {
            g->lck_seq = 2;
        } else if (g->lck_seq == 2u && lckk && (w & 0xffffu) == g->lckr) {
            g->lck_seq = 3;
        } else {
            g->lck_seq = lckk ? 1u : 0u;
            g->lckr = w & 0xffffu;
        }
        break;
    }
    case GPIO_AFRL:
        g->afr[0] = keep_locked(g, g->afr[0], (g->afr[0] & ~mask) | v, 4, 0);
        break;
    case GPIO_AFRH:
        g->afr[1] = keep_locked(g, g->afr[1], (g->afr[1] & ~mask) | v, 4, 8);
        break;
    default:
        return false;
    }
    gpio_update(g);
    return true;
}

static void gpio_reset(struct chip_block *b, bool power)
{
    (void)power;
    struct gpio *g = (struct gpio *)b;
    g->moder = emu_svd_reset_at(b->svd, GPIO_MODER);
    g->otyper = emu_svd_reset_at(b->svd, GPIO_OTYPER);
    g->ospeedr = emu_svd_reset_at(b->svd, GPIO_OSPEEDR);
    g->pupdr = emu_svd_reset_at(b->svd, GPIO_PUPDR);
    g->odr = 0;
    g->lckr = 0;
    g->lck_seq = 0;
    g->locked = false;
    g->afr[0] = emu_svd_reset_at(b->svd, GPIO_AFRL);
    g->afr[1] = emu_svd_reset_at(b->svd, GPIO_AFRH);
    /* ext_* are the board's wires: a reset of the chip leaves them. */
}

const struct chip_block_ops gpio_ops = {gpio_read32, gpio_write32, NULL, NULL, gpio_reset};

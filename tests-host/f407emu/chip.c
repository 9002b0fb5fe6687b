/*
 * The chip: every peripheral block the firmware uses, the generic part of a
 * register access (widths, the RCC clock gate, reserved bits from the SVD),
 * and the board's wiring from docs/board.md's pin table, which is what the
 * plant drives and sees. Whether a plant signal reaches a timer or the USART
 * is decided by the chip's alternate-function map (the datasheet's, for the
 * pins the board uses) and the firmware's GPIO configuration, so a pin map
 * that differs from the board's shows up as an encoder that does not count.
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "chip.h"

/* ---- services to the models ---- */

uint64_t chip_now(const struct emu_chip *chip)
{
    return chip->bus->now_ps(chip->bus->core);
}

void chip_fail(const struct emu_chip *chip, const char *fmt, ...)
{
    char msg[256];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof(msg), fmt, ap);
    va_end(ap);
    chip->bus->fail(chip->bus->core, "%s", msg);
}

void chip_irq(const struct emu_chip *chip, int irq, bool level)
{
    if (irq >= 0) {
        chip->bus->irq_line(chip->bus->core, (unsigned)irq, level);
    }
}

bool chip_frozen(const struct emu_chip *chip, bool apb2, uint32_t bit)
{
    const uint32_t fz = apb2 ? chip->dbg.apb2_fz : chip->dbg.apb1_fz;
    return (fz & bit) != 0u && chip->bus->debug_halted(chip->bus->core);
}

void chip_advance_all(struct emu_chip *chip, uint64_t now_ps)
{
    for (size_t i = 0; i < chip->nblocks; i++) {
        struct chip_block *b = chip->block_of[i];
        if (b->ops->advance != NULL) {
            b->ops->advance(b, now_ps);
        }
    }
}

struct tim *chip_tim(struct emu_chip *chip, unsigned no)
{
    for (size_t i = 0; i < CHIP_NTIM; i++) {
        if (chip->tim[i].no == no) {
            return &chip->tim[i];
        }
    }
    return NULL;
}

/* chip_tim() for the plant's read-only look at the outputs. */
static const struct tim *tim_const(const struct emu_chip *chip, unsigned no)
{
    for (size_t i = 0; i < CHIP_NTIM; i++) {
        if (chip->tim[i].no == no) {
            return &chip->tim[i];
        }
    }
    return NULL;
}

void chip_block_reset_from_rcc(struct emu_chip *chip, unsigned bus, uint32_t bits)
{
    for (size_t i = 0; i < chip->nblocks; i++) {
        struct chip_block *b = chip->block_of[i];
        if (b->clk_bus == bus && b->rst_bit_valid && (bits & (1u << b->clk_bit)) != 0u) {
            b->ops->reset(b, false);
        }
    }
}

/* ---- the generic register access ---- */

static const char *const clk_reg_name[] = {"", "AHB1ENR", "APB1ENR", "APB2ENR"};

/*
 * Bits a write may set beyond those the SVD defines: PWR's VOS and VOSRDY,
 * which RM0090 defines for the STM32F407 and the SVD omits; and all of the
 * status registers whose flags are rc_w0 (TIMx_SR, USART_SR), where writing
 * 1 leaves a bit as it is: ST's own idiom clears one flag with
 * SR = ~FLAG, so 1s in their reserved bits are no firmware error.
 */
static uint32_t write_tolerated_bits(const struct chip_block *b, uint32_t offset)
{
    const struct emu_chip *chip = b->chip;
    if (b == &chip->pwr.b && (offset == 0x00u || offset == 0x04u)) {
        return 1u << 14; /* PWR_CR.VOS, PWR_CSR.VOSRDY */
    }
    if ((b->ops == &tim_ops && offset == 0x10u) || (b == &chip->usart3.b && offset == 0x00u)) {
        return 0xffffffffu;
    }
    return 0;
}

static bool width_ok(uint32_t offset, unsigned size)
{
    return (size == 1u || size == 2u || size == 4u) && offset % size == 0u;
}

/* A block without its clock reads 0 and ignores writes on silicon: a firmware
 * bug here, except in a fault handler, whose motors-off writes must work
 * whenever the fault came (before the timers' clocks are on, too). */
static bool clock_ok(const struct chip_block *b, uint32_t offset, const char *what)
{
    if (b->clk_bus == CLK_ALWAYS || rcc_clock_on(&b->chip->rcc, b->clk_bus, b->clk_bit)) {
        return true;
    }
    const struct emu_bus *bus = b->chip->bus;
    if (bus->in_fault_handler != NULL && bus->in_fault_handler(bus->core)) {
        return false; /* ignored, as on silicon */
    }
    char name[64];
    emu_svd_name(b->periph.base + offset, name, sizeof(name));
    chip_fail(b->chip, "%s of %s with its clock off (RCC_%s bit %u clear)", what, name,
              clk_reg_name[b->clk_bus], (unsigned)b->clk_bit);
    return false;
}

static bool block_read(void *state, uint32_t offset, unsigned size, uint32_t *value)
{
    struct chip_block *b = state;
    if (!width_ok(offset, size) || offset >= b->periph.size) {
        return false;
    }
    if (!clock_ok(b, offset, "read")) {
        *value = 0; /* as on silicon; outside a fault handler the run has failed */
        return true;
    }
    uint32_t word;
    if (!b->ops->read32(b, offset & ~3u, &word)) {
        return false;
    }
    const unsigned shift = 8u * (offset & 3u);
    *value = size == 4u ? word : (word >> shift) & ((1u << (8u * size)) - 1u);
    return true;
}

static bool block_write(void *state, uint32_t offset, unsigned size, uint32_t value)
{
    struct chip_block *b = state;
    if (!width_ok(offset, size) || offset >= b->periph.size) {
        return false;
    }
    if (!clock_ok(b, offset, "write")) {
        return true;
    }
    const uint32_t off4 = offset & ~3u;
    const unsigned shift = 8u * (offset & 3u);
    const uint32_t mask = (size == 4u ? 0xffffffffu : ((1u << (8u * size)) - 1u)) << shift;
    const uint32_t v = (value << shift) & mask;
    uint32_t defined;
    if (!emu_svd_defined_mask(b->svd, off4, &defined)) {
        return false;
    }
    /* A reserved bit may be written back as it reads (its reset value), never set otherwise. */
    defined |= emu_svd_reset_at(b->svd, off4) | write_tolerated_bits(b, off4);
    if ((v & ~defined) != 0u) {
        return false;
    }
    return b->ops->write32(b, off4, v, mask);
}

static void block_advance(void *state, uint64_t now_ps)
{
    struct chip_block *b = state;
    if (b->ops->advance != NULL) {
        b->ops->advance(b, now_ps);
    }
}

static uint64_t block_next_event(void *state)
{
    struct chip_block *b = state;
    return b->ops->next_event != NULL ? b->ops->next_event(b) : UINT64_MAX;
}

static void block_reset(void *state, bool power)
{
    struct chip_block *b = state;
    b->ops->reset(b, power);
}

static void add_block(struct emu_chip *chip, struct chip_block *b, const char *name,
                      const struct chip_block_ops *ops, unsigned clk_bus, unsigned clk_bit)
{
    b->chip = chip;
    b->ops = ops;
    b->svd = emu_svd_periph_named(name);
    b->clk_bus = (uint8_t)clk_bus;
    b->clk_bit = (uint8_t)clk_bit;
    b->rst_bit_valid = clk_bus != CLK_ALWAYS;
    b->periph.name = b->svd->name;
    b->periph.base = b->svd->base;
    b->periph.size = b->svd->size;
    b->periph.state = b;
    b->periph.read = block_read;
    b->periph.write = block_write;
    b->periph.advance = block_advance;
    b->periph.next_event = block_next_event;
    b->periph.reset = block_reset;
    chip->block_of[chip->nblocks++] = b;
}

/* ---- the board (docs/board.md) ---- */

/* Pins the plant drives for each encoder: A = CH1, B = CH2, index = CH3. */
static const struct chip_encoder board_encoders[CHIP_NENC] = {
    {1, 'E', 'E', 'E', 9, 11, 13, 0}, /* drive 1 */
    {8, 'C', 'C', 'C', 6, 7, 8, 0},   /* steer 1 */
    {2, 'A', 'B', 'B', 15, 3, 10, 0}, /* drive 2 */
    {3, 'B', 'B', 'B', 4, 5, 0, 0},   /* steer 2 */
    {4, 'B', 'B', 'B', 6, 7, 8, 0},   /* drive 3 */
    {5, 'A', 'A', 'A', 0, 1, 2, 0},   /* steer 3 */
};

/* The four powered joints: PWM output (timer, channel, pin) and direction pin on port D. */
static const struct chip_motor board_motors[4] = {
    {9, 0, 'E', 5, 0},   /* drive 1 */
    {9, 1, 'E', 6, 1},   /* steer 1 */
    {12, 0, 'B', 14, 2}, /* drive 2 */
    {12, 1, 'B', 15, 3}, /* steer 2 */
};

const struct chip_motor *chip_board_motors(void)
{
    return board_motors;
}

#define BOARD_ENABLE_PIN 4u /* PD4 */
#define BOARD_ESTOP_PIN  4u /* PE4 */

static struct gpio *port_of(struct emu_chip *chip, char port)
{
    const unsigned i = (unsigned)(port - 'A');
    return i < CHIP_NGPIO ? &chip->gpio[i] : NULL;
}

void chip_board_pins_rose(struct emu_chip *chip, unsigned port, uint16_t rose)
{
    /* PD4 triggers the driver board's enable monostable while it is an output
     * (an input floats to the board's pull-down: no edge). */
    if (port == 3u && (rose & (1u << BOARD_ENABLE_PIN)) != 0u &&
        gpio_pin_output(&chip->gpio[3], BOARD_ENABLE_PIN)) {
        chip->enable_triggered = true;
        chip->enable_edges++;
        chip->enable_trigger_ps = chip_now(chip);
    }
}

/* The plant drives @p pin of @p port to @p level (the board's wire). */
static void drive_pin(struct emu_chip *chip, char port, unsigned pin, bool level)
{
    struct gpio *g = port_of(chip, port);
    if (g == NULL || pin > 15u) {
        chip_fail(chip, "pin P%c%u: the STM32F407VG model has ports A-E, pins 0-15", port, pin);
        return;
    }
    const uint16_t bit = (uint16_t)(1u << pin);
    g->ext_driven = (uint16_t)(g->ext_driven | bit);
    g->ext_level = level ? (uint16_t)(g->ext_level | bit) : (uint16_t)(g->ext_level & ~bit);
    gpio_update(g);
}

/* ---- periph.h: the chip ---- */

struct emu_chip *emu_chip_create(const struct emu_bus *bus, const struct f407emu_options *opt)
{
    struct emu_chip *chip = calloc(1, sizeof(*chip));
    if (chip == NULL) {
        return NULL;
    }
    chip->bus = bus;
    chip->opt = *opt;
    add_block(chip, &chip->rcc.b, "RCC", &rcc_ops, CLK_ALWAYS, 0);
    add_block(chip, &chip->flash.b, "FLASH", &flash_ops, CLK_ALWAYS, 0);
    add_block(chip, &chip->pwr.b, "PWR", &pwr_ops, CLK_APB1, 28);
    static const char *const gpio_names[CHIP_NGPIO] = {"GPIOA", "GPIOB", "GPIOC", "GPIOD", "GPIOE"};
    for (unsigned i = 0; i < CHIP_NGPIO; i++) {
        chip->gpio[i].port = i;
        add_block(chip, &chip->gpio[i].b, gpio_names[i], &gpio_ops, CLK_AHB1, i);
    }
    /* The driver board pulls its enable input low (docs/board.md). */
    chip->gpio[3].ext_pull_down = (uint16_t)(1u << BOARD_ENABLE_PIN);
    static const struct {
        unsigned no;
        const char *name;
        unsigned bus, bit;
    } tims[CHIP_NTIM] = {
        {1, "TIM1", CLK_APB2, 0}, {8, "TIM8", CLK_APB2, 1},  {2, "TIM2", CLK_APB1, 0},
        {3, "TIM3", CLK_APB1, 1}, {4, "TIM4", CLK_APB1, 2},  {5, "TIM5", CLK_APB1, 3},
        {7, "TIM7", CLK_APB1, 5}, {9, "TIM9", CLK_APB2, 16}, {12, "TIM12", CLK_APB1, 6},
    };
    for (unsigned i = 0; i < CHIP_NTIM; i++) {
        tim_init(&chip->tim[i], tims[i].no);
        add_block(chip, &chip->tim[i].b, tims[i].name, &tim_ops, tims[i].bus, tims[i].bit);
    }
    add_block(chip, &chip->usart3.b, "USART3", &usart_ops, CLK_APB1, 18);
    chip->dma[0].no = 1;
    chip->dma[1].no = 2;
    add_block(chip, &chip->dma[0].b, "DMA1", &dma_ops, CLK_AHB1, 21);
    add_block(chip, &chip->dma[1].b, "DMA2", &dma_ops, CLK_AHB1, 22);
    add_block(chip, &chip->iwdg.b, "IWDG", &iwdg_ops, CLK_ALWAYS, 0);
    add_block(chip, &chip->exti.b, "EXTI", &exti_ops, CLK_ALWAYS, 0);
    add_block(chip, &chip->syscfg.b, "SYSCFG", &syscfg_ops, CLK_APB2, 14);
    add_block(chip, &chip->dbg.b, "DBG", &dbgmcu_ops, CLK_ALWAYS, 0);
    for (size_t i = 0; i < chip->nblocks; i++) {
        chip->blocks[i] = chip->block_of[i]->periph;
    }
    memcpy(chip->enc, board_encoders, sizeof(chip->enc));
    emu_chip_reset(chip, true, 0);
    /* The plant's wires: encoder lines low, the e-stop loop closed (PE4 to ground). */
    for (unsigned i = 0; i < CHIP_NENC; i++) {
        drive_pin(chip, chip->enc[i].port_a, chip->enc[i].pin_a, false);
        drive_pin(chip, chip->enc[i].port_b, chip->enc[i].pin_b, false);
        drive_pin(chip, chip->enc[i].port_i, chip->enc[i].pin_i, false);
    }
    drive_pin(chip, 'E', BOARD_ESTOP_PIN, false);
    return chip;
}

void emu_chip_destroy(struct emu_chip *chip)
{
    free(chip);
}

void emu_chip_blocks(struct emu_chip *chip, struct emu_periph **list, size_t *count)
{
    *list = chip->blocks;
    *count = chip->nblocks;
}

void emu_chip_clocks(const struct emu_chip *chip, struct emu_clocks *out)
{
    rcc_clocks(&chip->rcc, &chip->opt, out);
}

void emu_chip_reset(struct emu_chip *chip, bool power, uint32_t csr_flags)
{
    for (size_t i = 0; i < chip->nblocks; i++) {
        chip->block_of[i]->ops->reset(chip->block_of[i], power);
    }
    rcc_reset_flags(&chip->rcc, power, csr_flags);
    for (unsigned i = 0; i < CHIP_NGPIO; i++) {
        gpio_update(&chip->gpio[i]);
    }
}

void emu_chip_uart_stats(const struct emu_chip *chip, uint32_t *baud, uint32_t *overruns,
                         uint32_t *dropped)
{
    *baud = usart_baud(&chip->usart3);
    *overruns = chip->usart3.overruns;
    *dropped = chip->usart3.dropped;
}

void emu_chip_encoder_move(struct emu_chip *chip, unsigned timer_no, int32_t edges,
                           int32_t index_after_edges)
{
    struct chip_encoder *e = NULL;
    for (unsigned i = 0; i < CHIP_NENC; i++) {
        if (chip->enc[i].timer_no == timer_no) {
            e = &chip->enc[i];
        }
    }
    if (e == NULL) {
        chip_fail(chip, "encoder_move: no encoder on TIM%u (docs/board.md: 1, 2, 3, 4, 5, 8)",
                  timer_no);
        return;
    }
    chip_advance_all(chip, chip_now(chip));
    const uint32_t n = edges < 0 ? (uint32_t)(-(int64_t)edges) : (uint32_t)edges;
    const int64_t index_at = index_after_edges < 0 ? -1 : (int64_t)index_after_edges;
    for (uint32_t k = 0; k <= n; k++) {
        if ((int64_t)k == index_at || (k == n && index_at > (int64_t)n)) {
            drive_pin(chip, e->port_i, e->pin_i, true);
            drive_pin(chip, e->port_i, e->pin_i, false);
        }
        if (k == n) {
            break;
        }
        /* Forward is A leading B: (A,B) = 00, 10, 11, 01. */
        e->phase = (e->phase + (edges < 0 ? 3u : 1u)) & 3u;
        const bool a = e->phase == 1u || e->phase == 2u;
        const bool b = e->phase >= 2u;
        drive_pin(chip, e->port_a, e->pin_a, a);
        drive_pin(chip, e->port_b, e->pin_b, b);
    }
}

void emu_chip_motors(const struct emu_chip *chip, struct f407emu_motors *out)
{
    const struct gpio *d = &chip->gpio[3];
    bool compare_set = false;
    for (unsigned i = 0; i < 4; i++) {
        const struct tim *t = tim_const(chip, board_motors[i].timer_no);
        const struct gpio *g = &chip->gpio[board_motors[i].port - 'A'];
        /* TIM9 is AF3, TIM12 AF9 on these pins (datasheet's alternate-function map). */
        const unsigned af = board_motors[i].timer_no == 9u ? 3u : 9u;
        float duty = 0.0f;
        if (gpio_pin_af(g, board_motors[i].pin, af)) {
            duty = tim_pwm_duty(t, board_motors[i].ch);
        }
        out->duty[i] = gpio_pin_level(d, board_motors[i].dir_pin) ? -duty : duty;
        compare_set = compare_set || tim_compare_set(t, board_motors[i].ch);
    }
    out->compare_set = compare_set;
    out->enable_edges = chip->enable_edges;
    out->enable_pin = gpio_pin_output(d, BOARD_ENABLE_PIN) && gpio_pin_level(d, BOARD_ENABLE_PIN);
    /* The monostable is the board's, not the chip's: a chip reset leaves it
     * running out its time. */
    const uint64_t hold = chip->opt.enable_hold_ps;
    out->enable = hold == 0u
                      ? out->enable_pin
                      : chip->enable_triggered && chip_now(chip) - chip->enable_trigger_ps < hold;
    out->pwm_running =
        tim_counting_outputs(tim_const(chip, 9)) && tim_counting_outputs(tim_const(chip, 12));
}

void emu_chip_set_enable_hold(struct emu_chip *chip, uint64_t hold_ps)
{
    chip->opt.enable_hold_ps = hold_ps;
}

void emu_chip_pin_set(struct emu_chip *chip, char port, unsigned pin, bool level)
{
    chip_advance_all(chip, chip_now(chip));
    drive_pin(chip, port, pin, level);
}

bool emu_chip_pin_get(const struct emu_chip *chip, char port, unsigned pin)
{
    const unsigned i = (unsigned)(port - 'A');
    return i < CHIP_NGPIO && pin <= 15u && gpio_pin_level(&chip->gpio[i], pin);
}

void emu_chip_uart_send(struct emu_chip *chip, const uint8_t *data, size_t len)
{
    chip->usart3.b.ops->advance(&chip->usart3.b, chip_now(chip));
    usart_host_send(&chip->usart3, data, len);
}

size_t emu_chip_uart_recv(struct emu_chip *chip, uint8_t *out, size_t max)
{
    return usart_host_recv(&chip->usart3, out, max);
}

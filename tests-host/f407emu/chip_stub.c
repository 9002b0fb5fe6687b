/*
 * TEST STUB of the chip (periph.h), for the core's own tests only: the real
 * chip.c and svd.c replace it. It has three blocks:
 *   RCC   (0x40023800) registers that hold what is written; a ready flag
 *         follows its enable (HSIRDY, HSERDY, PLLRDY, PLLI2SRDY) and SWS
 *         follows SW; SYSCLK is
 *         16 MHz, or 168 MHz while SW selects the PLL;
 *   FLASH (0x40023C00) registers that hold what is written;
 *   TIM6  (0x40001000) a test timer, not the STM32 one: +0x00 period in ns
 *         (periodic events from the write on, 0 stops), +0x04 the count of
 *         events, +0x08 a write clears its IRQ line (54), +0x0C a byte
 *         written there comes out of the "USART" at the next event, +0x10
 *         a write asks for a system reset with those RCC_CSR flags (as the
 *         IWDG does).
 * Every other address belongs to no block, unless the test sets
 * chip_stub_permissive before creating the chip: then every other register
 * of APB1/APB2/AHB1 and DBGMCU holds what is written, and TIM7 (0x40001400)
 * sets SR.UIF and raises IRQ 55 every millisecond (the firmware's tick), so
 * that the real image runs its control step for the speed measurement.
 */
#include <stdlib.h>
#include <string.h>
#include <stdio.h>

#include "f407emu.h"
#include "periph.h"

#define STUB_REGS     256u
#define STUB_TIM6_IRQ 54u
#define STUB_TX_CAP   256u
/* HSION, HSEON, PLLON, PLLI2SON: each ready flag is the bit above its enable. */
#define RCC_CR_ONS     0x05010001u
#define RCC_CSR_OFFSET 0x74u

struct stub_ram {
    uint32_t regs[STUB_REGS];
};

struct stub_timer {
    const struct emu_bus *bus;
    uint64_t period_ps, next_ps;
    uint64_t last_ps; /* the time of the last advance: a halt shifts the events by its length */
    uint32_t count;
    uint8_t tx_pending[STUB_TX_CAP];
    size_t tx_pending_len;
};

#define STUB_TIM7_IRQ 55u
#define STUB_TIM7_SR  0x10u
#define STUB_BUS_BASE 0x40000000u
#define STUB_BUS_SIZE 0x00080000u
#define STUB_TICK_PS  1000000000ull

bool chip_stub_permissive;

struct stub_tick {
    const struct emu_bus *bus;
    uint32_t regs[STUB_REGS];
    uint64_t next_ps, last_ps;
};

/* The rest of the bus, in three ranges around the blocks above (blocks never overlap). */
struct stub_bus {
    uint32_t *regs; /* shared by the ranges, indexed from STUB_BUS_BASE */
    uint32_t from;  /* the range's offset from STUB_BUS_BASE */
};

struct emu_chip {
    const struct emu_bus *bus;
    struct stub_ram rcc, flash, dbgmcu;
    struct stub_timer tim6;
    struct stub_tick tim7;
    struct stub_bus rest[3];
    uint8_t tx[STUB_TX_CAP];
    size_t tx_len;
    struct emu_periph blocks[8];
    size_t nblocks;
};

static bool ram_read(void *state, uint32_t offset, unsigned size, uint32_t *value)
{
    struct stub_ram *r = state;
    uint32_t word = r->regs[offset / 4u];
    *value = size == 4u ? word : (word >> (8u * (offset & 3u))) & ((1u << (8u * size)) - 1u);
    return true;
}

static bool ram_write(void *state, uint32_t offset, unsigned size, uint32_t value)
{
    struct stub_ram *r = state;
    if (size == 4u) {
        r->regs[offset / 4u] = value;
    } else {
        unsigned shift = 8u * (offset & 3u);
        uint32_t mask = ((1u << (8u * size)) - 1u) << shift;
        r->regs[offset / 4u] = (r->regs[offset / 4u] & ~mask) | ((value << shift) & mask);
    }
    return true;
}

static bool rcc_write(void *state, uint32_t offset, unsigned size, uint32_t value)
{
    struct stub_ram *r = state;
    ram_write(state, offset, size, value);
    uint32_t cr = r->regs[0];
    cr = (cr & ~(RCC_CR_ONS << 1)) | (cr & RCC_CR_ONS) << 1;
    r->regs[0] = cr;
    uint32_t cfgr = r->regs[2];
    r->regs[2] = (cfgr & ~0xCu) | (cfgr & 3u) << 2;
    return true;
}

static bool tim_read(void *state, uint32_t offset, unsigned size, uint32_t *value)
{
    struct stub_timer *t = state;
    if (size != 4u) {
        return false;
    }
    switch (offset) {
    case 0x00u:
        *value = (uint32_t)(t->period_ps / 1000u);
        return true;
    case 0x04u:
        *value = t->count;
        return true;
    default:
        return false;
    }
}

static bool tim_write(void *state, uint32_t offset, unsigned size, uint32_t value)
{
    struct stub_timer *t = state;
    if (size != 4u) {
        return false;
    }
    switch (offset) {
    case 0x00u:
        t->period_ps = (uint64_t)value * 1000u;
        t->last_ps = t->bus->now_ps(t->bus->core);
        t->next_ps = value != 0u ? t->last_ps + t->period_ps : UINT64_MAX;
        return true;
    case 0x08u:
        t->bus->irq_line(t->bus->core, STUB_TIM6_IRQ, false);
        return true;
    case 0x10u:
        t->bus->request_reset(t->bus->core, value);
        return true;
    case 0x0Cu:
        if (t->tx_pending_len < STUB_TX_CAP) {
            t->tx_pending[t->tx_pending_len++] = (uint8_t)value;
        }
        return true;
    default:
        return false;
    }
}

static void tim_advance(void *state, uint64_t now_ps)
{
    struct stub_timer *t = state;
    if (t->bus->debug_halted(t->bus->core)) {
        if (t->period_ps != 0u) {
            t->next_ps += now_ps - t->last_ps;
        }
        t->last_ps = now_ps;
        return;
    }
    t->last_ps = now_ps;
    while (t->period_ps != 0u && now_ps >= t->next_ps) {
        t->next_ps += t->period_ps;
        t->count++;
        t->bus->irq_line(t->bus->core, STUB_TIM6_IRQ, true);
        struct emu_chip *chip = (struct emu_chip *)((char *)t - offsetof(struct emu_chip, tim6));
        for (size_t i = 0; i < t->tx_pending_len && chip->tx_len < STUB_TX_CAP; i++) {
            chip->tx[chip->tx_len++] = t->tx_pending[i];
        }
        t->tx_pending_len = 0;
    }
}

static uint64_t tim_next_event(void *state)
{
    struct stub_timer *t = state;
    return t->period_ps != 0u ? t->next_ps : UINT64_MAX;
}

static void tim_reset(void *state, bool power)
{
    struct stub_timer *t = state;
    (void)power;
    t->period_ps = 0;
    t->next_ps = UINT64_MAX;
    t->count = 0;
    t->tx_pending_len = 0;
}

static bool tick_read(void *state, uint32_t offset, unsigned size, uint32_t *value)
{
    struct stub_tick *t = state;
    if (size != 4u) {
        return false;
    }
    *value = t->regs[offset / 4u];
    return true;
}

static bool tick_write(void *state, uint32_t offset, unsigned size, uint32_t value)
{
    struct stub_tick *t = state;
    if (size != 4u) {
        return false;
    }
    if (offset == STUB_TIM7_SR) { /* rc_w0 */
        t->regs[offset / 4u] &= value;
        if ((t->regs[offset / 4u] & 1u) == 0u) {
            t->bus->irq_line(t->bus->core, STUB_TIM7_IRQ, false);
        }
    } else {
        t->regs[offset / 4u] = value;
    }
    return true;
}

static void tick_advance(void *state, uint64_t now_ps)
{
    struct stub_tick *t = state;
    if (t->bus->debug_halted(t->bus->core)) {
        t->next_ps += now_ps - t->last_ps;
    }
    t->last_ps = now_ps;
    while (now_ps >= t->next_ps) {
        t->next_ps += STUB_TICK_PS;
        t->regs[STUB_TIM7_SR / 4u] |= 1u;
        t->bus->irq_line(t->bus->core, STUB_TIM7_IRQ, true);
    }
}

static uint64_t tick_next_event(void *state)
{
    return ((struct stub_tick *)state)->next_ps;
}

static void tick_reset(void *state, bool power)
{
    struct stub_tick *t = state;
    (void)power;
    memset(t->regs, 0, sizeof t->regs);
    t->last_ps = t->bus->now_ps(t->bus->core);
    t->next_ps = t->last_ps + STUB_TICK_PS;
}

static bool bus_read(void *state, uint32_t offset, unsigned size, uint32_t *value)
{
    struct stub_bus *b = state;
    uint32_t word = b->regs[(b->from + offset) / 4u];
    *value = size == 4u ? word : (word >> (8u * (offset & 3u))) & ((1u << (8u * size)) - 1u);
    return true;
}

static bool bus_write(void *state, uint32_t offset, unsigned size, uint32_t value)
{
    struct stub_bus *b = state;
    unsigned shift = 8u * (offset & 3u);
    uint32_t mask = size == 4u ? 0xFFFFFFFFu : ((1u << (8u * size)) - 1u) << shift;
    uint32_t *r = &b->regs[(b->from + offset) / 4u];
    *r = (*r & ~mask) | ((value << shift) & mask);
    return true;
}

struct emu_chip *emu_chip_create(const struct emu_bus *bus, const struct f407emu_options *opt)
{
    (void)opt;
    struct emu_chip *c = calloc(1, sizeof *c);
    if (c == NULL) {
        return NULL;
    }
    c->bus = bus;
    c->tim6.bus = bus;
    c->blocks[0] = (struct emu_periph){.name = "RCC",
                                       .base = 0x40023800u,
                                       .size = 0x400u,
                                       .state = &c->rcc,
                                       .read = ram_read,
                                       .write = rcc_write};
    c->blocks[1] = (struct emu_periph){.name = "FLASH",
                                       .base = 0x40023C00u,
                                       .size = 0x400u,
                                       .state = &c->flash,
                                       .read = ram_read,
                                       .write = ram_write};
    c->blocks[2] = (struct emu_periph){.name = "TIM6",
                                       .base = 0x40001000u,
                                       .size = 0x400u,
                                       .state = &c->tim6,
                                       .read = tim_read,
                                       .write = tim_write,
                                       .advance = tim_advance,
                                       .next_event = tim_next_event,
                                       .reset = tim_reset};
    c->nblocks = 3;
    if (chip_stub_permissive) {
        c->tim7.bus = bus;
        uint32_t *regs = calloc(STUB_BUS_SIZE / 4u, sizeof(uint32_t));
        if (regs == NULL) {
            free(c);
            return NULL;
        }
        c->blocks[3] = (struct emu_periph){.name = "TIM7",
                                           .base = 0x40001400u,
                                           .size = 0x400u,
                                           .state = &c->tim7,
                                           .read = tick_read,
                                           .write = tick_write,
                                           .advance = tick_advance,
                                           .next_event = tick_next_event,
                                           .reset = tick_reset};
        c->blocks[4] = (struct emu_periph){.name = "DBGMCU",
                                           .base = 0xE0042000u,
                                           .size = 0x400u,
                                           .state = &c->dbgmcu,
                                           .read = ram_read,
                                           .write = ram_write};
        static const uint32_t ranges[3][2] = {
            {0x40000000u, 0x40001000u}, {0x40001800u, 0x40023800u}, {0x40024000u, 0x40080000u}};
        for (size_t i = 0; i < 3u; i++) {
            c->rest[i] = (struct stub_bus){regs, ranges[i][0] - STUB_BUS_BASE};
            c->blocks[5u + i] = (struct emu_periph){.name = "BUS",
                                                    .base = ranges[i][0],
                                                    .size = ranges[i][1] - ranges[i][0],
                                                    .state = &c->rest[i],
                                                    .read = bus_read,
                                                    .write = bus_write};
        }
        c->nblocks = 8;
    }
    return c;
}

void emu_chip_destroy(struct emu_chip *chip)
{
    free(chip->rest[0].regs);
    free(chip);
}

void emu_chip_blocks(struct emu_chip *chip, struct emu_periph **list, size_t *count)
{
    *list = chip->blocks;
    *count = chip->nblocks;
}

void emu_chip_clocks(const struct emu_chip *chip, struct emu_clocks *out)
{
    uint32_t hz = (chip->rcc.regs[2] & 3u) == 2u ? 168000000u : 16000000u;
    *out = (struct emu_clocks){hz, hz, hz, hz, hz, hz, 32000u, false};
}

void emu_chip_reset(struct emu_chip *chip, bool power, uint32_t csr_flags)
{
    uint32_t csr = power ? 0u : chip->rcc.regs[RCC_CSR_OFFSET / 4u];
    memset(chip->rcc.regs, 0, sizeof chip->rcc.regs);
    memset(chip->flash.regs, 0, sizeof chip->flash.regs);
    chip->rcc.regs[0] = 0x83u; /* HSION, HSIRDY */
    chip->rcc.regs[RCC_CSR_OFFSET / 4u] = csr | csr_flags;
    tim_reset(&chip->tim6, power);
    if (chip->nblocks > 3u) {
        tick_reset(&chip->tim7, power);
        memset(chip->dbgmcu.regs, 0, sizeof chip->dbgmcu.regs);
        memset(chip->rest[0].regs, 0, STUB_BUS_SIZE);
    }
    chip->tx_len = 0;
}

void emu_chip_uart_stats(const struct emu_chip *chip, uint32_t *baud, uint32_t *overruns,
                         uint32_t *dropped)
{
    (void)chip;
    *baud = 0;
    *overruns = 0;
    *dropped = 0;
}

void emu_chip_encoder_move(struct emu_chip *chip, unsigned timer_no, int32_t edges,
                           int32_t index_after_edges)
{
    (void)chip;
    (void)timer_no;
    (void)edges;
    (void)index_after_edges;
}

void emu_chip_motors(const struct emu_chip *chip, struct f407emu_motors *out)
{
    (void)chip;
    memset(out, 0, sizeof *out);
}

void emu_chip_set_enable_hold(struct emu_chip *chip, uint64_t hold_ps)
{
    (void)chip;
    (void)hold_ps;
}

void emu_chip_pin_set(struct emu_chip *chip, char port, unsigned pin, bool level)
{
    (void)chip;
    (void)port;
    (void)pin;
    (void)level;
}

bool emu_chip_pin_get(const struct emu_chip *chip, char port, unsigned pin)
{
    (void)chip;
    (void)port;
    (void)pin;
    return false;
}

void emu_chip_uart_send(struct emu_chip *chip, const uint8_t *data, size_t len)
{
    (void)chip;
    (void)data;
    (void)len;
}

size_t emu_chip_uart_recv(struct emu_chip *chip, uint8_t *out, size_t max)
{
    size_t n = chip->tx_len < max ? chip->tx_len : max;
    memcpy(out, chip->tx, n);
    memmove(chip->tx, chip->tx + n, chip->tx_len - n);
    chip->tx_len -= n;
    return n;
}

/* A few of the SVD's peripherals, enough for the messages the core's tests look at. */
const char *emu_svd_name(uint32_t addr, char *buf, size_t len)
{
    static const struct {
        const char *name;
        uint32_t base, size;
    } periphs[] = {
        {"TIM6", 0x40001000u, 0x400u},  {"USART3", 0x40004800u, 0x400u},
        {"GPIOA", 0x40020000u, 0x400u}, {"GPIOD", 0x40020C00u, 0x400u},
        {"RCC", 0x40023800u, 0x400u},   {"FLASH", 0x40023C00u, 0x400u},
        {"SCB", 0xE000ED00u, 0x90u},    {"NVIC", 0xE000E100u, 0x400u},
    };
    for (size_t i = 0; i < sizeof periphs / sizeof periphs[0]; i++) {
        if (addr >= periphs[i].base && addr - periphs[i].base < periphs[i].size) {
            snprintf(buf, len, "%s+0x%x", periphs[i].name, addr - periphs[i].base);
            return buf;
        }
    }
    return NULL;
}

bool emu_svd_reset_value(uint32_t addr, uint32_t *value)
{
    (void)addr;
    (void)value;
    return false;
}

/*
 * The emulator's peripheral models (tests-host/f407emu/), driven the way the
 * core drives them: through the blocks' read/write/advance/next_event with a
 * fake bus that keeps model time, the interrupt lines, a RAM for the DMA and
 * the run's failures. Register values and rates are RM0090's.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "f407emu/chip.h"
#include "f407emu/f407emu.h"
#include "f407emu/periph.h"

#define PS_PER_US 1000000ull
#define PS_PER_MS 1000000000ull
#define RAM_BASE  0x20000000u
#define RAM_SIZE  0x20000u

/* ---- the fake core ---- */

static struct {
    uint64_t now_ps;
    bool irq[96];
    unsigned irq_rises[96];
    unsigned resets;
    uint32_t reset_flag;
    unsigned fails;
    char fail_msg[256];
    bool halted;
    bool in_fault; /* the core runs a fault handler */
    uint8_t ram[RAM_SIZE];
} fk;

static void fake_irq_line(void *core, unsigned irq, bool level)
{
    (void)core;
    assert_true(irq < 96u);
    if (level && !fk.irq[irq]) {
        fk.irq_rises[irq]++;
    }
    fk.irq[irq] = level;
}

static void fake_request_reset(void *core, uint32_t csr_flag)
{
    (void)core;
    fk.resets++;
    fk.reset_flag = csr_flag;
}

static bool fake_dma_write(void *core, uint32_t addr, const void *data, size_t len)
{
    (void)core;
    if (addr < RAM_BASE || addr - RAM_BASE + len > RAM_SIZE) {
        return false;
    }
    memcpy(&fk.ram[addr - RAM_BASE], data, len);
    return true;
}

static bool fake_dma_read(void *core, uint32_t addr, void *out, size_t len)
{
    (void)core;
    if (addr < RAM_BASE || addr - RAM_BASE + len > RAM_SIZE) {
        return false;
    }
    memcpy(out, &fk.ram[addr - RAM_BASE], len);
    return true;
}

static uint64_t fake_now_ps(void *core)
{
    (void)core;
    return fk.now_ps;
}

static void fake_fail(void *core, const char *fmt, ...)
{
    (void)core;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(fk.fail_msg, sizeof(fk.fail_msg), fmt, ap);
    va_end(ap);
    fk.fails++;
}

static bool fake_debug_halted(void *core)
{
    (void)core;
    return fk.halted;
}

static bool fake_in_fault_handler(void *core)
{
    (void)core;
    return fk.in_fault;
}

static const struct emu_bus fake_bus = {
    NULL,        fake_irq_line, fake_request_reset, fake_dma_write,        fake_dma_read,
    fake_now_ps, fake_fail,     fake_debug_halted,  fake_in_fault_handler,
};

static struct emu_chip *new_chip(uint32_t hse_hz, uint32_t lsi_hz)
{
    memset(&fk, 0, sizeof(fk));
    const struct f407emu_options opt = {hse_hz, lsi_hz, false, F407EMU_ENABLE_HOLD_PS};
    struct emu_chip *chip = emu_chip_create(&fake_bus, &opt);
    assert_non_null(chip);
    return chip;
}

static struct emu_periph *blk(struct emu_chip *chip, const char *name)
{
    struct emu_periph *list;
    size_t n;
    emu_chip_blocks(chip, &list, &n);
    for (size_t i = 0; i < n; i++) {
        if (strcmp(list[i].name, name) == 0) {
            return &list[i];
        }
    }
    fail_msg("no block %s", name);
    return NULL;
}

/* As the core does: advance the block to now, then access it. */
static uint32_t rd(struct emu_chip *chip, const char *name, uint32_t offset)
{
    struct emu_periph *p = blk(chip, name);
    p->advance(p->state, fk.now_ps);
    uint32_t v = 0;
    assert_true(p->read(p->state, offset, 4, &v));
    return v;
}

static bool try_wr(struct emu_chip *chip, const char *name, uint32_t offset, uint32_t value)
{
    struct emu_periph *p = blk(chip, name);
    p->advance(p->state, fk.now_ps);
    return p->write(p->state, offset, 4, value);
}

static void wr(struct emu_chip *chip, const char *name, uint32_t offset, uint32_t value)
{
    assert_true(try_wr(chip, name, offset, value));
}

static void set_bits(struct emu_chip *chip, const char *name, uint32_t offset, uint32_t bits)
{
    wr(chip, name, offset, rd(chip, name, offset) | bits);
}

/* The core's loop: take every block's events in time order up to @p until_ps. */
static void run_to(struct emu_chip *chip, uint64_t until_ps,
                   void (*on_event)(struct emu_chip *chip))
{
    struct emu_periph *list;
    size_t n;
    emu_chip_blocks(chip, &list, &n);
    for (;;) {
        uint64_t next = UINT64_MAX;
        for (size_t i = 0; i < n; i++) {
            const uint64_t e = list[i].next_event(list[i].state);
            next = e < next ? e : next;
        }
        if (next > until_ps) {
            break;
        }
        fk.now_ps = next > fk.now_ps ? next : fk.now_ps;
        for (size_t i = 0; i < n; i++) {
            list[i].advance(list[i].state, fk.now_ps);
        }
        if (on_event != NULL) {
            on_event(chip);
        }
    }
    fk.now_ps = until_ps;
    for (size_t i = 0; i < n; i++) {
        list[i].advance(list[i].state, fk.now_ps);
    }
}

/*
 * A debugger halts or resumes the core. The core only sets its flag: the
 * blocks see the change at their next next_event() or advance(), which the
 * core calls before it lets time pass, so a freeze starts at the halt.
 */
static void halt(struct emu_chip *chip, bool halted)
{
    (void)chip;
    fk.halted = halted;
}

/* RCC register offsets and bits used below (RM0090 7.3). */
#define RCC_CR       0x00u
#define RCC_PLLCFGR  0x04u
#define RCC_CFGR     0x08u
#define RCC_AHB1ENR  0x30u
#define RCC_APB1ENR  0x40u
#define RCC_APB2ENR  0x44u
#define RCC_CSR      0x74u
#define CR_HSEON     (1u << 16)
#define CR_HSERDY    (1u << 17)
#define CR_PLLON     (1u << 24)
#define CR_PLLRDY    (1u << 25)
#define PLLSRC_HSE   (1u << 22)
#define PLL_168_HSE  (PLLSRC_HSE | (7u << 24) | (336u << 6) | 8u) /* M 8, N 336, P 2, Q 7 */
#define PLL_168_HSI  ((7u << 24) | (336u << 6) | 16u)             /* M 16, N 336, P 2, Q 7 */
#define CFGR_APB_168 ((4u << 13) | (5u << 10))                    /* PPRE2 /2, PPRE1 /4 */

/* The board's clock set-up (docs/board.md): HSE, PLL to 168 MHz, 5 wait states, APB /4 /2. */
static void clock_168(struct emu_chip *chip, uint32_t pllcfgr)
{
    if ((pllcfgr & PLLSRC_HSE) != 0u) {
        set_bits(chip, "RCC", RCC_CR, CR_HSEON);
        fk.now_ps += 3 * PS_PER_MS;
    }
    wr(chip, "RCC", RCC_PLLCFGR, pllcfgr);
    set_bits(chip, "RCC", RCC_CR, CR_PLLON);
    fk.now_ps += PS_PER_MS;
    assert_true((rd(chip, "RCC", RCC_CR) & CR_PLLRDY) != 0u);
    wr(chip, "FLASH", 0x00, 0x705u);
    wr(chip, "RCC", RCC_CFGR, CFGR_APB_168);
    wr(chip, "RCC", RCC_CFGR, CFGR_APB_168 | 2u);
    assert_int_equal(rd(chip, "RCC", RCC_CFGR) & 0xcu, 0x8u);
}

static void enable_clocks(struct emu_chip *chip)
{
    wr(chip, "RCC", RCC_AHB1ENR,
       rd(chip, "RCC", RCC_AHB1ENR) | 0x1fu | (1u << 21)); /* GPIO, DMA1 */
    wr(chip, "RCC", RCC_APB1ENR, 0x3fu | (1u << 6) | (1u << 18) | (1u << 28));
    wr(chip, "RCC", RCC_APB2ENR, 0x3u | (1u << 14) | (1u << 16));
}

/* @p pin of GPIO block @p port in alternate function @p af. */
static void pin_af(struct emu_chip *chip, const char *port, unsigned pin, unsigned af)
{
    const uint32_t moder = rd(chip, port, 0x00);
    wr(chip, port, 0x00, (moder & ~(3u << (2u * pin))) | (2u << (2u * pin)));
    const uint32_t afr_off = pin < 8u ? 0x20u : 0x24u;
    const unsigned shift = 4u * (pin % 8u);
    const uint32_t afr = rd(chip, port, afr_off);
    wr(chip, port, afr_off, (afr & ~(0xfu << shift)) | (af << shift));
}

static void pin_output(struct emu_chip *chip, const char *port, unsigned pin)
{
    const uint32_t moder = rd(chip, port, 0x00);
    wr(chip, port, 0x00, (moder & ~(3u << (2u * pin))) | (1u << (2u * pin)));
}

/* ---- clocks ---- */

static void clock_tree_is_168_mhz_from_the_8_mhz_crystal(void **state)
{
    (void)state;
    struct emu_chip *chip = new_chip(8000000u, 32000u);
    struct emu_clocks c;
    emu_chip_clocks(chip, &c);
    assert_int_equal(c.sysclk_hz, 16000000u); /* HSI after reset */
    set_bits(chip, "RCC", RCC_CR, CR_HSEON);
    fk.now_ps += 100 * PS_PER_US;
    assert_int_equal(rd(chip, "RCC", RCC_CR) & CR_HSERDY, 0u); /* still starting */
    fk.now_ps += 3 * PS_PER_MS;
    assert_true((rd(chip, "RCC", RCC_CR) & CR_HSERDY) != 0u);
    clock_168(chip, PLL_168_HSE);
    emu_chip_clocks(chip, &c);
    assert_int_equal(c.sysclk_hz, 168000000u);
    assert_int_equal(c.hclk_hz, 168000000u);
    assert_int_equal(c.pclk1_hz, 42000000u);
    assert_int_equal(c.pclk2_hz, 84000000u);
    assert_int_equal(c.tim_apb1_hz, 84000000u);
    assert_int_equal(c.tim_apb2_hz, 168000000u);
    assert_int_equal(fk.fails, 0);
    emu_chip_destroy(chip);
}

static void without_the_crystal_the_pll_runs_from_the_hsi(void **state)
{
    (void)state;
    struct emu_chip *chip = new_chip(0u, 32000u);
    set_bits(chip, "RCC", RCC_CR, CR_HSEON);
    fk.now_ps += 50 * PS_PER_MS;
    assert_int_equal(rd(chip, "RCC", RCC_CR) & CR_HSERDY, 0u);
    /* Switching to the HSE that never starts leaves SYSCLK on the HSI. */
    wr(chip, "RCC", RCC_CFGR, 1u);
    fk.now_ps += PS_PER_MS;
    assert_int_equal(rd(chip, "RCC", RCC_CFGR) & 0xcu, 0u);
    wr(chip, "RCC", RCC_CFGR, 0u);
    wr(chip, "RCC", RCC_CR, rd(chip, "RCC", RCC_CR) & ~CR_HSEON);
    /* A PLL on the missing HSE does not lock. */
    wr(chip, "RCC", RCC_PLLCFGR, PLL_168_HSE);
    set_bits(chip, "RCC", RCC_CR, CR_PLLON);
    fk.now_ps += 5 * PS_PER_MS;
    assert_int_equal(rd(chip, "RCC", RCC_CR) & CR_PLLRDY, 0u);
    wr(chip, "RCC", RCC_CR, rd(chip, "RCC", RCC_CR) & ~CR_PLLON);
    clock_168(chip, PLL_168_HSI);
    struct emu_clocks c;
    emu_chip_clocks(chip, &c);
    assert_int_equal(c.sysclk_hz, 168000000u);
    assert_int_equal(c.pclk1_hz, 42000000u);
    assert_int_equal(c.tim_apb2_hz, 168000000u);
    assert_int_equal(fk.fails, 0);
    emu_chip_destroy(chip);
}

static void too_few_flash_wait_states_for_hclk_fail_the_run(void **state)
{
    (void)state;
    struct emu_chip *chip = new_chip(8000000u, 32000u);
    wr(chip, "RCC", RCC_PLLCFGR, PLL_168_HSI);
    set_bits(chip, "RCC", RCC_CR, CR_PLLON);
    fk.now_ps += PS_PER_MS;
    wr(chip, "RCC", RCC_CFGR, CFGR_APB_168 | 2u);
    assert_int_equal(fk.fails, 1);
    assert_non_null(strstr(fk.fail_msg, "LATENCY"));
    emu_chip_destroy(chip);
}

static void reset_flags_follow_the_cause_and_rmvf_clears_them(void **state)
{
    (void)state;
    struct emu_chip *chip = new_chip(8000000u, 32000u);
    const uint32_t por = RCC_CSR_PORRSTF | RCC_CSR_PINRSTF | RCC_CSR_BORRSTF;
    assert_int_equal(rd(chip, "RCC", RCC_CSR) & 0xff000000u, por);
    wr(chip, "RCC", RCC_CSR, RCC_CSR_RMVF);
    assert_int_equal(rd(chip, "RCC", RCC_CSR) & 0xff000000u, 0u);
    emu_chip_reset(chip, false, RCC_CSR_IWDGRSTF);
    assert_int_equal(rd(chip, "RCC", RCC_CSR) & 0xff000000u, RCC_CSR_IWDGRSTF | RCC_CSR_PINRSTF);
    emu_chip_reset(chip, false, RCC_CSR_SFTRSTF);
    assert_int_equal(rd(chip, "RCC", RCC_CSR) & 0xff000000u,
                     RCC_CSR_IWDGRSTF | RCC_CSR_SFTRSTF | RCC_CSR_PINRSTF);
    /* LSI: LSIRDY a little after LSION. */
    wr(chip, "RCC", RCC_CSR, RCC_CSR_LSION);
    assert_int_equal(rd(chip, "RCC", RCC_CSR) & RCC_CSR_LSIRDY, 0u);
    fk.now_ps += 100 * PS_PER_US;
    assert_true((rd(chip, "RCC", RCC_CSR) & RCC_CSR_LSIRDY) != 0u);
    emu_chip_destroy(chip);
}

static void an_access_to_a_block_with_its_clock_off_fails(void **state)
{
    (void)state;
    struct emu_chip *chip = new_chip(8000000u, 32000u);
    (void)rd(chip, "GPIOD", 0x00);
    assert_int_equal(fk.fails, 1);
    assert_non_null(strstr(fk.fail_msg, "GPIOD.MODER"));
    assert_non_null(strstr(fk.fail_msg, "AHB1ENR"));
    wr(chip, "TIM7", 0x00, 1u);
    assert_int_equal(fk.fails, 2);
    enable_clocks(chip);
    (void)rd(chip, "GPIOD", 0x00);
    wr(chip, "TIM7", 0x28, 83u);
    assert_int_equal(fk.fails, 2);
    emu_chip_destroy(chip);
}

/* The fault path switches the motors off whenever the fault came, before the
 * timers' clocks are on too: there the write is ignored, as on silicon. */
static void a_fault_handler_write_to_an_unclocked_block_is_ignored(void **state)
{
    (void)state;
    struct emu_chip *chip = new_chip(8000000u, 32000u);
    fk.in_fault = true;
    wr(chip, "TIM9", 0x34, 0u); /* CCR1 */
    assert_int_equal(fk.fails, 0);
    assert_int_equal(rd(chip, "TIM9", 0x34), 0u);
    fk.in_fault = false;
    wr(chip, "TIM9", 0x34, 0u);
    assert_int_equal(fk.fails, 1);
    emu_chip_destroy(chip);
}

static void a_write_of_a_reserved_bit_is_refused(void **state)
{
    (void)state;
    struct emu_chip *chip = new_chip(8000000u, 32000u);
    enable_clocks(chip);
    assert_false(try_wr(chip, "TIM7", 0x00, 1u << 10));  /* TIM7_CR1 bit 10 */
    assert_false(try_wr(chip, "GPIOE", 0x04, 1u << 16)); /* OTYPER bit 16 */
    assert_false(try_wr(chip, "TIM7", 0x30, 0u));        /* TIM7 has no RCR */
    /* A reserved bit written back at its reset value is no error (PLLCFGR bit 29). */
    assert_true(try_wr(chip, "RCC", RCC_PLLCFGR, rd(chip, "RCC", RCC_PLLCFGR)));
    /* Byte and halfword accesses reach the same register. */
    struct emu_periph *d = blk(chip, "GPIOD");
    assert_true(d->write(d->state, 0x1a, 2, 0xffffu)); /* BSRR's reset half */
    assert_true(d->write(d->state, 0x18, 2, 1u << 12));
    assert_int_equal(rd(chip, "GPIOD", 0x14), 1u << 12);
    assert_int_equal(fk.fails, 0);
    emu_chip_destroy(chip);
}

static void svd_names_and_reset_values(void **state)
{
    (void)state;
    char buf[64];
    assert_string_equal(emu_svd_name(0x40000424u, buf, sizeof(buf)), "TIM3.CNT");
    assert_string_equal(emu_svd_name(0x40000418u, buf, sizeof(buf)), "TIM3.CCMR1");
    assert_string_equal(emu_svd_name(0x4000041au, buf, sizeof(buf)), "TIM3.CCMR1+2");
    assert_string_equal(emu_svd_name(0x40004808u, buf, sizeof(buf)), "USART3.BRR");
    assert_string_equal(emu_svd_name(0x40026034u, buf, sizeof(buf)), "DMA1.S1M0AR");
    assert_string_equal(emu_svd_name(0x400004fcu, buf, sizeof(buf)), "TIM3+0xfc");
    assert_null(emu_svd_name(0x30000000u, buf, sizeof(buf)));
    uint32_t v = 0;
    assert_true(emu_svd_reset_value(0x40020000u, &v));
    assert_int_equal(v, 0xa8000000u); /* GPIOA_MODER: the debug pins in AF */
    assert_true(emu_svd_reset_value(0x40023800u, &v));
    assert_int_equal(v, 0x83u);
    assert_false(emu_svd_reset_value(0x400004fcu, &v));
}

/* ---- timers ---- */

/* TIMx as the board's encoder: CH1/CH2 inputs, filter N=8, encoder mode 3, 16-bit wrap. */
static void encoder_setup(struct emu_chip *chip, const char *tim, uint32_t arr)
{
    wr(chip, tim, 0x18, 0x3131u); /* CC1S = CC2S = 01, IC1F = IC2F = 0011 */
    wr(chip, tim, 0x08, 3u);      /* SMS = 011 */
    wr(chip, tim, 0x2c, arr);
    wr(chip, tim, 0x00, 1u);
}

static void encoder_counts_both_ways_and_wraps_at_arr(void **state)
{
    (void)state;
    struct emu_chip *chip = new_chip(8000000u, 32000u);
    enable_clocks(chip);
    pin_af(chip, "GPIOB", 4, 2);
    pin_af(chip, "GPIOB", 5, 2);
    encoder_setup(chip, "TIM3", 0xffffu);
    emu_chip_encoder_move(chip, 3, 10, -1);
    assert_int_equal(rd(chip, "TIM3", 0x24), 10u);
    assert_int_equal(rd(chip, "TIM3", 0x00) & 0x10u, 0u); /* DIR up */
    emu_chip_encoder_move(chip, 3, -15, -1);
    assert_int_equal(rd(chip, "TIM3", 0x24), 0xfffbu);
    assert_int_equal(rd(chip, "TIM3", 0x00) & 0x10u, 0x10u);
    assert_true((rd(chip, "TIM3", 0x10) & 1u) != 0u); /* the underflow's UIF */
    emu_chip_encoder_move(chip, 3, 5, -1);
    assert_int_equal(rd(chip, "TIM3", 0x24), 0u);
    /* TIM2 is 32 bits wide but set to wrap at 0xFFFF like the others. */
    pin_af(chip, "GPIOA", 15, 1);
    pin_af(chip, "GPIOB", 3, 1);
    encoder_setup(chip, "TIM2", 0xffffu);
    emu_chip_encoder_move(chip, 2, -1, -1);
    assert_int_equal(rd(chip, "TIM2", 0x24), 0xffffu);
    emu_chip_encoder_move(chip, 2, 3, -1);
    assert_int_equal(rd(chip, "TIM2", 0x24), 2u);
    /* A small ARR wraps both ways at it. */
    pin_af(chip, "GPIOE", 9, 1);
    pin_af(chip, "GPIOE", 11, 1);
    encoder_setup(chip, "TIM1", 99u);
    emu_chip_encoder_move(chip, 1, 250, -1);
    assert_int_equal(rd(chip, "TIM1", 0x24), 50u);
    emu_chip_encoder_move(chip, 1, -51, -1);
    assert_int_equal(rd(chip, "TIM1", 0x24), 99u);
    assert_int_equal(fk.fails, 0);
    emu_chip_destroy(chip);
}

/* docs/board.md's encoder rows: the timer, its AF, and the ports and pins of CH1, CH2, CH3. */
static const struct {
    unsigned timer_no;
    const char *tim;
    unsigned af;
    const char *port[3];
    unsigned pin[3];
} board_encoders[6] = {
    {1, "TIM1", 1, {"GPIOE", "GPIOE", "GPIOE"}, {9, 11, 13}},
    {8, "TIM8", 3, {"GPIOC", "GPIOC", "GPIOC"}, {6, 7, 8}},
    {2, "TIM2", 1, {"GPIOA", "GPIOB", "GPIOB"}, {15, 3, 10}},
    {3, "TIM3", 2, {"GPIOB", "GPIOB", "GPIOB"}, {4, 5, 0}},
    {4, "TIM4", 2, {"GPIOB", "GPIOB", "GPIOB"}, {6, 7, 8}},
    {5, "TIM5", 2, {"GPIOA", "GPIOA", "GPIOA"}, {0, 1, 2}},
};

static void every_encoder_of_the_board_counts_and_captures_on_its_pins(void **state)
{
    (void)state;
    struct emu_chip *chip = new_chip(8000000u, 32000u);
    enable_clocks(chip);
    for (unsigned i = 0; i < 6; i++) {
        for (unsigned k = 0; k < 3; k++) {
            pin_af(chip, board_encoders[i].port[k], board_encoders[i].pin[k], board_encoders[i].af);
        }
        const char *tim = board_encoders[i].tim;
        wr(chip, tim, 0x1c, 0x31u);
        wr(chip, tim, 0x20, 1u << 8);
        encoder_setup(chip, tim, 0xffffu);
    }
    for (unsigned i = 0; i < 6; i++) {
        emu_chip_encoder_move(chip, board_encoders[i].timer_no, (int32_t)(100 + i), 50);
        emu_chip_encoder_move(chip, board_encoders[i].timer_no, -200, -1);
    }
    for (unsigned i = 0; i < 6; i++) {
        const char *tim = board_encoders[i].tim;
        assert_int_equal(rd(chip, tim, 0x24), (uint32_t)(0x10000 + 100 + (int)i - 200));
        assert_int_equal(rd(chip, tim, 0x3c), 50u);
    }
    assert_int_equal(fk.fails, 0);
    emu_chip_destroy(chip);
}

static void an_encoder_on_the_wrong_pins_or_af_does_not_count(void **state)
{
    (void)state;
    struct emu_chip *chip = new_chip(8000000u, 32000u);
    enable_clocks(chip);
    pin_af(chip, "GPIOB", 4, 1); /* TIM3 is AF2 here */
    pin_af(chip, "GPIOB", 5, 1);
    encoder_setup(chip, "TIM3", 0xffffu);
    emu_chip_encoder_move(chip, 3, 40, -1);
    assert_int_equal(rd(chip, "TIM3", 0x24), 0u);
    /* TIM4 with its pins left as inputs: nothing reaches it either. */
    encoder_setup(chip, "TIM4", 0xffffu);
    emu_chip_encoder_move(chip, 4, 40, -1);
    assert_int_equal(rd(chip, "TIM4", 0x24), 0u);
    /* Put right, it counts. */
    pin_af(chip, "GPIOB", 6, 2);
    pin_af(chip, "GPIOB", 7, 2);
    emu_chip_encoder_move(chip, 4, 40, -1);
    assert_int_equal(rd(chip, "TIM4", 0x24), 40u);
    emu_chip_destroy(chip);
}

static void the_index_is_captured_into_ccr3_and_reading_clears_the_flag(void **state)
{
    (void)state;
    struct emu_chip *chip = new_chip(8000000u, 32000u);
    enable_clocks(chip);
    pin_af(chip, "GPIOC", 6, 3);
    pin_af(chip, "GPIOC", 7, 3);
    pin_af(chip, "GPIOC", 8, 3);
    wr(chip, "TIM8", 0x1c, 0x31u);   /* CC3S = 01, IC3F = 0011 */
    wr(chip, "TIM8", 0x20, 1u << 8); /* CC3E, rising */
    encoder_setup(chip, "TIM8", 0xffffu);
    emu_chip_encoder_move(chip, 8, 7, 3);
    assert_int_equal(rd(chip, "TIM8", 0x24), 7u);
    assert_int_equal(rd(chip, "TIM8", 0x10) & 0x808u, 0x8u); /* CC3IF, no CC3OF */
    assert_int_equal(rd(chip, "TIM8", 0x3c), 3u);
    assert_int_equal(rd(chip, "TIM8", 0x10) & 0x8u, 0u); /* read-to-clear */
    /* Two index pulses without a read between: the second overcaptures. */
    emu_chip_encoder_move(chip, 8, -2, 0);
    emu_chip_encoder_move(chip, 8, -2, 1);
    assert_int_equal(rd(chip, "TIM8", 0x10) & 0x808u, 0x808u);
    assert_int_equal(rd(chip, "TIM8", 0x3c), 4u);
    assert_int_equal(fk.fails, 0);
    emu_chip_destroy(chip);
}

static void sr_flags_clear_on_0_and_stay_on_1(void **state)
{
    (void)state;
    struct emu_chip *chip = new_chip(8000000u, 32000u);
    enable_clocks(chip);
    wr(chip, "TIM3", 0x14, 0x3u); /* UG, CC1G: UIF, CC1IF */
    assert_int_equal(rd(chip, "TIM3", 0x10), 0x3u);
    wr(chip, "TIM3", 0x10, 0xffffu & 0x1e5fu); /* all 1: nothing cleared */
    assert_int_equal(rd(chip, "TIM3", 0x10), 0x3u);
    wr(chip, "TIM3", 0x10, ~1u & 0x1e5fu); /* UIF written 0 */
    assert_int_equal(rd(chip, "TIM3", 0x10), 0x2u);
    /* ST's idiom SR = ~FLAG: the 1s in reserved bits change nothing and are no error. */
    wr(chip, "TIM3", 0x14, 0x1u);
    wr(chip, "TIM3", 0x10, ~2u);
    assert_int_equal(rd(chip, "TIM3", 0x10), 0x1u);
    assert_int_equal(fk.fails, 0);
    emu_chip_destroy(chip);
}

/* TIM9 and TIM12 as the board's PWM: 20 kHz, PWM mode 1 with preload on CH1/CH2. */
static void pwm_setup(struct emu_chip *chip, const char *tim, uint32_t arr)
{
    wr(chip, tim, 0x2c, arr);
    wr(chip, tim, 0x18, 0x6868u); /* OC1M = OC2M = 110, OC1PE = OC2PE */
    wr(chip, tim, 0x20, 0x11u);   /* CC1E, CC2E */
    wr(chip, tim, 0x00, 0x81u);   /* ARPE, CEN */
    wr(chip, tim, 0x14, 1u);
}

static void pwm_duty_is_ccr_over_arr_plus_1_after_the_update(void **state)
{
    (void)state;
    struct emu_chip *chip = new_chip(8000000u, 32000u);
    clock_168(chip, PLL_168_HSE);
    enable_clocks(chip);
    pin_af(chip, "GPIOE", 5, 3);
    pin_af(chip, "GPIOE", 6, 3);
    pin_af(chip, "GPIOB", 14, 9);
    pin_af(chip, "GPIOB", 15, 9);
    pwm_setup(chip, "TIM9", 8399u);
    pwm_setup(chip, "TIM12", 4199u);
    wr(chip, "TIM9", 0x34, 4200u);
    wr(chip, "TIM9", 0x38, 9000u);
    wr(chip, "TIM12", 0x34, 1050u);
    struct f407emu_motors m;
    emu_chip_motors(chip, &m);
    assert_true(m.pwm_running);
    assert_true(m.duty[0] == 0.0f); /* preloaded: not before the update event */
    run_to(chip, fk.now_ps + 60 * PS_PER_US, NULL);
    emu_chip_motors(chip, &m);
    assert_float_equal(m.duty[0], 0.5f, 1e-6f);
    assert_float_equal(m.duty[1], 1.0f, 1e-6f); /* clamped */
    assert_float_equal(m.duty[2], 0.25f, 1e-6f);
    assert_float_equal(m.duty[3], 0.0f, 1e-6f);
    assert_false(m.enable);
    assert_true(m.compare_set);
    /* Direction pin high: negative duty. Enable: the driver board's
     * monostable, on for 1.5 ms from each rising edge of PD4 as an output. */
    pin_output(chip, "GPIOD", 0);
    pin_output(chip, "GPIOD", 4);
    wr(chip, "GPIOD", 0x18, (1u << 0) | (1u << 4));
    emu_chip_motors(chip, &m);
    assert_float_equal(m.duty[0], -0.5f, 1e-6f);
    assert_true(m.enable);
    assert_true(m.enable_pin);
    assert_int_equal(m.enable_edges, 1);
    assert_true(emu_chip_pin_get(chip, 'D', 4));
    wr(chip, "GPIOD", 0x18, 1u << 20); /* the pulse ends: the monostable holds */
    emu_chip_motors(chip, &m);
    assert_true(m.enable);
    assert_false(m.enable_pin);
    const uint64_t edge_ps = fk.now_ps;
    run_to(chip, edge_ps + 1400 * PS_PER_US, NULL);
    wr(chip, "GPIOD", 0x18, 1u << 4); /* retriggered 1.4 ms later */
    wr(chip, "GPIOD", 0x18, 1u << 20);
    run_to(chip, edge_ps + 2800 * PS_PER_US, NULL);
    emu_chip_motors(chip, &m);
    assert_true(m.enable);
    assert_int_equal(m.enable_edges, 2);
    run_to(chip, edge_ps + 2950 * PS_PER_US, NULL); /* 1.55 ms after the last edge */
    emu_chip_motors(chip, &m);
    assert_false(m.enable);
    /* A level held high is no edge: the drivers stay off. */
    wr(chip, "GPIOD", 0x18, 1u << 4);
    run_to(chip, fk.now_ps + 1600 * PS_PER_US, NULL);
    emu_chip_motors(chip, &m);
    assert_true(m.enable_pin);
    assert_false(m.enable);
    assert_int_equal(fk.fails, 0);
    emu_chip_destroy(chip);
}

static unsigned ticks;

/* The tick ISR: count and clear UIF. */
static void tim7_isr(struct emu_chip *chip)
{
    while (fk.irq[55]) {
        ticks++;
        wr(chip, "TIM7", 0x10, 0u);
    }
}

static void tim7_updates_at_the_rate_psc_and_arr_give(void **state)
{
    (void)state;
    struct emu_chip *chip = new_chip(8000000u, 32000u);
    clock_168(chip, PLL_168_HSE);
    enable_clocks(chip);
    wr(chip, "TIM7", 0x28, 83u);  /* 84 MHz / 84 = 1 MHz */
    wr(chip, "TIM7", 0x2c, 999u); /* 1 kHz */
    wr(chip, "TIM7", 0x14, 1u);
    wr(chip, "TIM7", 0x10, 0u);
    wr(chip, "TIM7", 0x0c, 1u);
    const uint64_t t0 = fk.now_ps;
    wr(chip, "TIM7", 0x00, 1u);
    struct emu_periph *t7 = blk(chip, "TIM7");
    assert_int_equal(t7->next_event(t7->state), t0 + PS_PER_MS);
    ticks = 0;
    run_to(chip, t0 + 10 * PS_PER_MS + PS_PER_MS / 2u, tim7_isr);
    assert_int_equal(ticks, 10);
    assert_int_equal(rd(chip, "TIM7", 0x24), 500u);
    /* Frozen while the debugger halts with DBG_TIM7_STOP; running on without it. */
    wr(chip, "DBG", 0x08, 1u << 5);
    halt(chip, true);
    run_to(chip, fk.now_ps + 5 * PS_PER_MS, tim7_isr);
    assert_int_equal(ticks, 10);
    assert_int_equal(rd(chip, "TIM7", 0x24), 500u);
    assert_int_equal(t7->next_event(t7->state), UINT64_MAX);
    wr(chip, "DBG", 0x08, 0u);
    run_to(chip, fk.now_ps + 5 * PS_PER_MS, tim7_isr);
    assert_int_equal(ticks, 15);
    assert_int_equal(fk.fails, 0);
    emu_chip_destroy(chip);
}

/* ---- USART3 and DMA ---- */

#define USART_SR   0x00u
#define USART_DR   0x04u
#define USART_BRR  0x08u
#define USART_CR1  0x0cu
#define USART_CR3  0x14u
#define BRR_460800 0x5bu /* 42 MHz / 460800 = 91.1 -> 91 */

static void usart_setup(struct emu_chip *chip, bool dma)
{
    clock_168(chip, PLL_168_HSE);
    enable_clocks(chip);
    pin_af(chip, "GPIOD", 8, 7);
    pin_af(chip, "GPIOD", 9, 7);
    wr(chip, "USART3", USART_BRR, BRR_460800);
    wr(chip, "USART3", USART_CR3, dma ? 1u << 6 : 0u);
    wr(chip, "USART3", USART_CR1, (1u << 13) | (1u << 3) | (1u << 2)); /* UE, TE, RE */
}

static void usart_baud_follows_brr_at_pclk1(void **state)
{
    (void)state;
    struct emu_chip *chip = new_chip(8000000u, 32000u);
    usart_setup(chip, false);
    uint32_t baud, ore, dropped;
    emu_chip_uart_stats(chip, &baud, &ore, &dropped);
    assert_int_equal(baud, 461538u); /* 42e6 / 91, +0.16 % (docs/board.md) */
    /* OVER8: USARTDIV = 42e6 / (8 x 460800) = 11.39: mantissa 11, fraction 3/8. */
    wr(chip, "USART3", USART_CR1, 0u);
    wr(chip, "USART3", USART_BRR, (11u << 4) | 3u);
    wr(chip, "USART3", USART_CR1, (1u << 15) | (1u << 13) | (1u << 2));
    emu_chip_uart_stats(chip, &baud, &ore, &dropped);
    assert_int_equal(baud, 461538u);
    emu_chip_destroy(chip);
}

static void dma_fills_the_ring_at_the_baud_and_wraps_in_circular_mode(void **state)
{
    (void)state;
    struct emu_chip *chip = new_chip(8000000u, 32000u);
    usart_setup(chip, true);
    const uint32_t s1 = 0x10u + 0x18u; /* stream 1's registers */
    wr(chip, "DMA1", s1 + 0x08, 0x40004804u);
    wr(chip, "DMA1", s1 + 0x0c, RAM_BASE + 0x100u);
    wr(chip, "DMA1", s1 + 0x04, 8u);
    wr(chip, "DMA1", s1, (4u << 25) | (1u << 10) | (1u << 8)); /* CHSEL 4, MINC, CIRC */
    set_bits(chip, "DMA1", s1, 1u);
    const uint8_t bytes[12] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12};
    const uint64_t t0 = fk.now_ps;
    emu_chip_uart_send(chip, bytes, sizeof(bytes));
    /* One 8N1 frame is 10 bits of 91 PCLK1 cycles: 21.667 us. */
    const uint64_t frame = (10u * 91u * 1000000000000ull + 41999999u) / 42000000u;
    run_to(chip, t0 + 5u * frame - 1u, NULL);
    assert_int_equal(rd(chip, "DMA1", s1 + 0x04), 4u); /* 4 bytes in */
    run_to(chip, t0 + 5u * frame, NULL);
    assert_int_equal(rd(chip, "DMA1", s1 + 0x04), 3u);
    assert_true((rd(chip, "DMA1", 0x00) & (1u << 10)) != 0u); /* HTIF1 */
    assert_int_equal(rd(chip, "DMA1", 0x00) & (1u << 11), 0u);
    run_to(chip, t0 + 12u * frame, NULL);
    assert_int_equal(rd(chip, "DMA1", s1 + 0x04), 4u);        /* 8 - 12 mod 8 */
    assert_true((rd(chip, "DMA1", 0x00) & (1u << 11)) != 0u); /* TCIF1 */
    const uint8_t ring[8] = {9, 10, 11, 12, 5, 6, 7, 8};
    assert_memory_equal(&fk.ram[0x100], ring, 8);
    wr(chip, "DMA1", 0x08, (1u << 11) | (1u << 10));
    assert_int_equal(rd(chip, "DMA1", 0x00), 0u);
    uint32_t baud, ore, dropped;
    emu_chip_uart_stats(chip, &baud, &ore, &dropped);
    assert_int_equal(ore, 0u);
    assert_int_equal(dropped, 0u);
    assert_int_equal(fk.fails, 0);
    emu_chip_destroy(chip);
}

static void bytes_without_dma_overrun_and_are_counted(void **state)
{
    (void)state;
    struct emu_chip *chip = new_chip(8000000u, 32000u);
    usart_setup(chip, false);
    const uint8_t bytes[3] = {0x41, 0x42, 0x43};
    emu_chip_uart_send(chip, bytes, 3);
    run_to(chip, fk.now_ps + PS_PER_MS, NULL);
    const uint32_t sr = rd(chip, "USART3", USART_SR);
    assert_int_equal(sr & 0x28u, 0x28u); /* RXNE, ORE */
    assert_int_equal(rd(chip, "USART3", USART_DR), 0x41u);
    assert_int_equal(rd(chip, "USART3", USART_SR) & 0x28u, 0u); /* SR then DR cleared ORE */
    uint32_t baud, ore, dropped;
    emu_chip_uart_stats(chip, &baud, &ore, &dropped);
    assert_int_equal(ore, 1u);
    assert_int_equal(dropped, 2u);
    emu_chip_destroy(chip);
}

static void transmitted_bytes_reach_the_plant_at_the_baud(void **state)
{
    (void)state;
    struct emu_chip *chip = new_chip(8000000u, 32000u);
    usart_setup(chip, false);
    wr(chip, "USART3", USART_DR, 'h');
    wr(chip, "USART3", USART_DR, 'i');
    assert_int_equal(rd(chip, "USART3", USART_SR) & 0xc0u, 0u); /* TXE, TC clear */
    set_bits(chip, "USART3", USART_CR1, 1u << 7);               /* TXEIE */
    assert_false(fk.irq[39]);
    uint8_t out[4];
    assert_int_equal(emu_chip_uart_recv(chip, out, sizeof(out)), 0u);
    run_to(chip, fk.now_ps + 22 * PS_PER_US, NULL);
    assert_true(fk.irq[39]); /* TXE: the second byte moved to the shift register */
    assert_int_equal(rd(chip, "USART3", USART_SR) & 0xc0u, 0x80u);
    run_to(chip, fk.now_ps + 22 * PS_PER_US, NULL);
    assert_int_equal(rd(chip, "USART3", USART_SR) & 0xc0u, 0xc0u);
    assert_int_equal(emu_chip_uart_recv(chip, out, sizeof(out)), 2u);
    assert_memory_equal(out, "hi", 2);
    emu_chip_destroy(chip);
}

static void enabling_a_dma_stream_the_model_lacks_fails(void **state)
{
    (void)state;
    struct emu_chip *chip = new_chip(8000000u, 32000u);
    enable_clocks(chip);
    assert_int_equal(rd(chip, "DMA1", 0x10 + 0x18 * 3 + 0x14), 0x21u); /* S3FCR reset */
    wr(chip, "DMA1", 0x10 + 0x04, 16u);
    wr(chip, "DMA1", 0x10, 1u); /* stream 0 */
    assert_int_equal(fk.fails, 1);
    assert_int_equal(rd(chip, "DMA1", 0x10) & 1u, 0u);
    emu_chip_destroy(chip);
}

/* ---- IWDG, EXTI, FLASH ---- */

static void iwdg_resets_after_its_timeout_at_the_chosen_lsi(void **state)
{
    (void)state;
    const uint32_t lsi[3] = {17000u, 32000u, 47000u};
    for (unsigned i = 0; i < 3; i++) {
        struct emu_chip *chip = new_chip(8000000u, lsi[i]);
        wr(chip, "IWDG", 0x00, 0xccccu);
        wr(chip, "IWDG", 0x00, 0x5555u);
        wr(chip, "IWDG", 0x04, 0u);                   /* /4 */
        wr(chip, "IWDG", 0x08, 94u);                  /* docs/board.md at 1 kHz */
        assert_int_equal(rd(chip, "IWDG", 0x0c), 3u); /* PVU, RVU: crossing to the LSI */
        fk.now_ps += (5u * 1000000000000ull + lsi[i] - 1u) / lsi[i];
        assert_int_equal(rd(chip, "IWDG", 0x0c), 0u);
        wr(chip, "IWDG", 0x00, 0xaaaau);
        struct emu_clocks c;
        emu_chip_clocks(chip, &c);
        assert_true(c.lsi_on); /* started, the IWDG turned the LSI on */
        const uint64_t t0 = fk.now_ps;
        /* (RLR + 1) x 4 LSI periods, less the part of an LSI period the reload fell in. */
        const uint64_t timeout = (95u * 4u * 1000000000000ull + lsi[i] - 1u) / lsi[i];
        const uint64_t lsi_period = 1000000000000ull / lsi[i] + 1u;
        struct emu_periph *w = blk(chip, "IWDG");
        const uint64_t due = w->next_event(w->state);
        assert_true(due <= t0 + timeout && due + lsi_period > t0 + timeout);
        run_to(chip, due - 1u, NULL);
        assert_int_equal(fk.resets, 0);
        run_to(chip, due, NULL);
        assert_int_equal(fk.resets, 1);
        assert_int_equal(fk.reset_flag, RCC_CSR_IWDGRSTF);
        assert_int_equal(fk.fails, 0);
        emu_chip_destroy(chip);
    }
}

static void iwdg_feeding_holds_it_off_and_the_debugger_freezes_it(void **state)
{
    (void)state;
    struct emu_chip *chip = new_chip(8000000u, 32000u);
    wr(chip, "IWDG", 0x00, 0x5555u);
    wr(chip, "IWDG", 0x08, 94u);
    wr(chip, "IWDG", 0x00, 0xccccu);
    wr(chip, "IWDG", 0x00, 0xaaaau);
    for (int i = 0; i < 10; i++) {
        run_to(chip, fk.now_ps + 10 * PS_PER_MS, NULL);
        wr(chip, "IWDG", 0x00, 0xaaaau);
    }
    assert_int_equal(fk.resets, 0);
    wr(chip, "DBG", 0x08, 1u << 12);
    halt(chip, true);
    run_to(chip, fk.now_ps + 100 * PS_PER_MS, NULL);
    assert_int_equal(fk.resets, 0);
    /* Writing PR without the key is a firmware bug (silicon ignores it). */
    wr(chip, "IWDG", 0x04, 3u);
    assert_int_equal(fk.fails, 1);
    halt(chip, false);
    wr(chip, "DBG", 0x08, 0u);
    run_to(chip, fk.now_ps + 12 * PS_PER_MS, NULL);
    assert_int_equal(fk.resets, 1);
    emu_chip_destroy(chip);
}

static unsigned estops;

/* The e-stop ISR: count and clear PR4. */
static void exti4_isr(struct emu_chip *chip)
{
    if (fk.irq[10]) {
        estops++;
        wr(chip, "EXTI", 0x14, 1u << 4);
    }
}

static void a_short_e_stop_pulse_gives_both_edges(void **state)
{
    (void)state;
    struct emu_chip *chip = new_chip(8000000u, 32000u);
    enable_clocks(chip);
    wr(chip, "GPIOE", 0x0c, 1u << 8);             /* PE4 pull-up */
    wr(chip, "SYSCFG", 0x0c, 4u);                 /* EXTICR2: EXTI4 from port E */
    wr(chip, "EXTI", 0x08, 1u << 4);              /* rising */
    wr(chip, "EXTI", 0x0c, 1u << 4);              /* falling */
    wr(chip, "EXTI", 0x00, 1u << 4);              /* unmasked */
    assert_false(emu_chip_pin_get(chip, 'E', 4)); /* the loop is closed */
    emu_chip_pin_set(chip, 'E', 4, true);
    assert_true(fk.irq[10]);
    assert_true((rd(chip, "GPIOE", 0x10) & (1u << 4)) != 0u);
    exti4_isr(chip);
    fk.now_ps += 300 * PS_PER_US;
    emu_chip_pin_set(chip, 'E', 4, false);
    exti4_isr(chip);
    assert_int_equal(estops, 2);
    assert_int_equal(fk.irq_rises[10], 2);
    /* Both edges before any handler runs: one pending bit, one interrupt. */
    emu_chip_pin_set(chip, 'E', 4, true);
    emu_chip_pin_set(chip, 'E', 4, false);
    assert_true(fk.irq[10]);
    exti4_isr(chip);
    assert_false(fk.irq[10]);
    assert_int_equal(estops, 3);
    emu_chip_destroy(chip);
}

static void flash_cr_unlocks_only_with_the_key_sequence(void **state)
{
    (void)state;
    struct emu_chip *chip = new_chip(8000000u, 32000u);
    assert_int_equal(rd(chip, "FLASH", 0x10), 0x80000000u);
    wr(chip, "FLASH", 0x10, 0x80000000u | (2u << 8)); /* locked: refused */
    assert_int_equal(fk.fails, 1);
    wr(chip, "FLASH", 0x04, 0x45670123u);
    wr(chip, "FLASH", 0x04, 0xcdef89abu);
    assert_int_equal(rd(chip, "FLASH", 0x10), 0u);
    wr(chip, "FLASH", 0x10, 2u << 8); /* PSIZE x32 */
    assert_int_equal(rd(chip, "FLASH", 0x10), 2u << 8);
    wr(chip, "FLASH", 0x10, 0x80000000u);
    wr(chip, "FLASH", 0x04, 0x12345678u); /* a wrong key */
    assert_int_equal(fk.fails, 2);
    assert_int_equal(rd(chip, "FLASH", 0x10), 0x80000000u);
    emu_chip_destroy(chip);
}

static void gpio_inputs_read_the_plant_else_their_pulls(void **state)
{
    (void)state;
    struct emu_chip *chip = new_chip(8000000u, 32000u);
    enable_clocks(chip);
    assert_int_equal(rd(chip, "GPIOC", 0x10) & (1u << 13), 0u); /* floating reads 0 here */
    wr(chip, "GPIOC", 0x0c, 1u << 26);                          /* PC13 pull-up */
    assert_true((rd(chip, "GPIOC", 0x10) & (1u << 13)) != 0u);
    emu_chip_pin_set(chip, 'C', 13, false); /* driven low by the plant */
    assert_int_equal(rd(chip, "GPIOC", 0x10) & (1u << 13), 0u);
    assert_false(emu_chip_pin_get(chip, 'C', 13));
    /* Open drain: ODR 1 lets the line go to what pulls it, ODR 0 drives it low. */
    pin_output(chip, "GPIOC", 12);
    wr(chip, "GPIOC", 0x04, 1u << 12);
    wr(chip, "GPIOC", 0x0c, rd(chip, "GPIOC", 0x0c) | 1u << 24);
    wr(chip, "GPIOC", 0x18, 1u << 12);
    assert_true(emu_chip_pin_get(chip, 'C', 12));
    wr(chip, "GPIOC", 0x18, 1u << 28);
    assert_false(emu_chip_pin_get(chip, 'C', 12));
    /* The driver board pulls PD4 low while the chip does not drive it. */
    assert_false(emu_chip_pin_get(chip, 'D', 4));
    /* IDR is read-only. */
    assert_false(try_wr(chip, "GPIOC", 0x10, 0u));
    emu_chip_destroy(chip);
}

static void a_locked_pin_keeps_its_configuration_until_reset(void **state)
{
    (void)state;
    struct emu_chip *chip = new_chip(8000000u, 32000u);
    enable_clocks(chip);
    pin_output(chip, "GPIOD", 4);
    const uint32_t key = (1u << 16) | (1u << 4);
    wr(chip, "GPIOD", 0x1c, key);
    wr(chip, "GPIOD", 0x1c, 1u << 4);
    wr(chip, "GPIOD", 0x1c, key);
    (void)rd(chip, "GPIOD", 0x1c);
    assert_true((rd(chip, "GPIOD", 0x1c) & (1u << 16)) != 0u); /* LCKK: locked */
    wr(chip, "GPIOD", 0x00, 0u);                               /* all pins to input */
    assert_int_equal(rd(chip, "GPIOD", 0x00), 1u << 8);        /* PD4 stays an output */
    emu_chip_reset(chip, false, 0);
    enable_clocks(chip);
    wr(chip, "GPIOD", 0x00, 0u);
    assert_int_equal(rd(chip, "GPIOD", 0x00), 0u);
    emu_chip_destroy(chip);
}

static void a_block_held_in_reset_by_rcc_returns_to_its_reset_values(void **state)
{
    (void)state;
    struct emu_chip *chip = new_chip(8000000u, 32000u);
    enable_clocks(chip);
    wr(chip, "TIM7", 0x2c, 999u);
    wr(chip, "RCC", 0x20, 1u << 5); /* APB1RSTR.TIM7RST */
    wr(chip, "RCC", 0x20, 0u);
    assert_int_equal(rd(chip, "TIM7", 0x2c), 0u);
    emu_chip_destroy(chip);
}

static void the_link_needs_its_pins_in_af7(void **state)
{
    (void)state;
    struct emu_chip *chip = new_chip(8000000u, 32000u);
    clock_168(chip, PLL_168_HSE);
    enable_clocks(chip);
    pin_af(chip, "GPIOD", 8, 8); /* AF8 is not USART3 */
    pin_af(chip, "GPIOD", 9, 8);
    wr(chip, "USART3", USART_BRR, BRR_460800);
    wr(chip, "USART3", USART_CR1, (1u << 13) | (1u << 3) | (1u << 2));
    const uint8_t b = 0x55;
    emu_chip_uart_send(chip, &b, 1);
    wr(chip, "USART3", USART_DR, 0x42u);
    run_to(chip, fk.now_ps + PS_PER_MS, NULL);
    assert_int_equal(rd(chip, "USART3", USART_SR) & 0x20u, 0u); /* nothing received */
    uint8_t out[2];
    assert_int_equal(emu_chip_uart_recv(chip, out, 2), 0u); /* nothing reached the plant */
    uint32_t baud, ore, dropped;
    emu_chip_uart_stats(chip, &baud, &ore, &dropped);
    assert_int_equal(dropped, 1u);
    emu_chip_destroy(chip);
}

static void a_dma_write_off_the_ram_is_a_transfer_error(void **state)
{
    (void)state;
    struct emu_chip *chip = new_chip(8000000u, 32000u);
    usart_setup(chip, true);
    const uint32_t s1 = 0x10u + 0x18u;
    wr(chip, "DMA1", s1 + 0x08, 0x40004804u);
    wr(chip, "DMA1", s1 + 0x0c, 0x60000000u);
    wr(chip, "DMA1", s1 + 0x04, 8u);
    wr(chip, "DMA1", s1, (4u << 25) | (1u << 10) | (1u << 8) | 1u);
    const uint8_t b = 7;
    emu_chip_uart_send(chip, &b, 1);
    run_to(chip, fk.now_ps + PS_PER_MS, NULL);
    assert_true((rd(chip, "DMA1", 0x00) & (1u << 9)) != 0u); /* TEIF1 */
    assert_int_equal(rd(chip, "DMA1", s1) & 1u, 0u);         /* the stream stopped */
    /* Re-enabling with the flag still set fails: RM0090 says clear it first. */
    set_bits(chip, "DMA1", s1, 1u);
    assert_int_equal(fk.fails, 1);
    emu_chip_destroy(chip);
}

static void a_timer_counts_its_clock_through_psc_and_loads_arr_at_the_update(void **state)
{
    (void)state;
    struct emu_chip *chip = new_chip(8000000u, 32000u);
    clock_168(chip, PLL_168_HSE);
    enable_clocks(chip);
    wr(chip, "TIM3", 0x28, 9u);  /* 84 MHz / 10 */
    wr(chip, "TIM3", 0x2c, 99u); /* 84 kHz updates */
    wr(chip, "TIM3", 0x14, 1u);
    wr(chip, "TIM3", 0x10, 0u);
    wr(chip, "TIM3", 0x00, 0x81u); /* ARPE, CEN */
    fk.now_ps += 10 * PS_PER_US;   /* 840 clocks: 84 counts */
    assert_int_equal(rd(chip, "TIM3", 0x24), 84u);
    wr(chip, "TIM3", 0x2c, 49u); /* preloaded: the running period ends at 99 first */
    fk.now_ps += 2 * PS_PER_US;  /* 168 clocks: 16 more, past 99 to 0 */
    assert_int_equal(rd(chip, "TIM3", 0x24), 0u);
    assert_true((rd(chip, "TIM3", 0x10) & 1u) != 0u);
    fk.now_ps += 10 * PS_PER_US; /* 84 counts in periods of 50 */
    assert_int_equal(rd(chip, "TIM3", 0x24), 34u);
    assert_int_equal(fk.fails, 0);
    emu_chip_destroy(chip);
}

static void a_pll_outside_its_ranges_fails_the_run(void **state)
{
    (void)state;
    struct emu_chip *chip = new_chip(8000000u, 32000u);
    wr(chip, "RCC", RCC_PLLCFGR, (7u << 24) | (336u << 6) | 4u); /* 16 MHz / 4: VCO input 4 MHz */
    set_bits(chip, "RCC", RCC_CR, CR_PLLON);
    assert_int_equal(fk.fails, 1);
    assert_non_null(strstr(fk.fail_msg, "VCO"));
    emu_chip_destroy(chip);
}

static void exti_swier_raises_the_line_and_pr_clears_it(void **state)
{
    (void)state;
    struct emu_chip *chip = new_chip(8000000u, 32000u);
    wr(chip, "EXTI", 0x00, 1u << 12);
    wr(chip, "EXTI", 0x10, 1u << 12);
    assert_true(fk.irq[40]); /* EXTI15_10 */
    assert_int_equal(rd(chip, "EXTI", 0x14), 1u << 12);
    wr(chip, "EXTI", 0x14, 1u << 12);
    assert_false(fk.irq[40]);
    assert_int_equal(rd(chip, "EXTI", 0x10), 0u);
    emu_chip_destroy(chip);
}

/* ---- The board's wiring against docs/board.md's pin table ---------------- */

/* "PE9" -> port 'E', pin 9; @return the text after it, or NULL. */
static const char *parse_pin(const char *t, char *port, unsigned *pin)
{
    while (*t == ' ' || *t == ',' || *t == '/') {
        t++;
    }
    if (t[0] != 'P' || t[1] < 'A' || t[1] > 'E') {
        return NULL;
    }
    char *end = NULL;
    const unsigned long n = strtoul(t + 2, &end, 10);
    if (end == t + 2 || n > 15u) {
        return NULL;
    }
    *port = t[1];
    *pin = (unsigned)n;
    return end;
}

/* The third column of the table row whose first column starts with @p what. */
static bool board_row(const char *what, char *out, size_t len)
{
    FILE *f = fopen("docs/board.md", "r");
    if (f == NULL) {
        return false;
    }
    char line[400];
    bool found = false;
    while (!found && fgets(line, sizeof(line), f) != NULL) {
        const size_t n = strlen(what);
        if (strncmp(line, "| ", 2) != 0 || strncmp(line + 2, what, n) != 0) {
            continue;
        }
        const char *c = strchr(line + 1, '|');
        c = c != NULL ? strchr(c + 1, '|') : NULL;
        if (c != NULL) {
            snprintf(out, len, "%s", c + 1);
            found = true;
        }
    }
    fclose(f);
    return found;
}

/* The emulator's wiring is docs/board.md's: a table that drifts from the
 * model (or the model from it) fails here, not on the robot. */
static void the_wiring_is_the_pin_table_of_board_md(void **state)
{
    (void)state;
    struct emu_chip *chip = new_chip(8000000u, 32000u);
    static const char *const enc_rows[CHIP_NENC] = {
        "encoder drive 1", "encoder steer 1", "encoder drive 2",
        "encoder steer 2", "encoder drive 3", "encoder steer 3",
    };
    char row[400] = {0};
    for (unsigned k = 0; k < CHIP_NENC; k++) {
        assert_true(board_row(enc_rows[k], row, sizeof(row)));
        const struct chip_encoder *e = &chip->enc[k];
        char pa = 0, pb = 0, pi = 0;
        unsigned a = 0, b = 0, i = 0;
        const char *t = parse_pin(row, &pa, &a);
        t = t != NULL ? parse_pin(t, &pb, &b) : NULL;
        t = t != NULL ? parse_pin(t, &pi, &i) : NULL;
        assert_non_null(t);
        assert_true(pa == e->port_a && a == e->pin_a);
        assert_true(pb == e->port_b && b == e->pin_b);
        assert_true(pi == e->port_i && i == e->pin_i);
    }
    const struct chip_motor *m = chip_board_motors();
    static const char *const pwm_rows[2] = {"PWM drive 1, steer 1", "PWM drive 2, steer 2"};
    for (unsigned r = 0; r < 2u; r++) {
        assert_true(board_row(pwm_rows[r], row, sizeof(row)));
        char p0 = 0, p1 = 0;
        unsigned n0 = 0, n1 = 0;
        const char *t = parse_pin(row, &p0, &n0);
        t = t != NULL ? parse_pin(t, &p1, &n1) : NULL;
        assert_non_null(t);
        assert_true(p0 == m[2u * r].port && n0 == m[2u * r].pin);
        assert_true(p1 == m[2u * r + 1u].port && n1 == m[2u * r + 1u].pin);
    }
    assert_true(board_row("direction, motors 1-4", row, sizeof(row)));
    const char *t = row;
    for (unsigned k = 0; k < 4u; k++) {
        char p = 0;
        unsigned n = 0;
        t = parse_pin(t, &p, &n);
        assert_non_null(t);
        assert_true(p == 'D' && n == m[k].dir_pin);
    }
    char p = 0;
    unsigned n = 0;
    assert_true(board_row("motor driver enable", row, sizeof(row)));
    assert_non_null(parse_pin(row, &p, &n));
    assert_true(p == 'D' && n == 4u); /* chip.c's BOARD_ENABLE_PIN, PD4 */
    assert_true(board_row("e-stop input", row, sizeof(row)));
    assert_non_null(parse_pin(row, &p, &n));
    assert_true(p == 'E' && n == 4u); /* BOARD_ESTOP_PIN, PE4 */
    emu_chip_destroy(chip);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(clock_tree_is_168_mhz_from_the_8_mhz_crystal),
        cmocka_unit_test(without_the_crystal_the_pll_runs_from_the_hsi),
        cmocka_unit_test(too_few_flash_wait_states_for_hclk_fail_the_run),
        cmocka_unit_test(reset_flags_follow_the_cause_and_rmvf_clears_them),
        cmocka_unit_test(an_access_to_a_block_with_its_clock_off_fails),
        cmocka_unit_test(a_fault_handler_write_to_an_unclocked_block_is_ignored),
        cmocka_unit_test(the_wiring_is_the_pin_table_of_board_md),
        cmocka_unit_test(a_write_of_a_reserved_bit_is_refused),
        cmocka_unit_test(svd_names_and_reset_values),
        cmocka_unit_test(encoder_counts_both_ways_and_wraps_at_arr),
        cmocka_unit_test(every_encoder_of_the_board_counts_and_captures_on_its_pins),
        cmocka_unit_test(an_encoder_on_the_wrong_pins_or_af_does_not_count),
        cmocka_unit_test(the_index_is_captured_into_ccr3_and_reading_clears_the_flag),
        cmocka_unit_test(sr_flags_clear_on_0_and_stay_on_1),
        cmocka_unit_test(pwm_duty_is_ccr_over_arr_plus_1_after_the_update),
        cmocka_unit_test(tim7_updates_at_the_rate_psc_and_arr_give),
        cmocka_unit_test(usart_baud_follows_brr_at_pclk1),
        cmocka_unit_test(dma_fills_the_ring_at_the_baud_and_wraps_in_circular_mode),
        cmocka_unit_test(bytes_without_dma_overrun_and_are_counted),
        cmocka_unit_test(transmitted_bytes_reach_the_plant_at_the_baud),
        cmocka_unit_test(enabling_a_dma_stream_the_model_lacks_fails),
        cmocka_unit_test(iwdg_resets_after_its_timeout_at_the_chosen_lsi),
        cmocka_unit_test(iwdg_feeding_holds_it_off_and_the_debugger_freezes_it),
        cmocka_unit_test(a_short_e_stop_pulse_gives_both_edges),
        cmocka_unit_test(flash_cr_unlocks_only_with_the_key_sequence),
        cmocka_unit_test(gpio_inputs_read_the_plant_else_their_pulls),
        cmocka_unit_test(a_locked_pin_keeps_its_configuration_until_reset),
        cmocka_unit_test(a_block_held_in_reset_by_rcc_returns_to_its_reset_values),
        cmocka_unit_test(the_link_needs_its_pins_in_af7),
        cmocka_unit_test(a_dma_write_off_the_ram_is_a_transfer_error),
        cmocka_unit_test(a_timer_counts_its_clock_through_psc_and_loads_arr_at_the_update),
        cmocka_unit_test(a_pll_outside_its_ranges_fails_the_run),
        cmocka_unit_test(exti_swier_raises_the_line_and_pr_clears_it),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

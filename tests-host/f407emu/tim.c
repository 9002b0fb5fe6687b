/*
 * The timers (RM0090 sections 17-20): TIM1/8 advanced, TIM2/5 32-bit,
 * TIM3/4, TIM9/12 two-channel, TIM7 basic. The counter runs from the timer
 * clock in model time (internal clock) or from the quadrature edges at CH1/CH2
 * (encoder modes 1-3); input capture takes CNT on the selected edge, PWM mode
 * 1 gives the power stage its duty. Shadow registers (PSC always, ARR with
 * ARPE, CCRx with OCxPE) load at the update event as on silicon. Modes the
 * firmware has no use for (centre-aligned, one-pulse, other slave modes,
 * timer DMA) fail the run when selected instead of running as something else.
 */
#include "chip.h"

#define PS_PER_S 1000000000000ull

#define TIM_CR1   0x00u
#define TIM_CR2   0x04u
#define TIM_SMCR  0x08u
#define TIM_DIER  0x0cu
#define TIM_SR    0x10u
#define TIM_EGR   0x14u
#define TIM_CCMR1 0x18u
#define TIM_CCMR2 0x1cu
#define TIM_CCER  0x20u
#define TIM_CNT   0x24u
#define TIM_PSC   0x28u
#define TIM_ARR   0x2cu
#define TIM_RCR   0x30u
#define TIM_CCR1  0x34u
#define TIM_CCR4  0x40u
#define TIM_BDTR  0x44u
#define TIM_DCR   0x48u
#define TIM_DMAR  0x4cu
#define TIM_OR    0x50u

#define TIM_CR1_CEN  (1u << 0)
#define TIM_CR1_UDIS (1u << 1)
#define TIM_CR1_URS  (1u << 2)
#define TIM_CR1_OPM  (1u << 3)
#define TIM_CR1_DIR  (1u << 4)
#define TIM_CR1_CMS  (3u << 5)
#define TIM_CR1_ARPE (1u << 7)
#define TIM_SR_UIF   (1u << 0)
#define TIM_BDTR_MOE (1u << 15)
#define TIM_SMCR_ECE (1u << 14)

static unsigned sms(const struct tim *t)
{
    return t->smcr & 0x7u;
}

static bool encoder_mode(const struct tim *t)
{
    return sms(t) >= 1u && sms(t) <= 3u;
}

/* The 8-bit field of channel @p ch in CCMR1/CCMR2. */
static uint32_t ccmr_field(const struct tim *t, unsigned ch)
{
    return (t->ccmr[ch / 2u] >> (8u * (ch % 2u))) & 0xffu;
}

static uint32_t ccxs(const struct tim *t, unsigned ch)
{
    return ccmr_field(t, ch) & 0x3u;
}

static bool ccxe(const struct tim *t, unsigned ch)
{
    return (t->ccer & (1u << (4u * ch))) != 0u;
}

static bool ccxp(const struct tim *t, unsigned ch)
{
    return (t->ccer & (2u << (4u * ch))) != 0u;
}

static bool ccxnp(const struct tim *t, unsigned ch)
{
    return (t->ccer & (8u << (4u * ch))) != 0u;
}

static bool ocxpe(const struct tim *t, unsigned ch)
{
    return (ccmr_field(t, ch) & 0x8u) != 0u;
}

static uint32_t tim_clock_hz(const struct tim *t)
{
    struct emu_clocks c;
    emu_chip_clocks(t->b.chip, &c);
    return t->apb2 ? c.tim_apb2_hz : c.tim_apb1_hz;
}

static void tim_irqs(const struct tim *t)
{
    const uint32_t active = t->sr & t->dier & 0xffu;
    if (t->irq_up == t->irq_cc) {
        chip_irq(t->b.chip, t->irq_up, active != 0u);
    } else {
        chip_irq(t->b.chip, t->irq_up, (active & TIM_SR_UIF) != 0u);
        chip_irq(t->b.chip, t->irq_cc, (active & 0x1eu) != 0u);
    }
}

/* The update event: shadows take their preloads; UIF unless only UG with URS asked for it. */
static void update_event(struct tim *t, bool set_uif)
{
    if ((t->cr1 & TIM_CR1_UDIS) != 0u) {
        return;
    }
    t->psc_active = t->psc;
    t->arr_active = t->arr;
    for (unsigned ch = 0; ch < 4u; ch++) {
        t->ccr_active[ch] = t->ccr[ch];
    }
    if (set_uif) {
        t->sr |= TIM_SR_UIF;
    }
}

/* Counter steps from the present count to the next update event (0: the counter is blocked). */
static uint64_t steps_to_update(const struct tim *t, bool up)
{
    if (t->arr_active == 0u) {
        return 0; /* RM0090: the counter is blocked while ARR is 0 */
    }
    if (!up) {
        return (uint64_t)t->cnt + 1u;
    }
    if (t->cnt <= t->arr_active) {
        return (uint64_t)t->arr_active - t->cnt + 1u;
    }
    /* Above ARR (ARR lowered without preload): on to the counter's end, then from 0 to ARR. */
    return (uint64_t)t->cnt_max - t->cnt + 1u + t->arr_active + 1u;
}

/* @p n counter steps, fewer than steps_to_update(). */
static void count_steps(struct tim *t, uint64_t n, bool up)
{
    if (up) {
        t->cnt = (uint32_t)(((uint64_t)t->cnt + n) & t->cnt_max);
    } else {
        t->cnt = (uint32_t)((uint64_t)t->cnt - n);
    }
}

/* The step that reaches the update event: overflow to 0, or underflow to ARR. */
static void count_update(struct tim *t, bool up)
{
    update_event(t, true);
    t->cnt = up ? 0u : t->arr_active;
}

/* @p cycles of the counter clock CK_PSC from the internal clock. */
static void clock_cycles(struct tim *t, uint64_t cycles)
{
    const bool up = (t->cr1 & TIM_CR1_DIR) == 0u;
    bool settled = false; /* after one update with the shadows loaded, periods repeat */
    while (cycles > 0u) {
        const uint64_t div = (uint64_t)t->psc_active + 1u;
        const uint64_t steps = steps_to_update(t, up);
        if (steps == 0u) {
            t->psc_cnt = (uint32_t)((t->psc_cnt + cycles) % div);
            return;
        }
        const uint64_t to_update = (steps - 1u) * div + (div - t->psc_cnt);
        if (cycles < to_update) {
            const uint64_t total = t->psc_cnt + cycles;
            count_steps(t, total / div, up);
            t->psc_cnt = (uint32_t)(total % div);
            return;
        }
        cycles -= to_update;
        t->psc_cnt = 0;
        count_update(t, up);
        if (settled) {
            /* Whole periods: nothing changes but UIF, which is set already. */
            const uint64_t period = ((uint64_t)t->arr_active + 1u) * div;
            cycles %= period;
        }
        settled = true;
    }
}

static bool frozen(const struct tim *t)
{
    return chip_frozen(t->b.chip, t->apb2, t->fz_bit);
}

/* Whether the counter runs from the internal clock @p hz now. */
static bool runs_on_clock(const struct tim *t, uint32_t hz)
{
    return (t->cr1 & TIM_CR1_CEN) != 0u && sms(t) == 0u && hz != 0u && !frozen(t);
}

/* Count the internal clock up to @p now_ps, then restart the count if its clock changed. */
static void tim_sync(struct tim *t, uint64_t now_ps)
{
    if (t->running && now_ps > t->t0_ps) {
        const uint64_t cyc =
            (uint64_t)((unsigned __int128)(now_ps - t->t0_ps) * t->clk_hz / PS_PER_S);
        const uint64_t delta = cyc - t->cyc_done;
        t->cyc_done = cyc;
        clock_cycles(t, delta);
    }
    const uint32_t hz = tim_clock_hz(t);
    const bool run = runs_on_clock(t, hz);
    if (run != t->running || hz != t->clk_hz) {
        t->running = run;
        t->clk_hz = hz;
        t->t0_ps = now_ps;
        t->cyc_done = 0;
    }
    tim_irqs(t);
}

static void tim_advance(struct chip_block *b, uint64_t now_ps)
{
    tim_sync((struct tim *)b, now_ps);
}

static bool preload_pending(const struct tim *t)
{
    if (t->psc != t->psc_active || t->arr != t->arr_active) {
        return true;
    }
    for (unsigned ch = 0; ch < t->channels; ch++) {
        if (t->ccr[ch] != t->ccr_active[ch]) {
            return true;
        }
    }
    return false;
}

static uint64_t tim_next_event(struct chip_block *b)
{
    struct tim *t = (struct tim *)b;
    /* A debugger halt (or resume) since the last access: the freeze starts now. */
    const uint32_t hz = tim_clock_hz(t);
    if (runs_on_clock(t, hz) != t->running || (t->running && hz != t->clk_hz)) {
        tim_sync(t, chip_now(b->chip));
    }
    /* An event is wanted for an interrupt, or for preloads to reach the outputs in time. */
    if (!t->running || ((t->dier & 1u) == 0u && !preload_pending(t))) {
        return UINT64_MAX;
    }
    const bool up = (t->cr1 & TIM_CR1_DIR) == 0u;
    const uint64_t steps = steps_to_update(t, up);
    if (steps == 0u) {
        return UINT64_MAX;
    }
    const uint64_t div = (uint64_t)t->psc_active + 1u;
    const uint64_t target = t->cyc_done + (steps - 1u) * div + (div - t->psc_cnt);
    /* The first picosecond at which the cycle count reaches the target. */
    const unsigned __int128 ps =
        ((unsigned __int128)target * PS_PER_S + t->clk_hz - 1u) / t->clk_hz;
    return t->t0_ps + (uint64_t)ps;
}

/* Input capture of channel @p ch: CCR = CNT, CCxIF, and CCxOF when CCxIF was still set. */
static void capture(struct tim *t, unsigned ch)
{
    const uint32_t flag = 2u << ch;
    if ((t->sr & flag) != 0u) {
        t->sr |= 1u << (9u + ch);
    }
    t->ccr[ch] = t->cnt;
    t->ccr_active[ch] = t->cnt;
    t->sr |= flag;
}

/* One encoder count (CK_PSC from the quadrature decoder), up or down. */
static void encoder_clock(struct tim *t, bool up)
{
    t->cr1 = up ? t->cr1 & ~TIM_CR1_DIR : t->cr1 | TIM_CR1_DIR;
    if (++t->psc_cnt <= t->psc_active) {
        return;
    }
    t->psc_cnt = 0;
    if (steps_to_update(t, up) == 1u) {
        count_update(t, up);
    } else if (t->arr_active != 0u) {
        count_steps(t, 1, up);
    }
}

void tim_input(struct tim *t, unsigned ch, bool level)
{
    if (t == NULL || ch >= t->channels || t->ti[ch] == level) {
        return;
    }
    struct emu_chip *chip = t->b.chip;
    tim_sync(t, chip_now(chip));
    t->ti[ch] = level;
    const bool enabled = (t->cr1 & TIM_CR1_CEN) != 0u;
    /* Encoder (RM0090 table 95): TI1FP1 and TI2FP2 are the inputs after polarity. */
    if (ch < 2u && enabled && encoder_mode(t)) {
        const bool fp1 = t->ti[0] != ccxp(t, 0);
        const bool fp2 = t->ti[1] != ccxp(t, 1);
        if (ch == 0u && (sms(t) & 2u) != 0u) {
            encoder_clock(t, fp1 != fp2); /* TI1 edge: up when rising with TI2 low */
        } else if (ch == 1u && (sms(t) & 1u) != 0u) {
            encoder_clock(t, fp2 == fp1); /* TI2 edge: up when rising with TI1 high */
        }
    }
    /* Input capture on the channels that take this TI: CCxS 01 (own) or 10 (its pair's). */
    for (unsigned c = 0; c < t->channels; c++) {
        const uint32_t s = ccxs(t, c);
        const bool from_this = (s == 1u && c == ch) || (s == 2u && (c ^ 1u) == ch);
        if (!from_this || !ccxe(t, c)) {
            continue;
        }
        if ((ccmr_field(t, c) & 0xcu) != 0u) {
            chip_fail(chip, "TIM%u_CCMR: IC%uPSC (capture prescaler) is not modelled", t->no,
                      c + 1u);
            return;
        }
        const bool p = ccxp(t, c), np = ccxnp(t, c);
        const bool edge = (p && np) || (level != p);
        if (edge) {
            capture(t, c);
        }
    }
    tim_irqs(t);
}

float tim_pwm_duty(const struct tim *t, unsigned ch)
{
    if (t == NULL || ch >= t->channels || (t->cr1 & TIM_CR1_CEN) == 0u || ccxs(t, ch) != 0u ||
        !ccxe(t, ch) || ((ccmr_field(t, ch) >> 4) & 0x7u) != 6u) {
        return 0.0f;
    }
    if (t->kind == TIM_ADVANCED && (t->bdtr & TIM_BDTR_MOE) == 0u) {
        return 0.0f;
    }
    const double period = (double)t->arr_active + 1.0;
    double duty = (double)t->ccr_active[ch] / period;
    duty = duty > 1.0 ? 1.0 : duty;
    /* CCxP: active low, so the high time is the rest of the period. */
    return (float)(ccxp(t, ch) ? 1.0 - duty : duty);
}

bool tim_compare_set(const struct tim *t, unsigned ch)
{
    return t != NULL && ch < t->channels && (t->ccr[ch] != 0u || t->ccr_active[ch] != 0u);
}

bool tim_counting_outputs(const struct tim *t)
{
    if (t == NULL || (t->cr1 & TIM_CR1_CEN) == 0u) {
        return false;
    }
    for (unsigned ch = 0; ch < t->channels; ch++) {
        if (!ccxe(t, ch)) {
            return false;
        }
    }
    return t->kind != TIM_ADVANCED || (t->bdtr & TIM_BDTR_MOE) != 0u;
}

/* The counter's configuration when it is enabled: modes the model does not have fail. */
static bool check_enable(struct tim *t)
{
    struct emu_chip *chip = t->b.chip;
    if ((t->cr1 & TIM_CR1_CMS) != 0u || (t->cr1 & TIM_CR1_OPM) != 0u) {
        chip_fail(chip, "TIM%u_CR1 0x%04x: centre-aligned and one-pulse modes are not modelled",
                  t->no, (unsigned)t->cr1);
        return false;
    }
    if (t->kind == TIM_ADVANCED && (t->rcr & 0xffu) != 0u) {
        chip_fail(chip, "TIM%u_RCR %u: the repetition counter is not modelled", t->no,
                  (unsigned)t->rcr);
        return false;
    }
    if (encoder_mode(t) && (ccxs(t, 0) != 1u || ccxs(t, 1) != 1u)) {
        chip_fail(chip,
                  "TIM%u encoder mode with CC1S %u, CC2S %u: RM0090's procedure maps "
                  "IC1 on TI1 and IC2 on TI2 (01)",
                  t->no, (unsigned)ccxs(t, 0), (unsigned)ccxs(t, 1));
        return false;
    }
    return true;
}

static bool tim_has(const struct tim *t, uint32_t offset)
{
    uint32_t mask;
    return emu_svd_defined_mask(t->b.svd, offset, &mask);
}

static bool tim_read32(struct chip_block *b, uint32_t offset, uint32_t *value)
{
    struct tim *t = (struct tim *)b;
    if (!tim_has(t, offset)) {
        return false;
    }
    switch (offset) {
    case TIM_CR1:
        *value = t->cr1;
        break;
    case TIM_CR2:
        *value = t->cr2;
        break;
    case TIM_SMCR:
        *value = t->smcr;
        break;
    case TIM_DIER:
        *value = t->dier;
        break;
    case TIM_SR:
        *value = t->sr;
        break;
    case TIM_EGR:
        *value = 0;
        break;
    case TIM_CCMR1:
        *value = t->ccmr[0];
        break;
    case TIM_CCMR2:
        *value = t->ccmr[1];
        break;
    case TIM_CCER:
        *value = t->ccer;
        break;
    case TIM_CNT:
        *value = t->cnt;
        break;
    case TIM_PSC:
        *value = t->psc;
        break;
    case TIM_ARR:
        *value = t->arr;
        break;
    case TIM_RCR:
        *value = t->rcr;
        break;
    case TIM_BDTR:
        *value = t->bdtr;
        break;
    case TIM_DCR:
        *value = t->dcr;
        break;
    case TIM_DMAR:
        *value = t->dmar;
        break;
    case TIM_OR:
        *value = t->or_;
        break;
    default: {
        if (offset < TIM_CCR1 || offset > TIM_CCR4) {
            return false;
        }
        const unsigned ch = (offset - TIM_CCR1) / 4u;
        *value = t->ccr[ch];
        /* Reading a captured value clears its flag (RM0090: CCxIF cleared by reading CCRx). */
        if (ccxs(t, ch) != 0u) {
            t->sr &= ~(2u << ch);
            tim_irqs(t);
        }
        break;
    }
    }
    return true;
}

static bool tim_write32(struct chip_block *b, uint32_t offset, uint32_t value, uint32_t mask)
{
    struct tim *t = (struct tim *)b;
    struct emu_chip *chip = b->chip;
    if (!tim_has(t, offset)) {
        return false;
    }
    const uint64_t now = chip_now(chip);
    tim_sync(t, now);
    const uint32_t v = value & mask;
#define MERGE(reg) (((reg) & ~mask) | v)
    switch (offset) {
    case TIM_CR1: {
        uint32_t cr1 = MERGE(t->cr1);
        if (encoder_mode(t)) {
            cr1 = (cr1 & ~TIM_CR1_DIR) | (t->cr1 & TIM_CR1_DIR); /* DIR is the decoder's */
        }
        const bool enabling = (cr1 & TIM_CR1_CEN) != 0u && (t->cr1 & TIM_CR1_CEN) == 0u;
        t->cr1 = cr1;
        if (enabling && !check_enable(t)) {
            t->cr1 &= ~TIM_CR1_CEN;
        }
        if ((t->cr1 & TIM_CR1_ARPE) == 0u) {
            t->arr_active = t->arr;
        }
        break;
    }
    case TIM_CR2:
        t->cr2 = MERGE(t->cr2);
        break;
    case TIM_SMCR: {
        const uint32_t smcr = MERGE(t->smcr);
        const unsigned s = smcr & 0x7u;
        if (s >= 4u || (s != 0u && t->kind == TIM_2CH) || (smcr & TIM_SMCR_ECE) != 0u) {
            chip_fail(chip,
                      "TIM%u_SMCR 0x%04x: only the internal clock and encoder modes 1-3 "
                      "are modelled",
                      t->no, (unsigned)smcr);
            return true;
        }
        t->smcr = smcr;
        break;
    }
    case TIM_DIER: {
        const uint32_t dier = MERGE(t->dier);
        if ((dier & 0x7f00u) != 0u) {
            chip_fail(chip, "TIM%u_DIER 0x%04x: timer DMA requests are not modelled", t->no,
                      (unsigned)dier);
            return true;
        }
        t->dier = dier;
        break;
    }
    case TIM_SR:
        /* rc_w0: a 0 clears the flag, a 1 leaves it. */
        t->sr &= v | ~mask;
        break;
    case TIM_EGR:
        if ((v & 0xe0u) != 0u) {
            chip_fail(chip, "TIM%u_EGR 0x%02x: COM, trigger and break events are not modelled",
                      t->no, (unsigned)v);
            return true;
        }
        for (unsigned ch = 0; ch < t->channels; ch++) {
            if ((v & (2u << ch)) != 0u) {
                if (ccxs(t, ch) != 0u) {
                    capture(t, ch);
                } else {
                    t->sr |= 2u << ch;
                }
            }
        }
        if ((v & 1u) != 0u) {
            /* UG: counter and prescaler restart; the shadows load unless UDIS. */
            t->psc_cnt = 0;
            update_event(t, (t->cr1 & TIM_CR1_URS) == 0u);
            t->cnt = (t->cr1 & TIM_CR1_DIR) != 0u ? t->arr_active : 0u;
            if (t->running) {
                t->t0_ps = now;
                t->cyc_done = 0;
            }
        }
        break;
    case TIM_CCMR1:
        t->ccmr[0] = MERGE(t->ccmr[0]);
        break;
    case TIM_CCMR2:
        t->ccmr[1] = MERGE(t->ccmr[1]);
        break;
    case TIM_CCER:
        t->ccer = MERGE(t->ccer);
        break;
    case TIM_CNT:
        t->cnt = MERGE(t->cnt) & t->cnt_max;
        break;
    case TIM_PSC:
        t->psc = MERGE(t->psc) & 0xffffu;
        break;
    case TIM_ARR:
        t->arr = MERGE(t->arr) & t->cnt_max;
        if ((t->cr1 & TIM_CR1_ARPE) == 0u) {
            t->arr_active = t->arr;
        }
        break;
    case TIM_RCR:
        t->rcr = MERGE(t->rcr);
        break;
    case TIM_BDTR:
        t->bdtr = MERGE(t->bdtr);
        break;
    case TIM_DCR:
        t->dcr = MERGE(t->dcr);
        break;
    case TIM_DMAR:
        chip_fail(chip, "TIM%u_DMAR: DMA bursts are not modelled", t->no);
        return true;
    case TIM_OR:
        if (MERGE(t->or_) != 0u) {
            chip_fail(chip, "TIM%u_OR: input remapping is not modelled", t->no);
            return true;
        }
        break;
    default: {
        if (offset < TIM_CCR1 || offset > TIM_CCR4) {
            return false;
        }
        const unsigned ch = (offset - TIM_CCR1) / 4u;
        if (ccxs(t, ch) != 0u) {
            chip_fail(chip, "TIM%u_CCR%u written while it captures (read-only in input mode)",
                      t->no, ch + 1u);
            return true;
        }
        t->ccr[ch] = MERGE(t->ccr[ch]) & t->cnt_max;
        if (!ocxpe(t, ch)) {
            t->ccr_active[ch] = t->ccr[ch];
        }
        break;
    }
    }
#undef MERGE
    tim_sync(t, now);
    return true;
}

static void tim_reset(struct chip_block *b, bool power)
{
    (void)power;
    struct tim *t = (struct tim *)b;
    t->cr1 = t->cr2 = t->smcr = t->dier = t->sr = t->ccer = t->cnt = t->psc = t->rcr = 0;
    t->ccmr[0] = t->ccmr[1] = 0;
    t->bdtr = t->dcr = t->dmar = t->or_ = 0;
    t->arr = emu_svd_reset_at(b->svd, TIM_ARR);
    for (unsigned ch = 0; ch < 4u; ch++) {
        t->ccr[ch] = t->ccr_active[ch] = 0;
    }
    t->psc_active = 0;
    t->arr_active = t->arr;
    t->psc_cnt = 0;
    t->running = false;
    t->clk_hz = 0;
    t->t0_ps = 0;
    t->cyc_done = 0;
    /* ti[] follows the pins, which the timer's reset does not touch. */
}

void tim_init(struct tim *t, unsigned no)
{
    t->no = no;
    t->irq_up = t->irq_cc = -1;
    switch (no) {
    case 1:
    case 8:
        t->kind = TIM_ADVANCED;
        t->apb2 = true;
        t->fz_bit = no == 1u ? 1u << 0 : 1u << 1;
        t->irq_up = no == 1u ? 25 : 44; /* TIM1_UP_TIM10, TIM8_UP_TIM13 */
        t->irq_cc = no == 1u ? 27 : 46;
        break;
    case 2:
    case 5:
        t->kind = TIM_GP32;
        t->fz_bit = no == 2u ? 1u << 0 : 1u << 3;
        t->irq_up = t->irq_cc = no == 2u ? 28 : 50;
        break;
    case 3:
    case 4:
        t->kind = TIM_GP16;
        t->fz_bit = 1u << (no - 2u);
        t->irq_up = t->irq_cc = no == 3u ? 29 : 30;
        break;
    case 9:
    case 12:
        t->kind = TIM_2CH;
        t->apb2 = no == 9u;
        t->fz_bit = no == 9u ? 1u << 16 : 1u << 6;
        /* Shared with TIM1/TIM8's break, which the model never raises. */
        t->irq_up = t->irq_cc = no == 9u ? 24 : 43;
        break;
    default:
        t->kind = TIM_BASIC;
        t->fz_bit = 1u << (no - 2u); /* TIM6 bit 4, TIM7 bit 5 */
        t->irq_up = t->irq_cc = no == 7u ? 55 : 54;
        break;
    }
    static const uint8_t channels[] = {4, 4, 4, 2, 0};
    t->channels = channels[t->kind];
    t->cnt_max = t->kind == TIM_GP32 ? 0xffffffffu : 0xffffu;
}

const struct chip_block_ops tim_ops = {tim_read32, tim_write32, tim_advance, tim_next_event,
                                       tim_reset};

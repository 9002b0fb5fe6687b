/*
 * The chip's peripheral models as one structure (chip.c wires them): the
 * state of every block, the board's wiring between pins and plant, and the
 * calls between blocks (RCC's clocks, GPIO pin levels to the timers, the
 * USART and EXTI). Private to the emulator's peripheral side: the core sees
 * periph.h only.
 */
#ifndef OMNICASTER_F407EMU_CHIP_H
#define OMNICASTER_F407EMU_CHIP_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "f407emu.h"
#include "periph.h"
#include "svd.h"

/* RCC_CSR reset flags (RM0090 7.3.21). */
#define RCC_CSR_LSION    (1u << 0)
#define RCC_CSR_LSIRDY   (1u << 1)
#define RCC_CSR_RMVF     (1u << 24)
#define RCC_CSR_BORRSTF  (1u << 25)
#define RCC_CSR_PINRSTF  (1u << 26)
#define RCC_CSR_PORRSTF  (1u << 27)
#define RCC_CSR_SFTRSTF  (1u << 28)
#define RCC_CSR_IWDGRSTF (1u << 29)
#define RCC_CSR_WWDGRSTF (1u << 30)
#define RCC_CSR_LPWRRSTF (1u << 31)

/* Which RCC enable register gates a block's clock. */
enum chip_clk_bus { CLK_ALWAYS = 0, CLK_AHB1, CLK_APB1, CLK_APB2 };

struct emu_chip;
struct chip_block;

/** What each model implements; chip.c's wrappers do widths, clock gating and reserved bits. */
struct chip_block_ops {
    /** The 32-bit register at @p offset (4-aligned); false: no such register. */
    bool (*read32)(struct chip_block *b, uint32_t offset, uint32_t *value);
    /** Write the bytes of @p mask of @p value; false: no such register or not modelled. */
    bool (*write32)(struct chip_block *b, uint32_t offset, uint32_t value, uint32_t mask);
    void (*advance)(struct chip_block *b, uint64_t now_ps);
    uint64_t (*next_event)(struct chip_block *b);
    void (*reset)(struct chip_block *b, bool power);
};

/** The part every block model starts with. */
struct chip_block {
    struct emu_chip *chip;
    const struct chip_block_ops *ops;
    const struct emu_svd_periph *svd;
    uint8_t clk_bus; /**< enum chip_clk_bus */
    uint8_t clk_bit;
    uint8_t rst_bit_valid;
    struct emu_periph periph;
};

struct rcc {
    struct chip_block b;
    uint32_t cr, pllcfgr, cfgr, cir, ahb1rstr, ahb2rstr, ahb3rstr, apb1rstr, apb2rstr;
    uint32_t ahb1enr, ahb2enr, ahb3enr, apb1enr, apb2enr;
    uint32_t ahb1lpenr, ahb2lpenr, ahb3lpenr, apb1lpenr, apb2lpenr;
    uint32_t bdcr, csr, sscgr, plli2scfgr;
    uint64_t hse_on_ps, pll_on_ps, lsi_on_ps; /**< when switched on; UINT64_MAX: off */
    bool lsi_forced;                          /**< the IWDG runs: the LSI is on */
};

struct flash_if {
    struct chip_block b;
    uint32_t acr, sr, cr, optcr;
    unsigned key_step, optkey_step; /**< how far the unlock sequences have gone */
};

struct pwr {
    struct chip_block b;
    uint32_t cr, csr;
};

struct gpio {
    struct chip_block b;
    unsigned port; /**< 0 = A */
    uint32_t moder, otyper, ospeedr, pupdr, odr, lckr, afr[2];
    uint32_t lck_seq; /**< lock key sequence step */
    bool locked;
    uint16_t ext_driven, ext_level; /**< what the plant drives */
    uint16_t ext_pull_down;         /**< board pull-downs on undriven pins */
    uint16_t level;                 /**< the pin levels last delivered to the blocks */
};

enum tim_kind { TIM_ADVANCED, TIM_GP32, TIM_GP16, TIM_2CH, TIM_BASIC };

struct tim {
    struct chip_block b;
    unsigned no;
    uint8_t kind; /**< enum tim_kind */
    uint8_t channels;
    bool apb2;
    uint32_t cnt_max;
    int irq_up, irq_cc; /**< -1: no line of its own that the model drives */
    uint32_t fz_bit;    /**< its DBG_TIMx_STOP in APB1_FZ or APB2_FZ (apb2) */
    uint32_t cr1, cr2, smcr, dier, sr, ccmr[2], ccer, cnt, psc, arr, rcr, ccr[4], bdtr, dcr, dmar,
        or_;
    uint32_t psc_active, arr_active, ccr_active[4];
    uint32_t psc_cnt; /**< prescaler counter: counter clocks since the last count */
    bool ti[4];       /**< the levels at the channel inputs, as routed from the pins */
    /* Internal clock: counter clocks are counted from model time t0_ps on. */
    bool running;
    uint32_t clk_hz;
    uint64_t t0_ps, cyc_done;
};

#define DMA_STREAMS 8

struct dma_stream {
    uint32_t cr, ndtr, par, m0ar, m1ar, fcr;
    uint32_t total; /**< NDTR when enabled: the circular reload */
};

struct dma {
    struct chip_block b;
    unsigned no;
    uint32_t isr[2];
    struct dma_stream s[DMA_STREAMS];
};

#define UART_QUEUE 65536 /* bytes on the line each way: far more than a test sends at once */

struct usart {
    struct chip_block b;
    uint32_t sr, dr_rx, brr, cr1, cr2, cr3, gtpr;
    bool sr_read; /**< SR was read: a read of DR now clears ORE (and IDLE) */
    /* Receiver: bytes from the host, paced at the baud. */
    uint8_t rx_q[UART_QUEUE];
    size_t rx_head, rx_len;
    uint64_t rx_next_ps; /**< when the head byte's stop bit ends */
    /* Transmitter. */
    bool tdr_full, shifting;
    uint8_t tdr, tsr;
    uint64_t tx_done_ps;
    uint8_t tx_q[UART_QUEUE];
    size_t tx_head, tx_len;
    uint32_t overruns, dropped;
};

struct iwdg {
    struct chip_block b;
    uint32_t pr, rlr, counter;
    bool unlocked, started, expired;
    uint64_t t0_ps, cyc_done; /**< LSI cycles counted from t0_ps */
    uint32_t div_cnt;         /**< LSI cycles since the last count */
    uint32_t lsi_hz;
    bool counting;
    uint64_t pvu_until_ps, rvu_until_ps; /**< PR, RLR crossing to the LSI domain */
};

struct exti {
    struct chip_block b;
    uint32_t imr, emr, rtsr, ftsr, swier, pr;
};

struct syscfg {
    struct chip_block b;
    uint32_t memrmp, pmc, exticr[4], cmpcr;
};

struct dbgmcu {
    struct chip_block b;
    uint32_t cr, apb1_fz, apb2_fz;
};

/** One quadrature encoder of the board: the pins the plant drives. */
struct chip_encoder {
    unsigned timer_no;
    char port_a, port_b, port_i;
    uint8_t pin_a, pin_b, pin_i;
    unsigned phase; /**< quadrature state 0..3: (A,B) = 00, 10, 11, 01 */
};

/** A powered joint's outputs on the board: PWM timer, channel (0-based) and pin; direction pin on
 * port D. */
struct chip_motor {
    unsigned timer_no, ch;
    char port;
    unsigned pin, dir_pin;
};

/** The board's four motor outputs, in motor order (docs/board.md). */
const struct chip_motor *chip_board_motors(void);

#define CHIP_NGPIO    5
#define CHIP_NTIM     9
#define CHIP_NENC     6
#define CHIP_MAXBLOCK 40

struct emu_chip {
    const struct emu_bus *bus;
    struct f407emu_options opt;
    struct rcc rcc;
    struct flash_if flash;
    struct pwr pwr;
    struct gpio gpio[CHIP_NGPIO];
    struct tim tim[CHIP_NTIM];
    struct dma dma[2];
    struct usart usart3;
    struct iwdg iwdg;
    struct exti exti;
    struct syscfg syscfg;
    struct dbgmcu dbg;
    struct chip_encoder enc[CHIP_NENC];
    /* The driver board's enable monostable: the last rising edge of PD4. */
    bool enable_triggered;
    uint32_t enable_edges;
    uint64_t enable_trigger_ps;
    struct emu_periph blocks[CHIP_MAXBLOCK];
    struct chip_block *block_of[CHIP_MAXBLOCK];
    size_t nblocks;
};

/*
 * All of these run inside a register access, an advance() or a plant call of
 * the core's one thread; none may be called from anywhere else.
 */

/* ---- chip.c: services of the chip to its models ---- */
/** Model time now, ps (the core's clock). */
uint64_t chip_now(const struct emu_chip *chip);
/** Fail the run with a one-line message (the core stops it and reports the PC). */
void chip_fail(const struct emu_chip *chip, const char *fmt, ...)
    __attribute__((format(printf, 2, 3)));
/** Set NVIC line @p irq to @p level; a negative @p irq is no line (nothing happens). */
void chip_irq(const struct emu_chip *chip, int irq, bool level);
/** Bring every block to model time @p now_ps (before a clock or freeze change). */
void chip_advance_all(struct emu_chip *chip, uint64_t now_ps);
/** Whether the debugger halts the core and @p bit of DBGMCU_APB1_FZ (or APB2_FZ) is set. */
bool chip_frozen(const struct emu_chip *chip, bool apb2, uint32_t bit);
/** The timer TIM @p no, or NULL when the chip models none of that number. */
struct tim *chip_tim(struct emu_chip *chip, unsigned no);
/** Pins @p rose of port @p port (0 = A) went high: the board's wiring takes its edges. */
void chip_board_pins_rose(struct emu_chip *chip, unsigned port, uint16_t rose);
/** RCC set the reset bits @p bits of the blocks on @p bus (enum chip_clk_bus): reset them. */
void chip_block_reset_from_rcc(struct emu_chip *chip, unsigned bus, uint32_t bits);

/* ---- rcc.c: RCC, FLASH interface, PWR ---- */
extern const struct chip_block_ops rcc_ops, flash_ops, pwr_ops;
/** The clock tree from RCC's registers, with the crystal and LSI of @p opt, in Hz. */
void rcc_clocks(const struct rcc *rcc, const struct f407emu_options *opt, struct emu_clocks *out);
/** RCC_CSR after a reset (power-on: @p power) with the cause flags @p flags; PINRSTF always. */
void rcc_reset_flags(struct rcc *rcc, bool power, uint32_t flags);
/** Whether the clock of a block on @p bus (enum chip_clk_bus), enable bit @p bit, is on. */
bool rcc_clock_on(const struct rcc *rcc, unsigned bus, unsigned bit);
/** The IWDG started at @p now_ps: it forces the LSI on until the next reset. */
void rcc_lsi_force(struct rcc *rcc, uint64_t now_ps);

/* ---- gpio.c ---- */
extern const struct chip_block_ops gpio_ops;
/** The level of pin @p pin (0..15) as the chip drives it or as it is driven or pulled. */
bool gpio_pin_level(const struct gpio *g, unsigned pin);
/** Re-evaluate the pins of @p g and deliver the changed levels to the timers and EXTI. */
void gpio_update(struct gpio *g);
/** Whether pin @p pin is in alternate-function mode with function @p af (0..15). */
bool gpio_pin_af(const struct gpio *g, unsigned pin, unsigned af);
/** Whether pin @p pin is a general-purpose output (MODER 01). */
bool gpio_pin_output(const struct gpio *g, unsigned pin);

/* ---- exti.c (with SYSCFG) ---- */
extern const struct chip_block_ops exti_ops, syscfg_ops;
/** An edge (@p rising or falling) at EXTI line @p line (0..15, from the pin SYSCFG selects). */
void exti_line_edge(struct exti *e, unsigned line, bool rising);
/** The port (0 = A) SYSCFG_EXTICR selects for EXTI line @p line (0..15). */
unsigned syscfg_exti_port(const struct syscfg *s, unsigned line);

/* ---- tim.c ---- */
extern const struct chip_block_ops tim_ops;
/** Set up TIM @p no's fixed facts (kind, channels, width, IRQs, freeze bit); before reset. */
void tim_init(struct tim *t, unsigned no);
/** The level at channel input @p ch (0 = CH1) is now @p level; @p t NULL: no timer. */
void tim_input(struct tim *t, unsigned ch, bool level);
/** The duty 0..1 of output channel @p ch in PWM mode 1 (0 when it drives no PWM). */
float tim_pwm_duty(const struct tim *t, unsigned ch);
/** Whether output channel @p ch's compare, preload or active, is not zero. */
bool tim_compare_set(const struct tim *t, unsigned ch);
/** Whether @p t counts with every output channel enabled (and MOE on TIM1/8). */
bool tim_counting_outputs(const struct tim *t);

/* ---- usart_dma.c ---- */
extern const struct chip_block_ops usart_ops, dma_ops;
/** Queue @p len bytes from the host on the RX line, paced from now at the present baud. */
void usart_host_send(struct usart *u, const uint8_t *data, size_t len);
/** Take up to @p max transmitted bytes; @return how many. */
size_t usart_host_recv(struct usart *u, uint8_t *out, size_t max);
/** The baud BRR gives at PCLK1 (0 before BRR is set). */
uint32_t usart_baud(const struct usart *u);
/**
 * A peripheral's DMA request with one byte for @p stream, @p channel, from the
 * peripheral address @p par. @return false when that stream is not enabled
 * for it (the peripheral keeps the byte).
 */
bool dma_peripheral_byte(struct dma *d, unsigned stream, unsigned channel, uint32_t par,
                         uint8_t byte);

/* ---- iwdg.c, dbgmcu.c ---- */
extern const struct chip_block_ops iwdg_ops, dbgmcu_ops;

#endif /* OMNICASTER_F407EMU_CHIP_H */

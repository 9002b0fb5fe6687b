/*
 * The contract between the emulator's core (core.c: Unicorn, memory map,
 * NVIC, SCB, MPU, DWT, exceptions, model time) and its peripheral models
 * (rcc.c, gpio.c, tim.c, usart_dma.c, iwdg.c, exti.c, dbgmcu.c). Peripheral
 * models are plain C with no Unicorn dependency, so their unit tests drive
 * them directly.
 */
#ifndef OMNICASTER_F407EMU_PERIPH_H
#define OMNICASTER_F407EMU_PERIPH_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

struct emu_bus; /* the core's services to the peripherals */

/** One memory-mapped peripheral block. */
struct emu_periph {
    const char *name; /**< SVD name: "RCC", "TIM1", "USART3" ... */
    uint32_t base;
    uint32_t size;
    void *state;
    /**
     * A read of @p size bytes (1, 2 or 4) at @p offset. @return true with the
     * value in @p value; false for an offset or width the model does not know
     * (the core fails the run, naming the register from the SVD table).
     */
    bool (*read)(void *state, uint32_t offset, unsigned size, uint32_t *value);
    /** A write; false as for read, also for a reserved bit set to 1. */
    bool (*write)(void *state, uint32_t offset, unsigned size, uint32_t value);
    /** Model time moved on to @p now_ps (counters, countdowns, byte pacing). */
    void (*advance)(void *state, uint64_t now_ps);
    /** The next model time this block has an event at (UINT64_MAX: none). */
    uint64_t (*next_event)(void *state);
    /** Reset to the reset values (power-on: @p power true; a system reset keeps backup domain). */
    void (*reset)(void *state, bool power);
};

/** What the core offers every peripheral. */
struct emu_bus {
    void *core;
    /** Set or clear an NVIC interrupt request line (the STM32F407 IRQ number). */
    void (*irq_line)(void *core, unsigned irq, bool level);
    /** Ask for a system reset (IWDG expiry); @p csr_flag is the RCC_CSR bit it sets. */
    void (*request_reset)(void *core, uint32_t csr_flag);
    /** Bus-master access for DMA: @return false off the SRAM map (a DMA transfer error). */
    bool (*dma_write)(void *core, uint32_t addr, const void *data, size_t len);
    bool (*dma_read)(void *core, uint32_t addr, void *out, size_t len);
    /** Model time now. */
    uint64_t (*now_ps)(void *core);
    /** A one-line error for the run (e.g. a register configured in a way the model does not
     * support). */
    void (*fail)(void *core, const char *fmt, ...);
    /** True while a debugger halts the core (DBGMCU freeze bits make timers/IWDG stop). */
    bool (*debug_halted)(void *core);
    /** True while the core runs a fault handler (NMI, HardFault, MemManage, BusFault, UsageFault).
     */
    bool (*in_fault_handler)(void *core);
};

/** The clock tree as the RCC model computes it from its registers. */
struct emu_clocks {
    uint32_t sysclk_hz, hclk_hz, pclk1_hz, pclk2_hz;
    uint32_t tim_apb1_hz, tim_apb2_hz; /**< x2 when the APB prescaler is not 1 */
    uint32_t lsi_hz;
    bool lsi_on;
};

/*
 * Before each read or write of a block the core calls its advance() with the
 * present model time, so counters, NDTR and flags are current; after each
 * write it re-reads next_event() of every block. The core owns the PPB's
 * System Control Space (NVIC, SCB, SysTick, MPU, FPU, 0xE000E000-0xE000EFFF),
 * DWT (0xE0001000) and the ITM/TPIU if touched; DBGMCU (0xE0042000) is a
 * chip block like any other.
 */

/* ---- The chip: every peripheral block and the board's wiring (chip.c) --- */

struct f407emu_options;
struct f407emu_motors;
struct emu_chip;

struct emu_chip *emu_chip_create(const struct emu_bus *bus, const struct f407emu_options *opt);
void emu_chip_destroy(struct emu_chip *chip);
/** The blocks to map: @p count of them in *@p list (owned by the chip). */
void emu_chip_blocks(struct emu_chip *chip, struct emu_periph **list, size_t *count);
/** The clock tree from RCC's present registers. */
void emu_chip_clocks(const struct emu_chip *chip, struct emu_clocks *out);
/** A reset of the chip: every block's reset(); RCC_CSR gets @p csr_flags (and keeps its own rules).
 */
void emu_chip_reset(struct emu_chip *chip, bool power, uint32_t csr_flags);
/** USART3's baud from BRR at PCLK1 (0 before it is set up), overruns and dropped bytes. */
void emu_chip_uart_stats(const struct emu_chip *chip, uint32_t *baud, uint32_t *overruns,
                         uint32_t *dropped);

/* The f407emu.h board functions, implemented by the chip (f407emu.c forwards). */
void emu_chip_encoder_move(struct emu_chip *chip, unsigned timer_no, int32_t edges,
                           int32_t index_after_edges);
void emu_chip_motors(const struct emu_chip *chip, struct f407emu_motors *out);
void emu_chip_pin_set(struct emu_chip *chip, char port, unsigned pin, bool level);
void emu_chip_set_enable_hold(struct emu_chip *chip, uint64_t hold_ps);
bool emu_chip_pin_get(const struct emu_chip *chip, char port, unsigned pin);
void emu_chip_uart_send(struct emu_chip *chip, const uint8_t *data, size_t len);
size_t emu_chip_uart_recv(struct emu_chip *chip, uint8_t *out, size_t max);

/* ---- The vendor's register names (svd.c, from svd_table.h) -------------- */

/**
 * "TIM3.CCMR1" for an address inside a register the SVD lists, "TIM3+0x5c"
 * inside a peripheral's block but no register, NULL outside every peripheral.
 */
const char *emu_svd_name(uint32_t addr, char *buf, size_t len);
/** The SVD reset value of the register at @p addr; false if the SVD lists none there. */
bool emu_svd_reset_value(uint32_t addr, uint32_t *value);

#endif /* OMNICASTER_F407EMU_PERIPH_H */

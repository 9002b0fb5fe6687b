/*
 * A register-level model of the STM32F407VG that runs the unchanged firmware
 * ELF on Unicorn (libunicorn-dev 2.0.1), for host tests and `omnicaster hil
 * --emulate`. Written from RM0090, the vendor's SVD (svd_table.h, generated
 * by tools/svd_table.py) and the ARMv7-M architecture manual; it shares no
 * code with drivers/ or hal/.
 *
 * Time is model time in picoseconds, advanced by the core one SYSCLK cycle
 * per instruction (no wait states, no bus cycles: stated, not modelled).
 * Every access to an address or a register bit the model does not know stops
 * the run with F407EMU_STOP_ERROR and a message naming the address, the
 * register's SVD name and the PC.
 */
#ifndef OMNICASTER_F407EMU_H
#define OMNICASTER_F407EMU_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define F407EMU_PS_PER_S 1000000000000ull
/** The driver board's enable monostable, nominal (docs/board.md): 1.5 ms. */
#define F407EMU_ENABLE_HOLD_PS 1500000000ull

struct f407emu;

struct f407emu_options {
    uint32_t hse_hz;   /**< the crystal: 8000000; 0 = it never starts (hse-fail) */
    uint32_t lsi_hz;   /**< the watchdog's LSI, 17000..47000 (default 32000) */
    bool trace_access; /**< print every peripheral access to stderr (debugging) */
    /** The driver board's enable: a retriggerable monostable on PD4's rising
     * edges (docs/board.md), on for this long after each; 0 = PD4's level
     * itself (the static enable the board had before). Default 1.5 ms. */
    uint64_t enable_hold_ps;
};

void f407emu_options_default(struct f407emu_options *opt);

/**
 * Load @p elf_path (its PT_LOAD segments into flash and RAM) and take the
 * power-on reset. @return the emulator, or NULL with a one-line message
 * (naming the file) in @p err.
 */
struct f407emu *f407emu_create(const char *elf_path, const struct f407emu_options *opt, char *err,
                               size_t err_len);
void f407emu_destroy(struct f407emu *emu);

/** Why f407emu_run() returned. */
enum f407emu_stop {
    F407EMU_STOP_TIME = 0,       /**< model time reached the deadline */
    F407EMU_STOP_TICK_DONE = 1,  /**< a return from the exception in f407emu_watch_irq() */
    F407EMU_STOP_TX = 2,         /**< the USART sent a byte (asked by F407EMU_WAKE_TX) */
    F407EMU_STOP_RESET = 3,      /**< the chip reset (watchdog, SYSRESETREQ) and restarted */
    F407EMU_STOP_ERROR = 4,      /**< unknown access, fault lockup, Unicorn error: see error() */
    F407EMU_STOP_TICK_ENTRY = 5, /**< the exception of f407emu_watch_irq() was entered, its
                                      handler not yet run */
};

#define F407EMU_WAKE_TICK_DONE  (1u << 0)
#define F407EMU_WAKE_TX         (1u << 1)
#define F407EMU_WAKE_RESET      (1u << 2)
#define F407EMU_WAKE_TICK_ENTRY (1u << 3)

/**
 * Run until model time @p until_ps, or earlier for an event in @p wake_mask
 * (F407EMU_WAKE_*). WFI skips model time to the next event (tick, byte,
 * pin edge, watchdog expiry, deadline). @return why it stopped.
 */
enum f407emu_stop f407emu_run(struct f407emu *emu, uint64_t until_ps, unsigned wake_mask);

uint64_t f407emu_time_ps(const struct f407emu *emu);
/** The run's error message ("" when none). */
const char *f407emu_error(const struct f407emu *emu);

/** Address of an ELF symbol, or 0 when the image has none of that name. */
uint32_t f407emu_symbol(const struct f407emu *emu, const char *name);

/** Copy target memory (flash, RAM, CCM) out / in, as a debugger does. @return false off the map. */
bool f407emu_read_mem(struct f407emu *emu, uint32_t addr, void *out, size_t len);
bool f407emu_write_mem(struct f407emu *emu, uint32_t addr, const void *data, size_t len);

/**
 * Call the function at @p addr with @p args (r0-r3) as a debugger would:
 * with interrupts held off and no model time counted; @return r0 in @p ret.
 * @return false if it did not return within @p max_insns.
 */
bool f407emu_call(struct f407emu *emu, uint32_t addr, const uint32_t args[4], uint32_t *ret,
                  uint32_t max_insns);

/* ---- The board's wiring: what the plant sees and drives ----------------- */

/**
 * Move quadrature encoder @p timer_no's shaft (1, 2, 3, 4, 5 or 8: the TIMx
 * whose CH1/CH2 pins docs/board.md wires it to) by @p edges quadrature edges
 * (signed; x4), generated as A/B pin levels on those pins, so the timer counts
 * them only when the firmware configured the pins and the timer for it. If
 * @p index_after_edges >= 0, the index pin pulses after that many of the
 * edges (its rising edge captures CNT into CCR3 if CH3 is set up so).
 */
void f407emu_encoder_move(struct f407emu *emu, unsigned timer_no, int32_t edges,
                          int32_t index_after_edges);

/** The four motor outputs as the power stage sees them (docs/board.md). */
struct f407emu_motors {
    float duty[4];         /**< compare / (ARR + 1), signed by the direction pin (high: negative) */
    bool enable;           /**< the drivers' effective enable: the monostable's output, which a
                                rising edge of PD4 (an output) retriggers (enable_hold_ps) */
    bool enable_pin;       /**< PD4 driven high as an output */
    uint32_t enable_edges; /**< PD4's rising edges (as an output) since power-on */
    bool compare_set;      /**< a PWM compare (preload or active) of the four is not zero */
    bool pwm_running;      /**< TIM9 and TIM12 counting with their outputs enabled */
};
void f407emu_motors(const struct f407emu *emu, struct f407emu_motors *out);

/** Change the driver board's enable monostable (f407emu_options.enable_hold_ps; 0: static). */
void f407emu_set_enable_hold(struct f407emu *emu, uint64_t hold_ps);

/** Drive an input pin (port 'A'..'E', pin 0..15) to @p level. */
void f407emu_pin_set(struct f407emu *emu, char port, unsigned pin, bool level);
/**
 * Drive input pin @p port @p pin to @p level at an exact instruction: once
 * the core next enters the code at @p pc (an address in flash, Thumb bit
 * ignored) and has executed @p after_insns more instructions, just before the
 * next one, outside f407emu_call(). One shot; f407emu_pin_at_fired() says
 * whether it has happened and when.
 */
void f407emu_pin_at(struct f407emu *emu, uint32_t pc, uint32_t after_insns, char port, unsigned pin,
                    bool level);
bool f407emu_pin_at_fired(const struct f407emu *emu, uint64_t *at_ps);
/** The level on a pin as the chip drives it (output) or as it is driven (input). */
bool f407emu_pin_get(const struct f407emu *emu, char port, unsigned pin);

/** Queue bytes on USART3's RX line, sent at the baud rate BRR gives. */
void f407emu_uart_send(struct f407emu *emu, const uint8_t *data, size_t len);
/** Take up to @p max bytes that USART3 has transmitted. */
size_t f407emu_uart_recv(struct f407emu *emu, uint8_t *out, size_t max);

/**
 * The reset button: NRST pulled low. The next f407emu_run() resets the chip
 * and the core as a system reset does, with PINRSTF alone in RCC_CSR (SRAM,
 * so .noinit, survives), and reports F407EMU_STOP_RESET if asked.
 */
void f407emu_pin_reset(struct f407emu *emu);

/** A debugger halts (true) or resumes (false) the core; DBGMCU's freeze bits apply. */
void f407emu_debug_halt(struct f407emu *emu, bool halted);

/** While true, the NVIC never takes IRQ @p irq (a stalled control tick). */
void f407emu_irq_block(struct f407emu *emu, unsigned irq, bool blocked);

/** F407EMU_STOP_TICK_DONE is reported when the exception of IRQ @p irq returns. */
void f407emu_watch_irq(struct f407emu *emu, unsigned irq);

/**
 * From now on count every instruction executed in flash by its address, for
 * a profile (tests-host/scripts/profile_emu.sh); f407emu_profile_write() puts
 * "address count" lines, one per executed instruction address, into @p path.
 * @return false when memory or the file could not be had.
 */
bool f407emu_profile_start(struct f407emu *emu);
bool f407emu_profile_write(const struct f407emu *emu, const char *path);

struct f407emu_stats {
    uint64_t insns;            /**< instructions executed since power-on */
    uint32_t irq_insns_last;   /**< instructions of the last watched IRQ, entry to return */
    uint32_t resets;           /**< resets taken since power-on */
    uint32_t last_reset_cause; /**< RCC_CSR flags of the last reset */
    uint32_t sysclk_hz, hclk_hz, pclk1_hz, pclk2_hz, tim_apb1_hz, tim_apb2_hz;
    uint32_t usart3_baud;      /**< what BRR gives at PCLK1 */
    uint32_t uart_rx_overruns; /**< ORE events */
    uint32_t uart_rx_dropped;  /**< bytes lost to them */
};
void f407emu_stats(const struct f407emu *emu, struct f407emu_stats *out);

#endif /* OMNICASTER_F407EMU_H */

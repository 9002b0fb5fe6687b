/*
 * The emulator's core (core.c): Unicorn, the memory map, the System Control
 * Space (NVIC, SCB, MPU, FPU, SysTick registers), DWT, the exception model
 * of ARMv7-M and model time. f407emu.c builds the public API of f407emu.h
 * on it; the chip's blocks (periph.h) are mapped here and driven through
 * struct emu_bus.
 *
 * Not modelled, by design: lazy FPU state preservation (an extended frame is
 * always written in full when CONTROL.FPCA is set), unprivileged Thread mode
 * (CONTROL.nPRIV), CCR.UNALIGN_TRP for single loads and stores (Unicorn
 * does not expose it), SysTick counting (its registers exist; enabling it
 * fails the run), an interrupt taken inside an IT block (the core waits
 * until the block ends, at most four instructions), tail-chaining (a return
 * and the next entry are two steps), the cycle of an instruction whose IT
 * condition fails (Unicorn calls no hook for it: it takes no model time), and
 * the IT state of a fault raised inside an IT block (stacked as none).
 */
#ifndef OMNICASTER_F407EMU_CORE_H
#define OMNICASTER_F407EMU_CORE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include <unicorn/unicorn.h>

#include "f407emu.h"
#include "periph.h"

#define CORE_FLASH_BASE 0x08000000u
#define CORE_FLASH_SIZE 0x00100000u
#define CORE_SRAM_BASE  0x20000000u
#define CORE_SRAM_SIZE  0x00020000u
#define CORE_CCM_BASE   0x10000000u
#define CORE_CCM_SIZE   0x00010000u
/* Unicorn's page on ARM: the granule of the MPU model. */
#define CORE_PAGE_SIZE 1024u

#define CORE_NUM_IRQS  82u /* STM32F407: IRQ 0..81 */
#define CORE_NUM_EXC   (16u + CORE_NUM_IRQS)
#define CORE_IRQ_WORDS 3u

/* Exception numbers (ARMv7-M B1.5.2). */
#define EXC_NMI        2u
#define EXC_HARDFAULT  3u
#define EXC_MEMMANAGE  4u
#define EXC_BUSFAULT   5u
#define EXC_USAGEFAULT 6u
#define EXC_SVCALL     11u
#define EXC_DEBUGMON   12u
#define EXC_PENDSV     14u
#define EXC_SYSTICK    15u
#define EXC_IRQ0       16u

/* ---- Register and bit names (ARMv7-M B1.4, B3.2, B3.3, B3.5; Cortex-M4 TRM; RM0090 7.3.21) */

#define SCS_BASE 0xE000E000u
#define SCS_END  0xE000F000u
#define DWT_BASE 0xE0001000u
#define DWT_END  0xE0002000u

#define CPUID_CORTEX_M4_R0P1 0x410FC241u
#define AIRCR_VECTKEY        0x05FAu
#define AIRCR_VECTKEYSTAT    0xFA050000u
#define AIRCR_SYSRESETREQ    (1u << 2)
#define AIRCR_VECTCLRACTIVE  (1u << 1)
#define AIRCR_VECTRESET      (1u << 0)

#define CCR_DIV_0_TRP   (1u << 4)
#define CCR_STKALIGN    (1u << 9)
#define CCR_WRITABLE    0x0000031Bu
#define CCR_RESET_VALUE CCR_STKALIGN

#define SHCSR_MEMFAULTENA 16u
#define SHCSR_ENA_MASK    0x00070000u

#define CFSR_IACCVIOL   (1u << 0)
#define CFSR_DACCVIOL   (1u << 1)
#define CFSR_MUNSTKERR  (1u << 3)
#define CFSR_MSTKERR    (1u << 4)
#define CFSR_MMARVALID  (1u << 7)
#define CFSR_UNSTKERR   (1u << 11)
#define CFSR_STKERR     (1u << 12)
#define CFSR_UNDEFINSTR (1u << 16)
#define CFSR_INVSTATE   (1u << 17)
#define CFSR_INVPC      (1u << 18)
#define CFSR_NOCP       (1u << 19)
#define CFSR_UNALIGNED  (1u << 24)
#define CFSR_DIVBYZERO  (1u << 25)
#define HFSR_FORCED     (1u << 30)

#define CPACR_CP10_CP11 0x00F00000u
#define FPCCR_ASPEN     (1u << 31)
#define FPCCR_RESET     0xC0000000u /* ASPEN | LSPEN */

#define MPU_CTRL_ENABLE     (1u << 0)
#define MPU_CTRL_HFNMIENA   (1u << 1)
#define MPU_CTRL_PRIVDEFENA (1u << 2)
#define MPU_RASR_ENABLE     (1u << 0)
#define MPU_RASR_XN         (1u << 28)

#define SCR_SLEEPONEXIT (1u << 1)

#define DEMCR_TRCENA     (1u << 24)
#define DWT_CTRL_RESET   0x40000000u /* NUMCOMP = 4 */
#define DWT_CTRL_CYCENA  (1u << 0)
#define SYSTICK_CTRL_ENA (1u << 0)

#define XPSR_T     (1u << 24)
#define XPSR_ALIGN (1u << 9) /* the frame was realigned to 8 bytes */

#define CONTROL_SPSEL (1u << 1)
#define CONTROL_FPCA  (1u << 2)

#define EXC_RETURN_BASIC  (1u << 4)
#define EXC_RETURN_THREAD (1u << 3)
#define EXC_RETURN_PSP    (1u << 2)

#define RCC_CSR_SFTRSTF (1u << 28)
#define RCC_CSR_PORRSTF (1u << 27)
#define RCC_CSR_PINRSTF (1u << 26)
#define RCC_CSR_BORRSTF (1u << 25)

/** A RAM-like region of the map: flash (and its boot alias), CCM, SRAM. */
struct core_ram {
    uint32_t base, size;
    uint32_t prot; /**< UC_PROT_* without the MPU */
};
#define CORE_RAM_REGIONS 4u
#define CORE_RAM_PAGES   ((2u * CORE_FLASH_SIZE + CORE_CCM_SIZE + CORE_SRAM_SIZE) / CORE_PAGE_SIZE)
extern const struct core_ram core_ram_map[CORE_RAM_REGIONS];

#define CORE_MAX_MMIO 4u
#define CORE_TX_CAP   65536u

struct core_mmio {
    struct f407emu *emu;
    uint32_t base;
};

/** A symbol of the ELF's .symtab. */
struct core_symbol {
    char *name;
    uint32_t value;
};

/** A synchronous fault found inside a hook, taken at the next boundary. */
struct core_fault {
    bool pending;
    unsigned exc;      /**< EXC_MEMMANAGE, EXC_BUSFAULT, EXC_USAGEFAULT or EXC_SVCALL */
    uint32_t cfsr;     /**< CFSR bits it sets */
    uint32_t mmfar;    /**< with MMARVALID */
    uint32_t ret_addr; /**< the return address stacked */
    bool use_pc;       /**< take the return address from PC instead */
};

struct f407emu {
    uc_engine *uc;
    uc_context *reset_ctx; /* the CPU as Unicorn creates it: the reset state of every register */
    uc_hook hook_code, hook_intr, hook_invalid, hook_prot, hook_unmapped;
    struct core_mmio mmio[CORE_MAX_MMIO];

    uint8_t *flash, *sram, *ccm;
    struct core_symbol *symbols;
    size_t nsymbols;

    struct emu_bus bus;
    struct emu_chip *chip;
    struct emu_periph *blocks;
    size_t nblocks;
    size_t last_block;
    bool trace_access;

    /* Model time: instructions since power-on, and picoseconds at a base the
     * SYSCLK last changed at. */
    uint64_t insns;
    uint64_t base_insns;
    uint64_t base_ps;
    uint32_t sysclk_hz;
    uint64_t next_event_ps; /* the earliest next_event() of the blocks */

    /* The code hook's thresholds: at slow_at it looks at the stops below. */
    uint64_t slow_at;
    uint64_t event_insns;    /* instructions at next_event_ps */
    uint64_t deadline_insns; /* instructions at deadline_ps */
    uint64_t deadline_ps;
    bool stop_now;            /* take a decision at the next instruction boundary */
    bool poll_masks;          /* an enabled interrupt waits for PRIMASK/BASEPRI/FAULTMASK */
    uint32_t masks_seen;      /* the masks when polling began */
    bool masks_maybe_written; /* the instruction just run was an MSR or a CPS */
    bool core_stopped;        /* the code hook stopped Unicorn (not WFI) */
    unsigned trap_mask;       /* CORE_TRAP_*: instructions the code hook decodes */
    uint8_t *trap_map;        /* per flash halfword: the CORE_TRAP_* an instruction there may be */
    bool running;
    unsigned wake_mask;
    bool sleeping; /* in WFI */

    /* A debugger-style call in progress (f407emu_call). */
    bool in_call;
    bool call_returned;
    uint64_t call_insns, call_max;

    bool failed;
    char error[512];

    /* Requests from the chip and from hooks, handled at a boundary. */
    bool reset_request;
    uint32_t reset_csr;
    struct core_fault fault;
    /** The register access in progress, for a chip's failure message. */
    struct core_access {
        bool valid, write;
        uint32_t addr, value;
    } access;
    uint32_t *profile; /**< f407emu_profile(): instructions executed per flash halfword */
    bool tick_done;
    bool tick_entered; /**< the watched exception was entered since the last check */

    /* NVIC */
    uint32_t irq_enabled[CORE_IRQ_WORDS];
    uint32_t irq_pending[CORE_IRQ_WORDS];
    uint32_t irq_active[CORE_IRQ_WORDS];
    uint32_t irq_level[CORE_IRQ_WORDS];
    uint32_t irq_blocked[CORE_IRQ_WORDS];
    uint8_t irq_prio[CORE_NUM_IRQS + 2u];

    /* System exceptions 1..15: pending and active. */
    uint16_t sys_pending;
    uint16_t sys_active;
    /* The active exceptions in the order they were taken (returns are LIFO). */
    unsigned active_stack[CORE_NUM_EXC];
    unsigned active_depth;
    uint64_t entry_insns[CORE_NUM_EXC];

    /* SCB and FPU */
    uint32_t actlr, vtor, prigroup, scr, ccr, shcsr_ena, cfsr, hfsr, mmfar, bfar, afsr;
    uint8_t shpr[12];
    uint32_t cpacr, fpccr, fpcar, fpdscr, demcr;
    uint32_t systick_ctrl, systick_load, systick_val;

    /* MPU */
    uint32_t mpu_ctrl, mpu_rnr;
    uint32_t mpu_rbar[8], mpu_rasr[8];
    bool mpu_applied_on;   /* the protections Unicorn has reflect an enabled MPU */
    bool mpu_dirty;        /* the regions changed since page_prot_on was computed */
    uint8_t *page_prot;    /* per CORE_PAGE_SIZE page of the RAM-like map: the UC_PROT_* set */
    uint8_t *page_prot_on; /* the same with the MPU on */

    /* DWT */
    uint32_t dwt_ctrl;
    uint32_t dwt_cyccnt_base;
    uint64_t dwt_cyccnt_since; /* insns when CYCCNT last started counting */
    bool dwt_counting;
    uint32_t dwt_comp[4], dwt_mask[4], dwt_function[4];

    /* Exceptions the harness watches. */
    unsigned watch_exc;
    uint32_t irq_insns_last;
    bool debug_halted;
    uint32_t resets;
    uint32_t last_reset_cause;

    /* f407emu_pin_at(): a pin driven at an instruction, one shot. */
    struct core_pin_at {
        bool armed, entered, fired;
        uint32_t pc, after, count;
        char port;
        unsigned pin;
        bool level;
        uint64_t fired_ps;
    } pin_at;

    /* USART3's transmitted bytes, taken from the chip at each event. */
    uint8_t *tx_buf;
    size_t tx_head, tx_len;
    bool tx_new;
};

#define CORE_TRAP_FP  (1u << 0) /* FP instruction before CPACR enables CP10/CP11 */
#define CORE_TRAP_DIV (1u << 1) /* SDIV/UDIV with CCR.DIV_0_TRP */

/** Create Unicorn, the memory and the chip; @return false with @p err set. */
bool core_init(struct f407emu *emu, const struct f407emu_options *opt, char *err, size_t err_len);
void core_fini(struct f407emu *emu);

/** A host pointer to @p len bytes of flash, SRAM or CCM at @p addr, or NULL. */
uint8_t *core_host_ptr(struct f407emu *emu, uint32_t addr, size_t len);

/** Power-on (@p power) or system reset: chip, SCS, CPU from the vector table. */
void core_reset(struct f407emu *emu, bool power, uint32_t csr_flags);

/** Model time now, ps. */
uint64_t core_now_ps(const struct f407emu *emu);

/** Fail the run with a one-line message (the first one sticks). */
void core_fail(struct f407emu *emu, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/** Run to @p until_ps or a wake event (f407emu_run). */
enum f407emu_stop core_run(struct f407emu *emu, uint64_t until_ps, unsigned wake_mask);

/** Call a function as a debugger does (f407emu_call). */
bool core_call(struct f407emu *emu, uint32_t addr, const uint32_t args[4], uint32_t *ret,
               uint32_t max_insns);

/** Find the instructions that may trap in flash offsets [@p from, @p to) (after loading). */
void core_scan_flash(struct f407emu *emu, uint32_t from, uint32_t to);

/** Move the chip's transmitted bytes into the core's queue. */
void core_drain_tx(struct f407emu *emu);

/* ---- Shared inside the core (core.c) ------------------------------------ */

/** A CPU register (UC_ARM_REG_*) as Unicorn holds it. */
uint32_t core_reg_get(struct f407emu *emu, int reg);
void core_reg_set(struct f407emu *emu, int reg, uint32_t v);
/** Take a decision at the next instruction boundary (a pending change, a stop). */
void core_request_stop(struct f407emu *emu);

static inline uint32_t core_load32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static inline void core_store32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}

static inline bool core_irq_bit(const uint32_t *w, unsigned irq)
{
    return (w[irq / 32u] >> (irq % 32u) & 1u) != 0u;
}

static inline void core_irq_bit_set(uint32_t *w, unsigned irq, bool v)
{
    if (v) {
        w[irq / 32u] |= 1u << (irq % 32u);
    } else {
        w[irq / 32u] &= ~(1u << (irq % 32u));
    }
}

/* ---- The exception model (exc.c) ---------------------------------------- */

/** The pending exception the NVIC would take next (0: none), with its priority. */
unsigned exc_best_pending(const struct f407emu *emu, int *prio_out);
/** Set or clear the pending state of exception @p exc (2..15 or an IRQ's 16 + n). */
void exc_set_pending(struct f407emu *emu, unsigned exc, bool v);
/** PRIMASK (bit 0), FAULTMASK (bit 1) and BASEPRI (bits 15:8) as they are now. */
uint32_t exc_masks_now(struct f407emu *emu);
/** The group priority of the active exceptions alone (256: none active). */
int exc_active_prio(const struct f407emu *emu);
/** Exception entry to @p exc, stacking @p ret_addr as the return address (at a boundary). */
void exc_enter(struct f407emu *emu, unsigned exc, uint32_t ret_addr);
/** A synchronous fault: @p exc now, or HardFault (FORCED) if it cannot be taken; lockup fails. */
void exc_take_fault(struct f407emu *emu, unsigned exc, uint32_t cfsr, uint32_t ret_addr);
/** Exception return with EXC_RETURN @p value (from Unicorn's interrupt hook). */
void exc_return(struct f407emu *emu, uint32_t value);
/** Whether a sleeping core wakes: an exception that would preempt with PRIMASK clear. */
bool exc_wakes_from_sleep(struct f407emu *emu);
/** Take the best pending exception if it preempts; poll the masks if only they hold it off. */
void exc_take_pending(struct f407emu *emu);

/* ---- The MPU (mpu.c) -------------------------------------------------------- */

/** The UC_PROT_* rights of a privileged access at @p addr (of those in @p natural). */
uint32_t mpu_access_rights(const struct f407emu *emu, uint32_t addr, uint32_t natural);
/** Give Unicorn the page protections of the present MPU state. */
void mpu_apply(struct f407emu *emu);

/* ---- The System Control Space and DWT (scs.c) --------------------------- */

/** A read of @p size bytes at @p addr in the SCS or DWT. @return false: no such register. */
bool scs_space_read(struct f407emu *emu, uint32_t addr, unsigned size, uint32_t *v);
/** A write, likewise. */
bool scs_space_write(struct f407emu *emu, uint32_t addr, unsigned size, uint32_t v);
/** The instructions the code hook traps follow CPACR and CCR.DIV_0_TRP. */
void scs_fp_trap_update(struct f407emu *emu);

#endif /* OMNICASTER_F407EMU_CORE_H */

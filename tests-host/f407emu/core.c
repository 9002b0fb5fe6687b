/*
 * The core of the F407 emulator: Cortex-M4 on Unicorn, with the exception
 * model of ARMv7-M (B1.5) written here, because Unicorn has none.
 *
 * Execution runs in bursts of uc_emu_start(). A code hook counts every
 * instruction (model time = instructions x SYSCLK period) and stops the burst
 * at the next decision point: a block's next event, the deadline, or a
 * change that may make an exception takeable. Every change of control flow
 * (exception entry, fault, reset) is made between bursts, at an instruction
 * boundary; only exception return is made in Unicorn's interrupt hook, which
 * runs between translation blocks. Unicorn reports a branch to an EXC_RETURN
 * value as its internal "exception exit", which is where the return is done.
 * The exception model itself is exc.c, the MPU mpu.c, the registers of the
 * System Control Space and DWT scs.c; this file has Unicorn, the memory
 * map, model time, the hooks, the bus the chip sees and the run loop.
 *
 * Measured on this machine (Unicorn 2.0.1, a loop of loads, stores and FP):
 * no hook 178 M instructions/s, a block hook 192, a code hook 149, a block
 * hook with memory hooks on the peripheral space 145. The code hook is the
 * one that is both exact (an interrupt at any instruction, the PC of every
 * peripheral access) and about as fast as the exact alternatives. With it the
 * firmware's 61 s run (its 1 kHz tick on the test stub's registers: 106.5 M
 * instructions) takes 1.8 s of CPU, 58 M instructions/s; Unicorn's soft
 * float and the peripheral accesses take most of the difference.
 */
#include "core.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Unicorn's internal exception numbers (QEMU's EXCP_*), seen in the INTR hook. */
#define UCX_UDEF           1u
#define UCX_SWI            2u
#define UCX_PREFETCH_ABORT 3u
#define UCX_DATA_ABORT     4u
#define UCX_BKPT           7u
#define UCX_EXCEPTION_EXIT 8u
#define UCX_NOCP           17u
#define UCX_INVSTATE       18u

/* f407emu_call's return address: in the EXC_RETURN range Unicorn reports, but
 * none of the six values an exception returns with. */
#define CALL_RETURN_MAGIC 0xFF00CA11u

uint32_t core_reg_get(struct f407emu *emu, int reg)
{
    uint32_t v = 0;
    uc_reg_read(emu->uc, reg, &v);
    return v;
}

void core_reg_set(struct f407emu *emu, int reg, uint32_t v)
{
    uc_reg_write(emu->uc, reg, &v);
}

/* ---- Failure ----------------------------------------------------------- */

void core_fail(struct f407emu *emu, const char *fmt, ...)
{
    if (emu->failed) {
        return;
    }
    emu->failed = true;
    int n = snprintf(emu->error, sizeof emu->error, "f407emu: ");
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(emu->error + n, sizeof emu->error - (size_t)n, fmt, ap);
    va_end(ap);
    emu->stop_now = true;
    emu->slow_at = 0;
    if (emu->running) {
        uc_emu_stop(emu->uc);
    }
}

static const char *addr_name(uint32_t addr, char *buf, size_t len)
{
    const char *name = emu_svd_name(addr, buf, len);
    return name != NULL ? name : "no peripheral";
}

/* ---- Memory ------------------------------------------------------------ */

uint8_t *core_host_ptr(struct f407emu *emu, uint32_t addr, size_t len)
{
    struct {
        uint32_t base, size;
        uint8_t *mem;
    } map[] = {
        {CORE_FLASH_BASE, CORE_FLASH_SIZE, emu->flash},
        {0u, CORE_FLASH_SIZE, emu->flash}, /* the boot alias */
        {CORE_SRAM_BASE, CORE_SRAM_SIZE, emu->sram},
        {CORE_CCM_BASE, CORE_CCM_SIZE, emu->ccm},
    };
    for (size_t i = 0; i < sizeof map / sizeof map[0]; i++) {
        uint32_t off = addr - map[i].base;
        if (addr >= map[i].base && off < map[i].size && len <= map[i].size - off) {
            return map[i].mem + off;
        }
    }
    return NULL;
}

static bool halfword_at(struct f407emu *emu, uint32_t addr, uint16_t *hw)
{
    /* Code runs from flash: that one first, as the code hook decodes there. */
    const uint8_t *p = addr - CORE_FLASH_BASE < CORE_FLASH_SIZE - 1u
                           ? emu->flash + (addr - CORE_FLASH_BASE)
                           : core_host_ptr(emu, addr, 2);
    if (p == NULL) {
        return false;
    }
    *hw = (uint16_t)(p[0] | p[1] << 8);
    return true;
}

/* The RAM-like map the MPU model protects, page by page. */
const struct core_ram core_ram_map[CORE_RAM_REGIONS] = {
    {0u, CORE_FLASH_SIZE, UC_PROT_READ | UC_PROT_EXEC},
    {CORE_FLASH_BASE, CORE_FLASH_SIZE, UC_PROT_READ | UC_PROT_EXEC},
    {CORE_CCM_BASE, CORE_CCM_SIZE, UC_PROT_READ | UC_PROT_WRITE},
    {CORE_SRAM_BASE, CORE_SRAM_SIZE, UC_PROT_ALL},
};

/* ---- Model time -------------------------------------------------------- */

uint64_t core_now_ps(const struct f407emu *emu)
{
    unsigned __int128 d = (unsigned __int128)(emu->insns - emu->base_insns) * F407EMU_PS_PER_S;
    return emu->base_ps + (uint64_t)(d / emu->sysclk_hz);
}

/* The instruction count at which model time reaches @p ps (the first one at or after). */
static uint64_t insns_at(const struct f407emu *emu, uint64_t ps)
{
    if (ps == UINT64_MAX) {
        return UINT64_MAX;
    }
    uint64_t now = core_now_ps(emu);
    if (ps <= now) {
        return emu->insns;
    }
    unsigned __int128 cycles =
        ((unsigned __int128)(ps - emu->base_ps) * emu->sysclk_hz + F407EMU_PS_PER_S - 1u) /
        F407EMU_PS_PER_S;
    return emu->base_insns + (uint64_t)cycles;
}

/* The clock tree may have changed (a write to RCC): time so far at the old
 * SYSCLK, from now at the new one. */
static void clocks_update(struct f407emu *emu)
{
    struct emu_clocks clk;
    emu_chip_clocks(emu->chip, &clk);
    uint32_t hz = clk.sysclk_hz != 0u ? clk.sysclk_hz : 16000000u;
    if (hz != emu->sysclk_hz) {
        emu->base_ps = core_now_ps(emu);
        emu->base_insns = emu->insns;
        emu->sysclk_hz = hz;
    }
}

static void schedule(struct f407emu *emu)
{
    uint64_t next = UINT64_MAX;
    for (size_t i = 0; i < emu->nblocks; i++) {
        if (emu->blocks[i].next_event != NULL) {
            uint64_t t = emu->blocks[i].next_event(emu->blocks[i].state);
            next = t < next ? t : next;
        }
    }
    emu->next_event_ps = next;
    emu->event_insns = insns_at(emu, next);
    emu->deadline_insns = insns_at(emu, emu->deadline_ps);
    uint64_t at = emu->event_insns < emu->deadline_insns ? emu->event_insns : emu->deadline_insns;
    if (emu->stop_now || emu->poll_masks) {
        at = emu->insns;
    }
    emu->slow_at = at;
}

/* After every block advanced to now, none may still have an event at or before now. */
static void check_progress(struct f407emu *emu)
{
    uint64_t now = core_now_ps(emu);
    for (size_t i = 0; i < emu->nblocks; i++) {
        if (emu->blocks[i].next_event != NULL &&
            emu->blocks[i].next_event(emu->blocks[i].state) <= now) {
            core_fail(emu, "%s: its next event (%llu ps) is not after now (%llu ps)",
                      emu->blocks[i].name,
                      (unsigned long long)emu->blocks[i].next_event(emu->blocks[i].state),
                      (unsigned long long)now);
            return;
        }
    }
}

void core_request_stop(struct f407emu *emu)
{
    emu->stop_now = true;
    emu->slow_at = 0;
}

static void advance_all(struct f407emu *emu)
{
    uint64_t now = core_now_ps(emu);
    for (size_t i = 0; i < emu->nblocks; i++) {
        if (emu->blocks[i].advance != NULL) {
            emu->blocks[i].advance(emu->blocks[i].state, now);
        }
    }
    core_drain_tx(emu);
    check_progress(emu);
}

void core_drain_tx(struct f407emu *emu)
{
    uint8_t buf[256];
    size_t n;
    while ((n = emu_chip_uart_recv(emu->chip, buf, sizeof buf)) > 0u) {
        for (size_t i = 0; i < n; i++) {
            if (emu->tx_len == CORE_TX_CAP) { /* the harness does not read: keep the newest */
                emu->tx_head = (emu->tx_head + 1u) % CORE_TX_CAP;
                emu->tx_len--;
            }
            emu->tx_buf[(emu->tx_head + emu->tx_len) % CORE_TX_CAP] = buf[i];
            emu->tx_len++;
        }
        emu->tx_new = true;
    }
}

/* ---- Peripheral dispatch ---------------------------------------------- */

static struct emu_periph *find_block(struct f407emu *emu, uint32_t addr)
{
    if (emu->nblocks == 0u) {
        return NULL;
    }
    struct emu_periph *b = &emu->blocks[emu->last_block];
    if (addr - b->base < b->size && addr >= b->base) {
        return b;
    }
    for (size_t i = 0; i < emu->nblocks; i++) {
        b = &emu->blocks[i];
        if (addr >= b->base && addr - b->base < b->size) {
            emu->last_block = i;
            return b;
        }
    }
    return NULL;
}

static uint32_t pc_now(struct f407emu *emu)
{
    return core_reg_get(emu, UC_ARM_REG_PC);
}

static void fail_access(struct f407emu *emu, bool write, uint32_t addr, unsigned size, uint32_t v,
                        const char *why)
{
    char name[64];
    if (write) {
        core_fail(emu, "write 0x%08x to 0x%08x (%s) at pc 0x%08x: %s", v, addr,
                  addr_name(addr, name, sizeof name), pc_now(emu), why);
    } else {
        core_fail(emu, "read of %u bytes at 0x%08x (%s) at pc 0x%08x: %s", size, addr,
                  addr_name(addr, name, sizeof name), pc_now(emu), why);
    }
}

static uint64_t mmio_read(uc_engine *uc, uint64_t offset, unsigned size, void *user)
{
    (void)uc;
    struct core_mmio *m = user;
    struct f407emu *emu = m->emu;
    uint32_t addr = m->base + (uint32_t)offset;
    uint32_t v = 0;
    if (emu->failed) {
        return 0;
    }
    struct emu_periph *b = find_block(emu, addr);
    bool ok;
    if (b != NULL) {
        if (b->advance != NULL) {
            b->advance(b->state, core_now_ps(emu));
        }
        emu->access = (struct core_access){true, false, addr, 0u};
        ok = b->read != NULL && b->read(b->state, addr - b->base, size, &v);
        emu->access.valid = false;
    } else {
        ok = scs_space_read(emu, addr, size, &v);
    }
    if (!ok) {
        fail_access(emu, false, addr, size, 0, "no such register");
        return 0;
    }
    if (emu->trace_access) {
        char name[64];
        fprintf(stderr, "f407emu: %12llu ps pc 0x%08x read  0x%08x %-20s = 0x%08x\n",
                (unsigned long long)core_now_ps(emu), pc_now(emu), addr,
                addr_name(addr, name, sizeof name), v);
    }
    return v;
}

static void mmio_write(uc_engine *uc, uint64_t offset, unsigned size, uint64_t value, void *user)
{
    (void)uc;
    struct core_mmio *m = user;
    struct f407emu *emu = m->emu;
    uint32_t addr = m->base + (uint32_t)offset;
    uint32_t v = (uint32_t)value;
    if (emu->failed) {
        return;
    }
    if (emu->trace_access) {
        char name[64];
        fprintf(stderr, "f407emu: %12llu ps pc 0x%08x write 0x%08x %-20s = 0x%08x\n",
                (unsigned long long)core_now_ps(emu), pc_now(emu), addr,
                addr_name(addr, name, sizeof name), v);
    }
    struct emu_periph *b = find_block(emu, addr);
    bool ok;
    if (b != NULL) {
        if (b->advance != NULL) {
            b->advance(b->state, core_now_ps(emu));
        }
        emu->access = (struct core_access){true, true, addr, v};
        ok = b->write != NULL && b->write(b->state, addr - b->base, size, v);
        emu->access.valid = false;
        if (ok) {
            clocks_update(emu);
            schedule(emu);
        }
    } else {
        ok = scs_space_write(emu, addr, size, v);
    }
    if (!ok) {
        fail_access(emu, true, addr, size, v, "no such register");
    }
}

/* ---- Hooks -------------------------------------------------------------- */

/* Inside an IT block Unicorn defers a stop to the end of the block (the
 * instruction the hook stopped at runs all the same), so the core never stops
 * there: it looks back for an IT instruction among the four 32-bit
 * instructions a block may hold, and waits. A data word that looks like one
 * costs a delay of a few instructions, no more. */
static bool maybe_in_it_block(struct f407emu *emu, uint32_t addr)
{
    for (uint32_t k = 1u; k <= 8u; k++) {
        uint16_t hw;
        if (halfword_at(emu, addr - 2u * k, &hw) && (hw & 0xFF00u) == 0xBF00u &&
            (hw & 0x000Fu) != 0u) {
            return true;
        }
    }
    return false;
}

/* MSR or CPS at @p addr; anything outside flash may be one. */
static bool may_write_masks(struct f407emu *emu, uint32_t addr)
{
    uint16_t hw;
    if (!halfword_at(emu, addr, &hw)) {
        return true;
    }
    return (hw & 0xFFF0u) == 0xF380u || (hw & 0xFFECu) == 0xB660u;
}

/* The code hook found a reason to stop at @p addr. @return true if it stopped. */
static bool slow_path(struct f407emu *emu, uint32_t addr)
{
    bool stop =
        emu->stop_now || emu->insns >= emu->event_insns || emu->insns >= emu->deadline_insns;
    if (!stop && emu->poll_masks) {
        /* Only MSR and CPS change the masks (MSR is no bus access): read them
         * after one of those ran, and look again at the next instruction. */
        stop = emu->masks_maybe_written && exc_masks_now(emu) != emu->masks_seen;
        emu->masks_maybe_written = may_write_masks(emu, addr);
        if (!stop) {
            return false;
        }
    }
    if (!stop) {
        emu->slow_at =
            emu->event_insns < emu->deadline_insns ? emu->event_insns : emu->deadline_insns;
        return false;
    }
    if (maybe_in_it_block(emu, addr)) {
        return false;
    }
    emu->core_stopped = true;
    emu->slow_at = UINT64_MAX;
    uc_emu_stop(emu->uc);
    return true;
}

static unsigned trap_kind(uint16_t hw1, uint16_t hw2)
{
    unsigned kind = 0;
    /* Coprocessor space with CP10/CP11: every FPU instruction. */
    if ((hw1 & 0xEC00u) == 0xEC00u && (hw2 & 0x0E00u) == 0x0A00u) {
        kind |= CORE_TRAP_FP;
    }
    /* SDIV/UDIV. */
    if ((hw1 & 0xFFD0u) == 0xFB90u && (hw2 & 0xF0F0u) == 0xF0F0u) {
        kind |= CORE_TRAP_DIV;
    }
    return kind;
}

void core_scan_flash(struct f407emu *emu, uint32_t from, uint32_t to)
{
    /* Every halfword position, as the decoder cannot know where data sits:
     * a false candidate costs one decode when it runs, no more. */
    for (uint32_t off = from & ~1u; off + 2u < to && off + 2u < CORE_FLASH_SIZE; off += 2u) {
        uint16_t hw1 = (uint16_t)(emu->flash[off] | emu->flash[off + 1u] << 8);
        uint16_t hw2 = (uint16_t)(emu->flash[off + 2u] | emu->flash[off + 3u] << 8);
        emu->trap_map[off / 2u] = (uint8_t)trap_kind(hw1, hw2);
    }
}

/* @return true if the instruction at @p addr traps instead of executing. */
static bool insn_traps(struct f407emu *emu, uint32_t addr, uint32_t size)
{
    if (size != 4u) {
        return false;
    }
    uint32_t off = addr >= CORE_FLASH_BASE ? addr - CORE_FLASH_BASE : addr;
    if (off < CORE_FLASH_SIZE && (emu->trap_map[off / 2u] & emu->trap_mask) == 0u) {
        return false;
    }
    uint16_t hw1, hw2;
    if (!halfword_at(emu, addr, &hw1) || !halfword_at(emu, addr + 2u, &hw2)) {
        return false;
    }
    unsigned kind = trap_kind(hw1, hw2) & emu->trap_mask;
    if ((kind & CORE_TRAP_FP) != 0u) {
        core_fail(emu,
                  "FPU instruction 0x%04x%04x at pc 0x%08x before CPACR enables CP10/CP11 "
                  "(CPACR 0x%08x)",
                  hw1, hw2, addr, emu->cpacr);
        return true;
    }
    if ((kind & CORE_TRAP_DIV) != 0u) { /* divide by zero traps with CCR.DIV_0_TRP */
        uint32_t rm;
        unsigned m = hw2 & 0xFu;
        if (m < 13u) {
            rm = core_reg_get(emu, UC_ARM_REG_R0 + (int)(m));
        } else {
            rm = 1u; /* SP/PC as divisor: unpredictable, never emitted */
        }
        if (rm == 0u) {
            emu->fault = (struct core_fault){
                .pending = true, .exc = EXC_USAGEFAULT, .cfsr = CFSR_DIVBYZERO, .ret_addr = addr};
            emu->core_stopped = true;
            uc_emu_stop(emu->uc);
            return true;
        }
    }
    return false;
}

/* A fault or an exception inside f407emu_call: the call did not return. */
static void call_abort(struct f407emu *emu)
{
    emu->call_returned = false;
    uc_emu_stop(emu->uc);
}

/* f407emu_pin_at(): counting from the entry at its PC, drive the pin before
 * the instruction it names, then stop the core so that the NVIC sees the
 * edge there (the instruction runs after whatever it pends). */
static bool pin_at_step(struct f407emu *emu, uint32_t addr)
{
    struct core_pin_at *p = &emu->pin_at;
    if (!p->entered) {
        if ((addr | 1u) != (p->pc | 1u)) {
            return false;
        }
        p->entered = true;
    }
    if (p->count++ < p->after) {
        return false;
    }
    p->armed = false;
    p->fired = true;
    p->fired_ps = core_now_ps(emu);
    emu_chip_pin_set(emu->chip, p->port, p->pin, p->level);
    core_request_stop(emu);
    return slow_path(emu, addr);
}

static void on_code(uc_engine *uc, uint64_t address, uint32_t size, void *user)
{
    (void)uc;
    struct f407emu *emu = user;
    if (emu->in_call) {
        if (emu->call_insns >= emu->call_max) {
            uc_emu_stop(emu->uc);
            return;
        }
        if (emu->trap_mask != 0u && insn_traps(emu, (uint32_t)address, size)) {
            return;
        }
        emu->call_insns++;
        return;
    }
    if (emu->insns >= emu->slow_at && slow_path(emu, (uint32_t)address)) {
        return;
    }
    if (emu->pin_at.armed && pin_at_step(emu, (uint32_t)address)) {
        return;
    }
    if (emu->trap_mask != 0u && insn_traps(emu, (uint32_t)address, size)) {
        return;
    }
    emu->insns++;
    if (emu->profile != NULL && address - 0x08000000u < 0x100000u) {
        emu->profile[(address - 0x08000000u) >> 1]++;
    }
}

static void on_intr(uc_engine *uc, uint32_t intno, void *user)
{
    (void)uc;
    struct f407emu *emu = user;
    uint32_t pc = core_reg_get(emu, UC_ARM_REG_PC);
    if (intno == UCX_EXCEPTION_EXIT) {
        if (emu->in_call && (pc | 1u) == CALL_RETURN_MAGIC) {
            emu->call_returned = true;
            uc_emu_stop(emu->uc);
            return;
        }
        if (emu->in_call) {
            call_abort(emu);
            return;
        }
        exc_return(emu, pc | 1u);
        return;
    }
    struct core_fault f = {.pending = true, .exc = EXC_USAGEFAULT, .ret_addr = pc};
    switch (intno) {
    case UCX_UDEF:
        f.cfsr = CFSR_UNDEFINSTR;
        break;
    case UCX_NOCP:
        f.cfsr = CFSR_NOCP;
        break;
    case UCX_INVSTATE:
        f.cfsr = CFSR_INVSTATE;
        break;
    case UCX_DATA_ABORT: /* an unaligned LDM/STM/LDRD/STRD, the only data abort Unicorn raises here
                          */
        f.cfsr = CFSR_UNALIGNED;
        break;
    case UCX_SWI:
        f.exc = EXC_SVCALL;
        break;
    case UCX_BKPT:
        core_fail(emu, "BKPT at pc 0x%08x (no debugger)", pc);
        return;
    default:
        core_fail(emu, "Unicorn exception %u at pc 0x%08x", intno, pc);
        return;
    }
    if (emu->in_call) {
        call_abort(emu);
        return;
    }
    emu->fault = f;
    emu->core_stopped = true;
    uc_emu_stop(emu->uc);
}

/* Unicorn reports an undefined instruction, and a branch that clears the
 * Thumb bit, here rather than in the interrupt hook. */
static bool on_insn_invalid(uc_engine *uc, void *user)
{
    (void)uc;
    struct f407emu *emu = user;
    uint32_t pc = core_reg_get(emu, UC_ARM_REG_PC);
    if (emu->in_call) {
        call_abort(emu);
        return true;
    }
    uint16_t hint = 0;
    if (halfword_at(emu, pc - 2u, &hint) && (hint == 0xBF10u || hint == 0xBF20u)) {
        /* YIELD and WFE stop Unicorn too: hints, executed as NOPs here. */
        emu->core_stopped = true;
        return true;
    }
    bool thumb = (core_reg_get(emu, UC_ARM_REG_XPSR) & XPSR_T) != 0u;
    emu->fault = (struct core_fault){.pending = true,
                                     .exc = EXC_USAGEFAULT,
                                     .cfsr = thumb ? CFSR_UNDEFINSTR : CFSR_INVSTATE,
                                     .ret_addr = pc};
    emu->core_stopped = true;
    return true;
}

static bool on_prot(uc_engine *uc, uc_mem_type type, uint64_t address, int size, int64_t value,
                    void *user)
{
    (void)uc;
    struct f407emu *emu = user;
    uint32_t addr = (uint32_t)address;
    uint32_t pc = core_reg_get(emu, UC_ARM_REG_PC);
    bool in_flash = addr < CORE_FLASH_SIZE ||
                    (addr >= CORE_FLASH_BASE && addr - CORE_FLASH_BASE < CORE_FLASH_SIZE);
    if (type == UC_MEM_WRITE_PROT && in_flash &&
        (mpu_access_rights(emu, addr, UC_PROT_READ) & UC_PROT_READ) != 0u) {
        core_fail(emu,
                  "write 0x%08x to flash at 0x%08x at pc 0x%08x: flash is programmed through the "
                  "FLASH interface",
                  (uint32_t)value, addr, pc);
        return false;
    }
    if (emu->in_call) {
        call_abort(emu);
        return false;
    }
    (void)size;
    if (type == UC_MEM_FETCH_PROT) {
        emu->fault = (struct core_fault){
            .pending = true, .exc = EXC_MEMMANAGE, .cfsr = CFSR_IACCVIOL, .use_pc = true};
    } else {
        emu->fault = (struct core_fault){.pending = true,
                                         .exc = EXC_MEMMANAGE,
                                         .cfsr = CFSR_DACCVIOL | CFSR_MMARVALID,
                                         .mmfar = addr,
                                         .use_pc = true};
    }
    return false;
}

static bool on_unmapped(uc_engine *uc, uc_mem_type type, uint64_t address, int size, int64_t value,
                        void *user)
{
    (void)uc;
    struct f407emu *emu = user;
    uint32_t addr = (uint32_t)address;
    if (type == UC_MEM_FETCH_UNMAPPED) {
        core_fail(emu, "instruction fetch at 0x%08x: no memory there", addr);
    } else {
        fail_access(emu, type == UC_MEM_WRITE_UNMAPPED, addr, (unsigned)size, (uint32_t)value,
                    "no such address");
    }
    return false;
}

/* ---- The bus the chip's blocks see ------------------------------------- */

static void bus_irq_line(void *core, unsigned irq, bool level)
{
    struct f407emu *emu = core;
    if (irq >= CORE_NUM_IRQS) {
        core_fail(emu, "IRQ line %u does not exist on the STM32F407", irq);
        return;
    }
    if (core_irq_bit(emu->irq_level, irq) != level) {
        core_irq_bit_set(emu->irq_level, irq, level);
        if (level) {
            core_irq_bit_set(emu->irq_pending, irq, true);
            core_request_stop(emu);
        }
    }
}

static void bus_request_reset(void *core, uint32_t csr_flag)
{
    struct f407emu *emu = core;
    emu->reset_request = true;
    emu->reset_csr |= csr_flag;
    core_request_stop(emu);
}

static bool bus_dma_write(void *core, uint32_t addr, const void *data, size_t len)
{
    struct f407emu *emu = core;
    if (addr < CORE_SRAM_BASE || addr - CORE_SRAM_BASE > CORE_SRAM_SIZE ||
        len > CORE_SRAM_SIZE - (addr - CORE_SRAM_BASE)) {
        return false;
    }
    memcpy(emu->sram + (addr - CORE_SRAM_BASE), data, len);
    return true;
}

static bool bus_dma_read(void *core, uint32_t addr, void *out, size_t len)
{
    struct f407emu *emu = core;
    if (addr < CORE_SRAM_BASE || addr - CORE_SRAM_BASE > CORE_SRAM_SIZE ||
        len > CORE_SRAM_SIZE - (addr - CORE_SRAM_BASE)) {
        return false;
    }
    memcpy(out, emu->sram + (addr - CORE_SRAM_BASE), len);
    return true;
}

static uint64_t bus_now_ps(void *core)
{
    return core_now_ps(core);
}

static void bus_fail(void *core, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void bus_fail(void *core, const char *fmt, ...)
{
    char msg[400];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    struct f407emu *emu = core;
    if (emu->access.valid) {
        /* Found in a register access: name the access and the instruction too. */
        if (emu->access.write) {
            core_fail(emu, "%s: write 0x%08x to 0x%08x at pc 0x%08x", msg, emu->access.value,
                      emu->access.addr, pc_now(emu));
        } else {
            core_fail(emu, "%s: read of 0x%08x at pc 0x%08x", msg, emu->access.addr, pc_now(emu));
        }
        return;
    }
    core_fail(emu, "%s", msg);
}

static bool bus_debug_halted(void *core)
{
    return ((struct f407emu *)core)->debug_halted;
}

static bool bus_in_fault_handler(void *core)
{
    const uint32_t ipsr = core_reg_get(core, UC_ARM_REG_IPSR) & 0x1FFu;
    return ipsr >= 2u && ipsr <= 6u;
}

/* ---- Setup and reset ---------------------------------------------------- */

bool core_init(struct f407emu *emu, const struct f407emu_options *opt, char *err, size_t err_len)
{
    emu->sysclk_hz = 16000000u;
    emu->trace_access = opt->trace_access;
    emu->flash = malloc(CORE_FLASH_SIZE);
    emu->sram = malloc(CORE_SRAM_SIZE);
    emu->ccm = malloc(CORE_CCM_SIZE);
    emu->page_prot = malloc(CORE_RAM_PAGES);
    emu->page_prot_on = malloc(CORE_RAM_PAGES);
    emu->trap_map = calloc(CORE_FLASH_SIZE / 2u, 1);
    emu->tx_buf = malloc(CORE_TX_CAP);
    if (emu->flash == NULL || emu->sram == NULL || emu->ccm == NULL || emu->page_prot == NULL ||
        emu->page_prot_on == NULL || emu->tx_buf == NULL || emu->trap_map == NULL) {
        snprintf(err, err_len, "f407emu: out of memory");
        return false;
    }
    memset(emu->flash, 0xFF, CORE_FLASH_SIZE); /* erased flash */
    uc_err e = uc_open(UC_ARCH_ARM, UC_MODE_THUMB | UC_MODE_MCLASS, &emu->uc);
    if (e == UC_ERR_OK) {
        e = uc_ctl_set_cpu_model(emu->uc, UC_CPU_ARM_CORTEX_M4);
    }
    size_t page = 0;
    for (size_t m = 0; m < CORE_RAM_REGIONS && e == UC_ERR_OK; m++) {
        uint8_t *mem = core_host_ptr(emu, core_ram_map[m].base, core_ram_map[m].size);
        e = uc_mem_map_ptr(emu->uc, core_ram_map[m].base, core_ram_map[m].size,
                           core_ram_map[m].prot, mem);
        memset(emu->page_prot + page, (int)core_ram_map[m].prot,
               core_ram_map[m].size / CORE_PAGE_SIZE);
        page += core_ram_map[m].size / CORE_PAGE_SIZE;
    }
    /* The peripheral buses and the PPB, decoded register by register in the hooks. */
    static const struct {
        uint32_t base, size;
    } io[CORE_MAX_MMIO] = {
        {0x40000000u, 0x00080000u}, /* APB1, APB2, AHB1 */
        {0x50000000u, 0x00061000u}, /* AHB2 */
        {0xA0000000u, 0x00001000u}, /* FSMC control */
        {0xE0000000u, 0x00100000u}, /* PPB */
    };
    for (size_t i = 0; i < CORE_MAX_MMIO && e == UC_ERR_OK; i++) {
        emu->mmio[i] = (struct core_mmio){emu, io[i].base};
        e = uc_mmio_map(emu->uc, io[i].base, io[i].size, mmio_read, &emu->mmio[i], mmio_write,
                        &emu->mmio[i]);
    }
    if (e == UC_ERR_OK) {
        e = uc_hook_add(emu->uc, &emu->hook_code, UC_HOOK_CODE, (void *)on_code, emu, 1, 0);
    }
    if (e == UC_ERR_OK) {
        e = uc_hook_add(emu->uc, &emu->hook_intr, UC_HOOK_INTR, (void *)on_intr, emu, 1, 0);
    }
    if (e == UC_ERR_OK) {
        e = uc_hook_add(emu->uc, &emu->hook_invalid, UC_HOOK_INSN_INVALID, (void *)on_insn_invalid,
                        emu, 1, 0);
    }
    if (e == UC_ERR_OK) {
        e = uc_hook_add(emu->uc, &emu->hook_prot, UC_HOOK_MEM_PROT, (void *)on_prot, emu, 1, 0);
    }
    if (e == UC_ERR_OK) {
        e = uc_hook_add(emu->uc, &emu->hook_unmapped, UC_HOOK_MEM_UNMAPPED, (void *)on_unmapped,
                        emu, 1, 0);
    }
    if (e == UC_ERR_OK) {
        e = uc_context_alloc(emu->uc, &emu->reset_ctx);
    }
    if (e == UC_ERR_OK) {
        e = uc_context_save(emu->uc, emu->reset_ctx);
    }
    if (e != UC_ERR_OK) {
        snprintf(err, err_len, "f407emu: Unicorn: %s", uc_strerror(e));
        return false;
    }
    emu->bus = (struct emu_bus){
        .core = emu,
        .irq_line = bus_irq_line,
        .request_reset = bus_request_reset,
        .dma_write = bus_dma_write,
        .dma_read = bus_dma_read,
        .now_ps = bus_now_ps,
        .fail = bus_fail,
        .debug_halted = bus_debug_halted,
        .in_fault_handler = bus_in_fault_handler,
    };
    emu->chip = emu_chip_create(&emu->bus, opt);
    if (emu->chip == NULL) {
        snprintf(err, err_len, "f407emu: the chip model could not be created");
        return false;
    }
    emu_chip_blocks(emu->chip, &emu->blocks, &emu->nblocks);
    /* Every block must sit in a window Unicorn hands to the core, and in no other block. */
    for (size_t b = 0; b < emu->nblocks; b++) {
        const struct emu_periph *blk = &emu->blocks[b];
        bool inside = false;
        for (size_t i = 0; i < CORE_MAX_MMIO; i++) {
            inside |= blk->base >= io[i].base && blk->size <= io[i].size &&
                      blk->base - io[i].base <= io[i].size - blk->size;
        }
        for (size_t o = 0; o < b; o++) {
            const struct emu_periph *other = &emu->blocks[o];
            inside &=
                blk->base >= other->base + other->size || other->base >= blk->base + blk->size;
        }
        if (!inside) {
            snprintf(err, err_len,
                     "f407emu: block %s at 0x%08x (%u bytes) is outside the peripheral windows "
                     "or overlaps another block",
                     blk->name, blk->base, blk->size);
            return false;
        }
    }
    emu->next_event_ps = UINT64_MAX;
    emu->deadline_ps = UINT64_MAX;
    return true;
}

void core_fini(struct f407emu *emu)
{
    if (emu->chip != NULL) {
        emu_chip_destroy(emu->chip);
    }
    if (emu->reset_ctx != NULL) {
        uc_context_free(emu->reset_ctx);
    }
    if (emu->uc != NULL) {
        uc_close(emu->uc);
    }
    free(emu->flash);
    free(emu->sram);
    free(emu->ccm);
    free(emu->page_prot);
    free(emu->page_prot_on);
    free(emu->trap_map);
    free(emu->tx_buf);
}

/* RAM at power-on holds no zeros: a fixed pseudo-random pattern (xorshift32),
 * so that code relying on uninitialised RAM fails the same way every run. */
static void fill_pattern(uint8_t *mem, size_t len, uint32_t seed)
{
    uint32_t x = seed;
    for (size_t i = 0; i + 4u <= len; i += 4u) {
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        core_store32(mem + i, x);
    }
}

void core_reset(struct f407emu *emu, bool power, uint32_t csr_flags)
{
    if (power) {
        core_scan_flash(emu, 0, CORE_FLASH_SIZE);
        fill_pattern(emu->sram, CORE_SRAM_SIZE, 0x2407F407u);
        fill_pattern(emu->ccm, CORE_CCM_SIZE, 0x1CC3F407u);
        csr_flags |= RCC_CSR_PORRSTF | RCC_CSR_BORRSTF | RCC_CSR_PINRSTF;
    } else {
        emu->resets++;
    }
    emu->last_reset_cause = csr_flags;
    /* The NVIC first: the chip's reset may set its lines as it starts. */
    memset(emu->irq_enabled, 0, sizeof emu->irq_enabled);
    memset(emu->irq_pending, 0, sizeof emu->irq_pending);
    memset(emu->irq_active, 0, sizeof emu->irq_active);
    memset(emu->irq_level, 0, sizeof emu->irq_level);
    emu_chip_reset(emu->chip, power, csr_flags);
    memset(emu->irq_prio, 0, sizeof emu->irq_prio);
    memset(emu->shpr, 0, sizeof emu->shpr);
    emu->sys_pending = 0;
    emu->sys_active = 0;
    emu->active_depth = 0;
    emu->actlr = emu->vtor = emu->prigroup = emu->scr = 0;
    emu->ccr = CCR_RESET_VALUE;
    emu->shcsr_ena = emu->cfsr = emu->hfsr = emu->mmfar = emu->bfar = emu->afsr = 0;
    emu->cpacr = 0;
    emu->fpccr = FPCCR_RESET;
    emu->fpcar = emu->fpdscr = emu->demcr = 0;
    emu->systick_ctrl = emu->systick_load = emu->systick_val = 0;
    emu->mpu_ctrl = emu->mpu_rnr = 0;
    memset(emu->mpu_rbar, 0, sizeof emu->mpu_rbar);
    memset(emu->mpu_rasr, 0, sizeof emu->mpu_rasr);
    emu->mpu_dirty = true;
    emu->dwt_ctrl = DWT_CTRL_RESET;
    emu->dwt_cyccnt_base = 0;
    emu->dwt_counting = false;
    memset(emu->dwt_comp, 0, sizeof emu->dwt_comp);
    memset(emu->dwt_mask, 0, sizeof emu->dwt_mask);
    memset(emu->dwt_function, 0, sizeof emu->dwt_function);
    emu->reset_request = false;
    emu->reset_csr = 0;
    emu->fault.pending = false;
    emu->sleeping = false;
    emu->poll_masks = false;
    scs_fp_trap_update(emu);
    mpu_apply(emu);

    uc_context_restore(emu->uc, emu->reset_ctx);
    /* Boot from flash at 0 (BOOT0 low): SP from word 0, PC from word 1 (B1.5.5). */
    uint32_t sp = core_load32(emu->flash), pc = core_load32(emu->flash + 4);
    core_reg_set(emu, UC_ARM_REG_MSP, sp & ~3u);
    core_reg_set(emu, UC_ARM_REG_PSP, 0);
    core_reg_set(emu, UC_ARM_REG_LR, 0xFFFFFFFFu);
    core_reg_set(emu, UC_ARM_REG_XPSR, XPSR_T);
    core_reg_set(emu, UC_ARM_REG_PC, pc | 1u);
    if ((pc & 1u) == 0u) {
        core_fail(emu, "reset vector 0x%08x is not a Thumb address", pc);
    }
    clocks_update(emu);
    core_request_stop(emu);
}

/* ---- The run loop ----------------------------------------------------- */

static bool at_wfi(struct f407emu *emu)
{
    uint32_t pc = core_reg_get(emu, UC_ARM_REG_PC);
    uint16_t hw = 0, hw1 = 0;
    bool narrow = halfword_at(emu, pc - 2u, &hw) && hw == 0xBF30u;
    bool wide = halfword_at(emu, pc - 4u, &hw1) && halfword_at(emu, pc - 2u, &hw) &&
                hw1 == 0xF3AFu && hw == 0x8003u;
    return narrow || wide;
}

enum f407emu_stop core_run(struct f407emu *emu, uint64_t until_ps, unsigned wake_mask)
{
    emu->deadline_ps = until_ps;
    emu->wake_mask = wake_mask;
    emu->tick_done = false;
    emu->tx_new = false;
    for (;;) {
        if (emu->failed) {
            return F407EMU_STOP_ERROR;
        }
        emu->stop_now = false;
        if (emu->reset_request) {
            core_reset(emu, false, emu->reset_csr);
            emu->stop_now = false;
            if ((wake_mask & F407EMU_WAKE_RESET) != 0u) {
                return F407EMU_STOP_RESET;
            }
            continue;
        }
        if (emu->fault.pending) {
            struct core_fault f = emu->fault;
            emu->fault.pending = false;
            uint32_t ret = f.use_pc ? core_reg_get(emu, UC_ARM_REG_PC) : f.ret_addr;
            if ((f.cfsr & CFSR_MMARVALID) != 0u) {
                emu->mmfar = f.mmfar;
            }
            exc_take_fault(emu, f.exc, f.cfsr, ret);
            continue;
        }
        if (core_now_ps(emu) >= emu->next_event_ps) {
            advance_all(emu);
            clocks_update(emu);
        }
        if (emu->tick_done && (wake_mask & F407EMU_WAKE_TICK_DONE) != 0u) {
            emu->tick_done = false;
            schedule(emu);
            return F407EMU_STOP_TICK_DONE;
        }
        emu->tick_done = false;
        if (emu->tx_new && (wake_mask & F407EMU_WAKE_TX) != 0u) {
            emu->tx_new = false;
            schedule(emu);
            return F407EMU_STOP_TX;
        }
        if (core_now_ps(emu) >= until_ps) {
            schedule(emu);
            return F407EMU_STOP_TIME;
        }
        if (emu->debug_halted || (emu->sleeping && !exc_wakes_from_sleep(emu))) {
            /* Nothing executes: model time moves to the next event. */
            schedule(emu);
            uint64_t to = emu->next_event_ps < until_ps ? emu->next_event_ps : until_ps;
            uint64_t now = core_now_ps(emu);
            emu->base_ps = to > now ? to : now;
            emu->base_insns = emu->insns;
            advance_all(emu);
            clocks_update(emu);
            continue;
        }
        emu->sleeping = false;
        /* Everything found at this boundary is dealt with here and now. */
        emu->stop_now = false;
        exc_take_pending(emu);
        if (emu->failed) {
            continue;
        }
        if (emu->tick_entered && (wake_mask & F407EMU_WAKE_TICK_ENTRY) != 0u) {
            emu->tick_entered = false;
            schedule(emu);
            return F407EMU_STOP_TICK_ENTRY;
        }
        emu->tick_entered = false;
        schedule(emu);
        emu->core_stopped = false;
        emu->running = true;
        uint32_t pc = core_reg_get(emu, UC_ARM_REG_PC);
        uc_err e = uc_emu_start(emu->uc, pc | 1u, 0, 0, 0);
        emu->running = false;
        if (emu->failed || emu->fault.pending) {
            continue; /* a fault the hooks found is taken at the top */
        }
        if (e != UC_ERR_OK) {
            core_fail(emu, "Unicorn: %s at pc 0x%08x", uc_strerror(e), pc_now(emu));
            continue;
        }
        if (!emu->core_stopped && !emu->fault.pending && !emu->stop_now) {
            if (at_wfi(emu)) {
                emu->sleeping = true;
            } else {
                core_fail(emu, "Unicorn stopped at pc 0x%08x for no known reason", pc_now(emu));
            }
        }
    }
}

bool core_call(struct f407emu *emu, uint32_t addr, const uint32_t args[4], uint32_t *ret,
               uint32_t max_insns)
{
    uc_context *saved;
    if (emu->failed || uc_context_alloc(emu->uc, &saved) != UC_ERR_OK) {
        return false;
    }
    uc_context_save(emu->uc, saved);
    for (unsigned i = 0; i < 4u; i++) {
        core_reg_set(emu, UC_ARM_REG_R0 + (int)(i), args[i]);
    }
    core_reg_set(emu, UC_ARM_REG_LR, CALL_RETURN_MAGIC);
    emu->in_call = true;
    emu->call_returned = false;
    emu->call_insns = 0;
    emu->call_max = max_insns;
    emu->running = true;
    uc_err e = uc_emu_start(emu->uc, addr | 1u, 0, 0, 0);
    emu->running = false;
    emu->in_call = false;
    bool ok = e == UC_ERR_OK && emu->call_returned && !emu->failed && !emu->fault.pending;
    emu->fault.pending = false; /* a trap inside the call belongs to the call */
    if (ok && ret != NULL) {
        *ret = core_reg_get(emu, UC_ARM_REG_R0);
    }
    uc_context_restore(emu->uc, saved);
    uc_context_free(saved);
    /* A stop the call left behind must not stop the next run early. */
    emu->stop_now = false;
    core_request_stop(emu);
    return ok;
}

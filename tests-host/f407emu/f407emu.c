/*
 * The public face of the emulator (f407emu.h): the ELF loader and symbol
 * table, memory access as a debugger has it, and the board functions, which
 * the chip implements. The execution model is in core.c.
 */
#include <elf.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core.h"

void f407emu_options_default(struct f407emu_options *opt)
{
    opt->hse_hz = 8000000u;
    opt->lsi_hz = 32000u;
    opt->enable_hold_ps = F407EMU_ENABLE_HOLD_PS;
    opt->trace_access = false;
}

static bool read_file(const char *path, uint8_t **data, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        return false;
    }
    bool ok = fseek(f, 0, SEEK_END) == 0;
    long n = ok ? ftell(f) : -1;
    ok = ok && n > 0 && fseek(f, 0, SEEK_SET) == 0;
    *data = ok ? malloc((size_t)n) : NULL;
    ok = ok && *data != NULL && fread(*data, 1, (size_t)n, f) == (size_t)n;
    fclose(f);
    *len = ok ? (size_t)n : 0u;
    return ok;
}

/* PT_LOAD segments go to their load addresses (LMA), as a flash programmer puts them. */
static bool load_segments(struct f407emu *emu, const uint8_t *img, size_t len, char *err,
                          size_t err_len, const char *path)
{
    Elf32_Ehdr eh;
    memcpy(&eh, img, sizeof eh);
    if (eh.e_phentsize != sizeof(Elf32_Phdr) || eh.e_phoff > len ||
        (size_t)eh.e_phnum * sizeof(Elf32_Phdr) > len - eh.e_phoff) {
        snprintf(err, err_len, "f407emu: %s: bad program headers", path);
        return false;
    }
    for (unsigned i = 0; i < eh.e_phnum; i++) {
        Elf32_Phdr ph;
        memcpy(&ph, img + eh.e_phoff + i * sizeof ph, sizeof ph);
        if (ph.p_type != PT_LOAD || ph.p_filesz == 0u) {
            continue;
        }
        uint8_t *dst = core_host_ptr(emu, ph.p_paddr, ph.p_filesz);
        if (dst == NULL || ph.p_offset > len || ph.p_filesz > len - ph.p_offset) {
            snprintf(err, err_len, "f407emu: %s: segment at 0x%08x (%u bytes) is off the map", path,
                     ph.p_paddr, ph.p_filesz);
            return false;
        }
        memcpy(dst, img + ph.p_offset, ph.p_filesz);
    }
    return true;
}

static void load_symbols(struct f407emu *emu, const uint8_t *img, size_t len)
{
    Elf32_Ehdr eh;
    memcpy(&eh, img, sizeof eh);
    if (eh.e_shentsize != sizeof(Elf32_Shdr) || eh.e_shoff > len ||
        (size_t)eh.e_shnum * sizeof(Elf32_Shdr) > len - eh.e_shoff) {
        return;
    }
    for (unsigned i = 0; i < eh.e_shnum; i++) {
        Elf32_Shdr sh, str;
        memcpy(&sh, img + eh.e_shoff + i * sizeof sh, sizeof sh);
        if (sh.sh_type != SHT_SYMTAB || sh.sh_link >= eh.e_shnum) {
            continue;
        }
        memcpy(&str, img + eh.e_shoff + sh.sh_link * sizeof str, sizeof str);
        if (sh.sh_offset > len || sh.sh_size > len - sh.sh_offset || str.sh_offset > len ||
            str.sh_size > len - str.sh_offset || str.sh_size == 0u) {
            return;
        }
        size_t n = sh.sh_size / sizeof(Elf32_Sym);
        emu->symbols = calloc(n, sizeof *emu->symbols);
        if (emu->symbols == NULL) {
            return;
        }
        const char *names = (const char *)img + str.sh_offset;
        for (size_t k = 0; k < n; k++) {
            Elf32_Sym sym;
            memcpy(&sym, img + sh.sh_offset + k * sizeof sym, sizeof sym);
            if (sym.st_name == 0u || sym.st_name >= str.sh_size ||
                ELF32_ST_TYPE(sym.st_info) == STT_SECTION ||
                ELF32_ST_TYPE(sym.st_info) == STT_FILE) {
                continue;
            }
            const char *name = names + sym.st_name;
            size_t max = str.sh_size - sym.st_name;
            size_t nlen = strnlen(name, max);
            if (nlen == max) {
                continue;
            }
            char *copy = malloc(nlen + 1u);
            if (copy == NULL) {
                return;
            }
            memcpy(copy, name, nlen + 1u);
            emu->symbols[emu->nsymbols++] = (struct core_symbol){copy, sym.st_value};
        }
        return;
    }
}

struct f407emu *f407emu_create(const char *elf_path, const struct f407emu_options *opt, char *err,
                               size_t err_len)
{
    struct f407emu_options defaults;
    if (opt == NULL) {
        f407emu_options_default(&defaults);
        opt = &defaults;
    }
    uint8_t *img;
    size_t len;
    if (!read_file(elf_path, &img, &len)) {
        snprintf(err, err_len, "f407emu: %s: cannot read the file", elf_path);
        return NULL;
    }
    Elf32_Ehdr eh;
    if (len < sizeof eh) {
        snprintf(err, err_len, "f407emu: %s: not an ELF file", elf_path);
        free(img);
        return NULL;
    }
    memcpy(&eh, img, sizeof eh);
    if (memcmp(eh.e_ident, ELFMAG, SELFMAG) != 0 || eh.e_ident[EI_CLASS] != ELFCLASS32 ||
        eh.e_ident[EI_DATA] != ELFDATA2LSB || eh.e_machine != EM_ARM) {
        snprintf(err, err_len, "f407emu: %s: not a 32-bit little-endian ARM ELF", elf_path);
        free(img);
        return NULL;
    }
    struct f407emu *emu = calloc(1, sizeof *emu);
    if (emu == NULL) {
        snprintf(err, err_len, "f407emu: out of memory");
        free(img);
        return NULL;
    }
    bool ok =
        core_init(emu, opt, err, err_len) && load_segments(emu, img, len, err, err_len, elf_path);
    if (ok) {
        load_symbols(emu, img, len);
    }
    free(img);
    if (!ok) {
        f407emu_destroy(emu);
        return NULL;
    }
    core_reset(emu, true, 0u);
    if (emu->failed) {
        snprintf(err, err_len, "%s (%s)", emu->error, elf_path);
        f407emu_destroy(emu);
        return NULL;
    }
    return emu;
}

void f407emu_destroy(struct f407emu *emu)
{
    if (emu == NULL) {
        return;
    }
    core_fini(emu);
    for (size_t i = 0; i < emu->nsymbols; i++) {
        free(emu->symbols[i].name);
    }
    free(emu->symbols);
    free(emu->profile);
    free(emu);
}

enum f407emu_stop f407emu_run(struct f407emu *emu, uint64_t until_ps, unsigned wake_mask)
{
    return core_run(emu, until_ps, wake_mask);
}

uint64_t f407emu_time_ps(const struct f407emu *emu)
{
    return core_now_ps(emu);
}

const char *f407emu_error(const struct f407emu *emu)
{
    return emu->error;
}

uint32_t f407emu_symbol(const struct f407emu *emu, const char *name)
{
    for (size_t i = 0; i < emu->nsymbols; i++) {
        if (strcmp(emu->symbols[i].name, name) == 0) {
            return emu->symbols[i].value;
        }
    }
    return 0;
}

bool f407emu_read_mem(struct f407emu *emu, uint32_t addr, void *out, size_t len)
{
    const uint8_t *p = core_host_ptr(emu, addr, len);
    if (p == NULL) {
        return false;
    }
    memcpy(out, p, len);
    return true;
}

bool f407emu_write_mem(struct f407emu *emu, uint32_t addr, const void *data, size_t len)
{
    uint8_t *p = core_host_ptr(emu, addr, len);
    if (p == NULL) {
        return false;
    }
    memcpy(p, data, len);
    uint32_t off = addr >= CORE_FLASH_BASE ? addr - CORE_FLASH_BASE : addr;
    if (off < CORE_FLASH_SIZE) {
        core_scan_flash(emu, off >= 2u ? off - 2u : 0u, off + (uint32_t)len + 2u);
    }
    /* Code may have changed under translated blocks (a debugger's breakpoint, a test's patch). */
    uc_ctl_remove_cache(emu->uc, addr, addr + len);
    return true;
}

bool f407emu_call(struct f407emu *emu, uint32_t addr, const uint32_t args[4], uint32_t *ret,
                  uint32_t max_insns)
{
    return core_call(emu, addr, args, ret, max_insns);
}

void f407emu_encoder_move(struct f407emu *emu, unsigned timer_no, int32_t edges,
                          int32_t index_after_edges)
{
    emu_chip_encoder_move(emu->chip, timer_no, edges, index_after_edges);
}

void f407emu_pin_reset(struct f407emu *emu)
{
    emu->reset_request = true; /* RCC sets PINRSTF at every reset: alone, it is the pin */
}

void f407emu_motors(const struct f407emu *emu, struct f407emu_motors *out)
{
    emu_chip_motors(emu->chip, out);
}

void f407emu_set_enable_hold(struct f407emu *emu, uint64_t hold_ps)
{
    emu_chip_set_enable_hold(emu->chip, hold_ps);
}

void f407emu_pin_set(struct f407emu *emu, char port, unsigned pin, bool level)
{
    emu_chip_pin_set(emu->chip, port, pin, level);
}

void f407emu_pin_at(struct f407emu *emu, uint32_t pc, uint32_t after_insns, char port, unsigned pin,
                    bool level)
{
    emu->pin_at = (struct core_pin_at){
        .armed = true, .pc = pc, .after = after_insns, .port = port, .pin = pin, .level = level};
}

bool f407emu_pin_at_fired(const struct f407emu *emu, uint64_t *at_ps)
{
    if (emu->pin_at.fired && at_ps != NULL) {
        *at_ps = emu->pin_at.fired_ps;
    }
    return emu->pin_at.fired;
}

bool f407emu_pin_get(const struct f407emu *emu, char port, unsigned pin)
{
    return emu_chip_pin_get(emu->chip, port, pin);
}

void f407emu_uart_send(struct f407emu *emu, const uint8_t *data, size_t len)
{
    emu_chip_uart_send(emu->chip, data, len);
}

size_t f407emu_uart_recv(struct f407emu *emu, uint8_t *out, size_t max)
{
    core_drain_tx(emu);
    size_t n = 0;
    while (n < max && emu->tx_len > 0u) {
        out[n++] = emu->tx_buf[emu->tx_head];
        emu->tx_head = (emu->tx_head + 1u) % CORE_TX_CAP;
        emu->tx_len--;
    }
    return n;
}

void f407emu_debug_halt(struct f407emu *emu, bool halted)
{
    emu->debug_halted = halted;
}

void f407emu_irq_block(struct f407emu *emu, unsigned irq, bool blocked)
{
    if (irq >= CORE_NUM_IRQS) {
        return;
    }
    if (blocked) {
        emu->irq_blocked[irq / 32u] |= 1u << (irq % 32u);
    } else {
        emu->irq_blocked[irq / 32u] &= ~(1u << (irq % 32u));
    }
    emu->stop_now = true;
    emu->slow_at = 0;
}

void f407emu_watch_irq(struct f407emu *emu, unsigned irq)
{
    emu->watch_exc = EXC_IRQ0 + irq;
}

void f407emu_stats(const struct f407emu *emu, struct f407emu_stats *out)
{
    struct emu_clocks clk;
    emu_chip_clocks(emu->chip, &clk);
    *out = (struct f407emu_stats){
        .insns = emu->insns,
        .irq_insns_last = emu->irq_insns_last,
        .resets = emu->resets,
        .last_reset_cause = emu->last_reset_cause,
        .sysclk_hz = clk.sysclk_hz,
        .hclk_hz = clk.hclk_hz,
        .pclk1_hz = clk.pclk1_hz,
        .pclk2_hz = clk.pclk2_hz,
        .tim_apb1_hz = clk.tim_apb1_hz,
        .tim_apb2_hz = clk.tim_apb2_hz,
    };
    emu_chip_uart_stats(emu->chip, &out->usart3_baud, &out->uart_rx_overruns,
                        &out->uart_rx_dropped);
}

bool f407emu_profile_start(struct f407emu *emu)
{
    if (emu->profile == NULL) {
        emu->profile = calloc(0x100000u / 2u, sizeof(*emu->profile));
    }
    return emu->profile != NULL;
}

bool f407emu_profile_write(const struct f407emu *emu, const char *path)
{
    FILE *f = emu->profile != NULL ? fopen(path, "w") : NULL;
    if (f == NULL) {
        return false;
    }
    for (uint32_t i = 0; i < 0x100000u / 2u; i++) {
        if (emu->profile[i] != 0u) {
            fprintf(f, "%08x %u\n", 0x08000000u + 2u * i, (unsigned)emu->profile[i]);
        }
    }
    return fclose(f) == 0;
}

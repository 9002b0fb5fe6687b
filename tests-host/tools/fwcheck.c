/*
 * fwcheck: checks a firmware ELF for the properties the image must have
 * (issue 4 and docs/board.md):
 *   - the vector table at the start of flash, the initial stack pointer in
 *     RAM or CCM, a Thumb reset handler;
 *   - no undefined symbol, no soft-double, heap, stdio or libm symbol;
 *   - flash and static RAM within the limits given;
 *   - every interrupt in the board's table (.board_irqs) has its own handler.
 * Usage: fwcheck ELF FLASH_LIMIT_BYTES RAM_LIMIT_BYTES
 * Prints one line per check; exit 0 all pass, 1 a check failed, 2 bad input.
 */
#include <elf.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define FLASH_BASE 0x08000000u
#define FLASH_END  0x08100000u

static uint8_t *image;
static size_t image_len;
static int failures;

static void check(bool ok, const char *what)
{
    printf("fwcheck: %s %s\n", what, ok ? "ok" : "FAIL");
    if (!ok) {
        failures++;
    }
}

static const Elf32_Shdr *sections;
static unsigned nsections;
static const char *shstr;

static const Elf32_Shdr *section(const char *name)
{
    for (unsigned i = 0; i < nsections; i++) {
        if (strcmp(shstr + sections[i].sh_name, name) == 0) {
            return &sections[i];
        }
    }
    return NULL;
}

/* The file bytes at a loaded address, or NULL. */
static const uint8_t *at_address(uint32_t addr, uint32_t len)
{
    for (unsigned i = 0; i < nsections; i++) {
        const Elf32_Shdr *s = &sections[i];
        if (s->sh_type == SHT_PROGBITS && (s->sh_flags & SHF_ALLOC) && addr >= s->sh_addr &&
            addr + len <= s->sh_addr + s->sh_size && s->sh_offset + s->sh_size <= image_len) {
            return image + s->sh_offset + (addr - s->sh_addr);
        }
    }
    return NULL;
}

static uint32_t word(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static const Elf32_Sym *symbols;
static unsigned nsymbols;
static const char *strtab;

static const Elf32_Sym *symbol(const char *name)
{
    for (unsigned i = 0; i < nsymbols; i++) {
        if (strcmp(strtab + symbols[i].st_name, name) == 0) {
            return &symbols[i];
        }
    }
    return NULL;
}

static const char *function_at(uint32_t addr)
{
    for (unsigned i = 0; i < nsymbols; i++) {
        if (ELF32_ST_TYPE(symbols[i].st_info) == STT_FUNC && (symbols[i].st_value & ~1u) == addr &&
            ELF32_ST_BIND(symbols[i].st_info) != STB_WEAK) {
            return strtab + symbols[i].st_name;
        }
    }
    return NULL;
}

static bool forbidden(const char *name)
{
    static const char *const exact[] = {
        "malloc",   "free",        "calloc",      "realloc",      "printf",      "sprintf",
        "snprintf", "vprintf",     "puts",        "putchar",      "fprintf",     "abort",
        "exit",     "__aeabi_f2d", "__aeabi_i2d", "__aeabi_ui2d", "__aeabi_l2d", "__aeabi_ul2d"};
    for (size_t i = 0; i < sizeof(exact) / sizeof(exact[0]); i++) {
        if (strcmp(name, exact[i]) == 0) {
            return true;
        }
    }
    if (strncmp(name, "__aeabi_d", 9) == 0 || (strncmp(name, "__", 2) == 0 && strstr(name, "df"))) {
        return true; /* soft double: __aeabi_dadd, __adddf3, __extendsfdf2, ... */
    }
    static const char *const libm[] = {"sin",  "cos",  "tan",   "asin",  "acos", "atan",  "atan2",
                                       "sqrt", "exp",  "log",   "log10", "pow",  "floor", "ceil",
                                       "fabs", "fmod", "hypot", "sinh",  "cosh", "tanh",  "round"};
    for (size_t i = 0; i < sizeof(libm) / sizeof(libm[0]); i++) {
        const size_t n = strlen(libm[i]);
        if (strncmp(name, libm[i], n) == 0 &&
            (name[n] == '\0' || ((name[n] == 'f' || name[n] == 'l') && name[n + 1] == '\0'))) {
            return true;
        }
    }
    return false;
}

static bool load(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        fprintf(stderr, "fwcheck: %s: cannot open\n", path);
        return false;
    }
    image = malloc(4u << 20);
    image_len = image != NULL ? fread(image, 1, 4u << 20, f) : 0;
    fclose(f);
    const Elf32_Ehdr *eh = (const Elf32_Ehdr *)image;
    if (image_len < sizeof(*eh) || memcmp(eh->e_ident, ELFMAG, SELFMAG) != 0 ||
        eh->e_ident[EI_CLASS] != ELFCLASS32 || eh->e_ident[EI_DATA] != ELFDATA2LSB ||
        eh->e_machine != EM_ARM || eh->e_shentsize != sizeof(Elf32_Shdr) ||
        eh->e_shoff + (size_t)eh->e_shnum * sizeof(Elf32_Shdr) > image_len ||
        eh->e_shstrndx >= eh->e_shnum) {
        fprintf(stderr, "fwcheck: %s: not a 32-bit little-endian ARM ELF\n", path);
        return false;
    }
    sections = (const Elf32_Shdr *)(image + eh->e_shoff);
    nsections = eh->e_shnum;
    shstr = (const char *)image + sections[eh->e_shstrndx].sh_offset;
    const Elf32_Shdr *sym = section(".symtab");
    const Elf32_Shdr *str = section(".strtab");
    if (sym == NULL || str == NULL || sym->sh_offset + sym->sh_size > image_len) {
        fprintf(stderr, "fwcheck: %s: no symbol table\n", path);
        return false;
    }
    symbols = (const Elf32_Sym *)(image + sym->sh_offset);
    nsymbols = sym->sh_size / sizeof(Elf32_Sym);
    strtab = (const char *)image + str->sh_offset;
    return true;
}

int main(int argc, char **argv)
{
    if (argc != 4) {
        fprintf(stderr, "usage: fwcheck ELF FLASH_LIMIT_BYTES RAM_LIMIT_BYTES\n");
        return 2;
    }
    if (!load(argv[1])) {
        return 2;
    }
    const unsigned long flash_limit = strtoul(argv[2], NULL, 10);
    const unsigned long ram_limit = strtoul(argv[3], NULL, 10);
    char line[256];

    const Elf32_Shdr *vt = section(".isr_vector");
    const uint8_t *v = vt != NULL ? at_address(FLASH_BASE, 8u) : NULL;
    snprintf(line, sizeof(line), "vector_table=0x%08x", vt != NULL ? vt->sh_addr : 0u);
    check(vt != NULL && vt->sh_addr == FLASH_BASE && v != NULL, line);
    if (v == NULL) {
        return 1;
    }
    const uint32_t sp = word(v);
    const bool sp_ccm = sp > 0x10000000u && sp <= 0x10010000u;
    const bool sp_ram = sp > 0x20000000u && sp <= 0x20020000u;
    snprintf(line, sizeof(line), "initial_sp=0x%08x (%s, 8-byte aligned)", sp,
             sp_ccm   ? "CCM"
             : sp_ram ? "SRAM"
                      : "not RAM");
    check((sp_ccm || sp_ram) && sp % 8u == 0u, line);
    const uint32_t reset = word(v + 4);
    const Elf32_Sym *rs = symbol("reset_handler");
    snprintf(line, sizeof(line), "reset_vector=0x%08x thumb, = reset_handler, in flash", reset);
    check((reset & 1u) != 0u && rs != NULL && (rs->st_value | 1u) == reset && reset >= FLASH_BASE &&
              reset < FLASH_END,
          line);

    unsigned undefined = 0;
    unsigned bad = 0;
    for (unsigned i = 1; i < nsymbols; i++) {
        const char *name = strtab + symbols[i].st_name;
        if (name[0] == '\0' || ELF32_ST_TYPE(symbols[i].st_info) == STT_FILE) {
            continue;
        }
        if (symbols[i].st_shndx == SHN_UNDEF) {
            printf("fwcheck:   undefined %s\n", name);
            undefined++;
        }
        if (forbidden(name)) {
            printf("fwcheck:   forbidden %s\n", name);
            bad++;
        }
    }
    snprintf(line, sizeof(line), "undefined_symbols=%u", undefined);
    check(undefined == 0, line);
    snprintf(line, sizeof(line), "forbidden_symbols=%u (soft double, heap, stdio, libm)", bad);
    check(bad == 0, line);

    unsigned long flash = 0;
    unsigned long ram = 0;
    for (unsigned i = 0; i < nsections; i++) {
        const Elf32_Shdr *s = &sections[i];
        const char *name = shstr + s->sh_name;
        if (!(s->sh_flags & SHF_ALLOC) || strcmp(name, ".stack") == 0) {
            continue;
        }
        if (s->sh_addr >= FLASH_BASE && s->sh_addr < FLASH_END) {
            flash += s->sh_size;
        } else if (s->sh_type == SHT_PROGBITS) {
            flash += s->sh_size; /* .data's load image */
            ram += s->sh_size;
        } else {
            ram += s->sh_size;
        }
    }
    snprintf(line, sizeof(line), "flash_bytes=%lu limit=%lu", flash, flash_limit);
    check(flash <= flash_limit, line);
    snprintf(line, sizeof(line), "static_ram_bytes=%lu limit=%lu (stack apart)", ram, ram_limit);
    check(ram <= ram_limit, line);

    const Elf32_Sym *b0 = symbol("board_irqs_start");
    const Elf32_Sym *b1 = symbol("board_irqs_end");
    const Elf32_Sym *dh = symbol("default_handler");
    const unsigned nirq = b0 != NULL && b1 != NULL ? (b1->st_value - b0->st_value) / 4u : 0u;
    const uint8_t *table = nirq > 0 ? at_address(b0->st_value, nirq * 4u) : NULL;
    snprintf(line, sizeof(line), "board_irqs=%u", nirq);
    check(table != NULL && dh != NULL && vt != NULL, line);
    for (unsigned i = 0; table != NULL && dh != NULL && vt != NULL && i < nirq; i++) {
        const unsigned irq = table[4u * i];
        const unsigned prio = table[4u * i + 1u];
        const uint8_t *entry =
            16u + irq < vt->sh_size / 4u ? at_address(FLASH_BASE + 4u * (16u + irq), 4u) : NULL;
        const uint32_t handler = entry != NULL ? word(entry) : 0u;
        const char *name = function_at(handler & ~1u);
        snprintf(line, sizeof(line), "irq %u prio %u handler %s", irq, prio,
                 name != NULL ? name : "(none)");
        check(entry != NULL && (handler & 1u) != 0u && (handler & ~1u) != (dh->st_value & ~1u) &&
                  name != NULL && prio < 16u,
              line);
    }
    printf("fwcheck: %s %d failure(s)\n", argv[1], failures);
    free(image);
    return failures == 0 ? 0 : 1;
}

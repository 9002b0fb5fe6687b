/*
 * Reset and exception entry (startup/). What it needs from the layers
 * above: the application's entry and the board's emergency motor stop.
 */
#ifndef OMNICASTER_STARTUP_H
#define OMNICASTER_STARTUP_H

#include <stdint.h>

/** Word painted over the whole stack at reset, for the high-water mark. */
#define STARTUP_STACK_PAINT 0xC0FFEE5Au

/** Bytes at the bottom of the stack never written since reset (high-water mark). */
uint32_t startup_stack_free_bytes(void);

/**
 * Called by the boards at the end of hal_init() with this boot's count: a
 * weak empty default here; a test image links its own (the QEMU crash test).
 */
void startup_boot_hook(uint32_t boot_count);

/** The 1 KiB below the stack, for the boards' MPU guard (linker script). */
extern uint32_t _stack_guard[];

/** The application's entry (hal/app.c); never returns. */
__attribute__((noreturn)) void app_main(void);

void reset_handler(void);
void nmi_handler(void);
void hard_fault_handler(void);
void mem_manage_handler(void);
void bus_fault_handler(void);
void usage_fault_handler(void);
void svc_handler(void);
void debug_mon_handler(void);
void pend_sv_handler(void);
void systick_handler(void);
void default_handler(void);

/**
 * The C half of every fault handler: motors off, record @p frame (the
 * stacked r0-r3, r12, lr, pc, xpsr) and the fault status, reset.
 */
__attribute__((noreturn)) void startup_fault(const uint32_t *frame, uint32_t exception);

#endif /* OMNICASTER_STARTUP_H */

/*
 * The vector table at the start of flash: initial stack pointer, the ARMv7-M
 * system exceptions and every STM32F407 interrupt. The faults and every unused
 * interrupt (weak aliases) go to default_handler, which treats them as a fault.
 */
#include <stdint.h>

#include "irqs_stm32f407.h"
#include "startup.h"

typedef void (*vector_fn)(void);

extern uint32_t _stack_top; /* linker script */

/*
 * Every fault and every unexpected interrupt enters here: r0 = the stacked
 * frame (MSP or PSP by EXC_RETURN bit 2), r1 = IPSR, the exception number.
 */
__attribute__((naked)) void default_handler(void)
{
    /* A stack overflow leaves sp in the guard: the record is written on a fresh
     * stack (the board resets right after). */
    __asm__ volatile("tst lr, #4\n\t"
                     "ite eq\n\t"
                     "mrseq r0, msp\n\t"
                     "mrsne r0, psp\n\t"
                     "mrs r1, ipsr\n\t"
                     "ldr r2, =_stack_bottom\n\t"
                     "cmp sp, r2\n\t"
                     "bhs 1f\n\t"
                     "ldr r2, =_stack_top\n\t"
                     "mov sp, r2\n"
                     "1:\n\t"
                     "b startup_fault\n\t");
}

#define FAULT_ENTRY  __attribute__((alias("default_handler")))
#define WEAK_DEFAULT __attribute__((weak, alias("default_handler")))
void hard_fault_handler(void) FAULT_ENTRY;
void mem_manage_handler(void) FAULT_ENTRY;
void bus_fault_handler(void) FAULT_ENTRY;
void usage_fault_handler(void) FAULT_ENTRY;
void nmi_handler(void) WEAK_DEFAULT;
void svc_handler(void) WEAK_DEFAULT;
void debug_mon_handler(void) WEAK_DEFAULT;
void pend_sv_handler(void) WEAK_DEFAULT;
void systick_handler(void) WEAK_DEFAULT;
#define IRQ_WEAK(n, name) void name##_isr(void) WEAK_DEFAULT;
STM32F407_IRQS(IRQ_WEAK)

#define IRQ_ENTRY(n, name) [16 + (n)] = name##_isr,

__attribute__((section(".isr_vector"), used))
const vector_fn startup_vectors[16u + STM32F407_IRQ_COUNT] = {[0] =
                                                                  (vector_fn)(uintptr_t)&_stack_top,
                                                              [1] = reset_handler,
                                                              [2] = nmi_handler,
                                                              [3] = hard_fault_handler,
                                                              [4] = mem_manage_handler,
                                                              [5] = bus_fault_handler,
                                                              [6] = usage_fault_handler,
                                                              [11] = svc_handler,
                                                              [12] = debug_mon_handler,
                                                              [14] = pend_sv_handler,
                                                              [15] = systick_handler,
                                                              STM32F407_IRQS(IRQ_ENTRY)};

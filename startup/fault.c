/*
 * The fault path: motors off first, then the record, then reset. The entry
 * (default_handler in vectors.c) passes the stacked frame and IPSR.
 */
#include <stdint.h>

#include "fault_record.h"
#include "hal.h"
#include "startup.h"

__attribute__((section(".noinit"))) struct fault_record fault_record_noinit;

extern uint32_t _stack_bottom[], _stack_top[]; /* linker script */

#define SCB_CFSR  (*(volatile uint32_t *)0xE000ED28u)
#define SCB_HFSR  (*(volatile uint32_t *)0xE000ED2Cu)
#define SCB_MMFAR (*(volatile uint32_t *)0xE000ED34u)
#define SCB_BFAR  (*(volatile uint32_t *)0xE000ED38u)
#define SCB_AIRCR (*(volatile uint32_t *)0xE000ED0Cu)
#define DHCSR     (*(volatile uint32_t *)0xE000EDF0u)

void startup_fault(const uint32_t *frame, uint32_t exception)
{
    hal_motors_emergency_off();

    struct fault_record *r = &fault_record_noinit;
    if (r->magic != FAULT_RECORD_MAGIC) {
        r->magic = FAULT_RECORD_MAGIC;
        r->boot_count = 0u;
        r->fault_count = 0u;
    }
    r->fault_count++;
    r->pending = 1u;
    r->exception = exception;
    /* The frame pointer itself may be bad (a stack overflow): only read it
     * when it lies in the stack above the guard. */
    const uintptr_t fp = (uintptr_t)frame;
    const int readable = fp >= (uintptr_t)_stack_bottom && fp + 32u <= (uintptr_t)_stack_top;
    r->r0 = readable ? frame[0] : 0u;
    r->r1 = readable ? frame[1] : 0u;
    r->r2 = readable ? frame[2] : 0u;
    r->r3 = readable ? frame[3] : 0u;
    r->r12 = readable ? frame[4] : 0u;
    r->lr = readable ? frame[5] : 0u;
    r->pc = readable ? frame[6] : 0u;
    r->xpsr = readable ? frame[7] : 0u;
    r->cfsr = SCB_CFSR;
    r->hfsr = SCB_HFSR;
    r->mmfar = SCB_MMFAR;
    r->bfar = SCB_BFAR;
    r->check = fault_record_check(r);

    if ((DHCSR & 1u) != 0u) {
        __asm__ volatile("bkpt #0"); /* a debugger is attached: stop here first */
    }
    __asm__ volatile("dsb" ::: "memory");
    SCB_AIRCR = (0x05FAu << 16) | (SCB_AIRCR & (7u << 8)) | (1u << 2);
    __asm__ volatile("dsb" ::: "memory");
    for (;;) {
        /* SYSRESETREQ takes a few cycles. */
    }
}

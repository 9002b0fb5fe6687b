/*
 * The fault path: motors off first, then the record, then reset. The entry
 * (default_handler in vectors.c) passes the stacked frame and IPSR.
 */
#include <stdint.h>

#include "cortex.h"
#include "fault_record.h"
#include "hal.h"
#include "startup.h"

__attribute__((section(".noinit"))) struct fault_record fault_record_noinit;
__attribute__((section(".noinit"))) struct hal_breadcrumbs breadcrumbs_noinit;

extern uint32_t _stack_bottom[], _stack_top[]; /* linker script */

void startup_fault(const uint32_t *frame, uint32_t exception)
{
    hal_motors_emergency_off();

    struct fault_record *r = &fault_record_noinit;
    struct hal_fault_record *f = &r->fault;
    if (r->magic != FAULT_RECORD_MAGIC) {
        r->magic = FAULT_RECORD_MAGIC;
        f->boot_count = 0u;
        f->fault_count = 0u;
    }
    f->fault_count++;
    r->held = 1u;
    f->exception = exception;
    f->kind = HAL_FAULT_EXCEPTION;
    f->kinds |= HAL_FAULT_EXCEPTION;
    f->crashed_boot = f->boot_count; /* this boot; the reset handler counts the next */
    fault_record_crumbs(f);
    /* The frame pointer itself may be bad (a stack overflow): only read it
     * when it lies in the stack above the guard. */
    const uintptr_t fp = (uintptr_t)frame;
    const int readable = fp >= (uintptr_t)_stack_bottom && fp + 32u <= (uintptr_t)_stack_top;
    f->r0 = readable ? frame[0] : 0u;
    f->r1 = readable ? frame[1] : 0u;
    f->r2 = readable ? frame[2] : 0u;
    f->r3 = readable ? frame[3] : 0u;
    f->r12 = readable ? frame[4] : 0u;
    f->lr = readable ? frame[5] : 0u;
    f->pc = readable ? frame[6] : 0u;
    f->xpsr = readable ? frame[7] : 0u;
    f->cfsr = SCB->CFSR;
    f->hfsr = SCB->HFSR;
    f->mmfar = SCB->MMFAR;
    f->bfar = SCB->BFAR;
    r->check = fault_record_check(r);

    if ((DHCSR & DHCSR_C_DEBUGEN) != 0u) {
        __asm__ volatile("bkpt #0"); /* a debugger is attached: stop here first */
    }
    cortex_system_reset();
}

/*
 * The record a fault handler (or, at the next boot, a watchdog reset) leaves:
 * stacked registers, fault status and the breadcrumbs, in .noinit so it
 * survives every reset until a CLEAR_FAULT. Written by startup/ (the fault
 * handlers and the reset handler) and the boards' shared part (hal/cortex_m.c:
 * the watchdog's record, hal_fault_record_read(), hal_fault_record_clear()).
 */
#ifndef OMNICASTER_FAULT_RECORD_H
#define OMNICASTER_FAULT_RECORD_H

#include <stdint.h>

#include "hal.h"

#define FAULT_RECORD_MAGIC 0x0FA17C0Du

struct fault_record {
    uint32_t magic;                /**< FAULT_RECORD_MAGIC when the record is valid */
    uint32_t held;                 /**< 1: a fault is recorded and not cleared */
    struct hal_fault_record fault; /**< its boot_count counts every boot (reset handler) */
    uint32_t check;                /**< fault_record_check() of the words above */
};

/** The record and the breadcrumbs in .noinit (startup/fault.c). */
extern struct fault_record fault_record_noinit;
extern struct hal_breadcrumbs breadcrumbs_noinit;

/** The breadcrumbs into @p f: where the boot that ends was. */
static inline void fault_record_crumbs(struct hal_fault_record *f)
{
    f->tick_step = breadcrumbs_noinit.tick_step;
    f->tick_mode = breadcrumbs_noinit.tick_mode;
    f->main_stage = breadcrumbs_noinit.main_stage;
}

/** Checksum of every word before @c check. */
static inline uint32_t fault_record_check(const struct fault_record *r)
{
    const uint32_t *w = (const uint32_t *)r;
    uint32_t sum = 0x5A5A5A5Au;
    for (unsigned i = 0; i < (unsigned)(sizeof(*r) / 4u) - 1u; i++) {
        sum = (sum << 5 | sum >> 27) ^ w[i];
    }
    return sum;
}

#endif /* OMNICASTER_FAULT_RECORD_H */

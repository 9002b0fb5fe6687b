/*
 * Memory-mapped register helpers shared by the drivers. Register blocks are
 * structs of volatile uint32_t named after RM0090; each driver header checks
 * its offsets at compile time with DRIVERS_CHECK_OFFSET.
 */
#ifndef OMNICASTER_DRIVERS_MMIO_H
#define OMNICASTER_DRIVERS_MMIO_H

#include <stddef.h>
#include <stdint.h>

#define DRIVERS_CHECK_OFFSET(type, field, offset)                                                  \
    _Static_assert(offsetof(type, field) == (offset), #type "." #field " is not at " #offset)

/* Register read-modify-write of a field: clear @p mask, then set @p value. */
static inline void mmio_modify(volatile uint32_t *reg, uint32_t mask, uint32_t value)
{
    *reg = (*reg & ~mask) | (value & mask);
}

#endif /* OMNICASTER_DRIVERS_MMIO_H */

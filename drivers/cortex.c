#include "cortex.h"

void cortex_system_reset(void)
{
    __asm__ volatile("dsb" ::: "memory");
    SCB->AIRCR = SCB_AIRCR_VECTKEY | (SCB->AIRCR & (7u << 8)) | SCB_AIRCR_SYSRESETREQ;
    __asm__ volatile("dsb" ::: "memory");
    for (;;) {
        /* The reset takes a few cycles to act. */
    }
}

void cortex_mpu_guard(unsigned region, uint32_t base, unsigned log2_size)
{
    MPU->CTRL = 0u;
    MPU->RNR = region;
    MPU->RBAR = base & ~31u;
    /* AP = 000 (no access), XN, SIZE = log2 - 1, enable. */
    MPU->RASR = (1u << 28) | ((uint32_t)(log2_size - 1u) << 1) | 1u;
    MPU->CTRL = MPU_CTRL_ENABLE | MPU_CTRL_PRIVDEFENA;
    cortex_dsb_isb();
}

/*
 * Cortex-M4 core peripherals: NVIC, SCB, fault status, CPACR, DWT cycle
 * counter, MPU, and BASEPRI critical sections (ARMv7-M ARM, PM0214).
 */
#ifndef OMNICASTER_DRIVERS_CORTEX_H
#define OMNICASTER_DRIVERS_CORTEX_H

#include <stdbool.h>
#include <stdint.h>

#include "mmio.h"

struct nvic_regs {
    volatile uint32_t ISER[8];
    uint32_t reserved0[24];
    volatile uint32_t ICER[8];
    uint32_t reserved1[24];
    volatile uint32_t ISPR[8];
    uint32_t reserved2[24];
    volatile uint32_t ICPR[8];
    uint32_t reserved3[24];
    volatile uint32_t IABR[8];
    uint32_t reserved4[56];
    volatile uint8_t IP[240];
};
DRIVERS_CHECK_OFFSET(struct nvic_regs, ICER, 0x80);
DRIVERS_CHECK_OFFSET(struct nvic_regs, ISPR, 0x100);
DRIVERS_CHECK_OFFSET(struct nvic_regs, IABR, 0x200);
DRIVERS_CHECK_OFFSET(struct nvic_regs, IP, 0x300);

struct scb_regs {
    volatile uint32_t CPUID;
    volatile uint32_t ICSR;
    volatile uint32_t VTOR;
    volatile uint32_t AIRCR;
    volatile uint32_t SCR;
    volatile uint32_t CCR;
    volatile uint8_t SHPR[12];
    volatile uint32_t SHCSR;
    volatile uint32_t CFSR;
    volatile uint32_t HFSR;
    volatile uint32_t DFSR;
    volatile uint32_t MMFAR;
    volatile uint32_t BFAR;
    volatile uint32_t AFSR;
};
DRIVERS_CHECK_OFFSET(struct scb_regs, SHPR, 0x18);
DRIVERS_CHECK_OFFSET(struct scb_regs, SHCSR, 0x24);
DRIVERS_CHECK_OFFSET(struct scb_regs, CFSR, 0x28);
DRIVERS_CHECK_OFFSET(struct scb_regs, BFAR, 0x38);

struct dwt_regs {
    volatile uint32_t CTRL;
    volatile uint32_t CYCCNT;
};

struct mpu_regs {
    volatile uint32_t TYPE;
    volatile uint32_t CTRL;
    volatile uint32_t RNR;
    volatile uint32_t RBAR;
    volatile uint32_t RASR;
};
DRIVERS_CHECK_OFFSET(struct mpu_regs, RASR, 0x10);

#define NVIC  ((struct nvic_regs *)0xE000E100u)
#define SCB   ((struct scb_regs *)0xE000ED00u)
#define MPU   ((struct mpu_regs *)0xE000ED90u)
#define DWT   ((struct dwt_regs *)0xE0001000u)
#define CPACR (*(volatile uint32_t *)0xE000ED88u)
#define DHCSR (*(volatile uint32_t *)0xE000EDF0u)
#define DEMCR (*(volatile uint32_t *)0xE000EDFCu)

#define SCB_AIRCR_VECTKEY     (0x05FAu << 16)
#define SCB_AIRCR_SYSRESETREQ (1u << 2)
#define SCB_CCR_DIV_0_TRP     (1u << 4)
#define SCB_SHCSR_MEMFAULTENA (1u << 16)
#define SCB_SHCSR_BUSFAULTENA (1u << 17)
#define SCB_SHCSR_USGFAULTENA (1u << 18)
#define CPACR_CP10_CP11_FULL  (0xFu << 20)
#define DHCSR_C_DEBUGEN       (1u << 0)
#define DEMCR_TRCENA          (1u << 24)
#define DWT_CTRL_CYCCNTENA    (1u << 0)
#define MPU_CTRL_ENABLE       (1u << 0)
#define MPU_CTRL_PRIVDEFENA   (1u << 2)

/** Priority bits implemented by the STM32F4 NVIC (upper nibble of each byte). */
#define CORTEX_PRIO_BITS 4u

/** Enable interrupt @p irq (0..81) at priority @p prio (0 = most urgent .. 15). */
static inline void cortex_irq_enable(unsigned irq, unsigned prio)
{
    NVIC->IP[irq] = (uint8_t)(prio << (8u - CORTEX_PRIO_BITS));
    NVIC->ISER[irq / 32u] = 1u << (irq % 32u);
}

static inline void cortex_irq_pend(unsigned irq)
{
    NVIC->ISPR[irq / 32u] = 1u << (irq % 32u);
}

/**
 * Mask every interrupt of priority @p prio and less urgent; returns the
 * previous mask for cortex_basepri_restore(). Never raises the mask level.
 */
static inline uint32_t cortex_basepri_raise(unsigned prio)
{
    uint32_t old;
    const uint32_t level = (uint32_t)prio << (8u - CORTEX_PRIO_BITS);
    __asm__ volatile("mrs %0, basepri" : "=r"(old));
    __asm__ volatile("msr basepri_max, %0" ::"r"(level) : "memory");
    return old;
}

static inline void cortex_basepri_restore(uint32_t old)
{
    __asm__ volatile("msr basepri, %0" ::"r"(old) : "memory");
}

static inline void cortex_irq_disable_all(void)
{
    __asm__ volatile("cpsid i" ::: "memory");
}

static inline void cortex_irq_enable_all(void)
{
    __asm__ volatile("cpsie i" ::: "memory");
}

static inline void cortex_wfi(void)
{
    __asm__ volatile("wfi");
}

static inline void cortex_dsb_isb(void)
{
    __asm__ volatile("dsb\n\tisb" ::: "memory");
}

/** Start the DWT cycle counter (absent on QEMU: reads stay zero). */
static inline void cortex_cycle_counter_start(void)
{
    DEMCR |= DEMCR_TRCENA;
    DWT->CYCCNT = 0u;
    DWT->CTRL |= DWT_CTRL_CYCCNTENA;
}

static inline uint32_t cortex_cycles(void)
{
    return DWT->CYCCNT;
}

/** Request a system reset; does not return. */
__attribute__((noreturn)) void cortex_system_reset(void);

/**
 * A no-access MPU region of 2^@p log2_size bytes (5..31) at @p base (aligned
 * to its size) in region @p region, with the default map for everything else.
 */
void cortex_mpu_guard(unsigned region, uint32_t base, unsigned log2_size);

#endif /* OMNICASTER_DRIVERS_CORTEX_H */

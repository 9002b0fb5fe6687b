/*
 * RCC, flash interface and reset cause (RM0090 sections 3.9, 6, 7).
 */
#ifndef OMNICASTER_DRIVERS_RCC_H
#define OMNICASTER_DRIVERS_RCC_H

#include <stdbool.h>
#include <stdint.h>

#include "mmio.h"

struct rcc_regs {
    volatile uint32_t CR;
    volatile uint32_t PLLCFGR;
    volatile uint32_t CFGR;
    volatile uint32_t CIR;
    volatile uint32_t AHB1RSTR;
    volatile uint32_t AHB2RSTR;
    volatile uint32_t AHB3RSTR;
    uint32_t reserved0;
    volatile uint32_t APB1RSTR;
    volatile uint32_t APB2RSTR;
    uint32_t reserved1[2];
    volatile uint32_t AHB1ENR;
    volatile uint32_t AHB2ENR;
    volatile uint32_t AHB3ENR;
    uint32_t reserved2;
    volatile uint32_t APB1ENR;
    volatile uint32_t APB2ENR;
    uint32_t reserved3[2];
    volatile uint32_t AHB1LPENR;
    volatile uint32_t AHB2LPENR;
    volatile uint32_t AHB3LPENR;
    uint32_t reserved4;
    volatile uint32_t APB1LPENR;
    volatile uint32_t APB2LPENR;
    uint32_t reserved5[2];
    volatile uint32_t BDCR;
    volatile uint32_t CSR;
    uint32_t reserved6[2];
    volatile uint32_t SSCGR;
    volatile uint32_t PLLI2SCFGR;
};
DRIVERS_CHECK_OFFSET(struct rcc_regs, PLLCFGR, 0x04);
DRIVERS_CHECK_OFFSET(struct rcc_regs, AHB1ENR, 0x30);
DRIVERS_CHECK_OFFSET(struct rcc_regs, APB1ENR, 0x40);
DRIVERS_CHECK_OFFSET(struct rcc_regs, APB2ENR, 0x44);
DRIVERS_CHECK_OFFSET(struct rcc_regs, BDCR, 0x70);
DRIVERS_CHECK_OFFSET(struct rcc_regs, CSR, 0x74);
DRIVERS_CHECK_OFFSET(struct rcc_regs, PLLI2SCFGR, 0x84);

struct flash_regs {
    volatile uint32_t ACR;
    volatile uint32_t KEYR;
    volatile uint32_t OPTKEYR;
    volatile uint32_t SR;
    volatile uint32_t CR;
    volatile uint32_t OPTCR;
};
DRIVERS_CHECK_OFFSET(struct flash_regs, OPTCR, 0x14);

#define RCC   ((struct rcc_regs *)0x40023800u)
#define FLASH ((struct flash_regs *)0x40023C00u)

#define RCC_CR_HSION  (1u << 0)
#define RCC_CR_HSIRDY (1u << 1)
#define RCC_CR_HSEON  (1u << 16)
#define RCC_CR_HSERDY (1u << 17)
#define RCC_CR_HSEBYP (1u << 18)
#define RCC_CR_CSSON  (1u << 19)
#define RCC_CR_PLLON  (1u << 24)
#define RCC_CR_PLLRDY (1u << 25)

#define RCC_PLLCFGR_PLLM_POS   0u
#define RCC_PLLCFGR_PLLN_POS   6u
#define RCC_PLLCFGR_PLLP_POS   16u
#define RCC_PLLCFGR_PLLSRC_HSE (1u << 22)
#define RCC_PLLCFGR_PLLQ_POS   24u

#define RCC_CFGR_SW_MASK    (3u << 0)
#define RCC_CFGR_SW_HSI     (0u << 0)
#define RCC_CFGR_SW_PLL     (2u << 0)
#define RCC_CFGR_SWS_MASK   (3u << 2)
#define RCC_CFGR_SWS_PLL    (2u << 2)
#define RCC_CFGR_HPRE_MASK  (15u << 4)
#define RCC_CFGR_PPRE1_MASK (7u << 10)
#define RCC_CFGR_PPRE1_DIV4 (5u << 10)
#define RCC_CFGR_PPRE2_MASK (7u << 13)
#define RCC_CFGR_PPRE2_DIV2 (4u << 13)

#define RCC_AHB1ENR_GPIOAEN      (1u << 0)
#define RCC_AHB1ENR_GPIOBEN      (1u << 1)
#define RCC_AHB1ENR_GPIOCEN      (1u << 2)
#define RCC_AHB1ENR_GPIODEN      (1u << 3)
#define RCC_AHB1ENR_GPIOEEN      (1u << 4)
#define RCC_AHB1ENR_CCMDATARAMEN (1u << 20)
#define RCC_AHB1ENR_DMA1EN       (1u << 21)

#define RCC_APB1ENR_TIM2EN   (1u << 0)
#define RCC_APB1ENR_TIM3EN   (1u << 1)
#define RCC_APB1ENR_TIM4EN   (1u << 2)
#define RCC_APB1ENR_TIM5EN   (1u << 3)
#define RCC_APB1ENR_TIM7EN   (1u << 5)
#define RCC_APB1ENR_TIM12EN  (1u << 6)
#define RCC_APB1ENR_USART2EN (1u << 17)

#define RCC_APB2ENR_TIM1EN   (1u << 0)
#define RCC_APB2ENR_TIM8EN   (1u << 1)
#define RCC_APB2ENR_SYSCFGEN (1u << 14)
#define RCC_APB2ENR_TIM9EN   (1u << 16)

#define RCC_CSR_LSION    (1u << 0)
#define RCC_CSR_LSIRDY   (1u << 1)
#define RCC_CSR_RMVF     (1u << 24)
#define RCC_CSR_BORRSTF  (1u << 25)
#define RCC_CSR_PINRSTF  (1u << 26)
#define RCC_CSR_PORRSTF  (1u << 27)
#define RCC_CSR_SFTRSTF  (1u << 28)
#define RCC_CSR_IWDGRSTF (1u << 29)
#define RCC_CSR_WWDGRSTF (1u << 30)
#define RCC_CSR_LPWRRSTF (1u << 31)

#define FLASH_ACR_LATENCY_MASK (7u << 0)
#define FLASH_ACR_PRFTEN       (1u << 8)
#define FLASH_ACR_ICEN         (1u << 9)
#define FLASH_ACR_DCEN         (1u << 10)

/** Where the system clock came from. */
enum rcc_source {
    RCC_SOURCE_HSE_PLL = 0, /**< 8 MHz crystal, PLL to 168 MHz: the normal case */
    RCC_SOURCE_HSI_PLL = 1, /**< crystal did not start: 16 MHz RC oscillator, PLL to 168 MHz */
    RCC_SOURCE_HSI = 2,     /**< the PLL did not lock either: 16 MHz RC oscillator directly */
};

/** Bus clocks after rcc_clock_init(); timers on APB1/APB2 run at twice their bus. */
struct rcc_clocks {
    enum rcc_source source;
    uint32_t sysclk_hz;
    uint32_t pclk1_hz;
    uint32_t pclk2_hz;
    uint32_t tim_apb1_hz;
    uint32_t tim_apb2_hz;
};

/**
 * Bring the system clock to 168 MHz from the 8 MHz crystal (AHB 168, APB1 42,
 * APB2 84 MHz, 48 MHz for USB), with five flash wait states. Every wait for
 * a ready flag is bounded by @p wait_loops polls; on a timeout the clock falls
 * back (HSE -> HSI with PLL -> plain HSI) and @p clocks says which one runs.
 * Context: reset, before interrupts.
 */
void rcc_clock_init(uint32_t wait_loops, struct rcc_clocks *clocks);

/** Reset cause flags (RCC_CSR_*RSTF) of this boot; clears them in the register. */
uint32_t rcc_take_reset_flags(void);

#endif /* OMNICASTER_DRIVERS_RCC_H */

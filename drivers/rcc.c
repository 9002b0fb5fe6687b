/*
 * Clock tree bring-up with bounded waits (RM0090 6.2, 6.3).
 */
#include "rcc.h"

static bool wait_set(const volatile uint32_t *reg, uint32_t mask, uint32_t value, uint32_t loops)
{
    for (uint32_t i = 0; i < loops; i++) {
        if ((*reg & mask) == value) {
            return true;
        }
    }
    return false;
}

/* PLL from a source of @p in_mhz MHz to VCO 336 MHz: SYSCLK 168 MHz, USB 48 MHz. */
static bool pll_start(uint32_t in_mhz, bool from_hse, uint32_t loops)
{
    RCC->CR &= ~RCC_CR_PLLON;
    if (!wait_set(&RCC->CR, RCC_CR_PLLRDY, 0u, loops)) {
        return false;
    }
    /* PLLP field 00: divide by 2. */
    RCC->PLLCFGR = (in_mhz << RCC_PLLCFGR_PLLM_POS) | (336u << RCC_PLLCFGR_PLLN_POS) |
                   (7u << RCC_PLLCFGR_PLLQ_POS) | (from_hse ? RCC_PLLCFGR_PLLSRC_HSE : 0u);
    RCC->CR |= RCC_CR_PLLON;
    return wait_set(&RCC->CR, RCC_CR_PLLRDY, RCC_CR_PLLRDY, loops);
}

void rcc_clock_init(uint32_t wait_loops, struct rcc_clocks *clocks)
{
    /* Run from HSI while the tree is changed; it is on after reset. */
    RCC->CR |= RCC_CR_HSION;
    (void)wait_set(&RCC->CR, RCC_CR_HSIRDY, RCC_CR_HSIRDY, wait_loops);
    mmio_modify(&RCC->CFGR, RCC_CFGR_SW_MASK, RCC_CFGR_SW_HSI);

    RCC->CR |= RCC_CR_HSEON;
    const bool hse = wait_set(&RCC->CR, RCC_CR_HSERDY, RCC_CR_HSERDY, wait_loops);
    if (!hse) {
        RCC->CR &= ~RCC_CR_HSEON;
    }
    const bool pll = pll_start(hse ? 8u : 16u, hse, wait_loops);

    if (pll) {
        /* Wait states before the clock goes up: 5 WS for 150-168 MHz at 2.7-3.6 V. */
        FLASH->ACR = FLASH_ACR_PRFTEN | FLASH_ACR_ICEN | FLASH_ACR_DCEN | 5u;
        mmio_modify(&RCC->CFGR, RCC_CFGR_HPRE_MASK | RCC_CFGR_PPRE1_MASK | RCC_CFGR_PPRE2_MASK,
                    RCC_CFGR_PPRE1_DIV4 | RCC_CFGR_PPRE2_DIV2);
        mmio_modify(&RCC->CFGR, RCC_CFGR_SW_MASK, RCC_CFGR_SW_PLL);
        (void)wait_set(&RCC->CFGR, RCC_CFGR_SWS_MASK, RCC_CFGR_SWS_PLL, wait_loops);
        clocks->source = hse ? RCC_SOURCE_HSE_PLL : RCC_SOURCE_HSI_PLL;
        clocks->sysclk_hz = 168000000u;
        clocks->pclk1_hz = 42000000u;
        clocks->pclk2_hz = 84000000u;
        clocks->tim_apb1_hz = 84000000u;
        clocks->tim_apb2_hz = 168000000u;
    } else {
        /* 16 MHz, no prescalers: timers run at their bus clock. */
        mmio_modify(&RCC->CFGR, RCC_CFGR_HPRE_MASK | RCC_CFGR_PPRE1_MASK | RCC_CFGR_PPRE2_MASK, 0u);
        FLASH->ACR = FLASH_ACR_PRFTEN | FLASH_ACR_ICEN | FLASH_ACR_DCEN; /* 0 wait states */
        clocks->source = RCC_SOURCE_HSI;
        clocks->sysclk_hz = 16000000u;
        clocks->pclk1_hz = 16000000u;
        clocks->pclk2_hz = 16000000u;
        clocks->tim_apb1_hz = 16000000u;
        clocks->tim_apb2_hz = 16000000u;
    }
}

uint32_t rcc_take_reset_flags(void)
{
    const uint32_t flags = RCC->CSR & 0xFE000000u;
    RCC->CSR |= RCC_CSR_RMVF;
    return flags;
}

#include "iwdg.h"

uint32_t iwdg_start(uint32_t timeout_min_us)
{
    /* Ticks of LSI/4 at the fastest LSI, rounded up: never shorter than asked.
     * 300 ms keeps the product in 32 bits; the reload register holds 4095. */
    const uint32_t us = timeout_min_us < 300000u ? timeout_min_us : 300000u;
    uint32_t ticks = (us * (IWDG_LSI_MAX_HZ / 4u) + 999999u) / 1000000u;
    if (ticks < 1u) {
        ticks = 1u;
    }
    if (ticks > 4095u) {
        ticks = 4095u;
    }
    DBGMCU->APB1_FZ |= DBGMCU_APB1_FZ_IWDG_STOP | DBGMCU_APB1_FZ_TIM7_STOP;
    /* Re-programmed while running (a HIL session): an update still in
     * progress would ignore the new values (PVU, RVU). */
    for (uint32_t i = 0; i < 100000u && IWDG->SR != 0u; i++) {
    }
    IWDG->KR = IWDG_KR_START;
    IWDG->KR = IWDG_KR_UNLOCK;
    IWDG->PR = 0u; /* /4 */
    IWDG->RLR = ticks;
    for (uint32_t i = 0; i < 100000u && IWDG->SR != 0u; i++) {
    }
    IWDG->KR = IWDG_KR_RELOAD;
    return ticks;
}

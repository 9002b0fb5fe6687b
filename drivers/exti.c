#include "exti.h"

void exti_line_init(unsigned line, unsigned port, bool rising, bool falling)
{
    const uint32_t bit = 1u << line;
    const uint32_t shift = 4u * (line % 4u);
    mmio_modify(&SYSCFG->EXTICR[line / 4u], 15u << shift, (uint32_t)port << shift);
    EXTI->RTSR = rising ? (EXTI->RTSR | bit) : (EXTI->RTSR & ~bit);
    EXTI->FTSR = falling ? (EXTI->FTSR | bit) : (EXTI->FTSR & ~bit);
    EXTI->PR = bit;
    EXTI->IMR |= bit;
}

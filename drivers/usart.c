#include "usart.h"

void usart_init(struct usart *u, struct usart_regs *regs, uint32_t pclk_hz, uint32_t baud,
                struct dma_stream_regs *rx_dma, uint32_t channel)
{
    u->regs = regs;
    u->rx_dma = rx_dma;
    u->rx_tail = 0u;
    u->rx_read = 0u;
    u->rx_halves = 0u;
    /* The stream's flags: streams 0-3 in LISR, 4-7 in HISR, at bits 0, 6, 16, 22. */
    struct dma_regs *dma = (struct dma_regs *)((uintptr_t)rx_dma & ~(uintptr_t)0xFFu);
    const uint32_t stream = (uint32_t)(rx_dma - &dma->S[0]);
    static const uint8_t flag_shift[4] = {0u, 6u, 16u, 22u};
    u->rx_isr = stream < 4u ? &dma->LISR : &dma->HISR;
    u->rx_ifcr = stream < 4u ? &dma->LIFCR : &dma->HIFCR;
    u->rx_flag_shift = flag_shift[stream % 4u];
    u->tx_head = 0u;
    u->tx_tail = 0u;
    u->rx_overruns = 0u;

    regs->CR1 = 0u;
    /* Oversampling by 16: BRR holds USARTDIV in 12.4 fixed point, rounded. */
    regs->BRR = (pclk_hz + baud / 2u) / baud;
    regs->CR2 = 0u;
    regs->CR3 = USART_CR3_DMAR;

    rx_dma->CR = 0u;
    rx_dma->PAR = (uint32_t)(uintptr_t)&regs->DR;
    rx_dma->M0AR = (uint32_t)(uintptr_t)u->rx_buf;
    rx_dma->NDTR = USART_RX_RING_BYTES;
    rx_dma->FCR = 0u;
    rx_dma->CR = (channel << DMA_SXCR_CHSEL_POS) | DMA_SXCR_MINC | DMA_SXCR_CIRC | DMA_SXCR_HTIE |
                 DMA_SXCR_TCIE | DMA_SXCR_EN;

    regs->CR1 = USART_CR1_UE | USART_CR1_TE | USART_CR1_RE;
}

void usart_rx_dma_irq(struct usart *u)
{
    const uint32_t flags = (*u->rx_isr >> u->rx_flag_shift) & (DMA_HTIF | DMA_TCIF);
    *u->rx_ifcr = flags << u->rx_flag_shift;
    /* One boundary a flag; both when the interrupt came late (a debugger halt). */
    u->rx_halves += ((flags & DMA_HTIF) != 0u ? 1u : 0u) + ((flags & DMA_TCIF) != 0u ? 1u : 0u);
}

size_t usart_read(struct usart *u, uint8_t *out, size_t max)
{
    const uint32_t ring = USART_RX_RING_BYTES, half = USART_RX_RING_BYTES / 2u;
    /* ORE: the DMA did not take a byte in time. Read SR then DR to clear it
     * (the byte in DR is one the DMA has taken already). */
    if ((u->regs->SR & USART_SR_ORE) != 0u) {
        (void)u->regs->DR;
        u->rx_overruns++;
    }
    /* NDTR counts down from the buffer size as the DMA writes. The bytes
     * written since init: the half rings counted, plus the head's place in its
     * half; a head in the other half than the count's says the boundary's
     * interrupt is still to run (the count is one behind). */
    uint32_t halves, head;
    do {
        halves = u->rx_halves;
        head = (ring - u->rx_dma->NDTR) % ring;
    } while (halves != u->rx_halves);
    halves += (head / half) != (halves & 1u) ? 1u : 0u;
    const uint32_t written = halves * half + head % half;
    if (written - u->rx_read > ring) {
        /* The ring was overtaken between two reads: what it holds is old and
         * new bytes mixed. Dropped; the parser resynchronises on a frame. */
        u->rx_overruns++;
        u->rx_read = written;
        u->rx_tail = head;
        return 0u;
    }
    /* By count, not by position: a full ring (head back at the tail) is read whole. */
    const uint32_t avail = written - u->rx_read;
    size_t n = 0;
    while (n < avail && n < max) {
        out[n++] = u->rx_buf[u->rx_tail];
        u->rx_tail = (u->rx_tail + 1u) % ring;
    }
    u->rx_read += (uint32_t)n;
    return n;
}

bool usart_write(struct usart *u, const uint8_t *data, size_t len)
{
    const uint32_t head = u->tx_head;
    const uint32_t used = (head - u->tx_tail) % USART_TX_RING_BYTES;
    if (len > USART_TX_RING_BYTES - 1u - used) {
        return false;
    }
    for (size_t i = 0; i < len; i++) {
        u->tx_buf[(head + i) % USART_TX_RING_BYTES] = data[i];
    }
    /* Publish the bytes, then let the interrupt take them. */
    u->tx_head = (head + (uint32_t)len) % USART_TX_RING_BYTES;
    u->regs->CR1 |= USART_CR1_TXEIE;
    return true;
}

void usart_tx_irq(struct usart *u)
{
    if ((u->regs->SR & USART_SR_TXE) == 0u) {
        return;
    }
    const uint32_t tail = u->tx_tail;
    if (tail == u->tx_head) {
        u->regs->CR1 &= ~USART_CR1_TXEIE;
        return;
    }
    u->regs->DR = u->tx_buf[tail];
    u->tx_tail = (tail + 1u) % USART_TX_RING_BYTES;
}

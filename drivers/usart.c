#include "usart.h"

void usart_init(struct usart *u, struct usart_regs *regs, uint32_t pclk_hz, uint32_t baud,
                struct dma_stream_regs *rx_dma, uint32_t channel)
{
    u->regs = regs;
    u->rx_dma = rx_dma;
    u->rx_tail = 0u;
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
    rx_dma->CR = (channel << DMA_SXCR_CHSEL_POS) | DMA_SXCR_MINC | DMA_SXCR_CIRC | DMA_SXCR_EN;

    regs->CR1 = USART_CR1_UE | USART_CR1_TE | USART_CR1_RE;
}

size_t usart_read(struct usart *u, uint8_t *out, size_t max)
{
    /* NDTR counts down from the buffer size as the DMA writes. */
    const uint32_t head = (USART_RX_RING_BYTES - u->rx_dma->NDTR) % USART_RX_RING_BYTES;
    size_t n = 0;
    while (u->rx_tail != head && n < max) {
        out[n++] = u->rx_buf[u->rx_tail];
        u->rx_tail = (u->rx_tail + 1u) % USART_RX_RING_BYTES;
    }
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

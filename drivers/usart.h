/*
 * USART with a DMA circular receive buffer and an interrupt-driven transmit
 * ring (RM0090 sections 10 and 30).
 */
#ifndef OMNICASTER_DRIVERS_USART_H
#define OMNICASTER_DRIVERS_USART_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "mmio.h"

struct usart_regs {
    volatile uint32_t SR;
    volatile uint32_t DR;
    volatile uint32_t BRR;
    volatile uint32_t CR1;
    volatile uint32_t CR2;
    volatile uint32_t CR3;
    volatile uint32_t GTPR;
};
DRIVERS_CHECK_OFFSET(struct usart_regs, BRR, 0x08);
DRIVERS_CHECK_OFFSET(struct usart_regs, CR3, 0x14);

struct dma_stream_regs {
    volatile uint32_t CR;
    volatile uint32_t NDTR;
    volatile uint32_t PAR;
    volatile uint32_t M0AR;
    volatile uint32_t M1AR;
    volatile uint32_t FCR;
};
struct dma_regs {
    volatile uint32_t LISR;
    volatile uint32_t HISR;
    volatile uint32_t LIFCR;
    volatile uint32_t HIFCR;
    struct dma_stream_regs S[8];
};
DRIVERS_CHECK_OFFSET(struct dma_regs, S, 0x10);
_Static_assert(sizeof(struct dma_stream_regs) == 0x18, "DMA stream block is 0x18 bytes");

#define USART2 ((struct usart_regs *)0x40004400u)
#define DMA1   ((struct dma_regs *)0x40026000u)

#define USART_SR_ORE    (1u << 3)
#define USART_SR_TXE    (1u << 7)
#define USART_CR1_RE    (1u << 2)
#define USART_CR1_TE    (1u << 3)
#define USART_CR1_TXEIE (1u << 7)
#define USART_CR1_UE    (1u << 13)
#define USART_CR3_DMAR  (1u << 6)

#define DMA_HTIF           (1u << 4) /**< of a stream's six flag bits in LISR/HISR */
#define DMA_TCIF           (1u << 5)
#define DMA_SXCR_EN        (1u << 0)
#define DMA_SXCR_HTIE      (1u << 3)
#define DMA_SXCR_TCIE      (1u << 4)
#define DMA_SXCR_CIRC      (1u << 8)
#define DMA_SXCR_MINC      (1u << 10)
#define DMA_SXCR_CHSEL_POS 25u

/** Transmit ring size; a power of two. */
#define USART_TX_RING_BYTES 1024u
/** Receive DMA buffer size; a power of two. */
#define USART_RX_RING_BYTES 512u

/** One USART with its rings; the buffers live in SRAM (DMA cannot reach CCM). */
struct usart {
    struct usart_regs *regs;
    struct dma_stream_regs *rx_dma;
    uint8_t rx_buf[USART_RX_RING_BYTES];
    uint32_t rx_tail;            /**< next byte to read (main loop only) */
    uint32_t rx_read;            /**< bytes read since init (main loop only) */
    volatile uint32_t rx_halves; /**< half-ring boundaries the DMA passed (usart_rx_dma_irq()) */
    volatile uint32_t *rx_isr, *rx_ifcr; /**< the stream's LISR/HISR and LIFCR/HIFCR */
    uint32_t rx_flag_shift;              /**< its flags' place in them */
    uint8_t tx_buf[USART_TX_RING_BYTES];
    volatile uint32_t tx_head; /**< written by the main loop */
    volatile uint32_t tx_tail; /**< written by the TX interrupt */
    uint32_t rx_overruns;      /**< receive overruns: ORE (the DMA missed a byte), and the ring
                                    overtaken between two reads (its unread bytes dropped) */
};

/**
 * 8N1 at @p baud from @p pclk_hz, receive by DMA stream @p rx_dma on
 * @p channel (circular; its half- and full-transfer interrupts count the
 * half rings, usart_rx_dma_irq()), transmit from the ring by TXE interrupt.
 * Context: init.
 */
void usart_init(struct usart *u, struct usart_regs *regs, uint32_t pclk_hz, uint32_t baud,
                struct dma_stream_regs *rx_dma, uint32_t channel);

/**
 * Copy up to @p max received bytes. Counts an overrun (rx_overruns) for ORE,
 * and for the ring overtaken since the last call: more bytes written than
 * read by over a ring (from usart_rx_dma_irq()'s count of half rings), whose
 * unread bytes are then dropped. Context: main loop only; never blocks.
 */
size_t usart_read(struct usart *u, uint8_t *out, size_t max);

/**
 * Queue @p len bytes for sending, all or nothing.
 * @return false (nothing queued) if the ring has no room. Context: main loop only.
 */
bool usart_write(struct usart *u, const uint8_t *data, size_t len);

/**
 * The receive DMA stream's half- and full-transfer interrupt: counts the half
 * rings written, so that the reader knows how far the DMA went while the main
 * loop stood still. Context: the stream's interrupt.
 */
void usart_rx_dma_irq(struct usart *u);

/** The TXE interrupt's work. Context: the USART interrupt. */
void usart_tx_irq(struct usart *u);

#endif /* OMNICASTER_DRIVERS_USART_H */

/*
 * The link driver's receive ring (drivers/usart.c) on host memory standing in
 * for USART3 and DMA1: what the DMA writes comes back in order, and its
 * overruns (ORE, the ring overtaken between two reads) are counted, the
 * stream's interrupt run on time, late, or not yet at the read.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "usart.h"

/* The DMA controller as the driver finds it from its stream: 256-aligned. */
static _Alignas(256) struct dma_regs dma;
static struct usart_regs regs;
static struct usart u;
static uint8_t next_byte; /* what the "line" sends next */

#define STREAM     1u
#define FLAG_SHIFT 6u /* stream 1's flags in LISR */

static int setup(void **state)
{
    (void)state;
    memset(&dma, 0, sizeof(dma));
    memset(&regs, 0, sizeof(regs));
    usart_init(&u, &regs, 42000000u, 460800u, &dma.S[STREAM], 4u);
    assert_int_equal(dma.S[STREAM].NDTR, USART_RX_RING_BYTES);
    next_byte = 0u;
    return 0;
}

/* The stream's interrupt; LIFCR's write clears the flags it names. */
static void dma_isr(void)
{
    usart_rx_dma_irq(&u);
    dma.LISR &= ~dma.LIFCR;
    dma.LIFCR = 0u;
}

/* The DMA takes @p n bytes off the line; its interrupt runs at each half and
 * full ring when @p isr_on_time, else its flags wait. */
static void dma_write(uint32_t n, bool isr_on_time)
{
    struct dma_stream_regs *s = &dma.S[STREAM];
    for (uint32_t i = 0; i < n; i++) {
        const uint32_t pos = USART_RX_RING_BYTES - s->NDTR;
        u.rx_buf[pos] = next_byte++;
        s->NDTR--;
        uint32_t flag = 0u;
        if (USART_RX_RING_BYTES - s->NDTR == USART_RX_RING_BYTES / 2u) {
            flag = DMA_HTIF;
        }
        if (s->NDTR == 0u) {
            flag = DMA_TCIF;
            s->NDTR = USART_RX_RING_BYTES; /* circular */
        }
        dma.LISR |= flag << FLAG_SHIFT;
        if (flag != 0u && isr_on_time) {
            dma_isr();
        }
    }
}

/* Read everything there is; @return how many, each checked to follow @p *expect. */
static size_t read_all(uint8_t *expect)
{
    uint8_t buf[64];
    size_t total = 0, n;
    while ((n = usart_read(&u, buf, sizeof(buf))) > 0u) {
        for (size_t i = 0; i < n; i++) {
            assert_int_equal(buf[i], *expect);
            (*expect)++;
        }
        total += n;
    }
    return total;
}

/* @p n bytes written and all read back, in order. */
static void passes(uint32_t n, bool isr_on_time, uint8_t *expect)
{
    dma_write(n, isr_on_time);
    assert_int_equal(read_all(expect), n);
}

static void bytes_come_back_in_order_across_many_wraps(void **state)
{
    (void)state;
    uint8_t expect = 0u;
    for (int k = 0; k < 40; k++) {
        dma_write(100u, true);
        assert_int_equal(read_all(&expect), 100u);
    }
    assert_int_equal(u.rx_overruns, 0u);
}

static void a_whole_ring_unread_is_read_whole_not_lost(void **state)
{
    (void)state;
    uint8_t expect = 0u;
    passes(USART_RX_RING_BYTES, true, &expect); /* the head is back at the tail */
    assert_int_equal(u.rx_overruns, 0u);
}

static void the_ring_overtaken_by_a_stalled_reader_is_counted_and_dropped(void **state)
{
    (void)state;
    uint8_t expect = 0u;
    passes(30u, true, &expect);
    /* The main loop stands still for 600 bytes: the interrupt counts the halves. */
    dma_write(600u, true);
    uint8_t buf[64];
    assert_int_equal(usart_read(&u, buf, sizeof(buf)), 0u);
    assert_int_equal(u.rx_overruns, 1u);
    /* The reader resumes with what comes next. */
    expect = next_byte;
    passes(50u, true, &expect);
    assert_int_equal(u.rx_overruns, 1u);
    /* Three rings and a bit: one overrun more, not three. */
    dma_write(3u * USART_RX_RING_BYTES + 7u, true);
    (void)read_all(&expect);
    assert_int_equal(u.rx_overruns, 2u);
}

static void a_boundary_whose_interrupt_has_not_run_yet_is_no_overrun(void **state)
{
    (void)state;
    uint8_t expect = 0u;
    passes(200u, true, &expect);
    /* Past the half ring; its interrupt is pending when the reader looks. */
    passes(100u, false, &expect);
    dma_isr();
    /* And past the full ring, likewise. */
    passes(250u, false, &expect);
    dma_isr();
    passes(80u, true, &expect);
    assert_int_equal(u.rx_overruns, 0u);
}

static void an_interrupt_late_for_both_boundaries_still_counts_them(void **state)
{
    (void)state;
    uint8_t expect = 0u;
    passes(10u, true, &expect);
    /* A debugger halt: both flags wait, the interrupt runs once after it. */
    dma_write(520u, false);
    dma_isr();
    uint8_t buf[64];
    assert_int_equal(usart_read(&u, buf, sizeof(buf)), 0u);
    assert_int_equal(u.rx_overruns, 1u);
}

static void ore_is_counted_and_cleared(void **state)
{
    (void)state;
    uint8_t expect = 0u;
    regs.SR |= USART_SR_ORE;
    dma_write(5u, true);
    uint8_t buf[64];
    assert_int_equal(usart_read(&u, buf, sizeof(buf)), 5u);
    assert_int_equal(u.rx_overruns, 1u);
    regs.SR &= ~USART_SR_ORE; /* its SR-then-DR reads cleared it, as the chip does */
    expect = 5u;
    passes(5u, true, &expect);
    assert_int_equal(u.rx_overruns, 1u);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(bytes_come_back_in_order_across_many_wraps, setup),
        cmocka_unit_test_setup(a_whole_ring_unread_is_read_whole_not_lost, setup),
        cmocka_unit_test_setup(the_ring_overtaken_by_a_stalled_reader_is_counted_and_dropped,
                               setup),
        cmocka_unit_test_setup(a_boundary_whose_interrupt_has_not_run_yet_is_no_overrun, setup),
        cmocka_unit_test_setup(an_interrupt_late_for_both_boundaries_still_counts_them, setup),
        cmocka_unit_test_setup(ore_is_counted_and_cleared, setup),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

/*
 * The robot's controller board (STM32F407VG, 8 MHz crystal): pin and timer
 * map and interrupt priorities, all in this one header (docs/board.md).
 */
#ifndef OMNICASTER_BOARD_F407_H
#define OMNICASTER_BOARD_F407_H

#include <stdint.h>

#include "gpio.h"
#include "tim.h"

#define BOARD_ID 1u

/* Encoders, motor order (hal.h): TIMx CH1/CH2 quadrature, CH3 index capture. */
#define BOARD_ENCODER_FILTER 3u /**< IC filter: fCK_INT, N = 8 (about 48 ns at 168 MHz) */

/** Link: USART3 on PD8 (TX) / PD9 (RX), receive by DMA1 stream 1 channel 4. */
#define BOARD_LINK_BAUD 460800u

/** PWM carrier. */
#define BOARD_PWM_HZ 20000u

/**
 * Interrupt priorities (0 most urgent, 15 least). Order and reason:
 *  0  e-stop edge (EXTI4): cuts the motor drivers; must pre-empt everything.
 *  2  control tick (TIM7): the fixed-rate step; pre-empts only the link.
 *  3  link reception's DMA (DMA1 stream 1, half and full ring): a count of
 *     half rings, so a stalled main loop's overrun is seen; a few instructions
 *     every 256 bytes, below the tick so that it never delays the step.
 *  6  link transmit (USART3 TXE): losing latency here costs only throughput.
 * The main loop's critical sections raise BASEPRI to the tick's level, so
 * they hold off the tick and the link but never the e-stop.
 */
#define BOARD_PRIO_ESTOP   0u
#define BOARD_PRIO_TICK    2u
#define BOARD_PRIO_LINK_RX 3u
#define BOARD_PRIO_LINK    6u

#define BOARD_IRQ_EXTI4   10u
#define BOARD_IRQ_DMA1_S1 12u
#define BOARD_IRQ_USART3  39u
#define BOARD_IRQ_TIM7    55u

#endif /* OMNICASTER_BOARD_F407_H */

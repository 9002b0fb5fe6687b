/*
 * omnicaster hil --emulate: the F407 image itself, unchanged, in the
 * register-level emulator (tests-host/f407emu/), in closed loop with the
 * simulated robot. Unlike --qemu, no HIL sample reaches the firmware: it
 * reads the robot through its own encoder timers and drives it through its
 * own PWM, direction and enable pins, and the link is its USART3 at the
 * baud its BRR gives. The log is taken as a debug probe would: after every
 * control tick the step's inputs and outputs are read from the image's RAM,
 * and its telemetry by calling the image's own ctl_telemetry().
 */
#ifndef OMNICASTER_HIL_EMU_H
#define OMNICASTER_HIL_EMU_H

#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>

#include "ctl.h"
#include "f407emu.h"
#include "hil.h"
#include "oclog.h"
#include "protocol.h"

/** Injections only a board shows (--inject KIND@S on --emulate). */
enum hil_emu_inject {
    HIL_EMU_INJECT_NONE = 0,
    HIL_EMU_INJECT_ESTOP_PULSE, /**< the e-stop loop opens for 0.3 ms */
    HIL_EMU_INJECT_TICK_STALL,  /**< the control interrupt is no longer taken */
    HIL_EMU_INJECT_HSE_FAIL,    /**< the crystal never starts (from power-on) */
    HIL_EMU_INJECT_RX_FLOOD,    /**< 1 s of random bytes on the link at full baud */
    HIL_EMU_INJECT_HALT,        /**< a debugger halts the core for 50 ms */
    HIL_EMU_INJECT_RX_STALL,    /**< the link flooded for 0.1 s, the main loop stalled for its
                                     first 15 ms: the DMA ring overtaken with no read between */
    HIL_EMU_INJECT_ESTOP_RACE,  /**< the e-stop loop opens (and stays open) at an exact
                                     instruction of hal_motors_write (race_insns) */
};

#define HIL_EMU_TICK_IRQ        55u /**< the control tick's interrupt: TIM7 (docs/board.md) */
#define HIL_EMU_ESTOP_PULSE_S   0.0003
#define HIL_EMU_RX_FLOOD_S      1.0
#define HIL_EMU_HALT_S          0.05
#define HIL_EMU_RX_STALL_S      0.1
#define HIL_EMU_RX_STALL_MAIN_S 0.015
#define HIL_EMU_BOOT_MAX_PS     1000000000000ull /**< the first tick must come within 1 s */

/** What a board-level injection did, measured at the pins (-1: never). */
struct hil_emu_events {
    double reset_ms;      /**< the first reset after the injection */
    double motors_off_ms; /**< the first moment every output was off (enable low or all duty 0) */
    double motors_on_again_ms; /**< driven again after that, without a new command */
    double enable_off_ms;      /**< the first moment the drivers' effective enable (the board's
                                    monostable) was off */
    uint32_t resets;
    uint32_t ticks_missing;   /**< sim steps that found no control tick */
    uint32_t app_faults_end;  /**< the firmware's APP_FAULT_* bits at the end */
    double detect_ms;         /**< the first new APP_FAULT_* bit the image raised */
    uint32_t first_app_fault; /**< those bits */
};

struct hil_emu {
    struct f407emu *emu;
    struct hil_link *link;
    FILE *log;
    bool header_written;
    struct oclog_step *pending; /**< steps before the header could be written */
    size_t pending_n, pending_cap;
    uint32_t rate_hz;
    uint64_t period_ps;
    uint32_t param_hash;
    /* Where the image keeps what the log needs (its symbols and struct app's layout). */
    uint32_t app_addr, telemetry_fn, scratch_addr;
    /* The plant's encoders as counted since power-on. */
    bool counts_started;
    uint16_t last_counts[6];
    /* Control ticks the probe has seen. */
    uint32_t ticks;
    uint32_t tick_seen; /**< ticks at the last sim step */
    struct ctl_outputs last_out;
    uint32_t last_app_faults;
    bool last_motors_on;
    double insns_sum;
    uint32_t insns_max;
    uint32_t insns_n;
    /* The enable's pulses: the longest time between the edges of two driving
     * ticks in a row, against the monostable's shortest time (docs/board.md). */
    uint32_t edges_last;
    uint64_t edge_last_ps;
    uint64_t edge_gap_max_ps;
    uint32_t last_command_seq;
    long sim_step;
    enum hil_emu_inject inject;
    double inject_at_s;
    bool injected;
    uint64_t inject_ps;
    struct hil_emu_events events;
    uint32_t app_faults_at_inject;
    uint32_t host_latency_ms; /**< frames from the host reach the line this late */
    struct hil_emu_delayed {
        uint64_t release_ps;
        uint16_t len;
        uint8_t bytes[PROTO_WIRE_MAX];
    } delayed[64];
    unsigned delayed_n;
    double boot_ms;         /**< power-on to the end of the first control tick */
    uint64_t step_end_ps;   /**< when the last sim step's part of the run ended */
    bool await_boot_counts; /**< reset: the next tick's entry gives app_init()'s counts */
    bool reopen_session;    /**< reset: the host opens a new session at its next step */
    bool halted;
    bool thread_stalled;
    bool stall_released;
    uint32_t race_insns; /**< estop-race: instructions into hal_motors_write */
    bool race_armed;
    /** HIL mode on the emulated board (hil --emulate --samples yes): HIL_START
     * and HIL_SAMPLEs over USART3; the pins are checked at every tick. */
    bool samples;
    struct hil_emu_pins {
        uint32_t checks;     /**< ticks and steps at which the pins were read */
        uint32_t enable_on;  /**< of them with the drivers' effective enable on */
        uint32_t compare_on; /**< of them with a PWM compare not zero */
        uint32_t edges;      /**< PD4's rising edges since power-on */
    } pins;
    uint64_t flood_end_ps, flood_next_ps;
    uint32_t flood_rng;
    char error[240];
};

#define HIL_EMU_LSI_HZ_USAGE "--lsi-hz takes the LSI's frequency, 17000 to 47000 Hz"

/** Parse --lsi-hz's value (17000..47000, RM0090's LSI range). @return false if it is not one. */
bool hil_emu_parse_lsi_hz(const char *text, uint32_t *hz);

/** Parse "estop-pulse@S" etc. @return false if @p text is not a board injection. */
bool hil_emu_parse_inject(const char *text, enum hil_emu_inject *kind, double *at_s);
const char *hil_emu_inject_name(enum hil_emu_inject kind);

/**
 * Open @p link on the F407 image @p elf in the emulator (state in @p emu;
 * LSI @p lsi_hz, 0 for the default; the HSE failed for
 * HIL_EMU_INJECT_HSE_FAIL) and boot it: the link's send and wait then run
 * the emulator, and @p log receives every control tick. @return 0, or -1
 * with link->error set.
 */
int hil_link_open_emulate(struct hil_link *link, struct hil_emu *emu, const char *elf,
                          uint32_t lsi_hz, enum hil_emu_inject inject, double inject_at_s,
                          FILE *log);

/** Load and boot (hil_link_open_emulate's part). @return 0, or -1 with emu->error. */
int hil_emu_open(struct hil_emu *emu, struct hil_link *link, const char *elf, uint32_t lsi_hz,
                 enum hil_emu_inject inject, double inject_at_s, FILE *log);
void hil_emu_close(struct hil_emu *emu);

/**
 * Put a frame's @p n wire bytes on the board's RX line, after the host
 * latency. @return false when more than 64 frames wait (the run's error).
 */
bool hil_emu_send(struct hil_emu *emu, const uint8_t *wire, size_t n);

/** The name of the lowest APP_FAULT_* bit of @p app_faults ("none" for 0). */
const char *hil_emu_app_fault_name(uint32_t app_faults);

/** Run the emulator until @p until_ps, or a transmitted byte when @p wake_tx. @return 0 or -1. */
int hil_emu_run(struct hil_emu *emu, uint64_t until_ps, bool wake_tx);

/** The sim_options.remote_start / remote_step of --emulate; ctx is a struct hil_run. */
int hil_emu_remote_start(void *ctx, const uint16_t counts[6], const float pose[3],
                         const float *phi_rad);
int hil_emu_remote_step(void *ctx, const struct ctl_inputs *in, float dt_s,
                        struct ctl_outputs *out);

#endif /* OMNICASTER_HIL_EMU_H */

/*
 * The firmware application (hal/app.c) on the fake board: commands and
 * acks, bad frames, limits, e-stop, overrun, the watchdog policy, telemetry
 * and the fault report of a crashed boot.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "app.h"
#include "app_plant.h"
#include "fake_hal.h"
#include "hal.h"
#include "protocol.h"

static struct app *app;
static uint8_t host_seq;
/* The test host's session: host_send() puts it on every frame that needs one. */
static uint32_t session_id;
static uint32_t cmd_seq; /* the last sent */
/* The test host sends a heartbeat every 20 ticks in run() unless a test stops it. */
static bool heartbeats = true;

static void host_send(uint8_t type, const uint8_t *payload, size_t len)
{
    uint8_t wire[PROTO_WIRE_MAX];
    size_t n;
    if (proto_session_prefix_len(type) != 0u) {
        const struct proto_session_ref ref = {session_id,
                                              type == PROTO_HIL_SAMPLE ? 0u : ++cmd_seq};
        n = proto_encode_session(type, host_seq++, &ref, payload, len, wire);
    } else {
        n = proto_encode(type, host_seq++, payload, len, wire);
    }
    assert_true(n > 0);
    fake_hal_receive(wire, n);
}

/* Open a session with @p timeout_ms (0: the default) and take its id from the answer. */
static struct proto_session open_session(uint16_t timeout_ms)
{
    static uint32_t nonce = 0x5EED0000u;
    const struct proto_open_session m = {++nonce, timeout_ms};
    uint8_t payload[PROTO_PAYLOAD_MAX];
    host_send(PROTO_OPEN_SESSION, payload, proto_pack_open_session(&m, payload));
    const size_t from = fake_hal.tx_len;
    app_poll(app);
    struct proto_parser p;
    proto_parser_init(&p);
    struct proto_session s;
    memset(&s, 0, sizeof(s));
    struct proto_frame f;
    for (size_t i = from; i < fake_hal.tx_len; i++) {
        if (proto_parser_feed(&p, fake_hal.tx[i], &f) && f.type == PROTO_SESSION) {
            assert_true(proto_unpack_session(&f, &s));
            assert_int_equal(s.host_nonce, nonce);
            assert_true(s.session_id != 0u);
            session_id = s.session_id;
            cmd_seq = 0u;
        }
    }
    return s;
}

static int setup(void **state)
{
    (void)state;
    fake_hal_reset();
    app = app_instance();
    assert_true(app_init(app, 1000, 0, 0, 0, NULL));
    session_id = 0u;
    cmd_seq = 0u;
    heartbeats = true;
    (void)open_session(0u);
    assert_true(session_id != 0u);
    return 0;
}

/* @return the command's cmd_seq. */
static uint32_t send_command(uint8_t kind)
{
    struct proto_command c;
    memset(&c, 0, sizeof(c));
    c.kind = kind;
    uint8_t payload[PROTO_PAYLOAD_MAX];
    host_send(PROTO_COMMAND, payload, proto_pack_command(&c, payload));
    return cmd_seq;
}

/* Run @p ticks control ticks, each followed by one main-loop pass. */
static void run(int ticks)
{
    for (int i = 0; i < ticks; i++) {
        if (heartbeats && session_id != 0u && app->tick_count % 20u == 19u) {
            host_send(PROTO_HEARTBEAT, NULL, 0);
        }
        app_control_tick(app);
        app_poll(app);
    }
}

/* Every frame the board sent since the last call, with @p type; the last in @p out. */
static size_t tx_pos;
static int board_frames(uint8_t type, struct proto_frame *out)
{
    static struct proto_parser p;
    if (tx_pos == 0) {
        proto_parser_init(&p);
    }
    int n = 0;
    struct proto_frame f;
    for (; tx_pos < fake_hal.tx_len; tx_pos++) {
        if (proto_parser_feed(&p, fake_hal.tx[tx_pos], &f) && f.type == type) {
            n++;
            if (out != NULL) {
                *out = f;
            }
        }
    }
    return n;
}

/* The result of the last ACK sent for @p type (-1 when there is none). */
static int last_ack(uint8_t type)
{
    static struct proto_parser p;
    proto_parser_init(&p);
    int result = -1;
    struct proto_frame f;
    for (size_t i = 0; i < fake_hal.tx_len; i++) {
        struct proto_ack a;
        if (proto_parser_feed(&p, fake_hal.tx[i], &f) && f.type == PROTO_ACK &&
            proto_unpack_ack(&f, &a) && a.type == type) {
            result = a.result;
        }
    }
    return result;
}

static void boots_idle_with_motors_off_and_sends_telemetry_at_the_default_rate(void **state)
{
    (void)state;
    tx_pos = 0;
    run(100);
    assert_int_equal(app->ctl.mode, CTL_MODE_IDLE);
    assert_false(fake_hal.drivers_enabled);
    assert_int_equal(fake_hal.motor_writes, 0);
    struct proto_frame f;
    assert_int_equal(board_frames(PROTO_TELEMETRY, &f), 100 / APP_TELEMETRY_DEFAULT_TICKS);
    struct proto_telemetry t;
    assert_true(proto_unpack_telemetry(&f, &t));
    assert_int_equal(t.tick, 99);
    assert_int_equal(t.mode, CTL_MODE_IDLE);
    assert_int_equal(t.app_faults, 0);
    assert_int_equal(fake_hal.lock_depth, 0); /* every lock released */
}

static void home_command_is_acked_after_the_tick_takes_it_and_drives_the_motors(void **state)
{
    (void)state;
    send_command(CTL_CMD_HOME);
    app_poll(app); /* parsed and posted: no ack yet */
    assert_int_equal(last_ack(PROTO_COMMAND), -1);
    run(1);
    assert_int_equal(last_ack(PROTO_COMMAND), PROTO_OK);
    assert_int_equal(app->ctl.mode, CTL_MODE_HOMING);
    run(5);
    assert_true(fake_hal.drivers_enabled);
    assert_true(fake_hal.motor_writes > 0);
    /* Refused by the controller (not homed): the ack says so. */
    send_command(CTL_CMD_TRAJECTORY);
    run(2);
    assert_int_equal(last_ack(PROTO_COMMAND), PROTO_BAD_VALUE); /* size 0: out of range */
}

/* The ACK the board sent for the frame of @p type sent with @p seq (result -1: none). */
static int ack_for(uint8_t type, uint32_t seq, uint8_t *reason)
{
    struct proto_parser p;
    proto_parser_init(&p);
    int result = -1;
    struct proto_frame f;
    for (size_t i = 0; i < fake_hal.tx_len; i++) {
        struct proto_ack a;
        if (proto_parser_feed(&p, fake_hal.tx[i], &f) && f.type == PROTO_ACK &&
            proto_unpack_ack(&f, &a) && a.type == type && a.cmd_seq == seq) {
            assert_int_equal(result, -1); /* one ACK per frame */
            result = a.result;
            if (reason != NULL) {
                *reason = a.reason;
            }
        }
    }
    return result;
}

static void the_newest_command_wins_and_the_one_it_replaced_is_superseded(void **state)
{
    (void)state;
    const uint32_t home_seq = send_command(CTL_CMD_HOME);
    const uint32_t hold_seq = send_command(CTL_CMD_HOLD);
    app_poll(app);
    /* Both before any tick: HOME is replaced, answered at once. */
    assert_int_equal(ack_for(PROTO_COMMAND, home_seq, NULL), PROTO_SUPERSEDED);
    assert_int_equal(ack_for(PROTO_COMMAND, hold_seq, NULL), -1);
    run(1);
    assert_int_equal(ack_for(PROTO_COMMAND, hold_seq, NULL), PROTO_OK);
    assert_int_equal(app->ctl.mode, CTL_MODE_HOLD);
    assert_int_equal(app->rx_rejected, 1); /* the superseded one */
}

static void home_then_stop_one_tick_later_stops_at_the_next_tick(void **state)
{
    (void)state;
    /* Before: the STOP came while HOME's ACK was pending (the tick had taken
     * HOME, the main loop had not answered yet) and was refused; the robot
     * went on homing. */
    const uint32_t home_seq = send_command(CTL_CMD_HOME);
    app_poll(app);
    app_control_tick(app); /* takes HOME; its ACK waits for the next main-loop pass */
    assert_int_equal(app->ctl.mode, CTL_MODE_HOMING);
    const uint32_t stop_seq =
        send_command(CTL_CMD_STOP); /* one tick later, parsed before HOME's ACK goes out */
    app_poll(app);
    app_control_tick(app); /* the next control tick takes the STOP */
    /* A stop while homing (slow swivels) ends it at once: IDLE, drivers off. */
    assert_int_equal(app->ctl.mode, CTL_MODE_IDLE);
    assert_false(fake_hal.drivers_enabled);
    app_poll(app);
    assert_int_equal(ack_for(PROTO_COMMAND, home_seq, NULL), PROTO_OK);
    assert_int_equal(ack_for(PROTO_COMMAND, stop_seq, NULL), PROTO_OK);
    assert_int_equal(app->rx_rejected, 0);

    /* STOP before any tick took HOME: HOME superseded, STOP carried out. */
    send_command(CTL_CMD_IDLE);
    run(2);
    const uint32_t home2 = send_command(CTL_CMD_HOME);
    const uint32_t stop2 = send_command(CTL_CMD_STOP);
    app_poll(app);
    run(1);
    assert_int_equal(ack_for(PROTO_COMMAND, home2, NULL), PROTO_SUPERSEDED);
    assert_int_equal(ack_for(PROTO_COMMAND, stop2, NULL), PROTO_OK);
    assert_true(app->ctl.mode != CTL_MODE_HOMING);
}

static void a_stop_waiting_for_its_tick_gives_way_only_to_stop_or_idle(void **state)
{
    (void)state;
    const uint32_t stop_seq = send_command(CTL_CMD_STOP);
    const uint32_t home_seq = send_command(CTL_CMD_HOME);
    app_poll(app);
    uint8_t reason = 0;
    assert_int_equal(ack_for(PROTO_COMMAND, home_seq, &reason), PROTO_REFUSED);
    assert_int_equal(reason, PROTO_REASON_STOP_PENDING);
    const uint32_t idle_seq = send_command(CTL_CMD_IDLE);
    app_poll(app);
    assert_int_equal(ack_for(PROTO_COMMAND, stop_seq, NULL), PROTO_OK); /* carried out by IDLE */
    run(1);
    assert_int_equal(ack_for(PROTO_COMMAND, idle_seq, NULL), PROTO_OK);
    assert_int_equal(app->ctl.mode, CTL_MODE_IDLE);
}

static void bad_frames_are_counted_and_change_nothing(void **state)
{
    (void)state;
    const struct ctl_gains before = app->config.gains;
    uint8_t junk[300];
    for (size_t i = 0; i < sizeof(junk); i++) {
        junk[i] = (uint8_t)(i * 37u + 1u);
    }
    junk[100] = 0;
    fake_hal_receive(junk, sizeof(junk));
    /* A good frame with one byte damaged. */
    uint8_t payload[PROTO_PAYLOAD_MAX];
    const struct proto_gains g = {{1, 1, 1}, {1, 1, 1}};
    uint8_t wire[PROTO_WIRE_MAX];
    const size_t n = proto_encode(PROTO_SET_GAINS, 1, payload, proto_pack_gains(&g, payload), wire);
    wire[5] ^= 0x10;
    fake_hal_receive(wire, n);
    const uint32_t seq0 = app->session_seq;
    host_send(0x55, NULL, 0);               /* unknown type */
    host_send(PROTO_HEARTBEAT, payload, 3); /* wrong length */
    host_send(PROTO_COMMAND, payload, 5);   /* wrong length */
    run(3);
    /* Damaged frames are neither fresh nor signs of life. */
    assert_int_equal(app->session_seq, seq0);
    assert_true(app->parser.stats.bad_frames + app->parser.stats.crc_errors +
                    app->parser.stats.overflows >=
                2);
    assert_int_equal(last_ack(0x55), PROTO_UNKNOWN);
    assert_int_equal(last_ack(PROTO_HEARTBEAT), PROTO_BAD_LENGTH);
    assert_int_equal(last_ack(PROTO_COMMAND), PROTO_BAD_LENGTH);
    assert_int_equal(app->rx_rejected, 3);
    assert_memory_equal(&before, &app->config.gains, sizeof(before));
    assert_int_equal(app->ctl.mode, CTL_MODE_IDLE);
    /* The status message reports the counters, the link's overruns too. */
    fake_hal.rx_overruns = 5;
    tx_pos = 0;
    run(1000);
    struct proto_frame f;
    assert_true(board_frames(PROTO_STATUS, &f) >= 1);
    struct proto_status s;
    assert_true(proto_unpack_status(&f, &s));
    assert_int_equal(s.rx_rejected, 3);
    assert_int_equal(s.rx_overruns, 5);
    assert_int_equal(s.rx_crc_errors + s.rx_bad_frames + s.rx_overflows,
                     app->parser.stats.crc_errors + app->parser.stats.bad_frames +
                         app->parser.stats.overflows);
}

static void gains_out_of_range_are_rejected_and_valid_ones_applied(void **state)
{
    (void)state;
    const struct ctl_gains before = app->config.gains;
    uint8_t payload[PROTO_PAYLOAD_MAX];
    struct proto_gains g = {{100, 100, 100}, {20, 20, 20}};
    g.kp_1_s2[1] = 1000.0f;
    host_send(PROTO_SET_GAINS, payload, proto_pack_gains(&g, payload));
    run(1);
    assert_int_equal(last_ack(PROTO_SET_GAINS), PROTO_BAD_VALUE);
    g.kp_1_s2[1] = NAN;
    host_send(PROTO_SET_GAINS, payload, proto_pack_gains(&g, payload));
    run(1);
    assert_int_equal(last_ack(PROTO_SET_GAINS), PROTO_BAD_VALUE);
    g.kp_1_s2[1] = 100.0f;
    g.kv_1_s[2] = -1.0f;
    host_send(PROTO_SET_GAINS, payload, proto_pack_gains(&g, payload));
    run(1);
    assert_int_equal(last_ack(PROTO_SET_GAINS), PROTO_BAD_VALUE);
    assert_memory_equal(&before, &app->config.gains, sizeof(before));
    g.kv_1_s[2] = 30.0f;
    host_send(PROTO_SET_GAINS, payload, proto_pack_gains(&g, payload));
    run(1);
    assert_int_equal(last_ack(PROTO_SET_GAINS), PROTO_OK);
    assert_float_equal(app->config.gains.kv_1_s[2], 30.0f, 0.0f);
    assert_true(fake_hal.locks > 0);
    assert_int_equal(fake_hal.lock_depth, 0);
}

static void telemetry_rate_is_configurable_within_limits(void **state)
{
    (void)state;
    uint8_t payload[2] = {5, 0};
    host_send(PROTO_SET_TELEMETRY, payload, 2);
    run(1);
    assert_int_equal(last_ack(PROTO_SET_TELEMETRY), PROTO_OK);
    tx_pos = fake_hal.tx_len;
    run(50);
    assert_int_equal(board_frames(PROTO_TELEMETRY, NULL), 10);
    payload[0] = 0x20;
    payload[1] = 0x4E; /* 20000 ticks: beyond the limit */
    host_send(PROTO_SET_TELEMETRY, payload, 2);
    run(1);
    assert_int_equal(last_ack(PROTO_SET_TELEMETRY), PROTO_BAD_VALUE);
    payload[0] = 0;
    payload[1] = 0;
    host_send(PROTO_SET_TELEMETRY, payload, 2);
    run(1);
    tx_pos = fake_hal.tx_len;
    run(100);
    assert_int_equal(board_frames(PROTO_TELEMETRY, NULL), 0);
}

static void estop_cuts_the_motors_latches_and_clears_only_when_released(void **state)
{
    (void)state;
    send_command(CTL_CMD_HOME);
    run(5);
    assert_true(fake_hal.drivers_enabled);
    fake_hal.estop = true;
    run(1);
    assert_false(fake_hal.drivers_enabled);
    assert_true((app->faults & APP_FAULT_ESTOP) != 0u);
    run(1);
    assert_int_equal(app->ctl.mode, CTL_MODE_IDLE); /* the controller was told */
    /* Motion is refused, clearing is refused while the input is active. */
    send_command(CTL_CMD_HOME);
    run(2);
    assert_int_equal(last_ack(PROTO_COMMAND), PROTO_REFUSED);
    host_send(PROTO_CLEAR_FAULT, NULL, 0);
    run(2);
    assert_int_equal(last_ack(PROTO_CLEAR_FAULT), PROTO_REFUSED);
    fake_hal.estop = false;
    run(10);
    assert_true((app->faults & APP_FAULT_ESTOP) != 0u); /* released, still latched */
    assert_false(fake_hal.drivers_enabled);
    host_send(PROTO_CLEAR_FAULT, NULL, 0);
    run(2);
    assert_int_equal(last_ack(PROTO_CLEAR_FAULT), PROTO_OK);
    assert_int_equal(app->faults, 0u);
    send_command(CTL_CMD_HOME);
    run(3);
    assert_int_equal(last_ack(PROTO_COMMAND), PROTO_OK);
    assert_true(fake_hal.drivers_enabled);
}

/* An opening between two ticks, closed again before the next: the board's
 * e-stop interrupt latched it, so the next tick sees it and the motors stay
 * off until a CLEAR_FAULT with the loop closed. */
static void estop_pulse_between_ticks_latches_until_cleared(void **state)
{
    (void)state;
    send_command(CTL_CMD_HOME);
    run(5);
    assert_true(fake_hal.drivers_enabled);
    fake_hal.estop_latched = true; /* the interrupt's latch; the input is closed again */
    run(1);
    assert_false(fake_hal.drivers_enabled);
    assert_true((app->faults & APP_FAULT_ESTOP) != 0u);
    run(20);
    assert_false(fake_hal.drivers_enabled);
    assert_true((app->faults & APP_FAULT_ESTOP) != 0u);
    host_send(PROTO_CLEAR_FAULT, NULL, 0);
    run(2);
    assert_int_equal(last_ack(PROTO_CLEAR_FAULT), PROTO_OK);
    assert_false(fake_hal.estop_latched);
    assert_int_equal(app->faults, 0u);
}

static void overrun_is_a_fault_with_the_motors_off(void **state)
{
    (void)state;
    send_command(CTL_CMD_HOME);
    run(5);
    assert_true(fake_hal.drivers_enabled);
    fake_hal.overrun = true;
    run(1);
    fake_hal.overrun = false;
    assert_false(fake_hal.drivers_enabled);
    assert_true((app->faults & APP_FAULT_OVERRUN) != 0u);
    assert_int_equal(app->overruns, 1);
    run(20);
    assert_false(fake_hal.drivers_enabled);
    assert_int_equal(app->ctl.mode, CTL_MODE_IDLE);
}

static void watchdog_is_fed_only_when_the_tick_has_run(void **state)
{
    (void)state;
    for (int i = 0; i < 10; i++) {
        app_poll(app); /* a main loop without ticks: a stalled control interrupt */
    }
    assert_int_equal(fake_hal.feeds, 0);
    app_control_tick(app);
    app_poll(app);
    app_poll(app);
    assert_int_equal(fake_hal.feeds, 1);
    run(10);
    assert_int_equal(fake_hal.feeds, 11);
}

static void cycle_statistics_come_from_the_cycle_counter(void **state)
{
    (void)state;
    fake_hal.cycles_per_call = 500; /* one call at the start, one at the end */
    run(APP_CYCLE_WINDOW);
    assert_int_equal(app->cycles_last, 500);
    assert_int_equal(app->cycles_max, 500);
    assert_int_equal(app->cycles_mean, 500);
}

/* The one FAULT_REPORT the board sent since the last look. */
static struct proto_fault_report one_fault_report(void)
{
    struct proto_frame f;
    assert_int_equal(board_frames(PROTO_FAULT_REPORT, &f), 1);
    struct proto_fault_report r;
    assert_true(proto_unpack_fault_report(&f, &r));
    return r;
}

/* With a fault record held: motion refused, the report sent again on
 * GET_INFO, then a CLEAR_FAULT taken. */
static void refused_reported_again_then_cleared(void)
{
    send_command(CTL_CMD_HOME);
    run(2);
    assert_int_equal(last_ack(PROTO_COMMAND), PROTO_REFUSED);
    host_send(PROTO_GET_INFO, NULL, 0);
    run(1);
    assert_int_equal(board_frames(PROTO_FAULT_REPORT, NULL), 1);
    host_send(PROTO_CLEAR_FAULT, NULL, 0);
    run(2);
    assert_int_equal(last_ack(PROTO_CLEAR_FAULT), PROTO_OK);
}

static void a_crashed_boot_is_reported_and_blocks_motion_until_cleared(void **state)
{
    (void)state;
    const struct hal_fault_record crash = {
        .boot_count = 7,
        .fault_count = 1,
        .exception = 3,
        .r0 = 1,
        .r1 = 2,
        .r2 = 3,
        .r3 = 4,
        .r12 = 5,
        .lr = 0x08001235u,
        .pc = 0x08001234u,
        .xpsr = 0x21000000u,
        .cfsr = 0x00020000u,
        .hfsr = 0x40000000u,
        .kind = HAL_FAULT_EXCEPTION,
        .kinds = HAL_FAULT_EXCEPTION,
        .crashed_boot = 6,
        .tick_step = 1234,
        .tick_mode = CTL_MODE_HOLD,
        .main_stage = APP_STAGE_FRAME,
    };
    const struct proto_fault_report report = {7,
                                              1,
                                              3,
                                              1,
                                              2,
                                              3,
                                              4,
                                              5,
                                              0x08001235u,
                                              0x08001234u,
                                              0x21000000u,
                                              0x00020000u,
                                              0x40000000u,
                                              0,
                                              0,
                                              HAL_FAULT_EXCEPTION,
                                              HAL_FAULT_EXCEPTION,
                                              6,
                                              1234,
                                              CTL_MODE_HOLD,
                                              APP_STAGE_FRAME};
    fake_hal_reset();
    assert_true(app_init(app, 1000, 0, HAL_RESET_SOFTWARE, HAL_BOARD_CLOCK_HSI, &crash));
    (void)open_session(0u); /* a new boot: a new session */
    tx_pos = 0;
    run(1);
    const struct proto_fault_report r = one_fault_report();
    assert_memory_equal(&r, &report, sizeof(r));
    assert_true((app->faults & APP_FAULT_PREV_CRASH) != 0u);
    assert_true((app->faults & APP_FAULT_CLOCK) != 0u);
    assert_int_equal(fake_hal.record_clears, 0);
    refused_reported_again_then_cleared();
    assert_int_equal(app->faults, APP_FAULT_CLOCK); /* the clock warning stays */
    assert_int_equal(fake_hal.record_clears, 1);    /* the record goes with the interlock */
    host_send(PROTO_GET_INFO, NULL, 0);
    run(1);
    assert_int_equal(board_frames(PROTO_FAULT_REPORT, NULL), 0);
    send_command(CTL_CMD_HOME);
    run(2);
    assert_int_equal(last_ack(PROTO_COMMAND), PROTO_OK);
}

/* A watchdog reset's record, kept by the board across a later pin reset:
 * the boot after that one still refuses motion and reports it, naming the
 * boot that hung and where; only a CLEAR_FAULT ends it. The tick and the
 * main loop leave their breadcrumbs as they go. */
static void a_kept_watchdog_record_refuses_motion_after_a_pin_reset_until_cleared(void **state)
{
    (void)state;
    const struct hal_fault_record wd = {.boot_count = 9,
                                        .fault_count = 2,
                                        .kind = HAL_FAULT_WATCHDOG,
                                        .kinds = HAL_FAULT_WATCHDOG | HAL_FAULT_EXCEPTION,
                                        .crashed_boot = 7,
                                        .tick_step = 4321,
                                        .tick_mode = CTL_MODE_VELOCITY,
                                        .main_stage = APP_STAGE_SEND};
    fake_hal_reset();
    assert_true(app_init(app, 1000, 0, HAL_RESET_PIN, 0, &wd));
    assert_int_equal(app->faults, APP_FAULT_WATCHDOG | APP_FAULT_PREV_CRASH);
    assert_int_equal(fake_hal.crumbs.main_stage, APP_STAGE_INIT);
    (void)open_session(0u); /* a new boot: a new session */
    tx_pos = 0;
    run(3);
    assert_int_equal(fake_hal.crumbs.tick_step, 2); /* the third tick's count before it */
    assert_int_equal(fake_hal.crumbs.tick_mode, CTL_MODE_IDLE);
    assert_int_equal(fake_hal.crumbs.main_stage, APP_STAGE_FEED);
    const struct proto_fault_report r = one_fault_report();
    assert_int_equal(r.kind, HAL_FAULT_WATCHDOG);
    assert_int_equal(r.crashed_boot, 7);
    assert_int_equal(r.tick_step, 4321);
    assert_int_equal(r.tick_mode, CTL_MODE_VELOCITY);
    assert_int_equal(r.main_stage, APP_STAGE_SEND);
    refused_reported_again_then_cleared();
    assert_int_equal(app->faults, 0);
    assert_int_equal(fake_hal.record_clears, 1);
}

static void a_full_transmit_ring_drops_whole_frames_and_counts_them(void **state)
{
    (void)state;
    fake_hal.tx_room = 200; /* about one telemetry frame */
    run(200);
    assert_true(app->tx_dropped > 0);
    /* What was sent is whole frames only. */
    struct proto_parser p;
    proto_parser_init(&p);
    struct proto_frame f;
    for (size_t i = 0; i < fake_hal.tx_len; i++) {
        (void)proto_parser_feed(&p, fake_hal.tx[i], &f);
    }
    assert_int_equal(p.stats.bad_frames + p.stats.crc_errors + p.stats.overflows, 0);
    assert_true(p.stats.frames >= 1);
}

static void info_reports_rate_board_and_parameter_hash(void **state)
{
    (void)state;
    fake_hal.boot_count = 3;
    host_send(PROTO_GET_INFO, NULL, 0);
    tx_pos = 0;
    run(1);
    struct proto_frame f;
    assert_int_equal(board_frames(PROTO_INFO, &f), 1);
    struct proto_info info;
    assert_true(proto_unpack_info(&f, &info));
    assert_int_equal(info.protocol_version, PROTO_VERSION);
    assert_int_equal(info.boot_count, 3);
    assert_int_equal(info.control_rate_hz, 1000);
    assert_int_equal(info.param_hash, app->param_hash);
    assert_true(info.param_hash != 0u);
}

static void send_sample(uint32_t step, uint8_t flags)
{
    struct proto_hil_sample hs;
    memset(&hs, 0, sizeof(hs));
    hs.step = step;
    for (int k = 0; k < 6; k++) {
        hs.counts[k] = (uint16_t)(1000 * k + 7);
    }
    hs.flags = flags;
    uint8_t payload[PROTO_PAYLOAD_MAX];
    host_send(PROTO_HIL_SAMPLE, payload, proto_pack_hil_sample(&hs, payload));
}

static void each_hil_sample_runs_exactly_one_step_and_gets_its_output(void **state)
{
    (void)state;
    send_sample(0, 0);
    app_poll(app);
    assert_int_equal(last_ack(PROTO_HIL_SAMPLE), PROTO_REFUSED); /* not in HIL mode yet */
    assert_int_equal(fake_hal.triggers, 0);
    struct proto_hil_start st;
    memset(&st, 0, sizeof(st));
    st.phi_rad[0] = st.phi_rad[1] = st.phi_rad[2] = 1.5707964f;
    st.phi_known = 2; /* not a flag value */
    uint8_t payload[PROTO_PAYLOAD_MAX];
    host_send(PROTO_HIL_START, payload, proto_pack_hil_start(&st, payload));
    app_poll(app);
    assert_int_equal(last_ack(PROTO_HIL_START), PROTO_BAD_VALUE);
    st.phi_known = 1;
    host_send(PROTO_HIL_START, payload, proto_pack_hil_start(&st, payload));
    app_poll(app);
    assert_int_equal(last_ack(PROTO_HIL_START), PROTO_OK);
    assert_true(fake_hal.tick_stopped);
    tx_pos = fake_hal.tx_len;
    for (uint32_t k = 0; k < 5; k++) {
        send_sample(100 + k, 0);
    }
    app_poll(app);
    assert_int_equal(fake_hal.triggers, 5);
    assert_int_equal(app->tick_count, 5);
    struct proto_frame f;
    assert_int_equal(board_frames(PROTO_HIL_OUTPUT, &f), 5);
    struct proto_hil_output h;
    assert_true(proto_unpack_hil_output(&f, &h));
    assert_int_equal(h.step, 104);
    assert_int_equal(h.mode, CTL_MODE_IDLE);
    assert_int_equal(h.motors_on, 0);
    /* Homed from the start: the steering angles are the ones given. */
    assert_float_equal(h.phi_rad[0], 1.5707964f, 1e-4f); /* to the encoder count */
    /* A sample with the e-stop flag latches the fault, as the input does. */
    send_sample(105, PROTO_HIL_FLAG_ESTOP);
    app_poll(app);
    assert_int_equal(board_frames(PROTO_HIL_OUTPUT, &f), 1);
    assert_true(proto_unpack_hil_output(&f, &h));
    assert_true((h.app_faults & APP_FAULT_ESTOP) != 0u);
}

/* The HIL output of the next sample's step. */
static struct proto_hil_output hil_step(uint32_t step, uint8_t flags)
{
    send_sample(step, flags);
    app_poll(app);
    struct proto_frame f;
    assert_int_equal(board_frames(PROTO_HIL_OUTPUT, &f), 1);
    struct proto_hil_output h;
    assert_true(proto_unpack_hil_output(&f, &h));
    assert_int_equal(h.step, step);
    return h;
}

/* HIL_START at the origin with the steering angles known (90 deg), accepted. */
static void hil_start_homed(void)
{
    struct proto_hil_start st;
    memset(&st, 0, sizeof(st));
    st.phi_rad[0] = st.phi_rad[1] = st.phi_rad[2] = 1.5707964f;
    st.phi_known = 1;
    uint8_t payload[PROTO_PAYLOAD_MAX];
    host_send(PROTO_HIL_START, payload, proto_pack_hil_start(&st, payload));
    app_poll(app);
    assert_int_equal(last_ack(PROTO_HIL_START), PROTO_OK);
}

/* Step 0 of a session, then a VELOCITY command for the next step. */
static void hil_first_step_then_velocity(float vx_m_s, float vy_m_s, float w_rad_s)
{
    tx_pos = fake_hal.tx_len;
    (void)hil_step(0, 0);
    struct proto_command c;
    memset(&c, 0, sizeof(c));
    c.kind = CTL_CMD_VELOCITY;
    c.velocity[0] = vx_m_s;
    c.velocity[1] = vy_m_s;
    c.velocity[2] = w_rad_s;
    uint8_t payload[PROTO_PAYLOAD_MAX];
    host_send(PROTO_COMMAND, payload, proto_pack_command(&c, payload));
    app_poll(app);
}

static void a_command_is_applied_in_one_step_and_the_next_steps_take_none(void **state)
{
    (void)state;
    hil_start_homed();
    hil_first_step_then_velocity(0.05f, 0.0f, 0.1f);
    struct proto_hil_output h = hil_step(1, 0);
    assert_int_equal(h.command.kind, CTL_CMD_VELOCITY);
    assert_int_equal(h.command.seq, 1);
    assert_true(h.command.velocity[0] == 0.05f && h.command.velocity[2] == 0.1f);
    assert_int_equal(h.input_flags & MONITOR_INPUT_HEARTBEAT, MONITOR_INPUT_HEARTBEAT);
    assert_int_equal(h.motors_on, 1);
    assert_int_equal(last_ack(PROTO_COMMAND), PROTO_OK);
    /* The next step takes no command: every field zero, the seq kept. */
    h = hil_step(2, 0);
    assert_int_equal(h.command.kind, CTL_CMD_NONE);
    assert_int_equal(h.command.seq, 1);
    assert_true(h.command.velocity[0] == 0.0f && h.command.velocity[2] == 0.0f);
    assert_int_equal(h.input_flags & MONITOR_INPUT_HEARTBEAT, 0);
    /* The e-stop forces IDLE in one step, with ctl_step's duties logged but
     * none applied; then no command again. */
    h = hil_step(3, PROTO_HIL_FLAG_ESTOP);
    assert_int_equal(h.command.kind, CTL_CMD_IDLE);
    assert_int_equal(h.command.seq, 2);
    assert_int_equal(h.motors_on, 0);
    h = hil_step(4, 0);
    assert_int_equal(h.command.kind, CTL_CMD_NONE);
    assert_int_equal(h.command.seq, 2);
    assert_true(h.command.velocity[0] == 0.0f);
    assert_int_equal(h.mode, CTL_MODE_IDLE);
    assert_true((h.app_faults & APP_FAULT_ESTOP) != 0u);
}

/* ---- Sessions (docs/protocol.md) --------------------------------------- */

/* A COMMAND of @p kind with the reference @p ref as given. */
static void send_command_ref(uint8_t kind, uint32_t sid, uint32_t seq)
{
    struct proto_command c;
    memset(&c, 0, sizeof(c));
    c.kind = kind;
    uint8_t payload[PROTO_PAYLOAD_MAX];
    uint8_t wire[PROTO_WIRE_MAX];
    const struct proto_session_ref ref = {sid, seq};
    const size_t n = proto_encode_session(PROTO_COMMAND, host_seq++, &ref, payload,
                                          proto_pack_command(&c, payload), wire);
    fake_hal_receive(wire, n);
}

static void frames_of_another_session_or_none_are_refused_and_counted(void **state)
{
    (void)state;
    send_command_ref(CTL_CMD_HOME, session_id ^ 1u, cmd_seq + 1u); /* foreign */
    app_poll(app);
    uint8_t reason = 0;
    assert_int_equal(ack_for(PROTO_COMMAND, cmd_seq + 1u, &reason), PROTO_REFUSED);
    assert_int_equal(reason, PROTO_REASON_FOREIGN);
    assert_int_equal(app->rx_foreign, 1u);
    run(2);
    assert_int_equal(app->ctl.mode, CTL_MODE_IDLE);
    /* A foreign frame is no sign of life: it does not move the session's counter. */
    assert_int_equal(app->session_seq, cmd_seq);
    /* A stale one (the seq of the last accepted) is refused and counted. */
    const uint32_t hb = cmd_seq; /* the last heartbeat's */
    send_command_ref(CTL_CMD_HOME, session_id, hb);
    app_poll(app);
    assert_int_equal(app->rx_stale, 1u);
    /* No session at all: after a fresh boot. */
    fake_hal_reset();
    assert_true(app_init(app, 1000, 0, 0, 0, NULL));
    const uint32_t seq = send_command(CTL_CMD_HOME);
    app_poll(app);
    assert_int_equal(ack_for(PROTO_COMMAND, seq, &reason), PROTO_REFUSED);
    assert_int_equal(reason, PROTO_REASON_NO_SESSION);
    run(2);
    assert_int_equal(app->ctl.mode, CTL_MODE_IDLE);
}

static void stop_and_idle_are_taken_whatever_their_session(void **state)
{
    (void)state;
    const uint32_t home = send_command(CTL_CMD_HOME);
    run(3);
    assert_int_equal(ack_for(PROTO_COMMAND, home, NULL), PROTO_OK);
    assert_int_equal(app->ctl.mode, CTL_MODE_HOMING);
    send_command_ref(CTL_CMD_STOP, 0xBADu, 0xBAD0u); /* foreign */
    app_poll(app);
    app_control_tick(app);
    assert_int_equal(app->ctl.mode, CTL_MODE_IDLE); /* a stop while homing ends it */
    app_poll(app);
    assert_int_equal(ack_for(PROTO_COMMAND, 0xBAD0u, NULL), PROTO_OK);
    assert_int_equal(app->rx_foreign, 1u); /* still counted */
    /* Stale in the open session: taken too, and counted. */
    (void)send_command(CTL_CMD_HOME);
    run(3);
    assert_int_equal(app->ctl.mode, CTL_MODE_HOMING);
    send_command_ref(CTL_CMD_STOP, session_id, 1u); /* HOME's seq: stale */
    run(1);
    app_control_tick(app);
    assert_int_equal(app->ctl.mode, CTL_MODE_IDLE);
    assert_int_equal(app->rx_stale, 1u);
    /* With no session open at all, too. */
    fake_hal_reset();
    assert_true(app_init(app, 1000, 0, 0, 0, NULL));
    send_command_ref(CTL_CMD_IDLE, 0u, 0u);
    run(2);
    assert_int_equal(ack_for(PROTO_COMMAND, 0u, NULL), PROTO_OK);
}

static void command_timeout_is_20_to_1000_ms_and_each_open_gives_a_new_id(void **state)
{
    (void)state;
    const uint32_t first = session_id;
    const uint16_t good[] = {20, 100, 1000, 0};
    const uint16_t want[] = {20, 100, 1000, PROTO_COMMAND_TIMEOUT_DEFAULT_MS};
    uint32_t last = first;
    for (size_t i = 0; i < 4; i++) {
        const struct proto_session s = open_session(good[i]);
        assert_int_equal(s.command_timeout_ms, want[i]);
        assert_true(s.session_id != 0u && s.session_id != last && s.session_id != first);
        last = s.session_id;
        assert_float_equal(app->config.monitor.link_timeout_s, 0.001f * (float)want[i], 1e-6f);
    }
    const uint16_t bad[] = {19, 1001, 65535};
    for (size_t i = 0; i < 3; i++) {
        const size_t from = fake_hal.tx_len;
        const struct proto_session s = open_session(bad[i]);
        assert_int_equal(s.session_id, 0u); /* no SESSION answer */
        (void)from;
        assert_int_equal(last_ack(PROTO_OPEN_SESSION), PROTO_BAD_VALUE);
        assert_int_equal(app->session_id, last); /* the open session stays */
    }
    /* A 20 ms session times out after 20 ms of silence, not 100. */
    session_id = last;
    (void)open_session(20u);
    heartbeats = false;
    run(19);
    assert_int_equal(app->faults & APP_FAULT_CTL, 0u);
    run(3);
    assert_true((app->out.faults & MONITOR_FAULT_LINK) != 0u);
}

static void a_new_session_ends_the_old_one(void **state)
{
    (void)state;
    const uint32_t old = session_id;
    const uint32_t old_seq = cmd_seq;
    (void)send_command(CTL_CMD_HOME);
    run(3);
    assert_int_equal(app->ctl.mode, CTL_MODE_HOMING);
    (void)open_session(0u);
    run(2);
    /* The old session's motion ends (a stop while homing: IDLE at once). */
    assert_int_equal(app->ctl.mode, CTL_MODE_IDLE);
    /* Its frames are foreign now. */
    send_command_ref(CTL_CMD_HOME, old, old_seq + 10u);
    run(2);
    uint8_t reason = 0;
    assert_int_equal(ack_for(PROTO_COMMAND, old_seq + 10u, &reason), PROTO_REFUSED);
    assert_int_equal(reason, PROTO_REASON_FOREIGN);
    assert_int_equal(app->ctl.mode, CTL_MODE_IDLE);
}

static void hil_start_only_in_idle_without_a_fault_and_hil_stop_ends_it(void **state)
{
    (void)state;
    struct proto_hil_start st;
    memset(&st, 0, sizeof(st));
    uint8_t payload[PROTO_PAYLOAD_MAX];
    /* Moving: refused. */
    (void)send_command(CTL_CMD_HOME);
    run(3);
    uint32_t seq = cmd_seq + 1u;
    host_send(PROTO_HIL_START, payload, proto_pack_hil_start(&st, payload));
    app_poll(app);
    uint8_t reason = 0;
    assert_int_equal(ack_for(PROTO_HIL_START, seq, &reason), PROTO_REFUSED);
    assert_int_equal(reason, PROTO_REASON_NOT_IDLE);
    assert_false(app->hil);
    /* A latched fault (link loss): refused, and the fault stays. */
    heartbeats = false;
    run(150);
    heartbeats = true;
    assert_true((app->faults & APP_FAULT_CTL) != 0u);
    run(1000); /* the fault's stop, hold and off */
    assert_int_equal(app->ctl.mode, CTL_MODE_IDLE);
    seq = cmd_seq + 1u;
    host_send(PROTO_HIL_START, payload, proto_pack_hil_start(&st, payload));
    app_poll(app);
    assert_int_equal(ack_for(PROTO_HIL_START, seq, &reason), PROTO_REFUSED);
    assert_int_equal(reason, PROTO_REASON_FAULT_LATCHED);
    assert_true((app->faults & APP_FAULT_CTL) != 0u);
    /* Cleared at rest: taken. */
    host_send(PROTO_CLEAR_FAULT, NULL, 0);
    run(2);
    assert_int_equal(app->faults, 0u);
    seq = cmd_seq + 1u;
    host_send(PROTO_HIL_START, payload, proto_pack_hil_start(&st, payload));
    app_poll(app);
    assert_int_equal(ack_for(PROTO_HIL_START, seq, NULL), PROTO_OK);
    assert_true(app->hil && fake_hal.tick_stopped);
    /* A second HIL_START while it runs: refused. */
    seq = cmd_seq + 1u;
    host_send(PROTO_HIL_START, payload, proto_pack_hil_start(&st, payload));
    app_poll(app);
    assert_int_equal(ack_for(PROTO_HIL_START, seq, &reason), PROTO_REFUSED);
    assert_int_equal(reason, PROTO_REASON_HIL_ACTIVE);
    /* HIL_STOP: the periodic tick again, the controller in IDLE. */
    seq = cmd_seq + 1u;
    host_send(PROTO_HIL_STOP, NULL, 0);
    app_poll(app);
    assert_int_equal(ack_for(PROTO_HIL_STOP, seq, NULL), PROTO_OK);
    assert_false(app->hil);
    assert_false(fake_hal.tick_stopped);
    assert_int_equal(app->ctl.mode, CTL_MODE_IDLE);
    /* The power stage back to the controller, the tick's watchdog again. */
    assert_false(fake_hal.hil_hold);
    assert_int_equal(fake_hal.watchdog_timeout_us, APP_WATCHDOG_PERIODS * 1000u); /* 1 kHz */
    send_sample(1, 0);
    app_poll(app);
    assert_int_equal(last_ack(PROTO_HIL_SAMPLE), PROTO_REFUSED); /* no HIL any more */
    seq = cmd_seq + 1u;
    host_send(PROTO_HIL_STOP, NULL, 0);
    app_poll(app);
    assert_int_equal(ack_for(PROTO_HIL_STOP, seq, &reason), PROTO_REFUSED);
    assert_int_equal(reason, PROTO_REASON_NOT_HIL);
}

static void the_hil_restart_keeps_a_fault_latched_since_hil_start(void **state)
{
    (void)state;
    /* Before: ctl_init() at the first sample wiped a latched link-loss fault,
     * and motion was taken after it. */
    struct proto_hil_start st;
    memset(&st, 0, sizeof(st));
    st.phi_known = 1;
    uint8_t payload[PROTO_PAYLOAD_MAX];
    host_send(PROTO_HIL_START, payload, proto_pack_hil_start(&st, payload));
    app_poll(app);
    assert_true(app->hil);
    /* A fault latches between HIL_START and the first sample (the controller's). */
    app->ctl.faults |= MONITOR_FAULT_LINK;
    send_sample(0, 0);
    app_poll(app);
    assert_true((app->ctl.faults & MONITOR_FAULT_LINK) != 0u);
    assert_true((app->faults & APP_FAULT_CTL) != 0u);
    const uint32_t seq = send_command(CTL_CMD_HOLD);
    send_sample(1, 0);
    app_poll(app);
    send_sample(2, 0);
    app_poll(app);
    uint8_t reason = 0;
    assert_int_equal(ack_for(PROTO_COMMAND, seq, &reason), PROTO_REFUSED);
    assert_int_equal(reason, PROTO_REASON_FAULT_LATCHED);
    assert_int_equal(app->ctl.mode, CTL_MODE_IDLE);
    /* HIL_STOP keeps it too. */
    host_send(PROTO_HIL_STOP, NULL, 0);
    app_poll(app);
    assert_true((app->ctl.faults & MONITOR_FAULT_LINK) != 0u);
}

/* ---- In closed loop with the plant (app_plant.h) ------------------------ */

static struct app_plant plant_h;

/* Homed (the controller told the steering angles), a session open, at rest. */
static int setup_plant(void **state)
{
    (void)state;
    struct app_plant *h = &plant_h;
    assert_int_equal(app_plant_init(h, 1000, NULL, true), 0);
    app = h->app;
    assert_true(app_plant_open_session(h, 0u) != 0u);
    return 0;
}

static double distance_from(const struct app_plant *h, const double xy0[2])
{
    double xy[2];
    app_plant_position(h, xy);
    return hypot(xy[0] - xy0[0], xy[1] - xy0[1]);
}

static void closed_loop_velocity_moves_the_robot_and_stop_brings_it_to_rest(void **state)
{
    (void)state;
    struct app_plant *h = &plant_h;
    double xy0[2];
    app_plant_position(h, xy0);
    const float v[3] = {0.0f, 0.3f, 0.0f};
    const uint32_t seq = app_plant_command(h, CTL_CMD_VELOCITY, v);
    assert_int_equal(app_plant_run(h, 1000), 0);
    struct proto_ack a;
    assert_true(app_plant_ack(h, PROTO_COMMAND, seq, &a));
    assert_int_equal(a.result, PROTO_OK);
    double speed, rate;
    app_plant_speed(h, &speed, &rate);
    assert_true(fabs(speed - 0.3) < 0.02);
    assert_true(distance_from(h, xy0) > 0.2);
    (void)app_plant_command(h, CTL_CMD_STOP, NULL);
    assert_int_equal(app_plant_run(h, 1500), 0);
    app_plant_speed(h, &speed, &rate);
    assert_true(speed < 0.005 && rate < 0.02);
    assert_int_equal(app->faults, 0u);
}

static void a_velocity_setpoint_expires_after_the_command_timeout_in_a_controlled_stop(void **state)
{
    (void)state;
    struct app_plant *h = &plant_h;
    const float v[3] = {0.0f, 0.3f, 0.0f};
    (void)app_plant_command(h, CTL_CMD_VELOCITY, v);
    assert_int_equal(app_plant_run(h, 1000), 0); /* with heartbeats every 20 ms */
    assert_int_equal(app->ctl.mode, CTL_MODE_VELOCITY);
    assert_int_equal(app->faults, 0u);
    /* The host falls silent: from the last frame, 100 ms to the fault. */
    h->heartbeat_ticks = 0u;
    const uint32_t last = h->ticks;
    while (app->ctl.mode == CTL_MODE_VELOCITY && h->ticks - last < 1000u) {
        assert_int_equal(app_plant_tick(h), 0);
    }
    const uint32_t detect_ms = h->ticks - last;
    assert_true(detect_ms >= 95u && detect_ms <= 110u);
    assert_true((app->out.faults & MONITOR_FAULT_LINK) != 0u);
    assert_int_equal(app->ctl.mode, CTL_MODE_STOPPING); /* a controlled stop, not a cut */
    double speed, rate;
    app_plant_speed(h, &speed, &rate);
    assert_true(speed > 0.25); /* still moving as the stop begins */
    const double speed_at_fault = speed;
    while (speed > 0.005 && h->ticks - last < 3000u) {
        assert_int_equal(app_plant_tick(h), 0);
        app_plant_speed(h, &speed, &rate);
    }
    assert_true(speed <= 0.005);
    print_message("expiry: link fault %u ms after the last frame at %.3f m/s, below 5 mm/s "
                  "%u ms after it\n",
                  (unsigned)detect_ms, speed_at_fault, (unsigned)(h->ticks - last));
}

/* Run until the plant is still (speed below the rest limits), at most @p max ticks. */
static void run_until_still(struct app_plant *h, uint32_t max)
{
    double speed = 1.0, rate = 1.0;
    for (uint32_t i = 0; i < max && (speed >= 0.004 || rate >= 0.015); i++) {
        assert_int_equal(app_plant_tick(h), 0);
        app_plant_speed(h, &speed, &rate);
    }
    assert_true(speed < 0.004 && rate < 0.015);
}

static uint8_t ack_reason(const struct app_plant *h, uint8_t type, uint32_t seq, int *result)
{
    struct proto_ack a;
    assert_true(app_plant_ack(h, type, seq, &a));
    *result = a.result;
    return a.reason;
}

static void clear_fault_and_hold_while_moving_wait_for_200_ms_of_rest(void **state)
{
    (void)state;
    /* Before: CLEAR_FAULT was taken at 0.69 m/s and HOLD at 0.45 m/s. */
    struct app_plant *h = &plant_h;
    const float v[3] = {0.0f, 0.7f, 0.0f};
    (void)app_plant_command(h, CTL_CMD_VELOCITY, v);
    assert_int_equal(app_plant_run(h, 1500), 0);
    double speed, rate;
    app_plant_speed(h, &speed, &rate);
    assert_true(fabs(speed - 0.7) < 0.02);
    /* A late tick: motors off at once, the fault latched; the robot coasts. */
    fake_hal.overrun = true;
    assert_int_equal(app_plant_tick(h), 0);
    fake_hal.overrun = false;
    assert_true((app->faults & APP_FAULT_OVERRUN) != 0u);
    app_plant_speed(h, &speed, &rate);
    assert_true(speed > 0.65);
    print_message("CLEAR_FAULT sent at %.3f m/s\n", speed);
    uint32_t seq = app_plant_send(h, PROTO_CLEAR_FAULT, NULL, 0);
    assert_int_equal(app_plant_run(h, 2), 0);
    int result = -1;
    assert_int_equal(ack_reason(h, PROTO_CLEAR_FAULT, seq, &result), PROTO_REASON_NOT_AT_REST);
    assert_int_equal(result, PROTO_REFUSED);
    assert_true((app->faults & APP_FAULT_OVERRUN) != 0u);
    /* Still, but not for 200 ms yet: refused; after it: taken. */
    run_until_still(h, 1000);
    assert_int_equal(app_plant_run(h, 100), 0);
    seq = app_plant_send(h, PROTO_CLEAR_FAULT, NULL, 0);
    assert_int_equal(app_plant_run(h, 2), 0);
    assert_int_equal(ack_reason(h, PROTO_CLEAR_FAULT, seq, &result), PROTO_REASON_NOT_AT_REST);
    assert_int_equal(app_plant_run(h, 150), 0);
    seq = app_plant_send(h, PROTO_CLEAR_FAULT, NULL, 0);
    assert_int_equal(app_plant_run(h, 2), 0);
    (void)ack_reason(h, PROTO_CLEAR_FAULT, seq, &result);
    assert_int_equal(result, PROTO_OK);
    assert_int_equal(app->faults, 0u);

    /* IDLE at speed (never refused), then HOLD while it coasts. */
    (void)app_plant_command(h, CTL_CMD_VELOCITY, v);
    assert_int_equal(app_plant_run(h, 1500), 0);
    (void)app_plant_command(h, CTL_CMD_IDLE, NULL);
    speed = 1.0;
    while (speed > 0.45) {
        assert_int_equal(app_plant_tick(h), 0);
        app_plant_speed(h, &speed, &rate);
    }
    assert_true(speed > 0.3);
    print_message("HOLD sent at %.3f m/s\n", speed);
    seq = app_plant_command(h, CTL_CMD_HOLD, NULL);
    assert_int_equal(app_plant_run(h, 2), 0);
    assert_int_equal(ack_reason(h, PROTO_COMMAND, seq, &result), PROTO_REASON_NOT_AT_REST);
    assert_int_equal(app->ctl.mode, CTL_MODE_IDLE);
    /* HIL_START too, in IDLE but coasting. */
    struct proto_hil_start st;
    memset(&st, 0, sizeof(st));
    uint8_t payload[PROTO_PAYLOAD_MAX];
    seq = app_plant_send(h, PROTO_HIL_START, payload, proto_pack_hil_start(&st, payload));
    assert_int_equal(app_plant_run(h, 1), 0);
    assert_int_equal(ack_reason(h, PROTO_HIL_START, seq, &result), PROTO_REASON_NOT_AT_REST);
    assert_false(app->hil);
    run_until_still(h, 1000);
    assert_int_equal(app_plant_run(h, 250), 0);
    seq = app_plant_command(h, CTL_CMD_HOLD, NULL);
    assert_int_equal(app_plant_run(h, 2), 0);
    (void)ack_reason(h, PROTO_COMMAND, seq, &result);
    assert_int_equal(result, PROTO_OK);
    assert_int_equal(app->ctl.mode, CTL_MODE_HOLD);
}

static void a_velocity_stream_updates_the_setpoint_while_moving(void **state)
{
    (void)state;
    struct app_plant *h = &plant_h;
    const float v1[3] = {0.0f, 0.3f, 0.0f};
    const float v2[3] = {0.0f, 0.5f, 0.0f};
    (void)app_plant_command(h, CTL_CMD_VELOCITY, v1);
    assert_int_equal(app_plant_run(h, 800), 0);
    const uint32_t seq = app_plant_command(h, CTL_CMD_VELOCITY, v2); /* not at rest: VELOCITY */
    assert_int_equal(app_plant_run(h, 800), 0);
    int result = -1;
    (void)ack_reason(h, PROTO_COMMAND, seq, &result);
    assert_int_equal(result, PROTO_OK);
    double speed, rate;
    app_plant_speed(h, &speed, &rate);
    assert_true(fabs(speed - 0.5) < 0.02);
    /* A HOME meanwhile is refused: not at rest. */
    const uint32_t home = app_plant_command(h, CTL_CMD_HOME, NULL);
    assert_int_equal(app_plant_run(h, 2), 0);
    assert_int_equal(ack_reason(h, PROTO_COMMAND, home, &result), PROTO_REASON_NOT_AT_REST);
}

static void velocities_are_checked_as_vectors_and_gains_only_in_idle_and_damped(void **state)
{
    (void)state;
    struct app_plant *h = &plant_h;
    /* Before: (1, 1, 2) was taken, each axis within its limit, and saturated. */
    const float fast[3] = {1.0f, 1.0f, 2.0f};
    uint32_t seq = app_plant_command(h, CTL_CMD_VELOCITY, fast);
    assert_int_equal(app_plant_run(h, 2), 0);
    int result = -1;
    assert_int_equal(ack_reason(h, PROTO_COMMAND, seq, &result), PROTO_REASON_OVER_SPEED);
    assert_int_equal(result, PROTO_BAD_VALUE);
    assert_int_equal(app->ctl.mode, CTL_MODE_IDLE);
    const float ok[3] = {0.5f, 0.0f, 0.0f};
    seq = app_plant_command(h, CTL_CMD_VELOCITY, ok);
    assert_int_equal(app_plant_run(h, 2), 0);
    (void)ack_reason(h, PROTO_COMMAND, seq, &result);
    assert_int_equal(result, PROTO_OK);
    assert_int_equal(app->ctl.mode, CTL_MODE_VELOCITY);
    /* Gains mid-motion: refused, whatever they are. Before: kp = 400, kv = 0
     * was taken mid-path and oscillated at 53 mm. */
    const struct ctl_gains before = app->config.gains;
    uint8_t payload[PROTO_PAYLOAD_MAX];
    const struct proto_gains good = {{100, 100, 100}, {20, 20, 20}};
    seq = app_plant_send(h, PROTO_SET_GAINS, payload, proto_pack_gains(&good, payload));
    assert_int_equal(app_plant_run(h, 1), 0);
    assert_int_equal(ack_reason(h, PROTO_SET_GAINS, seq, &result), PROTO_REASON_NOT_IDLE);
    assert_int_equal(result, PROTO_REFUSED);
    (void)app_plant_command(h, CTL_CMD_IDLE, NULL);
    assert_int_equal(app_plant_run(h, 300), 0);
    /* In IDLE: the loop they make decides. */
    const struct proto_gains bad[] = {
        {{400, 400, 400}, {0, 0, 0}},    /* no damping */
        {{0, 0, 0}, {0, 0, 0}},          /* no loop */
        {{400, 100, 100}, {10, 20, 20}}, /* zeta 0.25 */
    };
    const uint8_t why[] = {PROTO_REASON_GAIN_RANGE, PROTO_REASON_GAIN_RANGE,
                           PROTO_REASON_UNDERDAMPED};
    for (size_t i = 0; i < 3; i++) {
        seq = app_plant_send(h, PROTO_SET_GAINS, payload, proto_pack_gains(&bad[i], payload));
        assert_int_equal(app_plant_run(h, 1), 0);
        assert_int_equal(ack_reason(h, PROTO_SET_GAINS, seq, &result), why[i]);
        assert_int_equal(result, PROTO_BAD_VALUE);
    }
    assert_memory_equal(&before, &app->config.gains, sizeof(before));
    const struct proto_gains stiff = {{400, 400, 400}, {40, 40, 40}}; /* zeta 1, 20 rad/s */
    seq = app_plant_send(h, PROTO_SET_GAINS, payload, proto_pack_gains(&stiff, payload));
    assert_int_equal(app_plant_run(h, 1), 0);
    (void)ack_reason(h, PROTO_SET_GAINS, seq, &result);
    assert_int_equal(result, PROTO_OK);
    assert_float_equal(app->config.gains.kv_1_s[0], 40.0f, 0.0f);
}

static void a_velocity_frame_replayed_after_stop_is_stale_and_the_robot_stays(void **state)
{
    (void)state;
    /* Before: the byte-identical VELOCITY frame re-sent 5 s after a STOP
     * restarted motion, 0.68 m in 2.5 s. */
    struct app_plant *h = &plant_h;
    const float v[3] = {0.0f, 0.3f, 0.0f};
    const uint32_t seq = app_plant_command(h, CTL_CMD_VELOCITY, v);
    uint8_t replay[PROTO_WIRE_MAX];
    const size_t n = h->last_wire_n;
    memcpy(replay, h->last_wire, n);
    assert_int_equal(app_plant_run(h, 1000), 0);
    (void)app_plant_command(h, CTL_CMD_STOP, NULL);
    assert_int_equal(app_plant_run(h, 5000), 0);
    double xy0[2];
    app_plant_position(h, xy0);
    app_plant_send_raw(h, replay, n);
    assert_int_equal(app_plant_run(h, 2500), 0);
    struct proto_ack a;
    assert_true(app_plant_ack(h, PROTO_COMMAND, seq, &a)); /* the newest with that seq */
    assert_int_equal(a.result, PROTO_REFUSED);
    assert_int_equal(a.reason, PROTO_REASON_STALE);
    assert_true(distance_from(h, xy0) < 0.001);
    print_message("replay: %.3f mm in the 2.5 s after the stale frame\n",
                  1e3 * distance_from(h, xy0));
    assert_int_equal(app->rx_stale, 1u);
    assert_true(h->status_n > 0u);
    assert_int_equal(h->status.rx_stale, 1u); /* and STATUS reports it */
}

/* Found by fuzz_session: an e-stop pulse at 0.3 m/s cuts the motors and the
 * robot rolls on; a CLEAR_FAULT 20 ms later was taken at 84 mm/s and re-armed
 * a moving robot. Now it is refused NOT_AT_REST until the estimate is still. */
static void a_clear_fault_is_refused_while_the_robot_still_rolls(void **state)
{
    (void)state;
    struct app_plant *h = &plant_h;
    const float v[3] = {0.0f, 0.3f, 0.0f};
    (void)app_plant_command(h, CTL_CMD_VELOCITY, v);
    assert_int_equal(app_plant_run(h, 500), 0);
    fake_hal.estop_latched = true; /* a pulse between two ticks */
    assert_int_equal(app_plant_run(h, 20), 0);
    assert_true((app->faults & APP_FAULT_ESTOP) != 0u);
    double speed, rate;
    app_plant_speed(h, &speed, &rate);
    assert_true(speed > 0.02); /* the motors are off, the robot rolls */
    uint32_t seq = app_plant_send(h, PROTO_CLEAR_FAULT, NULL, 0);
    assert_int_equal(app_plant_run(h, 3), 0);
    struct proto_ack a;
    assert_true(app_plant_ack(h, PROTO_CLEAR_FAULT, seq, &a));
    assert_int_equal(a.result, PROTO_REFUSED);
    assert_int_equal(a.reason, PROTO_REASON_NOT_AT_REST);
    assert_true((app->faults & APP_FAULT_ESTOP) != 0u);
    assert_true(fake_hal.estop_latched); /* the latch stays too */
    /* At rest, the same clear is taken. */
    while (speed > 0.001 && h->ticks < 5000u) {
        assert_int_equal(app_plant_tick(h), 0);
        app_plant_speed(h, &speed, &rate);
    }
    assert_int_equal(app_plant_run(h, 250), 0); /* rest is 200 ms of it */
    seq = app_plant_send(h, PROTO_CLEAR_FAULT, NULL, 0);
    assert_int_equal(app_plant_run(h, 3), 0);
    assert_true(app_plant_ack(h, PROTO_CLEAR_FAULT, seq, &a));
    assert_int_equal(a.result, PROTO_OK);
    assert_int_equal(app->faults, 0u);
}

/* HIL mode never powers the motors: the steps compute duties and the board
 * reports them, but the power stage is held off; the watchdog waits longer. */
static void a_hil_session_holds_the_power_stage_off_whatever_the_steps_compute(void **state)
{
    (void)state;
    run(2);
    assert_false(fake_hal.hil_hold);
    hil_start_homed();
    assert_true(fake_hal.hil_hold);
    assert_int_equal(fake_hal.hil_hold_calls, 1);
    assert_int_equal(fake_hal.watchdog_timeout_us, APP_WATCHDOG_HIL_US);
    hil_first_step_then_velocity(0.0f, 0.3f, 0.0f);
    float max_duty = 0.0f;
    for (uint32_t step = 1; step < 50; step++) {
        const struct proto_hil_output h = hil_step(step, 0);
        assert_int_equal(h.motors_on, 1);
        for (unsigned k = 0; k < HAL_NMOTOR; k++) {
            max_duty = fmaxf(max_duty, fabsf(h.duty[k]));
            assert_true(fake_hal.duty[k] == 0.0f);
        }
        assert_false(fake_hal.drivers_enabled);
    }
    assert_true(max_duty > 1e-4f); /* the law drives: the ramp begins */
    assert_int_equal(fake_hal.held_writes, 49);
    assert_int_equal(fake_hal.motor_writes, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(boots_idle_with_motors_off_and_sends_telemetry_at_the_default_rate,
                               setup),
        cmocka_unit_test_setup(home_command_is_acked_after_the_tick_takes_it_and_drives_the_motors,
                               setup),
        cmocka_unit_test_setup(the_newest_command_wins_and_the_one_it_replaced_is_superseded,
                               setup),
        cmocka_unit_test_setup(home_then_stop_one_tick_later_stops_at_the_next_tick, setup),
        cmocka_unit_test_setup(a_stop_waiting_for_its_tick_gives_way_only_to_stop_or_idle, setup),
        cmocka_unit_test_setup(bad_frames_are_counted_and_change_nothing, setup),
        cmocka_unit_test_setup(gains_out_of_range_are_rejected_and_valid_ones_applied, setup),
        cmocka_unit_test_setup(telemetry_rate_is_configurable_within_limits, setup),
        cmocka_unit_test_setup(estop_cuts_the_motors_latches_and_clears_only_when_released, setup),
        cmocka_unit_test_setup(estop_pulse_between_ticks_latches_until_cleared, setup),
        cmocka_unit_test_setup(overrun_is_a_fault_with_the_motors_off, setup),
        cmocka_unit_test_setup(watchdog_is_fed_only_when_the_tick_has_run, setup),
        cmocka_unit_test_setup(cycle_statistics_come_from_the_cycle_counter, setup),
        cmocka_unit_test_setup(a_crashed_boot_is_reported_and_blocks_motion_until_cleared, setup),
        cmocka_unit_test_setup(
            a_kept_watchdog_record_refuses_motion_after_a_pin_reset_until_cleared, setup),
        cmocka_unit_test_setup(a_full_transmit_ring_drops_whole_frames_and_counts_them, setup),
        cmocka_unit_test_setup(info_reports_rate_board_and_parameter_hash, setup),
        cmocka_unit_test_setup(each_hil_sample_runs_exactly_one_step_and_gets_its_output, setup),
        cmocka_unit_test_setup(a_command_is_applied_in_one_step_and_the_next_steps_take_none,
                               setup),
        cmocka_unit_test_setup(frames_of_another_session_or_none_are_refused_and_counted, setup),
        cmocka_unit_test_setup(stop_and_idle_are_taken_whatever_their_session, setup),
        cmocka_unit_test_setup(command_timeout_is_20_to_1000_ms_and_each_open_gives_a_new_id,
                               setup),
        cmocka_unit_test_setup(a_new_session_ends_the_old_one, setup),
        cmocka_unit_test_setup(hil_start_only_in_idle_without_a_fault_and_hil_stop_ends_it, setup),
        cmocka_unit_test_setup(the_hil_restart_keeps_a_fault_latched_since_hil_start, setup),
        cmocka_unit_test_setup(closed_loop_velocity_moves_the_robot_and_stop_brings_it_to_rest,
                               setup_plant),
        cmocka_unit_test_setup(
            a_velocity_setpoint_expires_after_the_command_timeout_in_a_controlled_stop,
            setup_plant),
        cmocka_unit_test_setup(clear_fault_and_hold_while_moving_wait_for_200_ms_of_rest,
                               setup_plant),
        cmocka_unit_test_setup(a_velocity_stream_updates_the_setpoint_while_moving, setup_plant),
        cmocka_unit_test_setup(velocities_are_checked_as_vectors_and_gains_only_in_idle_and_damped,
                               setup_plant),
        cmocka_unit_test_setup(a_velocity_frame_replayed_after_stop_is_stale_and_the_robot_stays,
                               setup_plant),
        cmocka_unit_test_setup(a_clear_fault_is_refused_while_the_robot_still_rolls, setup_plant),
        cmocka_unit_test_setup(a_hil_session_holds_the_power_stage_off_whatever_the_steps_compute,
                               setup),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

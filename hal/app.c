/*
 * The firmware application (app.h). Data flow between the two contexts:
 *   main loop -> tick: the command mailbox, the gains and, in HIL mode, the
 *                      sample (its counts straight into app->in), written
 *                      under hal_lock_tick(), so the tick sees them whole;
 *   tick -> main loop: tick_count, faults, the command's result (single
 *                      words), and the last step itself: ctl_step() reads
 *                      app->in and writes app->out in place, and the main
 *                      loop reads them (HIL output, telemetry) under the lock.
 * The lock masks the tick and a tick runs to its end before the main loop
 * goes on, so whatever the main loop reads under the lock is one whole step:
 * no torn reads, and the tick copies nothing for it.
 * Only the tick writes app->faults after init; clearing goes through the
 * mailbox as a command, so there is one writer.
 */
#include "app.h"

#include "app_config.h"
#include "ctl_check.h"

static struct app app_storage;

struct app *app_instance(void)
{
    return &app_storage;
}

/* The tick's handler (hal_tick_attach()): the application's one instance. */
static void control_tick(void *ctx)
{
    app_control_tick(ctx);
}

bool app_init(struct app *app, uint32_t rate_hz, uint8_t board_id, uint32_t reset_cause,
              uint32_t board_faults, const struct hal_fault_record *crash)
{
    __builtin_memset(app, 0, sizeof(*app));
    if (rate_hz < APP_RATE_MIN_HZ || rate_hz > APP_RATE_MAX_HZ) {
        return false;
    }
    if (!app_config_default(&app->config, &app->param_hash)) {
        return false;
    }
    app->rate_hz = rate_hz;
    app->dt_s = 1.0f / (float)rate_hz;
    app->board_id = board_id;
    app->telemetry_ticks = APP_TELEMETRY_DEFAULT_TICKS;
    proto_parser_init(&app->parser);

    /* At rest at the origin; the steering angles are unknown until homing. */
    struct ctl_inputs *in = &app->in;
    hal_encoders_read(in->counts, &in->index_flags, in->index_counts);
    const float pose[3] = {0.0f, 0.0f, 0.0f};
    ctl_init(&app->ctl, &app->config, in->counts, pose, NULL);

    uint32_t faults = 0u;
    if ((board_faults & (HAL_BOARD_CLOCK_HSI | HAL_BOARD_CLOCK_NO_PLL)) != 0u) {
        faults |= APP_FAULT_CLOCK;
    }
    if ((reset_cause & HAL_RESET_WATCHDOG) != 0u) {
        faults |= APP_FAULT_WATCHDOG;
    }
    /* The record is kept across resets until a CLEAR_FAULT: so are its faults. */
    if (crash != NULL) {
        faults |= (crash->kinds & HAL_FAULT_EXCEPTION) != 0u ? APP_FAULT_PREV_CRASH : 0u;
        faults |= (crash->kinds & HAL_FAULT_WATCHDOG) != 0u ? APP_FAULT_WATCHDOG : 0u;
        app->fault_report = (struct proto_fault_report){
            crash->boot_count, crash->fault_count,  crash->exception, crash->r0,
            crash->r1,         crash->r2,           crash->r3,        crash->r12,
            crash->lr,         crash->pc,           crash->xpsr,      crash->cfsr,
            crash->hfsr,       crash->mmfar,        crash->bfar,      crash->kind,
            crash->kinds,      crash->crashed_boot, crash->tick_step, crash->tick_mode,
            crash->main_stage};
        app->fault_report_pending = true;
    }
    app->crumbs = hal_breadcrumbs();
    app->crumbs->main_stage = APP_STAGE_INIT;
    app->faults = faults;
    hal_tick_attach(control_tick, app);
    return true;
}

/* ---- The control tick -------------------------------------------------- */

static bool motion_kind(uint8_t kind)
{
    return kind == CTL_CMD_HOLD || kind == CTL_CMD_TRAJECTORY || kind == CTL_CMD_VELOCITY ||
           kind == CTL_CMD_HOME;
}

/* The command of a step that takes none: CTL_CMD_NONE, every field zero. */
static const struct ctl_command no_command;

/*
 * Why the controller refused the command this step took (ctl_step()'s
 * command_status says only "value", "mode" or "kind"): read from the
 * controller as the step left it. Not inlined: a refusal's path only.
 */
__attribute__((noinline)) static uint8_t refusal_reason(const struct app *app,
                                                        const struct ctl_outputs *out)
{
    if (out->command_status != CTL_COMMAND_REJECTED_MODE) {
        return PROTO_REASON_BAD_FIELD; /* a value, or an unknown kind */
    }
    if (out->faults != 0u) {
        return PROTO_REASON_FAULT_LATCHED;
    }
    const uint8_t kind = app->in.command.kind;
    if ((kind == CTL_CMD_TRAJECTORY || kind == CTL_CMD_VELOCITY) &&
        (out->status & CTL_STATUS_HOMED) == 0u) {
        return PROTO_REASON_NOT_HOMED;
    }
    return PROTO_REASON_MODE;
}

void app_control_tick(struct app *app)
{
    const uint32_t t0 = hal_cycles();
    struct ctl_inputs *in = &app->in;
    uint32_t faults = app->faults;
    /* The heartbeat flag, taken and cleared: the main loop cannot run within
     * the tick, so a frame heard meanwhile is not lost. */
    uint8_t flags = (uint8_t)(app->heard ? MONITOR_INPUT_HEARTBEAT : 0u);
    app->heard = false;
    bool hil_estop = false; /* the sample's simulated e-stop */
    if (app->hil) {
        /* The main loop has put the sample's counts into in already. */
        const uint8_t hil_flags = app->hil_flags;
        hil_estop = (hil_flags & PROTO_HIL_FLAG_ESTOP) != 0u;
        if (hil_estop) {
            faults |= APP_FAULT_ESTOP;
            flags |= MONITOR_INPUT_ESTOP;
        }
        if ((hil_flags & PROTO_HIL_FLAG_TEST_NAN) != 0u) {
            flags |= MONITOR_INPUT_TEST_NAN; /* fault injection, HIL mode only */
        }
        if (app->hil_init_pending) {
            /* A restart clears no fault: one latched since HIL_START (which
             * takes none) stays, and the controller starts in IDLE with it. */
            const uint32_t kept = app->ctl.faults;
            const struct proto_hil_start *st = &app->hil_start;
            ctl_init(&app->ctl, &app->config, in->counts, st->pose,
                     st->phi_known != 0u ? st->phi_rad : NULL);
            app->ctl.faults = kept;
            in->command.seq = 0u; /* the restarted controller's last_seq */
            app->hil_init_pending = false;
        }
        app->hil_output_step = app->hil_step;
    } else {
        hal_encoders_read(in->counts, &in->index_flags, in->index_counts);
    }
    /* The real input always counts, in hardware-in-the-loop mode too. */
    if (hal_estop_active()) {
        faults |= APP_FAULT_ESTOP;
        flags |= MONITOR_INPUT_ESTOP;
    }

    /* At most one command per tick: a forced stop first, else the mailbox.
     * in->command keeps the last command given (ctl_step takes it only when
     * its seq, the tick's own count of the commands, moves on): nothing to
     * clear after it; command_set tells the reporter whether this step took it. */
    struct ctl_command *cmd = &in->command;
    app->command_set = false;
    bool took_mailbox = false; /* and gave it to ctl_step: its status is the result */
    if ((faults & APP_FAULTS_MOTOR_OFF) != 0u && app->ctl.mode != CTL_MODE_IDLE) {
        const uint32_t seq = cmd->seq + 1u;
        *cmd = no_command;
        cmd->kind = CTL_CMD_IDLE;
        cmd->seq = seq;
        app->command_set = true;
    } else if (app->mailbox.seq != app->mailbox_done_seq) {
        const uint8_t kind = app->mailbox.kind;
        /* Motion waits for a clear; a clear waits for rest and a released e-stop. */
        uint8_t reason = PROTO_REASON_NONE;
        /* Motion and clearing only at rest (the last step's monitor_rest());
         * a velocity setpoint also while the mode is VELOCITY already: a
         * host's stream of setpoints updates the jerk-limited reference. */
        const bool rest = app->ctl.monitor.at_rest;
        if ((faults & APP_FAULTS_NO_MOTION) != 0u && motion_kind(kind)) {
            reason = PROTO_REASON_FAULT_LATCHED;
        } else if (motion_kind(kind) && !rest &&
                   !(kind == CTL_CMD_VELOCITY && app->ctl.mode == CTL_MODE_VELOCITY)) {
            reason = PROTO_REASON_NOT_AT_REST;
        } else if (kind == CTL_CMD_CLEAR_FAULT) {
            if (app->ctl.mode != CTL_MODE_IDLE) {
                reason = PROTO_REASON_NOT_IDLE;
            } else if (!rest) {
                reason = PROTO_REASON_NOT_AT_REST;
            } else if (!hal_estop_release()) { /* last: it releases the latch */
                reason = PROTO_REASON_ESTOP;
            }
        }
        if (reason != PROTO_REASON_NONE) {
            /* Done now: the main loop, which reads them, cannot run within the tick. */
            app->mailbox_done_status = CTL_COMMAND_REJECTED_MODE;
            app->mailbox_done_reason = reason;
            app->mailbox_done_seq = app->mailbox.seq;
        } else {
            took_mailbox = true;
            const uint32_t seq = cmd->seq + 1u; /* the tick's count, one up */
            *cmd = app->mailbox;
            cmd->seq = seq;
            app->command_set = true;
            if (kind == CTL_CMD_CLEAR_FAULT) {
                faults &= ~(APP_FAULTS_NO_MOTION & ~APP_FAULT_CTL);
                hal_fault_record_clear(); /* the evidence goes with the interlock */
                /* The loop is closed now (the clear released the latch): the
                 * e-stop this step saw was the latch's, not the input's. */
                if (!hil_estop) {
                    flags &= (uint8_t)~MONITOR_INPUT_ESTOP;
                }
            }
        }
    }
    in->flags = flags;

    struct ctl_outputs *out = &app->out;
    ctl_step(&app->ctl, in, app->dt_s, out);

    faults = (faults & ~APP_FAULT_CTL) | (out->faults != 0u ? APP_FAULT_CTL : 0u);
    const bool motors_on = (faults & APP_FAULTS_MOTOR_OFF) == 0u && out->mode != CTL_MODE_IDLE;
    app->motors_on = motors_on;
    if (motors_on) {
        hal_motors_write(out->duty);
    } else {
        hal_motors_off();
    }
    if (took_mailbox) {
        /* The mailbox cannot change within the tick (the main loop writes it
         * with the tick held off). */
        app->mailbox_done_status = out->command_status;
        if (out->command_status != CTL_COMMAND_ACCEPTED) {
            app->mailbox_done_reason = refusal_reason(app, out);
        }
        app->mailbox_done_seq = app->mailbox.seq;
    }

    const uint32_t cycles = hal_cycles() - t0;
    app->cycles_last = cycles;
    if (cycles > app->cycles_max) {
        app->cycles_max = cycles;
    }
    app->cycles_sum += cycles;
    if (++app->cycles_n == APP_CYCLE_WINDOW) {
        app->cycles_mean = app->cycles_sum / APP_CYCLE_WINDOW;
        app->cycles_sum = 0u;
        app->cycles_n = 0u;
    }
    if (hal_tick_overrun()) {
        faults |= APP_FAULT_OVERRUN;
        app->overruns++;
        hal_motors_off();
    }
    app->faults = faults;
    if (app->hil) {
        app->hil_output_ready = true;
    }
    const uint32_t tick = app->tick_count;
    /* Where this tick was, for a watchdog reset's record. */
    app->crumbs->tick_step = tick;
    app->crumbs->tick_mode = out->mode;
    app->tick_count = tick + 1u;
}

/* ---- The main loop ----------------------------------------------------- */

static void send(struct app *app, uint8_t type, const uint8_t *payload, size_t len)
{
    uint8_t wire[PROTO_WIRE_MAX];
    const size_t n = proto_encode(type, app->tx_seq, payload, len, wire);
    if (n > 0u && hal_link_write(wire, n)) {
        app->tx_seq++;
    } else {
        app->tx_dropped++;
    }
}

static void send_ack_to(struct app *app, uint8_t type, uint8_t frame_seq, uint32_t cmd_seq,
                        uint8_t result, uint8_t reason)
{
    if (result != PROTO_OK) {
        app->rx_rejected++;
    }
    const struct proto_ack ack = {type, frame_seq, result, reason, cmd_seq};
    uint8_t payload[PROTO_PAYLOAD_MAX];
    send(app, PROTO_ACK, payload, proto_pack_ack(&ack, payload));
}

/* The answer to the frame being handled (app->rx_*). */
static void send_ack(struct app *app, uint8_t result, uint8_t reason)
{
    send_ack_to(app, app->rx_type, app->rx_frame_seq, app->rx_cmd_seq, result, reason);
}

static void send_info(struct app *app)
{
    const struct proto_info info = {
        .protocol_version = PROTO_VERSION,
        .board = app->board_id,
        .control_rate_hz = app->rate_hz,
        .cpu_hz = hal_cpu_hz(),
        .param_hash = app->param_hash,
        .boot_count = hal_boot_count(),
        .reset_cause = hal_reset_cause(),
        .board_faults = hal_board_faults(),
    };
    uint8_t payload[PROTO_PAYLOAD_MAX];
    send(app, PROTO_INFO, payload, proto_pack_info(&info, payload));
}

static bool gain_ok(float g, float max)
{
    return g == g && g > 0.0f && g <= max; /* g == g: not NaN */
}

static bool stop_kind(uint8_t kind)
{
    return kind == CTL_CMD_STOP || kind == CTL_CMD_IDLE;
}

static uint8_t ack_result(uint8_t status)
{
    switch (status) {
    case CTL_COMMAND_ACCEPTED:
        return PROTO_OK;
    case CTL_COMMAND_REJECTED_MODE:
        return PROTO_REFUSED;
    default:
        return PROTO_BAD_VALUE;
    }
}

/* The ACK of the mailbox's command once a tick has taken it. */
static void send_done_ack(struct app *app)
{
    if (app->ack_pending && app->mailbox_done_seq == app->mailbox.seq) {
        app->ack_pending = false;
        const uint8_t result = ack_result(app->mailbox_done_status);
        send_ack_to(app, app->ack_type, app->ack_frame_seq, app->ack_cmd_seq, result,
                    result == PROTO_OK ? PROTO_REASON_NONE : app->mailbox_done_reason);
    }
}

/*
 * Post a command for the tick; its ACK follows when the tick has taken it.
 * The newest command wins: one that no tick took yet is replaced and answered
 * SUPERSEDED, except that a STOP or IDLE waiting for its tick gives way only
 * to another STOP or IDLE (which carries it out: its ACK is OK), and a
 * command that is neither is refused meanwhile. @p ack false: the board's
 * own command (a new session's stop), answered to nobody.
 */
static void post_command(struct app *app, const struct ctl_command *c, bool ack)
{
    send_done_ack(app); /* a command taken already is answered first */
    const bool stop = stop_kind(c->kind);
    const uint32_t saved = hal_lock_tick();
    /* Under the lock: the tick cannot take the old command meanwhile. */
    const bool replaced = app->mailbox.seq != app->mailbox_done_seq;
    if (replaced && stop_kind(app->mailbox.kind) && !stop) {
        hal_unlock_tick(saved);
        send_ack(app, PROTO_REFUSED, PROTO_REASON_STOP_PENDING);
        return;
    }
    const uint32_t seq = app->mailbox.seq + 1u;
    app->mailbox = *c;
    app->mailbox.seq = seq;
    hal_unlock_tick(saved);
    if (replaced && app->ack_pending) {
        send_ack_to(app, app->ack_type, app->ack_frame_seq, app->ack_cmd_seq,
                    app->ack_stop ? PROTO_OK : PROTO_SUPERSEDED, PROTO_REASON_NONE);
    }
    app->ack_pending = ack;
    app->ack_stop = stop;
    app->ack_type = app->rx_type;
    app->ack_frame_seq = app->rx_frame_seq;
    app->ack_cmd_seq = app->rx_cmd_seq;
}

static bool finite(float x)
{
    return x == x && x - x == 0.0f; /* not NaN, not infinite */
}

static bool hil_start_ok(const struct proto_hil_start *st)
{
    for (int a = 0; a < 3; a++) {
        if (!finite(st->pose[a]) || (st->phi_known != 0u && !finite(st->phi_rad[a]))) {
            return false;
        }
    }
    return st->phi_known <= 1u;
}

/*
 * Why HIL_START is refused now, or PROTO_REASON_NONE: only in IDLE with no
 * command waiting, at rest, and with no latched fault (a restart clears none).
 */
static uint8_t hil_start_refusal(const struct app *app)
{
    if (app->hil) {
        return PROTO_REASON_HIL_ACTIVE;
    }
    if (app->ctl.mode != CTL_MODE_IDLE || app->ack_pending) {
        return PROTO_REASON_NOT_IDLE;
    }
    if (!app->ctl.monitor.at_rest) {
        return PROTO_REASON_NOT_AT_REST; /* IDLE, but coasting */
    }
    if ((app->faults & APP_FAULTS_NO_MOTION) != 0u || app->ctl.faults != 0u) {
        return PROTO_REASON_FAULT_LATCHED;
    }
    return PROTO_REASON_NONE;
}

/* The step as the log and the host see it: its inputs as applied, ctl_step's
 * outputs (the duties before the board's motors-off), and the board's own. */
static void hil_output_take(const struct app *app, struct proto_hil_output *h)
{
    const struct ctl_inputs *in = &app->in;
    /* The command this step took, or none (with the count as it stands). */
    const struct ctl_command *c = app->command_set ? &in->command : &no_command;
    const struct ctl_outputs *out = &app->out;
    struct ctl_telemetry tm;
    ctl_telemetry(&app->ctl, &tm); /* gathered here, not in the tick */
    const struct ctl_telemetry *t = &tm;
    h->step = app->hil_output_step;
    h->command.seq = in->command.seq;
    h->command.kind = c->kind;
    h->command.trajectory = c->trajectory;
    h->command.semi_x_m = c->semi_x_m;
    h->command.semi_y_m = c->semi_y_m;
    h->command.period_s = c->period_s;
    __builtin_memcpy(h->command.velocity, c->velocity, sizeof(h->command.velocity));
    h->mode = out->mode;
    h->command_status = out->command_status;
    h->motors_on = app->motors_on ? 1u : 0u;
    h->input_flags = in->flags;
    h->ctl_status = out->status;
    h->ctl_faults = out->faults;
    h->app_faults = app->faults;
    __builtin_memcpy(h->duty, out->duty, sizeof(h->duty));
    __builtin_memcpy(h->pose_est, t->pose_est, sizeof(h->pose_est));
    __builtin_memcpy(h->pose_des, t->pose_des, sizeof(h->pose_des));
    __builtin_memcpy(h->nu_est, t->nu_est, sizeof(h->nu_est));
    __builtin_memcpy(h->phi_rad, t->phi_rad, sizeof(h->phi_rad));
    h->residual_m_s = t->residual_m_s;
    __builtin_memcpy(h->force, t->force, sizeof(h->force));
    __builtin_memcpy(h->torque_nm, t->torque_nm, sizeof(h->torque_nm));
    h->limit_scale = t->limit_scale;
    h->step_cost = app->cycles_last;
}

/* The output of the step a sample triggered, once the tick has run. */
__attribute__((noinline)) static void send_hil_output(struct app *app)
{
    if (!app->hil_output_ready) {
        return;
    }
    struct proto_hil_output h;
    const uint32_t saved = hal_lock_tick();
    hil_output_take(app, &h);
    app->hil_output_ready = false;
    hal_unlock_tick(saved);
    uint8_t payload[PROTO_PAYLOAD_MAX];
    send(app, PROTO_HIL_OUTPUT, payload, proto_pack_hil_output(&h, payload));
}

/* A 32-bit mixer (the finaliser of MurmurHash3): every input bit moves every output bit. */
static uint32_t mix32(uint32_t x)
{
    x ^= x >> 16;
    x *= 0x85EBCA6Bu;
    x ^= x >> 13;
    x *= 0xC2B2AE35u;
    x ^= x >> 16;
    return x;
}

/*
 * OPEN_SESSION: a new session ends the old one. Its id mixes the boot count,
 * the opens since boot, the cycle counter and the host's nonce, so that it
 * differs at every open and every boot; never 0, never the last one's.
 */
static void open_session(struct app *app, const struct proto_frame *f)
{
    struct proto_open_session m;
    if (!proto_unpack_open_session(f, &m)) {
        send_ack(app, PROTO_BAD_LENGTH, PROTO_REASON_NONE);
        return;
    }
    const uint32_t timeout_ms =
        m.command_timeout_ms == 0u ? PROTO_COMMAND_TIMEOUT_DEFAULT_MS : m.command_timeout_ms;
    if (timeout_ms < PROTO_COMMAND_TIMEOUT_MIN_MS || timeout_ms > PROTO_COMMAND_TIMEOUT_MAX_MS) {
        send_ack(app, PROTO_BAD_VALUE, PROTO_REASON_BAD_FIELD);
        return;
    }
    if (app->session_id != 0u && app->ctl.mode != CTL_MODE_IDLE) {
        /* The old session's motion ends in a controlled stop. */
        struct ctl_command stop;
        __builtin_memset(&stop, 0, sizeof(stop));
        stop.kind = CTL_CMD_STOP;
        post_command(app, &stop, false);
    }
    const uint32_t old = app->session_id;
    app->session_opens++;
    uint32_t id = mix32(hal_boot_count() * 0x9E3779B9u ^
                        mix32(app->session_opens ^ mix32(hal_cycles() ^ mix32(m.host_nonce))));
    while (id == 0u || id == old) {
        id = mix32(id + 1u);
    }
    app->session_id = id;
    app->session_seq = 0u;
    app->command_timeout_ms = (uint16_t)timeout_ms;
    /* The monitor's link timeout is the session's command timeout, armed now. */
    const uint32_t saved = hal_lock_tick();
    monitor_link_open(&app->ctl.monitor, &app->config.monitor, (float)timeout_ms * 0.001f);
    hal_unlock_tick(saved);
    const struct proto_session answer = {m.host_nonce, id, (uint16_t)timeout_ms};
    uint8_t payload[PROTO_PAYLOAD_MAX];
    send(app, PROTO_SESSION, payload, proto_pack_session(&answer, payload));
}

/*
 * The session check of a host frame: PROTO_REASON_NONE when it belongs to
 * the open session with a fresh cmd_seq (a HIL_SAMPLE: the session only).
 * Stale and foreign frames are counted here.
 */
static uint8_t session_check(struct app *app, uint8_t type, const struct proto_session_ref *ref)
{
    if (app->session_id == 0u) {
        return PROTO_REASON_NO_SESSION;
    }
    if (ref->session_id != app->session_id) {
        app->rx_foreign++;
        return PROTO_REASON_FOREIGN;
    }
    if (type != PROTO_HIL_SAMPLE && ref->cmd_seq <= app->session_seq) {
        app->rx_stale++;
        return PROTO_REASON_STALE;
    }
    return PROTO_REASON_NONE;
}

/* The watchdog's timeout for the periodic tick at @p rate_hz: APP_WATCHDOG_PERIODS
 * periods, and never below APP_WATCHDOG_MIN_US. */
static uint32_t watchdog_timeout_us(uint32_t rate_hz)
{
    const uint32_t wdg_us = APP_WATCHDOG_PERIODS * (1000000u / rate_hz);
    return wdg_us > APP_WATCHDOG_MIN_US ? wdg_us : APP_WATCHDOG_MIN_US;
}

/* The message length after the session reference of a host frame that has one. */
static size_t body_len(uint8_t type)
{
    switch (type) {
    case PROTO_COMMAND:
        return PROTO_COMMAND_LEN;
    case PROTO_SET_GAINS:
        return PROTO_GAINS_LEN;
    case PROTO_SET_TELEMETRY:
        return 2u;
    case PROTO_HIL_START:
        return PROTO_HIL_START_LEN;
    case PROTO_HIL_SAMPLE:
        return PROTO_HIL_SAMPLE_LEN;
    default:
        return 0u; /* HEARTBEAT, CLEAR_FAULT, HIL_STOP: the reference only */
    }
}

/* HIL_STOP: back to the periodic tick on the board's own encoders, the
 * controller restarted in IDLE at rest at the origin, steering unknown (as at
 * boot), every latched fault kept. */
static void hil_stop(struct app *app)
{
    if (!app->hil) {
        send_ack(app, PROTO_REFUSED, PROTO_REASON_NOT_HIL);
        return;
    }
    const uint32_t saved = hal_lock_tick();
    app->hil = false;
    app->hil_init_pending = false;
    app->hil_output_ready = false;
    struct ctl_inputs *in = &app->in;
    hal_encoders_read(in->counts, &in->index_flags, in->index_counts);
    const uint32_t kept = app->ctl.faults;
    const float pose[3] = {0.0f, 0.0f, 0.0f};
    ctl_init(&app->ctl, &app->config, in->counts, pose, NULL);
    app->ctl.faults = kept;
    in->command.seq = 0u;
    hal_unlock_tick(saved);
    if (!hal_tick_start(app->rate_hz)) {
        send_ack(app, PROTO_REFUSED, PROTO_REASON_MODE); /* the power stage stays held */
        return;
    }
    /* The tick's own watchdog again, and the power stage back to the
     * controller, which is in IDLE (motors off) until a command. */
    hal_watchdog_start(watchdog_timeout_us(app->rate_hz));
    hal_hil_power_hold(false);
    send_ack(app, PROTO_OK, PROTO_REASON_NONE);
}

/* Not inlined: each handler's buffers stay out of app_poll's frame. */
__attribute__((noinline)) static void handle_frame(struct app *app, struct proto_frame *f)
{
    app->rx_type = f->type;
    app->rx_frame_seq = f->seq;
    app->rx_cmd_seq = 0u;
    if (f->type == PROTO_OPEN_SESSION) {
        open_session(app, f);
        return;
    }
    if (proto_session_prefix_len(f->type) != 0u) {
        /* The session reference off the front: f is the message from here on. */
        struct proto_session_ref ref;
        if (!proto_split_session(f, &ref, f)) {
            send_ack(app, PROTO_BAD_LENGTH, PROTO_REASON_NONE);
            return;
        }
        app->rx_cmd_seq = ref.cmd_seq;
        if (f->len != body_len(f->type)) {
            /* Checked first: a damaged frame is neither fresh nor a sign of life. */
            send_ack(app, PROTO_BAD_LENGTH, PROTO_REASON_NONE);
            return;
        }
        const uint8_t verdict = session_check(app, f->type, &ref);
        if (verdict != PROTO_REASON_NONE) {
            /* STOP and IDLE are never refused: whatever their session and seq. */
            struct proto_command m;
            if (f->type != PROTO_COMMAND || !proto_unpack_command(f, &m) || !stop_kind(m.kind)) {
                send_ack(app, PROTO_REFUSED, verdict);
                return;
            }
        } else if (f->type != PROTO_HIL_SAMPLE) {
            /* Fresh in the open session: the one counter moves on, and the
             * frame is a sign of life for the link monitor. */
            app->session_seq = ref.cmd_seq;
            app->heard = true;
        }
    }
    struct ctl_command cmd;
    __builtin_memset(&cmd, 0, sizeof(cmd));
    switch (f->type) {
    case PROTO_HEARTBEAT:
        if (f->len != 0u) {
            send_ack(app, PROTO_BAD_LENGTH, PROTO_REASON_NONE);
        }
        return;
    case PROTO_COMMAND: {
        struct proto_command m;
        if (!proto_unpack_command(f, &m)) {
            send_ack(app, PROTO_BAD_LENGTH, PROTO_REASON_NONE);
            return;
        }
        if (m.kind == CTL_CMD_NONE || m.kind == CTL_CMD_CLEAR_FAULT) {
            /* clearing has its own message */
            send_ack(app, PROTO_BAD_VALUE, PROTO_REASON_BAD_FIELD);
            return;
        }
        if (m.kind == CTL_CMD_VELOCITY) {
            /* As a vector, through the kinematics, against every motor's limit:
             * here, not in the tick (its budget). */
            const enum ctl_check check =
                ctl_velocity_check(&app->config, m.velocity, NULL, NULL, NULL);
            if (check != CTL_CHECK_OK) {
                send_ack(app, PROTO_BAD_VALUE,
                         check == CTL_CHECK_OVER_SPEED ? PROTO_REASON_OVER_SPEED
                                                       : PROTO_REASON_BAD_FIELD);
                return;
            }
        }
        cmd.kind = m.kind;
        cmd.trajectory = m.trajectory;
        cmd.semi_x_m = m.semi_x_m;
        cmd.semi_y_m = m.semi_y_m;
        cmd.period_s = m.period_s;
        __builtin_memcpy(cmd.velocity, m.velocity, sizeof(cmd.velocity));
        post_command(app, &cmd, true);
        return;
    }
    case PROTO_CLEAR_FAULT:
        if (f->len != 0u) {
            send_ack(app, PROTO_BAD_LENGTH, PROTO_REASON_NONE);
            return;
        }
        cmd.kind = CTL_CMD_CLEAR_FAULT;
        post_command(app, &cmd, true);
        return;
    case PROTO_SET_GAINS: {
        struct proto_gains g;
        if (!proto_unpack_gains(f, &g)) {
            send_ack(app, PROTO_BAD_LENGTH, PROTO_REASON_NONE);
            return;
        }
        if (app->ctl.mode != CTL_MODE_IDLE) {
            send_ack(app, PROTO_REFUSED, PROTO_REASON_NOT_IDLE); /* never mid-path */
            return;
        }
        for (int a = 0; a < 3; a++) {
            if (!gain_ok(g.kp_1_s2[a], APP_GAIN_KP_MAX_1_S2) ||
                !gain_ok(g.kv_1_s[a], APP_GAIN_KV_MAX_1_S)) {
                send_ack(app, PROTO_BAD_VALUE, PROTO_REASON_GAIN_RANGE);
                return;
            }
        }
        /* The loop they make: positive, damped, and slow beside the rate. */
        static const uint8_t gain_reason[] = {
            [CTL_CHECK_GAIN_RANGE] = PROTO_REASON_GAIN_RANGE,
            [CTL_CHECK_UNDERDAMPED] = PROTO_REASON_UNDERDAMPED,
            [CTL_CHECK_TOO_FAST] = PROTO_REASON_GAIN_TOO_FAST,
        };
        const enum ctl_check check =
            ctl_gains_check(g.kp_1_s2, g.kv_1_s, (float)app->rate_hz, NULL);
        if (check != CTL_CHECK_OK) {
            send_ack(app, PROTO_BAD_VALUE, gain_reason[check]);
            return;
        }
        const uint32_t saved = hal_lock_tick();
        __builtin_memcpy(app->config.gains.kp_1_s2, g.kp_1_s2, sizeof(g.kp_1_s2));
        __builtin_memcpy(app->config.gains.kv_1_s, g.kv_1_s, sizeof(g.kv_1_s));
        hal_unlock_tick(saved);
        send_ack(app, PROTO_OK, PROTO_REASON_NONE);
        return;
    }
    case PROTO_SET_TELEMETRY: {
        if (f->len != 2u) {
            send_ack(app, PROTO_BAD_LENGTH, PROTO_REASON_NONE);
            return;
        }
        const uint32_t ticks = (uint32_t)f->payload[0] | (uint32_t)f->payload[1] << 8;
        if (ticks > APP_TELEMETRY_MAX_TICKS) {
            send_ack(app, PROTO_BAD_VALUE, PROTO_REASON_BAD_FIELD);
            return;
        }
        app->telemetry_ticks = ticks;
        send_ack(app, PROTO_OK, PROTO_REASON_NONE);
        return;
    }
    case PROTO_GET_INFO:
        if (f->len != 0u) {
            send_ack(app, PROTO_BAD_LENGTH, PROTO_REASON_NONE);
            return;
        }
        send_info(app);
        if ((app->faults & (APP_FAULT_PREV_CRASH | APP_FAULT_WATCHDOG)) != 0u) {
            app->fault_report_pending = true; /* repeated until cleared */
        }
        return;
    case PROTO_HIL_START: {
        struct proto_hil_start st;
        if (!proto_unpack_hil_start(f, &st)) {
            send_ack(app, PROTO_BAD_LENGTH, PROTO_REASON_NONE);
            return;
        }
        if (!hil_start_ok(&st)) {
            send_ack(app, PROTO_BAD_VALUE, PROTO_REASON_BAD_FIELD);
            return;
        }
        const uint8_t refused = hil_start_refusal(app);
        if (refused != PROTO_REASON_NONE) {
            send_ack(app, PROTO_REFUSED, refused);
            return;
        }
        hal_tick_stop();
        /* The session's motors are the host's simulation: the power stage is
         * held off whatever the steps compute; the watchdog waits for the
         * host's samples (docs/board.md, Watchdog). */
        hal_hil_power_hold(true);
        hal_watchdog_start(APP_WATCHDOG_HIL_US);
        const uint32_t saved = hal_lock_tick();
        app->hil_start = st;
        app->hil_init_pending = true;
        app->hil = true;
        hal_unlock_tick(saved);
        send_ack(app, PROTO_OK, PROTO_REASON_NONE);
        return;
    }
    case PROTO_HIL_STOP:
        if (f->len != 0u) {
            send_ack(app, PROTO_BAD_LENGTH, PROTO_REASON_NONE);
            return;
        }
        hil_stop(app);
        return;
    case PROTO_HIL_SAMPLE: {
        struct proto_hil_sample hs;
        if (!proto_unpack_hil_sample(f, &hs)) {
            send_ack(app, PROTO_BAD_LENGTH, PROTO_REASON_NONE);
            return;
        }
        if (!app->hil) {
            send_ack(app, PROTO_REFUSED, PROTO_REASON_NOT_HIL);
            return;
        }
        const uint32_t saved = hal_lock_tick();
        struct ctl_inputs *in = &app->in;
        __builtin_memcpy(in->counts, hs.counts, sizeof(in->counts));
        in->index_flags = hs.index_flags;
        __builtin_memcpy(in->index_counts, hs.index_counts, sizeof(in->index_counts));
        app->hil_step = hs.step;
        app->hil_flags = hs.flags;
        hal_unlock_tick(saved);
        hal_tick_trigger();
        send_hil_output(app);
        return;
    }
    default:
        send_ack(app, PROTO_UNKNOWN, PROTO_REASON_NONE);
        return;
    }
}

__attribute__((noinline)) static void send_telemetry(struct app *app)
{
    struct proto_telemetry t;
    const uint32_t saved = hal_lock_tick();
    const struct ctl_outputs *o = &app->out;
    struct ctl_telemetry tm;
    ctl_telemetry(&app->ctl, &tm); /* gathered here, not in the tick */
    t.tick = app->tick_count - 1u; /* the step that wrote out: telemetry runs after the first */
    t.mode = o->mode;
    t.command_status = o->command_status;
    t.ctl_status = o->status;
    t.ctl_faults = o->faults;
    t.app_faults = app->faults;
    __builtin_memcpy(t.pose_est, tm.pose_est, sizeof(t.pose_est));
    __builtin_memcpy(t.pose_des, tm.pose_des, sizeof(t.pose_des));
    __builtin_memcpy(t.nu_est, tm.nu_est, sizeof(t.nu_est));
    __builtin_memcpy(t.phi_rad, tm.phi_rad, sizeof(t.phi_rad));
    for (unsigned k = 0; k < HAL_NMOTOR; k++) {
        t.duty[k] = app->motors_on ? o->duty[k] : 0.0f; /* as applied */
    }
    t.residual_m_s = tm.residual_m_s;
    t.limit_scale = tm.limit_scale;
    t.isr_cycles_last = app->cycles_last;
    t.isr_cycles_max = app->cycles_max;
    t.isr_cycles_mean = app->cycles_mean;
    hal_unlock_tick(saved);
    uint8_t payload[PROTO_PAYLOAD_MAX];
    send(app, PROTO_TELEMETRY, payload, proto_pack_telemetry(&t, payload));
}

__attribute__((noinline)) static void send_status(struct app *app, uint32_t tick)
{
    const struct proto_status s = {
        .tick = tick,
        .rx_frames = app->parser.stats.frames,
        .rx_crc_errors = app->parser.stats.crc_errors,
        .rx_bad_frames = app->parser.stats.bad_frames,
        .rx_overflows = app->parser.stats.overflows,
        .rx_rejected = app->rx_rejected,
        .tx_dropped = app->tx_dropped,
        .overruns = app->overruns,
        .stack_free_bytes = hal_stack_free_bytes(),
        .app_faults = app->faults,
        .rx_overruns = hal_link_rx_overruns(),
        .rx_stale = app->rx_stale,
        .rx_foreign = app->rx_foreign,
    };
    uint8_t payload[PROTO_PAYLOAD_MAX];
    send(app, PROTO_STATUS, payload, proto_pack_status(&s, payload));
}

void app_poll(struct app *app)
{
    /* Up to APP_RX_BYTES_PER_POLL bytes a pass: bounded work, and more than
     * the link delivers between two ticks at any supported rate and baud. */
    uint8_t bytes[64];
    struct proto_frame frame;
    struct hal_breadcrumbs *crumbs = app->crumbs;
    for (size_t total = 0; total < APP_RX_BYTES_PER_POLL;) {
        crumbs->main_stage = APP_STAGE_RX;
        const size_t n = hal_link_read(bytes, sizeof(bytes));
        for (size_t i = 0; i < n; i++) {
            if (proto_parser_feed(&app->parser, bytes[i], &frame)) {
                crumbs->main_stage = APP_STAGE_FRAME;
                handle_frame(app, &frame);
                crumbs->main_stage = APP_STAGE_RX;
            }
        }
        if (n < sizeof(bytes)) {
            break;
        }
        total += n;
    }
    crumbs->main_stage = APP_STAGE_SEND;
    send_hil_output(app);
    send_done_ack(app);
    if (app->fault_report_pending) {
        uint8_t payload[PROTO_PAYLOAD_MAX];
        const size_t len = proto_pack_fault_report(&app->fault_report, payload);
        const uint32_t dropped = app->tx_dropped;
        send(app, PROTO_FAULT_REPORT, payload, len);
        app->fault_report_pending = app->tx_dropped != dropped; /* retry when it did not fit */
    }
    const uint32_t tick = app->tick_count;
    if (app->telemetry_ticks != 0u && tick - app->last_telemetry_tick >= app->telemetry_ticks) {
        app->last_telemetry_tick = tick;
        send_telemetry(app);
    }
    if (tick - app->last_status_tick >= app->rate_hz) {
        app->last_status_tick = tick;
        send_status(app, tick);
    }
    /* Fed only when the control tick has run since the last feed: a stalled
     * tick or a stalled main loop both end in a watchdog reset. */
    if (tick != app->last_fed_tick) {
        crumbs->main_stage = APP_STAGE_FEED;
        app->last_fed_tick = tick;
        hal_watchdog_feed();
    }
}

void app_main(void)
{
    struct app *app = app_instance();
    hal_init();
    struct hal_fault_record crash;
    const bool crashed = hal_fault_record_read(&crash);
    const bool ok = app_init(app, APP_CONTROL_RATE_HZ, hal_board_id(), hal_reset_cause(),
                             hal_board_faults(), crashed ? &crash : NULL);
    hal_watchdog_start(watchdog_timeout_us(APP_CONTROL_RATE_HZ));
    if (!ok || !hal_tick_start(APP_CONTROL_RATE_HZ)) {
        /* Motors stay off; the watchdog is never fed and resets the board. */
        hal_motors_off();
        app->faults |= APP_FAULT_TICK;
    }
    for (;;) {
        app_poll(app);
        /* In a HIL session no tick wakes the loop, and the samples come by
         * DMA, which wakes nothing: the loop polls instead of sleeping. */
        if (!app->hil) {
            app->crumbs->main_stage = APP_STAGE_IDLE;
            hal_idle();
        }
    }
}

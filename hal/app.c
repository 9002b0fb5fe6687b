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
            const struct proto_hil_start *st = &app->hil_start;
            ctl_init(&app->ctl, &app->config, in->counts, st->pose,
                     st->phi_known != 0u ? st->phi_rad : NULL);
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
        const bool refused = ((faults & APP_FAULTS_NO_MOTION) != 0u && motion_kind(kind)) ||
                             (kind == CTL_CMD_CLEAR_FAULT &&
                              (app->ctl.mode != CTL_MODE_IDLE || !hal_estop_release()));
        if (refused) {
            /* Done now: the main loop, which reads both, cannot run within the tick. */
            app->mailbox_done_status = CTL_COMMAND_REJECTED_MODE;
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

static void send_ack(struct app *app, uint8_t type, uint8_t seq, uint8_t result)
{
    if (result != PROTO_OK) {
        app->rx_rejected++;
    }
    const struct proto_ack ack = {type, seq, result};
    uint8_t payload[PROTO_PAYLOAD_MAX];
    send(app, PROTO_ACK, payload, proto_pack_ack(&ack, payload));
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
    return g == g && g >= 0.0f && g <= max; /* g == g: not NaN */
}

/* Post a command for the tick; its ACK follows when the tick has taken it. */
static void post_command(struct app *app, const struct proto_frame *f, const struct ctl_command *c)
{
    if (app->ack_pending) {
        send_ack(app, f->type, f->seq, PROTO_REFUSED); /* one command in flight at a time */
        return;
    }
    const uint32_t saved = hal_lock_tick();
    const uint32_t seq = app->mailbox.seq + 1u;
    app->mailbox = *c;
    app->mailbox.seq = seq;
    hal_unlock_tick(saved);
    app->ack_pending = true;
    app->ack_type = f->type;
    app->ack_frame_seq = f->seq;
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

/* Not inlined: each handler's buffers stay out of app_poll's frame. */
__attribute__((noinline)) static void handle_frame(struct app *app, const struct proto_frame *f)
{
    struct ctl_command cmd;
    __builtin_memset(&cmd, 0, sizeof(cmd));
    switch (f->type) {
    case PROTO_HEARTBEAT:
        if (f->len != 0u) {
            send_ack(app, f->type, f->seq, PROTO_BAD_LENGTH);
            return;
        }
        app->heard = true;
        return;
    case PROTO_COMMAND: {
        struct proto_command m;
        if (!proto_unpack_command(f, &m)) {
            send_ack(app, f->type, f->seq, PROTO_BAD_LENGTH);
            return;
        }
        if (m.kind == CTL_CMD_NONE || m.kind == CTL_CMD_CLEAR_FAULT) {
            send_ack(app, f->type, f->seq, PROTO_BAD_VALUE); /* clearing has its own message */
            return;
        }
        app->heard = true; /* a command is a sign of life too */
        cmd.kind = m.kind;
        cmd.trajectory = m.trajectory;
        cmd.semi_x_m = m.semi_x_m;
        cmd.semi_y_m = m.semi_y_m;
        cmd.period_s = m.period_s;
        __builtin_memcpy(cmd.velocity, m.velocity, sizeof(cmd.velocity));
        post_command(app, f, &cmd);
        return;
    }
    case PROTO_CLEAR_FAULT:
        if (f->len != 0u) {
            send_ack(app, f->type, f->seq, PROTO_BAD_LENGTH);
            return;
        }
        cmd.kind = CTL_CMD_CLEAR_FAULT;
        post_command(app, f, &cmd);
        return;
    case PROTO_SET_GAINS: {
        struct proto_gains g;
        if (!proto_unpack_gains(f, &g)) {
            send_ack(app, f->type, f->seq, PROTO_BAD_LENGTH);
            return;
        }
        for (int a = 0; a < 3; a++) {
            if (!gain_ok(g.kp_1_s2[a], APP_GAIN_KP_MAX_1_S2) ||
                !gain_ok(g.kv_1_s[a], APP_GAIN_KV_MAX_1_S)) {
                send_ack(app, f->type, f->seq, PROTO_BAD_VALUE);
                return;
            }
        }
        const uint32_t saved = hal_lock_tick();
        __builtin_memcpy(app->config.gains.kp_1_s2, g.kp_1_s2, sizeof(g.kp_1_s2));
        __builtin_memcpy(app->config.gains.kv_1_s, g.kv_1_s, sizeof(g.kv_1_s));
        hal_unlock_tick(saved);
        send_ack(app, f->type, f->seq, PROTO_OK);
        return;
    }
    case PROTO_SET_TELEMETRY: {
        if (f->len != 2u) {
            send_ack(app, f->type, f->seq, PROTO_BAD_LENGTH);
            return;
        }
        const uint32_t ticks = (uint32_t)f->payload[0] | (uint32_t)f->payload[1] << 8;
        if (ticks > APP_TELEMETRY_MAX_TICKS) {
            send_ack(app, f->type, f->seq, PROTO_BAD_VALUE);
            return;
        }
        app->telemetry_ticks = ticks;
        send_ack(app, f->type, f->seq, PROTO_OK);
        return;
    }
    case PROTO_GET_INFO:
        if (f->len != 0u) {
            send_ack(app, f->type, f->seq, PROTO_BAD_LENGTH);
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
            send_ack(app, f->type, f->seq, PROTO_BAD_LENGTH);
            return;
        }
        if (!hil_start_ok(&st)) {
            send_ack(app, f->type, f->seq, PROTO_BAD_VALUE);
            return;
        }
        if (app->ctl.mode != CTL_MODE_IDLE || app->ack_pending) {
            send_ack(app, f->type, f->seq, PROTO_REFUSED);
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
        send_ack(app, f->type, f->seq, PROTO_OK);
        return;
    }
    case PROTO_HIL_SAMPLE: {
        struct proto_hil_sample hs;
        if (!proto_unpack_hil_sample(f, &hs)) {
            send_ack(app, f->type, f->seq, PROTO_BAD_LENGTH);
            return;
        }
        if (!app->hil) {
            send_ack(app, f->type, f->seq, PROTO_REFUSED);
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
        send_ack(app, f->type, f->seq, PROTO_UNKNOWN);
        return;
    }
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
    if (app->ack_pending && app->mailbox_done_seq == app->mailbox.seq) {
        app->ack_pending = false;
        send_ack(app, app->ack_type, app->ack_frame_seq, ack_result(app->mailbox_done_status));
    }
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
    const uint32_t period_us = 1000000u / APP_CONTROL_RATE_HZ;
    const uint32_t wdg_us = APP_WATCHDOG_PERIODS * period_us;
    hal_watchdog_start(wdg_us > APP_WATCHDOG_MIN_US ? wdg_us : APP_WATCHDOG_MIN_US);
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

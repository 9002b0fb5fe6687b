/*
 * hil --emulate (hil_emu.h): the F407 image in the register-level emulator,
 * in closed loop with the simulated robot.
 *
 * Per control period of the simulation: the plant's encoder counts since the
 * last period become quadrature edges on the encoder timers' pins (the index
 * pulse among them where the plant passed it), a new command or a heartbeat
 * goes out as frames on USART3's RX line, and the emulator runs the image
 * until its control tick has returned. The duties the plant then gets are the
 * ones at the pins: the PWM compare over ARR + 1, signed by the direction pin,
 * zero while the driver enable is low. The log is the probe's: at the end of
 * every tick the step's inputs and outputs are read from the image's
 * app_storage and its telemetry from a call of its own ctl_telemetry().
 */
#include "hil_emu.h"

#include <stdlib.h>
#include <string.h>

#include "app.h"
#include "hil.h"
#include "target_layout.h"

_Static_assert(sizeof(struct ctl_inputs) == LAYOUT_SIZEOF_CTL_INPUTS,
               "struct ctl_inputs differs between the host and the target");
_Static_assert(sizeof(struct ctl_outputs) == LAYOUT_SIZEOF_CTL_OUTPUTS,
               "struct ctl_outputs differs between the host and the target");
_Static_assert(sizeof(struct ctl_telemetry) == LAYOUT_SIZEOF_CTL_TELEMETRY,
               "struct ctl_telemetry differs between the host and the target");
_Static_assert(offsetof(struct ctl_outputs, telemetry) == LAYOUT_CTL_OUTPUTS_TELEMETRY,
               "struct ctl_outputs differs between the host and the target");
_Static_assert(offsetof(struct ctl_inputs, command) == LAYOUT_CTL_INPUTS_COMMAND,
               "struct ctl_inputs differs between the host and the target");

/* The board's wiring (docs/board.md): joint k's encoder on TIMx, the tick on TIM7. */
static const unsigned encoder_timer[6] = {1u, 8u, 2u, 3u, 4u, 5u};

/* The tick's new compares take effect at the PWM timers' next update (their
 * preload, one 20 kHz period at most): the power stage's duties for the
 * period are read after that, 60 us past the tick's end. */
#define PWM_SETTLE_PS 60000000ull

/* The probe's scratch for ctl_telemetry()'s output: the top of the CCM,
 * which the image does not use (linker/stm32f407vg.ld). */
#define PROBE_SCRATCH 0x1000ff00u

static const struct {
    const char *name;
    enum hil_emu_inject kind;
} inject_names[] = {
    {"estop-pulse", HIL_EMU_INJECT_ESTOP_PULSE},
    {"tick-stall", HIL_EMU_INJECT_TICK_STALL},
    {"hse-fail", HIL_EMU_INJECT_HSE_FAIL},
    {"rx-flood", HIL_EMU_INJECT_RX_FLOOD},
    {"halt", HIL_EMU_INJECT_HALT},
    {"estop-race", HIL_EMU_INJECT_ESTOP_RACE},
    {"rx-stall", HIL_EMU_INJECT_RX_STALL},
};

bool hil_emu_parse_inject(const char *text, enum hil_emu_inject *kind, double *at_s)
{
    const char *at = strchr(text, '@');
    for (size_t i = 0; i < sizeof(inject_names) / sizeof(inject_names[0]); i++) {
        const size_t n = strlen(inject_names[i].name);
        if (strncmp(text, inject_names[i].name, n) != 0 || (text[n] != '\0' && text[n] != '@')) {
            continue;
        }
        double t = 0.0;
        if (at != NULL) {
            char *end = NULL;
            t = strtod(at + 1, &end);
            if (end == at + 1 || *end != '\0' || !(t >= 0.0 && t <= 3600.0)) {
                return false;
            }
        } else if (inject_names[i].kind != HIL_EMU_INJECT_HSE_FAIL) {
            return false; /* only the crystal fails from power-on without a time */
        }
        *kind = inject_names[i].kind;
        *at_s = t;
        return true;
    }
    return false;
}

bool hil_emu_parse_lsi_hz(const char *text, uint32_t *hz)
{
    char *end = NULL;
    const unsigned long v = strtoul(text, &end, 10);
    if (end == text || *end != '\0' || v < 17000ul || v > 47000ul) {
        return false;
    }
    *hz = (uint32_t)v;
    return true;
}

const char *hil_emu_inject_name(enum hil_emu_inject kind)
{
    for (size_t i = 0; i < sizeof(inject_names) / sizeof(inject_names[0]); i++) {
        if (inject_names[i].kind == kind) {
            return inject_names[i].name;
        }
    }
    return "none";
}

static double ms_since_injection(const struct hil_emu *e)
{
    return 1e-9 * (double)(f407emu_time_ps(e->emu) - e->inject_ps);
}

static int fail(struct hil_emu *e, const char *what)
{
    snprintf(e->error, sizeof(e->error), "%s", what);
    return -1;
}

static bool write_step(struct hil_emu *e, const struct oclog_step *st)
{
    if (e->log == NULL) {
        return true;
    }
    if (!e->header_written) {
        if (e->pending_n == e->pending_cap) {
            const size_t cap = e->pending_cap == 0u ? 256u : 2u * e->pending_cap;
            struct oclog_step *p = realloc(e->pending, cap * sizeof(*p));
            if (p == NULL) {
                return false;
            }
            e->pending = p;
            e->pending_cap = cap;
        }
        e->pending[e->pending_n++] = *st;
        return true;
    }
    return oclog_write_step(e->log, &st->sample, &st->output);
}

/* The race's edge came: the injection's clock starts there (called before
 * anything is timed from it). */
static void race_fired(struct hil_emu *e)
{
    uint64_t at_ps = 0;
    if (e->race_armed && f407emu_pin_at_fired(e->emu, &at_ps)) {
        e->race_armed = false;
        e->inject_ps = at_ps;
    }
}

/* HIL mode: the power stage as the pins have it, counted (the session must
 * never enable it, whatever the steps compute). */
static void watch_hil_pins(struct hil_emu *e)
{
    struct f407emu_motors m;
    f407emu_motors(e->emu, &m);
    e->pins.checks++;
    e->pins.enable_on += m.enable ? 1u : 0u;
    e->pins.compare_on += m.compare_set ? 1u : 0u;
    e->pins.edges = m.enable_edges;
}

/* One control tick has returned: read it as a probe would, log it. */
static int take_tick(struct hil_emu *e)
{
    race_fired(e);
    struct ctl_inputs in;
    struct ctl_outputs out;
    uint32_t app_faults = 0, cycles = 0;
    uint8_t motors_on = 0, command_set = 0;
    const uint32_t app = e->app_addr;
    if (!f407emu_read_mem(e->emu, app + LAYOUT_APP_IN, &in, sizeof(in)) ||
        !f407emu_read_mem(e->emu, app + LAYOUT_APP_OUT, &out, sizeof(out)) ||
        !f407emu_read_mem(e->emu, app + LAYOUT_APP_FAULTS, &app_faults, 4) ||
        !f407emu_read_mem(e->emu, app + LAYOUT_APP_CYCLES_LAST, &cycles, 4) ||
        !f407emu_read_mem(e->emu, app + LAYOUT_APP_MOTORS_ON, &motors_on, 1) ||
        !f407emu_read_mem(e->emu, app + LAYOUT_APP_COMMAND_SET, &command_set, 1)) {
        return fail(e, "the probe could not read the image's app_storage");
    }
    const uint32_t args[4] = {app + LAYOUT_APP_CTL, PROBE_SCRATCH, 0u, 0u};
    uint32_t ret = 0;
    if (!f407emu_call(e->emu, e->telemetry_fn, args, &ret, 100000u) ||
        !f407emu_read_mem(e->emu, PROBE_SCRATCH, &out.telemetry, sizeof(out.telemetry))) {
        snprintf(e->error, sizeof(e->error), "the probe's call of ctl_telemetry failed: %s",
                 f407emu_error(e->emu));
        return -1;
    }
    struct oclog_step st;
    memset(&st, 0, sizeof(st));
    struct proto_hil_sample *s = &st.sample;
    s->step = e->ticks;
    memcpy(s->counts, in.counts, sizeof(s->counts));
    s->index_flags = in.index_flags;
    memcpy(s->index_counts, in.index_counts, sizeof(s->index_counts));
    s->flags = (in.flags & MONITOR_INPUT_ESTOP) != 0u ? PROTO_HIL_FLAG_ESTOP : 0u;
    struct proto_hil_output *h = &st.output;
    h->step = e->ticks;
    /* As the board's own HIL output has it: the command this step took, or
     * none with the count as it stands. */
    h->command.seq = in.command.seq;
    if (command_set != 0u) {
        h->command.kind = in.command.kind;
        h->command.trajectory = in.command.trajectory;
        h->command.semi_x_m = in.command.semi_x_m;
        h->command.semi_y_m = in.command.semi_y_m;
        h->command.period_s = in.command.period_s;
        memcpy(h->command.velocity, in.command.velocity, sizeof(h->command.velocity));
    }
    hil_output_from_ctl(&out, h);
    h->motors_on = motors_on != 0u ? 1u : 0u;
    h->input_flags = in.flags;
    h->app_faults = app_faults;
    h->step_cost = cycles;
    if (!write_step(e, &st)) {
        return fail(e, "log: write failed");
    }
    if (e->injected && e->events.detect_ms < 0.0 && (app_faults & ~e->app_faults_at_inject) != 0u) {
        e->events.detect_ms = ms_since_injection(e);
        e->events.first_app_fault = app_faults & ~e->app_faults_at_inject;
    }
    if (e->samples) {
        watch_hil_pins(e);
    }
    struct f407emu_motors pins;
    f407emu_motors(e->emu, &pins);
    if (pins.enable_edges == e->edges_last + 1u && e->edge_last_ps != 0u) {
        const uint64_t gap = pins.enable_edge_ps - e->edge_last_ps;
        e->edge_gap_max_ps = gap > e->edge_gap_max_ps ? gap : e->edge_gap_max_ps;
    }
    /* This tick's edge, or none: a tick that did not drive ends the chain. */
    e->edge_last_ps = pins.enable_edges == e->edges_last + 1u ? pins.enable_edge_ps : 0u;
    e->edges_last = pins.enable_edges;
    e->last_out = out;
    e->last_app_faults = app_faults;
    e->last_motors_on = motors_on != 0u;
    struct f407emu_stats stats;
    f407emu_stats(e->emu, &stats);
    if (e->ticks > 0u) { /* the first tick starts the controller: not counted, as on QEMU */
        e->insns_sum += (double)stats.irq_insns_last;
        e->insns_max = stats.irq_insns_last > e->insns_max ? stats.irq_insns_last : e->insns_max;
        e->insns_n++;
    }
    e->ticks++;
    return 0;
}

const char *hil_emu_app_fault_name(uint32_t app_faults)
{
    static const struct {
        uint32_t bit;
        const char *name;
    } names[] = {
        {APP_FAULT_OVERRUN, "overrun"},       {APP_FAULT_ESTOP, "estop"},
        {APP_FAULT_CTL, "controller"},        {APP_FAULT_TICK, "tick"},
        {APP_FAULT_PREV_CRASH, "prev-crash"}, {APP_FAULT_WATCHDOG, "watchdog"},
        {APP_FAULT_CLOCK, "clock"},
    };
    for (size_t i = 0; i < sizeof(names) / sizeof(names[0]); i++) {
        if ((app_faults & names[i].bit) != 0u) {
            return names[i].name;
        }
    }
    return app_faults == 0u ? "none" : "other";
}

bool hil_emu_send(struct hil_emu *e, const uint8_t *wire, size_t n)
{
    if (e->host_latency_ms == 0u && e->delayed_n == 0u) {
        f407emu_uart_send(e->emu, wire, n);
        return true;
    }
    if (e->delayed_n == sizeof(e->delayed) / sizeof(e->delayed[0]) || n > PROTO_WIRE_MAX) {
        snprintf(e->error, sizeof(e->error), "more than %u frames wait for the host latency",
                 (unsigned)(sizeof(e->delayed) / sizeof(e->delayed[0])));
        return false;
    }
    struct hil_emu_delayed *d = &e->delayed[e->delayed_n++];
    d->release_ps = f407emu_time_ps(e->emu) +
                    (uint64_t)e->host_latency_ms * (uint64_t)(F407EMU_PS_PER_S / 1000u);
    d->len = (uint16_t)n;
    memcpy(d->bytes, wire, n);
    return true;
}

/* Frames whose host latency has passed go onto the line, in order. */
static void release_delayed(struct hil_emu *e)
{
    const uint64_t now = f407emu_time_ps(e->emu);
    unsigned done = 0;
    while (done < e->delayed_n && e->delayed[done].release_ps <= now) {
        f407emu_uart_send(e->emu, e->delayed[done].bytes, e->delayed[done].len);
        done++;
    }
    if (done > 0u) {
        memmove(e->delayed, &e->delayed[done], (e->delayed_n - done) * sizeof(e->delayed[0]));
        e->delayed_n -= done;
    }
}

static int take_reset(struct hil_emu *e)
{
    e->events.resets++;
    if (e->injected && e->events.reset_ms < 0.0) {
        e->events.reset_ms = ms_since_injection(e);
    }
    /* A new boot knows no session: the host opens another at its next step. */
    e->reopen_session = true;
    /* The stall was the old boot's; the new one takes its tick again. */
    f407emu_irq_block(e->emu, HIL_EMU_TICK_IRQ, false);
    f407emu_watch_irq(e->emu, HIL_EMU_TICK_IRQ);
    /* The controller restarts at its boot: the replay must restart it too,
     * from the counts app_init() read, which the first tick's entry still
     * finds in app_storage (take_boot_counts). */
    e->await_boot_counts = true;
    return 0;
}

static int take_boot_counts(struct hil_emu *e)
{
    e->await_boot_counts = false;
    uint16_t counts[6];
    if (!f407emu_read_mem(e->emu, e->app_addr + LAYOUT_APP_IN, counts, sizeof(counts))) {
        return fail(e, "the probe could not read the image's app_storage");
    }
    uint8_t body[12];
    for (unsigned k = 0; k < 6u; k++) {
        body[2u * k] = (uint8_t)counts[k];
        body[2u * k + 1u] = (uint8_t)(counts[k] >> 8);
    }
    if (e->log != NULL && e->header_written &&
        !oclog_write_record(e->log, OCLOG_RECORD_BOOT, body, sizeof(body))) {
        return fail(e, "log: write failed");
    }
    return 0;
}

/* Run to @p until_ps; stop early after a tick (@p stop_on_tick) or a sent byte (@p wake_tx). */
static int run_until(struct hil_emu *e, uint64_t until_ps, bool stop_on_tick, bool wake_tx,
                     bool *ticked)
{
    if (ticked != NULL) {
        *ticked = false;
    }
    while (f407emu_time_ps(e->emu) < until_ps) {
        const unsigned wake = F407EMU_WAKE_TICK_DONE | F407EMU_WAKE_RESET |
                              (wake_tx ? F407EMU_WAKE_TX : 0u) |
                              (e->await_boot_counts ? F407EMU_WAKE_TICK_ENTRY : 0u);
        switch (f407emu_run(e->emu, until_ps, wake)) {
        case F407EMU_STOP_TIME:
            break;
        case F407EMU_STOP_TICK_ENTRY:
            if (take_boot_counts(e) != 0) {
                return -1;
            }
            break;
        case F407EMU_STOP_TICK_DONE:
            if (take_tick(e) != 0) {
                return -1;
            }
            if (ticked != NULL) {
                *ticked = true;
            }
            if (stop_on_tick) {
                return 0;
            }
            break;
        case F407EMU_STOP_TX:
            return 0;
        case F407EMU_STOP_RESET:
            if (take_reset(e) != 0) {
                return -1;
            }
            break;
        case F407EMU_STOP_ERROR:
        default:
            snprintf(e->error, sizeof(e->error), "%s", f407emu_error(e->emu));
            return -1;
        }
    }
    return 0;
}

int hil_emu_run(struct hil_emu *e, uint64_t until_ps, bool wake_tx)
{
    for (;;) {
        release_delayed(e);
        uint64_t to = until_ps;
        if (e->delayed_n > 0u && e->delayed[0].release_ps < to) {
            to = e->delayed[0].release_ps;
        }
        const uint64_t t0 = f407emu_time_ps(e->emu);
        if (run_until(e, to, false, wake_tx, NULL) != 0) {
            return -1;
        }
        const uint64_t t1 = f407emu_time_ps(e->emu);
        if (t1 >= until_ps || (wake_tx && t1 < to) || t1 == t0) {
            return 0; /* the deadline, or a byte came out */
        }
    }
}

int hil_emu_open(struct hil_emu *e, struct hil_link *link, const char *elf, uint32_t lsi_hz,
                 enum hil_emu_inject inject, double inject_at_s, FILE *log)
{
    memset(e, 0, sizeof(*e));
    e->events.reset_ms = e->events.motors_off_ms = e->events.motors_on_again_ms = -1.0;
    e->events.enable_off_ms = -1.0;
    e->events.detect_ms = -1.0;
    e->inject = inject;
    e->inject_at_s = inject_at_s;
    e->log = log;
    e->flood_rng = 0x2545f491u;
    struct f407emu_options opt;
    f407emu_options_default(&opt);
    if (lsi_hz != 0u) {
        opt.lsi_hz = lsi_hz;
    }
    if (inject == HIL_EMU_INJECT_HSE_FAIL) {
        opt.hse_hz = 0u;
        e->injected = true; /* from power-on */
    }
    e->emu = f407emu_create(elf, &opt, e->error, sizeof(e->error));
    if (e->emu == NULL) {
        return -1;
    }
    e->app_addr = f407emu_symbol(e->emu, "app_storage");
    e->telemetry_fn = f407emu_symbol(e->emu, "ctl_telemetry");
    if (e->app_addr == 0u || e->telemetry_fn == 0u) {
        snprintf(e->error, sizeof(e->error),
                 "%s: no app_storage or ctl_telemetry symbol (not the F407 image?)", elf);
        return -1;
    }
    f407emu_watch_irq(e->emu, HIL_EMU_TICK_IRQ);
    e->link = link;
    /* Boot until the first control tick has run: the link is set up by then
     * (bytes sent to a USART without its baud are lost, as on a board). */
    const uint64_t boot_limit_ps = f407emu_time_ps(e->emu) + HIL_EMU_BOOT_MAX_PS;
    bool ticked = false;
    while (!ticked && f407emu_time_ps(e->emu) < boot_limit_ps) {
        if (run_until(e, boot_limit_ps, true, false, &ticked) != 0) {
            return -1;
        }
    }
    if (!ticked) {
        snprintf(e->error, sizeof(e->error), "%s: no control tick within %.0f ms of power-on", elf,
                 1e-9 * (double)HIL_EMU_BOOT_MAX_PS);
        return -1;
    }
    e->boot_ms = 1e-9 * (double)f407emu_time_ps(e->emu);
    return 0;
}

/* The emulated board: its transmitted bytes, with model time run forward
 * until a frame of @p type is in them (timeout_ms of model time). */
static int wait_emulated(struct hil_link *link, uint8_t type, struct proto_frame *out)
{
    struct hil_emu *e = link->transport_ctx;
    const uint64_t deadline =
        f407emu_time_ps(e->emu) + (uint64_t)link->timeout_ms * (uint64_t)(F407EMU_PS_PER_S / 1000u);
    uint8_t buf[256];
    for (;;) {
        size_t n;
        bool found = false;
        while ((n = f407emu_uart_recv(e->emu, buf, sizeof(buf))) > 0u) {
            found = hil_link_take_bytes(link, buf, n, type, found ? NULL : out) || found;
        }
        if (found) {
            return 0;
        }
        if (f407emu_time_ps(e->emu) >= deadline) {
            snprintf(link->error, sizeof(link->error),
                     "the emulated board did not answer within %d ms of model time (waiting for "
                     "frame type 0x%02x)",
                     link->timeout_ms, type);
            return -1;
        }
        if (hil_emu_run(e, deadline, true) != 0) {
            snprintf(link->error, sizeof(link->error), "%s", e->error);
            return -1;
        }
        if (e->samples) {
            watch_hil_pins(e);
        }
    }
}

static int send_emulated(struct hil_link *link, const uint8_t *wire, size_t len)
{
    struct hil_emu *e = link->transport_ctx;
    /* Paced at the baud by the emulated USART, after the host's latency. */
    if (!hil_emu_send(e, wire, len)) {
        snprintf(link->error, sizeof(link->error), "%s", e->error);
        return -1;
    }
    return 0;
}

static void close_emulated(struct hil_link *link)
{
    hil_emu_close(link->transport_ctx);
}

static const struct hil_transport emulated = {send_emulated, wait_emulated, close_emulated};

int hil_link_open_emulate(struct hil_link *link, struct hil_emu *emu, const char *elf,
                          uint32_t lsi_hz, enum hil_emu_inject inject, double inject_at_s,
                          FILE *log)
{
    hil_link_init(link);
    link->timeout_ms = 1000; /* of model time */
    link->transport = &emulated;
    link->transport_ctx = emu;
    if (hil_emu_open(emu, link, elf, lsi_hz, inject, inject_at_s, log) != 0) {
        snprintf(link->error, sizeof(link->error), "%s", emu->error);
        return -1;
    }
    return 0;
}

void hil_emu_close(struct hil_emu *e)
{
    if (e->emu != NULL) {
        f407emu_destroy(e->emu);
        e->emu = NULL;
    }
    free(e->pending);
    e->pending = NULL;
    e->pending_n = e->pending_cap = 0u;
}

int hil_emu_remote_start(void *ctx, const uint16_t counts[6], const float pose[3],
                         const float *phi_rad)
{
    struct hil_run *run = ctx;
    struct hil_emu *e = run->link->transport_ctx;
    (void)pose;
    if (phi_rad != NULL) {
        return fail(e, "the F407 image starts with its steering angles unknown: run it with "
                       "homing (--home yes)");
    }
    /* The encoders count from power-on: the plant's present counts are their zero. */
    memcpy(e->last_counts, counts, sizeof(e->last_counts));
    e->counts_started = true;
    e->rate_hz = run->info.control_rate_hz;
    e->period_ps = F407EMU_PS_PER_S / e->rate_hz;
    e->param_hash = run->info.param_hash;
    e->step_end_ps = f407emu_time_ps(e->emu);
    e->last_command_seq = 0u;
    if (e->log != NULL) {
        struct oclog_header h;
        memset(&h, 0, sizeof(h));
        h.param_hash = run->info.param_hash;
        h.control_rate_hz = run->info.control_rate_hz;
        h.board = run->info.board;
        h.phi_known = 0u; /* as app_init(): at rest at the origin, steering unknown */
        if (!oclog_write_header(e->log, &h)) {
            return fail(e, "log: write failed");
        }
        e->header_written = true;
        for (size_t i = 0; i < e->pending_n; i++) {
            if (!oclog_write_step(e->log, &e->pending[i].sample, &e->pending[i].output)) {
                return fail(e, "log: write failed");
            }
        }
        e->pending_n = 0u;
    }
    run->step = 0u;
    return 0;
}

static bool motors_driven(const struct f407emu_motors *m)
{
    return m->enable &&
           (m->duty[0] != 0.0f || m->duty[1] != 0.0f || m->duty[2] != 0.0f || m->duty[3] != 0.0f);
}

/* The motor outputs against the injection's clock: off for good, or on again. */
static void watch_motors(struct hil_emu *e)
{
    if (!e->injected) {
        return;
    }
    race_fired(e);
    struct f407emu_motors m;
    f407emu_motors(e->emu, &m);
    const bool on = motors_driven(&m);
    if (!m.enable && e->events.enable_off_ms < 0.0) {
        e->events.enable_off_ms = ms_since_injection(e);
    }
    if (!on && e->events.motors_off_ms < 0.0) {
        e->events.motors_off_ms = ms_since_injection(e);
    } else if (on && e->events.motors_off_ms >= 0.0 && e->events.motors_on_again_ms < 0.0) {
        e->events.motors_on_again_ms = ms_since_injection(e);
    }
}

/* Run to @p until_ps in short slices, watching the pins (an injection's
 * window); stop after a tick when @p stop_on_tick. */
static int run_watched(struct hil_emu *e, uint64_t until_ps, bool stop_on_tick, bool *ticked)
{
    const uint64_t slice_ps = 5000000ull; /* 5 us */
    if (ticked != NULL) {
        *ticked = false;
    }
    while (f407emu_time_ps(e->emu) < until_ps) {
        uint64_t to = f407emu_time_ps(e->emu) + slice_ps;
        to = to < until_ps ? to : until_ps;
        bool t = false;
        if (run_until(e, to, stop_on_tick, false, &t) != 0) {
            return -1;
        }
        watch_motors(e);
        if (t) {
            if (ticked != NULL) {
                *ticked = true;
            }
            if (stop_on_tick) {
                return 0;
            }
        }
    }
    return 0;
}

static uint32_t flood_next(struct hil_emu *e)
{
    uint32_t x = e->flood_rng; /* xorshift32 */
    x ^= x << 13;
    x ^= x >> 17;
    x ^= x << 5;
    e->flood_rng = x;
    return x;
}

/* The board-only injection's part at the start of this period. */
static int inject_now(struct hil_emu *e, double t_s)
{
    if (e->inject == HIL_EMU_INJECT_NONE || e->inject == HIL_EMU_INJECT_HSE_FAIL) {
        return 0;
    }
    const uint64_t now = f407emu_time_ps(e->emu);
    if (!e->injected && !e->race_armed && t_s >= e->inject_at_s) {
        e->injected = true;
        e->inject_ps = now;
        e->app_faults_at_inject = e->last_app_faults;
        switch (e->inject) {
        case HIL_EMU_INJECT_ESTOP_PULSE: {
            f407emu_pin_set(e->emu, 'E', 4u, true);
            const uint64_t end = now + (uint64_t)(HIL_EMU_ESTOP_PULSE_S * 1e12);
            if (run_watched(e, end, false, NULL) != 0) {
                return -1;
            }
            f407emu_pin_set(e->emu, 'E', 4u, false);
            return 0;
        }
        case HIL_EMU_INJECT_TICK_STALL:
            f407emu_irq_block(e->emu, HIL_EMU_TICK_IRQ, true);
            return 0;
        case HIL_EMU_INJECT_RX_FLOOD:
            e->flood_end_ps = now + (uint64_t)(HIL_EMU_RX_FLOOD_S * 1e12);
            break;
        case HIL_EMU_INJECT_RX_STALL:
            e->flood_end_ps = now + (uint64_t)(HIL_EMU_RX_STALL_S * 1e12);
            f407emu_thread_stall(e->emu, true);
            e->thread_stalled = true;
            break;
        case HIL_EMU_INJECT_HALT:
            f407emu_debug_halt(e->emu, true);
            e->halted = true;
            return 0;
        case HIL_EMU_INJECT_ESTOP_RACE: {
            /* Timed from the edge itself (race_fired()), inside the next
             * driving tick's hal_motors_write. */
            const uint32_t fn = f407emu_symbol(e->emu, "hal_motors_write");
            if (fn == 0u) {
                return fail(e, "estop-race: the image has no hal_motors_write symbol");
            }
            e->race_armed = true;
            f407emu_pin_at(e->emu, fn, e->race_insns, 'E', 4u, true);
            return 0;
        }
        default:
            return 0;
        }
    }
    if ((e->inject == HIL_EMU_INJECT_RX_FLOOD || e->inject == HIL_EMU_INJECT_RX_STALL) &&
        now < e->flood_end_ps) {
        /* One period's worth of random bytes at the link's full rate. */
        struct f407emu_stats st;
        f407emu_stats(e->emu, &st);
        const uint32_t bits_per_period = 10u * e->rate_hz; /* 8N1: ten bits a byte */
        uint8_t junk[256];
        const uint32_t n = (st.usart3_baud + bits_per_period - 1u) / bits_per_period;
        const size_t len = n < sizeof(junk) ? (size_t)n : sizeof(junk);
        for (size_t i = 0; i < len; i++) {
            junk[i] = (uint8_t)flood_next(e);
        }
        f407emu_uart_send(e->emu, junk, len);
    }
    if (e->thread_stalled && (double)(now - e->inject_ps) >= HIL_EMU_RX_STALL_MAIN_S * 1e12) {
        f407emu_thread_stall(e->emu, false);
        e->thread_stalled = false;
    }
    if (e->halted && (double)(now - e->inject_ps) >= HIL_EMU_HALT_S * 1e12) {
        f407emu_debug_halt(e->emu, false);
        e->halted = false;
    }
    return 0;
}

int hil_emu_remote_step(void *ctx, const struct ctl_inputs *in, float dt_s, struct ctl_outputs *out)
{
    struct hil_run *run = ctx;
    struct hil_link *link = run->link;
    struct hil_emu *e = link->transport_ctx;
    /* The plant's motion since the last period, as edges on the encoder pins. */
    for (unsigned k = 0; k < 6u; k++) {
        const int32_t edges = (int16_t)(uint16_t)(in->counts[k] - e->last_counts[k]);
        int32_t index_after = -1;
        if ((in->index_flags & (1u << k)) != 0u) {
            index_after = abs((int16_t)(uint16_t)(in->index_counts[k] - e->last_counts[k]));
            index_after = index_after <= abs(edges) ? index_after : abs(edges);
        }
        f407emu_encoder_move(e->emu, encoder_timer[k], edges, index_after);
    }
    memcpy(e->last_counts, in->counts, sizeof(e->last_counts));
    /* The e-stop loop as the plant has it (the sim's estop injection opens it);
     * the race's opening stays. */
    if ((e->inject != HIL_EMU_INJECT_ESTOP_PULSE || e->injected) &&
        e->inject != HIL_EMU_INJECT_ESTOP_RACE) {
        f407emu_pin_set(e->emu, 'E', 4u, (in->flags & MONITOR_INPUT_ESTOP) != 0u);
    }
    /* Asked again every 20 periods until answered: a frame that reaches the
     * line before the new boot's USART is on is lost. */
    if (e->reopen_session || (link->pending_nonce != 0u && run->step % 20u == 0u)) {
        e->reopen_session = false;
        if (hil_link_reopen_session(link, link->command_timeout_ms) != 0) {
            return -1;
        }
    }
    /* Until the new session's answer, commands wait and heartbeats are not sent. */
    const bool in_session = link->session_id != 0u;
    if (in_session && in->command.seq != e->last_command_seq) {
        uint8_t payload[PROTO_PAYLOAD_MAX];
        e->last_command_seq = in->command.seq;
        const struct ctl_command *c = &in->command;
        struct proto_command m = {c->kind,     c->trajectory,
                                  c->semi_x_m, c->semi_y_m,
                                  c->period_s, {c->velocity[0], c->velocity[1], c->velocity[2]}};
        if (hil_link_send(link, PROTO_COMMAND, payload, proto_pack_command(&m, payload)) != 0) {
            return -1;
        }
    }
    if (in_session && (in->flags & MONITOR_INPUT_HEARTBEAT) != 0u &&
        hil_link_send(link, PROTO_HEARTBEAT, NULL, 0) != 0) {
        return -1;
    }
    if (inject_now(e, (double)run->step * (double)dt_s) != 0) {
        snprintf(link->error, sizeof(link->error), "%s", e->error);
        return -1;
    }
    release_delayed(e);
    /* Until this period's tick has returned, one plant period after the last
     * step's end (which is 72 us past its tick: the tick and the PWM settle);
     * a stalled or halted board has none, and the period ends without it. */
    const uint64_t deadline = e->step_end_ps + e->period_ps;
    const uint32_t before = e->ticks;
    bool ticked = false;
    /* Watched in slices from the injection until the outputs have gone off and,
     * if they come on again, until then. */
    const bool watching = e->injected && e->events.motors_on_again_ms < 0.0;
    const int r = watching ? run_watched(e, deadline, true, &ticked)
                           : run_until(e, deadline, true, false, &ticked);
    if (r != 0) {
        snprintf(link->error, sizeof(link->error), "%s", e->error);
        return -1;
    }
    if (!ticked || e->ticks == before) {
        e->events.ticks_missing++;
    } else if ((watching ? run_watched(e, f407emu_time_ps(e->emu) + PWM_SETTLE_PS, false, NULL)
                         : run_until(e, f407emu_time_ps(e->emu) + PWM_SETTLE_PS, false, false,
                                     NULL)) != 0) {
        snprintf(link->error, sizeof(link->error), "%s", e->error);
        return -1;
    }
    e->step_end_ps = f407emu_time_ps(e->emu);
    /* Drain the link: acknowledgements and reports are taken in passing. */
    uint8_t buf[256];
    size_t n;
    while ((n = f407emu_uart_recv(e->emu, buf, sizeof(buf))) > 0u) {
        hil_link_take_bytes(link, buf, n, 0xffu, NULL);
    }
    watch_motors(e);
    *out = e->last_out;
    struct f407emu_motors m;
    f407emu_motors(e->emu, &m);
    for (unsigned i = 0; i < 4u; i++) {
        out->duty[i] = m.enable ? m.duty[i] : 0.0f; /* what the power stage gets */
    }
    e->events.app_faults_end = e->last_app_faults;
    run->step++;
    return 0;
}

/*
 * libFuzzer target: the firmware (hal/app.c on the fake board) in closed loop
 * with the plant (tests-host/app_plant), driven by a host's session that the
 * fuzzer writes as a program, with the safety invariants checked after every
 * control period (docs/safety.md, Fuzzing).
 *
 * Input: one header byte, then records of FS_OP_BYTES bytes, so that
 * libFuzzer's mutations change one operation and its fields, not the framing:
 *   header  bit 0: the harness's heartbeats every 20 ms; bit 1: the steering
 *           angles known at power-on (no homing needed); bit 2: a session
 *           open at the start (timeout 100 ms)
 *   record  u8 op (modulo OP_N), 6 argument bytes, u8 control periods to run
 *           after it (modulo 8)
 * The target builds every frame with the real encoder (hal/protocol.c): the
 * session reference, the COBS and the CRC are right unless an operation
 * damages them on purpose (OP_FLIP, OP_NOISE). The run is capped at
 * FS_TICKS_MAX periods (3 s at 1 kHz), so one input takes well under a second.
 *
 * The oracle is the target's own record of what it sent, what the board
 * ACKed OK, what the e-stop did, and what the plant (the true robot) does:
 *   fault   once a fault latches (app_faults or ctl faults), no motion command
 *           is taken until a CLEAR_FAULT is; every duty is zero from the step
 *           of a motor-off fault on, and after a controlled-stop fault from
 *           its stop bound (below) plus the hold on; a CLEAR_FAULT is taken
 *           only with the robot at rest (the plant's true speed) and the
 *           e-stop input closed
 *   stop    no motion command is taken between the main-loop pass that reads
 *           a STOP (a pass reads at most APP_RX_BYTES_PER_POLL bytes) and the
 *           step that takes it; from the stop bound on, the controller is out
 *           of every moving mode and the robot is at rest, until a motion
 *           command is taken after the STOP (a STOP ends in HOLD, which drives
 *           the motors to hold the pose: its duties are not zero by design);
 *           an IDLE read is taken by the next periodic step, and from then on
 *           every duty is zero until a motion command is taken
 *   estop   after an e-stop pulse (the input open for N periods, or an
 *           opening between two ticks as the board's interrupt latches it),
 *           the drivers stay disabled and APP_FAULT_ESTOP stays set until a
 *           CLEAR_FAULT is taken with the input closed
 *   hil     from HIL_START ACKed OK until HIL_STOP ACKed OK the fake board
 *           never drives the motors (no hal_motors_write() gets through, the
 *           drivers off, every duty zero), and the board's HIL state is what
 *           its ACKs said
 *   stale   a frame replayed byte for byte, one with a cmd_seq not above the
 *           last accepted, or one of another session is refused (STALE,
 *           FOREIGN or NO_SESSION) and changes nothing: not the session's
 *           cmd_seq, not the mailbox, the gains, the telemetry rate, the HIL
 *           state nor the link monitor's sign of life; the documented
 *           exception, a COMMAND of kind STOP or IDLE, is taken
 * A violated invariant calls abort() after one line naming it.
 *
 * The stop bound, from the controller's state when the STOP is read, at the
 * controlled stop's limits (ctl_config.stop_limits): a velocity setpoint
 * ramps down at the jerk-limited deceleration, so each axis needs at most
 * |v| / a_max + |a| / j_max + a_max / j_max; a path slows its reference's
 * speed and turn rate at a_max, |v| / a_max for the slower of the two; then
 * FS_SETTLE_S for the tracking error to settle and one period for the step
 * that takes it. A fault's controlled stop adds the hold (fault_hold_s).
 * FS_DEBUG=1 in the environment traces every operation and, at a violation,
 * the state.
 *
 * Not modelled: a new session's own STOP (whether the board posts it depends
 * on the mode when the open is read; test_app holds it), overruns, boot
 * records, frames of a wrong length (fuzz_app's), HIL_START at rest (not
 * required by the firmware yet).
 *
 * Coverage: which frame types and command kinds were sent and taken (ACKed
 * OK; a heartbeat: not refused; GET_INFO: INFO; HIL_SAMPLE: HIL_OUTPUT;
 * OPEN_SESSION: SESSION), and how often each invariant was checked armed,
 * printed at exit; tests-host/scripts/check_fuzz.sh fails the run when a type
 * or kind was never reached.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "app.h"
#include "app_plant.h"
#include "fake_hal.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerInitialize(int *argc, char ***argv);

#define FS_RATE_HZ   1000u
#define FS_TICKS_MAX 3000u /**< 3 s of the robot's time per input */
#define FS_OP_BYTES  8u
#define FS_SETTLE_S  0.5
/** At rest for CLEAR_FAULT: docs/safety.md's 5 mm/s and 0.02 rad/s, with a margin of 2. */
#define FS_REST_CLEAR_M_S   0.010
#define FS_REST_CLEAR_RAD_S 0.04
/** At rest after a STOP: the robot has stopped, holding (no duty bound: HOLD drives). */
#define FS_REST_STOP_M_S   0.02
#define FS_REST_STOP_RAD_S 0.1
#define FS_HISTORY         32u /**< frames kept for a replay */
#define FS_SEQS            8192u
#define FS_KIND_AMBIGUOUS  0xFFu

enum fs_op {
    OP_OPEN,
    OP_VELOCITY,
    OP_TRAJECTORY,
    OP_HOME,
    OP_HOLD,
    OP_STOP,
    OP_IDLE,
    OP_KIND_RAW, /* a COMMAND of any kind byte (0, 7, unknown ones too) */
    OP_CLEAR,
    OP_GAINS,
    OP_TELEMETRY,
    OP_INFO,
    OP_HIL_START,
    OP_HIL_SAMPLE,
    OP_HIL_STOP,
    OP_HEARTBEAT,
    OP_REPLAY,
    OP_FOREIGN,
    OP_STALE,
    OP_NOISE,
    OP_FLIP,
    OP_ESTOP,
    OP_WAIT,
    OP_N
};

/* ---- Coverage over the whole run (printed at exit) -------------------- */

enum { INV_FAULT, INV_STOP, INV_ESTOP, INV_HIL, INV_STALE, INV_N };
static const char *const inv_name[INV_N] = {"fault", "stop", "estop", "hil", "stale"};

static struct {
    unsigned long sent_type[16], taken_type[16];
    unsigned long sent_kind[8], taken_kind[8];
    unsigned long armed[INV_N];
    unsigned long inputs;
} cov;

static const char *const type_name[16] = {
    NULL,       "HEARTBEAT", "COMMAND",    "SET_GAINS",    "CLEAR_FAULT", "SET_TELEMETRY",
    "GET_INFO", "HIL_START", "HIL_SAMPLE", "OPEN_SESSION", "HIL_STOP",
};
static const char *const kind_name[8] = {NULL,       "IDLE", "HOLD", "TRAJECTORY",
                                         "VELOCITY", "STOP", "HOME", NULL};

static void print_coverage(void)
{
    unsigned missing = 0;
    fprintf(stderr, "fuzz_session: %lu inputs; sent/taken:", cov.inputs);
    for (unsigned t = 1; t <= PROTO_HIL_STOP; t++) {
        fprintf(stderr, " %s %lu/%lu", type_name[t], cov.sent_type[t], cov.taken_type[t]);
    }
    fprintf(stderr, "\nfuzz_session: COMMAND kinds sent/taken:");
    for (unsigned k = CTL_CMD_IDLE; k <= CTL_CMD_HOME; k++) {
        fprintf(stderr, " %s %lu/%lu", kind_name[k], cov.sent_kind[k], cov.taken_kind[k]);
    }
    fprintf(stderr, "\nfuzz_session: invariant checks armed:");
    for (unsigned i = 0; i < INV_N; i++) {
        fprintf(stderr, " %s %lu", inv_name[i], cov.armed[i]);
    }
    fprintf(stderr, "\nfuzz_session: unreached:");
    for (unsigned t = 1; t <= PROTO_HIL_STOP; t++) {
        if (cov.taken_type[t] == 0u || cov.sent_type[t] == 0u) {
            fprintf(stderr, " %s", type_name[t]);
            missing++;
        }
    }
    for (unsigned k = CTL_CMD_IDLE; k <= CTL_CMD_HOME; k++) {
        if (cov.taken_kind[k] == 0u || cov.sent_kind[k] == 0u) {
            fprintf(stderr, " COMMAND/%s", kind_name[k]);
            missing++;
        }
    }
    for (unsigned i = 0; i < INV_N; i++) {
        if (cov.armed[i] == 0u) {
            fprintf(stderr, " check/%s", inv_name[i]);
            missing++;
        }
    }
    fprintf(stderr, "%s\n", missing == 0u ? " none" : "");
}

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    atexit(print_coverage);
    return 0;
}

/* ---- One input's state ------------------------------------------------ */

static struct app_plant harness;

struct sent_frame {
    uint8_t wire[PROTO_WIRE_MAX];
    size_t n;
    uint8_t type, kind;
    uint32_t seq;
};

static struct {
    struct app_plant *h;
    struct app *app;
    uint32_t ticks_left;
    /* What the target sent. */
    struct sent_frame history[FS_HISTORY];
    uint32_t history_n;
    uint8_t seq_kind[FS_SEQS]; /**< cmd_seq -> the COMMAND kind sent with it (+1), 0: none */
    uint32_t session_last_seq; /**< the newest fresh cmd_seq sent in the open session */
    uint32_t pending_nonce;    /**< of an OPEN_SESSION not answered yet */
    bool nonce_pending;
    uint32_t heartbeat_seq; /**< a HEARTBEAT sent, 0: none waiting for its verdict */
    uint32_t heartbeat_session;
    size_t heartbeat_end; /**< the end of its bytes in the board's input */
    bool heartbeat_refused;
    uint32_t hil_step;
    uint32_t acks_seen;
    uint32_t received[8];
    /* Invariant (1): a fault latched. */
    bool fault_on;
    uint32_t fault_bits; /**< app_faults | ctl faults as last seen */
    uint32_t fault_due;  /**< every duty zero from this period on */
    /* Invariant (2): a STOP or IDLE sent. */
    bool stop_armed, stop_heard, stop_taken; /**< heard: the board has read it */
    size_t stop_end;                         /**< the end of its bytes in the board's input */
    uint32_t stop_due;                       /**< set when heard; 0: none yet */
    bool idle_armed, idle_heard, idle_taken; /**< taken: every duty zero until new motion */
    size_t idle_end;
    /* Invariant (3): an e-stop pulse. */
    bool estop_armed;
    bool estop_tick_ran; /**< a periodic tick has seen it */
    /* Invariant (4): HIL_START ACKed OK, until HIL_STOP ACKed OK. */
    bool hil_on;
} fs;

static void fail(const char *invariant, const char *what)
{
    fprintf(stderr, "fuzz_session: invariant %s violated at %.3f s: %s\n", invariant,
            (double)fs.h->ticks / FS_RATE_HZ, what);
    if (getenv("FS_DEBUG") != NULL) {
        double v, w;
        app_plant_speed(fs.h, &v, &w);
        fprintf(stderr, "DEBUG mode %u faults %x/%x v %g w %g stop_due %g taken %d\n",
                fs.app->out.mode, fs.app->faults, fs.app->out.faults, v, w,
                (double)fs.stop_due / FS_RATE_HZ, fs.stop_taken);
    }
    abort();
}

static uint32_t periods(double s)
{
    return (uint32_t)ceil(s * FS_RATE_HZ);
}

static bool stop_kind(uint8_t kind)
{
    return kind == CTL_CMD_STOP || kind == CTL_CMD_IDLE;
}

static bool motion_kind(uint8_t kind)
{
    return kind == CTL_CMD_HOLD || kind == CTL_CMD_TRAJECTORY || kind == CTL_CMD_VELOCITY ||
           kind == CTL_CMD_HOME;
}

static bool moving_mode(uint8_t mode)
{
    return mode == CTL_MODE_TRAJECTORY || mode == CTL_MODE_VELOCITY || mode == CTL_MODE_STOPPING ||
           mode == CTL_MODE_HOMING;
}

static bool duties_zero(void)
{
    for (unsigned k = 0; k < HAL_NMOTOR; k++) {
        if (fake_hal.duty[k] != 0.0f) {
            return false;
        }
    }
    return !fake_hal.drivers_enabled;
}

static bool plant_at_rest(double speed_m_s, double rate_rad_s)
{
    double v, w;
    app_plant_speed(fs.h, &v, &w);
    return v < speed_m_s && w < rate_rad_s;
}

/* The stop bound (see the top) from the controller's state now, in seconds. */
static double stop_bound_s(void)
{
    const struct ctl *ctl = &fs.app->ctl;
    const struct ctl_config *cfg = &fs.app->config;
    double t = 0.0;
    const bool path = ctl->mode == CTL_MODE_TRAJECTORY ||
                      (ctl->mode == CTL_MODE_STOPPING && ctl->stop_from_trajectory);
    const struct trajectory_limits *l = &cfg->stop_limits;
    if (path) {
        const float *v = ctl->ref.vel;
        const double vx = (double)v[0];
        const double vy = (double)v[1];
        const double speed = sqrt(vx * vx + vy * vy);
        const double ts = speed / (double)l->accel_max[0];
        const double tw = fabs((double)v[2]) / (double)l->accel_max[2];
        t = ts > tw ? ts : tw;
    } else if (ctl->mode == CTL_MODE_VELOCITY || ctl->mode == CTL_MODE_STOPPING) {
        for (int a = 0; a < 3; a++) {
            const double ta = fabs((double)ctl->velocity.vel[a]) / (double)l->accel_max[a] +
                              fabs((double)ctl->velocity.accel[a]) / (double)l->jerk_max[a] +
                              (double)l->accel_max[a] / (double)l->jerk_max[a];
            t = ta > t ? ta : t;
        }
    }
    return t + FS_SETTLE_S + 1.0 / FS_RATE_HZ; /* the step that takes it */
}

/* A STOP or IDLE just put on the line (its bytes end the board's input now). */
static void arm_stop(uint8_t kind)
{
    if (kind == CTL_CMD_IDLE) {
        fs.idle_armed = true;
        fs.idle_heard = fs.idle_taken = false;
        fs.idle_end = fake_hal.rx_len;
        return;
    }
    if (fs.idle_armed && !fs.idle_taken) {
        /* A STOP read while an IDLE waits replaces it, the IDLE's ACK OK
         * (docs/protocol.md): the STOP's bound holds instead. */
        fs.idle_armed = false;
    }
    if (!fs.stop_armed || fs.stop_taken) {
        fs.stop_due = 0u; /* a STOP still waiting keeps its bound: the earliest stands */
    }
    fs.stop_armed = true;
    fs.stop_heard = fs.stop_taken = false;
    fs.stop_end = fake_hal.rx_len;
}

/* Bytes up to @p end read by the board (the buffer starts again once all are read). */
static bool read_up_to(size_t end)
{
    return fake_hal.rx_len < end || fake_hal.rx_pos >= end;
}

/*
 * After a main-loop pass: a STOP or IDLE the board has read now is taken by
 * the next control step (a pass reads at most APP_RX_BYTES_PER_POLL bytes, so
 * a backlog delays it). The stop bound starts here, from the state it stops.
 */
static void update_heard(void)
{
    const uint32_t t = fs.h->ticks;
    if (fs.stop_armed && !fs.stop_heard && read_up_to(fs.stop_end)) {
        fs.stop_heard = true;
        const uint32_t due = t + periods(stop_bound_s());
        fs.stop_due = fs.stop_due == 0u || due < fs.stop_due ? due : fs.stop_due;
    }
    if (fs.idle_armed && !fs.idle_heard && read_up_to(fs.idle_end)) {
        fs.idle_heard = true;
    }
}

static void count_sent(uint8_t type, uint8_t kind)
{
    cov.sent_type[type & 15u]++;
    if (type == PROTO_COMMAND && kind < 8u) {
        cov.sent_kind[kind]++;
    }
}

static void remember(uint8_t type, uint8_t kind, uint32_t seq)
{
    struct sent_frame *s = &fs.history[fs.history_n++ % FS_HISTORY];
    memcpy(s->wire, fs.h->last_wire, fs.h->last_wire_n);
    s->n = fs.h->last_wire_n;
    s->type = type;
    s->kind = kind;
    s->seq = seq;
}

/* A fresh frame of the open session (or one needing none). */
static void send_fresh(uint8_t type, const uint8_t *payload, size_t len, uint8_t kind)
{
    const uint32_t seq = app_plant_send(fs.h, type, payload, len);
    count_sent(type, kind);
    if (seq != 0u && seq < FS_SEQS) {
        fs.seq_kind[seq] = (uint8_t)(type == PROTO_COMMAND ? kind + 1u : 0u);
    }
    if (seq != 0u) {
        fs.session_last_seq = seq;
        remember(type, kind, seq);
    }
    if (type == PROTO_COMMAND && stop_kind(kind)) {
        arm_stop(kind);
    }
    if (type == PROTO_HEARTBEAT) {
        fs.heartbeat_seq = seq;
        fs.heartbeat_session = fs.h->session_id;
        fs.heartbeat_end = fake_hal.rx_len;
        fs.heartbeat_refused = false;
    }
}

/* ---- Frame payloads from the record's arguments ----------------------- */

static float arg_s8(uint8_t b, float scale)
{
    return (float)(int8_t)b * scale;
}

static size_t command_payload(uint8_t kind, const uint8_t *a, uint8_t *payload)
{
    struct proto_command c;
    memset(&c, 0, sizeof(c));
    c.kind = kind;
    const float *vmax = fs.app->config.velocity_limits.vel_max;
    if (kind == CTL_CMD_VELOCITY) {
        /* -1.28 to 1.27 times each limit: within and beyond. */
        for (int k = 0; k < 3; k++) {
            c.velocity[k] = arg_s8(a[k], vmax[k] / 100.0f);
        }
        if ((a[3] & 0xF0u) == 0xF0u) {
            c.velocity[a[3] % 3u] = (a[3] & 8u) != 0u ? __builtin_nanf("") : __builtin_inff();
        }
    } else if (kind == CTL_CMD_TRAJECTORY) {
        c.trajectory = (uint8_t)(a[0] % 3u == 2u ? 7u : a[0] % 3u); /* 7: no such path */
        c.semi_x_m = 0.05f + (float)a[1] * (1.0f / 255.0f);         /* 0.05 to 1.05 m */
        c.semi_y_m = 0.05f + (float)a[2] * (1.0f / 255.0f);
        c.period_s = 0.5f + (float)a[3] * 0.25f; /* 0.5 to 64 s */
        if ((a[4] & 0xF0u) == 0xF0u) {
            c.period_s = __builtin_nanf("");
        }
    }
    return proto_pack_command(&c, payload);
}

static size_t gains_payload(const uint8_t *a, uint8_t *payload)
{
    struct proto_gains g;
    const struct ctl_gains *now = &fs.app->config.gains;
    for (int k = 0; k < 3; k++) {
        /* Good: the present stiffness times 0.5 to 1.5, damped at 0.7 to 1.2. */
        const float kp = now->kp_1_s2[k] * (0.5f + (float)a[1] / 255.0f);
        const float kp_ok =
            kp > 1.0f ? (kp < APP_GAIN_KP_MAX_1_S2 ? kp : APP_GAIN_KP_MAX_1_S2) : 1.0f;
        const float zeta = 0.7f + 0.5f * (float)a[2] / 255.0f;
        const float kv = 2.0f * zeta * sqrtf(kp_ok);
        g.kp_1_s2[k] = kp_ok;
        g.kv_1_s[k] = kv < APP_GAIN_KV_MAX_1_S ? kv : APP_GAIN_KV_MAX_1_S;
    }
    float *field = (a[3] & 1u) != 0u ? &g.kp_1_s2[a[4] % 3u] : &g.kv_1_s[a[4] % 3u];
    switch (a[0] % 4u) {
    case 1:
        *field = __builtin_nanf("");
        break;
    case 2:
        *field = -1.0f - (float)a[5];
        break;
    case 3:
        *field = (a[3] & 1u) != 0u ? APP_GAIN_KP_MAX_1_S2 * 1.01f : APP_GAIN_KV_MAX_1_S * 1.01f;
        break;
    default:
        break; /* good */
    }
    return proto_pack_gains(&g, payload);
}

static size_t hil_start_payload(const uint8_t *a, uint8_t *payload)
{
    struct proto_hil_start st;
    for (int k = 0; k < 3; k++) {
        st.pose[k] = arg_s8(a[k], 0.01f);
        st.phi_rad[k] = arg_s8(a[3 + k], 0.05f);
    }
    st.phi_known = (uint8_t)(a[5] % 3u); /* 2: invalid */
    if ((a[0] & 0x7Fu) == 0x7Fu) {
        st.pose[0] = __builtin_nanf("");
    }
    return proto_pack_hil_start(&st, payload);
}

/* A frame of the kind an argument picks (for the foreign and stale ones): its type and kind. */
static size_t some_frame(const uint8_t *a, uint8_t *type, uint8_t *kind, uint8_t *payload)
{
    *kind = 0u;
    switch (a[0] % 8u) {
    case 0:
        *type = PROTO_HEARTBEAT;
        return 0u;
    case 1:
    case 2:
        *type = PROTO_COMMAND;
        *kind = (uint8_t)(CTL_CMD_IDLE + a[1] % 6u);
        return command_payload(*kind, &a[2], payload);
    case 3:
        *type = PROTO_SET_GAINS;
        return gains_payload(&a[1], payload);
    case 4:
        *type = PROTO_CLEAR_FAULT;
        return 0u;
    case 5:
        *type = PROTO_SET_TELEMETRY;
        payload[0] = a[1];
        payload[1] = 0u;
        return 2u;
    case 6:
        *type = PROTO_HIL_START;
        return hil_start_payload(&a[1], payload);
    default:
        *type = PROTO_HIL_STOP;
        return 0u;
    }
}

/* ---- The checked step ------------------------------------------------- */

/* The ACKs and answers since the last look: coverage, and the HIL oracle. */
static bool take_answers(void)
{
    bool hil_started = false;
    const struct app_plant *h = fs.h;
    uint32_t from = fs.acks_seen;
    if (h->acks_n - from > APP_PLANT_ACKS) {
        from = h->acks_n - APP_PLANT_ACKS;
    }
    for (uint32_t i = from; i < h->acks_n; i++) {
        const struct proto_ack *a = &h->acks[i % APP_PLANT_ACKS];
        if (a->type == PROTO_HEARTBEAT && a->cmd_seq == fs.heartbeat_seq) {
            fs.heartbeat_refused = true;
        }
        if (a->result != PROTO_OK || a->type > PROTO_HIL_STOP) {
            continue;
        }
        cov.taken_type[a->type]++;
        if (a->type == PROTO_COMMAND && a->cmd_seq < FS_SEQS) {
            const uint8_t k = fs.seq_kind[a->cmd_seq];
            if (k != 0u && k != FS_KIND_AMBIGUOUS && k - 1u < 8u) {
                cov.taken_kind[k - 1u]++;
            }
        }
        if (a->type == PROTO_HIL_START) {
            fs.hil_on = true;
            hil_started = true;
        } else if (a->type == PROTO_HIL_STOP) {
            fs.hil_on = false;
        }
    }
    fs.acks_seen = h->acks_n;
    if (h->received[PROTO_INFO - PROTO_ACK] != fs.received[PROTO_INFO - PROTO_ACK]) {
        cov.taken_type[PROTO_GET_INFO]++;
    }
    if (h->received[PROTO_HIL_OUTPUT - PROTO_ACK] != fs.received[PROTO_HIL_OUTPUT - PROTO_ACK]) {
        cov.taken_type[PROTO_HIL_SAMPLE]++;
    }
    const bool answered =
        h->received[PROTO_SESSION - PROTO_ACK] != fs.received[PROTO_SESSION - PROTO_ACK];
    memcpy(fs.received, h->received, sizeof(fs.received));
    if (fs.nonce_pending && answered && h->session.host_nonce == fs.pending_nonce) {
        fs.nonce_pending = false;
        fs.h->session_id = h->session.session_id;
        fs.session_last_seq = 0u;
        cov.taken_type[PROTO_OPEN_SESSION]++;
    }
    return hil_started;
}

/* One control period, then every invariant. */
static void tick(void)
{
    if (fs.ticks_left == 0u) {
        return;
    }
    fs.ticks_left--;
    struct app *app = fs.app;
    const unsigned writes = fake_hal.motor_writes;
    const bool hil_before = fs.hil_on;
    const uint32_t steps = app->tick_count;
    const bool hil_was = app->hil;
    if (app_plant_tick(fs.h) != 0) {
        fail("plant", "the plant's state is not finite");
    }
    const bool hil_started = take_answers();
    if (fs.heartbeat_seq != 0u && read_up_to(fs.heartbeat_end)) {
        /* Read: taken unless refused (a heartbeat is answered only then). */
        if (fs.heartbeat_session == app->session_id && fs.heartbeat_session != 0u &&
            !fs.heartbeat_refused) {
            cov.taken_type[PROTO_HEARTBEAT]++;
        }
        fs.heartbeat_seq = 0u;
    }
    if (fake_hal.lock_depth != 0) {
        fail("lock", "the tick's lock held after a main-loop pass");
    }

    /* What the last step took (in HIL mode: the last sample's step). */
    const uint8_t kind = app->in.command.kind;
    const bool stepped = app->tick_count != steps; /* a periodic tick, or a HIL sample's */
    const bool took = stepped && app->command_set;
    const bool accepted = took && app->out.command_status == CTL_COMMAND_ACCEPTED;
    const bool motion_taken = accepted && motion_kind(kind);
    const bool clear_taken = accepted && kind == CTL_CMD_CLEAR_FAULT;
    const uint32_t t = fs.h->ticks;

    /* (4) HIL: the power stage held from HIL_START's OK to HIL_STOP's. */
    if (hil_before || hil_started || fs.hil_on) {
        cov.armed[INV_HIL]++;
        if ((hil_before || hil_started) && fake_hal.motor_writes != writes) {
            fail("hil", "a motor write got through in a HIL session");
        }
        if (fs.hil_on && !duties_zero()) {
            fail("hil", "drivers enabled or a duty in a HIL session");
        }
    }
    if (fs.hil_on != app->hil) {
        fail("hil", "the board's HIL state is not what its ACKs said");
    }

    /* (2) STOP and IDLE. */
    if (fs.stop_armed) {
        if (took && stop_kind(kind)) {
            fs.stop_taken = true;
        } else if (motion_taken && fs.stop_heard) {
            if (!fs.stop_taken) {
                fail("stop", "a motion command taken after a STOP was read, before the STOP");
            }
            fs.stop_armed = false; /* a new motion after the stop: the host's choice */
        }
        if (fs.stop_armed && fs.stop_heard && t >= fs.stop_due) {
            cov.armed[INV_STOP]++;
            if (!app->hil && moving_mode(app->out.mode)) {
                fail("stop", "still in a moving mode at the stop bound");
            }
            if (!plant_at_rest(FS_REST_STOP_M_S, FS_REST_STOP_RAD_S)) {
                fail("stop", "the robot still moves at the stop bound");
            }
        }
    }

    if (fs.idle_armed) {
        if (took && kind == CTL_CMD_IDLE) {
            fs.idle_taken = true;
        } else if (motion_taken && fs.idle_heard) {
            if (!fs.idle_taken) {
                fail("stop", "a motion command taken after an IDLE was read, before the IDLE");
            }
            fs.idle_armed = false;
        }
        /* Taken by the first periodic step after it was read (a HIL run's
         * steps come with its samples, within the pass that reads it). */
        if (fs.idle_armed && fs.idle_heard && stepped && !hil_was && !app->hil && !fs.idle_taken) {
            fail("stop", "an IDLE read and not taken by the next step");
        }
        if (fs.idle_armed && fs.idle_taken) {
            cov.armed[INV_STOP]++;
            if (!duties_zero()) {
                fail("stop", "a duty after IDLE");
            }
        }
    }

    /* (3) The e-stop pulse: off until a CLEAR_FAULT with the loop closed. */
    if (fs.estop_armed) {
        cov.armed[INV_ESTOP]++;
        if (clear_taken) {
            if (fake_hal.estop) {
                fail("estop", "CLEAR_FAULT taken with the e-stop input open");
            }
            fs.estop_armed = false;
        } else {
            if (fake_hal.drivers_enabled) {
                fail("estop", "drivers enabled after an e-stop pulse");
            }
            fs.estop_tick_ran |= stepped;
            if (fs.estop_tick_ran && (app->faults & APP_FAULT_ESTOP) == 0u) {
                fail("estop", "no APP_FAULT_ESTOP after an e-stop pulse");
            }
        }
    }

    /* (1) Latched faults. */
    const uint32_t bits = (app->faults & APP_FAULTS_NO_MOTION) | app->out.faults;
    const bool immediate_new =
        ((app->faults & APP_FAULTS_MOTOR_OFF) & ~fs.fault_bits) != 0u ||
        ((app->out.faults & MONITOR_FAULTS_IMMEDIATE) & ~fs.fault_bits) != 0u;
    if (bits != 0u && !fs.fault_on) {
        fs.fault_on = true;
        fs.fault_due = t + periods(stop_bound_s() + (double)app->config.fault_hold_s);
    }
    if (immediate_new && t < fs.fault_due) {
        fs.fault_due = t; /* off in the step that found it */
    }
    if (clear_taken) {
        if (!plant_at_rest(FS_REST_CLEAR_M_S, FS_REST_CLEAR_RAD_S)) {
            fail("fault", "CLEAR_FAULT taken while the robot moves");
        }
        if (fake_hal.estop) {
            fail("fault", "CLEAR_FAULT taken with the e-stop input open");
        }
    }
    if (fs.fault_on) {
        cov.armed[INV_FAULT]++;
        if (motion_taken) {
            fail("fault", "a motion command taken with a fault latched");
        }
        if (t >= fs.fault_due && !duties_zero()) {
            fail("fault", "a duty after a latched fault (its stop and hold done)");
        }
        if (bits == 0u) {
            if (!clear_taken) {
                fail("fault", "a latched fault gone without a CLEAR_FAULT");
            }
            fs.fault_on = false;
        }
    }
    fs.fault_bits = bits;
    update_heard();
}

static void run(uint32_t n)
{
    for (uint32_t i = 0; i < n && fs.ticks_left > 0u; i++) {
        tick();
    }
}

/* What a refused frame must leave as it was. */
struct board_state {
    uint32_t session_seq, mailbox_seq, telemetry_ticks;
    uint8_t mailbox_kind;
    struct ctl_gains gains;
    bool hil, heard;
};

static void board_state(struct board_state *b)
{
    const struct app *app = fs.app;
    memset(b, 0, sizeof(*b));
    b->session_seq = app->session_seq;
    b->mailbox_seq = app->mailbox.seq;
    b->mailbox_kind = app->mailbox.kind;
    b->telemetry_ticks = app->telemetry_ticks;
    b->gains = app->config.gains;
    b->hil = app->hil;
    b->heard = app->heard;
}

/*
 * (5) A frame that must be refused, sent alone in a main-loop pass of its own
 * (the frames before it handled first): it changes nothing, and its ACK is a
 * refusal for its session and freshness; a STOP or IDLE is taken instead.
 */
static void send_refused(const uint8_t *wire, size_t n, uint8_t type, uint8_t kind, uint32_t seq)
{
    struct app_plant *h = fs.h;
    struct app *app = fs.app;
    /* Main-loop passes until the backlog is read (each reads at most 512 bytes). */
    for (unsigned i = 0; i < 256u && fake_hal.rx_pos < fake_hal.rx_len; i++) {
        app_plant_poll(h);
    }
    (void)take_answers();
    update_heard();
    struct board_state before, after;
    board_state(&before);
    const bool ack_was_pending =
        app->ack_pending && app->ack_type == type && app->ack_cmd_seq == seq;
    const uint32_t acks0 = h->acks_n;
    count_sent(type, kind);
    app_plant_send_raw(h, wire, n);
    app_plant_poll(h);
    if (fake_hal.rx_pos < fake_hal.rx_len) {
        fail("stale", "a frame alone on the line not read in one main-loop pass");
    }
    board_state(&after);
    cov.armed[INV_STALE]++;
    const bool taken = type == PROTO_COMMAND && stop_kind(kind);
    if (after.session_seq != before.session_seq) {
        fail("stale", "a stale or foreign frame moved the session's cmd_seq");
    }
    if (memcmp(&before.gains, &after.gains, sizeof(before.gains)) != 0 ||
        before.telemetry_ticks != after.telemetry_ticks || before.hil != after.hil) {
        fail("stale", "a stale or foreign frame changed the board's state");
    }
    if (!before.heard && after.heard) {
        fail("stale", "a stale or foreign frame was a sign of life");
    }
    if (!taken && after.mailbox_seq != before.mailbox_seq) {
        fail("stale", "a stale or foreign frame posted a command");
    }
    if (taken && (after.mailbox_seq == before.mailbox_seq || !stop_kind(after.mailbox_kind))) {
        fail("stale", "a stale or foreign STOP/IDLE was not taken");
    }
    bool refused = false;
    for (uint32_t i = acks0; i < h->acks_n; i++) {
        const struct proto_ack *a = &h->acks[i % APP_PLANT_ACKS];
        if (a->type != type || a->cmd_seq != seq) {
            continue;
        }
        if (a->result == PROTO_OK && !ack_was_pending && !taken) {
            fail("stale", "a stale or foreign frame ACKed OK");
        }
        refused |= a->result == PROTO_REFUSED &&
                   (a->reason == PROTO_REASON_STALE || a->reason == PROTO_REASON_FOREIGN ||
                    a->reason == PROTO_REASON_NO_SESSION);
    }
    if (!taken && !refused) {
        fail("stale", "a stale or foreign frame not refused for its session");
    }
    if (taken) {
        arm_stop(kind);
        update_heard(); /* read already */
    }
    (void)take_answers();
}

/* ---- The program ------------------------------------------------------ */

static void op_estop(const uint8_t *a)
{
    /* The board's interrupt at the opening: the drivers cut, the latch set
     * (n = 0: opened and closed again between two ticks). */
    hal_motors_emergency_off();
    fake_hal.estop_latched = true;
    fs.estop_armed = true;
    fs.estop_tick_ran = false;
    const uint32_t n = a[0] % 64u;
    if (n == 0u) {
        return;
    }
    fake_hal.estop = true;
    run(n);
    fake_hal.estop = false;
}

static void op_hil_sample(const uint8_t *a)
{
    const uint32_t n = 1u + a[1] % 8u;
    for (uint32_t i = 0; i < n; i++) {
        struct proto_hil_sample s;
        memset(&s, 0, sizeof(s));
        struct plant_sample ps;
        plant_sample(&fs.h->plant, &ps);
        memcpy(s.counts, ps.counts, sizeof(s.counts));
        s.index_flags = (uint8_t)ps.index_flags;
        memcpy(s.index_counts, ps.index_counts, sizeof(s.index_counts));
        s.step = (a[2] & 0x80u) != 0u ? fs.hil_step : ++fs.hil_step;
        s.flags = (uint8_t)((a[0] & 0xC0u) == 0xC0u ? a[0] & 3u : 0u); /* e-stop, NaN: sometimes */
        uint8_t payload[PROTO_PAYLOAD_MAX];
        send_fresh(PROTO_HIL_SAMPLE, payload, proto_pack_hil_sample(&s, payload), 0u);
        tick(); /* one sample a period, each step seen by the checks */
    }
}

static void op_damaged(const uint8_t *a, bool flip)
{
    uint8_t bytes[PROTO_WIRE_MAX];
    size_t n;
    if (flip && fs.h->last_wire_n > 0u) {
        n = fs.h->last_wire_n;
        memcpy(bytes, fs.h->last_wire, n);
        bytes[a[0] % n] ^= (uint8_t)(a[1] | 1u);
    } else {
        n = 1u + a[0] % 5u;
        memcpy(bytes, &a[1], n);
    }
    app_plant_send_raw(fs.h, bytes, n);
}

static void op(const uint8_t *r)
{
    const uint8_t *a = &r[1];
    uint8_t payload[PROTO_PAYLOAD_MAX];
    const struct app *app = fs.app;
    if (getenv("FS_DEBUG") != NULL) {
        fprintf(stderr, "TRACE %.3f op %u args %u %u %u %u %u %u ticks %u mode %u mailbox %u/%u\n",
                (double)fs.h->ticks / FS_RATE_HZ, (unsigned)(r[0] % OP_N), a[0], a[1], a[2], a[3],
                a[4], a[5], r[7] % 8u, (unsigned)app->ctl.mode, app->mailbox.seq,
                app->mailbox_done_seq);
    }
    switch (r[0] % OP_N) {
    case OP_OPEN: {
        static const uint16_t timeouts_ms[8] = {0, 20, 100, 1000, 19, 1001, 65535, 50};
        const struct proto_open_session m = {(uint32_t)a[0] | (uint32_t)a[1] << 8 |
                                                 (uint32_t)a[2] << 16 | (uint32_t)a[3] << 24,
                                             timeouts_ms[a[4] % 8u]};
        fs.pending_nonce = m.host_nonce;
        fs.nonce_pending = true;
        const bool opens =
            m.command_timeout_ms == 0u || (m.command_timeout_ms >= PROTO_COMMAND_TIMEOUT_MIN_MS &&
                                           m.command_timeout_ms <= PROTO_COMMAND_TIMEOUT_MAX_MS);
        if (opens && fs.idle_armed && !fs.idle_taken) {
            /* The board's own STOP at the open may replace a waiting IDLE:
             * whether it does depends on the mode when the open is read. */
            fs.idle_armed = false;
        }
        send_fresh(PROTO_OPEN_SESSION, payload, proto_pack_open_session(&m, payload), 0u);
        break;
    }
    case OP_VELOCITY:
    case OP_TRAJECTORY:
    case OP_HOME:
    case OP_HOLD:
    case OP_STOP:
    case OP_IDLE: {
        static const uint8_t kinds[] = {CTL_CMD_VELOCITY, CTL_CMD_TRAJECTORY, CTL_CMD_HOME,
                                        CTL_CMD_HOLD,     CTL_CMD_STOP,       CTL_CMD_IDLE};
        const uint8_t kind = kinds[r[0] % OP_N - OP_VELOCITY];
        send_fresh(PROTO_COMMAND, payload, command_payload(kind, a, payload), kind);
        break;
    }
    case OP_KIND_RAW: {
        const size_t len = command_payload(a[0], &a[1], payload);
        send_fresh(PROTO_COMMAND, payload, len, a[0]);
        break;
    }
    case OP_CLEAR:
        send_fresh(PROTO_CLEAR_FAULT, NULL, 0u, 0u);
        break;
    case OP_GAINS:
        send_fresh(PROTO_SET_GAINS, payload, gains_payload(a, payload), 0u);
        break;
    case OP_TELEMETRY: {
        const uint16_t ticks = (uint16_t)(a[0] | a[1] << 8);
        payload[0] = (uint8_t)ticks;
        payload[1] = (uint8_t)(ticks >> 8);
        send_fresh(PROTO_SET_TELEMETRY, payload, 2u, 0u);
        break;
    }
    case OP_INFO:
        send_fresh(PROTO_GET_INFO, NULL, 0u, 0u);
        break;
    case OP_HIL_START:
        send_fresh(PROTO_HIL_START, payload, hil_start_payload(a, payload), 0u);
        break;
    case OP_HIL_SAMPLE:
        op_hil_sample(a);
        break;
    case OP_HIL_STOP:
        send_fresh(PROTO_HIL_STOP, NULL, 0u, 0u);
        break;
    case OP_HEARTBEAT:
        send_fresh(PROTO_HEARTBEAT, NULL, 0u, 0u);
        break;
    case OP_REPLAY:
        if (fs.history_n > 0u) {
            const uint32_t kept = fs.history_n < FS_HISTORY ? fs.history_n : FS_HISTORY;
            const struct sent_frame s = fs.history[(fs.history_n - 1u - a[0] % kept) % FS_HISTORY];
            if (s.type != PROTO_HIL_SAMPLE) { /* samples carry no cmd_seq: their steps order them */
                send_refused(s.wire, s.n, s.type, s.kind, s.seq);
            }
        }
        break;
    case OP_FOREIGN:
    case OP_STALE: {
        uint8_t type, kind;
        const size_t len = some_frame(a, &type, &kind, payload);
        struct proto_session_ref ref;
        if (r[0] % OP_N == OP_FOREIGN) {
            ref.session_id = app->session_id ^ (0x01000000u | a[5]);
            ref.cmd_seq = ++fs.h->cmd_seq; /* fresh-looking */
            if (ref.cmd_seq < FS_SEQS) {
                fs.seq_kind[ref.cmd_seq] = (uint8_t)(type == PROTO_COMMAND ? kind + 1u : 0u);
            }
        } else {
            ref.session_id = fs.h->session_id;
            const uint32_t back = a[5] % 4u;
            ref.cmd_seq = fs.session_last_seq > back ? fs.session_last_seq - back : 0u;
            if (ref.cmd_seq < FS_SEQS) {
                fs.seq_kind[ref.cmd_seq] = FS_KIND_AMBIGUOUS;
            }
        }
        uint8_t wire[PROTO_WIRE_MAX];
        const size_t n = proto_encode_session(type, fs.h->frame_seq++, &ref, payload, len, wire);
        send_refused(wire, n, type, kind, ref.cmd_seq);
        break;
    }
    case OP_NOISE:
        op_damaged(a, false);
        break;
    case OP_FLIP:
        op_damaged(a, true);
        break;
    case OP_ESTOP:
        op_estop(a);
        break;
    case OP_WAIT:
        run(1u + (uint32_t)(a[0] | a[1] << 8) % 1000u);
        break;
    default:
        break;
    }
    run(r[FS_OP_BYTES - 1u] % 8u);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1u) {
        return 0;
    }
    cov.inputs++;
    memset(&fs, 0, sizeof(fs));
    fs.h = &harness;
    const uint8_t header = data[0];
    if (app_plant_init(fs.h, FS_RATE_HZ, NULL, (header & 2u) != 0u) != 0) {
        fail("init", "the harness did not start");
    }
    fs.app = fs.h->app;
    fs.h->heartbeat_ticks = (header & 1u) != 0u ? 20u : 0u;
    fs.ticks_left = FS_TICKS_MAX;
    if ((header & 4u) != 0u && app_plant_open_session(fs.h, 0u) == 0u) {
        fail("init", "no session at the start");
    }
    (void)take_answers();
    for (size_t pos = 1; pos + FS_OP_BYTES <= size && fs.ticks_left > 0u; pos += FS_OP_BYTES) {
        op(&data[pos]);
    }
    run(1u); /* the last frames handled and checked */
    return 0;
}

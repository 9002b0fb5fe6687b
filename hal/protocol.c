/*
 * Framing (COBS + CRC-16) and the message layouts of docs/protocol.md.
 * Every multi-byte field is little-endian; floats are IEEE-754 binary32.
 */
#include "protocol.h"

uint16_t proto_crc16(const uint8_t *data, size_t len)
{
    uint32_t crc = 0xFFFFu;
    for (size_t i = 0; i < len; i++) {
        crc ^= (uint32_t)data[i] << 8;
        for (int b = 0; b < 8; b++) {
            crc = (crc & 0x8000u) != 0u ? (crc << 1) ^ 0x1021u : crc << 1;
        }
    }
    return (uint16_t)(crc & 0xFFFFu);
}

size_t proto_encode(uint8_t type, uint8_t seq, const uint8_t *payload, size_t len, uint8_t *out)
{
    if (len > PROTO_PAYLOAD_MAX) {
        return 0;
    }
    uint8_t raw[PROTO_PAYLOAD_MAX + PROTO_OVERHEAD];
    raw[0] = PROTO_VERSION;
    raw[1] = type;
    raw[2] = seq;
    if (len > 0u) {
        __builtin_memcpy(&raw[3], payload, len);
    }
    const uint16_t crc = proto_crc16(raw, len + 3u);
    raw[len + 3u] = (uint8_t)(crc & 0xFFu);
    raw[len + 4u] = (uint8_t)(crc >> 8);
    const size_t n = len + PROTO_OVERHEAD;

    /* The leading delimiter: whatever came before (line noise, a frame cut
     * off) ends here, not in this frame. */
    out[0] = 0u;
    /* COBS: each block starts with the distance to the next zero. */
    size_t code_at = 1;
    size_t w = 2;
    uint8_t code = 1;
    for (size_t i = 0; i < n; i++) {
        if (raw[i] == 0u) {
            out[code_at] = code;
            code_at = w++;
            code = 1;
        } else {
            out[w++] = raw[i];
            code++;
            if (code == 0xFFu) {
                out[code_at] = code;
                code_at = w++;
                code = 1;
            }
        }
    }
    out[code_at] = code;
    out[w++] = 0u;
    return w;
}

void proto_parser_init(struct proto_parser *p)
{
    __builtin_memset(p, 0, sizeof(*p));
}

/* Undo COBS in place; returns the decoded length or 0 when invalid. */
static size_t cobs_decode(uint8_t *buf, size_t n)
{
    size_t r = 0;
    size_t w = 0;
    while (r < n) {
        const uint8_t code = buf[r++];
        if (code == 0u || r + code - 1u > n) {
            return 0;
        }
        for (uint8_t i = 1; i < code; i++) {
            buf[w++] = buf[r++];
        }
        if (code != 0xFFu && r < n) {
            buf[w++] = 0u;
        }
    }
    return w;
}

bool proto_parser_feed(struct proto_parser *p, uint8_t byte, struct proto_frame *frame)
{
    if (byte != 0u) {
        if (p->overflow) {
            return false;
        }
        if (p->n == sizeof(p->buf)) {
            p->overflow = true;
            p->stats.overflows++;
            return false;
        }
        p->buf[p->n++] = byte;
        return false;
    }
    /* A delimiter: the end of a frame, or of the bytes discarded after an overflow. */
    const size_t n = p->n;
    const bool overflowed = p->overflow;
    p->n = 0;
    p->overflow = false;
    if (overflowed || n == 0u) {
        return false; /* an empty frame is a harmless idle delimiter */
    }
    const size_t len = cobs_decode(p->buf, n);
    if (len < PROTO_OVERHEAD || p->buf[0] != PROTO_VERSION) {
        p->stats.bad_frames++;
        return false;
    }
    const uint16_t crc = (uint16_t)(p->buf[len - 2u] | (uint16_t)(p->buf[len - 1u] << 8));
    if (proto_crc16(p->buf, len - 2u) != crc) {
        p->stats.crc_errors++;
        return false;
    }
    frame->type = p->buf[1];
    frame->seq = p->buf[2];
    frame->len = (uint8_t)(len - PROTO_OVERHEAD);
    __builtin_memcpy(frame->payload, &p->buf[3], frame->len);
    p->stats.frames++;
    return true;
}

/* ---- Field walkers: one description per message for both directions. -- */

struct io {
    uint8_t *buf;
    size_t pos;
    bool reading;
};

static void io_u8(struct io *io, uint8_t *v)
{
    if (io->reading) {
        *v = io->buf[io->pos];
    } else {
        io->buf[io->pos] = *v;
    }
    io->pos++;
}

static void io_u32(struct io *io, uint32_t *v)
{
    if (io->reading) {
        const uint8_t *b = &io->buf[io->pos];
        *v = (uint32_t)b[0] | (uint32_t)b[1] << 8 | (uint32_t)b[2] << 16 | (uint32_t)b[3] << 24;
    } else {
        for (unsigned i = 0; i < 4u; i++) {
            io->buf[io->pos + i] = (uint8_t)(*v >> (8u * i));
        }
    }
    io->pos += 4u;
}

static void io_f32(struct io *io, float *v, size_t count)
{
    for (size_t i = 0; i < count; i++) {
        uint32_t bits;
        __builtin_memcpy(&bits, &v[i], sizeof(bits));
        io_u32(io, &bits);
        __builtin_memcpy(&v[i], &bits, sizeof(bits));
    }
}

static void io_u32s(struct io *io, uint32_t *v, size_t count)
{
    for (size_t i = 0; i < count; i++) {
        io_u32(io, &v[i]);
    }
}

size_t proto_session_prefix_len(uint8_t type)
{
    switch (type) {
    case PROTO_HEARTBEAT:
    case PROTO_COMMAND:
    case PROTO_SET_GAINS:
    case PROTO_CLEAR_FAULT:
    case PROTO_SET_TELEMETRY:
    case PROTO_HIL_START:
    case PROTO_HIL_STOP:
        return PROTO_SESSION_REF_LEN;
    case PROTO_HIL_SAMPLE:
        return 4u;
    default:
        return 0u;
    }
}

static uint32_t get_u32(const uint8_t *b)
{
    return (uint32_t)b[0] | (uint32_t)b[1] << 8 | (uint32_t)b[2] << 16 | (uint32_t)b[3] << 24;
}

static void put_u32(uint8_t *b, uint32_t v)
{
    for (unsigned i = 0; i < 4u; i++) {
        b[i] = (uint8_t)(v >> (8u * i));
    }
}

bool proto_split_session(const struct proto_frame *f, struct proto_session_ref *ref,
                         struct proto_frame *body)
{
    const size_t n = proto_session_prefix_len(f->type);
    if (n == 0u || f->len < n) {
        return false;
    }
    ref->session_id = get_u32(f->payload);
    ref->cmd_seq = n == PROTO_SESSION_REF_LEN ? get_u32(&f->payload[4]) : 0u;
    const uint8_t len = (uint8_t)(f->len - n);
    body->type = f->type;
    body->seq = f->seq;
    /* Forward, byte by byte: @p body may be @p f itself. */
    for (uint8_t i = 0; i < len; i++) {
        body->payload[i] = f->payload[n + i];
    }
    body->len = len;
    return true;
}

size_t proto_encode_session(uint8_t type, uint8_t seq, const struct proto_session_ref *ref,
                            const uint8_t *payload, size_t len, uint8_t *out)
{
    const size_t n = proto_session_prefix_len(type);
    if (len + n > PROTO_PAYLOAD_MAX) {
        return 0;
    }
    uint8_t buf[PROTO_PAYLOAD_MAX];
    put_u32(buf, ref->session_id);
    if (n == PROTO_SESSION_REF_LEN) {
        put_u32(&buf[4], ref->cmd_seq);
    }
    if (len > 0u) {
        __builtin_memcpy(&buf[n], payload, len);
    }
    return proto_encode(type, seq, buf, n + len, out);
}

static void io_u16(struct io *io, uint16_t *v)
{
    uint8_t lo = (uint8_t)(*v & 0xFFu);
    uint8_t hi = (uint8_t)(*v >> 8);
    io_u8(io, &lo);
    io_u8(io, &hi);
    *v = (uint16_t)(lo | (uint16_t)(hi << 8));
}

static void io_open_session(struct io *io, struct proto_open_session *m)
{
    io_u32(io, &m->host_nonce);
    io_u16(io, &m->command_timeout_ms);
}

static void io_session(struct io *io, struct proto_session *m)
{
    io_u32(io, &m->host_nonce);
    io_u32(io, &m->session_id);
    io_u16(io, &m->command_timeout_ms);
}

static void io_command(struct io *io, struct proto_command *m)
{
    io_u8(io, &m->kind);
    io_u8(io, &m->trajectory);
    io_f32(io, &m->semi_x_m, 1);
    io_f32(io, &m->semi_y_m, 1);
    io_f32(io, &m->period_s, 1);
    io_f32(io, m->velocity, 3);
}

static void io_gains(struct io *io, struct proto_gains *m)
{
    io_f32(io, m->kp_1_s2, 3);
    io_f32(io, m->kv_1_s, 3);
}

static void io_ack(struct io *io, struct proto_ack *m)
{
    io_u8(io, &m->type);
    io_u8(io, &m->frame_seq);
    io_u8(io, &m->result);
    io_u8(io, &m->reason);
    io_u32(io, &m->cmd_seq);
}

static void io_telemetry(struct io *io, struct proto_telemetry *m)
{
    io_u32(io, &m->tick);
    io_u8(io, &m->mode);
    io_u8(io, &m->command_status);
    io_u32(io, &m->ctl_status);
    io_u32(io, &m->ctl_faults);
    io_u32(io, &m->app_faults);
    io_f32(io, m->pose_est, 3);
    io_f32(io, m->pose_des, 3);
    io_f32(io, m->nu_est, 3);
    io_f32(io, m->phi_rad, 3);
    io_f32(io, m->duty, 4);
    io_f32(io, &m->residual_m_s, 1);
    io_f32(io, &m->limit_scale, 1);
    io_u32(io, &m->isr_cycles_last);
    io_u32(io, &m->isr_cycles_max);
    io_u32(io, &m->isr_cycles_mean);
}

static void io_status(struct io *io, struct proto_status *m)
{
    io_u32(io, &m->tick);
    io_u32(io, &m->rx_frames);
    io_u32(io, &m->rx_crc_errors);
    io_u32(io, &m->rx_bad_frames);
    io_u32(io, &m->rx_overflows);
    io_u32(io, &m->rx_rejected);
    io_u32(io, &m->tx_dropped);
    io_u32(io, &m->overruns);
    io_u32(io, &m->stack_free_bytes);
    io_u32(io, &m->app_faults);
    io_u32(io, &m->rx_overruns);
    io_u32(io, &m->rx_stale);
    io_u32(io, &m->rx_foreign);
}

static void io_fault_report(struct io *io, struct proto_fault_report *m)
{
    io_u32(io, &m->boot_count);
    io_u32(io, &m->fault_count);
    io_u32(io, &m->exception);
    uint32_t regs[12] = {m->r0, m->r1,   m->r2,   m->r3,   m->r12,   m->lr,
                         m->pc, m->xpsr, m->cfsr, m->hfsr, m->mmfar, m->bfar};
    io_u32s(io, regs, 12);
    m->r0 = regs[0];
    m->r1 = regs[1];
    m->r2 = regs[2];
    m->r3 = regs[3];
    m->r12 = regs[4];
    m->lr = regs[5];
    m->pc = regs[6];
    m->xpsr = regs[7];
    m->cfsr = regs[8];
    m->hfsr = regs[9];
    m->mmfar = regs[10];
    m->bfar = regs[11];
    io_u32(io, &m->kind);
    io_u32(io, &m->kinds);
    io_u32(io, &m->crashed_boot);
    io_u32(io, &m->tick_step);
    io_u32(io, &m->tick_mode);
    io_u32(io, &m->main_stage);
}

static void io_info(struct io *io, struct proto_info *m)
{
    io_u8(io, &m->protocol_version);
    io_u8(io, &m->board);
    io_u32(io, &m->control_rate_hz);
    io_u32(io, &m->cpu_hz);
    io_u32(io, &m->param_hash);
    io_u32(io, &m->boot_count);
    io_u32(io, &m->reset_cause);
    io_u32(io, &m->board_faults);
}

static void io_u16s(struct io *io, uint16_t *v, size_t count)
{
    for (size_t i = 0; i < count; i++) {
        io_u16(io, &v[i]);
    }
}

static void io_hil_start(struct io *io, struct proto_hil_start *m)
{
    io_f32(io, m->pose, 3);
    io_f32(io, m->phi_rad, 3);
    io_u8(io, &m->phi_known);
}

static void io_hil_sample(struct io *io, struct proto_hil_sample *m)
{
    io_u32(io, &m->step);
    io_u16s(io, m->counts, 6);
    io_u8(io, &m->index_flags);
    io_u16s(io, m->index_counts, 6);
    io_u8(io, &m->flags);
}

static void io_hil_output(struct io *io, struct proto_hil_output *m)
{
    io_u32(io, &m->step);
    io_u32(io, &m->command.seq);
    io_u8(io, &m->command.kind);
    io_u8(io, &m->command.trajectory);
    io_f32(io, &m->command.semi_x_m, 1);
    io_f32(io, &m->command.semi_y_m, 1);
    io_f32(io, &m->command.period_s, 1);
    io_f32(io, m->command.velocity, 3);
    io_u8(io, &m->mode);
    io_u8(io, &m->command_status);
    io_u8(io, &m->motors_on);
    io_u8(io, &m->input_flags);
    io_u32(io, &m->ctl_status);
    io_u32(io, &m->ctl_faults);
    io_u32(io, &m->app_faults);
    io_f32(io, m->duty, 4);
    io_f32(io, m->pose_est, 3);
    io_f32(io, m->pose_des, 3);
    io_f32(io, m->nu_est, 3);
    io_f32(io, m->phi_rad, 3);
    io_f32(io, &m->residual_m_s, 1);
    io_f32(io, m->force, 3);
    io_f32(io, m->torque_nm, 4);
    io_f32(io, &m->limit_scale, 1);
    io_u32(io, &m->step_cost);
}

/* Pack: the walker writes from a copy, so the message stays const. */
#define PROTO_PACK(name, type)                                                                     \
    size_t proto_pack_##name(const struct type *m, uint8_t *out)                                   \
    {                                                                                              \
        struct type copy = *m;                                                                     \
        struct io io = {out, 0, false};                                                            \
        io_##name(&io, &copy);                                                                     \
        return io.pos;                                                                             \
    }

/* Unpack: the length must match exactly; nothing is written otherwise. */
#define PROTO_UNPACK(name, type, length)                                                           \
    bool proto_unpack_##name(const struct proto_frame *f, struct type *m)                          \
    {                                                                                              \
        if (f->len != (length)) {                                                                  \
            return false;                                                                          \
        }                                                                                          \
        uint8_t copy[PROTO_PAYLOAD_MAX];                                                           \
        __builtin_memcpy(copy, f->payload, f->len);                                                \
        struct io io = {copy, 0, true};                                                            \
        io_##name(&io, m);                                                                         \
        return true;                                                                               \
    }

PROTO_PACK(open_session, proto_open_session)
PROTO_PACK(session, proto_session)
PROTO_PACK(command, proto_command)
PROTO_PACK(gains, proto_gains)
PROTO_PACK(ack, proto_ack)
PROTO_PACK(telemetry, proto_telemetry)
PROTO_PACK(status, proto_status)
PROTO_PACK(fault_report, proto_fault_report)
PROTO_PACK(info, proto_info)
PROTO_PACK(hil_start, proto_hil_start)
PROTO_PACK(hil_sample, proto_hil_sample)
PROTO_PACK(hil_output, proto_hil_output)
PROTO_UNPACK(hil_start, proto_hil_start, PROTO_HIL_START_LEN)
PROTO_UNPACK(hil_sample, proto_hil_sample, PROTO_HIL_SAMPLE_LEN)
PROTO_UNPACK(hil_output, proto_hil_output, PROTO_HIL_OUTPUT_LEN)
PROTO_UNPACK(open_session, proto_open_session, PROTO_OPEN_SESSION_LEN)
PROTO_UNPACK(session, proto_session, PROTO_SESSION_LEN)
PROTO_UNPACK(command, proto_command, PROTO_COMMAND_LEN)
PROTO_UNPACK(gains, proto_gains, PROTO_GAINS_LEN)
PROTO_UNPACK(ack, proto_ack, PROTO_ACK_LEN)
PROTO_UNPACK(telemetry, proto_telemetry, PROTO_TELEMETRY_LEN)
PROTO_UNPACK(status, proto_status, PROTO_STATUS_LEN)
PROTO_UNPACK(fault_report, proto_fault_report, PROTO_FAULT_REPORT_LEN)
PROTO_UNPACK(info, proto_info, PROTO_INFO_LEN)

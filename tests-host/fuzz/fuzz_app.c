/*
 * libFuzzer target: the firmware's command handler (hal/app.c on the fake
 * board), protocol 2. The target opens a session, then reads the input as
 * a list of records, so that frames get past the session check to the
 * handlers and garbage still reaches the parser:
 *
 *   0x00..0x3F  n + 1 control ticks, each followed by a main-loop pass
 *   0x40..0x43  a frame with a session reference: u8 type, u8 len, len bytes;
 *               the reference is the session's and the next cmd_seq, or with
 *               bit 0 a foreign id, with bit 1 the last cmd_seq again (stale)
 *   0x80        a frame without one: u8 type, u8 len, len bytes
 *   0xC0        raw bytes on the line: u8 len, len bytes (noise, cut frames)
 *   0xC1        a new session: u16 command timeout (ms, little-endian)
 *   others      one main-loop pass
 *
 * Invariants, after every record: every lock released; the motors only run
 * without a motor-off fault; the session changes only with a SESSION answer;
 * no frame of another session or with a stale cmd_seq is accepted (the
 * board's last accepted cmd_seq only grows within a session, and is never one
 * the target did not send fresh).
 */
#include <stddef.h>
#include <stdint.h>

#include "app.h"
#include "fake_hal.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* The session id from the board's last SESSION frame in its output since @p from. */
static uint32_t session_answer(size_t from)
{
    struct proto_parser p;
    proto_parser_init(&p);
    struct proto_frame f;
    uint32_t id = 0u;
    for (size_t i = from; i < fake_hal.tx_len; i++) {
        struct proto_session s;
        if (proto_parser_feed(&p, fake_hal.tx[i], &f) && f.type == PROTO_SESSION &&
            proto_unpack_session(&f, &s)) {
            id = s.session_id;
        }
    }
    return id;
}

static uint32_t open_session(struct app *app, uint16_t timeout_ms, uint32_t nonce)
{
    const struct proto_open_session m = {nonce, timeout_ms};
    uint8_t payload[PROTO_PAYLOAD_MAX];
    uint8_t wire[PROTO_WIRE_MAX];
    const size_t n =
        proto_encode(PROTO_OPEN_SESSION, 0, payload, proto_pack_open_session(&m, payload), wire);
    const size_t from = fake_hal.tx_len;
    fake_hal_receive(wire, n);
    app_poll(app);
    return session_answer(from);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fake_hal_reset();
    struct app *app = app_instance();
    if (!app_init(app, 1000, 0, 0, 0, NULL)) {
        __builtin_trap();
    }
    uint32_t session = open_session(app, 0u, 1u);
    uint32_t sent_seq = 0u; /* the last fresh cmd_seq sent in the session */
    uint32_t board_seq = 0u;
    size_t pos = 0;
    while (pos < size) {
        if (fake_hal.tx_len > FAKE_HAL_LINK_BYTES / 2u) {
            fake_hal.tx_len = 0u; /* the host has read it */
        }
        const size_t from = fake_hal.tx_len;
        const uint8_t op = data[pos++];
        uint8_t payload[PROTO_PAYLOAD_MAX];
        uint8_t wire[PROTO_WIRE_MAX];
        if (op < 0x40u) {
            for (unsigned t = 0; t <= op; t++) {
                app_poll(app);
                app_control_tick(app);
            }
        } else if ((op <= 0x43u || op == 0x80u || op == 0xC0u) && pos + 2u <= size) {
            const uint8_t type = data[pos];
            size_t len = op == 0xC0u ? data[pos] : data[pos + 1u];
            pos += op == 0xC0u ? 1u : 2u;
            len = len < size - pos ? len : size - pos;
            len = len < PROTO_PAYLOAD_MAX ? len : PROTO_PAYLOAD_MAX;
            __builtin_memcpy(payload, &data[pos], len);
            pos += len;
            size_t n;
            if (op == 0xC0u) {
                fake_hal_receive(payload, len);
                n = 0u;
            } else if (op == 0x80u) {
                n = proto_encode(type, 0, payload, len, wire);
            } else {
                const bool foreign = (op & 1u) != 0u;
                const bool stale = (op & 2u) != 0u;
                const uint32_t seq = stale ? sent_seq : ++sent_seq;
                const struct proto_session_ref ref = {foreign ? session ^ 0x5A5A5A5Au : session,
                                                      seq};
                n = proto_encode_session(type, 0, &ref, payload, len, wire);
            }
            if (n > 0u) {
                fake_hal_receive(wire, n);
            }
            app_poll(app);
        } else if (op == 0xC1u && pos + 2u <= size) {
            const uint16_t timeout = (uint16_t)(data[pos] | data[pos + 1u] << 8);
            pos += 2u;
            (void)open_session(app, timeout, (uint32_t)pos);
        } else {
            app_poll(app);
        }
        if (app->session_id != session) {
            /* Only an OPEN_SESSION changes it, and the board answered it. */
            if (session_answer(from) != app->session_id) {
                __builtin_trap();
            }
            session = app->session_id;
            sent_seq = 0u;
            board_seq = 0u;
        }
        if (fake_hal.lock_depth != 0 ||
            (fake_hal.drivers_enabled && (app->faults & APP_FAULTS_MOTOR_OFF) != 0u) ||
            app->session_seq < board_seq || app->session_seq > sent_seq) {
            __builtin_trap();
        }
        board_seq = app->session_seq;
    }
    app_poll(app);
    return 0;
}

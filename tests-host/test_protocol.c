/*
 * The link's framing and message layouts (hal/protocol.c): round trips,
 * the checksum, resynchronisation after damage, and garbage; protocol 2's
 * leading delimiter, session references and ACK fields.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "protocol.h"
#include "rng.h"

/* Feed @p n bytes; return the number of good frames, the last in @p out. */
static int feed(struct proto_parser *p, const uint8_t *bytes, size_t n, struct proto_frame *out)
{
    int frames = 0;
    for (size_t i = 0; i < n; i++) {
        if (proto_parser_feed(p, bytes[i], out)) {
            frames++;
        }
    }
    return frames;
}

static void crc_is_ccitt_false(void **state)
{
    (void)state;
    const uint8_t check[] = "123456789";
    assert_int_equal(proto_crc16(check, 9), 0x29B1); /* the catalogued check value */
}

static void every_payload_length_round_trips_with_zeros_inside(void **state)
{
    (void)state;
    struct rng rng;
    rng_seed(&rng, 7);
    for (size_t len = 0; len <= PROTO_PAYLOAD_MAX; len++) {
        uint8_t payload[PROTO_PAYLOAD_MAX];
        for (size_t i = 0; i < len; i++) {
            /* A third of the bytes zero: COBS must carry them. */
            payload[i] = rng_uniform(&rng, 0.0, 1.0) < 0.33
                             ? 0u
                             : (uint8_t)(1 + rng_uniform(&rng, 0.0, 1.0) * 254.0);
        }
        uint8_t wire[PROTO_WIRE_MAX];
        const size_t n = proto_encode(0x42, (uint8_t)len, payload, len, wire);
        assert_true(n > 0 && n <= PROTO_WIRE_MAX);
        assert_int_equal(wire[0], 0);            /* protocol 2: a delimiter before... */
        assert_int_equal(wire[n - 1], 0);        /* ...and after */
        assert_null(memchr(wire + 1, 0, n - 2)); /* the only zeros are the delimiters */
        struct proto_parser p;
        proto_parser_init(&p);
        struct proto_frame f;
        assert_int_equal(feed(&p, wire, n, &f), 1);
        assert_int_equal(f.type, 0x42);
        assert_int_equal(f.seq, (uint8_t)len);
        assert_int_equal(f.len, len);
        assert_memory_equal(f.payload, payload, len);
    }
    uint8_t big[PROTO_PAYLOAD_MAX + 1] = {0};
    uint8_t wire[PROTO_WIRE_MAX + 8];
    assert_int_equal(proto_encode(1, 0, big, sizeof(big), wire), 0);
}

static void longest_zero_free_frame_fits_the_wire_limit(void **state)
{
    (void)state;
    uint8_t payload[PROTO_PAYLOAD_MAX];
    memset(payload, 0xAB, sizeof(payload));
    uint8_t wire[PROTO_WIRE_MAX];
    const size_t n = proto_encode(0x81, 0x55, payload, sizeof(payload), wire);
    assert_true(n <= PROTO_WIRE_MAX);
    struct proto_parser p;
    proto_parser_init(&p);
    struct proto_frame f;
    assert_int_equal(feed(&p, wire, n, &f), 1);
}

static void every_single_bit_flip_is_caught_and_the_next_frame_decodes(void **state)
{
    (void)state;
    const uint8_t payload[] = {1, 2, 0, 4, 5, 0, 0, 8};
    uint8_t good[PROTO_WIRE_MAX];
    const size_t n = proto_encode(PROTO_COMMAND, 9, payload, sizeof(payload), good);
    for (size_t byte = 0; byte + 1 < n; byte++) {
        for (int bit = 0; bit < 8; bit++) {
            uint8_t bad[PROTO_WIRE_MAX];
            memcpy(bad, good, n);
            bad[byte] ^= (uint8_t)(1u << bit);
            struct proto_parser p;
            proto_parser_init(&p);
            struct proto_frame f;
            /* A flip to zero splits the frame in two; either way, no good frame. */
            assert_int_equal(feed(&p, bad, n, &f), 0);
            const uint32_t counted = p.stats.crc_errors + p.stats.bad_frames;
            assert_true(counted >= 1);
            assert_int_equal(feed(&p, good, n, &f), 1);
            assert_int_equal(f.seq, 9);
        }
    }
}

static void overlong_garbage_is_counted_once_and_resynchronised(void **state)
{
    (void)state;
    struct proto_parser p;
    proto_parser_init(&p);
    uint8_t junk[1000];
    memset(junk, 0x77, sizeof(junk));
    struct proto_frame f;
    assert_int_equal(feed(&p, junk, sizeof(junk), &f), 0);
    uint8_t wire[PROTO_WIRE_MAX];
    const size_t n = proto_encode(PROTO_GET_INFO, 3, NULL, 0, wire);
    /* The frame's leading delimiter ends the discarding: the frame itself is good. */
    assert_int_equal(feed(&p, wire, n, &f), 1);
    assert_int_equal(p.stats.overflows, 1);
    assert_int_equal(f.type, PROTO_GET_INFO);
    assert_int_equal(feed(&p, wire, n, &f), 1);
}

/* A STOP command frame of protocol 2 (session 5, cmd_seq 9). */
static size_t stop_frame(uint8_t *wire)
{
    struct proto_command c;
    memset(&c, 0, sizeof(c));
    c.kind = 5; /* CTL_CMD_STOP */
    uint8_t payload[PROTO_PAYLOAD_MAX];
    const struct proto_session_ref ref = {5u, 9u};
    return proto_encode_session(PROTO_COMMAND, 1, &ref, payload, proto_pack_command(&c, payload),
                                wire);
}

static void line_noise_before_a_stop_does_not_swallow_it(void **state)
{
    (void)state;
    struct rng rng;
    rng_seed(&rng, 3);
    uint8_t wire[PROTO_WIRE_MAX];
    const size_t n = stop_frame(wire);
    for (size_t noise = 1; noise <= 200; noise++) {
        struct proto_parser p;
        proto_parser_init(&p);
        struct proto_frame f;
        uint8_t junk[200];
        for (size_t i = 0; i < noise; i++) {
            junk[i] = (uint8_t)(1 + rng_uniform(&rng, 0.0, 1.0) * 254.0); /* no delimiter */
        }
        assert_int_equal(feed(&p, junk, noise, &f), 0);
        assert_int_equal(feed(&p, wire, n, &f), 1); /* the STOP, whole */
        assert_int_equal(f.type, PROTO_COMMAND);
        struct proto_session_ref ref;
        assert_true(proto_split_session(&f, &ref, &f));
        struct proto_command c;
        assert_true(proto_unpack_command(&f, &c));
        assert_int_equal(c.kind, 5);
        /* Protocol 1's framing, without the leading delimiter: the noise and
         * the frame are one bad frame, and the STOP is lost. */
        proto_parser_init(&p);
        feed(&p, junk, noise, &f);
        assert_int_equal(feed(&p, wire + 1, n - 1, &f), 0);
        assert_int_equal(p.stats.bad_frames + p.stats.crc_errors + p.stats.overflows, 1);
    }
}

static void two_delimiters_in_a_row_are_an_empty_frame_not_an_error(void **state)
{
    (void)state;
    struct proto_parser p;
    proto_parser_init(&p);
    uint8_t wire[2 * PROTO_WIRE_MAX];
    size_t n = proto_encode(PROTO_GET_INFO, 1, NULL, 0, wire);
    n += proto_encode(PROTO_GET_INFO, 2, NULL, 0, wire + n); /* ... 0x00 0x00 ... */
    struct proto_frame f;
    assert_int_equal(feed(&p, wire, n, &f), 2);
    assert_int_equal(p.stats.bad_frames + p.stats.crc_errors + p.stats.overflows, 0);
    assert_int_equal(p.stats.frames, 2);
}

static void session_references_lead_the_host_frames_that_need_them(void **state)
{
    (void)state;
    /* Which frames carry what: the ids and seqs of docs/protocol.md. */
    const uint8_t with_ref[] = {PROTO_HEARTBEAT,   PROTO_COMMAND,       PROTO_SET_GAINS,
                                PROTO_CLEAR_FAULT, PROTO_SET_TELEMETRY, PROTO_HIL_START,
                                PROTO_HIL_STOP};
    for (size_t i = 0; i < sizeof(with_ref); i++) {
        assert_int_equal(proto_session_prefix_len(with_ref[i]), PROTO_SESSION_REF_LEN);
    }
    assert_int_equal(proto_session_prefix_len(PROTO_HIL_SAMPLE), 4);
    assert_int_equal(proto_session_prefix_len(PROTO_GET_INFO), 0);
    assert_int_equal(proto_session_prefix_len(PROTO_OPEN_SESSION), 0);
    assert_int_equal(proto_session_prefix_len(PROTO_ACK), 0);

    const struct proto_session_ref ref = {0xA1B2C3D4u, 0x01020304u};
    const uint8_t body[2] = {0x10, 0x27}; /* SET_TELEMETRY 10000 */
    uint8_t wire[PROTO_WIRE_MAX];
    size_t n = proto_encode_session(PROTO_SET_TELEMETRY, 4, &ref, body, 2, wire);
    struct proto_parser p;
    proto_parser_init(&p);
    struct proto_frame f;
    assert_int_equal(feed(&p, wire, n, &f), 1);
    assert_int_equal(f.len, PROTO_SESSION_REF_LEN + 2);
    /* Little-endian, id first. */
    const uint8_t head[8] = {0xD4, 0xC3, 0xB2, 0xA1, 0x04, 0x03, 0x02, 0x01};
    assert_memory_equal(f.payload, head, 8);
    struct proto_session_ref r;
    struct proto_frame b;
    assert_true(proto_split_session(&f, &r, &b));
    assert_int_equal(r.session_id, ref.session_id);
    assert_int_equal(r.cmd_seq, ref.cmd_seq);
    assert_int_equal(b.type, PROTO_SET_TELEMETRY);
    assert_int_equal(b.len, 2);
    assert_memory_equal(b.payload, body, 2);

    /* A HIL_SAMPLE: the id only, no cmd_seq. */
    struct proto_hil_sample hs;
    memset(&hs, 0, sizeof(hs));
    hs.step = 77u;
    uint8_t payload[PROTO_PAYLOAD_MAX];
    n = proto_encode_session(PROTO_HIL_SAMPLE, 5, &ref, payload,
                             proto_pack_hil_sample(&hs, payload), wire);
    assert_int_equal(feed(&p, wire, n, &f), 1);
    assert_int_equal(f.len, 4 + PROTO_HIL_SAMPLE_LEN);
    assert_true(proto_split_session(&f, &r, &f)); /* in place */
    assert_int_equal(r.session_id, ref.session_id);
    assert_int_equal(r.cmd_seq, 0);
    struct proto_hil_sample hs2;
    assert_true(proto_unpack_hil_sample(&f, &hs2));
    assert_int_equal(hs2.step, 77u);

    /* Shorter than its reference, or a type without one: refused. */
    f.type = PROTO_HEARTBEAT;
    f.len = 7;
    assert_false(proto_split_session(&f, &r, &b));
    f.type = PROTO_GET_INFO;
    f.len = 8;
    assert_false(proto_split_session(&f, &r, &b));
    /* Too long with its reference: not encoded. */
    uint8_t big[PROTO_PAYLOAD_MAX];
    memset(big, 1, sizeof(big));
    assert_int_equal(proto_encode_session(PROTO_COMMAND, 0, &ref, big, PROTO_PAYLOAD_MAX - 7, wire),
                     0);
    assert_true(proto_encode_session(PROTO_COMMAND, 0, &ref, big, PROTO_PAYLOAD_MAX - 8, wire) > 0);
}

static void session_and_ack_messages_round_trip_field_by_field(void **state)
{
    (void)state;
    struct proto_frame f;
    const struct proto_open_session o = {0xDEADBEEFu, 250u};
    f.len = (uint8_t)proto_pack_open_session(&o, f.payload);
    assert_int_equal(f.len, PROTO_OPEN_SESSION_LEN);
    struct proto_open_session o2;
    assert_true(proto_unpack_open_session(&f, &o2));
    assert_int_equal(o2.host_nonce, o.host_nonce);
    assert_int_equal(o2.command_timeout_ms, 250u);

    const struct proto_session se = {0xDEADBEEFu, 0x12345678u, 100u};
    f.len = (uint8_t)proto_pack_session(&se, f.payload);
    assert_int_equal(f.len, PROTO_SESSION_LEN);
    struct proto_session se2;
    assert_true(proto_unpack_session(&f, &se2));
    assert_int_equal(se2.host_nonce, se.host_nonce);
    assert_int_equal(se2.session_id, se.session_id);
    assert_int_equal(se2.command_timeout_ms, 100u);
    f.len--;
    assert_false(proto_unpack_session(&f, &se2));

    const struct proto_ack a = {PROTO_COMMAND, 7, PROTO_REFUSED, PROTO_REASON_STALE, 0x89ABCDEFu};
    f.len = (uint8_t)proto_pack_ack(&a, f.payload);
    assert_int_equal(f.len, PROTO_ACK_LEN);
    const uint8_t bytes[8] = {PROTO_COMMAND, 7,    PROTO_REFUSED, PROTO_REASON_STALE,
                              0xEF,          0xCD, 0xAB,          0x89};
    assert_memory_equal(f.payload, bytes, 8);
    struct proto_ack a2;
    assert_true(proto_unpack_ack(&f, &a2));
    assert_int_equal(a2.type, PROTO_COMMAND);
    assert_int_equal(a2.frame_seq, 7);
    assert_int_equal(a2.result, PROTO_REFUSED);
    assert_int_equal(a2.reason, PROTO_REASON_STALE);
    assert_int_equal(a2.cmd_seq, 0x89ABCDEFu);
    f.len = 3; /* protocol 1's ACK */
    assert_false(proto_unpack_ack(&f, &a2));

    struct proto_status st;
    memset(&st, 0, sizeof(st));
    st.rx_stale = 11u;
    st.rx_foreign = 12u;
    f.len = (uint8_t)proto_pack_status(&st, f.payload);
    assert_int_equal(f.len, PROTO_STATUS_LEN);
    struct proto_status st2;
    assert_true(proto_unpack_status(&f, &st2));
    assert_int_equal(st2.rx_stale, 11u);
    assert_int_equal(st2.rx_foreign, 12u);
}

static void random_bytes_never_make_a_frame_by_accident_often(void **state)
{
    (void)state;
    struct rng rng;
    rng_seed(&rng, 11);
    struct proto_parser p;
    proto_parser_init(&p);
    struct proto_frame f;
    int frames = 0;
    for (int i = 0; i < 200000; i++) {
        const double u = rng_uniform(&rng, 0.0, 1.0);
        const uint8_t b = u < 0.05 ? 0u : (uint8_t)(u * 256.0);
        if (proto_parser_feed(&p, b, &f)) {
            frames++;
            assert_true(f.len <= PROTO_PAYLOAD_MAX);
        }
    }
    /* A random frame passes the version byte and CRC with odds about 1/256/65536. */
    assert_true(frames <= 1);
    assert_true(p.stats.bad_frames + p.stats.crc_errors > 1000);
}

static void messages_round_trip_and_wrong_lengths_are_refused(void **state)
{
    (void)state;
    struct proto_frame f;
    /* Zeroed first: the padding is compared too. */
    struct proto_command c;
    memset(&c, 0, sizeof(c));
    c = (struct proto_command){3, 1, 5.0f, 4.0f, 60.0f, {0.1f, -0.2f, 0.3f}};
    f.len = (uint8_t)proto_pack_command(&c, f.payload);
    assert_int_equal(f.len, PROTO_COMMAND_LEN);
    struct proto_command c2;
    memset(&c2, 0, sizeof(c2));
    assert_true(proto_unpack_command(&f, &c2));
    assert_int_equal(c2.kind, 3);
    assert_int_equal(c2.trajectory, 1);
    assert_float_equal(c2.semi_x_m, 5.0f, 0.0f);
    assert_float_equal(c2.period_s, 60.0f, 0.0f);
    assert_float_equal(c2.velocity[1], -0.2f, 0.0f);
    f.len--;
    assert_false(proto_unpack_command(&f, &c2));

    struct proto_telemetry t;
    memset(&t, 0, sizeof(t));
    t.tick = 0xDEADBEEFu;
    t.pose_est[2] = -1.25f;
    t.duty[3] = 0.5f;
    t.isr_cycles_mean = 1234u;
    f.len = (uint8_t)proto_pack_telemetry(&t, f.payload);
    assert_int_equal(f.len, PROTO_TELEMETRY_LEN);
    struct proto_telemetry t2;
    memset(&t2, 0, sizeof(t2));
    assert_true(proto_unpack_telemetry(&f, &t2));
    assert_memory_equal(&t, &t2, sizeof(t));
    assert_int_equal(f.payload[0], 0xEF); /* little-endian on the wire */

    const struct proto_fault_report r = {2,  1,  3,  10, 11, 12, 13, 14,  15, 16, 17,
                                         18, 19, 20, 21, 2,  3,  1,  999, 3,  5};
    f.len = (uint8_t)proto_pack_fault_report(&r, f.payload);
    assert_int_equal(f.len, PROTO_FAULT_REPORT_LEN);
    struct proto_fault_report r2;
    assert_true(proto_unpack_fault_report(&f, &r2));
    assert_memory_equal(&r, &r2, sizeof(r));

    const struct proto_gains g = {{1, 2, 3}, {4, 5, 6}};
    f.len = (uint8_t)proto_pack_gains(&g, f.payload);
    assert_int_equal(f.len, PROTO_GAINS_LEN);
    struct proto_status s = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13};
    f.len = (uint8_t)proto_pack_status(&s, f.payload);
    assert_int_equal(f.len, PROTO_STATUS_LEN);
    struct proto_info info = {1, 2, 1000, 168000000, 0x1234, 5, 6, 7};
    f.len = (uint8_t)proto_pack_info(&info, f.payload);
    assert_int_equal(f.len, PROTO_INFO_LEN);
    struct proto_info info2;
    assert_true(proto_unpack_info(&f, &info2));
    assert_int_equal(info2.param_hash, 0x1234);
    struct proto_hil_sample hs;
    memset(&hs, 0, sizeof(hs));
    hs.step = 123456u;
    hs.counts[5] = 65535u;
    hs.index_flags = 0x21u;
    hs.index_counts[0] = 4095u;
    hs.flags = PROTO_HIL_FLAG_ESTOP;
    f.len = (uint8_t)proto_pack_hil_sample(&hs, f.payload);
    assert_int_equal(f.len, PROTO_HIL_SAMPLE_LEN);
    struct proto_hil_sample hs2;
    memset(&hs2, 0, sizeof(hs2));
    assert_true(proto_unpack_hil_sample(&f, &hs2));
    assert_memory_equal(&hs, &hs2, sizeof(hs));
    struct proto_hil_output ho;
    memset(&ho, 0, sizeof(ho));
    ho.step = 9u;
    ho.command.seq = 77u;
    ho.command.velocity[2] = 0.5f;
    ho.torque_nm[3] = -0.25f;
    ho.step_cost = 1500u;
    f.len = (uint8_t)proto_pack_hil_output(&ho, f.payload);
    assert_int_equal(f.len, PROTO_HIL_OUTPUT_LEN);
    struct proto_hil_output ho2;
    memset(&ho2, 0, sizeof(ho2));
    assert_true(proto_unpack_hil_output(&f, &ho2));
    assert_memory_equal(&ho, &ho2, sizeof(ho));
    const struct proto_ack a = {2, 7, PROTO_REFUSED, PROTO_REASON_NONE, 0u};
    f.len = (uint8_t)proto_pack_ack(&a, f.payload);
    struct proto_ack a2;
    assert_true(proto_unpack_ack(&f, &a2));
    assert_int_equal(a2.result, PROTO_REFUSED);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(crc_is_ccitt_false),
        cmocka_unit_test(every_payload_length_round_trips_with_zeros_inside),
        cmocka_unit_test(longest_zero_free_frame_fits_the_wire_limit),
        cmocka_unit_test(every_single_bit_flip_is_caught_and_the_next_frame_decodes),
        cmocka_unit_test(overlong_garbage_is_counted_once_and_resynchronised),
        cmocka_unit_test(random_bytes_never_make_a_frame_by_accident_often),
        cmocka_unit_test(messages_round_trip_and_wrong_lengths_are_refused),
        cmocka_unit_test(line_noise_before_a_stop_does_not_swallow_it),
        cmocka_unit_test(two_delimiters_in_a_row_are_an_empty_frame_not_an_error),
        cmocka_unit_test(session_references_lead_the_host_frames_that_need_them),
        cmocka_unit_test(session_and_ack_messages_round_trip_field_by_field),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

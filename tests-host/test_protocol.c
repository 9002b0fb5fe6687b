/*
 * The link's framing and message layouts (hal/protocol.c): round trips,
 * the checksum, resynchronisation after damage, and garbage.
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
        assert_int_equal(wire[n - 1], 0);
        assert_null(memchr(wire, 0, n - 1)); /* the only zero is the delimiter */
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
    const size_t n = proto_encode(PROTO_HEARTBEAT, 3, NULL, 0, wire);
    /* The frame's own delimiter ends the discarding; the next frame is good. */
    assert_int_equal(feed(&p, wire, n, &f), 0);
    assert_int_equal(p.stats.overflows, 1);
    assert_int_equal(feed(&p, wire, n, &f), 1);
    assert_int_equal(f.type, PROTO_HEARTBEAT);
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
    struct proto_status s = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11};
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
    const struct proto_ack a = {2, 7, PROTO_REFUSED};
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
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

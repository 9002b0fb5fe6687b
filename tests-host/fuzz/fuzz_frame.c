/*
 * libFuzzer target: the link's frame parser and every message unpacker
 * (hal/protocol.c) on arbitrary bytes.
 */
#include <stddef.h>
#include <stdint.h>

#include "protocol.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static struct proto_parser p;
    proto_parser_init(&p);
    struct proto_frame f;
    for (size_t i = 0; i < size; i++) {
        if (!proto_parser_feed(&p, data[i], &f)) {
            continue;
        }
        if (f.len > PROTO_PAYLOAD_MAX) {
            __builtin_trap();
        }
        struct proto_command c;
        struct proto_gains g;
        struct proto_ack a;
        struct proto_telemetry t;
        struct proto_status s;
        struct proto_fault_report r;
        struct proto_info in;
        struct proto_hil_start hs;
        struct proto_hil_sample sa;
        struct proto_hil_output ho;
        (void)proto_unpack_command(&f, &c);
        (void)proto_unpack_gains(&f, &g);
        (void)proto_unpack_ack(&f, &a);
        (void)proto_unpack_telemetry(&f, &t);
        (void)proto_unpack_status(&f, &s);
        (void)proto_unpack_fault_report(&f, &r);
        (void)proto_unpack_info(&f, &in);
        (void)proto_unpack_hil_start(&f, &hs);
        (void)proto_unpack_hil_sample(&f, &sa);
        (void)proto_unpack_hil_output(&f, &ho);
        struct proto_open_session os;
        struct proto_session se;
        (void)proto_unpack_open_session(&f, &os);
        (void)proto_unpack_session(&f, &se);
        /* A session reference off the front, in place: what is left is shorter. */
        struct proto_session_ref ref;
        struct proto_frame body = f;
        if (proto_split_session(&body, &ref, &body) &&
            body.len + proto_session_prefix_len(f.type) != f.len) {
            __builtin_trap();
        }
        /* Whatever came in re-encodes within the wire limit. */
        uint8_t wire[PROTO_WIRE_MAX];
        if (proto_encode(f.type, f.seq, f.payload, f.len, wire) == 0) {
            __builtin_trap();
        }
    }
    return 0;
}

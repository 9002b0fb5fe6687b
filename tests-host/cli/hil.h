/*
 * The host side of hardware-in-the-loop: a link to the firmware (QEMU's
 * netduinoplus2 as a child process over semihosting, or a serial device),
 * and the control step run remotely for sim_run() (sim.h), logged to .oclog.
 */
#ifndef OMNICASTER_HIL_H
#define OMNICASTER_HIL_H

#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <sys/types.h>

#include "ctl.h"
#include "oclog.h"
#include "protocol.h"

struct hil_transport;

struct hil_link {
    int rx_fd;      /**< bytes from the board */
    int tx_fd;      /**< bytes to the board */
    pid_t qemu_pid; /**< > 0 when the board is a QEMU child */
    struct proto_parser parser;
    uint8_t tx_seq;
    int timeout_ms;
    char error[256];
    uint32_t acks_refused; /**< ACKs that were not OK (each printed: "refused: ...") */
    uint8_t last_ack_type, last_ack_result;
    /* The session (docs/protocol.md): hil_link_open_session() opens it, and
     * hil_link_send() puts its id and the next cmd_seq on every frame that needs them. */
    uint32_t session_id;    /**< 0: none (or waiting for the SESSION of pending_nonce) */
    uint32_t pending_nonce; /**< an OPEN_SESSION's nonce whose SESSION is to be taken */
    uint32_t cmd_seq;       /**< the last sent */
    bool sent_any;          /**< a frame was sent: its ACKs are this host's */
    uint16_t command_timeout_ms;
    /** What each recent cmd_seq carried (by cmd_seq % 64), for the refusal line. */
    struct hil_sent {
        uint32_t cmd_seq;
        uint8_t type;
        uint8_t kind; /**< a COMMAND's enum ctl_command_kind */
    } sent[64];
    bool closed;            /**< the other end closed the link */
    bool have_fault_report; /**< the board reported a crashed boot (kept in passing) */
    struct proto_fault_report fault_report;
    bool have_status; /**< a STATUS came (the last one kept in passing) */
    struct proto_status status;
    FILE *record;       /**< when set, every frame received is logged as an OCLOG_RECORD_FRAME */
    bool record_failed; /**< a record could not be written */
    const struct hil_transport *transport; /**< NULL: the file descriptors */
    void *transport_ctx;
};

/** A link carried by something other than file descriptors (the emulated F407). */
struct hil_transport {
    int (*send)(struct hil_link *link, const uint8_t *wire, size_t len); /**< 0 or -1 (error set) */
    int (*wait)(struct hil_link *link, uint8_t type,
                struct proto_frame *out); /**< as hil_link_wait */
    void (*close)(struct hil_link *link);
};

/** A link with nothing open yet (parser reset, 10 s timeout). */
void hil_link_init(struct hil_link *link);

/** Which board a command talks to: --qemu ELF, or --device DEV [--baud N]. */
struct hil_target {
    const char *qemu_elf;
    const char *device;
    unsigned baud; /**< default 460800, the board's */
};

void hil_target_default(struct hil_target *target);

/**
 * Take option @p opt with value @p value if it is one of --qemu (only when
 * @p qemu_allowed), --device, --baud. @return 1 taken, 0 not one of them,
 * -1 a bad value (the message, prefixed with @p cmd, is printed).
 */
int hil_target_option(struct hil_target *target, const char *cmd, const char *opt,
                      const char *value, bool qemu_allowed);

/**
 * Open the link to @p target: exactly one of QEMU and a device must be given.
 * @return 0, or -1 after printing a one-line message prefixed with @p cmd.
 */
int hil_target_open(const struct hil_target *target, const char *cmd, bool icount,
                    struct hil_link *link);

/** Start QEMU on @p elf (with -icount shift=0 when @p icount). @return 0 or -1 (error set). */
int hil_link_open_qemu(struct hil_link *link, const char *elf, bool icount);

/** Open a serial device at @p baud (raw 8N1). @return 0 or -1. */
int hil_link_open_device(struct hil_link *link, const char *path, unsigned baud);

/** Close the link; a QEMU child sees the end of its input and exits. */
void hil_link_close(struct hil_link *link);

/**
 * Send one frame; a frame of a type that needs a session gets the link's
 * session id and the next cmd_seq in front of @p payload. @return 0 or -1.
 */
int hil_link_send(struct hil_link *link, uint8_t type, const uint8_t *payload, size_t len);

/**
 * Open a session (OPEN_SESSION with a fresh nonce, @p timeout_ms, 0 = the
 * board's default) and wait for its SESSION. @return 0 or -1 (link->error).
 */
int hil_link_open_session(struct hil_link *link, uint16_t timeout_ms);

/**
 * Send OPEN_SESSION (@p timeout_ms) without waiting: the SESSION that answers
 * it is taken in passing (hil_link_take_bytes), and session_id is 0 until then.
 * For a host that sees the board reset (a new boot knows no session). @return 0 or -1.
 */
int hil_link_reopen_session(struct hil_link *link, uint16_t timeout_ms);

/**
 * Wait for the ACK of the frame of @p type sent with @p cmd_seq (others are
 * taken in passing). @return 0 with it in @p ack, -1 (link->error).
 */
int hil_link_wait_ack(struct hil_link *link, uint8_t type, uint32_t cmd_seq, struct proto_ack *ack);

/** Names for refusal lines: a frame type, an ACK result, a reason ("?" when unknown). */
const char *hil_type_name(uint8_t type);
const char *hil_result_name(uint8_t result);
const char *hil_reason_name(uint8_t reason);
const char *hil_kind_name(uint8_t kind);

/**
 * Wait for a frame of @p type (other frames are taken in passing: ACKs are
 * counted). @return 0 with the frame in @p out, -1 on timeout or a closed link.
 */
int hil_link_wait(struct hil_link *link, uint8_t type, struct proto_frame *out);

/**
 * Feed @p n received bytes to the link's parser, taking ACKs, fault reports
 * and records in passing. @return true with the first frame of @p type in
 * @p out (when @p out is not NULL).
 */
bool hil_link_take_bytes(struct hil_link *link, const uint8_t *buf, size_t n, uint8_t type,
                         struct proto_frame *out);

/** One remote run: the link, the log, and what the steps cost. */
struct hil_run {
    struct hil_link *link;
    FILE *log;
    struct proto_info info;
    uint32_t step;
    uint32_t last_seq;
    double insns_sum;
    uint32_t insns_max;
    bool insns_first;            /**< the first step (controller start-up) is not counted */
    uint16_t command_timeout_ms; /**< the session's (0: the board's default) */
};

/** GET_INFO, OPEN_SESSION, SET_TELEMETRY 0. @return 0 or -1 (link->error). */
int hil_run_connect(struct hil_run *run);

/* The callbacks of sim_options.remote_start / remote_step; ctx is a struct hil_run. */
int hil_remote_start(void *ctx, const uint16_t counts[6], const float pose[3],
                     const float *phi_rad);
int hil_remote_step(void *ctx, const struct ctl_inputs *in, float dt_s, struct ctl_outputs *out);

/** The outputs of a logged step as ctl_step() gives them. */
void hil_output_to_ctl(const struct proto_hil_output *h, struct ctl_outputs *out);

/** The inverse: ctl_step()'s outputs and their telemetry into @p h (the rest of @p h untouched). */
void hil_output_from_ctl(const struct ctl_outputs *out, struct proto_hil_output *h);

#endif /* OMNICASTER_HIL_H */

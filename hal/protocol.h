/*
 * The serial link's framing and messages (docs/protocol.md), shared by the
 * firmware and the host tools. Plain C: no hardware, no allocation.
 *
 * A frame on the wire is 0x00 + COBS(version, type, seq, payload..., crc16)
 * + 0x00; crc16 is CRC-16/CCITT-FALSE over version..payload, little-endian.
 * The zero byte delimits frames, so a receiver that starts mid-stream or
 * loses a byte resynchronises at the next zero; the leading one ends any
 * line noise before the frame, so noise cannot swallow it (a STOP). Two
 * zeros in a row are an empty frame: ignored, not counted.
 *
 * Protocol 2 adds sessions (docs/protocol.md): OPEN_SESSION / SESSION, and
 * every host frame that changes the board's state starts with the session
 * id and a command sequence number (struct proto_session_ref).
 */
#ifndef OMNICASTER_PROTOCOL_H
#define OMNICASTER_PROTOCOL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define PROTO_VERSION     2u
#define PROTO_PAYLOAD_MAX 160u
/** Decoded bytes around the payload: version, type, seq, crc16. */
#define PROTO_OVERHEAD 5u
/** Largest frame on the wire: COBS adds one byte per 254, plus the two delimiters. */
#define PROTO_WIRE_MAX (PROTO_PAYLOAD_MAX + PROTO_OVERHEAD + 3u)

/** Message types; 0x00-0x7F host to board, 0x80-0xFF board to host. */
enum proto_type {
    /* "ref +": the payload starts with struct proto_session_ref (8 bytes). */
    PROTO_HEARTBEAT = 0x01,     /**< ref only: the host is alive */
    PROTO_COMMAND = 0x02,       /**< ref + struct proto_command */
    PROTO_SET_GAINS = 0x03,     /**< ref + struct proto_gains */
    PROTO_CLEAR_FAULT = 0x04,   /**< ref only */
    PROTO_SET_TELEMETRY = 0x05, /**< ref + u16 control ticks per telemetry frame, 0 = off */
    PROTO_GET_INFO = 0x06,      /**< empty: answered by PROTO_INFO (and a pending fault report) */
    PROTO_HIL_START = 0x07,     /**< ref + struct proto_hil_start: samples from the link */
    PROTO_HIL_SAMPLE = 0x08,    /**< u32 session id + struct proto_hil_sample: one step */
    PROTO_OPEN_SESSION = 0x09,  /**< struct proto_open_session: answered by PROTO_SESSION */
    PROTO_HIL_STOP = 0x0A,      /**< ref only: back to the periodic tick and the encoders */
    PROTO_ACK = 0x80,           /**< struct proto_ack */
    PROTO_TELEMETRY = 0x81,     /**< struct proto_telemetry */
    PROTO_STATUS = 0x82,        /**< struct proto_status, once a second */
    PROTO_FAULT_REPORT = 0x83,  /**< struct proto_fault_report */
    PROTO_INFO = 0x84,          /**< struct proto_info */
    PROTO_HIL_OUTPUT = 0x85, /**< struct proto_hil_output: the step's inputs as applied, outputs */
    PROTO_SESSION = 0x86,    /**< struct proto_session: the answer to OPEN_SESSION */
};

/** PROTO_ACK results. */
enum proto_result {
    PROTO_OK = 0,
    PROTO_BAD_LENGTH = 1, /**< payload length wrong for the type */
    PROTO_BAD_VALUE = 2,  /**< a value out of range or not finite: nothing changed */
    PROTO_REFUSED = 3,    /**< not allowed in the present state: nothing changed */
    PROTO_UNKNOWN = 4,    /**< unknown message type */
    PROTO_SUPERSEDED = 5, /**< a newer command replaced it before a control tick took it */
};

/** PROTO_ACK reasons: why a frame was not taken (0 with PROTO_OK and plain errors). */
enum proto_reason {
    PROTO_REASON_NONE = 0,
    PROTO_REASON_NO_SESSION = 1,     /**< no session is open */
    PROTO_REASON_FOREIGN = 2,        /**< another session's id (counted rx_foreign) */
    PROTO_REASON_STALE = 3,          /**< cmd_seq not above the last accepted (rx_stale) */
    PROTO_REASON_NOT_AT_REST = 4,    /**< the robot is not at rest (CTL_STATUS_AT_REST) */
    PROTO_REASON_NOT_IDLE = 5,       /**< only in IDLE */
    PROTO_REASON_FAULT_LATCHED = 6,  /**< a latched fault refuses motion until CLEAR_FAULT */
    PROTO_REASON_ESTOP = 7,          /**< the e-stop is open */
    PROTO_REASON_NOT_HOMED = 8,      /**< the steering angles are not known yet */
    PROTO_REASON_OVER_SPEED = 9,     /**< a motor's speed limit (ctl_velocity_check) */
    PROTO_REASON_GAIN_RANGE = 10,    /**< a gain <= 0, not finite or above its bound */
    PROTO_REASON_UNDERDAMPED = 11,   /**< kv / (2 sqrt(kp)) below 0.5 */
    PROTO_REASON_GAIN_TOO_FAST = 12, /**< sqrt(kp) above a tenth of the control rate */
    PROTO_REASON_BAD_FIELD = 13,     /**< a field out of range or not finite */
    PROTO_REASON_HIL_ACTIVE = 14,    /**< not while hardware in the loop runs */
    PROTO_REASON_NOT_HIL = 15,       /**< only while hardware in the loop runs */
    PROTO_REASON_MODE = 16,          /**< not in the controller's present mode */
    PROTO_REASON_STOP_PENDING = 17,  /**< a STOP or IDLE waits for its control tick */
};

/** One decoded frame. */
struct proto_frame {
    uint8_t type;
    uint8_t seq;
    uint8_t len;
    uint8_t payload[PROTO_PAYLOAD_MAX];
};

/** Receive-side counters: every byte that is not part of a good frame is counted. */
struct proto_rx_stats {
    uint32_t frames;     /**< good frames */
    uint32_t crc_errors; /**< decoded, checksum wrong */
    uint32_t bad_frames; /**< COBS invalid, too short or wrong version */
    uint32_t overflows;  /**< longer than PROTO_WIRE_MAX before a delimiter */
};

/** Byte-at-a-time frame receiver. */
struct proto_parser {
    uint8_t buf[PROTO_WIRE_MAX];
    size_t n;
    bool overflow; /**< discarding until the next delimiter */
    struct proto_rx_stats stats;
};

void proto_parser_init(struct proto_parser *p);

/**
 * Feed one received byte. @return true when it completed a good frame,
 * now in @p frame. Bad frames are counted in p->stats and dropped.
 * Context: main loop; constant time per byte apart from the frame's end.
 */
bool proto_parser_feed(struct proto_parser *p, uint8_t byte, struct proto_frame *frame);

/**
 * Encode a frame for the wire into @p out (at least PROTO_WIRE_MAX bytes).
 * @return bytes written including the delimiter, 0 if @p len > PROTO_PAYLOAD_MAX.
 */
size_t proto_encode(uint8_t type, uint8_t seq, const uint8_t *payload, size_t len, uint8_t *out);

/** CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF) of @p len bytes. */
uint16_t proto_crc16(const uint8_t *data, size_t len);

/**
 * Bytes of session reference at the start of a host frame of @p type:
 * 8 (struct proto_session_ref), 4 for PROTO_HIL_SAMPLE (the session id: its
 * steps number the samples), 0 for the frames that need no session.
 */
size_t proto_session_prefix_len(uint8_t type);

/* ---- Messages ------------------------------------------------------- */

/** The session and freshness of a host frame (docs/protocol.md, Sessions). */
struct proto_session_ref {
    uint32_t session_id; /**< PROTO_SESSION's id; never 0 */
    uint32_t cmd_seq;    /**< above the last accepted in the session: one counter for all types */
};
#define PROTO_SESSION_REF_LEN 8u

/**
 * Split a host frame into its session reference (proto_session_prefix_len()
 * bytes; a HIL_SAMPLE's cmd_seq is 0) and @p body, the frame with the rest of
 * the payload, for the message's proto_unpack_*(); @p body may be @p f (split
 * in place). @return false when the frame is shorter than its reference (or
 * the type carries none).
 */
bool proto_split_session(const struct proto_frame *f, struct proto_session_ref *ref,
                         struct proto_frame *body);

/**
 * Encode a host frame of @p type: @p ref's proto_session_prefix_len() bytes,
 * then @p payload, as proto_encode(). @return as proto_encode().
 */
size_t proto_encode_session(uint8_t type, uint8_t seq, const struct proto_session_ref *ref,
                            const uint8_t *payload, size_t len, uint8_t *out);

struct proto_open_session {
    uint32_t host_nonce;         /**< the host's choice, echoed in PROTO_SESSION */
    uint16_t command_timeout_ms; /**< 20..1000; 0 = PROTO_COMMAND_TIMEOUT_DEFAULT_MS */
};
#define PROTO_OPEN_SESSION_LEN           6u
#define PROTO_COMMAND_TIMEOUT_MIN_MS     20u
#define PROTO_COMMAND_TIMEOUT_MAX_MS     1000u
#define PROTO_COMMAND_TIMEOUT_DEFAULT_MS 100u

struct proto_session {
    uint32_t host_nonce;         /**< OPEN_SESSION's, echoed */
    uint32_t session_id;         /**< never 0; new at every open and every boot */
    uint16_t command_timeout_ms; /**< the timeout in force (the default for 0) */
};
#define PROTO_SESSION_LEN 10u

struct proto_command {
    uint8_t kind;       /**< enum ctl_command_kind */
    uint8_t trajectory; /**< enum trajectory_kind */
    float semi_x_m;
    float semi_y_m;
    float period_s;
    float velocity[3]; /**< body frame: m/s, m/s, rad/s */
};
#define PROTO_COMMAND_LEN 26u

struct proto_gains {
    float kp_1_s2[3];
    float kv_1_s[3];
};
#define PROTO_GAINS_LEN 24u

struct proto_ack {
    uint8_t type;      /**< the type acknowledged */
    uint8_t frame_seq; /**< its frame seq */
    uint8_t result;    /**< enum proto_result */
    uint8_t reason;    /**< enum proto_reason */
    uint32_t cmd_seq;  /**< its session cmd_seq (0 for a frame without one) */
};
#define PROTO_ACK_LEN 8u

struct proto_telemetry {
    uint32_t tick;
    uint8_t mode;
    uint8_t command_status;
    uint32_t ctl_status;
    uint32_t ctl_faults;
    uint32_t app_faults;
    float pose_est[3];
    float pose_des[3];
    float nu_est[3];
    float phi_rad[3];
    float duty[4];
    float residual_m_s;
    float limit_scale;
    uint32_t isr_cycles_last;
    uint32_t isr_cycles_max;
    uint32_t isr_cycles_mean;
};
#define PROTO_TELEMETRY_LEN 102u

struct proto_status {
    uint32_t tick;
    uint32_t rx_frames;
    uint32_t rx_crc_errors;
    uint32_t rx_bad_frames;
    uint32_t rx_overflows;
    uint32_t rx_rejected; /**< good frames refused: bad length, value, state or type */
    uint32_t tx_dropped;  /**< frames not sent for lack of room */
    uint32_t overruns;    /**< control ticks that ran late */
    uint32_t stack_free_bytes;
    uint32_t app_faults;
    uint32_t rx_overruns; /**< the link's receive overruns (ORE, the ring overtaken) */
    uint32_t rx_stale;    /**< frames refused STALE (and stale STOP/IDLE, taken anyway) */
    uint32_t rx_foreign;  /**< frames refused FOREIGN (and foreign STOP/IDLE, taken anyway) */
};
#define PROTO_STATUS_LEN 52u

struct proto_fault_report {
    uint32_t boot_count;
    uint32_t fault_count;
    uint32_t exception;
    uint32_t r0, r1, r2, r3, r12, lr, pc, xpsr;
    uint32_t cfsr, hfsr, mmfar, bfar;
    uint32_t kind;         /**< HAL_FAULT_*: 1 exception, 2 watchdog reset (the newest fault) */
    uint32_t kinds;        /**< HAL_FAULT_* bits of every fault since the last CLEAR_FAULT */
    uint32_t crashed_boot; /**< the boot the newest fault ended */
    uint32_t tick_step;    /**< that boot's last tick: its count, */
    uint32_t tick_mode;    /**< its controller mode (0xFF: no tick had run), */
    uint32_t main_stage;   /**< and the main loop's last stage (APP_STAGE_*) */
};
#define PROTO_FAULT_REPORT_LEN 84u

struct proto_info {
    uint8_t protocol_version;
    uint8_t board; /**< 1 = STM32F407 robot board, 2 = QEMU netduinoplus2 */
    uint32_t control_rate_hz;
    uint32_t cpu_hz;
    uint32_t param_hash; /**< FNV-1a of the controller's parameter tables */
    uint32_t boot_count;
    uint32_t reset_cause;  /**< HAL_RESET_* */
    uint32_t board_faults; /**< HAL_BOARD_* */
};
#define PROTO_INFO_LEN 26u

/** Hardware-in-the-loop start: the controller restarts at rest at @p pose. */
struct proto_hil_start {
    float pose[3];     /**< X, Y (m), beta (rad) */
    float phi_rad[3];  /**< steering angles, when known */
    uint8_t phi_known; /**< 1: phi_rad holds the angles; 0: the robot must home */
};
#define PROTO_HIL_START_LEN 25u

/** One sample of the simulated (or recorded) robot's encoders. */
struct proto_hil_sample {
    uint32_t step;            /**< the host's step number, echoed in the output */
    uint16_t counts[6];       /**< motor order */
    uint8_t index_flags;      /**< bit k: index of joint k since the last sample */
    uint16_t index_counts[6]; /**< counter at that index */
    uint8_t flags;            /**< PROTO_HIL_FLAG_* */
};
#define PROTO_HIL_SAMPLE_LEN    30u
#define PROTO_HIL_FLAG_ESTOP    0x01u /**< the simulated e-stop input is active */
#define PROTO_HIL_FLAG_TEST_NAN 0x02u /**< fault injection: a NaN in the step's state */

/** The command a control step applied (struct ctl_command on the wire). */
struct proto_applied_command {
    uint32_t seq;
    uint8_t kind;
    uint8_t trajectory;
    float semi_x_m;
    float semi_y_m;
    float period_s;
    float velocity[3];
};

/** Everything one control step read and wrote, for the host and the log. */
struct proto_hil_output {
    uint32_t step;
    struct proto_applied_command command;
    uint8_t mode;
    uint8_t command_status;
    uint8_t motors_on;   /**< 0: the board held the motors off (fault or IDLE) */
    uint8_t input_flags; /**< ctl_inputs.flags as applied (MONITOR_INPUT_*) */
    uint32_t ctl_status;
    uint32_t ctl_faults;
    uint32_t app_faults;
    float duty[4]; /**< ctl_step's duties (applied only when motors_on) */
    float pose_est[3];
    float pose_des[3];
    float nu_est[3];
    float phi_rad[3];
    float residual_m_s;
    float force[3];
    float torque_nm[4];
    float limit_scale;
    uint32_t step_cost; /**< cycles (board) or instructions (QEMU -icount) of the step */
};
#define PROTO_HIL_OUTPUT_LEN 154u

/* Pack into @p out (PROTO_PAYLOAD_MAX bytes); each returns the payload length. */
size_t proto_pack_open_session(const struct proto_open_session *m, uint8_t *out);
size_t proto_pack_session(const struct proto_session *m, uint8_t *out);
size_t proto_pack_command(const struct proto_command *m, uint8_t *out);
size_t proto_pack_gains(const struct proto_gains *m, uint8_t *out);
size_t proto_pack_ack(const struct proto_ack *m, uint8_t *out);
size_t proto_pack_telemetry(const struct proto_telemetry *m, uint8_t *out);
size_t proto_pack_status(const struct proto_status *m, uint8_t *out);
size_t proto_pack_fault_report(const struct proto_fault_report *m, uint8_t *out);
size_t proto_pack_info(const struct proto_info *m, uint8_t *out);
size_t proto_pack_hil_start(const struct proto_hil_start *m, uint8_t *out);
size_t proto_pack_hil_sample(const struct proto_hil_sample *m, uint8_t *out);
size_t proto_pack_hil_output(const struct proto_hil_output *m, uint8_t *out);

/* Unpack a frame's payload; false when its length is not the message's. */
bool proto_unpack_open_session(const struct proto_frame *f, struct proto_open_session *m);
bool proto_unpack_session(const struct proto_frame *f, struct proto_session *m);
bool proto_unpack_command(const struct proto_frame *f, struct proto_command *m);
bool proto_unpack_gains(const struct proto_frame *f, struct proto_gains *m);
bool proto_unpack_ack(const struct proto_frame *f, struct proto_ack *m);
bool proto_unpack_telemetry(const struct proto_frame *f, struct proto_telemetry *m);
bool proto_unpack_status(const struct proto_frame *f, struct proto_status *m);
bool proto_unpack_fault_report(const struct proto_frame *f, struct proto_fault_report *m);
bool proto_unpack_info(const struct proto_frame *f, struct proto_info *m);
bool proto_unpack_hil_start(const struct proto_frame *f, struct proto_hil_start *m);
bool proto_unpack_hil_sample(const struct proto_frame *f, struct proto_hil_sample *m);
bool proto_unpack_hil_output(const struct proto_frame *f, struct proto_hil_output *m);

#endif /* OMNICASTER_PROTOCOL_H */

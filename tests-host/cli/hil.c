/*
 * Hardware-in-the-loop, host side (hil.h, docs/pil.md).
 */
#include "hil.h"

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <string.h>
#include <sys/wait.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include <stdlib.h>

#include "app_config.h"
#include "cli.h"

void hil_link_init(struct hil_link *link)
{
    memset(link, 0, sizeof(*link));
    link->rx_fd = -1;
    link->tx_fd = -1;
    link->timeout_ms = 10000;
    proto_parser_init(&link->parser);
}

/*
 * QEMU runs whatever it is given and dumps its registers on a file that is
 * not a program: check that @p elf is a 32-bit little-endian ARM executable
 * first (e_ident, e_type, e_machine), else say why in link->error.
 */
static bool arm_elf(struct hil_link *link, const char *elf)
{
    FILE *f = fopen(elf, "rb");
    if (f == NULL) {
        snprintf(link->error, sizeof(link->error), "%s: cannot read the firmware image", elf);
        return false;
    }
    unsigned char h[20];
    const size_t n = fread(h, 1, sizeof(h), f);
    fclose(f);
    if (n < sizeof(h) || memcmp(h, "\177ELF", 4) != 0) {
        snprintf(link->error, sizeof(link->error), "%s: not an ELF file (the firmware image)", elf);
        return false;
    }
    /* EI_CLASS 1: 32-bit; EI_DATA 1: little-endian; e_type 2: executable; e_machine 40: ARM. */
    if (h[4] != 1u || h[5] != 1u || h[16] != 2u || h[17] != 0u || h[18] != 40u || h[19] != 0u) {
        snprintf(link->error, sizeof(link->error),
                 "%s: an ELF file, but not a 32-bit ARM executable (the firmware image)", elf);
        return false;
    }
    return true;
}

int hil_link_open_qemu(struct hil_link *link, const char *elf, bool icount)
{
    hil_link_init(link);
    if (!arm_elf(link, elf)) {
        return -1;
    }
    int to_board[2], from_board[2];
    if (pipe(to_board) != 0 || pipe(from_board) != 0) {
        snprintf(link->error, sizeof(link->error), "pipe: %s", strerror(errno));
        return -1;
    }
    signal(SIGPIPE, SIG_IGN); /* a QEMU that died is a write error, not a signal */
    const pid_t pid = fork();
    if (pid < 0) {
        snprintf(link->error, sizeof(link->error), "fork: %s", strerror(errno));
        return -1;
    }
    if (pid == 0) {
        dup2(to_board[0], 0);
        dup2(from_board[1], 1);
        close(to_board[1]);
        close(from_board[0]);
        char *argv_qemu[] = {"qemu-system-arm",
                             "-M",
                             "netduinoplus2",
                             "-nodefaults",
                             "-display",
                             "none",
                             "-monitor",
                             "none",
                             "-serial",
                             "none",
                             "-semihosting-config",
                             "enable=on,target=native",
                             "-kernel",
                             (char *)elf,
                             "-icount", /* the instruction counter (docs/pil.md) */
                             "shift=0",
                             NULL};
        if (!icount) {
            argv_qemu[14] = NULL;
        }
        execvp("qemu-system-arm", argv_qemu);
        fprintf(stderr, "omnicaster: qemu-system-arm: %s (make deps installs it)\n",
                strerror(errno));
        _exit(127);
    }
    close(to_board[0]);
    close(from_board[1]);
    link->tx_fd = to_board[1];
    link->rx_fd = from_board[0];
    link->qemu_pid = pid;
    return 0;
}

static speed_t baud_code(unsigned baud)
{
    switch (baud) {
    case 115200:
        return B115200;
    case 230400:
        return B230400;
    case 460800:
        return B460800;
    case 921600:
        return B921600;
    default:
        return B0;
    }
}

void hil_target_default(struct hil_target *target)
{
    target->qemu_elf = NULL;
    target->device = NULL;
    target->baud = 460800u;
}

int hil_target_option(struct hil_target *target, const char *cmd, const char *opt,
                      const char *value, bool qemu_allowed)
{
    if (qemu_allowed && strcmp(opt, "--qemu") == 0) {
        target->qemu_elf = value;
    } else if (strcmp(opt, "--device") == 0) {
        target->device = value;
    } else if (strcmp(opt, "--baud") == 0) {
        char *end = NULL;
        const unsigned long b = strtoul(value, &end, 10);
        if (end == value || *end != '\0' || b == 0 || b > 4000000ul) {
            cli_error("%s: --baud takes a rate in bit/s: '%.32s'", cmd, value);
            return -1;
        }
        target->baud = (unsigned)b;
    } else {
        return 0;
    }
    return 1;
}

int hil_target_open(const struct hil_target *target, const char *cmd, bool icount,
                    struct hil_link *link)
{
    if ((target->qemu_elf == NULL) == (target->device == NULL)) {
        cli_error("%s: give exactly one of --qemu ELF and --device DEV", cmd);
        return -1;
    }
    const int opened = target->qemu_elf != NULL
                           ? hil_link_open_qemu(link, target->qemu_elf, icount)
                           : hil_link_open_device(link, target->device, target->baud);
    if (opened != 0) {
        cli_error("%s: %s", cmd, link->error);
    }
    return opened;
}

int hil_link_open_device(struct hil_link *link, const char *path, unsigned baud)
{
    hil_link_init(link);
    const speed_t speed = baud_code(baud);
    if (speed == B0) {
        snprintf(link->error, sizeof(link->error),
                 "--baud %u: use 115200, 230400, 460800 (the board's) or 921600", baud);
        return -1;
    }
    const int fd = open(path, O_RDWR | O_NOCTTY);
    if (fd < 0) {
        snprintf(link->error, sizeof(link->error), "%s: %s", path, strerror(errno));
        return -1;
    }
    struct termios tio;
    if (tcgetattr(fd, &tio) == 0) {
        cfmakeraw(&tio);
        cfsetispeed(&tio, speed);
        cfsetospeed(&tio, speed);
        tio.c_cflag |= CLOCAL | CREAD;
        if (tcsetattr(fd, TCSANOW, &tio) != 0) {
            snprintf(link->error, sizeof(link->error), "%s: cannot set %u baud: %s", path, baud,
                     strerror(errno));
            close(fd);
            return -1;
        }
    }
    /* Not a terminal (a file or a pipe, for tests): used as it is. */
    link->rx_fd = fd;
    link->tx_fd = fd;
    return 0;
}

void hil_link_close(struct hil_link *link)
{
    if (link->transport != NULL) {
        link->transport->close(link);
        link->transport = NULL;
    }
    if (link->tx_fd >= 0) {
        close(link->tx_fd);
    }
    if (link->rx_fd >= 0 && link->rx_fd != link->tx_fd) {
        close(link->rx_fd);
    }
    link->tx_fd = link->rx_fd = -1;
    if (link->qemu_pid > 0) {
        /* It exits at the end of its input; do not wait for ever if it does not. */
        for (int i = 0; i < 200; i++) {
            if (waitpid(link->qemu_pid, NULL, WNOHANG) == link->qemu_pid) {
                link->qemu_pid = 0;
                return;
            }
            usleep(10000);
        }
        kill(link->qemu_pid, SIGKILL);
        waitpid(link->qemu_pid, NULL, 0);
        link->qemu_pid = 0;
    }
}

int hil_link_send(struct hil_link *link, uint8_t type, const uint8_t *payload, size_t len)
{
    uint8_t wire[PROTO_WIRE_MAX];
    size_t n;
    link->sent_any = true;
    if (proto_session_prefix_len(type) != 0u) {
        /* A HIL_SAMPLE carries the session only: its steps number the samples. */
        const uint32_t cmd_seq = type == PROTO_HIL_SAMPLE ? 0u : ++link->cmd_seq;
        const struct proto_session_ref ref = {link->session_id, cmd_seq};
        n = proto_encode_session(type, link->tx_seq++, &ref, payload, len, wire);
        if (type != PROTO_HIL_SAMPLE) {
            struct hil_sent *s = &link->sent[cmd_seq % 64u];
            s->cmd_seq = cmd_seq;
            s->type = type;
            s->kind = type == PROTO_COMMAND && len > 0u ? payload[0] : 0u;
        }
    } else {
        n = proto_encode(type, link->tx_seq++, payload, len, wire);
    }
    if (n == 0u) {
        snprintf(link->error, sizeof(link->error), "frame type 0x%02x: payload too long", type);
        return -1;
    }
    if (link->transport != NULL) {
        return link->transport->send(link, wire, n);
    }
    size_t done = 0;
    while (done < n) {
        const ssize_t w = write(link->tx_fd, wire + done, n - done);
        if (w < 0 && errno == EINTR) {
            continue;
        }
        if (w <= 0) {
            snprintf(link->error, sizeof(link->error), "link write: %s",
                     w < 0 ? strerror(errno) : "closed");
            return -1;
        }
        done += (size_t)w;
    }
    return 0;
}

const char *hil_type_name(uint8_t type)
{
    switch (type) {
    case PROTO_HEARTBEAT:
        return "HEARTBEAT";
    case PROTO_COMMAND:
        return "COMMAND";
    case PROTO_SET_GAINS:
        return "SET_GAINS";
    case PROTO_CLEAR_FAULT:
        return "CLEAR_FAULT";
    case PROTO_SET_TELEMETRY:
        return "SET_TELEMETRY";
    case PROTO_GET_INFO:
        return "GET_INFO";
    case PROTO_HIL_START:
        return "HIL_START";
    case PROTO_HIL_SAMPLE:
        return "HIL_SAMPLE";
    case PROTO_OPEN_SESSION:
        return "OPEN_SESSION";
    case PROTO_HIL_STOP:
        return "HIL_STOP";
    default:
        return "?";
    }
}

const char *hil_result_name(uint8_t result)
{
    static const char *const names[] = {"OK",      "BAD_LENGTH", "BAD_VALUE",
                                        "REFUSED", "UNKNOWN",    "SUPERSEDED"};
    return result < sizeof(names) / sizeof(names[0]) ? names[result] : "?";
}

const char *hil_reason_name(uint8_t reason)
{
    static const char *const names[] = {
        "none",          "NO_SESSION", "FOREIGN",    "STALE",      "NOT_AT_REST", "NOT_IDLE",
        "FAULT_LATCHED", "ESTOP",      "NOT_HOMED",  "OVER_SPEED", "GAIN_RANGE",  "UNDERDAMPED",
        "GAIN_TOO_FAST", "BAD_FIELD",  "HIL_ACTIVE", "NOT_HIL",    "MODE",        "STOP_PENDING"};
    return reason < sizeof(names) / sizeof(names[0]) ? names[reason] : "?";
}

const char *hil_kind_name(uint8_t kind)
{
    static const char *const names[] = {"NONE",     "IDLE", "HOLD", "TRAJECTORY",
                                        "VELOCITY", "STOP", "HOME", "CLEAR_FAULT"};
    return kind < sizeof(names) / sizeof(names[0]) ? names[kind] : "?";
}

/* One ACK that is not OK: counted, and a line on stderr with what it refused and why. */
static void take_refusal(struct hil_link *link, const struct proto_ack *a)
{
    if (!link->sent_any) {
        return; /* a recorder's: the answer to another host's frame */
    }
    link->acks_refused++;
    const struct hil_sent *s = &link->sent[a->cmd_seq % 64u];
    const bool known = a->cmd_seq != 0u && s->cmd_seq == a->cmd_seq && s->type == a->type;
    fprintf(stderr, "refused: %s%s%s: %s (result %s, cmd_seq %u)\n", hil_type_name(a->type),
            known && a->type == PROTO_COMMAND ? " " : "",
            known && a->type == PROTO_COMMAND ? hil_kind_name(s->kind) : "",
            hil_reason_name(a->reason), hil_result_name(a->result), (unsigned)a->cmd_seq);
}

bool hil_link_take_bytes(struct hil_link *link, const uint8_t *buf, size_t n, uint8_t type,
                         struct proto_frame *out)
{
    bool found = false;
    for (size_t i = 0; i < n; i++) {
        struct proto_frame f;
        if (!proto_parser_feed(&link->parser, buf[i], &f)) {
            continue;
        }
        if (link->record != NULL) {
            uint8_t body[4 + 2 + PROTO_PAYLOAD_MAX];
            memset(body, 0, 4);
            body[4] = f.type;
            body[5] = f.seq;
            memcpy(&body[6], f.payload, f.len);
            if (!oclog_write_record(link->record, OCLOG_RECORD_FRAME, body,
                                    (uint16_t)(6u + f.len))) {
                link->record_failed = true;
            }
        }
        if (f.type == PROTO_FAULT_REPORT && proto_unpack_fault_report(&f, &link->fault_report)) {
            link->have_fault_report = true;
        }
        if (f.type == PROTO_STATUS && proto_unpack_status(&f, &link->status)) {
            link->have_status = true;
        }
        struct proto_session se;
        if (f.type == PROTO_SESSION && proto_unpack_session(&f, &se) && link->pending_nonce != 0u &&
            se.host_nonce == link->pending_nonce && se.session_id != 0u) {
            link->session_id = se.session_id;
            link->pending_nonce = 0u;
            link->cmd_seq = 0u;
            link->command_timeout_ms = se.command_timeout_ms;
        }
        struct proto_ack a;
        if (f.type == PROTO_ACK && proto_unpack_ack(&f, &a)) {
            link->last_ack_type = a.type;
            link->last_ack_result = a.result;
            if (a.result != PROTO_OK) {
                take_refusal(link, &a);
            }
        }
        if (out != NULL && f.type == type && !found) {
            *out = f;
            found = true;
        }
    }
    return found;
}

int hil_link_wait(struct hil_link *link, uint8_t type, struct proto_frame *out)
{
    if (link->transport != NULL) {
        return link->transport->wait(link, type, out);
    }
    uint8_t buf[512];
    for (;;) {
        struct pollfd p = {link->rx_fd, POLLIN, 0};
        const int r = poll(&p, 1, link->timeout_ms);
        if (r == 0) {
            snprintf(link->error, sizeof(link->error),
                     "the board did not answer within %d ms (waiting for frame type 0x%02x)",
                     link->timeout_ms, type);
            return -1;
        }
        if (r < 0 && errno == EINTR) {
            continue;
        }
        const ssize_t n = r > 0 ? read(link->rx_fd, buf, sizeof(buf)) : -1;
        if (n <= 0) {
            link->closed = true;
            snprintf(link->error, sizeof(link->error), "the link closed (the board stopped)");
            return -1;
        }
        if (hil_link_take_bytes(link, buf, (size_t)n, type, out)) {
            return 0;
        }
    }
}

int hil_link_reopen_session(struct hil_link *link, uint16_t timeout_ms)
{
    /* A nonce of the host's clock and process: a different one at every open. */
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    static uint32_t opens;
    uint32_t nonce = (uint32_t)ts.tv_nsec ^ (uint32_t)ts.tv_sec * 2654435761u ^
                     (uint32_t)getpid() << 16 ^ ++opens;
    nonce = nonce != 0u ? nonce : 1u;
    const struct proto_open_session m = {nonce, timeout_ms};
    uint8_t payload[PROTO_PAYLOAD_MAX];
    link->session_id = 0u;
    link->pending_nonce = nonce;
    return hil_link_send(link, PROTO_OPEN_SESSION, payload, proto_pack_open_session(&m, payload));
}

int hil_link_open_session(struct hil_link *link, uint16_t timeout_ms)
{
    if (hil_link_reopen_session(link, timeout_ms) != 0) {
        return -1;
    }
    while (link->session_id == 0u) {
        struct proto_frame f;
        if (hil_link_wait(link, PROTO_SESSION, &f) != 0) {
            return -1;
        }
    }
    return 0;
}

int hil_link_wait_ack(struct hil_link *link, uint8_t type, uint32_t cmd_seq, struct proto_ack *ack)
{
    for (;;) {
        struct proto_frame f;
        if (hil_link_wait(link, PROTO_ACK, &f) != 0) {
            return -1;
        }
        if (proto_unpack_ack(&f, ack) && ack->type == type && ack->cmd_seq == cmd_seq) {
            return 0;
        }
    }
}

int hil_run_connect(struct hil_run *run)
{
    struct hil_link *link = run->link;
    struct proto_frame f;
    if (hil_link_send(link, PROTO_GET_INFO, NULL, 0) != 0 ||
        hil_link_wait(link, PROTO_INFO, &f) != 0) {
        return -1;
    }
    if (!proto_unpack_info(&f, &run->info) || run->info.protocol_version != PROTO_VERSION) {
        snprintf(link->error, sizeof(link->error), "the board speaks protocol %u, not %u",
                 (unsigned)run->info.protocol_version, PROTO_VERSION);
        return -1;
    }
    static struct ctl_config config;
    uint32_t hash = 0;
    (void)app_config_default(&config, &hash);
    if (run->info.param_hash != hash) {
        snprintf(link->error, sizeof(link->error),
                 "the board's parameter tables (hash %08x) are not the host's (%08x)",
                 (unsigned)run->info.param_hash, (unsigned)hash);
        return -1;
    }
    if (hil_link_open_session(link, run->command_timeout_ms) != 0) {
        return -1;
    }
    const uint8_t off[2] = {0, 0};
    struct proto_ack a;
    if (hil_link_send(link, PROTO_SET_TELEMETRY, off, 2) != 0 ||
        hil_link_wait_ack(link, PROTO_SET_TELEMETRY, link->cmd_seq, &a) != 0) {
        return -1;
    }
    if (a.result != PROTO_OK) {
        snprintf(link->error, sizeof(link->error), "the board refused SET_TELEMETRY: %s",
                 hil_reason_name(a.reason));
        return -1;
    }
    run->insns_first = true;
    return 0;
}

int hil_remote_start(void *ctx, const uint16_t counts[6], const float pose[3], const float *phi_rad)
{
    (void)counts; /* the board starts from the first sample's counts, as the host does */
    struct hil_run *run = ctx;
    struct proto_hil_start st;
    memset(&st, 0, sizeof(st));
    memcpy(st.pose, pose, sizeof(st.pose));
    if (phi_rad != NULL) {
        memcpy(st.phi_rad, phi_rad, sizeof(st.phi_rad));
        st.phi_known = 1u;
    }
    uint8_t payload[PROTO_PAYLOAD_MAX];
    struct proto_ack a;
    if (hil_link_send(run->link, PROTO_HIL_START, payload, proto_pack_hil_start(&st, payload)) !=
            0 ||
        hil_link_wait_ack(run->link, PROTO_HIL_START, run->link->cmd_seq, &a) != 0) {
        return -1;
    }
    if (a.result != PROTO_OK) {
        snprintf(run->link->error, sizeof(run->link->error),
                 "the board refused hardware-in-the-loop mode: %s (result %s)",
                 hil_reason_name(a.reason), hil_result_name(a.result));
        return -1;
    }
    if (run->log != NULL) {
        struct oclog_header h;
        memset(&h, 0, sizeof(h));
        h.param_hash = run->info.param_hash;
        h.control_rate_hz = run->info.control_rate_hz;
        h.board = run->info.board;
        h.phi_known = st.phi_known;
        memcpy(h.pose, st.pose, sizeof(h.pose));
        memcpy(h.phi_rad, st.phi_rad, sizeof(h.phi_rad));
        if (!oclog_write_header(run->log, &h)) {
            snprintf(run->link->error, sizeof(run->link->error), "log: write failed");
            return -1;
        }
    }
    run->last_seq = 0;
    run->step = 0;
    return 0;
}

void hil_output_to_ctl(const struct proto_hil_output *h, struct ctl_outputs *out)
{
    memset(out, 0, sizeof(*out));
    memcpy(out->duty, h->duty, sizeof(out->duty));
    out->mode = h->mode;
    out->command_status = h->command_status;
    out->status = h->ctl_status;
    out->faults = h->ctl_faults;
    struct ctl_telemetry *t = &out->telemetry;
    memcpy(t->pose_est, h->pose_est, sizeof(t->pose_est));
    memcpy(t->pose_des, h->pose_des, sizeof(t->pose_des));
    memcpy(t->nu_est, h->nu_est, sizeof(t->nu_est));
    memcpy(t->phi_rad, h->phi_rad, sizeof(t->phi_rad));
    t->residual_m_s = h->residual_m_s;
    memcpy(t->force, h->force, sizeof(t->force));
    memcpy(t->torque_nm, h->torque_nm, sizeof(t->torque_nm));
    t->limit_scale = h->limit_scale;
}

void hil_output_from_ctl(const struct ctl_outputs *out, struct proto_hil_output *h)
{
    memcpy(h->duty, out->duty, sizeof(h->duty));
    h->mode = out->mode;
    h->command_status = out->command_status;
    h->ctl_status = out->status;
    h->ctl_faults = out->faults;
    const struct ctl_telemetry *t = &out->telemetry;
    memcpy(h->pose_est, t->pose_est, sizeof(h->pose_est));
    memcpy(h->pose_des, t->pose_des, sizeof(h->pose_des));
    memcpy(h->nu_est, t->nu_est, sizeof(h->nu_est));
    memcpy(h->phi_rad, t->phi_rad, sizeof(h->phi_rad));
    h->residual_m_s = t->residual_m_s;
    memcpy(h->force, t->force, sizeof(h->force));
    memcpy(h->torque_nm, t->torque_nm, sizeof(h->torque_nm));
    h->limit_scale = t->limit_scale;
}

int hil_remote_step(void *ctx, const struct ctl_inputs *in, float dt_s, struct ctl_outputs *out)
{
    struct hil_run *run = ctx;
    uint8_t payload[PROTO_PAYLOAD_MAX];
    if (in->command.seq != run->last_seq) {
        /* A new command: sent before the sample, so this step applies it. */
        run->last_seq = in->command.seq;
        const struct ctl_command *c = &in->command;
        struct proto_command m = {c->kind,     c->trajectory,
                                  c->semi_x_m, c->semi_y_m,
                                  c->period_s, {c->velocity[0], c->velocity[1], c->velocity[2]}};
        if (hil_link_send(run->link, PROTO_COMMAND, payload, proto_pack_command(&m, payload)) !=
            0) {
            return -1;
        }
    }
    struct proto_hil_sample s;
    s.step = run->step;
    memcpy(s.counts, in->counts, sizeof(s.counts));
    s.index_flags = in->index_flags;
    memcpy(s.index_counts, in->index_counts, sizeof(s.index_counts));
    (void)dt_s;
    s.flags =
        (uint8_t)(((in->flags & MONITOR_INPUT_ESTOP) != 0u ? PROTO_HIL_FLAG_ESTOP : 0u) |
                  ((in->flags & MONITOR_INPUT_TEST_NAN) != 0u ? PROTO_HIL_FLAG_TEST_NAN : 0u));
    if ((in->flags & MONITOR_INPUT_HEARTBEAT) != 0u &&
        hil_link_send(run->link, PROTO_HEARTBEAT, NULL, 0) != 0) {
        return -1;
    }
    if (hil_link_send(run->link, PROTO_HIL_SAMPLE, payload, proto_pack_hil_sample(&s, payload)) !=
        0) {
        return -1;
    }
    struct proto_frame f;
    struct proto_hil_output h;
    do {
        if (hil_link_wait(run->link, PROTO_HIL_OUTPUT, &f) != 0) {
            return -1;
        }
        if (!proto_unpack_hil_output(&f, &h)) {
            snprintf(run->link->error, sizeof(run->link->error), "bad HIL output frame");
            return -1;
        }
    } while (h.step != s.step);
    if (run->log != NULL && !oclog_write_step(run->log, &s, &h)) {
        snprintf(run->link->error, sizeof(run->link->error), "log: write failed");
        return -1;
    }
    hil_output_to_ctl(&h, out);
    if (h.motors_on == 0u) {
        memset(out->duty, 0, sizeof(out->duty)); /* what the plant gets: the board held them off */
    }
    if (!run->insns_first) {
        run->insns_sum += (double)h.step_cost;
        run->insns_max = h.step_cost > run->insns_max ? h.step_cost : run->insns_max;
    }
    run->insns_first = false;
    run->step++;
    return 0;
}

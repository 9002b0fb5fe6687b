/*
 * The application in closed loop with the plant (app_plant.h).
 */
#include "app_plant.h"

#include <math.h>
#include <string.h>

#include "fake_hal.h"
#include "oracle_bridge.h"

#define DEG90_RAD 1.5707963267948966

/* Every frame the board sent since the last call: taken, then the buffer emptied. */
static void drain(struct app_plant *h)
{
    struct proto_frame f;
    for (size_t i = 0; i < fake_hal.tx_len; i++) {
        if (!proto_parser_feed(&h->parser, fake_hal.tx[i], &f)) {
            continue;
        }
        if (f.type >= PROTO_ACK && f.type < PROTO_ACK + 8u) {
            h->received[f.type - PROTO_ACK]++;
        }
        struct proto_ack a;
        if (f.type == PROTO_ACK && proto_unpack_ack(&f, &a)) {
            h->acks[h->acks_n % APP_PLANT_ACKS] = a;
            h->acks_n++;
        } else if (f.type == PROTO_SESSION && proto_unpack_session(&f, &h->session)) {
            h->sessions_n++;
        } else if (f.type == PROTO_TELEMETRY) {
            (void)proto_unpack_telemetry(&f, &h->telemetry);
        } else if (f.type == PROTO_STATUS && proto_unpack_status(&f, &h->status)) {
            h->status_n++;
        }
    }
    fake_hal.tx_len = 0u; /* read by the host */
    if (fake_hal.rx_pos == fake_hal.rx_len) {
        fake_hal.rx_pos = fake_hal.rx_len = 0u; /* all taken by the board */
    }
}

/* The plant's encoder interface into the fake board's, as the timers latch it. */
static void sample_encoders(struct app_plant *h)
{
    struct plant_sample s;
    plant_sample(&h->plant, &s);
    memcpy(fake_hal.sample.counts, s.counts, sizeof(fake_hal.sample.counts));
    for (unsigned k = 0; k < HAL_NJOINT; k++) {
        if ((s.index_flags & (1u << k)) != 0u) {
            fake_hal.sample.index_counts[k] = s.index_counts[k];
            fake_hal.sample.index_flags |= (uint8_t)(1u << k);
        }
    }
}

int app_plant_init(struct app_plant *h, uint32_t rate_hz, const double phi_rad[3], bool tell_phi)
{
    memset(h, 0, sizeof(*h));
    fake_hal_reset();
    struct params_set set;
    memset(&set, 0, sizeof(set));
    robot_params_default(&set.robot);
    actuator_params_default(&set.act);
    actuator_reflect_rotors(&set.act, &set.robot); /* as app_config_default() */
    struct plant_params params;
    oracle_bridge_plant(&set, &params);
    params.substep_s = APP_PLANT_SUBSTEP_S;
    double q0[ORACLE_NQ] = {0, 0, 0, DEG90_RAD, DEG90_RAD, DEG90_RAD, 0, 0, 0};
    if (phi_rad != NULL) {
        memcpy(&q0[3], phi_rad, 3 * sizeof(double));
    }
    const uint16_t initial_counts[PLANT_NJOINT] = {12345, 40000, 65000, 3, 30000, 50000};
    if (plant_init(&h->plant, &params, q0, NULL, initial_counts) != 0) {
        return -1;
    }
    sample_encoders(h); /* what app_init() reads */
    h->app = app_instance();
    if (!app_init(h->app, rate_hz, 0, 0, 0, NULL)) {
        return -1;
    }
    if (tell_phi) {
        const float pose[3] = {0.0f, 0.0f, 0.0f};
        const float phi[3] = {(float)q0[3], (float)q0[4], (float)q0[5]};
        ctl_init(&h->app->ctl, &h->app->config, h->app->in.counts, pose, phi);
    }
    h->period_s = 1.0 / (double)rate_hz;
    h->heartbeat_ticks = 20u;
    proto_parser_init(&h->parser);
    return 0;
}

int app_plant_tick(struct app_plant *h)
{
    if (h->heartbeat_ticks != 0u && h->session_id != 0u &&
        h->ticks % h->heartbeat_ticks == h->heartbeat_ticks - 1u) {
        (void)app_plant_send(h, PROTO_HEARTBEAT, NULL, 0);
    }
    sample_encoders(h);
    /* The periodic tick, unless the board stopped it (a HIL run: samples drive its steps). */
    if (!fake_hal.tick_stopped) {
        app_control_tick(h->app);
    }
    h->drivers_enabled = fake_hal.drivers_enabled;
    for (unsigned k = 0; k < 6u; k++) {
        h->duty[k] = k < HAL_NMOTOR && fake_hal.drivers_enabled ? (double)fake_hal.duty[k] : 0.0;
    }
    const int r = plant_step(&h->plant, h->duty, h->period_s);
    app_poll(h->app);
    drain(h);
    h->ticks++;
    return r;
}

void app_plant_poll(struct app_plant *h)
{
    app_poll(h->app);
    drain(h);
}

int app_plant_run(struct app_plant *h, uint32_t n)
{
    for (uint32_t i = 0; i < n; i++) {
        if (app_plant_tick(h) != 0) {
            return -1;
        }
    }
    return 0;
}

void app_plant_send_raw(struct app_plant *h, const uint8_t *bytes, size_t n)
{
    (void)h;
    fake_hal_receive(bytes, n);
}

void app_plant_send_ref(struct app_plant *h, uint8_t type, const struct proto_session_ref *ref,
                        const uint8_t *payload, size_t len)
{
    h->last_wire_n = proto_encode_session(type, h->frame_seq++, ref, payload, len, h->last_wire);
    fake_hal_receive(h->last_wire, h->last_wire_n);
}

uint32_t app_plant_send(struct app_plant *h, uint8_t type, const uint8_t *payload, size_t len)
{
    if (proto_session_prefix_len(type) == 0u) {
        h->last_wire_n = proto_encode(type, h->frame_seq++, payload, len, h->last_wire);
        fake_hal_receive(h->last_wire, h->last_wire_n);
        return 0u;
    }
    const uint32_t seq = type == PROTO_HIL_SAMPLE ? 0u : ++h->cmd_seq;
    const struct proto_session_ref ref = {h->session_id, seq};
    app_plant_send_ref(h, type, &ref, payload, len);
    return seq;
}

uint32_t app_plant_command(struct app_plant *h, uint8_t kind, const float velocity[3])
{
    struct proto_command c;
    memset(&c, 0, sizeof(c));
    c.kind = kind;
    if (velocity != NULL) {
        memcpy(c.velocity, velocity, sizeof(c.velocity));
    }
    uint8_t payload[PROTO_PAYLOAD_MAX];
    return app_plant_send(h, PROTO_COMMAND, payload, proto_pack_command(&c, payload));
}

uint32_t app_plant_open_session(struct app_plant *h, uint16_t timeout_ms)
{
    const uint32_t nonce = 0xC0DE0000u + h->sessions_n + h->ticks;
    const struct proto_open_session m = {nonce, timeout_ms};
    uint8_t payload[PROTO_PAYLOAD_MAX];
    (void)app_plant_send(h, PROTO_OPEN_SESSION, payload, proto_pack_open_session(&m, payload));
    const uint32_t before = h->sessions_n;
    app_poll(h->app);
    drain(h);
    if (h->sessions_n == before || h->session.host_nonce != nonce) {
        return 0u;
    }
    h->session_id = h->session.session_id;
    h->cmd_seq = 0u;
    return h->session_id;
}

bool app_plant_ack(const struct app_plant *h, uint8_t type, uint32_t cmd_seq, struct proto_ack *ack)
{
    const uint32_t kept = h->acks_n < APP_PLANT_ACKS ? h->acks_n : APP_PLANT_ACKS;
    for (uint32_t back = 1; back <= kept; back++) { /* the newest first */
        const struct proto_ack *a = &h->acks[(h->acks_n - back) % APP_PLANT_ACKS];
        if (a->type == type && a->cmd_seq == cmd_seq) {
            *ack = *a;
            return true;
        }
    }
    return false;
}

void app_plant_speed(const struct app_plant *h, double *speed_m_s, double *rate_rad_s)
{
    *speed_m_s = hypot(h->plant.nu[0], h->plant.nu[1]);
    *rate_rad_s = fabs(h->plant.nu[2]);
}

void app_plant_position(const struct app_plant *h, double xy_m[2])
{
    xy_m[0] = h->plant.q[0];
    xy_m[1] = h->plant.q[1];
}

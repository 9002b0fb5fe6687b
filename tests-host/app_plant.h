/*
 * The firmware application (hal/app.c) on the fake board (tests-host/
 * fake_hal) in closed loop with the simulated robot (tests-host/plant), for
 * tests and fuzz targets that need the application itself to move a robot.
 *
 * One call, app_plant_tick(), is one control period, in the board's order:
 *   the plant's encoders -> the fake board's sample -> app_control_tick()
 *   -> the duties the board drives (zero while the drivers are off) held on
 *   the plant for the period -> one main-loop pass, app_poll().
 * Frames go in with app_plant_send() and friends, which put the session
 * reference (docs/protocol.md) on the frames that need one; what the board
 * sends is parsed after every pass (ACKs, SESSION answers, telemetry), and
 * both link buffers are drained so that any number of periods fit.
 *
 * The plant is the firmware's own robot (app_config_default()'s parameters,
 * the full model), at rest at the origin. One harness at a time: the
 * application and the fake board are single instances.
 */
#ifndef OMNICASTER_APP_PLANT_H
#define OMNICASTER_APP_PLANT_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "app.h"
#include "plant.h"
#include "protocol.h"

/**
 * The plant's integration substep: 4 classical RK4 substeps a millisecond,
 * stable for the motors' electrical pole (R / L = 5400 1/s: h R / L = 1.4,
 * RK4's limit is 2.8), and 2.5 times faster than the simulator's 0.1 ms.
 */
#define APP_PLANT_SUBSTEP_S 2.5e-4

/** ACKs kept for app_plant_ack(), the latest ones. */
#define APP_PLANT_ACKS 256u

struct app_plant {
    struct app *app;    /**< app_instance() */
    struct plant plant; /**< the robot */
    double period_s;
    uint32_t ticks; /**< periods run */
    /* The host's side of the link. */
    uint32_t session_id; /**< 0: none open */
    uint32_t cmd_seq;    /**< the last sent in the session */
    uint8_t frame_seq;
    uint16_t heartbeat_ticks;   /**< app_plant_tick() sends a heartbeat every this many, 0: never */
    struct proto_parser parser; /**< of the board's output */
    struct proto_ack acks[APP_PLANT_ACKS]; /**< ring of the ACKs received */
    uint32_t acks_n;                       /**< received in all */
    struct proto_session session;          /**< the last SESSION received */
    uint32_t sessions_n;
    struct proto_telemetry telemetry; /**< the last TELEMETRY received */
    struct proto_status status;       /**< the last STATUS received */
    uint32_t status_n;
    uint32_t received[8]; /**< frames received by type: PROTO_ACK + i, i < 8 */
    /* The last frame sent, as it went on the line (a replay's bytes). */
    uint8_t last_wire[PROTO_WIRE_MAX];
    size_t last_wire_n;
    /* What the plant was given in the last period. */
    double duty[6];
    bool drivers_enabled;
};

/**
 * Power on: the fake board reset, the plant at rest at the origin with the
 * steering angles @p phi_rad (NULL: 90 degrees each, trailing for +y), the
 * application initialised at @p rate_hz as app_main() does (steering unknown:
 * it must home). With @p tell_phi the controller is restarted knowing the
 * angles (a test's shortcut past homing: ctl_init() as at HIL_START).
 * Heartbeats every 20 ticks (20 ms at 1 kHz), as a host sends them.
 * @return 0, or -1 if the plant or the application refused its parameters.
 */
int app_plant_init(struct app_plant *h, uint32_t rate_hz, const double phi_rad[3], bool tell_phi);

/** One control period (see above). @return 0, or -1 if the plant failed. */
int app_plant_tick(struct app_plant *h);

/** One more main-loop pass within the period (frames sent since are handled), its output parsed. */
void app_plant_poll(struct app_plant *h);

/** @p n periods. @return 0 or -1 (the first failure). */
int app_plant_run(struct app_plant *h, uint32_t n);

/** Bytes on the board's receive line, as they are (noise, cut or hand-made frames). */
void app_plant_send_raw(struct app_plant *h, const uint8_t *bytes, size_t n);

/**
 * A frame of @p type; a type that needs a session gets the open session's id
 * and the next cmd_seq in front of @p payload. @return its cmd_seq (0 for a
 * frame without a reference).
 */
uint32_t app_plant_send(struct app_plant *h, uint8_t type, const uint8_t *payload, size_t len);

/** A frame with the reference @p ref as given (stale, foreign, replayed ones). */
void app_plant_send_ref(struct app_plant *h, uint8_t type, const struct proto_session_ref *ref,
                        const uint8_t *payload, size_t len);

/** A COMMAND of @p kind; @p velocity (m/s, m/s, rad/s) or NULL. @return its cmd_seq. */
uint32_t app_plant_command(struct app_plant *h, uint8_t kind, const float velocity[3]);

/**
 * OPEN_SESSION with @p timeout_ms (0: the default), and one main-loop pass to
 * answer it. @return the new session id (the harness's from now on), 0 if the
 * board did not answer with one.
 */
uint32_t app_plant_open_session(struct app_plant *h, uint16_t timeout_ms);

/**
 * The ACK of the frame of @p type sent with @p cmd_seq, among the last
 * APP_PLANT_ACKS. @return true with it in @p ack.
 */
bool app_plant_ack(const struct app_plant *h, uint8_t type, uint32_t cmd_seq,
                   struct proto_ack *ack);

/** The robot's body speed now: |(vx, vy)| in m/s, and |w| in rad/s. */
void app_plant_speed(const struct app_plant *h, double *speed_m_s, double *rate_rad_s);

/** The platform's position now (X, Y m). */
void app_plant_position(const struct app_plant *h, double xy_m[2]);

#endif /* OMNICASTER_APP_PLANT_H */

#include "replay.h"

#include <stdio.h>
#include <string.h>

#include "app_config.h"
#include "cli.h"
#include "hil.h"
#include "oclog.h"

/* The element names of the compared float arrays. */
static const char *const motors[] = {"drive1", "steer1", "drive2", "steer2"};
static const char *const pose[] = {"x", "y", "beta"};
static const char *const body[] = {"vx", "vy", "w"};
static const char *const casters[] = {"caster1", "caster2", "caster3"};
static const char *const wrench[] = {"fx", "fy", "mz"};
static const char *const whole[] = {"value"};

/*
 * The first output of @p host that differs from the logged @p logged, bit
 * for bit: its field's name, or NULL when none does; @p detail gets the
 * element (motor, joint, axis), both values and host minus logged.
 */
static const char *first_difference(const struct ctl_outputs *logged,
                                    const struct ctl_outputs *host, char *detail, size_t size)
{
    static const struct {
        const char *name;
        size_t offset;
        unsigned n;
        const char *const *elements;
    } floats[] = {
        {"duty", offsetof(struct ctl_outputs, duty), 4u, motors},
        {"pose_est", offsetof(struct ctl_outputs, telemetry.pose_est), 3u, pose},
        {"pose_des", offsetof(struct ctl_outputs, telemetry.pose_des), 3u, pose},
        {"nu_est", offsetof(struct ctl_outputs, telemetry.nu_est), 3u, body},
        {"phi_rad", offsetof(struct ctl_outputs, telemetry.phi_rad), 3u, casters},
        {"residual_m_s", offsetof(struct ctl_outputs, telemetry.residual_m_s), 1u, whole},
        {"force", offsetof(struct ctl_outputs, telemetry.force), 3u, wrench},
        {"torque_nm", offsetof(struct ctl_outputs, telemetry.torque_nm), 4u, motors},
        {"limit_scale", offsetof(struct ctl_outputs, telemetry.limit_scale), 1u, whole},
    };
    static const struct {
        const char *name;
        size_t offset;
        size_t size;
    } words[] = {
        {"command_status", offsetof(struct ctl_outputs, command_status), 1u},
        {"status", offsetof(struct ctl_outputs, status), 4u},
        {"faults", offsetof(struct ctl_outputs, faults), 4u},
    };
    for (size_t i = 0; i < sizeof(floats) / sizeof(floats[0]); i++) {
        for (unsigned k = 0; k < floats[i].n; k++) {
            const size_t at = floats[i].offset + k * sizeof(float);
            if (memcmp((const char *)logged + at, (const char *)host + at, sizeof(float)) == 0) {
                continue;
            }
            float a, b;
            memcpy(&a, (const char *)logged + at, sizeof(a));
            memcpy(&b, (const char *)host + at, sizeof(b));
            snprintf(detail, size, "element=%s logged=%.9g host=%.9g difference=%.3g",
                     floats[i].elements[k], (double)a, (double)b, (double)b - (double)a);
            return floats[i].name;
        }
        if (i == 0u) {
            /* The step's own words after its duties, as the firmware orders them. */
            if (logged->mode != host->mode) {
                snprintf(detail, size, "logged=%s host=%s", cli_mode_name(logged->mode),
                         cli_mode_name(host->mode));
                return "mode";
            }
            for (size_t w = 0; w < sizeof(words) / sizeof(words[0]); w++) {
                uint32_t a = 0, b = 0;
                memcpy(&a, (const char *)logged + words[w].offset, words[w].size);
                memcpy(&b, (const char *)host + words[w].offset, words[w].size);
                if (a != b) {
                    snprintf(detail, size, "logged=0x%x host=0x%x", (unsigned)a, (unsigned)b);
                    return words[w].name;
                }
            }
        }
    }
    return NULL;
}

int replay_file(const char *path, struct replay_result *r)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        memset(r, 0, sizeof(*r));
        r->first_mismatch_step = -1;
        snprintf(r->problem, sizeof(r->problem), "%s: cannot open", path);
        return -1;
    }
    const int status = replay_stream(f, path, r);
    fclose(f);
    return status;
}

int replay_stream(FILE *f, const char *path, struct replay_result *r)
{
    memset(r, 0, sizeof(*r));
    r->first_mismatch_step = -1;
    struct oclog_header h;
    char err[160];
    if (oclog_read_header(f, &h, err, sizeof(err)) != 0) {
        snprintf(r->problem, sizeof(r->problem), "%s: %s", path, err);
        return -1;
    }
    static struct ctl_config config;
    uint32_t hash = 0;
    if (!app_config_default(&config, &hash) || hash != h.param_hash) {
        snprintf(r->problem, sizeof(r->problem),
                 "%s: byte 12: logged with parameter tables %08x, the host has %08x", path,
                 (unsigned)h.param_hash, (unsigned)hash);
        return -1;
    }
    const float dt_s = 1.0f / (float)h.control_rate_hz;
    static struct ctl ctl;
    static struct oclog_record rec;
    int status = 0;
    bool restart = false;
    uint16_t restart_counts[6] = {0, 0, 0, 0, 0, 0};
    for (;;) {
        const int got = oclog_read_record(f, &rec, err, sizeof(err));
        if (got == 0) {
            break;
        }
        if (got < 0) {
            r->truncated = got == -1;
            r->damaged = got == -2;
            snprintf(r->problem, sizeof(r->problem), "%s: %s", path, err);
            status = 1;
            break;
        }
        if (rec.type == OCLOG_RECORD_FRAME) {
            r->frames++;
            continue;
        }
        if (rec.type == OCLOG_RECORD_BOOT) {
            /* The board reset: its app_init() started the controller anew from these counts. */
            for (unsigned k = 0; k < 6u; k++) {
                restart_counts[k] = (uint16_t)(rec.body[2u * k] | rec.body[2u * k + 1u] << 8);
            }
            restart = true;
            r->boots++;
            continue;
        }
        struct oclog_step st;
        if (!oclog_decode_step(&rec, &st)) {
            r->damaged = true;
            snprintf(r->problem, sizeof(r->problem), "%s: byte %ld: step record of %u bytes", path,
                     rec.offset, (unsigned)rec.len);
            status = 1;
            break;
        }
        struct ctl_inputs in;
        memcpy(in.counts, st.sample.counts, sizeof(in.counts));
        in.index_flags = st.sample.index_flags;
        in.flags = st.output.input_flags;
        memcpy(in.index_counts, st.sample.index_counts, sizeof(in.index_counts));
        const struct proto_applied_command *c = &st.output.command;
        in.command.seq = c->seq;
        in.command.kind = c->kind;
        in.command.trajectory = c->trajectory;
        in.command.semi_x_m = c->semi_x_m;
        in.command.semi_y_m = c->semi_y_m;
        in.command.period_s = c->period_s;
        memcpy(in.command.velocity, c->velocity, sizeof(in.command.velocity));
        if (restart) {
            ctl_init(&ctl, &config, restart_counts, h.pose, NULL);
            restart = false;
        } else if (r->steps == 0) {
            /* As the board did at its first sample. */
            ctl_init(&ctl, &config, in.counts, h.pose, h.phi_known != 0u ? h.phi_rad : NULL);
        }
        struct ctl_outputs host, logged;
        ctl_step(&ctl, &in, dt_s, &host);
        ctl_telemetry(&ctl, &host.telemetry);
        hil_output_to_ctl(&st.output, &logged);
        char detail[sizeof(r->first_detail)];
        const char *field = first_difference(&logged, &host, detail, sizeof(detail));
        if (field != NULL) {
            if (r->mismatches == 0) {
                r->first_mismatch_step = (long)st.sample.step;
                snprintf(r->first_field, sizeof(r->first_field), "%s", field);
                memcpy(r->first_detail, detail, sizeof(detail));
            }
            r->mismatches++;
        }
        r->steps++;
    }
    return status;
}

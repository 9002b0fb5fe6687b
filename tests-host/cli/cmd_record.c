/*
 * omnicaster record --device DEV [--baud N] --out LOG [--duration S]
 * A board's stream (telemetry, status, acks, fault reports) into a .oclog of
 * frame records, until the device closes, the time is up, or (without
 * --duration) it has been silent for 5 s.
 */
#include <stdio.h>
#include <string.h>

#include <time.h>

#include "app_config.h"
#include "cli.h"
#include "hil.h"

int cmd_record(int argc, char **argv)
{
    const char *out_path = NULL;
    struct hil_target target;
    hil_target_default(&target);
    float duration_s = 0.0f;
    for (int i = 0; i < argc; i += 2) {
        const char *o = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (v == NULL) {
            cli_error("record: option '%.64s' needs a value", o);
            return CLI_BAD_INPUT;
        }
        const int taken = hil_target_option(&target, "record", o, v, false);
        if (taken < 0) {
            return CLI_BAD_INPUT;
        }
        if (taken > 0) {
            continue;
        } else if (strcmp(o, "--out") == 0) {
            out_path = v;
        } else if (strcmp(o, "--duration") == 0) {
            if (!cli_parse_number(v, &duration_s) || duration_s <= 0.0f || duration_s > 86400.0f) {
                cli_error("record: --duration takes seconds in (0, 86400]: '%.32s'", v);
                return CLI_BAD_INPUT;
            }
        } else {
            cli_error("record: unknown option '%.64s' (omnicaster record --help)", o);
            return CLI_BAD_INPUT;
        }
    }
    if (target.device == NULL || out_path == NULL) {
        cli_error("record: --device and --out are needed");
        return CLI_BAD_INPUT;
    }
    static struct hil_link link;
    if (hil_target_open(&target, "record", false, &link) != 0) {
        return CLI_BAD_INPUT;
    }
    FILE *log = fopen(out_path, "wb");
    if (log == NULL) {
        hil_link_close(&link);
        cli_error("record: %s: cannot write", out_path);
        return CLI_BAD_INPUT;
    }
    /* A stream has no controller start: the header says so (board 0, no steps). */
    struct oclog_header h;
    memset(&h, 0, sizeof(h));
    h.control_rate_hz = 1000u;
    static struct ctl_config config;
    (void)app_config_default(&config, &h.param_hash);
    link.record = log;
    link.timeout_ms = 200;
    int status = oclog_write_header(log, &h) ? CLI_OK : CLI_BAD_INPUT;
    struct timespec t0, now;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    double last_frame_s = 0.0;
    uint32_t frames = 0;
    while (status == CLI_OK && !link.closed && !link.record_failed) {
        struct proto_frame f;
        /* A type the board never sends: every frame is recorded in passing. */
        (void)hil_link_wait(&link, 0x7F, &f);
        clock_gettime(CLOCK_MONOTONIC, &now);
        const double t =
            (double)(now.tv_sec - t0.tv_sec) + 1e-9 * (double)(now.tv_nsec - t0.tv_nsec);
        if (link.parser.stats.frames != frames) {
            frames = link.parser.stats.frames;
            last_frame_s = t;
        }
        if (duration_s > 0.0f ? t >= (double)duration_s : t - last_frame_s > 5.0) {
            break;
        }
    }
    hil_link_close(&link);
    const bool log_failed = ferror(log) != 0 || link.record_failed;
    if (fclose(log) != 0 || log_failed) {
        cli_error("record: %s: write failed", out_path);
        return CLI_BAD_INPUT;
    }
    printf("record: frames=%u rx_crc_errors=%u rx_bad_frames=%u out=%s\n",
           (unsigned)link.parser.stats.frames, (unsigned)link.parser.stats.crc_errors,
           (unsigned)link.parser.stats.bad_frames, out_path);
    return status;
}

/*
 * omnicaster hil: its options and usage text are in commands.c.
 * The simulated robot against the firmware: QEMU's netduinoplus2 board or a
 * real board in its hardware-in-the-loop mode, in lockstep over the link
 * (docs/pil.md); or the F407 image itself in the register-level emulator,
 * on its own encoder timers, PWM and pins (hil_emu.h, docs/f407emu.md).
 * Every step goes to LOG (.oclog, docs/log-format.md). The run opens a
 * session (docs/protocol.md) with the board's default command timeout, or
 * --command-timeout-ms (20..1000); with --host-latency-ms L the default is
 * 2 L + 50 ms (at most 1000): the first frame after the session's open comes
 * a latency after it, and the board's link timer runs from the open.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cli.h"
#include "hil.h"
#include "hil_emu.h"
#include "sim.h"

static int usage_error(const char *what)
{
    cli_error("hil: %s (omnicaster hil --help)", what);
    return CLI_BAD_INPUT;
}

static bool parse_seconds(const char *v, float lo, float hi, float *out)
{
    return cli_parse_number(v, out) && *out >= lo && *out <= hi;
}

int cmd_hil(int argc, char **argv)
{
    struct sim_options opt;
    sim_options_default(&opt);
    const char *out_path = NULL, *csv_path = NULL;
    struct hil_target target;
    hil_target_default(&target);
    bool icount = true, have_trajectory = false, have_path = false, home_given = false;
    bool samples = false;      /* --emulate in HIL mode: HIL_START and samples over USART3 */
    uint32_t race_insns = 40u; /* estop-race: instructions into hal_motors_write */
    long enable_hold_us = -1;  /* the driver board's monostable; -1: the model's 1.5 ms */
    const char *emulate_elf = NULL, *profile_path = NULL;
    uint32_t lsi_hz = 0;
    unsigned long host_latency_ms = 0;
    unsigned long command_timeout_ms = 0;
    enum hil_emu_inject board_inject = HIL_EMU_INJECT_NONE;
    double board_inject_at_s = 0.0;
    struct hil_run run;
    memset(&run, 0, sizeof(run));
    for (int i = 0; i < argc; i += 2) {
        const char *o = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (v == NULL) {
            cli_error("hil: option '%.64s' needs a value", o);
            return CLI_BAD_INPUT;
        }
        const int taken = hil_target_option(&target, "hil", o, v, true);
        if (taken < 0) {
            return CLI_BAD_INPUT;
        }
        if (taken > 0) {
            continue;
        } else if (strcmp(o, "--trajectory") == 0) {
            if (strcmp(v, "circle") != 0 && strcmp(v, "ellipse") != 0) {
                return usage_error("--trajectory takes circle or ellipse");
            }
            opt.trajectory = strcmp(v, "circle") == 0 ? TRAJECTORY_CIRCLE : TRAJECTORY_ELLIPSE;
            have_trajectory = true;
            have_path = true;
        } else if (strcmp(o, "--duration") == 0) {
            if (!parse_seconds(v, 0.001f, 3600.0f, &opt.duration_s)) {
                return usage_error("--duration takes seconds in (0, 3600]");
            }
        } else if (strcmp(o, "--period") == 0) {
            if (!parse_seconds(v, 1.0f, 3600.0f, &opt.period_s)) {
                return usage_error("--period takes 1 to 3600 s");
            }
        } else if (strcmp(o, "--velocity") == 0) {
            if (!cli_parse_list(v, opt.velocity, 3)) {
                return usage_error("--velocity takes VX,VY,W (m/s, m/s, rad/s)");
            }
            opt.velocity_mode = true;
            have_trajectory = true;
        } else if (strcmp(o, "--initial-phi") == 0) {
            float deg[3];
            if (!cli_parse_initial_phi(v, deg)) {
                return usage_error(
                    "--initial-phi takes three angles in degrees, D1,D2,D3, each in [-360, 360]");
            }
            for (int k = 0; k < 3; k++) {
                opt.initial_phi_rad[k] = (double)deg[k] * 0.017453292519943295;
            }
            opt.have_initial_phi = true;
        } else if (strcmp(o, "--home") == 0) {
            if (strcmp(v, "yes") != 0 && strcmp(v, "no") != 0) {
                return usage_error("--home takes yes or no");
            }
            opt.home = strcmp(v, "yes") == 0;
            home_given = true;
        } else if (strcmp(o, "--stop-at") == 0) {
            if (!parse_seconds(v, 0.001f, 3600.0f, &opt.stop_at_s)) {
                return usage_error("--stop-at takes seconds in (0, 3600]");
            }
        } else if (strcmp(o, "--inject") == 0) {
            if (opt.inject != SIM_INJECT_NONE || board_inject != HIL_EMU_INJECT_NONE) {
                return usage_error("--inject is given once");
            }
            if (!hil_emu_parse_inject(v, &board_inject, &board_inject_at_s) &&
                !sim_parse_inject(v, &opt)) {
                return usage_error("--inject takes KIND@SECONDS (" SIM_INJECT_KINDS
                                   "; with --emulate also "
                                   "estop-pulse, estop-race, tick-stall, hse-fail, rx-flood, "
                                   "rx-stall, halt)");
            }
        } else if (strcmp(o, "--race-insn") == 0 || strcmp(o, "--enable-hold-us") == 0) {
            char *end = NULL;
            const unsigned long n = strtoul(v, &end, 10);
            if (end == v || *end != '\0' || n > 100000ul) {
                return usage_error("--race-insn and --enable-hold-us take 0 to 100000");
            }
            if (strcmp(o, "--race-insn") == 0) {
                race_insns = (uint32_t)n;
            } else {
                enable_hold_us = (long)n;
            }
        } else if (strcmp(o, "--samples") == 0) {
            if (strcmp(v, "yes") != 0 && strcmp(v, "no") != 0) {
                return usage_error("--samples takes yes or no");
            }
            samples = strcmp(v, "yes") == 0;
        } else if (strcmp(o, "--emulate") == 0) {
            emulate_elf = v;
        } else if (strcmp(o, "--profile") == 0) {
            profile_path = v;
        } else if (strcmp(o, "--lsi-hz") == 0) {
            if (!hil_emu_parse_lsi_hz(v, &lsi_hz)) {
                return usage_error(HIL_EMU_LSI_HZ_USAGE);
            }
        } else if (strcmp(o, "--host-latency-ms") == 0) {
            char *end = NULL;
            host_latency_ms = strtoul(v, &end, 10);
            if (end == v || *end != '\0' || host_latency_ms > 5000ul) {
                return usage_error("--host-latency-ms takes 0 to 5000 ms");
            }
        } else if (strcmp(o, "--command-timeout-ms") == 0) {
            char *end = NULL;
            command_timeout_ms = strtoul(v, &end, 10);
            if (end == v || *end != '\0' || command_timeout_ms < PROTO_COMMAND_TIMEOUT_MIN_MS ||
                command_timeout_ms > PROTO_COMMAND_TIMEOUT_MAX_MS) {
                return usage_error("--command-timeout-ms takes 20 to 1000 ms");
            }
        } else if (strcmp(o, "--icount") == 0) {
            if (strcmp(v, "yes") != 0 && strcmp(v, "no") != 0) {
                return usage_error("--icount takes yes or no");
            }
            icount = strcmp(v, "yes") == 0;
        } else if (strcmp(o, "--plant") == 0) {
            if (!simplant_parse_kind(v, &opt.plant_kind)) {
                return usage_error("--plant takes exact or mujoco");
            }
        } else if (strcmp(o, "--csv") == 0) {
            csv_path = v;
        } else if (strcmp(o, "--out") == 0) {
            out_path = v;
        } else {
            cli_error("hil: unknown option '%.64s' (omnicaster hil --help)", o);
            return CLI_BAD_INPUT;
        }
    }
    if (have_path && opt.velocity_mode) {
        return usage_error("give --trajectory or --velocity, not both");
    }
    const int boards = (target.qemu_elf != NULL) + (target.device != NULL) + (emulate_elf != NULL);
    if (boards != 1) {
        return usage_error("give exactly one of --qemu, --emulate and --device");
    }
    if (emulate_elf == NULL && (board_inject != HIL_EMU_INJECT_NONE || lsi_hz != 0u ||
                                host_latency_ms != 0ul || profile_path != NULL)) {
        return usage_error(
            "board injections, --lsi-hz, --host-latency-ms and --profile need --emulate");
    }
    if (samples && (emulate_elf == NULL || board_inject != HIL_EMU_INJECT_NONE)) {
        return usage_error("--samples yes needs --emulate and no board injection");
    }
    if (emulate_elf != NULL && !samples) {
        /* The image starts as on a robot: steering angles unknown, so it homes. */
        if (home_given && !opt.home) {
            return usage_error("--emulate always homes first (the image starts with its "
                               "steering angles unknown): drop --home no");
        }
        if (opt.inject == SIM_INJECT_NAN) {
            return usage_error("--inject nan needs HIL samples (--qemu or --device)");
        }
        opt.home = true;
        if (!opt.have_initial_phi) {
            for (int k = 0; k < 3; k++) {
                opt.initial_phi_rad[k] = 0.5 * 3.141592653589793; /* the paper's 90 deg */
            }
            opt.have_initial_phi = true;
        }
    }
    if (!have_trajectory || out_path == NULL) {
        return usage_error("--trajectory (or --velocity) and --out are needed");
    }
    FILE *log = fopen(out_path, "wb");
    if (log == NULL) {
        cli_error("hil: %s: cannot write", out_path);
        return CLI_BAD_INPUT;
    }
    FILE *csv = NULL;
    if (csv_path != NULL && (csv = fopen(csv_path, "w")) == NULL) {
        fclose(log);
        cli_error("hil: %s: cannot write", csv_path);
        return CLI_BAD_INPUT;
    }
    static struct hil_link link;
    static struct hil_emu emu;
    const int opened = emulate_elf != NULL
                           ? hil_link_open_emulate(&link, &emu, emulate_elf, lsi_hz, board_inject,
                                                   board_inject_at_s, samples ? NULL : log)
                           : hil_target_open(&target, "hil", icount, &link);
    if (opened != 0 && emulate_elf != NULL) {
        cli_error("hil: %s", link.error);
    }
    if (opened != 0) {
        fclose(log);
        if (csv != NULL) {
            fclose(csv);
        }
        return CLI_BAD_INPUT;
    }
    run.link = &link;
    run.log = log;
    if (command_timeout_ms == 0ul && host_latency_ms > 0ul) {
        const unsigned long t = 2ul * host_latency_ms + 50ul;
        command_timeout_ms = t < PROTO_COMMAND_TIMEOUT_MAX_MS ? t : PROTO_COMMAND_TIMEOUT_MAX_MS;
    }
    run.command_timeout_ms = (uint16_t)command_timeout_ms;
    int status = CLI_OK;
    struct sim_result res;
    memset(&res, 0, sizeof(res));
    if (hil_run_connect(&run) != 0) {
        cli_error("hil: %s", link.error);
        status = CLI_BAD_INPUT;
    } else {
        opt.rate_hz = (float)run.info.control_rate_hz;
        opt.progress = isatty(STDERR_FILENO) != 0; /* quiet into a file or a pipe */
        opt.csv = csv;
        /* The emulated board's own pins, or HIL samples (QEMU, a device, or the
         * emulated board with --samples yes, its pins watched). */
        const bool pins = emulate_elf != NULL && !samples;
        emu.samples = samples;
        emu.race_insns = race_insns;
        if (emu.emu != NULL && enable_hold_us >= 0) {
            f407emu_set_enable_hold(emu.emu, (uint64_t)enable_hold_us * 1000000ull);
        }
        opt.remote_start = pins ? hil_emu_remote_start : hil_remote_start;
        opt.remote_step = pins ? hil_emu_remote_step : hil_remote_step;
        opt.remote_ctx = &run;
        emu.host_latency_ms = (uint32_t)host_latency_ms;
        opt.remote_latency_s = 1e-3f * (float)host_latency_ms;
        if (profile_path != NULL && !f407emu_profile_start(emu.emu)) {
            cli_error("hil: --profile: out of memory");
            status = CLI_BAD_INPUT;
        }
        if (status != CLI_OK) {
            /* nothing run */
        } else if (sim_run(&opt, &res) != 0) {
            cli_error("hil: the simulation did not start: %s", res.plant_error);
            status = CLI_BAD_INPUT;
        } else if (res.remote_failed) {
            cli_error("hil: step %u: %s", (unsigned)run.step, link.error);
            status = CLI_BAD_INPUT;
        } else if (res.homing_failed) {
            cli_error("hil: step %ld: the board did not home (mode %s)", res.steps,
                      cli_mode_name((unsigned)res.final_mode));
            status = CLI_BAD_INPUT;
        }
    }
    if (status == CLI_OK && profile_path != NULL && !f407emu_profile_write(emu.emu, profile_path)) {
        cli_error("hil: %s: cannot write the profile", profile_path);
        status = CLI_BAD_INPUT;
    }
    struct hil_emu_events events = emu.events;
    struct proto_fault_report report;
    memset(&report, 0, sizeof(report));
    if (link.have_fault_report) {
        report = link.fault_report;
    }
    struct f407emu_stats emu_stats;
    memset(&emu_stats, 0, sizeof(emu_stats));
    if (emu.emu != NULL) {
        f407emu_stats(emu.emu, &emu_stats);
    }
    const double emu_mean = emu.insns_n > 0u ? emu.insns_sum / (double)emu.insns_n : 0.0;
    const uint32_t emu_max = emu.insns_max;
    const uint64_t emu_gap_ps = emu.edge_gap_max_ps;
    const uint32_t refused = link.acks_refused;
    hil_link_close(&link);
    if (status == CLI_OK && refused > 0u) {
        /* Each refusal is on a line of its own above ("refused: ..."). */
        cli_error("hil: the board refused %u frame(s)", (unsigned)refused);
        status = CLI_BAD_INPUT;
    }
    /* A write error shows at the latest when the buffers go out. */
    const bool log_failed = ferror(log) != 0;
    if ((fclose(log) != 0 || log_failed) && status == CLI_OK) {
        cli_error("hil: %s: write failed", out_path);
        status = CLI_BAD_INPUT;
    }
    if (csv != NULL) {
        const bool csv_failed = ferror(csv) != 0;
        if ((fclose(csv) != 0 || csv_failed) && status == CLI_OK) {
            cli_error("hil: %s: write failed", csv_path);
            status = CLI_BAD_INPUT;
        }
    }
    if (status != CLI_OK) {
        return status;
    }
    char extra[600];
    if (samples) {
        /* HIL mode on the emulated board: what its power stage did meanwhile. */
        snprintf(extra, sizeof(extra),
                 " board=f407-emu-samples hil_pin_checks=%u hil_enable_edges=%u hil_enable_on=%u "
                 "hil_compare_on=%u resets=%u",
                 (unsigned)emu.pins.checks, (unsigned)emu.pins.edges, (unsigned)emu.pins.enable_on,
                 (unsigned)emu.pins.compare_on, (unsigned)emu_stats.resets);
    } else if (emulate_elf != NULL) {
        int n =
            snprintf(extra, sizeof(extra),
                     " board=f407-emu isr_insns_max=%u isr_insns_mean=%.0f enable_gap_max_us=%.1f",
                     (unsigned)emu_max, emu_mean, 1e-6 * (double)emu_gap_ps);
        if (board_inject != HIL_EMU_INJECT_NONE) {
            /* What the board did, timed at its pins from the injection. */
            res.fault_name = events.reset_ms >= 0.0
                                 ? "watchdog-reset"
                                 : hil_emu_app_fault_name(events.first_app_fault);
            res.detect_ms = events.reset_ms >= 0.0 ? events.reset_ms : events.detect_ms;
            res.zero_duty_ms = events.motors_on_again_ms < 0.0 ? events.motors_off_ms : -1.0;
            snprintf(
                extra + n, sizeof(extra) - (size_t)n,
                " inject=%s motors_off_ms=%.3f enable_off_ms=%.3f motors_on_again_ms=%.3f "
                "resets=%u "
                "ticks_missing=%u app_faults=0x%05x ctl_faults=%s rx_overruns=%u rx_dropped=%u",
                hil_emu_inject_name(board_inject), events.motors_off_ms, events.enable_off_ms,
                events.motors_on_again_ms, (unsigned)events.resets, (unsigned)events.ticks_missing,
                (unsigned)events.app_faults_end, sim_fault_name(res.faults),
                (unsigned)emu_stats.uart_rx_overruns, (unsigned)emu_stats.uart_rx_dropped);
            n = (int)strlen(extra);
            if (link.have_status && n < (int)sizeof(extra)) {
                /* The firmware's own count, from its last STATUS. */
                n += snprintf(extra + n, sizeof(extra) - (size_t)n, " fw_rx_overruns=%u",
                              (unsigned)link.status.rx_overruns);
            }
            if (report.kind != 0u && n < (int)sizeof(extra)) {
                /* The fault record the board reported after a reset. */
                snprintf(extra + n, sizeof(extra) - (size_t)n,
                         " report_kind=%s report_crashed_boot=%u report_tick_step=%u "
                         "report_tick_mode=%s report_main_stage=%s",
                         cli_record_kind_name(report.kind), (unsigned)report.crashed_boot,
                         (unsigned)report.tick_step, cli_mode_name(report.tick_mode),
                         cli_stage_name(report.main_stage));
            }
        }
    } else {
        const double mean = run.step > 1 ? run.insns_sum / (double)(run.step - 1) : 0.0;
        snprintf(extra, sizeof(extra), " board=%s isr_insns_max=%u isr_insns_mean=%.0f",
                 run.info.board == 2 ? "qemu" : "f407", (unsigned)run.insns_max, mean);
    }
    sim_print_result(&opt, &res, extra);
    return CLI_OK;
}

/*
 * omnicaster info (--qemu ELF | --emulate ELF [--lsi-hz N] [--hse fail] [--stall-tick yes]
 *                 [--pin-resets N] [--clear-fault yes] [--status yes] | --device DEV [--baud N])
 * What a board says about itself (PROTO_INFO), and the fault record while one
 * is kept (PROTO_FAULT_REPORT). On the emulated F407 the chip's clock tree and
 * reset count follow (emu: ...); --stall-tick stalls the first boot's tick
 * until the watchdog resets it, --pin-resets presses the reset button N times
 * with a GET_INFO after each, --clear-fault sends CLEAR_FAULT then asks again
 * before and after one more reset, --status adds each query's app_faults.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "hal.h"
#include "hil.h"
#include "hil_emu.h"

/* The names of the bits set in @p bits (from @p names, bit 0 first), comma
 * separated, into @p out; "none" for no bit, "bitN" for one without a name. */
static const char *bit_names(uint32_t bits, const char *const *names, unsigned n, char *out,
                             size_t size)
{
    size_t used = 0;
    out[0] = '\0';
    for (unsigned b = 0; b < 32u && used < size; b++) {
        if ((bits & (1u << b)) != 0u) {
            char unnamed[8];
            snprintf(unnamed, sizeof(unnamed), "bit%u", b);
            const int w = snprintf(out + used, size - used, "%s%s", used > 0 ? "," : "",
                                   b < n ? names[b] : unnamed);
            used += w > 0 ? (size_t)w : 0u;
        }
    }
    return bits == 0u ? "none" : out;
}

/* HAL_RESET_* and HAL_BOARD_* (hal/hal.h), bit 0 first. */
static const char *const reset_names[] = {"power", "pin", "software", "watchdog", "other"};
static const char *const board_names[] = {"clock-hsi", "clock-no-pll", "tick-rate"};
_Static_assert(HAL_RESET_OTHER == 1u << 4 && HAL_BOARD_TICK_RATE == 1u << 2,
               "the name tables follow hal.h's bits");

/* GET_INFO: its INFO, the FAULT_REPORT that follows while a fault is recorded,
 * the emulated chip's figures (@p emu, NULL on other boards) and, with
 * @p with_status, the next STATUS's application faults. */
static int query(struct hil_link *link, struct hil_emu *emu, bool with_status)
{
    struct proto_frame f;
    struct proto_info in;
    int status = CLI_OK;
    const int timeout_ms = link->timeout_ms;
    link->have_fault_report = false;
    if (hil_link_send(link, PROTO_GET_INFO, NULL, 0) != 0 ||
        hil_link_wait(link, PROTO_INFO, &f) != 0 || !proto_unpack_info(&f, &in)) {
        cli_error("info: %s", link->error);
        status = CLI_BAD_INPUT;
    } else {
        /* The report follows the INFO it answers; give it a moment. */
        link->timeout_ms = 300;
        if (!link->have_fault_report) {
            (void)hil_link_wait(link, PROTO_FAULT_REPORT, &f);
        }
        char resets[96], boards[96];
        printf("info: protocol=%u board=%s control_rate_hz=%u cpu_hz=%u param_hash=%08x "
               "boot_count=%u reset_cause=0x%x reset_cause_names=%s board_faults=0x%x "
               "board_fault_names=%s\n",
               (unsigned)in.protocol_version, in.board == 2 ? "qemu" : "f407",
               (unsigned)in.control_rate_hz, (unsigned)in.cpu_hz, (unsigned)in.param_hash,
               (unsigned)in.boot_count, (unsigned)in.reset_cause,
               bit_names(in.reset_cause, reset_names, 5u, resets, sizeof(resets)),
               (unsigned)in.board_faults,
               bit_names(in.board_faults, board_names, 3u, boards, sizeof(boards)));
        if (link->have_fault_report) {
            const struct proto_fault_report *r = &link->fault_report;
            printf("fault_report: boot_count=%u fault_count=%u exception=%u pc=0x%08x lr=0x%08x "
                   "xpsr=0x%08x cfsr=0x%08x hfsr=0x%08x mmfar=0x%08x bfar=0x%08x kind=%s "
                   "kinds=0x%x crashed_boot=%u tick_step=%u tick_mode=%s main_stage=%s\n",
                   (unsigned)r->boot_count, (unsigned)r->fault_count, (unsigned)r->exception,
                   (unsigned)r->pc, (unsigned)r->lr, (unsigned)r->xpsr, (unsigned)r->cfsr,
                   (unsigned)r->hfsr, (unsigned)r->mmfar, (unsigned)r->bfar,
                   cli_record_kind_name(r->kind), (unsigned)r->kinds, (unsigned)r->crashed_boot,
                   (unsigned)r->tick_step, cli_mode_name(r->tick_mode),
                   cli_stage_name(r->main_stage));
        } else {
            printf("fault_report: none\n");
        }
        if (emu != NULL) {
            struct f407emu_stats st;
            f407emu_stats(emu->emu, &st);
            printf("emu: sysclk_hz=%u hclk_hz=%u pclk1_hz=%u pclk2_hz=%u tim_apb1_hz=%u "
                   "tim_apb2_hz=%u usart3_baud=%u resets=%u insns=%llu first_tick_ms=%.3f\n",
                   (unsigned)st.sysclk_hz, (unsigned)st.hclk_hz, (unsigned)st.pclk1_hz,
                   (unsigned)st.pclk2_hz, (unsigned)st.tim_apb1_hz, (unsigned)st.tim_apb2_hz,
                   (unsigned)st.usart3_baud, (unsigned)st.resets, (unsigned long long)st.insns,
                   emu->boot_ms);
        }
    }
    if (status == CLI_OK && with_status) {
        /* STATUS comes once a second: the application's faults as they stand. */
        struct proto_status st;
        link->timeout_ms = 1500;
        if (hil_link_wait(link, PROTO_STATUS, &f) != 0 || !proto_unpack_status(&f, &st)) {
            cli_error("info: no STATUS: %s", link->error);
            status = CLI_BAD_INPUT;
        } else {
            printf("status: app_faults=0x%05x rx_overruns=%u\n", (unsigned)st.app_faults,
                   (unsigned)st.rx_overruns);
        }
    }
    link->timeout_ms = timeout_ms;
    return status;
}

/* The reset button on the emulated board; then its boot, 100 ms of model time. */
static int pin_reset(struct hil_link *link, struct hil_emu *emu)
{
    f407emu_pin_reset(emu->emu);
    const uint64_t until = f407emu_time_ps(emu->emu) + F407EMU_PS_PER_S / 10u;
    if (hil_emu_run(emu, until, false) != 0) {
        cli_error("info: after the reset: %s", emu->error);
        return CLI_BAD_INPUT;
    }
    printf("reset: pin\n");
    (void)link;
    return CLI_OK;
}

int cmd_info(int argc, char **argv)
{
    struct hil_target target;
    hil_target_default(&target);
    const char *emulate_elf = NULL;
    uint32_t lsi_hz = 0;
    bool hse_fail = false, stall_tick = false, clear_fault = false, status_too = false;
    unsigned long pin_resets = 0;
    for (int i = 0; i < argc; i += 2) {
        const char *o = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (v == NULL) {
            cli_error("info: option '%.64s' needs a value", o);
            return CLI_BAD_INPUT;
        }
        const int taken = hil_target_option(&target, "info", o, v, true);
        if (taken < 0) {
            return CLI_BAD_INPUT;
        }
        if (taken > 0) {
            continue;
        }
        if (strcmp(o, "--emulate") == 0) {
            emulate_elf = v;
        } else if (strcmp(o, "--lsi-hz") == 0) {
            if (!hil_emu_parse_lsi_hz(v, &lsi_hz)) {
                cli_error("info: %s", HIL_EMU_LSI_HZ_USAGE);
                return CLI_BAD_INPUT;
            }
        } else if (strcmp(o, "--hse") == 0) {
            if (strcmp(v, "fail") != 0 && strcmp(v, "ok") != 0) {
                cli_error("info: --hse takes ok or fail");
                return CLI_BAD_INPUT;
            }
            hse_fail = strcmp(v, "fail") == 0;
        } else if (strcmp(o, "--pin-resets") == 0) {
            char *end = NULL;
            pin_resets = strtoul(v, &end, 10);
            if (end == v || *end != '\0' || pin_resets > 10ul) {
                cli_error("info: --pin-resets takes 0 to 10");
                return CLI_BAD_INPUT;
            }
        } else if (strcmp(o, "--stall-tick") == 0 || strcmp(o, "--clear-fault") == 0 ||
                   strcmp(o, "--status") == 0) {
            if (strcmp(v, "yes") != 0 && strcmp(v, "no") != 0) {
                cli_error("info: %s takes yes or no", o);
                return CLI_BAD_INPUT;
            }
            const bool yes = strcmp(v, "yes") == 0;
            stall_tick = strcmp(o, "--stall-tick") == 0 ? yes : stall_tick;
            clear_fault = strcmp(o, "--clear-fault") == 0 ? yes : clear_fault;
            status_too = strcmp(o, "--status") == 0 ? yes : status_too;
        } else {
            cli_error("info: unknown option '%.64s' (omnicaster info --help)", o);
            return CLI_BAD_INPUT;
        }
    }
    if (emulate_elf != NULL && (target.qemu_elf != NULL || target.device != NULL)) {
        cli_error("info: give exactly one of --qemu, --emulate and --device");
        return CLI_BAD_INPUT;
    }
    if (emulate_elf == NULL && (lsi_hz != 0u || hse_fail || stall_tick || clear_fault ||
                                pin_resets != 0ul || status_too)) {
        cli_error("info: --lsi-hz, --hse, --stall-tick, --pin-resets, --clear-fault and --status "
                  "need --emulate");
        return CLI_BAD_INPUT;
    }
    static struct hil_link link;
    static struct hil_emu emu;
    if (emulate_elf != NULL) {
        if (hil_link_open_emulate(&link, &emu, emulate_elf, lsi_hz,
                                  hse_fail ? HIL_EMU_INJECT_HSE_FAIL : HIL_EMU_INJECT_NONE, 0.0,
                                  NULL) != 0) {
            cli_error("info: %s", link.error);
            hil_link_close(&link);
            return CLI_BAD_INPUT;
        }
    } else if (hil_target_open(&target, "info", false, &link) != 0) {
        return CLI_BAD_INPUT;
    }
    if (stall_tick) {
        /* The control interrupt is no longer taken: the watchdog resets the
         * board (take_reset gives the next boot its tick again). */
        f407emu_irq_block(emu.emu, HIL_EMU_TICK_IRQ, true);
        const uint64_t until = f407emu_time_ps(emu.emu) + F407EMU_PS_PER_S / 5u;
        if (hil_emu_run(&emu, until, false) != 0 || emu.events.resets == 0u) {
            cli_error("info: --stall-tick: no watchdog reset within 200 ms: %s", emu.error);
            hil_link_close(&link);
            return CLI_BAD_INPUT;
        }
        printf("reset: watchdog\n");
    }
    int status = query(&link, emulate_elf != NULL ? &emu : NULL, status_too);
    for (unsigned long k = 0; status == CLI_OK && k < pin_resets; k++) {
        status = pin_reset(&link, &emu);
        status = status == CLI_OK ? query(&link, &emu, status_too) : status;
    }
    if (status == CLI_OK && clear_fault) {
        /* CLEAR_FAULT, then the record must be gone at once and after a reset too.
         * It is a state change: in a session of its own (the resets ended any
         * earlier one), with the longest command timeout, so that the silence
         * after it is no link loss before the last query. */
        struct proto_frame f;
        struct proto_ack a;
        if (hil_link_open_session(&link, PROTO_COMMAND_TIMEOUT_MAX_MS) != 0 ||
            hil_link_send(&link, PROTO_CLEAR_FAULT, NULL, 0) != 0 ||
            hil_link_wait(&link, PROTO_ACK, &f) != 0 || !proto_unpack_ack(&f, &a)) {
            cli_error("info: CLEAR_FAULT: %s", link.error);
            status = CLI_BAD_INPUT;
        } else {
            printf("clear_fault: result=%u\n", (unsigned)a.result);
            status = query(&link, &emu, status_too);
            status = status == CLI_OK ? pin_reset(&link, &emu) : status;
            status = status == CLI_OK ? query(&link, &emu, status_too) : status;
        }
    }
    if (status == CLI_OK && link.acks_refused > 0u) {
        cli_error("info: the board refused %u frame(s)", (unsigned)link.acks_refused);
        status = CLI_BAD_INPUT;
    }
    hil_link_close(&link);
    return status;
}

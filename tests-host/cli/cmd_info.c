/*
 * omnicaster info (--qemu ELF | --emulate ELF [--lsi-hz N] [--hse fail] | --device DEV [--baud N])
 * What a board says about itself (PROTO_INFO), and the fault record of a
 * crashed last boot when there is one (PROTO_FAULT_REPORT). On the emulated
 * F407 the chip's clock tree and reset count follow (emu: ...).
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "hil.h"
#include "hil_emu.h"

int cmd_info(int argc, char **argv)
{
    struct hil_target target;
    hil_target_default(&target);
    const char *emulate_elf = NULL;
    uint32_t lsi_hz = 0;
    bool hse_fail = false;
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
        } else {
            cli_error("info: unknown option '%.64s'", o);
            return CLI_BAD_INPUT;
        }
    }
    if (emulate_elf != NULL && (target.qemu_elf != NULL || target.device != NULL)) {
        cli_error("info: give exactly one of --qemu, --emulate and --device");
        return CLI_BAD_INPUT;
    }
    if (emulate_elf == NULL && (lsi_hz != 0u || hse_fail)) {
        cli_error("info: --lsi-hz and --hse need --emulate");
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
    struct proto_frame f;
    struct proto_info in;
    int status = CLI_OK;
    if (hil_link_send(&link, PROTO_GET_INFO, NULL, 0) != 0 ||
        hil_link_wait(&link, PROTO_INFO, &f) != 0 || !proto_unpack_info(&f, &in)) {
        cli_error("info: %s", link.error);
        status = CLI_BAD_INPUT;
    } else {
        /* The report follows the INFO it answers; give it a moment. */
        link.timeout_ms = 300;
        if (!link.have_fault_report) {
            (void)hil_link_wait(&link, PROTO_FAULT_REPORT, &f);
        }
        printf("info: protocol=%u board=%s control_rate_hz=%u cpu_hz=%u param_hash=%08x "
               "boot_count=%u reset_cause=0x%x board_faults=0x%x\n",
               (unsigned)in.protocol_version, in.board == 2 ? "qemu" : "f407",
               (unsigned)in.control_rate_hz, (unsigned)in.cpu_hz, (unsigned)in.param_hash,
               (unsigned)in.boot_count, (unsigned)in.reset_cause, (unsigned)in.board_faults);
        if (link.have_fault_report) {
            const struct proto_fault_report *r = &link.fault_report;
            printf("fault_report: boot_count=%u fault_count=%u exception=%u pc=0x%08x lr=0x%08x "
                   "xpsr=0x%08x cfsr=0x%08x hfsr=0x%08x mmfar=0x%08x bfar=0x%08x\n",
                   (unsigned)r->boot_count, (unsigned)r->fault_count, (unsigned)r->exception,
                   (unsigned)r->pc, (unsigned)r->lr, (unsigned)r->xpsr, (unsigned)r->cfsr,
                   (unsigned)r->hfsr, (unsigned)r->mmfar, (unsigned)r->bfar);
        } else {
            printf("fault_report: none\n");
        }
        if (emulate_elf != NULL) {
            struct f407emu_stats st;
            f407emu_stats(emu.emu, &st);
            printf("emu: sysclk_hz=%u hclk_hz=%u pclk1_hz=%u pclk2_hz=%u tim_apb1_hz=%u "
                   "tim_apb2_hz=%u usart3_baud=%u resets=%u insns=%llu first_tick_ms=%.3f\n",
                   (unsigned)st.sysclk_hz, (unsigned)st.hclk_hz, (unsigned)st.pclk1_hz,
                   (unsigned)st.pclk2_hz, (unsigned)st.tim_apb1_hz, (unsigned)st.tim_apb2_hz,
                   (unsigned)st.usart3_baud, (unsigned)st.resets, (unsigned long long)st.insns,
                   emu.boot_ms);
        }
    }
    if (status == CLI_OK && link.acks_refused > 0u) {
        cli_error("info: the board refused %u frame(s)", (unsigned)link.acks_refused);
        status = CLI_BAD_INPUT;
    }
    hil_link_close(&link);
    return status;
}

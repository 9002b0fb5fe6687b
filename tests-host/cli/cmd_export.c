/*
 * omnicaster export LOG --csv FILE: every step record of a .oclog as one CSV
 * row, its inputs (the HIL sample and the command as applied) and outputs
 * (duties, modes, telemetry), with named columns and units in the names
 * (docs/log-format.md). Frame and boot records are counted, not written.
 */
#include <stdio.h>
#include <string.h>

#include "cli.h"
#include "oclog.h"

static const char header[] =
    "step,t_s,"
    "count_drive1,count_steer1,count_drive2,count_steer2,count_drive3,count_steer3,"
    "index_flags,"
    "index_count_drive1,index_count_steer1,index_count_drive2,index_count_steer2,"
    "index_count_drive3,index_count_steer3,sample_flags,"
    "command_seq,command_kind,command_trajectory,command_semi_x_m,command_semi_y_m,"
    "command_period_s,command_vx_m_s,command_vy_m_s,command_w_rad_s,"
    "mode,command_status,motors_on,input_flags,ctl_status,ctl_faults,app_faults,"
    "duty_drive1,duty_steer1,duty_drive2,duty_steer2,"
    "x_est_m,y_est_m,beta_est_rad,x_des_m,y_des_m,beta_des_rad,"
    "vx_est_m_s,vy_est_m_s,w_est_rad_s,phi1_rad,phi2_rad,phi3_rad,residual_m_s,"
    "fx_n,fy_n,mz_nm,tau_drive1_nm,tau_steer1_nm,tau_drive2_nm,tau_steer2_nm,"
    "limit_scale,step_cost\n";

/* Floats with 9 significant digits: the logged binary32 values round-trip. */
static void put_floats(FILE *out, const float *v, unsigned n)
{
    for (unsigned k = 0; k < n; k++) {
        fprintf(out, ",%.9g", (double)v[k]);
    }
}

static void put_row(FILE *out, const struct oclog_step *st, double rate_hz)
{
    const struct proto_hil_sample *s = &st->sample;
    const struct proto_hil_output *o = &st->output;
    fprintf(out, "%u,%.6f", (unsigned)s->step, (double)s->step / rate_hz);
    for (unsigned k = 0; k < 6u; k++) {
        fprintf(out, ",%u", (unsigned)s->counts[k]);
    }
    fprintf(out, ",0x%02x", (unsigned)s->index_flags);
    for (unsigned k = 0; k < 6u; k++) {
        fprintf(out, ",%u", (unsigned)s->index_counts[k]);
    }
    fprintf(out, ",0x%02x,%u,%u,%u", (unsigned)s->flags, (unsigned)o->command.seq,
            (unsigned)o->command.kind, (unsigned)o->command.trajectory);
    put_floats(out, &o->command.semi_x_m, 1u);
    put_floats(out, &o->command.semi_y_m, 1u);
    put_floats(out, &o->command.period_s, 1u);
    put_floats(out, o->command.velocity, 3u);
    fprintf(out, ",%s,%u,%u,0x%02x,0x%x,0x%x,0x%x", cli_mode_name(o->mode),
            (unsigned)o->command_status, (unsigned)o->motors_on, (unsigned)o->input_flags,
            (unsigned)o->ctl_status, (unsigned)o->ctl_faults, (unsigned)o->app_faults);
    put_floats(out, o->duty, 4u);
    put_floats(out, o->pose_est, 3u);
    put_floats(out, o->pose_des, 3u);
    put_floats(out, o->nu_est, 3u);
    put_floats(out, o->phi_rad, 3u);
    put_floats(out, &o->residual_m_s, 1u);
    put_floats(out, o->force, 3u);
    put_floats(out, o->torque_nm, 4u);
    put_floats(out, &o->limit_scale, 1u);
    fprintf(out, ",%u\n", (unsigned)o->step_cost);
}

int cmd_export(int argc, char **argv)
{
    const char *log_path = NULL, *csv_path = NULL;
    for (int i = 0; i < argc; i++) {
        if (strcmp(argv[i], "--csv") == 0 && i + 1 < argc) {
            csv_path = argv[++i];
        } else if (argv[i][0] == '-' || log_path != NULL) {
            cli_error("export: unexpected '%.64s' (omnicaster export --help)", argv[i]);
            return CLI_BAD_INPUT;
        } else {
            log_path = argv[i];
        }
    }
    if (log_path == NULL || csv_path == NULL) {
        cli_error("export: give LOG and --csv FILE (omnicaster export --help)");
        return CLI_BAD_INPUT;
    }
    FILE *in = fopen(log_path, "rb");
    if (in == NULL) {
        cli_error("export: %s: cannot open", log_path);
        return CLI_BAD_INPUT;
    }
    char err[160];
    struct oclog_header h;
    if (oclog_read_header(in, &h, err, sizeof(err)) != 0) {
        cli_error("export: %s: %s", log_path, err);
        fclose(in);
        return CLI_BAD_INPUT;
    }
    FILE *out = fopen(csv_path, "w");
    if (out == NULL) {
        cli_error("export: %s: cannot write", csv_path);
        fclose(in);
        return CLI_BAD_INPUT;
    }
    fputs(header, out);
    static struct oclog_record rec;
    long steps = 0, frames = 0, boots = 0;
    int status = CLI_OK;
    for (;;) {
        const int got = oclog_read_record(in, &rec, err, sizeof(err));
        if (got == 0) {
            break;
        }
        if (got < 0) {
            /* The rows before it are written: a truncated log keeps its prefix. */
            cli_error("export: %s: %s; the %ld steps before it are in %s", log_path, err, steps,
                      csv_path);
            status = CLI_BAD_INPUT;
            break;
        }
        if (rec.type == OCLOG_RECORD_FRAME) {
            frames++;
            continue;
        }
        if (rec.type == OCLOG_RECORD_BOOT) {
            boots++;
            continue;
        }
        struct oclog_step st;
        if (!oclog_decode_step(&rec, &st)) {
            cli_error("export: %s: byte %ld: step record of %u bytes", log_path, rec.offset,
                      (unsigned)rec.len);
            status = CLI_BAD_INPUT;
            break;
        }
        put_row(out, &st, (double)h.control_rate_hz);
        steps++;
    }
    fclose(in);
    const bool write_failed = ferror(out) != 0;
    if ((fclose(out) != 0 || write_failed) && status == CLI_OK) {
        cli_error("export: %s: write failed", csv_path);
        status = CLI_BAD_INPUT;
    }
    if (status == CLI_OK) {
        int columns = 1;
        for (const char *c = header; *c != '\0'; c++) {
            columns += *c == ',';
        }
        printf("export: steps=%ld frames=%ld boots=%ld columns=%d\n", steps, frames, boots,
               columns);
    }
    return status;
}

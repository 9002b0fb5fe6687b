/*
 * omnicaster size --trajectory circle|ellipse [--params FILE] [--model full|platform]
 *                 [--period S]
 * Actuator sizing along the paper's trajectory: peak and rms torque, speed
 * and power of each driven joint, then the motor power for the whole robot.
 */
#include <stdio.h>
#include <string.h>

#include "cli.h"
#include "paper.h"

#define SIZE_DT_S 0.01

int cmd_size(int argc, char **argv)
{
    const char *params_path = NULL;
    bool wheel_dynamics = true;
    bool have_trajectory = false;
    enum trajectory_kind kind = TRAJECTORY_CIRCLE;
    float period_s = 0.0f;
    for (int i = 0; i < argc; i++) {
        const char *opt = argv[i];
        const char *val = i + 1 < argc ? argv[i + 1] : NULL;
        if (val == NULL) {
            cli_error("size: option '%.64s' needs a value", opt);
            return CLI_BAD_INPUT;
        }
        i++;
        if (strcmp(opt, "--trajectory") == 0) {
            if (strcmp(val, "circle") == 0) {
                kind = TRAJECTORY_CIRCLE;
            } else if (strcmp(val, "ellipse") == 0) {
                kind = TRAJECTORY_ELLIPSE;
            } else {
                cli_error("size: --trajectory takes circle or ellipse, not '%.32s'", val);
                return CLI_BAD_INPUT;
            }
            have_trajectory = true;
        } else if (strcmp(opt, "--params") == 0) {
            params_path = val;
        } else if (strcmp(opt, "--model") == 0) {
            if (!cli_parse_model(val, &wheel_dynamics)) {
                cli_error("size: --model takes full or platform, not '%.32s'", val);
                return CLI_BAD_INPUT;
            }
        } else if (strcmp(opt, "--period") == 0) {
            if (!cli_parse_number(val, &period_s) || period_s < 1.0f || period_s > 3600.0f) {
                cli_error("size: --period takes 1 to 3600 s: '%.32s'", val);
                return CLI_BAD_INPUT;
            }
        } else {
            cli_error("size: unknown option '%.64s' (omnicaster size --help)", opt);
            return CLI_BAD_INPUT;
        }
    }
    if (!have_trajectory) {
        cli_error("size: --trajectory circle|ellipse is required");
        return CLI_BAD_INPUT;
    }
    struct params_set params;
    struct robot_model model;
    if (!cli_load_model(params_path, wheel_dynamics, &params, &model)) {
        return CLI_BAD_INPUT;
    }
    struct paper_track track;
    if (paper_track_build(&model, kind, period_s, SIZE_DT_S, 2, &track) != 0) {
        cli_error("size: out of memory");
        return CLI_BAD_INPUT;
    }
    struct paper_size size;
    paper_size_compute(&model, &params.act, &track, &size);
    paper_track_free(&track);

    static const char *const joint_name[4] = {"drive1", "steer1", "drive2", "steer2"};
    puts("joint,peak_torque_nm,rms_torque_nm,peak_speed_rad_s,rms_speed_rad_s,peak_power_w,"
         "rms_power_w,peak_current_a,peak_voltage_v,peak_duty,torque_limit_nm");
    bool within = true;
    for (int m = 0; m < 4; m++) {
        const struct paper_size_joint *j = &size.joint[m];
        const double limit =
            (double)((m & 1) ? params.act.steer_torque_max_nm : params.act.drive_torque_max_nm);
        within =
            within && j->peak_torque_nm <= limit && j->peak_duty <= (double)params.act.duty_max;
        printf("%s,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%g\n", joint_name[m],
               j->peak_torque_nm, j->rms_torque_nm, j->peak_speed_rad_s, j->rms_speed_rad_s,
               j->peak_power_w, j->rms_power_w, j->peak_current_a, j->peak_voltage_v, j->peak_duty,
               limit);
    }
    printf("result: trajectory=%s model=%s peak_total_power_w=%.6g rms_total_power_w=%.6g "
           "peak_electrical_w=%.6g within_limits=%s\n",
           kind == TRAJECTORY_CIRCLE ? "circle" : "ellipse", wheel_dynamics ? "full" : "platform",
           size.peak_total_power_w, size.rms_total_power_w, size.peak_electrical_w,
           within ? "yes" : "no");
    return fflush(stdout) == 0 ? CLI_OK : CLI_BAD_INPUT;
}

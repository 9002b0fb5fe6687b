/*
 * omnicaster sim: its options and usage text are in commands.c.
 * The controller against the simulated robot from rest (steering homed):
 * the exact plant or the MuJoCo plant (docs/mujoco.md).
 */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "cli.h"
#include "ctl_check.h"
#include "sim.h"

/* "S[,WHEEL[,MU]]": wheel 1..3 (default 1), friction (default 0.05). */
static bool parse_wheel_slip(const char *text, struct sim_options *opt)
{
    float v[3] = {0.0f, 1.0f, 0.05f};
    int n = 1;
    for (const char *c = text; *c != '\0'; c++) {
        n += *c == ',';
    }
    if (n > 3 || !cli_parse_list(text, v, n) || !(v[0] > 0.0f && v[0] <= 3600.0f) ||
        (v[1] != 1.0f && v[1] != 2.0f && v[1] != 3.0f) || !(v[2] > 0.0f && v[2] <= 1.0f)) {
        return false;
    }
    opt->wheel_slip_at_s = v[0];
    opt->wheel_slip_wheel = (int)v[1] - 1;
    opt->wheel_slip_friction = v[2];
    return true;
}

int cmd_sim(int argc, char **argv)
{
    struct sim_options opt;
    sim_options_default(&opt);
    const char *params_path = NULL;
    const char *out_path = NULL;
    bool have_trajectory = false, have_path = false;
    float mass_scale = 1.0f;
    for (int i = 0; i < argc; i++) {
        const char *o = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (v == NULL) {
            cli_error("sim: option '%.64s' needs a value", o);
            return CLI_BAD_INPUT;
        }
        i++;
        if (strcmp(o, "--trajectory") == 0) {
            if (strcmp(v, "circle") == 0) {
                opt.trajectory = TRAJECTORY_CIRCLE;
            } else if (strcmp(v, "ellipse") == 0) {
                opt.trajectory = TRAJECTORY_ELLIPSE;
            } else {
                cli_error("sim: --trajectory takes circle or ellipse, not '%.32s'", v);
                return CLI_BAD_INPUT;
            }
            have_trajectory = true;
            have_path = true;
        } else if (strcmp(o, "--duration") == 0) {
            if (!cli_parse_number(v, &opt.duration_s) || opt.duration_s <= 0.0f ||
                opt.duration_s > 3600.0f) {
                cli_error("sim: --duration takes seconds in (0, 3600]: '%.32s'", v);
                return CLI_BAD_INPUT;
            }
        } else if (strcmp(o, "--period") == 0) {
            if (!cli_parse_number(v, &opt.period_s) || opt.period_s < 1.0f ||
                opt.period_s > 3600.0f) {
                cli_error("sim: --period takes 1 to 3600 s: '%.32s'", v);
                return CLI_BAD_INPUT;
            }
        } else if (strcmp(o, "--home") == 0) {
            if (strcmp(v, "yes") != 0 && strcmp(v, "no") != 0) {
                cli_error("sim: --home takes yes or no, not '%.32s'", v);
                return CLI_BAD_INPUT;
            }
            opt.home = strcmp(v, "yes") == 0;
        } else if (strcmp(o, "--velocity") == 0) {
            if (!cli_parse_list(v, opt.velocity, 3)) {
                cli_error("sim: --velocity takes VX,VY,W (m/s, m/s, rad/s): '%.64s'", v);
                return CLI_BAD_INPUT;
            }
            opt.velocity_mode = true;
            have_trajectory = true;
        } else if (strcmp(o, "--initial-phi") == 0) {
            float deg[3];
            if (!cli_parse_initial_phi(v, deg)) {
                cli_error("sim: --initial-phi takes three angles in degrees, D1,D2,D3, each in "
                          "[-360, 360]: '%.64s'",
                          v);
                return CLI_BAD_INPUT;
            }
            for (int k = 0; k < 3; k++) {
                opt.initial_phi_rad[k] = (double)deg[k] * 0.017453292519943295;
            }
            opt.have_initial_phi = true;
        } else if (strcmp(o, "--stop-at") == 0) {
            if (!cli_parse_number(v, &opt.stop_at_s) || opt.stop_at_s <= 0.0f ||
                opt.stop_at_s > 3600.0f) {
                cli_error("sim: --stop-at takes seconds in (0, 3600]: '%.32s'", v);
                return CLI_BAD_INPUT;
            }
        } else if (strcmp(o, "--distribution") == 0) {
            if (strcmp(v, "min-norm") != 0 && strcmp(v, "least-force") != 0) {
                cli_error("sim: --distribution takes min-norm or least-force, not '%.32s'", v);
                return CLI_BAD_INPUT;
            }
            opt.least_floor_force = strcmp(v, "least-force") == 0;
        } else if (strcmp(o, "--encoder-noise") == 0) {
            float n = 0.0f;
            if (!cli_parse_number(v, &n) || n < 0.0f || n > 100.0f || n != (float)(int)n) {
                cli_error("sim: --encoder-noise takes whole counts 0..100: '%.32s'", v);
                return CLI_BAD_INPUT;
            }
            opt.encoder_noise_counts = (int)n;
        } else if (strcmp(o, "--inject") == 0) {
            if (!sim_parse_inject(v, &opt)) {
                cli_error("sim: --inject takes KIND@SECONDS, KIND one of " SIM_INJECT_KINDS
                          ": '%.64s'",
                          v);
                return CLI_BAD_INPUT;
            }
        } else if (strcmp(o, "--rate") == 0) {
            if (!cli_parse_number(v, &opt.rate_hz) || opt.rate_hz < 100.0f ||
                opt.rate_hz > 20000.0f) {
                cli_error("sim: --rate takes 100 to 20000 Hz: '%.32s'", v);
                return CLI_BAD_INPUT;
            }
        } else if (strcmp(o, "--model") == 0) {
            if (!cli_parse_model(v, &opt.controller_wheel_dynamics)) {
                cli_error("sim: --model takes full or platform, not '%.32s'", v);
                return CLI_BAD_INPUT;
            }
        } else if (strcmp(o, "--plant") == 0) {
            if (!simplant_parse_kind(v, &opt.plant_kind)) {
                cli_error("sim: --plant takes exact or mujoco, not '%.32s'", v);
                return CLI_BAD_INPUT;
            }
        } else if (strcmp(o, "--mujoco-step") == 0) {
            float step = 0.0f;
            if (!cli_parse_number(v, &step) || step < 1e-5f || step > 1e-3f) {
                cli_error("sim: --mujoco-step takes 1e-5 to 1e-3 s: '%.32s'", v);
                return CLI_BAD_INPUT;
            }
            opt.mujoco_timestep_s = (double)step;
        } else if (strcmp(o, "--wheel-slip") == 0) {
            if (!parse_wheel_slip(v, &opt)) {
                cli_error(
                    "sim: --wheel-slip takes S[,WHEEL[,MU]] (time in (0, 3600] s, wheel 1..3, "
                    "friction in (0, 1]): '%.64s'",
                    v);
                return CLI_BAD_INPUT;
            }
        } else if (strcmp(o, "--params") == 0) {
            params_path = v;
        } else if (strcmp(o, "--out") == 0) {
            out_path = v;
        } else if (strcmp(o, "--mass-scale") == 0) {
            if (!cli_parse_number(v, &mass_scale) || mass_scale < 0.1f || mass_scale > 10.0f) {
                cli_error("sim: --mass-scale takes 0.1 to 10: '%.32s'", v);
                return CLI_BAD_INPUT;
            }
        } else {
            cli_error("sim: unknown option '%.64s' (omnicaster sim --help)", o);
            return CLI_BAD_INPUT;
        }
    }
    if (!have_trajectory) {
        cli_error("sim: --trajectory circle|ellipse or --velocity VX,VY,W is required");
        return CLI_BAD_INPUT;
    }
    if (have_path && opt.velocity_mode) {
        cli_error("sim: give --trajectory or --velocity, not both (a run follows a path or a "
                  "velocity setpoint)");
        return CLI_BAD_INPUT;
    }
    if (params_path != NULL) {
        char err[512];
        if (params_file_load(params_path, &opt.plant, err, sizeof(err)) != 0) {
            cli_error("%s", err);
            return CLI_BAD_INPUT;
        }
    }
    if (opt.wheel_slip_at_s > 0.0f && opt.plant_kind != SIMPLANT_MUJOCO) {
        cli_error("sim: --wheel-slip needs --plant mujoco (the exact plant cannot slip)");
        return CLI_BAD_INPUT;
    }
    opt.controller = opt.plant;
    sim_scale_inertia(&opt.controller, mass_scale);
    if (opt.velocity_mode) {
        /* The board's check (hal/app.c), before anything runs. */
        static struct ctl_config config;
        unsigned motor = 0;
        float rate = 0.0f, limit = 0.0f;
        if (ctl_config_default(&config, &opt.controller.robot, &opt.controller.act,
                               opt.controller_wheel_dynamics)) {
            const enum ctl_check check =
                ctl_velocity_check(&config, opt.velocity, &motor, &rate, &limit);
            if (check == CTL_CHECK_OVER_SPEED) {
                static const char *const names[] = {"drive1", "steer1", "drive2", "steer2"};
                cli_error("sim: --velocity %g,%g,%g refused: OVER_SPEED (motor %s at %.1f rad/s, "
                          "its limit %.1f rad/s)",
                          (double)opt.velocity[0], (double)opt.velocity[1], (double)opt.velocity[2],
                          names[motor], (double)rate, (double)limit);
                return CLI_BAD_INPUT;
            }
            static const char *const axes[] = {"vx", "vy", "w"};
            static const char *const units[] = {"m/s", "m/s", "rad/s"};
            for (int a = 0; a < 3 && check == CTL_CHECK_BAD_VALUE; a++) {
                const float vmax = config.velocity_limits.vel_max[a];
                if (!(fabsf(opt.velocity[a]) <= vmax)) {
                    cli_error("sim: --velocity %g,%g,%g refused: BAD_FIELD (%s = %g %s, its limit "
                              "+-%g %s)",
                              (double)opt.velocity[0], (double)opt.velocity[1],
                              (double)opt.velocity[2], axes[a], (double)opt.velocity[a], units[a],
                              (double)vmax, units[a]);
                    return CLI_BAD_INPUT;
                }
            }
            if (check != CTL_CHECK_OK) {
                cli_error("sim: --velocity %g,%g,%g refused: BAD_FIELD (beyond the per-axis "
                          "limits or not finite)",
                          (double)opt.velocity[0], (double)opt.velocity[1],
                          (double)opt.velocity[2]);
                return CLI_BAD_INPUT;
            }
        }
    }
    /* The plant's substep must divide the control period. */
    const double period = 1.0 / (double)opt.rate_hz;
    const double n = (double)(long)(period / 1e-4 + 0.999999);
    opt.plant_substep_s = period / n;
    if (out_path != NULL) {
        opt.csv = fopen(out_path, "w");
        if (opt.csv == NULL) {
            cli_error("sim: cannot write '%.200s'", out_path);
            return CLI_BAD_INPUT;
        }
    }
    opt.progress = isatty(STDERR_FILENO) != 0; /* quiet into a file or a pipe */
    struct sim_result res;
    const int rc = sim_run(&opt, &res);
    if (opt.csv != NULL && fclose(opt.csv) != 0) {
        cli_error("sim: error writing '%.200s'", out_path);
        return CLI_BAD_INPUT;
    }
    if (rc != 0) {
        if (res.plant_error[0] != '\0') {
            cli_error("sim: %s", res.plant_error);
        } else {
            cli_error("sim: the controller's parameters do not check");
        }
        return CLI_BAD_INPUT;
    }
    printf("sim: rate_hz=%g mass_scale=%g saturated_steps=%ld max_residual_m_s=%.3g "
           "max_heading_mrad=%.3f final_pos_mm=%.4f final_speed_m_s=%.2g "
           "final_steer_rate_rad_s=%.2g final_mode=%s homing_s=%.3f homing_phi_err_rad=%.2g "
           "final_vx=%.5f final_vy=%.5f final_w=%.5f plant=%s rms_slip_m_s=%.3g "
           "max_slip_m_s=%.3g rms_residual_m_s=%.3g slip_detected_s=%.4f\n",
           (double)opt.rate_hz, (double)mass_scale, res.saturated_steps, res.max_residual_m_s,
           res.max_heading_mrad, res.final_pos_mm, res.final_speed_m_s, res.final_steer_rate_rad_s,
           cli_mode_name((unsigned)res.final_mode), res.homing_s, res.homing_phi_err_rad,
           res.final_nu[0], res.final_nu[1], res.final_nu[2], simplant_kind_name(opt.plant_kind),
           res.rms_slip_m_s, res.max_slip_m_s, res.rms_residual_m_s, res.slip_detected_s);
    sim_print_result(&opt, &res, "");
    return CLI_OK;
}

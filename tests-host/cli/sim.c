#include "sim.h"

#include <math.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#include "ctl.h"
#include "oracle_bridge.h"
#include "plant.h"
#include "rng.h"
#include "simplant.h"
#include "textio.h"

#define DEG90_RAD 1.5707963267948966

void sim_options_default(struct sim_options *options)
{
    memset(options, 0, sizeof(*options));
    options->trajectory = TRAJECTORY_CIRCLE;
    options->duration_s = 0.0f;
    options->rate_hz = 1000.0f;
    options->controller_wheel_dynamics = true;
    params_file_defaults(&options->plant);
    params_file_defaults(&options->controller);
    options->plant_substep_s = 1e-4;
    options->plant_kind = SIMPLANT_EXACT;
    options->mujoco_timestep_s = 2.5e-4;
    options->wheel_slip_friction = 0.05f;
    options->csv = NULL;
}

void sim_scale_inertia(struct params_set *set, float factor)
{
    struct robot_params *r = &set->robot;
    r->m_wheel_kg *= factor;
    r->m_link_kg *= factor;
    r->m_platform_kg *= factor;
    r->i_wheel_axle_kgm2 *= factor;
    r->i_wheel_z_kgm2 *= factor;
    r->i_link_z_kgm2 *= factor;
    r->i_platform_z_kgm2 *= factor;
    set->act.motor_rotor_inertia_kgm2 *= factor;
    actuator_reflect_rotors(&set->act, r);
}

/* Wall-clock seconds (monotonic), for the progress line. */
static double wall_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* The progress line on stderr, rewritten in place: simulated time of the run's. */
static void show_progress(const char *command, double t_s, double duration_s, bool homing)
{
    fprintf(stderr, "\r%s: %.1f of %.1f s simulated%s", command, t_s, duration_s,
            homing ? " (plus homing)" : "");
    fflush(stderr);
}

static void csv_header(FILE *csv)
{
    fputs("t_s,x_true_m,y_true_m,beta_true_rad,x_est_m,y_est_m,beta_est_rad,x_des_m,y_des_m,"
          "beta_des_rad,vx_est_m_s,vy_est_m_s,w_est_rad_s,phi1_rad,phi2_rad,phi3_rad,"
          "tau_drive1_nm,tau_steer1_nm,tau_drive2_nm,tau_steer2_nm,duty1,duty2,duty3,duty4,"
          "residual_m_s,pos_err_mm,mode,x_des_plant_m,y_des_plant_m\n",
          csv);
}

int sim_run(const struct sim_options *options, struct sim_result *result)
{
    memset(result, 0, sizeof(*result));
    static struct ctl_config config; /* large; one simulation at a time */
    if (!ctl_config_default(&config, &options->controller.robot, &options->controller.act,
                            options->controller_wheel_dynamics)) {
        return -1;
    }
    config.least_floor_force = options->least_floor_force;
    struct plant_params plant_params;
    oracle_bridge_plant(&options->plant, &plant_params);
    plant_params.substep_s = options->plant_substep_s;

    /*
     * At rest at the origin, casters trailing for motion along +y (SPEC
     * section 7); with homing, the casters stand at angles the controller
     * does not know.
     */
    double q0[ORACLE_NQ] = {0, 0, 0, DEG90_RAD, DEG90_RAD, DEG90_RAD, 0, 0, 0};
    if (options->have_initial_phi) {
        for (int i = 0; i < 3; i++) {
            q0[3 + i] = options->initial_phi_rad[i];
        }
    } else if (options->home) {
        q0[3] = 0.7;
        q0[4] = 3.5;
        q0[5] = 5.2;
    }
    const uint16_t initial_counts[6] = {12345, 40000, 65000, 3, 30000, 50000};
    static struct simplant plant;
    struct mjxml_options mj_options;
    mjxml_options_default(&mj_options);
    /* Equal MuJoCo steps that fill the control period (its contact solref is two of them). */
    const double period_s = (double)(1.0f / options->rate_hz);
    mj_options.timestep_s = period_s / ceil(period_s / options->mujoco_timestep_s - 1e-6);
    if (simplant_init(&plant, options->plant_kind, &plant_params, &mj_options, q0, initial_counts,
                      result->plant_error, sizeof(result->plant_error)) != 0) {
        return -1;
    }
    struct plant_sample sample;
    simplant_sample(&plant, &sample);
    struct ctl ctl;
    const float pose0[3] = {0.0f, 0.0f, 0.0f};
    const float phi0[3] = {(float)q0[3], (float)q0[4], (float)q0[5]};
    ctl_init(&ctl, &config, sample.counts, pose0, options->home ? NULL : phi0);
    if (options->remote_start != NULL &&
        options->remote_start(options->remote_ctx, sample.counts, pose0,
                              options->home ? NULL : phi0) != 0) {
        result->remote_failed = true;
        simplant_free(&plant);
        return 0;
    }

    struct ctl_inputs in;
    memset(&in, 0, sizeof(in));
    struct trajectory_path path;
    trajectory_paper(&path, options->trajectory, pose0);
    if (options->period_s > 0.0f) {
        path.period_s = options->period_s;
    }
    in.command.seq = 1;
    in.command.kind = CTL_CMD_TRAJECTORY;
    in.command.trajectory = (uint8_t)options->trajectory;
    in.command.semi_x_m = path.semi_x_m;
    in.command.semi_y_m = path.semi_y_m;
    in.command.period_s = path.period_s;
    if (options->velocity_mode) {
        in.command.kind = CTL_CMD_VELOCITY;
        for (int a = 0; a < 3; a++) {
            in.command.velocity[a] = options->velocity[a];
        }
    }
    const struct ctl_command trajectory_command = in.command;
    if (options->home) {
        in.command.kind = CTL_CMD_HOME;
    }
    /* Once homed, the controller's world frame is mapped onto the plant's. */
    bool tracking = !options->home;
    double align_est[3] = {0, 0, 0}, align_plant[3] = {0, 0, 0};
    const long homing_steps_max = (long)(90.0 * (double)options->rate_hz);
    long homing_steps = 0;
    /* A board over a serial link takes the HOME command a few periods after it
     * is sent (its bytes take time on the line): until then it may still idle. */
    const long homing_take_steps_max =
        (long)((0.05 + (double)options->remote_latency_s) * (double)options->rate_hz) + 1;
    bool homing_taken = false;
    bool homed_holding = false; /* homed, waiting for rest before the lap */

    const float dt = 1.0f / options->rate_hz;
    const double duration = options->duration_s > 0.0f ? (double)options->duration_s
                            : options->velocity_mode   ? 10.0
                                                       : (double)path.period_s + 1.0;
    const long steps = (long)floor(duration * (double)options->rate_hz + 0.5);
    if (options->csv != NULL) {
        csv_header(options->csv);
    }
    /* The CSV's headings, all unwrapped (continuous from the start) as the
     * plant's beta is: the controller's estimate and reference come wrapped
     * to +-pi, and each step adds its wrapped change, so a heading error is
     * a plain difference of columns. */
    double beta_est_csv = 0.0, beta_des_csv = 0.0;
    double sum_pos2 = 0.0, sum_head2 = 0.0, sum_slip2 = 0.0, sum_res2 = 0.0;
    bool slip_injected = false;
    result->slip_detected_s = -1.0;
    /* The host side of the link: a heartbeat every 20 ms (the commands count too). */
    const long heartbeat_every = (long)fmax(1.0, floor(0.02 * (double)options->rate_hz + 0.5));
    long inject_k = -1, last_driven_k = -1;
    uint16_t stuck_count = 0;
    uint16_t frozen_counts[6] = {0, 0, 0, 0, 0, 0};
    /* count-loss: drive 1's true motion since the injection (counts, unwrapped) and its last
     * true reading; the counter shows it less one count in every 100 */
    long loss_travel = 0;
    uint16_t loss_last = 0;
    uint32_t faults_before = 0u;
    struct rng noise;
    rng_seed(&noise, 20261212u);
    result->detect_ms = -1.0;
    result->zero_duty_ms = -1.0;
    double progress_at_s = -1.0; /* wall time of the last progress line; < 0: none yet */
    for (long k = 0; k < steps + homing_steps; k++) {
        if (options->progress && k % 256 == 0 &&
            (progress_at_s < 0.0 || wall_s() - progress_at_s >= 0.5)) {
            progress_at_s = wall_s();
            show_progress(options->remote_step != NULL ? "hil" : "sim", (double)k * (double)dt,
                          duration, options->home);
        }
        if (options->wheel_slip_at_s > 0.0f && !slip_injected &&
            (double)k * (double)dt >= (double)options->wheel_slip_at_s) {
            simplant_set_wheel_friction(&plant, options->wheel_slip_wheel,
                                        (double)options->wheel_slip_friction);
            slip_injected = true;
        }
        simplant_sample(&plant, &sample);
        memcpy(in.counts, sample.counts, sizeof(in.counts));
        memcpy(in.index_counts, sample.index_counts, sizeof(in.index_counts));
        in.index_flags = (uint8_t)(sample.index_flags & 0x3fu);
        for (int j = 0; j < 6 && options->encoder_noise_counts > 0; j++) {
            const double n = (double)options->encoder_noise_counts;
            const int jitter = (int)floor(rng_uniform(&noise, -n, n + 1.0));
            in.counts[j] = (uint16_t)(in.counts[j] + (uint16_t)jitter);
        }
        const bool injected = options->inject != SIM_INJECT_NONE &&
                              (double)k * (double)dt >= (double)options->inject_at_s;
        const bool first = injected && inject_k < 0;
        if (first) {
            inject_k = k;
            faults_before = result->faults;
            stuck_count = in.counts[0];
            memcpy(frozen_counts, in.counts, sizeof(frozen_counts));
            loss_last = sample.counts[0];
        }
        in.flags = k % heartbeat_every == 0 ? MONITOR_INPUT_HEARTBEAT : 0u;
        if (injected) {
            switch (options->inject) {
            case SIM_INJECT_ENCODER_GLITCH:
                in.counts[0] = first ? (uint16_t)(in.counts[0] + 20000u) : in.counts[0];
                break;
            case SIM_INJECT_ENCODER_STUCK:
                in.counts[0] = stuck_count;
                break;
            case SIM_INJECT_LINK_LOSS:
                in.flags = 0u;
                break;
            case SIM_INJECT_ESTOP:
                in.flags |= MONITOR_INPUT_ESTOP;
                break;
            case SIM_INJECT_MOTOR_STALL:
                if (first && !simplant_set_brake(&plant, 0, 100.0)) {
                    snprintf(result->plant_error, sizeof(result->plant_error),
                             "motor-stall needs the exact plant");
                    simplant_free(&plant);
                    return -1;
                }
                break;
            case SIM_INJECT_NAN:
                in.flags |= first ? MONITOR_INPUT_TEST_NAN : 0u;
                break;
            case SIM_INJECT_ENCODERS_FROZEN:
                /* The counters hold their last value (after the noise) and no index fires. */
                memcpy(in.counts, frozen_counts, sizeof(in.counts));
                in.index_flags = 0u;
                break;
            case SIM_INJECT_OPEN_LEAD:
            case SIM_INJECT_OBSTACLE: {
                /* 2e4 N/m: full thrust (about 100 N) moves the platform 5 mm; near critical
                 * damping for the default 24 kg */
                const bool taken = !first || (options->inject == SIM_INJECT_OPEN_LEAD
                                                  ? simplant_set_open_lead(&plant, 0)
                                                  : simplant_set_anchor(&plant, 2e4, 1e3));
                if (!taken) {
                    snprintf(result->plant_error, sizeof(result->plant_error),
                             "--inject open-lead and obstacle need the exact plant");
                    simplant_free(&plant);
                    return -1;
                }
                break;
            }
            case SIM_INJECT_COUNT_LOSS: {
                /* The counter misses one count in every 100 it should have counted, its
                 * index latch with it (the latch holds the counter's value). */
                loss_travel += (int16_t)(uint16_t)(sample.counts[0] - loss_last);
                loss_last = sample.counts[0];
                in.counts[0] = (uint16_t)(in.counts[0] - (uint16_t)(loss_travel / 100));
                if ((in.index_flags & 1u) != 0u) {
                    const long at = loss_travel +
                                    (int16_t)(uint16_t)(sample.index_counts[0] - sample.counts[0]);
                    in.index_counts[0] = (uint16_t)(in.index_counts[0] - (uint16_t)(at / 100));
                }
                break;
            }
            case SIM_INJECT_NONE:
                break;
            }
        }
        /* --stop-at counts from the lap's start, as --duration does: after homing. */
        if (options->stop_at_s > 0.0f && tracking && in.command.kind != CTL_CMD_STOP &&
            (double)(k - homing_steps) * (double)dt >= (double)options->stop_at_s) {
            in.command.seq++;
            in.command.kind = CTL_CMD_STOP;
        }
        struct ctl_outputs out;
        if (options->remote_step == NULL) {
            ctl_step(&ctl, &in, dt, &out);
            ctl_telemetry(&ctl, &out.telemetry);
        } else if (options->remote_step(options->remote_ctx, &in, dt, &out) != 0) {
            result->remote_failed = true;
            break;
        }
        result->final_mode = out.mode;
        if (inject_k >= 0 && result->detect_ms < 0.0 && (out.faults & ~faults_before) != 0u) {
            result->detect_ms = 1e3 * (double)(k - inject_k) * (double)dt;
            result->first_fault = out.faults & ~faults_before;
        }
        result->faults = out.faults;
        if (out.duty[0] != 0.0f || out.duty[1] != 0.0f || out.duty[2] != 0.0f ||
            out.duty[3] != 0.0f) {
            last_driven_k = k;
        }

        double q_now[ORACLE_NQ];
        simplant_state(&plant, q_now, NULL);
        const double x = q_now[0], y = q_now[1], beta = q_now[2];
        const struct ctl_telemetry *tm = &out.telemetry;
        double pos_mm = 0.0; /* before homing ends: no reference to compare with */
        /* The reference in the plant's frame (the controller's before homing ends). */
        double des_plant[2] = {(double)out.telemetry.pose_des[0],
                               (double)out.telemetry.pose_des[1]};
        if (!tracking) {
            homing_steps++;
            if (out.mode == CTL_MODE_HOLD && !homed_holding) {
                /* Homing ended: its time and the angles' errors, at its end. */
                for (int i = 0; i < 3; i++) {
                    result->homing_phi_err_rad =
                        fmax(result->homing_phi_err_rad,
                             fabs(remainder((double)tm->phi_rad[i] - q_now[3 + i], 2.0 * M_PI)));
                }
                result->homing_s = (double)homing_steps * (double)dt;
                homed_holding = true;
            }
            if (out.mode == CTL_MODE_HOLD && (out.status & CTL_STATUS_AT_REST) == 0u) {
                /* Homed and holding: motion starts only at rest (the board
                 * refuses it before, NOT_AT_REST), 200 ms after the robot is still. */
                if (homing_steps >= homing_steps_max) {
                    result->homing_failed = true; /* never at rest */
                    break;
                }
            } else if (homed_holding && out.mode == CTL_MODE_IDLE) {
                /* Homed, and a fault took the motors off before the lap began:
                 * the run goes on without it, its steps counted in the duration
                 * (an injection's effect is the result). */
                homing_steps--;
            } else if (out.mode == CTL_MODE_HOLD) {
                /* Homed and at rest: record the frame, then start the lap. */
                align_plant[0] = x;
                align_plant[1] = y;
                align_plant[2] = beta;
                for (int a = 0; a < 3; a++) {
                    align_est[a] = (double)tm->pose_est[a];
                }
                tracking = true;
                in.command = trajectory_command;
                in.command.seq = 2;
            } else if (out.mode == CTL_MODE_HOMING) {
                homing_taken = true;
                if (homing_steps >= homing_steps_max) {
                    result->homing_failed = true;
                    break;
                }
            } else if (homing_taken || out.mode != CTL_MODE_IDLE ||
                       homing_steps >= homing_take_steps_max) {
                result->homing_failed = true;
                break;
            }
        } else {
            /* The reference in the plant's frame. */
            const double rot = align_plant[2] - align_est[2];
            const double dx = (double)tm->pose_des[0] - align_est[0];
            const double dy = (double)tm->pose_des[1] - align_est[1];
            const double des_x = align_plant[0] + cos(rot) * dx - sin(rot) * dy;
            const double des_y = align_plant[1] + sin(rot) * dx + cos(rot) * dy;
            des_plant[0] = des_x;
            des_plant[1] = des_y;
            const double ex = x - des_x;
            const double ey = y - des_y;
            pos_mm = 1e3 * sqrt(ex * ex + ey * ey);
            const double eh = remainder(beta - (double)tm->pose_des[2] - rot, 2.0 * M_PI);
            sum_pos2 += pos_mm * pos_mm;
            sum_head2 += 1e6 * eh * eh;
            result->max_pos_mm = fmax(result->max_pos_mm, pos_mm);
            result->final_pos_mm = pos_mm;
            result->max_heading_mrad = fmax(result->max_heading_mrad, 1e3 * fabs(eh));
            const double slip = simplant_slip_m_s(&plant);
            sum_slip2 += slip * slip;
            sum_res2 += (double)tm->residual_m_s * (double)tm->residual_m_s;
            result->max_slip_m_s = fmax(result->max_slip_m_s, slip);
        }
        result->max_residual_m_s = fmax(result->max_residual_m_s, (double)tm->residual_m_s);
        if (slip_injected && result->slip_detected_s < 0.0 &&
            (double)tm->residual_m_s > SIM_SLIP_RESIDUAL_M_S) {
            result->slip_detected_s = (double)k * (double)dt - (double)options->wheel_slip_at_s;
        }
        double duty6[6] = {0, 0, 0, 0, 0, 0};
        for (int m = 0; m < 4; m++) {
            duty6[m] = (double)out.duty[m];
            result->max_duty = fmax(result->max_duty, fabs(duty6[m]));
        }
        if ((out.status & CTL_STATUS_SATURATED) != 0u) {
            result->saturated_steps++;
        }
        if (options->csv != NULL) {
            if (k == 0) {
                beta_est_csv = (double)tm->pose_est[2];
                beta_des_csv = (double)tm->pose_des[2];
            }
            beta_est_csv += remainder((double)tm->pose_est[2] - beta_est_csv, 2.0 * M_PI);
            beta_des_csv += remainder((double)tm->pose_des[2] - beta_des_csv, 2.0 * M_PI);
            fprintf(options->csv,
                    "%.4f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.5f,%.5f,%.5f,%.5f,%.5f,"
                    "%.5f,%.5f,%.5f,%.5f,%.5f,%.4f,%.4f,%.4f,%.4f,%.3g,%.4f,%u,%.6f,%.6f\n",
                    (double)k * (double)dt, x, y, beta, (double)tm->pose_est[0],
                    (double)tm->pose_est[1], beta_est_csv, (double)tm->pose_des[0],
                    (double)tm->pose_des[1], beta_des_csv, (double)tm->nu_est[0],
                    (double)tm->nu_est[1], (double)tm->nu_est[2], (double)tm->phi_rad[0],
                    (double)tm->phi_rad[1], (double)tm->phi_rad[2], (double)tm->torque_nm[0],
                    (double)tm->torque_nm[1], (double)tm->torque_nm[2], (double)tm->torque_nm[3],
                    duty6[0], duty6[1], duty6[2], duty6[3], (double)tm->residual_m_s, pos_mm,
                    (unsigned)out.mode, des_plant[0], des_plant[1]);
        }
        if (simplant_step(&plant, duty6, (double)dt) != 0) {
            result->plant_failed = true;
            result->steps = k + 1;
            break;
        }
        result->steps = k + 1;
    }
    if (progress_at_s >= 0.0) {
        fputs("\r\033[K", stderr); /* the line cleared: what follows starts clean */
    }
    if (inject_k >= 0 && last_driven_k < result->steps - 1) {
        result->zero_duty_ms = 1e3 * (double)(last_driven_k + 1 - inject_k) * (double)dt;
        result->zero_duty_ms = fmax(result->zero_duty_ms, 0.0);
    }
    double q[ORACLE_NQ], nu[3], angle[6], rate[6];
    simplant_state(&plant, q, nu);
    simplant_joints(&plant, angle, rate);
    simplant_free(&plant);
    result->final_speed_m_s = sqrt(nu[0] * nu[0] + nu[1] * nu[1]);
    for (int a = 0; a < 3; a++) {
        result->final_nu[a] = nu[a];
    }
    result->final_steer_rate_rad_s = fmax(fabs(rate[1]), fmax(fabs(rate[3]), fabs(rate[5])));
    const long tracked = result->steps - homing_steps;
    if (tracked > 0) {
        result->rms_pos_mm = sqrt(sum_pos2 / (double)tracked);
        result->rms_heading_mrad = sqrt(sum_head2 / (double)tracked);
        result->rms_slip_m_s = sqrt(sum_slip2 / (double)tracked);
        result->rms_residual_m_s = sqrt(sum_res2 / (double)tracked);
    }
    return 0;
}

static const struct {
    const char *name;
    enum sim_inject kind;
} inject_names[] = {
    {"encoder-glitch", SIM_INJECT_ENCODER_GLITCH},
    {"encoder-stuck", SIM_INJECT_ENCODER_STUCK},
    {"link-loss", SIM_INJECT_LINK_LOSS},
    {"estop", SIM_INJECT_ESTOP},
    {"motor-stall", SIM_INJECT_MOTOR_STALL},
    {"nan", SIM_INJECT_NAN},
    {"encoders-frozen", SIM_INJECT_ENCODERS_FROZEN},
    {"open-lead", SIM_INJECT_OPEN_LEAD},
    {"obstacle", SIM_INJECT_OBSTACLE},
    {"count-loss", SIM_INJECT_COUNT_LOSS},
};

bool sim_parse_inject(const char *text, struct sim_options *options)
{
    const char *at = strchr(text, '@');
    if (at == NULL) {
        return false;
    }
    for (size_t i = 0; i < sizeof(inject_names) / sizeof(inject_names[0]); i++) {
        const size_t n = strlen(inject_names[i].name);
        float t;
        if ((size_t)(at - text) == n && strncmp(text, inject_names[i].name, n) == 0 &&
            textio_parse_float(at + 1, &t) && t >= 0.0f && t <= 3600.0f) {
            options->inject = inject_names[i].kind;
            options->inject_at_s = t;
            return true;
        }
    }
    return false;
}

const char *sim_fault_name(uint32_t faults)
{
    static const struct {
        uint32_t bit;
        const char *name;
    } names[] = {
        /* The monitor's names first: a NaN also fails the fit (estimate). */
        {MONITOR_FAULT_GLITCH, "encoder-glitch"},
        {MONITOR_FAULT_STUCK, "encoder-stuck"},
        {MONITOR_FAULT_INDEX, "index"},
        {MONITOR_FAULT_RESIDUAL, "residual"},
        {MONITOR_FAULT_NAN, "nan"},
        {MONITOR_FAULT_SATURATION, "saturation"},
        {MONITOR_FAULT_LINK, "link-loss"},
        {MONITOR_FAULT_ESTOP, "estop"},
        {MONITOR_FAULT_STALL, "motor-stall"},
        {MONITOR_FAULT_FROZEN, "encoders-frozen"},
        {MONITOR_FAULT_COUNT, "count-loss"},
        {MONITOR_FAULT_FOLLOWING, "following-error"},
        {MONITOR_FAULT_OBSTACLE, "obstacle"},
        {CTL_FAULT_ESTIMATE, "estimate"},
        {CTL_FAULT_HOMING_TIMEOUT, "homing-timeout"},
    };
    for (size_t i = 0; i < sizeof(names) / sizeof(names[0]); i++) {
        if ((faults & names[i].bit) != 0u) {
            return names[i].name;
        }
    }
    return faults == 0u ? "none" : "other";
}

void sim_print_result(const struct sim_options *options, const struct sim_result *result,
                      const char *extra)
{
    const char *fault = result->fault_name != NULL           ? result->fault_name
                        : result->plant_failed               ? "plant"
                        : result->homing_failed              ? "homing"
                        : options->inject != SIM_INJECT_NONE ? sim_fault_name(result->first_fault)
                                                             : sim_fault_name(result->faults);
    printf("result: trajectory=%s model=%s rms_pos_mm=%.4f max_pos_mm=%.4f "
           "rms_heading_mrad=%.4f max_duty=%.4f steps=%ld fault=%s detect_ms=%.1f "
           "zero_duty_ms=%.1f%s\n",
           options->velocity_mode                     ? "velocity"
           : options->trajectory == TRAJECTORY_CIRCLE ? "circle"
                                                      : "ellipse",
           options->controller_wheel_dynamics ? "full" : "platform", result->rms_pos_mm,
           result->max_pos_mm, result->rms_heading_mrad, result->max_duty, result->steps, fault,
           result->detect_ms, result->zero_duty_ms, extra);
}

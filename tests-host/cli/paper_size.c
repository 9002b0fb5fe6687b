/*
 * Actuator sizing along a trajectory: the torques the controller's drive
 * would command at zero tracking error, and what the motors must deliver.
 */
#include <math.h>
#include <string.h>

#include "actuator.h"
#include "distribution.h"
#include "dynamics.h"
#include "kinematics.h"
#include "paper.h"

void paper_size_compute(const struct robot_model *model, const struct actuator_params *act,
                        const struct paper_track *track, struct paper_size *size)
{
    memset(size, 0, sizeof(*size));
    double sum_tau2[4] = {0}, sum_w2[4] = {0}, sum_p2[4] = {0}, sum_total2 = 0.0;
    for (size_t k = 0; k < track->n; k++) {
        const struct paper_sample *s = &track->s[k];
        float t[3];
        paper_force(model, s, t, NULL);
        struct kin_trig trig;
        kin_trig_from_phi(&trig, s->phi_rad);
        struct kin_jacobians jac;
        kin_jacobians_build(model, &trig, &jac);
        /* Joint rates in motor order: drive1, steer1, drive2, steer2, drive3, steer3. */
        float rate[ACTUATOR_NJOINT];
        for (int i = 0; i < ROBOT_NCHAIN; i++) {
            rate[2 * i] = s->rates[i][KIN_THETA];
            rate[2 * i + 1] = s->rates[i][KIN_PHI];
        }
        /* Wheel 3's gear friction loads the platform through chain 3's rows. */
        const float f_theta3 = actuator_friction_nm(act, ACTUATOR_DRIVE3, rate[ACTUATOR_DRIVE3]);
        const float f_phi3 = actuator_friction_nm(act, ACTUATOR_STEER3, rate[ACTUATOR_STEER3]);
        float t_motors[3];
        for (int a = 0; a < 3; a++) {
            t_motors[a] =
                t[a] - jac.g_inv[2][KIN_THETA][a] * f_theta3 - jac.g_inv[2][KIN_PHI][a] * f_phi3;
        }
        struct distribution_map map;
        float tau[DISTRIBUTION_NMOTOR] = {0.0f, 0.0f, 0.0f, 0.0f};
        if (distribution_build(&jac, &map)) {
            distribution_apply(&map, t_motors, 0.0f, tau);
        }
        double total = 0.0, electrical = 0.0;
        for (unsigned m = 0; m < 4; m++) {
            struct paper_size_joint *j = &size->joint[m];
            const double w = (double)rate[m];
            const double torque = (double)tau[m] - (double)actuator_friction_nm(act, m, rate[m]);
            const double power = torque * w;
            const double gear = (double)actuator_gear_ratio(act, m);
            const double current = torque / (gear * (double)act->motor_kt_nm_a);
            const double voltage =
                (double)act->motor_resistance_ohm * current + (double)act->motor_kt_nm_a * gear * w;
            const double duty = (double)actuator_duty(act, m, (float)torque, rate[m]);
            j->peak_torque_nm = fmax(j->peak_torque_nm, fabs(torque));
            j->peak_speed_rad_s = fmax(j->peak_speed_rad_s, fabs(w));
            j->peak_power_w = fmax(j->peak_power_w, fabs(power));
            j->peak_current_a = fmax(j->peak_current_a, fabs(current));
            j->peak_voltage_v = fmax(j->peak_voltage_v, fabs(voltage));
            j->peak_duty = fmax(j->peak_duty, fabs(duty));
            sum_tau2[m] += torque * torque;
            sum_w2[m] += w * w;
            sum_p2[m] += power * power;
            total += power;
            electrical += voltage * current;
        }
        size->peak_total_power_w = fmax(size->peak_total_power_w, fabs(total));
        size->peak_electrical_w = fmax(size->peak_electrical_w, electrical);
        sum_total2 += total * total;
    }
    const double n = track->n > 0 ? (double)track->n : 1.0;
    for (int m = 0; m < 4; m++) {
        size->joint[m].rms_torque_nm = sqrt(sum_tau2[m] / n);
        size->joint[m].rms_speed_rad_s = sqrt(sum_w2[m] / n);
        size->joint[m].rms_power_w = sqrt(sum_p2[m] / n);
    }
    size->rms_total_power_w = sqrt(sum_total2 / n);
}

#include "actuator.h"

#include <stddef.h>

#include "fmath.h"

void actuator_params_default(struct actuator_params *params)
{
    params->bus_voltage_v = 24.0f;
    params->motor_kt_nm_a = 0.0235f;
    params->motor_resistance_ohm = 1.9f;
    params->motor_inductance_h = 0.00035f;
    params->motor_rotor_inertia_kgm2 = 0.0f;
    params->drive_gear_ratio = 19.0f;
    params->steer_gear_ratio = 50.0f;
    params->drive_viscous_nm_s = 0.0f;
    params->drive_coulomb_nm = 0.0f;
    params->steer_viscous_nm_s = 0.0f;
    params->steer_coulomb_nm = 0.0f;
    params->counts_per_motor_rev = 4096.0f;
    params->steer_index_rad[0] = 0.0f;
    params->steer_index_rad[1] = 0.0f;
    params->steer_index_rad[2] = 0.0f;
    params->duty_max = 0.95f;
    params->drive_torque_max_nm = 2.0f;
    params->steer_torque_max_nm = 3.0f;
}

bool actuator_params_check(const struct actuator_params *params, int *bad_field)
{
    const float *f = &params->bus_voltage_v;
    const int n = (int)(sizeof(*params) / sizeof(float));
    for (int i = 0; i < n; i++) {
        if (!fmath_isfinitef(f[i])) {
            *bad_field = i;
            return false;
        }
    }
    /* Positive: bus, Kt, R, L, gears, counts, limits. Non-negative: rotor, friction. */
    const struct {
        const float *value;
        bool strictly_positive;
    } rules[] = {
        {&params->bus_voltage_v, true},
        {&params->motor_kt_nm_a, true},
        {&params->motor_resistance_ohm, true},
        {&params->motor_inductance_h, true},
        {&params->motor_rotor_inertia_kgm2, false},
        {&params->drive_gear_ratio, true},
        {&params->steer_gear_ratio, true},
        {&params->drive_viscous_nm_s, false},
        {&params->drive_coulomb_nm, false},
        {&params->steer_viscous_nm_s, false},
        {&params->steer_coulomb_nm, false},
        {&params->counts_per_motor_rev, true},
        {&params->duty_max, true},
        {&params->drive_torque_max_nm, true},
        {&params->steer_torque_max_nm, true},
    };
    for (size_t i = 0; i < sizeof(rules) / sizeof(rules[0]); i++) {
        const float v = *rules[i].value;
        if (rules[i].strictly_positive ? !(v > 0.0f) : v < 0.0f) {
            *bad_field = (int)(rules[i].value - f);
            return false;
        }
    }
    /* Counts must be a whole number that keeps a joint revolution within int32;
     * the bound first, so that the whole-number test converts only a value in range. */
    const float cpr = params->counts_per_motor_rev;
    if (cpr > 65536.0f || cpr != (float)(int32_t)cpr) {
        *bad_field = (int)(&params->counts_per_motor_rev - f);
        return false;
    }
    if (params->duty_max >= 1.0f) {
        *bad_field = (int)(&params->duty_max - f);
        return false;
    }
    return true;
}

void actuator_reflect_rotors(const struct actuator_params *act, struct robot_params *robot)
{
    const float j = act->motor_rotor_inertia_kgm2;
    robot->rotor_drive_kgm2 = j * act->drive_gear_ratio * act->drive_gear_ratio;
    robot->rotor_steer_kgm2 = j * act->steer_gear_ratio * act->steer_gear_ratio;
}

static bool is_steer(unsigned joint)
{
    return (joint & 1u) != 0u;
}

float actuator_gear_ratio(const struct actuator_params *params, unsigned joint)
{
    return is_steer(joint) ? params->steer_gear_ratio : params->drive_gear_ratio;
}

float actuator_counts_per_joint_rev(const struct actuator_params *params, unsigned joint)
{
    return params->counts_per_motor_rev * actuator_gear_ratio(params, joint);
}

float actuator_friction_nm(const struct actuator_params *params, unsigned joint, float omega_rad_s)
{
    const float viscous = is_steer(joint) ? params->steer_viscous_nm_s : params->drive_viscous_nm_s;
    const float coulomb = is_steer(joint) ? params->steer_coulomb_nm : params->drive_coulomb_nm;
    return actuator_friction_of(viscous, coulomb, omega_rad_s);
}

void actuator_duty_affine(const struct actuator_params *params, unsigned joint, float omega_rad_s,
                          float *gain_1_nm, float *offset)
{
    const float n = actuator_gear_ratio(params, joint);
    const float inv_bus = 1.0f / params->bus_voltage_v;
    *gain_1_nm = params->motor_resistance_ohm / (n * params->motor_kt_nm_a) * inv_bus;
    *offset = params->motor_kt_nm_a * n * omega_rad_s * inv_bus;
}

float actuator_duty(const struct actuator_params *params, unsigned joint, float torque_nm,
                    float omega_rad_s)
{
    float gain, offset;
    actuator_duty_affine(params, joint, omega_rad_s, &gain, &offset);
    return gain * torque_nm + offset;
}

void actuator_model_init(const struct actuator_params *params, struct actuator_model *model)
{
    model->frictionless = true;
    for (unsigned k = 0; k < ACTUATOR_NJOINT; k++) {
        const bool steer = is_steer(k);
        model->viscous_nm_s[k] = steer ? params->steer_viscous_nm_s : params->drive_viscous_nm_s;
        model->coulomb_nm[k] = steer ? params->steer_coulomb_nm : params->drive_coulomb_nm;
        if (model->viscous_nm_s[k] != 0.0f || model->coulomb_nm[k] != 0.0f) {
            model->frictionless = false;
        }
    }
    for (unsigned k = 0; k < ACTUATOR_NPOWERED; k++) {
        float offset;
        actuator_duty_affine(params, k, 0.0f, &model->duty_per_nm[k], &offset);
        model->kt_n_v_s[k] = params->motor_kt_nm_a * actuator_gear_ratio(params, k);
        float gain_unused;
        actuator_duty_affine(params, k, 1.0f, &gain_unused, &model->emf_duty_s_rad[k]);
        model->torque_max_nm[k] =
            is_steer(k) ? params->steer_torque_max_nm : params->drive_torque_max_nm;
    }
    model->inv_bus_1_v = 1.0f / params->bus_voltage_v;
    model->duty_max = params->duty_max;
}

#include "simplant.h"

#include <stdio.h>
#include <string.h>

bool simplant_parse_kind(const char *text, enum simplant_kind *kind)
{
    if (strcmp(text, "exact") == 0) {
        *kind = SIMPLANT_EXACT;
        return true;
    }
    if (strcmp(text, "mujoco") == 0) {
        *kind = SIMPLANT_MUJOCO;
        return true;
    }
    return false;
}

const char *simplant_kind_name(enum simplant_kind kind)
{
    return kind == SIMPLANT_MUJOCO ? "mujoco" : "exact";
}

int simplant_init(struct simplant *plant, enum simplant_kind kind,
                  const struct plant_params *params, const struct mjxml_options *options,
                  const double q0[9], const uint16_t initial_counts[6], char *err, size_t err_size)
{
    plant->kind = kind;
    plant->mujoco.model = NULL;
    plant->mujoco.data = NULL;
    if (kind == SIMPLANT_EXACT) {
        if (plant_init(&plant->exact, params, q0, NULL, initial_counts) != 0) {
            snprintf(err, err_size, "plant: parameters or start state not usable");
            return -1;
        }
        return 0;
    }
    struct mjxml_options defaults;
    mjxml_options_default(&defaults);
    return mjplant_init(&plant->mujoco, params, options != NULL ? options : &defaults, q0, NULL,
                        initial_counts, err, err_size);
}

void simplant_free(struct simplant *plant)
{
    if (plant->kind == SIMPLANT_MUJOCO) {
        mjplant_free(&plant->mujoco);
    }
}

int simplant_step(struct simplant *plant, const double duty[6], double duration_s)
{
    if (plant->kind == SIMPLANT_MUJOCO) {
        return mjplant_step(&plant->mujoco, duty, duration_s);
    }
    return plant_step(&plant->exact, duty, duration_s);
}

void simplant_sample(struct simplant *plant, struct plant_sample *out)
{
    if (plant->kind == SIMPLANT_MUJOCO) {
        mjplant_sample(&plant->mujoco, out);
    } else {
        plant_sample(&plant->exact, out);
    }
}

void simplant_state(const struct simplant *plant, double q[9], double nu[3])
{
    if (plant->kind == SIMPLANT_MUJOCO) {
        mjplant_state(&plant->mujoco, q, nu);
    } else {
        plant_state(&plant->exact, q, nu);
    }
}

void simplant_joints(const struct simplant *plant, double angle_rad[6], double rate_rad_s[6])
{
    if (plant->kind == SIMPLANT_MUJOCO) {
        mjplant_joints(&plant->mujoco, angle_rad, rate_rad_s);
    } else {
        plant_joints(&plant->exact, angle_rad, rate_rad_s);
    }
}

double simplant_slip_m_s(const struct simplant *plant)
{
    return plant->kind == SIMPLANT_MUJOCO ? mjplant_slip_m_s(&plant->mujoco) : 0.0;
}

bool simplant_set_wheel_friction(struct simplant *plant, int wheel, double friction)
{
    if (plant->kind != SIMPLANT_MUJOCO) {
        return false;
    }
    mjplant_set_wheel_friction(&plant->mujoco, wheel, friction);
    return true;
}

bool simplant_set_brake(struct simplant *plant, int joint, double torque_nm)
{
    if (plant->kind == SIMPLANT_MUJOCO) {
        return false;
    }
    plant_set_brake(&plant->exact, joint, torque_nm);
    return true;
}

bool simplant_set_open_lead(struct simplant *plant, int motor)
{
    if (plant->kind == SIMPLANT_MUJOCO) {
        return false;
    }
    plant_set_open_lead(&plant->exact, motor);
    return true;
}

bool simplant_set_anchor(struct simplant *plant, double stiffness_n_m, double damping_n_s_m)
{
    if (plant->kind == SIMPLANT_MUJOCO) {
        return false;
    }
    plant_set_anchor(&plant->exact, stiffness_n_m, damping_n_s_m);
    return true;
}

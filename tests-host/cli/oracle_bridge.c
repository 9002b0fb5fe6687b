#include "oracle_bridge.h"

void oracle_bridge_robot(const struct robot_params *params, bool wheel_dynamics,
                         struct oracle_robot *robot)
{
    const double w = wheel_dynamics ? 1.0 : 0.0;
    robot->l_m = (double)params->l_m;
    robot->a_m = (double)params->a_m;
    robot->b_m = (double)params->b_m;
    robot->r_m = (double)params->r_m;
    robot->d_m = (double)params->d_m;
    robot->h_m = (double)params->h_m;
    robot->p_m = (double)params->p_m;
    robot->m_wheel_kg = w * (double)params->m_wheel_kg;
    robot->m_link_kg = w * (double)params->m_link_kg;
    robot->m_platform_kg = (double)params->m_platform_kg;
    robot->i_wheel_axle_kgm2 = w * (double)params->i_wheel_axle_kgm2;
    robot->i_wheel_z_kgm2 = w * (double)params->i_wheel_z_kgm2;
    robot->i_link_z_kgm2 = w * (double)params->i_link_z_kgm2;
    robot->i_platform_z_kgm2 = (double)params->i_platform_z_kgm2;
    robot->rotor_drive_kgm2 = w * (double)params->rotor_drive_kgm2;
    robot->rotor_steer_kgm2 = w * (double)params->rotor_steer_kgm2;
}

void oracle_bridge_q(const float phi_rad[3], double q[ORACLE_NQ])
{
    for (int i = 0; i < ORACLE_NQ; i++) {
        q[i] = 0.0;
    }
    for (int i = 0; i < 3; i++) {
        q[3 + i] = (double)phi_rad[i];
    }
}

void oracle_bridge_plant(const struct params_set *params, struct plant_params *plant)
{
    const struct actuator_params *act = &params->act;
    plant_params_default(plant);
    oracle_bridge_robot(&params->robot, true, &plant->robot);
    plant->bus_voltage_v = (double)act->bus_voltage_v;
    plant->motor_kt_nm_a = (double)act->motor_kt_nm_a;
    plant->motor_resistance_ohm = (double)act->motor_resistance_ohm;
    plant->motor_inductance_h = (double)act->motor_inductance_h;
    plant->motor_rotor_inertia_kgm2 = (double)act->motor_rotor_inertia_kgm2;
    plant->drive_gear_ratio = (double)act->drive_gear_ratio;
    plant->steer_gear_ratio = (double)act->steer_gear_ratio;
    plant->drive_viscous_nm_s = (double)act->drive_viscous_nm_s;
    plant->drive_coulomb_nm = (double)act->drive_coulomb_nm;
    plant->steer_viscous_nm_s = (double)act->steer_viscous_nm_s;
    plant->steer_coulomb_nm = (double)act->steer_coulomb_nm;
    plant->counts_per_motor_rev = (double)act->counts_per_motor_rev;
    for (int i = 0; i < 3; i++) {
        plant->steer_index_rad[i] = (double)act->steer_index_rad[i];
    }
}

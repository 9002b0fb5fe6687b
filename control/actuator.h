/*
 * Motors, gears and encoders of the six joints, and the motor model that maps
 * a joint torque to an H-bridge duty.
 *
 * Every joint has the same DC gear motor type (docs/hardware.md): drive joints
 * through drive_gear_ratio, steering joints through steer_gear_ratio, an
 * incremental encoder on the motor shaft, and a once-per-revolution index on
 * each steering axis. Motor order everywhere: drive1, steer1, drive2, steer2,
 * drive3, steer3; the first four are powered.
 */
#ifndef OMNICASTER_ACTUATOR_H
#define OMNICASTER_ACTUATOR_H

#include <stdbool.h>
#include <stdint.h>

#include "fmath.h"
#include "robot.h"

#define ACTUATOR_NJOINT   6
#define ACTUATOR_NPOWERED 4

/** Joint index in motor order. */
enum actuator_joint {
    ACTUATOR_DRIVE1 = 0,
    ACTUATOR_STEER1 = 1,
    ACTUATOR_DRIVE2 = 2,
    ACTUATOR_STEER2 = 3,
    ACTUATOR_DRIVE3 = 4,
    ACTUATOR_STEER3 = 5,
};

/** Motor, gear, encoder and limit parameters (SI, joint side unless named). */
struct actuator_params {
    float bus_voltage_v;
    float motor_kt_nm_a;            /**< torque constant = back-EMF constant (V s/rad) */
    float motor_resistance_ohm;     /**< winding */
    float motor_inductance_h;       /**< winding (the plant's; the controller neglects it) */
    float motor_rotor_inertia_kgm2; /**< motor side; reflected as J N^2 (default 0) */
    float drive_gear_ratio;         /**< motor turns per wheel turn */
    float steer_gear_ratio;         /**< motor turns per steering turn */
    float drive_viscous_nm_s;       /**< gear friction, joint side (default 0) */
    float drive_coulomb_nm;
    float steer_viscous_nm_s;
    float steer_coulomb_nm;
    float counts_per_motor_rev; /**< quadrature counts (x4) per motor turn, an integer */
    float steer_index_rad[3];   /**< steering angle at which each index pulse fires */
    float duty_max;             /**< |duty| limit, < 1 (bootstrap and dead time) */
    float drive_torque_max_nm;  /**< joint torque limit of a drive motor */
    float steer_torque_max_nm;  /**< joint torque limit of a steering motor */
};

/** Below this rate the Coulomb friction model is smoothed (docs/plant.md). */
#define ACTUATOR_FRICTION_SMOOTHING_RAD_S 0.05f

/**
 * The motor model's per-joint constants, derived once from checked
 * parameters (actuator_model_init()) so that the control step does not
 * re-derive them.
 */
struct actuator_model {
    float duty_per_nm[ACTUATOR_NPOWERED]; /**< actuator_duty_affine()'s gain, 1/(N m) */
    float kt_n_v_s[ACTUATOR_NPOWERED];    /**< Kt N, back-EMF per joint rad/s (V s) */
    float inv_bus_1_v;                    /**< 1 / V_bus */
    /** actuator_duty_affine()'s offset per joint rad/s: Kt N / V_bus, s/rad */
    float emf_duty_s_rad[ACTUATOR_NPOWERED];
    float duty_max;                         /**< the parameters' |duty| limit */
    float torque_max_nm[ACTUATOR_NPOWERED]; /**< drive or steering torque limit */
    float viscous_nm_s[ACTUATOR_NJOINT];    /**< gear friction (actuator_friction_nm()) */
    float coulomb_nm[ACTUATOR_NJOINT];
    /** Every viscous and Coulomb coefficient is zero (the default actuators):
     *  the gear friction is zero at every rate, and the step leaves it out. */
    bool frictionless;
};

/** Fill @p params with the documented defaults (docs/hardware.md). Context: any. */
void actuator_params_default(struct actuator_params *params);

/**
 * Check @p params. @return false (and the index of the first bad float field
 * in declaration order in @p bad_field) if one is not finite or out of range.
 */
bool actuator_params_check(const struct actuator_params *params, int *bad_field);

/**
 * Copy the reflected rotor inertias (J N^2) into the robot's parameters so
 * that the dynamics include them. Context: init.
 */
void actuator_reflect_rotors(const struct actuator_params *act, struct robot_params *robot);

/** Gear ratio of joint @p joint (motor order). */
float actuator_gear_ratio(const struct actuator_params *params, unsigned joint);

/** Encoder counts per joint revolution of @p joint (an integer valued float). */
float actuator_counts_per_joint_rev(const struct actuator_params *params, unsigned joint);

/** Derive @p model from checked @p params. Context: init. */
void actuator_model_init(const struct actuator_params *params, struct actuator_model *model);

/**
 * Gear friction torque of a joint with coefficients @p viscous_nm_s and
 * @p coulomb_nm at rate @p omega_rad_s; actuator_friction_nm() and the
 * control step evaluate it. Context: ISR-safe.
 */
static inline float actuator_friction_of(float viscous_nm_s, float coulomb_nm, float omega_rad_s)
{
    if (coulomb_nm == 0.0f) {
        return -viscous_nm_s * omega_rad_s;
    }
    return -viscous_nm_s * omega_rad_s -
           coulomb_nm * fmath_tanhf(omega_rad_s / ACTUATOR_FRICTION_SMOOTHING_RAD_S);
}

/**
 * Gear friction torque acting on joint @p joint at rate @p omega_rad_s
 * (the same smooth model as docs/plant.md). Context: ISR-safe.
 */
float actuator_friction_nm(const struct actuator_params *params, unsigned joint, float omega_rad_s);

/**
 * Duty that makes powered joint @p joint deliver @p torque_nm at rate
 * @p omega_rad_s in steady state: (R tau / (N Kt) + Kt N omega) / V_bus.
 * Unlimited; see actuator_duty_affine() for the split. Context: ISR-safe.
 */
float actuator_duty(const struct actuator_params *params, unsigned joint, float torque_nm,
                    float omega_rad_s);

/**
 * The same map split as duty = gain * torque + offset, for limiting a whole
 * torque vector by one scale factor. Context: ISR-safe.
 */
void actuator_duty_affine(const struct actuator_params *params, unsigned joint, float omega_rad_s,
                          float *gain_1_nm, float *offset);

#endif /* OMNICASTER_ACTUATOR_H */

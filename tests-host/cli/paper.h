/*
 * The paper's section 5 experiments as numbers (docs/paper.md): the circle
 * and ellipse sampled with their joint angles integrated from the inverse
 * kinematics, operational forces and kinetic energy of any robot along them,
 * wheel-mass sweeps, impulse curves, the singularity and actuation maps, the
 * closed-loop comparison and actuator sizing. Host code: double where it
 * accumulates, the float model of dynamics/ for every model quantity.
 */
#ifndef OMNICASTER_PAPER_H
#define OMNICASTER_PAPER_H

#include <stdbool.h>
#include <stddef.h>

#include "params_file.h"
#include "robot.h"
#include "trajectory.h"

/** One instant of a trajectory. */
struct paper_sample {
    double t_s;
    double pose[3];      /**< world X, Y (m), heading beta (rad) */
    float nu[3];         /**< body velocity (m/s, m/s, rad/s) */
    float nu_dot[3];     /**< its time derivative (m/s^2, m/s^2, rad/s^2) */
    float phi_rad[3];    /**< steering angles, integrated from (90, 90, 90) deg */
    double theta_rad[3]; /**< wheel angles, integrated from 0 */
    float rates[3][3];   /**< joint rates (eta_dot, theta_dot, phi_dot) per chain, rad/s */
};

/** A trajectory sampled at a fixed interval. */
struct paper_track {
    size_t n;
    struct paper_sample *s;
};

/**
 * Sample the paper's circle or ellipse (SPEC section 7) from rest with the
 * casters at (90, 90, 90) deg, every @p dt_out_s over the lap, integrating
 * the steering and wheel angles by RK4 with at least @p substeps steps per
 * sample, and as many more as the casters' swivel rate |v_A| / d needs
 * (h |v_A| / d <= 0.5).
 * @param model     geometry (masses play no part in the kinematics)
 * @param period_s  lap time; <= 0: the paper's (60 s circle, 30 s ellipse)
 * @return 0, or -1 when out of memory or the arguments are not usable.
 */
int paper_track_build(const struct robot_model *model, enum trajectory_kind kind, float period_s,
                      double dt_out_s, int substeps, struct paper_track *track);

/** Release a track. */
void paper_track_free(struct paper_track *track);

/**
 * Operational force T = I_uu nu_dot + h (N, N, N m) and kinetic energy (J)
 * of the robot @p model at sample @p s (its geometry must be the track's).
 */
void paper_force(const struct robot_model *model, const struct paper_sample *s, float t[3],
                 float *ke_j);

/**
 * The sweep robot: @p base with a platform of @p platform_kg (its inertia
 * scaled alike) and three wheels of @p wheels_total_kg in all (each wheel's
 * inertias scaled with its mass). Links are kept.
 */
void paper_sweep_robot(const struct robot_params *base, double platform_kg, double wheels_total_kg,
                       struct robot_params *out);

/**
 * How much axis @p axis of a force history changes from @p ref to @p other:
 * rms(other - ref) / rms(ref) over @p n samples (0 when ref is all zero).
 */
double paper_effect(const float (*ref)[3], const float (*other)[3], size_t n, int axis);

#define PAPER_NANGLE 360

/**
 * Eq. (60) impulse magnitude |F| (N s) for collision normals at 0..359 deg
 * in the body frame, the platform moving at @p speed_m_s along the normal,
 * the robot at rest in steering angles @p phi_deg.
 * @return false if I_uu is not invertible there.
 */
bool paper_impulse_curve(const struct robot_model *model, const float phi_deg[3], float restitution,
                         float speed_m_s, double impulse_ns[PAPER_NANGLE]);

/**
 * Spread of @p n values: max / min - 1 (0 for a circle); the indices of the
 * smallest and largest in @p i_min and @p i_max (either may be NULL).
 */
double paper_spread(const double *v, size_t n, size_t *i_min, size_t *i_max);

/**
 * The paper's minimum-coordinate (NOC) choice with independent joints
 * (theta1, theta2, phi3): the 6x6 Jacobian J_p of the dependent joints
 * (eta1, phi1, eta2, phi2, eta3, theta3) in the loop-closure equations,
 * built from the forward Jacobians, its yaw rows scaled by d so that every
 * row is a speed. @return its reciprocal condition number (0 = singular);
 * its determinant in @p det if not NULL.
 */
double paper_noc_rcond(const struct robot_model *model, const double phi_rad[3], double *det);

/**
 * The operational-space model's counterpart: reciprocal condition number of
 * the stacked 9x3 map (vx, vy, d w) -> joint rates (never singular).
 */
double paper_operational_rcond(const struct robot_model *model, const double phi_rad[3]);

/** Smallest singular value of the four-motor actuation map G_a (drive1, steer1, drive2, steer2). */
double paper_sigma_four(const struct robot_model *model, const double phi_rad[3]);

/** Smallest singular value of the paper's three-motor map (theta1, theta2, phi3). */
double paper_sigma_three(const struct robot_model *model, const double phi_rad[3]);

/**
 * Eigenvalues of the symmetric @p n x @p n matrix @p a (row-major, n <= 9,
 * overwritten) by cyclic Jacobi; smallest and largest returned.
 */
void paper_sym_eig_range(int n, double *a, double *min, double *max);

/** One closed-loop run of the comparison. */
struct paper_loop_result {
    double rms_pos_mm, max_pos_mm;
    bool ok; /**< the run finished without a fault */
};

/**
 * The closed loop (sim_run) on trajectory @p kind for each of @p n wheel
 * masses (three wheels in all, kg) on robot @p base, with the full and the
 * platform-only controller: result[2 k] full, result[2 k + 1] platform.
 * Up to @p jobs runs at once in child processes.
 * @return 0, or -1 when a run could not be started.
 */
int paper_closed_loop(const struct params_set *base, enum trajectory_kind kind,
                      const double *wheels_total_kg, size_t n, int jobs,
                      struct paper_loop_result *result);

/** Sizing of one driven joint along a trajectory. */
struct paper_size_joint {
    double peak_torque_nm, rms_torque_nm;
    double peak_speed_rad_s, rms_speed_rad_s;
    double peak_power_w, rms_power_w; /**< mechanical, |tau omega| */
    double peak_current_a, peak_voltage_v, peak_duty;
};

/** Sizing along a whole trajectory. */
struct paper_size {
    struct paper_size_joint joint[4];             /**< drive1, steer1, drive2, steer2 */
    double peak_total_power_w, rms_total_power_w; /**< sum of the four mechanical powers */
    double peak_electrical_w;                     /**< largest sum of V i over the four motors */
};

/**
 * Joint torques along @p track as the controller's drive computes them for
 * zero tracking error: T of the model, wheel 3's friction taken out,
 * minimum-norm distribution, own gear friction added; speeds from the
 * inverse kinematics, motor current, voltage and duty from the DC motor
 * model of @p act.
 */
void paper_size_compute(const struct robot_model *model, const struct actuator_params *act,
                        const struct paper_track *track, struct paper_size *size);

#endif /* OMNICASTER_PAPER_H */

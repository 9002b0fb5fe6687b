/*
 * plant: the simulated robot. The oracle's constrained-multibody model
 * (tests-host/oracle) run forward with six DC gear motors, gear friction,
 * quadrature encoders with index pulses and 16-bit counters.
 *
 * Host-only, double precision, no heap. It shares no code with dynamics/ or
 * control/, so that those can be tested against it. docs/plant.md has the
 * equations.
 *
 * Joints are in motor order (PLANT_JOINT_*): 0 drive1 (theta1), 1 steer1
 * (phi1), 2 drive2 (theta2), 3 steer2 (phi2), 4 drive3 (theta3), 5 steer3
 * (phi3). Motors 0..3 are powered by an H-bridge; motors 4 and 5 (wheel 3) are
 * open circuit, but their gears have friction and their encoders are read.
 *
 * No function is meant for the firmware or an interrupt; all are reentrant on
 * distinct plants.
 */
#ifndef PLANT_H
#define PLANT_H

#include <stdint.h>

#include "oracle.h"

enum { PLANT_NJOINT = 6 };   /* joints and motors, motor order */
enum { PLANT_NPOWERED = 4 }; /* motors 0..3 have a bridge, 4 and 5 are open */
enum {
    PLANT_JOINT_DRIVE1 = 0,
    PLANT_JOINT_STEER1 = 1,
    PLANT_JOINT_DRIVE2 = 2,
    PLANT_JOINT_STEER2 = 3,
    PLANT_JOINT_DRIVE3 = 4,
    PLANT_JOINT_STEER3 = 5
};

/* Everything the plant is built from. plant_params_default() gives the defaults below. */
struct plant_params {
    struct oracle_robot robot;       /* mechanics; rotor fields overwritten from the motor data */
    double bus_voltage_v;            /* H-bridge supply; default 24 */
    double motor_kt_nm_a;            /* torque constant = back-EMF constant (SI); default 0.0235 */
    double motor_resistance_ohm;     /* terminal resistance, > 0; default 1.9 */
    double motor_inductance_h;       /* terminal inductance, > 0; default 0.00035 */
    double motor_rotor_inertia_kgm2; /* motor side, reflected as J N^2; default 0 */
    double drive_gear_ratio;         /* motor angle / wheel angle, > 0; default 19 */
    double steer_gear_ratio;         /* motor angle / steering angle, > 0; default 50 */
    double drive_viscous_nm_s;       /* gear friction on theta_i (joint side); default 0 */
    double drive_coulomb_nm;         /* default 0 */
    double steer_viscous_nm_s;       /* gear friction on phi_i (joint side); default 0 */
    double steer_coulomb_nm;         /* default 0 */
    double counts_per_motor_rev;     /* quadrature counts after x4, > 0; default 2000 */
    double steer_index_rad[3];       /* steering angle of the index pulse of phi_i; default 0 */
    double substep_s;                /* largest integration substep, > 0; default 1e-4 */
};

/* One reading of the encoder interface, as a timer's counters and capture channels give it. */
struct plant_sample {
    uint16_t counts[PLANT_NJOINT];       /* counter values, motor order */
    uint32_t index_flags;                /* bit k: joint k saw an index since the last sample */
    uint16_t index_counts[PLANT_NJOINT]; /* counter value latched at the last index of joint k;
                                            valid where its flag is set */
    double t_s;                          /* plant time of the reading */
};

/* Energy bookkeeping since plant_init, integrated with the state (J). */
struct plant_energy {
    double electrical_in_j;  /* sum V i over the powered motors (negative = regenerated) */
    double resistive_loss_j; /* sum R i^2 */
    double friction_loss_j;  /* gear friction, >= 0 */
    double external_work_j;  /* work of the external wrench on the platform */
};

/* The simulated robot. A plain struct the caller allocates; read it through the accessors. */
struct plant {
    struct plant_params params; /* as given, robot rotor fields filled in */
    double q[ORACLE_NQ];        /* (X, Y, beta, phi1..3, theta1..3), m and rad */
    double nu[ORACLE_NU];       /* (vx, vy, w), body frame, m/s and rad/s */
    double current_a[PLANT_NPOWERED];
    double q_dot[ORACLE_NQ];          /* S(q) nu at the current state */
    double voltage_v[PLANT_NPOWERED]; /* terminal voltages of the last step */
    double wrench_body[3];            /* external (Fx N, Fy N, Mz N m), body frame */
    double brake_nm[PLANT_NJOINT];    /* plant_set_brake(); zero unless injected */
    int open_lead[PLANT_NPOWERED];    /* plant_set_open_lead(); 0 unless injected */
    /* plant_set_anchor(): the platform held at anchor_q (X, Y, beta) by a spring-damper */
    double anchor_q[3];
    double anchor_stiffness_n_m; /* 0: not held */
    double anchor_damping_n_s_m;
    double motor_torque_nm[PLANT_NJOINT];    /* means over the last step */
    double friction_torque_nm[PLANT_NJOINT]; /* means over the last step */
    double index_cell[PLANT_NJOINT];         /* index revolution the joint is in */
    struct plant_energy energy;
    double t_s;
    uint16_t initial_counts[PLANT_NJOINT];
    uint16_t index_counts[PLANT_NJOINT];
    uint32_t index_flags;
};

/*
 * Fill params with the defaults: oracle_robot_default() and the values listed in
 * struct plant_params (zero rotor inertia and friction, so that the mechanics
 * are exactly SPEC section 3).
 *   params: output, not NULL.
 */
void plant_params_default(struct plant_params *params);

/*
 * Set up a plant at rest current-wise (all currents 0), time 0, no index flag, no
 * external wrench.
 *   plant: output, not NULL; params: copied, not NULL (its robot's rotor fields
 *   are replaced by motor_rotor_inertia_kgm2 N^2);
 *   q0: initial configuration (m, rad), or NULL for all zero;
 *   nu0: initial operational velocity (m/s, m/s, rad/s), or NULL for zero;
 *   initial_counts: counter value of each joint at joint angle 0, or NULL for 0.
 *   Returns 0, or -1 if a parameter is non-finite or non-physical (resistance,
 *   inductance, gear ratios, counts, substep not above 0; a negative voltage,
 *   constant, inertia or friction), the initial state is non-finite, or the
 *   robot's constraints are singular at q0 (the plant is then unusable).
 */
int plant_init(struct plant *plant, const struct plant_params *params, const double q0[9],
               const double nu0[3], const uint16_t initial_counts[6]);

/*
 * Advance the plant by duration_s with the duties held constant, in
 * ceil(duration_s / substep_s) equal classical RK4 substeps of (q, nu, currents).
 * Index crossings are latched at substep ends.
 *   plant: initialized plant;
 *   duty: per motor, motor order; values are clamped to [-1, 1] and NaN counts as 0;
 *   duty[4] and duty[5] have no effect (open-circuit motors);
 *   duration_s: >= 0 (0 does nothing).
 *   Returns 0, or -1 on a singular solve, a non-finite state or a negative or
 *   non-finite duration; the plant is then left exactly as before the call.
 */
int plant_step(struct plant *plant, const double duty[6], double duration_s);

/*
 * Read the encoder interface: the six counters, the index flags and latched counts,
 * the time. Clears the index flags.
 *   plant: initialized plant; out: output, not NULL.
 */
void plant_sample(struct plant *plant, struct plant_sample *out);

/*
 * Apply a constant external wrench to the platform (at its centre C) from now on.
 *   plant: initialized plant; fx_n, fy_n: force in body-frame components (N);
 *   mz_nm: moment about the vertical (N m). Default 0.
 */
void plant_set_external_wrench(struct plant *plant, double fx_n, double fy_n, double mz_nm);

/**
 * Brake joint @p joint (0..5) with up to @p torque_nm (a jammed joint, for
 * fault injection: 100 N m holds a drive motor at stall below 0.06 rad/s).
 */
void plant_set_brake(struct plant *plant, int joint, double torque_nm);

/**
 * Cut a lead of powered motor @p motor (0..3) from now on (fault injection):
 * its winding is open, so no current flows whatever the duty, and the motor
 * gives neither torque nor back-EMF braking; the gear's friction stays.
 */
void plant_set_open_lead(struct plant *plant, int motor);

/**
 * Hold the platform where it is now (fault injection: an obstacle, or a
 * person holding it): from now on a spring of @p stiffness_n_m (N/m on X and
 * Y; the same times 1 m^2 per rad on the heading, N m/rad) with a damper of
 * @p damping_n_s_m (N s/m; N m s/rad) pulls C and the heading back to this
 * pose. Its work counts as the external wrench's.
 */
void plant_set_anchor(struct plant *plant, double stiffness_n_m, double damping_n_s_m);

/*
 * Plant time since plant_init, in s.
 *   plant: initialized plant.
 */
double plant_time_s(const struct plant *plant);

/*
 * True pose of the platform.
 *   plant: initialized plant; x_m, y_m: world position of C; beta_rad: heading
 *   (not wrapped). Any output may be NULL.
 */
void plant_pose(const struct plant *plant, double *x_m, double *y_m, double *beta_rad);

/*
 * True generalized coordinates q = (X, Y, beta, phi1..3, theta1..3) and operational
 * velocity nu = (vx, vy, w), as the oracle orders them.
 *   plant: initialized plant; q: output (m, rad), or NULL; nu: output (m/s, rad/s), or NULL.
 */
void plant_state(const struct plant *plant, double q[9], double nu[3]);

/*
 * True joint angles and rates in motor order (not wrapped).
 *   plant: initialized plant; angle_rad, rate_rad_s: outputs, either may be NULL.
 */
void plant_joints(const struct plant *plant, double angle_rad[6], double rate_rad_s[6]);

/*
 * Motor currents in motor order; motors 4 and 5 are open and read 0.
 *   plant: initialized plant; current_a: output (A).
 */
void plant_motor_currents_a(const struct plant *plant, double current_a[6]);

/*
 * Joint-side torques applied during the last plant_step, as means over that step
 * (zero before the first step): motor N K_t i and gear friction.
 *   plant: initialized plant; motor_nm, friction_nm: outputs in motor order, either
 *   may be NULL.
 */
void plant_joint_torques_nm(const struct plant *plant, double motor_nm[6], double friction_nm[6]);

/*
 * Kinetic energy of the seven bodies and the rotors now (oracle_kinetic_energy), in J.
 *   plant: initialized plant.
 */
double plant_kinetic_energy_j(const struct plant *plant);

/*
 * Energy stored in the motor inductances now, sum 1/2 L i^2, in J.
 *   plant: initialized plant.
 */
double plant_magnetic_energy_j(const struct plant *plant);

/*
 * Electrical power drawn from the bus now, sum V i over the powered motors with the
 * voltages of the last step (W; negative when regenerating).
 *   plant: initialized plant.
 */
double plant_electrical_power_w(const struct plant *plant);

/*
 * Resistive loss in the motor windings now, sum R i^2, in W.
 *   plant: initialized plant.
 */
double plant_resistive_power_w(const struct plant *plant);

/*
 * Energy totals since plant_init (electrical in, resistive and friction losses,
 * external work). Balance: electrical_in + external_work - resistive_loss -
 * friction_loss = change of kinetic + magnetic energy.
 *   plant: initialized plant; out: output, not NULL.
 */
void plant_energy(const struct plant *plant, struct plant_energy *out);

#endif /* PLANT_H */

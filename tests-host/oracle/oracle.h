/*
 * oracle: independent constrained-multibody model of the three-caster robot.
 *
 * Host-only, double precision. Written from first principles (docs/oracle.md)
 * and sharing no code with dynamics/ or control/, so that the closed-form
 * model there can be checked against it.
 *
 * Generalized coordinates, in this order (indices ORACLE_Q_*):
 *   q = (X_m, Y_m, beta_rad, phi1_rad, phi2_rad, phi3_rad,
 *        theta1_rad, theta2_rad, theta3_rad)
 * Operational velocity nu = (vx_m_s, vy_m_s, w_rad_s): velocity of the platform
 * centre C in body-frame components and yaw rate. Operational force
 * T = (Fx_n, Fy_n, Mz_nm), conjugate to nu.
 *
 * Every function is pure (no globals, no heap) and reentrant; none is meant
 * for the firmware or an interrupt.
 */
#ifndef ORACLE_H
#define ORACLE_H

/* Geometry and inertia of the robot. Lengths in m, masses in kg, inertias in kg m^2. */
struct oracle_robot {
    /* anchors: A1 = (-l/2, -a), A2 = (l/2, -a), A3 = (0, b) */
    double l_m, a_m, b_m;
    /* wheel radius, caster offset, axis height, wheel centre to link CoM (toward A_i) */
    double r_m, d_m, h_m, p_m;
    double m_wheel_kg, m_link_kg, m_platform_kg;
    double i_wheel_axle_kgm2, i_wheel_z_kgm2, i_link_z_kgm2, i_platform_z_kgm2;
    double rotor_drive_kgm2, rotor_steer_kgm2; /* gear-reflected rotor inertia on theta_i, phi_i */
};

enum { ORACLE_NQ = 9 };     /* generalized coordinates */
enum { ORACLE_NC = 6 };     /* rolling constraints, two per wheel */
enum { ORACLE_NU = 3 };     /* operational velocities */
enum { ORACLE_NCHAIN = 3 }; /* caster chains */
enum { ORACLE_Q_X = 0, ORACLE_Q_Y = 1, ORACLE_Q_BETA = 2, ORACLE_Q_PHI1 = 3, ORACLE_Q_THETA1 = 6 };

/*
 * Fill robot with the default robot of SPEC section 3 (paper Tables 1-2),
 * rotor inertias zero.
 *   robot: output, not NULL.
 */
void oracle_robot_default(struct oracle_robot *robot);

/*
 * Mass matrix M(q) of T = 1/2 q_dot^T M q_dot, assembled from the analytic
 * velocity Jacobians of the seven bodies (plus rotor terms).
 *   robot: parameters; q: configuration (m, rad); m: output 9x9, symmetric.
 */
void oracle_mass_matrix(const struct oracle_robot *robot, const double q[9], double m[9][9]);

/*
 * Analytic partial derivative dM/dq_k of the mass matrix.
 *   robot: parameters; q: configuration; k: coordinate index 0..8;
 *   dm: output 9x9 (zero for k = X, Y, theta_i, since M does not depend on them).
 */
void oracle_mass_matrix_partial(const struct oracle_robot *robot, const double q[9], int k,
                                double dm[9][9]);

/*
 * Velocity-product vector c(q, q_dot)_k = sum_ij Gamma_kij q_dot_i q_dot_j with
 * the Christoffel symbols of the first kind of M, so that the equations of motion
 * are M q_ddot + c = Q + A^T lambda.
 *   robot: parameters; q: configuration; q_dot: rates (m/s, rad/s); c: output (N, N m).
 */
void oracle_velocity_products(const struct oracle_robot *robot, const double q[9],
                              const double q_dot[9], double c[9]);

/*
 * Rolling constraint matrix A(q), A q_dot = 0: rows 2i, 2i+1 are the world-frame
 * X and Y components of the velocity of the material contact point of wheel i+1.
 *   robot: parameters; q: configuration; a: output 6x9 (m or m/rad per rad).
 */
void oracle_constraints(const struct oracle_robot *robot, const double q[9], double a[6][9]);

/*
 * Time derivative A_dot = sum_k dA/dq_k q_dot_k of the constraint matrix (analytic).
 *   robot: parameters; q: configuration; q_dot: rates; a_dot: output 6x9.
 */
void oracle_constraints_rate(const struct oracle_robot *robot, const double q[9],
                             const double q_dot[9], double a_dot[6][9]);

/*
 * Basis S(q) of the admissible velocities, q_dot = S nu: top rows are the
 * rotation by beta and w, the six joint rows solve A S = 0 (6x6 solve with
 * partial pivoting).
 *   robot: parameters; q: configuration; s: output 9x3.
 *   Returns 0, or -1 if the joint block of A is singular (e.g. d = 0 or r = 0).
 */
int oracle_basis(const struct oracle_robot *robot, const double q[9], double s[9][3]);

/*
 * S_dot = dS/dt along the motion q_dot = S(q) nu with nu held fixed, from
 * d/dt (A S) = 0 with the analytic A_dot.
 *   robot: parameters; q: configuration; nu: (m/s, m/s, rad/s); s_dot: output 9x3.
 *   Returns 0, or -1 if singular.
 */
int oracle_basis_dot(const struct oracle_robot *robot, const double q[9], const double nu[3],
                     double s_dot[9][3]);

/*
 * Kinetic energy of the seven bodies and rotors, computed directly from the body
 * velocities (not through M), in J.
 *   robot: parameters; q: configuration; q_dot: rates.
 */
double oracle_kinetic_energy(const struct oracle_robot *robot, const double q[9],
                             const double q_dot[9]);

/*
 * Operational-space dynamics T = I_uu nu_dot + h with I_uu = S^T M S and
 * h = S^T (M S_dot nu + c(q, S nu)). Depends only on phi (X, Y, beta, theta arbitrary).
 *   robot: parameters; q: configuration; nu: operational velocity;
 *   nu_dot: operational acceleration (m/s^2, m/s^2, rad/s^2);
 *   i_uu: output 3x3 (kg, kg m, kg m^2); h: output (N, N, N m); t: output (N, N, N m).
 *   Returns 0, or -1 if singular.
 */
int oracle_operational(const struct oracle_robot *robot, const double q[9], const double nu[3],
                       const double nu_dot[3], double i_uu[3][3], double h[3], double t[3]);

/*
 * Joint rates of all nine joints for nu, in chain order
 * (eta_dot_i, theta_dot_i, phi_dot_i) for i = 1..3, with eta_dot_i = w - phi_dot_i.
 *   robot: parameters; q: configuration; nu: operational velocity; rates: output (rad/s).
 *   Returns 0, or -1 if singular.
 */
int oracle_joint_rates(const struct oracle_robot *robot, const double q[9], const double nu[3],
                       double rates[9]);

/*
 * Forward dynamics nu_dot = I_uu^-1 (S^T Q - h).
 *   robot: parameters; q: configuration; nu: operational velocity;
 *   gen_force: generalized force Q (N on X, Y; N m on beta, phi_i = steering
 *   torque, theta_i = drive torque); nu_dot: output (m/s^2, m/s^2, rad/s^2).
 *   Returns 0, or -1 if singular.
 */
int oracle_forward_dynamics(const struct oracle_robot *robot, const double q[9], const double nu[3],
                            const double gen_force[9], double nu_dot[3]);

/*
 * One classical fourth-order Runge-Kutta step of q_dot = S(q) nu,
 * nu_dot = forward dynamics, with gen_force held constant over the step.
 *   robot: parameters; q, nu: state, updated in place; gen_force: Q as above;
 *   dt_s: step (s, > 0).
 *   Returns 0, or -1 if singular (q and nu are then left unchanged).
 */
int oracle_rk4_step(const struct oracle_robot *robot, double q[9], double nu[3],
                    const double gen_force[9], double dt_s);

/*
 * Solve the 3x3 system a x = b by Gaussian elimination with partial pivoting.
 *   a: matrix; b: right-hand side; x: output.
 *   Returns 0, or -1 if a is singular (relative pivot below 1e-12).
 */
int oracle_solve3(const double a[3][3], const double b[3], double x[3]);

#endif /* ORACLE_H */

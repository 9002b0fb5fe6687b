/*
 * Host tests of the oracle (tests-host/oracle): internal consistency of the
 * multibody model, and agreement with an independent pose model written here
 * (positions and orientation matrices of the seven bodies, differentiated
 * numerically).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "oracle.h"

#define PI            3.14159265358979323846
#define DEG           (PI / 180.0)
#define RANDOM_TRIALS 50

/* ---- helpers ---- */

/* Deterministic xorshift64 generator, so that every run tests the same states. */
static uint64_t rng_state = 0x9e3779b97f4a7c15u;

static double rand_uniform(double lo, double hi)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return lo + (hi - lo) * ((double)(rng_state >> 11) / 9007199254740992.0);
}

static void random_configuration(double q[9])
{
    q[ORACLE_Q_X] = rand_uniform(-2.0, 2.0);
    q[ORACLE_Q_Y] = rand_uniform(-2.0, 2.0);
    for (int i = ORACLE_Q_BETA; i < ORACLE_NQ; ++i) {
        q[i] = rand_uniform(-PI, PI);
    }
}

static void random_rates(double q_dot[9])
{
    for (int i = 0; i < ORACLE_NQ; ++i) {
        q_dot[i] = rand_uniform(-1.0, 1.0);
    }
}

static void random_nu(double nu[3])
{
    nu[0] = rand_uniform(-0.5, 0.5);
    nu[1] = rand_uniform(-0.5, 0.5);
    nu[2] = rand_uniform(-1.0, 1.0);
}

/* The default robot with every parameter perturbed and nonzero rotor inertias, so that
 * no term can hide behind a coincidence of the default numbers (such as p = d/2). */
static void perturbed_robot(struct oracle_robot *robot)
{
    oracle_robot_default(robot);
    robot->l_m = 0.181;
    robot->a_m = 0.047;
    robot->b_m = 0.112;
    robot->r_m = 0.027;
    robot->d_m = 0.031;
    robot->p_m = 0.009;
    robot->m_wheel_kg = 0.61;
    robot->m_link_kg = 0.043;
    robot->m_platform_kg = 4.7;
    robot->i_wheel_axle_kgm2 = 2.1e-4;
    robot->i_wheel_z_kgm2 = 1.3e-4;
    robot->i_link_z_kgm2 = 7.0e-6;
    robot->i_platform_z_kgm2 = 0.031;
    robot->rotor_drive_kgm2 = 3.0e-5;
    robot->rotor_steer_kgm2 = 1.7e-5;
}

static void q_plus(const double q[9], double step, const double dir[9], double out[9])
{
    for (int i = 0; i < ORACLE_NQ; ++i) {
        out[i] = q[i] + step * dir[i];
    }
}

static double quad_form9(const double m[9][9], const double x[9])
{
    double sum = 0.0;
    for (int i = 0; i < ORACLE_NQ; ++i) {
        for (int j = 0; j < ORACLE_NQ; ++j) {
            sum += x[i] * m[i][j] * x[j];
        }
    }
    return sum;
}

static double quad_form3(const double m[3][3], const double x[3])
{
    double sum = 0.0;
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
            sum += x[i] * m[i][j] * x[j];
        }
    }
    return sum;
}

static void basis_apply(const double s[9][3], const double nu[3], double q_dot[9])
{
    for (int i = 0; i < ORACLE_NQ; ++i) {
        q_dot[i] = s[i][0] * nu[0] + s[i][1] * nu[1] + s[i][2] * nu[2];
    }
}

static void assert_close(double actual, double expected, double tol)
{
    if (!(fabs(actual - expected) <= tol)) {
        fail_msg("actual %.17g expected %.17g diff %.3g tol %.3g", actual, expected,
                 fabs(actual - expected), tol);
    }
}

/* Operational quantities with nu_dot = 0, asserting success. */
static void operational(const struct oracle_robot *robot, const double q[9], const double nu[3],
                        double i_uu[3][3], double h[3])
{
    const double zero[3] = {0.0, 0.0, 0.0};
    double t[3];
    assert_int_equal(oracle_operational(robot, q, nu, zero, i_uu, h, t), 0);
}

static double operational_energy(const struct oracle_robot *robot, const double q[9],
                                 const double nu[3])
{
    double s[9][3], q_dot[9];
    assert_int_equal(oracle_basis(robot, q, s), 0);
    basis_apply(s, nu, q_dot);
    return oracle_kinetic_energy(robot, q, q_dot);
}

/* ---- independent pose model ---- */

/* Rotation about the vertical by angle, times rotation about the local y axis by spin. */
static void rot_zy(double yaw_rad, double spin_rad, double r[3][3])
{
    const double cz = cos(yaw_rad), sz = sin(yaw_rad);
    const double cy = cos(spin_rad), sy = sin(spin_rad);
    const double rz[3][3] = {{cz, -sz, 0.0}, {sz, cz, 0.0}, {0.0, 0.0, 1.0}};
    const double ry[3][3] = {{cy, 0.0, sy}, {0.0, 1.0, 0.0}, {-sy, 0.0, cy}};
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
            r[i][j] = rz[i][0] * ry[0][j] + rz[i][1] * ry[1][j] + rz[i][2] * ry[2][j];
        }
    }
}

struct pose {
    double pos[7][3];     /* CoM positions: platform, link 1..3, wheel 1..3 */
    double rot[7][3][3];  /* body-to-world rotation */
    double inertia[7][3]; /* principal inertias about the body axes at the CoM */
    double mass[7];
};

/*
 * Poses of the seven bodies, written from the SPEC wording and not from oracle.c:
 * the link of chain i points from A_i to O_i at absolute heading eta = beta - phi;
 * the wheel frame is the link frame (x along the rolling direction, y along the axle)
 * spun by theta about y; the wheel centre is at height r, the links and platform at
 * height h (any constant height would do).
 */
static void body_poses(const struct oracle_robot *robot, const double q[9], struct pose *pose)
{
    const double beta = q[ORACLE_Q_BETA];
    const double anchors[3][2] = {
        {-robot->l_m / 2.0, -robot->a_m}, {robot->l_m / 2.0, -robot->a_m}, {0.0, robot->b_m}};

    memset(pose, 0, sizeof(*pose));
    pose->pos[0][0] = q[ORACLE_Q_X];
    pose->pos[0][1] = q[ORACLE_Q_Y];
    pose->pos[0][2] = robot->h_m;
    rot_zy(beta, 0.0, pose->rot[0]);
    pose->inertia[0][2] = robot->i_platform_z_kgm2;
    pose->mass[0] = robot->m_platform_kg;
    for (int i = 0; i < 3; ++i) {
        const double eta = beta - q[ORACLE_Q_PHI1 + i];
        const double ax = q[ORACLE_Q_X] + cos(beta) * anchors[i][0] - sin(beta) * anchors[i][1];
        const double ay = q[ORACLE_Q_Y] + sin(beta) * anchors[i][0] + cos(beta) * anchors[i][1];
        const double ox = ax + robot->d_m * cos(eta);
        const double oy = ay + robot->d_m * sin(eta);

        pose->pos[1 + i][0] = ox - robot->p_m * cos(eta);
        pose->pos[1 + i][1] = oy - robot->p_m * sin(eta);
        pose->pos[1 + i][2] = robot->h_m;
        rot_zy(eta, 0.0, pose->rot[1 + i]);
        pose->inertia[1 + i][2] = robot->i_link_z_kgm2;
        pose->mass[1 + i] = robot->m_link_kg;

        pose->pos[4 + i][0] = ox;
        pose->pos[4 + i][1] = oy;
        pose->pos[4 + i][2] = robot->r_m;
        rot_zy(eta, q[ORACLE_Q_THETA1 + i], pose->rot[4 + i]);
        pose->inertia[4 + i][0] = robot->i_wheel_z_kgm2;
        pose->inertia[4 + i][1] = robot->i_wheel_axle_kgm2;
        pose->inertia[4 + i][2] = robot->i_wheel_z_kgm2;
        pose->mass[4 + i] = robot->m_wheel_kg;
    }
}

/* Kinetic energy from central differences of the body poses along q_dot. */
static double pose_kinetic_energy(const struct oracle_robot *robot, const double q[9],
                                  const double q_dot[9])
{
    const double eps = 1e-5;
    double q_p[9], q_m[9];
    struct pose pose, pose_p, pose_m;
    double energy = 0.0;

    q_plus(q, eps, q_dot, q_p);
    q_plus(q, -eps, q_dot, q_m);
    body_poses(robot, q, &pose);
    body_poses(robot, q_p, &pose_p);
    body_poses(robot, q_m, &pose_m);
    for (int b = 0; b < 7; ++b) {
        double v[3], r_dot[3][3], omega_world[3], omega_body[3];
        double omega_skew[3][3];
        for (int k = 0; k < 3; ++k) {
            v[k] = (pose_p.pos[b][k] - pose_m.pos[b][k]) / (2.0 * eps);
            for (int j = 0; j < 3; ++j) {
                r_dot[k][j] = (pose_p.rot[b][k][j] - pose_m.rot[b][k][j]) / (2.0 * eps);
            }
        }
        /* [omega]x = R_dot R^T */
        for (int i = 0; i < 3; ++i) {
            for (int j = 0; j < 3; ++j) {
                omega_skew[i][j] = r_dot[i][0] * pose.rot[b][j][0] +
                                   r_dot[i][1] * pose.rot[b][j][1] +
                                   r_dot[i][2] * pose.rot[b][j][2];
            }
        }
        omega_world[0] = omega_skew[2][1];
        omega_world[1] = omega_skew[0][2];
        omega_world[2] = omega_skew[1][0];
        for (int i = 0; i < 3; ++i) {
            omega_body[i] = pose.rot[b][0][i] * omega_world[0] +
                            pose.rot[b][1][i] * omega_world[1] + pose.rot[b][2][i] * omega_world[2];
        }
        energy += 0.5 * pose.mass[b] * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        for (int i = 0; i < 3; ++i) {
            energy += 0.5 * pose.inertia[b][i] * omega_body[i] * omega_body[i];
        }
    }
    for (int i = 0; i < 3; ++i) {
        energy +=
            0.5 * robot->rotor_drive_kgm2 * q_dot[ORACLE_Q_THETA1 + i] * q_dot[ORACLE_Q_THETA1 + i];
        energy +=
            0.5 * robot->rotor_steer_kgm2 * q_dot[ORACLE_Q_PHI1 + i] * q_dot[ORACLE_Q_PHI1 + i];
    }
    return energy;
}

/* World velocity of the material point of wheel `chain` that is at the contact now. */
static void pose_contact_velocity(const struct oracle_robot *robot, const double q[9],
                                  const double q_dot[9], int chain, double v[3])
{
    const double eps = 1e-5;
    double q_p[9], q_m[9], local[3], pos_p[3], pos_m[3];
    struct pose pose, pose_p, pose_m;
    const int b = 4 + chain;

    body_poses(robot, q, &pose);
    /* body-fixed offset of the current contact point from the wheel centre: R^T (0,0,-r) */
    for (int i = 0; i < 3; ++i) {
        local[i] = -robot->r_m * pose.rot[b][2][i];
    }
    q_plus(q, eps, q_dot, q_p);
    q_plus(q, -eps, q_dot, q_m);
    body_poses(robot, q_p, &pose_p);
    body_poses(robot, q_m, &pose_m);
    for (int i = 0; i < 3; ++i) {
        pos_p[i] = pose_p.pos[b][i];
        pos_m[i] = pose_m.pos[b][i];
        for (int j = 0; j < 3; ++j) {
            pos_p[i] += pose_p.rot[b][i][j] * local[j];
            pos_m[i] += pose_m.rot[b][i][j] * local[j];
        }
        v[i] = (pos_p[i] - pos_m[i]) / (2.0 * eps);
    }
}

/* ---- mass matrix ---- */

static void mass_matrix_is_symmetric_positive_definite_at_random_configurations(void **state)
{
    struct oracle_robot robot;
    (void)state;
    oracle_robot_default(&robot);
    for (int trial = 0; trial < RANDOM_TRIALS; ++trial) {
        double q[9], m[9][9], l[9][9] = {{0.0}};
        random_configuration(q);
        oracle_mass_matrix(&robot, q, m);
        for (int i = 0; i < ORACLE_NQ; ++i) {
            for (int j = 0; j < ORACLE_NQ; ++j) {
                assert_close(m[i][j], m[j][i], 1e-15);
            }
        }
        /* Cholesky: every pivot strictly positive */
        for (int j = 0; j < ORACLE_NQ; ++j) {
            double diag = m[j][j];
            for (int k = 0; k < j; ++k) {
                diag -= l[j][k] * l[j][k];
            }
            assert_true(diag > 1e-9);
            l[j][j] = sqrt(diag);
            for (int i = j + 1; i < ORACLE_NQ; ++i) {
                double sum = m[i][j];
                for (int k = 0; k < j; ++k) {
                    sum -= l[i][k] * l[j][k];
                }
                l[i][j] = sum / l[j][j];
            }
        }
    }
}

static void kinetic_energy_equals_half_qdot_m_qdot(void **state)
{
    struct oracle_robot robot;
    (void)state;
    perturbed_robot(&robot);
    for (int trial = 0; trial < RANDOM_TRIALS; ++trial) {
        double q[9], q_dot[9], m[9][9];
        random_configuration(q);
        random_rates(q_dot);
        oracle_mass_matrix(&robot, q, m);
        const double energy = oracle_kinetic_energy(&robot, q, q_dot);
        assert_close(0.5 * quad_form9(m, q_dot), energy, 1e-13 * (1.0 + energy));
    }
}

static void kinetic_energy_matches_finite_differences_of_body_poses(void **state)
{
    struct oracle_robot robot;
    (void)state;
    perturbed_robot(&robot);
    for (int trial = 0; trial < RANDOM_TRIALS; ++trial) {
        double q[9], q_dot[9], m[9][9];
        random_configuration(q);
        random_rates(q_dot);
        oracle_mass_matrix(&robot, q, m);
        const double expected = pose_kinetic_energy(&robot, q, q_dot);
        assert_close(0.5 * quad_form9(m, q_dot), expected, 1e-8 * expected);
    }
}

static void mass_matrix_partials_match_central_differences(void **state)
{
    struct oracle_robot robot;
    const double eps = 1e-6;
    (void)state;
    perturbed_robot(&robot);
    for (int trial = 0; trial < 10; ++trial) {
        double q[9];
        random_configuration(q);
        for (int k = 0; k < ORACLE_NQ; ++k) {
            double dm[9][9], m_p[9][9], m_m[9][9], q_p[9], q_m[9];
            memcpy(q_p, q, sizeof(q_p));
            memcpy(q_m, q, sizeof(q_m));
            q_p[k] += eps;
            q_m[k] -= eps;
            oracle_mass_matrix(&robot, q_p, m_p);
            oracle_mass_matrix(&robot, q_m, m_m);
            oracle_mass_matrix_partial(&robot, q, k, dm);
            for (int i = 0; i < ORACLE_NQ; ++i) {
                for (int j = 0; j < ORACLE_NQ; ++j) {
                    assert_close(dm[i][j], (m_p[i][j] - m_m[i][j]) / (2.0 * eps), 1e-9);
                }
            }
        }
    }
}

static void rotor_inertias_add_to_joint_diagonal_only(void **state)
{
    struct oracle_robot robot, with_rotors;
    double q[9], m0[9][9], m1[9][9];
    (void)state;
    oracle_robot_default(&robot);
    with_rotors = robot;
    with_rotors.rotor_drive_kgm2 = 2.0e-4;
    with_rotors.rotor_steer_kgm2 = 5.0e-5;
    random_configuration(q);
    oracle_mass_matrix(&robot, q, m0);
    oracle_mass_matrix(&with_rotors, q, m1);
    for (int i = 0; i < ORACLE_NQ; ++i) {
        for (int j = 0; j < ORACLE_NQ; ++j) {
            double expected = m0[i][j];
            if (i == j && i >= ORACLE_Q_THETA1) {
                expected += 2.0e-4;
            } else if (i == j && i >= ORACLE_Q_PHI1) {
                expected += 5.0e-5;
            }
            assert_close(m1[i][j], expected, 1e-16);
        }
    }
}

/* ---- constraints and basis ---- */

static void constraints_equal_velocity_of_material_contact_point(void **state)
{
    struct oracle_robot robot;
    (void)state;
    perturbed_robot(&robot);
    for (int trial = 0; trial < RANDOM_TRIALS; ++trial) {
        double q[9], q_dot[9], a[6][9];
        random_configuration(q);
        random_rates(q_dot); /* any rates, admissible or not */
        oracle_constraints(&robot, q, a);
        for (int chain = 0; chain < 3; ++chain) {
            double v[3];
            pose_contact_velocity(&robot, q, q_dot, chain, v);
            for (int row = 0; row < 2; ++row) {
                double aq = 0.0;
                for (int k = 0; k < ORACLE_NQ; ++k) {
                    aq += a[2 * chain + row][k] * q_dot[k];
                }
                assert_close(aq, v[row], 1e-9);
            }
            assert_close(v[2], 0.0, 1e-9);
        }
    }
}

static void constraints_annihilate_basis_at_random_configurations(void **state)
{
    struct oracle_robot robot;
    (void)state;
    perturbed_robot(&robot);
    for (int trial = 0; trial < RANDOM_TRIALS; ++trial) {
        double q[9], a[6][9], s[9][3];
        random_configuration(q);
        oracle_constraints(&robot, q, a);
        assert_int_equal(oracle_basis(&robot, q, s), 0);
        for (int row = 0; row < ORACLE_NC; ++row) {
            for (int col = 0; col < ORACLE_NU; ++col) {
                double sum = 0.0;
                for (int k = 0; k < ORACLE_NQ; ++k) {
                    sum += a[row][k] * s[k][col];
                }
                assert_close(sum, 0.0, 1e-12);
            }
        }
    }
}

static void basis_top_rows_are_rotation_by_heading(void **state)
{
    struct oracle_robot robot;
    (void)state;
    oracle_robot_default(&robot);
    for (int trial = 0; trial < RANDOM_TRIALS; ++trial) {
        double q[9], s[9][3];
        random_configuration(q);
        assert_int_equal(oracle_basis(&robot, q, s), 0);
        const double cb = cos(q[ORACLE_Q_BETA]), sb = sin(q[ORACLE_Q_BETA]);
        const double expected[3][3] = {{cb, -sb, 0.0}, {sb, cb, 0.0}, {0.0, 0.0, 1.0}};
        for (int i = 0; i < 3; ++i) {
            for (int j = 0; j < 3; ++j) {
                assert_close(s[i][j], expected[i][j], 1e-15);
            }
        }
    }
}

/* The forward Jacobians (12)-(14) of the paper are correct (SPEC section 2). */
static void joint_rates_satisfy_paper_forward_jacobians(void **state)
{
    struct oracle_robot robot;
    (void)state;
    oracle_robot_default(&robot);
    const double l = robot.l_m, a = robot.a_m, b = robot.b_m, r = robot.r_m, d = robot.d_m;
    for (int trial = 0; trial < RANDOM_TRIALS; ++trial) {
        double q[9], nu[3], rates[9];
        random_configuration(q);
        random_nu(nu);
        assert_int_equal(oracle_joint_rates(&robot, q, nu, rates), 0);
        /* rows of G: vx coefficients of (eta, theta, phi), vy coefficients */
        const double sx[3] = {-a, -a, b};              /* the (1,3) entries */
        const double sy[3] = {l / 2.0, -l / 2.0, 0.0}; /* the (2,3) entries */
        for (int i = 0; i < 3; ++i) {
            const double phi = q[ORACLE_Q_PHI1 + i];
            const double eta_dot = rates[3 * i], theta_dot = rates[3 * i + 1];
            const double phi_dot = rates[3 * i + 2];
            const double vx =
                (-d * sin(phi) + sx[i]) * eta_dot + r * cos(phi) * theta_dot + sx[i] * phi_dot;
            const double vy =
                (-d * cos(phi) + sy[i]) * eta_dot - r * sin(phi) * theta_dot + sy[i] * phi_dot;
            assert_close(vx, nu[0], 1e-12);
            assert_close(vy, nu[1], 1e-12);
            assert_close(eta_dot + phi_dot, nu[2], 1e-12);
        }
    }
}

static void basis_reports_singular_when_caster_offset_is_zero(void **state)
{
    struct oracle_robot robot;
    double q[9] = {0.0}, s[9][3], s_dot[9][3], rates[9], nu_dot[3], gen_force[9] = {0.0};
    const double nu[3] = {0.1, 0.2, 0.3};
    (void)state;
    oracle_robot_default(&robot);
    robot.d_m = 0.0;
    assert_int_equal(oracle_basis(&robot, q, s), -1);
    assert_int_equal(oracle_basis_dot(&robot, q, nu, s_dot), -1);
    assert_int_equal(oracle_joint_rates(&robot, q, nu, rates), -1);
    assert_int_equal(oracle_forward_dynamics(&robot, q, nu, gen_force, nu_dot), -1);
    robot.d_m = 0.025;
    assert_int_equal(oracle_basis(&robot, q, s), 0);
}

static void solve3_solves_and_reports_singular_matrix(void **state)
{
    const double a[3][3] = {{0.0, 2.0, 1.0}, {1.0, 1.0, 0.0}, {3.0, 0.0, 1.0}};
    const double singular[3][3] = {{1.0, 2.0, 3.0}, {2.0, 4.0, 6.0}, {0.0, 1.0, 1.0}};
    const double x_true[3] = {0.5, -1.5, 2.0};
    double b[3], x[3];
    (void)state;
    for (int i = 0; i < 3; ++i) {
        b[i] = a[i][0] * x_true[0] + a[i][1] * x_true[1] + a[i][2] * x_true[2];
    }
    assert_int_equal(oracle_solve3(a, b, x), 0);
    for (int i = 0; i < 3; ++i) {
        assert_close(x[i], x_true[i], 1e-14);
    }
    assert_int_equal(oracle_solve3(singular, b, x), -1);
}

static void constraints_rate_matches_central_differences(void **state)
{
    struct oracle_robot robot;
    const double eps = 1e-5;
    (void)state;
    perturbed_robot(&robot);
    for (int trial = 0; trial < RANDOM_TRIALS; ++trial) {
        double q[9], q_dot[9], q_p[9], q_m[9], a_dot[6][9], a_p[6][9], a_m[6][9];
        random_configuration(q);
        random_rates(q_dot);
        q_plus(q, eps, q_dot, q_p);
        q_plus(q, -eps, q_dot, q_m);
        oracle_constraints_rate(&robot, q, q_dot, a_dot);
        oracle_constraints(&robot, q_p, a_p);
        oracle_constraints(&robot, q_m, a_m);
        for (int i = 0; i < ORACLE_NC; ++i) {
            for (int j = 0; j < ORACLE_NQ; ++j) {
                assert_close(a_dot[i][j], (a_p[i][j] - a_m[i][j]) / (2.0 * eps), 1e-10);
            }
        }
    }
}

static void basis_dot_matches_central_differences_along_motion(void **state)
{
    struct oracle_robot robot;
    const double eps = 1e-6;
    (void)state;
    perturbed_robot(&robot);
    for (int trial = 0; trial < RANDOM_TRIALS; ++trial) {
        double q[9], nu[3], s[9][3], s_dot[9][3], s_p[9][3], s_m[9][3];
        double q_dot[9], q_p[9], q_m[9];
        random_configuration(q);
        random_nu(nu);
        assert_int_equal(oracle_basis(&robot, q, s), 0);
        basis_apply(s, nu, q_dot);
        q_plus(q, eps, q_dot, q_p);
        q_plus(q, -eps, q_dot, q_m);
        assert_int_equal(oracle_basis_dot(&robot, q, nu, s_dot), 0);
        assert_int_equal(oracle_basis(&robot, q_p, s_p), 0);
        assert_int_equal(oracle_basis(&robot, q_m, s_m), 0);
        for (int i = 0; i < ORACLE_NQ; ++i) {
            for (int j = 0; j < ORACLE_NU; ++j) {
                const double numeric = (s_p[i][j] - s_m[i][j]) / (2.0 * eps);
                assert_close(s_dot[i][j], numeric, 1e-6 * (1.0 + fabs(numeric)));
            }
        }
    }
}

/* ---- velocity products ---- */

static void velocity_products_satisfy_power_identity(void **state)
{
    struct oracle_robot robot;
    const double eps = 1e-5;
    (void)state;
    perturbed_robot(&robot);
    for (int trial = 0; trial < RANDOM_TRIALS; ++trial) {
        double q[9], q_dot[9], c[9], q_p[9], q_m[9], m_p[9][9], m_m[9][9];
        random_configuration(q);
        random_rates(q_dot);
        oracle_velocity_products(&robot, q, q_dot, c);
        q_plus(q, eps, q_dot, q_p);
        q_plus(q, -eps, q_dot, q_m);
        oracle_mass_matrix(&robot, q_p, m_p);
        oracle_mass_matrix(&robot, q_m, m_m);
        const double half_qmdq = 0.25 * (quad_form9(m_p, q_dot) - quad_form9(m_m, q_dot)) / eps;
        double qc = 0.0;
        for (int k = 0; k < ORACLE_NQ; ++k) {
            qc += q_dot[k] * c[k];
        }
        assert_close(qc, half_qmdq, 1e-9);
    }
}

/* c_k = (M_dot q_dot)_k - dT/dq_k, the Lagrange velocity terms, all by central differences. */
static void velocity_products_match_lagrange_equations_by_central_differences(void **state)
{
    struct oracle_robot robot;
    const double eps = 1e-5;
    (void)state;
    perturbed_robot(&robot);
    for (int trial = 0; trial < RANDOM_TRIALS; ++trial) {
        double q[9], q_dot[9], c[9], q_p[9], q_m[9], m_p[9][9], m_m[9][9];
        random_configuration(q);
        random_rates(q_dot);
        oracle_velocity_products(&robot, q, q_dot, c);
        q_plus(q, eps, q_dot, q_p);
        q_plus(q, -eps, q_dot, q_m);
        oracle_mass_matrix(&robot, q_p, m_p);
        oracle_mass_matrix(&robot, q_m, m_m);
        for (int k = 0; k < ORACLE_NQ; ++k) {
            double m_dot_q_dot = 0.0, qk_p[9], qk_m[9];
            for (int j = 0; j < ORACLE_NQ; ++j) {
                m_dot_q_dot += (m_p[k][j] - m_m[k][j]) / (2.0 * eps) * q_dot[j];
            }
            memcpy(qk_p, q, sizeof(qk_p));
            memcpy(qk_m, q, sizeof(qk_m));
            qk_p[k] += eps;
            qk_m[k] -= eps;
            const double dt_dq = (oracle_kinetic_energy(&robot, qk_p, q_dot) -
                                  oracle_kinetic_energy(&robot, qk_m, q_dot)) /
                                 (2.0 * eps);
            assert_close(c[k], m_dot_q_dot - dt_dq, 1e-9);
        }
    }
}

/* ---- operational space ---- */

static void operational_terms_independent_of_position_heading_and_wheel_angles(void **state)
{
    struct oracle_robot robot;
    (void)state;
    perturbed_robot(&robot);
    for (int trial = 0; trial < RANDOM_TRIALS; ++trial) {
        double q[9], q2[9], nu[3], i_uu[3][3], h[3], i_uu2[3][3], h2[3];
        random_configuration(q);
        random_nu(nu);
        memcpy(q2, q, sizeof(q2));
        q2[ORACLE_Q_X] = rand_uniform(-5.0, 5.0);
        q2[ORACLE_Q_Y] = rand_uniform(-5.0, 5.0);
        q2[ORACLE_Q_BETA] = rand_uniform(-PI, PI);
        for (int i = 0; i < 3; ++i) {
            q2[ORACLE_Q_THETA1 + i] = rand_uniform(-10.0, 10.0);
        }
        operational(&robot, q, nu, i_uu, h);
        operational(&robot, q2, nu, i_uu2, h2);
        for (int i = 0; i < 3; ++i) {
            for (int j = 0; j < 3; ++j) {
                assert_close(i_uu2[i][j], i_uu[i][j], 1e-12 * (1.0 + fabs(i_uu[i][j])));
            }
            assert_close(h2[i], h[i], 1e-12 * (1.0 + fabs(h[i])));
        }
    }
}

static void operational_power_of_h_equals_half_inertia_rate(void **state)
{
    struct oracle_robot robot;
    const double eps = 1e-6;
    (void)state;
    perturbed_robot(&robot);
    for (int trial = 0; trial < RANDOM_TRIALS; ++trial) {
        double q[9], nu[3], s[9][3], q_dot[9], q_p[9], q_m[9];
        double i_uu[3][3], h[3], i_p[3][3], i_m[3][3], h_unused[3];
        random_configuration(q);
        random_nu(nu);
        operational(&robot, q, nu, i_uu, h);
        assert_int_equal(oracle_basis(&robot, q, s), 0);
        basis_apply(s, nu, q_dot);
        q_plus(q, eps, q_dot, q_p);
        q_plus(q, -eps, q_dot, q_m);
        operational(&robot, q_p, nu, i_p, h_unused);
        operational(&robot, q_m, nu, i_m, h_unused);
        const double expected = 0.25 * (quad_form3(i_p, nu) - quad_form3(i_m, nu)) / eps;
        const double nu_h = nu[0] * h[0] + nu[1] * h[1] + nu[2] * h[2];
        assert_close(nu_h, expected, 1e-8 * (1.0 + fabs(expected)));
    }
}

static void forward_dynamics_reproduces_generalized_force_through_operational_model(void **state)
{
    struct oracle_robot robot;
    (void)state;
    perturbed_robot(&robot);
    for (int trial = 0; trial < RANDOM_TRIALS; ++trial) {
        double q[9], nu[3], gen_force[9], nu_dot[3], s[9][3], i_uu[3][3], h[3], t[3];
        random_configuration(q);
        random_nu(nu);
        random_rates(gen_force);
        assert_int_equal(oracle_forward_dynamics(&robot, q, nu, gen_force, nu_dot), 0);
        assert_int_equal(oracle_operational(&robot, q, nu, nu_dot, i_uu, h, t), 0);
        assert_int_equal(oracle_basis(&robot, q, s), 0);
        for (int row = 0; row < 3; ++row) {
            double stq = 0.0;
            for (int k = 0; k < ORACLE_NQ; ++k) {
                stq += s[k][row] * gen_force[k];
            }
            assert_close(t[row], stq, 1e-12 * (1.0 + fabs(stq)));
        }
    }
}

static void platform_only_robot_is_a_planar_rigid_body(void **state)
{
    struct oracle_robot robot;
    (void)state;
    oracle_robot_default(&robot);
    robot.m_wheel_kg = 0.0;
    robot.m_link_kg = 0.0;
    robot.i_wheel_axle_kgm2 = 0.0;
    robot.i_wheel_z_kgm2 = 0.0;
    robot.i_link_z_kgm2 = 0.0;
    const double mp = robot.m_platform_kg, ip = robot.i_platform_z_kgm2;
    for (int trial = 0; trial < RANDOM_TRIALS; ++trial) {
        double q[9], nu[3], i_uu[3][3], h[3];
        random_configuration(q);
        random_nu(nu);
        operational(&robot, q, nu, i_uu, h);
        const double expected_i[3][3] = {{mp, 0.0, 0.0}, {0.0, mp, 0.0}, {0.0, 0.0, ip}};
        const double expected_h[3] = {-mp * nu[2] * nu[1], mp * nu[2] * nu[0], 0.0};
        for (int i = 0; i < 3; ++i) {
            for (int j = 0; j < 3; ++j) {
                assert_close(i_uu[i][j], expected_i[i][j], 1e-13);
            }
            assert_close(h[i], expected_h[i], 1e-13);
        }
    }
}

static void print_operational(const char *label, const double i_uu[3][3], const double h[3])
{
    print_message("%s I_uu = [%.8g %.8g %.8g; %.8g %.8g %.8g; %.8g %.8g %.8g]\n", label, i_uu[0][0],
                  i_uu[0][1], i_uu[0][2], i_uu[1][0], i_uu[1][1], i_uu[1][2], i_uu[2][0],
                  i_uu[2][1], i_uu[2][2]);
    print_message("%s h    = [%.8g %.8g %.8g]\n", label, h[0], h[1], h[2]);
}

/*
 * Hand computation at the trailing pose phi = (90, 90, 90) deg: every wheel rolls along
 * body -y. Moving along y with phi_dot = 0 carries every body at vy and spins each wheel at
 * vy / r: I_yy = m_p + 3 (m_w + m_l) + 3 I_axle / r^2. Moving along x, each caster swivels at
 * phi_dot = vx / d with its wheel centre at rest and its link CoM at vx p / d:
 * I_xx = m_p + 3 m_l (p/d)^2 + 3 (I_link_z + I_wheel_z) / d^2. By symmetry of the caster,
 * at phi = (0, 0, 0) the roles of x and y swap.
 */
static void default_robot_inertia_matches_hand_computation_and_is_recorded(void **state)
{
    struct oracle_robot robot;
    double i_uu[3][3], h[3];
    const double zero_nu[3] = {0.0, 0.0, 0.0};
    (void)state;
    oracle_robot_default(&robot);
    const double r = robot.r_m, d = robot.d_m, p = robot.p_m;
    const double along = robot.m_platform_kg + 3.0 * (robot.m_wheel_kg + robot.m_link_kg) +
                         3.0 * robot.i_wheel_axle_kgm2 / (r * r);
    const double across = robot.m_platform_kg + 3.0 * robot.m_link_kg * (p / d) * (p / d) +
                          3.0 * (robot.i_link_z_kgm2 + robot.i_wheel_z_kgm2) / (d * d);

    const double q90[9] = {0.0, 0.0, 0.0, 90.0 * DEG, 90.0 * DEG, 90.0 * DEG, 0.0, 0.0, 0.0};
    operational(&robot, q90, zero_nu, i_uu, h);
    print_operational("phi=(90,90,90) deg, nu=0:", i_uu, h);
    assert_close(i_uu[1][1], along, 1e-12);
    assert_close(i_uu[0][0], across, 1e-12);
    assert_close(i_uu[0][1], 0.0, 1e-12);

    const double q0[9] = {0.0};
    operational(&robot, q0, zero_nu, i_uu, h);
    print_operational("phi=(0,0,0) deg, nu=0:", i_uu, h);
    assert_close(i_uu[0][0], along, 1e-12);
    assert_close(i_uu[1][1], across, 1e-12);
    assert_close(i_uu[0][1], 0.0, 1e-12);

    const double q_mixed[9] = {0.0, 0.0, 0.0, 30.0 * DEG, 60.0 * DEG, 90.0 * DEG, 0.0, 0.0, 0.0};
    const double nu[3] = {0.5, -0.3, 1.0};
    operational(&robot, q_mixed, nu, i_uu, h);
    print_operational("phi=(30,60,90) deg, nu=(0.5,-0.3,1.0):", i_uu, h);
    /* power check at this state, so the recorded h is tested too */
    double s[9][3], q_dot[9], q_p[9], q_m[9], i_p[3][3], i_m[3][3], h_unused[3];
    const double eps = 1e-6;
    assert_int_equal(oracle_basis(&robot, q_mixed, s), 0);
    basis_apply(s, nu, q_dot);
    q_plus(q_mixed, eps, q_dot, q_p);
    q_plus(q_mixed, -eps, q_dot, q_m);
    operational(&robot, q_p, nu, i_p, h_unused);
    operational(&robot, q_m, nu, i_m, h_unused);
    assert_close(nu[0] * h[0] + nu[1] * h[1] + nu[2] * h[2],
                 0.25 * (quad_form3(i_p, nu) - quad_form3(i_m, nu)) / eps, 1e-8);
}

/* ---- integration ---- */

static void rk4_without_force_conserves_kinetic_energy(void **state)
{
    struct oracle_robot robot;
    const double dt_s = 1e-4;
    const double gen_force[9] = {0.0};
    (void)state;
    oracle_robot_default(&robot);
    for (int trial = 0; trial < 3; ++trial) {
        double q[9], nu[3];
        random_configuration(q);
        random_nu(nu);
        const double energy0 = operational_energy(&robot, q, nu);
        double worst = 0.0;
        for (int step = 0; step < 10000; ++step) {
            assert_int_equal(oracle_rk4_step(&robot, q, nu, gen_force, dt_s), 0);
            worst = fmax(worst, fabs(operational_energy(&robot, q, nu) - energy0));
        }
        print_message("trial %d: KE %.6e J, worst relative drift %.3e over 1 s\n", trial, energy0,
                      worst / energy0);
        assert_true(worst <= 1e-8 * energy0);
    }
}

/* Power of the generalized force on the admissible motion: nu . (S^T Q). */
static double input_power(const struct oracle_robot *robot, const double q[9], const double nu[3],
                          const double gen_force[9])
{
    double s[9][3], q_dot[9], power = 0.0;
    assert_int_equal(oracle_basis(robot, q, s), 0);
    basis_apply(s, nu, q_dot);
    for (int k = 0; k < ORACLE_NQ; ++k) {
        power += q_dot[k] * gen_force[k];
    }
    return power;
}

enum { POWER_STEPS = 5000 };

static void rk4_with_constant_joint_torques_balances_power(void **state)
{
    struct oracle_robot robot;
    const double dt_s = 1e-4;
    double gen_force[9] = {0.0};
    double energy[POWER_STEPS + 1], power[POWER_STEPS + 1];
    (void)state;
    perturbed_robot(&robot);
    gen_force[ORACLE_Q_PHI1 + 0] = 0.004; /* steering torques, N m */
    gen_force[ORACLE_Q_PHI1 + 1] = -0.003;
    gen_force[ORACLE_Q_THETA1 + 0] = 0.02; /* drive torques, N m */
    gen_force[ORACLE_Q_THETA1 + 1] = -0.015;
    gen_force[ORACLE_Q_THETA1 + 2] = 0.01;
    for (int trial = 0; trial < 3; ++trial) {
        double q[9], nu[3], worst = 0.0, power_scale = 0.0;
        random_configuration(q);
        random_nu(nu);
        for (int step = 0; step <= POWER_STEPS; ++step) {
            if (step > 0) {
                assert_int_equal(oracle_rk4_step(&robot, q, nu, gen_force, dt_s), 0);
            }
            energy[step] = operational_energy(&robot, q, nu);
            power[step] = input_power(&robot, q, nu, gen_force);
            power_scale = fmax(power_scale, fabs(power[step]));
        }
        /* dKE/dt by the fourth-order central difference, so that its own truncation
         * (dt^4) stays far below the tolerance */
        for (int n = 2; n <= POWER_STEPS - 2; ++n) {
            const double dke_dt =
                (energy[n - 2] - 8.0 * energy[n - 1] + 8.0 * energy[n + 1] - energy[n + 2]) /
                (12.0 * dt_s);
            worst = fmax(worst, fabs(dke_dt - power[n]));
        }
        print_message("trial %d: max |P| %.4e W, worst |dKE/dt - P| %.3e W over 0.5 s\n", trial,
                      power_scale, worst);
        assert_true(power_scale > 1e-3);
        assert_true(worst <= 1e-9 * power_scale);
    }
}

/* Every test starts from the same random stream, whatever ran (or failed) before it. */
static int reseed(void **state)
{
    (void)state;
    rng_state = 0x9e3779b97f4a7c15u;
    return 0;
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(mass_matrix_is_symmetric_positive_definite_at_random_configurations,
                               reseed),
        cmocka_unit_test_setup(kinetic_energy_equals_half_qdot_m_qdot, reseed),
        cmocka_unit_test_setup(kinetic_energy_matches_finite_differences_of_body_poses, reseed),
        cmocka_unit_test_setup(mass_matrix_partials_match_central_differences, reseed),
        cmocka_unit_test_setup(rotor_inertias_add_to_joint_diagonal_only, reseed),
        cmocka_unit_test_setup(constraints_equal_velocity_of_material_contact_point, reseed),
        cmocka_unit_test_setup(constraints_annihilate_basis_at_random_configurations, reseed),
        cmocka_unit_test_setup(basis_top_rows_are_rotation_by_heading, reseed),
        cmocka_unit_test_setup(joint_rates_satisfy_paper_forward_jacobians, reseed),
        cmocka_unit_test_setup(basis_reports_singular_when_caster_offset_is_zero, reseed),
        cmocka_unit_test_setup(solve3_solves_and_reports_singular_matrix, reseed),
        cmocka_unit_test_setup(constraints_rate_matches_central_differences, reseed),
        cmocka_unit_test_setup(basis_dot_matches_central_differences_along_motion, reseed),
        cmocka_unit_test_setup(velocity_products_satisfy_power_identity, reseed),
        cmocka_unit_test_setup(velocity_products_match_lagrange_equations_by_central_differences,
                               reseed),
        cmocka_unit_test_setup(operational_terms_independent_of_position_heading_and_wheel_angles,
                               reseed),
        cmocka_unit_test_setup(operational_power_of_h_equals_half_inertia_rate, reseed),
        cmocka_unit_test_setup(
            forward_dynamics_reproduces_generalized_force_through_operational_model, reseed),
        cmocka_unit_test_setup(platform_only_robot_is_a_planar_rigid_body, reseed),
        cmocka_unit_test_setup(default_robot_inertia_matches_hand_computation_and_is_recorded,
                               reseed),
        cmocka_unit_test_setup(rk4_without_force_conserves_kinetic_energy, reseed),
        cmocka_unit_test_setup(rk4_with_constant_joint_torques_balances_power, reseed),
    };
    const int count = (int)(sizeof(tests) / sizeof(tests[0]));
    const int failed = cmocka_run_group_tests(tests, NULL, NULL);
    fflush(stderr); /* cmocka reports on stderr; keep the closing line last */
    printf("%d passed, %d failed\n", count - failed, failed);
    return failed == 0 ? 0 : 1;
}

/*
 * oracle: constrained-multibody model of the three-caster robot, from first
 * principles. The derivation is in docs/oracle.md; the section numbers in the
 * comments below (D1, D2, ...) refer to it.
 */
#include "oracle.h"

#include <math.h>
#include <string.h>

/* A pivot smaller than this fraction of the largest matrix entry counts as singular. */
#define ORACLE_PIVOT_REL 1e-12

void oracle_robot_default(struct oracle_robot *robot)
{
    robot->l_m = 0.173;
    robot->a_m = 0.05;
    robot->b_m = 0.1;
    robot->r_m = 0.025;
    robot->d_m = 0.025;
    robot->h_m = 0.045;
    robot->p_m = 0.0125;
    robot->m_wheel_kg = 0.5;
    robot->m_link_kg = 0.025;
    robot->m_platform_kg = 5.0;
    robot->i_wheel_axle_kgm2 = 1.5625e-4;
    robot->i_wheel_z_kgm2 = 0.78125e-4;
    robot->i_link_z_kgm2 = 2.604e-6;
    robot->i_platform_z_kgm2 = 0.025;
    robot->rotor_drive_kgm2 = 0.0;
    robot->rotor_steer_kgm2 = 0.0;
}

/* ---- geometry (D1) ---- */

static int phi_index(int chain)
{
    return ORACLE_Q_PHI1 + chain;
}

static int theta_index(int chain)
{
    return ORACLE_Q_THETA1 + chain;
}

/* Steering axis A_i in the body frame. */
static void anchor_m(const struct oracle_robot *robot, int chain, double anchor[2])
{
    if (chain == 0) {
        anchor[0] = -0.5 * robot->l_m;
        anchor[1] = -robot->a_m;
    } else if (chain == 1) {
        anchor[0] = 0.5 * robot->l_m;
        anchor[1] = -robot->a_m;
    } else {
        anchor[0] = 0.0;
        anchor[1] = robot->b_m;
    }
}

/* World components R(beta) v of a body-frame vector v. */
static void rotate(double beta_rad, const double v[2], double out[2])
{
    const double cb = cos(beta_rad);
    const double sb = sin(beta_rad);
    out[0] = cb * v[0] - sb * v[1];
    out[1] = sb * v[0] + cb * v[1];
}

/*
 * Velocity Jacobian (world components) of a point fixed in chain `chain` at body
 * position p_b = A_i + rho u(phi_i), u = (cos phi, -sin phi), together with its
 * partial derivatives with respect to beta and phi_i (D2). Any of the outputs may
 * be NULL. Columns not listed are zero:
 *   J[:,X] = (1,0), J[:,Y] = (0,1), J[:,beta] = R J2 p_b, J[:,phi_i] = -rho R e,
 * where J2 = [[0,-1],[1,0]] (k x) and e = (sin phi, cos phi) = -du/dphi.
 */
static void point_jacobian(const struct oracle_robot *robot, const double q[9], int chain,
                           double rho_m, double jac[2][9], double djac_dbeta[2][9],
                           double djac_dphi[2][9])
{
    const double beta = q[ORACLE_Q_BETA];
    const double phi = q[phi_index(chain)];
    const int ip = phi_index(chain);
    double anchor[2];
    double p_b[2], kxp_b[2], u[2], e[2];
    double r_kxp[2], r_p[2], r_u[2], r_e[2];

    anchor_m(robot, chain, anchor);
    u[0] = cos(phi);
    u[1] = -sin(phi);
    e[0] = sin(phi);
    e[1] = cos(phi);
    p_b[0] = anchor[0] + rho_m * u[0];
    p_b[1] = anchor[1] + rho_m * u[1];
    kxp_b[0] = -p_b[1];
    kxp_b[1] = p_b[0];
    rotate(beta, kxp_b, r_kxp);
    rotate(beta, p_b, r_p);
    rotate(beta, u, r_u);
    rotate(beta, e, r_e);

    for (int row = 0; row < 2; ++row) {
        if (jac != NULL) {
            memset(jac[row], 0, sizeof(jac[row]));
            jac[row][ORACLE_Q_X + row] = 1.0;
            jac[row][ORACLE_Q_BETA] = r_kxp[row];
            jac[row][ip] = -rho_m * r_e[row];
        }
        if (djac_dbeta != NULL) {
            /* dR/dbeta = R J2, J2 J2 = -1, J2 e = -u */
            memset(djac_dbeta[row], 0, sizeof(djac_dbeta[row]));
            djac_dbeta[row][ORACLE_Q_BETA] = -r_p[row];
            djac_dbeta[row][ip] = rho_m * r_u[row];
        }
        if (djac_dphi != NULL) {
            /* dp_b/dphi = -rho e, de/dphi = u */
            memset(djac_dphi[row], 0, sizeof(djac_dphi[row]));
            djac_dphi[row][ORACLE_Q_BETA] = rho_m * r_u[row];
            djac_dphi[row][ip] = -rho_m * r_u[row];
        }
    }
}

/* m += mass J^T J for a 2x9 Jacobian J. */
static void add_jtj(double mass_kg, const double jac[2][9], double m[9][9])
{
    for (int i = 0; i < ORACLE_NQ; ++i) {
        for (int j = 0; j < ORACLE_NQ; ++j) {
            m[i][j] += mass_kg * (jac[0][i] * jac[0][j] + jac[1][i] * jac[1][j]);
        }
    }
}

/* dm += mass (dJ^T J + J^T dJ), the derivative of mass J^T J. */
static void add_djtj(double mass_kg, const double jac[2][9], const double djac[2][9],
                     double dm[9][9])
{
    for (int i = 0; i < ORACLE_NQ; ++i) {
        for (int j = 0; j < ORACLE_NQ; ++j) {
            double sum = 0.0;
            for (int row = 0; row < 2; ++row) {
                sum += djac[row][i] * jac[row][j] + jac[row][i] * djac[row][j];
            }
            dm[i][j] += mass_kg * sum;
        }
    }
}

/* Distance from the steering axis A_i to the link centre of mass, along u. */
static double link_com_rho_m(const struct oracle_robot *robot)
{
    return robot->d_m - robot->p_m;
}

/* ---- mass matrix (D3) ---- */

void oracle_mass_matrix(const struct oracle_robot *robot, const double q[9], double m[9][9])
{
    double jac[2][9];

    memset(m, 0, sizeof(double[9][9]));

    /* platform: CoM at C, translation only through X, Y; yaw rate beta_dot */
    m[ORACLE_Q_X][ORACLE_Q_X] += robot->m_platform_kg;
    m[ORACLE_Q_Y][ORACLE_Q_Y] += robot->m_platform_kg;
    m[ORACLE_Q_BETA][ORACLE_Q_BETA] += robot->i_platform_z_kgm2;

    for (int chain = 0; chain < ORACLE_NCHAIN; ++chain) {
        const int ip = phi_index(chain);
        const int it = theta_index(chain);
        /* link and wheel both turn at eta_dot = beta_dot - phi_dot about the vertical */
        const double i_yaw = robot->i_link_z_kgm2 + robot->i_wheel_z_kgm2;

        point_jacobian(robot, q, chain, link_com_rho_m(robot), jac, NULL, NULL);
        add_jtj(robot->m_link_kg, jac, m);
        point_jacobian(robot, q, chain, robot->d_m, jac, NULL, NULL);
        add_jtj(robot->m_wheel_kg, jac, m);

        m[ORACLE_Q_BETA][ORACLE_Q_BETA] += i_yaw;
        m[ORACLE_Q_BETA][ip] -= i_yaw;
        m[ip][ORACLE_Q_BETA] -= i_yaw;
        m[ip][ip] += i_yaw + robot->rotor_steer_kgm2;
        /* wheel spin about its axle (perpendicular to the vertical) and drive rotor */
        m[it][it] += robot->i_wheel_axle_kgm2 + robot->rotor_drive_kgm2;
    }
}

void oracle_mass_matrix_partial(const struct oracle_robot *robot, const double q[9], int k,
                                double dm[9][9])
{
    double jac[2][9], djac_dbeta[2][9], djac_dphi[2][9];
    const double rho[2] = {link_com_rho_m(robot), robot->d_m};
    const double mass[2] = {robot->m_link_kg, robot->m_wheel_kg};

    memset(dm, 0, sizeof(double[9][9]));
    /* The rotational terms have constant coefficients; only the point masses of the
     * links and wheels depend on q, and only through beta and phi_i. */
    for (int chain = 0; chain < ORACLE_NCHAIN; ++chain) {
        if (k != ORACLE_Q_BETA && k != phi_index(chain)) {
            continue;
        }
        for (int body = 0; body < 2; ++body) {
            point_jacobian(robot, q, chain, rho[body], jac, djac_dbeta, djac_dphi);
            add_djtj(mass[body], jac, (k == ORACLE_Q_BETA) ? djac_dbeta : djac_dphi, dm);
        }
    }
}

/* ---- velocity products (D4) ---- */

void oracle_velocity_products(const struct oracle_robot *robot, const double q[9],
                              const double q_dot[9], double c[9])
{
    double dm[9][9][9]; /* dm[k] = dM/dq_k */

    for (int k = 0; k < ORACLE_NQ; ++k) {
        oracle_mass_matrix_partial(robot, q, k, dm[k]);
    }
    for (int k = 0; k < ORACLE_NQ; ++k) {
        double sum = 0.0;
        for (int i = 0; i < ORACLE_NQ; ++i) {
            for (int j = 0; j < ORACLE_NQ; ++j) {
                /* Christoffel symbol of the first kind */
                const double gamma = 0.5 * (dm[j][k][i] + dm[i][k][j] - dm[k][i][j]);
                sum += gamma * q_dot[i] * q_dot[j];
            }
        }
        c[k] = sum;
    }
}

/* ---- rolling constraints (D5) ---- */

void oracle_constraints(const struct oracle_robot *robot, const double q[9], double a[6][9])
{
    const double beta = q[ORACLE_Q_BETA];

    for (int chain = 0; chain < ORACLE_NCHAIN; ++chain) {
        const double phi = q[phi_index(chain)];
        const double u[2] = {cos(phi), -sin(phi)};
        double jac[2][9], r_u[2];

        /* contact point velocity = wheel centre velocity + (eta_dot k + theta_dot e) x (-r k)
         *                        = J_O q_dot - r theta_dot R u */
        point_jacobian(robot, q, chain, robot->d_m, jac, NULL, NULL);
        rotate(beta, u, r_u);
        for (int row = 0; row < 2; ++row) {
            memcpy(a[2 * chain + row], jac[row], sizeof(jac[row]));
            a[2 * chain + row][theta_index(chain)] = -robot->r_m * r_u[row];
        }
    }
}

void oracle_constraints_rate(const struct oracle_robot *robot, const double q[9],
                             const double q_dot[9], double a_dot[6][9])
{
    const double beta = q[ORACLE_Q_BETA];
    const double beta_dot = q_dot[ORACLE_Q_BETA];

    for (int chain = 0; chain < ORACLE_NCHAIN; ++chain) {
        const double phi = q[phi_index(chain)];
        const double phi_dot = q_dot[phi_index(chain)];
        const double e[2] = {sin(phi), cos(phi)};
        double djac_dbeta[2][9], djac_dphi[2][9], r_e[2];

        point_jacobian(robot, q, chain, robot->d_m, NULL, djac_dbeta, djac_dphi);
        rotate(beta, e, r_e);
        for (int row = 0; row < 2; ++row) {
            for (int col = 0; col < ORACLE_NQ; ++col) {
                a_dot[2 * chain + row][col] =
                    djac_dbeta[row][col] * beta_dot + djac_dphi[row][col] * phi_dot;
            }
            /* d/dbeta (-r R u) = -r R J2 u = -r R e; d/dphi (-r R u) = r R e */
            a_dot[2 * chain + row][theta_index(chain)] =
                -robot->r_m * r_e[row] * beta_dot + robot->r_m * r_e[row] * phi_dot;
        }
    }
}

/* ---- linear algebra ---- */

/*
 * Solve a x = b in place for n <= 6 unknowns and nrhs <= 3 right-hand sides by
 * Gaussian elimination with partial pivoting; the solution replaces b.
 */
static int solve_in_place(int n, double a[6][6], int nrhs, double b[6][3])
{
    double scale = 0.0;

    for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
            scale = fmax(scale, fabs(a[i][j]));
        }
    }
    if (!(scale > 0.0)) {
        return -1;
    }
    for (int col = 0; col < n; ++col) {
        int pivot = col;
        for (int row = col + 1; row < n; ++row) {
            if (fabs(a[row][col]) > fabs(a[pivot][col])) {
                pivot = row;
            }
        }
        if (!(fabs(a[pivot][col]) > ORACLE_PIVOT_REL * scale)) {
            return -1;
        }
        if (pivot != col) {
            for (int j = 0; j < n; ++j) {
                const double tmp = a[col][j];
                a[col][j] = a[pivot][j];
                a[pivot][j] = tmp;
            }
            for (int j = 0; j < nrhs; ++j) {
                const double tmp = b[col][j];
                b[col][j] = b[pivot][j];
                b[pivot][j] = tmp;
            }
        }
        for (int row = col + 1; row < n; ++row) {
            const double factor = a[row][col] / a[col][col];
            for (int j = col; j < n; ++j) {
                a[row][j] -= factor * a[col][j];
            }
            for (int j = 0; j < nrhs; ++j) {
                b[row][j] -= factor * b[col][j];
            }
        }
    }
    for (int col = n - 1; col >= 0; --col) {
        for (int j = 0; j < nrhs; ++j) {
            double sum = b[col][j];
            for (int k = col + 1; k < n; ++k) {
                sum -= a[col][k] * b[k][j];
            }
            b[col][j] = sum / a[col][col];
        }
    }
    return 0;
}

int oracle_solve3(const double a[3][3], const double b[3], double x[3])
{
    double a6[6][6] = {{0.0}};
    double b6[6][3] = {{0.0}};

    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
            a6[i][j] = a[i][j];
        }
        b6[i][0] = b[i];
    }
    if (solve_in_place(3, a6, 1, b6) != 0) {
        return -1;
    }
    for (int i = 0; i < 3; ++i) {
        x[i] = b6[i][0];
    }
    return 0;
}

/* ---- velocity basis (D6) ---- */

/* Top 3x3 block of S: (X_dot, Y_dot, beta_dot) = [R(beta) 0; 0 1] nu. */
static void platform_block(double beta_rad, double s_u[3][3])
{
    const double cb = cos(beta_rad);
    const double sb = sin(beta_rad);
    const double block[3][3] = {{cb, -sb, 0.0}, {sb, cb, 0.0}, {0.0, 0.0, 1.0}};
    memcpy(s_u, block, sizeof(block));
}

/* Split A into A_u (columns X, Y, beta) and A_j (columns phi_1..3, theta_1..3). */
static void split_constraints(const double a[6][9], double a_u[6][3], double a_j[6][6])
{
    for (int row = 0; row < ORACLE_NC; ++row) {
        for (int col = 0; col < 3; ++col) {
            a_u[row][col] = a[row][col];
        }
        for (int col = 0; col < 6; ++col) {
            a_j[row][col] = a[row][3 + col];
        }
    }
}

int oracle_basis(const struct oracle_robot *robot, const double q[9], double s[9][3])
{
    double a[6][9], a_u[6][3], a_j[6][6], s_u[3][3], rhs[6][3];

    oracle_constraints(robot, q, a);
    split_constraints(a, a_u, a_j);
    platform_block(q[ORACLE_Q_BETA], s_u);
    /* A_u S_u + A_j S_j = 0  =>  A_j S_j = -A_u S_u */
    for (int row = 0; row < ORACLE_NC; ++row) {
        for (int col = 0; col < ORACLE_NU; ++col) {
            double sum = 0.0;
            for (int k = 0; k < 3; ++k) {
                sum += a_u[row][k] * s_u[k][col];
            }
            rhs[row][col] = -sum;
        }
    }
    if (solve_in_place(ORACLE_NC, a_j, ORACLE_NU, rhs) != 0) {
        return -1;
    }
    for (int col = 0; col < ORACLE_NU; ++col) {
        for (int k = 0; k < 3; ++k) {
            s[k][col] = s_u[k][col];
        }
        for (int k = 0; k < 6; ++k) {
            s[3 + k][col] = rhs[k][col];
        }
    }
    return 0;
}

/* q_dot = S nu */
static void apply_basis(const double s[9][3], const double nu[3], double q_dot[9])
{
    for (int i = 0; i < ORACLE_NQ; ++i) {
        q_dot[i] = s[i][0] * nu[0] + s[i][1] * nu[1] + s[i][2] * nu[2];
    }
}

int oracle_basis_dot(const struct oracle_robot *robot, const double q[9], const double nu[3],
                     double s_dot[9][3])
{
    double s[9][3], q_dot[9], a[6][9], a_dot[6][9], a_u[6][3], a_j[6][6], rhs[6][3];
    const double beta = q[ORACLE_Q_BETA];
    const double w = nu[2];
    const double cb = cos(beta);
    const double sb = sin(beta);
    /* d/dt of the platform block: beta_dot dR/dbeta, beta_dot = w */
    const double s_u_dot[3][3] = {{-sb * w, -cb * w, 0.0}, {cb * w, -sb * w, 0.0}, {0.0, 0.0, 0.0}};

    if (oracle_basis(robot, q, s) != 0) {
        return -1;
    }
    apply_basis(s, nu, q_dot);
    oracle_constraints(robot, q, a);
    oracle_constraints_rate(robot, q, q_dot, a_dot);
    split_constraints(a, a_u, a_j);
    /* d/dt (A S) = A_dot S + A_u S_u_dot + A_j S_j_dot = 0 */
    for (int row = 0; row < ORACLE_NC; ++row) {
        for (int col = 0; col < ORACLE_NU; ++col) {
            double sum = 0.0;
            for (int k = 0; k < ORACLE_NQ; ++k) {
                sum += a_dot[row][k] * s[k][col];
            }
            for (int k = 0; k < 3; ++k) {
                sum += a_u[row][k] * s_u_dot[k][col];
            }
            rhs[row][col] = -sum;
        }
    }
    if (solve_in_place(ORACLE_NC, a_j, ORACLE_NU, rhs) != 0) {
        return -1;
    }
    for (int col = 0; col < ORACLE_NU; ++col) {
        for (int k = 0; k < 3; ++k) {
            s_dot[k][col] = s_u_dot[k][col];
        }
        for (int k = 0; k < 6; ++k) {
            s_dot[3 + k][col] = rhs[k][col];
        }
    }
    return 0;
}

/* ---- kinetic energy, directly from body velocities (D3) ---- */

double oracle_kinetic_energy(const struct oracle_robot *robot, const double q[9],
                             const double q_dot[9])
{
    const double beta = q[ORACLE_Q_BETA];
    const double w = q_dot[ORACLE_Q_BETA];
    const double cb = cos(beta);
    const double sb = sin(beta);
    /* velocity of C in body components: R^T (X_dot, Y_dot) */
    const double vcx = cb * q_dot[ORACLE_Q_X] + sb * q_dot[ORACLE_Q_Y];
    const double vcy = -sb * q_dot[ORACLE_Q_X] + cb * q_dot[ORACLE_Q_Y];
    double energy = 0.5 * robot->m_platform_kg * (vcx * vcx + vcy * vcy) +
                    0.5 * robot->i_platform_z_kgm2 * w * w;

    for (int chain = 0; chain < ORACLE_NCHAIN; ++chain) {
        const double phi = q[phi_index(chain)];
        const double phi_dot = q_dot[phi_index(chain)];
        const double theta_dot = q_dot[theta_index(chain)];
        const double eta_dot = w - phi_dot;
        const double rho[2] = {link_com_rho_m(robot), robot->d_m};
        const double mass[2] = {robot->m_link_kg, robot->m_wheel_kg};
        double anchor[2];

        anchor_m(robot, chain, anchor);
        for (int body = 0; body < 2; ++body) {
            /* body-frame velocity of p_b = A + rho u: v_C + w k x p_b + rho phi_dot du/dphi */
            const double px = anchor[0] + rho[body] * cos(phi);
            const double py = anchor[1] - rho[body] * sin(phi);
            const double vx = vcx - w * py - rho[body] * phi_dot * sin(phi);
            const double vy = vcy + w * px - rho[body] * phi_dot * cos(phi);
            energy += 0.5 * mass[body] * (vx * vx + vy * vy);
        }
        /* wheel omega = eta_dot k + theta_dot e with e horizontal: the cross term vanishes */
        energy += 0.5 * (robot->i_link_z_kgm2 + robot->i_wheel_z_kgm2) * eta_dot * eta_dot;
        energy += 0.5 * robot->i_wheel_axle_kgm2 * theta_dot * theta_dot;
        energy += 0.5 * robot->rotor_drive_kgm2 * theta_dot * theta_dot;
        energy += 0.5 * robot->rotor_steer_kgm2 * phi_dot * phi_dot;
    }
    return energy;
}

/* ---- operational space (D7) ---- */

int oracle_operational(const struct oracle_robot *robot, const double q[9], const double nu[3],
                       const double nu_dot[3], double i_uu[3][3], double h[3], double t[3])
{
    double m[9][9], s[9][3], s_dot[9][3], q_dot[9], c[9], ms[9][3], inner[9];

    if (oracle_basis(robot, q, s) != 0 || oracle_basis_dot(robot, q, nu, s_dot) != 0) {
        return -1;
    }
    oracle_mass_matrix(robot, q, m);
    apply_basis(s, nu, q_dot);
    oracle_velocity_products(robot, q, q_dot, c);

    for (int i = 0; i < ORACLE_NQ; ++i) {
        for (int col = 0; col < ORACLE_NU; ++col) {
            double sum = 0.0;
            for (int k = 0; k < ORACLE_NQ; ++k) {
                sum += m[i][k] * s[k][col];
            }
            ms[i][col] = sum;
        }
        /* inner = M S_dot nu + c */
        inner[i] = c[i];
        for (int k = 0; k < ORACLE_NQ; ++k) {
            const double sdn = s_dot[k][0] * nu[0] + s_dot[k][1] * nu[1] + s_dot[k][2] * nu[2];
            inner[i] += m[i][k] * sdn;
        }
    }
    for (int row = 0; row < ORACLE_NU; ++row) {
        double sum_h = 0.0;
        for (int col = 0; col < ORACLE_NU; ++col) {
            double sum = 0.0;
            for (int k = 0; k < ORACLE_NQ; ++k) {
                sum += s[k][row] * ms[k][col];
            }
            i_uu[row][col] = sum;
        }
        for (int k = 0; k < ORACLE_NQ; ++k) {
            sum_h += s[k][row] * inner[k];
        }
        h[row] = sum_h;
    }
    for (int row = 0; row < ORACLE_NU; ++row) {
        t[row] = h[row];
        for (int col = 0; col < ORACLE_NU; ++col) {
            t[row] += i_uu[row][col] * nu_dot[col];
        }
    }
    return 0;
}

int oracle_joint_rates(const struct oracle_robot *robot, const double q[9], const double nu[3],
                       double rates[9])
{
    double s[9][3], q_dot[9];

    if (oracle_basis(robot, q, s) != 0) {
        return -1;
    }
    apply_basis(s, nu, q_dot);
    for (int chain = 0; chain < ORACLE_NCHAIN; ++chain) {
        const double phi_dot = q_dot[phi_index(chain)];
        rates[3 * chain + 0] = nu[2] - phi_dot;
        rates[3 * chain + 1] = q_dot[theta_index(chain)];
        rates[3 * chain + 2] = phi_dot;
    }
    return 0;
}

/* ---- forward dynamics and integration (D8) ---- */

int oracle_forward_dynamics(const struct oracle_robot *robot, const double q[9], const double nu[3],
                            const double gen_force[9], double nu_dot[3])
{
    const double zero[3] = {0.0, 0.0, 0.0};
    double i_uu[3][3], h[3], t_unused[3], s[9][3], rhs[3];

    if (oracle_operational(robot, q, nu, zero, i_uu, h, t_unused) != 0 ||
        oracle_basis(robot, q, s) != 0) {
        return -1;
    }
    for (int row = 0; row < ORACLE_NU; ++row) {
        double sum = 0.0;
        for (int k = 0; k < ORACLE_NQ; ++k) {
            sum += s[k][row] * gen_force[k];
        }
        rhs[row] = sum - h[row];
    }
    return oracle_solve3(i_uu, rhs, nu_dot);
}

/* State derivative (q_dot, nu_dot) of the plant. */
static int plant_rate(const struct oracle_robot *robot, const double q[9], const double nu[3],
                      const double gen_force[9], double q_dot[9], double nu_dot[3])
{
    double s[9][3];

    if (oracle_basis(robot, q, s) != 0) {
        return -1;
    }
    apply_basis(s, nu, q_dot);
    return oracle_forward_dynamics(robot, q, nu, gen_force, nu_dot);
}

int oracle_rk4_step(const struct oracle_robot *robot, double q[9], double nu[3],
                    const double gen_force[9], double dt_s)
{
    static const double stage_dt[3] = {0.5, 0.5, 1.0};
    static const double weight[4] = {1.0 / 6.0, 2.0 / 6.0, 2.0 / 6.0, 1.0 / 6.0};
    double kq[4][9], knu[4][3], q_stage[9], nu_stage[3];

    if (plant_rate(robot, q, nu, gen_force, kq[0], knu[0]) != 0) {
        return -1;
    }
    for (int stage = 1; stage < 4; ++stage) {
        const double h_s = stage_dt[stage - 1] * dt_s;
        for (int i = 0; i < ORACLE_NQ; ++i) {
            q_stage[i] = q[i] + h_s * kq[stage - 1][i];
        }
        for (int i = 0; i < ORACLE_NU; ++i) {
            nu_stage[i] = nu[i] + h_s * knu[stage - 1][i];
        }
        if (plant_rate(robot, q_stage, nu_stage, gen_force, kq[stage], knu[stage]) != 0) {
            return -1;
        }
    }
    for (int i = 0; i < ORACLE_NQ; ++i) {
        q[i] += dt_s * (weight[0] * kq[0][i] + weight[1] * kq[1][i] + weight[2] * kq[2][i] +
                        weight[3] * kq[3][i]);
    }
    for (int i = 0; i < ORACLE_NU; ++i) {
        nu[i] += dt_s * (weight[0] * knu[0][i] + weight[1] * knu[1][i] + weight[2] * knu[2][i] +
                         weight[3] * knu[3][i]);
    }
    return 0;
}

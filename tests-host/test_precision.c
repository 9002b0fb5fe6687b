/*
 * Float32 against double: the error of every output of dynamics/ against a
 * double-precision reference from the oracle, at 10^4 random states of the
 * acceptance ranges, each held to the bound documented in docs/precision.md.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "distribution.h"
#include "dynamics.h"
#include "impulse.h"
#include "kinematics.h"
#include "oracle.h"
#include "oracle_bridge.h"
#include "rng.h"
#include "testutil.h"

#define NSAMPLE 10000

enum output {
    OUT_G_INV,
    OUT_G_INV_DPHI,
    OUT_G_FWD,
    OUT_G_FWD_DPHI,
    OUT_RATES,
    OUT_ACCELS,
    OUT_NU_LS,
    OUT_RESIDUAL,
    OUT_I_UU,
    OUT_H,
    OUT_T,
    OUT_TAU,
    OUT_NULL_DIR,
    OUT_IMPULSE,
    OUT_N
};

static const struct {
    const char *name;
    const char *unit;
    double bound; /* documented maximum absolute error */
} outputs[OUT_N] = {
    [OUT_G_INV] = {"G_inv", "1/m, 1", 2e-5},
    [OUT_G_INV_DPHI] = {"dG_inv/dphi", "1/m, 1", 2e-5},
    [OUT_G_FWD] = {"G_fwd", "m, 1", 1e-7},
    [OUT_G_FWD_DPHI] = {"dG_fwd/dphi", "m", 1e-8},
    [OUT_RATES] = {"joint rates", "rad/s", 5e-5},
    [OUT_ACCELS] = {"joint accelerations", "rad/s^2", 5e-3},
    [OUT_NU_LS] = {"nu from six encoders", "m/s, rad/s", 1e-5},
    [OUT_RESIDUAL] = {"LS residual (one wheel slipping)", "m/s", 1e-6},
    [OUT_I_UU] = {"I_uu", "kg, kg m, kg m^2", 1e-5},
    [OUT_H] = {"h", "N, N m", 2e-4},
    [OUT_T] = {"T", "N, N m", 2e-4},
    [OUT_TAU] = {"tau (minimum norm)", "N m", 1e-5},
    [OUT_NULL_DIR] = {"null direction", "1", 1e-5},
    [OUT_IMPULSE] = {"impulse", "N s", 1e-4},
};

static double worst[OUT_N];

static void note(enum output o, double a, double b)
{
    worst[o] = fmax(worst[o], fabs(a - b));
}

/* Column c of G_inv in double: the oracle's joint rates for nu = unit vector c. */
static void oracle_g_inv(const struct oracle_robot *robot, const double q[ORACLE_NQ],
                         double g_inv[3][3][3])
{
    for (int c = 0; c < 3; c++) {
        double nu[3] = {0, 0, 0}, rates[9];
        nu[c] = 1.0;
        assert_int_equal(oracle_joint_rates(robot, q, nu, rates), 0);
        for (int chain = 0; chain < 3; chain++) {
            for (int j = 0; j < 3; j++) {
                g_inv[chain][j][c] = rates[3 * chain + j];
            }
        }
    }
}

static void inverse3(const double a[3][3], double inv[3][3])
{
    const double det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) -
                       a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
                       a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            const int i1 = (j + 1) % 3, i2 = (j + 2) % 3, j1 = (i + 1) % 3, j2 = (i + 2) % 3;
            inv[i][j] = (a[i1][j1] * a[i2][j2] - a[i1][j2] * a[i2][j1]) / det;
        }
    }
}

static void measure_one_state(const struct robot_model *model, const struct oracle_robot *robot,
                              struct rng *rng)
{
    float phi[3], nu[3], nu_dot[3];
    testutil_random_state(rng, phi, nu, nu_dot);
    const double nud[3] = {nu[0], nu[1], nu[2]};
    const double nudd[3] = {nu_dot[0], nu_dot[1], nu_dot[2]};
    double q[ORACLE_NQ];
    oracle_bridge_q(phi, q);
    struct kin_trig trig;
    kin_trig_from_phi(&trig, phi);

    /* Jacobians and their phi-derivatives (double reference: central difference at 1e-6). */
    double gi[3][3][3], gi_p[3][3][3], gi_m[3][3][3];
    oracle_g_inv(robot, q, gi);
    for (unsigned chain = 0; chain < ROBOT_NCHAIN; chain++) {
        const double hstep = 1e-6;
        double qp[ORACLE_NQ], qm[ORACLE_NQ];
        memcpy(qp, q, sizeof(qp));
        memcpy(qm, q, sizeof(qm));
        qp[3 + chain] += hstep;
        qm[3 + chain] -= hstep;
        oracle_g_inv(robot, qp, gi_p);
        oracle_g_inv(robot, qm, gi_m);
        float g_inv[3][3], dg_inv[3][3], g[3][3], dg[3][3];
        kin_inverse_jacobian(model, &trig, chain, g_inv);
        kin_inverse_jacobian_dphi(model, &trig, chain, dg_inv);
        kin_forward_jacobian(model, &trig, chain, g);
        kin_forward_jacobian_dphi(model, &trig, chain, dg);
        double gf[3][3], gf_p[3][3], gf_m[3][3];
        inverse3(gi[chain], gf);
        inverse3(gi_p[chain], gf_p);
        inverse3(gi_m[chain], gf_m);
        for (int a = 0; a < 3; a++) {
            for (int b = 0; b < 3; b++) {
                note(OUT_G_INV, (double)g_inv[a][b], gi[chain][a][b]);
                note(OUT_G_INV_DPHI, (double)dg_inv[a][b],
                     (gi_p[chain][a][b] - gi_m[chain][a][b]) / (2 * hstep));
                note(OUT_G_FWD, (double)g[a][b], gf[a][b]);
                note(OUT_G_FWD_DPHI, (double)dg[a][b], (gf_p[a][b] - gf_m[a][b]) / (2 * hstep));
            }
        }
    }

    /* Joint rates and accelerations. */
    float rates[ROBOT_NCHAIN][3], accels[ROBOT_NCHAIN][3];
    kin_inverse(model, &trig, nu, rates);
    kin_inverse_accel(model, &trig, nu_dot, rates, accels);
    double rates_o[9], s[9][3], s_dot[9][3];
    assert_int_equal(oracle_joint_rates(robot, q, nud, rates_o), 0);
    assert_int_equal(oracle_basis(robot, q, s), 0);
    assert_int_equal(oracle_basis_dot(robot, q, nud, s_dot), 0);
    for (int chain = 0; chain < 3; chain++) {
        double acc_phi = 0, acc_theta = 0;
        for (int c = 0; c < 3; c++) {
            acc_phi += s[3 + chain][c] * nudd[c] + s_dot[3 + chain][c] * nud[c];
            acc_theta += s[6 + chain][c] * nudd[c] + s_dot[6 + chain][c] * nud[c];
        }
        for (int j = 0; j < 3; j++) {
            note(OUT_RATES, (double)rates[chain][j], rates_o[3 * chain + j]);
        }
        note(OUT_ACCELS, (double)accels[chain][KIN_ETA], nudd[2] - acc_phi);
        note(OUT_ACCELS, (double)accels[chain][KIN_THETA], acc_theta);
        note(OUT_ACCELS, (double)accels[chain][KIN_PHI], acc_phi);
    }

    /* Least squares from the oracle's (exact) rates, and with wheel 2 slipping. */
    float theta_dot[3], phi_dot[3], est[3], residual;
    for (int chain = 0; chain < 3; chain++) {
        theta_dot[chain] = (float)rates_o[3 * chain + 1];
        phi_dot[chain] = (float)rates_o[3 * chain + 2];
    }
    assert_true(kin_forward_ls(model, &trig, theta_dot, phi_dot, 1.0f, est, &residual));
    for (int a = 0; a < 3; a++) {
        note(OUT_NU_LS, (double)est[a], nud[a]);
    }
    theta_dot[1] += 1.0f;
    assert_true(kin_forward_ls(model, &trig, theta_dot, phi_dot, 1.0f, est, &residual));
    {
        /* Double LS residual of the same six scaled measurements, rows from S. */
        double rows[6][3], meas[6], normal[3][3] = {{0}}, rhs[3] = {0}, x[3];
        for (int chain = 0; chain < 3; chain++) {
            for (int c = 0; c < 3; c++) {
                rows[2 * chain][c] = (double)robot->r_m * s[6 + chain][c];
                rows[2 * chain + 1][c] = (double)robot->d_m * s[3 + chain][c];
            }
            meas[2 * chain] = robot->r_m * (double)theta_dot[chain];
            meas[2 * chain + 1] = robot->d_m * (double)phi_dot[chain];
        }
        for (int k = 0; k < 6; k++) {
            for (int a = 0; a < 3; a++) {
                rhs[a] += rows[k][a] * meas[k];
                for (int b = 0; b < 3; b++) {
                    normal[a][b] += rows[k][a] * rows[k][b];
                }
            }
        }
        assert_int_equal(oracle_solve3(normal, rhs, x), 0);
        double sum = 0;
        for (int k = 0; k < 6; k++) {
            const double e = meas[k] - (rows[k][0] * x[0] + rows[k][1] * x[1] + rows[k][2] * x[2]);
            sum += e * e;
        }
        note(OUT_RESIDUAL, (double)residual, sqrt(sum));
    }

    /* Dynamics. */
    struct kin_jacobians jac;
    kin_jacobians_build(model, &trig, &jac);
    struct dyn_terms terms;
    float t[3];
    dyn_evaluate(model, &jac, nu, rates, &terms);
    dyn_force(&terms, nu_dot, t);
    double i_uu[3][3], h[3], t_o[3];
    assert_int_equal(oracle_operational(robot, q, nud, nudd, i_uu, h, t_o), 0);
    for (int a = 0; a < 3; a++) {
        for (int b = 0; b < 3; b++) {
            note(OUT_I_UU, (double)terms.i_uu[a][b], i_uu[a][b]);
        }
        note(OUT_H, (double)terms.h[a], h[a]);
        note(OUT_T, (double)t[a], t_o[a]);
    }

    /* Distribution: minimum-norm torques for the oracle's T, from S's rows in double. */
    struct distribution_map map;
    assert_true(distribution_build(&jac, &map));
    const float tf[3] = {(float)t_o[0], (float)t_o[1], (float)t_o[2]};
    float tau[DISTRIBUTION_NMOTOR];
    distribution_apply(&map, tf, 0.0f, tau);
    static const int motor_rows[4] = {6, 3, 7, 4};
    double gram[3][3] = {{0}}, y[3];
    for (int k = 0; k < 4; k++) {
        for (int a = 0; a < 3; a++) {
            for (int b = 0; b < 3; b++) {
                gram[a][b] += s[motor_rows[k]][a] * s[motor_rows[k]][b];
            }
        }
    }
    const double td[3] = {(double)tf[0], (double)tf[1], (double)tf[2]};
    assert_int_equal(oracle_solve3(gram, td, y), 0);
    for (int k = 0; k < 4; k++) {
        const double want =
            s[motor_rows[k]][0] * y[0] + s[motor_rows[k]][1] * y[1] + s[motor_rows[k]][2] * y[2];
        note(OUT_TAU, (double)tau[k], want);
    }
    {
        /* The null direction must be orthogonal to every column of the double G_a. */
        double g_n[3] = {0, 0, 0};
        for (int k = 0; k < 4; k++) {
            for (int a = 0; a < 3; a++) {
                g_n[a] += (double)map.null_dir[k] * s[motor_rows[k]][a];
            }
        }
        /* Columns have size ~ 1/r = 40: divide to get the angle to the true null space. */
        note(OUT_NULL_DIR, testutil_max_abs(g_n, 3) / 40.0, 0.0);
    }

    /* Impulse along a random translational normal. */
    const double ang = rng_uniform(rng, -M_PI, M_PI);
    const float n[3] = {(float)cos(ang), (float)sin(ang), 0.0f};
    float impulse;
    assert_true(impulse_compute(terms.i_uu, n, nu, 0.8f, NULL, &impulse));
    const double nd[3] = {n[0], n[1], n[2]};
    double x[3];
    assert_int_equal(oracle_solve3(i_uu, nd, x), 0);
    const double vn = nud[0] * nd[0] + nud[1] * nd[1];
    note(OUT_IMPULSE, (double)impulse, -1.8 * vn / (nd[0] * x[0] + nd[1] * x[1]));
}

static void every_output_is_within_its_float_error_bound(void **state)
{
    (void)state;
    struct robot_params params;
    robot_params_default(&params);
    struct robot_model model;
    assert_int_equal(robot_model_init(&model, &params, true), ROBOT_PARAMS_OK);
    struct oracle_robot robot;
    oracle_bridge_robot(&params, true, &robot);
    struct rng rng;
    rng_seed(&rng, 51);
    memset(worst, 0, sizeof(worst));
    for (int k = 0; k < NSAMPLE; k++) {
        measure_one_state(&model, &robot, &rng);
    }
    print_message("| output | unit | max abs error (float vs double) | bound |\n");
    print_message("|---|---|---|---|\n");
    int over = 0;
    for (int o = 0; o < OUT_N; o++) {
        print_message("| %s | %s | %.2g | %.0e |\n", outputs[o].name, outputs[o].unit, worst[o],
                      outputs[o].bound);
        if (!(worst[o] <= outputs[o].bound)) {
            over++;
        }
    }
    assert_int_equal(over, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(every_output_is_within_its_float_error_bound),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

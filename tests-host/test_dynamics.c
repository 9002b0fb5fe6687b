/*
 * The closed-form operational dynamics of dynamics/ against the independent
 * constrained-multibody oracle (tests-host/oracle/).
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "dynamics.h"
#include "kinematics.h"
#include "oracle.h"
#include "oracle_bridge.h"
#include "rng.h"
#include "testutil.h"

#define NSAMPLE 10000

struct fixture {
    struct robot_params params;
    struct robot_model model;
    struct oracle_robot robot;
    const char *name;
};

static void make_fixture(enum testutil_robot which, bool wheel_dynamics, struct fixture *f)
{
    f->name = testutil_robot(which, &f->params);
    assert_int_equal(robot_model_init(&f->model, &f->params, wheel_dynamics), ROBOT_PARAMS_OK);
    oracle_bridge_robot(&f->params, wheel_dynamics, &f->robot);
}

/* Closed form at one state, in float. */
static void closed_form(const struct robot_model *model, const float phi[3], const float nu[3],
                        const float nu_dot[3], struct dyn_terms *terms, float t[3])
{
    struct kin_trig trig;
    float rates[ROBOT_NCHAIN][3];
    kin_trig_from_phi(&trig, phi);
    struct kin_jacobians jac;
    kin_jacobians_build(model, &trig, &jac);
    kin_inverse(model, &trig, nu, rates);
    dyn_evaluate(model, &jac, nu, rates, terms);
    dyn_force(terms, nu_dot, t);
    /* The control step's fused route gives the same bits. */
    float t_fused[3];
    dyn_force_geometry(model, &jac.geom, nu, rates, nu_dot, t_fused);
    assert_memory_equal(t_fused, t, sizeof(t_fused));
}

struct errors {
    double inertia_rel; /* max |dI_ij| / sqrt(I_ii I_jj) */
    double force_rel;   /* max |dT_i| / (sum_j |I_ij nu_dot_j| + |h_i|) */
    double h_abs;       /* max |dh_i| */
};

static void compare_at_random_states(const struct fixture *f, uint64_t seed, struct errors *err)
{
    struct rng rng;
    rng_seed(&rng, seed);
    memset(err, 0, sizeof(*err));
    for (int k = 0; k < NSAMPLE; k++) {
        float phi[3], nu[3], nu_dot[3];
        testutil_random_state(&rng, phi, nu, nu_dot);
        struct dyn_terms terms;
        float t[3];
        closed_form(&f->model, phi, nu, nu_dot, &terms, t);

        double q[ORACLE_NQ], i_uu[3][3], h[3], t_o[3];
        const double nud[3] = {nu[0], nu[1], nu[2]};
        const double nudd[3] = {nu_dot[0], nu_dot[1], nu_dot[2]};
        oracle_bridge_q(phi, q);
        /* X, Y, beta and the wheel angles must not matter: vary them. */
        q[ORACLE_Q_X] = rng_uniform(&rng, -10.0, 10.0);
        q[ORACLE_Q_Y] = rng_uniform(&rng, -10.0, 10.0);
        q[ORACLE_Q_BETA] = rng_uniform(&rng, -M_PI, M_PI);
        q[ORACLE_Q_THETA1] = rng_uniform(&rng, -100.0, 100.0);
        assert_int_equal(oracle_operational(&f->robot, q, nud, nudd, i_uu, h, t_o), 0);
        for (int a = 0; a < 3; a++) {
            double size = fabs(h[a]);
            for (int b = 0; b < 3; b++) {
                const double scale = sqrt(i_uu[a][a] * i_uu[b][b]);
                err->inertia_rel =
                    fmax(err->inertia_rel, fabs((double)terms.i_uu[a][b] - i_uu[a][b]) / scale);
                size += fabs(i_uu[a][b] * nudd[b]);
            }
            err->force_rel = fmax(err->force_rel, fabs((double)t[a] - t_o[a]) / size);
            err->h_abs = fmax(err->h_abs, fabs((double)terms.h[a] - h[a]));
        }
    }
}

static void check_robot(enum testutil_robot which, uint64_t seed)
{
    struct fixture f;
    make_fixture(which, true, &f);
    struct errors err;
    compare_at_random_states(&f, seed, &err);
    print_message("%-13s vs oracle at %d states: I_uu %.3g (of sqrt(IiiIjj)), T %.3g (of its "
                  "terms), max |dh| %.3g N\n",
                  f.name, NSAMPLE, err.inertia_rel, err.force_rel, err.h_abs);
    assert_true(err.inertia_rel <= 1e-4);
    assert_true(err.force_rel <= 1e-3);
}

static void default_robot_matches_oracle_at_1e4_states(void **state)
{
    (void)state;
    check_robot(TESTUTIL_DEFAULT, 11);
}

static void heavy_wheels_match_oracle_at_1e4_states(void **state)
{
    (void)state;
    check_robot(TESTUTIL_HEAVY_WHEELS, 12);
}

static void long_link_offset_matches_oracle_at_1e4_states(void **state)
{
    (void)state;
    check_robot(TESTUTIL_LONG_LINK, 13);
}

static void rotor_inertias_match_oracle_at_1e4_states(void **state)
{
    (void)state;
    check_robot(TESTUTIL_ROTORS, 14);
}

static void platform_only_switch_matches_massless_wheel_oracle(void **state)
{
    (void)state;
    struct fixture f;
    make_fixture(TESTUTIL_HEAVY_WHEELS, false, &f);
    struct errors err;
    compare_at_random_states(&f, 15, &err);
    assert_true(err.inertia_rel <= 1e-6);
    assert_true(err.force_rel <= 1e-5);
    /* And it is the bare platform: diag(m, m, I) with the rotating-frame force. */
    const float phi[3] = {0.5f, 1.5f, -2.5f}, nu[3] = {0.4f, -0.3f, 1.2f}, nu_dot[3] = {0, 0, 0};
    struct dyn_terms terms;
    float t[3];
    closed_form(&f.model, phi, nu, nu_dot, &terms, t);
    assert_float_equal(terms.i_uu[0][0], f.params.m_platform_kg, 0.0f);
    assert_float_equal(terms.i_uu[2][2], f.params.i_platform_z_kgm2, 0.0f);
    assert_float_equal(terms.i_uu[0][1], 0.0f, 0.0f);
    assert_float_equal(terms.h[0], -f.params.m_platform_kg * nu[2] * nu[1], 1e-6f);
    assert_float_equal(terms.h[1], f.params.m_platform_kg * nu[2] * nu[0], 1e-6f);
    assert_float_equal(terms.h[2], 0.0f, 0.0f);
}

static void wheel_dynamics_change_the_model_measurably(void **state)
{
    (void)state;
    /* Sanity of the switch itself: the wheels are not negligible for the default robot. */
    struct fixture full, bare;
    make_fixture(TESTUTIL_DEFAULT, true, &full);
    make_fixture(TESTUTIL_DEFAULT, false, &bare);
    const float phi[3] = {1.5707964f, 1.5707964f, 1.5707964f}, nu[3] = {0, 0.5f, 0.1f};
    const float nu_dot[3] = {0, 0, 0};
    struct dyn_terms tf, tb;
    float t[3];
    closed_form(&full.model, phi, nu, nu_dot, &tf, t);
    closed_form(&bare.model, phi, nu, nu_dot, &tb, t);
    print_message("phi = 90,90,90 deg: I_uu full diag %.5f %.5f %.6f, platform %.5f %.5f %.6f\n",
                  (double)tf.i_uu[0][0], (double)tf.i_uu[1][1], (double)tf.i_uu[2][2],
                  (double)tb.i_uu[0][0], (double)tb.i_uu[1][1], (double)tb.i_uu[2][2]);
    assert_true(tf.i_uu[0][0] > tb.i_uu[0][0] * 1.05f || tf.i_uu[1][1] > tb.i_uu[1][1] * 1.05f);
    assert_true(tf.i_uu[2][2] > tb.i_uu[2][2] * 1.2f);
}

/*
 * Along oracle trajectories with constant joint torques, the closed form's
 * power nu . T (T from the oracle's accelerations) equals the rate of change
 * of its own kinetic energy, and T equals the applied S^T Q.
 */
static void power_balance_holds_along_oracle_trajectories(void **state)
{
    (void)state;
    for (int which = 0; which < TESTUTIL_NROBOT; which++) {
        struct fixture f;
        make_fixture((enum testutil_robot)which, true, &f);
        struct rng rng;
        rng_seed(&rng, 21 + (uint64_t)which);
        double worst_power = 0.0, worst_force = 0.0;
        for (int traj = 0; traj < 8; traj++) {
            float phi0[3], nu0[3], unused[3];
            testutil_random_state(&rng, phi0, nu0, unused);
            double q[ORACLE_NQ], nu[3] = {nu0[0], nu0[1], nu0[2]}, gen[ORACLE_NQ] = {0};
            oracle_bridge_q(phi0, q);
            /* Steering and drive torques of the four motors (phi1, phi2, theta1, theta2). */
            gen[3] = rng_uniform(&rng, -0.05, 0.05);
            gen[4] = rng_uniform(&rng, -0.05, 0.05);
            gen[6] = rng_uniform(&rng, -0.3, 0.3);
            gen[7] = rng_uniform(&rng, -0.3, 0.3);
            const double dt = 1e-3;
            enum { NSTEP = 400 };
            double ke[NSTEP], power[NSTEP];
            for (int step = 0; step < NSTEP; step++) {
                double nu_dot[3], s[9][3];
                assert_int_equal(oracle_forward_dynamics(&f.robot, q, nu, gen, nu_dot), 0);
                assert_int_equal(oracle_basis(&f.robot, q, s), 0);
                const float phi[3] = {(float)q[3], (float)q[4], (float)q[5]};
                const float nuf[3] = {(float)nu[0], (float)nu[1], (float)nu[2]};
                const float nudf[3] = {(float)nu_dot[0], (float)nu_dot[1], (float)nu_dot[2]};
                struct dyn_terms terms;
                float t[3];
                closed_form(&f.model, phi, nuf, nudf, &terms, t);
                double t_applied[3] = {0, 0, 0};
                double t_scale = 0.0;
                for (int a = 0; a < 3; a++) {
                    for (int row = 0; row < 9; row++) {
                        t_applied[a] += s[row][a] * gen[row];
                        t_scale += fabs(s[row][a] * gen[row]);
                    }
                }
                for (int a = 0; a < 3; a++) {
                    worst_force = fmax(worst_force, fabs((double)t[a] - t_applied[a]) /
                                                        (t_scale + fabs((double)terms.h[a])));
                }
                ke[step] = (double)dyn_kinetic_energy(&terms, nuf);
                power[step] = (double)(nuf[0] * t[0] + nuf[1] * t[1] + nuf[2] * t[2]);
                assert_int_equal(oracle_rk4_step(&f.robot, q, nu, gen, dt), 0);
            }
            /* Judged against the trajectory's power level: float KE rounds at ~1e-7. */
            const double power_scale = testutil_max_abs(power, NSTEP);
            for (int step = 1; step + 1 < NSTEP; step++) {
                const double dke = (ke[step + 1] - ke[step - 1]) / (2.0 * dt);
                worst_power = fmax(worst_power, fabs(dke - power[step]) / power_scale);
            }
        }
        print_message("%-13s power balance: max |dKE/dt - nu.T| %.3g (relative), "
                      "max |T - S^T Q| %.3g (relative)\n",
                      f.name, worst_power, worst_force);
        assert_true(worst_power < 2e-3);
        assert_true(worst_force < 1e-3);
    }
}

/* --- The paper's minimum-coordinate choice (theta1, theta2, phi3), appendix A.3. --- */

/* Column j (eta, theta, phi) of chain i's forward Jacobian, eqs. (12)-(14), in double. */
static void paper_column(const struct robot_params *p, int chain, int j, double phi, double g[3])
{
    const double ax[3] = {-0.5 * (double)p->l_m, 0.5 * (double)p->l_m, 0.0};
    const double ay[3] = {-(double)p->a_m, -(double)p->a_m, (double)p->b_m};
    const double s = sin(phi), c = cos(phi), d = (double)p->d_m, r = (double)p->r_m;
    if (j == 0) {
        g[0] = -d * s + ay[chain];
        g[1] = -d * c - ax[chain];
        g[2] = 1.0;
    } else if (j == 1) {
        g[0] = r * c;
        g[1] = -r * s;
        g[2] = 0.0;
    } else {
        g[0] = ay[chain];
        g[1] = -ax[chain];
        g[2] = 1.0;
    }
}

/* J_p of eq. (A7) for dependent joints (eta1, phi1, eta2, phi2, eta3, theta3). */
static void paper_jp(const struct robot_params *p, const double phi[3], double jp[6][6])
{
    memset(jp, 0, sizeof(double) * 36);
    double col[3];
    const struct {
        int chain, joint, block_rows, column;
        double sign;
    } entries[] = {
        {0, 0, 0, 0, 1.0}, {0, 2, 0, 1, 1.0}, {1, 0, 0, 2, -1.0}, {1, 2, 0, 3, -1.0},
        {0, 0, 1, 0, 1.0}, {0, 2, 1, 1, 1.0}, {2, 0, 1, 4, -1.0}, {2, 1, 1, 5, -1.0},
    };
    for (size_t e = 0; e < sizeof(entries) / sizeof(entries[0]); e++) {
        paper_column(p, entries[e].chain, entries[e].joint, phi[entries[e].chain], col);
        for (int r = 0; r < 3; r++) {
            jp[3 * entries[e].block_rows + r][entries[e].column] = entries[e].sign * col[r];
        }
    }
}

/* Determinant by Gaussian elimination with partial pivoting. */
static double det6(double m[6][6])
{
    double det = 1.0;
    for (int c = 0; c < 6; c++) {
        int piv = c;
        for (int r = c + 1; r < 6; r++) {
            if (fabs(m[r][c]) > fabs(m[piv][c])) {
                piv = r;
            }
        }
        if (m[piv][c] == 0.0) {
            return 0.0;
        }
        if (piv != c) {
            for (int k = 0; k < 6; k++) {
                const double t = m[c][k];
                m[c][k] = m[piv][k];
                m[piv][k] = t;
            }
            det = -det;
        }
        det *= m[c][c];
        for (int r = c + 1; r < 6; r++) {
            const double f = m[r][c] / m[c][c];
            for (int k = c; k < 6; k++) {
                m[r][k] -= f * m[c][k];
            }
        }
    }
    return det;
}

static double jp_det(const struct robot_params *p, const double phi[3])
{
    double jp[6][6];
    paper_jp(p, phi, jp);
    return det6(jp);
}

static void noc_singularities_leave_this_model_finite_and_exact(void **state)
{
    (void)state;
    struct fixture f;
    make_fixture(TESTUTIL_DEFAULT, true, &f);
    /* Find where det J_p changes sign along phi3 and refine by bisection. */
    int found = 0;
    double worst_inertia = 0.0, max_det_ratio = 0.0, min_det_ratio = 1e300;
    for (int i = 0; i < 12 && found < 20; i++) {
        for (int j = 0; j < 12 && found < 20; j++) {
            double phi[3] = {-M_PI + (i + 0.5) * M_PI / 6, -M_PI + (j + 0.5) * M_PI / 6, -M_PI};
            const double det_typ = fabs(jp_det(&f.params, (double[3]){phi[0], phi[1], 0.3}));
            double lo = -M_PI, dlo = jp_det(&f.params, phi);
            for (int k = 1; k <= 72; k++) {
                const double hi = -M_PI + k * M_PI / 36;
                phi[2] = hi;
                const double dhi = jp_det(&f.params, phi);
                if ((dlo < 0) != (dhi < 0)) {
                    double a = lo, b = hi, da = dlo;
                    for (int it = 0; it < 80; it++) {
                        const double mid = 0.5 * (a + b);
                        phi[2] = mid;
                        const double dm = jp_det(&f.params, phi);
                        if ((dm < 0) == (da < 0)) {
                            a = mid;
                            da = dm;
                        } else {
                            b = mid;
                        }
                    }
                    phi[2] = 0.5 * (a + b);
                    const double ratio = fabs(jp_det(&f.params, phi)) / fmax(det_typ, 1e-300);
                    max_det_ratio = fmax(max_det_ratio, ratio);
                    min_det_ratio = fmin(min_det_ratio, ratio);
                    /* There the operational-space model is finite and equals the oracle. */
                    const float phif[3] = {(float)phi[0], (float)phi[1], (float)phi[2]};
                    const float nu[3] = {0.3f, 0.4f, 0.5f}, nu_dot[3] = {0.5f, -0.2f, 1.0f};
                    struct dyn_terms terms;
                    float t[3];
                    closed_form(&f.model, phif, nu, nu_dot, &terms, t);
                    double q[ORACLE_NQ], i_uu[3][3], h[3], t_o[3];
                    const double nud[3] = {0.3, 0.4, 0.5}, nudd[3] = {0.5, -0.2, 1.0};
                    oracle_bridge_q(phif, q);
                    assert_int_equal(oracle_operational(&f.robot, q, nud, nudd, i_uu, h, t_o), 0);
                    for (int a2 = 0; a2 < 3; a2++) {
                        assert_true(isfinite(t[a2]) && isfinite(terms.h[a2]));
                        for (int b2 = 0; b2 < 3; b2++) {
                            worst_inertia = fmax(worst_inertia,
                                                 fabs((double)terms.i_uu[a2][b2] - i_uu[a2][b2]) /
                                                     sqrt(i_uu[a2][a2] * i_uu[b2][b2]));
                        }
                    }
                    found++;
                    break;
                }
                lo = hi;
                dlo = dhi;
            }
        }
    }
    print_message("NOC (theta1, theta2, phi3): %d singular configurations found; |det J_p| there "
                  "is %.2g..%.2g of its typical size; this model's I_uu error there %.3g\n",
                  found, min_det_ratio, max_det_ratio, worst_inertia);
    assert_true(found >= 10);
    assert_true(max_det_ratio < 1e-9);
    assert_true(worst_inertia < 1e-4);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(default_robot_matches_oracle_at_1e4_states),
        cmocka_unit_test(heavy_wheels_match_oracle_at_1e4_states),
        cmocka_unit_test(long_link_offset_matches_oracle_at_1e4_states),
        cmocka_unit_test(rotor_inertias_match_oracle_at_1e4_states),
        cmocka_unit_test(platform_only_switch_matches_massless_wheel_oracle),
        cmocka_unit_test(wheel_dynamics_change_the_model_measurably),
        cmocka_unit_test(power_balance_holds_along_oracle_trajectories),
        cmocka_unit_test(noc_singularities_leave_this_model_finite_and_exact),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

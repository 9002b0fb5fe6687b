/*
 * Torque distribution onto the four driven joints, and the actuation map's
 * conditioning over the steering torus.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "distribution.h"
#include "kinematics.h"
#include "oracle.h"
#include "oracle_bridge.h"
#include "rng.h"
#include "testutil.h"

#define GRID_STEP_RAD 0.10471975511965977 /* 6 degrees */

static void torques_reproduce_the_operational_force(void **state)
{
    (void)state;
    const struct robot_model model = testutil_model(TESTUTIL_DEFAULT, true);
    struct rng rng;
    rng_seed(&rng, 31);
    double worst = 0.0, worst_null = 0.0;
    for (int k = 0; k < 10000; k++) {
        float phi[3], nu[3], nu_dot[3];
        testutil_random_state(&rng, phi, nu, nu_dot);
        const float t[3] = {(float)rng_uniform(&rng, -20, 20), (float)rng_uniform(&rng, -20, 20),
                            (float)rng_uniform(&rng, -2, 2)};
        const float k_null = (float)rng_uniform(&rng, -0.5, 0.5);
        struct kin_trig trig;
        kin_trig_from_phi(&trig, phi);
        struct kin_jacobians jac;
        kin_jacobians_build(&model, &trig, &jac);
        struct distribution_map map;
        assert_true(distribution_build(&jac, &map));
        float tau[DISTRIBUTION_NMOTOR], tau_null[DISTRIBUTION_NMOTOR];
        distribution_apply(&map, t, 0.0f, tau);
        distribution_apply(&map, t, k_null, tau_null);
        const double scale = fabs((double)t[0]) + fabs((double)t[1]) + 10.0 * fabs((double)t[2]);
        for (int a = 0; a < 3; a++) {
            double back = 0.0, back_null = 0.0;
            for (int m = 0; m < DISTRIBUTION_NMOTOR; m++) {
                back += (double)map.g_a[m][a] * (double)tau[m];
                back_null += (double)map.g_a[m][a] * (double)tau_null[m];
            }
            const double w = a == 2 ? 10.0 : 1.0; /* moments weigh like forces at 0.1 m */
            worst = fmax(worst, w * fabs(back - (double)t[a]) / scale);
            worst_null = fmax(worst_null, w * fabs(back_null - (double)t[a]) / scale);
        }
    }
    print_message("max relative |G_a^T tau - T|: minimum norm %.3g, with null-space part %.3g\n",
                  worst, worst_null);
    assert_true(worst < 1e-5);
    assert_true(worst_null < 1e-5);
}

static void null_direction_is_unit_and_changes_no_force(void **state)
{
    (void)state;
    const struct robot_model model = testutil_model(TESTUTIL_DEFAULT, true);
    struct rng rng;
    rng_seed(&rng, 32);
    for (int k = 0; k < 10000; k++) {
        float phi[3], nu[3], nu_dot[3];
        testutil_random_state(&rng, phi, nu, nu_dot);
        struct kin_trig trig;
        kin_trig_from_phi(&trig, phi);
        struct kin_jacobians jac;
        kin_jacobians_build(&model, &trig, &jac);
        struct distribution_map map;
        assert_true(distribution_build(&jac, &map));
        double norm = 0.0;
        for (int m = 0; m < DISTRIBUTION_NMOTOR; m++) {
            norm += (double)map.null_dir[m] * (double)map.null_dir[m];
        }
        assert_true(fabs(sqrt(norm) - 1.0) < 1e-6);
        for (int a = 0; a < 3; a++) {
            double g_n = 0.0, col = 0.0;
            for (int m = 0; m < DISTRIBUTION_NMOTOR; m++) {
                g_n += (double)map.g_a[m][a] * (double)map.null_dir[m];
                col += fabs((double)map.g_a[m][a]);
            }
            assert_true(fabs(g_n) < 1e-6 * col);
        }
        /* The minimum-norm solution has no component along n. */
        const float t[3] = {3.0f, -4.0f, 0.5f};
        float tau[DISTRIBUTION_NMOTOR];
        distribution_apply(&map, t, 0.0f, tau);
        double along = 0.0, size = 0.0;
        for (int m = 0; m < DISTRIBUTION_NMOTOR; m++) {
            along += (double)tau[m] * (double)map.null_dir[m];
            size += fabs((double)tau[m]);
        }
        assert_true(fabs(along) < 1e-5 * size);
    }
}

/* Smallest singular value of the rows of a map (n rows of 3). */
static double sigma_min(const float rows[][3], int n)
{
    double gram[3][3] = {{0}};
    for (int k = 0; k < n; k++) {
        for (int a = 0; a < 3; a++) {
            for (int b = 0; b < 3; b++) {
                gram[a][b] += (double)rows[k][a] * (double)rows[k][b];
            }
        }
    }
    return sqrt(fmax(0.0, testutil_sym3_min_eigenvalue(gram)));
}

static void four_motor_map_is_never_singular_on_the_steering_torus(void **state)
{
    (void)state;
    const struct robot_model model = testutil_model(TESTUTIL_DEFAULT, true);
    double lowest = 1e300, highest_min_tau_gain = 0.0;
    int at[3] = {0, 0, 0};
    for (int i = 0; i < 60; i++) {
        for (int j = 0; j < 60; j++) {
            for (int k = 0; k < 60; k++) {
                const float phi[3] = {(float)(i * GRID_STEP_RAD), (float)(j * GRID_STEP_RAD),
                                      (float)(k * GRID_STEP_RAD)};
                struct kin_trig trig;
                kin_trig_from_phi(&trig, phi);
                struct kin_jacobians jac;
                kin_jacobians_build(&model, &trig, &jac);
                struct distribution_map map;
                assert_true(distribution_build(&jac, &map));
                const double s = sigma_min((const float(*)[3])map.g_a, DISTRIBUTION_NMOTOR);
                if (s < lowest) {
                    lowest = s;
                    at[0] = 6 * i;
                    at[1] = 6 * j;
                    at[2] = 6 * k;
                }
                highest_min_tau_gain = fmax(highest_min_tau_gain, 1.0 / s);
            }
        }
    }
    print_message("four motors (drive1, steer1, drive2, steer2): smallest singular value %.4f "
                  "at phi = (%d, %d, %d) deg on the 6-degree grid; |tau| <= %.4f |T|\n",
                  lowest, at[0], at[1], at[2], highest_min_tau_gain);
    assert_true(lowest > 3.0);
}

static double three_motor_det(const struct robot_model *model, const double phi[3])
{
    const float phif[3] = {(float)phi[0], (float)phi[1], (float)phi[2]};
    struct kin_trig trig;
    kin_trig_from_phi(&trig, phif);
    float g1[3][3], g2[3][3], g3[3][3];
    kin_inverse_jacobian(model, &trig, 0, g1);
    kin_inverse_jacobian(model, &trig, 1, g2);
    kin_inverse_jacobian(model, &trig, 2, g3);
    double r[3][3];
    for (int c = 0; c < 3; c++) {
        r[0][c] = (double)g1[KIN_THETA][c];
        r[1][c] = (double)g2[KIN_THETA][c];
        r[2][c] = (double)g3[KIN_PHI][c];
    }
    return r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1]) -
           r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0]) +
           r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0]);
}

static void three_motor_map_is_singular_somewhere(void **state)
{
    (void)state;
    /* The paper's actuation (theta1, theta2, phi3): T = G_3^T tau with a square G_3. */
    const struct robot_model model = testutil_model(TESTUTIL_DEFAULT, true);
    double lowest = 1e300;
    int sign_changes = 0;
    double root[3] = {0, 0, 0};
    for (int i = 0; i < 60; i++) {
        for (int j = 0; j < 60; j++) {
            double prev = 0.0;
            for (int k = 0; k <= 60; k++) {
                const double phi[3] = {i * GRID_STEP_RAD, j * GRID_STEP_RAD, k * GRID_STEP_RAD};
                const double det = three_motor_det(&model, phi);
                if (k > 0 && (det < 0) != (prev < 0) && sign_changes++ == 0) {
                    root[0] = phi[0];
                    root[1] = phi[1];
                    double a = phi[2] - GRID_STEP_RAD, b = phi[2], da = prev;
                    for (int it = 0; it < 40; it++) {
                        const double mid = 0.5 * (a + b);
                        const double m3[3] = {phi[0], phi[1], mid};
                        const double dm = three_motor_det(&model, m3);
                        if ((dm < 0) == (da < 0)) {
                            a = mid;
                            da = dm;
                        } else {
                            b = mid;
                        }
                    }
                    root[2] = 0.5 * (a + b);
                }
                prev = det;
            }
        }
    }
    assert_true(sign_changes > 0);
    const float phif[3] = {(float)root[0], (float)root[1], (float)root[2]};
    struct kin_trig trig;
    kin_trig_from_phi(&trig, phif);
    float g1[3][3], g2[3][3], g3[3][3];
    kin_inverse_jacobian(&model, &trig, 0, g1);
    kin_inverse_jacobian(&model, &trig, 1, g2);
    kin_inverse_jacobian(&model, &trig, 2, g3);
    const float rows[3][3] = {{g1[KIN_THETA][0], g1[KIN_THETA][1], g1[KIN_THETA][2]},
                              {g2[KIN_THETA][0], g2[KIN_THETA][1], g2[KIN_THETA][2]},
                              {g3[KIN_PHI][0], g3[KIN_PHI][1], g3[KIN_PHI][2]}};
    lowest = sigma_min(rows, 3);
    print_message("three motors (theta1, theta2, phi3): det changes sign %d times on the grid; "
                  "smallest singular value %.2g at phi = (%.2f, %.2f, %.2f) deg\n",
                  sign_changes, lowest, root[0] * 180 / M_PI, root[1] * 180 / M_PI,
                  root[2] * 180 / M_PI);
    assert_true(lowest < 1e-3);
}

static void build_rejects_non_finite_angles(void **state)
{
    (void)state;
    const struct robot_model model = testutil_model(TESTUTIL_DEFAULT, true);
    const float phi[3] = {0.0f, NAN, 0.0f};
    struct kin_trig trig;
    kin_trig_from_phi(&trig, phi);
    struct kin_jacobians jac;
    kin_jacobians_build(&model, &trig, &jac);
    struct distribution_map map;
    assert_false(distribution_build(&jac, &map));
}

static void map_without_null_direction_gives_the_same_minimum_norm_torques(void **state)
{
    (void)state;
    const struct robot_model model = testutil_model(TESTUTIL_DEFAULT, true);
    struct rng rng;
    rng_seed(&rng, 37);
    for (int k = 0; k < 1000; k++) {
        float phi[3], nu[3], nu_dot[3];
        testutil_random_state(&rng, phi, nu, nu_dot);
        const float t[3] = {(float)rng_uniform(&rng, -20, 20), (float)rng_uniform(&rng, -20, 20),
                            (float)rng_uniform(&rng, -2, 2)};
        struct kin_trig trig;
        kin_trig_from_phi(&trig, phi);
        struct kin_jacobians jac;
        kin_jacobians_build(&model, &trig, &jac);
        struct distribution_map full, lean;
        assert_true(distribution_build(&jac, &full));
        assert_true(distribution_prepare(&jac.geom, false, &lean));
        assert_true(full.has_null_dir);
        assert_false(lean.has_null_dir);
        float tau_full[DISTRIBUTION_NMOTOR], tau_lean[DISTRIBUTION_NMOTOR];
        distribution_apply(&full, t, 0.0f, tau_full);
        distribution_apply(&lean, t, 0.0f, tau_lean);
        /* The control step's route without a map gives the same bits. */
        float tau_direct[DISTRIBUTION_NMOTOR];
        assert_true(distribution_min_norm(&jac.geom, t, tau_direct));
        for (int m = 0; m < DISTRIBUTION_NMOTOR; m++) {
            assert_true(tau_full[m] == tau_lean[m]);
            assert_memory_equal(&tau_direct[m], &tau_lean[m], sizeof(float));
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(torques_reproduce_the_operational_force),
        cmocka_unit_test(null_direction_is_unit_and_changes_no_force),
        cmocka_unit_test(map_without_null_direction_gives_the_same_minimum_norm_torques),
        cmocka_unit_test(four_motor_map_is_never_singular_on_the_steering_torus),
        cmocka_unit_test(three_motor_map_is_singular_somewhere),
        cmocka_unit_test(build_rejects_non_finite_angles),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

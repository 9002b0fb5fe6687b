/*
 * Impulse model (eqs. 57-60) against the oracle's inertia and its own laws.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "dynamics.h"
#include "impulse.h"
#include "kinematics.h"
#include "oracle.h"
#include "oracle_bridge.h"
#include "rng.h"
#include "testutil.h"

static void inertia_at(const struct robot_model *model, const float phi[3], float i_uu[3][3])
{
    struct kin_trig trig;
    const float zero[3] = {0, 0, 0};
    float rates[ROBOT_NCHAIN][3];
    struct dyn_terms terms;
    kin_trig_from_phi(&trig, phi);
    struct kin_jacobians jac;
    kin_jacobians_build(model, &trig, &jac);
    kin_inverse(model, &trig, zero, rates);
    dyn_evaluate(model, &jac, zero, rates, &terms);
    for (int a = 0; a < 3; a++) {
        for (int b = 0; b < 3; b++) {
            i_uu[a][b] = terms.i_uu[a][b];
        }
    }
}

static void platform_only_impulse_is_the_same_in_every_direction(void **state)
{
    (void)state;
    struct robot_params params;
    struct robot_model model;
    robot_params_default(&params);
    assert_int_equal(robot_model_init(&model, &params, false), ROBOT_PARAMS_OK);
    const float phi[3] = {0.7f, -1.0f, 2.0f};
    float i_uu[3][3];
    inertia_at(&model, phi, i_uu);
    for (int deg = 0; deg < 360; deg++) {
        const float ang = (float)deg * 0.017453292f;
        const float n[3] = {cosf(ang), sinf(ang), 0.0f};
        const float nu[3] = {n[0], n[1], 0.0f};
        float impulse;
        assert_true(impulse_compute(i_uu, n, nu, 0.8f, NULL, &impulse));
        assert_float_equal(impulse, -1.8f * 5.0f, 1e-4f);
    }
}

static void impulse_matches_oracle_inertia(void **state)
{
    (void)state;
    struct robot_params params;
    struct robot_model model;
    robot_params_default(&params);
    assert_int_equal(robot_model_init(&model, &params, true), ROBOT_PARAMS_OK);
    struct oracle_robot robot;
    oracle_bridge_robot(&params, true, &robot);
    struct rng rng;
    rng_seed(&rng, 41);
    double worst = 0.0;
    for (int k = 0; k < 10000; k++) {
        float phi[3], nu[3], unused[3];
        testutil_random_state(&rng, phi, nu, unused);
        const double ang = rng_uniform(&rng, -M_PI, M_PI);
        const double e = rng_uniform(&rng, 0.0, 1.0);
        const float n[3] = {(float)cos(ang), (float)sin(ang), 0.0f};
        float i_uu[3][3], impulse, dnu[3];
        inertia_at(&model, phi, i_uu);
        assert_true(impulse_compute(i_uu, n, nu, (float)e, dnu, &impulse));
        /* Oracle: n^T I^-1 n by solving I x = n in double. */
        double q[ORACLE_NQ], io[3][3], h[3], t[3], x[3];
        const double zero[3] = {0, 0, 0}, nd[3] = {n[0], n[1], n[2]};
        oracle_bridge_q(phi, q);
        assert_int_equal(oracle_operational(&robot, q, zero, zero, io, h, t), 0);
        assert_int_equal(oracle_solve3(io, nd, x), 0);
        const double mob = nd[0] * x[0] + nd[1] * x[1];
        const double vn = (double)nu[0] * nd[0] + (double)nu[1] * nd[1];
        const double want = -(1.0 + e) * vn / mob;
        worst = fmax(worst, fabs((double)impulse - want) / (fabs(want) + 1e-3));
        /* The jump obeys the restitution law along n. */
        const double vn_after = vn + (double)dnu[0] * nd[0] + (double)dnu[1] * nd[1];
        assert_true(fabs(vn_after + e * vn) < 1e-5 + 1e-5 * fabs(vn));
    }
    print_message("max relative |F - F_oracle| = %.3g\n", worst);
    assert_true(worst < 1e-4);
}

static void impulse_with_wheels_depends_on_direction(void **state)
{
    (void)state;
    /* (0,0,0): all wheels roll along x, so the impulse is larger along x than along y. */
    struct robot_params params;
    struct robot_model model;
    robot_params_default(&params);
    assert_int_equal(robot_model_init(&model, &params, true), ROBOT_PARAMS_OK);
    const float phi[3] = {0, 0, 0};
    float i_uu[3][3], fx, fy;
    inertia_at(&model, phi, i_uu);
    const float nx[3] = {1, 0, 0}, ny[3] = {0, 1, 0};
    assert_true(impulse_compute(i_uu, nx, nx, 0.8f, NULL, &fx));
    assert_true(impulse_compute(i_uu, ny, ny, 0.8f, NULL, &fy));
    print_message("phi = 0,0,0: |F| along x %.4f, along y %.4f N s\n", (double)fabsf(fx),
                  (double)fabsf(fy));
    assert_true(fabsf(fx) > 1.05f * fabsf(fy));
}

static void impulse_rejects_a_singular_inertia(void **state)
{
    (void)state;
    const float i_uu[3][3] = {{1, 0, 0}, {0, 0, 0}, {0, 0, 1}};
    const float n[3] = {1, 0, 0}, nu[3] = {1, 0, 0};
    float impulse = 123.0f;
    assert_false(impulse_compute(i_uu, n, nu, 0.5f, NULL, &impulse));
    assert_float_equal(impulse, 123.0f, 0.0f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(platform_only_impulse_is_the_same_in_every_direction),
        cmocka_unit_test(impulse_matches_oracle_inertia),
        cmocka_unit_test(impulse_with_wheels_depends_on_direction),
        cmocka_unit_test(impulse_rejects_a_singular_inertia),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

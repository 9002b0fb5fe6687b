/*
 * The paper's section 5 claims as measured numbers (tests-host/cli/paper*.c,
 * docs/paper.md): kinetic energy, the wheels' effect on each operational
 * axis, the impulse curves, the NOC and actuation maps, sizing.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>

#include <cmocka.h>

#include "actuator.h"
#include "kinematics.h"
#include "paper.h"
#include "testutil.h"

#define DEG_TO_RAD 0.017453292519943295

/* cmocka compares floats only; these are doubles. */
#define assert_close(a, b, tol) expect_close((a), (b), (tol), #a, __FILE__, __LINE__)

static void expect_close(double a, double b, double tol, const char *what, const char *file,
                         int line)
{
    if (!(fabs(a - b) <= tol)) {
        print_error("%s:%d: %s = %.9g, want %.9g within %.3g\n", file, line, what, a, b, tol);
        fail();
    }
}

/* The paper's circle sampled every 0.1 s with the default robot's geometry. */
static struct paper_track track_of(enum trajectory_kind kind, int substeps)
{
    const struct robot_model model = testutil_model(TESTUTIL_DEFAULT, true);
    struct paper_track track;
    assert_int_equal(paper_track_build(&model, kind, 0.0f, 0.1, substeps, &track), 0);
    return track;
}

/* Operational forces of the sweep robot along a track. */
static float (*sweep_forces(const struct paper_track *track, double platform_kg,
                            double wheels_kg))[3]
{
    struct robot_params base, p;
    robot_params_default(&base);
    paper_sweep_robot(&base, platform_kg, wheels_kg, &p);
    struct robot_model model;
    assert_int_equal(robot_model_init(&model, &p, true), ROBOT_PARAMS_OK);
    float(*t)[3] = malloc(track->n * sizeof(*t));
    assert_non_null(t);
    for (size_t k = 0; k < track->n; k++) {
        paper_force(&model, &track->s[k], t[k], NULL);
    }
    return t;
}

static void kinetic_energy_with_wheels_is_above_platform_only_along_the_circle(void **state)
{
    (void)state;
    struct paper_track c = track_of(TRAJECTORY_CIRCLE, 2);
    const struct robot_model full = testutil_model(TESTUTIL_DEFAULT, true);
    const struct robot_model plat = testutil_model(TESTUTIL_DEFAULT, false);
    size_t moving = 0;
    double min_ratio = 1e300, peak_full = 0.0, peak_plat = 0.0;
    for (size_t k = 0; k < c.n; k++) {
        float t[3], ke_full, ke_plat;
        paper_force(&full, &c.s[k], t, &ke_full);
        paper_force(&plat, &c.s[k], t, &ke_plat);
        peak_full = fmax(peak_full, (double)ke_full);
        peak_plat = fmax(peak_plat, (double)ke_plat);
        if (ke_plat > 1e-9f) {
            moving++;
            min_ratio = fmin(min_ratio, (double)ke_full / (double)ke_plat);
        }
    }
    print_message("circle: kinetic energy peaks %.5f J with wheels, %.5f J without; "
                  "ratio at least %.4f over %zu samples in motion\n",
                  peak_full, peak_plat, min_ratio, moving);
    assert_true(moving + 2 >= c.n);
    assert_true(min_ratio > 1.0);
    /*
     * The platform's own energy at the peak speed, 1/2 m v^2 + 1/2 I w^2: the
     * quintic's rate peaks at 30/16 of its mean, w = 2 pi 1.875 / 60 s, v = R w.
     */
    const double w = 2.0 * M_PI * 1.875 / 60.0, v = 5.0 * w;
    assert_close(peak_plat, 0.5 * 5.0 * v * v + 0.5 * 0.025 * w * w, 2e-3);
    paper_track_free(&c);
}

static void wheels_change_y_and_yaw_forces_more_than_x_on_the_circle(void **state)
{
    (void)state;
    struct paper_track c = track_of(TRAJECTORY_CIRCLE, 2);
    float(*light)[3] = sweep_forces(&c, 5.0, 0.0);
    float(*heavy)[3] = sweep_forces(&c, 5.0, 3.0);
    double effect[3];
    for (int a = 0; a < 3; a++) {
        effect[a] = paper_effect(light, heavy, c.n, a);
    }
    print_message("circle, platform 5 kg, wheels 0 -> 3 kg: rms change x %.3f %%, y %.2f %%, "
                  "yaw %.2f %%\n",
                  100.0 * effect[0], 100.0 * effect[1], 100.0 * effect[2]);
    assert_true(effect[1] > effect[0]);
    assert_true(effect[2] > effect[0]);
    /* A measure that can tell: the same robot gives no change at all. */
    assert_true(paper_effect(light, light, c.n, 1) == 0.0);
    free(light);
    free(heavy);
    paper_track_free(&c);
}

static double peak_abs(const float (*t)[3], size_t n, int axis)
{
    double peak = 0.0;
    for (size_t k = 0; k < n; k++) {
        peak = fmax(peak, fabs((double)t[k][axis]));
    }
    return peak;
}

static void ellipse_forces_exceed_the_circles_and_grow_with_the_wheels(void **state)
{
    (void)state;
    struct paper_track c = track_of(TRAJECTORY_CIRCLE, 2);
    struct paper_track e = track_of(TRAJECTORY_ELLIPSE, 2);
    float(*circle)[3] = sweep_forces(&c, 5.0, 3.0);
    float(*light)[3] = sweep_forces(&e, 20.0, 0.0);
    float(*heavy)[3] = sweep_forces(&e, 20.0, 5.0);
    for (int a = 0; a < 3; a++) {
        print_message("axis %d: peak circle (5 + 3 kg) %.5g, ellipse (20 + 0 kg) %.5g, "
                      "(20 + 5 kg) %.5g\n",
                      a, peak_abs(circle, c.n, a), peak_abs(light, e.n, a),
                      peak_abs(heavy, e.n, a));
        assert_true(peak_abs(light, e.n, a) > peak_abs(circle, c.n, a));
        assert_true(peak_abs(heavy, e.n, a) > peak_abs(light, e.n, a));
    }
    free(circle);
    free(light);
    free(heavy);
    paper_track_free(&c);
    paper_track_free(&e);
}

static void impulse_at_240_120_0_is_a_circle_within_one_percent(void **state)
{
    (void)state;
    const struct robot_model full = testutil_model(TESTUTIL_DEFAULT, true);
    double v[PAPER_NANGLE];
    const float round_phi[3] = {240.0f, 120.0f, 0.0f};
    assert_true(paper_impulse_curve(&full, round_phi, 0.8f, 1.0f, v));
    const double spread = paper_spread(v, PAPER_NANGLE, NULL, NULL);
    /* The same measure on a configuration that is not round. */
    const float other_phi[3] = {60.0f, 135.0f, 315.0f};
    assert_true(paper_impulse_curve(&full, other_phi, 0.8f, 1.0f, v));
    const double other = paper_spread(v, PAPER_NANGLE, NULL, NULL);
    print_message("impulse max/min - 1: (240,120,0) %.3g, (60,135,315) %.3g\n", spread, other);
    assert_true(spread < 0.01);
    assert_true(other > 0.01);
}

static void impulse_at_0_0_0_is_largest_along_the_rolling_direction(void **state)
{
    (void)state;
    const struct robot_model full = testutil_model(TESTUTIL_DEFAULT, true);
    double v[PAPER_NANGLE];
    /* phi = 0: every wheel rolls along e = (1, 0), the body x axis (0 and 180 deg). */
    const float phi[3] = {0.0f, 0.0f, 0.0f};
    assert_true(paper_impulse_curve(&full, phi, 0.8f, 1.0f, v));
    size_t lo, hi;
    paper_spread(v, PAPER_NANGLE, &lo, &hi);
    print_message("(0,0,0): %.5f N s along x, %.5f N s along y; largest at %zu deg, smallest "
                  "at %zu deg\n",
                  v[0], v[90], hi, lo);
    assert_true(v[0] > 1.2 * v[90]);
    assert_true(hi == 0 || hi == 180);
    /* (45, 45, 45): e = (cos 45, -sin 45), the 135 / 315 deg line. */
    const float phi45[3] = {45.0f, 45.0f, 45.0f};
    assert_true(paper_impulse_curve(&full, phi45, 0.8f, 1.0f, v));
    paper_spread(v, PAPER_NANGLE, &lo, &hi);
    assert_true(hi == 135 || hi == 315);
}

static void platform_only_impulse_is_the_same_in_every_direction(void **state)
{
    (void)state;
    const struct robot_model plat = testutil_model(TESTUTIL_DEFAULT, false);
    double v[PAPER_NANGLE];
    const float phi[3] = {60.0f, 135.0f, 315.0f};
    assert_true(paper_impulse_curve(&plat, phi, 0.8f, 1.0f, v));
    for (int k = 0; k < PAPER_NANGLE; k++) {
        assert_close(v[k], 1.8 * 5.0, 1e-4);
    }
}

static void noc_jacobian_is_singular_where_the_operational_map_is_not(void **state)
{
    (void)state;
    const struct robot_model model = testutil_model(TESTUTIL_DEFAULT, true);
    int roots = 0;
    double worst_noc = 0.0, worst_three = 0.0, least_ops = 1.0, least_four = 1e300;
    for (int i = 0; i < 360; i += 30) {
        for (int j = 0; j < 360; j += 30) {
            double phi[3] = {(i + 7) * DEG_TO_RAD, (j + 11) * DEG_TO_RAD, 0.0};
            double lo = 0.0, det_lo;
            paper_noc_rcond(&model, phi, &det_lo);
            for (int k = 1; k <= 36; k++) {
                const double hi = k * 10.0 * DEG_TO_RAD;
                phi[2] = hi;
                double det_hi;
                paper_noc_rcond(&model, phi, &det_hi);
                if ((det_lo < 0.0) != (det_hi < 0.0)) {
                    double a = lo, b = hi, da = det_lo;
                    for (int it = 0; it < 60; it++) {
                        phi[2] = 0.5 * (a + b);
                        double dm;
                        paper_noc_rcond(&model, phi, &dm);
                        if ((dm < 0.0) == (da < 0.0)) {
                            a = phi[2];
                            da = dm;
                        } else {
                            b = phi[2];
                        }
                    }
                    phi[2] = 0.5 * (a + b);
                    worst_noc = fmax(worst_noc, paper_noc_rcond(&model, phi, NULL));
                    least_ops = fmin(least_ops, paper_operational_rcond(&model, phi));
                    least_four = fmin(least_four, paper_sigma_four(&model, phi));
                    worst_three = fmax(worst_three, paper_sigma_three(&model, phi));
                    roots++;
                    break;
                }
                lo = hi;
                det_lo = det_hi;
            }
        }
    }
    print_message("NOC: %d singular configurations located; rcond(J_p) there at most %.2g; "
                  "the operational map's rcond there at least %.4f, four-motor sigma_min at "
                  "least %.4f; the three-motor map's sigma_min there at most %.2g\n",
                  roots, worst_noc, least_ops, least_four, worst_three);
    assert_true(roots >= 100);
    assert_true(worst_noc < 1e-5);
    assert_true(least_ops > 0.1);
    assert_true(least_four > 3.0);
    /* The NOC's singular set is the three-motor map's: the same joints are independent. */
    assert_true(worst_three < 1e-4);
    /* Away from the roots J_p is well conditioned: the measure tells the two apart. */
    const double typical[3] = {0.3, 1.9, 2.5};
    assert_true(paper_noc_rcond(&model, typical, NULL) > 1e-3);
}

static void three_motor_map_loses_rank_where_four_motors_do_not(void **state)
{
    (void)state;
    const struct robot_model model = testutil_model(TESTUTIL_DEFAULT, true);
    double least_three = 1e300, least_four = 1e300;
    for (int i = 0; i < 360; i += 10) {
        for (int j = 0; j < 360; j += 10) {
            for (int k = 0; k < 360; k += 10) {
                const double phi[3] = {i * DEG_TO_RAD, j * DEG_TO_RAD, k * DEG_TO_RAD};
                least_three = fmin(least_three, paper_sigma_three(&model, phi));
                least_four = fmin(least_four, paper_sigma_four(&model, phi));
            }
        }
    }
    print_message("10-degree torus grid: smallest singular value three motors %.2g, four "
                  "motors %.4f\n",
                  least_three, least_four);
    assert_true(least_three < 1e-3);
    assert_true(least_four > 3.0);
}

static void symmetric_eigenvalues_are_exact_for_a_known_matrix(void **state)
{
    (void)state;
    /* Eigenvalues 1, 2, 4 rotated by a known orthogonal matrix. */
    const double c = cos(0.4), s = sin(0.4);
    const double q[3][3] = {{c, -s, 0}, {s, c, 0}, {0, 0, 1}};
    const double d[3] = {4.0, 1.0, 2.0};
    double a[9];
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            a[i * 3 + j] = 0.0;
            for (int k = 0; k < 3; k++) {
                a[i * 3 + j] += q[i][k] * d[k] * q[j][k];
            }
        }
    }
    double lo, hi;
    paper_sym_eig_range(3, a, &lo, &hi);
    assert_close(lo, 1.0, 1e-12);
    assert_close(hi, 4.0, 1e-12);
}

static void joint_angles_converge_and_the_lap_closes(void **state)
{
    (void)state;
    struct paper_track coarse = track_of(TRAJECTORY_CIRCLE, 1);
    struct paper_track fine = track_of(TRAJECTORY_CIRCLE, 8);
    const struct paper_sample *a = &coarse.s[coarse.n - 1], *b = &fine.s[fine.n - 1];
    double phi_diff = 0.0, theta_diff = 0.0;
    for (int i = 0; i < 3; i++) {
        phi_diff = fmax(phi_diff, fabs((double)(a->phi_rad[i] - b->phi_rad[i])));
        theta_diff = fmax(theta_diff, fabs(a->theta_rad[i] - b->theta_rad[i]));
    }
    print_message("RK4, 1 against 8 steps per 0.1 s: end phi within %.2g rad, theta within "
                  "%.2g rad; lap closes within %.2g m\n",
                  phi_diff, theta_diff, hypot(b->pose[0], b->pose[1]));
    assert_true(phi_diff < 1e-5);
    assert_true(theta_diff < 1e-3);
    assert_true(hypot(b->pose[0], b->pose[1]) < 1e-4);
    /* The wheels roll the path: caster 3 (trailing at about 90 deg) covers 2 pi R. */
    assert_close(fabs(b->theta_rad[2]) * 0.025, 2.0 * M_PI * 5.0, 0.05 * 2.0 * M_PI * 5.0);
    paper_track_free(&coarse);
    paper_track_free(&fine);
}

static void sweep_robot_at_the_default_masses_is_the_default_robot(void **state)
{
    (void)state;
    struct robot_params base, p;
    robot_params_default(&base);
    paper_sweep_robot(&base, 5.0, 1.5, &p);
    assert_close(p.m_wheel_kg, base.m_wheel_kg, 1e-7);
    assert_close(p.i_wheel_axle_kgm2, base.i_wheel_axle_kgm2, 1e-10);
    assert_close(p.i_wheel_z_kgm2, base.i_wheel_z_kgm2, 1e-10);
    assert_close(p.i_platform_z_kgm2, base.i_platform_z_kgm2, 1e-9);
    paper_sweep_robot(&base, 20.0, 0.0, &p);
    assert_close(p.i_platform_z_kgm2, 4.0 * (double)base.i_platform_z_kgm2, 1e-8);
    assert_true(p.m_wheel_kg == 0.0f && p.i_wheel_axle_kgm2 == 0.0f);
}

static void sizing_is_consistent_and_the_ellipse_needs_more(void **state)
{
    (void)state;
    const struct robot_model model = testutil_model(TESTUTIL_DEFAULT, true);
    struct actuator_params act;
    actuator_params_default(&act);
    struct paper_track c = track_of(TRAJECTORY_CIRCLE, 2);
    struct paper_track e = track_of(TRAJECTORY_ELLIPSE, 2);
    struct paper_size sc, se;
    paper_size_compute(&model, &act, &c, &sc);
    paper_size_compute(&model, &act, &e, &se);
    double rate_peak = 0.0;
    for (size_t k = 0; k < c.n; k++) {
        rate_peak = fmax(rate_peak, fabs((double)c.s[k].rates[0][KIN_THETA]));
    }
    assert_close(sc.joint[0].peak_speed_rad_s, rate_peak, 1e-9);
    for (int m = 0; m < 4; m++) {
        const struct paper_size_joint *j = &sc.joint[m];
        print_message("circle joint %d: torque peak %.4g rms %.4g N m, speed peak %.4g rad/s, "
                      "power peak %.4g W; ellipse torque peak %.4g N m\n",
                      m, j->peak_torque_nm, j->rms_torque_nm, j->peak_speed_rad_s, j->peak_power_w,
                      se.joint[m].peak_torque_nm);
        assert_true(j->rms_torque_nm <= j->peak_torque_nm);
        assert_true(j->rms_speed_rad_s <= j->peak_speed_rad_s);
        assert_true(j->peak_power_w <= j->peak_torque_nm * j->peak_speed_rad_s * (1 + 1e-12));
    }
    assert_true(sc.joint[0].peak_torque_nm > 0.0);
    assert_true(se.joint[0].peak_torque_nm > sc.joint[0].peak_torque_nm);
    assert_true(se.peak_total_power_w > sc.peak_total_power_w);
    paper_track_free(&c);
    paper_track_free(&e);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(kinetic_energy_with_wheels_is_above_platform_only_along_the_circle),
        cmocka_unit_test(wheels_change_y_and_yaw_forces_more_than_x_on_the_circle),
        cmocka_unit_test(ellipse_forces_exceed_the_circles_and_grow_with_the_wheels),
        cmocka_unit_test(impulse_at_240_120_0_is_a_circle_within_one_percent),
        cmocka_unit_test(impulse_at_0_0_0_is_largest_along_the_rolling_direction),
        cmocka_unit_test(platform_only_impulse_is_the_same_in_every_direction),
        cmocka_unit_test(noc_jacobian_is_singular_where_the_operational_map_is_not),
        cmocka_unit_test(three_motor_map_loses_rank_where_four_motors_do_not),
        cmocka_unit_test(symmetric_eigenvalues_are_exact_for_a_known_matrix),
        cmocka_unit_test(joint_angles_converge_and_the_lap_closes),
        cmocka_unit_test(sweep_robot_at_the_default_masses_is_the_default_robot),
        cmocka_unit_test(sizing_is_consistent_and_the_ellipse_needs_more),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

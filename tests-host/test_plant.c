/*
 * Host tests of the plant (tests-host/plant): energy balance of motors, friction
 * and mechanics; the open-circuit wheel-3 motors; the back-EMF steady state;
 * encoders, counter wrap and index latching; duty clamping; substep independence.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "plant.h"

#define PI       3.14159265358979323846
#define HALF_PI  (0.5 * PI)
#define SAMPLE_S 1e-3 /* the control period the tests step with */
#define MODULUS  65536

/* ---- helpers ---- */

/* The default plant with every loss and the rotor inertia switched on. */
static void lossy_params(struct plant_params *params)
{
    plant_params_default(params);
    params->motor_rotor_inertia_kgm2 = 1.0e-6;
    params->drive_viscous_nm_s = 1.0e-3;
    params->drive_coulomb_nm = 0.01;
    params->steer_viscous_nm_s = 2.0e-3;
    params->steer_coulomb_nm = 0.02;
}

/* A generic moving state: nothing aligned, every joint turning. */
static const double moving_q0[9] = {0.1, -0.2, 0.3, 0.4, -1.0, 2.0, 0.5, 0.6, 0.7};
static const double moving_nu0[3] = {0.3, -0.2, 0.8};
static const double mixed_duty[6] = {0.6, 0.3, -0.4, -0.2, 0.9, -0.9};

static void init_ok(struct plant *plant, const struct plant_params *params, const double q0[9],
                    const double nu0[3], const uint16_t counts[6])
{
    assert_int_equal(plant_init(plant, params, q0, nu0, counts), 0);
}

static void run(struct plant *plant, const double duty[6], double duration_s)
{
    const long n = lround(duration_s / SAMPLE_S);
    for (long k = 0; k < n; ++k) {
        assert_int_equal(plant_step(plant, duty, SAMPLE_S), 0);
    }
}

static double max_abs_diff(const double *a, const double *b, int n)
{
    double m = 0.0;
    for (int i = 0; i < n; ++i) {
        m = fmax(m, fabs(a[i] - b[i]));
    }
    return m;
}

/* Signed difference a - b of two 16-bit counter values, as a reader unwraps them. */
static int count_delta(uint16_t a, uint16_t b)
{
    return (int)(int16_t)(uint16_t)(a - b);
}

/* The count the encoder of joint `joint` should show at joint angle `angle_rad`,
 * before the 16-bit wrap, without its power-up offset. */
static double expected_raw_count(const struct plant_params *params, int joint, double angle_rad)
{
    const double ratio = (joint % 2 == 0) ? params->drive_gear_ratio : params->steer_gear_ratio;
    return floor(ratio * angle_rad / (2.0 * PI) * params->counts_per_motor_rev);
}

static uint16_t wrap16(double raw_plus_offset)
{
    double m = fmod(raw_plus_offset, (double)MODULUS);
    if (m < 0.0) {
        m += (double)MODULUS;
    }
    return (uint16_t)m;
}

static void assert_close(double actual, double expected, double tol)
{
    if (!(fabs(actual - expected) <= tol)) {
        fail_msg("actual %.17g expected %.17g diff %.3g tol %.3g", actual, expected,
                 fabs(actual - expected), tol);
    }
}

static void assert_state_finite(const struct plant *plant)
{
    double q[9], nu[3], current[6];
    plant_state(plant, q, nu);
    plant_motor_currents_a(plant, current);
    for (int i = 0; i < 9; ++i) {
        assert_true(isfinite(q[i]));
    }
    for (int i = 0; i < 3; ++i) {
        assert_true(isfinite(nu[i]));
    }
    for (int i = 0; i < 6; ++i) {
        assert_true(isfinite(current[i]));
    }
}

static void assert_same_state(const struct plant *a, const struct plant *b)
{
    double qa[9], qb[9], nua[3], nub[3], ia[6], ib[6];
    plant_state(a, qa, nua);
    plant_state(b, qb, nub);
    plant_motor_currents_a(a, ia);
    plant_motor_currents_a(b, ib);
    assert_memory_equal(qa, qb, sizeof(qa));
    assert_memory_equal(nua, nub, sizeof(nua));
    assert_memory_equal(ia, ib, sizeof(ia));
}

/* ---- energy ---- */

/* Electrical energy in + external work - resistive and friction losses, minus the change
 * of kinetic plus magnetic energy, over [t0, now]; relative to the electrical energy in. */
static double energy_balance_error(const struct plant *plant, const struct plant_energy *start,
                                   double stored_start_j)
{
    struct plant_energy now;
    plant_energy(plant, &now);
    const double stored =
        plant_kinetic_energy_j(plant) + plant_magnetic_energy_j(plant) - stored_start_j;
    const double in = now.electrical_in_j - start->electrical_in_j;
    const double supplied = in + (now.external_work_j - start->external_work_j) -
                            (now.resistive_loss_j - start->resistive_loss_j) -
                            (now.friction_loss_j - start->friction_loss_j);
    return fabs(supplied - stored) / fabs(in);
}

static void energy_in_equals_kinetic_magnetic_change_plus_losses_over_one_second(void **state)
{
    struct plant_params params;
    struct plant plant;
    struct plant_energy start, warm, energy;
    (void)state;

    lossy_params(&params);
    init_ok(&plant, &params, moving_q0, moving_nu0, NULL);
    plant_set_external_wrench(&plant, 1.0, 2.0, 0.5);
    plant_energy(&plant, &start);
    const double stored_start = plant_kinetic_energy_j(&plant) + plant_magnetic_energy_j(&plant);
    /* the duty step at t = 0 excites the electrical mode (L/R = 0.18 ms, 0.54 substeps):
     * RK4's error there is the largest share, so the balance is also checked without it */
    run(&plant, mixed_duty, 0.01);
    plant_energy(&plant, &warm);
    const double stored_warm = plant_kinetic_energy_j(&plant) + plant_magnetic_energy_j(&plant);
    run(&plant, mixed_duty, 1.0);
    plant_energy(&plant, &energy);

    const double error_all = energy_balance_error(&plant, &start, stored_start);
    const double error_warm = energy_balance_error(&plant, &warm, stored_warm);
    printf("energy over 1.01 s: in %.6f J, resistive %.6f J, friction %.6f J, external %.6f J, "
           "dKE+dmag %.6f J; relative balance error %.2e with the duty step, %.2e after it\n",
           energy.electrical_in_j, energy.resistive_loss_j, energy.friction_loss_j,
           energy.external_work_j,
           plant_kinetic_energy_j(&plant) + plant_magnetic_energy_j(&plant) - stored_start,
           error_all, error_warm);
    /* every term takes part, so a sign error in any of them would show */
    assert_true(energy.electrical_in_j > 1.0);
    assert_true(energy.resistive_loss_j > 0.1);
    assert_true(energy.friction_loss_j > 0.01);
    assert_true(fabs(energy.external_work_j) > 0.1);
    assert_true(error_all < 1e-6);
    assert_true(error_warm < 1e-10);
}

static void instantaneous_powers_are_v_times_i_and_r_i_squared(void **state)
{
    struct plant_params params;
    struct plant plant;
    double current[6];
    (void)state;

    plant_params_default(&params);
    init_ok(&plant, &params, moving_q0, moving_nu0, NULL);
    run(&plant, mixed_duty, 0.01);
    plant_motor_currents_a(&plant, current);
    double p_in = 0.0, p_res = 0.0, p_mag = 0.0;
    for (int k = 0; k < 4; ++k) {
        p_in += mixed_duty[k] * params.bus_voltage_v * current[k];
        p_res += params.motor_resistance_ohm * current[k] * current[k];
        p_mag += 0.5 * params.motor_inductance_h * current[k] * current[k];
    }
    assert_true(p_res > 0.1);
    assert_close(plant_electrical_power_w(&plant), p_in, 1e-12 * fabs(p_in));
    assert_close(plant_resistive_power_w(&plant), p_res, 1e-12 * p_res);
    assert_close(plant_magnetic_energy_j(&plant), p_mag, 1e-12 * p_mag);
}

/* ---- motors ---- */

static void open_wheel3_motors_carry_no_current_and_their_joints_see_only_friction(void **state)
{
    struct plant_params params;
    struct plant driven, idle;
    const double duty_driven[6] = {0.2, -0.1, 0.3, 0.1, 1.0, -1.0};
    const double duty_idle[6] = {0.2, -0.1, 0.3, 0.1, 0.0, 0.0};
    (void)state;

    lossy_params(&params);
    init_ok(&driven, &params, moving_q0, moving_nu0, NULL);
    init_ok(&idle, &params, moving_q0, moving_nu0, NULL);
    for (int k = 0; k < 50; ++k) {
        double current[6], motor[6], friction[6], rate0[6], rate1[6];
        plant_joints(&driven, NULL, rate0);
        /* one substep per call: the mean torque is close to the law at the mean rate */
        assert_int_equal(plant_step(&driven, duty_driven, params.substep_s), 0);
        assert_int_equal(plant_step(&idle, duty_idle, params.substep_s), 0);
        plant_joints(&driven, NULL, rate1);
        plant_motor_currents_a(&driven, current);
        plant_joint_torques_nm(&driven, motor, friction);
        for (int joint = 4; joint < 6; ++joint) {
            const double b = (joint == 4) ? params.drive_viscous_nm_s : params.steer_viscous_nm_s;
            const double c = (joint == 4) ? params.drive_coulomb_nm : params.steer_coulomb_nm;
            const double rate = 0.5 * (rate0[joint] + rate1[joint]);
            const double law = -b * rate - c * tanh(rate / 0.05);
            assert_true(current[joint] == 0.0);
            assert_true(motor[joint] == 0.0);
            assert_true(fabs(law) > 1e-3);
            assert_close(friction[joint], law, 1e-3 * fabs(law));
        }
        /* the powered ones do carry current */
        assert_true(fabs(current[0]) > 1e-3 && fabs(motor[0]) > 1e-4);
    }
    /* duties on motors 4 and 5 change nothing at all */
    assert_same_state(&driven, &idle);
}

static void joint_torques_are_means_over_the_last_step(void **state)
{
    struct plant_params params;
    struct plant whole, pieces;
    double motor_whole[6], friction_whole[6], motor_sum[6] = {0.0}, friction_sum[6] = {0.0};
    (void)state;

    lossy_params(&params);
    init_ok(&whole, &params, moving_q0, moving_nu0, NULL);
    init_ok(&pieces, &params, moving_q0, moving_nu0, NULL);
    run(&whole, mixed_duty, 0.005);
    run(&pieces, mixed_duty, 0.005);
    /* one step of ten substeps against ten steps of one: same substeps, same integrals */
    assert_int_equal(plant_step(&whole, mixed_duty, 1e-3), 0);
    for (int k = 0; k < 10; ++k) {
        double motor[6], friction[6];
        assert_int_equal(plant_step(&pieces, mixed_duty, 1e-4), 0);
        plant_joint_torques_nm(&pieces, motor, friction);
        for (int joint = 0; joint < 6; ++joint) {
            motor_sum[joint] += 0.1 * motor[joint];
            friction_sum[joint] += 0.1 * friction[joint];
        }
    }
    plant_joint_torques_nm(&whole, motor_whole, friction_whole);
    for (int joint = 0; joint < 6; ++joint) {
        assert_close(motor_whole[joint], motor_sum[joint], 1e-12);
        assert_close(friction_whole[joint], friction_sum[joint], 1e-12);
        assert_true(fabs(friction_whole[joint]) > 1e-3);
    }
    /* the motor torque is N K_t i: the drive of wheel 1 at the current's value */
    double current[6];
    plant_motor_currents_a(&whole, current);
    assert_true(fabs(motor_whole[0]) > 0.1);
    assert_close(motor_whole[0], params.drive_gear_ratio * params.motor_kt_nm_a * current[0],
                 0.05 * fabs(motor_whole[0]));
}

static void equal_drive_duty_reaches_back_emf_speed_within_one_percent(void **state)
{
    struct plant_params params;
    struct plant plant;
    /* steering (90, 90, 90) deg: the wheels roll along body -y, so negative duty drives
     * the robot along +y with all casters trailing; the drive forces of wheels 1 and 2
     * are mirror images about the body y axis, so the motion stays straight */
    const double q0[9] = {0.0, 0.0, 0.0, HALF_PI, HALF_PI, HALF_PI, 0.0, 0.0, 0.0};
    const double duty_level = -0.5;
    const double duty[6] = {duty_level, 0.0, duty_level, 0.0, 0.0, 0.0};
    double nu[3], rate[6], current[6];
    (void)state;

    plant_params_default(&params);
    init_ok(&plant, &params, q0, NULL, NULL);
    run(&plant, duty, 0.2);
    plant_state(&plant, NULL, nu);
    plant_joints(&plant, NULL, rate);
    plant_motor_currents_a(&plant, current);

    /* no friction, no rolling resistance: steady state when V = K_e N theta_dot, i = 0 */
    const double wheel_rate =
        duty_level * params.bus_voltage_v / (params.motor_kt_nm_a * params.drive_gear_ratio);
    const double speed = fabs(wheel_rate) * params.robot.r_m;
    const double measured = hypot(nu[0], nu[1]);
    printf("steady state: speed %.6f m/s, expected %.6f m/s (%.2e relative), w %.1e rad/s\n",
           measured, speed, measured / speed - 1.0, nu[2]);
    assert_close(measured, speed, 0.01 * speed);
    assert_true(nu[1] > 0.0);
    assert_true(fabs(nu[0]) < 1e-3 * speed && fabs(nu[2]) < 1e-3);
    assert_close(rate[0], wheel_rate, 0.01 * fabs(wheel_rate));
    assert_close(rate[2], wheel_rate, 0.01 * fabs(wheel_rate));
    /* it got there: it started from rest */
    assert_true(fabs(current[0]) < 0.01 * params.bus_voltage_v / params.motor_resistance_ohm);
}

static void duty_is_clamped_and_nan_duty_counts_as_zero(void **state)
{
    struct plant_params params;
    struct plant wild, tame;
    const double duty_wild[6] = {2.5, -INFINITY, NAN, INFINITY, NAN, -7.0};
    const double duty_tame[6] = {1.0, -1.0, 0.0, 1.0, 0.0, 0.0};
    (void)state;

    plant_params_default(&params);
    init_ok(&wild, &params, moving_q0, moving_nu0, NULL);
    init_ok(&tame, &params, moving_q0, moving_nu0, NULL);
    run(&wild, duty_wild, 0.02);
    run(&tame, duty_tame, 0.02);
    assert_state_finite(&wild);
    assert_true(isfinite(plant_electrical_power_w(&wild)));
    assert_same_state(&wild, &tame);
}

/* ---- encoders ---- */

static void counts_at_init_follow_joint_angles_and_initial_offsets(void **state)
{
    struct plant_params params;
    struct plant plant;
    struct plant_sample sample;
    /* theta1, phi1, theta2, phi2, theta3, phi3 = 0, -0.1, 1.0, 2.0, -3.0, 0.5 rad */
    const double q0[9] = {0.0, 0.0, 0.0, -0.1, 2.0, 0.5, 0.0, 1.0, -3.0};
    const uint16_t offsets[6] = {0, 65535, 12345, 40000, 1, 32768};
    /* floor(N angle / 2 pi * 2000) + offset mod 2^16, worked out by hand */
    const uint16_t expected[6] = {0, 63943, 18392, 6294, 47393, 40725};
    (void)state;

    plant_params_default(&params);
    init_ok(&plant, &params, q0, NULL, offsets);
    plant_sample(&plant, &sample);
    assert_memory_equal(sample.counts, expected, sizeof(expected));
    assert_int_equal(sample.index_flags, 0);
    assert_true(sample.t_s == 0.0);

    /* at rest nothing moves: the counts stay the offsets' */
    const double zero_duty[6] = {0.0};
    const double q_rest[9] = {0.0};
    init_ok(&plant, &params, q_rest, NULL, offsets);
    run(&plant, zero_duty, 0.005);
    plant_sample(&plant, &sample);
    assert_memory_equal(sample.counts, offsets, sizeof(offsets));
    assert_close(sample.t_s, 0.005, 1e-15);

    init_ok(&plant, &params, q_rest, NULL, NULL);
    plant_sample(&plant, &sample);
    for (int joint = 0; joint < 6; ++joint) {
        assert_int_equal(sample.counts[joint], 0);
    }
}

/*
 * The wheel-1 encoder at full speed: 20 and more counter wraps down, a reversal,
 * wraps up. The counter, unwrapped as a reader would, must match the true motor
 * angle to one count at every sample; the drive index must fire once per motor
 * revolution and latch the count of motor angle 0 mod 2 pi.
 */
static void drive_counts_follow_angle_through_many_wraps_and_count_down_on_reversal(void **state)
{
    struct plant_params params;
    struct plant plant;
    struct plant_sample sample;
    const double q0[9] = {0.0, 0.0, 0.0, HALF_PI, HALF_PI, HALF_PI, 0.0, 0.0, 0.0};
    const double nu0[3] = {0.0, 1.3, 0.0}; /* theta_dot = -52 rad/s */
    const double duty_back[6] = {-1.0, 0.0, -1.0, 0.0, 0.0, 0.0};
    const double duty_fwd[6] = {1.0, 0.0, 1.0, 0.0, 0.0, 0.0};
    const uint16_t offsets[6] = {54321, 0, 7, 0, 0, 0};
    (void)state;

    plant_params_default(&params);
    /* a fine encoder, so that 20 wraps take a fraction of a simulated second */
    params.counts_per_motor_rev = 100000.0;
    init_ok(&plant, &params, q0, nu0, offsets);
    plant_sample(&plant, &sample);

    long long unwrapped = offsets[0];
    uint16_t last = sample.counts[0];
    double angle[6], rate[6];
    plant_joints(&plant, angle, NULL);
    double last_revs = floor(params.drive_gear_ratio * angle[0] / (2.0 * PI));
    long long lowest = unwrapped, down_steps = 0, up_steps = 0, index_seen = 0;

    for (int k = 0; k < 250; ++k) {
        const double *duty = (k < 100) ? duty_back : duty_fwd;
        assert_int_equal(plant_step(&plant, duty, SAMPLE_S), 0);
        plant_sample(&plant, &sample);
        plant_joints(&plant, angle, rate);

        const int delta = count_delta(sample.counts[0], last);
        unwrapped += delta;
        last = sample.counts[0];
        const double truth = expected_raw_count(&params, 0, angle[0]) + offsets[0];
        assert_true(fabs((double)unwrapped - truth) <= 1.0);
        if (rate[0] < -1.0) {
            assert_true(delta < 0);
            down_steps++;
        } else if (rate[0] > 1.0) {
            assert_true(delta > 0);
            up_steps++;
        }
        lowest = (unwrapped < lowest) ? unwrapped : lowest;

        /* index: motor angle crosses 0 mod 2 pi */
        const double revs = floor(params.drive_gear_ratio * angle[0] / (2.0 * PI));
        if (revs != last_revs) {
            const double boundary = (revs > last_revs) ? revs : revs + 1.0;
            const uint16_t want =
                wrap16(floor(boundary * params.counts_per_motor_rev) + offsets[0]);
            assert_true(fabs(revs - last_revs) == 1.0); /* one per sample at this speed */
            assert_true((sample.index_flags & 1u) != 0);
            assert_true(abs(count_delta(sample.index_counts[0], want)) <= 1);
            index_seen++;
        } else {
            assert_true((sample.index_flags & 1u) == 0);
        }
        last_revs = revs;
    }
    const double wraps_down = (double)(offsets[0] - lowest) / MODULUS;
    const double wraps_up = (double)(unwrapped - lowest) / MODULUS;
    printf("encoder: %.1f wraps down, %.1f wraps up, %lld index pulses\n", wraps_down, wraps_up,
           index_seen);
    assert_true(wraps_down >= 20.0);
    assert_true(wraps_up >= 20.0);
    assert_true(down_steps > 50 && up_steps > 50);
    assert_true(index_seen > 2 * 20 * MODULUS / 100000);
}

/*
 * Steering joint 1 swung back and forth across a non-zero steer_index_rad: the
 * flag is set exactly at the samples where phi1 crossed it, in either direction,
 * with the count of that angle latched; reading clears the flag.
 */
static void steer_index_flags_each_crossing_latches_its_count_and_clears_on_read(void **state)
{
    struct plant_params params;
    struct plant plant;
    struct plant_sample sample;
    const double q0[9] = {0.0, 0.0, 0.0, HALF_PI, HALF_PI, HALF_PI, 0.0, 0.0, 0.0};
    const uint16_t offsets[6] = {0, 60000, 0, 0, 0, 0};
    const double index_rad = HALF_PI + 0.05;
    (void)state;

    plant_params_default(&params);
    params.steer_index_rad[0] = index_rad;
    init_ok(&plant, &params, q0, NULL, offsets);
    plant_sample(&plant, &sample);
    assert_int_equal(sample.index_flags & 2u, 0);

    /* 25795 = floor(50 (pi/2 + 0.05) / 2 pi 2000), by hand; plus the offset */
    const uint16_t want = (uint16_t)((25795 + 60000) % MODULUS);
    assert_int_equal(wrap16(expected_raw_count(&params, 1, index_rad) + 60000), want);

    double angle[6];
    plant_joints(&plant, angle, NULL);
    double side = angle[1] - index_rad;
    double duty[6] = {0.0, 0.5, 0.0, 0.0, 0.0, 0.0};
    int up = 0, down = 0;
    for (int k = 0; k < 600 && (up < 2 || down < 2); ++k) {
        assert_int_equal(plant_step(&plant, duty, SAMPLE_S), 0);
        plant_sample(&plant, &sample);
        plant_joints(&plant, angle, NULL);
        const double now = angle[1] - index_rad;
        if ((side < 0.0) != (now < 0.0)) {
            assert_true((sample.index_flags & 2u) != 0);
            assert_true(abs(count_delta(sample.index_counts[1], want)) <= 1);
            up += (now >= 0.0);
            down += (now < 0.0);
            /* reading cleared it */
            plant_sample(&plant, &sample);
            assert_int_equal(sample.index_flags & 2u, 0);
        } else {
            assert_int_equal(sample.index_flags & 2u, 0);
        }
        side = now;
        /* swing between index - 0.2 and index + 0.2 rad: 1.6 motor revolutions either
         * side, so an index per motor revolution would show */
        if (now > 0.2) {
            duty[1] = -0.5;
        } else if (now < -0.2) {
            duty[1] = 0.5;
        }
    }
    printf("steer index: %d crossings up, %d down, %.3f s\n", up, down, plant_time_s(&plant));
    assert_true(up >= 2 && down >= 2);
}

/* ---- external wrench ---- */

static void external_wrench_acts_in_body_frame(void **state)
{
    struct plant_params params;
    struct plant plant;
    const double zero_duty[6] = {0.0};
    /* heading 90 deg, steering 90 deg: the wheels roll along body y = world -X, and the
     * robot is mirror symmetric about that line, so a body-y force cannot turn it */
    const double q0[9] = {0.0, 0.0, HALF_PI, HALF_PI, HALF_PI, HALF_PI, 0.0, 0.0, 0.0};
    double x_m, y_m, beta_rad, nu[3];
    (void)state;

    plant_params_default(&params);
    init_ok(&plant, &params, q0, NULL, NULL);
    plant_set_external_wrench(&plant, 0.0, 2.0, 0.0);
    run(&plant, zero_duty, 0.01);
    plant_pose(&plant, &x_m, &y_m, &beta_rad);
    plant_state(&plant, NULL, nu);
    assert_true(nu[1] > 1e-4 && x_m < -1e-7);
    assert_true(fabs(y_m) < 1e-12 && fabs(nu[0]) < 1e-12 && fabs(beta_rad - HALF_PI) < 1e-12);

    init_ok(&plant, &params, q0, NULL, NULL);
    plant_set_external_wrench(&plant, 0.0, 0.0, 0.1);
    run(&plant, zero_duty, 0.01);
    plant_pose(&plant, NULL, NULL, &beta_rad);
    plant_state(&plant, NULL, nu);
    assert_true(nu[2] > 1e-4 && beta_rad > HALF_PI);
}

/* ---- integration ---- */

static void results_agree_to_1e6_at_substeps_1e4_and_5e5_after_one_second(void **state)
{
    struct plant_params params;
    struct plant coarse, fine;
    double qc[9], qf[9], nuc[3], nuf[3], ic[6], i_f[6];
    (void)state;

    lossy_params(&params);
    init_ok(&coarse, &params, moving_q0, moving_nu0, NULL);
    params.substep_s = 5e-5;
    init_ok(&fine, &params, moving_q0, moving_nu0, NULL);
    run(&coarse, mixed_duty, 1.0);
    run(&fine, mixed_duty, 1.0);
    plant_state(&coarse, qc, nuc);
    plant_state(&fine, qf, nuf);
    plant_motor_currents_a(&coarse, ic);
    plant_motor_currents_a(&fine, i_f);
    const double dq = max_abs_diff(qc, qf, 9);
    const double dnu = max_abs_diff(nuc, nuf, 3);
    const double di = max_abs_diff(ic, i_f, 6);
    printf("substep 1e-4 vs 5e-5 after 1 s: |dq| %.1e, |dnu| %.1e, |di| %.1e\n", dq, dnu, di);
    assert_true(dq < 1e-6 && dnu < 1e-6 && di < 1e-6);
    /* and the run went somewhere */
    assert_true(fabs(qc[ORACLE_Q_THETA1]) > 1.0);
}

static void step_uses_ceil_of_duration_over_substep_equal_substeps(void **state)
{
    struct plant_params params;
    struct plant a, b, c;
    (void)state;

    plant_params_default(&params);
    init_ok(&a, &params, moving_q0, moving_nu0, NULL);
    params.substep_s = 2.5e-4 / 3.0;
    init_ok(&b, &params, moving_q0, moving_nu0, NULL);
    params.substep_s = 1.25e-4;
    init_ok(&c, &params, moving_q0, moving_nu0, NULL);
    /* 2.5e-4 s at substep 1e-4 is three substeps of 8.33e-5 s, not two of 1.25e-4 s */
    assert_int_equal(plant_step(&a, mixed_duty, 2.5e-4), 0);
    assert_int_equal(plant_step(&b, mixed_duty, 2.5e-4), 0);
    assert_int_equal(plant_step(&c, mixed_duty, 2.5e-4), 0);
    assert_same_state(&a, &b);
    double qa[9], qc[9];
    plant_state(&a, qa, NULL);
    plant_state(&c, qc, NULL);
    assert_true(max_abs_diff(qa, qc, 9) > 0.0);
    /* 3e-3 / 3e-4 rounds to 10.000000000000002 in double and is still ten substeps:
     * the same as at substep 3.1e-4, which gives ten substeps of 3e-4 s for sure */
    plant_params_default(&params);
    params.substep_s = 3e-4;
    init_ok(&a, &params, moving_q0, moving_nu0, NULL);
    params.substep_s = 3.1e-4;
    init_ok(&b, &params, moving_q0, moving_nu0, NULL);
    assert_int_equal(plant_step(&a, mixed_duty, 3e-3), 0);
    assert_int_equal(plant_step(&b, mixed_duty, 3e-3), 0);
    assert_same_state(&a, &b);
    assert_close(plant_time_s(&a), 3e-3, 0.0);
}

static void failed_step_leaves_state_unchanged(void **state)
{
    struct plant_params params;
    struct plant plant, before;
    (void)state;

    plant_params_default(&params);
    init_ok(&plant, &params, moving_q0, moving_nu0, NULL);
    run(&plant, mixed_duty, 0.002);
    assert_int_equal(plant_step(&plant, mixed_duty, -1e-3), -1);
    assert_int_equal(plant_step(&plant, mixed_duty, NAN), -1);
    assert_int_equal(plant_step(&plant, mixed_duty, INFINITY), -1);
    before = plant;
    plant_set_external_wrench(&plant, NAN, 0.0, 0.0); /* makes the state non-finite */
    assert_int_equal(plant_step(&plant, mixed_duty, 1e-3), -1);
    assert_same_state(&plant, &before);
    assert_true(plant_time_s(&plant) == plant_time_s(&before));
    plant_set_external_wrench(&plant, 0.0, 0.0, 0.0);
    assert_int_equal(plant_step(&plant, mixed_duty, 1e-3), 0);
    assert_state_finite(&plant);
}

static void init_rejects_non_physical_parameters_and_singular_robot(void **state)
{
    struct plant_params params;
    struct plant plant;
    const double bad_q[9] = {0.0, NAN, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
    (void)state;

    plant_params_default(&params);
    assert_int_equal(plant_init(&plant, &params, NULL, NULL, NULL), 0);
    assert_int_equal(plant_init(&plant, &params, bad_q, NULL, NULL), -1);
    params.motor_resistance_ohm = 0.0;
    assert_int_equal(plant_init(&plant, &params, NULL, NULL, NULL), -1);
    plant_params_default(&params);
    params.substep_s = NAN;
    assert_int_equal(plant_init(&plant, &params, NULL, NULL, NULL), -1);
    plant_params_default(&params);
    params.steer_coulomb_nm = -1.0;
    assert_int_equal(plant_init(&plant, &params, NULL, NULL, NULL), -1);
    plant_params_default(&params);
    params.robot.d_m = 0.0;
    assert_int_equal(plant_init(&plant, &params, NULL, NULL, NULL), -1);
    /* the rotor inertia reaches the oracle reflected through each gear: the kinetic
     * energy gains 1/2 J (N_drive^2 theta_dot^2 + N_steer^2 phi_dot^2) per chain */
    struct plant bare;
    double rate[6];
    plant_params_default(&params);
    init_ok(&bare, &params, moving_q0, moving_nu0, NULL);
    params.motor_rotor_inertia_kgm2 = 2.0e-6;
    init_ok(&plant, &params, moving_q0, moving_nu0, NULL);
    plant_joints(&plant, NULL, rate);
    double rotor_j = 0.0;
    for (int joint = 0; joint < 6; ++joint) {
        const double ratio = (joint % 2 == 0) ? 19.0 : 50.0;
        rotor_j += 0.5 * 2.0e-6 * ratio * ratio * rate[joint] * rate[joint];
    }
    assert_true(rotor_j > 1e-3);
    assert_close(plant_kinetic_energy_j(&plant) - plant_kinetic_energy_j(&bare), rotor_j, 1e-12);
}

/* An open lead: no current and no motor torque whatever the duty; the others drive on. */
static void an_open_lead_carries_no_current_and_gives_no_torque(void **state)
{
    (void)state;
    struct plant_params params;
    lossy_params(&params);
    struct plant plant;
    init_ok(&plant, &params, moving_q0, moving_nu0, NULL);
    run(&plant, mixed_duty, 0.05);
    double current[6];
    plant_motor_currents_a(&plant, current);
    assert_true(fabs(current[0]) > 0.1); /* it carried current before */
    plant_set_open_lead(&plant, 0);
    run(&plant, mixed_duty, 0.2);
    double motor[6];
    plant_motor_currents_a(&plant, current);
    plant_joint_torques_nm(&plant, motor, NULL);
    assert_true(current[0] == 0.0 && motor[0] == 0.0);
    assert_true(fabs(current[2]) > 0.01 && fabs(motor[2]) > 1e-3); /* drive 2 still drives */
    assert_state_finite(&plant);
}

/* The anchor holds the platform within millimetres against full duty, and stays put. */
static void an_anchored_platform_stays_within_millimetres_of_its_pose(void **state)
{
    (void)state;
    struct plant_params params;
    plant_params_default(&params);
    struct plant plant;
    init_ok(&plant, &params, moving_q0, moving_nu0, NULL);
    double x0, y0, b0;
    plant_pose(&plant, &x0, &y0, &b0);
    plant_set_anchor(&plant, 2e4, 1e3);
    const double full[6] = {1.0, 0.2, 1.0, -0.2, 0.0, 0.0};
    run(&plant, full, 1.0);
    double x, y, b, nu[3];
    plant_pose(&plant, &x, &y, &b);
    plant_state(&plant, NULL, nu);
    /* It started at 0.36 m/s: the spring took that up within 20 mm (17.8), and 0.05 rad. */
    assert_true(hypot(x - x0, y - y0) < 0.02 && fabs(b - b0) < 0.05);
    assert_true(hypot(nu[0], nu[1]) < 1e-3);
    /* Unanchored, the same duty turns it by more than half a radian in that second. */
    init_ok(&plant, &params, moving_q0, moving_nu0, NULL);
    run(&plant, full, 1.0);
    plant_pose(&plant, &x, &y, &b);
    assert_true(fabs(b - b0) > 0.5); /* 1.48 rad */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(energy_in_equals_kinetic_magnetic_change_plus_losses_over_one_second),
        cmocka_unit_test(instantaneous_powers_are_v_times_i_and_r_i_squared),
        cmocka_unit_test(open_wheel3_motors_carry_no_current_and_their_joints_see_only_friction),
        cmocka_unit_test(joint_torques_are_means_over_the_last_step),
        cmocka_unit_test(equal_drive_duty_reaches_back_emf_speed_within_one_percent),
        cmocka_unit_test(duty_is_clamped_and_nan_duty_counts_as_zero),
        cmocka_unit_test(counts_at_init_follow_joint_angles_and_initial_offsets),
        cmocka_unit_test(drive_counts_follow_angle_through_many_wraps_and_count_down_on_reversal),
        cmocka_unit_test(steer_index_flags_each_crossing_latches_its_count_and_clears_on_read),
        cmocka_unit_test(external_wrench_acts_in_body_frame),
        cmocka_unit_test(results_agree_to_1e6_at_substeps_1e4_and_5e5_after_one_second),
        cmocka_unit_test(step_uses_ceil_of_duration_over_substep_equal_substeps),
        cmocka_unit_test(failed_step_leaves_state_unchanged),
        cmocka_unit_test(init_rejects_non_physical_parameters_and_singular_robot),
        cmocka_unit_test(an_open_lead_carries_no_current_and_gives_no_torque),
        cmocka_unit_test(an_anchored_platform_stays_within_millimetres_of_its_pose),
    };
    const int count = (int)(sizeof(tests) / sizeof(tests[0]));
    const int failed = cmocka_run_group_tests(tests, NULL, NULL);
    fflush(stderr); /* cmocka reports on stderr; keep the closing line last */
    printf("%d passed, %d failed\n", count - failed, failed);
    return failed == 0 ? 0 : 1;
}

/*
 * plant: the oracle's mechanics with motors, gear friction and encoders
 * (docs/plant.md). The RK4 state is x = (q, nu, currents of motors 0..3); the
 * power and torque integrals ride along as quadratures with the same weights, so
 * the energy bookkeeping is as accurate as the state.
 */
#include "plant.h"

#include <math.h>
#include <stddef.h>

#define PLANT_TWO_PI 6.28318530717958647692
/* Velocity scale of the smoothed Coulomb friction tanh(omega / scale). */
#define PLANT_COULOMB_SCALE_RAD_S 0.05
/* The brake's: wide enough that RK4 at the plant's substep stays stable on a wheel. */
#define PLANT_BRAKE_SCALE_RAD_S 1.0
/* Slack on duration / substep so that 1e-3 / 1e-4 gives 10 substeps, not 11. */
#define PLANT_SUBSTEP_SLACK 1e-9
/* More substeps than this in one call is refused (and would take hours anyway). */
#define PLANT_MAX_SUBSTEPS 1e9
/* 16-bit hardware counters */
#define PLANT_COUNTER_MODULUS 65536.0

/* Layout of the integrated state x. */
enum { X_Q = 0, X_NU = X_Q + ORACLE_NQ, X_I = X_NU + ORACLE_NU, X_N = X_I + PLANT_NPOWERED };

/* Layout of the quadratures (integrated, never fed back). */
enum {
    A_P_IN = 0,
    A_P_RES = 1,
    A_P_FRIC = 2,
    A_P_EXT = 3,
    A_TAU_M = 4,
    A_TAU_F = A_TAU_M + PLANT_NJOINT,
    A_N = A_TAU_F + PLANT_NJOINT
};

void plant_params_default(struct plant_params *params)
{
    oracle_robot_default(&params->robot);
    params->bus_voltage_v = 24.0;
    params->motor_kt_nm_a = 0.0235;
    params->motor_resistance_ohm = 1.9;
    params->motor_inductance_h = 0.00035;
    params->motor_rotor_inertia_kgm2 = 0.0;
    params->drive_gear_ratio = 19.0;
    params->steer_gear_ratio = 50.0;
    params->drive_viscous_nm_s = 0.0;
    params->drive_coulomb_nm = 0.0;
    params->steer_viscous_nm_s = 0.0;
    params->steer_coulomb_nm = 0.0;
    params->counts_per_motor_rev = 2000.0;
    for (int i = 0; i < 3; ++i) {
        params->steer_index_rad[i] = 0.0;
    }
    params->substep_s = 1e-4;
}

/* ---- joints in motor order ---- */

static int is_drive(int joint)
{
    return joint % 2 == 0;
}

/* Index of joint `joint` (motor order) in q. */
static int joint_q_index(int joint)
{
    const int chain = joint / 2;
    return is_drive(joint) ? ORACLE_Q_THETA1 + chain : ORACLE_Q_PHI1 + chain;
}

static double gear_ratio(const struct plant_params *params, int joint)
{
    return is_drive(joint) ? params->drive_gear_ratio : params->steer_gear_ratio;
}

/* Gear friction on the joint side: viscous plus Coulomb smoothed by tanh. */
static double friction_torque(const struct plant_params *params, int joint, double rate_rad_s)
{
    const double viscous =
        is_drive(joint) ? params->drive_viscous_nm_s : params->steer_viscous_nm_s;
    const double coulomb = is_drive(joint) ? params->drive_coulomb_nm : params->steer_coulomb_nm;
    return -viscous * rate_rad_s - coulomb * tanh(rate_rad_s / PLANT_COULOMB_SCALE_RAD_S);
}

/* ---- encoders ---- */

/* Counter value for `motor_revs` motor revolutions from joint angle 0. */
static uint16_t counter_value(const struct plant *plant, int joint, double motor_revs)
{
    const double raw = floor(motor_revs * plant->params.counts_per_motor_rev);
    double wrapped = fmod(raw, PLANT_COUNTER_MODULUS);

    if (wrapped < 0.0) {
        wrapped += PLANT_COUNTER_MODULUS;
    }
    return (uint16_t)(((uint32_t)wrapped + plant->initial_counts[joint]) & 0xffffu);
}

static double motor_revs(const struct plant *plant, int joint, double angle_rad)
{
    return gear_ratio(&plant->params, joint) * angle_rad / PLANT_TWO_PI;
}

/*
 * Which index revolution the joint is in: the index lies on the boundaries
 * between cells. Drive joints: one index per motor revolution at motor angle 0.
 * Steering joints: one per steering revolution at steer_index_rad.
 */
static double index_cell(const struct plant *plant, int joint, double angle_rad)
{
    if (is_drive(joint)) {
        return floor(motor_revs(plant, joint, angle_rad));
    }
    return floor((angle_rad - plant->params.steer_index_rad[joint / 2]) / PLANT_TWO_PI);
}

/* Counter value exactly at the index on the lower boundary of cell `cell`. */
static uint16_t index_count(const struct plant *plant, int joint, double cell)
{
    if (is_drive(joint)) {
        return counter_value(plant, joint, cell);
    }
    return counter_value(
        plant, joint,
        motor_revs(plant, joint, plant->params.steer_index_rad[joint / 2] + PLANT_TWO_PI * cell));
}

/* Latch the index crossings between the stored cells and configuration q. */
static void update_index(struct plant *plant, const double q[9])
{
    for (int joint = 0; joint < PLANT_NJOINT; ++joint) {
        const double cell = index_cell(plant, joint, q[joint_q_index(joint)]);
        const double old_cell = plant->index_cell[joint];

        if (cell != old_cell) {
            /* Moving up, the last boundary passed is the lower one of the new cell;
             * moving down, the upper one. */
            const double boundary = (cell > old_cell) ? cell : cell + 1.0;
            plant->index_counts[joint] = index_count(plant, joint, boundary);
            plant->index_flags |= 1u << joint;
            plant->index_cell[joint] = cell;
        }
    }
}

/* ---- dynamics ---- */

/*
 * State derivative dx of x, with the integrands of the quadratures in aux.
 * Returns 0, or -1 if the oracle reports a singular solve.
 */
static int state_rate(const struct plant *plant, const double x[X_N], double dx[X_N],
                      double aux[A_N])
{
    const struct plant_params *params = &plant->params;
    const double *q = &x[X_Q];
    const double *nu = &x[X_NU];
    const double *current = &x[X_I];
    const double beta = q[ORACLE_Q_BETA];
    const double cb = cos(beta);
    const double sb = sin(beta);
    double s[9][3], gen_force[ORACLE_NQ] = {0.0};

    if (oracle_basis(&params->robot, q, s) != 0) {
        return -1;
    }
    for (int i = 0; i < ORACLE_NQ; ++i) {
        dx[X_Q + i] = s[i][0] * nu[0] + s[i][1] * nu[1] + s[i][2] * nu[2];
    }
    for (int i = 0; i < A_N; ++i) {
        aux[i] = 0.0;
    }
    for (int joint = 0; joint < PLANT_NJOINT; ++joint) {
        const int qi = joint_q_index(joint);
        const double rate = dx[X_Q + qi];
        const double ratio = gear_ratio(params, joint);
        /* A brake (fault injection: a jammed joint) acts like Coulomb friction. */
        const double tau_f = friction_torque(params, joint, rate) -
                             plant->brake_nm[joint] * tanh(rate / PLANT_BRAKE_SCALE_RAD_S);
        double tau_m = 0.0;

        if (joint < PLANT_NPOWERED && plant->open_lead[joint] != 0) {
            dx[X_I + joint] = 0.0; /* open winding: the current stays at zero */
        } else if (joint < PLANT_NPOWERED) {
            const double i_a = current[joint];
            const double v = plant->voltage_v[joint];
            /* K_e = K_t in SI; the back-EMF sees the motor speed N omega */
            dx[X_I + joint] =
                (v - params->motor_resistance_ohm * i_a - params->motor_kt_nm_a * ratio * rate) /
                params->motor_inductance_h;
            tau_m = ratio * params->motor_kt_nm_a * i_a;
            aux[A_P_IN] += v * i_a;
            aux[A_P_RES] += params->motor_resistance_ohm * i_a * i_a;
        }
        gen_force[qi] = tau_m + tau_f;
        aux[A_P_FRIC] -= tau_f * rate;
        aux[A_TAU_M + joint] = tau_m;
        aux[A_TAU_F + joint] = tau_f;
    }
    /* body-frame force rotated to world; the moment is the same in both */
    gen_force[ORACLE_Q_X] = cb * plant->wrench_body[0] - sb * plant->wrench_body[1];
    gen_force[ORACLE_Q_Y] = sb * plant->wrench_body[0] + cb * plant->wrench_body[1];
    gen_force[ORACLE_Q_BETA] = plant->wrench_body[2];
    if (plant->anchor_stiffness_n_m > 0.0) {
        /* The obstacle's spring-damper towards the anchor pose, world frame. */
        const double k = plant->anchor_stiffness_n_m;
        const double c = plant->anchor_damping_n_s_m;
        for (int a = 0; a < 3; ++a) {
            gen_force[ORACLE_Q_X + a] -=
                k * (q[ORACLE_Q_X + a] - plant->anchor_q[a]) + c * dx[X_Q + ORACLE_Q_X + a];
        }
    }
    aux[A_P_EXT] = gen_force[ORACLE_Q_X] * dx[X_Q + ORACLE_Q_X] +
                   gen_force[ORACLE_Q_Y] * dx[X_Q + ORACLE_Q_Y] +
                   gen_force[ORACLE_Q_BETA] * dx[X_Q + ORACLE_Q_BETA];
    return oracle_forward_dynamics(&params->robot, q, nu, gen_force, &dx[X_NU]);
}

/*
 * One classical RK4 substep of x over h_s; the quadratures of the substep are
 * added to quad. Returns 0, or -1 if singular (x is then unchanged).
 */
static int rk4_substep(const struct plant *plant, double x[X_N], double quad[A_N], double h_s)
{
    static const double stage_frac[3] = {0.5, 0.5, 1.0};
    static const double weight[4] = {1.0 / 6.0, 2.0 / 6.0, 2.0 / 6.0, 1.0 / 6.0};
    double k[4][X_N], aux[4][A_N], x_stage[X_N];

    if (state_rate(plant, x, k[0], aux[0]) != 0) {
        return -1;
    }
    for (int stage = 1; stage < 4; ++stage) {
        const double h_stage = stage_frac[stage - 1] * h_s;
        for (int i = 0; i < X_N; ++i) {
            x_stage[i] = x[i] + h_stage * k[stage - 1][i];
        }
        if (state_rate(plant, x_stage, k[stage], aux[stage]) != 0) {
            return -1;
        }
    }
    for (int i = 0; i < X_N; ++i) {
        x[i] += h_s * (weight[0] * k[0][i] + weight[1] * k[1][i] + weight[2] * k[2][i] +
                       weight[3] * k[3][i]);
    }
    for (int i = 0; i < A_N; ++i) {
        quad[i] += h_s * (weight[0] * aux[0][i] + weight[1] * aux[1][i] + weight[2] * aux[2][i] +
                          weight[3] * aux[3][i]);
    }
    return 0;
}

static int all_finite(const double *v, int n)
{
    for (int i = 0; i < n; ++i) {
        if (!isfinite(v[i])) {
            return 0;
        }
    }
    return 1;
}

/* q_dot = S(q) nu at the plant's state. Returns 0, or -1 if singular. */
static int update_rates(struct plant *plant)
{
    double s[9][3];

    if (oracle_basis(&plant->params.robot, plant->q, s) != 0) {
        return -1;
    }
    for (int i = 0; i < ORACLE_NQ; ++i) {
        plant->q_dot[i] = s[i][0] * plant->nu[0] + s[i][1] * plant->nu[1] + s[i][2] * plant->nu[2];
    }
    return 0;
}

static int params_valid(const struct plant_params *p)
{
    const double positive[] = {p->motor_resistance_ohm, p->motor_inductance_h,
                               p->drive_gear_ratio,     p->steer_gear_ratio,
                               p->counts_per_motor_rev, p->substep_s};
    const double non_negative[] = {
        p->bus_voltage_v,      p->motor_kt_nm_a,    p->motor_rotor_inertia_kgm2,
        p->drive_viscous_nm_s, p->drive_coulomb_nm, p->steer_viscous_nm_s,
        p->steer_coulomb_nm};

    for (size_t i = 0; i < sizeof(positive) / sizeof(positive[0]); ++i) {
        if (!(positive[i] > 0.0) || !isfinite(positive[i])) {
            return 0;
        }
    }
    for (size_t i = 0; i < sizeof(non_negative) / sizeof(non_negative[0]); ++i) {
        if (!(non_negative[i] >= 0.0) || !isfinite(non_negative[i])) {
            return 0;
        }
    }
    return all_finite(p->steer_index_rad, 3);
}

/* ---- public interface ---- */

int plant_init(struct plant *plant, const struct plant_params *params, const double q0[9],
               const double nu0[3], const uint16_t initial_counts[6])
{
    const double zero_force[ORACLE_NQ] = {0.0};
    double nu_dot[ORACLE_NU];

    if (!params_valid(params)) {
        return -1;
    }
    *plant = (struct plant){.params = *params};
    plant->params.robot.rotor_drive_kgm2 =
        params->motor_rotor_inertia_kgm2 * params->drive_gear_ratio * params->drive_gear_ratio;
    plant->params.robot.rotor_steer_kgm2 =
        params->motor_rotor_inertia_kgm2 * params->steer_gear_ratio * params->steer_gear_ratio;
    for (int i = 0; i < ORACLE_NQ; ++i) {
        plant->q[i] = (q0 != NULL) ? q0[i] : 0.0;
    }
    for (int i = 0; i < ORACLE_NU; ++i) {
        plant->nu[i] = (nu0 != NULL) ? nu0[i] : 0.0;
    }
    for (int joint = 0; joint < PLANT_NJOINT; ++joint) {
        plant->initial_counts[joint] = (initial_counts != NULL) ? initial_counts[joint] : 0u;
    }
    if (!all_finite(plant->q, ORACLE_NQ) || !all_finite(plant->nu, ORACLE_NU) ||
        update_rates(plant) != 0 ||
        oracle_forward_dynamics(&plant->params.robot, plant->q, plant->nu, zero_force, nu_dot) !=
            0 ||
        !all_finite(nu_dot, ORACLE_NU)) {
        return -1;
    }
    for (int joint = 0; joint < PLANT_NJOINT; ++joint) {
        plant->index_cell[joint] = index_cell(plant, joint, plant->q[joint_q_index(joint)]);
    }
    return 0;
}

int plant_step(struct plant *plant, const double duty[6], double duration_s)
{
    const struct plant saved = *plant;
    double n_sub, h_s, x[X_N], quad[A_N] = {0.0};

    if (!(duration_s >= 0.0) || !isfinite(duration_s)) {
        return -1;
    }
    if (duration_s == 0.0) {
        return 0;
    }
    n_sub = ceil(duration_s / plant->params.substep_s - PLANT_SUBSTEP_SLACK);
    if (n_sub < 1.0) {
        n_sub = 1.0;
    }
    if (n_sub > PLANT_MAX_SUBSTEPS) {
        return -1;
    }
    h_s = duration_s / n_sub;

    for (int motor = 0; motor < PLANT_NPOWERED; ++motor) {
        double d = duty[motor];
        if (isnan(d)) {
            d = 0.0;
        }
        d = (d > 1.0) ? 1.0 : ((d < -1.0) ? -1.0 : d);
        plant->voltage_v[motor] = d * plant->params.bus_voltage_v;
    }
    for (int i = 0; i < ORACLE_NQ; ++i) {
        x[X_Q + i] = plant->q[i];
    }
    for (int i = 0; i < ORACLE_NU; ++i) {
        x[X_NU + i] = plant->nu[i];
    }
    for (int i = 0; i < PLANT_NPOWERED; ++i) {
        x[X_I + i] = plant->current_a[i];
    }

    for (long sub = 0; sub < (long)n_sub; ++sub) {
        if (rk4_substep(plant, x, quad, h_s) != 0 || !all_finite(x, X_N)) {
            *plant = saved;
            return -1;
        }
        update_index(plant, &x[X_Q]);
    }

    for (int i = 0; i < ORACLE_NQ; ++i) {
        plant->q[i] = x[X_Q + i];
    }
    for (int i = 0; i < ORACLE_NU; ++i) {
        plant->nu[i] = x[X_NU + i];
    }
    for (int i = 0; i < PLANT_NPOWERED; ++i) {
        plant->current_a[i] = x[X_I + i];
    }
    if (update_rates(plant) != 0 || !all_finite(quad, A_N)) {
        *plant = saved;
        return -1;
    }
    plant->energy.electrical_in_j += quad[A_P_IN];
    plant->energy.resistive_loss_j += quad[A_P_RES];
    plant->energy.friction_loss_j += quad[A_P_FRIC];
    plant->energy.external_work_j += quad[A_P_EXT];
    for (int joint = 0; joint < PLANT_NJOINT; ++joint) {
        plant->motor_torque_nm[joint] = quad[A_TAU_M + joint] / duration_s;
        plant->friction_torque_nm[joint] = quad[A_TAU_F + joint] / duration_s;
    }
    plant->t_s += duration_s;
    return 0;
}

void plant_sample(struct plant *plant, struct plant_sample *out)
{
    for (int joint = 0; joint < PLANT_NJOINT; ++joint) {
        out->counts[joint] =
            counter_value(plant, joint, motor_revs(plant, joint, plant->q[joint_q_index(joint)]));
        out->index_counts[joint] = plant->index_counts[joint];
    }
    out->index_flags = plant->index_flags;
    out->t_s = plant->t_s;
    plant->index_flags = 0u;
}

void plant_set_brake(struct plant *plant, int joint, double torque_nm)
{
    if (joint >= 0 && joint < PLANT_NJOINT) {
        plant->brake_nm[joint] = torque_nm;
    }
}

void plant_set_open_lead(struct plant *plant, int motor)
{
    if (motor >= 0 && motor < PLANT_NPOWERED) {
        plant->open_lead[motor] = 1;
        plant->current_a[motor] = 0.0;
    }
}

void plant_set_anchor(struct plant *plant, double stiffness_n_m, double damping_n_s_m)
{
    for (int a = 0; a < 3; ++a) {
        plant->anchor_q[a] = plant->q[ORACLE_Q_X + a];
    }
    plant->anchor_stiffness_n_m = stiffness_n_m;
    plant->anchor_damping_n_s_m = damping_n_s_m;
}

void plant_set_external_wrench(struct plant *plant, double fx_n, double fy_n, double mz_nm)
{
    plant->wrench_body[0] = fx_n;
    plant->wrench_body[1] = fy_n;
    plant->wrench_body[2] = mz_nm;
}

double plant_time_s(const struct plant *plant)
{
    return plant->t_s;
}

void plant_pose(const struct plant *plant, double *x_m, double *y_m, double *beta_rad)
{
    if (x_m != NULL) {
        *x_m = plant->q[ORACLE_Q_X];
    }
    if (y_m != NULL) {
        *y_m = plant->q[ORACLE_Q_Y];
    }
    if (beta_rad != NULL) {
        *beta_rad = plant->q[ORACLE_Q_BETA];
    }
}

void plant_state(const struct plant *plant, double q[9], double nu[3])
{
    for (int i = 0; q != NULL && i < ORACLE_NQ; ++i) {
        q[i] = plant->q[i];
    }
    for (int i = 0; nu != NULL && i < ORACLE_NU; ++i) {
        nu[i] = plant->nu[i];
    }
}

void plant_joints(const struct plant *plant, double angle_rad[6], double rate_rad_s[6])
{
    for (int joint = 0; joint < PLANT_NJOINT; ++joint) {
        if (angle_rad != NULL) {
            angle_rad[joint] = plant->q[joint_q_index(joint)];
        }
        if (rate_rad_s != NULL) {
            rate_rad_s[joint] = plant->q_dot[joint_q_index(joint)];
        }
    }
}

void plant_motor_currents_a(const struct plant *plant, double current_a[6])
{
    for (int joint = 0; joint < PLANT_NJOINT; ++joint) {
        current_a[joint] = (joint < PLANT_NPOWERED) ? plant->current_a[joint] : 0.0;
    }
}

void plant_joint_torques_nm(const struct plant *plant, double motor_nm[6], double friction_nm[6])
{
    for (int joint = 0; joint < PLANT_NJOINT; ++joint) {
        if (motor_nm != NULL) {
            motor_nm[joint] = plant->motor_torque_nm[joint];
        }
        if (friction_nm != NULL) {
            friction_nm[joint] = plant->friction_torque_nm[joint];
        }
    }
}

double plant_kinetic_energy_j(const struct plant *plant)
{
    return oracle_kinetic_energy(&plant->params.robot, plant->q, plant->q_dot);
}

double plant_magnetic_energy_j(const struct plant *plant)
{
    double sum = 0.0;

    for (int i = 0; i < PLANT_NPOWERED; ++i) {
        sum += 0.5 * plant->params.motor_inductance_h * plant->current_a[i] * plant->current_a[i];
    }
    return sum;
}

double plant_electrical_power_w(const struct plant *plant)
{
    double sum = 0.0;

    for (int i = 0; i < PLANT_NPOWERED; ++i) {
        sum += plant->voltage_v[i] * plant->current_a[i];
    }
    return sum;
}

double plant_resistive_power_w(const struct plant *plant)
{
    double sum = 0.0;

    for (int i = 0; i < PLANT_NPOWERED; ++i) {
        sum += plant->params.motor_resistance_ohm * plant->current_a[i] * plant->current_a[i];
    }
    return sum;
}

void plant_energy(const struct plant *plant, struct plant_energy *out)
{
    *out = plant->energy;
}

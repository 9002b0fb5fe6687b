#include "mjplant.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define TWO_PI      6.283185307179586
#define SETTLE_S    0.3
#define NV_PLANAR   12 /* free joint (6) and six hinges */
#define COUNTER_MOD 65536.0

static const char *const joint_names[PLANT_NJOINT] = {"drive1", "steer1", "drive2",
                                                      "steer2", "drive3", "steer3"};

static bool is_drive(int joint)
{
    return joint % 2 == 0;
}

static double gear(const struct plant_params *p, int joint)
{
    return is_drive(joint) ? p->drive_gear_ratio : p->steer_gear_ratio;
}

/* Heading of the platform from its quaternion (w, x, y, z), for a level platform. */
static double quat_yaw(const mjtNum *quat)
{
    return atan2(2.0 * (quat[0] * quat[3] + quat[1] * quat[2]),
                 1.0 - 2.0 * (quat[2] * quat[2] + quat[3] * quat[3]));
}

/* Rotate @p quat about the world vertical by @p angle (left multiplication). */
static void quat_turn(mjtNum *quat, double angle)
{
    const double c = cos(0.5 * angle), s = sin(0.5 * angle);
    const double w = quat[0], x = quat[1], y = quat[2], z = quat[3];
    quat[0] = c * w - s * z;
    quat[1] = c * x - s * y;
    quat[2] = c * y + s * x;
    quat[3] = c * z + s * w;
}

/*
 * Encoders. A joint at angle a reads floor(a * counts_per_rad) plus its
 * initial count, modulo 2^16. Index cells: a drive index at every motor
 * revolution, a steering index once a steering revolution at steer_index.
 */
static uint16_t counter_of(const struct mjplant *plant, int joint, double whole_counts)
{
    double c = fmod(whole_counts, COUNTER_MOD);
    c = c < 0.0 ? c + COUNTER_MOD : c;
    return (uint16_t)(((uint32_t)c + plant->initial_counts[joint]) & 0xffffu);
}

static uint16_t counter_at(const struct mjplant *plant, int joint, double angle_rad)
{
    return counter_of(plant, joint, floor(angle_rad * plant->counts_per_rad[joint]));
}

static double index_origin(const struct mjplant *plant, int joint)
{
    return is_drive(joint) ? 0.0 : plant->params.steer_index_rad[joint / 2];
}

static double index_pitch(const struct mjplant *plant, int joint)
{
    return is_drive(joint) ? TWO_PI / gear(&plant->params, joint) : TWO_PI;
}

static double cell_of(const struct mjplant *plant, int joint, double angle_rad)
{
    return floor((angle_rad - index_origin(plant, joint)) / index_pitch(plant, joint));
}

static void latch_index(struct mjplant *plant)
{
    for (int k = 0; k < PLANT_NJOINT; k++) {
        const double cell = cell_of(plant, k, plant->data->qpos[plant->qpos_adr[k]]);
        if (cell == plant->index_cell[k]) {
            continue;
        }
        /* The boundary last passed: the new cell's lower one going up, its upper one going down. */
        const double edge = cell > plant->index_cell[k] ? cell : cell + 1.0;
        /* A drive index sits on a whole motor turn: its count is exact, not rounded from an angle.
         */
        plant->index_counts[k] =
            is_drive(k)
                ? counter_of(plant, k, edge * plant->params.counts_per_motor_rev)
                : counter_at(plant, k, index_origin(plant, k) + edge * index_pitch(plant, k));
        plant->index_flags |= 1u << k;
        plant->index_cell[k] = cell;
    }
}

/* World position of wheel @p i's floor contact: r below its centre. */
static void contact_point(const struct mjplant *plant, int i, mjtNum point[3])
{
    const mjtNum *centre = plant->data->xpos + 3 * plant->wheel_body[i];
    point[0] = centre[0];
    point[1] = centre[1];
    point[2] = centre[2] - plant->params.robot.r_m;
}

static double measure_slip(struct mjplant *plant)
{
    mjtNum jacp[3 * NV_PLANAR];
    double sum = 0.0;
    for (int i = 0; i < 3; i++) {
        mjtNum point[3];
        contact_point(plant, i, point);
        mj_jac(plant->model, plant->data, jacp, NULL, point, plant->wheel_body[i]);
        for (int row = 0; row < 2; row++) {
            double v = 0.0;
            for (int j = 0; j < plant->model->nv; j++) {
                v += jacp[row * plant->model->nv + j] * plant->data->qvel[j];
            }
            sum += v * v;
        }
    }
    return sqrt(sum);
}

/* Solve the 6 x 6 system a x = b for three right-hand sides (columns of b, overwritten). */
static int solve6(double a[6][6], double b[6][3])
{
    for (int c = 0; c < 6; c++) {
        int piv = c;
        for (int r = c + 1; r < 6; r++) {
            piv = fabs(a[r][c]) > fabs(a[piv][c]) ? r : piv;
        }
        if (!(fabs(a[piv][c]) > 1e-12)) {
            return -1;
        }
        for (int k = 0; k < 6; k++) {
            const double t = a[c][k];
            a[c][k] = a[piv][k];
            a[piv][k] = t;
        }
        for (int k = 0; k < 3; k++) {
            const double t = b[c][k];
            b[c][k] = b[piv][k];
            b[piv][k] = t;
        }
        for (int r = c + 1; r < 6; r++) {
            const double f = a[r][c] / a[c][c];
            for (int k = c; k < 6; k++) {
                a[r][k] -= f * a[c][k];
            }
            for (int k = 0; k < 3; k++) {
                b[r][k] -= f * b[c][k];
            }
        }
    }
    for (int r = 5; r >= 0; r--) {
        for (int k = 0; k < 3; k++) {
            for (int j = r + 1; j < 6; j++) {
                b[r][k] -= a[r][j] * b[j][k];
            }
            b[r][k] /= a[r][r];
        }
    }
    return 0;
}

/*
 * The basis S at the present kinematics: the platform's planar rates from nu,
 * the six hinge rates from the six rolling rows A_j qj = -A_p v_p, where A's
 * rows are the horizontal components of the contact points' Jacobians.
 */
static int planar_basis(struct mjplant *plant, double *s)
{
    const int nv = plant->model->nv;
    mjtNum jacp[3 * NV_PLANAR];
    double a[6][NV_PLANAR];
    for (int i = 0; i < 3; i++) {
        mjtNum point[3];
        contact_point(plant, i, point);
        mj_jac(plant->model, plant->data, jacp, NULL, point, plant->wheel_body[i]);
        for (int row = 0; row < 2; row++) {
            for (int j = 0; j < nv; j++) {
                a[2 * i + row][j] = jacp[row * nv + j];
            }
        }
    }
    const double beta = quat_yaw(plant->data->qpos + 3);
    const double c = cos(beta), sn = sin(beta);
    memset(s, 0, sizeof(double) * (size_t)nv * 3);
    /* Platform rows: world velocity R(beta) (vx, vy) and the yaw rate. */
    const double platform[3][3] = {{c, -sn, 0.0}, {sn, c, 0.0}, {0.0, 0.0, 1.0}};
    const int platform_dof[3] = {0, 1, 5};
    double aj[6][6], rhs[6][3];
    for (int row = 0; row < 6; row++) {
        for (int u = 0; u < 3; u++) {
            rhs[row][u] = 0.0;
            for (int j = 0; j < 3; j++) {
                rhs[row][u] -= a[row][platform_dof[j]] * platform[j][u];
            }
        }
        for (int k = 0; k < PLANT_NJOINT; k++) {
            aj[row][k] = a[row][plant->dof_adr[k]];
        }
    }
    if (solve6(aj, rhs) != 0) {
        return -1;
    }
    for (int u = 0; u < 3; u++) {
        for (int j = 0; j < 3; j++) {
            s[platform_dof[j] * 3 + u] = platform[j][u];
        }
        for (int k = 0; k < PLANT_NJOINT; k++) {
            s[plant->dof_adr[k] * 3 + u] = rhs[k][u];
        }
    }
    return 0;
}

/* Platform pose and joint angles from q; height and tilt stay. */
static void set_positions(struct mjplant *plant, const double q[9])
{
    mjtNum *qpos = plant->data->qpos;
    qpos[0] = q[0];
    qpos[1] = q[1];
    quat_turn(qpos + 3, q[2] - quat_yaw(qpos + 3));
    for (int i = 0; i < 3; i++) {
        qpos[plant->qpos_adr[2 * i + 1]] = q[3 + i];
        qpos[plant->qpos_adr[2 * i]] = q[6 + i];
    }
}

int mjplant_set_state(struct mjplant *plant, const double q[9], const double nu[3])
{
    set_positions(plant, q);
    mju_zero(plant->data->qvel, plant->model->nv);
    mj_kinematics(plant->model, plant->data);
    mj_comPos(plant->model, plant->data);
    double s[NV_PLANAR * 3];
    if (planar_basis(plant, s) != 0) {
        return -1;
    }
    for (int j = 0; j < plant->model->nv; j++) {
        plant->data->qvel[j] = s[j * 3] * nu[0] + s[j * 3 + 1] * nu[1] + s[j * 3 + 2] * nu[2];
    }
    mj_forward(plant->model, plant->data);
    return 0;
}

/*
 * MuJoCo prints its warnings on stdout, where the tools write their results;
 * one line on stderr instead. Its counters (mjData.warning) still count, and
 * mjplant_step fails on the ones that matter.
 */
static void warning_to_stderr(const char *msg)
{
    fprintf(stderr, "omnicaster: mujoco warning: %s\n", msg);
}

int mjplant_init(struct mjplant *plant, const struct plant_params *params,
                 const struct mjxml_options *options, const double q0[9], const double nu0[3],
                 const uint16_t initial_counts[6], char *err, size_t err_size)
{
    memset(plant, 0, sizeof(*plant));
    mju_user_warning = warning_to_stderr;
    plant->params = *params;
    plant->timestep_s = options->timestep_s;
    plant->model = mjxml_load(params, options, err, err_size);
    if (plant->model == NULL) {
        return -1;
    }
    mjModel *m = plant->model;
    plant->data = mj_makeData(m);
    if (plant->data == NULL || m->nv != NV_PLANAR) {
        snprintf(err, err_size, "mujoco: unexpected model (nv %d)", m->nv);
        mjplant_free(plant);
        return -1;
    }
    for (int k = 0; k < PLANT_NJOINT; k++) {
        const int id = mj_name2id(m, mjOBJ_JOINT, joint_names[k]);
        plant->qpos_adr[k] = m->jnt_qposadr[id];
        plant->dof_adr[k] = m->jnt_dofadr[id];
        plant->counts_per_rad[k] = gear(params, k) * params->counts_per_motor_rev / TWO_PI;
        plant->initial_counts[k] = initial_counts != NULL ? initial_counts[k] : 0u;
    }
    char name[24];
    for (int i = 0; i < 3; i++) {
        snprintf(name, sizeof(name), "wheel%d", i + 1);
        plant->wheel_body[i] = mj_name2id(m, mjOBJ_BODY, name);
        plant->wheel_geom[i] = mj_name2id(m, mjOBJ_GEOM, name);
    }
    plant->wall_geom = mj_name2id(m, mjOBJ_GEOM, "wall");

    const double zero[9] = {0};
    const double *q = q0 != NULL ? q0 : zero;
    /* Settle onto the floor without the wall, then back to q at rest. */
    const int wall_affinity = plant->wall_geom >= 0 ? m->geom_conaffinity[plant->wall_geom] : 0;
    if (plant->wall_geom >= 0) {
        m->geom_conaffinity[plant->wall_geom] = 0;
    }
    const double rest[3] = {0, 0, 0};
    int rc = mjplant_set_state(plant, q, rest);
    for (double t = 0.0; rc == 0 && t < SETTLE_S; t += m->opt.timestep) {
        mj_step(m, plant->data);
    }
    plant->data->qvel[2] = 0.0;
    rc = rc == 0 ? mjplant_set_state(plant, q, nu0 != NULL ? nu0 : rest) : rc;
    if (plant->wall_geom >= 0) {
        m->geom_conaffinity[plant->wall_geom] = wall_affinity;
    }
    if (rc != 0) {
        snprintf(err, err_size, "mujoco: the rolling constraints are singular at the start");
        mjplant_free(plant);
        return -1;
    }
    plant->data->time = 0.0;
    for (int k = 0; k < PLANT_NJOINT; k++) {
        plant->index_cell[k] = cell_of(plant, k, plant->data->qpos[plant->qpos_adr[k]]);
    }
    plant->slip_m_s = measure_slip(plant);
    return 0;
}

void mjplant_free(struct mjplant *plant)
{
    if (plant->data != NULL) {
        mj_deleteData(plant->data);
    }
    if (plant->model != NULL) {
        mj_deleteModel(plant->model);
    }
    plant->data = NULL;
    plant->model = NULL;
}

static bool state_finite(const struct mjplant *plant)
{
    for (int j = 0; j < plant->model->nq; j++) {
        if (!isfinite(plant->data->qpos[j])) {
            return false;
        }
    }
    for (int j = 0; j < plant->model->nv; j++) {
        if (!isfinite(plant->data->qvel[j])) {
            return false;
        }
    }
    return true;
}

int mjplant_step(struct mjplant *plant, const double duty[6], double duration_s)
{
    if (!(duration_s > 0.0) || !isfinite(duration_s) || plant->model == NULL) {
        return -1;
    }
    mjModel *m = plant->model;
    mjData *d = plant->data;
    const struct plant_params *p = &plant->params;
    /* A relative slack: a float control period (1e-3f is 1.00000005e-3 s) is not 3 steps of 1/2. */
    const double n_steps = ceil(duration_s / plant->timestep_s - 1e-6);
    m->opt.timestep = duration_s / n_steps;
    mju_zero(d->qfrc_applied, m->nv);
    for (int k = 0; k < PLANT_NPOWERED; k++) {
        double u = isnan(duty[k]) ? 0.0 : fmax(-1.0, fmin(1.0, duty[k]));
        /* The source part of the motor current; the back-EMF part is the joint's damping. */
        d->qfrc_applied[plant->dof_adr[k]] =
            gear(p, k) * p->motor_kt_nm_a * u * p->bus_voltage_v / p->motor_resistance_ohm;
    }
    const int warnings_before = d->warning[mjWARN_BADQACC].number;
    for (long s = 0; s < (long)n_steps; s++) {
        mj_step(m, d);
        if (d->warning[mjWARN_BADQACC].number != warnings_before || !state_finite(plant)) {
            return -1;
        }
        latch_index(plant);
    }
    plant->t_s += duration_s;
    plant->slip_m_s = measure_slip(plant);
    return 0;
}

void mjplant_sample(struct mjplant *plant, struct plant_sample *out)
{
    for (int k = 0; k < PLANT_NJOINT; k++) {
        out->counts[k] = counter_at(plant, k, plant->data->qpos[plant->qpos_adr[k]]);
        out->index_counts[k] = plant->index_counts[k];
    }
    out->index_flags = plant->index_flags;
    out->t_s = plant->t_s;
    plant->index_flags = 0u;
}

void mjplant_state(const struct mjplant *plant, double q[9], double nu[3])
{
    const mjtNum *qpos = plant->data->qpos, *qvel = plant->data->qvel;
    const double beta = quat_yaw(qpos + 3);
    if (q != NULL) {
        q[0] = qpos[0];
        q[1] = qpos[1];
        q[2] = beta;
        for (int i = 0; i < 3; i++) {
            q[3 + i] = qpos[plant->qpos_adr[2 * i + 1]];
            q[6 + i] = qpos[plant->qpos_adr[2 * i]];
        }
    }
    if (nu != NULL) {
        nu[0] = cos(beta) * qvel[0] + sin(beta) * qvel[1];
        nu[1] = -sin(beta) * qvel[0] + cos(beta) * qvel[1];
        nu[2] = qvel[5];
    }
}

void mjplant_joints(const struct mjplant *plant, double angle_rad[6], double rate_rad_s[6])
{
    for (int k = 0; k < PLANT_NJOINT; k++) {
        if (angle_rad != NULL) {
            angle_rad[k] = plant->data->qpos[plant->qpos_adr[k]];
        }
        if (rate_rad_s != NULL) {
            rate_rad_s[k] = plant->data->qvel[plant->dof_adr[k]];
        }
    }
}

double mjplant_slip_m_s(const struct mjplant *plant)
{
    return plant->slip_m_s;
}

void mjplant_set_wheel_friction(struct mjplant *plant, int wheel, double friction)
{
    if (wheel >= 0 && wheel < 3 && friction > 0.0) {
        plant->model->geom_friction[3 * plant->wheel_geom[wheel]] = friction;
    }
}

int mjplant_mass_and_basis(struct mjplant *plant, double *m, double *s, int nv_max)
{
    const int nv = plant->model->nv;
    if (nv > nv_max) {
        return -1;
    }
    mj_kinematics(plant->model, plant->data);
    mj_comPos(plant->model, plant->data);
    mj_crb(plant->model, plant->data);
    mj_fullM(plant->model, m, plant->data->qM);
    return planar_basis(plant, s) == 0 ? nv : -1;
}

int mjplant_wall_contacts(const struct mjplant *plant)
{
    int n = 0;
    for (int c = 0; plant->wall_geom >= 0 && c < plant->data->ncon; c++) {
        const mjContact *con = &plant->data->contact[c];
        n += con->geom1 == plant->wall_geom || con->geom2 == plant->wall_geom;
    }
    return n;
}

double mjplant_min_wheel_load_n(const struct mjplant *plant)
{
    double load[3] = {0, 0, 0};
    for (int c = 0; c < plant->data->ncon; c++) {
        const mjContact *con = &plant->data->contact[c];
        for (int i = 0; i < 3; i++) {
            if (con->geom1 == plant->wheel_geom[i] || con->geom2 == plant->wheel_geom[i]) {
                mjtNum force[6];
                mj_contactForce(plant->model, plant->data, c, force);
                load[i] += force[0];
            }
        }
    }
    return fmin(load[0], fmin(load[1], load[2]));
}

int mjplant_operational_inertia(struct mjplant *plant, const double q[9], double i_uu[3][3])
{
    static double m[NV_PLANAR * NV_PLANAR], s[NV_PLANAR * 3];
    /* Level, as the planar model is (a settled platform tilts by a few microradians). */
    mjtNum *quat = plant->data->qpos + 3;
    quat[0] = 1.0;
    quat[1] = quat[2] = quat[3] = 0.0;
    set_positions(plant, q);
    if (mjplant_mass_and_basis(plant, m, s, NV_PLANAR) != NV_PLANAR) {
        return -1;
    }
    double ms[NV_PLANAR * 3];
    for (int j = 0; j < NV_PLANAR; j++) {
        for (int b = 0; b < 3; b++) {
            double sum = 0.0;
            for (int k = 0; k < NV_PLANAR; k++) {
                sum += m[j * NV_PLANAR + k] * s[k * 3 + b];
            }
            ms[j * 3 + b] = sum;
        }
    }
    for (int a = 0; a < 3; a++) {
        for (int b = 0; b < 3; b++) {
            double sum = 0.0;
            for (int j = 0; j < NV_PLANAR; j++) {
                sum += s[j * 3 + a] * ms[j * 3 + b];
            }
            i_uu[a][b] = sum;
        }
    }
    return 0;
}

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dynamics.h"
#include "fmath.h"
#include "impulse.h"
#include "kinematics.h"
#include "paper.h"

#define DEG_TO_RAD 0.017453292519943295

/* Body velocity and its derivative of the path at path time t. */
static void body_motion(const struct trajectory_path *path, double t, double pose[3], float nu[3],
                        float nu_dot[3])
{
    struct trajectory_point p;
    trajectory_eval(path, (float)t, &p);
    const double c = cos((double)p.pose[2]), s = sin((double)p.pose[2]);
    const double vx = c * (double)p.vel[0] + s * (double)p.vel[1];
    const double vy = -s * (double)p.vel[0] + c * (double)p.vel[1];
    const double w = (double)p.vel[2];
    const double ax = c * (double)p.accel[0] + s * (double)p.accel[1];
    const double ay = -s * (double)p.accel[0] + c * (double)p.accel[1];
    /* The body-frame acceleration is nu_dot + w x v. */
    nu[0] = (float)vx;
    nu[1] = (float)vy;
    nu[2] = (float)w;
    nu_dot[0] = (float)(ax + w * vy);
    nu_dot[1] = (float)(ay - w * vx);
    nu_dot[2] = p.accel[2];
    if (pose != NULL) {
        for (int a = 0; a < 3; a++) {
            pose[a] = (double)p.pose[a];
        }
    }
}

/* d/dt of (phi1..3, theta1..3) at joint state y and body velocity nu. */
static void joint_rates(const struct robot_model *model, const double y[6], const float nu[3],
                        double dy[6], float rates[3][3])
{
    const float phi[3] = {(float)y[0], (float)y[1], (float)y[2]};
    struct kin_trig trig;
    kin_trig_from_phi(&trig, phi);
    float r[ROBOT_NCHAIN][3];
    kin_inverse(model, &trig, nu, r);
    for (int i = 0; i < ROBOT_NCHAIN; i++) {
        dy[i] = (double)r[i][KIN_PHI];
        dy[3 + i] = (double)r[i][KIN_THETA];
        if (rates != NULL) {
            memcpy(rates[i], r[i], sizeof(r[i]));
        }
    }
}

static void fill_sample(const struct robot_model *model, const struct trajectory_path *path,
                        double t, const double y[6], struct paper_sample *s)
{
    s->t_s = t;
    body_motion(path, t, s->pose, s->nu, s->nu_dot);
    double dy[6];
    joint_rates(model, y, s->nu, dy, s->rates);
    for (int i = 0; i < 3; i++) {
        s->phi_rad[i] = (float)y[i];
        s->theta_rad[i] = y[3 + i];
    }
}

int paper_track_build(const struct robot_model *model, enum trajectory_kind kind, float period_s,
                      double dt_out_s, int substeps, struct paper_track *track)
{
    memset(track, 0, sizeof(*track));
    struct trajectory_path path;
    const float start[3] = {0.0f, 0.0f, 0.0f};
    trajectory_paper(&path, kind, start);
    if (period_s > 0.0f) {
        path.period_s = period_s;
    }
    if (!(dt_out_s > 0.0) || substeps < 1 || (double)path.period_s / dt_out_s > 1e7) {
        return -1;
    }
    const size_t n = (size_t)floor((double)path.period_s / dt_out_s + 0.5) + 1;
    track->s = calloc(n, sizeof(*track->s));
    if (track->s == NULL) {
        return -1;
    }
    track->n = n;
    double y[6] = {M_PI / 2, M_PI / 2, M_PI / 2, 0.0, 0.0, 0.0};
    double reach_m = 0.0;
    for (int i = 0; i < ROBOT_NCHAIN; i++) {
        reach_m = fmax(reach_m, hypot((double)model->anchor_x_m[i], (double)model->anchor_y_m[i]));
    }
    fill_sample(model, &path, 0.0, y, &track->s[0]);
    for (size_t k = 1; k < n; k++) {
        /*
         * A caster relaxes toward trailing at the rate |v_A| / d (40 /s at
         * 1 m/s for the default robot): the steering equation is stiff, and RK4
         * needs h |v_A| / d well below its stability limit of 2.8. Keep it at 0.5.
         */
        const double t0 = (double)(k - 1) * dt_out_s;
        double speed = 0.0;
        for (int e = 0; e <= 2; e++) {
            float nu_e[3], acc_e[3];
            body_motion(&path, t0 + 0.5 * e * dt_out_s, NULL, nu_e, acc_e);
            speed = fmax(speed,
                         hypot((double)nu_e[0], (double)nu_e[1]) + fabs((double)nu_e[2]) * reach_m);
        }
        const double stiff_steps = ceil(dt_out_s * speed / (0.5 * (double)model->d_m));
        const int steps = stiff_steps > (double)substeps ? (int)fmin(stiff_steps, 1e6) : substeps;
        const double h = dt_out_s / steps;
        for (int j = 0; j < steps; j++) {
            const double t = t0 + j * h;
            float nu0[3], nu1[3], nu2[3], dummy[3];
            body_motion(&path, t, NULL, nu0, dummy);
            body_motion(&path, t + h / 2, NULL, nu1, dummy);
            body_motion(&path, t + h, NULL, nu2, dummy);
            double k1[6], k2[6], k3[6], k4[6], yt[6];
            joint_rates(model, y, nu0, k1, NULL);
            for (int i = 0; i < 6; i++) {
                yt[i] = y[i] + h / 2 * k1[i];
            }
            joint_rates(model, yt, nu1, k2, NULL);
            for (int i = 0; i < 6; i++) {
                yt[i] = y[i] + h / 2 * k2[i];
            }
            joint_rates(model, yt, nu1, k3, NULL);
            for (int i = 0; i < 6; i++) {
                yt[i] = y[i] + h * k3[i];
            }
            joint_rates(model, yt, nu2, k4, NULL);
            for (int i = 0; i < 6; i++) {
                y[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
            }
        }
        fill_sample(model, &path, (double)k * dt_out_s, y, &track->s[k]);
    }
    return 0;
}

void paper_track_free(struct paper_track *track)
{
    free(track->s);
    track->s = NULL;
    track->n = 0;
}

void paper_force(const struct robot_model *model, const struct paper_sample *s, float t[3],
                 float *ke_j)
{
    struct kin_trig trig;
    kin_trig_from_phi(&trig, s->phi_rad);
    struct kin_jacobians jac;
    kin_jacobians_build(model, &trig, &jac);
    struct dyn_terms terms;
    dyn_evaluate(model, &jac, s->nu, s->rates, &terms);
    dyn_force(&terms, s->nu_dot, t);
    if (ke_j != NULL) {
        *ke_j = dyn_kinetic_energy(&terms, s->nu);
    }
}

void paper_sweep_robot(const struct robot_params *base, double platform_kg, double wheels_total_kg,
                       struct robot_params *out)
{
    *out = *base;
    const double wheel_kg = wheels_total_kg / ROBOT_NCHAIN;
    /* Inertias scale with mass; the SPEC wheel (0.5 kg) when the base has none. */
    struct robot_params ref;
    robot_params_default(&ref);
    const struct robot_params *shape = base->m_wheel_kg > 0.0f ? base : &ref;
    const double k = wheel_kg / (double)shape->m_wheel_kg;
    out->m_wheel_kg = (float)wheel_kg;
    out->i_wheel_axle_kgm2 = (float)(k * (double)shape->i_wheel_axle_kgm2);
    out->i_wheel_z_kgm2 = (float)(k * (double)shape->i_wheel_z_kgm2);
    out->m_platform_kg = (float)platform_kg;
    out->i_platform_z_kgm2 =
        (float)(platform_kg / (double)base->m_platform_kg * (double)base->i_platform_z_kgm2);
}

double paper_effect(const float (*ref)[3], const float (*other)[3], size_t n, int axis)
{
    double num = 0.0, den = 0.0;
    for (size_t k = 0; k < n; k++) {
        const double d = (double)other[k][axis] - (double)ref[k][axis];
        num += d * d;
        den += (double)ref[k][axis] * (double)ref[k][axis];
    }
    return den > 0.0 ? sqrt(num / den) : 0.0;
}

bool paper_impulse_curve(const struct robot_model *model, const float phi_deg[3], float restitution,
                         float speed_m_s, double impulse_ns[PAPER_NANGLE])
{
    float phi[3];
    for (int i = 0; i < 3; i++) {
        phi[i] = (float)((double)phi_deg[i] * DEG_TO_RAD);
    }
    struct kin_trig trig;
    kin_trig_from_phi(&trig, phi);
    struct kin_jacobians jac;
    kin_jacobians_build(model, &trig, &jac);
    const float zero[3] = {0.0f, 0.0f, 0.0f};
    float rates[ROBOT_NCHAIN][3];
    kin_inverse(model, &trig, zero, rates);
    struct dyn_terms terms;
    dyn_evaluate(model, &jac, zero, rates, &terms);
    for (int deg = 0; deg < PAPER_NANGLE; deg++) {
        const double a = deg * DEG_TO_RAD;
        const float n[3] = {(float)cos(a), (float)sin(a), 0.0f};
        const float nu[3] = {speed_m_s * n[0], speed_m_s * n[1], 0.0f};
        float f;
        if (!impulse_compute(terms.i_uu, n, nu, restitution, NULL, &f)) {
            return false;
        }
        impulse_ns[deg] = fabs((double)f);
    }
    return true;
}

double paper_spread(const double *v, size_t n, size_t *i_min, size_t *i_max)
{
    size_t lo = 0, hi = 0;
    for (size_t k = 1; k < n; k++) {
        lo = v[k] < v[lo] ? k : lo;
        hi = v[k] > v[hi] ? k : hi;
    }
    if (i_min != NULL) {
        *i_min = lo;
    }
    if (i_max != NULL) {
        *i_max = hi;
    }
    return v[lo] > 0.0 ? v[hi] / v[lo] - 1.0 : HUGE_VAL;
}

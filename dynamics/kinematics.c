#include "kinematics.h"

#include <stddef.h>

#include "fmath.h"
#include "mat3.h"

/*
 * Notation used throughout (docs/model.md): for chain i with anchor
 * A = (ax, ay), s = sin phi, c = cos phi,
 *   e  = (c, -s)   rolling direction of the wheel centre,
 *   n  = (-s, -c)  direction of the steering axis's velocity for eta_dot > 0,
 *   v_A = (vx - w ay, vy + w ax)  velocity of the steering axis.
 * Then theta_dot = e . v_A / r, eta_dot = n . v_A / d, phi_dot = w - eta_dot.
 */

void kin_trig_from_phi(struct kin_trig *trig, const float phi_rad[ROBOT_NCHAIN])
{
    for (unsigned i = 0; i < ROBOT_NCHAIN; i++) {
        fmath_sincosf(phi_rad[i], &trig->sin_phi[i], &trig->cos_phi[i]);
    }
}

void kin_forward_jacobian(const struct robot_model *model, const struct kin_trig *trig,
                          unsigned chain, float g[3][3])
{
    const float s = trig->sin_phi[chain];
    const float c = trig->cos_phi[chain];
    const float ax = model->anchor_x_m[chain];
    const float ay = model->anchor_y_m[chain];
    const float d = model->d_m;
    const float r = model->r_m;
    /* v_C = r theta_dot e + eta_dot d n + (eta_dot + phi_dot) k x (C - A) */
    g[0][KIN_ETA] = -d * s + ay;
    g[1][KIN_ETA] = -d * c - ax;
    g[2][KIN_ETA] = 1.0f;
    g[0][KIN_THETA] = r * c;
    g[1][KIN_THETA] = -r * s;
    g[2][KIN_THETA] = 0.0f;
    g[0][KIN_PHI] = ay;
    g[1][KIN_PHI] = -ax;
    g[2][KIN_PHI] = 1.0f;
}

void kin_forward_jacobian_dphi(const struct robot_model *model, const struct kin_trig *trig,
                               unsigned chain, float dg[3][3])
{
    const float s = trig->sin_phi[chain];
    const float c = trig->cos_phi[chain];
    const float d = model->d_m;
    const float r = model->r_m;
    dg[0][KIN_ETA] = -d * c;
    dg[1][KIN_ETA] = d * s;
    dg[2][KIN_ETA] = 0.0f;
    dg[0][KIN_THETA] = -r * s;
    dg[1][KIN_THETA] = -r * c;
    dg[2][KIN_THETA] = 0.0f;
    for (int row = 0; row < 3; row++) {
        dg[row][KIN_PHI] = 0.0f;
    }
}

void kin_inverse_jacobian(const struct robot_model *model, const struct kin_trig *trig,
                          unsigned chain, float g_inv[3][3])
{
    const float s = trig->sin_phi[chain];
    const float c = trig->cos_phi[chain];
    const float ax = model->anchor_x_m[chain];
    const float ay = model->anchor_y_m[chain];
    const float inv_d = model->inv_d_1_m;
    const float inv_r = model->inv_r_1_m;
    /* eta_dot = n . v_A / d */
    g_inv[KIN_ETA][0] = -s * inv_d;
    g_inv[KIN_ETA][1] = -c * inv_d;
    g_inv[KIN_ETA][2] = (s * ay - c * ax) * inv_d;
    /* theta_dot = e . v_A / r */
    g_inv[KIN_THETA][0] = c * inv_r;
    g_inv[KIN_THETA][1] = -s * inv_r;
    g_inv[KIN_THETA][2] = -(c * ay + s * ax) * inv_r;
    /* phi_dot = w - eta_dot */
    g_inv[KIN_PHI][0] = -g_inv[KIN_ETA][0];
    g_inv[KIN_PHI][1] = -g_inv[KIN_ETA][1];
    g_inv[KIN_PHI][2] = 1.0f - g_inv[KIN_ETA][2];
}

void kin_inverse_jacobian_dphi(const struct robot_model *model, const struct kin_trig *trig,
                               unsigned chain, float dg_inv[3][3])
{
    const float s = trig->sin_phi[chain];
    const float c = trig->cos_phi[chain];
    const float ax = model->anchor_x_m[chain];
    const float ay = model->anchor_y_m[chain];
    const float inv_d = model->inv_d_1_m;
    const float inv_r = model->inv_r_1_m;
    dg_inv[KIN_ETA][0] = -c * inv_d;
    dg_inv[KIN_ETA][1] = s * inv_d;
    dg_inv[KIN_ETA][2] = (c * ay + s * ax) * inv_d;
    dg_inv[KIN_THETA][0] = -s * inv_r;
    dg_inv[KIN_THETA][1] = -c * inv_r;
    dg_inv[KIN_THETA][2] = (s * ay - c * ax) * inv_r;
    for (int col = 0; col < 3; col++) {
        dg_inv[KIN_PHI][col] = -dg_inv[KIN_ETA][col];
    }
}

void kin_jacobians_build(const struct robot_model *model, const struct kin_trig *trig,
                         struct kin_jacobians *jac)
{
    for (unsigned i = 0; i < ROBOT_NCHAIN; i++) {
        kin_inverse_jacobian(model, trig, i, jac->g_inv[i]);
    }
}

void kin_inverse(const struct robot_model *model, const struct kin_trig *trig, const float nu[3],
                 float rates[ROBOT_NCHAIN][3])
{
    for (unsigned i = 0; i < ROBOT_NCHAIN; i++) {
        const float s = trig->sin_phi[i];
        const float c = trig->cos_phi[i];
        const float vax = nu[0] - nu[2] * model->anchor_y_m[i];
        const float vay = nu[1] + nu[2] * model->anchor_x_m[i];
        const float eta_dot = (-s * vax - c * vay) * model->inv_d_1_m;
        rates[i][KIN_ETA] = eta_dot;
        rates[i][KIN_THETA] = (c * vax - s * vay) * model->inv_r_1_m;
        rates[i][KIN_PHI] = nu[2] - eta_dot;
    }
}

void kin_inverse_accel(const struct robot_model *model, const struct kin_trig *trig,
                       const float nu_dot[3], const float rates[ROBOT_NCHAIN][3],
                       float accels[ROBOT_NCHAIN][3])
{
    /* G_inv nu_dot is kin_inverse() applied to nu_dot. */
    kin_inverse(model, trig, nu_dot, accels);
    for (unsigned i = 0; i < ROBOT_NCHAIN; i++) {
        /*
         * (dG_inv/dphi nu) reuses the rates: de/dphi = n and dn/dphi = -e, so
         * d(theta_dot)/dphi = eta_dot d / r and d(eta_dot)/dphi = -theta_dot r / d.
         */
        const float phi_dot = rates[i][KIN_PHI];
        const float eta_vp = -model->r_over_d * rates[i][KIN_THETA] * phi_dot;
        accels[i][KIN_ETA] += eta_vp;
        accels[i][KIN_THETA] += model->d_over_r * rates[i][KIN_ETA] * phi_dot;
        accels[i][KIN_PHI] -= eta_vp;
    }
}

bool kin_ls_prepare(const struct robot_model *model, const struct kin_trig *trig,
                    float steer_weight, const bool use_chain[ROBOT_NCHAIN], struct kin_ls *ls)
{
    /*
     * Scaled measurement rows (m/s): r theta_dot = e . v_A and
     * d phi_dot = d w - n . v_A; the normal matrix depends on phi only.
     */
    float normal[3][3];
    for (unsigned i = 0; i < ROBOT_NCHAIN; i++) {
        const float s = trig->sin_phi[i];
        const float c = trig->cos_phi[i];
        const float ax = model->anchor_x_m[i];
        const float ay = model->anchor_y_m[i];
        float *wheel = ls->rows[2 * i];
        float *steer = ls->rows[2 * i + 1];
        wheel[0] = c;
        wheel[1] = -s;
        wheel[2] = -(c * ay + s * ax);
        steer[0] = steer_weight * s;
        steer[1] = steer_weight * c;
        steer[2] = steer_weight * (model->d_m - (s * ay - c * ax));
        if (use_chain != NULL && !use_chain[i]) {
            /* A chain left out (its steering angle unknown) contributes nothing. */
            for (int a = 0; a < 3; a++) {
                wheel[a] = 0.0f;
                steer[a] = 0.0f;
            }
        }
    }
    for (int a = 0; a < 3; a++) {
        for (int b = a; b < 3; b++) {
            float sum = 0.0f;
            for (unsigned k = 0; k < 2 * ROBOT_NCHAIN; k++) {
                sum += ls->rows[k][a] * ls->rows[k][b];
            }
            normal[a][b] = sum;
        }
    }
    ls->r_m = model->r_m;
    ls->weighted_d_m = steer_weight * model->d_m;
    ls->ok = mat3_sym_inverse(normal, ls->normal_inv);
    return ls->ok;
}

bool kin_ls_solve(const struct kin_ls *ls, const float theta_dot_rad_s[ROBOT_NCHAIN],
                  const float phi_dot_rad_s[ROBOT_NCHAIN], float nu[3], float *residual_m_s)
{
    float meas[2 * ROBOT_NCHAIN];
    float rhs[3];
    for (unsigned i = 0; i < ROBOT_NCHAIN; i++) {
        meas[2 * i] = ls->r_m * theta_dot_rad_s[i];
        meas[2 * i + 1] = ls->weighted_d_m * phi_dot_rad_s[i];
    }
    for (int a = 0; a < 3; a++) {
        float sum = 0.0f;
        for (unsigned k = 0; k < 2 * ROBOT_NCHAIN; k++) {
            sum += ls->rows[k][a] * meas[k];
        }
        rhs[a] = sum;
    }
    bool ok = ls->ok;
    if (ok) {
        mat3_mul_vec(ls->normal_inv, rhs, nu);
        ok = fmath_isfinitef(nu[0]) && fmath_isfinitef(nu[1]) && fmath_isfinitef(nu[2]);
    }
    if (!ok) {
        nu[0] = nu[1] = nu[2] = 0.0f;
        if (residual_m_s != NULL) {
            *residual_m_s = 0.0f;
        }
        return false;
    }
    if (residual_m_s != NULL) {
        float sum_sq = 0.0f;
        for (unsigned k = 0; k < 2 * ROBOT_NCHAIN; k++) {
            const float e = meas[k] - vec3_dot(ls->rows[k], nu);
            sum_sq += e * e;
        }
        *residual_m_s = fmath_sqrtf(sum_sq);
    }
    return true;
}

bool kin_forward_ls(const struct robot_model *model, const struct kin_trig *trig,
                    const float theta_dot_rad_s[ROBOT_NCHAIN],
                    const float phi_dot_rad_s[ROBOT_NCHAIN], float steer_weight, float nu[3],
                    float *residual_m_s)
{
    struct kin_ls ls;
    kin_ls_prepare(model, trig, steer_weight, NULL, &ls);
    return kin_ls_solve(&ls, theta_dot_rad_s, phi_dot_rad_s, nu, residual_m_s);
}

#include "dynamics.h"

#include "mat3.h"

/* Adds k * row row^T to the upper triangle of i_uu. */
static void add_outer(float i_uu[3][3], float k, const float row[3])
{
    for (int a = 0; a < 3; a++) {
        const float ka = k * row[a];
        for (int b = a; b < 3; b++) {
            i_uu[a][b] += ka * row[b];
        }
    }
}

void dyn_evaluate(const struct robot_model *model, const struct kin_jacobians *jac,
                  const float nu[3], const float rates[ROBOT_NCHAIN][3], struct dyn_terms *terms)
{
    const float m_p = model->m_platform_kg;
    float(*i_uu)[3] = terms->i_uu;
    for (int a = 0; a < 3; a++) {
        for (int b = 0; b < 3; b++) {
            i_uu[a][b] = 0.0f;
        }
    }
    i_uu[0][0] = m_p;
    i_uu[1][1] = m_p;
    i_uu[2][2] = model->i_platform_z_kgm2;
    /* The platform's acceleration in body components carries w x v. */
    terms->h[0] = -m_p * nu[2] * nu[1];
    terms->h[1] = m_p * nu[2] * nu[0];
    terms->h[2] = 0.0f;

    if (model->wheel_dynamics) {
        for (unsigned i = 0; i < ROBOT_NCHAIN; i++) {
            const float(*g_inv)[3] = jac->g_inv[i];
            add_outer(i_uu, model->i_eta_kgm2, g_inv[KIN_ETA]);
            add_outer(i_uu, model->i_theta_kgm2, g_inv[KIN_THETA]);
            add_outer(i_uu, model->i_phi_kgm2, g_inv[KIN_PHI]);

            /*
             * Velocity-product joint accelerations (dG_inv/dphi phi_dot) nu,
             * as in kin_inverse_accel(), times the chain's constant joint
             * inertias, plus the offset link's coupling: its centre of mass
             * sits p behind the wheel centre, so it sees the centripetal
             * p eta_dot^2 along the rolling direction and the Coriolis
             * r theta_dot eta_dot across it.
             */
            const float eta_dot = rates[i][KIN_ETA];
            const float theta_dot = rates[i][KIN_THETA];
            const float phi_dot = rates[i][KIN_PHI];
            const float eta_acc = -model->r_over_d * theta_dot * phi_dot;
            const float theta_acc = model->d_over_r * eta_dot * phi_dot;
            const float q_eta =
                model->i_eta_kgm2 * eta_acc - model->m_link_r_p_kgm2 * theta_dot * eta_dot;
            const float q_theta =
                model->i_theta_kgm2 * theta_acc + model->m_link_r_p_kgm2 * eta_dot * eta_dot;
            const float q_phi = -model->i_phi_kgm2 * eta_acc;
            for (int a = 0; a < 3; a++) {
                terms->h[a] += g_inv[KIN_ETA][a] * q_eta + g_inv[KIN_THETA][a] * q_theta +
                               g_inv[KIN_PHI][a] * q_phi;
            }
        }
    }
    i_uu[1][0] = i_uu[0][1];
    i_uu[2][0] = i_uu[0][2];
    i_uu[2][1] = i_uu[1][2];
}

void dyn_force(const struct dyn_terms *terms, const float nu_dot[3], float t[3])
{
    mat3_mul_vec(terms->i_uu, nu_dot, t);
    for (int a = 0; a < 3; a++) {
        t[a] += terms->h[a];
    }
}

float dyn_kinetic_energy(const struct dyn_terms *terms, const float nu[3])
{
    float i_nu[3];
    mat3_mul_vec(terms->i_uu, nu, i_nu);
    return 0.5f * vec3_dot(nu, i_nu);
}

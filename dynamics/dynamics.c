#include "dynamics.h"

#include "mat3.h"

void dyn_evaluate(const struct robot_model *model, const struct kin_jacobians *jac,
                  const float nu[3], const float rates[ROBOT_NCHAIN][3], struct dyn_terms *terms)
{
    dyn_evaluate_geometry(model, &jac->geom, nu, rates, terms);
}

/* I_uu (packed) and h at the configuration @p geom: the body of dyn_evaluate_geometry(). */
static inline void terms_packed_of(const struct robot_model *model, const struct kin_geometry *geom,
                                   const float nu[3], const float rates[ROBOT_NCHAIN][3],
                                   bool wheel_dynamics, float i_uu[SYM3_N], float h[3])
{
    /* The geometry's I_uu, built with it (kin_geometry::inertia). */
    for (int k = 0; k < SYM3_N; k++) {
        i_uu[k] = geom->inertia[k];
    }
    const float m_p = model->m_platform_kg;
    /* The platform's acceleration in body components carries w x v. */
    h[0] = -m_p * nu[2] * nu[1];
    h[1] = m_p * nu[2] * nu[0];
    h[2] = 0.0f;

    if (wheel_dynamics) {
        /* Without a steering rotor (I_phi = 0, the default robot) its terms are zero. */
        const bool steer_rotor = model->steer_rotor;
        for (unsigned i = 0; i < ROBOT_NCHAIN; i++) {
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
            /*
             * With eta_acc = -(r/d) theta_dot phi_dot and theta_acc = (d/r)
             * eta_dot phi_dot: q_eta = I_eta eta_acc - m r p theta_dot eta_dot,
             * q_theta = I_theta theta_acc + m r p eta_dot^2, q_phi = -I_phi
             * eta_acc, the products folded into the model's vp_ coefficients.
             * g_phi = e_z - g_eta, so the eta row carries q_eta - q_phi.
             */
            const float m_rp = model->m_link_r_p_kgm2;
            const float q_eta_phi = theta_dot * (model->vp_eta_phi_kgm2 * phi_dot - m_rp * eta_dot);
            const float q_theta = eta_dot * (model->vp_theta_kgm2 * phi_dot + m_rp * eta_dot);
            const float *g_eta = geom->g_eta[i];
            const float *g_theta = geom->g_theta[i];
            /*
             * g_theta's x and y entries are (d/r) (-g_eta[1], g_eta[0])
             * (kin_geometry_build()): two loads fewer a chain for a product
             * (the same bits for r = d, as the default robot's).
             */
            const float q_theta_dr = model->d_over_r * q_theta;
            h[0] += g_eta[0] * q_eta_phi - g_eta[1] * q_theta_dr;
            h[1] += g_eta[1] * q_eta_phi + g_eta[0] * q_theta_dr;
            /* h[2] starts at the first chain's term: 0 + term is term (but for a zero's sign). */
            const float term_w = g_eta[2] * q_eta_phi + g_theta[2] * q_theta;
            h[2] = i == 0u ? term_w : h[2] + term_w;
            if (steer_rotor) {
                h[2] += model->vp_phi_kgm2 * theta_dot * phi_dot; /* q_phi */
            }
        }
    }
}

static inline void terms_packed(const struct robot_model *model, const struct kin_geometry *geom,
                                const float nu[3], const float rates[ROBOT_NCHAIN][3],
                                float i_uu[SYM3_N], float h[3])
{
    terms_packed_of(model, geom, nu, rates, model->wheel_dynamics, i_uu, h);
}

void dyn_evaluate_geometry(const struct robot_model *model, const struct kin_geometry *geom,
                           const float nu[3], const float rates[ROBOT_NCHAIN][3],
                           struct dyn_terms *terms)
{
    float i_uu[SYM3_N], h[3];
    terms_packed(model, geom, nu, rates, i_uu, h);
    const float full[3][3] = {{i_uu[SYM3_00], i_uu[SYM3_01], i_uu[SYM3_02]},
                              {i_uu[SYM3_01], i_uu[SYM3_11], i_uu[SYM3_12]},
                              {i_uu[SYM3_02], i_uu[SYM3_12], i_uu[SYM3_22]}};
    for (int a = 0; a < 3; a++) {
        for (int b = 0; b < 3; b++) {
            terms->i_uu[a][b] = full[a][b];
        }
        terms->h[a] = h[a];
    }
}

/* T = I_uu nu_dot + h with or without the wheel dynamics (a constant in each caller). */
static inline __attribute__((always_inline)) void
force_of(const struct robot_model *model, const struct kin_geometry *geom, const float nu[3],
         const float rates[ROBOT_NCHAIN][3], const float nu_dot[3], bool wheel_dynamics, float t[3])
{
    float i_uu[SYM3_N], h[3];
    terms_packed_of(model, geom, nu, rates, wheel_dynamics, i_uu, h);
    sym3_mul_vec(i_uu, nu_dot, t);
    for (int a = 0; a < 3; a++) {
        t[a] += h[a];
    }
}

void dyn_force_geometry(const struct robot_model *model, const struct kin_geometry *geom,
                        const float nu[3], const float rates[ROBOT_NCHAIN][3],
                        const float nu_dot[3], float t[3])
{
    /* Two paths, each with its own h: merged after the test, h went through the stack. */
    if (model->wheel_dynamics) {
        force_of(model, geom, nu, rates, nu_dot, true, t);
    } else {
        force_of(model, geom, nu, rates, nu_dot, false, t);
    }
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

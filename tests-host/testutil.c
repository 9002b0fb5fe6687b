#include "testutil.h"

#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

const char *testutil_robot(enum testutil_robot which, struct robot_params *params)
{
    robot_params_default(params);
    switch (which) {
    case TESTUTIL_HEAVY_WHEELS:
        params->m_wheel_kg = 1.5f;
        params->i_wheel_axle_kgm2 *= 3.0f;
        params->i_wheel_z_kgm2 *= 3.0f;
        params->m_link_kg = 0.1f;
        params->i_link_z_kgm2 *= 4.0f;
        return "heavy-wheels";
    case TESTUTIL_LONG_LINK:
        params->d_m = 0.05f;
        params->p_m = 0.04f;
        params->m_link_kg = 0.2f;
        params->i_link_z_kgm2 = 0.2f * 0.05f * 0.05f / 12.0f;
        return "long-link";
    case TESTUTIL_ROTORS:
        params->rotor_drive_kgm2 = 2.0e-3f;
        params->rotor_steer_kgm2 = 1.0e-3f;
        return "rotors";
    case TESTUTIL_DEFAULT:
    case TESTUTIL_NROBOT:
        break;
    }
    return "default";
}

struct robot_model testutil_model(enum testutil_robot which, bool wheel_dynamics)
{
    struct robot_params params;
    struct robot_model model;
    testutil_robot(which, &params);
    assert_int_equal(robot_model_init(&model, &params, wheel_dynamics), ROBOT_PARAMS_OK);
    return model;
}

static void random_disc(struct rng *rng, double radius, float out[2])
{
    const double rho = radius * sqrt(rng_uniform(rng, 0.0, 1.0));
    const double ang = rng_uniform(rng, -M_PI, M_PI);
    out[0] = (float)(rho * cos(ang));
    out[1] = (float)(rho * sin(ang));
}

void testutil_random_state(struct rng *rng, float phi[3], float nu[3], float nu_dot[3])
{
    for (int i = 0; i < 3; i++) {
        phi[i] = (float)rng_uniform(rng, -M_PI, M_PI);
    }
    random_disc(rng, 1.0, nu);
    nu[2] = (float)rng_uniform(rng, -2.0, 2.0);
    random_disc(rng, 2.0, nu_dot);
    nu_dot[2] = (float)rng_uniform(rng, -4.0, 4.0);
}

double testutil_max_abs(const double *v, int n)
{
    double m = 0.0;
    for (int i = 0; i < n; i++) {
        m = fmax(m, fabs(v[i]));
    }
    return m;
}

double testutil_sym3_min_eigenvalue(const double a[3][3])
{
    double m[3][3];
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            m[i][j] = a[i][j];
        }
    }
    for (int sweep = 0; sweep < 50; sweep++) {
        const double off = m[0][1] * m[0][1] + m[0][2] * m[0][2] + m[1][2] * m[1][2];
        if (off < 1e-30 * (m[0][0] * m[0][0] + m[1][1] * m[1][1] + m[2][2] * m[2][2])) {
            break;
        }
        for (int p = 0; p < 2; p++) {
            for (int q = p + 1; q < 3; q++) {
                if (m[p][q] == 0.0) {
                    continue;
                }
                const double theta = (m[q][q] - m[p][p]) / (2.0 * m[p][q]);
                const double t =
                    (theta >= 0 ? 1.0 : -1.0) / (fabs(theta) + sqrt(theta * theta + 1.0));
                const double c = 1.0 / sqrt(t * t + 1.0), s = t * c;
                for (int k = 0; k < 3; k++) {
                    const double mkp = m[k][p], mkq = m[k][q];
                    m[k][p] = c * mkp - s * mkq;
                    m[k][q] = s * mkp + c * mkq;
                }
                for (int k = 0; k < 3; k++) {
                    const double mpk = m[p][k], mqk = m[q][k];
                    m[p][k] = c * mpk - s * mqk;
                    m[q][k] = s * mpk + c * mqk;
                }
            }
        }
    }
    return fmin(m[0][0], fmin(m[1][1], m[2][2]));
}

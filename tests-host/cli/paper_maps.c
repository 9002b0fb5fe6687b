/*
 * Conditioning over the steering angles: the paper's NOC Jacobian J_p, the
 * operational-space map, and the three- and four-motor actuation maps.
 */
#include <math.h>
#include <string.h>

#include "distribution.h"
#include "kinematics.h"
#include "paper.h"

void paper_sym_eig_range(int n, double *a, double *min, double *max)
{
    /* Cyclic Jacobi rotations until the off-diagonal part is negligible. */
    for (int sweep = 0; sweep < 60; sweep++) {
        double off = 0.0, diag = 0.0;
        for (int p = 0; p < n; p++) {
            diag += a[p * n + p] * a[p * n + p];
            for (int q = p + 1; q < n; q++) {
                off += a[p * n + q] * a[p * n + q];
            }
        }
        if (off <= 1e-30 * diag) {
            break;
        }
        for (int p = 0; p < n; p++) {
            for (int q = p + 1; q < n; q++) {
                const double apq = a[p * n + q];
                if (apq == 0.0) {
                    continue;
                }
                const double theta = (a[q * n + q] - a[p * n + p]) / (2.0 * apq);
                const double t =
                    (theta >= 0.0 ? 1.0 : -1.0) / (fabs(theta) + sqrt(theta * theta + 1.0));
                const double c = 1.0 / sqrt(t * t + 1.0), s = t * c;
                for (int k = 0; k < n; k++) {
                    const double akp = a[k * n + p], akq = a[k * n + q];
                    a[k * n + p] = c * akp - s * akq;
                    a[k * n + q] = s * akp + c * akq;
                }
                for (int k = 0; k < n; k++) {
                    const double apk = a[p * n + k], aqk = a[q * n + k];
                    a[p * n + k] = c * apk - s * aqk;
                    a[q * n + k] = s * apk + c * aqk;
                }
            }
        }
    }
    *min = *max = a[0];
    for (int p = 1; p < n; p++) {
        *min = fmin(*min, a[p * n + p]);
        *max = fmax(*max, a[p * n + p]);
    }
}

/* Extreme singular values of the rows x cols matrix m (row-major, cols <= 9). */
static void singular_range(const double *m, int rows, int cols, double *s_min, double *s_max)
{
    double gram[81];
    for (int i = 0; i < cols; i++) {
        for (int j = 0; j < cols; j++) {
            double sum = 0.0;
            for (int k = 0; k < rows; k++) {
                sum += m[k * cols + i] * m[k * cols + j];
            }
            gram[i * cols + j] = sum;
        }
    }
    double lo, hi;
    paper_sym_eig_range(cols, gram, &lo, &hi);
    *s_min = sqrt(fmax(lo, 0.0));
    *s_max = sqrt(fmax(hi, 0.0));
}

/* Determinant of the n x n matrix m (row-major, overwritten) by LU with partial pivoting. */
static double lu_det(int n, double *m)
{
    double det = 1.0;
    for (int col = 0; col < n; col++) {
        int best = col;
        for (int row = col + 1; row < n; row++) {
            best = fabs(m[row * n + col]) > fabs(m[best * n + col]) ? row : best;
        }
        const double pivot = m[best * n + col];
        if (pivot == 0.0) {
            return 0.0;
        }
        if (best != col) {
            for (int k = 0; k < n; k++) {
                const double keep = m[col * n + k];
                m[col * n + k] = m[best * n + k];
                m[best * n + k] = keep;
            }
            det = -det;
        }
        det *= pivot;
        for (int row = col + 1; row < n; row++) {
            const double factor = m[row * n + col] / pivot;
            for (int k = col; k < n; k++) {
                m[row * n + k] -= factor * m[col * n + k];
            }
        }
    }
    return det;
}

static void trig_of(const double phi_rad[3], struct kin_trig *trig)
{
    const float phi[3] = {(float)phi_rad[0], (float)phi_rad[1], (float)phi_rad[2]};
    kin_trig_from_phi(trig, phi);
}

static void jacobians_at(const struct robot_model *model, const double phi_rad[3],
                         struct kin_jacobians *jac)
{
    struct kin_trig trig;
    trig_of(phi_rad, &trig);
    kin_jacobians_build(model, &trig, jac);
}

double paper_noc_rcond(const struct robot_model *model, const double phi_rad[3], double *det)
{
    struct kin_trig trig;
    trig_of(phi_rad, &trig);
    float g[ROBOT_NCHAIN][3][3];
    for (unsigned i = 0; i < ROBOT_NCHAIN; i++) {
        kin_forward_jacobian(model, &trig, i, g[i]);
    }
    /*
     * Loop closure: G1 q1_dot = G2 q2_dot (rows 0-2) and G1 q1_dot = G3 q3_dot
     * (rows 3-5). Columns of the dependent joints, in the order
     * eta1, phi1, eta2, phi2, eta3, theta3.
     */
    static const struct {
        int chain, joint, block, column;
        double sign;
    } cols[] = {
        {0, KIN_ETA, 0, 0, 1.0},  {0, KIN_PHI, 0, 1, 1.0},    {1, KIN_ETA, 0, 2, -1.0},
        {1, KIN_PHI, 0, 3, -1.0}, {0, KIN_ETA, 1, 0, 1.0},    {0, KIN_PHI, 1, 1, 1.0},
        {2, KIN_ETA, 1, 4, -1.0}, {2, KIN_THETA, 1, 5, -1.0},
    };
    double jp[36];
    memset(jp, 0, sizeof(jp));
    /* The yaw rows times d: every row a speed (m/s), so the condition number is unit-free. */
    const double row_scale[3] = {1.0, 1.0, (double)model->d_m};
    for (size_t e = 0; e < sizeof(cols) / sizeof(cols[0]); e++) {
        for (int r = 0; r < 3; r++) {
            jp[(3 * cols[e].block + r) * 6 + cols[e].column] =
                cols[e].sign * row_scale[r] * (double)g[cols[e].chain][r][cols[e].joint];
        }
    }
    double s_min, s_max;
    singular_range(jp, 6, 6, &s_min, &s_max);
    if (det != NULL) {
        *det = lu_det(6, jp);
    }
    return s_max > 0.0 ? s_min / s_max : 0.0;
}

double paper_operational_rcond(const struct robot_model *model, const double phi_rad[3])
{
    struct kin_jacobians jac;
    jacobians_at(model, phi_rad, &jac);
    /* In (vx, vy, d w), as paper_noc_rcond() scales its yaw rows. */
    const double col_scale[3] = {1.0, 1.0, 1.0 / (double)model->d_m};
    double s[27];
    for (int i = 0; i < ROBOT_NCHAIN; i++) {
        for (int j = 0; j < 3; j++) {
            for (int c = 0; c < 3; c++) {
                s[(3 * i + j) * 3 + c] = col_scale[c] * (double)jac.g_inv[i][j][c];
            }
        }
    }
    double s_min, s_max;
    singular_range(s, 9, 3, &s_min, &s_max);
    return s_max > 0.0 ? s_min / s_max : 0.0;
}

double paper_sigma_four(const struct robot_model *model, const double phi_rad[3])
{
    struct kin_jacobians jac;
    jacobians_at(model, phi_rad, &jac);
    struct distribution_map map;
    if (!distribution_build(&jac, &map)) {
        return 0.0;
    }
    double m[DISTRIBUTION_NMOTOR * 3];
    for (int k = 0; k < DISTRIBUTION_NMOTOR; k++) {
        for (int c = 0; c < 3; c++) {
            m[k * 3 + c] = (double)map.g_a[k][c];
        }
    }
    double s_min, s_max;
    singular_range(m, DISTRIBUTION_NMOTOR, 3, &s_min, &s_max);
    return s_min;
}

double paper_sigma_three(const struct robot_model *model, const double phi_rad[3])
{
    struct kin_jacobians jac;
    jacobians_at(model, phi_rad, &jac);
    /* Rows theta1, theta2, phi3 of the inverse Jacobians: T = G_3^T tau. */
    double m[9];
    for (int c = 0; c < 3; c++) {
        m[c] = (double)jac.g_inv[0][KIN_THETA][c];
        m[3 + c] = (double)jac.g_inv[1][KIN_THETA][c];
        m[6 + c] = (double)jac.g_inv[2][KIN_PHI][c];
    }
    double s_min, s_max;
    singular_range(m, 3, 3, &s_min, &s_max);
    return s_min;
}

#include "distribution.h"

#include "fmath.h"
#include "mat3.h"

/* Determinant of the 3x3 matrix of rows r0, r1, r2. */
static float det3(const float r0[3], const float r1[3], const float r2[3])
{
    return r0[0] * (r1[1] * r2[2] - r1[2] * r2[1]) - r0[1] * (r1[0] * r2[2] - r1[2] * r2[0]) +
           r0[2] * (r1[0] * r2[1] - r1[1] * r2[0]);
}

bool distribution_build(const struct kin_jacobians *jac, struct distribution_map *map)
{
    return distribution_prepare(&jac->geom, true, map);
}

bool distribution_prepare(const struct kin_geometry *geom, bool with_null_dir,
                          struct distribution_map *map)
{
    /* Rows: theta and phi (= e_z - eta) of chains 1 and 2. */
    for (unsigned chain = 0; chain < 2; chain++) {
        const float *eta = geom->g_eta[chain];
        for (int col = 0; col < 3; col++) {
            map->g_a[2 * chain][col] = geom->g_theta[chain][col];
        }
        map->g_a[2 * chain + 1][0] = -eta[0];
        map->g_a[2 * chain + 1][1] = -eta[1];
        map->g_a[2 * chain + 1][2] = 1.0f - eta[2];
    }
    map->has_null_dir = false;
    if (!sym3_inverse(geom->driven_gram, map->gram_inv)) {
        return false;
    }
    if (!with_null_dir) {
        return true;
    }
    /*
     * n is orthogonal to the three columns of G_a: the 4-D generalized cross
     * product, n_k = (-1)^k det(G_a without row k).
     */
    const float(*g)[3] = (const float(*)[3])map->g_a;
    float n[DISTRIBUTION_NMOTOR];
    n[0] = det3(g[1], g[2], g[3]);
    n[1] = -det3(g[0], g[2], g[3]);
    n[2] = det3(g[0], g[1], g[3]);
    n[3] = -det3(g[0], g[1], g[2]);
    const float norm = fmath_sqrtf(n[0] * n[0] + n[1] * n[1] + n[2] * n[2] + n[3] * n[3]);
    if (!(norm > 0.0f) || !fmath_isfinitef(norm)) {
        return false;
    }
    /* The cross product's own orientation is continuous in phi; keep it. */
    const float k = 1.0f / norm;
    for (int i = 0; i < DISTRIBUTION_NMOTOR; i++) {
        map->null_dir[i] = n[i] * k;
    }
    map->has_null_dir = true;
    return true;
}

void distribution_apply(const struct distribution_map *map, const float t[3], float null_coeff_nm,
                        float tau_nm[DISTRIBUTION_NMOTOR])
{
    float y[3];
    sym3_mul_vec(map->gram_inv, t, y);
    for (int k = 0; k < DISTRIBUTION_NMOTOR; k++) {
        tau_nm[k] = vec3_dot(map->g_a[k], y);
    }
    if (null_coeff_nm != 0.0f && map->has_null_dir) {
        for (int k = 0; k < DISTRIBUTION_NMOTOR; k++) {
            tau_nm[k] += null_coeff_nm * map->null_dir[k];
        }
    }
}

bool distribution_min_norm(const struct kin_geometry *geom, const float t[3],
                           float tau_nm[DISTRIBUTION_NMOTOR])
{
    float gram_inv[SYM3_N];
    if (!sym3_inverse(geom->driven_gram, gram_inv)) {
        return false;
    }
    const float t_l[3] = {t[0], t[1], t[2]};
    float y[3];
    sym3_mul_vec(gram_inv, t_l, y);
    /* The rows of distribution_prepare(): theta, then phi = e_z - eta, of chains 1 and 2. */
    float tau[DISTRIBUTION_NMOTOR];
    for (unsigned chain = 0; chain < 2; chain++) {
        const float *theta = geom->g_theta[chain];
        const float *eta = geom->g_eta[chain];
        const float phi[3] = {-eta[0], -eta[1], 1.0f - eta[2]};
        tau[2 * chain] = vec3_dot(theta, y);
        tau[2 * chain + 1] = vec3_dot(phi, y);
    }
    for (unsigned k = 0; k < DISTRIBUTION_NMOTOR; k++) {
        tau_nm[k] = tau[k];
    }
    return true;
}

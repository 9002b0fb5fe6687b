/*
 * Distribution of the operational force T onto the four driven joints.
 *
 * Driven joints, in this order: drive 1, steer 1, drive 2, steer 2 (wheel 3
 * is passive). The actuation map G_a (4x3) has as rows the theta and phi rows
 * of chains 1 and 2's inverse Jacobians, so T = G_a^T tau. G_a has full rank
 * at every steering angle (smallest singular value above 3 for the default
 * robot, tests-host/test_distribution.c), which leaves a one-dimensional null
 * space: tau = tau_min + k n with G_a^T n = 0, |n| = 1.
 *
 * Choice (docs/model.md): tau_min = G_a (G_a^T G_a)^-1 T, the minimum-norm
 * torque vector, bounded by |T| / sigma_min; callers may add k n to shape the
 * internal force between the two driven casters without changing T.
 */
#ifndef OMNICASTER_DISTRIBUTION_H
#define OMNICASTER_DISTRIBUTION_H

#include <stdbool.h>

#include "kinematics.h"
#include "mat3.h"
#include "robot.h"

#define DISTRIBUTION_NMOTOR 4

/** Index of a driven joint in tau. */
enum distribution_motor {
    DISTRIBUTION_DRIVE1 = 0,
    DISTRIBUTION_STEER1 = 1,
    DISTRIBUTION_DRIVE2 = 2,
    DISTRIBUTION_STEER2 = 3,
};

/** The actuation map at one configuration. */
struct distribution_map {
    float g_a[DISTRIBUTION_NMOTOR][3];   /**< joint rate of each motor per unit nu */
    float gram_inv[SYM3_N];              /**< (G_a^T G_a)^-1, packed (mat3.h) */
    float null_dir[DISTRIBUTION_NMOTOR]; /**< unit vector n with G_a^T n = 0 (if prepared) */
    bool has_null_dir;                   /**< null_dir was computed */
};

/**
 * Build the map from the chains' inverse Jacobians @p jac (kin_jacobians_build()),
 * null direction included.
 * @return false for non-finite input (the map is then unusable).
 * Context: ISR-safe.
 */
bool distribution_build(const struct kin_jacobians *jac, struct distribution_map *map);

/**
 * Build the map at the configuration @p geom (kin_geometry_build()); its Gram
 * matrix is the geometry's sum over the driven chains. The null direction
 * (four 3x3 determinants) only if @p with_null_dir: distribution_apply() needs
 * it for a non-zero null coefficient only.
 * @return false for non-finite input. Context: ISR-safe.
 */
bool distribution_prepare(const struct kin_geometry *geom, bool with_null_dir,
                          struct distribution_map *map);

/**
 * tau = G_a (G_a^T G_a)^-1 t + null_coeff_nm * n.
 * @param t             operational force (N, N, N m)
 * @param null_coeff_nm internal-force component along n (N m); 0 = minimum norm;
 *                      non-zero needs a map with its null direction
 * @param tau_nm        joint torques in distribution_motor order
 * Context: ISR-safe.
 */
void distribution_apply(const struct distribution_map *map, const float t[3], float null_coeff_nm,
                        float tau_nm[DISTRIBUTION_NMOTOR]);

/**
 * The minimum-norm torques tau = G_a (G_a^T G_a)^-1 t at the configuration
 * @p geom without building a map: distribution_prepare() (no null
 * direction) then distribution_apply() with a zero null coefficient, bit for
 * bit, for the control step.
 * @return false for non-finite input (@p tau_nm untouched). Context: ISR-safe.
 */
bool distribution_min_norm(const struct kin_geometry *geom, const float t[3],
                           float tau_nm[DISTRIBUTION_NMOTOR]);

#endif /* OMNICASTER_DISTRIBUTION_H */

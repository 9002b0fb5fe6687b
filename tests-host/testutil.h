/*
 * Shared fixtures of the host tests: the parameter sets every model test runs
 * on and the random states of the acceptance ranges.
 */
#ifndef OMNICASTER_TESTUTIL_H
#define OMNICASTER_TESTUTIL_H

#include <stdbool.h>

#include "rng.h"
#include "robot.h"

enum testutil_robot {
    TESTUTIL_DEFAULT = 0,  /**< SPEC section 3 */
    TESTUTIL_HEAVY_WHEELS, /**< 1.5 kg wheels (inertias scaled alike), 0.1 kg links */
    TESTUTIL_LONG_LINK,    /**< d = 0.05 m, link CoM p = 0.04 m, 0.2 kg links */
    TESTUTIL_ROTORS,       /**< default plus reflected rotor inertias on theta and phi */
    TESTUTIL_NROBOT
};

/** Fill @p params with parameter set @p which; returns its name. */
const char *testutil_robot(enum testutil_robot which, struct robot_params *params);

/** The model of parameter set @p which (asserts that it initializes). */
struct robot_model testutil_model(enum testutil_robot which, bool wheel_dynamics);

/**
 * A random state of the acceptance ranges: phi uniform on the torus,
 * |(vx, vy)| <= 1 m/s, |w| <= 2 rad/s, |(dvx, dvy)| <= 2 m/s^2, |dw| <= 4 rad/s^2.
 */
void testutil_random_state(struct rng *rng, float phi[3], float nu[3], float nu_dot[3]);

/** Largest absolute value of @p n doubles. */
double testutil_max_abs(const double *v, int n);

/** Smallest eigenvalue of a symmetric 3x3 matrix (cyclic Jacobi, double). */
double testutil_sym3_min_eigenvalue(const double a[3][3]);
#endif /* OMNICASTER_TESTUTIL_H */

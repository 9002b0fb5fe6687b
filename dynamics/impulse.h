/*
 * Impulse model of a frictionless collision with a fixed surface (paper
 * eqs. 57-60): I_uu (nu+ - nu-) = F n, with (nu+ - nu-) . n = -(1 + e) nu- . n.
 */
#ifndef OMNICASTER_IMPULSE_H
#define OMNICASTER_IMPULSE_H

#include <stdbool.h>

/**
 * Signed impulse F of eq. (60): F = -(1 + e) nu . n / (n^T I_uu^-1 n), in N s
 * (N m s for a pure moment direction). Negative while the robot moves along n.
 * @param i_uu         operational inertia (symmetric positive definite)
 * @param normal       collision normal in operational space (unit length for
 *                     a translational normal (nx, ny, 0))
 * @param nu           velocity just before the impact
 * @param restitution  coefficient of restitution e, 0..1
 * @param dnu          if not NULL: velocity jump I_uu^-1 F n (eq. 57)
 * @param impulse_ns   the impulse F
 * @return false when I_uu is not invertible or n^T I_uu^-1 n is not positive.
 * Context: ISR-safe.
 */
bool impulse_compute(const float i_uu[3][3], const float normal[3], const float nu[3],
                     float restitution, float dnu[3], float *impulse_ns);

#endif /* OMNICASTER_IMPULSE_H */

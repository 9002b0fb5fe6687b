/*
 * Small fixed-size linear algebra for the dynamics (float32, closed forms).
 */
#ifndef OMNICASTER_MAT3_H
#define OMNICASTER_MAT3_H

#include <stdbool.h>

/**
 * Inverse of a symmetric 3x3 matrix by its adjugate (only the upper triangle
 * of @p a is read; @p inv is written in full and is symmetric).
 * @return false, with @p inv untouched, when the determinant is not positive
 *         and finite (for the positive definite matrices used here that means
 *         singular or corrupted input).
 * Context: ISR-safe.
 */
bool mat3_sym_inverse(const float a[3][3], float inv[3][3]);

/** out = a v. @p out must not alias @p v. Context: ISR-safe. */
void mat3_mul_vec(const float a[3][3], const float v[3], float out[3]);

/** a . b for 3-vectors. Context: ISR-safe. */
float vec3_dot(const float a[3], const float b[3]);

#endif /* OMNICASTER_MAT3_H */

#include "mat3.h"

#include "fmath.h"

bool mat3_sym_inverse(const float a[3][3], float inv[3][3])
{
    const float c00 = a[1][1] * a[2][2] - a[1][2] * a[1][2];
    const float c01 = a[0][2] * a[1][2] - a[0][1] * a[2][2];
    const float c02 = a[0][1] * a[1][2] - a[0][2] * a[1][1];
    const float det = a[0][0] * c00 + a[0][1] * c01 + a[0][2] * c02;
    if (!(det > 0.0f) || !fmath_isfinitef(det)) {
        return false;
    }
    const float c11 = a[0][0] * a[2][2] - a[0][2] * a[0][2];
    const float c12 = a[0][1] * a[0][2] - a[0][0] * a[1][2];
    const float c22 = a[0][0] * a[1][1] - a[0][1] * a[0][1];
    const float k = 1.0f / det;
    inv[0][0] = c00 * k;
    inv[0][1] = c01 * k;
    inv[0][2] = c02 * k;
    inv[1][0] = inv[0][1];
    inv[1][1] = c11 * k;
    inv[1][2] = c12 * k;
    inv[2][0] = inv[0][2];
    inv[2][1] = inv[1][2];
    inv[2][2] = c22 * k;
    return true;
}

void mat3_mul_vec(const float a[3][3], const float v[3], float out[3])
{
    for (int i = 0; i < 3; i++) {
        out[i] = a[i][0] * v[0] + a[i][1] * v[1] + a[i][2] * v[2];
    }
}

float vec3_dot(const float a[3], const float b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

#include "mat3.h"

#include "fmath.h"

bool sym3_inverse(const float a[SYM3_N], float inv[SYM3_N])
{
    const float c00 = a[SYM3_11] * a[SYM3_22] - a[SYM3_12] * a[SYM3_12];
    const float c01 = a[SYM3_02] * a[SYM3_12] - a[SYM3_01] * a[SYM3_22];
    const float c02 = a[SYM3_01] * a[SYM3_12] - a[SYM3_02] * a[SYM3_11];
    const float det = a[SYM3_00] * c00 + a[SYM3_01] * c01 + a[SYM3_02] * c02;
    if (!(det > 0.0f) || !fmath_isfinitef(det)) {
        return false;
    }
    const float c11 = a[SYM3_00] * a[SYM3_22] - a[SYM3_02] * a[SYM3_02];
    const float c12 = a[SYM3_01] * a[SYM3_02] - a[SYM3_00] * a[SYM3_12];
    const float c22 = a[SYM3_00] * a[SYM3_11] - a[SYM3_01] * a[SYM3_01];
    const float k = 1.0f / det;
    inv[SYM3_00] = c00 * k;
    inv[SYM3_01] = c01 * k;
    inv[SYM3_02] = c02 * k;
    inv[SYM3_11] = c11 * k;
    inv[SYM3_12] = c12 * k;
    inv[SYM3_22] = c22 * k;
    return true;
}

bool mat3_sym_inverse(const float a[3][3], float inv[3][3])
{
    const float packed[SYM3_N] = {a[0][0], a[0][1], a[0][2], a[1][1], a[1][2], a[2][2]};
    float p[SYM3_N];
    if (!sym3_inverse(packed, p)) {
        return false;
    }
    const float full[3][3] = {{p[SYM3_00], p[SYM3_01], p[SYM3_02]},
                              {p[SYM3_01], p[SYM3_11], p[SYM3_12]},
                              {p[SYM3_02], p[SYM3_12], p[SYM3_22]}};
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            inv[i][j] = full[i][j];
        }
    }
    return true;
}

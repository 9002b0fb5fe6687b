#include "impulse.h"

#include <stddef.h>

#include "mat3.h"

bool impulse_compute(const float i_uu[3][3], const float normal[3], const float nu[3],
                     float restitution, float dnu[3], float *impulse_ns)
{
    float inv[3][3];
    if (!mat3_sym_inverse(i_uu, inv)) {
        return false;
    }
    float inv_n[3];
    mat3_mul_vec(inv, normal, inv_n);
    const float mobility = vec3_dot(normal, inv_n);
    if (!(mobility > 0.0f)) {
        return false;
    }
    const float impulse = -(1.0f + restitution) * vec3_dot(nu, normal) / mobility;
    if (dnu != NULL) {
        for (int a = 0; a < 3; a++) {
            dnu[a] = impulse * inv_n[a];
        }
    }
    *impulse_ns = impulse;
    return true;
}

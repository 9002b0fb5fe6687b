#include "app_config.h"

/* FNV-1a over a parameter table (zeroed before it was filled: no stray padding). */
static uint32_t fnv1a(uint32_t hash, const void *data, uint32_t len)
{
    const uint8_t *b = (const uint8_t *)data;
    for (uint32_t i = 0; i < len; i++) {
        hash = (hash ^ b[i]) * 16777619u;
    }
    return hash;
}

bool app_config_default(struct ctl_config *config, uint32_t *param_hash)
{
    struct robot_params robot;
    struct actuator_params act;
    __builtin_memset(&robot, 0, sizeof(robot));
    __builtin_memset(&act, 0, sizeof(act));
    robot_params_default(&robot);
    actuator_params_default(&act);
    actuator_reflect_rotors(&act, &robot);
    *param_hash = fnv1a(fnv1a(2166136261u, &robot, sizeof(robot)), &act, sizeof(act));
    return ctl_config_default(config, &robot, &act, true);
}

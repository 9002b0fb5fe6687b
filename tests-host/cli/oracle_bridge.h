/*
 * The one thing the oracle and the plant share with dynamics/ and control/:
 * the parameter file. This copies its values into their double structs.
 */
#ifndef OMNICASTER_ORACLE_BRIDGE_H
#define OMNICASTER_ORACLE_BRIDGE_H

#include <stdbool.h>

#include "oracle.h"
#include "params_file.h"
#include "plant.h"
#include "robot.h"

/**
 * Fill @p robot from @p params. @p wheel_dynamics false zeroes every wheel,
 * link and rotor mass and inertia (the platform-only robot).
 */
void oracle_bridge_robot(const struct robot_params *params, bool wheel_dynamics,
                         struct oracle_robot *robot);

/**
 * The oracle's generalized coordinates for steering angles @p phi_rad with the
 * platform at the origin, heading 0 and wheel angles 0.
 */
void oracle_bridge_q(const float phi_rad[3], double q[ORACLE_NQ]);

/** Fill @p plant with the mechanics and actuators of @p params (substep default). */
void oracle_bridge_plant(const struct params_set *params, struct plant_params *plant);

#endif /* OMNICASTER_ORACLE_BRIDGE_H */

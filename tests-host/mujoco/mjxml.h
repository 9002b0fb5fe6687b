/*
 * mjxml: the MuJoCo model (MJCF) of the robot, generated from the plant's
 * parameters (docs/mujoco.md), and loaded from memory through MuJoCo's
 * virtual file system.
 *
 * Bodies: the platform on a free joint with its centre of mass at C, the
 * steering axes at height h; per caster an offset link on a steering hinge
 * (axis -z, so the hinge angle is phi of SPEC section 2) and a wheel on a
 * drive hinge (axis +y of the link, so positive theta rolls the wheel centre
 * along (cos phi, -sin phi)). Wheels are spheres of radius r with condim 3
 * on a floor plane. Host-only; not for the firmware.
 */
#ifndef OMNICASTER_MJXML_H
#define OMNICASTER_MJXML_H

#include <stdbool.h>
#include <stddef.h>

#include <mujoco/mujoco.h>

#include "plant.h"

/* What the model is for, beyond the robot itself. */
struct mjxml_options {
    double timestep_s;       /**< MuJoCo step, 1e-6..2e-3; wheel-floor solref is two of them */
    double wheel_friction;   /**< wheel-floor sliding friction coefficient, > 0 */
    double gravity_m_s2;     /**< downward acceleration, >= 0 (9.81) */
    bool wall;               /**< add a fixed wall and a bumper on the platform */
    double wall_normal[2];   /**< unit wall normal in the world frame, pointing at the robot */
    double wall_gap_m;       /**< bumper to wall at the start, >= 0 */
    double wall_restitution; /**< coefficient of restitution of the bumper contact, 0..1 */
    double wall_contact_s;   /**< duration of the bumper contact (half period), > 0 */
    double bumper_height_m;  /**< height of the bumper contact above the floor */
    double bumper_radius_m;  /**< distance of the bumper contact from C, horizontally */
    bool motors_powered[6];  /**< joints whose back-EMF damping is in the model (motor order) */
};

/* Defaults: 1 ms step, friction 1, gravity 9.81, no wall, motors 0..3 powered. */
void mjxml_options_default(struct mjxml_options *options);

/*
 * Write the MJCF text of the robot @p params (mechanics and motors) into
 * @p buf. @return the length written, or -1 if it does not fit @p size or a
 * value is out of range.
 */
int mjxml_write(const struct plant_params *params, const struct mjxml_options *options, char *buf,
                size_t size);

/*
 * Generate and compile the model. @return the model (free with
 * mj_deleteModel), or NULL with a one-line reason in @p err.
 */
mjModel *mjxml_load(const struct plant_params *params, const struct mjxml_options *options,
                    char *err, size_t err_size);

/* The smallest mass or inertia the model gives a body: MuJoCo refuses zero. */
#define MJXML_MIN_INERTIA 1e-9

#endif /* OMNICASTER_MJXML_H */

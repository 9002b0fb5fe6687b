/*
 * mjplant: the second simulated robot, on MuJoCo. The same interface as the
 * exact plant (tests-host/plant): six DC gear motors driven by duty, 16-bit
 * encoder counters with index pulses, in motor order (drive1, steer1,
 * drive2, steer2, drive3, steer3; motors 4 and 5 open circuit); but the
 * wheels are spheres in soft frictional contact with a floor, so they can
 * slip, and the platform can hit a wall (docs/mujoco.md).
 *
 * Motors are quasi-static (the winding's L/R of 0.18 ms is below the step):
 * the bridge voltage gives the joint torque N Kt V / R and the back-EMF
 * current the damping N^2 Kt^2 / R, which MuJoCo integrates implicitly.
 * Host-only, double precision; the model and data are MuJoCo's heap objects.
 */
#ifndef OMNICASTER_MJPLANT_H
#define OMNICASTER_MJPLANT_H

#include <stddef.h>
#include <stdint.h>

#include "mjxml.h"
#include "plant.h"

struct mjplant {
    mjModel *model;
    mjData *data;
    struct plant_params params;
    double timestep_s;          /**< the model's step as built */
    int qpos_adr[PLANT_NJOINT]; /**< joint angle in qpos, motor order */
    int dof_adr[PLANT_NJOINT];  /**< joint rate in qvel */
    int wheel_body[3], wheel_geom[3], wall_geom;
    double counts_per_rad[PLANT_NJOINT];
    double index_cell[PLANT_NJOINT];
    uint16_t initial_counts[PLANT_NJOINT];
    uint16_t index_counts[PLANT_NJOINT];
    uint32_t index_flags;
    double t_s;
    double slip_m_s;  /**< true wheel slip at the end of the last step */
    int wall_contact; /**< 1 while the bumper touches the wall */
};

/*
 * Build the model of @p params with @p options, put the robot at
 * configuration @p q0 (X, Y, beta, phi1..3, theta1..3; NULL: zero) resting on
 * the floor (it settles for 0.3 s, then is put back at q0 with zero velocity),
 * with operational velocity @p nu0 (body frame; NULL: rest; joint rates then
 * from the rolling constraints) and counters reading @p initial_counts at
 * joint angle 0 (NULL: 0).
 * Sets MuJoCo's process-wide warning handler to one line on stderr.
 * @return 0, or -1 with a one-line reason in @p err (nothing to free then).
 */
int mjplant_init(struct mjplant *plant, const struct plant_params *params,
                 const struct mjxml_options *options, const double q0[9], const double nu0[3],
                 const uint16_t initial_counts[6], char *err, size_t err_size);

/*
 * Put the robot at configuration @p q (level, at its settled height) with
 * body velocity @p nu and the rolling joint rates; recomputes MuJoCo's
 * kinematics. @return 0, or -1 if the rolling constraints are singular.
 */
int mjplant_set_state(struct mjplant *plant, const double q[9], const double nu[3]);

/* Free the model and data. Safe on a plant whose init failed. */
void mjplant_free(struct mjplant *plant);

/*
 * Advance by @p duration_s (> 0) with the duties held, in equal MuJoCo steps
 * no longer than the model's timestep. @return 0, or -1 when MuJoCo met a
 * non-finite or unstable state (the plant is then unusable).
 */
int mjplant_step(struct mjplant *plant, const double duty[6], double duration_s);

/* The encoder interface, as plant_sample(); clears the index flags. */
void mjplant_sample(struct mjplant *plant, struct plant_sample *out);

/* True generalized coordinates and body-frame nu, as plant_state(). */
void mjplant_state(const struct mjplant *plant, double q[9], double nu[3]);

/* True joint angles and rates, motor order, as plant_joints(). */
void mjplant_joints(const struct mjplant *plant, double angle_rad[6], double rate_rad_s[6]);

/*
 * True slip now: the 2-norm over the three wheels of the horizontal velocity
 * of the wheel's material point at its contact (m/s); 0 for perfect rolling.
 */
double mjplant_slip_m_s(const struct mjplant *plant);

/* Number of contacts between the bumper and the wall now (0 without a wall). */
int mjplant_wall_contacts(const struct mjplant *plant);

/* Smallest normal force over the three wheels' floor contacts now (N; 0 if one is lifted). */
double mjplant_min_wheel_load_n(const struct mjplant *plant);

/* Set the sliding friction coefficient of wheel @p wheel (0..2) on the floor. */
void mjplant_set_wheel_friction(struct mjplant *plant, int wheel, double friction);

/*
 * The joint-space mass matrix (mj_fullM: nv x nv, row-major into @p m) and the
 * planar velocity basis S (nv x 3, row-major into @p s) from MuJoCo's own
 * contact-point Jacobians at the present configuration: qvel = S nu for
 * rolling without slip. Runs MuJoCo's kinematics and composite inertia.
 * @return nv, or -1 if nv > @p nv_max or the constraint block is singular.
 */
int mjplant_mass_and_basis(struct mjplant *plant, double *m, double *s, int nv_max);

/*
 * MuJoCo's route to the operational inertia at configuration @p q: set the
 * positions (platform level), kinematics, composite rigid-body inertia, mj_fullM, the rolling
 * basis S from the contact Jacobians, I_uu = S^T M S. Leaves velocities alone.
 * Not reentrant (static scratch). @return 0, or -1 if S is singular.
 */
int mjplant_operational_inertia(struct mjplant *plant, const double q[9], double i_uu[3][3]);

#endif /* OMNICASTER_MJPLANT_H */

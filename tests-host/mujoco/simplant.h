/*
 * simplant: the robot a host closed loop runs against, chosen at run time:
 * the exact plant (tests-host/plant: the oracle with perfect rolling) or the
 * MuJoCo plant (mjplant: contact physics, slip). Both have the same encoder
 * and motor interface, so `omnicaster sim` (and later `hil`) drive either one
 * through these calls.
 */
#ifndef OMNICASTER_SIMPLANT_H
#define OMNICASTER_SIMPLANT_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "mjplant.h"
#include "plant.h"

enum simplant_kind {
    SIMPLANT_EXACT = 0, /**< the oracle, RK4 at plant_params.substep_s */
    SIMPLANT_MUJOCO,    /**< MuJoCo at mjxml_options.timestep_s */
};

struct simplant {
    enum simplant_kind kind;
    struct plant exact;
    struct mjplant mujoco;
};

/** Parse "exact" or "mujoco". @return false if neither. */
bool simplant_parse_kind(const char *text, enum simplant_kind *kind);

/** The name of @p kind ("exact" or "mujoco"). */
const char *simplant_kind_name(enum simplant_kind kind);

/*
 * Start the plant of @p kind for @p params at configuration @p q0 at rest with
 * counters @p initial_counts (see plant_init and mjplant_init); @p options only
 * for MuJoCo (NULL: mjxml_options_default). @return 0, or -1 with a one-line
 * reason in @p err.
 */
int simplant_init(struct simplant *plant, enum simplant_kind kind,
                  const struct plant_params *params, const struct mjxml_options *options,
                  const double q0[9], const uint16_t initial_counts[6], char *err, size_t err_size);

/** Release what the plant holds (MuJoCo's model and data). */
void simplant_free(struct simplant *plant);

/** Advance by @p duration_s with the duties held. @return 0 or -1 (see plant_step). */
int simplant_step(struct simplant *plant, const double duty[6], double duration_s);

/** Read the encoder interface (clears the index flags). */
void simplant_sample(struct simplant *plant, struct plant_sample *out);

/** True q (X, Y, beta, phi1..3, theta1..3) and body-frame nu; either may be NULL. */
void simplant_state(const struct simplant *plant, double q[9], double nu[3]);

/** True joint angles and rates in motor order; either may be NULL. */
void simplant_joints(const struct simplant *plant, double angle_rad[6], double rate_rad_s[6]);

/** True wheel slip now (m/s, see mjplant_slip_m_s); 0 for the exact plant. */
double simplant_slip_m_s(const struct simplant *plant);

/*
 * Fault injection: wheel @p wheel (0..2) loses grip, its friction coefficient
 * becomes @p friction. @return false for the exact plant (it cannot slip).
 */
bool simplant_set_wheel_friction(struct simplant *plant, int wheel, double friction);

/** Jam joint @p joint with a brake of @p torque_nm (exact plant only; false on MuJoCo). */
bool simplant_set_brake(struct simplant *plant, int joint, double torque_nm);

/** Cut a lead of powered motor @p motor (plant_set_open_lead(); exact plant only). */
bool simplant_set_open_lead(struct simplant *plant, int motor);

/** Hold the platform where it is (plant_set_anchor(); exact plant only). */
bool simplant_set_anchor(struct simplant *plant, double stiffness_n_m, double damping_n_s_m);

#endif /* OMNICASTER_SIMPLANT_H */

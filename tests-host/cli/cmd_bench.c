/*
 * omnicaster bench: time one evaluation of IK + I_uu + h + distribution by the
 * closed form (float, as in the firmware) and by the oracle's route to the same
 * numbers (double: mass matrix, constraint basis S, S^T M S, S^T (M S_dot nu + c),
 * minimum-norm torques from S's rows), in the same run on the same states; and
 * MuJoCo's cheapest route to the same I_uu (kinematics, composite inertia,
 * mj_fullM, the rolling basis from its contact Jacobians, S^T M S). The last
 * line's mujoco_ratio sets MuJoCo's I_uu against the whole closed-form
 * evaluation (IK, I_uu, h, distribution); the line before it sets it against
 * the closed form's route to I_uu alone, like for like.
 */
#include <stdio.h>
#include <string.h>
#include <time.h>

#include "cli.h"
#include "distribution.h"
#include "dynamics.h"
#include "kinematics.h"
#include "mjplant.h"
#include "oracle.h"
#include "oracle_bridge.h"
#include "rng.h"

#define NSTATE 1024

struct bench_state {
    float phi[3], nu[3], nu_dot[3];
};

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static float closed_form_once(const struct robot_model *model, const struct bench_state *s)
{
    struct kin_trig trig;
    float rates[ROBOT_NCHAIN][3];
    struct dyn_terms terms;
    float t[3];
    struct distribution_map map;
    float tau[DISTRIBUTION_NMOTOR];
    /* The firmware's route: one geometry serves the joint rates, the dynamics and
     * the distribution (docs/step-cost.md). */
    kin_trig_from_phi(&trig, s->phi);
    struct kin_geometry geom;
    kin_geometry_build(model, &trig, &geom);
    kin_geometry_rates(&geom, s->nu, rates);
    dyn_evaluate_geometry(model, &geom, s->nu, rates, &terms);
    dyn_force(&terms, s->nu_dot, t);
    if (!distribution_prepare(&geom, false, &map)) {
        return 0.0f;
    }
    distribution_apply(&map, t, 0.0f, tau);
    return tau[0] + tau[3] + rates[2][1];
}

/* The closed form's route to I_uu alone, like for like with MuJoCo's below
 * (h comes with it at no extra trigonometry; nu = 0). */
static float closed_iuu_once(const struct robot_model *model, const struct bench_state *s)
{
    struct kin_trig trig;
    struct kin_geometry geom;
    struct dyn_terms terms;
    static const float zero_nu[3] = {0.0f, 0.0f, 0.0f};
    static const float zero_rates[ROBOT_NCHAIN][3] = {{0.0f}};
    kin_trig_from_phi(&trig, s->phi);
    kin_geometry_build(model, &trig, &geom);
    dyn_evaluate_geometry(model, &geom, zero_nu, zero_rates, &terms);
    return terms.i_uu[0][1] + terms.i_uu[2][2];
}

static double oracle_once(const struct oracle_robot *robot, const struct bench_state *s)
{
    double q[ORACLE_NQ];
    double nu[3], nu_dot[3], i_uu[3][3], h[3], t[3], rates[9], basis[9][3];
    oracle_bridge_q(s->phi, q);
    for (int a = 0; a < 3; a++) {
        nu[a] = s->nu[a];
        nu_dot[a] = s->nu_dot[a];
    }
    if (oracle_operational(robot, q, nu, nu_dot, i_uu, h, t) != 0 ||
        oracle_joint_rates(robot, q, nu, rates) != 0 || oracle_basis(robot, q, basis) != 0) {
        return 0.0;
    }
    /* Driven joints' rows of S: theta1, phi1, theta2, phi2. */
    static const int rows[4] = {6, 3, 7, 4};
    double gram[3][3] = {{0}};
    for (int k = 0; k < 4; k++) {
        for (int a = 0; a < 3; a++) {
            for (int b = 0; b < 3; b++) {
                gram[a][b] += basis[rows[k]][a] * basis[rows[k]][b];
            }
        }
    }
    double y[3];
    if (oracle_solve3(gram, t, y) != 0) {
        return 0.0;
    }
    double tau[4];
    for (int k = 0; k < 4; k++) {
        tau[k] = basis[rows[k]][0] * y[0] + basis[rows[k]][1] * y[1] + basis[rows[k]][2] * y[2];
    }
    return tau[0] + tau[3] + rates[7];
}

int cmd_bench(int argc, char **argv)
{
    const char *params_path = NULL;
    float seconds = 0.5f;
    for (int i = 0; i < argc; i++) {
        if (strcmp(argv[i], "--params") == 0 && i + 1 < argc) {
            params_path = argv[++i];
        } else if (strcmp(argv[i], "--seconds") == 0 && i + 1 < argc) {
            if (!cli_parse_number(argv[++i], &seconds) || seconds < 0.01f || seconds > 60.0f) {
                cli_error("bench: --seconds takes 0.01 to 60: '%.32s'", argv[i]);
                return CLI_BAD_INPUT;
            }
        } else {
            cli_error("bench: unknown or incomplete option '%.64s' (omnicaster bench --help)",
                      argv[i]);
            return CLI_BAD_INPUT;
        }
    }
    struct params_set params;
    struct robot_model model;
    if (!cli_load_model(params_path, true, &params, &model)) {
        return CLI_BAD_INPUT;
    }
    struct oracle_robot robot;
    oracle_bridge_robot(&params.robot, true, &robot);

    static struct bench_state states[NSTATE];
    struct rng rng;
    rng_seed(&rng, 12345);
    for (int k = 0; k < NSTATE; k++) {
        for (int a = 0; a < 3; a++) {
            states[k].phi[a] = (float)rng_uniform(&rng, -3.14159, 3.14159);
        }
        states[k].nu[0] = (float)rng_uniform(&rng, -0.7, 0.7);
        states[k].nu[1] = (float)rng_uniform(&rng, -0.7, 0.7);
        states[k].nu[2] = (float)rng_uniform(&rng, -2.0, 2.0);
        states[k].nu_dot[0] = (float)rng_uniform(&rng, -2.0, 2.0);
        states[k].nu_dot[1] = (float)rng_uniform(&rng, -2.0, 2.0);
        states[k].nu_dot[2] = (float)rng_uniform(&rng, -4.0, 4.0);
    }

    volatile double sink = 0.0;
    long closed_iters = 0;
    const double t0 = now_s();
    double elapsed = 0.0;
    do {
        for (int k = 0; k < NSTATE; k++) {
            sink = sink + (double)closed_form_once(&model, &states[k]);
        }
        closed_iters += NSTATE;
        elapsed = now_s() - t0;
    } while (elapsed < (double)seconds);
    const double closed_ns = 1e9 * elapsed / (double)closed_iters;

    long iuu_iters = 0;
    const double t_iuu = now_s();
    do {
        for (int k = 0; k < NSTATE; k++) {
            sink = sink + (double)closed_iuu_once(&model, &states[k]);
        }
        iuu_iters += NSTATE;
        elapsed = now_s() - t_iuu;
    } while (elapsed < (double)seconds);
    const double iuu_ns = 1e9 * elapsed / (double)iuu_iters;

    long oracle_iters = 0;
    const double t1 = now_s();
    do {
        for (int k = 0; k < 64; k++) {
            sink = sink + oracle_once(&robot, &states[(oracle_iters + k) % NSTATE]);
        }
        oracle_iters += 64;
        elapsed = now_s() - t1;
    } while (elapsed < (double)seconds);
    const double oracle_ns = 1e9 * elapsed / (double)oracle_iters;

    struct plant_params plant_params;
    oracle_bridge_plant(&params, &plant_params);
    struct mjxml_options mj_options;
    mjxml_options_default(&mj_options);
    static struct mjplant mj;
    char err[256] = "";
    if (mjplant_init(&mj, &plant_params, &mj_options, NULL, NULL, NULL, err, sizeof(err)) != 0) {
        cli_error("bench: %s", err);
        return CLI_BAD_INPUT;
    }
    long mujoco_iters = 0;
    const double t2 = now_s();
    do {
        for (int k = 0; k < 64; k++) {
            double q[ORACLE_NQ], i_uu[3][3];
            oracle_bridge_q(states[(mujoco_iters + k) % NSTATE].phi, q);
            if (mjplant_operational_inertia(&mj, q, i_uu) == 0) {
                sink = sink + i_uu[0][1];
            }
        }
        mujoco_iters += 64;
        elapsed = now_s() - t2;
    } while (elapsed < (double)seconds);
    mjplant_free(&mj);
    const double mujoco_ns = 1e9 * elapsed / (double)mujoco_iters;

    printf("bench: states=%d closed_form_evals=%ld oracle_evals=%ld mujoco_evals=%ld "
           "checksum=%.6g\n",
           NSTATE, closed_iters, oracle_iters, mujoco_iters, (double)sink);
    /* Like for like: I_uu alone by the closed form and by MuJoCo. */
    printf("bench: closed_form_iuu_ns=%.1f mujoco_iuu_ratio=%.1f\n", iuu_ns, mujoco_ns / iuu_ns);
    printf("bench: closed_form_ns=%.1f oracle_ns=%.1f ratio=%.1f mujoco_ns=%.1f "
           "mujoco_ratio=%.1f\n",
           closed_ns, oracle_ns, oracle_ns / closed_ns, mujoco_ns, mujoco_ns / closed_ns);
    return CLI_OK;
}

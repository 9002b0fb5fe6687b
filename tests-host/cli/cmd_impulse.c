/*
 * omnicaster impulse --phi D1,D2,D3 [--restitution E] [--speed V]: the eq. (60)
 * impulse magnitude for a collision normal n = (cos a, sin a, 0), a = 0..359
 * deg in the body frame, with the platform moving at speed V along n.
 */
#include <stdio.h>
#include <string.h>

#include "cli.h"
#include "dynamics.h"
#include "fmath.h"
#include "impulse.h"
#include "kinematics.h"

#define DEG_TO_RAD 0.017453292519943295f

int cmd_impulse(int argc, char **argv)
{
    const char *params_path = NULL;
    bool wheel_dynamics = true;
    bool have_phi = false;
    float phi_deg[ROBOT_NCHAIN];
    float restitution = 0.8f;
    float speed_m_s = 1.0f;
    for (int i = 0; i < argc; i++) {
        const char *opt = argv[i];
        const char *val = i + 1 < argc ? argv[i + 1] : NULL;
        if (val == NULL) {
            cli_error("impulse: option '%.64s' needs a value", opt);
            return CLI_BAD_INPUT;
        }
        i++;
        if (strcmp(opt, "--params") == 0) {
            params_path = val;
        } else if (strcmp(opt, "--phi") == 0) {
            if (!cli_parse_list(val, phi_deg, ROBOT_NCHAIN)) {
                cli_error("impulse: --phi takes three angles in degrees, D1,D2,D3: '%.64s'", val);
                return CLI_BAD_INPUT;
            }
            have_phi = true;
        } else if (strcmp(opt, "--restitution") == 0) {
            if (!cli_parse_number(val, &restitution) || restitution < 0.0f || restitution > 1.0f) {
                cli_error("impulse: --restitution takes a number from 0 to 1: '%.64s'", val);
                return CLI_BAD_INPUT;
            }
        } else if (strcmp(opt, "--speed") == 0) {
            if (!cli_parse_number(val, &speed_m_s) || speed_m_s < 0.0f || speed_m_s > 100.0f) {
                cli_error("impulse: --speed takes a number from 0 to 100 m/s: '%.64s'", val);
                return CLI_BAD_INPUT;
            }
        } else if (strcmp(opt, "--model") == 0) {
            if (!cli_parse_model(val, &wheel_dynamics)) {
                cli_error("impulse: --model takes full or platform, not '%.32s'", val);
                return CLI_BAD_INPUT;
            }
        } else {
            cli_error("impulse: unknown option '%.64s' (omnicaster impulse --help)", opt);
            return CLI_BAD_INPUT;
        }
    }
    if (!have_phi) {
        cli_error("impulse: --phi D1,D2,D3 is required");
        return CLI_BAD_INPUT;
    }
    struct params_set params;
    struct robot_model model;
    if (!cli_load_model(params_path, wheel_dynamics, &params, &model)) {
        return CLI_BAD_INPUT;
    }
    float phi_rad[ROBOT_NCHAIN];
    for (int i = 0; i < ROBOT_NCHAIN; i++) {
        phi_rad[i] = phi_deg[i] * DEG_TO_RAD;
    }
    struct kin_trig trig;
    kin_trig_from_phi(&trig, phi_rad);
    struct kin_jacobians jac;
    kin_jacobians_build(&model, &trig, &jac);
    const float zero[3] = {0.0f, 0.0f, 0.0f};
    float rates[ROBOT_NCHAIN][3];
    kin_inverse(&model, &trig, zero, rates);
    struct dyn_terms terms;
    dyn_evaluate(&model, &jac, zero, rates, &terms);

    puts("angle_deg,impulse");
    for (int deg = 0; deg < 360; deg++) {
        float n[3];
        fmath_sincosf((float)deg * DEG_TO_RAD, &n[1], &n[0]);
        n[2] = 0.0f;
        const float nu[3] = {speed_m_s * n[0], speed_m_s * n[1], 0.0f};
        float impulse_ns;
        if (!impulse_compute(terms.i_uu, n, nu, restitution, NULL, &impulse_ns)) {
            cli_error("impulse: inertia not invertible at phi %g,%g,%g deg", (double)phi_deg[0],
                      (double)phi_deg[1], (double)phi_deg[2]);
            return CLI_BAD_INPUT;
        }
        printf("%d,%.9g\n", deg, (double)fmath_absf(impulse_ns));
    }
    return fflush(stdout) == 0 ? CLI_OK : CLI_BAD_INPUT;
}

/*
 * omnicaster collide --normal DEG [--speed V] [--restitution E] [--phi D1,D2,D3]
 *                    [--gravity G] [--params FILE]
 * The MuJoCo robot coasts at speed V into a fixed frictionless wall whose
 * normal points along DEG in the body frame; the measured velocity jump
 * against eqs. (57)-(60) with the closed-form I_uu (dynamics/impulse.h).
 * --gravity (default 9.81 m/s^2) can hold the wheels down harder, to test
 * the model where its rolling constraints would otherwise break.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "cli.h"
#include "dynamics.h"
#include "impulse.h"
#include "kinematics.h"
#include "mjplant.h"
#include "oracle_bridge.h"

#define DEG_TO_RAD        0.017453292519943295
#define COLLIDE_STEP_S    2e-5 /* MuJoCo step: the contact lasts COLLIDE_CONTACT_S */
#define COLLIDE_CONTACT_S 1e-3
#define COLLIDE_FRICTION  100.0 /* the wheels must not slide while the wall stops them */
#define COLLIDE_GAP_M     2e-4
#define COLLIDE_TIMEOUT_S 0.2

struct collide_options {
    double normal_rad, speed_m_s, restitution, gravity_m_s2;
    double phi_rad[3];
    bool have_phi;
    const char *params_path;
};

struct collide_result {
    double before[3], after[3]; /* body velocity just before and after the contact */
    double phi_before[3];
    double contact_s;      /* how long the bumper touched the wall */
    double phi_change_rad; /* largest steering change during the contact */
    double min_load_n;     /* smallest wheel load during the contact */
};

static int parse(int argc, char **argv, struct collide_options *o)
{
    bool have_normal = false;
    o->speed_m_s = 1.0;
    o->restitution = 0.8;
    o->gravity_m_s2 = 9.81;
    o->have_phi = false;
    o->params_path = NULL;
    for (int i = 0; i < argc; i++) {
        const char *opt = argv[i];
        const char *val = i + 1 < argc ? argv[i + 1] : NULL;
        if (val == NULL) {
            cli_error("collide: option '%.64s' needs a value", opt);
            return -1;
        }
        i++;
        float x = 0.0f;
        float deg[3];
        if (strcmp(opt, "--normal") == 0 && cli_parse_number(val, &x) && fabsf(x) <= 360.0f) {
            o->normal_rad = (double)x * DEG_TO_RAD;
            have_normal = true;
        } else if (strcmp(opt, "--speed") == 0 && cli_parse_number(val, &x) && x > 0.0f &&
                   x <= 5.0f) {
            o->speed_m_s = (double)x;
        } else if (strcmp(opt, "--restitution") == 0 && cli_parse_number(val, &x) && x >= 0.0f &&
                   x <= 1.0f) {
            o->restitution = (double)x;
        } else if (strcmp(opt, "--gravity") == 0 && cli_parse_number(val, &x) && x >= 1.0f &&
                   x <= 10000.0f) {
            o->gravity_m_s2 = (double)x;
        } else if (strcmp(opt, "--phi") == 0 && cli_parse_list(val, deg, 3)) {
            for (int k = 0; k < 3; k++) {
                o->phi_rad[k] = (double)deg[k] * DEG_TO_RAD;
            }
            o->have_phi = true;
        } else if (strcmp(opt, "--params") == 0) {
            o->params_path = val;
        } else {
            cli_error("collide: bad option or value '%.64s %.64s' (omnicaster collide --help)", opt,
                      val);
            return -1;
        }
    }
    if (!have_normal) {
        cli_error("collide: --normal DEG (-360..360) is required");
        return -1;
    }
    if (!o->have_phi) {
        /* Casters trailing for the motion along -n. */
        for (int k = 0; k < 3; k++) {
            o->phi_rad[k] = -o->normal_rad;
        }
    }
    return 0;
}

/*
 * Height at which the wall must push so that the floor's normal forces need
 * not change: the floor's friction passes through floor level, so the wall's
 * moment F z about it must equal the change of the robot's angular momentum
 * about that line, sum m z dv.n over the bodies plus the wheels' spin
 * I_axle dtheta_dot e.n, for the velocity jump @p dnu the impulse model
 * predicts with impulse @p impulse_ns along @p normal.
 */
static double push_height(const struct robot_params *r, const struct robot_model *model,
                          const float phi[3], const float dnu[3], const float normal[3],
                          float impulse_ns)
{
    struct kin_trig trig;
    float rates[ROBOT_NCHAIN][3];
    kin_trig_from_phi(&trig, phi);
    kin_inverse(model, &trig, dnu, rates);
    const double n[2] = {(double)normal[0], (double)normal[1]};
    double moment =
        (double)r->m_platform_kg * (double)r->h_m * ((double)dnu[0] * n[0] + (double)dnu[1] * n[1]);
    for (int i = 0; i < ROBOT_NCHAIN; i++) {
        const double c = cos((double)phi[i]), s = sin((double)phi[i]);
        const double e_n = c * n[0] - s * n[1]; /* e = (cos, -sin) */
        const double f_n = s * n[0] + c * n[1]; /* f = k x e */
        const double d_eta = (double)rates[i][0], d_theta = (double)rates[i][1];
        const double rr = (double)r->r_m;
        const double wheel_v = rr * d_theta * e_n;
        const double link_v = rr * d_theta * e_n - (double)r->p_m * d_eta * f_n;
        moment += rr * ((double)r->m_wheel_kg * wheel_v + (double)r->m_link_kg * link_v) +
                  (double)r->i_wheel_axle_kgm2 * d_theta * e_n;
    }
    return moment / (double)impulse_ns;
}

/* The impulse model at steering @p phi and velocity @p nu. */
static bool predict(const struct robot_model *model, const float phi[3], const float nu[3],
                    const float normal[3], float restitution, float dnu[3], float *impulse_ns)
{
    struct kin_trig trig;
    struct kin_jacobians jac;
    float rates[ROBOT_NCHAIN][3];
    struct dyn_terms terms;
    kin_trig_from_phi(&trig, phi);
    kin_jacobians_build(model, &trig, &jac);
    kin_inverse(model, &trig, nu, rates);
    dyn_evaluate(model, &jac, nu, rates, &terms);
    return impulse_compute(terms.i_uu, normal, nu, restitution, dnu, impulse_ns);
}

static int simulate(const struct collide_options *o, const struct params_set *params,
                    double push_height_m, struct collide_result *res, char *err, size_t err_size)
{
    struct plant_params plant_params;
    oracle_bridge_plant(params, &plant_params);
    struct mjxml_options mo;
    mjxml_options_default(&mo);
    mo.timestep_s = COLLIDE_STEP_S;
    mo.wheel_friction = COLLIDE_FRICTION;
    mo.gravity_m_s2 = o->gravity_m_s2;
    mo.wall = true;
    mo.wall_normal[0] = cos(o->normal_rad);
    mo.wall_normal[1] = sin(o->normal_rad);
    mo.wall_gap_m = COLLIDE_GAP_M;
    mo.wall_restitution = o->restitution;
    mo.wall_contact_s = COLLIDE_CONTACT_S;
    mo.bumper_height_m = push_height_m;
    for (int k = 0; k < 6; k++) {
        mo.motors_powered[k] = false; /* motors open: nothing but the wall acts */
    }
    const double q0[9] = {0, 0, 0, o->phi_rad[0], o->phi_rad[1], o->phi_rad[2], 0, 0, 0};
    const double nu0[3] = {-o->speed_m_s * mo.wall_normal[0], -o->speed_m_s * mo.wall_normal[1],
                           0.0};
    static struct mjplant plant;
    if (mjplant_init(&plant, &plant_params, &mo, q0, nu0, NULL, err, err_size) != 0) {
        return -1;
    }
    const double duty[6] = {0, 0, 0, 0, 0, 0};
    double q[9], nu[3];
    mjplant_state(&plant, q, nu);
    int phase = 0; /* 0 approaching, 1 in contact, 2 released */
    res->min_load_n = INFINITY;
    res->phi_change_rad = 0.0;
    for (double t = 0.0; phase < 2 && t < COLLIDE_TIMEOUT_S; t += COLLIDE_STEP_S) {
        double q_prev[9], nu_prev[3];
        memcpy(q_prev, q, sizeof(q));
        memcpy(nu_prev, nu, sizeof(nu));
        if (mjplant_step(&plant, duty, COLLIDE_STEP_S) != 0) {
            snprintf(err, err_size, "collide: the MuJoCo simulation became unstable");
            mjplant_free(&plant);
            return -1;
        }
        mjplant_state(&plant, q, nu);
        const bool touching = mjplant_wall_contacts(&plant) > 0;
        if (phase == 0 && touching) {
            phase = 1;
            memcpy(res->before, nu_prev, sizeof(nu_prev));
            memcpy(res->phi_before, q_prev + 3, sizeof(res->phi_before));
        }
        if (phase == 1) {
            res->contact_s += COLLIDE_STEP_S;
            res->min_load_n = fmin(res->min_load_n, mjplant_min_wheel_load_n(&plant));
            for (int k = 0; k < 3; k++) {
                res->phi_change_rad =
                    fmax(res->phi_change_rad, fabs(q[3 + k] - res->phi_before[k]));
            }
            if (!touching) {
                phase = 2;
                memcpy(res->after, nu, sizeof(nu));
            }
        }
    }
    mjplant_free(&plant);
    if (phase < 2) {
        snprintf(err, err_size, "collide: no complete contact with the wall within %.1f s",
                 COLLIDE_TIMEOUT_S);
        return -1;
    }
    return 0;
}

int cmd_collide(int argc, char **argv)
{
    struct collide_options o;
    memset(&o, 0, sizeof(o));
    if (parse(argc, argv, &o) != 0) {
        return CLI_BAD_INPUT;
    }
    struct params_set params;
    struct robot_model model;
    if (!cli_load_model(o.params_path, true, &params, &model)) {
        return CLI_BAD_INPUT;
    }
    const float normal[3] = {(float)cos(o.normal_rad), (float)sin(o.normal_rad), 0.0f};
    const float phi0[3] = {(float)o.phi_rad[0], (float)o.phi_rad[1], (float)o.phi_rad[2]};
    const float nu0[3] = {-(float)o.speed_m_s * normal[0], -(float)o.speed_m_s * normal[1], 0.0f};
    float dnu[3], impulse_ns;
    if (!predict(&model, phi0, nu0, normal, (float)o.restitution, dnu, &impulse_ns) ||
        !(impulse_ns > 0.0f)) {
        cli_error("collide: no impulse prediction at this configuration");
        return CLI_BAD_INPUT;
    }
    const double height = push_height(&params.robot, &model, phi0, dnu, normal, impulse_ns);
    struct collide_result res;
    memset(&res, 0, sizeof(res));
    char err[256] = "";
    if (simulate(&o, &params, height, &res, err, sizeof(err)) != 0) {
        cli_error("%s", err);
        return CLI_DIFFERENCE;
    }
    /* The prediction at the steering angles and velocity just before the contact. */
    const float phi[3] = {(float)res.phi_before[0], (float)res.phi_before[1],
                          (float)res.phi_before[2]};
    const float nu[3] = {(float)res.before[0], (float)res.before[1], (float)res.before[2]};
    if (!predict(&model, phi, nu, normal, (float)o.restitution, dnu, &impulse_ns)) {
        cli_error("collide: no impulse prediction at this configuration");
        return CLI_DIFFERENCE;
    }
    double diff2 = 0.0, pred2 = 0.0, measured[3];
    for (int a = 0; a < 3; a++) {
        measured[a] = res.after[a] - res.before[a];
        diff2 += (measured[a] - (double)dnu[a]) * (measured[a] - (double)dnu[a]);
        pred2 += (double)dnu[a] * (double)dnu[a];
    }
    printf("collide: contact_ms=%.3f steer_change_mrad=%.3f min_wheel_load_n=%.2f "
           "push_height_mm=%.2f impulse_ns=%.4f\n",
           1e3 * res.contact_s, 1e3 * res.phi_change_rad, res.min_load_n, 1e3 * height,
           (double)impulse_ns);
    printf("collide: measured_dv=%.5f,%.5f,%.5f predicted_dv=%.5f,%.5f,%.5f rel_err=%.4f\n",
           measured[0], measured[1], measured[2], (double)dnu[0], (double)dnu[1], (double)dnu[2],
           sqrt(diff2 / pred2));
    return CLI_OK;
}

#include "mjxml.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Wheel-floor contact (docs/mujoco.md): stiff, critically damped, hard impedance. */
#define FLOOR_SOLIMP   "0.999 0.999 0.001"
#define WALL_IMPEDANCE 0.99

void mjxml_options_default(struct mjxml_options *options)
{
    memset(options, 0, sizeof(*options));
    options->timestep_s = 1e-3;
    options->wheel_friction = 1.0;
    options->gravity_m_s2 = 9.81;
    options->wall_normal[0] = -1.0;
    options->wall_restitution = 0.8;
    options->wall_contact_s = 1e-3;
    for (int k = 0; k < 4; k++) {
        options->motors_powered[k] = true;
    }
}

/* Appends formatted text; remembers an overflow. */
struct xml_buf {
    char *buf;
    size_t size, len;
    bool overflow;
};

static void put(struct xml_buf *x, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

static void put(struct xml_buf *x, const char *fmt, ...)
{
    if (x->overflow) {
        return;
    }
    va_list ap;
    va_start(ap, fmt);
    const int n = vsnprintf(x->buf + x->len, x->size - x->len, fmt, ap);
    va_end(ap);
    if (n < 0 || (size_t)n >= x->size - x->len) {
        x->overflow = true;
        return;
    }
    x->len += (size_t)n;
}

static double at_least(double value)
{
    return value > MJXML_MIN_INERTIA ? value : MJXML_MIN_INERTIA;
}

/*
 * Damping of one joint: gear viscosity, and for a powered motor the back-EMF
 * current through the winding, N^2 Kt^2 / R (the bridge's voltage source is
 * applied as a force; MuJoCo's Euler integrator treats damping implicitly,
 * which keeps the steering joints' fast electrical damping stable at 1 ms).
 */
static double joint_damping(const struct plant_params *p, int joint, bool powered)
{
    const bool drive = joint % 2 == 0;
    const double n = drive ? p->drive_gear_ratio : p->steer_gear_ratio;
    double damping = drive ? p->drive_viscous_nm_s : p->steer_viscous_nm_s;
    if (powered) {
        damping += n * n * p->motor_kt_nm_a * p->motor_kt_nm_a / p->motor_resistance_ohm;
    }
    return damping;
}

static void put_caster(struct xml_buf *x, const struct plant_params *p,
                       const struct mjxml_options *o, int i)
{
    const struct oracle_robot *r = &p->robot;
    const double ax[3] = {-0.5 * r->l_m, 0.5 * r->l_m, 0.0};
    const double ay[3] = {-r->a_m, -r->a_m, r->b_m};
    const double dz = r->r_m - r->h_m; /* wheel centre below the steering axes */
    const double n_drive = p->drive_gear_ratio, n_steer = p->steer_gear_ratio;
    const double j = p->motor_rotor_inertia_kgm2;
    const double i_lz = at_least(r->i_link_z_kgm2);
    const double i_wz = at_least(r->i_wheel_z_kgm2);
    /* An axisymmetric wheel needs 2 I_z >= I_axle; a thin disk sits on the limit. */
    const double i_axle = fmin(at_least(r->i_wheel_axle_kgm2), 2.0 * i_wz * (1.0 - 1e-12));
    put(x, "      <body name=\"link%d\" pos=\"%.17g %.17g 0\">\n", i + 1, ax[i], ay[i]);
    put(x,
        "        <joint name=\"steer%d\" type=\"hinge\" axis=\"0 0 -1\" armature=\"%.17g\" "
        "damping=\"%.17g\" frictionloss=\"%.17g\"/>\n",
        i + 1, j * n_steer * n_steer, joint_damping(p, 2 * i + 1, o->motors_powered[2 * i + 1]),
        p->steer_coulomb_nm);
    put(x,
        "        <inertial pos=\"%.17g 0 %.17g\" mass=\"%.17g\" diaginertia=\"%.17g %.17g "
        "%.17g\"/>\n",
        r->d_m - r->p_m, dz, at_least(r->m_link_kg), i_lz, i_lz, i_lz);
    put(x, "        <body name=\"wheel%d\" pos=\"%.17g 0 %.17g\">\n", i + 1, r->d_m, dz);
    put(x,
        "          <joint name=\"drive%d\" type=\"hinge\" axis=\"0 1 0\" armature=\"%.17g\" "
        "damping=\"%.17g\" frictionloss=\"%.17g\"/>\n",
        i + 1, j * n_drive * n_drive, joint_damping(p, 2 * i, o->motors_powered[2 * i]),
        p->drive_coulomb_nm);
    put(x, "          <inertial pos=\"0 0 0\" mass=\"%.17g\" diaginertia=\"%.17g %.17g %.17g\"/>\n",
        at_least(r->m_wheel_kg), i_wz, i_axle, i_wz);
    put(x,
        "          <geom name=\"wheel%d\" type=\"sphere\" size=\"%.17g\" contype=\"1\" "
        "conaffinity=\"2\" condim=\"3\" priority=\"1\" friction=\"%.17g 0 0\" solref=\"%.17g 1\" "
        "solimp=\"" FLOOR_SOLIMP "\"/>\n",
        i + 1, r->r_m, o->wheel_friction, 2.0 * o->timestep_s);
    put(x, "        </body>\n      </body>\n");
}

/* Largest horizontal distance of any wheel point from C. */
static double footprint_radius(const struct oracle_robot *r)
{
    const double half = 0.5 * r->l_m;
    const double a1 = sqrt(half * half + r->a_m * r->a_m);
    return fmax(a1, r->b_m) + r->d_m + r->r_m;
}

/*
 * Restitution of a unilateral spring-damper contact with damping ratio zeta:
 * x'' = -(x + 2 zeta x') while that force pushes (x: penetration, unit
 * natural frequency, entering at x' = 1); once the force would pull, the body
 * leaves at its present speed. Semi-implicit steps of 1e-4.
 */
static double unilateral_restitution(double zeta)
{
    double x = 0.0, v = 1.0;
    for (int k = 0; k < 200000; k++) {
        const double force = x + 2.0 * zeta * v;
        if (force < 0.0 || (k > 0 && x <= 0.0)) {
            break;
        }
        v -= 1e-4 * force;
        x += 1e-4 * v;
    }
    return -v;
}

/* The damping ratio whose unilateral contact gives restitution @p e (bisection). */
static double damping_ratio_for(double e)
{
    double lo = 0.0, hi = 5.0;
    for (int k = 0; k < 40; k++) {
        const double mid = 0.5 * (lo + hi);
        if (unilateral_restitution(mid) > e) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return 0.5 * (lo + hi);
}

/*
 * The wall: a plane facing the robot, the bumper a small sphere on the
 * platform straight ahead of C (its contact force then passes through C's
 * vertical). Frictionless (condim 1); the contact is a damped spring of
 * about wall_contact_s (MuJoCo's solref timeconst and dampratio; with
 * dmin = dmax the impedance leaves the ratio as written).
 */
static void put_bumper(struct xml_buf *x, const struct plant_params *p,
                       const struct mjxml_options *o)
{
    const double radius =
        o->bumper_radius_m > 0.0 ? o->bumper_radius_m : footprint_radius(&p->robot) + 0.01;
    const double nx = o->wall_normal[0], ny = o->wall_normal[1];
    put(x,
        "      <geom name=\"bumper\" type=\"sphere\" size=\"0.005\" pos=\"%.17g %.17g %.17g\" "
        "contype=\"4\" conaffinity=\"0\" mass=\"0\"/>\n",
        -radius * nx, -radius * ny, o->bumper_height_m - p->robot.h_m);
}

static void put_wall(struct xml_buf *x, const struct plant_params *p, const struct mjxml_options *o)
{
    const double radius =
        o->bumper_radius_m > 0.0 ? o->bumper_radius_m : footprint_radius(&p->robot) + 0.01;
    const double nx = o->wall_normal[0], ny = o->wall_normal[1];
    const double dist = radius + 0.005 + o->wall_gap_m;
    /* A soft contact releases before it springs back fully: calibrate the damping ratio. */
    const double zeta = damping_ratio_for(o->wall_restitution);
    /* Contact time about pi / omega_n, omega_n = 1 / (timeconst zeta) in MuJoCo's terms. */
    const double timeconst = o->wall_contact_s / (M_PI * zeta);
    /* The plane's z axis is its normal: rotate z onto (nx, ny, 0). */
    put(x,
        "    <geom name=\"wall\" type=\"plane\" size=\"0 0 1\" pos=\"%.17g %.17g %.17g\" "
        "zaxis=\"%.17g %.17g 0\" contype=\"0\" conaffinity=\"4\" condim=\"1\" priority=\"1\" "
        "solref=\"%.17g %.17g\" solimp=\"%.17g %.17g 0.001\"/>\n",
        -dist * nx, -dist * ny, o->bumper_height_m, nx, ny, timeconst, zeta, WALL_IMPEDANCE,
        WALL_IMPEDANCE);
}

int mjxml_write(const struct plant_params *params, const struct mjxml_options *options, char *buf,
                size_t size)
{
    const struct oracle_robot *r = &params->robot;
    if (!(options->timestep_s >= 1e-6 && options->timestep_s <= 2e-3) ||
        !(options->wheel_friction > 0.0) || !(options->gravity_m_s2 >= 0.0) || !(r->r_m > 0.0) ||
        !(r->d_m > 0.0) || !(params->motor_resistance_ohm > 0.0) || !(r->m_platform_kg > 0.0) ||
        !(r->i_platform_z_kgm2 > 0.0) || buf == NULL || size == 0) {
        return -1;
    }
    struct xml_buf x = {buf, size, 0, false};
    put(&x, "<mujoco model=\"omnicaster\">\n");
    put(&x, "  <compiler angle=\"radian\" inertiafromgeom=\"false\"/>\n");
    put(&x,
        "  <option timestep=\"%.17g\" gravity=\"0 0 %.17g\" integrator=\"Euler\" "
        "cone=\"elliptic\" impratio=\"10\" solver=\"Newton\" iterations=\"100\" "
        "tolerance=\"1e-10\"/>\n",
        options->timestep_s, -options->gravity_m_s2);
    put(&x, "  <size nconmax=\"32\" njmax=\"128\"/>\n");
    put(&x, "  <worldbody>\n");
    put(&x, "    <geom name=\"floor\" type=\"plane\" size=\"0 0 1\" contype=\"2\" "
            "conaffinity=\"1\" condim=\"3\"/>\n");
    if (options->wall) {
        put_wall(&x, params, options);
    }
    put(&x, "    <body name=\"platform\" pos=\"0 0 %.17g\">\n", r->h_m);
    put(&x, "      <freejoint name=\"root\"/>\n");
    /* Tilt inertias only matter for the platform's rocking on its wheels. */
    put(&x, "      <inertial pos=\"0 0 0\" mass=\"%.17g\" diaginertia=\"%.17g %.17g %.17g\"/>\n",
        r->m_platform_kg, 0.6 * r->i_platform_z_kgm2, 0.6 * r->i_platform_z_kgm2,
        r->i_platform_z_kgm2);
    if (options->wall) {
        put_bumper(&x, params, options);
    }
    for (int i = 0; i < 3; i++) {
        put_caster(&x, params, options, i);
    }
    put(&x, "    </body>\n  </worldbody>\n</mujoco>\n");
    return x.overflow ? -1 : (int)x.len;
}

mjModel *mjxml_load(const struct plant_params *params, const struct mjxml_options *options,
                    char *err, size_t err_size)
{
    static char xml[16384];
    const int len = mjxml_write(params, options, xml, sizeof(xml));
    if (len < 0) {
        snprintf(err, err_size, "mujoco: the robot's parameters do not make a model");
        return NULL;
    }
    /* The VFS is a few megabytes of fixed arrays: on the heap, for this call only. */
    mjVFS *vfs = malloc(sizeof(*vfs));
    if (vfs == NULL) {
        snprintf(err, err_size, "mujoco: out of memory");
        return NULL;
    }
    mj_defaultVFS(vfs);
    mjModel *model = NULL;
    if (mj_makeEmptyFileVFS(vfs, "omnicaster.xml", len) == 0) {
        const int idx = mj_findFileVFS(vfs, "omnicaster.xml");
        memcpy(vfs->filedata[idx], xml, (size_t)len);
        char mj_err[512] = "";
        model = mj_loadXML("omnicaster.xml", vfs, mj_err, (int)sizeof(mj_err));
        if (model == NULL) {
            snprintf(err, err_size, "mujoco: model not compiled: %.400s", mj_err);
        }
    } else {
        snprintf(err, err_size, "mujoco: cannot make the model file");
    }
    mj_deleteVFS(vfs);
    free(vfs);
    return model;
}

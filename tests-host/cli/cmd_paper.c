/*
 * omnicaster paper --out DIR [--resolution full|quick] [--params FILE] [--jobs N]
 * The figures of the paper's section 5 and three beyond it, each as a PNG
 * with its CSV data and gnuplot script, and DIR/index.md with one measured
 * sentence per figure (docs/paper.md).
 */
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "cli.h"
#include "paper.h"
#include "paper_plot.h"

#define RAD_TO_DEG 57.29577951308232
#define DEG_TO_RAD 0.017453292519943295
#define MAX_SWEEP  8
#define MAX_GRID   181

/* How finely each figure is computed. */
struct paper_resolution {
    double dt_s;    /* sample interval along the trajectories */
    int substeps;   /* RK4 steps per sample for the joint angles */
    int slice_step; /* degrees between map points on the slice */
    int torus_step; /* degrees between points of the whole-torus grid */
    double circle_kg[MAX_SWEEP];
    size_t n_circle;
    double ellipse_kg[MAX_SWEEP];
    size_t n_ellipse;
    double loop_kg[MAX_SWEEP];
    size_t n_loop;
};

static const struct paper_resolution full_resolution = {
    .dt_s = 0.02,
    .substeps = 4,
    .slice_step = 2,
    .torus_step = 6,
    .circle_kg = {0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0},
    .n_circle = 7,
    .ellipse_kg = {0.0, 1.0, 2.0, 3.0, 4.0, 5.0},
    .n_ellipse = 6,
    .loop_kg = {0.0, 0.75, 1.5, 2.25, 3.0},
    .n_loop = 5,
};

static const struct paper_resolution quick_resolution = {
    .dt_s = 0.1,
    .substeps = 2,
    .slice_step = 10,
    .torus_step = 15,
    .circle_kg = {0.0, 1.5, 3.0},
    .n_circle = 3,
    .ellipse_kg = {0.0, 2.5, 5.0},
    .n_ellipse = 3,
    .loop_kg = {0.0, 3.0},
    .n_loop = 2,
};

struct paper_run {
    const char *dir;
    const struct paper_resolution *res;
    const char *resolution_name;
    const char *params_path;
    struct params_set params;
    struct robot_model full, platform;
    int jobs;
    int figures;
    struct paper_text index;
};

/* Pixel size of a single-panel figure. */
static const int body_width = 900, body_height = 560;

/* Index entry: the figure, its sentence, its data @p data (a CSV name without .csv) and script. */
static void index_entry(struct paper_run *run, const char *name, const char *data,
                        const char *title, const struct paper_text *sentence)
{
    paper_text_add(&run->index,
                   "## %s\n\n![%s](%s.png)\n\n%s (Data: [%s.csv](%s.csv), script: "
                   "[%s.gp](%s.gp).)\n\n",
                   title, title, name, sentence->s, data, data, name, name);
    run->figures++;
}

/* A reciprocal condition number or singular value as text: exact zeros and
 * values at the rounding floor of the float Jacobians read as such. */
static const char *tiny_text(double v, char *buf, size_t size)
{
    if (v < 1e-7) {
        snprintf(buf, size, "< 1e-7 (singular to rounding)");
    } else {
        snprintf(buf, size, "%.2g", v);
    }
    return buf;
}

/* Peak of |v| over a column of a force history; the sample in *at. */
static double peak_abs(const float (*v)[3], size_t n, int axis, size_t *at)
{
    double best = 0.0;
    size_t where = 0;
    if (v == NULL) {
        n = 0; /* a history that was never filled */
    }
    for (size_t k = 0; k < n; k++) {
        if (fabs((double)v[k][axis]) > best) {
            best = fabs((double)v[k][axis]);
            where = k;
        }
    }
    if (at != NULL) {
        *at = where;
    }
    return best;
}

/* Forces and energies of one robot along a track. */
struct history {
    float (*t)[3];
    float *ke;
};

static int history_fill(const struct robot_model *model, const struct paper_track *track,
                        struct history *h)
{
    h->t = malloc(track->n * sizeof(*h->t));
    h->ke = malloc(track->n * sizeof(*h->ke));
    if (h->t == NULL || h->ke == NULL) {
        cli_error("paper: out of memory");
        return -1;
    }
    for (size_t k = 0; k < track->n; k++) {
        paper_force(model, &track->s[k], h->t[k], &h->ke[k]);
    }
    return 0;
}

static void history_free(struct history *h)
{
    free(h->t);
    free(h->ke);
    h->t = NULL;
    h->ke = NULL;
}

/* Figs. 5 and 6: the circle and its joints. */
static int fig_circle_motion(struct paper_run *run, const struct paper_track *c)
{
    FILE *f = paper_plot_open(run->dir, "fig05_circle.csv");
    if (f == NULL) {
        return -1;
    }
    fputs("t_s,X_m,Y_m,beta_rad\n", f);
    double r_min = 1e300, r_max = 0.0, v_peak = 0.0, t_peak = 0.0;
    for (size_t k = 0; k < c->n; k++) {
        const struct paper_sample *s = &c->s[k];
        fprintf(f, "%.4f,%.6f,%.6f,%.6f\n", s->t_s, s->pose[0], s->pose[1], s->pose[2]);
        const double r = hypot(s->pose[0] + 5.0, s->pose[1]);
        r_min = fmin(r_min, r);
        r_max = fmax(r_max, r);
        const double v = hypot((double)s->nu[0], (double)s->nu[1]);
        if (v > v_peak) {
            v_peak = v;
            t_peak = s->t_s;
        }
    }
    if (paper_plot_close(f, run->dir, "fig05_circle.csv") != 0) {
        return -1;
    }
    struct paper_text gp = {.n = 0};
    paper_text_add(&gp, "set multiplot layout 1,2 title \"Fig. 5: the circle, R = 5 m, 60 s\"\n"
                        "set size ratio -1\nset xlabel \"X (m)\"\nset ylabel \"Y (m)\"\n"
                        "plot \"fig05_circle.csv\" using 2:3 with lines lw 2 title \"path of C\"\n"
                        "set size noratio\nset xlabel \"t (s)\"\nset ylabel \"beta (rad)\"\n"
                        "plot \"fig05_circle.csv\" using 1:4 with lines lw 2 title \"beta(t), "
                        "eq. (61)\"\nunset multiplot\n");
    if (paper_plot_render(run->dir, "fig05_circle", 1000, 480, &gp) != 0) {
        return -1;
    }
    const struct paper_sample *last = &c->s[c->n - 1];
    struct paper_text sentence = {.n = 0};
    paper_text_add(&sentence,
                   "The centre C stays between %.6f and %.6f m from the circle's centre "
                   "(-5, 0) m; beta rises from 0 to %.6f rad in %.1f s and the speed peaks at "
                   "%.4f m/s at t = %.2f s; the lap ends %.2g m from its start.",
                   r_min, r_max, last->pose[2], last->t_s, v_peak, t_peak,
                   hypot(last->pose[0], last->pose[1]));
    index_entry(run, "fig05_circle", "fig05_circle", "Fig. 5: trajectory and beta(t)", &sentence);

    f = paper_plot_open(run->dir, "fig06_joints.csv");
    if (f == NULL) {
        return -1;
    }
    fputs("t_s,theta1_rad,theta2_rad,theta3_rad,phi1_deg,phi2_deg,phi3_deg,theta_dot1_rad_s,"
          "theta_dot2_rad_s,theta_dot3_rad_s,w_rad_s\n",
          f);
    double swivel = 0.0, late_change = 0.0, rate_peak = 0.0, w_peak = 0.0;
    size_t at_10s = 0;
    for (size_t k = 0; k < c->n; k++) {
        const struct paper_sample *s = &c->s[k];
        fprintf(f, "%.4f", s->t_s);
        for (int i = 0; i < 3; i++) {
            fprintf(f, ",%.6f", s->theta_rad[i]);
        }
        for (int i = 0; i < 3; i++) {
            fprintf(f, ",%.6f", (double)s->phi_rad[i] * RAD_TO_DEG);
        }
        for (int i = 0; i < 3; i++) {
            fprintf(f, ",%.6f", (double)s->rates[i][1]);
            rate_peak = fmax(rate_peak, fabs((double)s->rates[i][1]));
        }
        fprintf(f, ",%.6f\n", (double)s->nu[2]);
        w_peak = fmax(w_peak, fabs((double)s->nu[2]));
        if (s->t_s <= 10.0) {
            at_10s = k;
        }
        for (int i = 0; i < 3; i++) {
            swivel = fmax(swivel, fabs((double)s->phi_rad[i] * RAD_TO_DEG - 90.0));
        }
    }
    for (size_t k = at_10s; k < c->n; k++) {
        for (int i = 0; i < 3; i++) {
            late_change =
                fmax(late_change,
                     fabs((double)(c->s[k].phi_rad[i] - c->s[at_10s].phi_rad[i]) * RAD_TO_DEG));
        }
    }
    if (paper_plot_close(f, run->dir, "fig06_joints.csv") != 0) {
        return -1;
    }
    gp.n = 0;
    paper_text_add(&gp, "set multiplot layout 2,2 title \"Fig. 6: joints along the circle "
                        "(integrated inverse kinematics)\"\nset xlabel \"t (s)\"\n");
    paper_text_add(&gp, "set ylabel \"wheel angle theta (rad)\"\nplot ");
    for (int i = 0; i < 3; i++) {
        paper_text_add(&gp, "%s\"fig06_joints.csv\" using 1:%d with lines lw 2 title \"theta%d\"",
                       i ? ", " : "", 2 + i, i + 1);
    }
    paper_text_add(&gp, "\nset ylabel \"steering angle phi (deg)\"\nplot ");
    for (int i = 0; i < 3; i++) {
        paper_text_add(&gp, "%s\"fig06_joints.csv\" using 1:%d with lines lw 2 title \"phi%d\"",
                       i ? ", " : "", 5 + i, i + 1);
    }
    paper_text_add(&gp, "\nset ylabel \"wheel rate theta_dot (rad/s)\"\nplot ");
    for (int i = 0; i < 3; i++) {
        paper_text_add(&gp,
                       "%s\"fig06_joints.csv\" using 1:%d with lines lw 2 title \"theta_dot%d\"",
                       i ? ", " : "", 8 + i, i + 1);
    }
    paper_text_add(&gp, "\nset ylabel \"platform yaw rate w (rad/s)\"\n"
                        "plot \"fig06_joints.csv\" using 1:11 with lines lw 2 title \"w\"\n"
                        "unset multiplot\n");
    if (paper_plot_render(run->dir, "fig06_joints", 1000, 760, &gp) != 0) {
        return -1;
    }
    sentence.n = 0;
    paper_text_add(&sentence,
                   "The casters swivel at most %.3f deg away from 90 deg and end at (%.3f, %.3f, "
                   "%.3f) deg, changing by at most %.2g deg after t = 10 s; the wheels turn "
                   "through (%.1f, %.1f, %.1f) rad, wheel rates peak at %.3f rad/s and the yaw "
                   "rate at %.5f rad/s.",
                   swivel, (double)last->phi_rad[0] * RAD_TO_DEG,
                   (double)last->phi_rad[1] * RAD_TO_DEG, (double)last->phi_rad[2] * RAD_TO_DEG,
                   late_change, last->theta_rad[0], last->theta_rad[1], last->theta_rad[2],
                   rate_peak, w_peak);
    index_entry(run, "fig06_joints", "fig06_joints", "Fig. 6: joint angles and rates", &sentence);
    return 0;
}

/* Figs. 7-9: kinetic energy and operational forces with and without wheel dynamics. */
static int fig_energy_forces(struct paper_run *run, const struct paper_track *c)
{
    struct history full = {0}, plat = {0};
    int rc = -1;
    if (history_fill(&run->full, c, &full) != 0 || history_fill(&run->platform, c, &plat) != 0) {
        goto out;
    }
    FILE *f = paper_plot_open(run->dir, "fig07_kinetic_energy.csv");
    if (f == NULL) {
        goto out;
    }
    fputs("t_s,ke_full_j,ke_platform_j\n", f);
    double ke_peak_full = 0.0, ke_peak_plat = 0.0, min_ratio = 1e300;
    size_t moving = 0, above = 0;
    for (size_t k = 0; k < c->n; k++) {
        fprintf(f, "%.4f,%.8g,%.8g\n", c->s[k].t_s, (double)full.ke[k], (double)plat.ke[k]);
        ke_peak_full = fmax(ke_peak_full, (double)full.ke[k]);
        ke_peak_plat = fmax(ke_peak_plat, (double)plat.ke[k]);
        if (plat.ke[k] > 1e-9f) {
            moving++;
            above += full.ke[k] > plat.ke[k];
            min_ratio = fmin(min_ratio, (double)full.ke[k] / (double)plat.ke[k]);
        }
    }
    if (paper_plot_close(f, run->dir, "fig07_kinetic_energy.csv") != 0) {
        goto out;
    }
    struct paper_text gp = {.n = 0};
    paper_text_add(&gp, "set title \"Fig. 7: kinetic energy along the circle\"\n"
                        "set xlabel \"t (s)\"\nset ylabel \"kinetic energy (J)\"\n"
                        "plot \"fig07_kinetic_energy.csv\" using 1:2 with lines lw 2 title \"with "
                        "wheel dynamics\", \"\" using 1:3 with lines lw 2 dt 2 title \"without "
                        "wheel dynamics\"\n");
    if (paper_plot_render(run->dir, "fig07_kinetic_energy", body_width, body_height, &gp) != 0) {
        goto out;
    }
    struct paper_text sentence = {.n = 0};
    paper_text_add(&sentence,
                   "With wheel dynamics the kinetic energy peaks at %.5f J against %.5f J "
                   "without (ratio %.4f); it is the larger at %zu of the %zu samples in motion, "
                   "by a factor of at least %.4f.",
                   ke_peak_full, ke_peak_plat, ke_peak_full / ke_peak_plat, above, moving,
                   min_ratio);
    index_entry(run, "fig07_kinetic_energy", "fig07_kinetic_energy", "Fig. 7: kinetic energy",
                &sentence);

    f = paper_plot_open(run->dir, "fig08_forces.csv");
    if (f == NULL) {
        goto out;
    }
    fputs("t_s,fx_full_n,fy_full_n,mz_full_nm,fx_platform_n,fy_platform_n,mz_platform_nm\n", f);
    for (size_t k = 0; k < c->n; k++) {
        fprintf(f, "%.4f,%.8g,%.8g,%.8g,%.8g,%.8g,%.8g\n", c->s[k].t_s, (double)full.t[k][0],
                (double)full.t[k][1], (double)full.t[k][2], (double)plat.t[k][0],
                (double)plat.t[k][1], (double)plat.t[k][2]);
    }
    if (paper_plot_close(f, run->dir, "fig08_forces.csv") != 0) {
        goto out;
    }
    gp.n = 0;
    paper_text_add(&gp, "set multiplot layout 1,2 title \"Fig. 8: x and y operational forces "
                        "along the circle\"\nset xlabel \"t (s)\"\nset ylabel \"force (N)\"\n"
                        "set title \"(a) with wheel dynamics\"\n"
                        "plot \"fig08_forces.csv\" using 1:2 with lines lw 2 title \"Fx\", \"\" "
                        "using 1:3 with lines lw 2 title \"Fy\"\n"
                        "set title \"(b) without wheel dynamics\"\n"
                        "plot \"fig08_forces.csv\" using 1:5 with lines lw 2 title \"Fx\", \"\" "
                        "using 1:6 with lines lw 2 title \"Fy\"\nunset multiplot\n");
    if (paper_plot_render(run->dir, "fig08_forces", 1100, 480, &gp) != 0) {
        goto out;
    }
    sentence.n = 0;
    paper_text_add(&sentence,
                   "Peak |Fx| is %.5f N with wheel dynamics and %.5f N without; peak |Fy| "
                   "%.5f N and %.5f N.",
                   peak_abs(full.t, c->n, 0, NULL), peak_abs(plat.t, c->n, 0, NULL),
                   peak_abs(full.t, c->n, 1, NULL), peak_abs(plat.t, c->n, 1, NULL));
    index_entry(run, "fig08_forces", "fig08_forces", "Fig. 8: x and y operational forces",
                &sentence);

    gp.n = 0;
    paper_text_add(&gp, "set title \"Fig. 9: operational moment along the circle\"\n"
                        "set xlabel \"t (s)\"\nset ylabel \"moment Mz (N m)\"\n"
                        "plot \"fig08_forces.csv\" using 1:4 with lines lw 2 title \"with wheel "
                        "dynamics\", \"\" using 1:7 with lines lw 2 dt 2 title \"without wheel "
                        "dynamics\"\n");
    if (paper_plot_render(run->dir, "fig09_moment", body_width, body_height, &gp) != 0) {
        goto out;
    }
    sentence.n = 0;
    paper_text_add(&sentence,
                   "Peak |Mz| is %.6f N m with wheel dynamics and %.6f N m without (ratio "
                   "%.3f).",
                   peak_abs(full.t, c->n, 2, NULL), peak_abs(plat.t, c->n, 2, NULL),
                   peak_abs(full.t, c->n, 2, NULL) / peak_abs(plat.t, c->n, 2, NULL));
    index_entry(run, "fig09_moment", "fig08_forces", "Fig. 9: operational moment", &sentence);
    rc = 0;
out:
    history_free(&full);
    history_free(&plat);
    return rc;
}

/* Figs. 10-15: operational forces for a sweep of wheel masses. */
static int fig_sweep(struct paper_run *run, const struct paper_track *track, int first_fig,
                     const char *path_name, double platform_kg, const double *kg, size_t n)
{
    struct history h[MAX_SWEEP];
    memset(h, 0, sizeof(h));
    int rc = -1;
    double effect[3] = {0, 0, 0}, peak_lo[3] = {0, 0, 0}, peak_hi[3] = {0, 0, 0};
    for (size_t m = 0; m < n; m++) {
        struct robot_params p;
        paper_sweep_robot(&run->params.robot, platform_kg, kg[m], &p);
        struct robot_model model;
        if (robot_model_init(&model, &p, true) != ROBOT_PARAMS_OK) {
            cli_error("paper: the sweep robot with %g kg of wheels does not check", kg[m]);
            goto out;
        }
        if (history_fill(&model, track, &h[m]) != 0) {
            goto out;
        }
    }
    static const char *const axis_name[3] = {"x", "y", "yaw"};
    static const char *const axis_label[3] = {"force Fx (N)", "force Fy (N)", "moment Mz (N m)"};
    static const char *const axis_col[3] = {"fx_n", "fy_n", "mz_nm"};
    for (int a = 0; a < 3; a++) {
        effect[a] = paper_effect(h[0].t, h[n - 1].t, track->n, a);
        peak_lo[a] = peak_abs(h[0].t, track->n, a, NULL);
        peak_hi[a] = peak_abs(h[n - 1].t, track->n, a, NULL);
    }
    for (int a = 0; a < 3; a++) {
        char name[64];
        snprintf(name, sizeof(name), "fig%02d_%s_%s", first_fig + a, path_name, axis_col[a]);
        char csv[80];
        snprintf(csv, sizeof(csv), "%s.csv", name);
        FILE *f = paper_plot_open(run->dir, csv);
        if (f == NULL) {
            goto out;
        }
        fputs("t_s", f);
        for (size_t m = 0; m < n; m++) {
            fprintf(f, ",%s_wheels_%gkg", axis_col[a], kg[m]);
        }
        fputc('\n', f);
        for (size_t k = 0; k < track->n; k++) {
            fprintf(f, "%.4f", track->s[k].t_s);
            for (size_t m = 0; m < n; m++) {
                fprintf(f, ",%.8g", (double)h[m].t[k][a]);
            }
            fputc('\n', f);
        }
        if (paper_plot_close(f, run->dir, csv) != 0) {
            goto out;
        }
        struct paper_text gp = {.n = 0};
        paper_text_add(&gp,
                       "set title \"Fig. %d: %s operational %s along the %s, platform %g kg\"\n"
                       "set xlabel \"t (s)\"\nset ylabel \"%s\"\nset key outside right\nplot ",
                       first_fig + a, axis_name[a], a == 2 ? "moment" : "force", path_name,
                       platform_kg, axis_label[a]);
        for (size_t m = 0; m < n; m++) {
            paper_text_add(&gp, "%s\"%s\" using 1:%zu with lines lw 2 title \"wheels %g kg\"",
                           m ? ", " : "", csv, m + 2, kg[m]);
        }
        paper_text_add(&gp, "\n");
        if (paper_plot_render(run->dir, name, body_width, body_height, &gp) != 0) {
            goto out;
        }
        struct paper_text sentence = {.n = 0};
        paper_text_add(&sentence,
                       "From %g to %g kg of wheels (platform %g kg) the %s %s changes by %.2f %% "
                       "of its rms at %g kg (rms of the difference), its peak from %.5g to "
                       "%.5g %s.",
                       kg[0], kg[n - 1], platform_kg, axis_name[a], a == 2 ? "moment" : "force",
                       100.0 * effect[a], kg[0], peak_lo[a], peak_hi[a], a == 2 ? "N m" : "N");
        if (a == 2) {
            paper_text_add(&sentence,
                           " Relative to x, the y force changes %.2f times and the moment "
                           "%.2f times as much.",
                           effect[1] / effect[0], effect[2] / effect[0]);
        }
        char title[128];
        snprintf(title, sizeof(title), "Fig. %d: %s %s, %s, wheel-mass sweep", first_fig + a,
                 axis_name[a], a == 2 ? "moment" : "force", path_name);
        index_entry(run, name, name, title, &sentence);
    }
    rc = 0;
out:
    for (size_t m = 0; m < n; m++) {
        history_free(&h[m]);
    }
    return rc;
}

/* The robot's outline at steering angles phi (body frame, m) as line segments for gnuplot. */
static void write_configuration(FILE *f, const struct robot_model *m, const float phi_deg[3])
{
    fputs("x_m,y_m\n", f);
    for (int i = 0; i <= 3; i++) {
        fprintf(f, "%.5f,%.5f\n", (double)m->anchor_x_m[i % 3], (double)m->anchor_y_m[i % 3]);
    }
    for (int i = 0; i < 3; i++) {
        const double p = (double)phi_deg[i] * DEG_TO_RAD;
        const double ex = cos(p), ey = -sin(p);
        const double ox = (double)m->anchor_x_m[i] + (double)m->d_m * ex;
        const double oy = (double)m->anchor_y_m[i] + (double)m->d_m * ey;
        const double r = (double)m->r_m;
        /* The offset link, then the wheel as a segment along its rolling direction. */
        fprintf(f, "\n\n%.5f,%.5f\n%.5f,%.5f\n", (double)m->anchor_x_m[i], (double)m->anchor_y_m[i],
                ox, oy);
        fprintf(f, "\n\n%.5f,%.5f\n%.5f,%.5f\n", ox - r * ex, oy - r * ey, ox + r * ex,
                oy + r * ey);
    }
}

/* Figs. 16-19: impulse curves. */
static int fig_impulse(struct paper_run *run, int fig, const float phi_deg[3], double *spread_out)
{
    double with[PAPER_NANGLE], without[PAPER_NANGLE];
    if (!paper_impulse_curve(&run->full, phi_deg, 0.8f, 1.0f, with) ||
        !paper_impulse_curve(&run->platform, phi_deg, 0.8f, 1.0f, without)) {
        cli_error("paper: inertia not invertible at steering (%g, %g, %g) deg", (double)phi_deg[0],
                  (double)phi_deg[1], (double)phi_deg[2]);
        return -1;
    }
    char name[64], csv[80], cfg[80];
    snprintf(name, sizeof(name), "fig%02d_impulse_%g_%g_%g", fig, (double)phi_deg[0],
             (double)phi_deg[1], (double)phi_deg[2]);
    snprintf(csv, sizeof(csv), "%s.csv", name);
    snprintf(cfg, sizeof(cfg), "%s_robot.csv", name);
    FILE *f = paper_plot_open(run->dir, csv);
    if (f == NULL) {
        return -1;
    }
    fputs("angle_deg,impulse_full_ns,impulse_platform_ns\n", f);
    for (int k = 0; k <= PAPER_NANGLE; k++) {
        fprintf(f, "%d,%.8g,%.8g\n", k, with[k % PAPER_NANGLE], without[k % PAPER_NANGLE]);
    }
    if (paper_plot_close(f, run->dir, csv) != 0) {
        return -1;
    }
    f = paper_plot_open(run->dir, cfg);
    if (f == NULL) {
        return -1;
    }
    write_configuration(f, &run->full, phi_deg);
    if (paper_plot_close(f, run->dir, cfg) != 0) {
        return -1;
    }
    struct paper_text gp = {.n = 0};
    paper_text_add(
        &gp,
        "set multiplot layout 1,2 title \"Fig. %d: steering angle (%g, %g, %g) deg, "
        "e = 0.8, 1 m/s\"\n"
        "set title \"(a) impulse |F| (N s) against the normal's direction\"\n"
        "set polar\nset angles degrees\nset size square\nunset xtics\nunset ytics\n"
        "set grid polar 30\nset border 0\nset rtics axis\nset rrange [0:*]\n"
        "set key below\n"
        "plot \"%s\" using 1:2 with lines lw 2 title \"with wheel dynamics\", \"\" "
        "using 1:3 with lines lw 2 dt 2 title \"without wheel dynamics\"\n"
        "unset polar\nset grid\nset border\nset xtics\nset ytics\nunset rtics\n"
        "set size ratio -1\nunset key\n"
        "set title \"(b) the robot: platform and steering axes (grey),\\noffset links d (red), "
        "wheels along their rolling direction (black)\"\n"
        "set xlabel \"x (m, body frame)\"\nset ylabel \"y (m)\"\n"
        "set offsets graph 0.15, graph 0.15, graph 0.15, graph 0.15\n"
        "# several data blocks: every one of them starts with a data line\n"
        "set datafile nocolumnheaders\n"
        "plot \"%s\" index 0 using 1:2 with linespoints lc rgb \"gray50\" pt 7, "
        "\"\" index 2:6:2 using 1:2 with lines lw 7 lc rgb \"black\", \"\" index "
        "1:5:2 using 1:2 with lines lw 2 lc rgb \"red\"\n"
        "unset multiplot\n",
        fig, (double)phi_deg[0], (double)phi_deg[1], (double)phi_deg[2], csv, cfg);
    if (paper_plot_render(run->dir, name, 1100, 520, &gp) != 0) {
        return -1;
    }
    size_t lo, hi, plo, phi;
    const double spread = paper_spread(with, PAPER_NANGLE, &lo, &hi);
    const double pspread = paper_spread(without, PAPER_NANGLE, &plo, &phi);
    struct paper_text sentence = {.n = 0};
    paper_text_add(&sentence,
                   "With wheel dynamics the impulse ranges from %.5f N s (normal at %zu deg) "
                   "to %.5f N s (at %zu deg), max/min - 1 = %.3g %%; without, it is %.5f N s in "
                   "every direction (max/min - 1 = %.2g %%).",
                   with[lo], lo, with[hi], hi, 100.0 * spread, without[plo], 100.0 * pspread);
    char title[128];
    snprintf(title, sizeof(title), "Fig. %d: impulse, steering (%g, %g, %g) deg", fig,
             (double)phi_deg[0], (double)phi_deg[1], (double)phi_deg[2]);
    index_entry(run, name, name, title, &sentence);
    if (spread_out != NULL) {
        *spread_out = spread;
    }
    return 0;
}

/* Slice maps over (phi1, phi2) at phi3 = 90 deg and statistics over the whole torus. */
static int fig_maps(struct paper_run *run)
{
    const int step = run->res->slice_step;
    const double phi3_deg = 90.0;
    FILE *f = paper_plot_open(run->dir, "fig20_noc_map.csv");
    FILE *g = f != NULL ? paper_plot_open(run->dir, "fig21_actuation_map.csv") : NULL;
    if (g == NULL) {
        if (f != NULL) {
            fclose(f);
        }
        return -1;
    }
    fputs("phi1_deg,phi2_deg,log10_rcond_noc,log10_rcond_operational\n", f);
    fputs("phi1_deg,phi2_deg,sigma_min_three,sigma_min_four\n", g);
    double slice_noc_min = 1.0, slice_sigma3_max = 0.0, slice_sigma4_max = 0.0;
    int sign_rows = 0;
    for (int i = 0; i <= 360; i += step) {
        double prev_det = 0.0;
        bool changed = false;
        for (int j = 0; j <= 360; j += step) {
            const double phi[3] = {i * DEG_TO_RAD, j * DEG_TO_RAD, phi3_deg * DEG_TO_RAD};
            double det;
            const double noc = paper_noc_rcond(&run->full, phi, &det);
            const double ops = paper_operational_rcond(&run->full, phi);
            const double s3 = paper_sigma_three(&run->full, phi);
            const double s4 = paper_sigma_four(&run->full, phi);
            fprintf(f, "%d,%d,%.5f,%.5f\n", i, j, log10(fmax(noc, 1e-9)), log10(ops));
            fprintf(g, "%d,%d,%.6g,%.6g\n", i, j, s3, s4);
            slice_noc_min = fmin(slice_noc_min, noc);
            slice_sigma3_max = fmax(slice_sigma3_max, s3);
            slice_sigma4_max = fmax(slice_sigma4_max, s4);
            changed = changed || (j > 0 && (det < 0.0) != (prev_det < 0.0));
            prev_det = det;
        }
        sign_rows += changed;
        fputc('\n', f);
        fputc('\n', g);
    }
    if (paper_plot_close(f, run->dir, "fig20_noc_map.csv") != 0 ||
        paper_plot_close(g, run->dir, "fig21_actuation_map.csv") != 0) {
        return -1;
    }
    /* The whole torus. */
    const int ts = run->res->torus_step;
    long points = 0, noc_small = 0, three_small = 0, sign_changes = 0;
    double noc_min = 1.0, ops_min = 1.0, ops_max = 0.0, s3_min = 1e300, s4_min = 1e300,
           s4_max = 0.0;
    double noc_at[3] = {0, 0, 0}, s4_at[3] = {0, 0, 0};
    for (int i = 0; i < 360; i += ts) {
        for (int j = 0; j < 360; j += ts) {
            double prev_det = 0.0;
            for (int k = 0; k <= 360; k += ts) {
                const double phi[3] = {i * DEG_TO_RAD, j * DEG_TO_RAD, k * DEG_TO_RAD};
                double det;
                const double noc = paper_noc_rcond(&run->full, phi, &det);
                if (k > 0 && (det < 0.0) != (prev_det < 0.0)) {
                    sign_changes++;
                }
                prev_det = det;
                if (k == 360) {
                    continue;
                }
                points++;
                const double ops = paper_operational_rcond(&run->full, phi);
                const double s3 = paper_sigma_three(&run->full, phi);
                const double s4 = paper_sigma_four(&run->full, phi);
                if (noc < noc_min) {
                    noc_min = noc;
                    noc_at[0] = i, noc_at[1] = j, noc_at[2] = k;
                }
                if (s4 < s4_min) {
                    s4_min = s4;
                    s4_at[0] = i, s4_at[1] = j, s4_at[2] = k;
                }
                ops_min = fmin(ops_min, ops);
                ops_max = fmax(ops_max, ops);
                s3_min = fmin(s3_min, s3);
                s4_max = fmax(s4_max, s4);
                noc_small += noc < 1e-2;
                three_small += s3 < 0.1 * s4;
            }
        }
    }
    struct paper_text gp = {.n = 0};
    paper_text_add(&gp,
                   "set multiplot layout 1,2 title \"Fig. 20: conditioning over the steering "
                   "angles, phi3 = %g deg (log10 of the reciprocal condition number)\"\n"
                   "set xlabel \"phi1 (deg)\"\nset ylabel \"phi2 (deg)\"\nset size square\n"
                   "set xrange [0:360]\nset yrange [0:360]\nset xtics 60\nset ytics 60\n"
                   "set cbrange [-6:0]\nset cblabel \"log10 rcond\"\nset palette "
                   "rgbformulae 30,31,32\nunset key\n"
                   "set title \"(a) NOC (theta1, theta2, phi3): J_p, dark = singular\"\n"
                   "plot \"fig20_noc_map.csv\" using 1:2:3 with image\n"
                   "set title \"(b) operational space: nu -> 9 joint rates\"\n"
                   "plot \"fig20_noc_map.csv\" using 1:2:4 with image\nunset multiplot\n",
                   phi3_deg);
    if (paper_plot_render(run->dir, "fig20_noc_map", 1150, 560, &gp) != 0) {
        return -1;
    }
    char t1[64], t2[64];
    struct paper_text sentence = {.n = 0};
    paper_text_add(&sentence,
                   "On the slice phi3 = %g deg (every %d deg) the reciprocal condition number "
                   "of J_p falls to %s and det J_p changes sign along %d of the %d phi1 rows: "
                   "the NOC model is singular on those curves. Over the whole torus (%ld points, "
                   "every %d deg) det J_p changes sign %ld times along phi3, rcond(J_p) reaches "
                   "%s at (%g, %g, %g) deg and is below 1e-2 at %.1f %% of the points, while "
                   "the operational-space map's rcond stays between %.4f and %.4f.",
                   phi3_deg, step, tiny_text(slice_noc_min, t1, sizeof(t1)), sign_rows,
                   360 / step + 1, points, ts, sign_changes, tiny_text(noc_min, t2, sizeof(t2)),
                   noc_at[0], noc_at[1], noc_at[2], 100.0 * (double)noc_small / (double)points,
                   ops_min, ops_max);
    index_entry(run, "fig20_noc_map", "fig20_noc_map", "Fig. 20: NOC singularity map", &sentence);

    gp.n = 0;
    paper_text_add(
        &gp,
        "set multiplot layout 1,2 title \"Fig. 21: smallest singular value of the "
        "actuation map, phi3 = %g deg\"\n"
        "set xlabel \"phi1 (deg)\"\nset ylabel \"phi2 (deg)\"\nset size square\n"
        "set xrange [0:360]\nset yrange [0:360]\nset xtics 60\nset ytics 60\n"
        "set cbrange [0:%.3f]\nset cblabel \"sigma_min (joint rad per unit of nu)\"\nset palette "
        "rgbformulae 30,31,32\nunset key\n"
        "set title \"(a) three motors (theta1, theta2, phi3)\"\n"
        "plot \"fig21_actuation_map.csv\" using 1:2:3 with image\n"
        "set title \"(b) four motors (drive1, steer1, drive2, steer2)\"\n"
        "plot \"fig21_actuation_map.csv\" using 1:2:4 with image\nunset multiplot\n",
        phi3_deg, fmax(slice_sigma3_max, slice_sigma4_max));
    if (paper_plot_render(run->dir, "fig21_actuation_map", 1150, 560, &gp) != 0) {
        return -1;
    }
    sentence.n = 0;
    paper_text_add(&sentence,
                   "Over the torus grid the four-motor map's smallest singular value stays "
                   "between %.4f (at (%g, %g, %g) deg) and %.4f; the three-motor map's falls to "
                   "%s and is below a tenth of the four-motor value at %.1f %% of the points.",
                   s4_min, s4_at[0], s4_at[1], s4_at[2], s4_max, tiny_text(s3_min, t1, sizeof(t1)),
                   100.0 * (double)three_small / (double)points);
    index_entry(run, "fig21_actuation_map", "fig21_actuation_map",
                "Fig. 21: actuation map, three against four motors", &sentence);
    return 0;
}

/* Fig. 22: closed-loop tracking error of the full and platform-only controllers. */
static int fig_closed_loop(struct paper_run *run)
{
    const size_t n = run->res->n_loop;
    struct paper_loop_result res[2 * MAX_SWEEP];
    if (paper_closed_loop(&run->params, TRAJECTORY_ELLIPSE, run->res->loop_kg, n, run->jobs, res) !=
        0) {
        cli_error("paper: a closed-loop run could not be started");
        return -1;
    }
    FILE *f = paper_plot_open(run->dir, "fig22_closed_loop.csv");
    if (f == NULL) {
        return -1;
    }
    fputs("wheels_total_kg,rms_full_mm,rms_platform_mm,max_full_mm,max_platform_mm\n", f);
    for (size_t m = 0; m < n; m++) {
        fprintf(f, "%g,%.5f,%.5f,%.5f,%.5f\n", run->res->loop_kg[m], res[2 * m].rms_pos_mm,
                res[2 * m + 1].rms_pos_mm, res[2 * m].max_pos_mm, res[2 * m + 1].max_pos_mm);
        if (!res[2 * m].ok || !res[2 * m + 1].ok) {
            fclose(f);
            cli_error("paper: the closed loop with %g kg of wheels did not finish",
                      run->res->loop_kg[m]);
            return -1;
        }
    }
    if (paper_plot_close(f, run->dir, "fig22_closed_loop.csv") != 0) {
        return -1;
    }
    struct paper_text gp = {.n = 0};
    paper_text_add(&gp,
                   "set title \"Fig. 22: closed loop on the ellipse (1 kHz), platform "
                   "%g kg\"\nset xlabel \"three wheels in all (kg)\"\n"
                   "set ylabel \"position error (mm)\"\nset key left top\nset logscale y\n"
                   "plot \"fig22_closed_loop.csv\" using 1:2 with linespoints lw 2 title "
                   "\"rms, full model\", \"\" using 1:3 with linespoints lw 2 title \"rms, "
                   "platform-only model\", \"\" using 1:4 with linespoints dt 2 title \"max, "
                   "full model\", \"\" using 1:5 with linespoints dt 2 title \"max, "
                   "platform-only model\"\n",
                   (double)run->params.robot.m_platform_kg);
    if (paper_plot_render(run->dir, "fig22_closed_loop", body_width, body_height, &gp) != 0) {
        return -1;
    }
    const size_t last = n - 1;
    struct paper_text sentence = {.n = 0};
    paper_text_add(&sentence,
                   "With %g kg of wheels the platform-only controller tracks the ellipse with "
                   "%.4f mm rms (max %.4f mm) against %.4f mm (max %.4f mm) for the full model, "
                   "%.2f times the error; with %g kg the two give %.4f and %.4f mm rms.",
                   run->res->loop_kg[last], res[2 * last + 1].rms_pos_mm,
                   res[2 * last + 1].max_pos_mm, res[2 * last].rms_pos_mm, res[2 * last].max_pos_mm,
                   res[2 * last + 1].rms_pos_mm / res[2 * last].rms_pos_mm, run->res->loop_kg[0],
                   res[1].rms_pos_mm, res[0].rms_pos_mm);
    index_entry(run, "fig22_closed_loop", "fig22_closed_loop",
                "Fig. 22: closed loop, full against platform-only", &sentence);
    return 0;
}

static int make_dir(const char *dir)
{
    if (mkdir(dir, 0755) == 0 || errno == EEXIST) {
        struct stat st;
        if (stat(dir, &st) == 0 && S_ISDIR(st.st_mode)) {
            return 0;
        }
    }
    cli_error("paper: cannot create the folder '%.200s': %s", dir,
              errno == EEXIST ? "a file has that name" : strerror(errno));
    return -1;
}

static int generate(struct paper_run *run)
{
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    struct paper_track circle, ellipse;
    if (paper_track_build(&run->full, TRAJECTORY_CIRCLE, 0.0f, run->res->dt_s, run->res->substeps,
                          &circle) != 0) {
        cli_error("paper: out of memory");
        return -1;
    }
    if (paper_track_build(&run->full, TRAJECTORY_ELLIPSE, 0.0f, run->res->dt_s, run->res->substeps,
                          &ellipse) != 0) {
        paper_track_free(&circle);
        cli_error("paper: out of memory");
        return -1;
    }
    static const float impulse_phi[4][3] = {{0, 0, 0}, {45, 45, 45}, {240, 120, 0}, {60, 135, 315}};
    static const int impulse_fig[4] = {16, 17, 18, 19};
    int rc = fig_circle_motion(run, &circle);
    rc = rc != 0 ? rc : fig_energy_forces(run, &circle);
    rc = rc != 0
             ? rc
             : fig_sweep(run, &circle, 10, "circle", 5.0, run->res->circle_kg, run->res->n_circle);
    rc = rc != 0 ? rc
                 : fig_sweep(run, &ellipse, 13, "ellipse", 20.0, run->res->ellipse_kg,
                             run->res->n_ellipse);
    for (int c = 0; c < 4 && rc == 0; c++) {
        rc = fig_impulse(run, impulse_fig[c], impulse_phi[c], NULL);
    }
    rc = rc != 0 ? rc : fig_maps(run);
    rc = rc != 0 ? rc : fig_closed_loop(run);
    paper_track_free(&circle);
    paper_track_free(&ellipse);
    if (rc != 0) {
        return rc;
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    const double seconds =
        (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
    FILE *f = paper_plot_open(run->dir, "index.md");
    if (f == NULL) {
        return -1;
    }
    fprintf(f,
            "# The paper's section 5, regenerated\n\n"
            "Written by `omnicaster paper --out %s --resolution %s%s%s` in %.1f s "
            "(%d parallel runs). Robot: %s; the sweeps replace its platform and wheel masses "
            "as the paper does. Every number below was measured from this run's data; "
            "docs/paper.md says how each figure is computed.\n\n",
            run->dir, run->resolution_name, run->params_path != NULL ? " --params " : "",
            run->params_path != NULL ? run->params_path : "", seconds, run->jobs,
            run->params_path != NULL ? run->params_path : "the SPEC section 3 defaults");
    if (run->index.truncated) {
        fclose(f);
        cli_error("paper: index.md is too long");
        return -1;
    }
    fputs(run->index.s, f);
    if (paper_plot_close(f, run->dir, "index.md") != 0) {
        return -1;
    }
    printf("paper: %s/index.md and %d figures in %.1f s\n", run->dir, run->figures, seconds);
    return 0;
}

int cmd_paper(int argc, char **argv)
{
    static struct paper_run run; /* the index text is large */
    memset(&run, 0, sizeof(run));
    run.res = &full_resolution;
    run.resolution_name = "full";
    const long cpus = sysconf(_SC_NPROCESSORS_ONLN);
    run.jobs = cpus > 0 ? (int)(cpus < 16 ? cpus : 16) : 1;
    for (int i = 0; i < argc; i++) {
        const char *opt = argv[i];
        const char *val = i + 1 < argc ? argv[i + 1] : NULL;
        if (val == NULL) {
            cli_error("paper: option '%.64s' needs a value", opt);
            return CLI_BAD_INPUT;
        }
        i++;
        if (strcmp(opt, "--out") == 0) {
            run.dir = val;
        } else if (strcmp(opt, "--params") == 0) {
            run.params_path = val;
        } else if (strcmp(opt, "--resolution") == 0) {
            if (strcmp(val, "full") == 0) {
                run.res = &full_resolution;
            } else if (strcmp(val, "quick") == 0) {
                run.res = &quick_resolution;
            } else {
                cli_error("paper: --resolution takes full or quick, not '%.32s'", val);
                return CLI_BAD_INPUT;
            }
            run.resolution_name = val;
        } else if (strcmp(opt, "--jobs") == 0) {
            float jobs;
            if (!cli_parse_number(val, &jobs) || jobs < 1.0f || jobs > 16.0f ||
                jobs != (float)(int)jobs) {
                cli_error("paper: --jobs takes a whole number from 1 to 16: '%.32s'", val);
                return CLI_BAD_INPUT;
            }
            run.jobs = (int)jobs;
        } else {
            cli_error("paper: unknown option '%.64s' (omnicaster paper --help)", opt);
            return CLI_BAD_INPUT;
        }
    }
    if (run.dir == NULL || run.dir[0] == '\0') {
        cli_error("paper: --out DIR is required");
        return CLI_BAD_INPUT;
    }
    if (!cli_load_model(run.params_path, true, &run.params, &run.full)) {
        return CLI_BAD_INPUT;
    }
    if (robot_model_init(&run.platform, &run.params.robot, false) != ROBOT_PARAMS_OK) {
        cli_error("paper: parameters rejected");
        return CLI_BAD_INPUT;
    }
    if (make_dir(run.dir) != 0) {
        return CLI_BAD_INPUT;
    }
    return generate(&run) == 0 ? CLI_OK : CLI_BAD_INPUT;
}

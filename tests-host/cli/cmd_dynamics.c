/*
 * omnicaster dynamics: stdin rows phi1,phi2,phi3,vx,vy,w,dvx,dvy,dw; stdout
 * I_uu, h, T, the nine joint rates and the four driven joint torques, all from
 * the same float code as the firmware.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>

#include "cli.h"
#include "distribution.h"
#include "dynamics.h"
#include "kinematics.h"
#include "textio.h"

#define NIN 9

static const char *const in_columns[NIN] = {"phi1", "phi2", "phi3", "vx", "vy",
                                            "w",    "dvx",  "dvy",  "dw"};

static const char out_header[] = /* NOUT columns */
    "I11,I12,I13,I21,I22,I23,I31,I32,I33,h1,h2,h3,T1,T2,T3,"
    "eta_dot1,theta_dot1,phi_dot1,eta_dot2,theta_dot2,phi_dot2,eta_dot3,theta_dot3,phi_dot3,"
    "tau_drive1,tau_steer1,tau_drive2,tau_steer2";

static bool check_header(char *line, long line_no)
{
    char *fields[NIN];
    const size_t n = textio_split(line, ',', fields, NIN);
    if (n != NIN) {
        cli_error("<stdin>:%ld: header must be %d columns: phi1,phi2,phi3,vx,vy,w,dvx,dvy,dw",
                  line_no, NIN);
        return false;
    }
    for (size_t i = 0; i < NIN; i++) {
        if (strcmp(textio_trim(fields[i]), in_columns[i]) != 0) {
            cli_error("<stdin>:%ld: header column %zu is '%.32s', expected '%s'", line_no, i + 1,
                      fields[i], in_columns[i]);
            return false;
        }
    }
    return true;
}

/*
 * The inputs the tool takes (README.md): angles within fmath_sincosf()'s
 * accurate domain, speeds and accelerations a hundred times beyond any the
 * robot reaches. Inside them every output of a robot file's parameters is
 * finite; each row is checked for that as well (a separate test).
 */
static const float in_max[NIN] = {1e5f, 1e5f, 1e5f, 100.0f, 100.0f, 100.0f, 1e4f, 1e4f, 1e4f};

#define NOUT 28

/* The output columns of one row, in out_header's order. */
static void evaluate_row(const struct robot_model *model, const float in[NIN], float out[NOUT])
{
    struct kin_trig trig;
    float rates[ROBOT_NCHAIN][3];
    struct dyn_terms terms;
    float t[3];
    struct distribution_map map;
    float tau[DISTRIBUTION_NMOTOR] = {0.0f, 0.0f, 0.0f, 0.0f};
    const float *nu = &in[3];
    const float *nu_dot = &in[6];

    kin_trig_from_phi(&trig, in);
    struct kin_jacobians jac;
    kin_jacobians_build(model, &trig, &jac);
    kin_inverse(model, &trig, nu, rates);
    dyn_evaluate(model, &jac, nu, rates, &terms);
    dyn_force(&terms, nu_dot, t);
    if (distribution_build(&jac, &map)) {
        distribution_apply(&map, t, 0.0f, tau);
    }
    int n = 0;
    for (int a = 0; a < 3; a++) {
        for (int b = 0; b < 3; b++) {
            out[n++] = terms.i_uu[a][b];
        }
    }
    for (int a = 0; a < 3; a++) {
        out[n++] = terms.h[a];
    }
    for (int a = 0; a < 3; a++) {
        out[n++] = t[a];
    }
    for (int i = 0; i < ROBOT_NCHAIN; i++) {
        for (int j = 0; j < 3; j++) {
            out[n++] = rates[i][j];
        }
    }
    for (int m = 0; m < DISTRIBUTION_NMOTOR; m++) {
        out[n++] = tau[m];
    }
}

/* The name of output column @p k (out_header's k-th field) into @p name. */
static void out_column(size_t k, char *name, size_t size)
{
    const char *c = out_header;
    for (size_t i = 0; i < k; i++) {
        c = strchr(c, ',') + 1;
    }
    const char *end = strchr(c, ',');
    const size_t len = end != NULL ? (size_t)(end - c) : strlen(c);
    snprintf(name, size, "%.*s", (int)len, c);
}

/* One CSV row: 9 significant digits round-trip a float; -0 prints as 0. */
static void print_row(const float out[NOUT])
{
    for (size_t k = 0; k < NOUT; k++) {
        printf("%.9g%c", (double)(out[k] + 0.0f), k + 1 < NOUT ? ',' : '\n');
    }
}

int cmd_dynamics(int argc, char **argv)
{
    const char *params_path = NULL;
    bool wheel_dynamics = true;
    for (int i = 0; i < argc; i++) {
        if (strcmp(argv[i], "--params") == 0 && i + 1 < argc) {
            params_path = argv[++i];
        } else if (strcmp(argv[i], "--model") == 0 && i + 1 < argc) {
            if (!cli_parse_model(argv[++i], &wheel_dynamics)) {
                cli_error("dynamics: --model takes full or platform, not '%.32s'", argv[i]);
                return CLI_BAD_INPUT;
            }
        } else {
            cli_error("dynamics: unknown or incomplete option '%.64s' (omnicaster dynamics --help)",
                      argv[i]);
            return CLI_BAD_INPUT;
        }
    }
    struct params_set params;
    struct robot_model model;
    if (!cli_load_model(params_path, wheel_dynamics, &params, &model)) {
        return CLI_BAD_INPUT;
    }

    /* Into a pipe or a terminal each row goes out as it is made, so the tool
     * streams; into a file stdio's buffering stands. */
    struct stat out_stat;
    const bool stream = fstat(fileno(stdout), &out_stat) != 0 || !S_ISREG(out_stat.st_mode);
    char buf[TEXTIO_LINE_MAX];
    long line_no = 0;
    bool have_header = false;
    for (;;) {
        const enum textio_status st = textio_read_line(stdin, buf, &line_no);
        if (st == TEXTIO_EOF) {
            break;
        }
        if (st != TEXTIO_LINE) {
            cli_error("<stdin>:%ld: %s", line_no,
                      st == TEXTIO_TOO_LONG ? "line too long"
                      : st == TEXTIO_NUL    ? "NUL byte in line"
                                            : "read error");
            return CLI_BAD_INPUT;
        }
        if (*textio_trim(buf) == '\0') {
            continue; /* blank lines carry nothing */
        }
        if (!have_header) {
            if (!check_header(buf, line_no)) {
                return CLI_BAD_INPUT;
            }
            have_header = true;
            puts(out_header);
            if (stream) {
                fflush(stdout);
            }
            continue;
        }
        char *fields[NIN];
        float in[NIN];
        const size_t n = textio_split(buf, ',', fields, NIN);
        if (n != NIN) {
            cli_error("<stdin>:%ld: expected %d columns, got %s%zu", line_no, NIN,
                      n > NIN ? "more than " : "", n > NIN ? (size_t)NIN : n);
            return CLI_BAD_INPUT;
        }
        for (size_t k = 0; k < NIN; k++) {
            if (!textio_parse_float(fields[k], &in[k])) {
                cli_error("<stdin>:%ld: column %zu (%s): not a finite number: '%.32s'", line_no,
                          k + 1, in_columns[k], textio_trim(fields[k]));
                return CLI_BAD_INPUT;
            }
            if (!(in[k] >= -in_max[k] && in[k] <= in_max[k])) {
                cli_error("<stdin>:%ld: column %zu (%s): %g is outside [-%g, %g]", line_no, k + 1,
                          in_columns[k], (double)in[k], (double)in_max[k], (double)in_max[k]);
                return CLI_BAD_INPUT;
            }
        }
        float out[NOUT];
        evaluate_row(&model, in, out);
        for (size_t k = 0; k < NOUT; k++) {
            if (!isfinite(out[k])) {
                char name[16];
                out_column(k, name, sizeof(name));
                cli_error("<stdin>:%ld: %s is not finite (%g) for this state and robot", line_no,
                          name, (double)out[k]);
                return CLI_BAD_INPUT;
            }
        }
        print_row(out);
        if (stream) {
            fflush(stdout);
        }
    }
    if (!have_header) {
        cli_error("<stdin>:%ld: no header line (expected phi1,phi2,phi3,vx,vy,w,dvx,dvy,dw)",
                  line_no + 1);
        return CLI_BAD_INPUT;
    }
    return fflush(stdout) == 0 ? CLI_OK : CLI_BAD_INPUT;
}

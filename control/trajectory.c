#include "trajectory.h"

#include "fmath.h"

#define TWO_PI_F 6.28318530718f

void trajectory_paper(struct trajectory_path *path, enum trajectory_kind kind, const float start[3])
{
    path->kind = kind;
    if (kind == TRAJECTORY_CIRCLE) {
        path->semi_x_m = 5.0f;
        path->semi_y_m = 5.0f;
        path->period_s = 60.0f;
    } else {
        path->semi_x_m = 3.0f;
        path->semi_y_m = 1.0f;
        path->period_s = 30.0f;
    }
    for (int a = 0; a < 3; a++) {
        path->start[a] = start[a];
    }
    trajectory_prepare(path);
}

void trajectory_prepare(struct trajectory_path *path)
{
    float s, c;
    fmath_sincosf_near(path->start[2], &s, &c);
    trajectory_prepare_sincos(path, s, c);
}

void trajectory_prepare_sincos(struct trajectory_path *path, float start_sin, float start_cos)
{
    path->start_sin = start_sin;
    path->start_cos = start_cos;
    /* The path's axes in the world: A along the start heading, B across it. */
    path->axis_a_m[0] = path->semi_x_m * start_cos;
    path->axis_a_m[1] = path->semi_x_m * start_sin;
    path->axis_b_m[0] = -path->semi_y_m * start_sin;
    path->axis_b_m[1] = path->semi_y_m * start_cos;
}

void trajectory_eval(const struct trajectory_path *path, float tau_s,
                     struct trajectory_point *point)
{
    const float period = path->period_s;
    const float u = fmath_clampf(tau_s / period, 0.0f, 1.0f);
    const float u2 = u * u;
    const float u3 = u2 * u;
    /* The quintic of eq. (61): rest to rest, s from 0 to 2 pi. */
    const float s = TWO_PI_F * u3 * (10.0f - 15.0f * u + 6.0f * u2);
    const float s_dot = TWO_PI_F * 30.0f * u2 * (1.0f - 2.0f * u + u2) / period;
    const float s_ddot = TWO_PI_F * 60.0f * u * (1.0f - 3.0f * u + 2.0f * u2) / (period * period);

    float sin_s, cos_s;
    fmath_sincosf_near(s, &sin_s, &cos_s);
    /*
     * In the world, with the axes a and b of trajectory_prepare():
     * p = start + a (cos s - 1) + b sin s, dp/ds = -a sin s + b cos s = d1,
     * d2p/ds2 = -(a cos s + b sin s) = d2, so p = start - a - d2.
     */
    const float *ax = path->axis_a_m;
    const float *bx = path->axis_b_m;
    const float d1[2] = {bx[0] * cos_s - ax[0] * sin_s, bx[1] * cos_s - ax[1] * sin_s};
    const float d2[2] = {-(ax[0] * cos_s + bx[0] * sin_s), -(ax[1] * cos_s + bx[1] * sin_s)};
    const float s_dot2 = s_dot * s_dot;
    for (int k = 0; k < 2; k++) {
        point->pose[k] = (path->start[k] - ax[k]) - d2[k];
        point->vel[k] = d1[k] * s_dot;
        point->accel[k] = d2[k] * s_dot2 + d1[k] * s_ddot;
    }
    point->pose[2] = path->start[2] + s;
    point->vel[2] = s_dot;
    point->accel[2] = s_ddot;
}

/* min, max and a clamp for values known not to be NaN (the generator's own state and
 * range-checked targets): one compare each, unlike fmath_minf/maxf/clampf. */
static inline float min_num(float a, float b)
{
    return a < b ? a : b;
}

static inline float clamp_num(float x, float lo, float hi)
{
    return x < lo ? lo : (x > hi ? hi : x);
}

/*
 * One step of the generator toward @p goal, each axis already within its
 * velocity limit. Returns true when every axis ends at its goal with zero
 * acceleration. The state is finite (range-checked goals, own arithmetic),
 * so no compare below meets a NaN.
 */
static inline bool velocity_step(struct trajectory_velocity *state, const float goal[3],
                                 const struct trajectory_limits *limits, float dt_s)
{
    const float dt2_s2 = dt_s * dt_s; /* once for the three axes */
    bool settled = true;
    for (int axis = 0; axis < 3; axis++) {
        const float goal_v = goal[axis];
        const float vel_before = state->vel[axis];
        const float accel_before = state->accel[axis];
        const float err = goal_v - vel_before;
        if (err == 0.0f && accel_before == 0.0f) {
            state->vel[axis] = goal_v; /* at the goal and still: what the steps below give */
            continue;
        }
        const float jmax = limits->jerk_max[axis];
        const float jerk_step = jmax * dt_s; /* the largest change of acceleration a step */
        /*
         * The acceleration from which a jerk-limited ramp just reaches the
         * goal with zero acceleration: a^2 / (2 j) = |err|.
         */
        const float err_mag = fmath_absf(err);
        float a_goal = min_num(fmath_sqrtf(2.0f * jmax * err_mag), limits->accel_max[axis]);
        if (err < 0.0f) {
            a_goal = -a_goal;
        }
        const float accel = accel_before + clamp_num(a_goal - accel_before, -jerk_step, jerk_step);
        float vel = vel_before + accel * dt_s;
        /*
         * Land on the goal instead of stepping over it. Past the goal: vel -
         * goal has the sign of err (one product, not four tests). A step that
         * does not land never ends at the goal with zero acceleration: that
         * needs accel == 0 and vel == vel_before == goal, so err == 0, which
         * the second test lands (j dt^3 > 0). So landing is being settled.
         */
        if ((vel - goal_v) * err > 0.0f ||
            (err_mag < jerk_step * dt2_s2 && fmath_absf(accel) < jerk_step)) {
            state->vel[axis] = goal_v;
            state->accel[axis] = 0.0f;
        } else {
            state->vel[axis] = vel;
            state->accel[axis] = accel;
            settled = false;
        }
    }
    return settled;
}

bool trajectory_velocity_step(struct trajectory_velocity *state, const float target[3],
                              const struct trajectory_limits *limits, float dt_s)
{
    float goal[3];
    for (int axis = 0; axis < 3; axis++) {
        const float vmax = limits->vel_max[axis];
        goal[axis] = clamp_num(target[axis], -vmax, vmax);
    }
    return velocity_step(state, goal, limits, dt_s);
}

bool trajectory_velocity_step_within(struct trajectory_velocity *state, const float goal[3],
                                     const struct trajectory_limits *limits, float dt_s)
{
    return velocity_step(state, goal, limits, dt_s);
}

float trajectory_stop_scale(float kappa, float decel_1_s2, float dt_s, float *kappa_dot)
{
    const float next = fmath_maxf(0.0f, kappa - decel_1_s2 * dt_s);
    *kappa_dot = (next - kappa) / dt_s;
    return next;
}

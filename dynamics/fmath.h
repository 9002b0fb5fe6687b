/* Freestanding float32 math for the control step.
 *
 * float32 only, no libm, no loops, no recursion, no allocation, no state
 * (one constant table, fmath_table.h): every function is ISR-safe and
 * reentrant. The same inputs give
 * bit-identical outputs on the Cortex-M4F and the x86-64 host provided
 * that fmath.c is built with -ffp-contract=off and -fno-math-errno and
 * without -ffast-math (it refuses to build with fast-math or without
 * -fno-math-errno; contraction cannot be detected), and that the FPU runs
 * in its reset mode: round to nearest, subnormals not flushed. The one
 * exception is the sign and payload of a NaN result, which differ between
 * the two FPUs.
 *
 * Error figures are measured against double-precision libm, over every
 * float where it says so (development sweeps) and on at least 1e6 points
 * per function in tests-host/test_fmath.c, which asserts the bounds. "ulp"
 * is the distance in floats from the correctly rounded result.
 */
#ifndef FMATH_H
#define FMATH_H

#include <stdbool.h>
#include <stdint.h>

/* The exact one-liners below are inline: the control step calls them in
 * its inner loops, where a call costs more than the operation. */

/* Absolute value.
 * x: any float. Returns |x|, clearing the sign of -0 and of NaN. Exact.
 * ISR-safe. */
static inline float fmath_absf(float x)
{
    return __builtin_fabsf(x);
}

/* Smaller of a and b.
 * a, b: any float. Returns the smaller; NaN if either is NaN; for equal
 * arguments (including -0 and +0) returns b. Exact. ISR-safe. */
static inline float fmath_minf(float a, float b)
{
    if (a != a) {
        return a;
    }
    return (a < b) ? a : b; /* b is NaN: a < b is false, NaN returned */
}

/* Larger of a and b.
 * a, b: any float. Returns the larger; NaN if either is NaN; for equal
 * arguments (including -0 and +0) returns b. Exact. ISR-safe. */
static inline float fmath_maxf(float a, float b)
{
    if (a != a) {
        return a;
    }
    return (a > b) ? a : b;
}

/* x limited to [lo, hi].
 * x: any float; lo, hi: bounds, lo <= hi required (not checked).
 * Returns lo if x < lo, hi if x > hi, else x; a NaN x is returned as NaN.
 * Exact. ISR-safe. */
static inline float fmath_clampf(float x, float lo, float hi)
{
    /* Written so that a NaN x fails both tests and comes out unchanged. */
    if (x < lo) {
        return lo;
    }
    if (x > hi) {
        return hi;
    }
    return x;
}

/* x limited to [-limit, limit]: fmath_clampf(x, -limit, limit) with one test
 * where x is within (most calls).
 * x: any float; limit: >= 0 (not checked). A NaN x is returned as NaN.
 * Exact. ISR-safe. */
static inline float fmath_clamp_symf(float x, float limit)
{
    if (fmath_absf(x) > limit) {
        return x > 0.0f ? limit : -limit;
    }
    return x;
}

/* Whether x is neither infinite nor NaN.
 * x: any float. Tests the exponent bits, so it holds whatever the
 * floating-point options. ISR-safe. */
static inline bool fmath_isfinitef(float x)
{
    union {
        float f;
        uint32_t u;
    } b; /* C11 defines reading the other member (6.5.2.3, footnote 95) */
    b.f = x;
    return (b.u & 0x7F800000u) != 0x7F800000u;
}

/* Square root.
 * x: any float. Returns sqrt(x) correctly rounded (one vsqrt.f32 / sqrtss),
 * -0 for -0, +Inf for +Inf, NaN for x < 0 and for NaN; needs
 * -fno-math-errno (the Makefile's FPFLAGS), or it may call libm. ISR-safe. */
static inline float fmath_sqrtf(float x)
{
    return __builtin_sqrtf(x);
}

/* Sine and cosine of one angle, sharing the range reduction.
 * x_rad: angle [rad]. sin_out, cos_out: where the results go, not NULL.
 * Domain of the bound: |x_rad| <= 1e5. There, measured over every float:
 * each result is within 1 ulp of the correctly rounded value wherever
 * |result| >= 1/32, and everywhere for |x_rad| <= pi/4; where |result| <
 * 1/32 and |x_rad| > pi/4 (near a zero of sin or cos) the absolute error is
 * below 4e-14 * |x_rad|, at most 3.1e-9 (the reduction by pi/2 is that
 * accurate in absolute terms, not relative to a small result).
 * sin(-x) == -sin(x) and cos(-x) == cos(x) bit for bit; sin(+-0) = +-0.
 * Beyond 1e5 the results are finite and in [-1, 1] but carry no accuracy
 * claim. +-Inf and NaN give NaN. About 70 Cortex-M4 instructions, no
 * loops. ISR-safe. */
void fmath_sincosf(float x_rad, float *sin_out, float *cos_out);

/* fmath_sincosf() of three angles, bit for bit, in one call (the constants
 * are loaded once). x_rad, sin_out, cos_out: three each, not aliased.
 * ISR-safe. */
void fmath_sincosf3(const float x_rad[3], float sin_out[3], float cos_out[3]);

/* Sine and cosine of quadrant[i] * pi/2 + r_rad[i], i = 0..2, for angles
 * whose reduction the caller made exactly (an encoder count: whole quarter
 * turns plus a remainder, in integers). r_rad: [-0.8, 0.8] (required, not
 * checked: the caller's reduction guarantees it); quadrant: any, used
 * modulo 4. Error: the polynomials of fmath_sincosf(),
 * about 1 ulp in sin and cos (test_fmath measures it). ISR-safe. */
void fmath_sincos_quadrant3(const float r_rad[3], const uint32_t quadrant[3], float sin_out[3],
                            float cos_out[3]);

/* fmath_sincosf() for the control step's angles, |x_rad| <= 16: the nearest
 * multiple j pi/128 from a table of 256 sines and cosines (fmath_table.h),
 * turned by the remainder's series, about a third of the instructions.
 * Error within 1.2e-7 of the exact values (test_fmath measures 6.1e-8);
 * larger |x_rad|, +-Inf and NaN take fmath_sincosf(). Signed zero kept.
 * ISR-safe. */
void fmath_sincosf_near(float x_rad, float *sin_out, float *cos_out);

/* fmath_sincosf_near() without its tests, for an angle the caller keeps in
 * range (a wrapped heading, a path's angle): the same bits for every x_rad
 * with 0 < |x_rad| <= 16; -0 gives +0's results (sin +0), a NaN or an
 * infinity NaN, and beyond 16 the error grows (never a read outside the
 * table). About 8 instructions fewer a call. ISR-safe. */
void fmath_sincosf_in_range(float x_rad, float *sin_out, float *cos_out);

/* (sin, cos) of some angle a given as @p sin_a, @p cos_a, turned to a + h:
 * sin(a + h), cos(a + h). For |h_rad| <= 0.01 by the series cos h = 1 - h^2/2,
 * sin h = h - h^3/6 (within 4.2e-10 of exact), larger h by
 * fmath_sincosf_near(). Rounding: a few ulp (the four products). ISR-safe. */
static inline void fmath_turn_small(float sin_a, float cos_a, float h_rad, float *sin_out,
                                    float *cos_out)
{
    float sh, ch;
    if (fmath_absf(h_rad) <= 0.01f) { /* one test; a NaN fails it */
        const float h2 = h_rad * h_rad;
        ch = 1.0f - 0.5f * h2;
        sh = h_rad - h_rad * h2 * (1.0f / 6.0f);
    } else {
        fmath_sincosf_near(h_rad, &sh, &ch);
    }
    *sin_out = sin_a * ch + cos_a * sh;
    *cos_out = cos_a * ch - sin_a * sh;
}

/* Sine. Same domain, error and special cases as fmath_sincosf, and the
 * same bits as its sin_out. x_rad: angle [rad]. ISR-safe. */
float fmath_sinf(float x_rad);

/* Cosine. Same domain, error and special cases as fmath_sincosf, and the
 * same bits as its cos_out. x_rad: angle [rad]. ISR-safe. */
float fmath_cosf(float x_rad);

/* Angle of the vector (x, y) from the +x axis.
 * y, x: vector components, any finite or infinite values, any scale.
 * Returns the angle [rad] in [-pi, pi] with absolute error at most 2e-7 rad
 * (measured maximum 1.7e-7 over 2e8 random pairs and over every float t
 * in [0, 1] as (t, +-1) and (1, +-t); up to 1.2e-7 of that is rounding a
 * result near pi to float). Follows C atan2 for signed
 * zeros on the axes (atan2(-0, -1) = -pi), except that (+-0, +-0) returns
 * y, a zero, never +-pi. Returns NaN if either input is NaN, or if both are
 * infinite (C gives an odd multiple of pi/4). ISR-safe. */
float fmath_atan2f(float y, float x);

/* Angle wrapped into [-pi, pi), where pi is the float 3.14159274.
 * angle_rad: angle [rad]. Inputs already in the interval come back
 * unchanged. Measured over every float: for |angle_rad| <= 4e5 the result
 * is congruent to angle_rad modulo 2*pi within 1.4e-7 rad (about half a
 * float step near pi; measured 1.32e-7); up to 2^24 (1.7e7) within 0.501
 * float steps of angle_rad (measured 0.5000023). Larger finite angles,
 * whose float spacing is 2 rad or more and so hold no phase, return 0.
 * +-Inf and NaN return NaN. ISR-safe. */
static inline float fmath_wrap_pi(float angle_rad);

/* The float nearest pi, 0x1.921fb6p+1; 2 pi as the float 0x1.921fb6p+2 and
 * the remainder -0x1.777a5cp-23 (their sum is 2 pi within 1e-14). */
#define FMATH_PI_HI     3.141592741e+0f
#define FMATH_TWO_PI_HI 6.283185482e+0f
#define FMATH_TWO_PI_LO (-1.748455531e-7f)

/* fmath_wrap_pi() of an angle outside [-pi, pi) (any angle gives the same
 * result); fmath_wrap_pi() tests the interval inline first. ISR-safe. */
float fmath_wrap_pi_outside(float angle_rad);

static inline float fmath_wrap_pi(float angle_rad)
{
    const float pi_f = FMATH_PI_HI;
    const float two_pi_hi = FMATH_TWO_PI_HI;
    const float two_pi_lo = FMATH_TWO_PI_LO;
    /* One test; -pi (and NaN) go on, -pi to come out unchanged below. */
    if (fmath_absf(angle_rad) < pi_f) {
        return angle_rad;
    }
    /* One turn off (a difference or a sum of two wrapped angles): x - 2 pi_hi is
     * exact there (Sterbenz), so one rounding; the rare edge goes the long way. */
    float r = angle_rad;
    if (angle_rad >= pi_f && angle_rad < 3.0f * pi_f) {
        r = (angle_rad - two_pi_hi) - two_pi_lo;
    } else if (angle_rad < -pi_f && angle_rad >= -3.0f * pi_f) {
        r = (angle_rad + two_pi_hi) + two_pi_lo;
    }
    if (r >= -pi_f && r < pi_f) {
        return r;
    }
    return fmath_wrap_pi_outside(angle_rad);
}

/* Length of the vector (x, y), sqrt(x^2 + y^2), without intermediate
 * overflow or underflow.
 * x, y: any float. Returns the length, within 1 ulp of the correctly
 * rounded value (measured over 2e8 random pairs across the whole float
 * range); +Inf if either input is infinite (even if the other is NaN), else
 * NaN if either is NaN; +Inf otherwise only if the length exceeds the
 * float range. ISR-safe. */
float fmath_hypotf(float x, float y);

/**
 * Hyperbolic tangent, for smooth friction models. Absolute error at most
 * 4e-7 (measured 1.1e-7 on [-20, 20], tests-host/test_fmath.c); exact 0, +-1
 * beyond |x| >= 9; NaN in gives NaN out. Context: ISR-safe.
 */
float fmath_tanhf(float x);

/**
 * *sum += x with Kahan compensation: *carry (start it at 0) keeps the part
 * of each addition that rounding lost, so a long run of small steps added to
 * a large total (an odometry position, a heading) does not drift by half an
 * ulp a step. Needs -ffp-contract=off and no reassociation. Context: ISR-safe.
 */
static inline void fmath_accumulate(float *sum, float *carry, float x)
{
    /* Kahan: carry holds what the last addition rounded away (negated). */
    const float y = x - *carry;
    const float t = *sum + y;
    *carry = (t - *sum) - y;
    *sum = t;
}

#endif /* FMATH_H */

/*
 * Deterministic pseudo-random numbers for host tests and tools (xorshift64*):
 * the same seed gives the same sequence on every machine.
 */
#ifndef OMNICASTER_RNG_H
#define OMNICASTER_RNG_H

#include <stdint.h>

struct rng {
    uint64_t state;
};

/** Seed @p rng (any value; 0 is replaced by a fixed non-zero constant). */
void rng_seed(struct rng *rng, uint64_t seed);

/** Uniform double in [lo, hi). */
double rng_uniform(struct rng *rng, double lo, double hi);

#endif /* OMNICASTER_RNG_H */

#include "rng.h"

void rng_seed(struct rng *rng, uint64_t seed)
{
    rng->state = seed != 0 ? seed : 0x9e3779b97f4a7c15ull;
}

double rng_uniform(struct rng *rng, double lo, double hi)
{
    uint64_t x = rng->state;
    x ^= x >> 12;
    x ^= x << 25;
    x ^= x >> 27;
    rng->state = x;
    const uint64_t bits = (x * 0x2545f4914f6cdd1dull) >> 11; /* 53 random bits */
    return lo + (hi - lo) * ((double)bits * 0x1.0p-53);
}

#include "core/SamplePattern.h"

#include "core/Error.h"

#include <numeric>

namespace dsm {

std::uint32_t hash32(std::uint32_t x)
{
    x ^= x >> 16;
    x *= 0x7feb352dU;
    x ^= x >> 15;
    x *= 0x846ca68bU;
    x ^= x >> 16;
    return x;
}

SamplePattern::SamplePattern(int n, std::uint32_t seed, bool jitter) : mN(n), mSeed(seed), mJitter(jitter)
{
    if (n < 1 || n > 1024) {
        DSM_THROW(ValueError, "samples per pixel side is " << n << "; expected 1 to 1024");
    }
}

void SamplePattern::offset(int i, int j, int s, double& u, double& v) const
{
    const int sx = s % mN, sy = s / mN;
    double ju = 0.5, jv = 0.5;
    if (mJitter) {
        // The constant keeps hash(0) away from 0; the +0.5 keeps the jitter inside the open
        // stratum, so no sample lies exactly on a pixel edge (where a triangle or Gaussian
        // filter of radius 1/2 weighs it 0).
        std::uint32_t h = hash32(0x9e3779b9u ^ mSeed ^
                                 hash32(static_cast<std::uint32_t>(i) ^
                                        hash32(static_cast<std::uint32_t>(j) ^ hash32(static_cast<std::uint32_t>(s)))));
        ju = ((h >> 8) + 0.5) * (1.0 / 16777216.0);
        h = hash32(h);
        jv = ((h >> 8) + 0.5) * (1.0 / 16777216.0);
    }
    u = (sx + ju) / mN;
    v = (sy + jv) / mN;
}

int SamplePattern::nestedSample(int i, int j, int m, int c) const
{
    if (m < 1 || mN % m != 0 || c < 0 || c >= m * m) {
        DSM_THROW(ValueError, "coarse stratum " << c << " of " << m << " x " << m << " in a " << mN << " x " << mN
                                                << " pattern: expected m dividing " << mN << " and c in [0, m^2)");
    }
    const int k = mN / m;
    const std::uint32_t h = hash32(0x632be5abu ^ mSeed ^
                                   hash32(static_cast<std::uint32_t>(i) ^
                                          hash32(static_cast<std::uint32_t>(j) ^ hash32(static_cast<std::uint32_t>(c) + 0x9e3779b9u))));
    const int a = static_cast<int>(h % static_cast<std::uint32_t>(k));
    const int b = static_cast<int>(hash32(h) % static_cast<std::uint32_t>(k));
    return ((c / m) * k + b) * mN + (c % m) * k + a;
}

double SamplePattern::time(int i, int j, int s) const
{
    const std::uint32_t n = static_cast<std::uint32_t>(mN * mN);
    const std::uint32_t h = hash32(0x85ebca6bu ^ mSeed ^
                                   hash32(static_cast<std::uint32_t>(i) ^ hash32(static_cast<std::uint32_t>(j) ^ 0x27d4eb2fu)));
    // The permutation s -> (a s + b) mod n with a coprime to n: a bijection of [0, n).
    std::uint32_t a = 1 + h % n;
    while (std::gcd(a, n) != 1) {
        ++a;
    }
    const std::uint32_t b = hash32(h) % n;
    const std::uint32_t stratum =
        static_cast<std::uint32_t>((std::uint64_t(a) * static_cast<std::uint32_t>(s) + b) % n);
    double jitter = 0.5;
    if (mJitter) {
        const std::uint32_t hs = hash32(h ^ hash32(static_cast<std::uint32_t>(s) + 0x165667b1u));
        jitter = ((hs >> 8) + 0.5) * (1.0 / 16777216.0);
    }
    return (stratum + jitter) / n;
}

} // namespace dsm

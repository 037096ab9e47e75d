#pragma once
/// @file SamplePattern.h
/// @brief Stratified, jittered subpixel samples, deterministic from pixel and seed.

#include <cstdint>

namespace dsm {

/// @brief An N x N stratified jittered pattern: sample (sx, sy) of pixel (i, j) lies at a
/// random point strictly inside its stratum (sx/N, (sx+1)/N) x (sy/N, (sy+1)/N). The jitter is a hash of
/// (i, j, sx, sy, seed), so a bake gives the same samples, and the same file, whatever the
/// thread count or bucket order. jitter = false places samples at stratum centres.
class SamplePattern
{
public:
    /// @param n samples per side (n x n per pixel), >= 1
    SamplePattern(int n, std::uint32_t seed, bool jitter = true);

    int samplesPerSide() const { return mN; }
    int samplesPerPixel() const { return mN * mN; }

    /// Offset in [0, 1)^2 within pixel (i, j) of sample s in [0, n*n): s = sy * n + sx.
    void offset(int i, int j, int s, double& u, double& v) const;
    /// @brief Time in [0, 1) of sample s of pixel (i, j), for motion blur: the pixel's n*n
    /// samples take one stratum of [0, 1) each (jittered within it unless the pattern is
    /// not), assigned by a permutation of the pixel's own, so that time is not correlated with
    /// the sample's position (a sweep along y would otherwise meet the rows in order).
    double time(int i, int j, int s) const;
    /// @brief The sample of this pattern that stands for stratum c (c = cy * m + cx) of a
    /// coarser m x m grid over pixel (i, j), m dividing n: one of the (n / m)^2 strata inside
    /// it, chosen by a hash of (i, j, c, seed). The m^2 samples so chosen are a stratified
    /// pattern of their own (each uniform over its coarse stratum, when jittered), so adaptive
    /// sampling can start from them and add the rest of this pattern where it refines.
    int nestedSample(int i, int j, int m, int c) const;

private:
    int mN;
    std::uint32_t mSeed;
    bool mJitter;
};

/// A well-mixed 32-bit hash (the "lowbias32" integer hash).
std::uint32_t hash32(std::uint32_t x);

} // namespace dsm

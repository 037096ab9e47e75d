#pragma once
// The study tests' analytic volume: a slab whose extinction varies smoothly with height.

#include <string>

namespace dsm::test {

/// Writes a fog grid "density" with sigma(y) = 4 (y - y^3) for y in [0, 1] (zero outside),
/// over x, z in [-0.75, 0.75], voxel size 0.025 (voxel centres on multiples of it); returns
/// the file's path. Its optical depth straight down through the slab is 1 - 0.025^2 (the
/// grid's trilinear interpolant of sigma, whose integral is 1).
std::string writeStudySlab();

constexpr double STUDY_SLAB_VOXEL = 0.025;

} // namespace dsm::test

#pragma once
/// @file ProceduralSmoke.h
/// @brief A procedural smoke plume written as an OpenVDB fog volume, for the built-in example.

#include "core/Math.h"

#include <cstdint>
#include <string>

namespace dsm {

/// A rising plume: a column whose radius grows with height, density fading upwards and
/// broken up by fractal value noise (4 octaves), so that its shadow has real structure.
struct ProceduralSmokeDesc
{
    Vec3 base{0, 0, 0};     ///< centre of the plume's foot
    double height = 3.0;    ///< world units
    double radius = 0.5;    ///< at the foot; twice that at the top
    double voxelSize = 0.04;
    double density = 10.0;  ///< peak extinction per world unit before noise
    double noiseScale = 2.5; ///< noise features per world unit
    std::uint32_t seed = 7;
};

/// @brief Writes the plume as a float fog grid named "density" (half-float storage) to @a path.
/// @return the number of active voxels
/// @throw IoError if the file cannot be written
std::uint64_t writeProceduralSmoke(const std::string& path, const ProceduralSmokeDesc& desc = {});

} // namespace dsm

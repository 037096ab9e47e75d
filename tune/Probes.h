#pragma once
/// @file Probes.h
/// @brief Probe points where shadows matter, a map's lookups at them, and error statistics:
/// what `dsm study` and `dsm bake --max-error` measure maps with (docs/ACCURACY.md).

#include "scene/SceneFile.h"
#include "io/DeepShadowMap.h"

#include <array>
#include <cstdint>
#include <vector>

namespace dsm {

/// Max, mean and 99th percentile (nearest rank) of absolute errors over the probe points.
struct ErrorStats
{
    double max = 0, mean = 0, p99 = 0;
    static ErrorStats of(std::vector<double> errors);
};

/// A point where shadows matter, what the light's own ray gives there (traced, at a fine
/// volume step) and what the reference map gives.
struct Probe
{
    Vec3 point;
    bool fromCamera = false;
    float traced[3] = {1, 1, 1};
    std::array<float, 3> reference{};
};

struct ProbeRequest
{
    PixelFilter lookupFilter{FilterType::Triangle, 2.0}; ///< how the reference is looked up
    std::uint32_t seed = 1;
    double fineStep = 0.05;        ///< the traced rays' volume step (the reference's)
    std::size_t cameraWanted = 0;  ///< points the scene's camera sees (none without a camera)
    std::size_t lightWanted = 0;   ///< points of the light's view the reference shows partly shadowed
    /// Only inside these raster rectangles (none: anywhere in the map).
    std::vector<BakeSettings::Region> rects;
};

/// @brief Camera points (where a camera ray's transmittance crosses a uniform level: drawn in
/// proportion to what they add to its image; on a surface, moved two map pixels towards the
/// light) and light points (uniform along random light rays through the scene's bounds, kept
/// where the reference's V is in [0.01, 0.99]), sorted by the reference's tiles. Candidates
/// are looked up in tile order: a reference of a hairy scene is hundreds of MB.
/// @param cameraCount receives how many are camera points
std::vector<Probe> makeProbes(const Scene& scene, const DeepShadowMap& reference, const ProbeRequest& request,
                              std::size_t& cameraCount);

/// @a map's visibility at every probe (RGB; grey maps give three equal values). With
/// @a nsPerLookup, also the time of one lookup, one thread, warm, in the probes' order.
std::vector<std::array<float, 3>> lookUp(const DeepShadowMap& map, const std::vector<Probe>& probes,
                                         const LookupOptions& lookup, double* nsPerLookup);

/// Per probe, max over channels of |values - reference| (or - traced), summarised.
ErrorStats errorsAgainst(const std::vector<std::array<float, 3>>& values, const std::vector<Probe>& probes,
                         bool againstTraced);

/// Per probe, max over channels of |a - b|, summarised: two maps' values at the same probes.
/// @throw ValueError if their counts differ
ErrorStats errorsBetween(const std::vector<std::array<float, 3>>& a, const std::vector<std::array<float, 3>>& b);

} // namespace dsm

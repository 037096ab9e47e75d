#pragma once
/// @file SurfaceTransmittance.h
/// @brief Surface transmittance of one light ray from its hits: E_out = (1 - O) E_in.

#include "core/TransmittanceFunction.h"

#include <array>
#include <vector>

namespace dsm {

/// One surface crossing along a light ray.
struct SurfaceHit
{
    float z = 0.0f;                              ///< depth along the ray
    std::array<float, MAX_CHANNELS> opacity{};   ///< per channel; grey hits fill all three
};

/// @brief Builds the surface transmittance of a ray from its hits.
///
/// Hits are sorted by depth with a stable sort, so coincident hits are applied in the order
/// given (the bake gives them in a deterministic order). Starting at E = 1, each hit
/// multiplies the energy by (1 - O). Each depth where the energy changes gets two nodes, E
/// before and E after, so the function is a staircase of vertical steps; coincident hits share
/// one pair of nodes and hits of opacity 0 add none (nodes only where transmittance changes).
/// The walk stops once the energy in every channel is <= @a cutoff (default 0: only an opaque
/// hit stops it); the function then stays at that energy, so cutting off early errs by at
/// most the cutoff.
///
/// @param hits      the ray's hits, in any order (sorted in place)
/// @param channels  1 (uses opacity[0]) or 3
/// @param cutoff    stop once every channel's energy is <= cutoff, in [0, 1)
/// @throw ValueError if an opacity is NaN or outside [0, 1], or a depth is not finite
TransmittanceFunction surfaceTransmittance(std::vector<SurfaceHit>& hits, int channels,
                                           float cutoff = 0.0f);

/// The same into @a out, reusing its memory (the bake's hot path: no allocation per ray).
void surfaceTransmittance(std::vector<SurfaceHit>& hits, int channels, float cutoff, TransmittanceFunction& out);

/// @brief The same for hits a SurfaceHitTracer returned: already sorted by depth, finite, with
/// opacities in [0, 1]. Hot path: checks none of that (use surfaceTransmittance otherwise).
void surfaceTransmittanceOfSortedHits(const std::vector<SurfaceHit>& hits, int channels, float cutoff,
                                      TransmittanceFunction& out);

} // namespace dsm

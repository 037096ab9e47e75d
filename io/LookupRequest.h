#pragma once
/// @file LookupRequest.h
/// @brief A lookup as a caller asks for it, with the reader's defaults for what it leaves out:
/// one definition behind `dsm lookup`, `dsm render`, Python's `Map.visibility` and C's
/// `dsm_map_recommended_options`, so that they agree at their defaults.

#include "io/DeepShadowMap.h"

#include <optional>
#include <string>

namespace dsm {

struct LookupRequest
{
    std::string filter;         ///< "box", "triangle" or "gaussian"; empty: the map's recommended filter
    double width = 0;           ///< in pixels; <= 0: the recommended filter's width, or 2 for a named filter
    std::optional<double> bias; ///< unset: the map's own self-shadowing bias for each point (autoBias)
    std::optional<Vec3> normal; ///< the surface normal that slope-scales the map's bias
    double footprint = 0;       ///< a world radius, for a mip-mapped map's levels
};

/// @brief The lookup options @a request asks for on @a map (null: a map not yet open, whose
/// recommended filter is the default width-2 triangle): the map's recommended filter
/// (DeepShadowMap::recommendedLookupFilter) unless a filter or width is given, and its own
/// self-shadowing bias, slope-scaled by the normal when one is given, unless a bias is.
/// @param flagPrefix put before the field names in messages ("--" for the command line)
/// @throw ArgumentError for a bias that is not a finite depth >= 0, a normal that is not a
///        finite non-zero vector, or a footprint that is not a finite radius >= 0
LookupOptions lookupOptionsFor(const DeepShadowMap* map, const LookupRequest& request, const char* flagPrefix = "");

} // namespace dsm

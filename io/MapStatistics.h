#pragma once
/// @file MapStatistics.h
/// @brief What a map holds, counted over its stored tiles and their pixels: `dsm info`'s
/// numbers, from one walk.

#include "io/DeepShadowMap.h"

#include <cmath>
#include <cstdint>
#include <map>
#include <string>

namespace dsm {

struct MapStatistics
{
    std::uint64_t emptyTiles = 0;     ///< tiles stored as empty (every pixel fully lit)
    std::uint64_t nodes = 0;          ///< nodes in every tile
    std::uint64_t maxNodes = 0;       ///< the most in one pixel
    std::uint64_t emptyPixels = 0;    ///< pixels without nodes
    std::uint64_t fullyLitPixels = 0; ///< V = 1 at every depth (empty ones included)
    std::uint64_t storedBytes = 0, decodedBytes = 0; ///< stored tiles, as stored and decoded
    std::map<std::string, std::uint32_t> tilesByCompression; ///< stored tiles per codec name
    /// The nearest and farthest stored node depths; empty() when no pixel has a node.
    double nearestDepth = INFINITY, farthestDepth = -INFINITY;
    bool anyNodes() const { return nearestDepth <= farthestDepth; }
    /// The self-shadowing bias a lookup gets by default for a surface at 45 degrees on the
    /// light's axis at the nearest and farthest depth, with the recommended filter (0 when the
    /// map has no nodes).
    double biasNearest = 0, biasFarthest = 0;
};

/// @brief Counts @a map's tiles, nodes and pixels, walking the pixels of stored tiles only (an
/// empty tile's pixels are all fully lit, and a legal map can have 2^40 of them).
/// @throw FormatError for a corrupt tile
MapStatistics mapStatistics(const DeepShadowMap& map);

} // namespace dsm

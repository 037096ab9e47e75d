#pragma once
/// @file MipMap.h
/// @brief Prefiltered levels of a deep shadow map, for lookups whose footprint covers many
/// of its pixels (a distant furball, a blurred shadow): each level halves the resolution.

#include "io/DtexFormat.h"

#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

namespace dsm {

/// How the levels are made.
struct MipMapOptions
{
    /// Compression tolerance of every level, >= 0; negative: the map's own epsilon.
    float epsilon = -1.0f;
    int threads = 0; ///< 0: every core
    TileCompression compression = TileCompression::Zstd;
    int compressionLevel = 0; ///< 0: the writer's default
    bool durable = true; ///< fsync before the rename
    /// When set and true, the work stops before its next tile and throws InterruptedError.
    const std::atomic<bool>* cancel = nullptr;
    /// The map's name in the levels' "mipmap_level" records; empty: the input's file name.
    std::string sourceName;
};

/// What was written.
struct MipMapSummary
{
    std::vector<std::pair<int, int>> sizes; ///< every level's width and height, level 0 first
    double maxError = 0.0;                  ///< the largest, measured, of any level's pixel
    std::uint64_t nodes = 0;                ///< of the levels above 0
    std::uint64_t fileBytes = 0;
    double seconds = 0.0;
};

/// @brief Writes @a input with its prefiltered levels as an image set (DTEX 1.1) at
/// @a output: image "level 0" is the map, byte for byte; image "level L" (L >= 1) has
/// ceil(width / 2^L) x ceil(height / 2^L) pixels, down to 1 x 1, each the average, with equal
/// weights, of the map's pixels in its 2^L x 2^L block (those inside the image), read in
/// the map's interpretation and compressed within epsilon. Each level is made from the map
/// itself, not from the level below, so every level is within epsilon of the exact average
/// of what the map stores. A level's light-to-raster matrix scales the map's by 2^-L, so its
/// pixel (i, j) covers the map's pixels [2^L i, 2^L (i + 1)) x [2^L j, 2^L (j + 1)).
///
/// DeepShadowMap opens such a file as the map at level 0 and uses the levels for lookups
/// with a footprint (LookupOptions::footprint).
/// @throw FormatError or IoError from reading the map or writing the set; ValueError for a
///        tolerance float16 values cannot hold; InterruptedError on cancel
MipMapSummary writeMipMap(const std::string& input, const std::string& output, const MipMapOptions& options = {});

/// @brief Adds mip levels to the map at @a path in place (writeMipMap): into a temporary beside
/// it that then replaces it whole, so a failure or a kill leaves the map as it was, without
/// levels, never a partial file. What a bake and a stitch of a "mipmap" scene do.
/// @throw as writeMipMap (the temporary removed)
MipMapSummary addMipLevels(const std::string& path, const MipMapOptions& options = {});

/// The name of level @a level's image in a mip-mapped file: "level 0", "level 1", ...
std::string mipLevelName(int level);

} // namespace dsm

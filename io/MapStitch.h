#pragma once
/// @file MapStitch.h
/// @brief `dsm stitch`: region bakes (BakeSettings::region, `dsm bake --region`) assembled
/// into the whole map, byte for byte the map one bake of the same scene writes.

#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

namespace dsm {

struct MapStitchOptions
{
    int threads = 0;     ///< for the mip levels, when the parts ask for them; 0: every core
    bool durable = true; ///< fsync before the rename
    /// When set and true, the stitch stops before its next tile and throws InterruptedError.
    const std::atomic<bool>* cancel = nullptr;
    /// Remove the parts once the whole map is in place (never a part that is the map itself).
    bool removeParts = false;
};

/// What was written.
struct MapStitchSummary
{
    int width = 0, height = 0, channels = 1;
    std::size_t parts = 0;
    std::uint64_t tilesCopied = 0;  ///< tiles one part held whole, copied as stored
    std::uint64_t tilesEncoded = 0; ///< tiles shared by parts, decoded and encoded again
    std::uint64_t nodes = 0;
    bool mipmapped = false; ///< the parts' bake asked for mip levels, and they were built
    std::uint64_t fileBytes = 0;
    double seconds = 0;
    std::vector<std::string> warnings; ///< parts removeParts could not remove, and why
};

/// @brief Writes the map the region bakes @a parts are parts of into @a output.
///
/// Every part must be a region bake (its metadata "region" says which pixels it holds) of
/// the same map: the same size, tiles, channels, encoding, interpretation, epsilon, light
/// matrices and metadata (scene, settings, light...) but for the region records. Together
/// the regions must cover the map exactly once. A tile that one part holds whole is copied
/// as stored; a tile shared by parts is decoded, its pixels taken from their owners, and
/// encoded again with the parts' tile compression. Because a pixel of a region bake is bit
/// for bit the whole bake's, and the writer's encoding is deterministic, the result is byte
/// for byte the whole bake's, mip levels included when the bake asked for them (metadata
/// "region_mipmap").
///
/// Everything is checked before the output is created; on any error nothing is written.
/// @throw ValueError naming the parts and what differs, overlaps or is missing; FormatError
///        or IoError from reading the parts; IoError from writing; InterruptedError
MapStitchSummary stitchMaps(const std::vector<std::string>& parts, const std::string& output,
                            const MapStitchOptions& options = {});

} // namespace dsm

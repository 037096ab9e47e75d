#pragma once
/// @file RenderPipeline.h
/// @brief A scene's camera view rendered with its shadows, as `dsm render` does: the map
/// opened and checked against the scene's light, the lookups at the map's defaults, the image
/// written, and with `compare` the other kind of shadows too, their times and their difference.

#include "io/LookupRequest.h"
#include "render/Renderer.h"

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace dsm {

struct RenderRequest
{
    std::string scene;  ///< the scene file
    std::string map;    ///< the baked map (needed for map shadows and for compare)
    std::string image;  ///< which image of an image set (empty: the first)
    std::string output; ///< the image to write (.png or .exr)
    ShadowMode shadows = ShadowMode::Dsm;
    bool compare = false;        ///< render the other way too and measure the difference
    std::string saveDiff;        ///< with compare: a folder for the other image and the difference
    std::optional<std::array<int, 2>> resolution; ///< unset: the camera's
    LookupRequest lookup;        ///< the map lookups (their bias also the traced rays' when given)
    double volumeStep = 0;       ///< > 0: the camera and shadow rays' step (else the scene's)
    bool mipFootprints = true;   ///< a mip-mapped map: the levels that fit each camera pixel
    double cacheMb = -1;         ///< >= 0: the tile cache's budget in MiB
    int threads = 0;
};

/// What the map's tile caches did (a point light's: all six faces together).
struct TileCacheReport
{
    std::uint64_t decodes = 0, evictions = 0, bytes = 0, budget = 0;
    int tiles = 0;
};

struct RenderComparison
{
    double dsmSeconds = 0, raytraceSeconds = 0, rms = 0, maxAbs = 0;
    std::vector<std::string> saved; ///< the other render, difference.exr, difference.png
};

struct RenderOutcome
{
    std::string output;
    int width = 0, height = 0;
    ShadowMode shadows = ShadowMode::Dsm;
    RenderStats stats;
    bool mapHasLevels = false, mipFootprints = false;
    std::optional<TileCacheReport> cache;      ///< with a map
    std::optional<RenderComparison> comparison; ///< with compare
};

/// @brief Renders as @a request says; a map baked for another light than the scene's is
/// rendered with a warning through @a warn.
/// @throw ArgumentError for a request that contradicts itself (save_diff without compare, map
///        shadows without a map); SceneError, IoError, FormatError as the steps
RenderOutcome renderScene(const RenderRequest& request, const std::function<void(const std::string&)>& warn);

/// `dsm render --json`'s object.
std::string renderSummaryJson(const RenderOutcome& outcome);

} // namespace dsm

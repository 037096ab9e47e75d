#pragma once
/// @file BakePipeline.h
/// @brief From a scene and a caller's overrides to a finished map: the one pipeline under
/// `dsm bake`, Python's `dsm.bake` and every other entry point.
///
/// In order: the overrides are applied to the scene's settings and checked, the output's disk
/// is checked against the smallest file the map can be, automatic volume steps are chosen,
/// `max_error` chooses samples, step and epsilon from pilot bakes (tune/MaxError.h), the light
/// is fitted, the bake is estimated and refused if it cannot fit, the map is baked into a
/// temporary file renamed into place, and mip levels (the scene's `mipmap`) go into a second
/// temporary that replaces it whole. The pipeline prints nothing: what a user should hear
/// goes through BakeEvents, what was done comes back as a BakeOutcome.
///
/// @code
/// Scene scene = loadScene("smoke.json");
/// BakeRequest request;
/// request.output = "smoke.dtex";
/// request.sceneName = "smoke.json"; // the map's "scene" record
/// request.maxError = 0.02;
/// const BakeOutcome outcome = bakeScene(scene, request, {});
/// std::cout << bakeSummaryJson(outcome) << "\n";
/// @endcode

#include "bake/Bake.h"
#include "io/MipMap.h"
#include "scene/SceneFile.h"
#include "tune/MaxError.h"

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace dsm {

/// What a caller changes in a scene's own settings: the command line's flags, Python's
/// keywords. Unset fields keep the scene's values.
struct BakeRequest
{
    std::string output;    ///< the map to write (.dtex)
    std::string sceneName; ///< recorded as the map's "scene" metadata ("smoke.json", "standard input")
    std::optional<std::array<int, 2>> resolution;
    /// n x n samples per pixel; the bake is then uniform unless minSamples says otherwise.
    std::optional<int> samples;
    std::optional<int> minSamples;          ///< adaptive: m x m, n x n where samples disagree (0: uniform)
    std::optional<float> epsilon;
    std::optional<std::string> volumeStep; ///< "auto" (each volume's own) or world units > 0
    std::optional<int> threads;            ///< 0: every core
    std::optional<std::uint32_t> seed;
    /// > 0: choose samples, volume step and epsilon for this map error (p99), over the scene
    /// file's own knobs; 0: the scene's `max_error`, if any, which keeps the file's knobs.
    double maxError = 0;
    /// Knobs the caller set some other way (Python's keywords go into the map block) that a
    /// max_error choice keeps; samples, volumeStep and epsilon above are kept too.
    ExplicitKnobs fixedKnobs;
    std::vector<int> region; ///< X0 Y0 X1 Y1: only these pixels, a part for dsm stitch
    std::string part;        ///< K/N: part K of the N that mapPart cuts (exclusive with region)
    /// A max_error choice made before (over a sequence's sampled frames) to bake with instead
    /// of choosing again, and the frames it was measured on.
    std::optional<MaxErrorChoice> choice;
    std::vector<int> choiceFrames;
    bool estimateOnly = false; ///< estimate and check, bake nothing
    const std::atomic<bool>* cancel = nullptr; ///< set to stop between buckets (InterruptedError)
};

/// What the pipeline tells its caller as it goes. Every member may be empty.
struct BakeEvents
{
    using Line = std::function<void(const std::string&)>;
    Line note;    ///< worth telling: the scene's notes, stale files removed
    Line warning; ///< a result the user should check (shown even when quiet)
    Line detail;  ///< the steps' lines: volume steps chosen, max_error's pilots and choice
    std::function<void(const BakeEstimate&)> estimated; ///< before the bake (or instead of it)
    BakeProgressCallback progress;                     ///< from the bake's threads
};

/// What a bake did: its settings as baked, the fitted light, and what each step measured.
struct BakeOutcome
{
    std::string output;
    BakeSettings settings; ///< the scene's with the request applied and the choices made
    LightDesc light;       ///< fitted to the objects where the scene asks
    std::string lightFit;  ///< describeFit of the fitted parts; empty: nothing fitted
    BakeEstimate estimate;
    bool baked = false; ///< false for estimateOnly
    BakeSummary summary;
    std::optional<MipMapSummary> levels;
    std::optional<MaxErrorChoice> choice;
    std::vector<int> choiceFrames; ///< the frames a carried choice was measured on (empty: this one)
    bool choiceCached = false;      ///< the choice was an earlier run's (tune/MaxErrorCache.h)
    double maxError = 0; ///< what was asked for (the request's or the scene's; 0: none)
    /// CPU seconds of every thread: the bake itself, and everything before it (loading, BVH
    /// builds, estimate): what a farm job repeats for each part.
    double cpuOfBake = 0, cpuBeforeBake = 0;
    std::optional<int> frame;
    bool reusedSurfaces = false, reusedVolumes = false;
    bool hasSurfaces = false, hasVolumes = false;
    std::vector<std::string> volumeDescription; ///< one line per volume (VolumeScene::describe)
};

/// @brief Bakes @a scene as @a request says (see the file comment for the steps).
/// @throw ArgumentError for a request that contradicts itself or the scene (--region with a
///        point light); ValueError, IoError, SceneError, FormatError as the steps;
///        InterruptedError when request.cancel is set (no file is left)
BakeOutcome bakeScene(Scene& scene, const BakeRequest& request, const BakeEvents& events);

/// One frame of a sequence, before it is baked.
struct FrameStart
{
    int frame = 0;
    std::size_t index = 0, count = 0; ///< index of count
    std::string output;
    bool reusedSurfaces = false, reusedVolumes = false;
};

/// @brief Bakes the scene file @a scenePath ("-": standard input) into request.output, or,
/// with @a frames ("A-B[:STEP]"), each frame into request.output with `$F` replaced, every
/// output checked before the first is baked. A max_error choice is made once, on the first
/// frame, and every frame bakes with it: an animation's knobs do not change from frame to
/// frame. @a onFrame hears of each frame before it is
/// baked, @a onBaked of each outcome once it is.
/// @throw as bakeScene; ArgumentError for bad frames or outputs that do not name them
void bakeSceneFile(const std::string& scenePath, const std::string& frames, const BakeRequest& request,
                   const BakeEvents& events, const std::function<void(const FrameStart&)>& onFrame,
                   const std::function<void(const BakeOutcome&)>& onBaked);

/// The bake's summary for scripts: `dsm bake --json`'s object, Python's `dsm.bake` result.
std::string bakeSummaryJson(const BakeOutcome& outcome);
/// `dsm bake --estimate --json`'s object.
std::string bakeEstimateJson(const BakeEstimate& estimate);

/// User plus system CPU seconds of this process so far, all threads.
double processCpuSeconds();

} // namespace dsm

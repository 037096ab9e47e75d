#pragma once
/// @file Bake.h
/// @brief Baking a deep shadow map: light rays through every subpixel sample, surface and
/// volume transmittance, filtered visibility, compression, and the DTEX writer.
///
/// The bake sees surfaces and volumes only through core's SurfaceSource and VolumeSource, so
/// this module includes neither Embree nor OpenVDB.

#include "core/LightProjection.h"
#include "core/PixelFilter.h"
#include "core/SurfaceSource.h"
#include "core/TransmittanceFunction.h"
#include "core/VolumeSource.h"
#include "io/DtexFormat.h"

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace dsm {

/// The speed/accuracy knobs of a bake (the scene file's `map` block).
struct BakeSettings
{
    int width = 512;
    int height = 512;
    int samples = 4;               ///< n: n x n stratified jittered samples per pixel
    /// @brief Adaptive sampling (`"samples": {"min": m, "max": n}`) when in [1, samples): every
    /// pixel is first traced with minSamples x minSamples samples, and a pixel is refined to
    /// samples x samples when those of its own or of one of its 8 neighbours disagree by more
    /// than refineThreshold (the largest spread of their T at any node depth); the neighbours
    /// catch a strand thinner than the coarse samples' spacing that one pixel's samples miss.
    /// Deterministic: a pixel's choice depends only on coarse samples. 0 (or >= samples):
    /// samples x samples everywhere.
    int minSamples = 0;
    /// The spread that refines a pixel (adaptive sampling only); 0: epsilon, at least 0.001.
    float refineThreshold = 0.0f;
    std::uint32_t seed = 0;        ///< jitter seed: the same seed gives the same file
    bool jitter = true;
    PixelFilter filter{FilterType::Gaussian, 2.0}; ///< samples of neighbouring pixels count where it reaches
    float epsilon = 0.01f;         ///< compression tolerance (absolute, in visibility)
    double volumeStep = 0.05;      ///< volume sample spacing along each ray, world units
    /// A step per volume (VolumeSource order), overriding volumeStep; empty: volumeStep for
    /// all. Where volumes overlap the finest of their steps is used.
    std::vector<double> volumeSteps;
    /// `"volume_step": "auto"`: each volume's step is chosen from its voxels and densities
    /// (VolumeSource::chooseSteps) to keep its quadrature error within autoVolumeStepError,
    /// by resolveAutoVolumeSteps, which fills volumeSteps (the bake calls it if nobody did).
    bool autoVolumeStep = false;
    /// The quadrature budget of autoVolumeStep (p99 error in V); 0: half the epsilon, kept
    /// within [0.0005, 0.05].
    double autoVolumeStepError = 0;
    float cutoff = 0.0f;           ///< stop a ray once its transmittance is <= this
    /// @brief The shutter (`"shutter": [open, close]`), when close > open: moving surfaces
    /// (their Motion) are traced at a time per sample, stratified over the pixel's samples,
    /// and the map records it (metadata "shutter"). Times are only labels here: a motion's
    /// placements span the shutter whatever its values.
    double shutterOpen = 0.0, shutterClose = 0.0;
    int tileSize = 32;             ///< DTEX tile and bucket size, pixels
    int threads = 0;               ///< 0: all hardware threads
    SurfaceTraceSettings trace;
    ValueEncoding valueEncoding = ValueEncoding::Float32;
    TileCompression compression = TileCompression::Zstd; ///< docs/FORMAT.md says what it costs
    int compressionLevel = 0;      ///< zlib 1-9, zstd 1-19; 0: the writer's default (zlib 6, zstd 1)
    Interpretation interpretation = Interpretation::Continuous;
    DtexMetadata metadata;         ///< extra records for the file (bake settings are added)
    /// @brief Bake only the pixels of [x0, x1) x [y0, y1) (empty, the default: all), tracing
    /// the filter's margin around them; the other pixels are stored empty (V = 1). A baked
    /// pixel is bit for bit the one a whole-map bake gives (each pixel depends only on its
    /// own samples), so parts baked on several machines stitch into the whole map byte for
    /// byte (`dsm stitch`, io/MapStitch.h), and `--max-error` can verify a map on a few
    /// tiles of it. The file records the region (metadata "region") and its tile
    /// compression ("region_compression"), which the stitch needs.
    using Region = PixelRect;
    Region region;
    /// Bake only these tiles (row-major indices; empty: no restriction): pilot bakes of a
    /// few tiles spread over the map. With a region too, only the region's pixels of them.
    std::vector<int> tiles;
    /// Trace every ray the bake would (surfaces and volumes, margins included) and build
    /// nothing else: no visibility, no compression, no file. The floor the bake's own work
    /// is measured against (bench/BenchBake.cpp); the summary counts rays, hits and samples.
    bool traceOnly = false;
    /// When set and true, the bake stops before its next bucket and throws InterruptedError
    /// (no file is left): how the command line honours Ctrl-C and SIGTERM. Not part of the
    /// map's settings.
    const std::atomic<bool>* cancel = nullptr;
};

/// @brief Part @a part (0-based) of @a parts of a width x height map in tiles of @a tileSize:
/// the map cut into a grid of columns x rows = parts (the most nearly square pieces), every
/// cut on a tile edge, parts numbered row by row. A split that dsm farm gives region bakes.
/// @throw ValueError if the map has fewer tile columns or rows than the grid needs
PixelRect mapPart(int width, int height, int tileSize, int part, int parts);

/// Float32 values when @a s asks for float16 but its epsilon is below float16's rounding (the
/// bake refuses that combination): for callers that choose epsilon themselves.
void useFloat32IfEpsilonIsBelowHalfRounding(BakeSettings& s);

/// Sets the volume step to @a step; per-volume steps keep their ratios to it (they are scaled
/// by step / volumeStep): a study or a pilot bake varies the step of every volume at once.
void setVolumeStep(BakeSettings& s, double step);

/// The budget autoVolumeStep keeps each volume's step within (autoVolumeStepError or its default).
double autoVolumeStepBudget(const BakeSettings& s);

struct BakeScene;

/// @brief With autoVolumeStep and no volumeSteps yet, chooses each volume's step for @a scene's
/// light and stores them in @a s.volumeSteps, with volumeStep the finest of them. Does
/// nothing otherwise (returns no choices), or when the scene has no volumes.
/// @throw ValueError from the budget
std::vector<VolumeStepChoice> resolveAutoVolumeSteps(const BakeScene& scene, BakeSettings& s);

/// What a bake looks at. Either source may be null: no surfaces, or no volumes (then no
/// volume work is done at all).
struct BakeScene
{
    LightDesc light;
    const SurfaceSource* surfaces = nullptr;
    const VolumeSource* volumes = nullptr;
};

/// Reported after each finished bucket, from the worker that finished it (calls are serialised).
struct BakeProgress
{
    std::size_t bucketsDone = 0;
    std::size_t bucketsTotal = 0;
    double seconds = 0; ///< since the bake started
    /// @brief The share of the work done, in [0, 1]: buckets weighted by their expected cost
    /// (the nodes that 16 probe rays through each met before the bake), so that an ETA does
    /// not drift when the cheap buckets (empty sky, bare ground) come first.
    double fraction = 0;
};

/// What a bake did.
struct BakeSummary
{
    int width = 0, height = 0, channels = 1;
    std::uint64_t pixels = 0;
    std::uint64_t rays = 0;             ///< sample rays traced (including filter margins)
    std::uint64_t refinedPixels = 0;    ///< adaptive sampling: pixels baked at the full samples
    SurfaceTraceStats surface;
    VolumeMarchStats volume;
    std::uint64_t sampleNodes = 0;      ///< nodes of all sample transmittance functions
    std::uint64_t nodesBeforeCompression = 0; ///< pixel visibility nodes before compression
    std::uint64_t nodesAfterCompression = 0;
    double maxCompressionError = 0;     ///< measured: max over pixels and depths of |V_stored - V|, as readers of the map evaluate what the file holds (its interpretation, its value encoding)
    std::uint64_t fileBytes = 0;
    /// Temporary files of the output path that killed bakes had left, removed before this one.
    std::vector<std::string> removedStaleFiles;
    double seconds = 0;
    std::string toString() const;
};

using BakeProgressCallback = std::function<void(const BakeProgress&)>;

/// What a bake is expected to take, before it runs (estimateBake).
struct BakeEstimate
{
    std::uint64_t pixels = 0;     ///< pixels baked
    std::uint64_t rays = 0;       ///< sample rays, filter margins included (uniform sampling; adaptive traces fewer)
    int channels = 1;
    double sampleNodes = 0;       ///< nodes of every sample ray's function, from probe rays
    double storedNodes = 0;       ///< nodes in the map after compression, from probe rays
    std::uint64_t fileBytes = 0;  ///< the map's size on disk before tile compression (zlib, zstd make it smaller)
    std::uint64_t memoryBytes = 0; ///< the bake's working memory (not the scene's geometry and grids)
};

/// @brief The rays, nodes, file size and working memory a bake of @a scene with @a settings
/// will take, from probe pixels (one at the centre of every bucket, at least 256 over the
/// map): each samples x filter width rays
/// a side over the filter's footprint, traced, marched, merged and compressed. Rays and
/// pixels are exact; nodes and bytes are estimates (docs/BAKE.md has measured ones). Takes a
/// few thousandths of the bake.
/// @throw ValueError for bad settings
BakeEstimate estimateBake(const BakeScene& scene, const BakeSettings& settings);

/// @brief Bakes the map of @a scene's light into @a outputPath.
///
/// The image is cut into buckets of tileSize x tileSize pixels, baked in parallel on TBB
/// workers in roughly row-major order (so the writer holds few tiles). A bucket traces the samples of its pixels
/// plus a margin as wide as the filter reaches, in 16-ray packets per pixel; each sample's
/// surface transmittance is multiplied with its volume transmittance; each pixel's visibility
/// is the filter-weighted merge of the samples it reaches, compressed with epsilon. The output
/// is byte-identical whatever the thread count.
///
/// @throw ValueError for bad settings; SceneError from the sources; IoError from the writer.
/// On any error no file is left under @a outputPath.
BakeSummary bake(const BakeScene& scene, const BakeSettings& settings, const std::string& outputPath,
                 const BakeProgressCallback& progress = {});

} // namespace dsm

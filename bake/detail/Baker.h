#pragma once
/// @file Baker.h
/// @brief Internals of bake/: the Baker (one image's set-up and its per-bucket work), the
/// worker state it runs on, and the steps bake() and estimateBake() are made of. Private to
/// bake/: only bake/*.cpp include it.
///
/// Where each part lives: Baker.cpp (the Baker's set-up), TraceBatch.cpp (the trace loop
/// every ray of the bake and its probes goes through), BucketKernel.cpp (a bucket's trace,
/// filter, compression and writing), AdaptiveSampling.cpp (the coarse pass and the choice of
/// the pixels refined), CostProbes.cpp (probe rays before a bake), Buckets.cpp (how a map is
/// cut), BakeSettings.cpp (the settings' checks), MapMetadata.cpp (what the file's header
/// says), Bake.cpp (the parallel bake of an image), Estimate.cpp, CubeBake.cpp (a point
/// light's six faces).

#include "bake/Bake.h"

#include "core/BucketFilter.h"
#include "core/Compressor.h"
#include "core/Ray.h"
#include "core/SamplePattern.h"
#include "io/DtexWriter.h"

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace dsm {
namespace detail {

/// A bucket: the pixels [x0, x1) x [y0, y1) one worker bakes at a time.
struct Bucket
{
    int x0, y0, x1, y1;
};

/// @brief A sample ray of a batch being traced: where it crosses the raster, when in the
/// shutter (0 unless surfaces move), and the slot of the batch's output its function goes to.
struct BatchSample
{
    double x, y;
    float time;
    int slot;
};

/// What probe rays met: their count, their functions' nodes, and those nodes compressed.
struct ProbeStats
{
    double rays = 0, sampleNodes = 0;   ///< of the probe pixels' samples
    double pixels = 0, storedNodes = 0; ///< probe pixels, and their merged functions compressed
    std::vector<VisibilityFunction> stored; ///< those functions, in probe order (for the file's compression)
};

/// One thread's tracing state and scratch buffers, reused bucket after bucket.
struct Worker
{
    std::unique_ptr<SurfaceHitTracer> tracer;
    std::unique_ptr<VolumeMarcher> marcher;
    VolumeTransmittanceBuilder builder;
    std::vector<TransmittanceFunction> samples; ///< region pixels x samples per pixel
    /// Functions of rows no band needs any more, with their memory, for the rows traced next:
    /// a bucket holds the rows of a band and its margins, not all its rows (at 32x32 samples
    /// through smoke, a sample is hundreds of nodes).
    std::vector<TransmittanceFunction> spare;
    std::vector<double> offsets;         ///< (u, v) of each sample in its pixel
    std::vector<std::uint64_t> rowNodes; ///< sample nodes of the region rows above each row
    TransmittanceFunction volume;        ///< scratch for the volume function
    std::vector<BatchSample> batch;      ///< the samples of a batch being traced (traceBatch)
    std::vector<Ray> rays;               ///< one packet's
    std::vector<TransmittanceFunction> surfaces; ///< one packet's, when volumes follow
    BucketFilter filter;
    std::vector<VisibilityFunction> compressed;    ///< the bucket's pixels as stored, reused
    std::vector<VisibilityFunction> tileFunctions; ///< one tile of them, for the writer

    // Adaptive sampling: samples used per region pixel, and which pixels of the region and
    // a ring around it have coarse samples that disagree.
    std::vector<std::uint16_t> counts;
    std::vector<std::uint8_t> disagree;
    std::vector<TransmittanceFunction> coarse; ///< coarse samples of the region and its ring
    std::vector<double> coarseOffsets;
    std::vector<int> nested;           ///< the full pattern's samples a pixel's coarse ones are
    std::vector<std::uint8_t> present; ///< the slots of a refined pixel its coarse samples fill
    std::vector<const TransmittanceFunction*> compared; ///< scratch of disagree()
    std::vector<float> depths, mergedDepths;            ///< scratch of disagree()
    std::vector<std::size_t> runEnds;
    std::vector<std::size_t> nextLeft, nextRight;

    std::uint64_t raysTraced = 0, sampleNodes = 0, nodesBefore = 0, nodesAfter = 0, pixels = 0, refined = 0;
    /// Nodes of the surface and of the volume functions traceBatch made, before their product
    /// (the cost probes count them).
    std::uint64_t surfaceNodes = 0, volumeNodes = 0;
    double maxError = 0;

    /// A worker for @a scene with @a settings, with its own tracer and marcher (Baker.cpp).
    Worker(const BakeScene& scene, const BakeSettings& settings);

    /// Gives @a f, about to be traced, the memory of a spare function if it has none.
    void reuseSpare(TransmittanceFunction& f)
    {
        if (f.capacity() == 0 && !spare.empty()) {
            std::swap(f, spare.back());
            spare.pop_back();
        }
    }
};

/// How far traceBatch marches a sample's volumes.
enum class VolumeMarch
{
    /// Up to where the surfaces in front have blocked the light (T <= cutoff): the bake's
    /// samples, for nothing behind that point matters.
    UpToOpaqueSurface,
    /// The whole ray: the cost probes, which count the volume's nodes behind surfaces too.
    WholeRay,
};

/// @brief The bake of one image (a spot or directional light, or a point light's cube face):
/// the light's projection, the sample patterns and compression, and the work on one bucket.
/// Immutable once built, shared by the workers; each call works on its own Worker.
class Baker
{
public:
    Baker(const BakeScene& scene, const BakeSettings& settings);

    const LightProjection& light() const { return mLight; }
    int channels() const { return mChannels; }
    int margin() const { return mMargin; }
    int samplesPerPixel() const { return mPattern.samplesPerPixel(); }

    /// The light ray through raster (x, y), started where the scene's bounds begin.
    Ray lightRay(double x, double y) const
    {
        Ray r = mLight.ray(x, y);
        if (mHaveBounds) {
            r.clipToBox(mBoundsLo, mBoundsHi);
        }
        return r;
    }

    /// @brief The largest bucket side up to the tile size (or twice it) whose samples fit a
    /// worker's budget (Buckets.cpp).
    int bucketSize(int tileSize, bool chosenTiles) const;

    /// @brief Bakes bucket @a b on @a w into @a writer (BucketKernel.cpp). With no writer
    /// (BakeSettings::traceOnly) the samples are traced and nothing else.
    void bakeBucket(const Bucket& b, Worker& w, DtexWriter* writer) const;

    /// @brief Of every stride-th margin pixel of @a bucket (1: all): the samples that reach
    /// the bucket's pixels (so are traced), and how many samples those pixels have
    /// (BucketKernel.cpp; for estimates).
    std::pair<std::uint64_t, std::uint64_t> marginSamples(const Bucket& bucket, int stride) const;

    /// @brief What bucket @a b is expected to cost, for progress: 1 + the nodes (surface and
    /// volume) of a grid of probe rays through it, @a grid x @a grid of them. With @a stats,
    /// also @a probePixels x @a probePixels probe pixels (probePixel) spread over it
    /// (CostProbes.cpp).
    double probeCost(const Bucket& b, int grid, Worker& w, ProbeStats* stats = nullptr, int probePixels = 0) const;

    /// @brief The sample functions of the rays w.batch holds, each into out[slot]: their
    /// surfaces traced 16 rays to a packet, their volumes marched as @a march says, and the
    /// two multiplied (TraceBatch.cpp). Counts rays and nodes in @a w; empties w.batch.
    /// Hot path: checks nothing.
    void traceBatch(TransmittanceFunction* out, Worker& w, VolumeMarch march = VolumeMarch::UpToOpaqueSurface) const;

private:
    // The bucket kernel (BucketKernel.cpp).
    bool reachesBucket(int px, int py, double u, double v, const Bucket& bucket) const;
    void addPixelToBatch(int px, int py, const SamplePattern& pattern, const int* which, int count,
                         TransmittanceFunction* out, double* offsets, int slot0, Worker& w,
                         const Bucket* bucket = nullptr, const std::uint8_t* present = nullptr) const;

    // Adaptive sampling (AdaptiveSampling.cpp).
    void chooseRefinedPixels(const Bucket& b, int rx0, int ry0, int rw, int rh, Worker& w) const;
    void nestedSamples(int px, int py, Worker& w) const;

    // The cost probes (CostProbes.cpp).
    void probePixel(double cx, double cy, Worker& w, ProbeStats& stats) const;

    const BakeSettings& mSettings;
    CompressionOptions mCompression;
    Vec3 mBoundsLo, mBoundsHi;
    bool mHaveBounds = false;
    LightProjection mLight{LightDesc{}, 1, 1};
    SamplePattern mPattern;
    SamplePattern mCoarse; // adaptive sampling's first pass
    bool mAdaptive;
    // The coarse samples are some of the full pattern's, and refining adds the others (m divides
    // n, nothing moves).
    bool mNested = false;
    bool mMoving = false; // some surface moves: each sample gets its time in the shutter
    double mRefineThreshold;
    double mShift = 0.0, mShiftSlope = 0.0; // adaptive sampling's depth tolerance: mShift + mShiftSlope z
    int mSurfaceChannels = 1, mChannels = 1;
    int mMargin = 0;
};

// The steps of bake() and estimateBake(), by file.

/// The settings a bake runs with: checked, automatic volume steps resolved (BakeSettings.cpp).
/// @throw ValueError for bad settings
BakeSettings resolvedSettings(const BakeScene& scene, const BakeSettings& requested);

/// @brief Refuses, before anything is allocated or traced, a bake that cannot fit in buckets
/// or in this machine's memory (BakeSettings.cpp).
/// @throw ValueError
void checkBakeFits(const BakeSettings& settings, const Baker& baker);

/// @brief The map's buckets of side @a bucketSize: only those of the tiles the settings ask
/// for, cut to the settings' region, in row-major order (Buckets.cpp).
std::vector<Bucket> makeBuckets(const BakeSettings& settings, int bucketSize);

/// @brief Each bucket's expected cost, from a few probe rays through it, and (with @a stats)
/// what probe pixels met (CostProbes.cpp).
/// @throw InterruptedError when the settings' cancel flag is set
std::vector<double> probeBuckets(const BakeScene& scene, const BakeSettings& settings, const Baker& baker,
                                 const std::vector<Bucket>& buckets, ProbeStats* stats);

/// The header the map is written with: its size, encoding, matrices and metadata (MapMetadata.cpp).
DtexWriterSettings mapWriterSettings(const BakeSettings& settings, const Baker& baker);

/// @brief One image's bake (a spot or directional light, or one cube face) into @a outputPath
/// (Bake.cpp).
BakeSummary bakeImage(const BakeScene& scene, const BakeSettings& requested, const std::string& outputPath,
                      const BakeProgressCallback& progress);

/// One image's estimate (Estimate.cpp).
BakeEstimate estimateImage(const BakeScene& scene, const BakeSettings& requested);

/// A point light's bake: six cube faces into one image set (CubeBake.cpp).
BakeSummary bakeCube(const BakeScene& scene, const BakeSettings& requested, const std::string& outputPath,
                     const BakeProgressCallback& progress);

/// A point light's estimate: its six faces' (CubeBake.cpp).
BakeEstimate estimateCube(const BakeScene& scene, const BakeSettings& requested);

} // namespace detail
} // namespace dsm

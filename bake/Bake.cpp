#include "bake/Bake.h"

#include "core/BucketFilter.h"
#include "core/Compressor.h"
#include "core/Error.h"
#include "core/ProductMerge.h"
#include "core/SamplePattern.h"
#include "core/SceneBounds.h"
#include "core/Threads.h"
#include "core/VisibilityMerge.h"
#include "io/DtexImageSet.h"
#include "io/DtexWriter.h"
#include "io/Half.h"
#include "io/TemporaryFile.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <filesystem>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>
#include <unistd.h>

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

namespace dsm {

std::string BakeSummary::toString() const
{
    std::ostringstream os;
    os << width << " x " << height << " pixels, " << channels << (channels == 1 ? " channel" : " channels") << "\n"
       << "rays " << rays << ", surface hits " << surface.hits << " (" << surface.duplicates
       << " duplicates removed, " << surface.cappedRays << " rays at the hit cap)";
    if (refinedPixels > 0) {
        os << ", " << refinedPixels << " of " << pixels << " pixels refined";
    }
    if (volume.samples > 0 || volume.rays > 0) {
        os << ", volume samples " << volume.samples << " on " << volume.rays << " rays";
    }
    os << "\nnodes " << nodesBeforeCompression << " before compression, " << nodesAfterCompression << " after ("
       << (nodesBeforeCompression ? 100.0 * double(nodesAfterCompression) / double(nodesBeforeCompression) : 100.0)
       << "%), largest compression error " << maxCompressionError << "\n"
       << "file " << fileBytes << " bytes, " << seconds << " s";
    return os.str();
}

namespace {

// ThreadSanitizer cannot see how TBB (a library built without it) hands work to its threads,
// and reports the set-up the workers read as races: a TSan build fans the bake out on plain
// threads instead (the same work on each).
#if defined(__SANITIZE_THREAD__)
#define DSM_THREAD_SANITIZER 1
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define DSM_THREAD_SANITIZER 1
#endif
#endif

// Below this (after float16 rounding), a discrete map's staircase through smoke would take
// more than 5,000 nodes per pixel and channel.
constexpr double MIN_DISCRETE_EPSILON = 1e-4;

void checkSettings(const BakeSettings& s)
{
    if (s.width < 1 || s.height < 1 || s.width > (1 << 20) || s.height > (1 << 20)) {
        DSM_THROW(ValueError, "map resolution is " << s.width << " x " << s.height << "; expected 1 to 1048576 per side");
    }
    if (s.samples < 1 || s.samples > 64) {
        DSM_THROW(ValueError, "samples is " << s.samples << "; expected 1 to 64 (n x n samples per pixel)");
    }
    if (s.minSamples < 0) {
        DSM_THROW(ValueError, "minimum samples is " << s.minSamples << "; expected 0 (not adaptive) or more");
    }
    if (!(s.refineThreshold >= 0.0f && s.refineThreshold < 1.0f)) {
        DSM_THROW(ValueError, "refine threshold is " << s.refineThreshold << "; expected a value in [0, 1)");
    }
    if (!(s.epsilon >= 0.0f && s.epsilon <= 1.0f)) {
        DSM_THROW(ValueError, "epsilon is " << s.epsilon << "; expected a value in [0, 1]");
    }
    if (!(s.volumeStep > 0.0) || !std::isfinite(s.volumeStep)) {
        DSM_THROW(ValueError, "volume step is " << s.volumeStep << "; expected a finite value > 0");
    }
    for (const double step : s.volumeSteps) {
        if (!(step > 0.0) || !std::isfinite(step)) {
            DSM_THROW(ValueError, "a volume's step is " << step << "; expected a finite value > 0");
        }
    }
    if (!(s.autoVolumeStepError >= 0.0 && s.autoVolumeStepError < 1.0)) {
        DSM_THROW(ValueError, "volume step error budget is " << s.autoVolumeStepError << "; expected a value in [0, 1)");
    }
    if (!(s.cutoff >= 0.0f && s.cutoff < 1.0f)) {
        DSM_THROW(ValueError, "cutoff is " << s.cutoff << "; expected a value in [0, 1)");
    }
    if (s.tileSize < 1 || s.tileSize > 1024) {
        DSM_THROW(ValueError, "tile size is " << s.tileSize << "; expected 1 to 1024");
    }
    if (s.filter.width() < 1.0) {
        DSM_THROW(ValueError, "filter width is " << s.filter.width() << " pixels; expected at least 1, so every "
                                                 "pixel's own samples count");
    }
    // Every pixel merges the samples its filter reaches: (1 + 2 margin)^2 pixels of them.
    const std::uint64_t reach = 1 + 2 * static_cast<std::uint64_t>(std::ceil(std::max(0.0, s.filter.radius() - 0.5)));
    const std::uint64_t perPixel = reach * reach * static_cast<std::uint64_t>(s.samples) * s.samples;
    if (perPixel > (1u << 20)) {
        DSM_THROW(ValueError, "a filter " << s.filter.width() << " pixels wide with " << s.samples << " x " << s.samples
                                          << " samples merges " << perPixel
                                          << " sample functions into every pixel; expected at most 1048576: "
                                             "use a narrower filter or fewer samples");
    }
    const BakeSettings::Region& r = s.region;
    if (!r.empty() && (r.x0 < 0 || r.y0 < 0 || r.x1 > s.width || r.y1 > s.height)) {
        DSM_THROW(ValueError, "bake region [" << r.x0 << ", " << r.x1 << ") x [" << r.y0 << ", " << r.y1
                                              << ") is not inside the " << s.width << " x " << s.height << " map");
    }
    if (s.valueEncoding == ValueEncoding::Float16 && s.epsilon < HALF_ROUNDING_IN_UNIT_INTERVAL) {
        DSM_THROW(ValueError, "epsilon is " << s.epsilon << " but float16 values round by up to "
                                            << HALF_ROUNDING_IN_UNIT_INTERVAL
                                            << " (2^-12), so the map could not be within epsilon: use encoding "
                                               "float32, or epsilon >= 0.000244");
    }
    if (s.interpretation == Interpretation::Discrete) {
        // A staircase within e of smoke needs a stair per 2 e of drop: bound the node count.
        const double rounding = s.valueEncoding == ValueEncoding::Float16 ? HALF_ROUNDING_IN_UNIT_INTERVAL : 0.0;
        const double e = static_cast<double>(s.epsilon) - rounding;
        if (e > 0.0 && e < MIN_DISCRETE_EPSILON) {
            DSM_THROW(ValueError, "epsilon is " << s.epsilon << ": a discrete map keeps its stairs within "
                                                << e << ", which takes up to " << static_cast<long long>(0.5 / e)
                                                << " nodes per pixel and channel through smoke; use epsilon >= "
                                                << rounding + MIN_DISCRETE_EPSILON
                                                << ", epsilon " << rounding
                                                << " (every node kept), or the continuous interpretation");
        }
    }
    if (s.threads < 0) {
        DSM_THROW(ValueError, "threads is " << s.threads << "; expected 0 (all) or more");
    }
}

// A sample of a batch being traced: its pixel and its index in the pixel's pattern.
struct TracedSample
{
    int px, py, s;
};

// One thread's tracing state and scratch buffers, reused bucket after bucket.
struct Worker
{
    std::unique_ptr<SurfaceHitTracer> tracer;
    std::unique_ptr<VolumeMarcher> marcher;
    VolumeTransmittanceBuilder builder;
    std::vector<TransmittanceFunction> samples; // region pixels x samples per pixel
    // Functions of rows no band needs any more, with their memory, for the rows traced next:
    // a bucket holds the rows of a band and its margins, not all its rows (at 32x32 samples
    // through smoke, a sample is hundreds of nodes).
    std::vector<TransmittanceFunction> spare;
    std::vector<double> offsets;                // (u, v) of each sample in its pixel
    std::vector<std::uint64_t> rowNodes;        // sample nodes of the region rows above each row
    TransmittanceFunction volume;               // scratch for the volume function
    std::vector<Ray> rays;
    std::vector<int> traced;               // slots of the samples of a batch being traced
    std::vector<TracedSample> tracedPixel; // and their pixels and pattern indices
    std::vector<TransmittanceFunction> surfaces; // one packet's, when volumes follow
    BucketFilter filter;
    std::vector<VisibilityFunction> compressed; // the bucket's pixels as stored, reused
    std::vector<VisibilityFunction> tileFunctions; // one tile of them, for the writer

    // Adaptive sampling: samples used per region pixel, and which pixels of the region and
    // a ring around it have coarse samples that disagree.
    std::vector<std::uint16_t> counts;
    std::vector<std::uint8_t> disagree;
    std::vector<TransmittanceFunction> coarse; // coarse samples of the region and its ring
    std::vector<double> coarseOffsets;
    std::vector<int> nested;            // the full pattern's samples a pixel's coarse ones are
    std::vector<std::uint8_t> present;  // the slots of a refined pixel its coarse samples fill
    std::vector<const TransmittanceFunction*> compared; // scratch of disagree()
    std::vector<float> depths, mergedDepths;   // scratch of disagree()
    std::vector<std::size_t> runEnds;
    std::vector<std::size_t> nextLeft, nextRight;

    std::uint64_t raysTraced = 0, sampleNodes = 0, nodesBefore = 0, nodesAfter = 0, pixels = 0, refined = 0;
    double maxError = 0;

    Worker(int volumeChannels, float cutoff) : builder(volumeChannels, cutoff) {}

    // Gives @a f, about to be traced, the memory of a spare function if it has none.
    void reuseSpare(TransmittanceFunction& f)
    {
        if (f.capacity() == 0 && !spare.empty()) {
            std::swap(f, spare.back());
            spare.pop_back();
        }
    }
};

struct Bucket
{
    int x0, y0, x1, y1;
};

// Channel c of f at depth z, from the left (before a step at z: left = true) or the right,
// for depths that only grow from call to call: `next` counts the nodes passed (depth < z for
// the left limit, <= z for the right), so a whole sweep costs one pass over the nodes.
inline float valueAt(const TransmittanceFunction& f, double z, int c, bool left, std::size_t& next)
{
    const std::size_t n = f.size();
    const float* depths = f.depths().data();
    while (next < n && (left ? double(depths[next]) < z : double(depths[next]) <= z)) {
        ++next;
    }
    const int cc = f.channels() == 1 ? 0 : c;
    if (next == 0) {
        return f.value(0, cc); // constant before the first node
    }
    if (next == n) {
        return f.value(n - 1, cc); // and after the last
    }
    const double z0 = depths[next - 1], z1 = depths[next];
    const double v0 = f.value(next - 1, cc), v1 = f.value(next, cc);
    return static_cast<float>(z1 > z0 ? v0 + (v1 - v0) * (z - z0) / (z1 - z0) : v1);
}

// Sorts @a values, made of sorted runs ending at @a runEnds, by merging the runs pairwise
// (@a scratch is a buffer of the same size, reused).
void mergeSortedRuns(std::vector<float>& values, std::vector<std::size_t>& runEnds, std::vector<float>& scratch)
{
    scratch.resize(values.size());
    while (runEnds.size() > 1) {
        std::size_t begin = 0, kept = 0;
        for (std::size_t r = 0; r < runEnds.size(); r += 2) {
            const std::size_t middle = runEnds[r], end = r + 1 < runEnds.size() ? runEnds[r + 1] : middle;
            std::merge(values.begin() + std::ptrdiff_t(begin), values.begin() + std::ptrdiff_t(middle),
                       values.begin() + std::ptrdiff_t(middle), values.begin() + std::ptrdiff_t(end),
                       scratch.begin() + std::ptrdiff_t(begin));
            runEnds[kept++] = end;
            begin = end;
        }
        runEnds.resize(kept);
        values.swap(scratch);
    }
}

// Whether n sample functions disagree by more than threshold beyond a shift in depth: the
// largest
//   max_k T_k(z-) - min_l T_l(z - delta(z)),   delta(z) = shift + shiftSlope z,
// over depths z and channels. Differences that moving a sample's nodes by up to delta
// explains (a surface slanted to the light, hit at slightly different depths across the
// pixel; smoke's fall along depth) give 0; coverage that some samples have and others lack
// (a strand's edge, a silhouette) gives what it blocks. Checked at every node depth d and
// at the z where z - delta(z) = d; stops at the first depth beyond the threshold.
bool disagree(const TransmittanceFunction* const* f, int n, double shift, double shiftSlope, double threshold,
              Worker& w)
{
    // Beyond every node (and every node shifted) each function is its last value: if those
    // already disagree, nothing needs sorting (smoke, and most edges, end here).
    for (int c = 0; c < MAX_CHANNELS; ++c) {
        double hi = 0.0, lo = 1.0;
        for (int k = 0; k < n; ++k) {
            const TransmittanceFunction& fk = *f[k];
            const double v = fk.empty() ? 1.0 : fk.value(fk.size() - 1, fk.channels() == 1 ? 0 : c);
            hi = std::max(hi, v);
            lo = std::min(lo, v);
        }
        if (hi - lo > threshold) {
            return true;
        }
    }
    // Each function's depths, and the same shifted (a monotonic map), are sorted runs: merged
    // rather than sorted (through smoke a sort of 9 long functions' depths was a fifth of
    // the bake).
    w.depths.clear();
    w.runEnds.clear();
    int channels = 1;
    for (int k = 0; k < n; ++k) {
        if (f[k]->empty()) {
            continue;
        }
        channels = std::max(channels, f[k]->channels());
        for (const float d : f[k]->depths()) {
            w.depths.push_back(d);
        }
        w.runEnds.push_back(w.depths.size());
        for (const float d : f[k]->depths()) {
            w.depths.push_back(static_cast<float>((double(d) + shift) / (1.0 - shiftSlope)));
        }
        w.runEnds.push_back(w.depths.size());
    }
    if (w.depths.empty()) {
        return false; // all empty: 1 everywhere
    }
    mergeSortedRuns(w.depths, w.runEnds, w.mergedDepths);
    w.depths.erase(std::unique(w.depths.begin(), w.depths.end()), w.depths.end());
    for (int c = 0; c < channels; ++c) {
        w.nextLeft.assign(static_cast<std::size_t>(n), 0);
        w.nextRight.assign(static_cast<std::size_t>(n), 0);
        for (const float zf : w.depths) {
            const double z = zf, shifted = z - (shift + shiftSlope * z);
            double hi = 0.0, lo = 1.0;
            for (int k = 0; k < n; ++k) {
                const TransmittanceFunction& fk = *f[k];
                if (fk.empty()) { // 1 everywhere
                    hi = 1.0;
                    continue;
                }
                hi = std::max(hi, double(valueAt(fk, z, c, true, w.nextLeft[std::size_t(k)])));
                lo = std::min(lo, double(valueAt(fk, shifted, c, false, w.nextRight[std::size_t(k)])));
            }
            if (hi - lo > threshold) {
                return true;
            }
        }
    }
    return false;
}

// What probe rays met: their count, their functions' nodes, and those nodes compressed.
struct ProbeStats
{
    double rays = 0, sampleNodes = 0; // of the probe pixels' samples
    double pixels = 0, storedNodes = 0; // probe pixels, and their merged functions compressed
};

class Baker
{
public:
    Baker(const BakeScene& scene, const BakeSettings& settings)
        : mSettings(settings), mPattern(settings.samples, settings.seed, settings.jitter),
          mCoarse(std::max(1, settings.minSamples), settings.seed, settings.jitter),
          mAdaptive(settings.minSamples >= 1 && settings.minSamples < settings.samples),
          mRefineThreshold(settings.refineThreshold > 0.0f ? double(settings.refineThreshold)
                                                           : std::max(1e-3, double(settings.epsilon)))
    {
        // Rays start where they enter the scene's bounds, and depths count from just before
        // them when the light is far (LightProjection::chooseDepthOrigin), so that neither
        // float ray origins nor float depths lose the scene's own precision.
        mHaveBounds = rayStartBounds(scene.surfaces, scene.volumes, mBoundsLo, mBoundsHi);
        mLight = LightProjection(scene.light, settings.width, settings.height,
                                 LightProjection::chooseDepthOrigin(scene.light, mBoundsLo, mBoundsHi));
        // Compressed in the map's interpretation and for the values the file stores, so the
        // bound and the measured error hold for what readers get.
        mCompression.epsilon = settings.epsilon;
        mCompression.interpretation = settings.interpretation;
        if (settings.valueEncoding == ValueEncoding::Float16) {
            mCompression.quantize = quantizeToHalf;
            mCompression.quantizationError = HALF_ROUNDING_IN_UNIT_INTERVAL;
        }
        mSurfaceChannels = scene.surfaces ? scene.surfaces->channels() : 1;
        mMoving = scene.surfaces && scene.surfaces->moving();
        // Nested coarse samples would take the full pattern's times, which are not stratified
        // over the m^2 of them (a pixel left coarse could miss a quarter of the shutter): a
        // moving scene's coarse pass has its own pattern, times and all.
        mNested = mAdaptive && settings.samples % settings.minSamples == 0 && !mMoving;
        mChannels = std::max(mSurfaceChannels, scene.volumes ? scene.volumes->channels() : 1);
        // Samples of pixels this far outside a bucket still reach its pixels through the filter.
        mMargin = BucketFilter::margin(settings.filter);
        // Adaptive sampling ignores differences in depth up to two map pixels' world size
        // (the offset off surfaces `dsm study` probes at): a + b z, z the light camera's depth.
        if (scene.light.type == LightType::Spot) {
            // The fov spans the shorter side's pixels.
            const double pixels = double(std::min(settings.width, settings.height));
            mShiftSlope = std::min(0.5, 2.0 * 2.0 * std::tan(scene.light.fov * M_PI / 360.0) / pixels);
            mShift = mShiftSlope * mLight.depthOrigin(); // stored depth + origin = camera z
        } else {
            mShift = 2.0 * std::max(scene.light.size[0] / settings.width, scene.light.size[1] / settings.height);
        }
    }

    const LightProjection& light() const { return mLight; }

    /// The light ray through raster (x, y), started where the scene's bounds begin.
    Ray lightRay(double x, double y) const
    {
        Ray r = mLight.ray(x, y);
        if (mHaveBounds) {
            r.clipToBox(mBoundsLo, mBoundsHi);
        }
        return r;
    }

    /// @brief What bucket @a b is expected to cost, for progress: 1 + the nodes (surface and
    /// volume) of a grid of probe rays through it, @a grid x @a grid of them.
    /// With @a stats, also @a probePixels x @a probePixels probe pixels (probePixel) spread over it.
    double probeCost(const Bucket& b, int grid, Worker& w, ProbeStats* stats = nullptr, int probePixels = 0) const
    {
        const int count = grid * grid;
        w.rays.resize(static_cast<std::size_t>(count));
        w.surfaces.resize(static_cast<std::size_t>(count), TransmittanceFunction(1));
        for (int k = 0; k < count; ++k) {
            const double x = b.x0 + (b.x1 - b.x0) * ((k % grid) + 0.5) / grid;
            const double y = b.y0 + (b.y1 - b.y0) * ((k / grid) + 0.5) / grid;
            w.rays[static_cast<std::size_t>(k)] = lightRay(x, y);
        }
        double cost = 1.0;
        for (int first = 0; first < count; first += SurfaceHitTracer::PACKET_SIZE) {
            const int n = std::min(SurfaceHitTracer::PACKET_SIZE, count - first);
            if (w.tracer) {
                w.tracer->traceTransmittance(w.rays.data() + first, n, mSurfaceChannels, mSettings.cutoff,
                                             w.surfaces.data() + first);
                for (int k = 0; k < n; ++k) {
                    cost += double(w.surfaces[static_cast<std::size_t>(first + k)].size());
                }
            }
        }
        for (int k = 0; k < count; ++k) {
            TransmittanceFunction& surface = w.surfaces[static_cast<std::size_t>(k)];
            if (!w.tracer) {
                surface.reset(mSurfaceChannels);
            }
            if (w.marcher) {
                w.marcher->march(w.rays[static_cast<std::size_t>(k)], w.builder);
                w.builder.finish(w.volume);
                cost += double(w.volume.size());
            }
        }
        if (stats && probePixels > 0) {
            const int k = probePixels;
            for (int j = 0; j < k; ++j) {
                for (int i = 0; i < k; ++i) {
                    probePixel(b.x0 + (b.x1 - b.x0) * (i + 0.5) / k, b.y0 + (b.y1 - b.y0) * (j + 0.5) / k, w, *stats);
                }
            }
        }
        return cost;
    }

    /// @brief For estimates: the pixel around raster (cx, cy), its samples traced on a regular
    /// grid over the filter's footprint (samples x width per side) and merged with equal
    /// weights, as its stored function merges the samples it reaches; its sample and
    /// compressed nodes added to @a stats.
    void probePixel(double cx, double cy, Worker& w, ProbeStats& stats) const
    {
        const double footprint = std::max(1.0, mSettings.filter.width());
        // At most 64 x 64 rays: a 64 x 64-sample pixel under a wide filter is sampled sparser.
        const int n = std::clamp(static_cast<int>(std::lround(mSettings.samples * footprint)), 1, 64);
        std::vector<TransmittanceFunction> samples;
        samples.reserve(static_cast<std::size_t>(n) * n);
        w.rays.resize(SurfaceHitTracer::PACKET_SIZE);
        w.surfaces.resize(SurfaceHitTracer::PACKET_SIZE, TransmittanceFunction(1));
        for (int first = 0; first < n * n; first += SurfaceHitTracer::PACKET_SIZE) {
            const int count = std::min(SurfaceHitTracer::PACKET_SIZE, n * n - first);
            for (int k = 0; k < count; ++k) {
                const int i = (first + k) % n, j = (first + k) / n;
                w.rays[static_cast<std::size_t>(k)] =
                    lightRay(cx + footprint * ((i + 0.5) / n - 0.5), cy + footprint * ((j + 0.5) / n - 0.5));
            }
            if (w.tracer) {
                w.tracer->traceTransmittance(w.rays.data(), count, mSurfaceChannels, mSettings.cutoff,
                                             w.surfaces.data());
            }
            for (int k = 0; k < count; ++k) {
                TransmittanceFunction& surface = w.surfaces[static_cast<std::size_t>(k)];
                if (!w.tracer) {
                    surface.reset(mSurfaceChannels);
                }
                if (w.marcher) {
                    w.marcher->march(w.rays[static_cast<std::size_t>(k)], w.builder);
                    w.builder.finish(w.volume);
                    samples.push_back(multiply(surface, w.volume));
                } else {
                    samples.push_back(surface);
                }
                stats.rays += 1;
                stats.sampleNodes += double(samples.back().size());
            }
        }
        const std::vector<float> weights(samples.size(), 1.0f);
        stats.pixels += 1;
        stats.storedNodes += double(compress(mergeVisibility(samples, weights), mSettings.epsilon).size());
    }

    // The largest bucket side up to the tile size whose samples fit MAX_BUCKET_SAMPLES; two
    // tiles a side under a filter with a margin (each bucket traces its margin again: 34^2 /
    // 32^2 = 1.13 of the rays at 32-pixel tiles and a one-pixel margin, 66^2 / 64^2 = 1.06
    // with 2 x 2 tiles; half that under the Gaussian of width 2, whose margin pixels have
    // half their samples traced), unless the bake is of chosen tiles.
    int bucketSize(int tileSize, bool chosenTiles) const
    {
        constexpr std::uint64_t MAX_BUCKET_SAMPLES = 1u << 20; // about 60 MB of functions a worker
        int size = mMargin > 0 && !chosenTiles ? 2 * tileSize : tileSize;
        auto samples = [&](int b) {
            const std::uint64_t side = static_cast<std::uint64_t>(b) + 2 * static_cast<std::uint64_t>(mMargin);
            return side * side * static_cast<std::uint64_t>(mPattern.samplesPerPixel());
        };
        while (size > 1 && samples(size) > MAX_BUCKET_SAMPLES) {
            size = (size + 1) / 2;
        }
        return size;
    }
    int channels() const { return mChannels; }
    int margin() const { return mMargin; }
    int samplesPerPixel() const { return mPattern.samplesPerPixel(); }

    // Of every stride-th margin pixel of @a bucket (1: all): the samples that reach the
    // bucket's pixels (so are traced), and how many samples those pixels have.
    std::pair<std::uint64_t, std::uint64_t> marginSamples(const Bucket& bucket, int stride) const
    {
        std::uint64_t traced = 0, seen = 0;
        const int spp = mPattern.samplesPerPixel();
        int k = 0;
        for (int py = bucket.y0 - mMargin; py < bucket.y1 + mMargin; ++py) {
            for (int px = bucket.x0 - mMargin; px < bucket.x1 + mMargin; ++px) {
                if (px >= bucket.x0 && px < bucket.x1 && py >= bucket.y0 && py < bucket.y1) {
                    px = bucket.x1 - 1; // skip the bucket's own pixels
                    continue;
                }
                if (k++ % stride != 0) {
                    continue;
                }
                for (int s = 0; s < spp; ++s) {
                    double u = 0.0, v = 0.0;
                    mPattern.offset(px, py, s, u, v);
                    traced += mAdaptive || reachesBucket(px, py, u, v, bucket) ? 1 : 0;
                }
                seen += static_cast<std::uint64_t>(spp);
            }
        }
        return {traced, seen};
    }

    // With no writer (BakeSettings::traceOnly) the samples are traced and nothing else.
    void bakeBucket(const Bucket& b, Worker& w, DtexWriter* writer) const
    {
        const int spp = mPattern.samplesPerPixel();
        const int rx0 = b.x0 - mMargin, ry0 = b.y0 - mMargin;
        const int rw = b.x1 - b.x0 + 2 * mMargin, rh = b.y1 - b.y0 + 2 * mMargin;
        const std::size_t regionSamples = static_cast<std::size_t>(rw) * rh * spp;
        w.samples.resize(regionSamples, TransmittanceFunction(1));
        w.offsets.resize(2 * regionSamples);
        // rowNodes[r]: the sample nodes of the region's rows before row r, for the rows traced.
        w.rowNodes.assign(static_cast<std::size_t>(rh) + 1, 0);
        int tracedRows = 0, releasedRows = 0;
        if (mAdaptive) {
            chooseRefinedPixels(b, rx0, ry0, rw, rh, w);
        }
        auto traceRowsBefore = [&](int rows) { // region rows [tracedRows, rows)
            for (; tracedRows < rows; ++tracedRows) {
                const std::size_t rowFirst = static_cast<std::size_t>(tracedRows) * rw * spp;
                for (int px = 0; px < rw; ++px) {
                    const std::size_t pixel = static_cast<std::size_t>(tracedRows) * rw + px;
                    const std::size_t first = pixel * spp;
                    if (mAdaptive && w.counts[pixel] != spp) {
                        continue; // a coarse pixel: traced by chooseRefinedPixels
                    }
                    const std::uint8_t* present = nullptr;
                    if (mNested) { // a refined pixel keeps its coarse samples and adds the others
                        w.present.assign(static_cast<std::size_t>(spp), 0);
                        nestedSamples(rx0 + px, ry0 + tracedRows, w);
                        for (const int s : w.nested) {
                            w.present[static_cast<std::size_t>(s)] = 1;
                        }
                        present = w.present.data();
                    }
                    for (int s = 0; s < spp; ++s) {
                        if (!present || !present[s]) {
                            w.reuseSpare(w.samples[first + static_cast<std::size_t>(s)]);
                        }
                    }
                    addPixelToBatch(rx0 + px, ry0 + tracedRows, mPattern, nullptr, spp, &w.samples[first],
                                    &w.offsets[2 * first], static_cast<int>(first - rowFirst), w,
                                    mAdaptive ? nullptr : &b, present);
                }
                traceBatch(mPattern, &w.samples[rowFirst], &w.offsets[2 * rowFirst], w);
                std::uint64_t nodes = 0;
                for (int px = 0; px < rw; ++px) {
                    const std::size_t pixel = static_cast<std::size_t>(tracedRows) * rw + px;
                    const int used = mAdaptive ? w.counts[pixel] : spp;
                    for (int s = 0; s < used; ++s) {
                        nodes += w.samples[pixel * spp + s].size();
                    }
                }
                const std::size_t r = static_cast<std::size_t>(tracedRows);
                w.rowNodes[r + 1] = w.rowNodes[r] + nodes;
            }
        };
        if (!writer) {
            traceRowsBefore(rh);
            return;
        }
        const int bw = b.x1 - b.x0;
        w.compressed.resize(static_cast<std::size_t>(bw) * static_cast<std::size_t>(b.y1 - b.y0), VisibilityFunction(1));
        // Rows of the bucket are filtered together while their samples' nodes stay under
        // MAX_FILTER_NODES: the band's events and exact pixel functions (about 64 bytes per
        // sample node with the default filter) then stay in the core's cache until they are
        // compressed, and a bucket of very deep pixels never holds all its events at once.
        // Measured on the example and its hair: 5-8% less CPU than whole buckets (1 << 19);
        // 1 << 12 repeats too much of the margin rows. Rows are traced just before the first
        // band that reaches them, so their samples are still in the cache when filtered.
        constexpr std::uint64_t MAX_FILTER_NODES = 1u << 14;
        auto nodesOf = [&](int j0, int j1) { // nodes of the region rows pixels [j0, j1) reach
            traceRowsBefore(j1 + mMargin - ry0);
            return w.rowNodes[static_cast<std::size_t>(j1 + mMargin - ry0)] -
                   w.rowNodes[static_cast<std::size_t>(j0 - mMargin - ry0)];
        };
        for (int band0 = b.y0; band0 < b.y1;) {
            int band1 = band0 + 1;
            traceRowsBefore(band1 + mMargin - ry0);
            while (band1 < b.y1 && nodesOf(band0, band1 + 1) <= MAX_FILTER_NODES) {
                ++band1;
            }
            // The band's rows and their margins, and nothing else, are the filter's region.
            const int bandRow0 = band0 - mMargin - ry0;
            const std::size_t firstSample = static_cast<std::size_t>(bandRow0) * rw * spp;
            const SampleRegion region{rx0,
                                      band0 - mMargin,
                                      rw,
                                      band1 - band0 + 2 * mMargin,
                                      spp,
                                      w.samples.data() + firstSample,
                                      w.offsets.data() + 2 * firstSample,
                                      mAdaptive ? w.counts.data() + static_cast<std::size_t>(bandRow0) * rw : nullptr};
            w.filter.filter(region, mSettings.filter, b.x0, band0, b.x1, band1);
            for (int j = band0; j < band1; ++j) {
                for (int i = b.x0; i < b.x1; ++i) {
                    const PixelNodes visibility = w.filter.pixel(i, j);
                    VisibilityFunction& compressed =
                        w.compressed[static_cast<std::size_t>(j - b.y0) * static_cast<std::size_t>(bw) +
                                     static_cast<std::size_t>(i - b.x0)];
                    w.maxError = std::max(w.maxError, compress(visibility, mCompression, compressed));
                    w.nodesBefore += visibility.count;
                    w.nodesAfter += compressed.size();
                    ++w.pixels;
                }
            }
            // Rows above the next band's margin are done: their memory goes to the rows below.
            const int doneRows = std::min(band1 - mMargin - ry0, tracedRows);
            for (; releasedRows < doneRows; ++releasedRows) {
                const std::size_t rowFirst = static_cast<std::size_t>(releasedRows) * rw * spp;
                for (std::size_t i = rowFirst; i < rowFirst + static_cast<std::size_t>(rw) * spp; ++i) {
                    if (w.samples[i].capacity() > 0) {
                        w.spare.push_back(std::move(w.samples[i]));
                        w.samples[i] = TransmittanceFunction(1);
                    }
                }
            }
            band0 = band1;
        }
        // Tile by tile, so that whole tiles are encoded straight from the functions.
        const int tile = mSettings.tileSize;
        for (int ty = b.y0; ty < b.y1; ty = (ty / tile + 1) * tile) {
            const int ty1 = std::min(b.y1, (ty / tile + 1) * tile);
            for (int tx = b.x0; tx < b.x1; tx = (tx / tile + 1) * tile) {
                const int tx1 = std::min(b.x1, (tx / tile + 1) * tile);
                if (tx == b.x0 && ty == b.y0 && tx1 == b.x1 && ty1 == b.y1) {
                    writer->writeBucket(b.x0, b.y0, bw, b.y1 - b.y0, w.compressed);
                    continue;
                }
                w.tileFunctions.resize(static_cast<std::size_t>(tx1 - tx) * static_cast<std::size_t>(ty1 - ty),
                                       VisibilityFunction(1));
                auto swapTile = [&]() { // the tile's functions in and out of the bucket's, not copied
                    for (int j = ty; j < ty1; ++j) {
                        for (int i = tx; i < tx1; ++i) {
                            std::swap(w.tileFunctions[static_cast<std::size_t>(j - ty) * (tx1 - tx) + (i - tx)],
                                      w.compressed[static_cast<std::size_t>(j - b.y0) * bw + (i - b.x0)]);
                        }
                    }
                };
                swapTile();
                writer->writeBucket(tx, ty, tx1 - tx, ty1 - ty, w.tileFunctions);
                swapTile();
            }
        }
    }

private:
    // Adaptive sampling's first pass: every pixel of the region [rx0, rx0 + rw) x [ry0, ry0 +
    // rh) and of a ring one pixel wide around it is traced with the coarse pattern. A region
    // pixel is refined (w.counts: all its slots) when coarse samples disagree near it: with
    // m x m >= 2 x 2, its own or those of one of its 8 neighbours (the neighbours catch a
    // strand that slips between one pixel's samples); with 1 x 1, its sample and its 8
    // neighbours' together. The coarse samples of a pixel not refined stay in its slots.
    void chooseRefinedPixels(const Bucket& b, int rx0, int ry0, int rw, int rh, Worker& w) const
    {
        const int spp = mPattern.samplesPerPixel(), coarse = mCoarse.samplesPerPixel();
        // Nested: the coarse samples are some of the full pattern's (SamplePattern::nestedSample).
        const SamplePattern& coarsePattern = mNested ? mPattern : mCoarse;
        const int cw = rw + 2, ch = rh + 2;
        const std::size_t ringPixels = static_cast<std::size_t>(cw) * ch;
        w.coarse.resize(ringPixels * coarse, TransmittanceFunction(1));
        w.coarseOffsets.resize(2 * ringPixels * coarse);
        w.disagree.assign(ringPixels, 0);
        for (int cy = 0; cy < ch; ++cy) {
            const std::size_t rowFirst = static_cast<std::size_t>(cy) * cw * coarse;
            for (int cx = 0; cx < cw; ++cx) {
                const std::size_t slot = rowFirst + static_cast<std::size_t>(cx) * coarse;
                if (mNested) {
                    nestedSamples(rx0 - 1 + cx, ry0 - 1 + cy, w);
                }
                for (int k = 0; k < coarse; ++k) {
                    w.reuseSpare(w.coarse[slot + static_cast<std::size_t>(k)]);
                }
                addPixelToBatch(rx0 - 1 + cx, ry0 - 1 + cy, coarsePattern, mNested ? w.nested.data() : nullptr, coarse,
                                &w.coarse[slot], &w.coarseOffsets[2 * slot], static_cast<int>(slot - rowFirst), w);
            }
            traceBatch(coarsePattern, &w.coarse[rowFirst], &w.coarseOffsets[2 * rowFirst], w);
            for (int cx = 0; cx < cw; ++cx) {
                const std::size_t slot = rowFirst + static_cast<std::size_t>(cx) * coarse;
                if (coarse > 1) {
                    w.compared.clear();
                    for (int k = 0; k < coarse; ++k) {
                        w.compared.push_back(&w.coarse[slot + k]);
                    }
                    w.disagree[static_cast<std::size_t>(cy) * cw + cx] =
                        disagree(w.compared.data(), coarse, mShift, mShiftSlope, mRefineThreshold, w);
                }
            }
        }
        w.counts.assign(static_cast<std::size_t>(rw) * rh, static_cast<std::uint16_t>(coarse));
        for (int y = 0; y < rh; ++y) {
            for (int x = 0; x < rw; ++x) {
                bool refine = false; // the 3 x 3 block around (x, y): (x .. x + 2, y .. y + 2) in the ring grid
                if (coarse > 1) {
                    for (int dy = 0; dy < 3 && !refine; ++dy) {
                        for (int dx = 0; dx < 3 && !refine; ++dx) {
                            refine = w.disagree[static_cast<std::size_t>(y + dy) * cw + (x + dx)] != 0;
                        }
                    }
                } else {
                    w.compared.clear();
                    for (int dy = 0; dy < 3; ++dy) {
                        for (int dx = 0; dx < 3; ++dx) {
                            w.compared.push_back(&w.coarse[static_cast<std::size_t>(y + dy) * cw + (x + dx)]);
                        }
                    }
                    refine = disagree(w.compared.data(), 9, mShift, mShiftSlope, mRefineThreshold, w);
                }
                const std::size_t pixel = static_cast<std::size_t>(y) * rw + x;
                if (refine) {
                    w.counts[pixel] = static_cast<std::uint16_t>(spp);
                    const int px = rx0 + x, py = ry0 + y;
                    if (px >= b.x0 && px < b.x1 && py >= b.y0 && py < b.y1) {
                        ++w.refined;
                    }
                }
            }
        }
        // The coarse samples of pixels not refined become theirs, in their first slots; with
        // nested patterns, those of refined pixels go to their slots of the full pattern
        // (trading memory, not copying).
        for (int y = 0; y < rh; ++y) {
            for (int x = 0; x < rw; ++x) {
                const std::size_t pixel = static_cast<std::size_t>(y) * rw + x;
                const bool refined = w.counts[pixel] == spp;
                if (refined && !mNested) {
                    continue;
                }
                if (refined) {
                    nestedSamples(rx0 + x, ry0 + y, w);
                }
                const std::size_t from = (static_cast<std::size_t>(y + 1) * cw + (x + 1)) * coarse;
                for (int k = 0; k < coarse; ++k) {
                    const std::size_t to = pixel * spp + static_cast<std::size_t>(refined ? w.nested[std::size_t(k)] : k);
                    std::swap(w.samples[to], w.coarse[from + static_cast<std::size_t>(k)]);
                    w.offsets[2 * to] = w.coarseOffsets[2 * (from + static_cast<std::size_t>(k))];
                    w.offsets[2 * to + 1] = w.coarseOffsets[2 * (from + static_cast<std::size_t>(k)) + 1];
                }
            }
        }
    }

    // Whether a sample at (u, v) in pixel (px, py) reaches a pixel of @a bucket with a
    // positive weight, by the bucket filter's own arithmetic (so a sample it weighs is never
    // skipped).
    bool reachesBucket(int px, int py, double u, double v, const Bucket& bucket) const
    {
        const PixelFilter& f = mSettings.filter;
        return BucketFilter::reachAlongAxis(f, mMargin, px, u, bucket.x0, bucket.x1, nullptr, nullptr) > 0 &&
               BucketFilter::reachAlongAxis(f, mMargin, py, v, bucket.y0, bucket.y1, nullptr, nullptr) > 0;
    }

    // Picks which samples of pixel (px, py) to trace into a row's batch: their (u, v) go to
    // @a offsets (the pixel's, pattern-sized), and the index of each traced sample's slot,
    // counted from the batch's first slot @a slot0, to w.traced. For a pixel of a bucket's
    // margin (outside @a bucket, when given), only the samples that reach the bucket's pixels
    // are traced; the others are left empty, for no pixel weighs them. Under the Gaussian of
    // width 2 that is half of a margin pixel's samples (the half nearer the bucket) and a
    // quarter of a corner's: 3% of a 64-pixel bucket's rays.
    //
    // Slot k holds the pattern's sample which[k] (k itself without @a which), for k below
    // @a count; slots @a present marks already hold their sample (adaptive sampling's coarse
    // samples, kept in a refined pixel) and are left alone.
    void addPixelToBatch(int px, int py, const SamplePattern& pattern, const int* which, int count,
                         TransmittanceFunction* out, double* offsets, int slot0, Worker& w,
                         const Bucket* bucket = nullptr, const std::uint8_t* present = nullptr) const
    {
        const bool margin = bucket && (px < bucket->x0 || px >= bucket->x1 || py < bucket->y0 || py >= bucket->y1);
        for (int k = 0; k < count; ++k) {
            if (present && present[k]) {
                continue;
            }
            const int s = which ? which[k] : k;
            double& u = offsets[2 * k];
            double& v = offsets[2 * k + 1];
            pattern.offset(px, py, s, u, v);
            if (!margin || reachesBucket(px, py, u, v, *bucket)) {
                w.traced.push_back(slot0 + k);
                w.tracedPixel.push_back({px, py, s});
            } else {
                out[k].reset(1);
            }
        }
    }

    // Adaptive sampling with nested patterns: the samples of the n x n pattern pixel (px,
    // py) starts from, one per coarse stratum, into w.nested.
    void nestedSamples(int px, int py, Worker& w) const
    {
        const int m = mCoarse.samplesPerSide(), coarse = mCoarse.samplesPerPixel();
        w.nested.resize(static_cast<std::size_t>(coarse));
        for (int c = 0; c < coarse; ++c) {
            w.nested[static_cast<std::size_t>(c)] = mPattern.nestedSample(px, py, m, c);
        }
    }

    // The transmittance of the samples w.traced names (slots of @a out) and w.tracedPixel
    // places (their (u, v) in @a offsets, by slot), 16 rays to a packet. A row's samples go
    // in one batch, so that packets stay full where pixels have fewer samples than a packet
    // (adaptive sampling's coarse pass, margin pixels): a packet costs Embree about the same
    // with 1 ray as with 16.
    void traceBatch(const SamplePattern& pattern, TransmittanceFunction* out, const double* offsets, Worker& w) const
    {
        w.rays.resize(SurfaceHitTracer::PACKET_SIZE);
        w.surfaces.resize(SurfaceHitTracer::PACKET_SIZE, TransmittanceFunction(1));
        const int tracedCount = static_cast<int>(w.traced.size());
        // Traced in place when the slots are contiguous (no sample skipped).
        const bool inPlace = tracedCount == 0 || w.traced.back() - w.traced.front() == tracedCount - 1;
        for (int first = 0; first < tracedCount; first += SurfaceHitTracer::PACKET_SIZE) {
            const int count = std::min(SurfaceHitTracer::PACKET_SIZE, tracedCount - first);
            for (int k = 0; k < count; ++k) {
                const int slot = w.traced[static_cast<std::size_t>(first + k)];
                const TracedSample& t = w.tracedPixel[static_cast<std::size_t>(first + k)];
                w.rays[k] = lightRay(t.px + offsets[2 * slot], t.py + offsets[2 * slot + 1]);
                if (mMoving) {
                    w.rays[k].time = static_cast<float>(pattern.time(t.px, t.py, t.s));
                }
            }
            // Without volumes the surface functions go straight into the samples' slots,
            // reusing their memory from the previous bucket.
            TransmittanceFunction* surfaces =
                w.marcher || !inPlace ? w.surfaces.data() : out + w.traced[static_cast<std::size_t>(first)];
            if (w.tracer) {
                w.tracer->traceTransmittance(w.rays.data(), count, mSurfaceChannels, mSettings.cutoff, surfaces);
            } else {
                for (int k = 0; k < count; ++k) {
                    surfaces[k].reset(mSurfaceChannels);
                }
            }
            for (int k = 0; k < count; ++k) {
                TransmittanceFunction& result = out[w.traced[static_cast<std::size_t>(first + k)]];
                TransmittanceFunction& surface = surfaces[k];
                if (w.marcher) {
                    Ray ray = w.rays[k];
                    // Nothing behind the point where the surfaces block the light matters.
                    if (!surface.empty()) {
                        const float* last = surface.values(surface.size() - 1);
                        if (*std::max_element(last, last + mSurfaceChannels) <= mSettings.cutoff) {
                            ray.tMax = std::min(ray.tMax, ray.tAtDepth(surface.depth(surface.size() - 1)));
                        }
                    }
                    w.marcher->march(ray, w.builder);
                    if (surface.empty()) { // smoke alone: no product, no allocation
                        w.builder.finish(result);
                    } else {
                        w.builder.finish(w.volume);
                        multiply(surface, w.volume, result); // in the slot's own memory
                    }
                } else if (!inPlace) {
                    std::swap(result, surface);
                }
                w.sampleNodes += result.size();
            }
            w.raysTraced += static_cast<std::uint64_t>(count);
        }
        w.traced.clear();
        w.tracedPixel.clear();
    }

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

std::string describeSettings(const BakeSettings& s)
{
    std::ostringstream os;
    os << "samples " << s.samples << "x" << s.samples;
    if (s.minSamples > 0 && s.minSamples < s.samples) {
        os << " (adaptive from " << s.minSamples << "x" << s.minSamples << ")";
    }
    os << ", filter " << toString(s.filter.type()) << " " << s.filter.width() << ", epsilon " << s.epsilon;
    if (s.volumeSteps.empty()) {
        os << ", volume step " << s.volumeStep;
    } else {
        os << ", volume steps";
        if (s.autoVolumeStep) {
            os << " auto (error " << autoVolumeStepBudget(s) << ")";
        }
        for (const double h : s.volumeSteps) {
            os << " " << h;
        }
    }
    os << ", cutoff " << s.cutoff << ", seed " << s.seed;
    return os.str();
}

// Buckets are tiles, or quarters, sixteenths... of tiles when a worker's sample functions
// (bucket plus filter margin, times samples per pixel) would exceed MAX_BUCKET_SAMPLES; only
// those of the tiles the settings' tile list asks for, cut to the settings' region, in
// row-major order.
std::vector<Bucket> makeBuckets(const BakeSettings& settings, int bucketSize)
{
    std::vector<Bucket> buckets;
    const PixelRect all{0, 0, settings.width, settings.height};
    const PixelRect region = settings.region.empty() ? all : settings.region.intersect(all);
    const int t = settings.tileSize;
    const int tilesX = (settings.width + t - 1) / t;
    auto inTiles = [&](int x, int y) {
        return settings.tiles.empty() ||
               std::find(settings.tiles.begin(), settings.tiles.end(), (y / t) * tilesX + x / t) != settings.tiles.end();
    };
    for (int y = region.y0 / bucketSize * bucketSize; y < region.y1; y += bucketSize) {
        for (int x = region.x0 / bucketSize * bucketSize; x < region.x1; x += bucketSize) {
            const PixelRect cut = PixelRect{x, y, x + bucketSize, y + bucketSize}.intersect(region);
            if (!cut.empty() && inTiles(x, y)) {
                buckets.push_back({cut.x0, cut.y0, cut.x1, cut.y1});
            }
        }
    }
    return buckets;
}

// Each bucket's expected cost, from a few probe rays through it (about 16 per 32 x 32 bucket:
// a thousandth of the bake's rays at 4 x 4 samples), and what the probes met.
std::vector<double> probeBuckets(const BakeScene& scene, const BakeSettings& settings, const Baker& baker,
                                 const std::vector<Bucket>& buckets, ProbeStats* stats)
{
    Worker probe(scene.volumes ? scene.volumes->channels() : 1, settings.cutoff);
    if (scene.surfaces) {
        probe.tracer = scene.surfaces->makeTracer(settings.trace);
    }
    if (scene.volumes) {
        probe.marcher = settings.volumeSteps.empty() ? scene.volumes->makeMarcher(settings.volumeStep)
                                                     : scene.volumes->makeMarcher(settings.volumeSteps);
    }
    // 16 rays a bucket, fewer on huge maps (at most about a million probe rays, none beyond a
    // million buckets); probe pixels
    // k x k a bucket on small maps (at least 256 in all), on large ones every stride-th bucket
    // (at most about 4096 in all).
    const std::size_t n = buckets.size();
    const int grid = n <= 65536 ? 4 : n <= 262144 ? 2 : n <= 1048576 ? 1 : 0; // 0: equal weights
    const int perBucket = std::max(1, static_cast<int>(std::ceil(std::sqrt(256.0 / double(std::max<std::size_t>(n, 1))))));
    const std::size_t stride = std::max<std::size_t>(1, (n + 4095) / 4096);
    std::vector<double> cost;
    cost.reserve(n);
    for (std::size_t i = 0; i < n; ++i) {
        if (settings.cancel && settings.cancel->load()) {
            DSM_THROW(InterruptedError, "interrupted");
        }
        cost.push_back(baker.probeCost(buckets[i], grid, probe, stats, i % stride == 0 ? perBucket : 0));
    }
    return cost;
}

// Refuses, before anything is allocated or traced, a bake that cannot fit: more buckets
// than a vector of them should hold, or workers whose sample functions alone (a bucket and
// its filter margin, times the samples per pixel, 64 bytes each when empty) exceed 80% of
// this machine's memory (a 1-pixel bucket under a 64 x 64-sample, 64-pixel-wide filter is 17
// million samples).
void checkBakeFits(const BakeSettings& settings, const Baker& baker)
{
    const int bucket = baker.bucketSize(settings.tileSize, !settings.tiles.empty());
    const double buckets = std::ceil(double(settings.width) / bucket) * std::ceil(double(settings.height) / bucket);
    if (buckets > 1e8) {
        DSM_THROW(ValueError, "a " << settings.width << " x " << settings.height << " map at " << settings.samples << " x "
                                   << settings.samples << " samples is cut into " << buckets
                                   << " buckets, more than 10^8: lower the samples or the resolution");
    }
    const double side = double(bucket) + 2.0 * baker.margin();
    const int threads = threadsFor(settings.threads);
    const double floor = double(threads) * side * side * baker.samplesPerPixel() * 64.0 + buckets * 16.0;
    const double memory = double(::sysconf(_SC_PHYS_PAGES)) * double(::sysconf(_SC_PAGE_SIZE));
    if (memory > 0.0 && floor > 0.8 * memory) {
        DSM_THROW(ValueError, "the bake needs at least " << floor / double(1ull << 30) << " GiB for its "
                                                         << threads << " workers' samples (a filter "
                                                         << settings.filter.width() << " pixels wide at "
                                                         << settings.samples << " x " << settings.samples
                                                         << " samples), more than 80% of this machine's "
                                                         << memory / double(1ull << 30)
                                                         << " GiB: lower the samples, the filter width or the threads");
    }
}

// The settings a bake runs with: checked, automatic volume steps resolved.
BakeSettings resolvedSettings(const BakeScene& scene, const BakeSettings& requested)
{
    checkSettings(requested);
    BakeSettings settings = requested;
    resolveAutoVolumeSteps(scene, settings);
    if (scene.volumes && !settings.volumeSteps.empty() && settings.volumeSteps.size() != scene.volumes->volumeCount()) {
        DSM_THROW(ValueError, settings.volumeSteps.size() << " volume steps for a scene of "
                                                          << scene.volumes->volumeCount() << " volumes");
    }
    return settings;
}

} // namespace


PixelRect mapPart(int width, int height, int tileSize, int part, int parts)
{
    if (parts < 1 || part < 0 || part >= parts || width < 1 || height < 1 || tileSize < 1) {
        DSM_THROW(ValueError, "part " << part + 1 << " of " << parts << " is not a part of a map");
    }
    const int tilesX = (width + tileSize - 1) / tileSize, tilesY = (height + tileSize - 1) / tileSize;
    // The grid whose pieces are the most nearly square, of those the tiles allow.
    int columns = 0;
    double best = INFINITY;
    for (int c = 1; c <= parts; ++c) {
        const int r = parts / c;
        if (c * r != parts || c > tilesX || r > tilesY) {
            continue;
        }
        const double aspect = std::abs(std::log((double(width) / c) / (double(height) / r)));
        if (aspect < best) {
            best = aspect;
            columns = c;
        }
    }
    if (columns == 0) {
        DSM_THROW(ValueError, "a " << width << " x " << height << " map has " << tilesX << " x " << tilesY << " tiles of "
                                   << tileSize << " pixels, too few to cut into " << parts
                                   << " parts along tile edges: use fewer parts or smaller tiles");
    }
    const int rows = parts / columns;
    auto edge = [&](int k, int n, int tiles, int size) { // the k-th of n cuts, on a tile edge
        return std::min(size, static_cast<int>((static_cast<long long>(tiles) * k + n / 2) / n) * tileSize);
    };
    const int i = part % columns, j = part / columns;
    return {edge(i, columns, tilesX, width), edge(j, rows, tilesY, height), edge(i + 1, columns, tilesX, width),
            edge(j + 1, rows, tilesY, height)};
}

void useFloat32IfEpsilonIsBelowHalfRounding(BakeSettings& s)
{
    if (s.valueEncoding == ValueEncoding::Float16 && s.epsilon < HALF_ROUNDING_IN_UNIT_INTERVAL) {
        s.valueEncoding = ValueEncoding::Float32;
    }
}

void setVolumeStep(BakeSettings& s, double step)
{
    const double ratio = step / s.volumeStep;
    for (double& h : s.volumeSteps) {
        h *= ratio;
    }
    s.volumeStep = step;
}

double autoVolumeStepBudget(const BakeSettings& s)
{
    if (s.autoVolumeStepError > 0.0) {
        return s.autoVolumeStepError;
    }
    return std::clamp(0.5 * static_cast<double>(s.epsilon), 5e-4, 0.05);
}

std::vector<VolumeStepChoice> resolveAutoVolumeSteps(const BakeScene& scene, BakeSettings& s)
{
    if (!s.autoVolumeStep || !s.volumeSteps.empty() || !scene.volumes || scene.volumes->volumeCount() == 0) {
        return {};
    }
    LightDesc light = scene.light;
    if (light.type == LightType::Point) {
        // One choice for all six faces (so that they agree where they overlap): the face's
        // that looks at the middle of the scene.
        Vec3 lo, hi;
        int face = 0;
        if (rayStartBounds(scene.surfaces, scene.volumes, lo, hi)) {
            face = cubeFaceOf((lo + hi) * 0.5 - light.from);
        }
        light = cubeFaceLight(light, face, s.width);
    }
    std::vector<VolumeStepChoice> choices = scene.volumes->chooseSteps(autoVolumeStepBudget(s), light);
    s.volumeSteps.clear();
    double finest = INFINITY;
    for (const VolumeStepChoice& c : choices) {
        s.volumeSteps.push_back(c.step);
        finest = std::min(finest, c.step);
    }
    s.volumeStep = finest;
    return choices;
}

namespace {

BakeSummary bakeImage(const BakeScene& scene, const BakeSettings& requested, const std::string& outputPath,
                      const BakeProgressCallback& progress)
{
    const auto start = std::chrono::steady_clock::now();
    const BakeSettings settings = resolvedSettings(scene, requested);
    const Baker baker(scene, settings);
    checkBakeFits(settings, baker);

    DtexWriterSettings ws;
    ws.width = settings.width;
    ws.height = settings.height;
    ws.tileWidth = ws.tileHeight = settings.tileSize;
    ws.channels = baker.channels();
    ws.valueEncoding = settings.valueEncoding;
    ws.compression = settings.compression;
    ws.compressionLevel = settings.compressionLevel;
    ws.worldToLight = baker.light().worldToLight();
    ws.lightToRaster = baker.light().lightToRaster();
    ws.epsilon = settings.epsilon;
    ws.interpretation = settings.interpretation;
    ws.metadata = settings.metadata;
    ws.metadata.emplace_back("bake", describeSettings(settings));
    // What readers need to look the map up well (DeepShadowMap reads both): the bake's filter,
    // whose footprint a surface's own step is spread over (the self-shadowing bias grows with
    // it), and the lookup filter recommended (bilinear).
    ws.metadata.emplace_back("filter", settings.filter.name());
    if (settings.shutterClose > settings.shutterOpen) {
        std::ostringstream shutter;
        shutter.precision(17);
        shutter << settings.shutterOpen << " " << settings.shutterClose;
        ws.metadata.emplace_back("shutter", shutter.str());
    }
    ws.metadata.emplace_back("lookup_filter", PixelFilter(FilterType::Triangle, 2.0).name());
    ws.metadata.emplace_back("light", baker.light().toString());
    if (!settings.region.empty()) {
        // What `dsm stitch` needs beyond the header: which pixels this part holds, and how
        // the whole map's tiles are compressed (the stitch encodes shared tiles again).
        const BakeSettings::Region& r = settings.region;
        std::ostringstream region;
        region << r.x0 << " " << r.y0 << " " << r.x1 << " " << r.y1;
        ws.metadata.emplace_back("region", region.str());
        // The level it used, not "the default": a stitch by another version encodes alike.
        const int level = compressionLevelUsed(settings.compression, settings.compressionLevel);
        ws.metadata.emplace_back("region_compression", std::string(toString(settings.compression)) +
                                                           (level != 0 ? " " + std::to_string(level) : ""));
        ws.region = settings.region;
    }
    if (baker.light().depthOrigin() != 0.0) {
        std::ostringstream origin;
        origin.precision(17);
        origin << baker.light().depthOrigin();
        ws.metadata.emplace_back("depth_origin", origin.str());
    }
    std::optional<DtexWriter> writer;
    if (!settings.traceOnly) {
        writer.emplace(outputPath, ws);
    }

    const std::vector<Bucket> buckets = makeBuckets(settings, baker.bucketSize(settings.tileSize, !settings.tiles.empty()));
    const int threadCount = threadsFor(settings.threads);

    BakeSummary summary;
    summary.width = settings.width;
    summary.height = settings.height;
    summary.channels = baker.channels();
    std::atomic<std::size_t> nextBucket{0};
    std::atomic<bool> failed{false};
    std::mutex mutex; // guards summary, firstError, done and the progress callback
    std::exception_ptr firstError;
    std::size_t done = 0;
    // Progress weighs each bucket by its expected cost, probed before the bake.
    std::vector<double> bucketCost;
    double costTotal = 0.0, costDone = 0.0;
    if (progress) {
        bucketCost = probeBuckets(scene, settings, baker, buckets, nullptr);
        for (const double c : bucketCost) {
            costTotal += c;
        }
    }

    auto work = [&]() {
        try {
            Worker w(scene.volumes ? scene.volumes->channels() : 1, settings.cutoff);
            if (scene.surfaces) {
                w.tracer = scene.surfaces->makeTracer(settings.trace);
            }
            if (scene.volumes) {
                w.marcher = settings.volumeSteps.empty() ? scene.volumes->makeMarcher(settings.volumeStep)
                                                         : scene.volumes->makeMarcher(settings.volumeSteps);
            }
            // Buckets are taken in row-major order, so tiles complete nearly in file order
            // and the writer buffers few of them.
            while (!failed) {
                if (settings.cancel && settings.cancel->load()) {
                    DSM_THROW(InterruptedError, "interrupted");
                }
                const std::size_t b = nextBucket++;
                if (b >= buckets.size()) {
                    break;
                }
                baker.bakeBucket(buckets[b], w, writer ? &*writer : nullptr);
                std::lock_guard<std::mutex> lock(mutex);
                ++done;
                if (progress) {
                    costDone += bucketCost[b];
                    progress({done, buckets.size(),
                              std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(),
                              done == buckets.size() ? 1.0 : std::min(1.0, costDone / costTotal)});
                }
            }
            std::lock_guard<std::mutex> lock(mutex);
            summary.rays += w.raysTraced;
            summary.refinedPixels += w.refined;
            summary.pixels += w.pixels;
            summary.sampleNodes += w.sampleNodes;
            summary.nodesBeforeCompression += w.nodesBefore;
            summary.nodesAfterCompression += w.nodesAfter;
            summary.maxCompressionError = std::max(summary.maxCompressionError, w.maxError);
            if (w.tracer) {
                summary.surface += w.tracer->stats();
            }
            if (w.marcher) {
                summary.volume.rays += w.marcher->stats().rays;
                summary.volume.samples += w.marcher->stats().samples;
                summary.volume.earlyExits += w.marcher->stats().earlyExits;
            }
        } catch (...) {
            failed = true;
            std::lock_guard<std::mutex> lock(mutex);
            if (!firstError) {
                firstError = std::current_exception();
            }
        }
    };
#ifdef DSM_THREAD_SANITIZER
    runOnThreads(threadCount, work);
#else
    // TBB's workers (shared with Embree and OpenVDB, so nothing is oversubscribed), each
    // pulling the next bucket: row-major completion, where TBB's own range splitting would
    // hand the threads distant halves of the image and make the writer buffer them.
    tbb::task_arena arena(threadCount);
    arena.execute([&] { tbb::parallel_for(0, threadCount, [&](int) { work(); }, tbb::simple_partitioner()); });
#endif
    if (firstError) {
        std::rethrow_exception(firstError); // the writer's destructor removes its temporary file
    }
    if (writer) {
        writer->finish();
        std::error_code ec;
        summary.fileBytes = std::filesystem::file_size(outputPath, ec);
        summary.removedStaleFiles = writer->removedStaleFiles();
    }
    summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return summary;
}

BakeEstimate estimateImage(const BakeScene& scene, const BakeSettings& requested)
{
    const BakeSettings settings = resolvedSettings(scene, requested);
    const Baker baker(scene, settings);
    checkBakeFits(settings, baker);
    const std::vector<Bucket> buckets = makeBuckets(settings, baker.bucketSize(settings.tileSize, !settings.tiles.empty()));
    ProbeStats probes;
    probeBuckets(scene, settings, baker, buckets, &probes);
    BakeEstimate e;
    e.channels = baker.channels();
    const int margin = BucketFilter::margin(settings.filter);
    const double spp = double(settings.samples) * settings.samples;
    double largestBucketRays = 0.0;
    // A margin pixel's samples are traced where they reach the bucket (Baker::
    // addPixelToBatch): counted one by one, exactly, up to 2^24 margin samples in all;
    // beyond that every stride-th margin pixel stands for the others.
    double marginPixels = 0.0;
    for (const Bucket& b : buckets) {
        marginPixels += double(b.x1 - b.x0 + 2 * margin) * double(b.y1 - b.y0 + 2 * margin) -
                        double(b.x1 - b.x0) * double(b.y1 - b.y0);
    }
    const int stride = static_cast<int>(std::clamp(std::ceil(marginPixels * spp / double(1u << 24)), 1.0, 1e9));
    for (const Bucket& b : buckets) {
        const double w = b.x1 - b.x0, h = b.y1 - b.y0;
        e.pixels += static_cast<std::uint64_t>(w * h);
        const double inMargin = (w + 2 * margin) * (h + 2 * margin) - w * h;
        double rays = w * h * spp;
        if (inMargin > 0.0) {
            const auto [traced, seen] = baker.marginSamples(b, stride);
            rays += stride == 1 ? double(traced) : std::round(inMargin * spp * double(traced) / double(seen));
        }
        e.rays += static_cast<std::uint64_t>(rays);
        largestBucketRays = std::max(largestBucketRays, rays);
    }
    const double perRay = probes.rays > 0 ? probes.sampleNodes / probes.rays : 0.0;
    const double perPixel = probes.pixels > 0 ? probes.storedNodes / probes.pixels : 0.0;
    e.sampleNodes = perRay * double(e.rays);
    e.storedNodes = perPixel * double(e.pixels);
    const double valueBytes = settings.valueEncoding == ValueEncoding::Float16 ? 2.0 : 4.0;
    const double nodeBytes = 4.0 + valueBytes * e.channels;
    const double tiles = std::ceil(double(settings.width) / settings.tileSize) *
                         std::ceil(double(settings.height) / settings.tileSize);
    // docs/FORMAT.md: per pixel an 8-byte offset and a 4-byte count, per tile 16 bytes of
    // header and 48 of table entry; tile compression (zlib, zstd) only makes it smaller.
    e.fileBytes = static_cast<std::uint64_t>(e.storedNodes * nodeBytes + double(e.pixels) * 12.0 + tiles * 64.0 +
                                             4096.0);
    // Working memory: each worker's sample functions of its largest bucket (16 bytes a node
    // with the vectors' overhead), and tiles waiting in the writer (about two rows of them).
    const int threads = threadsFor(settings.threads);
    const double tilesPerRow = std::ceil(double(settings.width) / settings.tileSize);
    e.memoryBytes = static_cast<std::uint64_t>(threads * largestBucketRays * (perRay * 4.0 * (1 + e.channels) + 64.0) +
                                               2.0 * tilesPerRow * settings.tileSize * settings.tileSize *
                                                   (perPixel * nodeBytes + 4.0));
    return e;
}

// A point light's map: its six cube faces, each baked as the square spot light
// cubeFaceLight gives, then written together as an image set named by the faces.

void checkCubeSettings(const BakeSettings& s)
{
    if (s.width != s.height) {
        DSM_THROW(ValueError, "a point light's cube faces are square: the resolution is " << s.width << " x " << s.height
                                                                                          << "; give one number");
    }
    if (!s.region.empty() || !s.tiles.empty()) {
        DSM_THROW(ValueError, "region and tile bakes are of one image; a point light's map has six faces");
    }
}

// The face's scene: the point light replaced by the face's spot.
BakeScene faceScene(const BakeScene& scene, int face, int resolution)
{
    BakeScene f = scene;
    f.light = cubeFaceLight(scene.light, face, resolution);
    return f;
}

// One volume step for all faces, so that faces agree where they overlap.
BakeSettings cubeSettings(const BakeScene& scene, const BakeSettings& requested)
{
    checkCubeSettings(requested);
    BakeSettings s = requested;
    resolveAutoVolumeSteps(scene, s);
    return s;
}

BakeSummary bakeCube(const BakeScene& scene, const BakeSettings& requested, const std::string& outputPath,
                     const BakeProgressCallback& progress)
{
    const auto start = std::chrono::steady_clock::now();
    const BakeSettings settings = cubeSettings(scene, requested);
    BakeSummary total;
    if (!settings.traceOnly) {
        total.removedStaleFiles = removeStaleTemporaries(outputPath);
    }
    // Each face goes to a temporary file of the output (removed whatever happens; a killed
    // bake's are found by the next one's clean-up), then all six into the image set.
    TemporaryFiles temporaries;
    std::vector<std::pair<std::string, std::string>> faces;
    for (int face = 0; face < CUBE_FACES; ++face) {
        BakeSettings s = settings;
        s.metadata.emplace_back("cube_face", cubeFaceName(face));
        BakeProgressCallback faceProgress;
        if (progress) {
            faceProgress = [&, face](const BakeProgress& p) {
                BakeProgress all = p;
                all.bucketsDone = face * p.bucketsTotal + p.bucketsDone;
                all.bucketsTotal = CUBE_FACES * p.bucketsTotal;
                all.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
                all.fraction = (face + p.fraction) / CUBE_FACES;
                progress(all);
            };
        }
        std::string path;
        if (!settings.traceOnly) {
            path = temporaries.add(outputPath);
            faces.emplace_back(cubeFaceName(face), path);
        }
        const BakeSummary f = bakeImage(faceScene(scene, face, settings.width), s, path, faceProgress);
        total.width = f.width;
        total.height = f.height;
        total.channels = std::max(total.channels, f.channels);
        total.pixels += f.pixels;
        total.rays += f.rays;
        total.refinedPixels += f.refinedPixels;
        total.surface += f.surface;
        total.volume.rays += f.volume.rays;
        total.volume.samples += f.volume.samples;
        total.volume.earlyExits += f.volume.earlyExits;
        total.sampleNodes += f.sampleNodes;
        total.nodesBeforeCompression += f.nodesBeforeCompression;
        total.nodesAfterCompression += f.nodesAfterCompression;
        total.maxCompressionError = std::max(total.maxCompressionError, f.maxCompressionError);
    }
    if (!settings.traceOnly) {
        if (settings.cancel && settings.cancel->load()) {
            DSM_THROW(InterruptedError, "interrupted");
        }
        writeDtexImageSet(outputPath, faces);
        std::error_code ec;
        total.fileBytes = std::filesystem::file_size(outputPath, ec);
    }
    total.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return total;
}

} // namespace

BakeSummary bake(const BakeScene& scene, const BakeSettings& settings, const std::string& outputPath,
                 const BakeProgressCallback& progress)
{
    if (scene.light.type == LightType::Point) {
        return bakeCube(scene, settings, outputPath, progress);
    }
    return bakeImage(scene, settings, outputPath, progress);
}

BakeEstimate estimateBake(const BakeScene& scene, const BakeSettings& requested)
{
    if (scene.light.type != LightType::Point) {
        return estimateImage(scene, requested);
    }
    const BakeSettings settings = cubeSettings(scene, requested);
    BakeEstimate total;
    for (int face = 0; face < CUBE_FACES; ++face) {
        const BakeEstimate e = estimateImage(faceScene(scene, face, settings.width), settings);
        total.pixels += e.pixels;
        total.rays += e.rays;
        total.channels = std::max(total.channels, e.channels);
        total.sampleNodes += e.sampleNodes;
        total.storedNodes += e.storedNodes;
        total.fileBytes += e.fileBytes;
        total.memoryBytes = std::max(total.memoryBytes, e.memoryBytes); // one face at a time
    }
    total.fileBytes += DTEX_IMAGE_SET_HEADER_SIZE + CUBE_FACES * (DTEX_IMAGE_ENTRY_SIZE + 8);
    return total;
}

} // namespace dsm

// The cost probes: a few rays through every bucket before a bake, traced as the bake traces
// its samples (Baker::traceBatch), for the progress weights and for estimateBake.

#include "bake/detail/Baker.h"

#include "core/Compressor.h"
#include "core/Error.h"
#include "core/VisibilityMerge.h"

#include <algorithm>
#include <cmath>

namespace dsm {
namespace detail {

double Baker::probeCost(const Bucket& b, int grid, Worker& w, ProbeStats* stats, int probePixels) const
{
    // The probes' worker bakes no bucket: its sample slots hold the probe rays' functions.
    const int count = grid * grid;
    w.samples.resize(static_cast<std::size_t>(count), TransmittanceFunction(1));
    for (int k = 0; k < count; ++k) {
        const double x = b.x0 + (b.x1 - b.x0) * ((k % grid) + 0.5) / grid;
        const double y = b.y0 + (b.y1 - b.y0) * ((k / grid) + 0.5) / grid;
        w.batch.push_back({x, y, 0.0f, k});
    }
    // The whole ray is marched: a bucket's cost counts the smoke behind its walls too (it
    // always has, and the progress weights are calibrated on it).
    const std::uint64_t surfaceNodes = w.surfaceNodes, volumeNodes = w.volumeNodes;
    traceBatch(w.samples.data(), w, VolumeMarch::WholeRay);
    double cost = 1.0;
    cost += double(w.surfaceNodes - surfaceNodes);
    cost += double(w.volumeNodes - volumeNodes);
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

// For estimates: the pixel around raster (cx, cy), its samples traced on a regular grid over
// the filter's footprint (samples x width per side) and merged with equal weights, as its
// stored function merges the samples it reaches; its sample and compressed nodes added to
// @a stats.
void Baker::probePixel(double cx, double cy, Worker& w, ProbeStats& stats) const
{
    const double footprint = std::max(1.0, mSettings.filter.width());
    // At most 64 x 64 rays: a 64 x 64-sample pixel under a wide filter is sampled sparser.
    const int n = std::clamp(static_cast<int>(std::lround(mSettings.samples * footprint)), 1, 64);
    w.samples.resize(static_cast<std::size_t>(n) * n, TransmittanceFunction(1));
    for (int k = 0; k < n * n; ++k) {
        const int i = k % n, j = k / n;
        w.batch.push_back({cx + footprint * ((i + 0.5) / n - 0.5), cy + footprint * ((j + 0.5) / n - 0.5), 0.0f, k});
    }
    const std::uint64_t sampleNodes = w.sampleNodes;
    traceBatch(w.samples.data(), w, VolumeMarch::WholeRay);
    stats.rays += double(n) * n;
    stats.sampleNodes += double(w.sampleNodes - sampleNodes);
    const std::vector<float> weights(w.samples.size(), 1.0f);
    stats.pixels += 1;
    stats.storedNodes += double(compress(mergeVisibility(w.samples, weights), mSettings.epsilon).size());
}

// 16 rays a bucket (about 16 per 32 x 32 bucket: a thousandth of the bake's rays at 4 x 4
// samples), fewer on huge maps (at most about a million probe rays, none beyond a million
// buckets); probe pixels k x k a bucket on small maps (at least 256 in all), on large ones
// every stride-th bucket (at most about 4096 in all).
std::vector<double> probeBuckets(const BakeScene& scene, const BakeSettings& settings, const Baker& baker,
                                 const std::vector<Bucket>& buckets, ProbeStats* stats)
{
    Worker probe(scene, settings);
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

} // namespace detail
} // namespace dsm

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

// For estimates: the pixel holding raster (cx, cy), filtered as the bake filters it: the
// samples of its own and its neighbours' patterns that its filter weighs (at most about
// 4096 rays: beyond that every k-th sample of each pixel), merged with their filter weights.
// Its sample and stored nodes are added to @a stats and its stored function kept there, so
// the estimate's nodes and its compressed bytes see the bake's own jitter and weights.
void Baker::probePixel(double cx, double cy, Worker& w, ProbeStats& stats) const
{
    const int px = static_cast<int>(std::floor(cx)), py = static_cast<int>(std::floor(cy));
    const PixelFilter& filter = mSettings.filter;
    const double r = filter.radius();
    const int m = mMargin;
    const int spp = mPattern.samplesPerPixel();
    const int neighbours = (2 * m + 1) * (2 * m + 1);
    const int stride = std::max(1, (spp * neighbours + 4095) / 4096);
    std::vector<float> weights;
    w.samples.clear();
    for (int qy = py - m; qy <= py + m; ++qy) {
        for (int qx = px - m; qx <= px + m; ++qx) {
            for (int k = 0; k < spp; k += stride) {
                double u = 0.0, v = 0.0;
                mPattern.offset(qx, qy, k, u, v);
                const double dx = qx + u - (px + 0.5), dy = qy + v - (py + 0.5);
                if (std::abs(dx) > r || std::abs(dy) > r) {
                    continue;
                }
                const double weight = filter.weight(dx, dy);
                if (weight <= 0.0) {
                    continue;
                }
                const float time = mMoving ? static_cast<float>(mPattern.time(qx, qy, k)) : 0.0f;
                w.batch.push_back({qx + u, qy + v, time, static_cast<int>(weights.size())});
                weights.push_back(static_cast<float>(weight));
            }
        }
    }
    w.samples.resize(weights.size(), TransmittanceFunction(1));
    const std::uint64_t sampleNodes = w.sampleNodes;
    traceBatch(w.samples.data(), w, VolumeMarch::WholeRay);
    stats.rays += double(weights.size());
    stats.sampleNodes += double(w.sampleNodes - sampleNodes);
    stats.pixels += 1;
    stats.stored.push_back(weights.empty() ? VisibilityFunction(1)
                                           : compress(mergeVisibility(w.samples, weights), mCompression));
    stats.storedNodes += double(stats.stored.back().size());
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

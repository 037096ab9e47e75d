// The cost probes: a few rays through every bucket before a bake, for the progress weights
// and for estimateBake.

#include "bake/detail/Baker.h"

#include "core/Compressor.h"
#include "core/Error.h"
#include "core/ProductMerge.h"
#include "core/VisibilityMerge.h"

#include <algorithm>
#include <cmath>

namespace dsm {
namespace detail {

double Baker::probeCost(const Bucket& b, int grid, Worker& w, ProbeStats* stats, int probePixels) const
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

// For estimates: the pixel around raster (cx, cy), its samples traced on a regular grid over
// the filter's footprint (samples x width per side) and merged with equal weights, as its
// stored function merges the samples it reaches; its sample and compressed nodes added to
// @a stats.
void Baker::probePixel(double cx, double cy, Worker& w, ProbeStats& stats) const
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

// Throughput of the core algorithms: nodes per second for the visibility merge and the
// compressor at several sizes. The merge should cost O(N log n) for N nodes over n functions:
// nodes/s falls only slowly (log n) as n grows, and stays flat as m (nodes per function) grows.

#include "core/Compressor.h"
#include "core/SurfaceTransmittance.h"
#include "core/VisibilityMerge.h"
#include "core/VolumeTransmittance.h"

#include <benchmark/benchmark.h>

#include <cmath>
#include <random>

using namespace dsm;

namespace {

// n sample functions of about m nodes each: semi-transparent layers at random depths plus a
// smoke slab, like a hair-and-smoke pixel.
std::vector<TransmittanceFunction> makeSamples(int n, int m, unsigned seed)
{
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> depth(0.0f, 100.0f), opacity(0.01f, 0.2f);
    std::vector<TransmittanceFunction> samples;
    for (int k = 0; k < n; ++k) {
        std::vector<SurfaceHit> hits(static_cast<std::size_t>(m / 2));
        for (SurfaceHit& h : hits) {
            const float o = opacity(rng);
            h = SurfaceHit{depth(rng), {o, o, o}};
        }
        samples.push_back(surfaceTransmittance(hits, 1));
    }
    return samples;
}

// The O(m n^2) resampling the seed warns against: at each of the N depths, evaluate all n.
VisibilityFunction naiveMerge(const std::vector<TransmittanceFunction>& samples)
{
    std::vector<float> depths;
    for (const auto& s : samples) {
        depths.insert(depths.end(), s.depths().begin(), s.depths().end());
    }
    std::sort(depths.begin(), depths.end());
    VisibilityFunction v(1);
    const double w = 1.0 / static_cast<double>(samples.size());
    for (float z : depths) {
        double sum = 0.0;
        for (const auto& s : samples) {
            sum += w * s.evaluate(z);
        }
        v.appendUniform(z, static_cast<float>(sum));
    }
    return v;
}

std::int64_t totalNodes(const std::vector<TransmittanceFunction>& samples)
{
    std::int64_t n = 0;
    for (const auto& s : samples) {
        n += static_cast<std::int64_t>(s.size());
    }
    return n;
}

void BM_VisibilityMerge(benchmark::State& state)
{
    const auto samples = makeSamples(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)), 1);
    const std::vector<float> weights(samples.size(), 1.0f);
    for (auto _ : state) {
        benchmark::DoNotOptimize(mergeVisibility(samples, weights));
    }
    state.SetItemsProcessed(state.iterations() * totalNodes(samples));
    state.SetLabel("nodes/s; n functions x m nodes");
}
BENCHMARK(BM_VisibilityMerge)->ArgsProduct({{4, 16, 64, 256}, {16, 64, 256}});

void BM_NaiveMerge(benchmark::State& state)
{
    const auto samples = makeSamples(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)), 1);
    for (auto _ : state) {
        benchmark::DoNotOptimize(naiveMerge(samples));
    }
    state.SetItemsProcessed(state.iterations() * totalNodes(samples));
}
BENCHMARK(BM_NaiveMerge)->ArgsProduct({{4, 16, 64}, {16, 64}});

void BM_Compress(benchmark::State& state)
{
    // A pixel's visibility from 64 samples of n/64 hits each.
    const auto samples = makeSamples(64, static_cast<int>(state.range(0)) / 32, 2);
    const VisibilityFunction v = mergeVisibility(samples, std::vector<float>(samples.size(), 1.0f));
    const float eps = static_cast<float>(state.range(1)) / 1000.0f;
    std::size_t out = 0;
    for (auto _ : state) {
        const VisibilityFunction c = compress(v, eps);
        out = c.size();
        benchmark::DoNotOptimize(c);
    }
    state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(v.size()));
    state.counters["in_nodes"] = static_cast<double>(v.size());
    state.counters["out_nodes"] = static_cast<double>(out);
}
BENCHMARK(BM_Compress)->ArgsProduct({{256, 2048, 16384, 131072}, {0, 10, 50}});

void BM_CompressSmoke(benchmark::State& state)
{
    VolumeTransmittanceBuilder builder(1);
    builder.beginSegment();
    const int n = static_cast<int>(state.range(0));
    for (int i = 0; i < n; ++i) {
        const double z = i * (10.0 / n);
        const float sigma = static_cast<float>(0.3 + 0.25 * std::sin(z * 2.0));
        builder.addSample(z, &sigma);
    }
    const VisibilityFunction v = builder.finish();
    std::size_t out = 0;
    for (auto _ : state) {
        const VisibilityFunction c = compress(v, 0.01f);
        out = c.size();
        benchmark::DoNotOptimize(c);
    }
    state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(v.size()));
    state.counters["out_nodes"] = static_cast<double>(out);
}
BENCHMARK(BM_CompressSmoke)->Arg(1000)->Arg(10000)->Arg(100000);

} // namespace

BENCHMARK_MAIN();

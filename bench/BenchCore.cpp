// Throughput of the core algorithms: nodes per second for the visibility merge and the
// compressor at several sizes. The merge should cost O(N log n) for N nodes over n functions:
// nodes/s falls only slowly (log n) as n grows, and stays flat as m (nodes per function) grows.

#include "core/Compressor.h"
#include "core/SurfaceTransmittance.h"
#include "core/VisibilityMerge.h"
#include "core/VolumeTransmittance.h"

#include "HeapMerge.h"

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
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

std::vector<const TransmittanceFunction*> pointersTo(const std::vector<TransmittanceFunction>& functions)
{
    std::vector<const TransmittanceFunction*> pointers;
    for (const auto& f : functions) {
        pointers.push_back(&f);
    }
    return pointers;
}

void BM_VisibilityMerger(benchmark::State& state)
{
    // As the bake merges: one merger and one output function reused pixel after pixel.
    const auto samples = makeSamples(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)), 1);
    const std::vector<const TransmittanceFunction*> pointers = pointersTo(samples);
    const std::vector<float> weights(samples.size(), 1.0f);
    VisibilityMerger merger;
    VisibilityFunction out(1);
    for (auto _ : state) {
        merger.merge(pointers, weights, out);
        benchmark::DoNotOptimize(out);
    }
    state.SetItemsProcessed(state.iterations() * totalNodes(samples));
}
BENCHMARK(BM_VisibilityMerger)->ArgsProduct({{4, 16, 64, 144, 256}, {16, 64}});

// The merger against the heap merge it replaced, side by side in this process: alternating
// timed rounds of each, medians of 7, and the ratio (with a check that both agree bit for
// bit). 144 functions is a width-2 Gaussian's 3 x 3 pixels of 4 x 4 samples.
void printMergeRatios()
{
    std::printf("visibility merge: reused VisibilityMerger vs the heap of cursors (median of 7 rounds)\n");
    std::printf("%10s %8s %14s %14s %8s\n", "functions", "nodes", "heap ns/node", "merger ns/node", "ratio");
    for (int n : {16, 64, 144, 256}) {
        const auto samples = makeSamples(n, 16, 3);
        const std::vector<const TransmittanceFunction*> pointers = pointersTo(samples);
        const std::vector<float> weights(samples.size(), 1.0f);
        VisibilityMerger merger;
        VisibilityFunction out(1);
        merger.merge(pointers, weights, out);
        if (!(out == bench::heapMergeVisibility(pointers, weights))) {
            std::printf("MISMATCH: the merger and the heap merge differ for %d functions\n", n);
        }
        const double nodes = static_cast<double>(totalNodes(samples));
        const int reps = std::max(1, static_cast<int>(2e6 / nodes));
        std::vector<double> heap, fast;
        for (int round = 0; round < 7; ++round) {
            auto t0 = std::chrono::steady_clock::now();
            for (int r = 0; r < reps; ++r) {
                benchmark::DoNotOptimize(bench::heapMergeVisibility(pointers, weights));
            }
            auto t1 = std::chrono::steady_clock::now();
            for (int r = 0; r < reps; ++r) {
                merger.merge(pointers, weights, out);
                benchmark::DoNotOptimize(out);
            }
            auto t2 = std::chrono::steady_clock::now();
            heap.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() / (reps * nodes));
            fast.push_back(std::chrono::duration<double, std::nano>(t2 - t1).count() / (reps * nodes));
        }
        std::sort(heap.begin(), heap.end());
        std::sort(fast.begin(), fast.end());
        std::printf("%10d %8.0f %14.2f %14.2f %8.3f\n", n, nodes, heap[3], fast[3], fast[3] / heap[3]);
    }
}

} // namespace

int main(int argc, char** argv)
{
    printMergeRatios();
    benchmark::Initialize(&argc, argv);
    if (benchmark::ReportUnrecognizedArguments(argc, argv)) {
        return 1;
    }
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}

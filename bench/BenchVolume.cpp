// Throughput of the volume stage on a real Houdini smoke plume (../shared/data/gaffer_smoke.vdb):
// 256 x 256 orthographic light rays from the side at a step of half a voxel (world units).
//   VolumeMarcher      our marcher into a VolumeTransmittanceBuilder (nodes, exp, spans, union)
//   RawOpenVDB         the peer: VolumeRayIntersector + BoxSampler at the same step, only
//                      accumulating optical depth (no function built)
//   NoSkipping         our marcher over the whole bounding box (no empty-space skipping)
//   EarlyExit          our marcher with a cutoff of 1e-4 (what the bake uses)
//   RawLeafSampler     the raw loop with the marcher's own trilinear lookup (leaf-direct,
//                      bit-identical to BoxSampler): what building the functions costs
// After the runs it prints the ratios: the marcher should reach >= 80% of the raw samples/s.

#include "core/VolumeTransmittance.h"
#include "volume/VdbVolumes.h"
#include "volume/detail/TrilinearSampler.h" // internal: only for the like-for-like baseline

#include <benchmark/benchmark.h>

#include <openvdb/openvdb.h>
#include <openvdb/io/File.h>
#include <openvdb/tools/Interpolation.h>
#include <openvdb/tools/RayIntersector.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

using namespace dsm;

namespace {

using IndexRay = openvdb::math::Ray<double>;
using Intersector = openvdb::tools::VolumeRayIntersector<
    openvdb::FloatGrid, openvdb::FloatTree::RootNodeType::ChildNodeType::LEVEL, IndexRay>;

constexpr int RAYS_PER_SIDE = 256;

struct Fixture
{
    bool ok = false;
    std::string path = std::string(DSM_SHARED_DATA_DIR) + "/gaffer_smoke.vdb";
    VolumeScene scene;
    openvdb::FloatGrid::Ptr grid;
    std::unique_ptr<Intersector> intersector;
    std::vector<Ray> rays;
    double step = 0.0; // world units
    double voxel = 0.0;
};

Fixture& fixture()
{
    static Fixture f = [] {
        Fixture x;
        if (!std::filesystem::exists(x.path)) {
            return x;
        }
        VdbVolumeDesc d;
        d.file = x.path;
        x.scene.addVdb(d);
        openvdb::initialize();
        openvdb::io::File file(x.path);
        file.open(false);
        x.grid = openvdb::gridPtrCast<openvdb::FloatGrid>(file.readGrid("density"));
        file.close();
        x.voxel = x.grid->voxelSize().x();
        x.step = 0.5 * x.voxel;
        x.intersector = std::make_unique<Intersector>(*x.grid, 1);
        Vec3 lo, hi;
        x.scene.bounds(lo, hi);
        for (int j = 0; j < RAYS_PER_SIDE; ++j) {
            for (int i = 0; i < RAYS_PER_SIDE; ++i) {
                Ray r;
                r.origin = Vec3(lo.x - 1.0, lo.y + (hi.y - lo.y) * (i + 0.5) / RAYS_PER_SIDE,
                                lo.z + (hi.z - lo.z) * (j + 0.5) / RAYS_PER_SIDE);
                r.direction = Vec3(1, 0, 0);
                x.rays.push_back(r);
            }
        }
        x.ok = true;
        return x;
    }();
    return f;
}

/// Best samples/s and rays/s of each benchmark's runs, for the ratios printed at the end.
struct Rates
{
    double samplesPerSecond = 0.0;
    double raysPerSecond = 0.0;
};
std::map<std::string, Rates>& rates()
{
    static std::map<std::string, Rates> r;
    return r;
}

bool skipIfMissing(benchmark::State& state)
{
    if (!fixture().ok) {
        state.SkipWithError(("gaffer_smoke.vdb not found at " + fixture().path +
                             " (real data is for development machines only)").c_str());
        return true;
    }
    return false;
}

void record(benchmark::State& state, const std::string& name, std::uint64_t samples, std::uint64_t rays,
            double seconds)
{
    state.counters["samples/s"] = benchmark::Counter(static_cast<double>(samples), benchmark::Counter::kIsRate);
    state.counters["rays/s"] = benchmark::Counter(static_cast<double>(rays), benchmark::Counter::kIsRate);
    state.counters["samples/ray"] = static_cast<double>(samples) / static_cast<double>(rays);
    // Best of the runs (with --benchmark_repetitions): the machine is shared, interference
    // only ever slows a run down.
    Rates& r = rates()[name];
    r.samplesPerSecond = std::max(r.samplesPerSecond, static_cast<double>(samples) / seconds);
    r.raysPerSecond = std::max(r.raysPerSecond, static_cast<double>(rays) / seconds);
}

void marchOurs(benchmark::State& state, const std::string& name, const VolumeMarchOptions& options, float cutoff)
{
    if (skipIfMissing(state)) {
        return;
    }
    Fixture& f = fixture();
    auto marcher = f.scene.makeMarcher(f.step, options);
    VolumeTransmittanceBuilder builder(1, cutoff);
    std::uint64_t rays = 0;
    std::size_t nodes = 0;
    TransmittanceFunction t(1); // reused, as the bake reuses each sample's function
    const auto start = std::chrono::steady_clock::now();
    for (auto _ : state) {
        for (const Ray& ray : f.rays) {
            marcher->march(ray, builder);
            builder.finish(t);
            nodes += t.size();
            benchmark::DoNotOptimize(t);
        }
        rays += f.rays.size();
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    record(state, name, marcher->stats().samples, rays, seconds);
    state.counters["nodes/ray"] = static_cast<double>(nodes) / static_cast<double>(rays);
}

void BM_VolumeMarcher(benchmark::State& state)
{
    marchOurs(state, "marcher", VolumeMarchOptions(), 0.0f);
}

void BM_NoSkipping(benchmark::State& state)
{
    VolumeMarchOptions options;
    options.skipEmptySpace = false;
    marchOurs(state, "noskip", options, 0.0f);
}

void BM_EarlyExit(benchmark::State& state)
{
    marchOurs(state, "earlyexit", VolumeMarchOptions(), 1e-4f);
}

template <bool LEAF_SAMPLER>
void rawMarch(benchmark::State& state, const char* name)
{
    if (skipIfMissing(state)) {
        return;
    }
    Fixture& f = fixture();
    Intersector intersector(*f.intersector); // a per-thread copy, as the marcher has
    auto acc = f.grid->getConstUnsafeAccessor();
    const double dt = 0.5; // half a voxel, in index units
    std::uint64_t samples = 0, rays = 0;
    double total = 0.0;
    const auto start = std::chrono::steady_clock::now();
    for (auto _ : state) {
        for (const Ray& ray : f.rays) {
            const openvdb::Vec3d eye = f.grid->worldToIndex(openvdb::Vec3d(ray.origin.x, ray.origin.y, ray.origin.z));
            const openvdb::Vec3d dir(ray.direction.x, ray.direction.y, ray.direction.z); // uniform voxels
            const IndexRay indexRay(eye, dir, 0.0, 1e300);
            if (!intersector.setIndexRay(indexRay)) {
                continue;
            }
            double tau = 0.0, t0 = 0.0, t1 = 0.0;
            while (intersector.march(t0, t1)) {
                for (double t = t0; t <= t1; t += dt) {
                    if constexpr (LEAF_SAMPLER) {
                        tau += dsm::detail::sampleTrilinear(acc, eye + dir * t);
                    } else {
                        tau += openvdb::tools::BoxSampler::sample(acc, eye + dir * t);
                    }
                    ++samples;
                }
            }
            total += tau * dt * f.voxel;
        }
        rays += f.rays.size();
        benchmark::DoNotOptimize(total);
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    record(state, name, samples, rays, seconds);
}

void BM_RawOpenVDB(benchmark::State& state)
{
    rawMarch<false>(state, "raw");
}

void BM_RawLeafSampler(benchmark::State& state)
{
    rawMarch<true>(state, "rawleaf");
}

BENCHMARK(BM_RawOpenVDB)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_VolumeMarcher)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_NoSkipping)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_EarlyExit)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_RawLeafSampler)->Unit(benchmark::kMillisecond)->UseRealTime();

} // namespace

int main(int argc, char** argv)
{
    benchmark::Initialize(&argc, argv);
    if (benchmark::ReportUnrecognizedArguments(argc, argv)) {
        return 1;
    }
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    auto& r = rates();
    auto have = [&](const char* k) { return r.count(k) && r[k].samplesPerSecond > 0.0; };
    std::printf("\nbest runs; smoke plume, %d x %d rays from the side, step %.4g world units (half a voxel), "
                "1 thread:\n",
                RAYS_PER_SIDE, RAYS_PER_SIDE, fixture().step);
    for (const char* k : {"raw", "marcher", "noskip", "earlyexit", "rawleaf"}) {
        if (have(k)) {
            std::printf("  %-10s %8.2f Msamples/s %10.0f rays/s\n", k, r[k].samplesPerSecond * 1e-6,
                        r[k].raysPerSecond);
        }
    }
    if (have("raw") && have("marcher")) {
        std::printf("  marcher / raw OpenVDB samples/s:           %.2f (target >= 0.80)\n",
                    r["marcher"].samplesPerSecond / r["raw"].samplesPerSecond);
    }
    if (have("rawleaf") && have("marcher")) {
        std::printf("  marcher / raw loop with the same sampler:  %.2f (the cost of building functions)\n",
                    r["marcher"].samplesPerSecond / r["rawleaf"].samplesPerSecond);
    }
    if (have("marcher") && have("noskip")) {
        std::printf("  empty-space skipping speed-up (rays/s):    %.2f x\n",
                    r["marcher"].raysPerSecond / r["noskip"].raysPerSecond);
    }
    if (have("marcher") && have("earlyexit")) {
        std::printf("  early exit at T <= 1e-4 speed-up (rays/s): %.2f x\n",
                    r["earlyexit"].raysPerSecond / r["marcher"].raysPerSecond);
    }
    return 0;
}

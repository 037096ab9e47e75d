// DTEX benchmarks: lookups per second (point and 3x3, warm and cold cache, coherent and
// random), and writer throughput in MB/s. Built with -DDSM_BUILD_BENCH=ON.
//
// The map: 1024 x 1024 pixels in 64 x 64 tiles, grey float32, about 16 nodes a pixel
// (random steps and ramps), so 256 tiles and about 130 MB of nodes in memory. Cold lookups
// use a cache budget of 0 (only the tile just loaded is kept) and random points, so nearly
// every lookup reads, checksums and decodes a 64x64 tile (from the OS page cache).

#include "io/DeepShadowMap.h"
#include "io/DtexWriter.h"

#include <benchmark/benchmark.h>

#include <cstdio>
#include <filesystem>
#include <random>
#include <string>
#include <unistd.h>
#include <vector>

using namespace dsm;

namespace {

constexpr int SIZE = 1024;
constexpr int TILE = 64;
constexpr int NODES = 16;

std::string benchPath(const char* name)
{
    return (std::filesystem::temp_directory_path() / (std::string("dsm_bench_") + std::to_string(::getpid()) + "_" + name))
        .string();
}

std::vector<VisibilityFunction> makePixels()
{
    std::mt19937 rng(1);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    std::vector<VisibilityFunction> pixels;
    pixels.reserve(static_cast<std::size_t>(SIZE) * SIZE);
    for (int p = 0; p < SIZE * SIZE; ++p) {
        VisibilityFunction f(1);
        float z = 1.0f + u(rng);
        float v = 1.0f;
        for (int k = 0; k < NODES; ++k) {
            z += (k % 2) ? 0.0f : u(rng) * 4.0f; // pairs: a step, then a ramp
            v *= 0.85f + 0.15f * u(rng);
            f.appendUniform(z, v);
        }
        pixels.push_back(std::move(f));
    }
    return pixels;
}

const std::vector<VisibilityFunction>& pixels()
{
    static const std::vector<VisibilityFunction> p = makePixels();
    return p;
}

void writeMap(const std::string& path, TileCompression compression)
{
    DtexWriterSettings s;
    s.width = SIZE;
    s.height = SIZE;
    s.tileWidth = TILE;
    s.tileHeight = TILE;
    s.compression = compression;
    s.durable = false; // measure encoding and writing, not the disk flush
    DtexWriter writer(path, s);
    const auto& p = pixels();
    for (int y = 0; y < SIZE; ++y) {
        for (int x = 0; x < SIZE; ++x) {
            writer.writePixel(x, y, p[static_cast<std::size_t>(y) * SIZE + x]);
        }
    }
    writer.finish();
}

struct SharedMap
{
    std::string path = benchPath("lookup.dtex");
    SharedMap() { writeMap(path, TileCompression::None); }
    ~SharedMap() { std::remove(path.c_str()); }
};

const std::string& mapPath()
{
    static SharedMap map;
    return map.path;
}

std::vector<Vec3> randomPoints(std::uint32_t seed)
{
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> uxy(0.0, SIZE), uz(0.0, 40.0);
    std::vector<Vec3> points(1 << 16);
    for (Vec3& p : points) {
        p = Vec3(uxy(rng), uxy(rng), uz(rng)); // identity light matrices: raster = world
    }
    return points;
}

// A shading-like walk: points along scanlines, depth drifting slowly.
std::vector<Vec3> coherentPoints()
{
    std::vector<Vec3> points;
    for (int k = 0; k < (1 << 16); ++k) {
        const double x = (k % 4096) * 0.25;
        const double y = 100.0 + (k / 4096) * 0.5;
        points.emplace_back(x, y, 10.0 + 5.0 * std::sin(k * 0.001));
    }
    return points;
}

void runLookups(benchmark::State& state, const DeepShadowMap& map, const std::vector<Vec3>& points,
                const LookupOptions& options)
{
    LookupContext ctx;
    std::size_t k = static_cast<std::size_t>(state.thread_index()) * 7919;
    float sum = 0;
    for (auto _ : state) {
        sum += map.visibility(points[k++ & (points.size() - 1)], options, ctx);
    }
    benchmark::DoNotOptimize(sum);
    state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}

DeepShadowMap& warmMap()
{
    static DeepShadowMap map(mapPath());
    static bool warmed = [] {
        map.validateAllTiles();
        for (int t = 0; t < map.source().tileCount(); ++t) {
            map.cache().tile(t);
        }
        return true;
    }();
    (void)warmed;
    return map;
}

DeepShadowMap& coldMap()
{
    static DeepShadowMapOptions options = [] {
        DeepShadowMapOptions o;
        o.cacheBytes = 0;
        return o;
    }();
    static DeepShadowMap map(mapPath(), options);
    return map;
}

LookupOptions point() { return LookupOptions(); }
LookupOptions box3()
{
    LookupOptions o;
    o.filter = PixelFilter(FilterType::Box, 3.0);
    return o;
}

void BM_PointWarmRandom(benchmark::State& state)
{
    static const auto points = randomPoints(2);
    runLookups(state, warmMap(), points, point());
}
void BM_PointWarmCoherent(benchmark::State& state)
{
    static const auto points = coherentPoints();
    runLookups(state, warmMap(), points, point());
}
void BM_Box3x3WarmRandom(benchmark::State& state)
{
    static const auto points = randomPoints(3);
    runLookups(state, warmMap(), points, box3());
}
void BM_Box3x3WarmCoherent(benchmark::State& state)
{
    static const auto points = coherentPoints();
    runLookups(state, warmMap(), points, box3());
}
void BM_PointCold(benchmark::State& state)
{
    static const auto points = randomPoints(4);
    runLookups(state, coldMap(), points, point());
}
void BM_Box3x3Cold(benchmark::State& state)
{
    static const auto points = randomPoints(5);
    runLookups(state, coldMap(), points, box3());
}

void BM_Writer(benchmark::State& state)
{
    const TileCompression compression = static_cast<TileCompression>(state.range(0));
    const std::string path = benchPath("writer.dtex");
    pixels(); // build the input outside the timing
    std::uint64_t bytes = 0;
    for (auto _ : state) {
        writeMap(path, compression);
        bytes += std::filesystem::file_size(path);
    }
    std::remove(path.c_str());
    // Raw node bytes in, so compressed and uncompressed runs compare on the same input.
    const std::int64_t raw = static_cast<std::int64_t>(SIZE) * SIZE * (4 + NODES * 8);
    state.SetBytesProcessed(raw * static_cast<std::int64_t>(state.iterations()));
    state.counters["file_MB"] = static_cast<double>(bytes) / static_cast<double>(state.iterations()) / 1e6;
    state.SetLabel(toString(compression));
}

} // namespace

BENCHMARK(BM_PointWarmRandom)->Threads(1)->Threads(2)->UseRealTime();
BENCHMARK(BM_PointWarmCoherent);
BENCHMARK(BM_Box3x3WarmRandom)->Threads(1)->Threads(2)->UseRealTime();
BENCHMARK(BM_Box3x3WarmCoherent);
BENCHMARK(BM_PointCold);
BENCHMARK(BM_Box3x3Cold);
BENCHMARK(BM_Writer)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->Iterations(3);

BENCHMARK_MAIN();

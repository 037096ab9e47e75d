// DTEX benchmarks: lookups per second (point and 3x3, warm and cold cache, coherent and
// random), and writer throughput in MB/s. Built with -DDSM_BUILD_BENCH=ON.
//
// `dsm_bench_io --mipmap [--runs=N] [--seconds=S]` prints random lookups per second on one
// thread at footprints of 1, 4, 16 and 64 base pixels (radius): the base map with a box
// filter as wide as the footprint (what a lookup without levels must do), and the mip-mapped
// map (dsm mipmap of it, epsilon 0.01) with a width-2 triangle and LookupOptions::footprint,
// and the difference between the two values (mean absolute, over the points).
//
// `dsm_bench_io --scaling [--runs=N] [--seconds=S] [--map=FILE.dtex]` instead prints a table:
// per-thread lookup rates on 1 and 2 threads for point and 3x3 lookups, random, coherent and
// render-shaped (camera-ordered points, below), each for the library and for a baseline (the
// lookup path before the per-context tile table: 4 tiles per context, every other tile
// through the shared cache's lock and a shared_ptr copy), run alternately in one process,
// with medians over the runs and the 2-thread / 1-thread ratios. With --map it also runs the
// render-shaped walk over that map (e.g. the example's epsilon-0 bake) through a cache of the
// default budget, cold, and reports tile decodes.
//
// The map: 1024 x 1024 pixels in 64 x 64 tiles, grey float32, about 16 nodes a pixel
// (random steps and ramps), so 256 tiles and about 130 MB of nodes in memory. Cold lookups
// use a cache budget of 0 (only the tile just loaded is kept) and random points, so nearly
// every lookup reads, checksums and decodes a 64x64 tile (from the OS page cache).

#include "io/DeepShadowMap.h"
#include "io/DtexWriter.h"
#include "io/MipMap.h"

#include <benchmark/benchmark.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>
#include <memory>
#include <thread>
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
BENCHMARK(BM_PointWarmCoherent)->Threads(1)->Threads(2)->UseRealTime();
BENCHMARK(BM_Box3x3WarmRandom)->Threads(1)->Threads(2)->UseRealTime();
BENCHMARK(BM_Box3x3WarmCoherent)->Threads(1)->Threads(2)->UseRealTime();
BENCHMARK(BM_PointCold);
BENCHMARK(BM_Box3x3Cold);
BENCHMARK(BM_Writer)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->Iterations(3);

namespace {

// ---- The baseline: the lookup path as it was, rebuilt from the public API -----------------

struct BaselineContext
{
    struct Slot
    {
        int index = -1;
        std::shared_ptr<const DeepTile> tile;
    };
    std::array<Slot, 4> tiles;
    unsigned next = 0;
    std::array<std::int64_t, 256> cursorPixel;
    std::array<std::uint32_t, 256> cursorNode{};
    BaselineContext() { cursorPixel.fill(-1); }
};

void baselinePixel(const DeepShadowMap& map, int i, int j, double z, float* out, BaselineContext& ctx)
{
    const TileSource& src = map.source();
    const int tx = i / src.tileWidth(), ty = j / src.tileHeight();
    const int index = ty * src.tilesX() + tx;
    if (src.isEmpty(index)) {
        std::fill(out, out + map.channels(), 1.0f);
        return;
    }
    const DeepTile* tile = nullptr;
    for (const auto& slot : ctx.tiles) {
        if (slot.index == index) {
            tile = slot.tile.get();
        }
    }
    if (!tile) {
        auto& slot = ctx.tiles[ctx.next++ % 4];
        slot.tile = map.cache().tile(index);
        slot.index = index;
        tile = slot.tile.get();
    }
    const PixelNodes nodes = tile->pixel(i - tx * src.tileWidth(), j - ty * src.tileHeight());
    const std::size_t c = static_cast<std::size_t>((i & 15) | ((j & 15) << 4));
    const std::int64_t key = static_cast<std::int64_t>(j) * map.width() + i;
    if (ctx.cursorPixel[c] != key) {
        ctx.cursorPixel[c] = key;
        ctx.cursorNode[c] = nodes.count / 2;
    }
    EvaluationCursor cursor;
    cursor.node = ctx.cursorNode[c];
    evaluatePixel(nodes, z, out, cursor, map.interpretation());
    ctx.cursorNode[c] = static_cast<std::uint32_t>(cursor.node);
}

float baselineLookup(const DeepShadowMap& map, double x, double y, double z, const PixelFilter& filter,
                     BaselineContext& ctx)
{
    const double r = filter.radius();
    const int i0 = static_cast<int>(std::ceil(x - r - 0.5)), i1 = static_cast<int>(std::floor(x + r - 0.5));
    const int j0 = static_cast<int>(std::ceil(y - r - 0.5)), j1 = static_cast<int>(std::floor(y + r - 0.5));
    double sum = 0, weights = 0;
    float v[MAX_CHANNELS];
    for (int j = j0; j <= j1; ++j) {
        const double wy = filter.weight1d(j + 0.5 - y);
        for (int i = i0; i <= i1; ++i) {
            const double w = wy * filter.weight1d(i + 0.5 - x);
            if (w == 0.0) {
                continue;
            }
            weights += w;
            if (i >= 0 && j >= 0 && i < map.width() && j < map.height()) {
                baselinePixel(map, i, j, z, v, ctx);
                sum += w * v[0];
            } else {
                sum += w;
            }
        }
    }
    return weights > 0 ? static_cast<float>(sum / weights) : 1.0f;
}

// ---- Render-shaped points ----------------------------------------------------------------

struct RasterSample
{
    double x, y, z;
};

// Camera-ordered shading points through a map: a camera of w x h pixels looks at the light's
// raster obliquely (rotated 30 degrees, so a camera row crosses light tiles diagonally), and
// each camera ray gives `steps` volume shading points along a line in the light's raster,
// their depths walking through the pixel's stored depth range (as a ray marching through a
// volume does). Rows in order, as `dsm render` hands rows to its threads.
std::vector<RasterSample> renderPoints(const DeepShadowMap& map, int w, int h, int steps)
{
    std::vector<RasterSample> points;
    points.reserve(static_cast<std::size_t>(w) * h * steps);
    const double c = std::cos(0.5236), s = std::sin(0.5236);
    const double W = map.width(), H = map.height();
    for (int cy = 0; cy < h; ++cy) {
        for (int cx = 0; cx < w; ++cx) {
            const double u = (cx + 0.5) / w - 0.5, v = (cy + 0.5) / h - 0.5;
            const double bx = W * (0.5 + 0.8 * (c * u - s * v)), by = H * (0.5 + 0.8 * (s * u + c * v));
            for (int k = 0; k < steps; ++k) {
                const double x = std::clamp(bx + 0.15 * k, 0.0, W - 1e-3), y = std::clamp(by + 0.1 * k, 0.0, H - 1e-3);
                const DepthRange range = map.depthRange(static_cast<int>(x), static_cast<int>(y));
                const double t = (k + 0.5) / steps;
                const double z = range.empty() ? 1.0 : range.nearest + t * (range.farthest - range.nearest);
                points.push_back({x, y, z});
            }
        }
    }
    return points;
}

// ---- The scaling table -------------------------------------------------------------------

struct Kind
{
    const char* name;
    std::vector<RasterSample> points;
    PixelFilter filter;
};

// Work units per second per thread: `threads` threads, started together, each running
// step(t) (which does one batch and returns its size) until `seconds` have passed.
template <class Step> double timedPerThreadRate(int threads, double seconds, const Step& makeStep)
{
    std::atomic<bool> stop{false};
    std::atomic<int> ready{0};
    std::vector<std::uint64_t> counts(static_cast<std::size_t>(threads));
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t) {
        pool.emplace_back([&, t]() {
            auto step = makeStep(t);
            std::uint64_t done = 0;
            ++ready;
            while (ready.load() < threads) {
            }
            while (!stop.load(std::memory_order_relaxed)) {
                done += step();
            }
            counts[static_cast<std::size_t>(t)] = done;
        });
    }
    while (ready.load() < threads) {
    }
    const auto start = std::chrono::steady_clock::now();
    std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
    stop = true;
    for (auto& th : pool) {
        th.join();
    }
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::uint64_t total = 0;
    for (auto c : counts) {
        total += c;
    }
    return static_cast<double>(total) / elapsed / threads;
}

// Lookups per second per thread: `threads` threads, each walking the points from its own
// offset (render-shaped: its own rows) for `seconds`.
double perThreadRate(const DeepShadowMap& map, const Kind& kind, int threads, double seconds, bool baseline)
{
    LookupOptions options;
    options.filter = kind.filter;
    return timedPerThreadRate(threads, seconds, [&](int t) {
        const std::size_t n = kind.points.size();
        return [&, n, k = static_cast<std::size_t>(t) * (n / static_cast<std::size_t>(threads)),
                ctx = std::make_shared<LookupContext>(), bctx = std::make_shared<BaselineContext>()]() mutable {
            float sum = 0, out[MAX_CHANNELS];
            for (int b = 0; b < 256; ++b) {
                const RasterSample& p = kind.points[k];
                k = k + 1 == n ? 0 : k + 1;
                if (baseline) {
                    sum += baselineLookup(map, p.x, p.y, p.z, kind.filter, *bctx);
                } else {
                    map.lookupRaster(p.x, p.y, p.z, options, *ctx, out);
                    sum += out[0];
                }
            }
            benchmark::DoNotOptimize(sum);
            return std::uint64_t(256);
        };
    });
}

double median(std::vector<double> v)
{
    std::sort(v.begin(), v.end());
    return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

std::vector<RasterSample> toRaster(const std::vector<Vec3>& p)
{
    std::vector<RasterSample> r;
    for (const Vec3& q : p) {
        r.push_back({q.x, q.y, q.z});
    }
    return r;
}

void scalingTable(const DeepShadowMap& map, std::vector<Kind>& kinds, int runs, double seconds)
{
    std::printf("%-22s %-9s %10s %10s %7s   (median of %d runs of %.2f s; M lookups/s per thread)\n", "kind", "path",
                "1 thread", "2 threads", "2T/1T", runs, seconds);
    for (const Kind& kind : kinds) {
        std::vector<double> r[2][2]; // [baseline][threads - 1]
        for (int run = 0; run < runs; ++run) {
            for (int base = 1; base >= 0; --base) { // alternate, so load drifts hit both alike
                for (int threads = 1; threads <= 2; ++threads) {
                    r[base][threads - 1].push_back(perThreadRate(map, kind, threads, seconds, base != 0));
                }
            }
        }
        for (int base = 1; base >= 0; --base) {
            const double one = median(r[base][0]) / 1e6, two = median(r[base][1]) / 1e6;
            std::printf("%-22s %-9s %10.3f %10.3f %7.2f\n", kind.name, base ? "baseline" : "library", one, two, two / one);
        }
        std::printf("%-22s %-9s %10.2fx %9.2fx\n", "", "lib/base", median(r[0][0]) / median(r[1][0]),
                    median(r[0][1]) / median(r[1][1]));
        std::fflush(stdout);
    }
}

// What the machine gives, measured next to the lookups: per-thread rates of (a) a pure
// arithmetic loop (no memory: the share of a core each thread gets) and (b) a dependent
// pointer chase through 256 MiB (one DRAM miss, with its TLB miss, per step), on 1 and 2
// threads. A random lookup into a map far bigger than the caches costs at least one (b).
double machineRate(bool chase, int threads, double seconds)
{
    static std::vector<std::uint32_t> ring = [] {
        const std::size_t n = (std::size_t(256) << 20) / sizeof(std::uint32_t) / 16; // one a cache line
        std::vector<std::uint32_t> order(n);
        for (std::size_t k = 0; k < n; ++k) {
            order[k] = static_cast<std::uint32_t>(k);
        }
        std::shuffle(order.begin(), order.end(), std::mt19937(7));
        std::vector<std::uint32_t> next(n * 16);
        for (std::size_t k = 0; k < n; ++k) {
            next[std::size_t(order[k]) * 16] = order[(k + 1) % n];
        }
        return next;
    }();
    return timedPerThreadRate(threads, seconds, [&](int t) {
        return [&, at = static_cast<std::uint32_t>(t) * 977u,
                x = 88172645463325252ull + static_cast<std::uint64_t>(t)]() mutable {
            for (int b = 0; b < 1024; ++b) {
                if (chase) {
                    at = ring[std::size_t(at) * 16];
                } else {
                    x ^= x << 13, x ^= x >> 7, x ^= x << 17; // xorshift: ~3 dependent cycles
                }
            }
            benchmark::DoNotOptimize(at);
            benchmark::DoNotOptimize(x);
            return std::uint64_t(1024);
        };
    });
}

void machineTable(int runs, double seconds)
{
    for (int chase = 0; chase <= 1; ++chase) {
        std::vector<double> r[2];
        for (int run = 0; run < runs; ++run) {
            for (int threads = 1; threads <= 2; ++threads) {
                r[threads - 1].push_back(machineRate(chase != 0, threads, seconds));
            }
        }
        const double one = median(r[0]), two = median(r[1]);
        if (chase) {
            std::printf("%-22s %-9s %10.3f %10.3f %7.2f   (%.0f ns and %.0f ns per miss)\n", "DRAM miss chase", "machine",
                        one / 1e6, two / 1e6, two / one, 1e9 / one, 1e9 / two);
        } else {
            std::printf("%-22s %-9s %10.1f %10.1f %7.2f   (M xorshift steps/s per thread)\n", "arithmetic", "machine",
                        one / 1e6, two / 1e6, two / one);
        }
    }
}

int runScaling(int runs, double seconds, const std::string& extraMap)
{
    DeepShadowMap& map = warmMap();
    const PixelFilter box1 = LookupOptions().filter;
    const PixelFilter box3f = box3().filter;
    std::vector<Kind> kinds;
    const auto random = toRaster(randomPoints(2));
    const auto coherent = toRaster(coherentPoints());
    const auto render = renderPoints(map, 256, 256, 8);
    kinds.push_back({"point random", random, box1});
    kinds.push_back({"3x3 random", random, box3f});
    kinds.push_back({"point coherent", coherent, box1});
    kinds.push_back({"3x3 coherent", coherent, box3f});
    kinds.push_back({"point render-shaped", render, box1});
    kinds.push_back({"3x3 render-shaped", render, box3f});
    std::printf("map: %d x %d, %d tiles of %d x %d, %zu MB decoded, all cached (warm)\n", map.width(), map.height(),
                map.source().tileCount(), TILE, TILE, map.cache().stats().bytes >> 20);
    machineTable(runs, seconds);
    scalingTable(map, kinds, runs, seconds);
    machineTable(runs, seconds); // after the lookups too: the load from other processes drifts

    if (!extraMap.empty()) {
        // Cold renders through a map bigger than the cache: lookups per second and decodes.
        for (const char* filterName : {"point", "3x3"}) {
            for (int threads = 1; threads <= 2; ++threads) {
                for (int base = 1; base >= 0; --base) {
                    DeepShadowMap big(extraMap);
                    const Kind kind{"render", renderPoints(big, 320, 240, 16),
                                    std::strcmp(filterName, "point") == 0 ? box1 : box3f};
                    big.cache().clear();
                    const auto before = big.cache().stats();
                    // One pass over the points.
                    const auto start = std::chrono::steady_clock::now();
                    std::vector<std::thread> pool;
                    LookupOptions options;
                    options.filter = kind.filter;
                    for (int t = 0; t < threads; ++t) {
                        pool.emplace_back([&, t]() {
                            LookupContext ctx;
                            BaselineContext bctx;
                            float out[MAX_CHANNELS], sum = 0;
                            // Each thread its own contiguous half of the rows, as dsm render hands them out.
                            const std::size_t n = kind.points.size();
                            const std::size_t end = n * static_cast<std::size_t>(t + 1) / static_cast<std::size_t>(threads);
                            for (std::size_t k = n * static_cast<std::size_t>(t) / static_cast<std::size_t>(threads); k < end; ++k) {
                                const RasterSample& p = kind.points[k];
                                if (base) {
                                    sum += baselineLookup(big, p.x, p.y, p.z, kind.filter, bctx);
                                } else {
                                    big.lookupRaster(p.x, p.y, p.z, options, ctx, out);
                                    sum += out[0];
                                }
                            }
                            benchmark::DoNotOptimize(sum);
                        });
                    }
                    for (auto& th : pool) {
                        th.join();
                    }
                    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
                    const auto after = big.cache().stats();
                    std::printf("%s: %s render-shaped, %d thread(s), %s: %.3f s, %.3f M lookups/s per thread, %llu tile "
                                "decodes for %d tiles (%.2f per tile), cache %zu MB\n",
                                extraMap.c_str(), filterName, threads, base ? "baseline" : "library", secs,
                                static_cast<double>(kind.points.size()) / secs / threads / 1e6,
                                static_cast<unsigned long long>(after.loads - before.loads), big.source().tileCount(),
                                double(after.loads - before.loads) / big.source().tileCount(), after.bytes >> 20);
                    std::fflush(stdout);
                }
            }
        }
    }
    return 0;
}

int runMipMap(int runs, double seconds)
{
    const std::string mipPath = benchPath("mip.dtex");
    const auto made = std::chrono::steady_clock::now();
    MipMapOptions options;
    options.durable = false;
    options.epsilon = 0.01f; // the map is lossless: at epsilon 0 every level would be as large as it
    const MipMapSummary summary = writeMipMap(mapPath(), mipPath, options);
    std::printf("mip-mapped the %d^2 map (%d nodes a pixel) in %.2f s: %zu levels, %.1f MB\n", SIZE, NODES,
                std::chrono::duration<double>(std::chrono::steady_clock::now() - made).count(), summary.sizes.size(),
                double(summary.fileBytes) / 1e6);
    const DeepShadowMap base(mapPath()), mip(mipPath);
    const std::vector<Vec3> points = randomPoints(7);
    // Lookups per second of one kind, median of the runs, and the values of one pass.
    auto rate = [&](const DeepShadowMap& map, const LookupOptions& lookup, std::vector<float>& values) {
        LookupContext context;
        values.assign(points.size(), 0.0f);
        for (std::size_t k = 0; k < points.size(); ++k) { // warm, and the values
            values[k] = map.visibility(points[k], lookup, context);
        }
        std::vector<double> rates;
        for (int r = 0; r < runs; ++r) {
            std::size_t n = 0;
            float sink = 0.0f;
            const auto start = std::chrono::steady_clock::now();
            double elapsed = 0.0;
            while (elapsed < seconds) {
                for (int k = 0; k < 1024; ++k, ++n) {
                    sink += map.visibility(points[n % points.size()], lookup, context);
                }
                elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
            }
            benchmark::DoNotOptimize(sink);
            rates.push_back(double(n) / elapsed);
        }
        std::sort(rates.begin(), rates.end());
        return rates[rates.size() / 2];
    };
    std::printf("%-10s %16s %16s %8s %14s\n", "footprint", "box, no levels", "mip-mapped", "ratio", "mean |diff|");
    for (const double footprint : {1.0, 4.0, 16.0, 64.0}) {
        LookupOptions wide;
        wide.filter = PixelFilter(FilterType::Box, 2.0 * footprint);
        LookupOptions levels;
        levels.filter = PixelFilter(FilterType::Triangle, 2.0);
        levels.footprint = footprint; // identity matrices: world units are pixels
        std::vector<float> a, b;
        const double withoutLevels = rate(base, wide, a), withLevels = rate(mip, levels, b);
        double difference = 0.0;
        for (std::size_t k = 0; k < a.size(); ++k) {
            difference += std::abs(double(a[k]) - double(b[k]));
        }
        std::printf("%-10.0f %14.2f M/s %14.2f M/s %8.1f %14.4f\n", footprint, withoutLevels / 1e6,
                    withLevels / 1e6, withLevels / withoutLevels, difference / double(a.size()));
    }
    std::remove(mipPath.c_str());
    return 0;
}

} // namespace

int main(int argc, char** argv)
{
    bool scaling = false, mipmap = false;
    int runs = 5;
    double seconds = 0.3;
    std::string extraMap;
    std::vector<char*> rest;
    for (int a = 0; a < argc; ++a) {
        if (std::strcmp(argv[a], "--scaling") == 0) {
            scaling = true;
        } else if (std::strcmp(argv[a], "--mipmap") == 0) {
            mipmap = true;
        } else if (std::strncmp(argv[a], "--runs=", 7) == 0) {
            runs = std::atoi(argv[a] + 7);
        } else if (std::strncmp(argv[a], "--seconds=", 10) == 0) {
            seconds = std::atof(argv[a] + 10);
        } else if (std::strncmp(argv[a], "--map=", 6) == 0) {
            extraMap = argv[a] + 6;
        } else {
            rest.push_back(argv[a]);
        }
    }
    if (scaling) {
        return runScaling(runs, seconds, extraMap);
    }
    if (mipmap) {
        return runMipMap(runs, seconds);
    }
    int n = static_cast<int>(rest.size());
    benchmark::Initialize(&n, rest.data());
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}

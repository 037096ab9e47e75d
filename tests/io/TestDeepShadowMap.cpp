#include "io/DeepShadowMap.h"

#include "IoTestUtil.h"
#include "tests/core/Reference.h"
#include "core/Error.h"

#include <catch2/catch.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <thread>

using namespace dsm;
using namespace dsm::test;

namespace {

// The filter weights, written here from the formulas in core/PixelFilter.h (not with
// PixelFilter::weight), with r = width / 2, d an offset in pixels:
//   box       w(d) = 1 for -r < d <= r, else 0
//   triangle  w(d) = max(0, 1 - |d| / r)
//   gaussian  w(d) = max(0, exp(-alpha (d / r)^2) - exp(-alpha)) for |d| < r, else 0; alpha = 2
double referenceWeight1d(FilterType type, double width, double d)
{
    const double r = width / 2.0;
    switch (type) {
    case FilterType::Box:
        return d > -r && d <= r ? 1.0 : 0.0;
    case FilterType::Triangle:
        return std::max(0.0, 1.0 - std::abs(d) / r);
    case FilterType::Gaussian:
        return std::abs(d) < r ? std::max(0.0, std::exp(-2.0 * (d / r) * (d / r)) - std::exp(-2.0)) : 0.0;
    }
    return 0.0;
}

// The slow obvious reference for a filtered lookup (docs/FORMAT.md, "Coordinates and
// lookups"): every pixel whose centre (i + 0.5, j + 0.5) is near the footprint, weighted by
// w(dx) w(dy); each pixel's written nodes read by a linear scan in the map's interpretation
// (test::referenceValue, tests/core/Reference.h); pixels outside the image count as 1;
// the weighted sum divided by the sum of the weights.
double referenceLookup(const RandomMap& map, FilterType type, double width, double x, double y, double z, int channel,
                       Interpretation interpretation)
{
    const double r = width / 2.0;
    double sum = 0, weights = 0;
    for (int j = static_cast<int>(std::floor(y - r)) - 2; j <= static_cast<int>(std::ceil(y + r)) + 2; ++j) {
        for (int i = static_cast<int>(std::floor(x - r)) - 2; i <= static_cast<int>(std::ceil(x + r)) + 2; ++i) {
            const double w = referenceWeight1d(type, width, i + 0.5 - x) * referenceWeight1d(type, width, j + 0.5 - y);
            if (w == 0) {
                continue;
            }
            weights += w;
            const bool inside = i >= 0 && j >= 0 && i < map.settings.width && j < map.settings.height;
            sum += inside ? w * test::referenceValue(map.at(i, j), z, channel, interpretation) : w;
        }
    }
    REQUIRE(weights > 0); // the random points never fall where a footprint catches no centre
    return sum / weights;
}

struct MapFixture
{
    TempFile file;
    RandomMap map;
    explicit MapFixture(const DtexWriterSettings& s, const std::string& name, std::uint32_t seed = 5)
        : file(name), map(randomMap(seed, s, 16, 0.15))
    {
        writeMap(file.path, map);
    }
};

} // namespace

TEST_CASE("DeepShadowMap: filtered lookups match a brute-force reference", "[io][lookup]")
{
    struct Filter
    {
        FilterType type;
        double width;
    };
    const Filter filters[] = {{FilterType::Box, 1.0},      {FilterType::Box, 3.0},      {FilterType::Triangle, 2.0},
                              {FilterType::Triangle, 3.5}, {FilterType::Gaussian, 3.0}, {FilterType::Gaussian, 4.5}};
    for (Interpretation interp : {Interpretation::Continuous, Interpretation::Discrete}) {
        for (int channels : {1, 3}) {
            DtexWriterSettings s = basicSettings(19, 13, 4);
            s.channels = channels;
            s.interpretation = interp;
            MapFixture fx(s, "lookup_ref.dtex", static_cast<std::uint32_t>(5 + channels));
            DeepShadowMap map(fx.file.path);
            REQUIRE(map.interpretation() == interp);
            std::mt19937 rng(17);
            std::uniform_real_distribution<double> ux(-3.0, 22.0), uy(-3.0, 16.0), uz(-1.0, 40.0);
            LookupContext context;
            for (const Filter& filter : filters) {
                INFO(toString(interp) << ", " << channels << " channels, " << toString(filter.type) << " width "
                                      << filter.width);
                LookupOptions options;
                options.filter = PixelFilter(filter.type, filter.width);
                for (int k = 0; k < 300; ++k) {
                    const double x = ux(rng), y = uy(rng), z = uz(rng);
                    INFO("x " << x << ", y " << y << ", z " << z);
                    float out[3];
                    map.lookupRaster(x, y, z, options, context, out);
                    for (int c = 0; c < channels; ++c) {
                        REQUIRE(out[c] ==
                                Approx(referenceLookup(fx.map, filter.type, filter.width, x, y, z, c, interp)).margin(1e-6));
                    }
                }
            }
            // Single pixels at their node depths (steps) and just behind them (where the two
            // readings differ), and at random depths.
            for (int k = 0; k < 300; ++k) {
                const int i = static_cast<int>(rng() % 19), j = static_cast<int>(rng() % 13);
                const VisibilityFunction& f = fx.map.at(i, j);
                const double node = f.empty() ? 0.0 : f.depth(rng() % f.size());
                const double z = f.empty() || k % 3 == 2 ? uz(rng) : node + (k % 3) * 0.25;
                float out[3];
                map.pixelVisibility(i, j, z, out, context);
                for (int c = 0; c < channels; ++c) {
                    REQUIRE(out[c] == Approx(test::referenceValue(f, z, c, interp)).margin(1e-6));
                }
            }
        }
    }
}

TEST_CASE("DeepShadowMap: analytic lookups", "[io][lookup]")
{
    // Pixel (i, j) holds one step at depth 10 down to i / 10 + j / 100, so each pixel's value
    // beyond depth 10 is known in closed form.
    DtexWriterSettings s = basicSettings(8, 6, 4);
    RandomMap data;
    data.settings = s;
    for (int j = 0; j < 6; ++j) {
        for (int i = 0; i < 8; ++i) {
            VisibilityFunction f(1);
            f.appendUniform(10.0f, 1.0f);
            f.appendUniform(10.0f, static_cast<float>(i) / 10.0f + static_cast<float>(j) / 100.0f);
            data.pixels.push_back(f);
        }
    }
    TempFile file("analytic.dtex");
    writeMap(file.path, data);
    DeepShadowMap map(file.path);
    LookupContext ctx;
    float v;
    LookupOptions box1;
    map.lookupRaster(3.2, 2.9, 11.0, box1, ctx, &v);
    CHECK(v == Approx(0.32f)); // a width-1 box is the pixel containing the point: (3, 2)
    map.lookupRaster(3.0, 2.0, 11.0, box1, ctx, &v);
    CHECK(v == Approx(0.32f)); // pixel (3, 2) covers [3, 4) x [2, 3)
    map.lookupRaster(3.2, 2.9, 9.0, box1, ctx, &v);
    CHECK(v == 1.0f); // in front of the occluder

    LookupOptions bilinear;
    bilinear.filter = PixelFilter::parse("bilinear", 2.0);
    // Between centres (3.5, 2.5) and (4.5, 3.5): tx = 0.25, ty = 0.5; the value is linear
    // in i and j, so bilinear interpolation gives it exactly at i = 3.25, j = 2.5.
    map.lookupRaster(3.75, 3.0, 11.0, bilinear, ctx, &v);
    CHECK(v == Approx(0.325f + 0.025f));

    LookupOptions box3;
    box3.filter = PixelFilter(FilterType::Box, 3.0);
    map.lookupRaster(4.5, 3.5, 11.0, box3, ctx, &v);
    CHECK(v == Approx(0.4f + 0.03f)); // mean over i = 3..5, j = 2..4
    // At the corner, 5 of the 9 pixels lie outside the image and count as lit (V = 1).
    map.lookupRaster(0.5, 0.5, 11.0, box3, ctx, &v);
    CHECK(v == Approx((5.0 + 0.0 + 0.1 + 0.01 + 0.11) / 9.0));
    map.lookupRaster(-10.0, 3.0, 11.0, box3, ctx, &v);
    CHECK(v == 1.0f);
    map.lookupRaster(std::nan(""), 3.0, 11.0, box3, ctx, &v);
    CHECK(v == 1.0f);
    map.lookupRaster(1e300, -1e300, 11.0, box3, ctx, &v);
    CHECK(v == 1.0f);

    // Bias: at exactly the step's depth the lookup returns the value after the step (the
    // surface shadows itself); a small bias moves the query in front of it.
    map.lookupRaster(3.5, 2.5, 10.0, box1, ctx, &v);
    CHECK(v == Approx(0.32f));
    LookupOptions biased;
    biased.bias = 0.01;
    map.lookupRaster(3.5, 2.5, 10.0, biased, ctx, &v);
    CHECK(v == 1.0f);

    CHECK(map.pixelVisibility(7, 5, 11.0) == Approx(0.75f));
    CHECK(map.pixelVisibility(8, 5, 11.0) == 1.0f); // outside: lit
    CHECK(map.pixelVisibility(-1, 0, 11.0) == 1.0f);
    const DepthRange range = map.depthRange(2, 2);
    CHECK(range.nearest == 10.0f);
    CHECK(range.farthest == 10.0f);
    CHECK_FALSE(range.empty());
    CHECK_THROWS_AS(map.depthRange(8, 0), ValueError);
    CHECK_THROWS_AS(map.pixelFunction(0, 6), ValueError);
}

TEST_CASE("DeepShadowMap: world points go through the stored light matrices", "[io][lookup]")
{
    // A light at (0, 0, -5) looking down +z (world z = light z - 5), and a perspective
    // projection x_r = 4 + 4 x / z, y_r = 4 - 4 y / z onto an 8x8 map (j = 0 the top row).
    DtexWriterSettings s = basicSettings(8, 8, 4);
    s.worldToLight = Matrix4::translate(Vec3(0, 0, 5));
    Matrix4 proj;
    proj.m = {{{4, 0, 4, 0}, {0, -4, 4, 0}, {0, 0, 1, 0}, {0, 0, 1, 0}}};
    s.lightToRaster = proj;
    RandomMap data;
    data.settings = s;
    for (int p = 0; p < 64; ++p) {
        VisibilityFunction f(1);
        f.appendUniform(6.0f, 1.0f);
        f.appendUniform(6.0f, static_cast<float>(p) / 100.0f); // pixel p = 8 j + i
        data.pixels.push_back(f);
    }
    TempFile file("world.dtex");
    writeMap(file.path, data);
    DeepShadowMap map(file.path);

    // World (1, 1, 3): light (1, 1, 8): raster (4.5, 3.5): pixel (4, 3), depth 8 > 6.
    const RasterPoint rp = map.worldToRaster(Vec3(1, 1, 3));
    CHECK(rp.valid);
    CHECK(rp.x == Approx(4.5));
    CHECK(rp.y == Approx(3.5));
    CHECK(rp.depth == Approx(8.0));
    CHECK(map.visibility(Vec3(1, 1, 3)) == Approx(0.28f));
    CHECK(map.visibility(Vec3(0.1, 0.1, -0.5)) == 1.0f); // depth 4.5: in front of the step
    CHECK(map.visibility(Vec3(0, 0, -6)) == 1.0f);        // behind the light: lit
    CHECK_FALSE(map.worldToRaster(Vec3(0, 0, -6)).valid);
    const std::array<float, 3> rgb = map.visibilityRgb(Vec3(1, 1, 3));
    CHECK(rgb[0] == Approx(0.28f));
    CHECK(rgb[2] == rgb[0]);
}

TEST_CASE("DeepShadowMap: RGB maps and the grey mean", "[io][lookup]")
{
    DtexWriterSettings s = basicSettings(2, 2, 2);
    s.channels = 3;
    RandomMap data;
    data.settings = s;
    data.pixels.assign(4, VisibilityFunction(3));
    const float tint[3] = {0.9f, 0.6f, 0.3f};
    data.pixels[0].appendUniform(1.0f, 1.0f);
    data.pixels[0].append(1.0f, tint);
    TempFile file("rgb.dtex");
    writeMap(file.path, data);
    DeepShadowMap map(file.path);
    LookupContext ctx;
    const auto rgb = map.visibilityRgb(Vec3(0.5, 0.5, 2.0), LookupOptions(), ctx);
    CHECK(rgb[0] == 0.9f);
    CHECK(rgb[1] == 0.6f);
    CHECK(rgb[2] == 0.3f);
    CHECK(map.visibility(Vec3(0.5, 0.5, 2.0), LookupOptions(), ctx) == Approx(0.6f));
}

TEST_CASE("DeepShadowMap: many threads through one small cache agree with one thread", "[io][lookup][threads]")
{
    DtexWriterSettings s = basicSettings(48, 40, 8);
    s.compression = TileCompression::Zstd;
    MapFixture fx(s, "threads.dtex", 21);
    DeepShadowMapOptions options;
    options.cacheBytes = 4096; // a couple of tiles: constant eviction under contention
    DeepShadowMap map(fx.file.path, options);
    LookupOptions lookup;
    lookup.filter = PixelFilter(FilterType::Gaussian, 3.0);
    lookup.bias = 0.05;

    constexpr int N = 1500;
    std::vector<Vec3> points;
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> ux(-2.0, 50.0), uy(-2.0, 42.0), uz(0.0, 40.0);
    for (int k = 0; k < N; ++k) {
        points.emplace_back(ux(rng), uy(rng), uz(rng)); // identity matrices: raster = world
    }
    std::vector<float> expected(N);
    {
        LookupContext ctx;
        for (int k = 0; k < N; ++k) {
            expected[static_cast<std::size_t>(k)] = map.visibility(points[static_cast<std::size_t>(k)], lookup, ctx);
        }
    }
    std::atomic<int> mismatches{0};
    std::vector<std::thread> threads;
    for (int t = 0; t < 16; ++t) {
        threads.emplace_back([&, t]() {
            LookupContext ctx;
            for (int pass = 0; pass < 2; ++pass) {
                for (int k = 0; k < N; ++k) {
                    // Each thread walks the points in its own order; odd threads use the
                    // thread_local context.
                    const std::size_t idx = static_cast<std::size_t>((k * (2 * t + 1) + t) % N);
                    const float v = (t % 2) ? map.visibility(points[idx], lookup)
                                            : map.visibility(points[idx], lookup, ctx);
                    if (v != expected[idx]) {
                        ++mismatches;
                    }
                }
            }
        });
    }
    for (std::thread& th : threads) {
        th.join();
    }
    CHECK(mismatches == 0);
    CHECK(map.cache().stats().evictions > 0);
}

TEST_CASE("DeepShadowMap: one context used with two maps", "[io][lookup]")
{
    DtexWriterSettings s = basicSettings(6, 6, 3);
    MapFixture a(s, "ctx_a.dtex", 1), b(s, "ctx_b.dtex", 2);
    DeepShadowMap mapA(a.file.path), mapB(b.file.path);
    LookupContext ctx;
    for (int k = 0; k < 200; ++k) {
        const int i = k % 6, j = (k / 6) % 6;
        const double z = (k % 37) * 0.5;
        float va, vb;
        mapA.pixelVisibility(i, j, z, &va, ctx);
        mapB.pixelVisibility(i, j, z, &vb, ctx);
        REQUIRE(va == Approx(test::referenceValue(a.map.at(i, j), z, 0, Interpretation::Continuous)).margin(1e-6));
        REQUIRE(vb == Approx(test::referenceValue(b.map.at(i, j), z, 0, Interpretation::Continuous)).margin(1e-6));
    }
}

TEST_CASE("DeepShadowMap: opening reports bad files", "[io][lookup]")
{
    CHECK_THROWS_AS(DeepShadowMap(tmpPath("missing.dtex")), IoError);
    TempFile text("text.dtex");
    writeBytes(text.path, std::vector<std::uint8_t>(1000, 'a'));
    CHECK_THROWS_AS(DeepShadowMap(text.path), FormatError);
}

TEST_CASE("DeepShadowMap: more tiles than a context's table, many threads, a tiny cache", "[io][lookup][threads]")
{
    // 400 tiles of 4x4 pixels: tiles k and k + 256 share a slot of each context's
    // direct-mapped table, so a slot must be told which tile it holds; the cache holds about
    // two tiles, so tiles are evicted while contexts still use them. Every lookup must equal
    // the brute-force reference.
    DtexWriterSettings s = basicSettings(80, 80, 4);
    MapFixture fx(s, "many_tiles.dtex", 31);
    DeepShadowMapOptions options;
    options.cacheBytes = 1500;
    DeepShadowMap map(fx.file.path, options);
    REQUIRE(map.source().tileCount() == 400);
    LookupOptions lookup;
    lookup.filter = PixelFilter(FilterType::Box, 3.0);

    constexpr int N = 3000;
    std::vector<Vec3> points;
    std::vector<double> expected;
    std::mt19937 rng(8);
    std::uniform_real_distribution<double> uxy(0.5, 79.5), uz(0.0, 40.0);
    for (int k = 0; k < N; ++k) {
        // Runs of points along a row (coherent) broken by jumps (random), so slots are both
        // reused and overwritten by colliding tiles.
        const Vec3 p = (k % 8 == 0 || points.empty()) ? Vec3(uxy(rng), uxy(rng), uz(rng))
                                                      : Vec3(std::min(79.5, points.back().x + 1.7), points.back().y,
                                                             points.back().z + 0.3);
        points.push_back(p);
        expected.push_back(referenceLookup(fx.map, FilterType::Box, 3.0, p.x, p.y, p.z, 0, Interpretation::Continuous));
    }
    std::atomic<int> mismatches{0};
    std::vector<std::thread> threads;
    for (int t = 0; t < 16; ++t) {
        threads.emplace_back([&, t]() {
            LookupContext ctx;
            for (int pass = 0; pass < 2; ++pass) {
                for (int k = 0; k < N; ++k) {
                    const std::size_t idx = static_cast<std::size_t>((k + 977 * t) % N);
                    const float v = map.visibility(points[idx], lookup, ctx);
                    if (std::abs(v - expected[idx]) > 1e-5) {
                        ++mismatches;
                    }
                }
            }
        });
    }
    for (std::thread& th : threads) {
        th.join();
    }
    CHECK(mismatches == 0);
    CHECK(map.cache().stats().evictions > 0);
}

TEST_CASE("DeepShadowMap: a context lets go of the tiles the cache has evicted", "[io][lookup]")
{
    // A context keeps tiles alive (so they stay valid under eviction), but it must not pin a
    // whole map the cache was told not to hold: a sweep of 400 tiles through a cache of
    // about two tiles leaves the context holding, beyond what the cache holds, only the tile
    // of its current lookup and those displaced during it.
    DtexWriterSettings s = basicSettings(80, 80, 4);
    MapFixture fx(s, "let_go.dtex", 32);
    DeepShadowMapOptions options;
    options.cacheBytes = 1500;
    DeepShadowMap map(fx.file.path, options);
    LookupContext ctx;
    float v;
    int nonEmpty = 0;
    for (int t = 0; t < 400; ++t) {
        const int i = (t % 20) * 4 + 1, j = (t / 20) * 4 + 1;
        nonEmpty += map.source().isEmpty(t) ? 0 : 1;
        map.pixelVisibility(i, j, 5.0, &v, ctx);
        REQUIRE(ctx.heldTiles() <= 4);
    }
    CHECK(nonEmpty > 300);
    // With a cache that keeps everything, the context keeps what it touched.
    DeepShadowMap roomy(fx.file.path);
    LookupContext ctx2;
    for (int t = 0; t < 256; ++t) {
        roomy.pixelVisibility((t % 20) * 4 + 1, (t / 20) * 4 + 1, 5.0, &v, ctx2);
    }
    int expectHeld = 0;
    for (int t = 0; t < 256; ++t) {
        expectHeld += roomy.source().isEmpty(t) ? 0 : 1;
    }
    CHECK(ctx2.heldTiles() == expectHeld);
    ctx2.reset();
    CHECK(ctx2.heldTiles() == 0);
}

TEST_CASE("DeepShadowMap: the decoded size is known before loading, and sizes the default cache",
          "[io][lookup][cache]")
{
    // decodedBytes() comes from the tile table alone; it must be what the cache will be
    // charged once every tile is loaded, or an auto-sized cache would evict (or overshoot).
    DtexWriterSettings s = basicSettings(50, 30, 8);
    s.compression = TileCompression::Zstd;
    MapFixture fx(s, "decoded_size.dtex", 41);
    DeepShadowMap map(fx.file.path);
    std::size_t loaded = 0;
    for (int t = 0; t < map.source().tileCount(); ++t) {
        if (!map.source().isEmpty(t)) {
            loaded += map.cache().tile(t)->byteSize();
        }
    }
    CHECK(map.decodedBytes() == loaded);
    CHECK(map.cache().stats().bytes == loaded);
    CHECK(map.cache().budget() ==
          std::max(TileCache::DEFAULT_BUDGET_BYTES, std::min(loaded, DeepShadowMapOptions::AUTO_CACHE_MAX_BYTES)));
    DeepShadowMapOptions fixed;
    fixed.cacheBytes = 12345;
    CHECK(DeepShadowMap(fx.file.path, fixed).cache().budget() == 12345);
}

TEST_CASE("DeepShadowMap: a coherent sweep through a cache smaller than the map decodes each tile once",
          "[io][lookup][cache]")
{
    // Rows of pixels in order, 3x3 filtered, as a renderer walks a map: each row of tiles is
    // needed for tileHeight + 2 pixel rows and then never again, so a cache with room for
    // two rows of tiles (a sixth of the map) must decode every stored tile exactly once.
    DtexWriterSettings s = basicSettings(96, 96, 8); // 12 x 12 tiles
    s.compression = TileCompression::Zstd;
    MapFixture fx(s, "sweep.dtex", 42);
    std::size_t biggestRow = 0;
    int stored = 0;
    {
        DeepShadowMap probe(fx.file.path);
        for (int ty = 0; ty < 12; ++ty) {
            std::size_t row = 0;
            for (int tx = 0; tx < 12; ++tx) {
                const int t = ty * 12 + tx;
                if (!probe.source().isEmpty(t)) {
                    row += probe.cache().tile(t)->byteSize();
                    ++stored;
                }
            }
            biggestRow = std::max(biggestRow, row);
        }
    }
    DeepShadowMapOptions options;
    options.cacheBytes = 2 * biggestRow;
    DeepShadowMap map(fx.file.path, options);
    REQUIRE(options.cacheBytes < map.decodedBytes() / 4);
    LookupOptions lookup;
    lookup.filter = PixelFilter(FilterType::Box, 3.0);
    LookupContext ctx;
    float v;
    for (int y = 0; y < 96; ++y) {
        for (int x = 0; x < 96; ++x) {
            map.lookupRaster(x + 0.5, y + 0.5, 0.1 * ((x * 7 + y * 3) % 200), lookup, ctx, &v);
            REQUIRE(map.cache().stats().loads <= static_cast<std::uint64_t>(stored));
        }
    }
    CHECK(map.cache().stats().loads == static_cast<std::uint64_t>(stored));
    CHECK(map.cache().stats().evictions > 0);
}

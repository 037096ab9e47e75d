#include "io/TileCache.h"

#include "IoTestUtil.h"
#include "core/Error.h"

#include <catch2/catch.hpp>

#include <atomic>
#include <thread>

using namespace dsm;
using namespace dsm::test;

namespace {

struct CacheFixture
{
    TempFile file{"cache.dtex"};
    RandomMap map;
    std::shared_ptr<TileSource> source;

    CacheFixture()
    {
        map = randomMap(11, basicSettings(32, 16, 4), 10, 0.0); // 8 x 4 = 32 tiles, none empty
        writeMap(file.path, map);
        source = std::make_shared<TileSource>(file.path);
    }
};

} // namespace

TEST_CASE("TileCache: hits, misses and byte-bounded CLOCK eviction", "[io][cache]")
{
    CacheFixture fx;
    const std::size_t tileBytes = fx.source->loadTile(0)->byteSize();
    const std::size_t budget =
        tileBytes + fx.source->loadTile(1)->byteSize() + fx.source->loadTile(2)->byteSize() - 1;
    // Room for tiles 0 and 2 (or 0 and 1), but not all three.
    TileCache cache(fx.source, budget);
    CHECK(cache.budget() == budget);
    auto t0 = cache.tile(0);
    CHECK(t0->byteSize() == tileBytes);
    cache.tile(1);
    cache.tile(0); // a hit marks 0; 1 has not been used since its load
    CHECK(cache.stats().hits == 1);
    CHECK(cache.stats().misses == 2);
    cache.tile(2); // over budget: the hand spares the marked 0 and evicts 1
    TileCache::Stats s = cache.stats();
    CHECK(s.tiles == 2);
    CHECK(s.evictions == 1);
    CHECK(s.bytes <= cache.budget());
    cache.tile(0);
    CHECK(cache.stats().hits == 2); // 0 survived
    cache.tile(1);
    CHECK(cache.stats().misses == 4); // 1 had been evicted

    for (int t = 0; t < fx.source->tileCount(); ++t) {
        cache.tile(t);
        REQUIRE(cache.stats().bytes <= cache.budget());
    }
    cache.setBudget(0);
    CHECK(cache.stats().tiles <= 1);
    CHECK(cache.tile(5)->function(1, 1) == fx.map.at(21, 1)); // a budget of 0 still serves tiles
    cache.clear();
    CHECK(cache.stats().tiles == 0);
    CHECK(cache.stats().bytes == 0);
    CHECK_THROWS_AS(cache.tile(32), ValueError);
}

TEST_CASE("TileCache: concurrent requests through a small cache give the stored tiles", "[io][cache][threads]")
{
    // 16 threads hammer a cache that holds 3 of 32 tiles, so loads, waits on in-flight
    // loads and evictions all interleave; every tile handed out must be the right one.
    CacheFixture fx;
    TileCache cache(fx.source, 3 * fx.source->loadTile(0)->byteSize());
    std::atomic<int> wrong{0};
    std::vector<std::thread> threads;
    for (int t = 0; t < 16; ++t) {
        threads.emplace_back([&, t]() {
            std::mt19937 rng(static_cast<std::uint32_t>(t));
            for (int k = 0; k < 400; ++k) {
                const int index = static_cast<int>(rng() % 32);
                const auto tile = cache.tile(index);
                const int lx = static_cast<int>(rng() % 4);
                const int ly = static_cast<int>(rng() % 4);
                if (tile->function(lx, ly) != fx.map.at(tile->x0() + lx, tile->y0() + ly) ||
                    tile->x0() != (index % 8) * 4 || tile->y0() != (index / 8) * 4) {
                    ++wrong;
                }
            }
        });
    }
    for (std::thread& th : threads) {
        th.join();
    }
    CHECK(wrong == 0);
    const TileCache::Stats s = cache.stats();
    CHECK(s.hits + s.misses == 16 * 400);
    CHECK(s.evictions > 0);
}

TEST_CASE("TileCache: a corrupt tile is reported every time and never cached", "[io][cache]")
{
    CacheFixture fx;
    std::vector<std::uint8_t> bytes = readBytes(fx.file.path);
    const std::size_t e = entryOffset(bytes, 3);
    bytes[static_cast<std::size_t>(detail::getU64(bytes.data() + e + 8)) + 20] ^= 0xff;
    TempFile bad("cache_corrupt.dtex");
    writeBytes(bad.path, bytes);
    auto source = std::make_shared<TileSource>(bad.path); // the table is fine
    TileCache cache(source);
    CHECK_THROWS_AS(cache.tile(3), FormatError);
    CHECK_THROWS_AS(cache.tile(3), FormatError);
    CHECK(cache.stats().tiles == 0);
    CHECK_NOTHROW(cache.tile(2));
}

TEST_CASE("TileCache: a tile's generation changes exactly when the cache drops it; loads count decodes",
          "[io][cache]")
{
    // A holder (a LookupContext) compares generations to learn, without a lock, that the
    // cache no longer keeps its copy; so a hit or a load must not change it, and every
    // eviction and clear() must.
    CacheFixture fx;
    const std::size_t tileBytes = fx.source->loadTile(0)->byteSize();
    TileCache cache(fx.source, tileBytes + tileBytes / 2); // room for one tile
    std::uint32_t g0 = 99, again = 98;
    auto t0 = cache.tile(0, g0);
    CHECK(g0 == cache.generation(0));
    cache.tile(0, again); // a hit
    CHECK(again == g0);
    CHECK(cache.generation(0) == g0);
    CHECK(cache.stats().loads == 1);
    std::uint32_t g1 = 0;
    cache.tile(1, g1); // evicts 0
    CHECK(cache.stats().evictions == 1);
    CHECK(cache.generation(0) != g0);
    CHECK(cache.generation(1) == g1);
    std::uint32_t g0b = 0;
    auto t0b = cache.tile(0, g0b); // reloaded (and 1 evicted)
    CHECK(g0b == cache.generation(0));
    CHECK(t0b != t0); // a fresh copy; the old one lives on in t0
    CHECK(t0->function(1, 1) == t0b->function(1, 1));
    CHECK(cache.generation(1) != g1);
    CHECK(cache.stats().loads == 3);
    CHECK(cache.stats().hits == 1);
    cache.clear();
    CHECK(cache.generation(0) != g0b);
    CHECK(cache.stats().loads == 3);
}

// io/MapStatistics.h against counts taken straight from the pixels that were written.

#include "io/DtexWriter.h"
#include "io/MapStatistics.h"

#include "IoTestUtil.h"

#include <catch2/catch.hpp>

#include <algorithm>

using namespace dsm;
using namespace dsm::test;

TEST_CASE("mapStatistics counts what was written, tile by tile and pixel by pixel", "[io][statistics]")
{
    const int channels = GENERATE(1, 3);
    const std::uint32_t seed = GENERATE(1u, 2u, 3u);
    DtexWriterSettings settings = basicSettings(10, 9, 4); // partial tiles on the right and bottom
    settings.channels = channels;
    RandomMap written = randomMap(seed, settings, 6, 0.3);
    // The first tile all empty: stored as an empty tile.
    for (int y = 0; y < 4; ++y) {
        for (int x = 0; x < 4; ++x) {
            written.pixels[static_cast<std::size_t>(y * 10 + x)] = VisibilityFunction(channels);
        }
    }
    const std::string path = tmpPath("statistics.dtex");
    writeMap(path, written);

    std::uint64_t nodes = 0, maxNodes = 0, empty = 0, lit = 0;
    double nearest = INFINITY, farthest = -INFINITY;
    for (const VisibilityFunction& f : written.pixels) {
        nodes += f.size();
        maxNodes = std::max<std::uint64_t>(maxNodes, f.size());
        empty += f.empty();
        bool allOne = true;
        for (std::size_t k = 0; k < f.size(); ++k) {
            for (int c = 0; c < channels; ++c) {
                allOne = allOne && f.value(k, c) >= 1.0f;
            }
        }
        lit += allOne;
        if (!f.empty()) {
            nearest = std::min(nearest, double(f.depth(0)));
            farthest = std::max(farthest, double(f.depth(f.size() - 1)));
        }
    }
    const DeepShadowMap map(path);
    const MapStatistics s = mapStatistics(map);
    CHECK(s.nodes == nodes);
    CHECK(s.maxNodes == maxNodes);
    CHECK(s.emptyPixels == empty);
    CHECK(s.fullyLitPixels == lit);
    CHECK(s.nearestDepth == nearest);
    CHECK(s.farthestDepth == farthest);
    CHECK(s.emptyTiles >= 1);
    std::uint32_t stored = 0;
    for (const auto& [name, count] : s.tilesByCompression) {
        stored += count;
    }
    CHECK(stored + s.emptyTiles == 9); // 3 x 3 tiles
    CHECK(s.biasNearest > 0.0);
}

TEST_CASE("mapStatistics of a map without nodes: every pixel empty and lit, no depth range", "[io][statistics]")
{
    const std::string path = tmpPath("statistics-empty.dtex");
    RandomMap written = randomMap(5, basicSettings(6, 5, 4), 4, 1.0);
    writeMap(path, written);
    const MapStatistics s = mapStatistics(DeepShadowMap(path));
    CHECK(s.nodes == 0);
    CHECK(s.emptyPixels == 30);
    CHECK(s.fullyLitPixels == 30);
    CHECK_FALSE(s.anyNodes());
    CHECK(s.biasNearest == 0.0);
}

#include "io/DeepTile.h"

#include "IoTestUtil.h"
#include "core/Error.h"

#include <catch2/catch.hpp>

#include <cmath>

using namespace dsm;

namespace {

// Packs functions into a DeepTile the way TileSource does.
DeepTile makeTile(const std::vector<VisibilityFunction>& functions, int w, int h, int channels)
{
    std::vector<std::uint32_t> starts{0};
    std::vector<float> depths, values;
    for (const VisibilityFunction& f : functions) {
        depths.insert(depths.end(), f.depths().begin(), f.depths().end());
        values.insert(values.end(), f.valueData().begin(), f.valueData().end());
        starts.push_back(static_cast<std::uint32_t>(depths.size()));
    }
    return DeepTile(10, 20, w, h, channels, starts, depths, values);
}

} // namespace

TEST_CASE("DeepTile: evaluatePixel matches TransmittanceFunction::evaluate", "[io][tile]")
{
    // The tile evaluates its flat arrays with its own search; it must agree bit for bit with
    // core's evaluation for any depth and any starting cursor, in both interpretations.
    std::mt19937 rng(7);
    for (int channels : {1, 3}) {
        std::vector<VisibilityFunction> functions;
        for (int p = 0; p < 12; ++p) {
            functions.push_back(test::randomFunction(rng, channels, 40, 0.1));
        }
        const DeepTile tile = makeTile(functions, 4, 3, channels);
        std::uniform_real_distribution<double> zDist(-2.0, 80.0);
        for (int p = 0; p < 12; ++p) {
            const PixelNodes nodes = tile.pixel(p % 4, p / 4);
            REQUIRE(nodes.count == functions[static_cast<std::size_t>(p)].size());
            for (Interpretation interp : {Interpretation::Continuous, Interpretation::Discrete}) {
                EvaluationCursor tileCursor, coreCursor;
                for (int k = 0; k < 300; ++k) {
                    // Include the node depths themselves (steps) as query points.
                    double z = zDist(rng);
                    if (nodes.count > 0 && k % 3 == 0) {
                        z = nodes.depths[static_cast<std::size_t>(k) % nodes.count];
                    }
                    if (k % 50 == 0) {
                        tileCursor.node = static_cast<std::size_t>(rng() % 1000); // stale hints are only hints
                    }
                    float a[3], b[3];
                    evaluatePixel(nodes, z, a, tileCursor, interp);
                    functions[static_cast<std::size_t>(p)].evaluate(z, b, coreCursor, interp);
                    for (int c = 0; c < channels; ++c) {
                        REQUIRE(a[c] == b[c]);
                    }
                }
            }
        }
    }
}

TEST_CASE("DeepTile: analytic cases and NaN depth", "[io][tile]")
{
    VisibilityFunction f(1);
    f.appendUniform(1.0f, 1.0f);
    f.appendUniform(3.0f, 0.5f); // a ramp from 1 to 0.5 over [1, 3]
    f.appendUniform(3.0f, 0.2f); // then a step down to 0.2 at z = 3
    const DeepTile tile = makeTile({f, VisibilityFunction(1)}, 2, 1, 1);
    const PixelNodes nodes = tile.pixel(0, 0);
    EvaluationCursor cursor;
    float v;
    evaluatePixel(nodes, 0.0, &v, cursor, Interpretation::Continuous);
    CHECK(v == 1.0f); // before the first node: its value
    evaluatePixel(nodes, 2.0, &v, cursor, Interpretation::Continuous);
    CHECK(v == Approx(0.75f)); // halfway along the ramp
    evaluatePixel(nodes, 2.0, &v, cursor, Interpretation::Discrete);
    CHECK(v == 1.0f); // discrete: the last node at or before z
    evaluatePixel(nodes, 3.0, &v, cursor, Interpretation::Continuous);
    CHECK(v == 0.2f); // on the step: the value after it
    evaluatePixel(nodes, 100.0, &v, cursor, Interpretation::Continuous);
    CHECK(v == 0.2f);
    evaluatePixel(nodes, std::nan(""), &v, cursor, Interpretation::Continuous);
    CHECK(v == 1.0f); // NaN terminates and reads as before the first node
    evaluatePixel(tile.pixel(1, 0), 5.0, &v, cursor, Interpretation::Continuous);
    CHECK(v == 1.0f); // an empty pixel is fully lit

    CHECK(tile.function(0, 0) == f);
    CHECK_THROWS_AS(tile.function(2, 0), ValueError);
    CHECK(tile.x0() == 10);
    CHECK(tile.y0() == 20);
    CHECK(tile.byteSize() > 0);
}

TEST_CASE("DeepTile: inconsistent sizes are a ValueError", "[io][tile]")
{
    CHECK_THROWS_AS(DeepTile(0, 0, 2, 1, 1, {0, 1}, {1.0f}, {1.0f}), ValueError); // 2 pixels need 3 starts
    CHECK_THROWS_AS(DeepTile(0, 0, 1, 1, 3, {0, 1}, {1.0f}, {1.0f}), ValueError); // 3 channels need 3 values
    CHECK_NOTHROW(DeepTile::emptyTile(0, 0, 5, 3, 3));
}

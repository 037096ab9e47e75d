#include "io/DeepTile.h"

#include "IoTestUtil.h"
#include "tests/core/Reference.h"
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

TEST_CASE("DeepTile: evaluatePixel matches a linear-scan reference in both interpretations", "[io][tile]")
{
    // The expected value is test::referenceNodesValue: a linear scan written from the
    // definition of V(z) (tests/core/Reference.h), sharing no code with evaluateNodes. It reads
    // the functions the tile was packed from, so the tile's pixel indexing is checked too.
    // Depths: random ones, every node depth (both sides of each step are then covered: the
    // node itself returns the value after the step, and z just below it the value before),
    // and midpoints between consecutive nodes; stale cursors are only hints.
    std::mt19937 rng(7);
    for (int channels : {1, 3}) {
        std::vector<VisibilityFunction> functions;
        for (int p = 0; p < 12; ++p) {
            functions.push_back(test::randomFunction(rng, channels, 40, 0.1));
        }
        const DeepTile tile = makeTile(functions, 4, 3, channels);
        std::uniform_real_distribution<double> zDist(-2.0, 80.0);
        for (int p = 0; p < 12; ++p) {
            const VisibilityFunction& f = functions[static_cast<std::size_t>(p)];
            const PixelNodes nodes = tile.pixel(p % 4, p / 4);
            REQUIRE(nodes.count == f.size());
            std::vector<double> probes;
            for (int k = 0; k < 200; ++k) {
                probes.push_back(zDist(rng));
            }
            for (std::size_t k = 0; k < f.size(); ++k) {
                probes.push_back(f.depth(k));
                probes.push_back(std::nextafter(f.depth(k), -1e30f)); // just before a step
                if (k + 1 < f.size()) {
                    probes.push_back(0.5 * (static_cast<double>(f.depth(k)) + f.depth(k + 1)));
                }
            }
            for (Interpretation interp : {Interpretation::Continuous, Interpretation::Discrete}) {
                INFO("pixel " << p << ", " << channels << " channels, " << toString(interp) << ": " << f);
                EvaluationCursor cursor;
                for (std::size_t k = 0; k < probes.size(); ++k) {
                    const double z = probes[k];
                    if (k % 50 == 0) {
                        cursor.node = static_cast<std::size_t>(rng() % 1000);
                    }
                    float got[3];
                    evaluatePixel(nodes, z, got, cursor, interp);
                    for (int c = 0; c < channels; ++c) {
                        INFO("z " << z << ", channel " << c);
                        const double expected = test::referenceValue(f, z, c, interp);
                        if (interp == Interpretation::Discrete) {
                            REQUIRE(got[c] == static_cast<float>(expected)); // a stored value, exactly
                        } else {
                            REQUIRE(got[c] == Approx(expected).margin(1e-6));
                        }
                    }
                }
            }
        }
    }
}

TEST_CASE("DeepTile: both interpretations on a hand-made pixel", "[io][tile]")
{
    // Nodes (1, 0.9), (3, 0.5), (3, 0.2), (5, 0.1): a ramp, a step at 3, a ramp, then flat.
    VisibilityFunction f(1);
    f.appendUniform(1.0f, 0.9f);
    f.appendUniform(3.0f, 0.5f);
    f.appendUniform(3.0f, 0.2f);
    f.appendUniform(5.0f, 0.1f);
    const DeepTile tile = makeTile({f}, 1, 1, 1);
    const PixelNodes nodes = tile.pixel(0, 0);
    auto at = [&](double z, Interpretation interp) {
        EvaluationCursor cursor;
        float v;
        evaluatePixel(nodes, z, &v, cursor, interp);
        return v;
    };
    const Interpretation C = Interpretation::Continuous, D = Interpretation::Discrete;
    CHECK(at(0.0, C) == 0.9f); // before the first node: its value (not 1)
    CHECK(at(0.0, D) == 0.9f);
    CHECK(at(2.0, C) == Approx(0.7)); // halfway from 0.9 to 0.5
    CHECK(at(2.0, D) == 0.9f);        // the last node at or before 2 is (1, 0.9)
    CHECK(at(2.999, C) == Approx(0.9 - 0.4 * 1.999 / 2.0));
    CHECK(at(2.999, D) == 0.9f);
    CHECK(at(3.0, C) == 0.2f); // on the step: the value after it
    CHECK(at(3.0, D) == 0.2f);
    CHECK(at(4.0, C) == Approx(0.15)); // halfway from 0.2 to 0.1
    CHECK(at(4.0, D) == 0.2f);
    CHECK(at(9.0, C) == 0.1f); // after the last node: its value
    CHECK(at(9.0, D) == 0.1f);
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

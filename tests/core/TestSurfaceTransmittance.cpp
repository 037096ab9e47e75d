#include "core/Error.h"
#include "core/SurfaceTransmittance.h"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

using namespace dsm;

namespace {
SurfaceHit grey(float z, float o) { return SurfaceHit{z, {o, o, o}}; }
} // namespace

TEST_CASE("Surface transmittance: a stack of planes gives the product of (1 - alpha)", "[core][surface]")
{
    // Planes at z = 1..4 with opacities 0.5, 0.2, 0.1, 0.4 (given out of order): behind plane k
    // the energy is the product of (1 - alpha) of the planes in front of it.
    std::vector<SurfaceHit> hits = {grey(3, 0.1f), grey(1, 0.5f), grey(4, 0.4f), grey(2, 0.2f)};
    const TransmittanceFunction t = surfaceTransmittance(hits, 1);
    REQUIRE(t.size() == 8); // two nodes per hit
    const double expected[] = {1.0, 0.5, 0.5 * 0.8, 0.5 * 0.8 * 0.9, 0.5 * 0.8 * 0.9 * 0.6};
    for (int k = 0; k < 4; ++k) {
        CHECK(t.depth(2 * k) == static_cast<float>(k + 1));
        CHECK(t.depth(2 * k + 1) == static_cast<float>(k + 1));
        CHECK(t.value(2 * k) == Approx(expected[k]));     // E_in
        CHECK(t.value(2 * k + 1) == Approx(expected[k + 1])); // E_out
        CHECK(t.evaluate(k + 1.5) == Approx(expected[k + 1]));
    }
    CHECK(t.evaluate(0.5) == 1.0f);
    CHECK_NOTHROW(t.validate());
}

TEST_CASE("Surface transmittance: opacity 0 adds no node, opacity 1 stops the ray", "[core][surface][extreme]")
{
    std::vector<SurfaceHit> clear = {grey(1, 0.0f), grey(2, 0.0f)};
    CHECK(surfaceTransmittance(clear, 1).empty()); // fully lit: nothing changes

    std::vector<SurfaceHit> opaque = {grey(1, 0.3f), grey(2, 1.0f), grey(3, 0.5f)};
    const TransmittanceFunction t = surfaceTransmittance(opaque, 1);
    REQUIRE(t.size() == 4); // the hit behind the opaque wall is never reached
    CHECK(t.value(3) == 0.0f);
    CHECK(t.evaluate(10.0) == 0.0f);
}

TEST_CASE("Surface transmittance: 10,000 coincident layers share one step and do not drift",
          "[core][surface][extreme]")
{
    std::vector<SurfaceHit> hits(10000, grey(5.0f, 1e-4f));
    const TransmittanceFunction t = surfaceTransmittance(hits, 1);
    REQUIRE(t.size() == 2);
    // (1 - 1e-4)^10000 = exp(10000 ln(1 - 1e-4)) = 0.367861...
    CHECK(t.value(1) == Approx(std::pow(1.0 - 1e-4, 10000.0)).epsilon(1e-6));

    // 10,000 distinct layers of opacity 0.5 underflow to 0 and stop: no denormal garbage.
    std::vector<SurfaceHit> many;
    for (int i = 0; i < 10000; ++i) {
        many.push_back(grey(static_cast<float>(i), 0.5f));
    }
    const TransmittanceFunction deep = surfaceTransmittance(many, 1);
    CHECK(deep.evaluate(1e5) == 0.0f);
    CHECK(deep.size() < 400); // stops when float energy reaches 0 (2^-149), not at 20,000 nodes
    CHECK_NOTHROW(deep.validate());
}

TEST_CASE("Surface transmittance: coincident hits are applied in the order given", "[core][surface]")
{
    std::vector<SurfaceHit> hits = {grey(2, 0.5f), SurfaceHit{1, {0.2f, 0.4f, 0.6f}}, grey(2, 0.5f)};
    const TransmittanceFunction t = surfaceTransmittance(hits, 3);
    REQUIRE(t.size() == 4);
    CHECK(t.value(1, 0) == Approx(0.8));
    CHECK(t.value(1, 1) == Approx(0.6));
    CHECK(t.value(1, 2) == Approx(0.4));
    CHECK(t.value(3, 2) == Approx(0.4 * 0.25));
}

TEST_CASE("Surface transmittance: the cutoff stops early and errs by at most the cutoff", "[core][surface]")
{
    std::vector<SurfaceHit> hits;
    for (int i = 0; i < 20; ++i) {
        hits.push_back(grey(static_cast<float>(i), 0.3f));
    }
    std::vector<SurfaceHit> copy = hits;
    const TransmittanceFunction exact = surfaceTransmittance(copy, 1);
    const TransmittanceFunction cut = surfaceTransmittance(hits, 1, 0.05f);
    CHECK(cut.size() < exact.size());
    CHECK(cut.value(cut.size() - 1) <= 0.05f);
    CHECK(maxAbsDifference(exact, cut) <= 0.05 + 1e-7);
}

TEST_CASE("Surface transmittance: opacities outside [0, 1] and NaN are rejected", "[core][surface][errors]")
{
    std::vector<SurfaceHit> nan = {grey(1, std::numeric_limits<float>::quiet_NaN())};
    CHECK_THROWS_WITH(surfaceTransmittance(nan, 1), Catch::Contains("opacity") && Catch::Contains("[0, 1]"));
    std::vector<SurfaceHit> big = {grey(1, 0.5f), grey(2, 1.5f)};
    CHECK_THROWS_WITH(surfaceTransmittance(big, 1), Catch::Contains("hit 1"));
    std::vector<SurfaceHit> negative = {grey(1, -0.1f)};
    CHECK_THROWS_AS(surfaceTransmittance(negative, 1), ValueError);
    std::vector<SurfaceHit> infiniteDepth = {grey(std::numeric_limits<float>::infinity(), 0.5f)};
    CHECK_THROWS_WITH(surfaceTransmittance(infiniteDepth, 1), Catch::Contains("depth"));
    std::vector<SurfaceHit> ok = {grey(1, 0.5f)};
    CHECK_THROWS_AS(surfaceTransmittance(ok, 1, 1.0f), ValueError);
}

TEST_CASE("Surface transmittance: random hits match the product of (1 - alpha) at every depth",
          "[core][surface][property]")
{
    // The expected value is written from the definition: the energy at depth z is the
    // product of (1 - opacity) over the hits at or before z (a point on a surface is
    // shadowed by it), computed here in double from the hits as generated, before any sort.
    // Both entry points are checked against it, not against each other: the checked one on
    // the shuffled hits, the bake's unchecked one on the same hits sorted here by depth.
    // Depths lie on a grid of whole numbers, so probing at k - 0.5, k and k + 0.5 covers both
    // sides of every step and the flat parts between; grey and RGB, in both interpretations
    // (a staircase reads the same either way).
    std::mt19937 rng(11);
    std::uniform_real_distribution<float> unit(0.0f, 1.0f);
    std::uniform_int_distribution<int> depthGrid(0, 20);
    for (int trial = 0; trial < 1000; ++trial) {
        const int channels = trial % 2 == 0 ? 3 : 1;
        std::vector<SurfaceHit> hits(static_cast<std::size_t>(trial % 12));
        for (SurfaceHit& h : hits) {
            h.z = static_cast<float>(depthGrid(rng));
            h.opacity = {unit(rng), unit(rng), unit(rng)};
            if (unit(rng) < 0.1f) {
                h.opacity[rng() % 3] = unit(rng) < 0.5f ? 0.0f : 1.0f; // clear and opaque hits too
            }
        }
        const std::vector<SurfaceHit> original = hits;
        std::vector<SurfaceHit> sorted = hits;
        std::stable_sort(sorted.begin(), sorted.end(),
                         [](const SurfaceHit& a, const SurfaceHit& b) { return a.z < b.z; });
        const TransmittanceFunction t = surfaceTransmittance(hits, channels);
        REQUIRE_NOTHROW(t.validate());
        TransmittanceFunction fast(1);
        surfaceTransmittanceOfSortedHits(sorted, channels, 0.0f, fast);
        REQUIRE(fast.channels() == channels);
        for (int half = -3; half <= 43; ++half) {
            const double z = 0.5 * half;
            for (int c = 0; c < channels; ++c) {
                double expected = 1.0;
                for (const SurfaceHit& h : original) {
                    if (h.z <= z) {
                        expected *= 1.0 - h.opacity[static_cast<std::size_t>(c)];
                    }
                }
                for (Interpretation interp : {Interpretation::Continuous, Interpretation::Discrete}) {
                    INFO("trial " << trial << ", z " << z << ", channel " << c << ", " << toString(interp));
                    float v[3], w[3];
                    EvaluationCursor cursor, fastCursor;
                    t.evaluate(z, v, cursor, interp);
                    fast.evaluate(z, w, fastCursor, interp);
                    REQUIRE(v[c] == Approx(expected).margin(1e-6));
                    REQUIRE(w[c] == Approx(expected).margin(1e-6));
                }
            }
        }
    }
}

TEST_CASE("Surface transmittance builder: a reused function, any size hint and channel change give the "
          "same function",
          "[core][surface][property]")
{
    // The bake reuses one function per lane and sizes it from the raw hit count, which may be
    // smaller (a hint of 0) or larger (duplicates dropped) than what is written: the builder
    // must grow past the hint and trim what an earlier, longer ray left behind.
    std::mt19937 rng(23);
    std::uniform_real_distribution<float> unit(0.0f, 1.0f);
    std::uniform_int_distribution<int> depthGrid(0, 30);
    SurfaceTransmittanceBuilder builder;
    TransmittanceFunction reused(1);
    for (int trial = 0; trial < 2000; ++trial) {
        const int channels = trial % 3 == 0 ? 3 : 1;
        std::vector<SurfaceHit> hits(static_cast<std::size_t>(rng() % 40));
        for (SurfaceHit& h : hits) {
            h.z = static_cast<float>(depthGrid(rng));
            h.opacity = {unit(rng), unit(rng), unit(rng)};
        }
        const float cutoff = trial % 4 == 0 ? 0.05f : 0.0f;
        const TransmittanceFunction expected = surfaceTransmittance(hits, channels, cutoff); // sorts hits
        const std::size_t hints[] = {0, 1, hits.size() / 2, hits.size(), 3 * hits.size() + 7};
        const std::size_t hint = hints[rng() % 5];
        builder.begin(reused, channels, cutoff, hint);
        for (const SurfaceHit& h : hits) {
            if (!builder.addHit(h.z, h.opacity.data())) {
                break;
            }
        }
        builder.finish();
        INFO("trial " << trial << ", " << hits.size() << " hits, hint " << hint << ", channels " << channels);
        REQUIRE(reused.channels() == channels);
        REQUIRE(reused == expected);
    }
}

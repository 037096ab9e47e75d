#include "core/Error.h"
#include "core/SurfaceTransmittance.h"
#include "core/VisibilityMerge.h"

#include "Reference.h"

#include <catch2/catch.hpp>

#include <algorithm>
#include <random>
#include <set>

using namespace dsm;

TEST_CASE("Visibility: half the samples behind a plane of opacity alpha give 1 - alpha / 2",
          "[core][visibility]")
{
    // Partial coverage: the plane covers 8 of 16 equally weighted samples, so behind it the
    // pixel's visibility is the average 0.5 * 1 + 0.5 * (1 - alpha).
    const float alpha = 0.7f;
    std::vector<TransmittanceFunction> samples;
    for (int k = 0; k < 16; ++k) {
        std::vector<SurfaceHit> hits;
        if (k % 2 == 0) {
            hits.push_back(SurfaceHit{3.0f, {alpha, alpha, alpha}});
        }
        samples.push_back(surfaceTransmittance(hits, 1));
    }
    const VisibilityFunction v = mergeVisibility(samples, std::vector<float>(16, 1.0f));
    REQUIRE(v.size() == 2); // one step: the value before and after z = 3
    CHECK(v.evaluate(2.9) == 1.0f);
    CHECK(v.evaluate(3.0) == Approx(1.0 - alpha / 2));
    CHECK(v.evaluate(1e6) == Approx(1.0 - alpha / 2));
}

TEST_CASE("Visibility: weights are normalised; bad weights are rejected", "[core][visibility][errors]")
{
    TransmittanceFunction dark(1);
    dark.appendUniform(1.0f, 1.0f);
    dark.appendUniform(1.0f, 0.0f);
    const TransmittanceFunction lit(1);
    // Weights 3 and 1 (sum 4): V behind = 3/4 * 0 + 1/4 * 1.
    const VisibilityFunction v = mergeVisibility({dark, lit}, {3.0f, 1.0f});
    CHECK(v.evaluate(2.0) == Approx(0.25));
    // A zero weight removes the dark sample: what is left is fully lit (an empty function).
    CHECK(mergeVisibility({dark, lit}, {0.0f, 2.0f}).empty());
    CHECK(mergeVisibility({dark, lit}, {0.0f, 2.0f}).evaluate(2.0) == 1.0f);

    CHECK_THROWS_WITH(mergeVisibility({dark, lit}, {1.0f}), Catch::Contains("one weight per function"));
    CHECK_THROWS_WITH(mergeVisibility({dark, lit}, {1.0f, -1.0f}), Catch::Contains("weight 1"));
    CHECK_THROWS_WITH(mergeVisibility({dark, lit}, {0.0f, 0.0f}), Catch::Contains("all 2 filter weights are 0"));
    CHECK_THROWS_AS(mergeVisibility({dark}, {std::numeric_limits<float>::infinity()}), ValueError);
}

TEST_CASE("Visibility: grey and RGB samples give RGB", "[core][visibility]")
{
    TransmittanceFunction grey(1), rgb(3);
    grey.appendUniform(1.0f, 1.0f);
    grey.appendUniform(1.0f, 0.5f);
    const float one[3] = {1, 1, 1}, tint[3] = {1.0f, 0.5f, 0.0f};
    rgb.append(2.0f, one);
    rgb.append(2.0f, tint);
    const VisibilityFunction v = mergeVisibility({grey, rgb}, {1.0f, 1.0f});
    REQUIRE(v.channels() == 3);
    CHECK(v.evaluate(3.0, 0) == Approx(0.75));
    CHECK(v.evaluate(3.0, 1) == Approx(0.5));
    CHECK(v.evaluate(3.0, 2) == Approx(0.25));
}

namespace {

// The slow obvious reference: at each probe depth (both sides of every node and midpoints:
// sums of linear functions are linear), v must be the weighted average of all n functions.
void requireWeightedAverage(const std::vector<TransmittanceFunction>& functions, const std::vector<float>& weights,
                            const VisibilityFunction& v)
{
    double total = 0.0;
    for (float w : weights) {
        total += w;
    }
    std::vector<const TransmittanceFunction*> pointers;
    for (const TransmittanceFunction& f : functions) {
        pointers.push_back(&f);
    }
    for (double z : test::probeDepths(pointers)) {
        for (int c = 0; c < v.channels(); ++c) {
            double after = 0.0, before = 0.0;
            for (std::size_t k = 0; k < functions.size(); ++k) {
                after += weights[k] / total * test::referenceValue(functions[k], z, c);
                before += weights[k] / total * test::referenceValueBefore(functions[k], z, c);
            }
            float gotBefore[3];
            v.evaluateBefore(z, gotBefore);
            REQUIRE(v.evaluate(z, c) == Approx(after).margin(2e-6));
            REQUIRE(gotBefore[c] == Approx(before).margin(2e-6));
        }
    }
}

} // namespace

TEST_CASE("Visibility merge equals the O(m n^2) weighted average at every depth", "[core][visibility][property]")
{
    std::mt19937 rng(5);
    std::uniform_int_distribution<int> count(1, 24);
    std::uniform_real_distribution<float> weight(0.0f, 2.0f);
    for (int trial = 0; trial < 1500; ++trial) {
        const int n = count(rng);
        std::vector<TransmittanceFunction> functions;
        std::vector<float> weights;
        for (int k = 0; k < n; ++k) {
            functions.push_back(test::randomFunction(rng, trial % 3 == 0 && k % 2 ? 3 : 1, 10));
            weights.push_back(k % 7 == 3 ? 0.0f : weight(rng));
        }
        weights[0] = 0.5f; // at least one positive weight
        const VisibilityFunction v = mergeVisibility(functions, weights);
        REQUIRE_NOTHROW(v.validate(0.0f));

        std::set<float> distinct;
        for (std::size_t k = 0; k < functions.size(); ++k) {
            if (weights[k] > 0.0f) {
                distinct.insert(functions[k].depths().begin(), functions[k].depths().end());
            }
        }
        REQUIRE(v.size() <= 2 * distinct.size()); // at most the two sides of each input depth
        requireWeightedAverage(functions, weights, v);
    }
}

TEST_CASE("Visibility: thousands of sample functions with thousands of layers stay stable",
          "[core][visibility][extreme]")
{
    // 1024 samples, each a stack of 200 planes of opacity 0.01 at staggered depths: after all
    // planes every sample holds 0.99^200, and so must the average, with no drift.
    std::vector<TransmittanceFunction> samples;
    for (int k = 0; k < 1024; ++k) {
        std::vector<SurfaceHit> hits;
        for (int i = 0; i < 200; ++i) {
            hits.push_back(SurfaceHit{static_cast<float>(i) + static_cast<float>(k) / 1024.0f, {0.01f, 0.01f, 0.01f}});
        }
        samples.push_back(surfaceTransmittance(hits, 1));
    }
    const VisibilityFunction v = mergeVisibility(samples, std::vector<float>(samples.size(), 1.0f));
    CHECK(v.evaluate(1e4) == Approx(std::pow(0.99, 200)).epsilon(1e-5));
    CHECK(v.evaluate(-1.0) == 1.0f);
    CHECK_NOTHROW(v.validate(0.0f));
}

TEST_CASE("Visibility: one merger reused over many pixels matches the reference, with negative depths and -0",
          "[core][visibility][property]")
{
    // The bake reuses one merger per thread; its scratch must carry nothing from one pixel to
    // the next. Depths are shifted to straddle 0 (maps with a depth origin have negative
    // depths), and -0 and +0 must be one depth.
    std::mt19937 rng(11);
    std::uniform_int_distribution<int> count(1, 40);
    std::uniform_real_distribution<float> weight(0.1f, 2.0f);
    VisibilityMerger merger;
    VisibilityFunction reused(1);
    for (int trial = 0; trial < 1500; ++trial) {
        const int n = count(rng);
        std::vector<TransmittanceFunction> functions;
        std::vector<float> weights;
        for (int k = 0; k < n; ++k) {
            const TransmittanceFunction f = test::randomFunction(rng, trial % 4 == 0 && k % 3 ? 3 : 1, 12);
            TransmittanceFunction shifted(f.channels());
            for (std::size_t i = 0; i < f.size(); ++i) {
                const float z = f.depth(i) - 4.0f;
                shifted.append(z == 0.0f && (k % 2) ? -0.0f : z, f.values(i));
            }
            functions.push_back(shifted);
            weights.push_back(weight(rng));
        }
        std::vector<const TransmittanceFunction*> pointers;
        for (const TransmittanceFunction& f : functions) {
            pointers.push_back(&f);
        }
        merger.merge(pointers, weights, reused);
        requireWeightedAverage(functions, weights, reused);
        // -0 and +0 are one depth: at most the two sides of one step there.
        REQUIRE(std::count(reused.depths().begin(), reused.depths().end(), 0.0f) <= 2);
    }
}

#include "core/Compressor.h"
#include "core/Error.h"
#include "core/VisibilityMerge.h"
#include "core/VolumeTransmittance.h"

#include "Reference.h"

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <random>
#include <set>

using namespace dsm;

namespace {

// The properties Compressor.h promises, checked against the slow references.
void checkCompression(const VisibilityFunction& in, const VisibilityFunction& out, float eps)
{
    INFO("input " << in << "\noutput " << out << "\neps " << eps);
    REQUIRE(out.channels() == in.channels());
    REQUIRE(out.size() <= in.size());
    REQUIRE_NOTHROW(out.validate(0.0f)); // in [0, 1], non-increasing
    const std::set<float> inputDepths(in.depths().begin(), in.depths().end());
    for (float z : out.depths()) {
        REQUIRE(inputDepths.count(z) == 1); // only input depths
    }
    if (!in.empty()) {
        REQUIRE(out.depth(0) == in.depth(0));
        for (int c = 0; c < in.channels(); ++c) {
            REQUIRE(out.value(0, c) == in.value(0, c)); // the first node is kept exactly
        }
    }
    // The bound at every input depth (both sides of steps) and at every midpoint.
    const double tolerance = eps + 1e-6;
    for (double z : test::probeDepths({&in})) {
        for (int c = 0; c < in.channels(); ++c) {
            REQUIRE(std::abs(test::referenceValue(out, z, c) - test::referenceValue(in, z, c)) <= tolerance);
            REQUIRE(std::abs(test::referenceValueBefore(out, z, c) - test::referenceValueBefore(in, z, c)) <=
                    tolerance);
        }
    }
    REQUIRE(maxAbsDifference(in, out) <= tolerance);
    // A step taller than 2 eps stays a step: two output nodes at its depth.
    for (std::size_t i = 0; i + 1 < in.size(); ++i) {
        if (in.depth(i) != in.depth(i + 1)) {
            continue;
        }
        const float z = in.depth(i);
        for (int c = 0; c < in.channels(); ++c) {
            const double drop = test::referenceValueBefore(in, z, c) - test::referenceValue(in, z, c);
            if (drop > 2.0 * eps + 1e-6) {
                std::size_t atZ = 0;
                for (float d : out.depths()) {
                    atZ += d == z;
                }
                REQUIRE(atZ >= 2);
            }
        }
    }
}

VisibilityFunction smokeRamp(int nodes)
{
    // A smoke-like visibility: extinction varying smoothly along the ray.
    VolumeTransmittanceBuilder builder(1);
    builder.beginSegment();
    for (int i = 0; i < nodes; ++i) {
        const double z = 1.0 + i * 0.01;
        const float sigma = static_cast<float>(1.0 + 0.8 * std::sin(z * 3.0));
        builder.addSample(z, &sigma);
    }
    return builder.finish();
}

} // namespace

TEST_CASE("Compressor: property checks on thousands of random visibility functions",
          "[core][compress][property]")
{
    std::mt19937 rng(1);
    std::uniform_int_distribution<int> count(1, 8);
    for (int trial = 0; trial < 3000; ++trial) {
        const int channels = trial % 3 == 0 ? 3 : 1;
        // Visibility functions as the bake makes them: merges of sample functions.
        std::vector<TransmittanceFunction> samples;
        const int n = count(rng);
        for (int k = 0; k < n; ++k) {
            samples.push_back(test::randomFunction(rng, channels, 16));
        }
        const VisibilityFunction in = mergeVisibility(samples, std::vector<float>(samples.size(), 1.0f));
        for (float eps : {0.0f, 0.001f, 0.02f, 0.1f, 0.5f}) {
            checkCompression(in, compress(in, eps), eps);
        }
    }
}

TEST_CASE("Compressor: epsilon 0 keeps the function and drops only exactly collinear nodes",
          "[core][compress][extreme]")
{
    // A ramp with exactly representable values: the inner nodes lie exactly on the line.
    VisibilityFunction ramp(1);
    for (int k = 0; k <= 64; ++k) {
        ramp.appendUniform(static_cast<float>(k), 1.0f - static_cast<float>(k) / 64.0f);
    }
    const VisibilityFunction out = compress(ramp, 0.0f);
    REQUIRE(out.size() == 2);
    CHECK(out.value(1) == 0.0f);

    const VisibilityFunction smoke = smokeRamp(200);
    const VisibilityFunction lossless = compress(smoke, 0.0f);
    CHECK(maxAbsDifference(smoke, lossless) <= 1e-7);
    for (std::size_t i = 0; i < lossless.size(); ++i) {
        CHECK(lossless.value(i) == smoke.evaluate(lossless.depth(i))); // kept nodes exact
    }
}

TEST_CASE("Compressor: epsilon 1 leaves at most the first and last node", "[core][compress][extreme]")
{
    const VisibilityFunction smoke = smokeRamp(300);
    const VisibilityFunction out = compress(smoke, 1.0f);
    CHECK(out.size() <= 2);
    checkCompression(smoke, out, 1.0f);
}

TEST_CASE("Compressor: a smooth smoke function compresses well within its bound", "[core][compress]")
{
    const VisibilityFunction smoke = smokeRamp(500);
    const VisibilityFunction out = compress(smoke, 0.01f);
    checkCompression(smoke, out, 0.01f);
    CHECK(out.size() * 10 < smoke.size()); // 500 nodes to a few dozen
}

TEST_CASE("Compressor: steps taller than 2 eps stay steps, smaller ones may be smoothed",
          "[core][compress]")
{
    VisibilityFunction f(1);
    f.appendUniform(1.0f, 1.0f);
    f.appendUniform(1.0f, 0.5f);   // tall step
    f.appendUniform(2.0f, 0.5f);
    f.appendUniform(2.0f, 0.49f);  // tiny step: 0.01 < 2 * 0.02
    f.appendUniform(3.0f, 0.49f);
    const VisibilityFunction out = compress(f, 0.02f);
    checkCompression(f, out, 0.02f);
    CHECK(out.size() == 3); // the tall step's two nodes and a flat end within eps
}

TEST_CASE("Compressor: empty, single node, coincident layers, RGB", "[core][compress][extreme]")
{
    CHECK(compress(VisibilityFunction(1), 0.1f).empty());
    VisibilityFunction single(3);
    const float v[3] = {0.5f, 0.25f, 0.125f};
    single.append(4.0f, v);
    CHECK(compress(single, 0.1f) == single);

    // 10,000 nodes at one depth (coincident layers): only the sides of the step remain.
    VisibilityFunction layers(1);
    for (int i = 0; i <= 10000; ++i) {
        layers.appendUniform(5.0f, static_cast<float>(std::pow(0.9999, i)));
    }
    const VisibilityFunction out = compress(layers, 0.0f);
    REQUIRE(out.size() == 2);
    CHECK(out.value(1) == layers.value(10000));

    // RGB: the bound holds in every channel at once, with shared depths.
    VisibilityFunction rgb(3);
    for (int i = 0; i < 100; ++i) {
        const float z = static_cast<float>(i) * 0.1f;
        const float c[3] = {std::exp(-0.1f * z), std::exp(-0.5f * z), std::exp(-2.0f * z)};
        rgb.append(z, c);
    }
    checkCompression(rgb, compress(rgb, 0.005f), 0.005f);
}

TEST_CASE("Compressor: negative or NaN tolerance is rejected", "[core][compress][errors]")
{
    const VisibilityFunction f = smokeRamp(10);
    CHECK_THROWS_WITH(compress(f, -0.1f), Catch::Contains("tolerance"));
    CHECK_THROWS_AS(compress(f, std::numeric_limits<float>::quiet_NaN()), ValueError);
}

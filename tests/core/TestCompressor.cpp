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

// ---------------------------------------------------------------------------------------
// The bound in each interpretation, for the values stored, at depths from 1e-3 to 1e6.

namespace {

// The largest error of @a out read in @a interpretation against @a in read as a line
// (the exact visibility), by probing both sides of every node depth of either and every
// midpoint: exact, since between those depths the difference is linear.
double storedError(const VisibilityFunction& in, const VisibilityFunction& out, Interpretation interpretation)
{
    const bool discrete = interpretation == Interpretation::Discrete;
    double worst = 0.0;
    for (double z : test::probeDepths({&in, &out})) {
        for (int c = 0; c < in.channels(); ++c) {
            const double at = discrete ? test::referenceValue(out, z, c, Interpretation::Discrete) : test::referenceValue(out, z, c);
            const double before = discrete ? test::referenceDiscreteValueBefore(out, z, c) : test::referenceValueBefore(out, z, c);
            worst = std::max(worst, std::abs(at - test::referenceValue(in, z, c)));
            worst = std::max(worst, std::abs(before - test::referenceValueBefore(in, z, c)));
        }
    }
    return worst;
}

// A test quantiser: multiples of 1/512 (error at most 1/1024), monotone and idempotent.
float quantize512(float v) { return std::round(v * 512.0f) / 512.0f; }

// Depths of @a f mapped to offset + scale * z, rounded to float as a map stores them.
VisibilityFunction rescaled(const VisibilityFunction& f, double scale, double offset)
{
    VisibilityFunction out(f.channels());
    for (std::size_t i = 0; i < f.size(); ++i) {
        out.append(static_cast<float>(offset + scale * f.depth(i)), f.values(i));
    }
    return out;
}

// The most the input drops over one float step of depth: a discrete stair cannot end closer
// than that to where the input leaves its range.
double floatStepDrop(const VisibilityFunction& f)
{
    double worst = 0.0;
    for (std::size_t i = 0; i + 1 < f.size(); ++i) {
        const float z0 = f.depth(i), z1 = f.depth(i + 1);
        if (z1 > z0) {
            const double step = std::nextafter(z1, INFINITY) - z1;
            for (int c = 0; c < f.channels(); ++c) {
                worst = std::max(worst, (double(f.value(i, c)) - f.value(i + 1, c)) / (double(z1) - z0) * step);
            }
        }
    }
    return worst;
}

double totalDrop(const VisibilityFunction& f)
{
    double drop = 0.0;
    for (int c = 0; c < f.channels(); ++c) {
        drop += f.empty() ? 0.0 : 1.0 - f.value(f.size() - 1, c);
    }
    return drop;
}

} // namespace

TEST_CASE("Compressor: both interpretations keep the bound at depths from 1e-3 to 1e6, with and without "
          "quantised values",
          "[core][compress][property]")
{
    std::mt19937 rng(7);
    std::uniform_int_distribution<int> count(1, 6);
    // (scale, offset): grid spacing 0.25 scale; 1e6 + 0.25 is 4 float steps apart.
    const double placements[][2] = {{1e-4, 1e-3}, {1.0, 0.0}, {100.0, 50.0}, {1.0, 1e5}, {1e3, 1e6}, {1.0, 1e6}};
    VisibilityFunction reused(1);
    for (int trial = 0; trial < 1500; ++trial) {
        const int channels = trial % 3 == 0 ? 3 : 1;
        std::vector<TransmittanceFunction> samples;
        const int n = count(rng);
        for (int k = 0; k < n; ++k) {
            samples.push_back(test::randomFunction(rng, channels, 16));
        }
        const VisibilityFunction merged = mergeVisibility(samples, std::vector<float>(samples.size(), 1.0f));
        const double* placement = placements[trial % 6];
        const VisibilityFunction in = rescaled(merged, placement[0], placement[1]);
        for (Interpretation interpretation : {Interpretation::Continuous, Interpretation::Discrete}) {
            for (float eps : {0.0f, 0.001f, 0.004f, 0.02f, 0.1f}) {
                if (eps == 0.0f && interpretation == Interpretation::Discrete) {
                    continue; // lossless stairs are off by half a drop (Compressor.h)
                }
                for (bool quantised : {false, true}) {
                    CompressionOptions options;
                    options.epsilon = eps;
                    options.interpretation = interpretation;
                    if (quantised && eps >= 2.0f / 1024) {
                        options.quantize = quantize512;
                        options.quantizationError = 1.0f / 1024;
                    }
                    const VisibilityFunction out = compress(in, options);
                    // The bake's form: into a reused function, with the error measured inside.
                    const double measured = compress(in, options, reused);
                    REQUIRE(reused == out);
                    REQUIRE(measured == maxAbsDifference(in, Interpretation::Continuous, out, interpretation));
                    INFO("input " << in << "\noutput " << out << "\neps " << eps << ", "
                                  << toString(interpretation) << (options.quantize ? ", quantised" : ""));
                    REQUIRE_NOTHROW(out.validate(0.0f)); // in [0, 1], non-increasing
                    // Discrete stairs start at float depths: where the input drops more than
                    // the tolerance within one float step (depths of 1e5 and beyond), by that.
                    const double resolution =
                        interpretation == Interpretation::Discrete ? floatStepDrop(in) : 0.0;
                    REQUIRE(storedError(in, out, interpretation) <= eps + 1e-6 + resolution);
                    // The library's own measurement agrees with the reference.
                    REQUIRE(maxAbsDifference(in, Interpretation::Continuous, out, interpretation) ==
                            Approx(storedError(in, out, interpretation)).margin(1e-6));
                    if (options.quantize) {
                        for (float v : out.valueData()) {
                            REQUIRE(quantize512(v) == v); // what is stored is what was measured
                        }
                    }
                    if (interpretation == Interpretation::Continuous) {
                        REQUIRE(out.size() <= in.size());
                    } else if (resolution < 2.0 * (eps - options.quantizationError)) {
                        // Stairs end at input nodes, or where one channel has dropped by
                        // 2 (eps - rounding) since the stair began, less what the stair's
                        // end loses by being rounded down to a float depth.
                        const double per = 2.0 * (eps - options.quantizationError) - resolution;
                        REQUIRE(out.size() <= in.size() + static_cast<std::size_t>(totalDrop(in) / per) + 1);
                    }
                }
            }
        }
    }
}

TEST_CASE("Compressor: a discrete map of a smoke slab follows exp(-sigma d) within epsilon",
          "[core][compress]")
{
    // A slab of extinction 1 from depth 1 to 3 sampled every 0.05 (nodes exact, linear between:
    // the chord is within (sigma h)^2 / 8 = 3.1e-4 of exp). The numbers: 0.1 into the
    // slab the exact V is 0.905; a continuously compressed map read discretely said 1.000.
    VisibilityFunction slab(1);
    for (int i = 0; i <= 40; ++i) {
        const double d = 0.05 * i;
        slab.appendUniform(static_cast<float>(1.0 + d), static_cast<float>(std::exp(-d)));
    }
    const float eps = 0.01f;
    CompressionOptions options;
    options.epsilon = eps;
    options.interpretation = Interpretation::Discrete;
    const VisibilityFunction out = compress(slab, options);
    for (double d = -0.5; d <= 2.5; d += 0.0037) {
        const double exact = std::exp(-std::clamp(d, 0.0, 2.0));
        REQUIRE(test::referenceValue(out, 1.0 + d, 0, Interpretation::Discrete) == Approx(exact).margin(eps + 3.2e-4));
    }
    // Read continuously, the same nodes would not be a staircase of the slab: the
    // interpretation matters, so it is the one the map is compressed for.
    const VisibilityFunction continuous = compress(slab, eps);
    CHECK(std::abs(test::referenceValue(continuous, 1.1, 0, Interpretation::Discrete) - std::exp(-0.1)) > 0.05);
    // A staircase needs about (1 - e^-2) / (2 eps) = 43 stairs.
    CHECK(out.size() >= 40);
    CHECK(out.size() <= 50);
}

TEST_CASE("Compressor: discrete staircases keep steps at their depths and hold flat stretches exactly",
          "[core][compress]")
{
    // Two opaque-ish surfaces: flat, step, flat, step. A discrete map is exact for them.
    VisibilityFunction f(1);
    f.appendUniform(2.0f, 1.0f);
    f.appendUniform(2.0f, 0.5f);
    f.appendUniform(5.0f, 0.5f);
    f.appendUniform(5.0f, 0.2f);
    CompressionOptions options;
    options.epsilon = 0.01f;
    options.interpretation = Interpretation::Discrete;
    const VisibilityFunction out = compress(f, options);
    CHECK(storedError(f, out, Interpretation::Discrete) == 0.0);
    CHECK(out.size() == 3); // (2, 1) for before the first step, (2, 0.5), (5, 0.2)
    CHECK(out.depth(1) == 2.0f);
    CHECK(out.depth(2) == 5.0f);

    // Epsilon 0 keeps every node; a slope is then held at its middle (error half its drop).
    VisibilityFunction ramp(1);
    ramp.appendUniform(0.0f, 1.0f);
    ramp.appendUniform(1.0f, 0.5f);
    options.epsilon = 0.0f;
    const VisibilityFunction held = compress(ramp, options);
    CHECK(held.size() == 2);
    CHECK(maxAbsDifference(ramp, Interpretation::Continuous, held, Interpretation::Discrete) == Approx(0.25));
}

TEST_CASE("Compressor: quantisation larger than epsilon is refused", "[core][compress][errors]")
{
    CompressionOptions options;
    options.epsilon = 0.0f;
    options.quantize = quantize512;
    options.quantizationError = 1.0f / 1024;
    CHECK_THROWS_WITH(compress(smokeRamp(10), options), Catch::Contains("round by up to"));
    // At epsilon = the rounding, the stored map is within epsilon: all of it is rounding.
    options.epsilon = 1.0f / 1024;
    const VisibilityFunction smoke = smokeRamp(100);
    CHECK(storedError(smoke, compress(smoke, options), Interpretation::Continuous) <= 1.0 / 1024 + 1e-7);
}

TEST_CASE("Compressor: nodes held elsewhere compress as the function holding them does",
          "[core][compress][property]")
{
    // A bake compresses its pixels straight from the bucket filter's node buffer; the
    // discrete staircase and the general error measure then work on a copy.
    std::mt19937 rng(77);
    VisibilityFunction viaFunction(1), viaNodes(1);
    for (int i = 0; i < 400; ++i) {
        const VisibilityFunction f = test::randomFunction(rng, i % 4 == 0 ? 3 : 1, 40);
        for (Interpretation interpretation : {Interpretation::Continuous, Interpretation::Discrete}) {
            CompressionOptions options;
            options.epsilon = i % 5 == 0 ? 0.0f : 0.02f;
            options.interpretation = interpretation;
            const double a = compress(f, options, viaFunction);
            const double b = compress(nodesOf(f), options, viaNodes);
            INFO("input " << f);
            CHECK(a == b);
            CHECK(viaFunction == viaNodes);
            CHECK(nodesOf(f).toFunction() == f);
        }
    }
}

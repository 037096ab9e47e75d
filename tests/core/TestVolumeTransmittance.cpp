#include "core/Error.h"
#include "core/VolumeTransmittance.h"

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>

using namespace dsm;

namespace {

// A homogeneous slab [z0, z1] of extinction sigma sampled every h, with the last sample exactly
// at z1 (the segment's end is exact, as the marcher will do at span exits).
TransmittanceFunction slab(double z0, double z1, float sigma, double h, float cutoff = 0.0f)
{
    VolumeTransmittanceBuilder builder(1, cutoff);
    builder.beginSegment();
    const int steps = static_cast<int>(std::ceil((z1 - z0) / h - 1e-9));
    for (int i = 0; i <= steps; ++i) {
        if (!builder.addSample(std::min(z0 + i * h, z1), &sigma)) {
            break;
        }
    }
    return builder.finish();
}

} // namespace

TEST_CASE("Volume transmittance: a homogeneous slab gives exp(-sigma d) within the documented bound",
          "[core][volume]")
{
    // Trapezoid integration of a constant extinction is exact, so every node is
    // exp(-sigma (z - z0)). Between nodes the function is linear: the chord of exp lies above
    // it by at most (sigma h)^2 / 8 times the transmittance at the segment's start.
    const float sigma = 1.5f;
    const double h = 0.1;
    const TransmittanceFunction t = slab(1.0, 3.0, sigma, h);
    REQUIRE(t.size() == 21);
    REQUIRE_NOTHROW(t.validate());
    for (std::size_t i = 0; i < t.size(); ++i) {
        CHECK(t.value(i) == Approx(std::exp(-sigma * (t.depth(i) - 1.0))).epsilon(1e-6));
    }
    const double bound = (sigma * h) * (sigma * h) / 8.0;
    double worst = 0.0;
    for (double z = 0.0; z <= 4.0; z += 0.001) {
        const double exact = std::exp(-sigma * std::clamp(z - 1.0, 0.0, 2.0));
        const double error = std::abs(t.evaluate(z) - exact);
        worst = std::max(worst, error);
    }
    CHECK(worst <= bound);
    CHECK(worst > 0.5 * bound); // the bound is tight, not loose
}

TEST_CASE("Volume transmittance: error between nodes shrinks as h^2", "[core][volume]")
{
    const float sigma = 2.0f;
    double previous = 0.0;
    for (double h : {0.2, 0.1, 0.05, 0.025}) {
        const TransmittanceFunction t = slab(0.0, 2.0, sigma, h);
        double worst = 0.0;
        for (double z = 0.0; z <= 2.0; z += 0.0005) {
            worst = std::max(worst, std::abs(t.evaluate(z) - std::exp(-sigma * z)));
        }
        if (previous > 0.0) {
            CHECK(previous / worst == Approx(4.0).epsilon(0.1)); // halving h quarters the error
        }
        previous = worst;
    }
}

TEST_CASE("Volume transmittance: a linear ramp is exact at every node", "[core][volume]")
{
    // sigma(z) = a + b z on [0, 2]: optical depth a z + b z^2 / 2, which the trapezoid rule
    // integrates exactly.
    const double a = 0.5, b = 1.25;
    VolumeTransmittanceBuilder builder(1);
    builder.beginSegment();
    for (int i = 0; i <= 40; ++i) {
        const double z = i * 0.05;
        const float sigma = static_cast<float>(a + b * z);
        builder.addSample(z, &sigma);
    }
    const TransmittanceFunction t = builder.finish();
    for (std::size_t i = 0; i < t.size(); ++i) {
        const double z = t.depth(i);
        CHECK(t.value(i) == Approx(std::exp(-(a * z + 0.5 * b * z * z))).epsilon(1e-5));
    }
}

TEST_CASE("Volume transmittance: no nodes outside the segments, constant across gaps", "[core][volume]")
{
    VolumeTransmittanceBuilder builder(1);
    const float sigma = 1.0f;
    builder.beginSegment();
    builder.addSample(1.0, &sigma);
    builder.addSample(2.0, &sigma);
    builder.beginSegment(); // empty space from 2 to 5 is not integrated
    builder.addSample(5.0, &sigma);
    builder.addSample(6.0, &sigma);
    const TransmittanceFunction t = builder.finish();
    REQUIRE(t.size() == 4);
    CHECK(t.value(1) == Approx(std::exp(-1.0)));
    CHECK(t.value(2) == t.value(1));
    CHECK(t.evaluate(3.5) == t.value(1));
    CHECK(t.value(3) == Approx(std::exp(-2.0)));
}

TEST_CASE("Volume transmittance: runs of empty samples keep only their ends", "[core][volume]")
{
    VolumeTransmittanceBuilder builder(1);
    builder.beginSegment();
    const float zero = 0.0f;
    for (int i = 0; i <= 100; ++i) {
        builder.addSample(i * 0.1, &zero);
    }
    const TransmittanceFunction t = builder.finish();
    REQUIRE(t.size() == 2);
    CHECK(t.depth(0) == 0.0f);
    CHECK(t.depth(1) == Approx(10.0));
}

TEST_CASE("Volume transmittance: optical depths from 1e-8 to 1e4 stay finite and in [0, 1]",
          "[core][volume][extreme]")
{
    for (double density : {1e-6, 1e-4, 1e-2, 1.0, 1e2, 1e3, 1e4}) {
        for (double h : {0.001, 0.05, 1.0}) {
            const TransmittanceFunction t = slab(0.0, 1.0, static_cast<float>(density), h);
            INFO("density " << density << " step " << h);
            REQUIRE_NOTHROW(t.validate(0.0f));
            for (std::size_t i = 0; i < t.size(); ++i) {
                const double expected = std::exp(-density * t.depth(i));
                // Relative accuracy while representable; underflow goes to exactly 0.
                CHECK(t.value(i) == Approx(expected).epsilon(1e-5).margin(1e-37));
            }
        }
    }
    // Optical depth 1e-8: T = 1 - 1e-8 rounds to 1 in float but must not be above 1.
    const TransmittanceFunction thin = slab(0.0, 1.0, 1e-8f, 0.5);
    for (std::size_t i = 0; i < thin.size(); ++i) {
        CHECK(thin.value(i) <= 1.0f);
    }
}

TEST_CASE("Volume transmittance: cutoff, NaN and infinite extinction", "[core][volume][extreme]")
{
    // Stops as soon as T <= cutoff: later samples are ignored.
    const TransmittanceFunction cut = slab(0.0, 10.0, 1.0f, 0.1, 0.01f);
    CHECK(cut.value(cut.size() - 1) <= 0.01f);
    CHECK(cut.depth(cut.size() - 1) < 5.0f); // exp(-4.61) = 0.01

    VolumeTransmittanceBuilder builder(1);
    builder.beginSegment();
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const float negative = -3.0f;
    const float inf = std::numeric_limits<float>::infinity();
    const float one = 1.0f;
    builder.addSample(0.0, &nan);      // treated as empty
    builder.addSample(1.0, &negative); // treated as empty
    CHECK(builder.transmittance(0) == 1.0);
    builder.addSample(2.0, &one);
    CHECK(builder.transmittance(0) == Approx(std::exp(-0.5)));
    CHECK_FALSE(builder.addSample(3.0, &inf)); // an opaque wall: T = 0, stop
    const TransmittanceFunction t = builder.finish();
    CHECK(t.value(t.size() - 1) == 0.0f);
    CHECK_NOTHROW(t.validate());

    CHECK_THROWS_AS(VolumeTransmittanceBuilder(1, -0.1f), ValueError);
}

TEST_CASE("Volume transmittance: RGB extinction per channel", "[core][volume]")
{
    VolumeTransmittanceBuilder builder(3);
    builder.beginSegment();
    const float sigma[3] = {0.5f, 1.0f, 2.0f};
    builder.addSample(0.0, sigma);
    builder.addSample(1.0, sigma);
    const TransmittanceFunction t = builder.finish();
    REQUIRE(t.channels() == 3);
    CHECK(t.value(1, 0) == Approx(std::exp(-0.5)));
    CHECK(t.value(1, 1) == Approx(std::exp(-1.0)));
    CHECK(t.value(1, 2) == Approx(std::exp(-2.0)));
}

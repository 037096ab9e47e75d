#include "core/ProductMerge.h"
#include "core/SurfaceTransmittance.h"
#include "core/VolumeTransmittance.h"

#include "Reference.h"

#include <catch2/catch.hpp>

#include <cmath>
#include <map>
#include <random>

using namespace dsm;

namespace {

// |a| + |b| - (nodes at shared depths, pairing node for node): the merge's promised size.
std::size_t expectedProductSize(const TransmittanceFunction& a, const TransmittanceFunction& b)
{
    std::map<float, std::size_t> ca, cb;
    for (float z : a.depths()) {
        ++ca[z];
    }
    for (float z : b.depths()) {
        ++cb[z];
    }
    std::size_t shared = 0;
    for (const auto& [z, n] : ca) {
        auto it = cb.find(z);
        if (it != cb.end()) {
            shared += std::min(n, it->second);
        }
    }
    return a.size() + b.size() - shared;
}

} // namespace

TEST_CASE("Product merge: a quad inside a volume multiplies at every depth", "[core][merge]")
{
    // A slab of extinction 1 on [0, 2] sampled at 0.5, and a surface of opacity 0.5 at z = 1.1
    // (between samples): the product has the step at 1.1 with the volume interpolated there.
    VolumeTransmittanceBuilder builder(1);
    builder.beginSegment();
    const float sigma = 1.0f;
    for (int i = 0; i <= 4; ++i) {
        builder.addSample(i * 0.5, &sigma);
    }
    const TransmittanceFunction volume = builder.finish();
    std::vector<SurfaceHit> hits = {SurfaceHit{1.1f, {0.5f, 0.5f, 0.5f}}};
    const TransmittanceFunction surface = surfaceTransmittance(hits, 1);

    const TransmittanceFunction t = multiply(surface, volume);
    REQUIRE(t.size() == volume.size() + surface.size());
    const double zStep = 1.1f; // the depth as stored (float)
    const double atStep = volume.evaluate(zStep);
    float before;
    t.evaluateBefore(zStep, &before);
    CHECK(before == Approx(atStep));
    CHECK(t.evaluate(zStep) == Approx(0.5 * atStep));
    CHECK(t.evaluate(2.0) == Approx(0.5 * std::exp(-2.0)));
    CHECK(t.evaluate(0.5) == Approx(std::exp(-0.5)));
    // Behind the volume and the quad, the product holds.
    CHECK(t.evaluate(100.0) == Approx(0.5 * std::exp(-2.0)));
    // In front of both, fully lit.
    CHECK(t.evaluate(-1.0) == 1.0f);
}

TEST_CASE("Product merge: a depth present in both appears once; steps survive", "[core][merge]")
{
    TransmittanceFunction a(1), b(1);
    a.appendUniform(1.0f, 1.0f);
    a.appendUniform(2.0f, 0.8f);
    a.appendUniform(2.0f, 0.4f); // step at 2
    b.appendUniform(2.0f, 1.0f);
    b.appendUniform(2.0f, 0.5f); // step at 2 too
    b.appendUniform(3.0f, 0.5f);
    const TransmittanceFunction t = multiply(a, b);
    CHECK(t.size() == expectedProductSize(a, b));
    REQUIRE(t.size() == 4);
    CHECK(t.value(1) == Approx(0.8));       // before both steps
    CHECK(t.value(2) == Approx(0.4 * 0.5)); // after both
    CHECK(t.evaluate(2.5) == Approx(0.2));
}

TEST_CASE("Product merge: an empty function is 1; grey times RGB is RGB", "[core][merge]")
{
    TransmittanceFunction grey(1), rgb(3), empty(1), emptyRgb(3);
    grey.appendUniform(1.0f, 1.0f);
    grey.appendUniform(1.0f, 0.5f);
    grey.appendUniform(3.0f, 0.25f); // a step at 1, then a ramp to 0.25 at 3
    const float c[3] = {0.9f, 0.6f, 0.3f};
    rgb.append(0.5f, c);
    // Same channel counts: the other input comes back unchanged.
    CHECK(multiply(grey, empty) == grey);
    CHECK(multiply(empty, grey) == grey);
    CHECK(multiply(empty, empty).empty());
    CHECK(multiply(rgb, emptyRgb) == rgb);
    CHECK(multiply(emptyRgb, rgb) == rgb);
    CHECK(multiply(emptyRgb, empty).channels() == 3);
    CHECK(multiply(emptyRgb, empty).empty());
    // Grey times an empty RGB function (either order): the product is RGB (the wider input)
    // and, since the empty one is 1, it is the grey function's nodes, same depths, with its
    // value in every channel.
    for (const TransmittanceFunction& widened : {multiply(grey, emptyRgb), multiply(emptyRgb, grey)}) {
        REQUIRE(widened.channels() == 3);
        REQUIRE(widened.size() == 3);
        const float expectedDepth[] = {1.0f, 1.0f, 3.0f};
        const float expectedValue[] = {1.0f, 0.5f, 0.25f};
        for (std::size_t k = 0; k < 3; ++k) {
            CHECK(widened.depth(k) == expectedDepth[k]);
            for (int ch = 0; ch < 3; ++ch) {
                CHECK(widened.value(k, ch) == expectedValue[k]);
            }
        }
        CHECK(widened.evaluate(2.0, 1) == Approx(0.375)); // halfway along the ramp
    }
    // An RGB function times an empty grey one: the RGB function itself.
    const TransmittanceFunction w = multiply(rgb, empty);
    CHECK(w == rgb);
    // Grey times RGB: the grey value multiplies every channel. Behind z = 3 grey is 0.25.
    const TransmittanceFunction t = multiply(grey, rgb);
    REQUIRE(t.channels() == 3);
    CHECK(t.evaluate(4.0, 0) == Approx(0.9 * 0.25));
    CHECK(t.evaluate(4.0, 1) == Approx(0.6 * 0.25));
    CHECK(t.evaluate(4.0, 2) == Approx(0.3 * 0.25));
}

TEST_CASE("Product merge equals brute-force resampling on random inputs", "[core][merge][property]")
{
    std::mt19937 rng(3);
    for (int trial = 0; trial < 3000; ++trial) {
        const int ca = trial % 4 == 0 ? 3 : 1;
        const int cb = trial % 5 == 0 ? 3 : 1;
        const TransmittanceFunction a = test::randomFunction(rng, ca, 12);
        const TransmittanceFunction b = test::randomFunction(rng, cb, 12);
        const TransmittanceFunction t = multiply(a, b);
        REQUIRE(t.size() == expectedProductSize(a, b));
        REQUIRE(t.channels() == std::max(ca, cb));
        REQUIRE_NOTHROW(t.validate());
        // At every node depth (both sides of each step) the product is exact. Between nodes
        // the true product of two lines is quadratic and the merge is its chord.
        const auto probes = test::probeDepths({&a, &b});
        for (std::size_t p = 0; p < probes.size(); ++p) {
            const double z = probes[p];
            const bool isNode = p % 2 == 1 || p == 0 || p + 1 == probes.size();
            for (int c = 0; c < t.channels(); ++c) {
                const double exact = test::referenceValue(a, z, c) * test::referenceValue(b, z, c);
                const double exactBefore =
                    test::referenceValueBefore(a, z, c) * test::referenceValueBefore(b, z, c);
                float got, gotBefore[3];
                got = t.evaluate(z, c);
                t.evaluateBefore(z, gotBefore);
                if (isNode) {
                    REQUIRE(got == Approx(exact).margin(1e-6));
                    REQUIRE(gotBefore[c] == Approx(exactBefore).margin(1e-6));
                } else {
                    // Between the node depths d0 < d1 both inputs are lines, changing by da and
                    // db over the segment: a = a0 + da t, b = b0 + db t, t in [0, 1]. Their
                    // product minus its chord is da db (t^2 - t), largest at the midpoint
                    // t = 1/2, where it is exactly -da db / 4: that is the bound, and it is met.
                    const double d0 = probes[p - 1], d1 = probes[p + 1];
                    const double a0 = test::referenceValue(a, d0, c), a1 = test::referenceValueBefore(a, d1, c);
                    const double b0 = test::referenceValue(b, d0, c), b1 = test::referenceValueBefore(b, d1, c);
                    const double bound = std::abs((a1 - a0) * (b1 - b0)) / 4.0;
                    INFO("trial " << trial << ", z " << z << ", channel " << c << ", bound " << bound);
                    REQUIRE(std::abs(got - exact) <= bound + 1e-6);
                    REQUIRE(std::abs(got - exact) == Approx(bound).margin(1e-6));
                    // Which makes the merge the chord: the mean of the products at the ends.
                    REQUIRE(got == Approx(0.5 * (a0 * b0 + a1 * b1)).margin(1e-6));
                }
            }
        }
    }
}

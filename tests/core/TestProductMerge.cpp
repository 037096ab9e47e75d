#include "core/Error.h"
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
    TransmittanceFunction slot(3); // a bake's sample slot, holding the last trial's leftovers
    for (int trial = 0; trial < 3000; ++trial) {
        const int ca = trial % 4 == 0 ? 3 : 1;
        const int cb = trial % 5 == 0 ? 3 : 1;
        const TransmittanceFunction a = test::randomFunction(rng, ca, 12);
        const TransmittanceFunction b = test::randomFunction(rng, cb, 12);
        const TransmittanceFunction t = multiply(a, b);
        REQUIRE(t.size() == expectedProductSize(a, b));
        // Into a function that held something else: the same product, nothing of what the
        // slot held.
        multiply(a, b, slot);
        REQUIRE(slot == t);
        slot = test::randomFunction(rng, trial % 3 == 0 ? 3 : 1, 20);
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

TEST_CASE("multiplyStored: the product of two stored functions as readers of either interpretation see them, "
          "with the chord error within its tolerance",
          "[core][merge][property]")
{
    std::mt19937 rng(29);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    TransmittanceFunction out(1);
    int refined = 0;
    for (int trial = 0; trial < 3000; ++trial) {
        const TransmittanceFunction a = test::randomFunction(rng, trial % 4 == 0 ? 3 : 1, 12);
        const TransmittanceFunction b = test::randomFunction(rng, trial % 5 == 0 ? 3 : 1, 12);
        const double tolerance = trial % 3 == 0 ? 1e-4 : 0.01;
        // Probes: every node depth, and 40 random depths across and beyond both.
        std::vector<double> probes = test::probeDepths({&a, &b});
        for (int k = 0; k < 40; ++k) {
            probes.push_back(-1.0 + 18.0 * unit(rng));
        }
        for (Interpretation interpretation : {Interpretation::Continuous, Interpretation::Discrete}) {
            const double chord = multiplyStored(a, b, interpretation, tolerance, out);
            REQUIRE(out.channels() == std::max(a.channels(), b.channels()));
            REQUIRE_NOTHROW(out.validate(0.0f));
            REQUIRE(chord <= tolerance);
            if (interpretation == Interpretation::Discrete) {
                REQUIRE(chord == 0.0);
            }
            refined += out.size() > a.size() + b.size();
            for (const double z : probes) {
                for (int c = 0; c < out.channels(); ++c) {
                    // The exact product of what readers of the inputs see; the output is read
                    // as continuous (compress() takes it as the exact visibility).
                    const double exact = test::referenceValue(a, z, c, interpretation) *
                                         test::referenceValue(b, z, c, interpretation);
                    const double got = test::referenceValue(out, z, c);
                    INFO("trial " << trial << " " << toString(interpretation) << ", z " << z << ", channel " << c
                                  << "\na " << a << "\nb " << b << "\nout " << out);
                    REQUIRE(std::abs(got - exact) <= chord + 1e-6);
                    if (interpretation == Interpretation::Discrete) {
                        const double exactBefore = test::referenceDiscreteValueBefore(a, z, c) *
                                                   test::referenceDiscreteValueBefore(b, z, c);
                        REQUIRE(test::referenceValueBefore(out, z, c) == Approx(exactBefore).margin(1e-6));
                    }
                }
            }
        }
    }
    CHECK(refined > 100); // the chord refinement was exercised
}

TEST_CASE("multiplyStored: a grey ramp times itself is refined until the chord meets the tolerance",
          "[core][merge]")
{
    // a = b = 1 - z on [0, 1]: the product (1 - z)^2 misses its chord by 1/4 at z = 1/2.
    TransmittanceFunction ramp(1);
    ramp.appendUniform(0.0f, 1.0f);
    ramp.appendUniform(1.0f, 0.0f);
    TransmittanceFunction out(1);
    for (const double tolerance : {0.3, 0.01, 1e-4}) {
        const double chord = multiplyStored(ramp, ramp, Interpretation::Continuous, tolerance, out);
        const double pieces = std::ceil(std::sqrt(0.25 / tolerance));
        CHECK(out.size() == static_cast<std::size_t>(std::max(1.0, pieces)) + 1);
        CHECK(chord == Approx(0.25 / (pieces * pieces)).epsilon(1e-3));
        double worst = 0.0;
        for (int k = 0; k <= 1000; ++k) {
            const double z = k / 1000.0;
            worst = std::max(worst, std::abs(out.evaluate(z) - (1 - z) * (1 - z)));
        }
        CHECK(worst <= chord + 1e-6);
        CHECK(worst >= 0.9 * chord); // the bound is what is left, not a loose one
    }
    // Empty inputs are 1 everywhere, in both readings.
    CHECK(multiplyStored(TransmittanceFunction(1), ramp, Interpretation::Continuous, 0.01, out) == 0.0);
    CHECK(out == ramp);
    // Read as held values the ramp is a step at its second node.
    CHECK(multiplyStored(TransmittanceFunction(1), ramp, Interpretation::Discrete, 0.01, out) == 0.0);
    REQUIRE(out.size() == 2);
    CHECK((out.depth(0) == 1.0f && out.depth(1) == 1.0f && out.value(0) == 1.0f && out.value(1) == 0.0f));
    multiplyStored(TransmittanceFunction(3), TransmittanceFunction(1), Interpretation::Continuous, 0.01, out);
    CHECK(out.empty());
    CHECK(out.channels() == 3);
    CHECK_THROWS_AS(multiplyStored(ramp, ramp, Interpretation::Continuous, 0.0, out), ValueError);
}

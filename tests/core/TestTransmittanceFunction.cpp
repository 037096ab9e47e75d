#include "core/Error.h"
#include "core/TransmittanceFunction.h"

#include "Reference.h"

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <random>

using namespace dsm;

TEST_CASE("TransmittanceFunction: linear between nodes, constant outside, right value at a step",
          "[core][function]")
{
    TransmittanceFunction f(1);
    f.appendUniform(1.0f, 1.0f);
    f.appendUniform(3.0f, 0.5f);
    f.appendUniform(3.0f, 0.25f); // a step at z = 3
    f.appendUniform(5.0f, 0.0f);

    CHECK(f.evaluate(0.0) == 1.0f);                 // before the first node: its value
    CHECK(f.evaluate(2.0) == Approx(0.75));         // halfway from 1 to 0.5
    CHECK(f.evaluate(3.0) == 0.25f);                // at the step: the value after it
    CHECK(f.evaluate(4.0) == Approx(0.125));
    CHECK(f.evaluate(1e9) == 0.0f);                 // after the last node: its value
    float before;
    f.evaluateBefore(3.0, &before);
    CHECK(before == 0.5f);                          // the left limit at the step

    // Discrete: the staircase of 3Delight's volumeinterpretation "discrete".
    CHECK(f.evaluate(2.0, 0, Interpretation::Discrete) == 1.0f);
    CHECK(f.evaluate(4.99, 0, Interpretation::Discrete) == 0.25f);
    CHECK(f.evaluate(5.0, 0, Interpretation::Discrete) == 0.0f);
}

TEST_CASE("TransmittanceFunction: empty is fully lit, a single node is constant", "[core][function]")
{
    TransmittanceFunction empty(3);
    float rgb[3] = {0, 0, 0};
    EvaluationCursor cursor;
    empty.evaluate(7.0, rgb, cursor);
    CHECK(rgb[0] == 1.0f);
    CHECK(rgb[1] == 1.0f);
    CHECK(rgb[2] == 1.0f);
    CHECK_NOTHROW(empty.validate());

    TransmittanceFunction single(1);
    single.appendUniform(2.0f, 0.3f);
    CHECK(single.evaluate(-5.0) == 0.3f);
    CHECK(single.evaluate(2.0) == 0.3f);
    CHECK(single.evaluate(50.0) == 0.3f);
}

TEST_CASE("TransmittanceFunction: channel count is 1 or 3", "[core][function]")
{
    CHECK_THROWS_AS(TransmittanceFunction(2), ValueError);
    CHECK_THROWS_AS(TransmittanceFunction(0), ValueError);
    TransmittanceFunction rgb(3);
    const float v[3] = {1.0f, 0.5f, 0.25f};
    rgb.append(1.0f, v);
    CHECK(rgb.channels() == 3);
    CHECK(rgb.value(0, 2) == 0.25f);
    rgb.appendUniform(2.0f, 0.125f); // one value: every channel
    REQUIRE(rgb.size() == 2);
    CHECK(rgb.value(1, 0) == 0.125f);
    CHECK(rgb.value(1, 2) == 0.125f);
    rgb.resize(1); // keeps the first node
    CHECK(rgb.size() == 1);
    CHECK(rgb.valueData().size() == 3);
    CHECK(rgb.value(0, 1) == 0.5f);
}

TEST_CASE("TransmittanceFunction: validate names the offending node", "[core][function]")
{
    TransmittanceFunction f(1);
    f.appendUniform(1.0f, 1.0f);
    f.appendUniform(0.5f, 0.5f);
    CHECK_THROWS_WITH(f.validate(), Catch::Contains("node 1") && Catch::Contains("must not decrease"));

    TransmittanceFunction rising(1);
    rising.appendUniform(1.0f, 0.5f);
    rising.appendUniform(2.0f, 0.6f);
    CHECK_THROWS_WITH(rising.validate(), Catch::Contains("must not increase"));

    TransmittanceFunction nan(1);
    nan.appendUniform(1.0f, std::numeric_limits<float>::quiet_NaN());
    CHECK_THROWS_AS(nan.validate(), ValueError);

    TransmittanceFunction above(1);
    above.appendUniform(1.0f, 1.5f);
    CHECK_THROWS_WITH(above.validate(), Catch::Contains("[0, 1]"));
}

TEST_CASE("TransmittanceFunction: evaluation with a cursor hint equals the linear-scan reference",
          "[core][function][property]")
{
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> depth(-2.0, 18.0);
    for (int trial = 0; trial < 2000; ++trial) {
        const int channels = trial % 3 == 0 ? 3 : 1;
        const TransmittanceFunction f = test::randomFunction(rng, channels, 40);
        EvaluationCursor coherent;
        EvaluationCursor stale;
        stale.node = static_cast<std::size_t>(trial); // far past the end: must be clamped
        std::vector<double> zs = test::probeDepths({&f});
        for (int i = 0; i < 20; ++i) {
            zs.push_back(depth(rng));
        }
        for (double z : zs) {
            float withHint[3], fresh[3], before[3];
            f.evaluate(z, withHint, coherent);
            EvaluationCursor reset;
            f.evaluate(z, fresh, reset);
            f.evaluateBefore(z, before);
            float staleOut[3];
            f.evaluate(z, staleOut, stale);
            for (int c = 0; c < channels; ++c) {
                const double expected = test::referenceValue(f, z, c);
                REQUIRE(withHint[c] == fresh[c]);
                REQUIRE(staleOut[c] == fresh[c]);
                REQUIRE(fresh[c] == Approx(expected).margin(1e-6));
                REQUIRE(before[c] == Approx(test::referenceValueBefore(f, z, c)).margin(1e-6));
            }
        }
    }
}

TEST_CASE("TransmittanceFunction: depth precision from 1e-4 to 1e6 in one function", "[core][function][extreme]")
{
    // float32 depth keeps a relative spacing of 2^-24: 1.2e-11 at 1e-4 and 0.06 at 1e6. Both
    // ends of one function evaluate exactly at their nodes and interpolate correctly between.
    TransmittanceFunction f(1);
    f.appendUniform(1e-4f, 1.0f);
    f.appendUniform(2e-4f, 0.5f);
    f.appendUniform(5e5f, 0.5f);
    f.appendUniform(1e6f, 0.0f);
    CHECK(f.evaluate(1e-4) == 1.0f);
    CHECK(f.evaluate(1.5e-4) == Approx(0.75).epsilon(1e-6));
    CHECK(f.evaluate(7.5e5) == Approx(0.25).epsilon(1e-6));
    CHECK(f.evaluate(1e6) == 0.0f);
    CHECK_NOTHROW(f.validate());
}

TEST_CASE("maxAbsDifference sees steps and differences between nodes", "[core][function]")
{
    TransmittanceFunction a(1), b(1);
    a.appendUniform(1.0f, 1.0f);
    a.appendUniform(1.0f, 0.5f);
    b.appendUniform(0.0f, 1.0f);
    b.appendUniform(2.0f, 0.5f);
    // Just after z = 1: a is 0.5, b is 0.75.
    CHECK(maxAbsDifference(a, b) == Approx(0.25));
    CHECK(maxAbsDifference(a, a) == 0.0);
    CHECK(maxAbsDifference(TransmittanceFunction(1), TransmittanceFunction(3)) == 0.0);
}

TEST_CASE("maxAbsDifference reads each side in its interpretation and never hides a NaN", "[core][function]")
{
    // a: 1 until a step to 0.5 at z = 1, then linear to 0 at z = 3; b: a staircase.
    TransmittanceFunction a(1), b(1);
    a.appendUniform(1.0f, 1.0f);
    a.appendUniform(1.0f, 0.5f);
    a.appendUniform(3.0f, 0.0f);
    b.appendUniform(1.0f, 0.5f);
    b.appendUniform(2.0f, 0.25f);
    // Continuous b before z = 1 is 0.5 (a is 1); discrete b holds 0.5 on [1, 2) where a falls
    // to 0.25 at z = 2^-, and 0.25 on [2, inf) where a reaches 0: worst 0.5 before the first node.
    CHECK(maxAbsDifference(a, Interpretation::Continuous, b, Interpretation::Discrete) == Approx(0.5));
    b.popBack();
    b.popBack();
    b.appendUniform(0.0f, 1.0f);
    b.appendUniform(1.0f, 1.0f);
    b.appendUniform(1.0f, 0.5f);
    b.appendUniform(2.0f, 0.25f);
    // Discrete: on [1, 2) b is 0.5, a goes 0.5 -> 0.25 (0.25 at 2^-); on [2, 3) b is 0.25, a
    // goes 0.25 -> 0 (0.25 at 3); behind 3, 0.25 against 0.
    CHECK(maxAbsDifference(a, Interpretation::Continuous, b, Interpretation::Discrete) == Approx(0.25));
    // Continuous b: equal up to 2, then 0.25 flat against a's line to 0.
    CHECK(maxAbsDifference(a, Interpretation::Continuous, b, Interpretation::Continuous) == Approx(0.25));
    // A NaN value (either side of a node) or a NaN depth is infinitely different, and returns.
    TransmittanceFunction nanValue(1), nanDepth(1);
    nanValue.appendUniform(1.0f, 1.0f);
    nanValue.appendUniform(2.0f, NAN);
    CHECK(maxAbsDifference(nanValue, Interpretation::Discrete, TransmittanceFunction(1), Interpretation::Discrete) ==
          INFINITY);
    nanDepth.appendUniform(1.0f, 1.0f);
    nanDepth.appendUniform(NAN, 0.5f);
    CHECK(maxAbsDifference(nanDepth, a) == INFINITY);
}

TEST_CASE("TransmittanceFunction: a NaN depth evaluates as before the first node", "[core][function][extreme]")
{
    TransmittanceFunction f(1);
    f.appendUniform(1.0f, 1.0f);
    f.appendUniform(2.0f, 0.5f);
    EvaluationCursor cursor;
    cursor.node = 1;
    float v;
    f.evaluate(std::numeric_limits<double>::quiet_NaN(), &v, cursor);
    CHECK(v == 1.0f);
}

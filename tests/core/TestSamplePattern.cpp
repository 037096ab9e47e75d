#include "core/Error.h"
#include "core/SamplePattern.h"

#include <catch2/catch.hpp>

#include <set>

using namespace dsm;

TEST_CASE("SamplePattern: one sample in each stratum, deterministic from pixel and seed", "[core][samples]")
{
    const SamplePattern pattern(4, 7);
    std::set<std::pair<int, int>> strata;
    for (int s = 0; s < 16; ++s) {
        double u, v;
        pattern.offset(3, 5, s, u, v);
        REQUIRE(u >= 0.0);
        REQUIRE(u < 1.0);
        REQUIRE(v >= 0.0);
        REQUIRE(v < 1.0);
        strata.insert({static_cast<int>(u * 4), static_cast<int>(v * 4)});
        double u2, v2;
        SamplePattern(4, 7).offset(3, 5, s, u2, v2);
        CHECK(u == u2); // same inputs, same sample
        CHECK(v == v2);
    }
    CHECK(strata.size() == 16);

    double a, b, c, d;
    pattern.offset(3, 5, 0, a, b);
    SamplePattern(4, 8).offset(3, 5, 0, c, d);
    CHECK((a != c || b != d)); // the seed changes the jitter
    pattern.offset(4, 5, 0, c, d);
    CHECK((a != c || b != d)); // so does the pixel

    SamplePattern centred(2, 0, false);
    centred.offset(0, 0, 3, a, b);
    CHECK(a == 0.75);
    CHECK(b == 0.75);
    CHECK_THROWS_AS(SamplePattern(0, 1), ValueError);
}

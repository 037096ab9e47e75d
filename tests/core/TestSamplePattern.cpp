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

TEST_CASE("SamplePattern::time: one time stratum per sample of a pixel, in a per-pixel order", "[core][sampling]")
{
    for (int n : {1, 2, 3, 4, 7}) {
        const SamplePattern pattern(n, 5);
        const int spp = n * n;
        int samePermutation = 0, pixels = 0;
        std::vector<int> first;
        for (int j = 0; j < 6; ++j) {
            for (int i = 0; i < 6; ++i) {
                std::vector<int> strata(static_cast<std::size_t>(spp), 0), order;
                for (int s = 0; s < spp; ++s) {
                    const double t = pattern.time(i, j, s);
                    REQUIRE(t >= 0.0);
                    REQUIRE(t < 1.0);
                    CHECK(t == pattern.time(i, j, s)); // deterministic
                    const int k = static_cast<int>(t * spp);
                    ++strata[static_cast<std::size_t>(k)];
                    order.push_back(k);
                }
                for (int k = 0; k < spp; ++k) {
                    REQUIRE(strata[static_cast<std::size_t>(k)] == 1); // each stratum once
                }
                if (first.empty()) {
                    first = order;
                } else {
                    samePermutation += order == first ? 1 : 0;
                }
                ++pixels;
            }
        }
        if (spp >= 4) {
            CHECK(samePermutation < pixels / 4); // the order changes from pixel to pixel
        }
    }
    // Without jitter, each time is its stratum's centre.
    const SamplePattern centred(2, 0, false);
    for (int s = 0; s < 4; ++s) {
        const double t = centred.time(3, 1, s);
        CHECK(t * 4 - std::floor(t * 4) == Approx(0.5));
    }
}

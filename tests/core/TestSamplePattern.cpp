#include "core/Error.h"
#include "core/SamplePattern.h"

#include <catch2/catch.hpp>

#include <cmath>
#include <set>
#include <vector>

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

TEST_CASE("SamplePattern::nestedSample: one sample of each coarse stratum, uniform over its fine strata",
          "[core][samples]")
{
    // 8x8 samples, coarse 2x2: each coarse stratum holds 4 x 4 fine ones. The chosen sample
    // lies in its coarse stratum, and over many pixels each of the 16 is chosen about as
    // often (the coarse sample is then uniform over its stratum, as a jittered 2x2 one is).
    const SamplePattern pattern(8, 3);
    std::vector<int> chosen(64, 0);
    const int pixels = 16000;
    for (int p = 0; p < pixels; ++p) {
        const int i = p % 160, j = p / 160;
        for (int c = 0; c < 4; ++c) {
            const int s = pattern.nestedSample(i, j, 2, c);
            REQUIRE(s >= 0);
            REQUIRE(s < 64);
            double u, v;
            pattern.offset(i, j, s, u, v);
            CHECK(static_cast<int>(u * 2) == c % 2); // inside coarse stratum c
            CHECK(static_cast<int>(v * 2) == c / 2);
            ++chosen[static_cast<std::size_t>(s)];
        }
    }
    // Each fine sample is expected pixels / 16 = 1000 times, standard deviation about 31.
    for (int s = 0; s < 64; ++s) {
        CAPTURE(s);
        CHECK(std::abs(chosen[static_cast<std::size_t>(s)] - pixels / 16) < 150);
    }
    CHECK(pattern.nestedSample(5, 6, 2, 1) == SamplePattern(8, 3).nestedSample(5, 6, 2, 1)); // deterministic
    CHECK(pattern.nestedSample(5, 6, 8, 63) == 63); // m = n: the sample itself
    CHECK(pattern.nestedSample(5, 6, 1, 0) >= 0);  // 1x1: any of the 64
    CHECK_THROWS_AS(pattern.nestedSample(0, 0, 3, 0), ValueError); // 3 does not divide 8
    CHECK_THROWS_AS(pattern.nestedSample(0, 0, 2, 4), ValueError);
}

#include "io/Half.h"

#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <limits>

using namespace dsm;

TEST_CASE("Half: every finite half survives half -> float -> half", "[io][half]")
{
    // halfToFloat is exact (every half is a float), so converting back must give the same bits.
    for (std::uint32_t bits = 0; bits < 0x10000u; ++bits) {
        const std::uint16_t h = static_cast<std::uint16_t>(bits);
        const float f = halfToFloat(h);
        if (std::isnan(f)) {
            CHECK(std::isnan(halfToFloat(floatToHalf(f))));
            continue;
        }
        REQUIRE(floatToHalf(f) == h);
    }
}

TEST_CASE("Half: known values", "[io][half]")
{
    CHECK(floatToHalf(0.0f) == 0x0000);
    CHECK(floatToHalf(-0.0f) == 0x8000);
    CHECK(floatToHalf(1.0f) == 0x3c00);
    CHECK(floatToHalf(0.5f) == 0x3800);
    CHECK(floatToHalf(65504.0f) == 0x7bff);          // the largest half
    CHECK(floatToHalf(65520.0f) == 0x7c00);          // halfway to the next binade ties up to infinity
    CHECK(floatToHalf(1e9f) == 0x7c00);
    CHECK(floatToHalf(std::ldexp(1.0f, -24)) == 0x0001); // smallest subnormal
    CHECK(floatToHalf(std::ldexp(1.0f, -25)) == 0x0000); // exactly half of it: ties to even (0)
    CHECK(floatToHalf(std::ldexp(1.5f, -25)) == 0x0001);
    CHECK(halfToFloat(0x3555) == Approx(0.333251953125f).epsilon(0));
}

TEST_CASE("Half: rounding is to nearest, ties to even", "[io][half]")
{
    // Between 1 and 1 + 2^-10 the midpoint 1 + 2^-11 ties to the even mantissa (1.0);
    // between 1 + 2^-10 and 1 + 2^-9 the midpoint ties up to the even 1 + 2^-9.
    CHECK(floatToHalf(1.0f + std::ldexp(1.0f, -11)) == 0x3c00);
    CHECK(floatToHalf(1.0f + 3 * std::ldexp(1.0f, -11)) == 0x3c02);
    CHECK(floatToHalf(std::nextafter(1.0f + std::ldexp(1.0f, -11), 2.0f)) == 0x3c01);
    // Every value in [0, 1] maps into [0, 1]: a quantised visibility stays valid.
    for (int k = 0; k <= 100000; ++k) {
        const float v = static_cast<float>(k) / 100000.0f;
        const float q = quantizeToHalf(v);
        REQUIRE(q >= 0.0f);
        REQUIRE(q <= 1.0f);
        REQUIRE(std::abs(q - v) <= std::ldexp(1.0f, -11) * std::max(v, std::ldexp(1.0f, -14)) + 1e-12f);
    }
}

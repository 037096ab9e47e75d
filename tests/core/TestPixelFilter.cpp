#include "core/PixelFilter.h"

#include "core/Error.h"

#include <catch2/catch.hpp>

#include <cmath>
#include <sstream>
#include <vector>

using namespace dsm;

TEST_CASE("PixelFilter: box is 1 on the half-open footprint", "[core][filter]")
{
    const PixelFilter box(FilterType::Box, 3.0);
    CHECK(box.radius() == 1.5);
    CHECK(box.weight1d(0.0) == 1.0);
    CHECK(box.weight1d(1.5) == 1.0);  // (-r, r]: the right edge is in...
    CHECK(box.weight1d(-1.5) == 0.0); // ...the left edge is not, so a width-1 box never picks two pixels
    CHECK(box.weight1d(1.6) == 0.0);
    CHECK(box.weight(1.0, -1.0) == 1.0);
    // A width-1 box at any x selects exactly one pixel centre: the pixel containing x.
    const PixelFilter one;
    for (double x : {2.0, 2.25, 2.5, 2.999}) {
        int hits = 0;
        for (int i = 0; i < 6; ++i) {
            if (one.weight1d(i + 0.5 - x) > 0) {
                CHECK(i == 2);
                ++hits;
            }
        }
        CHECK(hits == 1);
    }
}

TEST_CASE("PixelFilter: triangle is a tent, exact bilinear at width 2", "[core][filter]")
{
    const PixelFilter tent(FilterType::Triangle, 2.0);
    CHECK(tent.weight1d(0.0) == 1.0);
    CHECK(tent.weight1d(0.25) == 0.75);
    CHECK(tent.weight1d(-0.5) == 0.5);
    CHECK(tent.weight1d(1.0) == 0.0);
    CHECK(tent.weight1d(3.0) == 0.0);
    // The two centres around any x get weights 1 - t and t: linear interpolation.
    const double x = 3.3; // between centres 2.5 and 3.5, t = 0.8
    CHECK(tent.weight1d(2.5 - x) == Approx(0.2));
    CHECK(tent.weight1d(3.5 - x) == Approx(0.8));
    CHECK(tent.weight(0.5, 0.5) == 0.25);
}

TEST_CASE("PixelFilter: Gaussian reaches 0 at the radius and is symmetric", "[core][filter]")
{
    // w(d) = exp(-alpha (d / r)^2) - exp(-alpha), r = width / 2 = 1.5, alpha = 2.
    const PixelFilter g(FilterType::Gaussian, 3.0);
    const double floor = std::exp(-2.0);
    CHECK(g.weight1d(0.0) == Approx(1.0 - floor));
    CHECK(g.weight1d(1.0) == Approx(std::exp(-2.0 / (1.5 * 1.5)) - floor));
    CHECK(g.weight1d(1.5) == 0.0);
    CHECK(g.weight1d(-1.49) > 0.0);
    CHECK(g.weight1d(2.0) == 0.0);
    for (double d = 0; d < 1.5; d += 0.1) {
        CHECK(g.weight1d(d) == g.weight1d(-d));
        CHECK(g.weight1d(d) >= g.weight1d(d + 0.1)); // decreasing away from the centre
    }
    CHECK(PixelFilter(FilterType::Gaussian, 3.0, 1.0).weight1d(1.0) ==
          Approx(std::exp(-1.0 / 2.25) - std::exp(-1.0)));
    // At width 2 (radius 1) it is pbrt-v3's alpha-2 Gaussian, the bake's default.
    CHECK(PixelFilter(FilterType::Gaussian, 2.0).weight1d(0.4) == Approx(std::exp(-2.0 * 0.16) - std::exp(-2.0)));
}

// The 10-90% width of a filter's response to a step edge: the distance over which the
// normalised integral of w from -r to x climbs from 0.1 to 0.9 (midpoint rule, 20,000 cells).
static double penumbraWidth(const PixelFilter& f)
{
    const int n = 20000;
    const double r = f.radius(), dx = 2.0 * r / n;
    std::vector<double> cumulative(n + 1, 0.0);
    for (int i = 0; i < n; ++i) {
        cumulative[i + 1] = cumulative[i] + f.weight1d(-r + (i + 0.5) * dx) * dx;
    }
    double x10 = 0, x90 = 0;
    for (int i = 0; i <= n; ++i) {
        const double c = cumulative[i] / cumulative[n];
        if (c < 0.1) x10 = -r + i * dx;
        if (c < 0.9) x90 = -r + i * dx;
    }
    return x90 - x10;
}

TEST_CASE("PixelFilter: the width is the footprint, so a wider filter is proportionally softer", "[core][filter]")
{
    // Every shape scales with its width: the penumbra an edge gets through it doubles when the
    // width doubles (the Gaussian used to keep its falloff per pixel^2 and stopped widening).
    for (FilterType type : {FilterType::Box, FilterType::Triangle, FilterType::Gaussian}) {
        INFO(toString(type));
        const double base = penumbraWidth(PixelFilter(type, 2.0));
        for (double width : {4.0, 8.0, 16.0}) {
            INFO("width " << width);
            CHECK(penumbraWidth(PixelFilter(type, width)) == Approx(base * width / 2.0).epsilon(0.002));
        }
    }
    // The box's penumbra is 0.8 of its width; the Gaussian's (alpha 2, cut at the radius)
    // is the same fraction at every width.
    CHECK(penumbraWidth(PixelFilter(FilterType::Box, 5.0)) == Approx(4.0).epsilon(0.001));
}

TEST_CASE("PixelFilter: parsing, printing and bad widths", "[core][filter]")
{
    CHECK(PixelFilter::parse("Box", 1.0).type() == FilterType::Box);
    CHECK(PixelFilter::parse("bilinear", 2.0).type() == FilterType::Triangle);
    CHECK(PixelFilter::parse("triangle", 2.0).type() == FilterType::Triangle);
    CHECK(PixelFilter::parse("GAUSSIAN", 2.0) == PixelFilter(FilterType::Gaussian, 2.0));
    CHECK_THROWS_AS(PixelFilter::parse("mitchell", 2.0), ValueError);
    CHECK_THROWS_AS(PixelFilter(FilterType::Box, 0.0), ValueError);
    CHECK_THROWS_AS(PixelFilter(FilterType::Box, -1.0), ValueError);
    CHECK_THROWS_AS(PixelFilter(FilterType::Box, NAN), ValueError);
    CHECK_THROWS_AS(PixelFilter(FilterType::Box, 1e9), ValueError);
    CHECK_THROWS_AS(PixelFilter(FilterType::Gaussian, 2.0, 0.0), ValueError);
    std::ostringstream os;
    os << PixelFilter(FilterType::Gaussian, 3.0);
    CHECK(os.str() == "PixelFilter(gaussian, width 3, alpha 2)");
    CHECK(std::string(toString(FilterType::Triangle)) == "triangle");
}

// Lights fitted to their objects: every point lands inside the fitted map, with the margin
// the docs promise, and describeOutside names what a light leaves out.

#include "core/Error.h"
#include "core/LightFit.h"

#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <vector>

using namespace dsm;

namespace {

LightDesc directionalDown()
{
    LightDesc d;
    d.type = LightType::Directional;
    d.from = {0, 10, 0};
    d.to = {0, 0, 0};
    d.up = {0, 0, 1};
    return d;
}

LightDesc spotDown()
{
    LightDesc d = directionalDown();
    d.type = LightType::Spot;
    return d;
}

const LightFitParts ALL{true, true, true};

} // namespace

TEST_CASE("fitLight: a cube under a directional light gets its window and depth range with a 5% margin",
          "[core][light][fit]")
{
    // The cube [-1, 1]^3 seen from (0, 10, 0) looking down: 2 across both ways, depths 9 to 11.
    LightExtent e(directionalDown());
    for (int c = 0; c < 8; ++c) {
        e.add(Vec3(c & 1 ? 1 : -1, c & 2 ? 1 : -1, c & 4 ? 1 : -1));
    }
    CHECK(e.halfWidth() == Approx(1));
    CHECK(e.halfHeight() == Approx(1));
    CHECK(e.minDepth() == Approx(9));
    CHECK(e.maxDepth() == Approx(11));
    const LightDesc square = fitLight(directionalDown(), ALL, e, 64, 64);
    // Margin 5% of the larger half-size: half-size 1.05 each way; depth margin 5% of 2.
    CHECK(square.size[0] == Approx(2.1));
    CHECK(square.size[1] == Approx(2.1));
    CHECK(square.nearDepth == Approx(8.9).epsilon(1e-5));
    CHECK(square.farDepth == Approx(11.1).epsilon(1e-5));
    // A 2:1 map keeps square pixels: the window grows along the longer side.
    const LightDesc wide = fitLight(directionalDown(), ALL, e, 128, 64);
    CHECK(wide.size[0] == Approx(4.2));
    CHECK(wide.size[1] == Approx(2.1));
    // Only the parts asked for move.
    const LightDesc onlyFar = fitLight(directionalDown(), {false, false, true}, e, 64, 64);
    CHECK(onlyFar.size[0] == directionalDown().size[0]);
    CHECK(onlyFar.nearDepth == directionalDown().nearDepth);
    CHECK(onlyFar.farDepth == Approx(11.1).epsilon(1e-5));
    // A ball counts its radius.
    LightExtent ball(directionalDown());
    ball.add({0.5, 3, 0}, 0.25);
    CHECK(ball.halfWidth() == Approx(0.75));
    CHECK(ball.halfHeight() == Approx(0.25));
    CHECK(ball.minDepth() == Approx(6.75));
    CHECK(ball.maxDepth() == Approx(7.25));
}

TEST_CASE("fitLight: random points always land inside the fitted map, never on its border",
          "[core][light][fit]")
{
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int trial = 0; trial < 200; ++trial) {
        LightDesc light = trial % 2 ? spotDown() : directionalDown();
        light.from = {5 * u(rng), 10 + 5 * u(rng), 5 * u(rng)};
        light.to = {u(rng), u(rng), u(rng)};
        const int w = 16 + static_cast<int>(48 * (u(rng) + 1)), h = 16 + static_cast<int>(48 * (u(rng) + 1));
        const Vec3 centre(u(rng), u(rng), u(rng));
        const double spread = 0.1 + 2 * (u(rng) + 1);
        std::vector<Vec3> points;
        LightExtent e(light);
        for (int i = 0; i < 50; ++i) {
            points.push_back(centre + Vec3(u(rng), u(rng), u(rng)) * spread);
            e.add(points.back());
        }
        const LightDesc fitted = fitLight(light, ALL, e, w, h);
        const LightProjection projection(fitted, w, h);
        INFO("trial " << trial << ": " << projection);
        CHECK(describeOutside(projection, e).empty());
        for (const Vec3& p : points) {
            const auto r = projection.project(p);
            REQUIRE(r.valid);
            CHECK(r.x > 0.0);
            CHECK(r.x < w);
            CHECK(r.y > 0.0);
            CHECK(r.y < h);
            CHECK(r.depth > fitted.nearDepth);
            CHECK(r.depth < fitted.farDepth);
        }
        // The fit is tight: some point is within the margin of an edge of the window.
        double nearestEdge = 1e30;
        for (const Vec3& p : points) {
            const auto r = projection.project(p);
            nearestEdge = std::min({nearestEdge, r.x / w, 1 - r.x / w, r.y / h, 1 - r.y / h});
        }
        CHECK(nearestEdge < 0.05);
    }
}

TEST_CASE("describeOutside names what a light leaves out", "[core][light][fit]")
{
    LightDesc light = directionalDown();
    light.size[0] = light.size[1] = 4;
    light.nearDepth = 5;
    light.farDepth = 8;
    const LightProjection projection(light, 32, 32);
    LightExtent inside(light);
    inside.add({1, 4, 1});
    inside.add({-1, 3, -1});
    CHECK(describeOutside(projection, inside).empty());
    LightExtent wide(light);
    wide.add({3, 4, 0});
    wide.add({0, 4, 0});
    CHECK(describeOutside(projection, wide) ==
          "reaches outside the light's 4 x 4 window (it needs 6 x 0 around the light's axis)");
    LightExtent deep(light);
    deep.add({0, 6, 0}); // depth 4: before near
    deep.add({0, 1, 0}); // depth 9: beyond far
    CHECK(describeOutside(projection, deep) == "starts 1 before near (5); ends 1 beyond far (8)");
    LightDesc spot = spotDown();
    spot.fov = 40;
    const LightProjection spotProjection(spot, 32, 32);
    LightExtent behind(spot);
    behind.add({0, 12, 0});
    behind.add({0, 0, 0});
    CHECK(describeOutside(spotProjection, behind).find("is partly behind the spot light (1 of 2 points)") == 0);
    LightExtent offAxis(spot);
    offAxis.add({10, 0, 0}); // 45 degrees off the axis: needs a fov of 90
    offAxis.add({0, 0, 0});
    CHECK(describeOutside(spotProjection, offAxis) == "reaches outside the spot light's fov of 40 degrees (it needs 90)");
    // Wholly outside, whatever else: it casts nothing in the map.
    LightExtent away(light);
    away.add({3, 4, 0});
    away.add({2.5, 4, 1});
    CHECK(windowCover(projection, away) == WindowCover::Outside);
    CHECK(describeOutside(projection, away, false) == "is outside the light's window: it casts no shadow in the map");
    // Partly outside, told not to mind: only depths are described.
    CHECK(describeOutside(projection, wide, false).empty());
}

TEST_CASE("fitLight refuses what it cannot fit", "[core][light][fit][errors]")
{
    const LightExtent none(directionalDown());
    CHECK_THROWS_AS(fitLight(directionalDown(), ALL, none, 8, 8), ValueError);
    LightExtent behind(spotDown());
    behind.add({0, 20, 0});
    CHECK_THROWS_WITH(fitLight(spotDown(), ALL, behind, 8, 8), Catch::Contains("behind the spot light"));
    LightExtent onAxis(directionalDown());
    onAxis.add({0, 1, 0});
    onAxis.add({0, 2, 0});
    CHECK_THROWS_WITH(fitLight(directionalDown(), ALL, onAxis, 8, 8), Catch::Contains("on the light's axis"));
    // Depths alone can be fitted to points on the axis.
    const LightDesc depths = fitLight(directionalDown(), {false, true, true}, onAxis, 8, 8);
    CHECK(depths.nearDepth < 8);
    CHECK(depths.farDepth > 9);
}

TEST_CASE("fitLight: a point light's near takes in the middle of a large quad under it, not just its corners",
          "[core][light][fit][point]")
{
    LightDesc point;
    point.type = LightType::Point;
    point.from = {0, 3, 0};
    point.cubeOverlap = 8;
    LightExtent extent(point);
    for (const Vec3& corner : {Vec3(-50, 0, -50), Vec3(50, 0, -50), Vec3(-50, 0, 50), Vec3(50, 0, 50)}) {
        extent.add(corner);
    }
    CHECK(extent.minPointDepth() == Approx(50.0)); // the corners' depth
    CHECK(extent.minDepth() == Approx(3.0));       // the quad's middle, straight below
    CHECK(extent.maxDepth() == Approx(50.0));
    LightFitParts parts;
    parts.nearDepth = parts.farDepth = true;
    const LightDesc fitted = fitLight(point, parts, extent, 64, 64);
    CHECK(fitted.nearDepth > 0.0);
    CHECK(fitted.nearDepth < 3.0 / cubeFaceTangent(64, 8)); // the overlap sees it nearer
    CHECK(fitted.farDepth > 50.0);
    // A shell around the light: the box holds the light, near is tiny but positive.
    LightExtent shell(point);
    shell.add(point.from + Vec3(1, 0, 0));
    shell.add(point.from + Vec3(-1, 0, 0));
    shell.add(point.from + Vec3(0, 0, 1));
    CHECK(shell.minDepth() == 0.0);
    const LightDesc around = fitLight(point, parts, shell, 64, 64);
    CHECK(around.nearDepth > 0.0);
    CHECK(around.nearDepth < 1e-3);
}

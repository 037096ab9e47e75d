#include "core/Error.h"
#include "core/LightProjection.h"

#include <catch2/catch.hpp>

#include <random>

using namespace dsm;

namespace {

LightDesc directional()
{
    LightDesc d;
    d.type = LightType::Directional;
    d.from = {0, 10, 0};
    d.to = {0, 0, 0};
    d.up = {0, 0, 1};
    d.size[0] = 4;
    d.size[1] = 2;
    d.nearDepth = 0.1;
    d.farDepth = 100;
    return d;
}

LightDesc spot()
{
    LightDesc d;
    d.type = LightType::Spot;
    d.from = {1, 5, -2};
    d.to = {0, 0, 0};
    d.up = {0, 1, 0};
    d.fov = 50;
    d.nearDepth = 0.1;
    d.farDepth = 100;
    return d;
}

} // namespace

TEST_CASE("LightProjection: a directional light looking down -y", "[core][light]")
{
    const LightProjection light(directional(), 400, 200);
    // The centre of the image sees the point below the light; depth is distance along the view.
    const auto p = light.project({0, 3, 0});
    REQUIRE(p.valid);
    CHECK(p.x == Approx(200));
    CHECK(p.y == Approx(100));
    CHECK(p.depth == Approx(7));
    // up = +z is the top of the image (y = 0); x is right when looking down +z with y up.
    CHECK(light.project({0, 0, 1}).y == Approx(0));
    CHECK(light.project({0, 0, -1}).y == Approx(200));
    const Ray r = light.ray(200, 100);
    CHECK(r.direction.y == Approx(-1));
    CHECK(r.depthScale == 1.0);
    CHECK(r.tMin == Approx(0.1));
    CHECK(r.tMax == Approx(100));
    // The window is 4 x 2 world units over 400 x 200 pixels: 0.01 units a pixel.
    CHECK(std::abs(light.project({1, 0, 0}).x - 200) == Approx(100));
}

TEST_CASE("LightProjection: ray(x, y) and project() are inverse for both light types", "[core][light][property]")
{
    std::mt19937 rng(2);
    std::uniform_real_distribution<double> raster(0.0, 1.0), along(0.5, 50.0);
    for (const LightDesc& desc : {directional(), spot()}) {
        const LightProjection light(desc, 320, 240);
        for (int i = 0; i < 500; ++i) {
            const double x = raster(rng) * 320, y = raster(rng) * 240, t = along(rng);
            const Ray r = light.ray(x, y);
            CHECK(length(r.direction) == Approx(1.0));
            const auto p = light.project(r.at(t));
            REQUIRE(p.valid);
            CHECK(p.x == Approx(x).margin(1e-7));
            CHECK(p.y == Approx(y).margin(1e-7));
            CHECK(p.depth == Approx(r.depth(t)));
            // The stored matrices give the same answer as project().
            const Vec3 cam = light.worldToLight().transformPoint(r.at(t));
            const Vec3 ras = light.lightToRaster().transformPoint(cam);
            CHECK(cam.z == Approx(p.depth));
            CHECK(ras.x == Approx(x).margin(1e-7));
            CHECK(ras.y == Approx(y).margin(1e-7));
        }
    }
}

TEST_CASE("LightProjection: a spot light's fov spans the wider side; points behind are invalid",
          "[core][light]")
{
    LightDesc d = spot();
    d.from = {0, 0, 0};
    d.to = {0, 0, 1};
    d.fov = 90;
    const LightProjection light(d, 200, 100);
    // At depth 1 the half width is tan(45) = 1. Looking down +z with +y up in a right-handed
    // world, world -x is on the right of the image.
    CHECK(light.project({-1, 0, 1}).x == Approx(200));
    CHECK(light.project({1, 0, 1}).x == Approx(0).margin(1e-9));
    CHECK(light.project({0, 0.5, 1}).y == Approx(0).margin(1e-9));
    CHECK_FALSE(light.project({0, 0, -1}).valid);
    // Off-axis rays: depth is z, not distance.
    const Ray corner = light.ray(0, 0);
    CHECK(corner.depthScale < 1.0);
    CHECK(corner.tMin * corner.depthScale == Approx(d.nearDepth));
}

TEST_CASE("LightProjection: a light with no extent is refused", "[core][light][errors]")
{
    LightDesc d = directional();
    d.size[0] = 0;
    CHECK_THROWS_WITH(LightProjection(d, 10, 10), Catch::Contains("window"));
    LightDesc s = spot();
    s.fov = 180;
    CHECK_THROWS_WITH(LightProjection(s, 10, 10), Catch::Contains("fov"));
    LightDesc same = directional();
    same.to = same.from;
    CHECK_THROWS_AS(LightProjection(same, 10, 10), ValueError);
    LightDesc parallel = directional();
    parallel.up = {0, 1, 0};
    CHECK_THROWS_WITH(LightProjection(parallel, 10, 10), Catch::Contains("parallel"));
    CHECK_THROWS_WITH(LightProjection(directional(), 0, 10), Catch::Contains("resolution"));
    LightDesc depth = directional();
    depth.farDepth = depth.nearDepth;
    CHECK_THROWS_WITH(LightProjection(depth, 10, 10), Catch::Contains("near"));
}

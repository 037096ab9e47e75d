#include "core/Error.h"
#include "core/LightProjection.h"

#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <vector>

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
    // The window is 4 x 2 world units over 400 x 200 pixels: 0.01 units a pixel, so a point
    // 1 unit to the side is 100 pixels from the centre. Which side: the camera's x axis is
    // "right when looking down +z with y up" (LightProjection.h). Looking down -y with +z at
    // the top of the image, right is forward x up = (0, -1, 0) x (0, 0, 1) = (-1, 0, 0): world
    // -x lands right of centre (raster x > W/2), world +x left of it.
    CHECK(light.project({-1, 0, 0}).x == Approx(300));
    CHECK(light.project({1, 0, 0}).x == Approx(100));
}

TEST_CASE("LightProjection: a point to the light's right lands right of the image centre", "[core][light]")
{
    // For an observer at `from` looking at `to` with `up` up, in a right-handed world, right is
    // forward x up. Here that is worked out by hand for each light, not with the code's cross
    // product. A point at the view axis's depth 5, one unit to the right, must land at raster
    // x > W/2 (the image is not mirrored), and one unit up above the centre (y < H/2).
    struct Case
    {
        const char* name;
        LightDesc desc;
        Vec3 right, up; // unit vectors, by hand
        double xPerUnit, yPerUnit; // pixels per world unit at depth 5
    };
    LightDesc down = directional(); // from (0, 10, 0) down -y, up +z, window 4 x 2 on 400 x 200
    LightDesc along = directional(); // from (0, 0, -10) along +z, up +y: right is (0,0,1) x (0,1,0) = -x
    along.from = {0, 0, -10};
    along.up = {0, 1, 0};
    LightDesc sideways = directional(); // from (10, 0, 0) along -x, up +y: (-1,0,0) x (0,1,0) = (0,0,-1)
    sideways.from = {10, 0, 0};
    sideways.up = {0, 1, 0};
    LightDesc spotDown = spot(); // from (0, 10, 0) down -y, up +z, fov 90 across the 200 pixels (the shorter side)
    spotDown.from = {0, 10, 0};
    spotDown.up = {0, 0, 1};
    spotDown.fov = 90;
    LightDesc spotAlong = spotDown; // from (0, 0, -10) along +z, up +y: right is -x
    spotAlong.from = {0, 0, -10};
    spotAlong.up = {0, 1, 0};
    // A directional window of 4 x 2 units on 400 x 200 pixels: 100 pixels a unit both ways.
    // A spot of fov 90 spans half-height tan(45) = 1 per unit depth across the 200 pixels of
    // the shorter side, so at depth 5 one unit is 100 / 5 = 20 pixels, both ways (square
    // pixels).
    const std::vector<Case> cases = {
        {"directional down", down, {-1, 0, 0}, {0, 0, 1}, 100, 100},
        {"directional along +z", along, {-1, 0, 0}, {0, 1, 0}, 100, 100},
        {"directional along -x", sideways, {0, 0, -1}, {0, 1, 0}, 100, 100},
        {"spot down", spotDown, {-1, 0, 0}, {0, 0, 1}, 20, 20},
        {"spot along +z", spotAlong, {-1, 0, 0}, {0, 1, 0}, 20, 20},
    };
    for (const Case& c : cases) {
        INFO(c.name);
        const LightProjection light(c.desc, 400, 200);
        const Vec3 centre = c.desc.from + normalize(c.desc.to - c.desc.from) * 5.0;
        const auto mid = light.project(centre);
        REQUIRE(mid.valid);
        CHECK(mid.x == Approx(200));
        CHECK(mid.y == Approx(100));
        CHECK(mid.depth == Approx(5));
        const auto r = light.project(centre + c.right);
        REQUIRE(r.valid);
        CHECK(r.x > 200);
        CHECK(r.x == Approx(200 + c.xPerUnit));
        CHECK(r.y == Approx(100));
        const auto u = light.project(centre + c.up);
        CHECK(u.y == Approx(100 - c.yPerUnit));
        CHECK(u.x == Approx(200));
        // And the ray through raster x = 300, 100 pixels right of centre, is to the right by
        // 100 / xPerUnit units at depth 5.
        const Ray ray = light.ray(300, 100);
        const Vec3 onRay = ray.at(5.0 / ray.depthScale);
        CHECK(dot(onRay - centre, c.right) == Approx(100 / c.xPerUnit));
        CHECK(dot(onRay - centre, c.up) == Approx(0).margin(1e-9));
    }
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

TEST_CASE("LightProjection: a spot light's fov spans the shorter side; points behind are invalid",
          "[core][light]")
{
    LightDesc d = spot();
    d.from = {0, 0, 0};
    d.to = {0, 0, 1};
    d.fov = 90;
    const LightProjection light(d, 200, 100);
    // At depth 1 the half height (the shorter side) is tan(45) = 1, the half width 2. Looking
    // down +z with +y up in a right-handed world, world -x is on the right of the image.
    CHECK(light.project({-2, 0, 1}).x == Approx(200));
    CHECK(light.project({2, 0, 1}).x == Approx(0).margin(1e-9));
    CHECK(light.project({0, 1, 1}).y == Approx(0).margin(1e-9));
    CHECK(light.project({0, -1, 1}).y == Approx(100));
    CHECK_FALSE(light.project({0, 0, -1}).valid);
    // Off-axis rays: depth is z, not distance. The corner ray (0, 0) points, in light camera
    // space, to (-2, 1, 1) at depth 1, of length sqrt(4 + 1 + 1) = sqrt(6): depth per unit
    // distance, depthScale, is 1 / sqrt(6).
    const double len = std::sqrt(6.0);
    const Ray corner = light.ray(0, 0);
    CHECK(corner.depthScale == Approx(1.0 / len));
    // So the near depth is sqrt(6) times as far along that ray, and the point there has depth near.
    CHECK(corner.tMin == Approx(len * d.nearDepth));
    CHECK(corner.tMax == Approx(len * d.farDepth));
    CHECK(light.project(corner.at(corner.tMin)).depth == Approx(d.nearDepth));
    CHECK(light.project(corner.at(3.0 * len)).depth == Approx(3.0)); // distance 3 sqrt 6: depth 3
    // A portrait map: the angle is across its width now.
    const LightProjection portrait(d, 100, 200);
    CHECK(portrait.project({-1, 0, 1}).x == Approx(100));
    CHECK(portrait.project({0, 2, 1}).y == Approx(0).margin(1e-9));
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

TEST_CASE("Cube faces: the dominant axis picks the face; each face's own 90 degrees span its middle pixels, the "
          "overlap the rest",
          "[core][light][point]")
{
    CHECK(cubeFaceOf({2, 1, -1}) == 0);
    CHECK(cubeFaceOf({-2, 1, -1}) == 1);
    CHECK(cubeFaceOf({0.1, 3, -1}) == 2);
    CHECK(cubeFaceOf({0.1, -3, -1}) == 3);
    CHECK(cubeFaceOf({0.1, 0.2, 0.3}) == 4);
    CHECK(cubeFaceOf({0.1, 0.2, -0.3}) == 5);
    CHECK(cubeFaceOf({1, 1, 1}) == 0); // ties: the earlier face
    CHECK(cubeFaceOf({0, -1, -1}) == 3);
    LightDesc point;
    point.type = LightType::Point;
    point.from = {1e5, -3, 2}; // far from the origin
    point.nearDepth = 0.01;
    point.farDepth = 100;
    point.cubeOverlap = 6;
    const int n = 64;
    CHECK(cubeFaceTangent(n, 6) == Approx(64.0 / 52.0));
    CHECK_THROWS_WITH(LightProjection(point, n, n), Catch::Contains("cube faces"));
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> uni(-1.0, 1.0);
    for (int f = 0; f < CUBE_FACES; ++f) {
        INFO("face " << cubeFaceName(f));
        const LightDesc face = cubeFaceLight(point, f, n);
        CHECK(face.type == LightType::Spot);
        const LightProjection light(face, n, n);
        const Vec3 axis = cubeFaceAxis(f);
        // The centre of the face looks down its axis; depth is the distance along it.
        const auto centre = light.project(point.from + axis * 5.0);
        CHECK(centre.x == Approx(32.0));
        CHECK(centre.y == Approx(32.0));
        CHECK(centre.depth == Approx(5.0));
        // The face's 45-degree edges land exactly `overlap` pixels inside the image.
        const Vec3 side = std::abs(axis.x) > 0 ? Vec3(0, 1, 0) : Vec3(1, 0, 0);
        const Vec3 other = cross(axis, side);
        for (const Vec3& edge : {side, side * -1.0, other, other * -1.0}) {
            const auto p = light.project(point.from + (axis + edge) * 2.0);
            const double fromEdge = std::min({p.x, p.y, n - p.x, n - p.y});
            CHECK(fromEdge == Approx(6.0).margin(1e-6));
        }
        // Every direction whose dominant axis is this face's lands inside the inner part.
        for (int k = 0; k < 200; ++k) {
            const Vec3 d = axis + side * uni(rng) + other * uni(rng);
            REQUIRE(cubeFaceOf(d) == f);
            const auto p = light.project(point.from + d * 3.0);
            CHECK(p.valid);
            CHECK(std::min({p.x, p.y, n - p.x, n - p.y}) >= 6.0 - 1e-6);
        }
    }
    point.cubeOverlap = 32;
    CHECK_THROWS_WITH(cubeFaceLight(point, 0, n), Catch::Contains("resolution above 64"));
}

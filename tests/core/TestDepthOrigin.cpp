// Rays that start where they enter the scene, and maps whose depth axis starts at a depth
// origin: the depths they report are the light's, minus the origin, whatever the shift.

#include "core/LightProjection.h"
#include "core/Ray.h"

#include <catch2/catch.hpp>

#include <cmath>
#include <random>

using namespace dsm;

namespace {

LightDesc farLight(LightType type, double distance)
{
    LightDesc d;
    d.type = type;
    d.from = {0.3, distance, -0.2};
    d.to = {0, 0, 0};
    d.up = {0, 0, 1};
    d.size[0] = d.size[1] = 4;
    d.fov = 1e-3 * 4e6 / distance; // about the same few units across the scene
    d.nearDepth = 0.0;
    d.farDepth = 2.0 * distance;
    return d;
}

// The light's own depth of a world point, written out: distance along the unit view axis.
double lightDepth(const LightDesc& d, const Vec3& p) { return dot(p - d.from, normalize(d.to - d.from)); }

} // namespace

TEST_CASE("Ray: clipping to a box keeps every point's depth and t measured from the entry", "[core][ray]")
{
    Ray ray;
    ray.origin = {0.5, 100.0, -0.25};
    ray.direction = normalize(Vec3{0.01, -1.0, 0.02});
    ray.depthScale = 0.8;
    ray.depthOffset = -3.0;
    ray.tMin = 1.0;
    ray.tMax = 500.0;
    const Ray original = ray;
    REQUIRE(ray.clipToBox({-2, -1, -2}, {2, 1, 2}));
    // It enters the slab y <= 1 at t = 99 / 0.99975... and leaves y >= -1 at 101 / ...
    const double enter = 99.0 / -original.direction.y, exit = 101.0 / -original.direction.y;
    CHECK(ray.tMin == 0.0);
    CHECK(ray.tMax == Approx(exit - enter));
    CHECK(ray.origin.y == Approx(1.0));
    for (double t : {0.0, 0.7, 1.9}) {
        const Vec3 p = ray.at(t);
        const double tOriginal = enter + t;
        CHECK(length(p - original.at(tOriginal)) < 1e-12);
        CHECK(ray.depth(t) == Approx(original.depth(tOriginal)).epsilon(1e-15));
        CHECK(ray.tAtDepth(ray.depth(t)) == Approx(t).margin(1e-12));
    }
    // Missing the box (or a range that ends before it) leaves nothing to trace.
    Ray miss = original;
    CHECK_FALSE(miss.clipToBox({10, -1, 10}, {12, 1, 12}));
    CHECK(miss.tMax == miss.tMin);
    Ray shortRay = original;
    shortRay.tMax = 50.0;
    CHECK_FALSE(shortRay.clipToBox({-2, -1, -2}, {2, 1, 2}));
    // An axis-parallel ray outside the box's extent on that axis misses it.
    Ray parallel;
    parallel.origin = {5, 10, 0};
    parallel.direction = {0, -1, 0};
    CHECK_FALSE(parallel.clipToBox({-2, -1, -2}, {2, 1, 2}));
}

TEST_CASE("LightProjection: a depth origin shifts map depths and keeps rays, raster positions and the matrices "
          "consistent",
          "[core][light]")
{
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> unit(-1.0, 1.0);
    for (LightType type : {LightType::Directional, LightType::Spot}) {
        const LightDesc desc = farLight(type, 1e6);
        const Vec3 lo{-2, -1, -2}, hi{2, 1, 2};
        const double origin = LightProjection::chooseDepthOrigin(desc, lo, hi);
        INFO(toString(type) << ", origin " << origin);
        // Just before the box's nearest corner, about 1e6 - 1 from the light.
        CHECK(origin > 1e6 - 1.0 - 2.0);
        CHECK(origin < 1e6 - 1.0);
        const LightProjection shifted(desc, 64, 64, origin), plain(desc, 64, 64);
        for (int k = 0; k < 100; ++k) {
            const Vec3 p{2 * unit(rng), unit(rng), 2 * unit(rng)};
            const auto a = shifted.project(p), b = plain.project(p);
            REQUIRE(a.valid);
            CHECK(a.x == Approx(b.x).margin(1e-6));
            CHECK(a.y == Approx(b.y).margin(1e-6));
            CHECK(a.depth == Approx(lightDepth(desc, p) - origin).margin(1e-6));
            // The stored matrices alone give the same (what any DTEX reader does).
            const Vec3 cam = shifted.worldToLight().transformPoint(p);
            const Vec3 raster = shifted.lightToRaster().transformPoint(cam);
            CHECK(cam.z == Approx(a.depth).margin(1e-6));
            CHECK(raster.x == Approx(a.x).margin(1e-6));
            // The ray through the point's raster position reaches it at its map depth.
            Ray ray = shifted.ray(a.x, a.y);
            const double t = dot(p - ray.origin, ray.direction);
            CHECK(length(ray.at(t) - p) < 1e-6);
            CHECK(ray.depth(t) == Approx(a.depth).margin(1e-6));
            REQUIRE(ray.clipToBox(lo, hi));
            const double tLocal = dot(p - ray.origin, ray.direction);
            CHECK(std::abs(tLocal) < 10.0); // t is small once the ray starts at the scene
            CHECK(ray.depth(tLocal) == Approx(a.depth).margin(1e-6));
        }
    }
    // Near lights (the nearest depth within 16 diagonals) keep the light's own depths.
    CHECK(LightProjection::chooseDepthOrigin(farLight(LightType::Directional, 50.0), {-2, -1, -2}, {2, 1, 2}) == 0.0);
    CHECK(LightProjection::chooseDepthOrigin(farLight(LightType::Directional, 1e6), {1, 1, 1}, {0, 0, 0}) == 0.0);
}

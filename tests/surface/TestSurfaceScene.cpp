#include "core/Error.h"
#include "surface/Shapes.h"
#include "surface/SurfaceScene.h"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <utility>

using namespace dsm;

namespace {

Ray downAt(double x, double z)
{
    Ray r;
    r.origin = {x, 10, z};
    r.direction = {0, -1, 0};
    r.tMin = 0;
    r.tMax = 100;
    return r;
}

std::vector<SurfaceHit> traceOne(const SurfaceScene& scene, const Ray& ray, const SurfaceTraceSettings& settings = {})
{
    auto tracer = scene.makeSurfaceTracer(settings);
    std::vector<SurfaceHit> hits[SurfaceHitTracer::PACKET_SIZE];
    tracer->trace(&ray, 1, hits);
    return hits[0];
}

const Rgb HALF{0.5f, 0.5f, 0.5f};

} // namespace

TEST_CASE("SurfaceScene: every hit of a stack of planes, in depth order", "[surface]")
{
    SurfaceScene scene;
    for (int k = 0; k < 5; ++k) {
        const float a = 0.1f * static_cast<float>(k + 1);
        scene.addMesh(makeQuad({0, 1.0 + k, 0}, {0, 1, 0}, {4, 4}, Rgb{a, a, a}));
    }
    scene.commit();
    const auto hits = traceOne(scene, downAt(0.3, -0.2));
    REQUIRE(hits.size() == 5);
    for (int k = 0; k < 5; ++k) {
        // The plane at y = 5 - k is at depth 10 - (5 - k) from the ray origin at y = 10.
        CHECK(hits[k].z == Approx(5.0 + k));
        CHECK(hits[k].opacity[0] == Approx(0.1 * (5 - k)));
    }
}

TEST_CASE("SurfaceScene: a ray through a shared edge or vertex sees the surface once", "[surface][duplicates]")
{
    // makeQuad's two triangles share a diagonal through the centre; rays exactly on it and
    // through the shared corner vertices of a fan.
    SurfaceScene scene;
    scene.addMesh(makeQuad({0, 2, 0}, {0, 1, 0}, {2, 2}, HALF));
    TriangleMesh fan;
    fan.name = "fan";
    fan.positions = {0, 1, 0};
    for (int k = 0; k < 8; ++k) {
        const double a = k * 3.14159265358979 / 4;
        fan.positions.insert(fan.positions.end(), {float(std::cos(a)), 1.0f, float(std::sin(a))});
    }
    for (std::uint32_t k = 0; k < 8; ++k) {
        fan.triangles.insert(fan.triangles.end(), {0u, 1 + k, 1 + (k + 1) % 8});
    }
    fan.opacity = HALF;
    scene.addMesh(fan);
    scene.commit();
    auto tracer = scene.makeSurfaceTracer();
    const Ray rays[3] = {downAt(0, 0), downAt(0.25, 0.25), downAt(-0.5, -0.5)};
    std::vector<SurfaceHit> hits[SurfaceHitTracer::PACKET_SIZE];
    tracer->trace(rays, 3, hits);
    // (0, 0) is on the quad's diagonal and is the fan's centre vertex, shared by 8 triangles.
    REQUIRE(hits[0].size() == 2);
    CHECK(hits[0][0].z == Approx(8));
    CHECK(hits[0][1].z == Approx(9));
    for (int k = 1; k < 3; ++k) {
        CHECK(hits[k].size() == 2);
    }
    CHECK(tracer->stats().rawHits >= tracer->stats().hits);
}

namespace {

// A ray straight down (-y) from (x, y, z), unbounded: t is the height above what it hits.
Ray downFrom(double x, double y, double z)
{
    Ray r;
    r.origin = {x, y, z};
    r.direction = {0, -1, 0};
    r.tMin = 0;
    return r;
}

// Within @a margin of @a value, nothing relative: Approx's default epsilon is a whole unit
// at 1e6.
Approx near(double value, double margin) { return Approx(value).epsilon(0).margin(margin); }

} // namespace

TEST_CASE("SurfaceScene: an edge far from the origin is where double precision puts it", "[surface][precision]")
{
    // A quad covering x <= X (its right edge at X) and rays 1/64 apart straddling the edge, at
    // (X, Y, Z) = 0 and = 7e5, where a float's step is 1/16: rounding the rays' origins (or the
    // vertices) to float would move them by up to a step and put several on the wrong side.
    // A ray hits iff its double-precision origin has x <= X, whatever the world's offset, and
    // depth, normal and the interpolated vertex opacity do not depend on the offset.
    std::vector<SurfaceHit> atOrigin[SurfaceHitTracer::PACKET_SIZE];
    for (bool opaque : {false, true}) {
        for (double world : {0.0, 7e5}) {
            INFO("world " << world << (opaque ? ", opaque" : ", semi-transparent"));
            TriangleMesh quad = makeQuad({world - 0.5, world, world}, {0, 1, 0}, {1, 2}, opaque ? Rgb{1, 1, 1} : HALF);
            if (!opaque) {
                quad.vertexOpacity = {0.2f, 0.4f, 0.6f, 0.8f};
            }
            SurfaceScene scene;
            scene.addMesh(quad);
            scene.commit();
            Vec3 lo, hi;
            scene.bounds(lo, hi); // world coordinates, not the scene's local ones
            CHECK(lo.x == world - 1.0);
            CHECK(hi.x == world);
            CHECK(lo.y == world);
            CHECK(hi.z == world + 1.0);
            Ray rays[SurfaceHitTracer::PACKET_SIZE];
            for (int k = 0; k < SurfaceHitTracer::PACKET_SIZE; ++k) {
                // Odd multiples of 1/128 from the edge: none is on it.
                rays[k] = downFrom(world + (k - 7.5) / 64.0, world + 10.0, world + 0.3 - 0.01 * k);
            }
            auto tracer = scene.makeSurfaceTracer();
            std::vector<SurfaceHit> hits[SurfaceHitTracer::PACKET_SIZE];
            std::vector<Vec3> normals[SurfaceHitTracer::PACKET_SIZE];
            tracer->traceWithNormals(rays, SurfaceHitTracer::PACKET_SIZE, hits, normals);
            for (int k = 0; k < SurfaceHitTracer::PACKET_SIZE; ++k) {
                INFO("ray " << k << " at x = X + " << (k - 7.5) / 64.0);
                const bool covered = rays[k].origin.x <= world;
                REQUIRE(hits[k].size() == (covered ? 1u : 0u));
                if (!covered) {
                    continue;
                }
                CHECK(hits[k][0].z == near(10.0, 1e-5));
                REQUIRE(normals[k].size() == 1);
                CHECK(std::abs(normals[k][0].y) == Approx(1.0));
                if (world == 0.0) {
                    atOrigin[k] = hits[k];
                } else {
                    CHECK(hits[k][0].opacity[0] == Approx(atOrigin[k][0].opacity[0]).epsilon(1e-6));
                }
            }
        }
    }
    CHECK(atOrigin[0][0].opacity[0] == 1.0f); // the opaque pass ran last
}

TEST_CASE("SurfaceScene: shared vertices and spokes of a fan far from the origin count once", "[surface][precision]")
{
    // A fan of 8 triangles around a centre vertex at 7e5 (exact floats there, 1/16 apart):
    // rays exactly through the centre vertex and through each spoke, exact in double but not
    // in float, see it once.
    TriangleMesh fan;
    fan.name = "far fan";
    fan.opacity = HALF;
    const double c = 7e5;
    fan.positions = {float(c), float(c), float(c)};
    for (int k = 0; k < 8; ++k) {
        const int dx[8] = {1, 1, 0, -1, -1, -1, 0, 1}, dz[8] = {0, 1, 1, 1, 0, -1, -1, -1};
        fan.positions.insert(fan.positions.end(), {float(c + dx[k]), float(c + 0.0625 * (k % 2)), float(c + dz[k])});
    }
    for (std::uint32_t k = 0; k < 8; ++k) {
        fan.triangles.insert(fan.triangles.end(), {0u, 1 + k, 1 + (k + 1) % 8});
    }
    SurfaceScene scene;
    scene.addMesh(fan);
    scene.commit();
    Ray rays[9];
    rays[0] = downFrom(c, c + 5.0, c);
    for (int k = 0; k < 8; ++k) {
        // 1/32 of the way out along spoke k: half a float step from the centre, exact in double.
        const double x = fan.positions[3 * (1 + k)], z = fan.positions[3 * (1 + k) + 2];
        rays[1 + k] = downFrom(c + (x - c) / 32, c + 5.0, c + (z - c) / 32);
    }
    auto tracer = scene.makeSurfaceTracer();
    std::vector<SurfaceHit> hits[SurfaceHitTracer::PACKET_SIZE];
    tracer->trace(rays, 9, hits);
    for (int k = 0; k < 9; ++k) {
        INFO("ray " << k);
        REQUIRE(hits[k].size() == 1);
        const double height = k == 0 ? 0.0 : 0.0625 * ((k - 1) % 2) / 32;
        CHECK(hits[k][0].z == near(5.0 - height, 1e-5));
    }
    CHECK(tracer->stats().duplicates > 0);
}

TEST_CASE("SurfaceScene: coincident quads in different objects both count", "[surface][duplicates]")
{
    SurfaceScene scene;
    scene.addMesh(makeQuad({0, 2, 0}, {0, 1, 0}, {2, 2}, HALF));
    scene.addMesh(makeQuad({0, 2, 0}, {0, 1, 0}, {2, 2}, Rgb{0.2f, 0.2f, 0.2f}));
    scene.commit();
    auto hits = traceOne(scene, downAt(0.3, 0.1));
    REQUIRE(hits.size() == 2);
    CHECK(hits[0].z == hits[1].z);
    const TransmittanceFunction t = surfaceTransmittance(hits, 1);
    CHECK(t.evaluate(9.0) == Approx(0.5 * 0.8));
}

TEST_CASE("SurfaceScene: a round hair is one crossing, not entry and exit", "[surface][curves]")
{
    for (CurveShape shape : {CurveShape::Round, CurveShape::Flat}) {
        for (CurveBasis basis : {CurveBasis::Linear, CurveBasis::BSpline}) {
            CurveSet hair;
            hair.name = "strand";
            hair.shape = shape;
            hair.basis = basis;
            hair.opacity = HALF;
            // A straight strand along z at y = 3 with radius 0.1, in 4 segments, joints at
            // z = -0.5, 0, 0.5 for the linear case.
            std::vector<float> strand;
            for (int k = -3; k <= 3; ++k) {
                strand.insert(strand.end(), {0.0f, 3.0f, 0.5f * static_cast<float>(k), 0.1f});
            }
            hair.addStrand(strand);
            SurfaceScene scene;
            scene.addCurves(hair);
            scene.commit();
            INFO("shape " << int(shape) << " basis " << int(basis));
            for (double z : {0.0, 0.5, 0.13}) { // on joints and between
                for (double x : {0.0, 0.05, -0.08}) {
                    const auto hits = traceOne(scene, downAt(x, z));
                    REQUIRE(hits.size() == 1);
                    CHECK(hits[0].z == Approx(7.0).margin(0.11));
                }
            }
            CHECK(traceOne(scene, downAt(0.15, 0.0)).empty()); // beside the strand
        }
    }
}

TEST_CASE("SurfaceScene: the hit cap keeps the nearest hits and is counted", "[surface]")
{
    SurfaceScene scene;
    for (int k = 0; k < 10; ++k) {
        scene.addMesh(makeQuad({0, 0.5 + 0.5 * k, 0}, {0, 1, 0}, {2, 2}, HALF));
    }
    scene.commit();
    SurfaceTraceSettings settings;
    settings.maxHitsPerRay = 4;
    auto tracer = scene.makeSurfaceTracer(settings);
    const Ray ray = downAt(0.1, -0.3); // off the quads' diagonals: one report per quad
    std::vector<SurfaceHit> hits[SurfaceHitTracer::PACKET_SIZE];
    tracer->trace(&ray, 1, hits);
    REQUIRE(hits[0].size() == 4);
    CHECK(hits[0][0].z == Approx(5.0)); // the plane at y = 5 is nearest
    CHECK(hits[0][3].z == Approx(6.5));
    CHECK(tracer->stats().cappedRays == 1);
}

TEST_CASE("SurfaceScene: an opaque surface stops traversal", "[surface]")
{
    SurfaceScene scene;
    scene.addMesh(makeQuad({0, 3, 0}, {0, 1, 0}, {2, 2}, HALF));
    scene.addMesh(makeQuad({0, 2, 0}, {0, 1, 0}, {2, 2})); // opaque
    scene.addMesh(makeQuad({0, 1, 0}, {0, 1, 0}, {2, 2}, HALF));
    scene.commit();
    auto tracer = scene.makeSurfaceTracer();
    const Ray ray = downAt(0.1, 0.1);
    std::vector<SurfaceHit> hits[SurfaceHitTracer::PACKET_SIZE];
    tracer->trace(&ray, 1, hits);
    REQUIRE(hits[0].size() == 2); // the plane behind the opaque one is never reported
    CHECK(hits[0][1].opacity[0] == 1.0f);
    CHECK(tracer->stats().opaqueStops == 1);
}

TEST_CASE("SurfaceScene: per-vertex and per-strand opacity, RGB opacity gives 3 channels", "[surface]")
{
    TriangleMesh quad = makeQuad({0, 2, 0}, {0, 1, 0}, {2, 2}, Rgb{1.0f, 0.5f, 0.25f});
    quad.vertexOpacity.assign(quad.vertexCount(), 0.5f);
    SurfaceScene scene;
    scene.addMesh(quad);
    scene.commit();
    CHECK(scene.channels() == 3);
    const auto hits = traceOne(scene, downAt(0.2, 0.3));
    REQUIRE(hits.size() == 1);
    CHECK(hits[0].opacity[0] == Approx(0.5));
    CHECK(hits[0].opacity[1] == Approx(0.25));
    CHECK(hits[0].opacity[2] == Approx(0.125));

    CurveSet hair;
    hair.name = "two strands";
    hair.opacity = Rgb{0.8f, 0.8f, 0.8f};
    hair.addStrand({-1, 3, 0, 0.1f, 1, 3, 0, 0.1f}, 0.5f);
    hair.addStrand({-1, 2, 0, 0.1f, 1, 2, 0, 0.1f}, 1.0f);
    SurfaceScene curves;
    curves.addCurves(hair);
    curves.commit();
    CHECK(curves.channels() == 1);
    const auto h = traceOne(curves, downAt(0.0, 0.0));
    REQUIRE(h.size() == 2);
    CHECK(h[0].opacity[0] == Approx(0.4));
    CHECK(h[1].opacity[0] == Approx(0.8));
}

TEST_CASE("SurfaceScene: misuse is reported", "[surface][errors]")
{
    SurfaceScene scene;
    CHECK_THROWS_WITH(scene.makeSurfaceTracer(), Catch::Contains("committed"));
    TriangleMesh bad;
    bad.name = "broken.obj";
    bad.positions = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    bad.triangles = {0, 1, 7};
    CHECK_THROWS_WITH(scene.addMesh(bad), Catch::Contains("broken.obj"));
    scene.commit();
    CHECK_THROWS_AS(scene.addMesh(makeQuad({0, 0, 0}, {0, 1, 0}, {1, 1})), SceneError);
}

TEST_CASE("SurfaceScene: traceTransmittance equals trace() then the transmittance walk", "[surface]")
{
    // Hair over a translucent sphere over an opaque ground: steps, coincident crossings,
    // early opaque stops. The one-pass path must give exactly the two-pass result, with and
    // without a cutoff, as must the interface's default implementation.
    SurfaceScene scene;
    ProceduralHairDesc hair;
    hair.center = {0, 2, 0};
    hair.normal = {0, 1, 0};
    hair.size = {2, 2};
    hair.strandCount = 400;
    hair.length = 1.0;
    hair.directionJitter = 0.6;
    hair.opacity = Rgb{0.3f, 0.3f, 0.3f};
    scene.addCurves(makeProceduralHair(hair));
    scene.addMesh(makeSphere({0, 1.5, 0}, 0.6, 3, HALF));
    scene.addMesh(makeQuad({0, 0.5, 0}, {0, 1, 0}, {4, 4}));
    scene.commit();
    auto tracer = scene.makeSurfaceTracer();
    for (float cutoff : {0.0f, 0.2f}) {
        for (int row = 0; row < 40; ++row) {
            Ray rays[SurfaceHitTracer::PACKET_SIZE];
            for (int k = 0; k < SurfaceHitTracer::PACKET_SIZE; ++k) {
                rays[k] = downAt(-1.0 + 0.125 * k + 0.003 * row, -1.0 + 0.05 * row);
            }
            std::vector<SurfaceHit> hits[SurfaceHitTracer::PACKET_SIZE];
            tracer->trace(rays, SurfaceHitTracer::PACKET_SIZE, hits);
            std::vector<TransmittanceFunction> fused(SurfaceHitTracer::PACKET_SIZE, TransmittanceFunction(1));
            std::vector<TransmittanceFunction> generic(SurfaceHitTracer::PACKET_SIZE, TransmittanceFunction(1));
            tracer->traceTransmittance(rays, SurfaceHitTracer::PACKET_SIZE, 1, cutoff, fused.data());
            tracer->SurfaceHitTracer::traceTransmittance(rays, SurfaceHitTracer::PACKET_SIZE, 1, cutoff, generic.data());
            for (int k = 0; k < SurfaceHitTracer::PACKET_SIZE; ++k) {
                TransmittanceFunction expected(1);
                surfaceTransmittanceOfSortedHits(hits[k], 1, cutoff, expected);
                REQUIRE(fused[k] == expected);
                REQUIRE(generic[k] == expected);
            }
        }
    }
}

namespace {

// Every hit of a ray with a triangle, in double precision (Moller-Trumbore); false when the
// ray misses, or passes so close to an edge that float traversal may decide either way.
bool intersectReference(const Ray& ray, const float* a, const float* b, const float* c, double& t, bool& nearEdge)
{
    const Vec3 p0(a[0], a[1], a[2]), p1(b[0], b[1], b[2]), p2(c[0], c[1], c[2]);
    const Vec3 e1 = p1 - p0, e2 = p2 - p0;
    const Vec3 p = cross(ray.direction, e2);
    const double det = dot(e1, p);
    if (std::abs(det) < 1e-12) {
        return false;
    }
    const Vec3 s = ray.origin - p0;
    const double u = dot(s, p) / det;
    const Vec3 q = cross(s, e1);
    const double v = dot(ray.direction, q) / det;
    const double w = 1.0 - u - v;
    const double margin = 1e-4;
    if (u > -margin && v > -margin && w > -margin && (u < margin || v < margin || w < margin)) {
        nearEdge = true;
    }
    if (u < 0 || v < 0 || w < 0) {
        return false;
    }
    t = dot(e2, q) / det;
    return t >= ray.tMin && t <= ray.tMax;
}

} // namespace

TEST_CASE("SurfaceScene: random triangle soups give every hit in depth order, as a brute-force reference",
          "[surface][property]")
{
    // Several objects of random small triangles that cross each other, packets of random rays
    // (many hits arrive out of depth order from the traversal), and a cap small enough to bite:
    // the tracer must give exactly the reference's nearest hits, sorted, with their object's
    // opacity.
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> pos(-1.0f, 1.0f), small(-0.4f, 0.4f), unit(0.0f, 1.0f);
    SurfaceScene scene;
    struct Triangle
    {
        float v[9];
        float opacity;
    };
    std::vector<Triangle> soup;
    for (int object = 0; object < 6; ++object) {
        TriangleMesh mesh;
        mesh.name = "soup " + std::to_string(object);
        const float opacity = 0.05f + 0.5f * unit(rng);
        mesh.opacity = {opacity, opacity, opacity};
        for (std::uint32_t t = 0; t < 80; ++t) {
            Triangle tri;
            tri.opacity = opacity;
            const float cx = pos(rng), cy = pos(rng), cz = pos(rng);
            for (int k = 0; k < 3; ++k) {
                tri.v[3 * k] = cx + small(rng);
                tri.v[3 * k + 1] = cy + small(rng);
                tri.v[3 * k + 2] = cz + small(rng);
                mesh.positions.insert(mesh.positions.end(), {tri.v[3 * k], tri.v[3 * k + 1], tri.v[3 * k + 2]});
                mesh.triangles.push_back(3 * t + static_cast<std::uint32_t>(k));
            }
            soup.push_back(tri);
        }
        scene.addMesh(std::move(mesh));
    }
    scene.commit();
    for (std::size_t cap : {std::size_t(4096), std::size_t(5)}) {
        SurfaceTraceSettings settings;
        settings.maxHitsPerRay = cap;
        auto tracer = scene.makeSurfaceTracer(settings);
        int compared = 0;
        for (int packet = 0; packet < 64; ++packet) {
            Ray rays[SurfaceHitTracer::PACKET_SIZE];
            for (Ray& r : rays) {
                r.origin = {pos(rng), 3.0, pos(rng)};
                r.direction = normalize(Vec3(0.3 * pos(rng), -1.0, 0.3 * pos(rng)));
                r.tMin = 0;
                r.tMax = 10;
                r.depthScale = 0.5 + unit(rng);
            }
            std::vector<SurfaceHit> hits[SurfaceHitTracer::PACKET_SIZE];
            tracer->trace(rays, SurfaceHitTracer::PACKET_SIZE, hits);
            for (int k = 0; k < SurfaceHitTracer::PACKET_SIZE; ++k) {
                std::vector<std::pair<double, float>> reference; // (t, opacity)
                bool ambiguous = false;
                for (const Triangle& tri : soup) {
                    double t;
                    if (intersectReference(rays[k], tri.v, tri.v + 3, tri.v + 6, t, ambiguous)) {
                        reference.emplace_back(t, tri.opacity);
                    }
                }
                std::sort(reference.begin(), reference.end());
                for (std::size_t i = 1; i < reference.size(); ++i) {
                    ambiguous = ambiguous || reference[i].first - reference[i - 1].first < 1e-5;
                }
                if (ambiguous) {
                    continue;
                }
                if (reference.size() > cap) {
                    reference.resize(cap);
                }
                ++compared;
                INFO("cap " << cap << ", packet " << packet << ", lane " << k);
                REQUIRE(hits[k].size() == reference.size());
                for (std::size_t i = 0; i < reference.size(); ++i) {
                    CHECK(hits[k][i].z == Approx(reference[i].first * rays[k].depthScale).margin(1e-5));
                    CHECK(hits[k][i].opacity[0] == reference[i].second);
                }
            }
        }
        CHECK(compared > 900); // few rays are skipped as ambiguous
    }
}

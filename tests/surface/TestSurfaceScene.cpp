#include "core/Error.h"
#include "surface/Shapes.h"
#include "surface/SurfaceScene.h"

#include "../StraightStrands.h"

#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <map>
#include <cmath>
#include <random>
#include <string>
#include <utility>

using namespace dsm;
using dsm::test::straightStrandsInEveryBasis;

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

// Eight triangles of opacity 0.5 around a shared centre vertex (0, 1, 0), radius 1, at y = 1.
static TriangleMesh makeFan()
{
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
    return fan;
}

TEST_CASE("SurfaceScene: a ray through a shared edge or vertex sees the surface once", "[surface][duplicates]")
{
    // makeQuad's two triangles share a diagonal through the centre; rays exactly on it and
    // through the shared corner vertices of a fan.
    SurfaceScene scene;
    scene.addMesh(makeQuad({0, 2, 0}, {0, 1, 0}, {2, 2}, HALF));
    TriangleMesh fan = makeFan();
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

// Appends @a b's faces to @a a with their own vertices (none shared with a's): two parts of
// one object, a's opacity.
void appendFaces(TriangleMesh& a, const TriangleMesh& b)
{
    const auto base = static_cast<std::uint32_t>(a.vertexCount());
    a.positions.insert(a.positions.end(), b.positions.begin(), b.positions.end());
    for (std::uint32_t i : b.triangles) {
        a.triangles.push_back(base + i);
    }
    for (std::uint32_t i : b.quads) {
        a.quads.push_back(base + i);
    }
}

// Within @a margin of @a value, nothing relative: Approx's default epsilon is a whole unit
// at 1e6.
Approx near(double value, double margin) { return Approx(value).epsilon(0).margin(margin); }

// Float steps of t: how precisely Embree can report a depth near t.
double floatUlp(double t)
{
    const float f = static_cast<float>(std::abs(t));
    return double(std::nextafter(f, INFINITY)) - double(f);
}

} // namespace

TEST_CASE("SurfaceScene: a closed box 0.4 thick keeps both faces however far the light is",
          "[surface][duplicates]")
{
    // The box's top and bottom faces are one mesh but share no vertex, 0.4 apart along the
    // ray: two genuine hits, so V behind is (1 - a)^2. A merge window relative to t alone
    // (1e-6 t is a whole unit at t = 1e6) once took the bottom face for a duplicate.
    SurfaceScene scene;
    scene.addMesh(makeBox({-1, -0.2, -1}, {1, 0.2, 1}, HALF));
    scene.commit();
    auto tracer = scene.makeSurfaceTracer();
    for (double distance : {1e3, 1e5, 1e6}) {
        // Off the faces' diagonals, on them (x = z: both faces' triangles report the hit), and
        // through the corner vertex shared by the two triangles of each face.
        const Ray rays[4] = {downFrom(0.3, distance, -0.45), downFrom(0.5, distance, 0.5),
                             downFrom(-0.7, distance, -0.7), downFrom(1.0, distance, 1.0)};
        std::vector<SurfaceHit> hits[SurfaceHitTracer::PACKET_SIZE];
        tracer->trace(rays, 4, hits);
        for (int k = 0; k < 4; ++k) {
            INFO("distance " << distance << ", ray " << k);
            REQUIRE(hits[k].size() == 2);
            CHECK(hits[k][0].z == near(distance - 0.2, 2 * floatUlp(distance)));
            CHECK(hits[k][1].z == near(distance + 0.2, 2 * floatUlp(distance)));
            CHECK(surfaceTransmittance(hits[k], 1).evaluate(distance + 1.0) == Approx(0.25));
        }
    }
}

TEST_CASE("SurfaceScene: separate faces of one mesh at nearly the same depth all count", "[surface][duplicates]")
{
    // One mesh of three layers that share no vertex: a quad at y = 0, two triangles covering an
    // overlapping square in the same plane (coincident but separate), and a quad 1e-4 higher.
    // Each is a genuine surface, so V behind is 0.5^3 however close the layers and however
    // far the light (1e-4 apart at t = 1e3 is within 1e-6 t; at 1e6 the float depths are equal).
    TriangleMesh mesh = makeQuad({0, 0, 0}, {0, 1, 0}, {2, 2}, HALF);
    TriangleMesh coincident;
    coincident.positions = {-0.9f, 0, -0.8f, 1.1f, 0, -0.8f, 1.1f, 0, 1.2f, -0.9f, 0, 1.2f};
    coincident.triangles = {0, 1, 2, 0, 2, 3};
    appendFaces(mesh, coincident);
    appendFaces(mesh, makeQuad({0.05, 1e-4, 0}, {0, 1, 0}, {2, 2}));
    SurfaceScene scene;
    scene.addMesh(mesh);
    scene.commit();
    auto tracer = scene.makeSurfaceTracer();
    for (double distance : {10.0, 1e3, 1e5, 1e6}) {
        const Ray rays[3] = {downFrom(0.3, distance, -0.45), downFrom(0.55, distance, 0.6),
                             downFrom(-0.5, distance, -0.5)};
        std::vector<SurfaceHit> hits[SurfaceHitTracer::PACKET_SIZE];
        tracer->trace(rays, 3, hits);
        for (int k = 0; k < 3; ++k) {
            INFO("distance " << distance << ", ray " << k);
            REQUIRE(hits[k].size() == 3);
            CHECK(hits[k][0].z == near(distance - 1e-4, 2 * floatUlp(distance) + 1e-6));
            CHECK(hits[k][2].z == near(distance, 2 * floatUlp(distance) + 1e-6));
            CHECK(surfaceTransmittance(hits[k], 1).evaluate(distance + 1.0) == Approx(0.125));
        }
    }
}

TEST_CASE("SurfaceScene: shared edges, vertices and seams count once at any distance", "[surface][duplicates]")
{
    // A quad (Embree splits it along a diagonal), a fan of 8 triangles around a shared centre
    // vertex, and a seam: two triangles meeting along x = z with separate but equal vertices
    // (as loaders leave them at material or normal seams). Rays exactly on the diagonals,
    // spokes, seam and centre see each surface once, from near and from far.
    TriangleMesh fan = makeFan();
    TriangleMesh seam;
    seam.name = "seam";
    seam.positions = {-1, 0, -1, 1, 0, -1, 1, 0, 1, /* second triangle */ -1, 0, -1, 1, 0, 1, -1, 0, 1};
    seam.triangles = {0, 2, 1, 3, 5, 4};
    seam.opacity = HALF;
    SurfaceScene scene;
    scene.addMesh(makeQuad({0, 2, 0}, {0, 1, 0}, {2, 2}, HALF));
    scene.addMesh(fan);
    scene.addMesh(seam);
    scene.commit();
    auto tracer = scene.makeSurfaceTracer();
    for (double distance : {10.0, 1e3, 1e5, 1e6}) {
        // (0, 0) is the fan's centre vertex; x = z is the quad's diagonal, a spoke and the seam.
        const Ray rays[4] = {downFrom(0, distance, 0), downFrom(0.25, distance, 0.25),
                             downFrom(-0.5, distance, -0.5), downFrom(0.3, distance, -0.1)};
        std::vector<SurfaceHit> hits[SurfaceHitTracer::PACKET_SIZE];
        tracer->trace(rays, 4, hits);
        for (int k = 0; k < 4; ++k) {
            INFO("distance " << distance << ", ray " << k);
            REQUIRE(hits[k].size() == 3);
            CHECK(hits[k][0].z == near(distance - 2, 2 * floatUlp(distance)));
            CHECK(hits[k][1].z == near(distance - 1, 2 * floatUlp(distance)));
            CHECK(hits[k][2].z == near(distance, 2 * floatUlp(distance)));
        }
    }
    CHECK(tracer->stats().duplicates > 0);
}

TEST_CASE("SurfaceScene: a thin round hair is one crossing far from the light", "[surface][curves]")
{
    // A strand of radius 0.01 is narrower than a float step of t at 1e6 (0.0625): centred
    // half a step past 1e6, its entry and exit round to floats a step apart, farther than
    // 2.5 radii, and are still one crossing.
    for (CurveBasis basis : {CurveBasis::Linear, CurveBasis::BSpline}) {
        CurveSet hair;
        hair.name = "thin strand";
        hair.shape = CurveShape::Round;
        hair.basis = basis;
        hair.opacity = HALF;
        std::vector<float> strand;
        for (int k = -3; k <= 3; ++k) {
            strand.insert(strand.end(), {0.0f, -0.03125f, 0.5f * static_cast<float>(k), 0.01f});
        }
        hair.addStrand(strand);
        // A second strand, away from the rays, centres the scene's bounds on y = 0, so that
        // the surface scene's local coordinates keep the half step.
        for (std::size_t k = 0; k < strand.size(); k += 4) {
            strand[k] = 5.0f;
            strand[k + 1] = 0.03125f;
        }
        hair.addStrand(strand);
        SurfaceScene scene;
        scene.addCurves(hair);
        scene.commit();
        auto tracer = scene.makeSurfaceTracer();
        for (double distance : {10.0, 1e3, 1e5, 1e6}) {
            Ray rays[SurfaceHitTracer::PACKET_SIZE];
            for (int k = 0; k < SurfaceHitTracer::PACKET_SIZE; ++k) {
                rays[k] = downFrom(-0.009 + 0.0012 * k, distance, 0.1 + 0.05 * k); // across the strand
            }
            std::vector<SurfaceHit> hits[SurfaceHitTracer::PACKET_SIZE];
            tracer->trace(rays, SurfaceHitTracer::PACKET_SIZE, hits);
            for (int k = 0; k < SurfaceHitTracer::PACKET_SIZE; ++k) {
                INFO("basis " << int(basis) << ", distance " << distance << ", ray " << k);
                REQUIRE(hits[k].size() == 1);
                CHECK(hits[k][0].z == near(distance + 0.03125, 0.011 + 2 * floatUlp(distance)));
            }
        }
    }
}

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

// One object of the brute-force reference: its vertices, triangles and how many triangles use
// each edge (an edge used once is on the object's boundary).
struct RefObject
{
    std::vector<float> positions;
    std::vector<std::array<std::uint32_t, 3>> triangles;
    float opacity = 1.0f;
    std::map<std::pair<std::uint32_t, std::uint32_t>, int> edgeUses;

    Vec3 vertex(std::uint32_t i) const { return Vec3(positions[3 * i], positions[3 * i + 1], positions[3 * i + 2]); }

    bool boundaryEdge(std::uint32_t a, std::uint32_t b) const
    {
        return edgeUses.at({std::min(a, b), std::max(a, b)}) == 1;
    }

    // Share a vertex: by index, or by position (a seam of split vertices).
    bool adjacent(std::size_t s, std::size_t t) const
    {
        for (std::uint32_t a : triangles[s]) {
            for (std::uint32_t b : triangles[t]) {
                if (a == b || (positions[3 * a] == positions[3 * b] && positions[3 * a + 1] == positions[3 * b + 1] &&
                               positions[3 * a + 2] == positions[3 * b + 2])) {
                    return true;
                }
            }
        }
        return false;
    }
};

struct RefHit
{
    double t;
    int object;
    std::size_t triangle;
    float opacity;
    double error; // how far Embree's float t may be from t
};

// The hit of a ray with a closed triangle in double precision (Moller-Trumbore, edges included
// up to rounding); @a nearBoundary is set when the ray passes so close to a boundary edge that
// float traversal may decide either way. Near an edge shared with a neighbour the surface
// goes on, so the ray hits one of the two.
bool intersectReference(const Ray& ray, const RefObject& o, std::size_t triangle, double& t, double& cosine,
                        bool& nearBoundary)
{
    const std::array<std::uint32_t, 3>& v = o.triangles[triangle];
    const Vec3 p0 = o.vertex(v[0]), p1 = o.vertex(v[1]), p2 = o.vertex(v[2]);
    const Vec3 e1 = p1 - p0, e2 = p2 - p0;
    const Vec3 p = cross(ray.direction, e2);
    const double det = dot(e1, p);
    if (std::abs(det) < 1e-12) {
        return false;
    }
    const Vec3 s = ray.origin - p0;
    const double b1 = dot(s, p) / det;
    const Vec3 q = cross(s, e1);
    const double b2 = dot(ray.direction, q) / det;
    const double b0 = 1.0 - b1 - b2;
    const double margin = 1e-4;
    const double b[3] = {b0, b1, b2}; // b[k] is 0 on the edge opposite vertex k
    if (b0 > -margin && b1 > -margin && b2 > -margin) {
        for (int k = 0; k < 3; ++k) {
            if (b[k] < margin && o.boundaryEdge(v[(k + 1) % 3], v[(k + 2) % 3])) {
                nearBoundary = true;
            }
        }
    }
    const double slop = -1e-12; // a ray exactly through a shared edge or vertex hits its faces
    if (b0 < slop || b1 < slop || b2 < slop) {
        return false;
    }
    t = dot(e2, q) / det;
    cosine = std::abs(det) / length(cross(e1, e2)); // |cos| between the ray and the normal
    return t >= ray.tMin && t <= ray.tMax;
}

// Random triangles in [-1.4, 1.4]^3 with their own vertices, some with a near twin (the same
// triangle slid along one edge, in its plane or 1e-5 or 1e-4 above it), and fans of 6
// triangles around a shared vertex (a height field over x-z, so a ray along -y crosses it
// once); returns the centre vertices of the fans.
std::vector<Vec3> addSoupObject(std::mt19937& rng, RefObject& o, TriangleMesh& mesh)
{
    std::uniform_real_distribution<float> pos(-1.0f, 1.0f), small(-0.4f, 0.4f), unit(0.0f, 1.0f);
    auto push = [&](float x, float y, float z) {
        o.positions.insert(o.positions.end(), {x, y, z});
        return static_cast<std::uint32_t>(o.positions.size() / 3 - 1);
    };
    for (int t = 0; t < 60; ++t) {
        const float cx = pos(rng), cy = pos(rng), cz = pos(rng);
        float v[9];
        for (float& c : v) {
            c = small(rng);
        }
        const std::uint32_t a = push(cx + v[0], cy + v[1], cz + v[2]);
        const std::uint32_t b = push(cx + v[3], cy + v[4], cz + v[5]);
        const std::uint32_t c = push(cx + v[6], cy + v[7], cz + v[8]);
        o.triangles.push_back({a, b, c});
        if (t % 4 == 0) {
            const float lift[3] = {0.0f, 1e-5f, 1e-4f};
            const float dy = lift[(t / 4) % 3];
            const Vec3 pa = o.vertex(a), pb = o.vertex(b), slide = 0.1 * (pb - pa);
            std::uint32_t twin[3];
            for (int k = 0; k < 3; ++k) {
                const Vec3 p = o.vertex(o.triangles.back()[k]) + slide;
                twin[k] = push(float(p.x), float(p.y) + dy, float(p.z));
            }
            o.triangles.push_back({twin[0], twin[1], twin[2]});
        }
    }
    std::vector<Vec3> centres;
    for (int f = 0; f < 3; ++f) {
        const float cx = pos(rng), cy = pos(rng), cz = pos(rng);
        const std::uint32_t centre = push(cx, cy, cz);
        centres.push_back(o.vertex(centre));
        std::uint32_t rim[6];
        for (int k = 0; k < 6; ++k) {
            const double angle = (k + 0.4 * unit(rng)) * 3.14159265358979 / 3;
            const double r = 0.2 + 0.2 * unit(rng);
            rim[k] = push(float(cx + r * std::cos(angle)), cy + 0.1f * small(rng), float(cz + r * std::sin(angle)));
        }
        for (int k = 0; k < 6; ++k) {
            o.triangles.push_back({centre, rim[k], rim[(k + 1) % 6]});
        }
    }
    for (const auto& tri : o.triangles) {
        for (int k = 0; k < 3; ++k) {
            const std::uint32_t a = tri[k], b = tri[(k + 1) % 3];
            ++o.edgeUses[{std::min(a, b), std::max(a, b)}];
        }
    }
    mesh.positions = o.positions;
    for (const auto& tri : o.triangles) {
        mesh.triangles.insert(mesh.triangles.end(), tri.begin(), tri.end());
    }
    mesh.opacity = {o.opacity, o.opacity, o.opacity};
    return centres;
}

} // namespace

TEST_CASE("SurfaceScene: random triangle soups give every hit in depth order, as a brute-force reference",
          "[surface][property]")
{
    // Several objects of random triangles that cross each other, near twins of one object
    // (separate surfaces, however close), fans whose shared vertex and spokes Embree reports
    // once per triangle, seen from 3 units away (random directions) and from 1e3, 1e5 and 1e6
    // away (straight down, so that only depth loses precision there), in packets whose hits
    // arrive out of depth order, with and without a cap. The reference intersects every
    // triangle in double precision and merges only what is the same point of one object:
    // hits at one t (to 1e-9) on triangles sharing a vertex. Where two hits are closer than
    // float depths can tell, their order is left open, not their number.
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> pos(-1.0f, 1.0f), unit(0.0f, 1.0f);
    SurfaceScene scene;
    std::vector<RefObject> objects(6);
    std::vector<Vec3> centres;
    for (std::size_t i = 0; i < objects.size(); ++i) {
        objects[i].opacity = 0.05f + 0.5f * unit(rng);
        TriangleMesh mesh;
        mesh.name = "soup " + std::to_string(i);
        for (const Vec3& c : addSoupObject(rng, objects[i], mesh)) {
            centres.push_back(c);
        }
        scene.addMesh(std::move(mesh));
    }
    scene.commit();
    for (double distance : {3.0, 1e3, 1e5, 1e6}) {
        // Depths are floats: Embree's t is good to a few float steps of the largest coordinate
        // it handles (here the ray's origin, `distance` away), divided by the cosine of the
        // angle of incidence. Faces of one object sharing a vertex are merged within 1e-6 of
        // that scale (SurfaceTraceSettings::meshDuplicateTolerance).
        const double step = 8 * floatUlp(distance + 2), window = 2e-6 * (distance + 2);
        for (std::size_t cap : {std::size_t(4096), std::size_t(5)}) {
            SurfaceTraceSettings settings;
            settings.maxHitsPerRay = cap;
            auto tracer = scene.makeSurfaceTracer(settings);
            int compared = 0, total = 0, merged = 0;
            for (int packet = 0; packet < 64; ++packet) {
                Ray rays[SurfaceHitTracer::PACKET_SIZE];
                for (int k = 0; k < SurfaceHitTracer::PACKET_SIZE; ++k) {
                    Ray& r = rays[k];
                    if (k < 3) { // exactly through a fan's shared vertex, or a spoke's middle
                        const std::size_t fan = (packet * 3 + k) % centres.size(); // fan % 3 of object fan / 3
                        const Vec3& c = centres[fan];
                        r.origin = {c.x, c.y + distance, c.z};
                        if (k == 2) {
                            const RefObject& o = objects[fan / 3];
                            const auto& tri = o.triangles[o.triangles.size() - 18 + 6 * (fan % 3) + packet % 6];
                            const Vec3 rim = o.vertex(tri[1]);
                            r.origin = {(c.x + rim.x) / 2, c.y + distance, (c.z + rim.z) / 2};
                        }
                        r.direction = {0, -1, 0};
                    } else {
                        r.origin = {pos(rng), distance, pos(rng)};
                        r.direction = distance > 3.0 ? Vec3(0, -1, 0)
                                                     : normalize(Vec3(0.3 * pos(rng), -1.0, 0.3 * pos(rng)));
                    }
                    r.tMin = 0;
                    r.tMax = distance + 7;
                    r.depthScale = 0.5 + unit(rng);
                }
                std::vector<SurfaceHit> hits[SurfaceHitTracer::PACKET_SIZE];
                tracer->trace(rays, SurfaceHitTracer::PACKET_SIZE, hits);
                for (int k = 0; k < SurfaceHitTracer::PACKET_SIZE; ++k) {
                    ++total;
                    std::vector<RefHit> raw;
                    bool ambiguous = false;
                    for (std::size_t i = 0; i < objects.size(); ++i) {
                        for (std::size_t tri = 0; tri < objects[i].triangles.size(); ++tri) {
                            double t, cosine;
                            if (intersectReference(rays[k], objects[i], tri, t, cosine, ambiguous)) {
                                ambiguous = ambiguous || cosine < 0.05; // grazing: t is poorly defined
                                raw.push_back({t, int(i), tri, objects[i].opacity, step / std::max(cosine, 0.05) + 1e-6});
                            }
                        }
                    }
                    std::sort(raw.begin(), raw.end(), [](const RefHit& a, const RefHit& b) { return a.t < b.t; });
                    // Genuine duplicates: one point (one t) of one object on faces sharing a vertex.
                    // Faces sharing a vertex that the ray crosses at distinct points closer than
                    // float depths can tell (a fold) would be ambiguous; these fans have none.
                    std::vector<RefHit> reference;
                    for (const RefHit& h : raw) {
                        bool duplicate = false;
                        for (auto j = reference.size(); j-- > 0;) {
                            const RefHit& e = reference[j];
                            if (h.t - e.t <= std::max(window, e.error + h.error) && e.object == h.object &&
                                objects[h.object].adjacent(e.triangle, h.triangle)) {
                                if (h.t - e.t <= 1e-9 * std::max(1.0, h.t)) {
                                    duplicate = true;
                                } else {
                                    ambiguous = true;
                                }
                            }
                        }
                        if (!duplicate) {
                            reference.push_back(h);
                        }
                    }
                    const bool hadDuplicates = reference.size() < raw.size();
                    // Under a cap, Embree's duplicate reports count towards it (as many as it
                    // makes, not as many as the reference found), and a tie at the cap is open.
                    ambiguous = ambiguous || (hadDuplicates && cap < 4096);
                    if (reference.size() > cap) {
                        ambiguous = ambiguous ||
                                    reference[cap].t - reference[cap - 1].t <= reference[cap].error + reference[cap - 1].error;
                        reference.resize(cap);
                    }
                    if (ambiguous) {
                        continue;
                    }
                    ++compared;
                    merged += hadDuplicates;
                    INFO("distance " << distance << ", cap " << cap << ", packet " << packet << ", lane " << k);
                    REQUIRE(hits[k].size() == reference.size());
                    // Hits closer than their errors may come in either order: compare each run of
                    // them as a set of opacities.
                    for (std::size_t first = 0; first < reference.size();) {
                        std::size_t last = first + 1;
                        while (last < reference.size() && reference[last].t - reference[last - 1].t <=
                                                               reference[last].error + reference[last - 1].error) {
                            ++last;
                        }
                        std::vector<float> expected, actual;
                        for (std::size_t i = first; i < last; ++i) {
                            CHECK(hits[k][i].z == near(reference[i].t * rays[k].depthScale,
                                                       (reference[i].error + 1e-5) * rays[k].depthScale));
                            expected.push_back(reference[i].opacity);
                            actual.push_back(hits[k][i].opacity[0]);
                        }
                        std::sort(expected.begin(), expected.end());
                        std::sort(actual.begin(), actual.end());
                        CHECK(actual == expected);
                        first = last;
                    }
                }
            }
            INFO("distance " << distance << ", cap " << cap << ": " << compared << " of " << total << " rays compared");
            // Few rays are skipped as ambiguous (about 2%); under the cap also those with
            // duplicates and, far away where float depths are coarse, ties at the cap.
            CHECK(compared > total * (cap > 5 ? 9 : 4) / 10);
            if (cap > 5) {
                CHECK(merged > 64); // the rays aimed at shared vertices and spokes were compared
            }
        }
    }
}

TEST_CASE("SurfaceScene: a folded face in a large scene is two surfaces, however large the scene", "[surface][duplicates]")
{
    // Two triangles sharing the edge x = 0 (at y = 1) and reaching x = 1, one flat, one
    // folded back over it and rising 0.01 there: a ray down at x = 0.5 crosses both, 0.005
    // apart. A
    // ground 1e5 wide elsewhere in the scene makes the scene's coordinate scale 5e4, whose
    // 1e-6 (0.05) would call them one hit; the faces' own reach from the ray (about 10) does
    // not. V behind the fold: 0.5 * 0.5.
    TriangleMesh fold;
    fold.name = "fold";
    fold.positions = {0, 1, -1, 0, 1, 1, 1, 1, 0, 1, 1.01f, 0};
    fold.triangles = {0, 1, 2, 0, 1, 3};
    fold.opacity = HALF;
    SurfaceScene scene;
    scene.addMesh(fold);
    scene.addMesh(makeQuad({0, -5, 0}, {0, 1, 0}, {1e5, 1e5}, Rgb{0.1f, 0.1f, 0.1f}));
    scene.commit();
    const std::vector<SurfaceHit> hits = traceOne(scene, downAt(0.5, 0.1));
    REQUIRE(hits.size() == 3); // both faces of the fold, then the ground
    CHECK(hits[1].z - hits[0].z == Approx(0.005).margin(1e-5));
}

TEST_CASE("SurfaceScene: each curve basis is traced as its own curve: a straight strand ends where its basis puts "
          "the ends",
          "[surface][curves]")
{
    // Control vertices along z (x = 0, y = 3, radius 0.05) that run from z = -2 to 2 in their
    // own basis only (tests/StraightStrands.h).
    for (const auto& [basis, zs] : straightStrandsInEveryBasis()) {
        for (CurveShape shape : {CurveShape::Round, CurveShape::Flat}) {
            INFO(toString(basis) << (shape == CurveShape::Flat ? ", flat" : ", round"));
            CurveSet hair;
            hair.name = "strand";
            hair.shape = shape;
            hair.basis = basis;
            std::vector<float> strand;
            for (const float z : zs) {
                strand.insert(strand.end(), {0.0f, 3.0f, z, 0.05f});
            }
            hair.addStrand(strand);
            SurfaceScene scene;
            scene.addCurves(hair);
            scene.commit();
            for (const double z : {-1.9, -1.0, 0.0, 0.7, 1.9}) {
                CHECK(traceOne(scene, downAt(0.0, z)).size() == 1);
            }
            // Past the ends (beyond a round strand's end cap of one radius).
            CHECK(traceOne(scene, downAt(0.0, 2.12)).empty());
            CHECK(traceOne(scene, downAt(0.0, -2.12)).empty());
        }
    }
    // A Bezier strand shares its segments' ends: 3k + 1 vertices.
    CurveSet bezier;
    bezier.name = "bezier";
    bezier.basis = CurveBasis::Bezier;
    CHECK_THROWS_WITH(bezier.addStrand(std::vector<float>(5 * 4, 0.1f)), Catch::Contains("3k + 1"));
    bezier.addStrand(std::vector<float>(7 * 4, 0.1f));
    CHECK(bezier.segments == std::vector<std::uint32_t>{0, 3});
    CHECK(bezier.segmentStrand == std::vector<std::uint32_t>{0, 0});
}

TEST_CASE("SurfaceScene: subdivision faces trace their limit surface, one hit per crossing", "[surface][subdivision]")
{
    // A flat 4 x 4 grid of unit quads at y = 3 over x in [0, 4], z in [-2, 2]: its limit
    // surface is the plane, and with a pinned boundary it ends exactly at the control mesh's.
    auto grid = [](SubdivisionBoundary boundary) {
        TriangleMesh m;
        m.name = "grid";
        for (int j = 0; j <= 4; ++j) {
            for (int i = 0; i <= 4; ++i) {
                m.positions.insert(m.positions.end(), {float(i), 3.0f, float(j - 2)});
            }
        }
        for (int j = 0; j < 4; ++j) {
            for (int i = 0; i < 4; ++i) {
                const std::uint32_t v = static_cast<std::uint32_t>(j * 5 + i);
                m.subdivision.faceSizes.push_back(4);
                m.subdivision.indices.insert(m.subdivision.indices.end(), {v, v + 1, v + 6, v + 5});
            }
        }
        m.subdivision.boundary = boundary;
        m.opacity = HALF;
        return m;
    };
    SurfaceScene scene;
    scene.addMesh(grid(SubdivisionBoundary::PinBoundary));
    scene.commit();
    // Inside a face, through the edge two faces share, through the vertex four share, and
    // along the tessellation's inner edges (x = 0.5 is one at rate 8): one hit at depth 7.
    for (const auto& [x, z] : std::vector<std::pair<double, double>>{{0.3, 0.3}, {1.0, 0.3}, {1.0, 1.0}, {0.5, 0.25}, {2.0, 0.0}}) {
        INFO("x " << x << ", z " << z);
        const std::vector<SurfaceHit> hits = traceOne(scene, downAt(x, z));
        REQUIRE(hits.size() == 1);
        CHECK(hits[0].z == Approx(7.0).margin(1e-5));
    }
    // The pinned boundary ends at x = 0 and x = 4.
    CHECK(traceOne(scene, downAt(0.01, 0.0)).size() == 1);
    CHECK(traceOne(scene, downAt(-0.01, 0.0)).empty());
    CHECK(traceOne(scene, downAt(3.99, 1.99)).size() == 1);
    // A smooth boundary pulls the surface in from the control mesh's edge.
    SurfaceScene smooth;
    smooth.addMesh(grid(SubdivisionBoundary::Smooth));
    smooth.commit();
    CHECK(traceOne(smooth, downAt(2.0, 0.0)).size() == 1);
    CHECK(traceOne(smooth, downAt(0.01, 1.99)).empty()); // the rounded corner

    // Refusals name the face or index.
    TriangleMesh bad = grid(SubdivisionBoundary::Smooth);
    bad.subdivision.faceSizes[3] = 2;
    SurfaceScene refused;
    CHECK_THROWS_WITH(refused.addMesh(bad), Catch::Contains("subdivision face 3 has 2 vertices"));
    bad = grid(SubdivisionBoundary::Smooth);
    bad.subdivision.indices.back() = 99;
    CHECK_THROWS_WITH(refused.addMesh(bad), Catch::Contains("is vertex 99 but the mesh has 25 vertices"));
    bad = grid(SubdivisionBoundary::Smooth);
    bad.subdivision.vertexCreases = {0};
    CHECK_THROWS_WITH(refused.addMesh(bad), Catch::Contains("give one weight each"));
    bad = grid(SubdivisionBoundary::Smooth);
    bad.subdivision.indices[2] = bad.subdivision.indices[0]; // face 0: v, v + 1, v, v + 5
    CHECK_THROWS_WITH(refused.addMesh(bad), Catch::Contains("subdivision face 0 goes through vertex 0 twice"));
    bad = grid(SubdivisionBoundary::Smooth);
    bad.subdivision.edgeCreases = {3, 3};
    bad.subdivision.edgeCreaseWeights = {1};
    CHECK_THROWS_WITH(refused.addMesh(bad), Catch::Contains("creased edge 0 runs from vertex 3 to itself"));
}

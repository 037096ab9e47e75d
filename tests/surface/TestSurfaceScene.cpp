#include "core/Error.h"
#include "surface/Shapes.h"
#include "surface/SurfaceScene.h"

#include <catch2/catch.hpp>

#include <cmath>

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

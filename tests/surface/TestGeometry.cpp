// Geometry.h (CurveSet::addStrand, transforms, validate, bounds) and Shapes.h.

#include "core/Error.h"
#include "core/Math.h"
#include "surface/Geometry.h"
#include "surface/Shapes.h"

#include "SurfaceTestUtil.h"

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <map>
#include <string>
#include <utility>

using namespace dsm;
using dsm::test::throwsWith;

namespace {

Vec3 vertex(const TriangleMesh& m, std::uint32_t i) { return {m.positions[3 * i], m.positions[3 * i + 1], m.positions[3 * i + 2]}; }


/// Signed volume of a closed triangle mesh (divergence theorem); > 0 when wound outward.
double signedVolume(const TriangleMesh& m)
{
    double v = 0.0;
    for (std::size_t f = 0; f < m.triangles.size(); f += 3) {
        const Vec3 a = vertex(m, m.triangles[f]), b = vertex(m, m.triangles[f + 1]), c = vertex(m, m.triangles[f + 2]);
        v += dot(a, cross(b, c)) / 6.0;
    }
    return v;
}

/// Each directed edge appears once and its reverse once: closed, consistently wound, manifold.
bool closedAndConsistent(const TriangleMesh& m)
{
    std::map<std::pair<std::uint32_t, std::uint32_t>, int> edges;
    for (std::size_t f = 0; f < m.triangles.size(); f += 3) {
        for (int k = 0; k < 3; ++k) {
            ++edges[{m.triangles[f + k], m.triangles[f + (k + 1) % 3]}];
        }
    }
    for (const auto& e : edges) {
        const auto rev = edges.find({e.first.second, e.first.first});
        if (e.second != 1 || rev == edges.end() || rev->second != 1) {
            return false;
        }
    }
    return true;
}

Vec3 bsplinePoint(const CurveSet& c, std::size_t segment, double t)
{
    const double s = 1.0 - t;
    const double w[4] = {s * s * s / 6.0, (3 * t * t * t - 6 * t * t + 4) / 6.0, (-3 * t * t * t + 3 * t * t + 3 * t + 1) / 6.0,
                         t * t * t / 6.0};
    Vec3 p;
    for (int k = 0; k < 4; ++k) {
        const std::size_t v = c.segments[segment] + std::size_t(k);
        p = p + Vec3(c.vertices[4 * v], c.vertices[4 * v + 1], c.vertices[4 * v + 2]) * w[k];
    }
    return p;
}

} // namespace

TEST_CASE("CurveSet::addStrand makes segments and strand indices", "[surface][geometry]")
{
    CurveSet c;
    c.name = "test hair";
    // A linear strand of 3 vertices has 2 segments starting at vertices 0 and 1.
    c.addStrand({0, 0, 0, 0.1f, 0, 1, 0, 0.1f, 0, 2, 0, 0.1f});
    c.addStrand({1, 0, 0, 0.1f, 1, 1, 0, 0.1f});
    CHECK(c.vertexCount() == 5);
    CHECK(c.segments == std::vector<std::uint32_t>{0, 1, 3});
    CHECK(c.segmentStrand == std::vector<std::uint32_t>{0, 0, 1});
    CHECK(c.strandCount() == 2);
    CHECK(c.strandOpacity.empty()); // all opaque: no array needed
    // A translucent strand materialises strandOpacity, earlier strands at 1.
    c.addStrand({2, 0, 0, 0.1f, 2, 1, 0, 0.1f}, 0.25f);
    CHECK(c.strandOpacity == std::vector<float>{1.0f, 1.0f, 0.25f});
    c.addStrand({3, 0, 0, 0.1f, 3, 1, 0, 0.1f});
    CHECK(c.strandOpacity.size() == 4);
    CHECK_NOTHROW(validate(c));

    CHECK_THROWS_AS(c.addStrand({0, 0, 0, 1}), ValueError);           // one vertex: no segment
    CHECK_THROWS_AS(c.addStrand({0, 0, 0, 1, 0, 1, 0}), ValueError);   // not x y z r groups

    // A B-spline strand of n vertices has n - 3 segments.
    CurveSet b;
    b.basis = CurveBasis::BSpline;
    b.addStrand(std::vector<float>(4 * 6, 0.0f));
    CHECK(b.segments == std::vector<std::uint32_t>{0, 1, 2});
    CHECK_THROWS_AS(b.addStrand(std::vector<float>(4 * 3, 0.0f)), ValueError);
    CHECK_NOTHROW(validate(b));
}

TEST_CASE("transforms move meshes and scale curve radii by the cube root of |det|", "[surface][geometry]")
{
    TriangleMesh m = makeBox({0, 0, 0}, {1, 2, 3});
    transformMesh(m, Matrix4::translate({10, 0, -1}) * Matrix4::scale({2, 2, 2}));
    Vec3 lo, hi;
    bounds(m, lo, hi);
    // scale first, then translate: [0,1]x[0,2]x[0,3] -> [10,12]x[0,4]x[-1,5]
    CHECK(lo == Vec3(10, 0, -1));
    CHECK(hi == Vec3(12, 4, 5));

    CurveSet c;
    c.addStrand({0, 0, 0, 0.5f, 0, 0, 1, 0.25f});
    transformCurves(c, Matrix4::scale({2, 2, 2}));
    CHECK(c.vertices[3] == Approx(1.0));
    CHECK(c.vertices[7] == Approx(0.5));
    CHECK(c.vertices[6] == Approx(2.0));
    // A non-uniform scale (1, 8, 1) has det 8: radii double.
    transformCurves(c, Matrix4::scale({1, 8, 1}));
    CHECK(c.vertices[3] == Approx(2.0));
    // Rotations keep radii.
    transformCurves(c, Matrix4::rotate(37, {1, 2, 3}));
    CHECK(c.vertices[3] == Approx(2.0));

    Matrix4 bad;
    bad.m[0][0] = std::numeric_limits<double>::quiet_NaN();
    CHECK_THROWS_AS(transformMesh(m, bad), ValueError);
}

TEST_CASE("validate names the object and the first problem", "[surface][geometry]")
{
    TriangleMesh m;
    m.name = "bunny.ply";
    m.positions = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    m.triangles = {0, 1, 2};
    CHECK_NOTHROW(validate(m));

    TriangleMesh bad = m;
    bad.triangles = {0, 1, 2, 0, 2, 40000};
    CHECK(throwsWith<SceneError>([&] { validate(bad); }, "bunny.ply: triangle 1 uses vertex 40000 but the mesh has 3 vertices"));
    bad = m;
    bad.quads = {0, 1, 2, 3};
    CHECK(throwsWith<SceneError>([&] { validate(bad); }, "quad 0 uses vertex 3"));
    bad = m;
    bad.positions[4] = std::numeric_limits<float>::quiet_NaN();
    CHECK(throwsWith<SceneError>([&] { validate(bad); }, "bunny.ply: vertex 1"));
    bad = m;
    bad.positions.push_back(1);
    CHECK(throwsWith<SceneError>([&] { validate(bad); }, "not a multiple of 3"));
    bad = m;
    bad.opacity[1] = 1.5f;
    CHECK(throwsWith<SceneError>([&] { validate(bad); }, "opacity channel 1 is 1.5"));
    bad = m;
    bad.vertexOpacity = {1, 1};
    CHECK(throwsWith<SceneError>([&] { validate(bad); }, "vertex opacity has 2 values"));
    bad.vertexOpacity = {1, -0.5f, 1};
    CHECK(throwsWith<SceneError>([&] { validate(bad); }, "vertex opacity of vertex 1 is -0.5"));

    CurveSet c;
    c.name = "fur";
    c.addStrand({0, 0, 0, 0.1f, 0, 1, 0, 0.1f, 0, 2, 0, 0.1f});
    CHECK_NOTHROW(validate(c));
    CurveSet cb = c;
    cb.vertices[3] = -0.1f;
    CHECK(throwsWith<SceneError>([&] { validate(cb); }, "fur: control vertex 0 has radius -0.1"));
    cb = c;
    cb.segments[1] = 2; // linear segment 2..3 with 3 vertices
    CHECK(throwsWith<SceneError>([&] { validate(cb); }, "segment 1 uses control vertices 2..3 but the set has 3"));
    cb = c;
    cb.basis = CurveBasis::BSpline; // 3 vertices cannot hold a B-spline segment
    CHECK(throwsWith<SceneError>([&] { validate(cb); }, "segment 0 uses control vertices 0..3"));
    cb = c;
    cb.segmentStrand.pop_back();
    CHECK(throwsWith<SceneError>([&] { validate(cb); }, "2 segments but 1 strand indices"));
    cb = c;
    cb.segmentStrand = {0, 2};
    CHECK(throwsWith<SceneError>([&] { validate(cb); }, "segment 1 belongs to strand 2"));
    cb = c;
    cb.segmentStrand = {1, 1};
    CHECK(throwsWith<SceneError>([&] { validate(cb); }, "segment 0 belongs to strand 1"));
    cb = c;
    cb.strandOpacity = {0.5f, 0.5f};
    CHECK(throwsWith<SceneError>([&] { validate(cb); }, "strand opacity has 2 values but there are 1 strands"));
    cb = c;
    cb.vertexOpacity = {1, 1, std::numeric_limits<float>::quiet_NaN()};
    CHECK(throwsWith<SceneError>([&] { validate(cb); }, "vertex opacity of control vertex 2"));

    TriangleMesh unnamed = bad;
    unnamed.name.clear();
    CHECK(throwsWith<SceneError>([&] { validate(unnamed); }, "unnamed mesh"));
}

TEST_CASE("bounds are empty for no vertices and include curve radii", "[surface][geometry]")
{
    Vec3 lo, hi;
    bounds(TriangleMesh(), lo, hi);
    CHECK(lo.x > hi.x);
    bounds(CurveSet(), lo, hi);
    CHECK(lo.y > hi.y);

    CurveSet c;
    c.addStrand({0, 0, 0, 0.5f, 2, 0, 0, 0.25f});
    bounds(c, lo, hi);
    CHECK(lo == Vec3(-0.5, -0.5, -0.5));
    CHECK(hi == Vec3(2.25, 0.5, 0.5));

    // A Hermite segment bulges past its two control vertices: from (0,0,0) to (1,0,0) with
    // tangents (0, 6, 0) and (0, -6, 0) it reaches y = 6 (t - t^2) = 1.5 at t = 0.5. Every
    // point of it, sampled from the Hermite basis functions, lies inside the bounds.
    CurveSet h;
    h.basis = CurveBasis::Hermite;
    h.vertices = {0, 0, 0, 0.1f, 1, 0, 0, 0.1f};
    h.tangents = {0, 6, 0, 0, 0, -6, 0, 0};
    h.segments = {0};
    h.segmentStrand = {0};
    validate(h);
    bounds(h, lo, hi);
    for (int k = 0; k <= 100; ++k) {
        const double t = k / 100.0;
        const double h10 = t * t * t - 2 * t * t + t, h11 = t * t * t - t * t, h01 = -2 * t * t * t + 3 * t * t;
        const double x = h01, y = 6 * h10 - 6 * h11;
        CHECK(x - 0.1 >= lo.x - 1e-9);
        CHECK(x + 0.1 <= hi.x + 1e-9);
        CHECK(y + 0.1 <= hi.y + 1e-9);
        CHECK(y - 0.1 >= lo.y - 1e-9);
    }
    CHECK(hi.y >= 1.6 - 1e-6);
}

TEST_CASE("makeQuad: basis, extents and winding", "[surface][shapes]")
{
    // Facing +z, size[0] runs along x and size[1] along y.
    TriangleMesh q = makeQuad({1, 2, 3}, {0, 0, 5}, {4, 2}, {0.5f, 0.5f, 0.5f});
    CHECK(q.quads.size() == 4);
    CHECK(q.triangles.empty());
    CHECK(q.opacity[0] == 0.5f);
    Vec3 lo, hi;
    bounds(q, lo, hi);
    CHECK(lo == Vec3(-1, 1, 3));
    CHECK(hi == Vec3(3, 3, 3));

    const Vec3 normals[] = {{0, 0, 1}, {0, 0, -1}, {0, 1, 0}, {0, -1, 0}, {1, 0, 0}, {-1, 0, 0}, {1, 2, 3}, {-0.3, 0.1, -2}};
    for (const Vec3& n : normals) {
        Vec3 u, v;
        quadBasis(n, u, v);
        // (u, v, n) is right-handed and orthonormal.
        CHECK(length(u) == Approx(1.0));
        CHECK(length(v) == Approx(1.0));
        CHECK(dot(u, v) == Approx(0.0).margin(1e-12));
        CHECK(dot(cross(u, v), normalize(n)) == Approx(1.0));
        // The quad's geometric normal (p1 - p0) x (p2 - p0) points along n, with area size0 size1.
        const TriangleMesh m = makeQuad({0, 0, 0}, n, {3, 2});
        const Vec3 p0 = vertex(m, m.quads[0]), p1 = vertex(m, m.quads[1]), p2 = vertex(m, m.quads[2]);
        const Vec3 g = cross(p1 - p0, p2 - p0);
        CHECK(dot(g, normalize(n)) == Approx(6.0).epsilon(1e-6));
        CHECK(length(p1 - p0) == Approx(3.0).epsilon(1e-6)); // size[0] along u
    }
    // Facing +y (a floor): u = x, v = -z.
    Vec3 u, v;
    quadBasis({0, 1, 0}, u, v);
    CHECK(u == Vec3(1, 0, 0));
    CHECK(v.z == Approx(-1.0));
    quadBasis({1, 0, 0}, u, v);
    CHECK(u == Vec3(0, 1, 0));
    CHECK(v.z == Approx(1.0));

    CHECK_THROWS_AS(makeQuad({0, 0, 0}, {0, 0, 0}, {1, 1}), ValueError);
    CHECK_THROWS_AS(makeQuad({0, 0, 0}, {0, 0, 1}, {0, 1}), ValueError);
}

TEST_CASE("makeBox: 12 outward triangles enclosing the box volume", "[surface][shapes]")
{
    const TriangleMesh b = makeBox({-1, 0, 2}, {1, 3, 2.5});
    CHECK(b.vertexCount() == 8);
    CHECK(b.triangles.size() == 36);
    CHECK(closedAndConsistent(b));
    // Outward winding gives a positive signed volume equal to the box's: 2 * 3 * 0.5.
    CHECK(signedVolume(b) == Approx(3.0));
    // Each face's normal points away from the centre.
    const Vec3 centre(0, 1.5, 2.25);
    for (std::size_t f = 0; f < b.triangles.size(); f += 3) {
        const Vec3 a = vertex(b, b.triangles[f]), p = vertex(b, b.triangles[f + 1]), c = vertex(b, b.triangles[f + 2]);
        CHECK(dot(cross(p - a, c - a), (a + p + c) / 3.0 - centre) > 0.0);
    }
    CHECK_THROWS_AS(makeBox({0, 0, 0}, {1, 0, 1}), ValueError);
}

TEST_CASE("makeSphere: closed outward icosphere on the sphere", "[surface][shapes]")
{
    for (int s = 0; s <= 3; ++s) {
        const TriangleMesh m = makeSphere({1, -2, 0.5}, 2.0, s);
        // 20 * 4^s faces; by Euler (V - E + F = 2, E = 3F/2) V = F/2 + 2.
        const std::size_t faces = 20u << (2 * s);
        CHECK(m.triangles.size() == 3 * faces);
        CHECK(m.vertexCount() == faces / 2 + 2);
        CHECK(closedAndConsistent(m));
        for (std::uint32_t i = 0; i < m.vertexCount(); ++i) {
            CHECK(length(vertex(m, i) - Vec3(1, -2, 0.5)) == Approx(2.0).epsilon(1e-6));
        }
        CHECK(signedVolume(m) > 0.0);
    }
    // A fine icosphere's volume approaches 4/3 pi r^3 from below.
    const double v = signedVolume(makeSphere({0, 0, 0}, 1.0, 5));
    const double exact = 4.0 / 3.0 * 3.14159265358979323846;
    CHECK(v < exact);
    CHECK(v == Approx(exact).epsilon(2e-3));
    CHECK_THROWS_AS(makeSphere({0, 0, 0}, 1.0, 9), ValueError);
    CHECK_THROWS_AS(makeSphere({0, 0, 0}, -1.0, 1), ValueError);
}

TEST_CASE("makeProceduralHair: counts, roots, determinism", "[surface][shapes]")
{
    ProceduralHairDesc d;
    d.center = {0, 0, 1};
    d.normal = {0, 0, 1};
    d.size = {2, 1};
    d.strandCount = 200;
    d.segmentsPerStrand = 5;
    d.length = 0.5;
    d.lengthJitter = 0.5;
    d.directionJitter = 0.3;
    d.opacityJitter = 0.5;
    d.seed = 42;
    const CurveSet a = makeProceduralHair(d);
    CHECK(a.vertexCount() == 200 * 6);
    CHECK(a.segmentCount() == 200 * 5);
    CHECK(a.strandCount() == 200);
    CHECK(a.strandOpacity.size() == 200);
    for (float o : a.strandOpacity) {
        CHECK(o > 0.5f);
        CHECK(o <= 1.0f);
    }
    // Roots lie on the rectangle; tips within length of their root; radius tapers.
    for (std::size_t s = 0; s < 200; ++s) {
        const float* root = &a.vertices[4 * 6 * s];
        CHECK(std::abs(root[0]) <= 1.0f);
        CHECK(std::abs(root[1]) <= 0.5f);
        CHECK(root[2] == Approx(1.0));
        CHECK(root[3] == Approx(0.01));
        const float* tip = root + 4 * 5;
        const double len = length(Vec3(tip[0] - root[0], tip[1] - root[1], tip[2] - root[2]));
        CHECK(len <= 0.5 + 1e-6);
        CHECK(len >= 0.25 - 1e-6);
        CHECK(tip[2] > root[2]); // tilted by at most 0.3 rad from +z
        CHECK(tip[3] == Approx(0.005));
    }

    // Same description, same set, bit for bit; another seed, another set.
    const CurveSet b = makeProceduralHair(d);
    CHECK(a.vertices == b.vertices);
    CHECK(a.segments == b.segments);
    CHECK(a.strandOpacity == b.strandOpacity);
    d.seed = 43;
    CHECK(makeProceduralHair(d).vertices != a.vertices);

    // B-spline strands start at the root and end at the tip thanks to the mirrored end vertices.
    d.basis = CurveBasis::BSpline;
    d.opacityJitter = 0.0;
    d.bend = {0, -0.2, 0};
    d.lengthJitter = 0.0;
    d.directionJitter = 0.0;
    const CurveSet c = makeProceduralHair(d);
    CHECK(c.vertexCount() == 200 * 8);
    CHECK(c.segmentCount() == 200 * 5);
    CHECK(c.strandOpacity.empty());
    const Vec3 start = bsplinePoint(c, 0, 0.0);
    CHECK(start.z == Approx(1.0));
    const Vec3 end = bsplinePoint(c, 4, 1.0);
    CHECK(end.z == Approx(1.5));
    CHECK(end.y - start.y == Approx(-0.2));

    // A sphere emitter: roots on the sphere, strands grow outward.
    ProceduralHairDesc s;
    s.emitter = ProceduralHairDesc::Emitter::Sphere;
    s.center = {1, 1, 1};
    s.sphereRadius = 2.0;
    s.capAngleDegrees = 30.0;
    s.normal = {0, 1, 0};
    s.strandCount = 100;
    s.segmentsPerStrand = 2;
    s.shape = CurveShape::Round;
    const CurveSet f = makeProceduralHair(s);
    CHECK(f.shape == CurveShape::Round);
    for (std::size_t k = 0; k < 100; ++k) {
        const float* root = &f.vertices[4 * 3 * k];
        const Vec3 r = Vec3(root[0], root[1], root[2]) - s.center;
        CHECK(length(r) == Approx(2.0));
        CHECK(r.y / 2.0 >= std::cos(30.0 * 3.14159265358979323846 / 180.0) - 1e-6); // inside the cap
        const float* tip = root + 8;
        CHECK(length(Vec3(tip[0], tip[1], tip[2]) - s.center) == Approx(3.0));
    }

    ProceduralHairDesc bad;
    bad.strandCount = 0;
    CHECK_THROWS_AS(makeProceduralHair(bad), ValueError);
    bad = ProceduralHairDesc();
    bad.opacityJitter = 2.0;
    CHECK_THROWS_AS(makeProceduralHair(bad), ValueError);
}

// Loaders on real files from ../shared/data and Debian's embree-tools (ctest label realdata):
// a user's checkout does not have them, so these tests skip with a warning when they are absent.

#include "core/Error.h"
#include "core/Math.h"
#include "surface/CurveLoader.h"
#include "surface/EmbreeXmlReader.h"
#include "surface/Geometry.h"
#include "surface/MeshLoader.h"

#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <vector>
#include <string>

using namespace dsm;

namespace {

bool exists(const std::string& path)
{
    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (f) {
        std::fclose(f);
    }
    return f != nullptr;
}

} // namespace

TEST_CASE("realdata: tinyply bunny and icosahedron PLY", "[surface][loaders][realdata]")
{
    const std::string bunny = std::string(DSM_SHARED_DATA_DIR) + "/tinyply_bunny.ply";
    const std::string ico = std::string(DSM_SHARED_DATA_DIR) + "/tinyply_icosahedron.ply";
    if (!exists(bunny) || !exists(ico)) {
        WARN("skipped: " << bunny << " or " << ico << " is missing");
        return;
    }
    // The file has 35,947 vertices and 69,451 triangles, but 1,113 of its vertices are used by
    // no face (counted independently with a script), and assimp's PLY importer keeps only the
    // vertices that faces use: 34,834, all at distinct positions, so joining merges none.
    const TriangleMesh b = loadMesh(bunny);
    CHECK(b.vertexCount() == 35947 - 1113);
    CHECK(b.triangles.size() / 3 == 69451);
    CHECK(b.vertexOpacity.empty());
    Vec3 lo, hi;
    bounds(b, lo, hi);
    // The Stanford bunny is about 0.16 units wide, with its base near y = 0.03.
    CHECK(hi.x - lo.x == Approx(0.155).epsilon(0.05));
    CHECK(lo.y == Approx(0.033).epsilon(0.05));

    // Scaled by 10 and moved up by 1: bounds follow exactly.
    const TriangleMesh s = loadMesh(bunny, Matrix4::translate({0, 1, 0}) * Matrix4::scale({10, 10, 10}));
    Vec3 slo, shi;
    bounds(s, slo, shi);
    CHECK(slo.y == Approx(10 * lo.y + 1).epsilon(1e-6));
    CHECK(shi.x == Approx(10 * hi.x).epsilon(1e-6));

    const TriangleMesh i = loadMesh(ico);
    CHECK(i.vertexCount() == 12);
    CHECK(i.triangles.size() / 3 == 20);
}

TEST_CASE("realdata: the native PLY reader agrees with assimp on the tinyply meshes", "[surface][loaders][realdata]")
{
    for (const char* name : {"tinyply_bunny.ply", "tinyply_icosahedron.ply"}) {
        const std::string path = std::string(DSM_SHARED_DATA_DIR) + "/" + name;
        if (!exists(path)) {
            WARN("skipped: " << path << " is missing");
            continue;
        }
        INFO(path);
        const TriangleMesh native = loadMesh(path); // .ply: readPly()
        const TriangleMesh assimp = loadMeshWithAssimp(path);
        // Both keep only the vertices faces use; the files repeat no position, so assimp's
        // joining merges none and the counts agree.
        CHECK(native.vertexCount() == assimp.vertexCount());
        CHECK(native.triangles.size() == assimp.triangles.size());
        CHECK(native.vertexOpacity.size() == assimp.vertexOpacity.size());
        Vec3 lo, hi, alo, ahi;
        bounds(native, lo, hi);
        bounds(assimp, alo, ahi);
        CHECK(lo == alo);
        CHECK(hi == ahi);
        // The same triangles, corner for corner, in whatever vertex order. Not bit for bit:
        // assimp's fast_atof is not correctly rounded, and 26 of the bunny's 104,502 coordinates
        // (all below 1e-4) come out one float apart from the correctly rounded from_chars value.
        auto corners = [](const TriangleMesh& m) {
            std::vector<std::array<float, 9>> tris;
            for (std::size_t t = 0; t < m.triangles.size(); t += 3) {
                std::array<float, 9> tri{};
                for (std::size_t k = 0; k < 9; ++k) {
                    tri[k] = m.positions[3 * m.triangles[t + k / 3] + k % 3];
                }
                tris.push_back(tri);
            }
            std::sort(tris.begin(), tris.end());
            return tris;
        };
        const auto cn = corners(native), ca = corners(assimp);
        REQUIRE(cn.size() == ca.size());
        std::size_t apart = 0, farther = 0;
        for (std::size_t t = 0; t < cn.size(); ++t) {
            for (std::size_t k = 0; k < 9; ++k) {
                const float a = cn[t][k], b = ca[t][k];
                apart += a != b;
                farther += a != b && std::nextafter(a, b) != b;
            }
        }
        INFO(apart << " of " << 9 * cn.size() << " corner coordinates are one float apart");
        CHECK(farther == 0);
        CHECK(apart <= 9 * cn.size() / 1000);
    }
}

TEST_CASE("realdata: Embree's furBall_A.xml with its gzipped .bin", "[surface][loaders][realdata]")
{
    const std::string xml = "/usr/share/doc/embree3/models/furBall_A.xml";
    if (!exists(xml)) {
        WARN("skipped: " << xml << " is missing (install Debian's embree-tools)");
        return;
    }
    const CurveSet fur = loadCurves(xml);
    CHECK(fur.shape == CurveShape::Round);
    CHECK(fur.basis == CurveBasis::Linear);
    CHECK(fur.segmentCount() == 455505);
    CHECK(fur.vertexCount() == 485872);
    // Each strand of n segments has n + 1 vertices, and the strands use every vertex:
    // 485872 - 455505 = 30367 strands.
    CHECK(fur.strandCount() == 30367);
    CHECK(fur.segments.front() == 0);
    CHECK(fur.segments.back() == 485870);
    float minRadius = 1e30f, maxRadius = 0.0f;
    for (std::size_t v = 0; v < fur.vertexCount(); ++v) {
        minRadius = std::min(minRadius, fur.vertices[4 * v + 3]);
        maxRadius = std::max(maxRadius, fur.vertices[4 * v + 3]);
    }
    CHECK(minRadius >= 0.0f);
    CHECK(maxRadius > 0.0f);
    Vec3 lo, hi;
    bounds(fur, lo, hi);
    CHECK(lo.x < hi.x);
    INFO("furBall bounds " << lo << " .. " << hi << ", radii " << minRadius << " .. " << maxRadius);
    CHECK(hi.y - lo.y > 0.0);
}

TEST_CASE("realdata: Embree's Bezier, B-spline, Catmull-Rom and Hermite curve models load as their own bases",
          "[surface][loaders][realdata]")
{
    const std::string models = "/usr/share/doc/embree3/models/";
    if (!exists(models + "hair0.xml")) {
        WARN("skipped: " << models << " is missing (install Debian's embree-tools)");
        return;
    }
    struct Expected
    {
        std::string file;
        std::vector<std::pair<CurveShape, CurveBasis>> sets;
    };
    const std::vector<Expected> cases = {
        {"hair0.xml", {{CurveShape::Flat, CurveBasis::Bezier}, {CurveShape::Flat, CurveBasis::BSpline}}},
        {"hair1.xml", {{CurveShape::Flat, CurveBasis::Bezier}}},
        {"curve0.xml", {{CurveShape::Round, CurveBasis::Bezier}, {CurveShape::Round, CurveBasis::BSpline}}},
        {"curve_round.xml", {{CurveShape::Round, CurveBasis::Bezier}}},
        {"curve_flat.xml", {{CurveShape::Flat, CurveBasis::Bezier}}},
    };
    for (const Expected& e : cases) {
        INFO(e.file);
        const std::vector<CurveSet> sets = loadEmbreeXmlCurveSets(models + e.file);
        REQUIRE(sets.size() == e.sets.size());
        for (std::size_t k = 0; k < sets.size(); ++k) {
            std::vector<std::pair<CurveShape, CurveBasis>> found;
            for (const CurveSet& s : sets) {
                found.emplace_back(s.shape, s.basis);
            }
            CHECK(std::find(found.begin(), found.end(), e.sets[k]) != found.end());
            CHECK(sets[k].segmentCount() > 0);
        }
    }
    // Normal-oriented ribbons and Hermite curves, with their normals, tangents and normal
    // derivatives, one per control vertex.
    const std::vector<CurveSet> geometry = loadEmbreeXmlCurveSets(models + "curve_geometry.xml");
    REQUIRE(geometry.size() == 3); // flat, round and normal-oriented Catmull-Rom
    CHECK(geometry[2].shape == CurveShape::NormalOriented);
    CHECK(geometry[2].basis == CurveBasis::CatmullRom);
    CHECK(geometry[2].normals.size() == 3 * geometry[2].vertexCount());
    const std::vector<CurveSet> hermite = loadEmbreeXmlCurveSets(models + "oriented_hermite_curve_twisted.xml");
    REQUIRE(hermite.size() == 1);
    CHECK(hermite[0].basis == CurveBasis::Hermite);
    CHECK(hermite[0].vertexCount() == 11);
    CHECK(hermite[0].tangents.size() == 4 * 11);
    CHECK(hermite[0].normalDerivatives.size() == 3 * 11);
    CHECK(hermite[0].segmentCount() == 10);
    CHECK(hermite[0].strandCount() == 1); // each segment starts one vertex after the last
}

TEST_CASE("realdata: Embree's cornell_box.xml as a mesh: its triangles from the binary file", "[surface][loaders][realdata]")
{
    const std::string xml = "/usr/share/doc/embree3/models/cornell_box.xml";
    if (!exists(xml)) {
        WARN("skipped: " << xml << " is missing (install Debian's embree-tools)");
        return;
    }
    // The file's own attributes: 8 TriangleMesh elements of 68 positions and 34 triangles in all.
    const TriangleMesh box = loadMesh(xml);
    CHECK(box.vertexCount() == 68);
    CHECK(box.triangles.size() == 3 * 34);
    CHECK(box.quads.empty());
    Vec3 lo, hi;
    bounds(box, lo, hi);
    INFO("bounds " << lo << " .. " << hi);
    CHECK(hi.x - lo.x == Approx(556).margin(1)); // the Cornell box is 556 units across
    CHECK(hi.y - lo.y == Approx(549).margin(1));
}

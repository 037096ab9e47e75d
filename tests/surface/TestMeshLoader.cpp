// MeshLoader.h on small files the tests write themselves.

#include "core/Error.h"
#include "core/Math.h"
#include "surface/Geometry.h"
#include "surface/MeshLoader.h"

#include "SurfaceTestUtil.h"

#include <catch2/catch.hpp>

#include <cstdint>
#include <string>
#include <vector>

using namespace dsm;
using dsm::test::throwsWith;
using dsm::test::TempFiles;
using dsm::test::tmpPath;
using dsm::test::writeFile;
using dsm::test::failsCleanly;

namespace {

Vec3 meshVertex(const TriangleMesh& m, std::size_t i)
{
    return {m.positions[3 * i], m.positions[3 * i + 1], m.positions[3 * i + 2]};
}

/// The index of the vertex at @a p, or npos.
std::size_t findVertex(const TriangleMesh& m, const Vec3& p)
{
    for (std::size_t i = 0; i < m.vertexCount(); ++i) {
        if (meshVertex(m, i) == p) {
            return i;
        }
    }
    return std::string::npos;
}

} // namespace

TEST_CASE("loadMesh: an OBJ with a quad and a triangle in two objects", "[surface][loaders]")
{
    TempFiles files;
    const std::string path = files.add("quad_tri.obj");
    writeFile(path, "# a unit quad facing +z and a triangle\n"
                    "o quad\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n"
                    "o tri\nv 2 0 0\nv 3 0 0\nv 2 1 1\nf 5 6 7\n");
    const TriangleMesh m = loadMesh(path);
    CHECK(m.name == path);
    CHECK(m.triangles.size() == 9); // the quad triangulated into 2, plus 1
    CHECK(m.vertexCount() == 7);
    CHECK(m.quads.empty());
    CHECK(m.vertexOpacity.empty());
    // Triangulation keeps the winding: the quad's triangles face +z.
    int facingZ = 0;
    for (std::size_t f = 0; f < m.triangles.size(); f += 3) {
        const Vec3 a = meshVertex(m, m.triangles[f]), b = meshVertex(m, m.triangles[f + 1]),
                   c = meshVertex(m, m.triangles[f + 2]);
        const Vec3 n = cross(b - a, c - a);
        facingZ += a.z == 0 && b.z == 0 && c.z == 0 && n.z > 0 ? 1 : 0;
    }
    CHECK(facingZ == 2);

    // Scaled by 2 then moved by (0, 0, 5): bounds [0, 3]x[0, 1]x[0, 1] -> [0, 6]x[0, 2]x[5, 7].
    const TriangleMesh t = loadMesh(path, Matrix4::translate({0, 0, 5}) * Matrix4::scale({2, 2, 2}));
    Vec3 lo, hi;
    bounds(t, lo, hi);
    CHECK(lo == Vec3(0, 0, 5));
    CHECK(hi == Vec3(6, 2, 7));
}

TEST_CASE("loadMesh: ASCII PLY with and without per-vertex alpha", "[surface][loaders]")
{
    TempFiles files;
    const std::string header = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                               "property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n"
                               "property uchar alpha\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
    const std::string translucent = files.add("alpha.ply");
    writeFile(translucent, header + "0 0 0 255 0 0 255\n1 0 0 0 255 0 51\n0 1 0 0 0 255 0\n3 0 1 2\n");
    const TriangleMesh m = loadMesh(translucent);
    CHECK(m.vertexCount() == 3);
    CHECK(m.triangles.size() == 3);
    REQUIRE(m.vertexOpacity.size() == 3);
    // alpha 255 -> 1, 51 -> 0.2, 0 -> 0 (assimp normalises uchar colours by 255)
    CHECK(m.vertexOpacity[findVertex(m, {0, 0, 0})] == Approx(1.0));
    CHECK(m.vertexOpacity[findVertex(m, {1, 0, 0})] == Approx(0.2));
    CHECK(m.vertexOpacity[findVertex(m, {0, 1, 0})] == Approx(0.0));

    // An all-opaque alpha channel says nothing: no per-vertex opacity.
    const std::string opaque = files.add("opaque.ply");
    writeFile(opaque, header + "0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n0 1 0 0 0 255 255\n3 0 1 2\n");
    CHECK(loadMesh(opaque).vertexOpacity.empty());

    // Without colours at all: none either.
    const std::string plain = files.add("plain.ply");
    writeFile(plain, "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
                     "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
                     "0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n");
    const TriangleMesh p = loadMesh(plain);
    CHECK(p.vertexOpacity.empty());
    CHECK(p.triangles.size() == 6);
}

TEST_CASE("loadMesh: bad files give one IoError or SceneError naming the file", "[surface][loaders]")
{
    TempFiles files;
    const std::string missing = files.add("missing.ply");
    CHECK(throwsWith<IoError>([&] { loadMesh(missing); }, "cannot open mesh '" + missing + "': No such file"));

    const std::string empty = files.add("empty.ply");
    writeFile(empty, "");
    CHECK(throwsWith<SceneError>([&] { loadMesh(empty); }, empty));

    const std::string garbage = files.add("garbage.xyzzy");
    const char junk[] = "\x01\x02\x03 this is no mesh \xff\xfe";
    writeFile(garbage, std::string(junk, sizeof junk - 1));
    CHECK(throwsWith<SceneError>([&] { loadMesh(garbage); }, garbage));

    // An OBJ with vertices but no faces has no surface.
    const std::string points = files.add("points.obj");
    writeFile(points, "v 0 0 0\nv 1 0 0\nv 0 1 0\n");
    CHECK(throwsWith<SceneError>([&] { loadMesh(points); }, points));

    // A PLY whose face uses vertex 7 of 3.
    const std::string badIndex = files.add("bad_index.ply");
    writeFile(badIndex, "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                        "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
                        "0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n");
    CHECK(failsCleanly([&] { loadMesh(badIndex); }, badIndex));

    // A PLY that ends in the middle of its vertex list.
    const std::string truncated = files.add("truncated.ply");
    writeFile(truncated, "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                         "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0");
    CHECK(failsCleanly([&] { loadMesh(truncated); }, truncated));
}

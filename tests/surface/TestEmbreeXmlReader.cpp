// EmbreeXmlReader.h (and the dispatch to it in CurveLoader.h and MeshLoader.h) on small scenes
// the tests write themselves, their binary data beside them plain or gzipped.

#include "core/Error.h"
#include "core/Math.h"
#include "surface/CurveLoader.h"
#include "surface/EmbreeXmlReader.h"
#include "surface/Geometry.h"
#include "surface/MeshLoader.h"

#include "SurfaceTestUtil.h"

#include <catch2/catch.hpp>

#include <sys/stat.h>

#include <zlib.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

using namespace dsm;
using dsm::test::throwsWith;
using dsm::test::TempFiles;
using dsm::test::tmpPath;
using dsm::test::writeFile;
using dsm::test::Bytes;

namespace {

void writeGzip(const std::string& path, const std::string& bytes)
{
    gzFile gz = gzopen(path.c_str(), "wb");
    REQUIRE(gz != nullptr);
    REQUIRE(gzwrite(gz, bytes.data(), static_cast<unsigned>(bytes.size())) == int(bytes.size()));
    REQUIRE(gzclose(gz) == Z_OK);
}

// ---------------------------------------------------------------------------------------------
// Embree XML: 9 vertices, segments starting at 0 1 2 | 4 5 | 7 (three strands).

const std::vector<std::uint32_t> XML_INDICES{0, 1, 2, 4, 5, 7};

std::string xmlBin()
{
    Bytes b;
    for (std::uint32_t i : XML_INDICES) {
        b.u32(i);
    }
    for (int v = 0; v < 9; ++v) {
        b.f32(float(v)).f32(0).f32(1).f32(0.05f);
    }
    return b.s;
}

std::string xmlWithBin(const std::string& tag, std::size_t indexCount = 6, std::size_t positionsAt = 24,
                       std::size_t vertexCount = 9)
{
    return "<?xml version=\"1.0\"?>\n<scene>\n  <assign type=\"scene\" id=\"hair\">\n    <" + tag +
           ">\n      <material><code>\"Hair\"</code></material>\n      <indices ofs=\"0\" size=\"" +
           std::to_string(indexCount) + "\"/>\n      <positions ofs=\"" + std::to_string(positionsAt) + "\" size=\"" +
           std::to_string(vertexCount) + "\"/>\n    </" + tag + ">\n  </assign>\n  <Group>\n    <ref id=\"hair\"/>\n  </Group>\n</scene>\n";
}

void checkXmlCurves(const CurveSet& c, const std::string& path)
{
    CHECK(c.name == path);
    CHECK(c.shape == CurveShape::Round);
    CHECK(c.basis == CurveBasis::Linear);
    CHECK(c.vertexCount() == 9);
    CHECK(c.segments == XML_INDICES);
    // 0 1 2 follow each other; 4 does not follow 2; 5 follows 4; 7 does not follow 5.
    CHECK(c.segmentStrand == std::vector<std::uint32_t>{0, 0, 0, 1, 1, 2});
    CHECK(c.strandCount() == 3);
    CHECK(c.vertices[4 * 8] == 8.0f);
    CHECK(c.vertices[4 * 8 + 2] == 1.0f);
    CHECK(c.vertices[4 * 8 + 3] == 0.05f);
}

} // namespace

TEST_CASE("loadEmbreeXmlCurves: binary data beside the XML, plain or gzipped", "[surface][loaders]")
{
    TempFiles files;
    const std::string bin = xmlBin();

    SECTION("X.bin")
    {
        const std::string xml = files.add("fur.xml");
        writeFile(xml, xmlWithBin("RoundLineSegments"));
        writeFile(files.add("fur.bin"), bin);
        checkXmlCurves(loadEmbreeXmlCurves(xml), xml);
        checkXmlCurves(loadCurves(xml), xml);
    }
    SECTION("X.xml.bin, as Embree writes it")
    {
        const std::string xml = files.add("fur2.xml");
        writeFile(xml, xmlWithBin("RoundLineSegments"));
        writeFile(files.add("fur2.xml.bin"), bin);
        checkXmlCurves(loadEmbreeXmlCurves(xml), xml);
    }
    SECTION("X.bin.gz, as Debian ships the tutorial models")
    {
        const std::string xml = files.add("fur3.xml");
        writeFile(xml, xmlWithBin("RoundLineSegments"));
        writeGzip(files.add("fur3.bin.gz"), bin);
        checkXmlCurves(loadEmbreeXmlCurves(xml), xml);

        // Transformed: moved by (0, 10, 0) and scaled by 3, radii x3.
        const CurveSet t = loadEmbreeXmlCurves(xml, Matrix4::translate({0, 10, 0}) * Matrix4::scale({3, 3, 3}));
        CHECK(t.vertices[4 * 8] == Approx(24.0));
        CHECK(t.vertices[4 * 8 + 1] == Approx(10.0));
        CHECK(t.vertices[4 * 8 + 3] == Approx(0.15));
    }
    SECTION("a normal-oriented Hermite ribbon's tangents (4 floats), normals and their derivatives (3 floats) in "
            "the binary file")
    {
        Bytes b;
        b.u32(0);                                                  // index, at 0
        b.f32(0).f32(0).f32(0).f32(0.1f).f32(0).f32(0).f32(1).f32(0.2f); // positions, at 4
        b.f32(0).f32(0).f32(1).f32(0.5f).f32(1).f32(0).f32(1).f32(0);   // tangents, at 36
        b.f32(1).f32(0).f32(0).f32(0).f32(1).f32(0);                    // normals, at 68
        b.f32(0).f32(1).f32(0).f32(-1).f32(0).f32(0);                   // normal derivatives, at 92
        const std::string xml = files.add("ribbon.xml");
        writeFile(xml, "<scene><Curves type=\"normal_oriented\" basis=\"hermite\"><indices ofs=\"0\" size=\"1\"/>"
                       "<positions ofs=\"4\" size=\"2\"/><tangents ofs=\"36\" size=\"2\"/><normals ofs=\"68\" "
                       "size=\"2\"/><normal_derivatives ofs=\"92\" size=\"2\"/></Curves></scene>");
        writeFile(files.add("ribbon.bin"), b.s);
        const CurveSet c = loadEmbreeXmlCurves(xml);
        CHECK(c.vertices == std::vector<float>{0, 0, 0, 0.1f, 0, 0, 1, 0.2f});
        CHECK(c.tangents == std::vector<float>{0, 0, 1, 0.5f, 1, 0, 1, 0});
        CHECK(c.normals == std::vector<float>{1, 0, 0, 0, 1, 0});
        CHECK(c.normalDerivatives == std::vector<float>{0, 1, 0, -1, 0, 0});
        // The last array one byte short of the file: refused with the sizes.
        writeFile(files.add("ribbon.bin"), b.s.substr(0, b.s.size() - 1));
        CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlCurves(xml); }, "holds only 115 bytes"));
    }
    SECTION("a binary file too short for the XML's ranges")
    {
        const std::string xml = files.add("fur4.xml");
        writeFile(xml, xmlWithBin("RoundLineSegments", 6, 24, 10)); // one vertex more than the .bin has
        writeGzip(files.add("fur4.bin.gz"), bin);
        CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlCurves(xml); }, "holds only 168 bytes"));
        // A hostile size: 2^40 vertices (16 TiB) must not be allocated.
        writeFile(xml, xmlWithBin("RoundLineSegments", 6, 24, std::size_t(1) << 40));
        CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlCurves(xml); }, xml));
    }
    SECTION("an index past the vertices")
    {
        const std::string xml = files.add("fur5.xml");
        writeFile(xml, xmlWithBin("RoundLineSegments", 6, 24, 8)); // index 7 needs vertices 7..8
        writeFile(files.add("fur5.bin"), bin);
        CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlCurves(xml); }, "segment 5 uses control vertices 7..8 but the set has 8"));
    }
    SECTION("no binary file")
    {
        const std::string xml = files.add("fur6.xml");
        writeFile(xml, xmlWithBin("RoundLineSegments"));
        CHECK(throwsWith<IoError>([&] { loadEmbreeXmlCurves(xml); }, "cannot open the binary data of Embree XML '" + xml));
    }
    SECTION("binary data that is a pipe: refused, not read (it would block)")
    {
        const std::string xml = files.add("fur7.xml");
        writeFile(xml, xmlWithBin("RoundLineSegments"));
        const std::string fifo = files.add("fur7.bin");
        REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
        CHECK(throwsWith<IoError>([&] { loadEmbreeXmlCurves(xml); },
                                  "cannot open binary curve data '" + fifo + "': not a regular file"));
    }
}

TEST_CASE("loadEmbreeXmlMesh: triangle and quad meshes through the scene graph, inline and binary",
          "[surface][loaders]")
{
    TempFiles files;
    const std::string xml = files.add("mesh.xml");
    // A triangle inline, a quad instanced twice (once moved by 10 in x), curves ignored.
    writeFile(xml, R"(<scene>
  <assign id="q"><QuadMesh><positions>0 0 0  1 0 0  1 0 1  0 0 1</positions><quads>0 1 2 3</quads></QuadMesh></assign>
  <TriangleMesh><positions>0 5 0  1 5 0  0 5 1</positions><triangles>0 1 2</triangles></TriangleMesh>
  <ref id="q"/>
  <Transform><AffineSpace>1 0 0 10  0 1 0 0  0 0 1 0</AffineSpace><ref id="q"/></Transform>
  <LineSegments><positions>0 0 0 1 0 1 0 1</positions><indices>0</indices></LineSegments>
</scene>)");
    const TriangleMesh m = loadMesh(xml); // by extension
    CHECK(m.vertexCount() == 11);
    CHECK(m.triangles == std::vector<std::uint32_t>{0, 1, 2});
    CHECK(m.quads == std::vector<std::uint32_t>{3, 4, 5, 6, 7, 8, 9, 10});
    CHECK(m.positions[3 * 7] == 10.0f); // the moved instance
    CHECK(m.positions[1] == 5.0f);
    // Binary: float3 positions and uint32 triangles in X.xml.bin.
    std::vector<unsigned char> bin;
    auto f32 = [&](float v) {
        unsigned char b[4];
        std::memcpy(b, &v, 4);
        bin.insert(bin.end(), b, b + 4);
    };
    auto u32 = [&](std::uint32_t v) {
        for (int k = 0; k < 4; ++k) {
            bin.push_back(static_cast<unsigned char>(v >> (8 * k)));
        }
    };
    for (const float v : {0.0f, 0.0f, 0.0f, 2.0f, 0.0f, 0.0f, 0.0f, 0.0f, 2.0f}) {
        f32(v);
    }
    u32(0), u32(2), u32(1);
    const std::string binXml = files.add("meshbin.xml");
    files.add("meshbin.xml.bin");
    writeFile(binXml + ".bin", std::string(bin.begin(), bin.end()));
    writeFile(binXml, R"(<scene><TriangleMesh><positions ofs="0" size="3"/><triangles ofs="36" size="1"/></TriangleMesh></scene>)");
    const TriangleMesh b = loadEmbreeXmlMesh(binXml);
    CHECK(b.vertexCount() == 3);
    CHECK(b.triangles == std::vector<std::uint32_t>{0, 2, 1});
    CHECK(b.positions[3] == 2.0f);
    // Bad meshes say what is wrong, where.
    writeFile(binXml, R"(<scene><TriangleMesh><positions ofs="0" size="3"/><triangles ofs="36" size="2"/></TriangleMesh></scene>)");
    CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlMesh(binXml); }, "truncated"));
    writeFile(xml, "<scene><TriangleMesh><positions>0 0 0 1 0 0 0 0 1</positions><triangles>0 1 3</triangles></TriangleMesh></scene>");
    CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlMesh(xml); }, "vertex index 3 but the mesh has 3 vertices"));
    writeFile(xml, "<scene><TriangleMesh><positions>0 0 0 1 0</positions><triangles>0 1 2</triangles></TriangleMesh></scene>");
    CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlMesh(xml); }, "not a multiple of 3"));
    // Gzipped XML reads as the plain file; its binary data beside it as X.xml.bin.
    const std::string gz = files.add("meshbin.xml.gz");
    writeGzip(gz, R"(<scene><TriangleMesh><positions ofs="0" size="3"/><triangles ofs="36" size="1"/></TriangleMesh></scene>)");
    CHECK(loadMesh(gz).triangles == std::vector<std::uint32_t>{0, 2, 1});
    CHECK(isEmbreeXmlPath(gz));
    CHECK_FALSE(isEmbreeXmlPath(files.add("x.bin.gz")));
    writeFile(gz, "not gzip, not XML");
    CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlMesh(gz); }, "cannot parse Embree XML"));
    writeFile(xml, "<scene><SubdivisionMesh/></scene>");
    CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlMesh(xml); }, "needs <positions> and <position_indices>"));
    writeFile(xml, "<scene><LineSegments><positions>0 0 0 1 0 1 0 1</positions><indices>0</indices></LineSegments></scene>");
    CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlMesh(xml); }, "contains no TriangleMesh, QuadMesh, GridMesh or "
                                                                 "SubdivisionMesh"));

    // A GridMesh: a 3 x 2-vertex grid (stride 4: one vertex unused per row) is 2 quads.
    writeFile(xml, "<scene><GridMesh><positions>0 0 0 1 0 0 2 0 0 9 9 9 0 0 1 1 0 1 2 0 1 9 9 9</positions>"
                   "<grids>0 4 3 2</grids></GridMesh></scene>");
    const TriangleMesh grid = loadEmbreeXmlMesh(xml);
    CHECK(grid.quads == std::vector<std::uint32_t>{0, 1, 5, 4, 1, 2, 6, 5});
    writeFile(xml, "<scene><GridMesh><positions>0 0 0 1 0 0 2 0 0 0 0 1</positions><grids>0 3 3 2</grids></GridMesh>"
                   "</scene>");
    CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlMesh(xml); }, "grid 0 (first vertex 0, stride 3, 3 x 2) does not fit"));

    // An <extern>: another file's mesh, read once and placed at each reference.
    const std::string obj = files.add("tri.obj");
    writeFile(obj, "v 0 0 0\nv 1 0 0\nv 0 0 1\nf 1 2 3\n");
    const std::string objName = std::filesystem::path(obj).filename().string(); // beside the XML
    writeFile(xml, "<scene><assign type=\"scene\" id=\"t\"><extern src=\"" + objName + "\"/></assign><ref id=\"t\"/>"
                   "<Transform><AffineSpace translate=\"0 5 0\"/><ref id=\"t\"/></Transform></scene>");
    const TriangleMesh twice = loadEmbreeXmlMesh(xml);
    CHECK(twice.vertexCount() == 6);
    CHECK(twice.triangles.size() == 6);
    CHECK(twice.positions[3 * 3 + 1] == 5.0f);
    writeFile(xml, "<scene><extern src=\"missing.obj\"/></scene>");
    CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlMesh(xml); }, "<extern src=\"missing.obj\">"));
    writeFile(xml, "<scene><extern src=\"other.xml\"/></scene>");
    CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlMesh(xml); }, "an Embree XML file by reference is not supported"));
}

TEST_CASE("loadEmbreeXmlPoints: sphere, disc and oriented disc points, one set per shape, transformed",
          "[surface][loaders]")
{
    TempFiles files;
    const std::string xml = files.add("points.xml");
    writeFile(xml, R"(<scene>
  <Points type="sphere"><positions>0 0 0 0.5  1 0 0 0.25</positions></Points>
  <Transform><AffineSpace>2 0 0 0  0 2 0 0  0 0 2 0</AffineSpace>
    <Points type="disc"><positions>1 1 1 0.5</positions></Points></Transform>
  <Points><positions>5 5 5 1</positions></Points>
</scene>)");
    const std::vector<PointSet> sets = loadEmbreeXmlPoints(xml);
    REQUIRE(sets.size() == 2);
    CHECK(sets[0].shape == PointShape::Sphere);
    CHECK(sets[0].count() == 3); // type defaults to sphere
    CHECK(sets[1].shape == PointShape::Disc);
    CHECK(sets[1].points == std::vector<float>{2, 2, 2, 1}); // radius scaled with the transform
    // Oriented discs keep their normals, turned with the transform (the inverse transpose).
    writeFile(xml, R"(<scene><Transform><AffineSpace>1 0 0 0  0 2 0 0  0 0 1 0</AffineSpace>
      <Points type="oriented"><positions>0 0 0 1</positions><normals>0 1 1</normals></Points></Transform></scene>)");
    const std::vector<PointSet> oriented = loadEmbreeXmlPoints(xml);
    REQUIRE(oriented.size() == 1);
    CHECK(oriented[0].shape == PointShape::OrientedDisc);
    CHECK(oriented[0].normals == std::vector<float>{0, 0.5f, 1});
    writeFile(xml, R"(<scene><Points type="oriented"><positions>0 0 0 1</positions></Points></scene>)");
    CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlPoints(xml); }, "oriented points need <normals>"));
    writeFile(xml, R"(<scene><Points type="oriented"><positions>0 0 0 1</positions><normals>0 0 0</normals></Points></scene>)");
    CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlPoints(xml); }, "expected a finite non-zero vector"));
    writeFile(xml, R"(<scene><Points type="square"><positions>0 0 0 1</positions></Points></scene>)");
    CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlPoints(xml); }, "type 'square' are not supported"));
    writeFile(xml, R"(<scene><Points><positions>0 0 0 1</positions><positions>1 0 0 1</positions></Points></scene>)");
    CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlPoints(xml); }, "several <positions> (motion blur)"));
    writeFile(xml, R"(<scene><Points><positions>0 0 0 -1</positions></Points></scene>)");
    CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlPoints(xml); }, "radius -1"));
    writeFile(xml, R"(<scene><Points><positions>0 0 0</positions></Points></scene>)");
    CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlPoints(xml); }, "not a multiple of 4"));
    writeFile(xml, "<scene><TriangleMesh/></scene>");
    CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlPoints(xml); }, "contains no Points"));
}

TEST_CASE("loadEmbreeXmlCurves: inline data, transforms, refs and curve kinds", "[surface][loaders]")
{
    TempFiles files;
    const std::string xml = files.add("inline.xml");

    // Inline numbers (a comment among them), a ground mesh that is ignored, a Transform moving
    // the hair by (1, 0, 0), and an assign referenced twice (two instances).
    writeFile(xml, R"(<?xml version="1.0"?>
<scene>
  <assign type="scene" id="strand">
    <Curves type="flat" basis="bspline">
      <positions>
        <!-- 0 0 0 9 -->
        0 0 0 0.1   0 1 0 0.1   0 2 0 0.1   0 3 0 0.1   0 4 0 0.1
      </positions>
      <indices> 0 1 </indices>
    </Curves>
  </assign>
  <Group>
    <TriangleMesh>
      <positions> -20 0 -20  -20 0 20  20 0 20 </positions>
      <triangles> 0 1 2 </triangles>
    </TriangleMesh>
    <Transform>
      <AffineSpace>
        1 0 0 1
        0 1 0 0
        0 0 1 0
      </AffineSpace>
      <ref id="strand"/>
    </Transform>
    <ref id="strand"/>
  </Group>
</scene>
)");
    const CurveSet c = loadEmbreeXmlCurves(xml);
    CHECK(c.shape == CurveShape::Flat);
    CHECK(c.basis == CurveBasis::BSpline);
    CHECK(c.vertexCount() == 10);
    CHECK(c.segments == std::vector<std::uint32_t>{0, 1, 5, 6});
    CHECK(c.segmentStrand == std::vector<std::uint32_t>{0, 0, 1, 1});
    CHECK(c.vertices[0] == 1.0f); // the instance inside the Transform
    CHECK(c.vertices[4 * 5] == 0.0f);
    CHECK(c.vertices[4 * 4 + 1] == 4.0f);

    const auto kind = [&](const std::string& open, const std::string& close) {
        writeFile(xml, "<scene><" + open + "><positions>0 0 0 1 0 1 0 1 0 2 0 1 0 3 0 1</positions><indices>0</indices></" +
                           close + "></scene>");
        return loadEmbreeXmlCurves(xml);
    };
    CHECK(kind("LineSegments", "LineSegments").shape == CurveShape::Flat);
    CHECK(kind("RoundLineSegments", "RoundLineSegments").shape == CurveShape::Round);
    CHECK(kind("BSplineHair", "BSplineHair").basis == CurveBasis::BSpline);
    CHECK(kind("BSplineHair", "BSplineHair").shape == CurveShape::Flat);
    CHECK(kind("BSplineCurves", "BSplineCurves").shape == CurveShape::Round);
    CHECK(kind("Curves basis=\"linear\"", "Curves").basis == CurveBasis::Linear);
    CHECK(kind("BezierCurves", "BezierCurves").basis == CurveBasis::Bezier);
    CHECK(kind("BezierCurves", "BezierCurves").shape == CurveShape::Round);
    CHECK(kind("BezierHair", "BezierHair").shape == CurveShape::Flat);
    CHECK(kind("FlatCatmullRomCurves", "FlatCatmullRomCurves").basis == CurveBasis::CatmullRom);
    CHECK(kind("Curves type=\"flat\" basis=\"bezier\"", "Curves").basis == CurveBasis::Bezier);
    CHECK(kind("Curves basis=\"catmull_rom\"", "Curves").basis == CurveBasis::CatmullRom);
    CHECK(kind("Curves type=\"ribbon\" basis=\"bezier\"", "Curves").shape == CurveShape::Flat);
    CHECK(kind("Curves type=\"surface\" basis=\"bezier\"", "Curves").shape == CurveShape::Round);
    // A normal-oriented curve needs its normals, a Hermite one its tangents, and a
    // normal-oriented Hermite one its normals' derivatives too: one per control vertex.
    CHECK(throwsWith<SceneError>([&] { kind("Curves type=\"normal_oriented\" basis=\"bspline\"", "Curves"); },
                                 "normal-oriented B-spline curves need <normals>"));
    CHECK(throwsWith<SceneError>([&] { kind("Curves basis=\"hermite\"", "Curves"); },
                                 "round Hermite curves need <tangents>"));
    CHECK(throwsWith<SceneError>([&] { kind("Curves type=\"normal_oriented\" basis=\"linear\"", "Curves"); },
                                 "normal-oriented linear curves do not exist in Embree"));
    writeFile(xml, "<scene><Curves type=\"normal_oriented\" basis=\"bspline\"><positions>0 0 0 1 0 1 0 1 0 2 0 1 0 3 0 "
                   "1</positions><normals>1 0 0 1 0 0 1 0 0</normals><indices>0</indices></Curves></scene>");
    CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlCurves(xml); }, "3 entries for 4 control vertices"));
    // Inline: a twisted Hermite ribbon, placed by a Transform whose rotation turns the
    // tangents and normals (about z by 90 degrees: x goes to y) and whose scale of 2 doubles
    // the radius and its derivative.
    writeFile(xml, "<scene><Transform><AffineSpace>0 -2 0 0 2 0 0 0 0 0 2 0</AffineSpace>"
                   "<Curves type=\"normal_oriented\" basis=\"hermite\"><positions>0 0 0 0.1 0 0 1 0.2</positions>"
                   "<tangents>0 0 1 0.1 1 0 1 0</tangents><normals>1 0 0 0 1 0</normals>"
                   "<normal_derivatives>0 1 0 -1 0 0</normal_derivatives><indices>0</indices></Curves></Transform></scene>");
    const CurveSet hermite = loadEmbreeXmlCurves(xml);
    CHECK(hermite.shape == CurveShape::NormalOriented);
    CHECK(hermite.basis == CurveBasis::Hermite);
    CHECK(hermite.segments == std::vector<std::uint32_t>{0});
    CHECK(hermite.vertices == std::vector<float>{0, 0, 0, 0.2f, 0, 0, 2, 0.4f});
    CHECK(hermite.tangents == std::vector<float>{0, 0, 2, 0.2f, 0, 2, 2, 0});
    // Normals by the inverse transpose, up to scale: (1, 0, 0) -> (0, 0.5, 0).
    CHECK(hermite.normals == std::vector<float>{0, 0.5f, 0, -0.5f, 0, 0});
    CHECK(hermite.normalDerivatives == std::vector<float>{-0.5f, 0, 0, 0, -0.5f, 0});
    CHECK(throwsWith<SceneError>([&] { kind("Curves basis=\"nurbs\"", "Curves"); }, "'nurbs' is not supported"));

    // Bezier strands continue 3 vertices on: indices 0 3 are one strand, 7 another.
    std::string positions;
    for (int k = 0; k < 11; ++k) {
        positions += "0 0 " + std::to_string(k) + " 0.1 ";
    }
    writeFile(xml, "<scene><BezierCurves><positions>" + positions +
                       "</positions><indices>0 3 7</indices></BezierCurves></scene>");
    CHECK(loadEmbreeXmlCurves(xml).segmentStrand == std::vector<std::uint32_t>{0, 0, 1});

    // Two kinds in one file cannot share a CurveSet: one set each.
    writeFile(xml, "<scene><LineSegments><positions>0 0 0 1 0 1 0 1</positions><indices>0</indices></LineSegments>"
                   "<RoundLineSegments><positions>0 0 0 1 0 1 0 1</positions><indices>0</indices></RoundLineSegments>"
                   "<LineSegments><positions>0 0 0 1 0 2 0 1</positions><indices>0</indices></LineSegments></scene>");
    CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlCurves(xml); }, "mixes curve kinds"));
    const std::vector<CurveSet> sets = loadEmbreeXmlCurveSets(xml);
    REQUIRE(sets.size() == 2);
    CHECK(sets[0].shape == CurveShape::Flat);
    CHECK(sets[0].segmentCount() == 2); // both flat elements
    CHECK(sets[1].shape == CurveShape::Round);
    CHECK(loadCurveSets(xml).size() == 2);

    writeFile(xml, "<scene><LineSegments><positions>0 0 0 1 0 1 0</positions><indices>0</indices></LineSegments></scene>");
    CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlCurves(xml); }, "not a multiple of 4"));
    writeFile(xml, "<scene><LineSegments><positions>0 0 0 1 0 1 0 x</positions><indices>0</indices></LineSegments></scene>");
    CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlCurves(xml); }, "'x' is not a number"));
    writeFile(xml, "<scene><LineSegments><positions>0 0 0 1 0 1 0 1</positions><indices>-1</indices></LineSegments></scene>");
    CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlCurves(xml); }, "not an unsigned 32-bit integer"));
    writeFile(xml, "<scene><Group><ref id=\"nothing\"/></Group></scene>");
    CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlCurves(xml); }, "'nothing' that nothing before it defines"));
    // A <ref> means the definition completed before it, so an assign cannot refer to itself...
    writeFile(xml, "<scene><assign id=\"a\"><Group><ref id=\"a\"/></Group></assign><ref id=\"a\"/></scene>");
    CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlCurves(xml); }, "'a' that nothing before it defines"));
    // ...and an id assigned again doubles what it held (as cornell_box_instanced.xml does).
    const std::string twice = "<Group><ref id=\"a\"/><Transform><AffineSpace>1 0 0 5 0 1 0 0 0 0 1 0</AffineSpace>"
                              "<ref id=\"a\"/></Transform></Group>";
    std::string doubling = "<scene><assign id=\"a\"><LineSegments><positions>0 0 0 0.1 0 1 0 0.1</positions>"
                           "<indices>0</indices></LineSegments></assign>";
    for (int k = 0; k < 3; ++k) {
        doubling += "<assign id=\"a\">" + twice + "</assign>";
    }
    writeFile(xml, doubling + "<ref id=\"a\"/></scene>");
    CHECK(loadEmbreeXmlCurves(xml).segmentCount() == 8);
    // Instances of instances of ...: 2^24 copies are refused before they are made.
    for (int k = 3; k < 24; ++k) {
        doubling += "<assign id=\"a\">" + twice + "</assign>";
    }
    writeFile(xml, doubling + "<ref id=\"a\"/></scene>");
    CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlCurves(xml); }, "expand to more than 1000000 elements"));
    writeFile(xml, "<scene><TriangleMesh/></scene>");
    CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlCurves(xml); }, "contains no supported curves"));
    writeFile(xml, "<scene><LineSegments><positions>0 0 0 1</positions></scene>");
    CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlCurves(xml); }, "cannot parse Embree XML '" + xml));
    writeFile(xml, "");
    CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlCurves(xml); }, xml));

    const std::string missing = files.add("missing.xml");
    CHECK(throwsWith<IoError>([&] { loadCurves(missing); }, "cannot open curves '" + missing + "'"));
}

TEST_CASE("Embree XML: a TransformAnimation moves what it holds, over a TimeRange, apart from what stands still",
          "[surface][loaders][motion]")
{
    // As Embree's mblur_time_range_*.xml: an <assign> without an id holding a mesh named by its
    // own id, placed by a Transform around a TimeRange around a TransformAnimation.
    TempFiles files;
    const std::string xml = files.add("moving.xml");
    writeFile(xml, R"(<scene>
  <assign type="scene"><TriangleMesh id="tri"><positions>0 0 0 1 0 0 0 1 0</positions><triangles>0 1 2</triangles>
  </TriangleMesh></assign>
  <assign type="scene"><LineSegments id="hair"><positions>0 0 0 0.1 0 1 0 0.1</positions><indices>0</indices>
  </LineSegments></assign>
  <TriangleMesh><positions>5 0 0 6 0 0 5 1 0</positions><triangles>0 1 2</triangles></TriangleMesh>
  <Transform><AffineSpace translate="0 10 0"/>
    <TimeRange time="-0.5 1.5"><Flatten><TransformAnimation>
      <AffineSpace translate="-2 0 0"/><AffineSpace translate="0 0 0"/><AffineSpace translate="2 0 0"/>
      <ref id="tri"/><ref id="hair"/>
    </TransformAnimation></Flatten></TimeRange>
  </Transform>
</scene>)");
    const std::vector<TriangleMesh> meshes = loadEmbreeXmlMeshes(xml);
    REQUIRE(meshes.size() == 2);
    CHECK(meshes[0].motion.empty()); // the still mesh, placed
    CHECK(meshes[0].positions[0] == 5.0f);
    const TriangleMesh& moving = meshes[1];
    REQUIRE(moving.motion.size() == 3);
    CHECK(moving.positions[0] == 0.0f); // in its own space
    CHECK(moving.motionStart == -0.5f);
    CHECK(moving.motionEnd == 1.5f);
    for (int k = 0; k < 3; ++k) { // the Transform's translation, then the animation's
        const Vec3 p = moving.motion[static_cast<std::size_t>(k)].transformPoint({0, 0, 0});
        CHECK(p.x == Approx(-2.0 + 2.0 * k));
        CHECK(p.y == Approx(10.0));
    }
    CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlMesh(xml); }, "load it with loadEmbreeXmlMeshes"));
    const CurveSet hair = loadEmbreeXmlCurves(xml);
    REQUIRE(hair.motion.size() == 3);
    CHECK(hair.motion[2].transformPoint({0, 0, 0}).x == Approx(2.0));
    CHECK(hair.motionStart == -0.5f);
    // Placed at its last step, the moving mesh's bounds reach x = 3 (its corner at x = 1, + 2).
    Vec3 lo, hi;
    bounds(moving, lo, hi);
    CHECK(lo.x == Approx(-2.0));
    CHECK(hi.x == Approx(3.0));
    CHECK(hi.y == Approx(11.0));

    writeFile(xml, "<scene><TransformAnimation><AffineSpace translate=\"1 0 0\"/><LineSegments><positions>0 0 0 1 0 1 "
                   "0 1</positions><indices>0</indices></LineSegments></TransformAnimation></scene>");
    CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlCurves(xml); }, "1 <AffineSpace> placements; expected 2 to 129"));
    writeFile(xml, "<scene><TimeRange time=\"1 0\"><LineSegments><positions>0 0 0 1 0 1 0 1</positions><indices>0"
                   "</indices></LineSegments></TimeRange></scene>");
    CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlCurves(xml); }, "start < end"));
    // A range wholly before or after the shutter: the object would never be there.
    writeFile(xml, "<scene><TimeRange time=\"1 2\"><TransformAnimation><AffineSpace translate=\"0 0 0\"/><AffineSpace "
                   "translate=\"1 0 0\"/><LineSegments><positions>0 0 0 1 0 1 0 1</positions><indices>0</indices>"
                   "</LineSegments></TransformAnimation></TimeRange></scene>");
    CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlCurves(xml); }, "outside the shutter [0, 1]"));
}

TEST_CASE("Embree XML: a SubdivisionMesh's faces, creases, holes and boundary mode, beside a TriangleMesh",
          "[surface][loaders][subdivision]")
{
    TempFiles files;
    const std::string xml = files.add("subdiv.xml");
    writeFile(xml, R"(<scene>
  <TriangleMesh><positions>0 0 0 1 0 0 0 1 0</positions><triangles>0 1 2</triangles></TriangleMesh>
  <Transform><AffineSpace translate="0 5 0"/>
  <SubdivisionMesh>
    <positions>0 0 0 1 0 0 1 0 1 0 0 1 2 0 0 2 0 1</positions>
    <position_indices subdiv_mode="pin_corners">0 1 2 3 1 4 5 2</position_indices>
    <faces>4 4</faces>
    <holes>1</holes>
    <edge_creases>1 2</edge_creases><edge_crease_weights>+inf</edge_crease_weights>
    <vertex_creases>0 4</vertex_creases><vertex_crease_weights>2 inf</vertex_crease_weights>
  </SubdivisionMesh></Transform>
</scene>)");
    const TriangleMesh m = loadEmbreeXmlMesh(xml);
    CHECK(m.vertexCount() == 3 + 6);
    CHECK(m.triangles == std::vector<std::uint32_t>{0, 1, 2});
    CHECK(m.positions[3 * 3 + 1] == 5.0f); // the subdivision mesh's vertices, placed
    const SubdivisionFaces& sd = m.subdivision;
    CHECK(sd.faceSizes == std::vector<std::uint32_t>{4, 4});
    CHECK(sd.indices == std::vector<std::uint32_t>{3, 4, 5, 6, 4, 7, 8, 5}); // after the triangle's 3 vertices
    CHECK(sd.holes == std::vector<std::uint32_t>{1});
    CHECK(sd.edgeCreases == std::vector<std::uint32_t>{4, 5});
    CHECK(std::isinf(sd.edgeCreaseWeights[0]));
    CHECK(sd.vertexCreases == std::vector<std::uint32_t>{3, 7});
    CHECK(sd.vertexCreaseWeights[0] == 2.0f);
    CHECK(sd.boundary == SubdivisionBoundary::PinCorners);
    CHECK(m.faceCount() == 3);

    // Two modes in one file: a mesh each (a mesh has one boundary mode).
    const std::string tri = "<positions>0 0 0 1 0 0 1 0 1</positions><faces>3</faces>";
    writeFile(xml, "<scene><SubdivisionMesh>" + tri + "<position_indices subdiv_mode=\"pin_all\">0 1 2</position_indices>"
                   "</SubdivisionMesh><SubdivisionMesh>" + tri + "<position_indices>0 1 2</position_indices>"
                   "</SubdivisionMesh><SubdivisionMesh>" + tri + "<position_indices subdiv_mode=\"pin_all\">0 1 2"
                   "</position_indices></SubdivisionMesh></scene>");
    const std::vector<TriangleMesh> modes = loadEmbreeXmlMeshes(xml);
    REQUIRE(modes.size() == 2);
    CHECK(modes[0].subdivision.boundary == SubdivisionBoundary::PinAll);
    CHECK(modes[0].subdivision.faceSizes.size() == 2);
    CHECK(modes[1].subdivision.boundary == SubdivisionBoundary::Smooth);
    CHECK(modes[1].subdivision.indices == std::vector<std::uint32_t>{0, 1, 2});
    CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlMesh(xml); }, "several subdiv_modes"));
    writeFile(xml, "<scene><SubdivisionMesh><positions>0 0 0 1 0 0 1 0 1</positions><position_indices "
                   "subdiv_mode=\"sharp\">0 1 2</position_indices><faces>3</faces></SubdivisionMesh></scene>");
    CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlMesh(xml); }, "subdiv_mode \"sharp\" is not"));
    writeFile(xml, "<scene><SubdivisionMesh><positions>0 0 0 1 0 0 1 0 1</positions><position_indices>0 1 "
                   "7</position_indices><faces>3</faces></SubdivisionMesh></scene>");
    CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlMesh(xml); }, "position index 7 but the mesh has 3 vertices"));
    writeFile(xml, "<scene><SubdivisionMesh><positions>0 0 0 1 0 0 1 0 1</positions><position_indices>0 1 "
                   "2</position_indices><faces>4</faces></SubdivisionMesh></scene>");
    CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlMesh(xml); }, "4 corners but there are 3 indices"));
}

TEST_CASE("Embree XML: an AffineSpace as translate, scale, rotate_x/y/z or angle and axis attributes",
          "[surface][loaders]")
{
    TempFiles files;
    const std::string xml = files.add("spaces.xml");
    // Each form moves the point (1, 0, 0), radius 0.5; the expected centres are worked by hand.
    struct Case
    {
        std::string attributes;
        std::vector<float> expected;
    };
    const std::vector<Case> cases = {
        {R"(translate="-10 1 -4")", {-9, 1, -4, 0.5f}},
        {R"(scale="2 2 2")", {2, 0, 0, 1}},                          // radius scales by the cube root of 8
        {R"(rotate_z="90")", {0, 1, 0, 0.5f}},                       // x turns towards y
        {R"(rotate_y="90")", {0, 0, -1, 0.5f}},                      // x turns towards -z
        {R"(rotate_x="90")", {1, 0, 0, 0.5f}},                       // x stays
        {R"(angle="180" axis="0 0 1")", {-1, 0, 0, 0.5f}},
        {R"(angle="180" axis="0 0 1" point="2 0 0")", {3, 0, 0, 0.5f}}, // about the line through (2, 0, 0)
        {R"(rotate="90" axis="0 0 2")", {0, 1, 0, 0.5f}},            // Embree's older spelling
    };
    for (const Case& c : cases) {
        INFO(c.attributes);
        writeFile(xml, "<scene><Transform><AffineSpace " + c.attributes +
                           "/><Points><positions>1 0 0 0.5</positions></Points></Transform></scene>");
        const std::vector<PointSet> sets = loadEmbreeXmlPoints(xml);
        REQUIRE(sets.size() == 1);
        REQUIRE(sets[0].points.size() == 4);
        for (int k = 0; k < 4; ++k) {
            CHECK(sets[0].points[std::size_t(k)] == Approx(c.expected[std::size_t(k)]).margin(1e-6));
        }
    }
    for (const auto& [attributes, message] :
         {std::pair<std::string, std::string>{R"(translate="1 2")", "translate=\"1 2\" is not three finite numbers"},
          {R"(rotate_x="ninety")", "rotate_x=\"ninety\" is not an angle in degrees"},
          {R"(angle="30" axis="0 0 0")", "the rotation axis is zero"},
          {R"(angle="30")", "expected 12 numbers (a row-major 3x4 matrix) or a translate"}}) {
        INFO(attributes);
        writeFile(xml, "<scene><Transform><AffineSpace " + attributes +
                           "/><Points><positions>1 0 0 0.5</positions></Points></Transform></scene>");
        CHECK(throwsWith<SceneError>([&] { loadEmbreeXmlPoints(xml); }, message));
    }
}

// CyHairReader.h (and CurveLoader.h's dispatch to it) on .hair files the tests write byte by byte.

#include "core/Error.h"
#include "core/Math.h"
#include "surface/CurveLoader.h"
#include "surface/CyHairReader.h"
#include "surface/Geometry.h"

#include "SurfaceTestUtil.h"

#include <catch2/catch.hpp>

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

using namespace dsm;
using dsm::test::throwsWith;
using dsm::test::TempFiles;
using dsm::test::tmpPath;
using dsm::test::writeFile;
using dsm::test::Bytes;
using dsm::test::failsCleanly;

namespace {

// ---------------------------------------------------------------------------------------------
// .hair files

struct HairSpec
{
    std::uint32_t flags = 0x1F; // segments, points, thickness, transparency, colour
    std::vector<std::uint16_t> segments{2, 1};
    std::uint32_t defaultSegments = 1;
    float defaultThickness = 0.2f;
    float defaultTransparency = 0.0f;
    std::uint32_t strands = 2;
    std::uint32_t points = 5;
};

/// The 128-byte header of a .hair file.
std::string hairHeader(const HairSpec& h)
{
    Bytes b;
    b.raw("HAIR").u32(h.strands).u32(h.points).u32(h.flags).u32(h.defaultSegments);
    b.f32(h.defaultThickness).f32(h.defaultTransparency).f32(1).f32(1).f32(1);
    b.raw(std::string(88, '\0'));
    REQUIRE(b.s.size() == 128);
    return b.s;
}

/// A .hair file; point i is (i, 2i, 3i) with thickness 0.1 (i + 1) and transparency 0.1 i.
std::string hairBytes(const HairSpec& h)
{
    Bytes b;
    b.raw(hairHeader(h));
    if (h.flags & 1) {
        for (std::uint16_t s : h.segments) {
            b.u16(s);
        }
    }
    if (h.flags & 2) {
        for (std::uint32_t i = 0; i < h.points; ++i) {
            b.f32(float(i)).f32(float(2 * i)).f32(float(3 * i));
        }
    }
    if (h.flags & 4) {
        for (std::uint32_t i = 0; i < h.points; ++i) {
            b.f32(0.1f * float(i + 1));
        }
    }
    if (h.flags & 8) {
        for (std::uint32_t i = 0; i < h.points; ++i) {
            b.f32(0.1f * float(i));
        }
    }
    if (h.flags & 16) {
        for (std::uint32_t i = 0; i < h.points; ++i) {
            b.f32(0.5f).f32(0.4f).f32(0.3f);
        }
    }
    return b.s;
}

} // namespace

TEST_CASE("loadCyHair: a small file written byte by byte", "[surface][loaders]")
{
    TempFiles files;
    const std::string path = files.add("small.hair");
    writeFile(path, hairBytes(HairSpec()));
    const CurveSet c = loadCyHair(path);
    CHECK(c.name == path);
    CHECK(c.shape == CurveShape::Flat);
    CHECK(c.basis == CurveBasis::Linear);
    REQUIRE(c.vertexCount() == 5);
    // Strand 0: 2 segments over points 0 1 2; strand 1: 1 segment over points 3 4.
    CHECK(c.segments == std::vector<std::uint32_t>{0, 1, 3});
    CHECK(c.segmentStrand == std::vector<std::uint32_t>{0, 0, 1});
    for (std::size_t i = 0; i < 5; ++i) {
        CHECK(c.vertices[4 * i] == float(i));
        CHECK(c.vertices[4 * i + 1] == float(2 * i));
        CHECK(c.vertices[4 * i + 2] == float(3 * i));
        // Thickness is a diameter.
        CHECK(c.vertices[4 * i + 3] == Approx(0.05 * double(i + 1)));
    }
    // Opacity = 1 - transparency, per point.
    REQUIRE(c.vertexOpacity.size() == 5);
    CHECK(c.vertexOpacity[0] == Approx(1.0));
    CHECK(c.vertexOpacity[4] == Approx(0.6));
    CHECK(c.opacity == Rgb{1.0f, 1.0f, 1.0f});

    // Scaled by 2: positions and radii double.
    const CurveSet s = loadCyHair(path, Matrix4::scale({2, 2, 2}), CurveShape::Round);
    CHECK(s.shape == CurveShape::Round);
    CHECK(s.vertices[4 * 4] == Approx(8.0));
    CHECK(s.vertices[4 * 4 + 3] == Approx(0.5));

    // loadCurves dispatches on the extension.
    CHECK(loadCurves(path).segments == c.segments);
}

TEST_CASE("loadCyHair: defaults, B-spline and dropped short strands", "[surface][loaders]")
{
    TempFiles files;
    // No segments, thickness or transparency arrays: 3 strands of the default 1 segment.
    HairSpec h;
    h.flags = 2;
    h.strands = 3;
    h.points = 6;
    h.defaultSegments = 1;
    h.defaultThickness = 0.2f;
    h.defaultTransparency = 0.25f;
    const std::string path = files.add("defaults.hair");
    writeFile(path, hairBytes(h));
    const CurveSet c = loadCyHair(path);
    CHECK(c.segments == std::vector<std::uint32_t>{0, 2, 4});
    CHECK(c.segmentStrand == std::vector<std::uint32_t>{0, 1, 2});
    CHECK(c.vertices[3] == Approx(0.1));
    CHECK(c.vertexOpacity.empty());
    CHECK(c.opacity[0] == Approx(0.75)); // 1 - default transparency

    // As B-splines, a strand needs 4 points: the 3-segment strand stays, the 1-segment one goes.
    HairSpec b;
    b.segments = {3, 1};
    b.points = 6;
    const std::string bpath = files.add("bspline.hair");
    writeFile(bpath, hairBytes(b));
    const CurveSet bs = loadCyHair(bpath, Matrix4::identity(), CurveShape::Flat, CurveBasis::BSpline);
    CHECK(bs.basis == CurveBasis::BSpline);
    CHECK(bs.vertexCount() == 4);
    CHECK(bs.segments == std::vector<std::uint32_t>{0});
    CHECK(bs.vertexOpacity.size() == 4);
}

TEST_CASE("loadCyHair: truncated, hostile and wrong files fail cleanly", "[surface][loaders]")
{
    TempFiles files;
    const std::string full = hairBytes(HairSpec());
    const std::string path = files.add("cut.hair");
    // Every proper prefix of a valid file is rejected, never read past its end.
    for (std::size_t n = 0; n < full.size(); ++n) {
        writeFile(path, full.substr(0, n));
        INFO("length " << n << " of " << full.size());
        CHECK(failsCleanly([&] { loadCyHair(path); }, path));
    }

    // Hostile counts: 4 billion strands and points in a 128-byte file.
    HairSpec hostile;
    hostile.strands = 0xFFFFFFFFu;
    hostile.points = 0xFFFFFFFFu;
    hostile.flags = 0x1F;
    writeFile(path, hairHeader(hostile));
    CHECK(throwsWith<SceneError>([&] { loadCyHair(path); }, "truncated or corrupt"));

    // 4 billion strands of 65535 default segments, no arrays but 1 point: the sum check stops early.
    HairSpec sums;
    sums.flags = 2;
    sums.strands = 0xFFFFFFFFu;
    sums.points = 1;
    sums.defaultSegments = 65535;
    writeFile(path, hairBytes(sums));
    CHECK(throwsWith<SceneError>([&] { loadCyHair(path); }, "use more than"));

    // Segments that do not add up to the point count.
    HairSpec mismatch;
    mismatch.segments = {2, 2};
    writeFile(path, hairBytes(mismatch));
    CHECK(throwsWith<SceneError>([&] { loadCyHair(path); }, "strands use 6 points but the header says 5"));

    // No points flag.
    HairSpec noPoints;
    noPoints.flags = 1;
    writeFile(path, hairBytes(noPoints));
    CHECK(throwsWith<SceneError>([&] { loadCyHair(path); }, "no points array"));

    // Strands of 0 segments only: nothing to draw.
    HairSpec zero;
    zero.flags = 2;
    zero.strands = 2;
    zero.points = 2;
    zero.defaultSegments = 0;
    writeFile(path, hairBytes(zero));
    CHECK(throwsWith<SceneError>([&] { loadCyHair(path); }, "no curve segments"));

    // Transparency above 1 makes a negative opacity.
    std::string badT = full;
    const float t = 3.0f;
    std::memcpy(&badT[128 + 4 + 60 + 20 + 4], &t, 4); // transparency of point 1
    writeFile(path, badT);
    CHECK(throwsWith<SceneError>([&] { loadCyHair(path); }, "vertex opacity of control vertex 1 is -2"));

    std::string badMagic = full;
    badMagic[0] = 'X';
    writeFile(path, badMagic);
    CHECK(throwsWith<SceneError>([&] { loadCyHair(path); }, "does not start with \"HAIR\""));

    const std::string missing = files.add("missing.hair");
    CHECK(throwsWith<IoError>([&] { loadCyHair(missing); }, "cannot open hair file '" + missing + "'"));

    CHECK(throwsWith<SceneError>([&] { loadCurves(files.add("fur.obj")); }, "unknown extension '.obj'"));
}

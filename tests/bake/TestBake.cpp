#include "bake/Bake.h"
#include "core/Error.h"
#include "core/SamplePattern.h"
#include "io/DeepShadowMap.h"
#include "surface/Geometry.h"
#include "surface/Shapes.h"
#include "surface/SurfaceScene.h"

#include <catch2/catch.hpp>

#include "BakeTestUtil.h"
#include "../StraightStrands.h"

#include <algorithm>
#include <filesystem>

using namespace dsm;

using namespace dsm::test;

namespace {

// A semi-transparent quad (alpha 0.5) at height 3, depth 7, wider than the light's window.
struct HalfQuadScene
{
    SurfaceScene surfaces;
    BakeScene scene;

    HalfQuadScene()
    {
        surfaces.addMesh(makeQuad({0, 3, 0}, {0, 1, 0}, {10, 10}, Rgb{0.5f, 0.5f, 0.5f}));
        surfaces.commit();
        scene.light = lightAbove(4, 4);
        scene.surfaces = &surfaces;
    }
};

// A sphere of opacity 0.4 over 300 jittered strands of opacity 0.3, under a 4 x 4 light.
struct SphereAndHairScene
{
    SurfaceScene surfaces;
    BakeScene scene;

    SphereAndHairScene()
    {
        surfaces.addMesh(makeSphere({0, 2, 0}, 1.0, 3, Rgb{0.4f, 0.4f, 0.4f}));
        ProceduralHairDesc hair;
        hair.center = {0, 1, 0};
        hair.normal = {0, 1, 0};
        hair.size = {3, 3};
        hair.strandCount = 300;
        hair.length = 1.5;
        hair.directionJitter = 0.4;
        hair.opacity = Rgb{0.3f, 0.3f, 0.3f};
        surfaces.addCurves(makeProceduralHair(hair));
        surfaces.commit();
        scene.light = lightAbove(4, 4);
        scene.surfaces = &surfaces;
    }
};

} // namespace

TEST_CASE("Bake: a stack of semi-transparent quads gives the product of (1 - alpha) at every depth",
          "[bake][surface]")
{
    // Quads at y = 3, 2, 1 (depths 7, 8, 9 from the light at y = 10) with alpha 0.5, 0.2, 0.4,
    // wider than the light's window: every sample sees all three.
    SurfaceScene surfaces;
    const float alpha[3] = {0.5f, 0.2f, 0.4f};
    for (int k = 0; k < 3; ++k) {
        surfaces.addMesh(makeQuad({0, 3.0 - k, 0}, {0, 1, 0}, {10, 10}, Rgb{alpha[k], alpha[k], alpha[k]}));
    }
    surfaces.commit();
    BakeScene scene;
    scene.light = lightAbove(4, 4);
    scene.surfaces = &surfaces;
    const std::string path = tmpPath("stack.dtex");
    const BakeSummary summary = bake(scene, exactSettings(6, 5), path);
    CHECK(summary.pixels == 30);
    CHECK(summary.rays == 30 * 4);
    CHECK(summary.surface.hits == 30 * 4 * 3);
    CHECK(summary.maxCompressionError == 0.0);

    const DeepShadowMap map(path);
    REQUIRE(map.width() == 6);
    REQUIRE(map.channels() == 1);
    const double expected[4] = {1.0, 0.5, 0.5 * 0.8, 0.5 * 0.8 * 0.6};
    for (int j = 0; j < 5; ++j) {
        for (int i = 0; i < 6; ++i) {
            CHECK(map.pixelVisibility(i, j, 6.5) == Approx(expected[0]));
            CHECK(map.pixelVisibility(i, j, 7.5) == Approx(expected[1]));
            CHECK(map.pixelVisibility(i, j, 8.5) == Approx(expected[2]));
            CHECK(map.pixelVisibility(i, j, 100) == Approx(expected[3]));
            REQUIRE(map.pixelFunction(i, j).size() == 6); // two nodes a plane, nothing else
        }
    }
    // World-point lookups: a point between the planes at y = 2.5 is below the first one.
    CHECK(map.visibility(Vec3{0.3, 2.5, -0.7}) == Approx(expected[1]));
    CHECK(map.visibility(Vec3{-1.2, 1.5, 1.1}) == Approx(expected[2]));
    CHECK(map.visibility(Vec3{1.0, 0.0, 0.0}) == Approx(expected[3]));
    CHECK(map.visibility(Vec3{1.0, 5.0, 0.0}) == 1.0f);
}

TEST_CASE("Bake: a quad over half a pixel gives 1 - alpha / 2 behind it", "[bake][surface]")
{
    // One pixel of 2 x 2 world units; the quad covers world x in [0, 1] of it. With n x n
    // stratified samples and the edge on a stratum boundary, exactly half the samples see it.
    SurfaceScene surfaces;
    const float alpha = 0.6f;
    surfaces.addMesh(makeQuad({2.0, 3, 0}, {0, 1, 0}, {4, 4}, Rgb{alpha, alpha, alpha}));
    surfaces.commit();
    BakeScene scene;
    scene.light = lightAbove(2, 2);
    scene.surfaces = &surfaces;
    BakeSettings settings = exactSettings(1, 1);
    settings.samples = 8;
    bake(scene, settings, tmpPath("half.dtex"));
    const DeepShadowMap map(tmpPath("half.dtex"));
    CHECK(map.pixelVisibility(0, 0, 7.5) == Approx(1.0 - alpha / 2));
    CHECK(map.pixelVisibility(0, 0, 6.5) == 1.0f);
}

TEST_CASE("Bake: a hair strand of known width across a pixel gives its coverage, in every basis and shape",
          "[bake][curves]")
{
    // A strand of radius 0.1 and opacity 0.5 along z through a pixel 1 unit wide: it covers
    // 0.2 of the pixel, so V behind it is 1 - 0.2 * 0.5 = 0.9, up to stratified sampling noise
    // (32 x 32 samples: about 0.005). Counting a round strand's entry and exit as two
    // crossings would give 1 - 0.2 * 0.75 = 0.85; an opaque strand could not tell.
    // Every basis draws the same straight strand, from z = -2 to 2: well past the pixel's z
    // in [-0.5, 0.5].
    for (const auto& [basis, zs] : straightStrandsInEveryBasis()) {
        for (CurveShape shape : {CurveShape::Flat, CurveShape::Round}) {
            INFO(toString(basis) << (shape == CurveShape::Flat ? ", flat" : ", round"));
            CurveSet hair;
            hair.name = "strand";
            hair.shape = shape;
            hair.basis = basis;
            std::vector<float> strand;
            for (const float z : zs) {
                strand.insert(strand.end(), {0.1f, 3, z, 0.1f});
            }
            hair.addStrand(strand);
            hair.opacity = Rgb{0.5f, 0.5f, 0.5f};
            SurfaceScene surfaces;
            surfaces.addCurves(hair);
            surfaces.commit();
            const DeepShadowMap map(bakeOnePixel(surfaces, "strand.dtex"));
            CHECK(map.pixelVisibility(0, 0, 7.5) == Approx(0.9).margin(0.012));
        }
    }
}

TEST_CASE("Bake: a normal-oriented ribbon covers its width times the cosine of its turn, a Hermite strand its "
          "width",
          "[bake][curves]")
{
    // The strand of the test above (radius 0.1, opacity 0.5, along z through a 1-unit pixel),
    // as a ribbon whose normal n = (sin a, cos a, 0) is turned by a from the light's axis (-y):
    // seen from the light it is 0.2 cos a wide, so V = 1 - 0.1 cos a. At 90 degrees it is edge-on.
    struct Strand
    {
        CurveBasis basis;
        std::vector<float> zs, tangents; // tangents: Hermite's dz per vertex
    };
    std::vector<Strand> strands;
    for (const auto& [basis, zs] : straightStrandsInEveryBasis()) {
        if (basis != CurveBasis::Linear) { // Embree has no normal-oriented linear curves
            strands.push_back({basis, zs, {}});
        }
    }
    strands.push_back({CurveBasis::Hermite, {-2, 2}, {4, 4}}); // the straight line, at constant speed
    auto makeStrand = [](const Strand& s, CurveShape shape, const Vec3& normal) {
        CurveSet hair;
        hair.name = "ribbon";
        hair.shape = shape;
        hair.basis = s.basis;
        std::vector<float> strand;
        for (std::size_t k = 0; k < s.zs.size(); ++k) {
            strand.insert(strand.end(), {0.1f, 3, s.zs[k], 0.1f});
            if (shape == CurveShape::NormalOriented) {
                hair.normals.insert(hair.normals.end(),
                                    {float(normal.x), float(normal.y), float(normal.z)});
                if (s.basis == CurveBasis::Hermite) {
                    hair.normalDerivatives.insert(hair.normalDerivatives.end(), {0, 0, 0});
                }
            }
            if (s.basis == CurveBasis::Hermite) {
                hair.tangents.insert(hair.tangents.end(), {0, 0, s.tangents[k], 0});
            }
        }
        hair.addStrand(strand);
        hair.opacity = Rgb{0.5f, 0.5f, 0.5f};
        return hair;
    };
    auto coverage = [](CurveSet hair, const Matrix4& transform = Matrix4::identity()) {
        transformCurves(hair, transform);
        SurfaceScene surfaces;
        surfaces.addCurves(hair);
        surfaces.commit();
        return double(DeepShadowMap(bakeOnePixel(surfaces, "ribbon.dtex")).pixelVisibility(0, 0, 7.5));
    };
    const double pi = 3.14159265358979;
    for (const Strand& s : strands) {
        for (const double degrees : {0.0, 60.0, 90.0}) {
            INFO(toString(s.basis) << " ribbon turned " << degrees << " degrees");
            const double a = degrees * pi / 180;
            const double expected = 1.0 - 0.1 * std::cos(a);
            CHECK(coverage(makeStrand(s, CurveShape::NormalOriented, {std::sin(a), std::cos(a), 0})) ==
                  Approx(expected).margin(0.006));
        }
        if (s.basis == CurveBasis::Hermite) {
            for (CurveShape shape : {CurveShape::Flat, CurveShape::Round}) {
                INFO("Hermite, " << toString(shape));
                CHECK(coverage(makeStrand(s, shape, {})) == Approx(0.9).margin(0.012));
            }
        }
    }
    // A transform turns the normals with the strand: facing the light, then rotated 30 degrees
    // about the strand's axis (through the pixel's centre), 0.2 cos 30 wide.
    const Matrix4 turn = Matrix4::translate({0.1, 3, 0}) * Matrix4::rotate(30, {0, 0, 1}) *
                         Matrix4::translate({-0.1, -3, 0});
    CHECK(coverage(makeStrand(strands.back(), CurveShape::NormalOriented, {0, 1, 0}), turn) ==
          Approx(1.0 - 0.1 * std::cos(pi / 6)).margin(0.006));
    // What the shape and basis need, refused without it.
    CurveSet noNormals = makeStrand(strands.front(), CurveShape::Flat, {});
    noNormals.shape = CurveShape::NormalOriented;
    SurfaceScene surfaces;
    CHECK_THROWS_WITH(surfaces.addCurves(noNormals), Catch::Contains("normal-oriented curves need 3 normal floats"));
    CurveSet noTangents = makeStrand(strands.back(), CurveShape::Flat, {});
    noTangents.tangents.clear();
    CHECK_THROWS_WITH(surfaces.addCurves(noTangents), Catch::Contains("Hermite curves need 4 tangent"));
}

TEST_CASE("Bake: motion blur averages a moving surface over the shutter, in coverage and in depth",
          "[bake][motion]")
{
    // The 1-unit pixel under lightAbove(1, 1), 32 x 32 samples, each at its own time.
    auto bakeMoving = [](TriangleMesh mesh, int threads) {
        SurfaceScene surfaces;
        surfaces.addMesh(std::move(mesh));
        surfaces.commit();
        return bakeOnePixel(surfaces, "moving" + std::to_string(threads) + ".dtex", threads);
    };
    SECTION("an opaque quad sweeping across half the pixel covers a quarter of it on average")
    {
        // Its edge moves from x = 0.5 (the pixel's edge: nothing covered) to x = 0 (half
        // covered): coverage 0.5 t, whose mean over the shutter is 0.25.
        TriangleMesh quad = makeQuad({5.5, 3, 0}, {0, 1, 0}, {10, 10}, Rgb{1, 1, 1});
        quad.motion = {Matrix4::identity(), Matrix4::translate({-0.5, 0, 0})};
        const DeepShadowMap map(bakeMoving(quad, 1));
        CHECK(map.pixelVisibility(0, 0, 7.5) == Approx(0.75).margin(0.01));
        // Three placements, evenly spaced: there and back again, the same mean.
        quad.motion = {Matrix4::identity(), Matrix4::translate({-0.5, 0, 0}), Matrix4::identity()};
        const DeepShadowMap back(bakeMoving(quad, 1));
        CHECK(back.pixelVisibility(0, 0, 7.5) == Approx(0.75).margin(0.01));
        // Standing still at its first placement it covers nothing.
        quad.motion.clear();
        const DeepShadowMap still(bakeMoving(quad, 1));
        CHECK(still.pixelVisibility(0, 0, 7.5) == 1.0f);
    }
    SECTION("an opaque quad moving along the light's axis steps V down at every depth it visits")
    {
        // From y = 3 (depth 7) to y = 1 (depth 9) at constant speed: at depth z the fraction of
        // the shutter it spent above z is (z - 7) / 2, so V(z) = 1 - (z - 7) / 2 in between.
        TriangleMesh quad = makeQuad({0, 3, 0}, {0, 1, 0}, {10, 10}, Rgb{1, 1, 1});
        quad.motion = {Matrix4::identity(), Matrix4::translate({0, -2, 0})};
        const std::string one = bakeMoving(quad, 1);
        const DeepShadowMap map(one);
        for (const double z : {7.25, 7.5, 8.0, 8.5, 8.75}) {
            INFO("depth " << z);
            CHECK(map.pixelVisibility(0, 0, z) == Approx(1.0 - (z - 7.0) / 2.0).margin(0.01));
        }
        CHECK(map.pixelVisibility(0, 0, 6.9) == 1.0f);
        CHECK(map.pixelVisibility(0, 0, 9.1) == 0.0f);
        // Each sample's time depends on its pixel and index alone: any thread count, one file.
        const std::string two = bakeMoving(quad, 2);
        CHECK(readBytes(one) == readBytes(two));
    }
    SECTION("adaptive samples left coarse take one time from each quarter of the shutter")
    {
        // A half-transparent quad from depth 7 to 9: a sample at time t steps T to 0.5 at
        // 7 + 2t. Adaptive 2x2 to 4x4 with a threshold above the samples' spread (0.5) keeps
        // the pixel's 4 coarse samples; stratified in time, one falls in each quarter of the
        // shutter, so V is exactly 1 - 0.5 k / 4 at the quarters' depths, jitter or not.
        TriangleMesh quad = makeQuad({0, 3, 0}, {0, 1, 0}, {10, 10}, Rgb{0.5f, 0.5f, 0.5f});
        quad.motion = {Matrix4::identity(), Matrix4::translate({0, -2, 0})};
        SurfaceScene surfaces;
        surfaces.addMesh(std::move(quad));
        surfaces.commit();
        BakeScene scene;
        scene.light = lightAbove(1, 1);
        scene.surfaces = &surfaces;
        BakeSettings settings = exactSettings(1, 1);
        settings.samples = 4;
        settings.minSamples = 2;
        settings.refineThreshold = 0.7f;
        for (int seed = 0; seed < 8; ++seed) {
            settings.seed = static_cast<std::uint32_t>(seed);
            const BakeSummary summary = bake(scene, settings, tmpPath("moving_adaptive.dtex"));
            const DeepShadowMap map(tmpPath("moving_adaptive.dtex"));
            INFO("seed " << seed);
            CHECK(summary.refinedPixels == 0);
            CHECK(map.pixelVisibility(0, 0, 7.5) == Approx(0.875).margin(1e-6));
            CHECK(map.pixelVisibility(0, 0, 8.0) == Approx(0.75).margin(1e-6));
            CHECK(map.pixelVisibility(0, 0, 8.5) == Approx(0.625).margin(1e-6));
            CHECK(map.pixelVisibility(0, 0, 9.1) == Approx(0.5).margin(1e-6));
        }
    }
    SECTION("a motion of one placement, or with a non-finite transform, is refused")
    {
        TriangleMesh quad = makeQuad({0, 3, 0}, {0, 1, 0}, {10, 10}, Rgb{1, 1, 1});
        quad.motion = {Matrix4::identity()};
        SurfaceScene surfaces;
        CHECK_THROWS_WITH(surfaces.addMesh(quad), Catch::Contains("motion has 1 placements; expected 2 to 129"));
        quad.motion = {Matrix4::identity(), Matrix4::translate({NAN, 0, 0})};
        CHECK_THROWS_WITH(surfaces.addMesh(quad), Catch::Contains("motion placement 1"));
    }
}

TEST_CASE("Bake: a flat subdivision surface covers what its pinned control mesh covers", "[bake][subdivision]")
{
    // A 2 x 2 grid of quads over x in [0, 1], z in [-1, 1] at y = 3, opaque, pinned at its
    // boundary: it covers exactly half of the 1-unit pixel, whose left half is x < 0.
    TriangleMesh m;
    m.name = "grid";
    for (int j = 0; j <= 2; ++j) {
        for (int i = 0; i <= 2; ++i) {
            m.positions.insert(m.positions.end(), {0.5f * float(i), 3.0f, float(j - 1)});
        }
    }
    for (int j = 0; j < 2; ++j) {
        for (int i = 0; i < 2; ++i) {
            const std::uint32_t v = static_cast<std::uint32_t>(j * 3 + i);
            m.subdivision.faceSizes.push_back(4);
            m.subdivision.indices.insert(m.subdivision.indices.end(), {v, v + 1, v + 4, v + 3});
        }
    }
    m.subdivision.boundary = SubdivisionBoundary::PinBoundary;
    SurfaceScene surfaces;
    surfaces.addMesh(m);
    surfaces.commit();
    const DeepShadowMap map(bakeOnePixel(surfaces, "subdivision.dtex"));
    CHECK(map.pixelVisibility(0, 0, 7.5) == Approx(0.5).margin(0.01));
    CHECK(map.pixelVisibility(0, 0, 6.5) == 1.0f);
}

TEST_CASE("Bake: 1, 2 and 4 threads give byte-identical files", "[bake][determinism]")
{
    const SphereAndHairScene sphereAndHair;
    const BakeScene& scene = sphereAndHair.scene;
    BakeSettings settings;
    settings.width = 40;
    settings.height = 36;
    settings.samples = 3;
    settings.tileSize = 8;
    settings.epsilon = 0.01f;
    settings.filter = PixelFilter(FilterType::Gaussian, 2.0);
    settings.threads = 1;
    const BakeSummary one = bake(scene, settings, tmpPath("one.dtex"));
    settings.threads = 2;
    const BakeSummary two = bake(scene, settings, tmpPath("two.dtex"));
    settings.threads = 4; // more workers than this machine's cores: the ThreadSanitizer run's case
    bake(scene, settings, tmpPath("four.dtex"));
    CHECK(one.nodesAfterCompression == two.nodesAfterCompression);
    CHECK(readBytes(tmpPath("one.dtex")) == readBytes(tmpPath("four.dtex")));
    // The summary's error is the file's: measured here against a lossless bake.
    settings.epsilon = 0.0f;
    bake(scene, settings, tmpPath("lossless.dtex"));
    const double measured = mapDifference(DeepShadowMap(tmpPath("one.dtex")), DeepShadowMap(tmpPath("lossless.dtex")));
    CHECK(one.maxCompressionError <= 0.01 + 1e-6);
    CHECK(one.maxCompressionError == Approx(measured).margin(1e-6));
    CHECK(one.surface.hits > 0);
    CHECK(readBytes(tmpPath("one.dtex")) == readBytes(tmpPath("two.dtex")));
}

TEST_CASE("Bake: progress is reported per bucket; a failed bake leaves no file", "[bake]")
{
    HalfQuadScene half;
    const BakeScene& scene = half.scene;
    BakeSettings settings = exactSettings(8, 8);
    std::vector<std::size_t> seen;
    bake(scene, settings, tmpPath("progress.dtex"), [&](const BakeProgress& p) {
        seen.push_back(p.bucketsDone);
        CHECK(p.bucketsTotal == 4);
    });
    CHECK(seen == std::vector<std::size_t>{1, 2, 3, 4});

    const std::string path = tmpPath("never.dtex");
    std::filesystem::remove(path);
    CHECK_THROWS_AS(bake(scene, settings, path, [](const BakeProgress&) { throw ValueError("stop"); }), ValueError);
    CHECK_FALSE(std::filesystem::exists(path));
    for (const auto& entry : std::filesystem::directory_iterator(DSM_TEST_TMP_DIR)) {
        CHECK(entry.path().filename().string().rfind("never.dtex.partial", 0) == std::string::npos);
    }

    settings.samples = 0;
    CHECK_THROWS_WITH(bake(scene, settings, path), Catch::Contains("samples"));
    settings = exactSettings(8, 8);
    settings.filter = PixelFilter(FilterType::Box, 0.5);
    CHECK_THROWS_WITH(bake(scene, settings, path), Catch::Contains("filter width"));
}

TEST_CASE("Bake: one sample per pixel with a narrow triangle or Gaussian filter", "[bake]")
{
    // A sample on a pixel's edge would get weight 0 from these filters; samples lie strictly
    // inside their stratum, so every pixel keeps its own sample.
    HalfQuadScene half;
    const BakeScene& scene = half.scene;
    for (FilterType type : {FilterType::Triangle, FilterType::Gaussian, FilterType::Box}) {
        BakeSettings settings = exactSettings(64, 64);
        settings.samples = 1;
        settings.filter = PixelFilter(type, 1.0);
        for (std::uint32_t seed : {0u, 1u, 2u}) {
            settings.seed = seed;
            REQUIRE_NOTHROW(bake(scene, settings, tmpPath("one-sample.dtex")));
            const DeepShadowMap map(tmpPath("one-sample.dtex"));
            CHECK(map.pixelVisibility(0, 0, 8.0) == Approx(0.5));
        }
    }
}

TEST_CASE("Bake: huge filter footprints are refused, big buckets are split", "[bake]")
{
    HalfQuadScene half;
    const BakeScene& scene = half.scene;
    BakeSettings settings = exactSettings(8, 8);
    settings.samples = 64;
    settings.filter = PixelFilter(FilterType::Gaussian, 64);
    CHECK_THROWS_WITH(bake(scene, settings, tmpPath("huge.dtex")), Catch::Contains("narrower filter"));
    // 40 x 40 samples in 32-pixel tiles: the buckets shrink to fit the sample budget.
    settings = exactSettings(32, 32);
    settings.samples = 40;
    settings.tileSize = 32;
    std::size_t total = 0;
    bake(scene, settings, tmpPath("split.dtex"), [&](const BakeProgress& p) { total = p.bucketsTotal; });
    CHECK(total > 1);
    const DeepShadowMap map(tmpPath("split.dtex"));
    CHECK(map.pixelVisibility(31, 31, 8.0) == Approx(0.5));
}

TEST_CASE("Bake: an empty scene gives a fully lit map", "[bake]")
{
    BakeScene scene;
    scene.light = lightAbove(4, 4);
    const BakeSummary summary = bake(scene, exactSettings(5, 5), tmpPath("empty.dtex"));
    CHECK(summary.nodesAfterCompression == 0);
    const DeepShadowMap map(tmpPath("empty.dtex"));
    CHECK(map.pixelVisibility(2, 2, 5.0) == 1.0f);
}

namespace {

// The fraction of a tent's weight (centre c, radius r) that lies left of x, from the tent's
// formula (not PixelFilter).
double tentLeftFraction(double radius, double c, double x)
{
    const double s = (x - c) / radius;
    if (s <= -1.0) return 0.0;
    if (s >= 1.0) return 1.0;
    return s < 0.0 ? 0.5 * (1.0 + s) * (1.0 + s) : 1.0 - 0.5 * (1.0 - s) * (1.0 - s);
}

// An opaque quad at depth 7 covering raster x >= edge of a map as many pixels wide as its
// window is in world units (a pixel is a world unit; raster x grows towards world -x, see
// LightProjection).
struct EdgeScene
{
    SurfaceScene surfaces;
    BakeScene scene;
    explicit EdgeScene(double edge, double width = 16, double height = 16)
    {
        surfaces.addMesh(makeQuad({0.5 * width - edge - 100.0, 3, 0}, {0, 1, 0}, {200, 200}, Rgb{1, 1, 1}));
        surfaces.commit();
        scene.light = lightAbove(width, height);
        scene.surfaces = &surfaces;
    }
};

} // namespace

TEST_CASE("Bake: an edge inside a pixel gives the filter's analytic coverage in every pixel", "[bake][filter]")
{
    // The edge at raster x = 7.3 lies in pixel 7, next to the boundary of 4-pixel tiles, so a
    // wrong margin, bucket or weight index shows in some pixel. 16 x 16 samples at stratum
    // centres: the discrete sum differs from the continuous fraction by at most half a sample
    // column's weight over the footprint's (1/32 of a pixel's weight 1). Samples outside the
    // image are traced like any other, so footprints are never cut at the border.
    const double edge = 7.3;
    EdgeScene scene(edge);
    BakeSettings settings = exactSettings(16, 16);
    settings.samples = 16;
    settings.jitter = false;
    settings.tileSize = 4;
    struct Case
    {
        FilterType type;
        double width;
        double margin;
    };
    for (const Case& c : {Case{FilterType::Box, 1.0, 1.0 / 32}, Case{FilterType::Box, 3.0, 1.0 / 96 + 1e-6},
                          Case{FilterType::Triangle, 2.0, 1.0 / 32 + 1e-6}, Case{FilterType::Triangle, 4.0, 1.0 / 64 + 1e-6}}) {
        INFO(toString(c.type) << " width " << c.width);
        settings.filter = PixelFilter(c.type, c.width);
        bake(scene.scene, settings, tmpPath("edge.dtex"));
        const DeepShadowMap map(tmpPath("edge.dtex"));
        for (int i = 0; i < 16; ++i) {
            const double centre = i + 0.5;
            const double expected = c.type == FilterType::Box
                                        ? std::clamp((edge - (centre - 0.5 * c.width)) / c.width, 0.0, 1.0)
                                        : tentLeftFraction(0.5 * c.width, centre, edge);
            INFO("pixel " << i);
            CHECK(map.pixelVisibility(i, 5, 8.0) == Approx(expected).margin(c.margin));
        }
    }
}

TEST_CASE("Bake: a wider Gaussian gives a proportionally wider penumbra", "[bake][filter]")
{
    // The 10-90% rise of V across an opaque edge, in pixels, for Gaussians of width 8 and 16:
    // the width is the footprint, so doubling it doubles the penumbra (the Gaussian's falloff
    // used to be fixed per pixel^2, and beyond width 3 a wider filter was no softer). The
    // expected width is the 10-90% width of the step response of w(d) = exp(-2 (2d / W)^2) -
    // exp(-2), integrated here from that formula.
    auto expectedPenumbra = [](double width) {
        const int n = 100000;
        const double r = 0.5 * width, dx = 2.0 * r / n;
        std::vector<double> cumulative(n + 1, 0.0);
        for (int i = 0; i < n; ++i) {
            const double d = (-r + (i + 0.5) * dx) / r;
            cumulative[i + 1] = cumulative[i] + (std::exp(-2.0 * d * d) - std::exp(-2.0)) * dx;
        }
        double x10 = 0, x90 = 0;
        for (int i = 0; i <= n; ++i) {
            x10 = cumulative[i] < 0.1 * cumulative[n] ? -r + i * dx : x10;
            x90 = cumulative[i] < 0.9 * cumulative[n] ? -r + i * dx : x90;
        }
        return x90 - x10;
    };
    auto penumbra = [](double width) {
        EdgeScene scene(24.25, 48, 2);
        BakeSettings settings = exactSettings(48, 2);
        settings.samples = 8;
        settings.filter = PixelFilter(FilterType::Gaussian, width);
        bake(scene.scene, settings, tmpPath("penumbra.dtex"));
        const DeepShadowMap map(tmpPath("penumbra.dtex"));
        // V falls from 1 (left) to 0 (right) along a row; interpolate the crossings.
        auto crossing = [&](double level) {
            for (int i = 0; i + 1 < 48; ++i) {
                const double a = map.pixelVisibility(i, 1, 8.0), b = map.pixelVisibility(i + 1, 1, 8.0);
                if (a >= level && b < level) {
                    return i + (a - level) / (a - b);
                }
            }
            return -1.0;
        };
        return crossing(0.1) - crossing(0.9);
    };
    const double narrow = penumbra(8.0), wide = penumbra(16.0);
    INFO("penumbra " << narrow << " and " << wide << " pixels, expected " << expectedPenumbra(8.0) << " and "
                     << expectedPenumbra(16.0));
    CHECK(narrow == Approx(expectedPenumbra(8.0)).epsilon(0.05));
    CHECK(wide == Approx(expectedPenumbra(16.0)).epsilon(0.05));
    CHECK(wide / narrow == Approx(2.0).epsilon(0.05));
}

TEST_CASE("Bake: pixels do not depend on how the map is cut into buckets, under every filter", "[bake][filter]")
{
    // Buckets trace their filter's margin, and of a margin pixel only the samples that reach
    // the bucket: a sample skipped that a pixel weighs would change the pixels next to bucket
    // edges, which move with the tile size (4-pixel tiles make 8-pixel buckets, 32 one).
    const SphereAndHairScene sphereAndHair;
    for (const PixelFilter& filter :
         {PixelFilter(FilterType::Gaussian, 2.0), PixelFilter(FilterType::Gaussian, 3.0),
          PixelFilter(FilterType::Triangle, 2.0), PixelFilter(FilterType::Box, 3.0), PixelFilter(FilterType::Box, 2.0)}) {
        INFO(filter.toString());
        BakeSettings settings = exactSettings(30, 26);
        settings.samples = 3;
        settings.filter = filter;
        const BakeSummary small = bake(sphereAndHair.scene, settings, tmpPath("small_buckets.dtex"));
        settings.tileSize = 32;
        settings.threads = 2;
        const BakeSummary large = bake(sphereAndHair.scene, settings, tmpPath("large_buckets.dtex"));
        CHECK(small.rays > large.rays); // more bucket edges, more margin
        const DeepShadowMap a(tmpPath("small_buckets.dtex")), b(tmpPath("large_buckets.dtex"));
        int differing = 0, nonEmpty = 0;
        for (int j = 0; j < settings.height; ++j) {
            for (int i = 0; i < settings.width; ++i) {
                const VisibilityFunction f = a.pixelFunction(i, j);
                nonEmpty += !f.empty();
                differing += f != b.pixelFunction(i, j);
            }
        }
        CHECK(differing == 0);
        CHECK(nonEmpty > 100);
    }
}

TEST_CASE("Bake: a region bakes its pixels bit for bit as the whole map does, and nothing else", "[bake][region]")
{
    const SphereAndHairScene sphereAndHair;
    const BakeScene& scene = sphereAndHair.scene;
    BakeSettings settings;
    settings.width = 40;
    settings.height = 36;
    settings.samples = 2;
    settings.tileSize = 8;
    settings.filter = PixelFilter(FilterType::Gaussian, 2.0); // margins cross tile edges
    const BakeSummary whole = bake(scene, settings, tmpPath("whole.dtex"));
    settings.region = {13, 9, 21, 12}; // not tile-aligned: it cuts tiles x 8..24, y 8..16
    settings.threads = 2;
    const BakeSummary part = bake(scene, settings, tmpPath("part.dtex"));
    CHECK(part.pixels == 8 * 3);
    // Two buckets, x 13..16 and 16..21 (the tiles' columns), each with a pixel of margin all
    // round, at 2 x 2 samples: the margin is all that is traced beyond the region, and of a
    // margin pixel only the samples the Gaussian (radius 1) carries into the bucket: the
    // strata on its side (u > 1/2 left of it), half of an edge pixel's and one of a corner's.
    // A w x h bucket traces 4 w h + 2 (2 w + 2 h) + 4 = 4 (w + 1) (h + 1).
    CHECK(part.rays == (4u * (3 + 1) * (3 + 1) + 4u * (5 + 1) * (3 + 1)));
    CHECK(part.rays < whole.rays);
    const DeepShadowMap a(tmpPath("whole.dtex")), b(tmpPath("part.dtex"));
    int baked = 0, nonEmpty = 0;
    for (int j = 0; j < settings.height; ++j) {
        for (int i = 0; i < settings.width; ++i) {
            const bool inside = i >= 13 && i < 21 && j >= 9 && j < 12;
            const VisibilityFunction f = b.pixelFunction(i, j);
            if (inside) {
                ++baked;
                nonEmpty += !f.empty();
                CHECK(f == a.pixelFunction(i, j));
            } else {
                CHECK(f.empty());
            }
        }
    }
    CHECK(baked == 24);
    CHECK(nonEmpty > 12); // the region is in the sphere's and the hair's shadow
    bool recorded = false;
    for (const auto& [key, value] : b.header().metadata) {
        recorded = recorded || (key == "region" && value == "13 9 21 12");
    }
    CHECK(recorded);

    settings.region = {30, 0, 41, 8};
    CHECK_THROWS_WITH(bake(scene, settings, tmpPath("bad.dtex")), Catch::Contains("not inside the 40 x 36 map"));
    CHECK(!std::filesystem::exists(tmpPath("bad.dtex")));
}

namespace {

// Five strands 0.01 wide (two thirds of a map pixel at 64^2 over 1 unit), opacity 0.6, slanted
// across the light's window 0.2 apart over an opaque ground (depths 8.8 - 8.84 and 10): a hair
// edge scene, where only the pixels the strands cross need many samples.
struct StrandsScene
{
    SurfaceScene surfaces;
    BakeScene scene;
    StrandsScene()
    {
        for (int i = 0; i < 5; ++i) {
            TriangleMesh strand = makeQuad({-0.4 + 0.2 * i, 1.16 + 0.01 * i, 0.0}, {0, 1, 0}, {0.01, 1.2},
                                           Rgb{0.6f, 0.6f, 0.6f});
            transformMesh(strand, Matrix4::rotate(25.0, {0, 1, 0}));
            surfaces.addMesh(strand);
        }
        surfaces.addMesh(makeQuad({0, 0, 0}, {0, 1, 0}, {3, 3}, Rgb{1, 1, 1}));
        surfaces.commit();
        scene.light = lightAbove(1, 1);
        scene.surfaces = &surfaces;
    }
};

BakeSettings strandSettings(int samples, int minSamples)
{
    BakeSettings s = exactSettings(64, 64);
    s.tileSize = 16;
    s.samples = samples;
    s.minSamples = minSamples;
    s.refineThreshold = 0.01f;
    return s;
}

bool sameFunction(const VisibilityFunction& a, const VisibilityFunction& b)
{
    return a.channels() == b.channels() && a.depths() == b.depths() && a.valueData() == b.valueData();
}

} // namespace

TEST_CASE("Bake: adaptive samples keep a pixel's coarse samples, or add the rest of the full bake's, bit for bit",
          "[bake][adaptive]")
{
    // With a box filter one pixel wide a pixel merges its own samples only. A refined pixel is
    // the 8x8 map's, exactly: its 2x2 coarse samples are four of the 8x8 pattern's and the
    // other 60 are added. A pixel not refined is the mean of those four, which the test reads
    // from a 1-sample map at 8 times the resolution: without jitter its pixel centres are the
    // 8x8 pattern's samples. At threshold 0.01 the strands' pixels are refined; at 0.7, above
    // the strands' opacity, they stay coarse.
    const StrandsScene strands;
    BakeSettings fullSettings = strandSettings(8, 0), fineSettings = strandSettings(1, 0);
    fineSettings.width = fineSettings.height = 8 * 64;
    fineSettings.tileSize = 64;
    fullSettings.jitter = fineSettings.jitter = false;
    bake(strands.scene, fullSettings, tmpPath("strands8.dtex"));
    bake(strands.scene, fineSettings, tmpPath("strands1_512.dtex"));
    const DeepShadowMap full(tmpPath("strands8.dtex")), fine(tmpPath("strands1_512.dtex"));
    const SamplePattern pattern(8, fullSettings.seed, false);
    for (const float threshold : {0.01f, 0.7f}) {
        BakeSettings mixedSettings = strandSettings(8, 2);
        mixedSettings.jitter = false;
        mixedSettings.refineThreshold = threshold;
        const BakeSummary adaptive = bake(strands.scene, mixedSettings, tmpPath("strands28.dtex"));
        const DeepShadowMap mixed(tmpPath("strands28.dtex"));
        int fromFull = 0, fromCoarse = 0;
        double worst = 0.0;
        for (int j = 0; j < 64; ++j) {
            for (int i = 0; i < 64; ++i) {
                const VisibilityFunction m = mixed.pixelFunction(i, j);
                if (sameFunction(m, full.pixelFunction(i, j))) {
                    ++fromFull;
                    continue;
                }
                ++fromCoarse;
                for (double z = 8.705; z <= 10.5; z += 0.01) {
                    double coarse = 0.0;
                    for (int c = 0; c < 4; ++c) {
                        const int sample = pattern.nestedSample(i, j, 2, c);
                        coarse += 0.25 * fine.pixelVisibility(8 * i + sample % 8, 8 * j + sample / 8, z);
                    }
                    worst = std::max(worst, std::abs(coarse - double(m.evaluate(z))));
                }
            }
        }
        INFO("threshold " << threshold << ": refined " << adaptive.refinedPixels << ", the full bake's " << fromFull
                          << ", the coarse mean " << fromCoarse);
        CHECK(worst < 1e-5); // a pixel not refined is its coarse samples' mean (to float rounding of the rays)
        CHECK(static_cast<std::uint64_t>(fromFull) >= adaptive.refinedPixels);
        if (threshold < 0.1f) {
            CHECK(adaptive.refinedPixels > 200);
        } else {
            CHECK(fromCoarse > 300); // the strands' pixels (the ground alone is the same at any samples)
        }
        // Rays: the 2x2 coarse samples of each 16-pixel bucket and a ring around it, and 60
        // more per refined pixel (its 4 coarse samples are kept, not traced again).
        CHECK(adaptive.rays == 16u * 18u * 18u * 4u + 60u * adaptive.refinedPixels);
    }
}

TEST_CASE("Bake: adaptive samples refine every pixel whose coarse samples are far from the full bake",
          "[bake][adaptive]")
{
    // Jittered, as bakes are: a pixel not refined keeps its 2x2 coarse samples, which should
    // then be within 0.1 of the 8x8 map. A uniform 2x2 map is further than that in many
    // pixels, so the scene tests the choice. The choice sees coarse samples only: a strand
    // that slips between all the coarse samples of a pixel and its 8 neighbours is missed,
    // rarely (1 of 142 such pixels here).
    const StrandsScene strands;
    bake(strands.scene, strandSettings(2, 0), tmpPath("strands2j.dtex"));
    bake(strands.scene, strandSettings(8, 0), tmpPath("strands8j.dtex"));
    const BakeSummary adaptive = bake(strands.scene, strandSettings(8, 2), tmpPath("strands28j.dtex"));
    const DeepShadowMap coarse(tmpPath("strands2j.dtex")), full(tmpPath("strands8j.dtex")),
        mixed(tmpPath("strands28j.dtex"));
    auto gap = [](const VisibilityFunction& a, const VisibilityFunction& b) {
        double g = 0.0;
        for (double z = 8.7; z <= 10.5; z += 0.01) {
            g = std::max(g, std::abs(double(a.evaluate(z)) - double(b.evaluate(z))));
        }
        return g;
    };
    int farCoarse = 0, missed = 0;
    for (int j = 0; j < 64; ++j) {
        for (int i = 0; i < 64; ++i) {
            const VisibilityFunction m = mixed.pixelFunction(i, j), f = full.pixelFunction(i, j);
            farCoarse += gap(coarse.pixelFunction(i, j), f) > 0.1;
            missed += !sameFunction(m, f) && gap(m, f) > 0.1;
        }
    }
    INFO("refined " << adaptive.refinedPixels << ", missed " << missed << ", uniform 2x2 far off " << farCoarse);
    CHECK(farCoarse > 100);
    CHECK(missed <= farCoarse / 50);
    CHECK(adaptive.refinedPixels < 64u * 64u / 2u);
}

TEST_CASE("Bake: adaptive samples reach the full bake's error with fewer rays, the same for any thread count",
          "[bake][adaptive][determinism]")
{
    const StrandsScene strands;
    BakeSettings reference = strandSettings(32, 0);
    reference.filter = PixelFilter(FilterType::Gaussian, 2.0);
    reference.seed = 99;
    bake(strands.scene, reference, tmpPath("strands_ref.dtex"));
    BakeSettings uniform = strandSettings(8, 0), adaptive = strandSettings(8, 2);
    uniform.filter = adaptive.filter = reference.filter;
    adaptive.threads = 1;
    const BakeSummary u = bake(strands.scene, uniform, tmpPath("strands_u8.dtex"));
    const BakeSummary a = bake(strands.scene, adaptive, tmpPath("strands_a28.dtex"));
    adaptive.threads = 2;
    bake(strands.scene, adaptive, tmpPath("strands_a28_2.dtex"));
    CHECK(readBytes(tmpPath("strands_a28.dtex")) == readBytes(tmpPath("strands_a28_2.dtex")));
    // Other buckets, other bucket edges: the same pixels (a pixel's choice is its own).
    adaptive.tileSize = 8;
    bake(strands.scene, adaptive, tmpPath("strands_a28_t8.dtex"));
    {
        const DeepShadowMap t16(tmpPath("strands_a28.dtex")), t8(tmpPath("strands_a28_t8.dtex"));
        int same = 0;
        for (int j = 0; j < 64; ++j) {
            for (int i = 0; i < 64; ++i) {
                same += sameFunction(t16.pixelFunction(i, j), t8.pixelFunction(i, j));
            }
        }
        CHECK(same == 64 * 64);
    }

    // p99 of |V - V_reference| over every pixel at depths between the strands and the
    // ground where the reference is partly shadowed.
    const DeepShadowMap ref(tmpPath("strands_ref.dtex"));
    auto p99 = [&](const std::string& path) {
        const DeepShadowMap map(path);
        std::vector<double> errors;
        for (int j = 0; j < 64; ++j) {
            for (int i = 0; i < 64; ++i) {
                for (double z = 8.7; z < 10.5; z += 0.02) {
                    const double v = ref.pixelVisibility(i, j, z);
                    if (v > 0.01 && v < 0.99) {
                        errors.push_back(std::abs(map.pixelVisibility(i, j, z) - v));
                    }
                }
            }
        }
        REQUIRE(errors.size() > 1000);
        std::sort(errors.begin(), errors.end());
        return errors[static_cast<std::size_t>(0.99 * double(errors.size() - 1))];
    };
    const double eu = p99(tmpPath("strands_u8.dtex")), ea = p99(tmpPath("strands_a28.dtex"));
    INFO("uniform 8x8: p99 " << eu << ", " << u.rays << " rays; adaptive 2x2 to 8x8: p99 " << ea << ", " << a.rays
                             << " rays, " << a.refinedPixels << " pixels refined");
    CHECK(ea <= 1.1 * eu + 0.002);
    CHECK(double(a.rays) < 0.6 * double(u.rays));
}

TEST_CASE("Bake progress weighs buckets by their cost, so cheap buckets first do not fake a fast bake",
          "[bake][progress]")
{
    // A sphere over the bottom half of the map only (world z < 0 is the lower half of the
    // image under this light's up +z): the top half's 8 buckets cost almost nothing.
    SurfaceScene surfaces;
    surfaces.addMesh(makeSphere({0, 2, -1}, 0.9, 3, Rgb{0.4f, 0.4f, 0.4f}));
    surfaces.commit();
    BakeScene scene;
    scene.light = lightAbove(4, 4);
    scene.surfaces = &surfaces;
    BakeSettings s = exactSettings(64, 64);
    s.tileSize = 16;
    std::vector<BakeProgress> seen;
    bake(scene, s, tmpPath("progress.dtex"), [&](const BakeProgress& p) { seen.push_back(p); });
    REQUIRE(seen.size() == 16);
    for (std::size_t i = 1; i < seen.size(); ++i) {
        CHECK(seen[i].fraction >= seen[i - 1].fraction);
    }
    CHECK(seen.back().fraction == 1.0);
    // Half the buckets are done, but far less than half the work.
    INFO("fraction after the top half " << seen[7].fraction);
    CHECK(seen[7].bucketsDone == 8);
    CHECK(seen[7].fraction < 0.1);
    CHECK(seen[7].fraction > 0.0);
}

TEST_CASE("estimateBake: exact rays, and nodes and bytes near the bake's own", "[bake][estimate]")
{
    SphereAndHairScene s;
    for (const int samples : {1, 3}) {
        BakeSettings settings = exactSettings(48, 40);
        settings.samples = samples;
        settings.tileSize = 16;
        settings.epsilon = 0.01f;
        settings.filter = PixelFilter(FilterType::Gaussian, 2.0);
        const BakeEstimate e = estimateBake(s.scene, settings);
        const std::string path = tmpPath("estimate.dtex");
        const BakeSummary real = bake(s.scene, settings, path);
        INFO("samples " << samples << ": stored nodes " << e.storedNodes << " estimated, "
                        << real.nodesAfterCompression << " baked; file " << e.fileBytes << " estimated, "
                        << real.fileBytes << " written");
        CHECK(e.rays == real.rays);
        CHECK(e.pixels == real.pixels);
        CHECK(e.storedNodes > 0.4 * double(real.nodesAfterCompression));
        CHECK(e.storedNodes < 2.5 * double(real.nodesAfterCompression));
        CHECK(double(e.fileBytes) > 0.5 * double(real.fileBytes));
        CHECK(double(e.fileBytes) < 2.0 * double(real.fileBytes));
        CHECK(e.memoryBytes > 0);
    }
    // An empty scene: no nodes, a file of headers.
    BakeScene empty;
    empty.light = lightAbove(4, 4);
    const BakeEstimate none = estimateBake(empty, exactSettings(8, 8));
    CHECK(none.storedNodes == 0);
    CHECK(none.rays == 8 * 8 * 4);
}

TEST_CASE("Bake: a random cloud of small discs or spheres in a slab gives the Poisson answer beneath it",
          "[bake][points]")
{
    // 50,930 points of radius 0.02 uniform in an 8 x 1 x 8 slab: n pi r^2 d = 1 (n points per
    // unit volume, d the depth). A ray beneath misses each with probability 1 - pi r^2 / 64, so
    // with opacity a the mean V is E[(1 - a)^K], K ~ Poisson(1): exp(-a) (a = 0.5: 0.607;
    // a sphere's entry and exit counted twice would give exp(-0.75) = 0.472). Averaged over the
    // 2 x 2 window in the middle (32^2 pixels, 2 x 2 samples each: the cloud's own variation
    // over about 3,200 points there, 0.01, dominates), within 0.03.
    for (const PointShape shape : {PointShape::Disc, PointShape::Sphere}) {
        for (const float alpha : {1.0f, 0.5f}) {
            INFO((shape == PointShape::Disc ? "discs" : "spheres") << ", opacity " << alpha);
            PointSet cloud = makeRandomPoints(50930, {-4, 1, -4}, {4, 2, 4}, 0.02f, 11, shape);
            cloud.opacity = Rgb{alpha, alpha, alpha};
            SurfaceScene surfaces;
            surfaces.addPoints(cloud);
            surfaces.commit();
            BakeScene scene;
            scene.light = lightAbove(2, 2);
            scene.surfaces = &surfaces;
            BakeSettings settings = exactSettings(32, 32);
            settings.threads = 0;
            bake(scene, settings, tmpPath("cloud.dtex"));
            const DeepShadowMap map(tmpPath("cloud.dtex"));
            double mean = 0.0, above = 0.0;
            for (int j = 0; j < 32; ++j) {
                for (int i = 0; i < 32; ++i) {
                    mean += map.pixelVisibility(i, j, 9.5) / 1024.0; // beneath the slab (depth 8 to 9)
                    above += map.pixelVisibility(i, j, 7.9) / 1024.0;
                }
            }
            CHECK(mean == Approx(std::exp(-double(alpha))).margin(0.03));
            CHECK(above == 1.0);
        }
    }
}

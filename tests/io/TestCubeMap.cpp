// A point light's cube map read by DeepShadowMap, on hand-assembled faces (no bake): the face a
// point falls in, footprints read on the sphere, and files that only look like cube maps.

#include "core/Error.h"
#include "core/LightProjection.h"
#include "io/DeepShadowMap.h"
#include "io/DtexImageSet.h"
#include "io/DtexWriter.h"

#include "IoTestUtil.h"

#include <catch2/catch.hpp>

#include <cmath>
#include <functional>
#include <memory>
#include <random>

using namespace dsm;
using namespace dsm::test;

namespace {

constexpr int N = 32;
const Vec3 LIGHT(1.5, -2, 0.25);

LightDesc pointLight()
{
    LightDesc d;
    d.type = LightType::Point;
    d.from = LIGHT;
    d.nearDepth = 0.01;
    d.farDepth = 50;
    d.cubeOverlap = 4;
    return d;
}

// Six faces as the bake makes them, pixel (i, j) of face f holding pixel(f, i, j, u, v), u
// and v the tangents of the pixel's centre; written as an image set.
struct CubeFiles
{
    std::vector<std::unique_ptr<TempFile>> faces;
    TempFile set{"cube.dtex"};

    CubeFiles(const std::function<VisibilityFunction(int, double, double)>& pixel,
              const std::vector<std::string>& names = {"+x", "-x", "+y", "-y", "+z", "-z"}, int channels = 1,
              int orthographicFace = -1)
    {
        std::vector<std::pair<std::string, std::string>> images;
        for (int f = 0; f < CUBE_FACES; ++f) {
            faces.push_back(std::make_unique<TempFile>("cube_face" + std::to_string(f) + ".dtex"));
            LightDesc face = cubeFaceLight(pointLight(), f, N);
            if (f == orthographicFace) {
                face.type = LightType::Directional;
                face.size[0] = face.size[1] = 2.0;
            }
            const LightProjection light(face, N, N);
            DtexWriterSettings s = basicSettings(N, N, 8);
            s.channels = f == 3 ? channels : 1;
            s.worldToLight = light.worldToLight();
            s.lightToRaster = light.lightToRaster();
            DtexWriter writer(faces.back()->path, s);
            const double t = cubeFaceTangent(N, 4);
            for (int j = 0; j < N; ++j) {
                for (int i = 0; i < N; ++i) {
                    const double u = (2.0 * (i + 0.5) / N - 1.0) * t, v = (1.0 - 2.0 * (j + 0.5) / N) * t;
                    VisibilityFunction fn = pixel(f, u, v);
                    if (s.channels == 3) {
                        VisibilityFunction rgb(3);
                        for (std::size_t k = 0; k < fn.size(); ++k) {
                            const float value[3] = {fn.value(k, 0), fn.value(k, 0), fn.value(k, 0)};
                            rgb.append(fn.depth(k), value);
                        }
                        fn = rgb;
                    }
                    writer.writePixel(i, j, fn);
                }
            }
            writer.finish();
            images.emplace_back(names[static_cast<std::size_t>(f)], faces.back()->path);
        }
        writeDtexImageSet(set.path, images, false);
    }
};

// A step at face depth 1 down to 0.1 (f + 1): which face was read shows in the value.
VisibilityFunction faceStep(int f, double, double)
{
    VisibilityFunction fn(1);
    fn.appendUniform(1.0f, 1.0f);
    fn.appendUniform(1.0f, float(0.1 * (f + 1)));
    return fn;
}

} // namespace

TEST_CASE("Cube map: a world point reads the face of its dominant axis from the light, ties the earlier face",
          "[io][cube]")
{
    const CubeFiles cube(faceStep);
    const DeepShadowMap map(cube.set.path);
    REQUIRE(map.isCubeMap());
    LookupOptions point, wide;
    wide.filter = PixelFilter(FilterType::Box, 5.0);
    std::mt19937 rng(11);
    std::normal_distribution<double> n;
    for (int k = 0; k < 500; ++k) {
        const Vec3 d = normalize(Vec3(n(rng), n(rng), n(rng)));
        const int f = cubeFaceOf(d);
        INFO("direction " << d << ", face " << f);
        CHECK(map.cubeFaceOf(LIGHT + d * 3.0) == f);
        CHECK(map.worldToRaster(LIGHT + d * 3.0).face == f);
        const double depth = 3.0 * std::abs(dot(d, cubeFaceAxis(f)));
        const float expected = depth > 1.0 ? float(0.1 * (f + 1)) : 1.0f;
        if (std::abs(depth - 1.0) > 0.05) {
            CHECK(map.visibility(LIGHT + d * 3.0, point) == Approx(expected));
        }
        // A 5-pixel box reads the sphere through the point: every tap beyond the step when
        // the point is well beyond it.
        if (depth > 1.6) {
            CHECK(map.visibility(LIGHT + d * 3.0, wide) == Approx(expected));
        }
    }
    // On an edge or a corner the earlier face wins.
    CHECK(map.cubeFaceOf(LIGHT + Vec3(2, 2, 0)) == 0);
    CHECK(map.cubeFaceOf(LIGHT + Vec3(-2, 2, 2)) == 1);
    CHECK(map.cubeFaceOf(LIGHT + Vec3(0.5, 2, 2)) == 2);
    CHECK(map.cubeFaceOf(LIGHT + Vec3(0, -2, -2)) == 3);
    CHECK(map.visibility(LIGHT + Vec3(-2, -2, -2)) == Approx(0.2f));
    // The light's position itself and non-finite points do not crash.
    (void)map.visibility(LIGHT);
    (void)map.visibility(Vec3(NAN, 0, 0));
    // A face named: a plain perspective map of its own.
    DeepShadowMapOptions one;
    one.image = "-y";
    const DeepShadowMap minusY(cube.set.path, one);
    CHECK_FALSE(minusY.isCubeMap());
    CHECK(minusY.visibility(LIGHT + Vec3(0, -3, 0)) == Approx(0.4f));
    CHECK(minusY.visibility(LIGHT + Vec3(0, 3, 0)) == 1.0f); // behind the face: lit
}

TEST_CASE("Cube map: a footprint near a face's corner is read on the sphere, so a spherical shell shadows all of it",
          "[io][cube]")
{
    // A shell of radius 2 around the light: each pixel's step at the face depth where its
    // centre ray meets the sphere, 2 / sqrt(1 + u^2 + v^2).
    const CubeFiles cube([](int, double u, double v) {
        VisibilityFunction fn(1);
        const float z = float(2.0 / std::sqrt(1.0 + u * u + v * v));
        fn.appendUniform(z, 1.0f);
        fn.appendUniform(z, 0.25f);
        return fn;
    });
    const DeepShadowMap map(cube.set.path);
    LookupOptions wide;
    wide.filter = PixelFilter(FilterType::Box, 9.0); // wider than the overlap: narrowed at edges
    int corners = 0;
    for (int k = 0; k < 400; ++k) {
        const double a = 0.5 + 0.5 * (k % 20) / 20.0, b = 0.5 + 0.5 * (k / 20) / 20.0; // towards a corner
        for (int f = 0; f < CUBE_FACES; ++f) {
            const Vec3 axis = cubeFaceAxis(f);
            const Vec3 side = std::abs(axis.x) > 0 ? Vec3(0, 1, 0) : Vec3(1, 0, 0);
            const Vec3 d = normalize(axis + side * a + cross(axis, side) * b);
            INFO("face " << f << ", tangents " << a << ", " << b);
            // Just beyond the shell: the face's depth plane through the point would leave the
            // taps towards the face's middle in front of the shell, lit.
            CHECK(map.visibility(LIGHT + d * 2.06, wide) == Approx(0.25f));
            CHECK(map.visibility(LIGHT + d * 1.94, wide) == 1.0f);
            corners += a > 0.9 && b > 0.9;
        }
    }
    CHECK(corners > 0);
}

TEST_CASE("Cube map: six images that are not a point light's faces open as one image, or are refused",
          "[io][cube][errors]")
{
    SECTION("other names: the first image, not a cube")
    {
        const CubeFiles cube(faceStep, {"a", "b", "c", "d", "e", "f"});
        const DeepShadowMap map(cube.set.path);
        CHECK_FALSE(map.isCubeMap());
        CHECK(map.cubeFaceOf(LIGHT + Vec3(0, -3, 0)) == 0);
    }
    SECTION("the faces in another order: not a cube")
    {
        const CubeFiles cube(faceStep, {"-x", "+x", "+y", "-y", "+z", "-z"});
        CHECK_FALSE(DeepShadowMap(cube.set.path).isCubeMap());
    }
    SECTION("a face with other channels")
    {
        const CubeFiles cube(faceStep, {"+x", "-x", "+y", "-y", "+z", "-z"}, 3);
        CHECK_THROWS_WITH(DeepShadowMap(cube.set.path), Catch::Contains("\"-y\"") && Catch::Contains("channels"));
    }
    SECTION("an orthographic face")
    {
        const CubeFiles cube(faceStep, {"+x", "-x", "+y", "-y", "+z", "-z"}, 1, 4);
        CHECK_THROWS_AS(DeepShadowMap(cube.set.path), FormatError);
        CHECK_THROWS_WITH(DeepShadowMap(cube.set.path), Catch::Contains("not a perspective"));
    }
}

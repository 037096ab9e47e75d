// Bakes with volumes: surfaces and volumes merged per sample by the interpolated union.

#include "bake/Bake.h"
#include "io/DeepShadowMap.h"
#include "surface/Shapes.h"
#include "surface/SurfaceScene.h"
#include "volume/VdbVolumes.h"

#include <catch2/catch.hpp>

#include "BakeTestUtil.h"

#include <cmath>

using namespace dsm;
using namespace dsm::test;

namespace {

BakeSettings exact()
{
    BakeSettings s = exactSettings(4, 4);
    s.volumeStep = 0.01;
    return s;
}

// T of a homogeneous slab of extinction sigma over depths [a, b], seen at depth z.
double slab(double sigma, double a, double b, double z)
{
    return std::exp(-sigma * std::clamp(z - a, 0.0, b - a));
}

} // namespace

TEST_CASE("Bake: a volume behind, in front of and around a semi-transparent quad", "[bake][volume]")
{
    // The slab spans depths 6 to 8 (y from 4 down to 2); the quad (alpha 0.4) sits at depth 5
    // (in front), 7 (inside) or 9 (behind). At every depth the map holds the product.
    const double sigma = 0.8;
    for (double quadDepth : {5.0, 7.0, 9.0}) {
        SurfaceScene surfaces;
        surfaces.addMesh(makeQuad({0, 10 - quadDepth, 0}, {0, 1, 0}, {10, 10}, Rgb{0.4f, 0.4f, 0.4f}));
        surfaces.commit();
        VolumeScene volumes;
        BoxVolumeDesc box;
        box.min = {-5, 2, -5};
        box.max = {5, 4, 5};
        box.density = {float(sigma), float(sigma), float(sigma)};
        volumes.addBox(box);
        BakeScene scene;
        scene.light = lightAbove();
        scene.surfaces = &surfaces;
        scene.volumes = &volumes;
        const BakeSummary summary = bake(scene, exact(), tmpPath("around.dtex"));
        CHECK(summary.volume.samples > 0);
        const DeepShadowMap map(tmpPath("around.dtex"));
        INFO("quad at depth " << quadDepth);
        for (double z = 4.0; z <= 10.0; z += 0.173) {
            const double expected = slab(sigma, 6, 8, z) * (z >= quadDepth ? 0.6 : 1.0);
            // Linear between samples 0.01 apart: (sigma h)^2 / 8 = 8e-6.
            CHECK(map.pixelVisibility(1, 2, z) == Approx(expected).margin(1e-5));
        }
        // And through world-point lookups, a point inside the slab.
        CHECK(map.visibility(Vec3{0.2, 3.0, -0.3}) ==
              Approx(slab(sigma, 6, 8, 7.0) * (7.0 >= quadDepth ? 0.6 : 1.0)).margin(1e-5));
    }
}

TEST_CASE("Bake: volumes and surfaces give byte-identical files for 1 and 2 threads", "[bake][volume][determinism]")
{
    SurfaceScene surfaces;
    surfaces.addMesh(makeSphere({0.3, 2.5, 0}, 0.7, 3, Rgb{0.5f, 0.5f, 0.5f}));
    surfaces.commit();
    VolumeScene volumes;
    BoxVolumeDesc box;
    box.min = {-1, 1, -1};
    box.max = {1, 3, 1};
    box.density = {1.5f, 1.0f, 0.5f}; // RGB extinction: an RGB map
    box.transform = Matrix4::rotate(30, {0, 1, 1});
    volumes.addBox(box);
    BakeScene scene;
    scene.light = lightAbove();
    scene.surfaces = &surfaces;
    scene.volumes = &volumes;
    BakeSettings settings;
    settings.width = 24;
    settings.height = 20;
    settings.samples = 2;
    settings.tileSize = 8;
    settings.volumeStep = 0.05;
    settings.threads = 1;
    bake(scene, settings, tmpPath("vol1.dtex"));
    settings.threads = 2;
    const BakeSummary two = bake(scene, settings, tmpPath("vol2.dtex"));
    CHECK(two.channels == 3);
    CHECK(readBytes(tmpPath("vol1.dtex")) == readBytes(tmpPath("vol2.dtex")));
}

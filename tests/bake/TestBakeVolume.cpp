// Bakes with volumes: surfaces and volumes merged per sample by the interpolated union.

#include "bake/Bake.h"
#include "io/DeepShadowMap.h"
#include "surface/Shapes.h"
#include "surface/SurfaceScene.h"
#include "volume/ProceduralSmoke.h"
#include "volume/VdbVolumes.h"

#include <catch2/catch.hpp>

#include "BakeTestUtil.h"

#include <algorithm>
#include <cmath>
#include <vector>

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

TEST_CASE("Bake: volumes and surfaces give byte-identical files for 1, 2 and 4 threads", "[bake][volume][determinism]")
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
    settings.threads = 4;
    bake(scene, settings, tmpPath("vol4.dtex"));
    CHECK(two.channels == 3);
    CHECK(readBytes(tmpPath("vol1.dtex")) == readBytes(tmpPath("vol2.dtex")));
    CHECK(readBytes(tmpPath("vol1.dtex")) == readBytes(tmpPath("vol4.dtex")));
}

TEST_CASE("Bake: a smoke slab is within epsilon of exp(-sigma d) in both interpretations and both encodings, "
          "and the summary measures the file",
          "[bake][volume][compress]")
{
    // Density 1 over depths 6 to 8 (y 4 down to 2) at step 0.05: nodes exact, the chord
    // within (sigma h)^2 / 8 = 3.1e-4 of exp between them. A discrete map compressed as if
    // it were continuous read 1.000 at 0.1 into the slab (exact 0.905), 0.419 at 1.5 (0.223).
    VolumeScene volumes;
    BoxVolumeDesc box;
    box.min = {-5, 2, -5};
    box.max = {5, 4, 5};
    volumes.addBox(box);
    BakeScene scene;
    scene.light = lightAbove();
    scene.volumes = &volumes;
    BakeSettings settings = exactSettings(4, 4);
    settings.samples = 1;
    settings.volumeStep = 0.05;
    bake(scene, settings, tmpPath("slab-lossless.dtex")); // epsilon 0, continuous, float32
    const DeepShadowMap lossless(tmpPath("slab-lossless.dtex"));
    const float eps = 0.01f;
    for (Interpretation interpretation : {Interpretation::Continuous, Interpretation::Discrete}) {
        for (ValueEncoding encoding : {ValueEncoding::Float32, ValueEncoding::Float16}) {
            INFO(toString(interpretation) << ", " << toString(encoding));
            settings.epsilon = eps;
            settings.interpretation = interpretation;
            settings.valueEncoding = encoding;
            const BakeSummary summary = bake(scene, settings, tmpPath("slab.dtex"));
            const DeepShadowMap map(tmpPath("slab.dtex"));
            for (double z = 5.0; z <= 9.0; z += 0.0131) {
                const double exact = std::exp(-std::clamp(z - 6.0, 0.0, 2.0));
                REQUIRE(readStored(map.pixelFunction(1, 2), interpretation, z, false) ==
                        Approx(exact).margin(eps + 3.2e-4));
            }
            // The summary's error is the file's, measured here against the lossless map.
            const double measured = mapDifference(map, lossless);
            CHECK(summary.maxCompressionError <= eps + 1e-6);
            CHECK(summary.maxCompressionError == Approx(measured).margin(1e-6));
            CHECK(measured > 0.005); // the tolerance is used, not wasted
        }
    }
    // Float16 rounds by up to 2^-12: a tighter epsilon cannot be promised, and is refused.
    settings.epsilon = 0.0f;
    settings.valueEncoding = ValueEncoding::Float16;
    CHECK_THROWS_WITH(bake(scene, settings, tmpPath("slab-half0.dtex")), Catch::Contains("float16"));
    // A discrete staircase within 5e-5 would take 10,000 stairs per pixel: refused; at 0 it
    // keeps the input's nodes (no stairs added) and says how far off that is.
    settings.valueEncoding = ValueEncoding::Float32;
    settings.interpretation = Interpretation::Discrete;
    settings.epsilon = 5e-5f;
    CHECK_THROWS_WITH(bake(scene, settings, tmpPath("slab-fine.dtex")), Catch::Contains("discrete map"));
    settings.epsilon = 0.0f;
    const BakeSummary held = bake(scene, settings, tmpPath("slab-held.dtex"));
    CHECK(held.nodesAfterCompression <= held.nodesBeforeCompression);
    // Half the largest drop between nodes 0.05 apart: (1 - e^-0.05) / 2 = 0.0244.
    CHECK(held.maxCompressionError == Approx(0.5 * (1.0 - std::exp(-0.05))).epsilon(0.01));
}

TEST_CASE("Bake: a slab under a light a million units away keeps its depth precision", "[bake][volume][far]")
{
    // Float32 depths near 1e6 are 0.0625 apart: without a depth origin a 2-unit slab of
    // density 1 would be read up to 0.06 off. The map measures depth from just before the
    // scene, and its matrices carry that shift, so world-point lookups still work.
    VolumeScene volumes;
    BoxVolumeDesc box;
    box.min = {-5, 2, -5};
    box.max = {5, 4, 5};
    volumes.addBox(box);
    SurfaceScene surfaces; // and a quad of opacity 0.5 just 0.03 below the slab
    surfaces.addMesh(makeQuad({0, 1.97, 0}, {0, 1, 0}, {10, 10}, Rgb{0.5f, 0.5f, 0.5f}));
    surfaces.commit();
    BakeScene scene;
    scene.light = lightAbove();
    scene.light.from = {0, 1e6, 0};
    scene.light.farDepth = 2e6;
    scene.volumes = &volumes;
    scene.surfaces = &surfaces;
    BakeSettings settings = exactSettings(4, 4);
    settings.samples = 1;
    settings.volumeStep = 0.05;
    settings.epsilon = 0.01f;
    bake(scene, settings, tmpPath("far-slab.dtex"));
    const DeepShadowMap map(tmpPath("far-slab.dtex"));
    // World points at heights y: exact V = exp(-(4 - y) clamped to the slab) times the quad.
    for (double y = 4.5; y >= 1.0; y -= 0.0173) {
        const double exact = std::exp(-std::clamp(4.0 - y, 0.0, 2.0)) * (y < 1.97 ? 0.5 : 1.0);
        INFO("y " << y);
        if (std::abs(y - 1.97) > 1e-3) {
            REQUIRE(map.visibility(Vec3{0.3, y, -0.2}) == Approx(exact).margin(0.01 + 3.2e-4));
        }
    }
}

TEST_CASE("Bake: volume_step auto gives a coarse and a fine smoke their own steps, within budget of a fine bake",
          "[bake][volume][step]")
{
    // Two plumes under one light: voxel 0.08 at x = -0.8, and voxel 0.02 with noise 4x finer
    // at x = +0.8. One world step fine enough for the fine plume would sample the coarse one
    // about 4x more than it needs.
    ProceduralSmokeDesc coarse, fine;
    coarse.base = {-0.8, 0, 0};
    fine.base = {0.8, 0, 0};
    for (ProceduralSmokeDesc* d : {&coarse, &fine}) {
        d->height = 1.0;
        d->radius = 0.25;
        d->density = 8.0;
        d->noiseScale = 4.0;
    }
    coarse.voxelSize = 0.08;
    fine.voxelSize = 0.02;
    fine.noiseScale = 16.0;
    writeProceduralSmoke(tmpPath("auto_coarse.vdb"), coarse);
    writeProceduralSmoke(tmpPath("auto_fine.vdb"), fine);
    VolumeScene volumes;
    VdbVolumeDesc v;
    v.file = tmpPath("auto_coarse.vdb");
    volumes.addVdb(v);
    v.file = tmpPath("auto_fine.vdb");
    volumes.addVdb(v);
    BakeScene scene;
    scene.light = lightAbove(3.2, 1.6);
    scene.light.from = {0.3, 10, 0.2}; // a little off the grids' axes
    scene.volumes = &volumes;

    BakeSettings s = exactSettings(64, 32);
    s.epsilon = 0.01f; // the step's budget: half of it
    s.autoVolumeStep = true;
    BakeSettings resolved = s;
    const std::vector<VolumeStepChoice> choices = resolveAutoVolumeSteps(scene, resolved);
    REQUIRE(choices.size() == 2);
    REQUIRE(resolved.volumeSteps.size() == 2);
    INFO("steps " << resolved.volumeSteps[0] << " " << resolved.volumeSteps[1]);
    CHECK(resolved.volumeSteps[0] > 1.5 * resolved.volumeSteps[1]);
    CHECK(resolved.volumeStep == resolved.volumeSteps[1]);
    CHECK(choices[0].error <= 0.005);
    CHECK(choices[1].error <= 0.005);
    // Resolving again does nothing; bake() resolves by itself the same way.
    CHECK(resolveAutoVolumeSteps(scene, resolved).empty());
    const BakeSummary autoSummary = bake(scene, s, tmpPath("auto.dtex"));

    // One world step, the finest volume's, for both: more samples, no better where it counts.
    BakeSettings uniform = s;
    uniform.autoVolumeStep = false;
    uniform.volumeStep = resolved.volumeSteps[1];
    const BakeSummary uniformSummary = bake(scene, uniform, tmpPath("auto_uniform.dtex"));
    CHECK(double(autoSummary.volume.samples) < 0.8 * double(uniformSummary.volume.samples));

    // Against a bake at an eighth of each step, epsilon 0: the map error stays within the
    // step's budget plus epsilon (p99 over the pixels' depths where the plumes shadow).
    BakeSettings reference = s;
    reference.autoVolumeStep = false;
    reference.epsilon = 0.0f;
    reference.volumeSteps = {resolved.volumeSteps[0] / 8, resolved.volumeSteps[1] / 8};
    bake(scene, reference, tmpPath("auto_reference.dtex"));
    const DeepShadowMap a(tmpPath("auto.dtex")), r(tmpPath("auto_reference.dtex"));
    std::vector<double> errors;
    for (int j = 0; j < 32; ++j) {
        for (int i = 0; i < 64; ++i) {
            for (double z = 8.9; z <= 10.1; z += 0.01) {
                const double vr = r.pixelVisibility(i, j, z);
                if (vr < 0.99 && vr > 0.01) {
                    errors.push_back(std::abs(a.pixelVisibility(i, j, z) - vr));
                }
            }
        }
    }
    REQUIRE(errors.size() > 1000);
    std::sort(errors.begin(), errors.end());
    const double p99 = errors[static_cast<std::size_t>(0.99 * double(errors.size() - 1))];
    INFO("map error p99 " << p99 << " over " << errors.size() << " depths");
    CHECK(p99 <= 0.005 + 0.01);

    bool recorded = false;
    for (const auto& [key, value] : a.header().metadata) {
        recorded = recorded || (key == "bake" && value.find("volume steps auto (error 0.005)") != std::string::npos);
    }
    CHECK(recorded);
}

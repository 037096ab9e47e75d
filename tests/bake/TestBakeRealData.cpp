// Bakes that need ../shared/data (label realdata): users do not have these files.

#include "bake/Bake.h"
#include "io/DeepShadowMap.h"
#include "volume/VdbVolumes.h"

#include <catch2/catch.hpp>

#include "BakeTestUtil.h"

#include <filesystem>

using namespace dsm;
using namespace dsm::test;

TEST_CASE("Bake: the Houdini smoke plume gives sane visibility", "[bake][volume][realdata]")
{
    const std::string file = std::string(DSM_SHARED_DATA_DIR) + "/gaffer_smoke.vdb";
    if (!std::filesystem::exists(file)) {
        WARN("skipped: " << file << " is not here (shared test data)");
        return;
    }
    VolumeScene volumes;
    VdbVolumeDesc desc;
    desc.file = file;
    volumes.addVdb(desc);
    Vec3 lo, hi;
    volumes.bounds(lo, hi);
    // Look straight down at the plume through a window twice its footprint: the outer ring
    // of pixels sees no smoke.
    BakeScene scene;
    scene.light.from = {0.5 * (lo.x + hi.x), hi.y + 5, 0.5 * (lo.z + hi.z)};
    scene.light.to = {scene.light.from.x, lo.y, scene.light.from.z};
    scene.light.up = {0, 0, 1};
    scene.light.size[0] = 2.0 * (hi.x - lo.x);
    scene.light.size[1] = 2.0 * (hi.z - lo.z);
    scene.light.nearDepth = 0.1;
    scene.light.farDepth = hi.y - lo.y + 10;
    scene.volumes = &volumes;
    BakeSettings settings;
    settings.width = settings.height = 32;
    settings.samples = 2;
    settings.volumeStep = 0.25;
    settings.epsilon = 0.01f;
    const BakeSummary summary = bake(scene, settings, tmpPath("smoke.dtex"));
    CHECK(summary.volume.samples > 0);
    CHECK(summary.maxCompressionError <= 0.01 + 1e-6);
    const DeepShadowMap map(tmpPath("smoke.dtex"));
    // The summary's error is the file's: measured here against a lossless bake.
    settings.epsilon = 0.0f;
    bake(scene, settings, tmpPath("smoke-lossless.dtex"));
    CHECK(summary.maxCompressionError ==
          Approx(mapDifference(map, DeepShadowMap(tmpPath("smoke-lossless.dtex")))).margin(1e-6));
    map.validateAllTiles(); // depths sorted, values in [0, 1], no NaN
    int shadowed = 0;
    for (int j = 0; j < 32; ++j) {
        for (int i = 0; i < 32; ++i) {
            const VisibilityFunction f = map.pixelFunction(i, j);
            REQUIRE_NOTHROW(f.validate(0.0f)); // non-increasing, in [0, 1]
            const bool ring = i < 6 || j < 6 || i >= 26 || j >= 26;
            if (ring) {
                CHECK(map.pixelVisibility(i, j, 1e4) == 1.0f); // outside the plume's shadow
            }
            shadowed += map.pixelVisibility(i, j, 1e4) < 0.5f;
        }
    }
    CHECK(shadowed > 20); // the plume's core blocks most of the light
}

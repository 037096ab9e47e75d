// Real files from ../shared/data (ctest label realdata): a Houdini smoke plume, a level-set
// sphere and a tiny fog sphere. Skipped with a message when the data is not there.

#include "VolumeTestUtil.h"

#include "core/Error.h"

#include <catch2/catch.hpp>

#include <filesystem>

using namespace dsm;
using namespace dsm::test;

namespace {

std::string dataFile(const char* name)
{
    return std::string(DSM_SHARED_DATA_DIR) + "/" + name;
}

bool haveData(const std::string& path)
{
    if (!std::filesystem::exists(path)) {
        WARN("skipped: " << path << " is not there (real test data is for development machines only)");
        return false;
    }
    return true;
}

Vec3 centre(const Vec3& lo, const Vec3& hi)
{
    return (lo + hi) * 0.5;
}

} // namespace

TEST_CASE("Real data: rays through the Houdini smoke plume are sane", "[volume][realdata]")
{
    const std::string path = dataFile("gaffer_smoke.vdb");
    if (!haveData(path)) {
        return;
    }
    VolumeScene scene;
    VdbVolumeDesc d;
    d.file = path;
    std::string note;
    scene.addVdb(d, &note);
    CHECK(note.empty()); // float fog stored as half: nothing to convert
    Vec3 lo, hi;
    scene.bounds(lo, hi);
    REQUIRE(lo.x < hi.x);
    const double step = 0.5 * 0.476; // half a voxel, in world units
    auto marcher = scene.makeMarcher(step);
    VolumeMarchOptions full;
    full.skipEmptySpace = false;
    auto fullMarcher = scene.makeMarcher(step, full);
    VolumeTransmittanceBuilder builder(1);
    const int n = 40;
    int dark = 0, empty = 0, outside = 0;
    double worstSkipDifference = 0.0;
    for (int j = 0; j < n; ++j) {
        for (int i = 0; i < n; ++i) {
            // From the side (+x), over the plume's y-z extent and a margin around it.
            const double y = lo.y - 2.0 + (hi.y - lo.y + 4.0) * (i + 0.5) / n;
            const double z = lo.z - 2.0 + (hi.z - lo.z + 4.0) * (j + 0.5) / n;
            const Ray ray = makeRay(Vec3(lo.x - 5.0, y, z), Vec3(1, 0, 0));
            marcher->march(ray, builder);
            const TransmittanceFunction t = builder.finish();
            CHECK_NOTHROW(t.validate(0.0f)); // values in [0, 1], never increasing
            CHECK(valuesInUnitRange(t));
            const bool out = y < lo.y || y > hi.y || z < lo.z || z > hi.z;
            if (out) {
                ++outside;
                CHECK(t.empty()); // a ray that misses the plume stays at T = 1
            }
            empty += t.empty() ? 1 : 0;
            if (!t.empty() && t.value(t.size() - 1) < 0.5f) {
                ++dark;
            }
            fullMarcher->march(ray, builder);
            worstSkipDifference = std::max(worstSkipDifference, maxAbsDifference(t, builder.finish()));
        }
    }
    CHECK(outside > 0);
    CHECK(dark > 20);
    CHECK(empty < n * n);
    CHECK(marcher->stats().rays > 0);
    CHECK(marcher->stats().samples < fullMarcher->stats().samples);
    // Skipping inactive space changes nothing but the nodes near span boundaries.
    CHECK(worstSkipDifference < 1e-3);
}

TEST_CASE("Real data: the level-set sphere is refused or converted, and its grid is listed", "[volume][realdata]")
{
    const std::string path = dataFile("gaffer_sphere.vdb");
    if (!haveData(path)) {
        return;
    }
    VdbVolumeDesc d;
    d.file = path;
    VolumeScene scene;
    try {
        scene.addVdb(d);
        FAIL("the file has no grid 'density'");
    } catch (const SceneError& e) {
        CHECK(std::string(e.what()) ==
              "gaffer_sphere.vdb has no grid 'density'; it has: ls_sphere (float level set)");
    }
    d.grid = "ls_sphere";
    CHECK_THROWS_WITH(scene.addVdb(d), Catch::Contains("is a level set, not a density"));
    d.levelSet = LevelSetPolicy::ConvertToFog;
    std::string note;
    scene.addVdb(d, &note);
    CHECK(note.find("converted level set 'ls_sphere' in gaffer_sphere.vdb to fog") == 0);
    Vec3 lo, hi;
    scene.bounds(lo, hi);
    const Vec3 c = centre(lo, hi);
    const TransmittanceFunction t =
        marchRay(scene, makeRay(Vec3(c.x, c.y, lo.z - 1.0), Vec3(0, 0, 1)), 0.025);
    REQUIRE_NOTHROW(t.validate());
    CHECK(t.value(t.size() - 1) < 0.5f);
    CHECK(marchRay(scene, makeRay(Vec3(hi.x + 0.1, c.y, lo.z - 1.0), Vec3(0, 0, 1)), 0.025).empty());
}

TEST_CASE("Real data: the tiny fog sphere attenuates through its centre and not beside it", "[volume][realdata]")
{
    const std::string path = dataFile("gaffer_arnold_sphere.vdb");
    if (!haveData(path)) {
        return;
    }
    VolumeScene scene;
    VdbVolumeDesc d;
    d.file = path;
    scene.addVdb(d);
    Vec3 lo, hi;
    scene.bounds(lo, hi);
    const Vec3 c = centre(lo, hi);
    const TransmittanceFunction t = marchRay(scene, makeRay(Vec3(c.x, c.y, lo.z - 1.0), Vec3(0, 0, 1)), 0.1);
    REQUIRE_NOTHROW(t.validate());
    REQUIRE(!t.empty());
    CHECK(t.value(t.size() - 1) < 1.0f);
    CHECK(marchRay(scene, makeRay(Vec3(hi.x + 0.5, c.y, lo.z - 1.0), Vec3(0, 0, 1)), 0.1).empty());
    // Determinism on real data: two marchers, the same function.
    CHECK(marchRay(scene, makeRay(Vec3(c.x, c.y, lo.z - 1.0), Vec3(0, 0, 1)), 0.1) == t);
}

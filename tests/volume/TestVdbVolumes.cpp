// Loading: grid selection, value types, level sets, errors, bounds.

#include "TestGrids.h"
#include "VolumeTestUtil.h"

#include "core/Error.h"

#include <catch2/catch.hpp>

#include <cmath>
#include <fstream>
#include <limits>

using namespace dsm;
using namespace dsm::test;

namespace {

GridSpec constantSpec(const std::string& name, float value, Storage storage = Storage::Float)
{
    GridSpec g;
    g.name = name;
    g.voxelSize = 0.5;
    g.origin = Vec3(-5, -5, -5);
    g.hi[0] = g.hi[1] = g.hi[2] = 20;
    g.density = [value](const Vec3& index) { return value * static_cast<float>(1.0 + 0.01 * index.x); };
    g.storage = storage;
    return g;
}

/// What the loader says about a bad scene: the exception's message, or "" if none.
template <typename Exception>
std::string messageOf(const std::function<void()>& f)
{
    try {
        f();
    } catch (const Exception& e) {
        return e.what();
    }
    return "";
}

} // namespace

TEST_CASE("VolumeScene: a missing file is an IoError naming it", "[volume]")
{
    VolumeScene scene;
    VdbVolumeDesc d;
    d.file = gridTmpPath("no_such_smoke.vdb");
    const std::string msg = messageOf<IoError>([&] { scene.addVdb(d); });
    CHECK(msg.find("no_such_smoke.vdb") != std::string::npos);
    CHECK(msg.find("cannot open volume file") != std::string::npos);
    CHECK(msg.find("No such file") != std::string::npos);
    CHECK(scene.empty());
}

TEST_CASE("VolumeScene: a file that is not a VDB is a FormatError", "[volume]")
{
    const std::string path = gridTmpPath("not_a_vdb.vdb");
    std::ofstream(path) << "this is not an OpenVDB file\n";
    VolumeScene scene;
    VdbVolumeDesc d;
    d.file = path;
    const std::string msg = messageOf<FormatError>([&] { scene.addVdb(d); });
    CHECK(msg.find("not_a_vdb.vdb") != std::string::npos);
    CHECK(msg.find("not a readable OpenVDB file") != std::string::npos);
}

TEST_CASE("VolumeScene: a missing grid lists the grids there are", "[volume]")
{
    GridSpec vel;
    vel.name = "vel";
    vel.storage = Storage::Vec3;
    const std::string path = writeGrids("scene_smoke.vdb", {constantSpec("density", 1.0f), vel});
    VolumeScene scene;
    VdbVolumeDesc d;
    d.file = path;
    d.grid = "dens";
    const std::string msg = messageOf<SceneError>([&] { scene.addVdb(d); });
    CHECK(msg == "scene_smoke.vdb has no grid 'dens'; it has: density (float fog), vel (vec3s)");
    // And a vector grid is refused for what it holds.
    d.grid = "vel";
    const std::string vec = messageOf<SceneError>([&] { scene.addVdb(d); });
    CHECK(vec.find("grid 'vel' in scene_smoke.vdb holds vec3s values") != std::string::npos);
    CHECK(scene.empty());
    // The default grid name is "density".
    d.grid = VdbVolumeDesc().grid;
    scene.addVdb(d);
    CHECK(scene.size() == 1);
    CHECK(scene.channels() == 1);
}

TEST_CASE("VolumeScene: level sets are refused with a way out, or converted to fog", "[volume]")
{
    const std::string path = writeLevelSetSphere("scene_sphere.vdb", "ls_sphere", 1.0f, Vec3(0, 0, 0), 0.05f);
    VdbVolumeDesc d;
    d.file = path;
    d.grid = "ls_sphere";
    VolumeScene refused;
    const std::string msg = messageOf<SceneError>([&] { refused.addVdb(d); });
    CHECK(msg.find("grid 'ls_sphere' in scene_sphere.vdb is a level set, not a density") != std::string::npos);
    CHECK(msg.find("level_set: fog") != std::string::npos);
    CHECK(msg.find("sdfToFogVolume") != std::string::npos);

    d.levelSet = LevelSetPolicy::ConvertToFog;
    VolumeScene scene;
    std::string note;
    scene.addVdb(d, &note);
    CHECK(note.rfind("converted level set 'ls_sphere' in scene_sphere.vdb to fog", 0) == 0);
    // Through the centre: about 2 units of density 1 (the ramp takes a little at each side).
    const TransmittanceFunction t = marchRay(scene, makeRay(Vec3(0, 0, -3), Vec3(0, 0, 1)), 0.02);
    REQUIRE_NOTHROW(t.validate());
    CHECK(t.value(t.size() - 1) < std::exp(-1.8));
    CHECK(t.value(t.size() - 1) > std::exp(-2.0));
    // A ray past the sphere sees nothing.
    CHECK(marchRay(scene, makeRay(Vec3(1.5, 0, -3), Vec3(0, 0, 1)), 0.02).empty());
}

TEST_CASE("VolumeScene: double and half-stored grids load and march like float ones", "[volume]")
{
    const std::string path = writeGrids("scene_types.vdb", {constantSpec("f", 0.8f, Storage::Float),
                                                            constantSpec("h", 0.8f, Storage::Half),
                                                            constantSpec("d", 0.8f, Storage::Double)});
    const Ray ray = makeRay(Vec3(-4, -1, 0.3), Vec3(1, 0.2, 0.1), 0.0, 8.0);
    TransmittanceFunction result[3];
    int i = 0;
    for (const char* name : {"f", "h", "d"}) {
        VolumeScene scene;
        VdbVolumeDesc d;
        d.file = path;
        d.grid = name;
        std::string note;
        scene.addVdb(d, &note);
        CHECK((note.find("converted double grid") != std::string::npos) == (name[0] == 'd'));
        result[i++] = marchRay(scene, ray, 0.1);
    }
    REQUIRE(result[0].size() > 10);
    CHECK(result[2] == result[0]);                         // float -> double -> float is exact here
    CHECK(maxAbsDifference(result[1], result[0]) < 2e-3); // half keeps about 3 digits
    CHECK(maxAbsDifference(result[1], result[0]) > 0.0);
}

TEST_CASE("VolumeScene: NaN voxels and a non-zero background are read as 0, with a note", "[volume]")
{
    GridSpec g = constantSpec("density", 1.0f);
    g.density = [](const Vec3& index) {
        return index.x == 10 && index.y == 10 ? std::numeric_limits<float>::quiet_NaN() : 1.0f;
    };
    GridSpec bg = constantSpec("bg", 1.0f);
    bg.background = 0.5f;
    const std::string path = writeGrids("scene_nan.vdb", {g, bg});
    VolumeScene scene;
    VdbVolumeDesc d;
    d.file = path;
    std::string note;
    scene.addVdb(d, &note);
    CHECK(note.find("has 21 NaN values; they are read as 0") != std::string::npos);
    // Along the NaN column itself (index x = y = 10, world x = y = 0) the density is 0; a
    // quarter voxel aside, interpolation mixes it with its neighbours, without any NaN.
    CHECK(marchRay(scene, makeRay(Vec3(0, 0, -6), Vec3(0, 0, 1)), 0.1).empty());
    const TransmittanceFunction t = marchRay(scene, makeRay(Vec3(0.125, 0, -6), Vec3(0, 0, 1)), 0.1);
    REQUIRE(!t.empty());
    CHECK(valuesInUnitRange(t));
    CHECK_NOTHROW(t.validate());
    const double full = std::exp(-1.1 * 10.0); // about 1.1 over 10 units elsewhere
    CHECK(t.value(t.size() - 1) > full);
    d.grid = "bg";
    scene.addVdb(d, &note);
    CHECK(note.find("has background 0.5; inactive voxels are read as 0") != std::string::npos);
}

TEST_CASE("VolumeScene: invalid descriptions are refused with what was expected", "[volume]")
{
    const std::string path = writeGrids("scene_invalid.vdb", {constantSpec("density", 1.0f)});
    VolumeScene scene;
    VdbVolumeDesc d;
    d.file = path;
    d.densityScale = -1.0f;
    CHECK(messageOf<SceneError>([&] { scene.addVdb(d); }).find("density scale -1, expected a finite number >= 0") !=
          std::string::npos);
    d.densityScale = std::numeric_limits<float>::quiet_NaN();
    CHECK_THROWS_AS(scene.addVdb(d), SceneError);
    d.densityScale = 1.0f;
    d.color = {1.0f, -0.5f, 1.0f};
    CHECK_THROWS_AS(scene.addVdb(d), SceneError);
    d.color = {1.0f, 1.0f, 1.0f};
    d.transform = Matrix4::scale(Vec3(1, 0, 1));
    CHECK(messageOf<SceneError>([&] { scene.addVdb(d); }).find("singular") != std::string::npos);
    d.transform.m[3][2] = 0.5; // a projection
    CHECK(messageOf<SceneError>([&] { scene.addVdb(d); }).find("not affine") != std::string::npos);
    CHECK(scene.empty());

    BoxVolumeDesc b = box(Vec3(0, 0, 0), Vec3(1, 1, 1), 1.0f);
    b.density[1] = -2.0f;
    CHECK_THROWS_AS(scene.addBox(b), SceneError);
    b = box(Vec3(0, 0, 0), Vec3(1, -1, 1), 1.0f);
    CHECK_THROWS_AS(scene.addBox(b), SceneError);
    b = box(Vec3(0, 0, 0), Vec3(1, 1, std::numeric_limits<double>::infinity()), 1.0f);
    CHECK_THROWS_AS(scene.addBox(b), SceneError);
    CHECK(scene.empty());

    scene.addBox(box(Vec3(0, 0, 0), Vec3(1, 1, 1), 1.0f));
    CHECK_THROWS_AS(scene.makeMarcher(0.0), ValueError);
    CHECK_THROWS_AS(scene.makeMarcher(-0.1), ValueError);
    CHECK_THROWS_AS(scene.makeMarcher(std::numeric_limits<double>::quiet_NaN()), ValueError);
}

TEST_CASE("VolumeScene: bounds, size and description", "[volume]")
{
    VolumeScene scene;
    Vec3 lo, hi;
    scene.bounds(lo, hi);
    CHECK(lo.x > hi.x);
    CHECK(scene.empty());
    CHECK(scene.channels() == 1);

    BoxVolumeDesc b = box(Vec3(0, 0, 0), Vec3(1, 2, 3), 1.0f);
    b.transform = Matrix4::translate(Vec3(10, 0, 0));
    scene.addBox(b);
    scene.bounds(lo, hi);
    CHECK(lo == Vec3(10, 0, 0));
    CHECK(hi == Vec3(11, 2, 3));

    VdbVolumeDesc d;
    d.file = writeGrids("scene_bounds.vdb", {constantSpec("density", 1.0f)});
    d.transform = Matrix4::scale(Vec3(2, 2, 2));
    scene.addVdb(d);
    scene.bounds(lo, hi);
    // Voxels 0..20 at 0.5 from -5: density reaches one voxel beyond the centres, then x2.
    CHECK(lo.x == Approx(-11.0));
    CHECK(hi.x == Approx(11.0));
    CHECK(hi.z == Approx(11.0));
    CHECK(scene.size() == 2);
    const auto lines = scene.describe();
    REQUIRE(lines.size() == 2);
    CHECK(lines[1].find("9261 active voxels, voxel size 0.5") != std::string::npos);
}

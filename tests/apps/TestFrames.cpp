// Frame sequences end to end: $F and $F4 in a scene's paths and in -o, dsm bake --frames,
// what is kept between frames, and a missing frame's file.

#include "CliTestUtil.h"
#include "scene/SceneFile.h"

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

using namespace dsm;
using namespace dsm::test;

TEST_CASE("Frames: $F, $F4 and --frames ranges", "[apps][frames]")
{
    CHECK(substituteFrame("smoke.$F4.vdb", 42) == "smoke.0042.vdb");
    CHECK(substituteFrame("smoke.$F.vdb", 42) == "smoke.42.vdb");
    CHECK(substituteFrame("f$F2/$F3_$F9", 7) == "f07/007_000000007");
    CHECK(substituteFrame("$F4", 123456) == "123456"); // padding never cuts digits
    CHECK(substituteFrame("cost$$F.vdb", 3) == "cost$F.vdb");
    CHECK(substituteFrame("no frame $G", 3) == "no frame $G");
    CHECK(namesFrame("a.$F4.vdb"));
    CHECK(!namesFrame("a.$$F4.vdb"));
    CHECK(!namesFrame("a.vdb"));

    CHECK(parseFrameRange("1-4").frames() == std::vector<int>{1, 2, 3, 4});
    CHECK(parseFrameRange("10-20:5").frames() == std::vector<int>{10, 15, 20});
    CHECK(parseFrameRange("10-21:5").frames() == std::vector<int>{10, 15, 20});
    CHECK(parseFrameRange("7").frames() == std::vector<int>{7});
    CHECK_THROWS_WITH(parseFrameRange("4-1"), Catch::Contains("the last frame is before the first"));
    CHECK_THROWS_WITH(parseFrameRange("1-4:0"), Catch::Contains("the step must be at least 1"));
    CHECK_THROWS_WITH(parseFrameRange("a-4"), Catch::Contains("the first frame \"a\" is not a whole number"));
    CHECK_THROWS_WITH(parseFrameRange("1-"), Catch::Contains("the last frame \"\""));
    CHECK_THROWS_WITH(parseFrameRange("0-99999999"), Catch::Contains("more than a million frames"));
}

namespace {

// A square of @a size at height @a y as an ASCII PLY.
void writeQuadPly(const std::string& path, double y, double size)
{
    std::ostringstream os;
    const double h = size / 2;
    os << "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
       << "element face 2\nproperty list uchar int vertex_indices\nend_header\n"
       << -h << " " << y << " " << -h << "\n" << h << " " << y << " " << -h << "\n"
       << h << " " << y << " " << h << "\n" << -h << " " << y << " " << h << "\n"
       << "3 0 1 2\n3 0 2 3\n";
    writeText(path, os.str());
}

// A quad from @a plyFile (opacity 0.5), a static sphere and a static slab of smoke.
std::string framesScene(const std::string& plyFile)
{
    return R"({"light": {"type": "directional", "from": [0, 10, 0], "to": [0, 0, 0], "up": [0, 0, 1],
                         "size": [4, 4], "near": 5, "far": 15},
               "map": {"resolution": [24, 20], "samples": 2, "epsilon": 0.005, "volume_step": 0.05, "tile_size": 8},
               "objects": [
                 {"type": "mesh", "file": ")" +
           plyFile + R"(", "opacity": 0.5},
                 {"type": "sphere", "center": [0.8, -0.2, -0.8], "radius": 0.6, "opacity": 0.5},
                 {"type": "box_volume", "min": [-1.5, -1, -1.8], "max": [1.2, 0.5, 0.9], "density": 0.8}]})";
}

} // namespace

TEST_CASE("dsm bake --frames: every frame's map is the map of that frame baked alone, static parts kept",
          "[apps][frames]")
{
    const std::string folder = tmpPath("frames"), alone = tmpPath("frames-alone");
    std::filesystem::create_directories(folder);
    std::filesystem::create_directories(alone);
    // The quad grows and rises frame by frame: every map differs.
    for (int f = 1; f <= 3; ++f) {
        char name[64];
        std::snprintf(name, sizeof name, "/quad.%04d.ply", f);
        writeQuadPly(folder + name, 1.0 + 0.3 * f, 1.0 + 0.5 * f);
    }
    writeText(folder + "/scene.json", framesScene("quad.$F4.ply"));
    const RunResult r = runDsm("bake '" + folder + "/scene.json' --frames 1-3 -o '" + folder + "/map.$F4.dtex' --json");
    INFO(r.err);
    REQUIRE(r.code == 0);
    std::istringstream lines(r.out);
    std::string line;
    std::vector<nlohmann::json> summaries;
    while (std::getline(lines, line)) {
        summaries.push_back(nlohmann::json::parse(line));
    }
    REQUIRE(summaries.size() == 3);
    std::vector<std::string> maps;
    for (int f = 1; f <= 3; ++f) {
        const nlohmann::json& s = summaries[static_cast<std::size_t>(f - 1)];
        CHECK(s["frame"] == f);
        CHECK(s["reused"]["surfaces"] == false); // the quad's file changes every frame
        CHECK(s["reused"]["volumes"] == (f > 1)); // the slab does not
        char name[64];
        std::snprintf(name, sizeof name, "map.%04d.dtex", f);
        CHECK(s["output"] == folder + "/" + name);
        // The same frame from a scene that names its file, alone, in a scene file of the same
        // name (the map records it): byte for byte the sequence's map.
        char ply[64];
        std::snprintf(ply, sizeof ply, "/quad.%04d.ply", f);
        writeText(alone + "/scene.json", framesScene(folder + ply));
        const std::string single = alone + "/" + name;
        REQUIRE(runDsm("bake '" + alone + "/scene.json' -o '" + single + "' -q").code == 0);
        const std::string bytes = readText(folder + "/" + name);
        CHECK(bytes == readText(single));
        maps.push_back(bytes);
    }
    CHECK(maps[0] != maps[1]);
    CHECK(maps[1] != maps[2]);

    // Nothing animated: frames 2 and 3 keep both the surfaces (their BVH) and the volumes.
    writeText(folder + "/static.json", framesScene(folder + "/quad.0001.ply"));
    const RunResult still = runDsm("bake '" + folder + "/static.json' --frames 1-3 -o '" + folder +
                                   "/static.$F.dtex' --json");
    REQUIRE(still.code == 0);
    std::istringstream stillLines(still.out);
    int frame = 0;
    while (std::getline(stillLines, line)) {
        const nlohmann::json s = nlohmann::json::parse(line);
        CHECK(s["reused"]["surfaces"] == (frame > 0));
        CHECK(s["reused"]["volumes"] == (frame > 0));
        ++frame;
    }
    CHECK(frame == 3);
    CHECK(readText(folder + "/static.3.dtex") == readText(folder + "/static.1.dtex"));
}

TEST_CASE("dsm bake --frames: a missing frame names the frame and the path, and the frames before stay",
          "[apps][frames][errors]")
{
    const std::string folder = tmpPath("frames-missing");
    std::filesystem::create_directories(folder);
    writeQuadPly(folder + "/quad.1.ply", 1.5, 2.0);
    writeQuadPly(folder + "/quad.2.ply", 1.7, 2.0);
    writeText(folder + "/scene.json", framesScene("quad.$F.ply"));
    RunResult r = runDsm("bake '" + folder + "/scene.json' --frames 1-4 -o '" + folder + "/map.$F.dtex' -q");
    CHECK(r.code != 0);
    CHECK_THAT(r.err, Catch::Contains("objects[0].file: file \"quad.$F.ply\" at frame 3 (\"quad.3.ply\") does not exist"));
    CHECK(lineCount(r.err) == 1);
    CHECK(runDsm("info '" + folder + "/map.1.dtex'").code == 0);
    CHECK(runDsm("info '" + folder + "/map.2.dtex'").code == 0);
    CHECK(!std::filesystem::exists(folder + "/map.3.dtex"));

    // Frames without a frame in -o, a frame in -o or in the scene without --frames.
    r = runDsm("bake '" + folder + "/scene.json' --frames 1-2 -o '" + folder + "/map.dtex'");
    CHECK(r.code == 2);
    CHECK_THAT(r.err, Catch::Contains("is one file for 2 frames; name each frame's map with $F or $F4"));
    r = runDsm("bake '" + folder + "/scene.json' -o '" + folder + "/map.$F.dtex'");
    CHECK(r.code == 2);
    CHECK_THAT(r.err, Catch::Contains("names a frame ($F); give the frames with --frames A-B"));
    r = runDsm("bake '" + folder + "/scene.json' -o '" + folder + "/map.dtex'");
    CHECK(r.code != 0);
    CHECK_THAT(r.err, Catch::Contains("objects[0].file: file \"quad.$F.ply\" names a frame ($F); bake it with --frames"));
    r = runDsm("bake '" + folder + "/scene.json' --frames 2-1 -o '" + folder + "/map.$F.dtex'");
    CHECK(r.code == 2);
    CHECK_THAT(r.err, Catch::Contains("--frames 2-1: the last frame is before the first"));
}

TEST_CASE("dsm bake --frames on a scene that names no frame says every frame is the same map", "[apps][frames]")
{
    const std::string scene = tmpPath("frames-static.json");
    writeText(scene, R"({"light": {"from": [0, 10, 0], "to": [0, 0, 0], "size": [4, 4], "near": 1, "far": 20},
                        "map": {"resolution": [8, 8], "samples": 1},
                        "objects": [{"type": "quad", "center": [0, 0, 0], "normal": [0, 1, 0], "size": [2, 2]}]})");
    const RunResult r = runDsm("bake '" + scene + "' -o '" + tmpPath("frames-static.$F.dtex") + "' --frames 1-3 -q");
    CHECK(r.code == 0);
    CHECK(r.err == "dsm: warning: the scene names no frame ($F) in its data paths: the 3 frames are the same map\n");
}

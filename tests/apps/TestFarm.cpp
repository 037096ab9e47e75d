// dsm farm without a scheduler: the split (mapPart), the job list any farm manager can run,
// the dry run's batch scripts, and what is refused before anything is submitted. The real
// Slurm run is tests/farm/slurm_farm_test.sh.

#include "CliTestUtil.h"
#include "bake/Bake.h"
#include "core/Error.h"

#include <catch2/catch.hpp>

#include <filesystem>
#include <random>
#include <sstream>
#include <string>
#include <vector>

using namespace dsm;
using namespace dsm::test;

TEST_CASE("mapPart: N parts cover the map once, along tile edges, nearly square", "[apps][farm]")
{
    std::mt19937 rng(11);
    for (int trial = 0; trial < 300; ++trial) {
        const int tile = std::uniform_int_distribution<int>(1, 40)(rng);
        const int width = std::uniform_int_distribution<int>(1, 700)(rng);
        const int height = std::uniform_int_distribution<int>(1, 700)(rng);
        const int parts = std::uniform_int_distribution<int>(1, 24)(rng);
        const int tilesX = (width + tile - 1) / tile, tilesY = (height + tile - 1) / tile;
        INFO(width << " x " << height << " in tiles of " << tile << ", " << parts << " parts");
        bool possible = false;
        for (int c = 1; c <= parts; ++c) {
            possible = possible || (parts % c == 0 && c <= tilesX && parts / c <= tilesY);
        }
        if (!possible) {
            CHECK_THROWS_AS(mapPart(width, height, tile, 0, parts), ValueError);
            continue;
        }
        std::vector<int> owner(static_cast<std::size_t>(width) * height, 0);
        for (int k = 0; k < parts; ++k) {
            const PixelRect r = mapPart(width, height, tile, k, parts);
            REQUIRE(!r.empty());
            for (const int edge : {r.x0, r.y0}) {
                CHECK(edge % tile == 0);
            }
            CHECK((r.x1 == width || r.x1 % tile == 0));
            CHECK((r.y1 == height || r.y1 % tile == 0));
            for (int y = r.y0; y < r.y1; ++y) {
                for (int x = r.x0; x < r.x1; ++x) {
                    ++owner[static_cast<std::size_t>(y) * width + x];
                }
            }
        }
        CHECK(std::count(owner.begin(), owner.end(), 1) == static_cast<long>(owner.size()));
    }
    // A square map in 4 is cut in quarters, a wide one in a row.
    CHECK(mapPart(512, 512, 32, 3, 4) == PixelRect{256, 256, 512, 512});
    CHECK(mapPart(1024, 128, 32, 3, 4) == PixelRect{768, 0, 1024, 128});
    CHECK_THROWS_WITH(mapPart(64, 64, 32, 0, 9), Catch::Contains("too few to cut into 9 parts"));
}

namespace {

std::string farmScene(const std::string& cardFile)
{
    return R"({"light": {"type": "directional", "from": [0, 10, 0], "to": [0, 0, 0], "up": [0, 0, 1],
                         "size": [4, 4], "near": 5, "far": 15},
               "map": {"resolution": [40, 33], "samples": 2, "epsilon": 0.005, "tile_size": 8},
               "objects": [
                 {"type": "mesh", "file": ")" +
           cardFile + R"(", "opacity": 0.5},
                 {"type": "box_volume", "min": [-1.5, -1, -1.8], "max": [1.2, 0.5, 0.9], "density": 0.8}]})";
}

void writeCard(const std::string& path, double y)
{
    std::ostringstream os;
    os << "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
       << "element face 2\nproperty list uchar int vertex_indices\nend_header\n"
       << "-1 " << y << " -1\n1 " << y << " -1\n1 " << y << " 0.5\n-1 " << y << " 0.5\n3 0 1 2\n3 0 2 3\n";
    writeText(path, os.str());
}

} // namespace

TEST_CASE("dsm farm --jobs: the commands, run in order by a shell, bake every frame byte for byte", "[apps][farm]")
{
    const std::string folder = tmpPath("farm-jobs");
    std::filesystem::remove_all(folder);
    std::filesystem::create_directories(folder + "/ref");
    for (int f : {3, 5}) {
        writeCard(folder + "/card." + std::to_string(f) + ".ply", 1.0 + 0.4 * f);
    }
    writeText(folder + "/scene.json", farmScene("card.$F.ply"));
    const std::string jobs = folder + "/jobs.sh";
    RunResult r = runDsm("farm '" + folder + "/scene.json' -o '" + folder + "/map.$F4.dtex' --frames 3-5:2 --regions 6 "
                         "--threads 1 --jobs '" + jobs + "'");
    INFO(r.err);
    REQUIRE(r.code == 0);
    CHECK_THAT(r.out, Catch::Contains("12 bake commands, then 2 stitch commands"));
    const std::string lines = readText(jobs);
    CHECK(lineCount(lines) == 14);
    CHECK_THAT(lines, Catch::Contains("--frames 5 --part 6/6 -o '" + folder + "/map.0005.part6of6.dtex'"));
    REQUIRE(std::system(("bash -e '" + jobs + "' > /dev/null 2>&1").c_str()) == 0);
    REQUIRE(runDsm("bake '" + folder + "/scene.json' --frames 3-5:2 -o '" + folder + "/ref/map.$F4.dtex' -q").code == 0);
    for (const char* name : {"map.0003.dtex", "map.0005.dtex"}) {
        const bool identical = readText(folder + "/" + name) == readText(folder + "/ref/" + name);
        CHECK(identical);
    }
    CHECK(!std::filesystem::exists(folder + "/map.0003.part1of6.dtex")); // stitched, then removed
    // Everything is done: a second run has nothing left to give.
    r = runDsm("farm '" + folder + "/scene.json' -o '" + folder + "/map.$F4.dtex' --frames 3-5:2 --regions 6 --jobs '" +
               jobs + "'");
    CHECK(r.code == 0);
    CHECK_THAT(r.out, Catch::Contains("nothing to do"));
}

TEST_CASE("dsm farm --dry-run prints the job array and the stitch jobs, and submits nothing", "[apps][farm]")
{
    const std::string folder = tmpPath("farm-dry");
    std::filesystem::remove_all(folder);
    std::filesystem::create_directories(folder);
    writeCard(folder + "/card.ply", 1.5);
    writeText(folder + "/scene.json", farmScene("card.ply"));
    const RunResult r = runDsm("farm '" + folder + "/scene.json' -o '" + folder + "/map.$F4.dtex' --frames 1-2 "
                               "--regions 4 --partition render --sbatch-args '--mem=2G --time=10' --dry-run");
    INFO(r.err);
    REQUIRE(r.code == 0);
    CHECK_THAT(r.out, Catch::Contains("#SBATCH --array=0-7"));
    CHECK_THAT(r.out, Catch::Contains("7) exec "));
    CHECK_THAT(r.out, Catch::Contains("--frames 2 --part 4/4"));
    CHECK_THAT(r.out, Catch::Contains("sbatch --parsable '--partition=render' '--mem=2G' '--time=10' --dependency="
                                      "afterany:BAKE_JOB_4:BAKE_JOB_5:BAKE_JOB_6:BAKE_JOB_7"));
    CHECK_THAT(r.out, Catch::Contains("frame 2 cannot be stitched"));
    CHECK(!std::filesystem::exists(folder + "/map.farm"));
}

TEST_CASE("dsm farm refuses, before submitting anything, what its tasks could not bake", "[apps][farm][errors]")
{
    const std::string folder = tmpPath("farm-refuse");
    std::filesystem::remove_all(folder);
    std::filesystem::create_directories(folder);
    writeCard(folder + "/card.1.ply", 1.5);
    writeText(folder + "/scene.json", farmScene("card.$F.ply"));
    writeText(folder + "/point.json", R"({"light": {"type": "point", "from": [0, 5, 0], "near": 0.5, "far": 20},
                                         "map": {"resolution": 64}, "objects": []})");
    const std::string scene = "'" + folder + "/scene.json' ";
    const std::string out = " -o '" + folder + "/map.$F.dtex'";
    struct Case
    {
        std::string args, message;
    };
    const std::vector<Case> cases = {
        {scene + out + " --frames 1-2 --dry-run",
         "objects[0].file: file \"card.$F.ply\" at frame 2 (\"card.2.ply\") does not exist"},
        {scene + out + " --frames 1 --regions 30 --dry-run", "too few to cut into 30 parts"},
        {scene + " -o '" + folder + "/map.dtex' --frames 1-2 --dry-run", "is one file for 2 frames"},
        {scene + out + " --frames 1", "needs one of --slurm, --dry-run or --jobs FILE"},
        {scene + out + " --frames 1 --dry-run --slurm", "needs one of --slurm, --dry-run or --jobs FILE"},
        {"'" + folder + "/point.json' -o '" + folder + "/p.dtex' --regions 2 --dry-run", "six cube faces"},
        {scene + out + " --frames 2-1 --dry-run", "the last frame is before the first"},
        // A run that writes checks the maps' folder (a dry run writes nothing: tested below).
        {scene + " -o '" + folder + "/no-such-folder/map.$F.dtex' --frames 1 --jobs '" + folder + "/jobs.sh'",
         "does not exist"},
    };
    for (const Case& c : cases) {
        INFO(c.args);
        const RunResult r = runDsm("farm " + c.args);
        CHECK(r.code != 0);
        CHECK_THAT(r.err, Catch::Contains(c.message));
        CHECK(lineCount(r.err) == 1);
    }
    CHECK(!std::filesystem::exists(folder + "/map.farm"));
}

TEST_CASE("dsm farm --dry-run writes nothing, so a map folder not made yet is no error; its scripts' recovery line is "
          "the --slurm command with the jobs' dsm",
          "[apps][farm]")
{
    const std::string folder = tmpPath("farm-dry-later");
    std::filesystem::remove_all(folder);
    std::filesystem::create_directories(folder);
    writeCard(folder + "/card.ply", 1.5);
    writeText(folder + "/scene.json", farmScene("card.ply"));
    const RunResult r = runDsm("farm '" + folder + "/scene.json' -o '" + folder + "/maps/map.dtex' --regions 2 "
                               "--dry-run");
    INFO(r.err);
    REQUIRE(r.code == 0);
    CHECK_FALSE(std::filesystem::exists(folder + "/maps"));
    // The line a failed stitch prints: the same farm command with --slurm, run by the jobs' binary.
    const std::string dsm = std::filesystem::canonical(DSM_EXE).string();
    CHECK_THAT(r.out, Catch::Contains(dsm + " farm " + folder + "/scene.json -o " + folder +
                                      "/maps/map.dtex --regions 2 --slurm' >&2"));
    CHECK_THAT(r.out, !Catch::Contains("--dry-run' >&2"));
}

TEST_CASE("dsm farm --jobs says one command, not one commands", "[apps][farm]")
{
    const std::string folder = tmpPath("farm-one-job");
    std::filesystem::remove_all(folder);
    std::filesystem::create_directories(folder);
    writeCard(folder + "/card.ply", 1.5);
    writeText(folder + "/scene.json", farmScene("card.ply"));
    const RunResult r = runDsm("farm '" + folder + "/scene.json' -o '" + folder + "/map.dtex' --jobs '" + folder +
                               "/jobs.sh'");
    INFO(r.err);
    REQUIRE(r.code == 0);
    CHECK(r.out == "wrote " + folder + "/jobs.sh: 1 bake command, then 0 stitch commands\n");
}

// dsm bake end to end: its summary, progress and --json, --estimate and --quiet, volume steps,
// adaptive samples, the warnings, the fitted light and coloured shadows.

#include "CliFixtures.h"
#include "CliTestUtil.h"

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <map>
#include <regex>
#include <sstream>

using namespace dsm::test;
using nlohmann::json;

namespace {

// The slab scene's warnings: its quad and slab are wider than the window on purpose. The
// ground quad is not named: nothing partly outside the window lies behind it (docs/SCENE.md).
const std::string SLAB_WARNINGS =
    "dsm: warning: objects[0] (quad) reaches outside the light's 4 x 4 window (it needs 8 x 8 around the light's "
    "axis)\n"
    "dsm: warning: objects[1] (box_volume) reaches outside the light's 4 x 4 window (it needs 6 x 6 around the "
    "light's axis)\n";

// Four buckets of 8 x 8 pixels, a line at each when standard error is not a terminal.
const std::string FOUR_BUCKETS = "baking: 25% (1/4 buckets, T s, ETA T s)\n"
                                 "baking: 50% (2/4 buckets, T s, ETA T s)\n"
                                 "baking: 75% (3/4 buckets, T s, ETA T s)\n"
                                 "baking: 100% (4/4 buckets, T s, ETA T s)\n";

RunResult bakeSlab(const std::string& map, const std::string& options)
{
    return runDsm("bake '" + slabScene() + "' -o '" + map + "' " + options);
}

// The --json summary's timings are checked for their shape and left out of the comparison.
json withoutTimings(const json& summary)
{
    CHECK(summary["seconds"].get<double>() >= 0);
    CHECK(summary["cpu_seconds"]["bake"].get<double>() >= 0);
    CHECK(summary["cpu_seconds"]["before_bake"].get<double>() >= 0);
    CHECK(summary["cpu_seconds"].size() == 2);
    return withoutKeys(summary, {"seconds", "cpu_seconds"});
}

} // namespace

TEST_CASE("dsm bake prints a summary of the map it wrote", "[apps][bake]")
{
    const std::string map = tmpPath("bake.dtex");
    const RunResult r = bakeSlab(map, "--threads 2 --seed 3");
    INFO(r.err);
    REQUIRE(r.code == 0);
    // 16 x 16 pixels x 2 x 2 samples; the slab's 2 units at step 0.01 give 200 samples a ray.
    // Tiles are zstd-compressed by default: 414 KiB of evenly spaced nodes become 7.5 KiB.
    CHECK(maskTimes(r.out) == "baked " + map + ": 16 x 16, 1 channel\n"
                              "volume box 0: homogeneous box (-3, 1, -3) to (3, 3, 3), extinction 0.5\n"
                              "rays 1024, surface hits 2048, volume samples 205824\n"
                              "nodes 52480 before compression, 52480 after (100.0%), largest compression error 0 "
                              "(epsilon 0)\n"
                              "file 7.5 KiB, time T s\n");
}

TEST_CASE("dsm bake says its estimate, then its progress in lines when standard error is not a terminal",
          "[apps][bake]")
{
    const RunResult r = bakeSlab(tmpPath("bake-progress.dtex"), "");
    REQUIRE(r.code == 0);
    // The estimate comes before the bake: 1024 rays.
    CHECK(maskTimes(r.err) == SLAB_WARNINGS +
                                  "dsm: estimate: 0.00102 M rays, 0.21 M sample nodes, 0.0525 M stored nodes, file "
                                  "about 8.03 KiB, bake memory about 1.23 MiB\n" +
                                  FOUR_BUCKETS);
}

TEST_CASE("dsm bake --json prints the summary as one object and nothing else", "[apps][bake][json]")
{
    const std::string map = tmpPath("bake-json.dtex");
    const RunResult r = bakeSlab(map, "--json");
    REQUIRE(r.code == 0);
    CHECK(lineCount(r.out) == 1);
    CHECK(r.err == SLAB_WARNINGS); // no estimate, no progress
    const json expected = {{"channels", 1},
                           {"epsilon", 0.0},
                           {"file_bytes", std::filesystem::file_size(map)},
                           {"max_compression_error", 0.0},
                           {"min_samples", nullptr},
                           {"nodes_after_compression", 52480},
                           {"nodes_before_compression", 52480},
                           {"output", map},
                           {"rays", 1024},
                           {"refined_pixels", 0},
                           {"resolution", {16, 16}},
                           {"samples", 2},
                           {"surface_hits", 2048},
                           {"volume_samples", 205824},
                           {"volume_step", 0.01},
                           {"volume_steps", nullptr}};
    CHECK(withoutTimings(json::parse(r.out)) == expected);
}

TEST_CASE("dsm bake --estimate prints the estimate and bakes nothing", "[apps][bake][json]")
{
    const std::string map = tmpPath("estimate-only.dtex");
    std::filesystem::remove(map);
    const RunResult r = bakeSlab(map, "--estimate --json");
    REQUIRE(r.code == 0);
    // 1024 rays of 205 nodes each before the filter merges the 4 samples of a pixel.
    const json estimate = json::parse(r.out);
    CHECK(withoutKeys(estimate, {"file_bytes"}) == json{{"memory_bytes", 1293312},
                                                         {"pixels", 256},
                                                         {"rays", 1024},
                                                         {"sample_nodes", 209920.0},
                                                         {"stored_nodes", 52480.0}});
    CHECK(!std::filesystem::exists(map));
    // The file it estimates, against the file baked (within the 20% the estimate promises).
    REQUIRE(bakeSlab(map, "-q").code == 0);
    CHECK(double(estimate["file_bytes"]) == Approx(double(std::filesystem::file_size(map))).epsilon(0.2));
    // No output is needed for an estimate, and none is written; a bake without one is refused.
    const RunResult bare = runDsm("bake '" + slabScene() + "' --estimate --json");
    CHECK(bare.code == 0);
    CHECK(json::parse(bare.out) == estimate);
    const RunResult none = runDsm("bake '" + slabScene() + "' -q");
    CHECK(none.code == 2);
    CHECK(none.err == "dsm: --output is required (see dsm bake --help)\n");
}

TEST_CASE("dsm bake --estimate's file is within 20% of the map baked, compressed or not, for surfaces, smoke, "
          "hair, point lights and mip levels",
          "[apps][bake][json]")
{
    // Each scene's map block and objects, under a light from above; the 20% is the promise
    // docs/BAKE.md makes, checked against the file the same command then writes.
    const std::string light = R"("light": {"from": [0.4, 6, 0.3], "to": [0, 0, 0], "up": [0, 0, 1]})";
    const std::string ground = R"({"type": "quad", "center": [0, 0, 0], "normal": [0, 1, 0], "size": [8, 8]})";
    const std::string ball = R"({"type": "sphere", "center": [0, 1, 0], "radius": 0.6, "opacity": 0.7})";
    const std::string smoke = R"({"type": "box_volume", "min": [-1.5, 0.2, -1.5], "max": [1.5, 2.5, 1.5], "density": 2})";
    const std::vector<std::pair<std::string, std::string>> scenes = {
        {"zstd", "{" + light + R"(, "map": {"resolution": 128}, "objects": [)" + ground + "," + ball + "," + smoke + "]}"},
        {"none", "{" + light + R"(, "map": {"resolution": 128, "compression": "none"}, "objects": [)" + ground + "," +
                     ball + "," + smoke + "]}"},
        {"zlib", "{" + light + R"(, "map": {"resolution": 96, "compression": "zlib", "epsilon": 0.002}, "objects": [)" +
                     ground + "," + ball + "]}"},
        {"mip", "{" + light + R"(, "map": {"resolution": 64, "mipmap": true, "samples": 2}, "objects": [)" + ground +
                    "," + smoke + "]}"},
        {"point", R"({"light": {"type": "point", "from": [0, 2, 0], "near": 0.05, "far": 20},
                      "map": {"resolution": 48, "samples": 2}, "objects": [)" +
                      ground + "," + ball + "]}"},
        {"particles", "{" + light + R"(, "map": {"resolution": 96}, "objects": [)" + ground +
                          R"(, {"type": "points", "radius": 0.03, "opacity": 0.3,
                                "random": {"count": 3000, "min": [-1, 0.5, -1], "max": [1, 1.5, 1], "seed": 2}}]})"}};
    for (const auto& [name, text] : scenes) {
        INFO(name);
        const std::string scene = tmpPath("estimate-" + name + ".json");
        const std::string map = tmpPath("estimate-" + name + ".dtex");
        writeText(scene, text);
        const RunResult e = runDsm("bake '" + scene + "' --estimate --json");
        INFO(e.err);
        REQUIRE(e.code == 0);
        const RunResult b = runDsm("bake '" + scene + "' -o '" + map + "' -q");
        INFO(b.err);
        REQUIRE(b.code == 0);
        const double estimated = json::parse(e.out)["file_bytes"].get<double>();
        const double actual = double(std::filesystem::file_size(map));
        CHECK(estimated >= 0.8 * actual);
        CHECK(estimated <= 1.2 * actual);
    }
}

TEST_CASE("dsm bake --quiet prints only warnings", "[apps][bake]")
{
    const RunResult r = bakeSlab(tmpPath("bake-quiet.dtex"), "-q");
    CHECK(r.code == 0);
    CHECK(r.out.empty());
    CHECK(r.err == SLAB_WARNINGS);
}

TEST_CASE("dsm bake refuses a map name that is not .dtex, writing nothing", "[apps][bake][errors]")
{
    const std::string map = tmpPath("map.exr");
    const RunResult r = bakeSlab(map, "");
    CHECK(r.code == 2);
    CHECK(r.err == "dsm: -o " + map + ": maps are written as .dtex files (see dsm bake --help)\n");
    CHECK(!std::filesystem::exists(map));
}

TEST_CASE("dsm bake --step auto says each volume's step", "[apps][bake][step]")
{
    const RunResult r = bakeSlab(tmpPath("slab-auto.dtex"), "--step auto");
    INFO(r.err);
    REQUIRE(r.code == 0);
    // The slab is a box: constant extinction, integrated exactly between its faces, so one
    // step across its whole diagonal (sqrt(6^2 + 2^2 + 6^2)) will do.
    CHECK(maskTimes(r.err) == "dsm: volume step auto: box 0 8.718 (constant extinction, exact at any step)\n"
                              "dsm: volume steps chosen in T s\n" +
                                  SLAB_WARNINGS +
                                  "dsm: estimate: 0.00102 M rays, 0.00614 M sample nodes, 0.00154 M stored nodes, "
                                  "file about 2.04 KiB, bake memory about 69 KiB\n" +
                                  FOUR_BUCKETS);
}

TEST_CASE("dsm bake --step auto: the slab's map is exact", "[apps][bake][step]")
{
    const std::string map = tmpPath("slab-auto-exact.dtex");
    REQUIRE(bakeSlab(map, "--step auto -q").code == 0);
    const RunResult r = runDsm("lookup '" + map + "' --world 0.3 0 0.2");
    REQUIRE(r.code == 0);
    CHECK(std::stod(r.out) == Approx(BEHIND_BOTH).margin(1e-4));
}

TEST_CASE("dsm bake --step auto is recorded in the map's bake settings", "[apps][bake][step]")
{
    const std::string map = tmpPath("slab-auto-recorded.dtex");
    REQUIRE(bakeSlab(map, "--step auto -q").code == 0);
    const RunResult r = runDsm("info '" + map + "' --json");
    REQUIRE(r.code == 0);
    // Epsilon 0: the error budget is the floor, 0.0005.
    CHECK(json::parse(r.out)["metadata"]["bake"] ==
          "samples 2x2, filter box 1, epsilon 0, volume steps auto (error 0.0005) 8.7178, cutoff 0, seed 0");
}

TEST_CASE("dsm bake refuses a --step that is not auto or a positive number, writing nothing", "[apps][bake][step]")
{
    const std::string map = tmpPath("slab-bad-step.dtex");
    std::filesystem::remove(map);
    for (const char* bad : {"fine", "-1", "0", "1e999", ""}) {
        const RunResult r = bakeSlab(map, std::string("--step '") + bad + "'");
        INFO("--step '" << bad << "'");
        CHECK(r.code == 2);
        CHECK(r.err == std::string("dsm: --step is '") + bad +
                           "'; expected auto or a number of world units > 0 (see dsm bake --help)\n");
        CHECK(!std::filesystem::exists(map));
    }
}

TEST_CASE("dsm bake --min-samples says in the summary how many pixels it refined", "[apps][bake][adaptive]")
{
    const std::string map = tmpPath("slab-adaptive.dtex");
    const RunResult r = bakeSlab(map, "--samples 4 --min-samples 1");
    INFO(r.err);
    REQUIRE(r.code == 0);
    // Quads and a slab that cover every sample alike: nothing to refine. One ray a pixel,
    // 20 x 20 pixels with the box filter's margin.
    CHECK(maskTimes(r.out) == "baked " + map + ": 16 x 16, 1 channel\n"
                              "volume box 0: homogeneous box (-3, 1, -3) to (3, 3, 3), extinction 0.5\n"
                              "rays 400, surface hits 800, volume samples 80400\n"
                              "adaptive samples 1x1 to 4x4: 0 of 256 pixels refined (0.0%)\n"
                              "nodes 52480 before compression, 52480 after (100.0%), largest compression error 0 "
                              "(epsilon 0)\n"
                              "file 7.52 KiB, time T s\n");
}

TEST_CASE("dsm bake --min-samples: the map is exact where nothing needed refining", "[apps][bake][adaptive]")
{
    const std::string map = tmpPath("slab-adaptive-exact.dtex");
    REQUIRE(bakeSlab(map, "--samples 4 --min-samples 1 -q").code == 0);
    const RunResult r = runDsm("lookup '" + map + "' --world 0.3 0 0.2");
    REQUIRE(r.code == 0);
    CHECK(std::stod(r.out) == Approx(BEHIND_BOTH).margin(1e-4));
}

TEST_CASE("dsm bake refuses --min-samples not below --samples, writing nothing", "[apps][bake][adaptive]")
{
    const std::string map = tmpPath("slab-adaptive-bad.dtex");
    const RunResult r = bakeSlab(map, "--samples 4 --min-samples 4");
    CHECK(r.code == 2);
    CHECK(r.err == "dsm: --min-samples is 4 but samples is 4; adaptive sampling refines from fewer samples to more "
                   "(see dsm bake --help)\n");
    CHECK(!std::filesystem::exists(map));
}

TEST_CASE("dsm bake warns, even with --quiet, when the light misses everything", "[apps][bake][warnings]")
{
    const std::string scene = tmpPath("miss.json");
    writeText(scene, R"({"light": {"type": "directional", "from": [50, 10, 0], "to": [50, 0, 0], "up": [0, 0, 1],
                                   "size": [2, 2]},
                         "map": {"resolution": [8, 8]},
                         "objects": [{"type": "quad", "center": [0, 0, 0], "size": [1, 1]}]})");
    const RunResult r = runDsm("bake '" + scene + "' -o '" + tmpPath("miss.dtex") + "' -q");
    CHECK(r.code == 0);
    CHECK(r.err == "dsm: warning: objects[0] (quad) is outside the light's window: it casts no shadow in the map\n"
                   "dsm: warning: no light ray met a surface or a volume: the map is empty; check the light's from, "
                   "to and size\n");
}

TEST_CASE("dsm bake warns, even with --quiet, when a spot light's fov looks like radians", "[apps][bake][warnings]")
{
    const std::string scene = tmpPath("radians.json");
    writeText(scene, R"({"light": {"type": "spot", "from": [0, 5, 0], "to": [0, 0, 0], "up": [0, 0, 1], "fov": 0.8},
                         "map": {"resolution": [8, 8]},
                         "objects": [{"type": "quad", "center": [0, 0, 0], "size": [1, 1]}]})");
    const RunResult r = runDsm("bake '" + scene + "' -o '" + tmpPath("radians.dtex") + "' -q");
    CHECK(r.code == 0);
    CHECK(r.err == "dsm: warning: the spot light's fov is 0.8 degrees: fov is in degrees, not radians\n");
}

TEST_CASE("dsm bake warns of nothing when the light sees its scene whole", "[apps][bake][warnings]")
{
    const std::string scene = tmpPath("fits-quiet.json");
    writeText(scene, R"({"light": {"type": "spot", "from": [0, 5, 0], "to": [0, 0, 0], "up": [0, 0, 1], "fov": 40,
                                   "near": 1, "far": 10},
                         "map": {"resolution": [32, 32]},
                         "objects": [{"type": "quad", "center": [0, 0, 0], "size": [1, 1]},
                                     {"type": "box_volume", "min": [-1, 1, -1], "max": [1, 2, 1], "density": 1}]})");
    const RunResult r = runDsm("bake '" + scene + "' -o '" + tmpPath("fits-quiet.dtex") + "' -q");
    CHECK(r.code == 0);
    CHECK(r.err.empty());
}

TEST_CASE("dsm bake warns of an object reaching beyond far and of one outside the window, naming them",
          "[apps][bake][warnings]")
{
    // far ends inside the slab, and the second quad is outside the window: one line each.
    const std::string scene = tmpPath("cut.json");
    writeText(scene, R"({"light": {"from": [0, 10, 0], "to": [0, 0, 0], "up": [0, 0, 1], "size": [4, 4],
                                   "near": 1, "far": 9.75},
                         "map": {"resolution": [32, 32], "volume_step": 0.01},
                         "objects": [{"type": "box_volume", "min": [-1, 0, -1], "max": [1, 0.5, 1], "density": 1,
                                      "name": "slab"},
                                     {"type": "quad", "center": [5, 1, 0], "size": [1, 1]},
                                     {"type": "quad", "center": [0, 1, 0], "size": [1, 1], "opacity": 0.5}]})");
    const RunResult r = runDsm("bake '" + scene + "' -o '" + tmpPath("cut.dtex") + "' -q");
    CHECK(r.code == 0);
    CHECK(r.err == "dsm: warning: objects[0] \"slab\" ends 0.25 beyond far (9.75)\n"
                   "dsm: warning: objects[1] (quad) is outside the light's window: it casts no shadow in the map\n");
}

TEST_CASE("dsm bake warns of a volume step of many voxels through a grid", "[apps][bake][warnings]")
{
    // A step of 1 through the built-in example's smoke, whose voxels are 0.04 wide.
    const std::string dir = exampleFolder();
    const RunResult r = runDsm("bake '" + dir + "/scene.json' -o '" + tmpPath("coarse.dtex") +
                               "' -q --resolution 32 32 --samples 1 --step 1");
    CHECK(r.code == 0);
    CHECK(r.err == "dsm: warning: the volume step 1 is 25 voxels of " + dir +
                       "/smoke.vdb:density (voxel 0.04): the map misses the grid's detail; use --step auto or a step "
                       "<= 0.02 (docs/ACCURACY.md)\n");
}

TEST_CASE("dsm bake at the example's own volume step warns of nothing", "[apps][bake][warnings]")
{
    const std::string dir = exampleFolder();
    const RunResult r = runDsm("bake '" + dir + "/scene.json' -o '" + tmpPath("coarse.dtex") +
                               "' -q --resolution 32 32 --samples 1");
    CHECK(r.code == 0);
    CHECK(r.err.empty());
}

namespace {

// A quad of opacity 0.5 at height 1 (depth 9) over a slab of extinction 1 from height 0 to
// 0.5 (depths 9.5 to 10), both 2 x 2 around the axis, under the light given: fitted with the
// 5% margins of docs/SCENE.md, a directional light's size is 2.1 x 2.1 and its depths 8.9 to
// 10.1. Behind both, V is 0.5 exp(-0.5).
const std::string FIT_OBJECTS = R"("map": {"resolution": [16, 16], "samples": 2, "epsilon": 0, "volume_step": 0.01},
    "camera": {"from": [4, 3, 4], "to": [0, 0, 0], "resolution": [32, 24]},
    "objects": [{"type": "quad", "center": [0, 1, 0], "size": [2, 2], "opacity": 0.5},
                {"type": "box_volume", "min": [-1, 0, -1], "max": [1, 0.5, 1], "density": 1}]})";
const double FIT_BEHIND_BOTH = 0.5 * std::exp(-0.5);

const std::string DIRECTIONAL_TO_FIT = R"({"light": {"from": [0, 10, 0], "to": [0, 0, 0], "up": [0, 0, 1]}, )";
const std::string DIRECTIONAL_AUTO = R"({"light": {"from": [0, 10, 0], "to": [0, 0, 0], "up": [0, 0, 1],
    "size": "auto", "near": "auto", "far": "auto"}, )";
const std::string SPOT_TO_FIT = R"({"light": {"type": "spot", "from": [0, 10, 0], "to": [0, 0, 0], "up": [0, 0, 1],
    "far": 50}, )";

struct FitBake
{
    std::string map;
    RunResult run;
};

// The fit scene under @a light baked with --json, once per light.
const FitBake& fitBake(const std::string& name, const std::string& light)
{
    static std::map<std::string, FitBake> bakes;
    auto found = bakes.find(name);
    if (found == bakes.end()) {
        const std::string scene = tmpPath(name + ".json"), map = tmpPath(name + ".dtex");
        writeText(scene, light + FIT_OBJECTS);
        FitBake bake{map, runDsm("bake '" + scene + "' -o '" + map + "' --json")};
        INFO(bake.run.err);
        REQUIRE(bake.run.code == 0);
        found = bakes.emplace(name, bake).first;
    }
    return found->second;
}

double lookupBox1(const std::string& map, const std::string& point)
{
    const RunResult r = runDsm("lookup '" + map + "' --world " + point + " --filter box --width 1");
    REQUIRE(r.code == 0);
    return std::stod(r.out);
}

} // namespace

TEST_CASE("dsm bake fits an omitted size, near and far to the objects", "[apps][bake][fit]")
{
    const FitBake& bake = fitBake("fit", DIRECTIONAL_TO_FIT);
    CHECK(bake.run.err.empty()); // nothing left out of the fitted light: no warning
    const json expected = {{"channels", 1},
                           {"epsilon", 0.0},
                           {"file_bytes", std::filesystem::file_size(bake.map)},
                           {"light_fit", "size 2.1 x 2.1, near 8.9, far 10.1"},
                           {"max_compression_error", 0.0},
                           {"min_samples", nullptr},
                           {"nodes_after_compression", 13568},
                           {"nodes_before_compression", 13568},
                           {"output", bake.map},
                           {"rays", 1156},
                           {"refined_pixels", 0},
                           {"resolution", {16, 16}},
                           {"samples", 2},
                           {"surface_hits", 936},
                           {"volume_samples", 47736},
                           {"volume_step", 0.01},
                           {"volume_steps", nullptr}};
    CHECK(withoutTimings(json::parse(bake.run.out)) == expected);
}

TEST_CASE("dsm bake records the fitted light in the map", "[apps][bake][fit]")
{
    const RunResult r = runDsm("info '" + fitBake("fit", DIRECTIONAL_TO_FIT).map + "' --json");
    REQUIRE(r.code == 0);
    CHECK(json::parse(r.out)["metadata"]["light_fit"] == "size 2.1 x 2.1, near 8.9, far 10.1");
}

TEST_CASE("A fitted directional light's map holds the whole of both objects", "[apps][bake][fit]")
{
    // V behind both, up to the objects' edges (0.95 of the half-size here, a pixel inside).
    const std::string map = fitBake("fit", DIRECTIONAL_TO_FIT).map;
    for (const double x : {0.0, 0.9, -0.9}) {
        INFO("x " << x);
        CHECK(lookupBox1(map, std::to_string(x) + " -0.5 " + std::to_string(-x)) ==
              Approx(FIT_BEHIND_BOTH).margin(1e-3));
    }
}

TEST_CASE("dsm bake fits a size, near and far given as \"auto\" as it fits omitted ones", "[apps][bake][fit]")
{
    CHECK(json::parse(fitBake("fit-auto", DIRECTIONAL_AUTO).run.out)["light_fit"] ==
          "size 2.1 x 2.1, near 8.9, far 10.1");
}

TEST_CASE("dsm bake fits a spot light's fov to the objects and keeps an explicit far", "[apps][bake][fit]")
{
    // The fov across the shorter side: tan(fov / 2) = 1.05 / 9 for the quad's corners at
    // depth 9 (1 off the axis both ways), 5% wider in tangent; no "far" in the fit.
    const std::string fit = json::parse(fitBake("fit-spot", SPOT_TO_FIT).run.out)["light_fit"];
    CHECK(fit == "fov 13.309, near 8.8889");
    REQUIRE(fit.rfind("fov ", 0) == 0);
    CHECK(std::stod(fit.substr(4)) == Approx(2 * std::atan(1.05 / 9) * 180 / M_PI).epsilon(1e-4));
}

TEST_CASE("A fitted spot light's map holds the objects to their corners", "[apps][bake][fit]")
{
    CHECK(lookupBox1(fitBake("fit-spot", SPOT_TO_FIT).map, "0.9 -0.5 0.9") == Approx(FIT_BEHIND_BOTH).margin(1e-3));
}

TEST_CASE("dsm bake refuses to fit a light to a scene without objects, naming the key", "[apps][bake][fit]")
{
    const std::string scene = tmpPath("fit-nothing.json");
    writeText(scene, R"({"light": {"from": [0, 10, 0], "to": [0, 0, 0]}, "objects": []})");
    const RunResult r = runDsm("bake '" + scene + "' -o '" + tmpPath("fit-nothing.dtex") + "'");
    CHECK(r.code == 1);
    CHECK(r.err == "dsm: " + scene +
                       ": light.size: omitted or \"auto\", so fitted to the objects, but the scene has no objects to "
                       "fit; give the light's size\n");
}

namespace {

// The built-in example's smoke under a light from above, one ray a pixel, no compression, with
// @a colour added to its vdb object.
std::string tintScene(const std::string& colour)
{
    const std::string path = exampleFolder() + "/tint.json";
    writeText(path, R"({"light": {"from": [0, 10, 0], "to": [0, 0, 0], "size": [2, 2]},
        "map": {"resolution": [8, 8], "samples": 1, "epsilon": 0, "volume_step": 0.02,
                "filter": {"type": "box", "width": 1}},
        "objects": [{"type": "vdb", "file": "smoke.vdb", "density_scale": 3)" + colour + "}]}");
    return path;
}

// V at a pixel centre under the smoke's core (pixels are 0.25 wide), with the one-pixel box.
std::vector<double> bakeAndLook(const std::string& colour)
{
    const std::string map = exampleFolder() + "/tint.dtex";
    const RunResult b = runDsm("bake '" + tintScene(colour) + "' -o '" + map + "' -q");
    INFO(b.err);
    REQUIRE(b.code == 0);
    const RunResult r = runDsm("lookup '" + map + "' --world 0.125 -1 0.125 --filter box --width 1 --bias 0");
    REQUIRE(r.code == 0);
    std::istringstream in(r.out);
    std::vector<double> v;
    for (double x; in >> x;) {
        v.push_back(x);
    }
    return v;
}

double greySmoke()
{
    static double grey = -1;
    if (grey < 0) {
        const std::vector<double> v = bakeAndLook("");
        REQUIRE(v.size() == 1);
        grey = v[0];
    }
    INFO("grey V " << grey);
    REQUIRE(grey > 0.05);
    REQUIRE(grey < 0.9);
    return grey;
}

} // namespace

TEST_CASE("A vdb's shadow_tint is the colour of its shadow", "[apps][bake][color]")
{
    // Per ray, channel c's transmittance is T^(m_c) with m_c = 1 - ln(tint_c / max tint) and T
    // the grey one, so V_r = V_grey, V_g = V_grey^(1 - ln 0.5), V_b = V_grey^(1 - ln 0.1).
    const double grey = greySmoke();
    const std::vector<double> tinted = bakeAndLook(R"(, "shadow_tint": [1, 0.5, 0.1])");
    REQUIRE(tinted.size() == 3);
    CHECK(tinted[0] == Approx(grey).epsilon(1e-5));
    CHECK(tinted[1] == Approx(std::pow(grey, 1 - std::log(0.5))).epsilon(1e-4));
    CHECK(tinted[2] == Approx(std::pow(grey, 1 - std::log(0.1))).epsilon(1e-4));
    CHECK(tinted[0] > tinted[1]); // an orange shadow: red passes most
    CHECK(tinted[1] > tinted[2]);
}

TEST_CASE("A vdb's color is its extinction per channel", "[apps][bake][color]")
{
    // color [1, 0.5, 0.1] passes blue most; green's optical depth is half the grey one.
    const double grey = greySmoke();
    const std::vector<double> extinction = bakeAndLook(R"(, "color": [1, 0.5, 0.1])");
    REQUIRE(extinction.size() == 3);
    CHECK(extinction[2] > extinction[0]);
    CHECK(extinction[1] == Approx(std::pow(grey, 0.5)).epsilon(1e-4));
}

TEST_CASE("dsm bake refuses a vdb with both color and shadow_tint", "[apps][bake][color]")
{
    const std::string scene = tintScene(R"(, "color": 1, "shadow_tint": [1, 0.5, 0.1])");
    const RunResult r = runDsm("bake '" + scene + "' -o '" + exampleFolder() + "/bad.dtex'");
    CHECK(r.code == 1);
    CHECK(r.err == "dsm: " + scene +
                       ": objects[0].shadow_tint: give \"color\" (the extinction per channel) or \"shadow_tint\" (the "
                       "shadow's colour), not both\n");
}

TEST_CASE("dsm bake refuses a shadow_tint of 0", "[apps][bake][color]")
{
    const std::string scene = tintScene(R"(, "shadow_tint": [1, 0, 0.1])");
    const RunResult r = runDsm("bake '" + scene + "' -o '" + exampleFolder() + "/bad.dtex'");
    CHECK(r.code == 1);
    CHECK(r.err == "dsm: " + scene + ": objects[0].shadow_tint[1]: expected a finite number in (0, 1], got 0\n");
}

namespace {

// A ball of radius 0.5 at height 1 over a 200 x 200 ground at height 0, under a fitted light
// straight down from (0, 10, 0); @a ground is the ground's extra keys.
std::string ballOverGround(const std::string& ground, const std::string& map = R"({"resolution": 256})")
{
    return R"({"light": {"from": [0, 10, 0], "to": [0, 0, 0], "up": [0, 0, 1]}, "map": )" + map +
           R"(, "objects": [{"type": "quad", "center": [0, 0, 0], "size": [200, 200])" + ground + R"(},
                            {"type": "sphere", "center": [0, 1, 0], "radius": 0.5, "name": "ball"}]})";
}

} // namespace

TEST_CASE("dsm bake: an object with \"casts_shadows\": false is left out of the map and of the fit, and not warned of",
          "[apps][bake][fit][receivers]")
{
    const std::string scene = tmpPath("receiver.json"), map = tmpPath("receiver.dtex");
    writeText(scene, ballOverGround(R"(, "casts_shadows": false, "opacity": [1, 0.5, 0.2])"));
    const RunResult r = runDsm("bake '" + scene + "' -o '" + map + "' --json");
    INFO(r.err);
    REQUIRE(r.code == 0);
    CHECK(r.err.empty()); // the ground lies beyond the fitted far: a receiver is not warned of
    const json summary = json::parse(r.out);
    // Fitted to the ball alone (5% margins): half-size 0.5 + 0.025, depths 8.5 - 0.05 to 9.5 +
    // 0.05. The ground's colour makes no RGB map: its shadow is not in it.
    CHECK(summary["light_fit"] == "size 1.05 x 1.05, near 8.45, far 9.55");
    CHECK(summary["channels"] == 1);
    // Below the ball's middle, on the ground (beyond the map's far): the ball's full shadow.
    // Beside the ball in the window, just under the ground: lit, as no ground is in the map.
    CHECK(lookupBox1(map, "0 0 0") == Approx(0.0).margin(1e-6));
    CHECK(lookupBox1(map, "0.48 -0.01 0.48") == 1.0);
    // Under a light given whole (the ground within its depths), the light's rays pass the
    // receiver: lit under it, but for the ball's shadow; a casting ground is dark under.
    const std::string given = R"({"light": {"from": [0, 10, 0], "to": [0, 0, 0], "up": [0, 0, 1], "size": [4, 4],
                                            "near": 1, "far": 20}, "map": {"resolution": 64},
                                  "objects": [{"type": "quad", "center": [0, 0, 0], "size": [200, 200])";
    for (const bool casts : {false, true}) {
        INFO("casts: " << casts);
        writeText(scene, given + (casts ? "" : R"(, "casts_shadows": false)") + R"(},
                 {"type": "sphere", "center": [0, 1, 0], "radius": 0.5}]})");
        REQUIRE(runDsm("bake '" + scene + "' -o '" + map + "' -q").code == 0);
        CHECK(lookupBox1(map, "1.5 -0.5 1.5") == Approx(casts ? 0.0 : 1.0).margin(1e-6));
        CHECK(lookupBox1(map, "0 -0.5 0") == Approx(0.0).margin(1e-6));
    }
}

TEST_CASE("dsm bake warns of a shadow-casting object that covers too few map pixels, with the resolution it needs",
          "[apps][bake][fit][warnings]")
{
    // Fitted to the 200 x 200 ground, the window is 210 wide: the ball's width of 1 is
    // 256 / 210 = 1.22 pixels, and 16 pixels take 256 x 16 / 1.22 = 3360, rounded up to a
    // multiple of 64: 3392.
    const std::string scene = tmpPath("small-ball.json");
    writeText(scene, ballOverGround(""));
    const RunResult r = runDsm("bake '" + scene + "' -o '" + tmpPath("small-ball.dtex") + "' -q");
    CHECK(r.code == 0);
    CHECK(r.err == "dsm: warning: objects[1] \"ball\" covers 1.22 x 1.22 of the map's 256 x 256 pixels, too few for "
                   "its shadow; a resolution of 3392 gives it 16, or \"casts_shadows\": false on what only receives "
                   "(a large ground), which the fit then leaves out\n");
    // With the window given (20 wide: 12.8 pixels), nothing to say.
    writeText(scene, R"({"light": {"from": [0, 10, 0], "to": [0, 0, 0], "up": [0, 0, 1], "size": [20, 20],
                                   "near": 1, "far": 20},
                         "map": {"resolution": 256},
                         "objects": [{"type": "sphere", "center": [0, 1, 0], "radius": 0.5}]})");
    CHECK(runDsm("bake '" + scene + "' -o '" + tmpPath("small-ball.dtex") + "' -q").err.empty());
    // A given window too large: the hint is the light's size.
    writeText(scene, R"({"light": {"from": [0, 10, 0], "to": [0, 0, 0], "up": [0, 0, 1], "size": [400, 400],
                                   "near": 1, "far": 20},
                         "map": {"resolution": 256},
                         "objects": [{"type": "sphere", "center": [0, 1, 0], "radius": 0.5}]})");
    CHECK(runDsm("bake '" + scene + "' -o '" + tmpPath("small-ball.dtex") + "' -q").err ==
          "dsm: warning: objects[0] (sphere) covers 0.64 x 0.64 of the map's 256 x 256 pixels, too few for its "
          "shadow; a resolution of 6400 gives it 16, or a smaller light size\n");
}

TEST_CASE("dsm bake: a fitted directional light moves back along its direction to take in what rises above it",
          "[apps][bake][fit]")
{
    // Tilted over the 200 x 200 ground, the light at (3, 10, 2) has the ground's far corners
    // behind its plane; near cannot go below 0, so the fit moves `from` back, says so, and
    // warns of nothing it chose itself.
    const std::string scene = tmpPath("tilted.json"), map = tmpPath("tilted.dtex");
    writeText(scene, R"({"light": {"from": [3, 10, 2], "to": [0, 0, 0]}, "map": {"resolution": 64},
                         "objects": [{"type": "quad", "center": [0, 0, 0], "size": [200, 200]}]})");
    const RunResult r = runDsm("bake '" + scene + "' -o '" + map + "' --json");
    INFO(r.err);
    REQUIRE(r.code == 0);
    CHECK(r.err.empty());
    const std::string fit = json::parse(r.out)["light_fit"];
    CHECK(fit.find("near 0, ") != std::string::npos);
    CHECK(fit.find("from moved ") != std::string::npos);
    // Every corner of the ground is in the map: 3 under each, dark; 3 over, lit (the ground
    // is slanted to the light, so its pixels span several units of depth: no bias). Before,
    // the corner at (90, 90) was cut off by near and lit underneath.
    for (const std::string corner : {"90 Y 90", "-90 Y 90", "90 Y -90", "-90 Y -90"}) {
        INFO(corner);
        const std::string under = std::regex_replace(corner, std::regex("Y"), "-3");
        const std::string over = std::regex_replace(corner, std::regex("Y"), "3");
        const RunResult dark = runDsm("lookup '" + map + "' --world " + under + " --filter box --width 1 --bias 0");
        const RunResult lit = runDsm("lookup '" + map + "' --world " + over + " --filter box --width 1 --bias 0");
        REQUIRE(dark.code == 0);
        REQUIRE(lit.code == 0);
        CHECK(std::stod(dark.out) < 1e-6);
        CHECK(std::stod(lit.out) == 1.0);
    }
}

TEST_CASE("dsm bake refuses \"casts_shadows\" on a volume, one that is not a boolean, and a fit to receivers only",
          "[apps][bake][errors][receivers]")
{
    const std::string scene = tmpPath("receiver-bad.json");
    const std::string light = R"({"light": {"from": [0, 10, 0], "to": [0, 0, 0], "up": [0, 0, 1]}, "objects": [)";
    const std::vector<std::pair<std::string, std::string>> cases = {
        {R"({"type": "box_volume", "min": [0, 0, 0], "max": [1, 1, 1], "density": 1, "casts_shadows": false})",
         "objects[0].casts_shadows: a volume always casts its shadow here (it is marched from the light); leave the "
         "key out"},
        {R"({"type": "sphere", "center": [0, 0, 0], "radius": 1, "casts_shadows": "no"})",
         "objects[0].casts_shadows: expected true or false, got \"no\""},
        {R"({"type": "sphere", "center": [0, 0, 0], "radius": 1, "casts_shadows": false})",
         "light.size: omitted or \"auto\", so fitted to the objects, but the scene has no shadow-casting objects to "
         "fit; give the light's size"}};
    for (const auto& [object, message] : cases) {
        INFO(object);
        writeText(scene, light + object + "]}");
        const RunResult r = runDsm("bake '" + scene + "' -o '" + tmpPath("receiver-bad.dtex") + "' -q");
        CHECK(r.code == 1);
        CHECK(r.err == "dsm: " + scene + ": " + message + "\n");
    }
}

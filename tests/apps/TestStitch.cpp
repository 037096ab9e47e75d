// dsm bake --region and dsm stitch end to end: parts baked by separate processes, stitched by
// the real binary, against the map one process bakes of the same scene, byte for byte.

#include "CliTestUtil.h"

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <random>
#include <string>
#include <vector>

using namespace dsm::test;

namespace {

// Surfaces (one of them coloured when asked), a slab of smoke and a sphere, under a light whose
// map is 45 x 38 pixels in tiles of 8: edge tiles are partial, and the regions below cut tiles.
std::string stitchScene(const std::string& mapExtras, bool coloured)
{
    // The extras replace the map block's keys they name (a key given twice is refused).
    nlohmann::json map = nlohmann::json::parse(
        R"({"resolution": [45, 38], "samples": 3, "epsilon": 0.005, "volume_step": 0.05, "tile_size": 8})");
    if (!mapExtras.empty()) {
        map.update(nlohmann::json::parse("{" + mapExtras.substr(mapExtras.find(',') + 1) + "}"));
    }
    return R"({"light": {"type": "directional", "from": [0, 10, 0], "to": [0, 0, 0], "up": [0, 0, 1],
                         "size": [4, 4], "near": 5, "far": 15},
               "map": )" +
           map.dump() + R"(,
               "objects": [
                 {"type": "quad", "center": [0.3, 2, 0.1], "normal": [0, 1, 0], "size": [2, 2.5],
                  "opacity": )" +
           std::string(coloured ? "[0.2, 0.5, 0.7]" : "0.4") + R"(},
                 {"type": "sphere", "center": [0.8, -0.2, -0.8], "radius": 0.6, "opacity": 0.5},
                 {"type": "box_volume", "min": [-1.5, -1, -1.8], "max": [1.2, 1.5, 0.9], "density": 0.8}]})";
}

std::string fileBytes(const std::string& path) { return readText(path); }

// A split of the w x h map into n rectangles by guillotine cuts at random pixels.
std::vector<std::vector<int>> randomSplit(int w, int h, int n, std::mt19937& rng)
{
    std::vector<std::vector<int>> parts{{0, 0, w, h}};
    while (static_cast<int>(parts.size()) < n) {
        std::uniform_int_distribution<std::size_t> pick(0, parts.size() - 1);
        std::vector<int> r = parts[pick(rng)];
        const bool vertical = (r[2] - r[0]) >= (r[3] - r[1]);
        const int lo = vertical ? r[0] : r[1], hi = vertical ? r[2] : r[3];
        if (hi - lo < 2) {
            continue;
        }
        const int cut = std::uniform_int_distribution<int>(lo + 1, hi - 1)(rng);
        std::vector<int> a = r, b = r;
        (vertical ? a[2] : a[3]) = cut;
        (vertical ? b[0] : b[1]) = cut;
        parts.erase(std::find(parts.begin(), parts.end(), r));
        parts.push_back(a);
        parts.push_back(b);
    }
    return parts;
}

std::string regionArgs(const std::vector<int>& r)
{
    return " --region " + std::to_string(r[0]) + " " + std::to_string(r[1]) + " " + std::to_string(r[2]) + " " +
           std::to_string(r[3]);
}

// Bakes @a parts of @a scene (alternating 1 and 2 threads) and stitches them into @a out; the
// stitch's JSON summary.
nlohmann::json bakeAndStitch(const std::string& scene, const std::vector<std::vector<int>>& parts,
                             const std::string& prefix, const std::string& out)
{
    std::string list;
    for (std::size_t k = 0; k < parts.size(); ++k) {
        const std::string part = tmpPath(prefix + "-part" + std::to_string(k) + ".dtex");
        const RunResult r = runDsm("bake '" + scene + "' -o '" + part + "' -q --threads " + std::to_string(1 + k % 2) +
                                   regionArgs(parts[k]));
        INFO(r.err);
        REQUIRE(r.code == 0);
        list += " '" + part + "'";
    }
    const RunResult r = runDsm("stitch" + list + " -o '" + out + "' --json");
    INFO(r.err);
    REQUIRE(r.code == 0);
    return nlohmann::json::parse(r.out);
}

} // namespace

TEST_CASE("dsm stitch: parts of any split stitch byte for byte into the map one process bakes", "[apps][stitch]")
{
    struct Variant
    {
        const char* name;
        std::string mapExtras;
        bool coloured;
    };
    const std::vector<Variant> variants = {
        {"grey", "", false},
        {"rgb-half-zstd", R"(, "encoding": "float16", "compression": "zstd", "compression_level": 7)", true},
        {"box-zlib-discrete", R"(, "filter": {"type": "box", "width": 1}, "compression": "zlib",
                                  "interpretation": "discrete", "epsilon": 0.01)",
         false},
        {"adaptive-wide", R"(, "samples": {"min": 1, "max": 4}, "filter": {"type": "gaussian", "width": 3.5})", false},
        {"mipmap", R"(, "mipmap": true, "compression": "zstd")", false},
    };
    std::mt19937 rng(18);
    for (const Variant& v : variants) {
        DYNAMIC_SECTION(v.name)
        {
            const std::string scene = tmpPath(std::string("stitch-") + v.name + ".json");
            writeText(scene, stitchScene(v.mapExtras, v.coloured));
            const std::string whole = tmpPath(std::string("stitch-") + v.name + "-whole.dtex");
            const RunResult r = runDsm("bake '" + scene + "' -o '" + whole + "' -q --threads 2");
            INFO(r.err);
            REQUIRE(r.code == 0);
            const std::string expected = fileBytes(whole);
            REQUIRE(expected.size() > 1000);

            // Tile-aligned quarters, one part holding everything, and random cuts through tiles.
            std::vector<std::vector<std::vector<int>>> splits = {
                {{0, 0, 24, 16}, {24, 0, 45, 16}, {0, 16, 24, 38}, {24, 16, 45, 38}},
                {{0, 0, 45, 38}},
            };
            for (int n : {2, 3, 5}) {
                splits.push_back(randomSplit(45, 38, n, rng));
            }
            for (std::size_t k = 0; k < splits.size(); ++k) {
                INFO("split " << k << " into " << splits[k].size() << " parts");
                // The same file name in another folder: mip levels record their base's name.
                const std::string folder = tmpPath(std::string("stitch-") + v.name + "-" + std::to_string(k));
                std::filesystem::create_directories(folder);
                const std::string out = folder + "/" + std::filesystem::path(whole).filename().string();
                const nlohmann::json summary = bakeAndStitch(scene, splits[k], std::string("stitch-") + v.name, out);
                const bool identical = fileBytes(out) == expected;
                CHECK(identical);
                CHECK(summary["parts"].size() == splits[k].size());
                CHECK(summary["mipmapped"] == (v.name == std::string("mipmap")));
                if (k == 0) { // tile-aligned: every tile is copied as stored
                    CHECK(summary["tiles_encoded"] == 0);
                    CHECK(summary["tiles_copied"] == 6 * 5);
                }
            }
        }
    }
}

TEST_CASE("dsm stitch: missing, overlapping, foreign and corrupt parts are refused, and nothing is written",
          "[apps][stitch][errors]")
{
    const std::string scene = tmpPath("stitch-refuse.json");
    writeText(scene, stitchScene("", false));
    auto part = [&](const std::string& name, const std::vector<int>& region, const std::string& extra = "") {
        const std::string path = tmpPath("stitch-refuse-" + name + ".dtex");
        const RunResult r = runDsm("bake '" + scene + "' -o '" + path + "' -q" + regionArgs(region) + extra);
        INFO(r.err);
        REQUIRE(r.code == 0);
        return "'" + path + "'";
    };
    const std::string left = part("left", {0, 0, 20, 38}), right = part("right", {20, 0, 45, 38});
    const std::string top = part("top", {0, 0, 45, 10}), otherEpsilon = part("eps", {20, 0, 45, 38}, " --epsilon 0.02");
    const std::string otherSize = part("size", {20, 0, 45, 38}, " --resolution 45 40");
    const std::string otherSeed = part("seed", {20, 0, 45, 38}, " --seed 7");
    const std::string out = tmpPath("stitch-refuse-out.dtex");
    REQUIRE(runDsm("bake '" + scene + "' -o '" + tmpPath("stitch-refuse-whole.dtex") + "' -q").code == 0);

    struct Case
    {
        std::string args, message;
    };
    const std::vector<Case> cases = {
        {left, "no part holds pixels [20, 45) x [0, 38) of the 45 x 38 map (950 of its 1710 pixels are missing)"},
        {left + " " + right + " " + top, "overlap in pixels [0, 20) x [0, 10)"},
        {left + " " + left + " " + right, "stitch-refuse-left.dtex is given twice"},
        {left + " " + otherEpsilon, "they are parts of different bakes: their epsilons differ"},
        {left + " " + otherSize, "their sizes differ (stitch-refuse-left.dtex: 45 x 38, stitch-refuse-size.dtex: 45 x 40)"},
        {left + " " + otherSeed, "their \"bake\" records differ"},
        {left + " '" + tmpPath("stitch-refuse-whole.dtex") + "'", "is not a region bake"},
        {left + " '" + tmpPath("stitch-no-such.dtex") + "'", "stitch-no-such.dtex"},
    };
    for (const Case& c : cases) {
        INFO(c.args);
        const RunResult r = runDsm("stitch " + c.args + " -o '" + out + "'");
        CHECK(r.code != 0);
        CHECK_THAT(r.err, Catch::Contains(c.message));
        CHECK(lineCount(r.err) == 1);
        CHECK(!std::filesystem::exists(out));
    }

    // A part cut short in transit: named, and nothing written.
    const std::string cut = tmpPath("stitch-refuse-cut.dtex");
    std::filesystem::copy_file(tmpPath("stitch-refuse-right.dtex"), cut,
                               std::filesystem::copy_options::overwrite_existing);
    std::filesystem::resize_file(cut, std::filesystem::file_size(cut) - 100);
    const RunResult r = runDsm("stitch " + left + " '" + cut + "' -o '" + out + "'");
    CHECK(r.code != 0);
    CHECK_THAT(r.err, Catch::Contains("stitch-refuse-cut.dtex"));
    CHECK(!std::filesystem::exists(out));
    for (const auto& entry : std::filesystem::directory_iterator(DSM_TEST_TMP_DIR)) {
        CHECK(entry.path().filename().string().find("stitch-refuse-out.dtex.") == std::string::npos);
    }
}

TEST_CASE("dsm bake --region: regions outside the map and point lights are refused", "[apps][stitch][errors]")
{
    const std::string scene = tmpPath("stitch-region-args.json");
    writeText(scene, stitchScene("", false));
    const std::string out = tmpPath("stitch-region-args.dtex");
    for (const std::string& region : {std::string(" --region 0 0 46 38"), std::string(" --region 10 5 10 20"),
                                      std::string(" --region 30 5 20 20")}) {
        const RunResult r = runDsm("bake '" + scene + "' -o '" + out + "'" + region);
        CHECK(r.code == 2);
        CHECK_THAT(r.err, Catch::Contains("inside the 45 x 38 map"));
    }
    const std::string point = tmpPath("stitch-region-point.json");
    writeText(point, R"({"light": {"type": "point", "from": [0, 5, 0], "near": 0.5, "far": 20},
                         "map": {"resolution": 32},
                         "objects": [{"type": "sphere", "center": [0, 0, 0], "radius": 1, "opacity": 0.5}]})");
    RunResult r = runDsm("bake '" + point + "' -o '" + out + "' --region 0 0 8 8");
    CHECK(r.code == 2);
    CHECK_THAT(r.err, Catch::Contains("six cube faces"));
    CHECK(!std::filesystem::exists(out));
}

TEST_CASE("dsm stitch --remove-parts removes the parts once the map is written, and only them",
          "[apps][stitch]")
{
    const std::string scene = tmpPath("stitch-remove.json");
    writeText(scene, stitchScene("", false));
    const std::string whole = tmpPath("stitch-remove-whole.dtex"), out = tmpPath("stitch-remove.dtex");
    REQUIRE(runDsm("bake '" + scene + "' -o '" + whole + "' -q --threads 2").code == 0);
    const std::vector<std::string> parts = {tmpPath("stitch-remove-a.dtex"), tmpPath("stitch-remove-b.dtex")};
    REQUIRE(runDsm("bake '" + scene + "' -o '" + parts[0] + "' -q --region 0 0 45 20").code == 0);
    REQUIRE(runDsm("bake '" + scene + "' -o '" + parts[1] + "' -q --region 0 20 45 38").code == 0);
    const RunResult r = runDsm("stitch '" + parts[0] + "' '" + parts[1] + "' -o '" + out + "' -q --remove-parts");
    CHECK(r.code == 0);
    CHECK(r.err.empty());
    CHECK(fileBytes(out) == fileBytes(whole)); // the map is whole before any part goes
    CHECK_FALSE(std::filesystem::exists(parts[0]));
    CHECK_FALSE(std::filesystem::exists(parts[1]));
}

TEST_CASE("dsm stitch of an image set says what the file is, in words", "[apps][stitch][errors]")
{
    const std::string scene = tmpPath("stitch-set.json"), a = tmpPath("stitch-set-a.dtex"), b = tmpPath("stitch-set-b.dtex");
    writeText(scene, stitchScene("", false));
    REQUIRE(runDsm("bake '" + scene + "' -o '" + a + "' -q --region 0 0 45 20").code == 0);
    REQUIRE(runDsm("bake '" + scene + "' -o '" + b + "' -q --region 0 20 45 38").code == 0);
    const std::string set = tmpPath("stitch-set.dtex");
    REQUIRE(runDsm("pack '" + a + "' '" + b + "' -o '" + set + "'").code == 0);
    const RunResult r = runDsm("stitch '" + set + "' -o '" + tmpPath("stitch-set-out.dtex") + "'");
    CHECK(r.code == 1);
    CHECK(r.err == "dsm: " + set + ": an image set (DTEX 1.1, several images in one file) where one map is expected: "
                                   "use one of its images (dsm info lists them)\n");
}

TEST_CASE("dsm bake --part with --max-error: every part makes the whole map's choice, and the parts stitch into its "
          "bytes",
          "[apps][stitch][study]")
{
    // The choice is made for the whole map (counted work, no clock), so each part's is the
    // same; the first part's is kept beside the output and the second reads it.
    const std::string scene = tmpPath("stitch-max-error.json");
    writeText(scene, stitchScene("", false));
    const std::string wholeDir = tmpPath("stitch-max-error-whole"), partsDir = tmpPath("stitch-max-error-parts");
    for (const std::string& dir : {wholeDir, partsDir}) {
        std::filesystem::remove_all(dir);
        std::filesystem::create_directories(dir);
    }
    const RunResult whole = runDsm("bake '" + scene + "' -o '" + wholeDir + "/map.dtex' --max-error 0.05 -q");
    INFO(whole.err);
    REQUIRE(whole.code == 0);
    std::vector<std::string> parts;
    for (const char* part : {"1/2", "2/2"}) {
        const std::string out = partsDir + "/part" + std::string(1, part[0]) + ".dtex";
        const RunResult r = runDsm("bake '" + scene + "' -o '" + out + "' --part " + part + " --max-error 0.05 --json");
        INFO(r.err);
        REQUIRE(r.code == 0);
        CHECK(nlohmann::json::parse(r.out)["max_error"].value("cached", false) == (part[0] == '2'));
        parts.push_back("'" + out + "'");
    }
    const RunResult stitched =
        runDsm("stitch " + parts[0] + " " + parts[1] + " -o '" + partsDir + "/map.dtex' -q");
    INFO(stitched.err);
    REQUIRE(stitched.code == 0);
    CHECK(fileBytes(partsDir + "/map.dtex") == fileBytes(wholeDir + "/map.dtex"));
}

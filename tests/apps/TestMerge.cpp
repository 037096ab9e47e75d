// dsm merge end to end: maps of one light baked separately, merged by the real binary, against
// the map of everything baked together.

#include "CliTestUtil.h"
#include "io/DeepShadowMap.h"

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <ImfRgbaFile.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

using namespace dsm::test;

namespace {

// One light and map block for every scene: merged maps must share the light exactly.
std::string sceneWith(const std::string& objects)
{
    return R"({"light": {"type": "directional", "from": [0, 10, 0], "to": [0, 0, 0], "up": [0, 0, 1],
                         "size": [4, 4], "near": 5, "far": 15},
               "map": {"resolution": [32, 32], "samples": 3, "epsilon": 0.005, "volume_step": 0.05},
               "objects": [)" +
           objects + "]}";
}

const char* SURFACES = R"({"type": "quad", "center": [0.3, 2, 0.1], "normal": [0, 1, 0], "size": [2, 2],
                           "opacity": 0.4},
                          {"type": "quad", "center": [-0.6, 0.5, -0.4], "normal": [0, 1, 0], "size": [1.5, 1.2],
                           "opacity": 0.5},
                          {"type": "sphere", "center": [0.8, -0.2, -0.8], "radius": 0.4, "opacity": 0.3})";
// A slab wider than the map's window: every sample of every pixel crosses the same density.
const char* SLAB = R"({"type": "box_volume", "min": [-3, -1, -3], "max": [3, 1.5, 3], "density": 0.8})";

} // namespace

TEST_CASE("dsm merge: surfaces times a slab equals their joint bake within the epsilons, at every pixel and depth",
          "[apps][merge]")
{
    const std::string surfaces = tmpPath("merge-surfaces.json"), slab = tmpPath("merge-slab.json"),
                      joint = tmpPath("merge-joint.json");
    writeText(surfaces, sceneWith(SURFACES));
    writeText(slab, sceneWith(SLAB));
    writeText(joint, sceneWith(std::string(SURFACES) + ", " + SLAB));
    for (const auto& [scene, map] : {std::pair{surfaces, "merge-surfaces.dtex"}, std::pair{slab, "merge-slab.dtex"},
                                     std::pair{joint, "merge-joint.dtex"}}) {
        const RunResult r = runDsm("bake '" + scene + "' -o '" + tmpPath(map) + "' -q");
        REQUIRE(r.code == 0);
    }
    const std::string merged = tmpPath("merge-merged.dtex");
    const RunResult r = runDsm("merge '" + tmpPath("merge-surfaces.dtex") + "' '" + tmpPath("merge-slab.dtex") +
                               "' -o '" + merged + "' --json");
    INFO(r.err);
    REQUIRE(r.code == 0);
    const nlohmann::json summary = nlohmann::json::parse(r.out);
    CHECK(summary["error_bound"].get<double>() == Approx(0.015));
    CHECK(summary["max_error"].get<double>() <= 0.005 + 1e-6);

    // The slab's transmittance is the same for every sample of a pixel, so the pixel average
    // of (surfaces x slab) is (the pixel average of the surfaces) x slab: merging is exact
    // here, and the maps differ only by the three compressions and the joint bake's own.
    const dsm::DeepShadowMap a(merged), b(tmpPath("merge-joint.dtex")), s(tmpPath("merge-surfaces.dtex"));
    double worst = 0.0, surfaceOnly = 0.0;
    for (int j = 0; j < 32; ++j) {
        for (int i = 0; i < 32; ++i) {
            for (int k = 0; k <= 200; ++k) {
                const double z = 5.0 + 10.0 * k / 200.0;
                worst = std::max(worst, double(std::abs(a.pixelVisibility(i, j, z) - b.pixelVisibility(i, j, z))));
                surfaceOnly =
                    std::max(surfaceOnly, double(std::abs(s.pixelVisibility(i, j, z) - b.pixelVisibility(i, j, z))));
            }
        }
    }
    CHECK(worst <= 0.005 * 4 + 1e-5);
    CHECK(surfaceOnly > 0.5); // the slab matters: a merge that dropped it would fail above
    CHECK(a.epsilon() == Approx(0.015));
}

TEST_CASE("dsm merge: another light, a missing map or a bad output is refused with one line, and nothing is written",
          "[apps][merge]")
{
    const std::string one = tmpPath("merge-refuse-1.json"), other = tmpPath("merge-refuse-2.json");
    writeText(one, sceneWith(SLAB));
    std::string moved = sceneWith(SLAB);
    moved.replace(moved.find("\"size\": [4, 4]"), 14, "\"size\": [5, 5]");
    writeText(other, moved);
    REQUIRE(runDsm("bake '" + one + "' -o '" + tmpPath("merge-refuse-1.dtex") + "' -q").code == 0);
    REQUIRE(runDsm("bake '" + other + "' -o '" + tmpPath("merge-refuse-2.dtex") + "' -q").code == 0);
    const std::string out = tmpPath("merge-refused.dtex");
    RunResult r = runDsm("merge '" + tmpPath("merge-refuse-1.dtex") + "' '" + tmpPath("merge-refuse-2.dtex") +
                         "' -o '" + out + "'");
    CHECK(r.code == 1);
    CHECK(lineCount(r.err) == 1);
    CHECK(r.err.find("merge-refuse-2.dtex") != std::string::npos);
    CHECK(r.err.find("another light") != std::string::npos);
    CHECK(!std::filesystem::exists(out));
    r = runDsm("merge '" + tmpPath("merge-refuse-1.dtex") + "' '" + tmpPath("no-such.dtex") + "' -o '" + out + "'");
    CHECK(r.code == 1);
    CHECK(lineCount(r.err) == 1);
    CHECK(r.err.find("no-such.dtex") != std::string::npos);
    CHECK(!std::filesystem::exists(out));
    r = runDsm("merge '" + tmpPath("merge-refuse-1.dtex") + "' -o '" + out + "'");
    CHECK(r.code == 2); // one map is a usage error
    r = runDsm("merge '" + tmpPath("merge-refuse-1.dtex") + "' '" + tmpPath("merge-refuse-1.dtex") + "' -o '" +
               tmpPath("merge.png") + "'");
    CHECK(r.code == 2);
    CHECK(r.err.find(".dtex") != std::string::npos);
}

TEST_CASE("dsm pack: several maps in one image set, listed by dsm info and read by --image", "[apps][imageset]")
{
    const std::string scene = tmpPath("pack-slab.json");
    writeText(scene, sceneWith(SLAB));
    const std::string a = tmpPath("pack-a.dtex"), b = tmpPath("pack-b.dtex"), set = tmpPath("pack-set.dtex");
    REQUIRE(runDsm("bake '" + scene + "' -o '" + a + "' -q").code == 0);
    REQUIRE(runDsm("bake '" + scene + "' -o '" + b + "' -q --resolution 8 4").code == 0);
    RunResult r = runDsm("pack '" + a + "' '" + b + "' -o '" + set + "' --names key rim");
    INFO(r.err);
    REQUIRE(r.code == 0);
    r = runDsm("info '" + set + "' --image rim --json");
    REQUIRE(r.code == 0);
    const nlohmann::json info = nlohmann::json::parse(r.out);
    REQUIRE(info["images"].size() == 2);
    CHECK(info["images"][0]["name"] == "key");
    CHECK(info["images"][1]["bytes"].get<std::uint64_t>() == std::filesystem::file_size(b));
    CHECK(info["image"] == "rim");
    CHECK(info["resolution"] == nlohmann::json::array({8, 4}));
    // A lookup through the set equals one through the map it holds.
    const std::string point = " --world 0.3 0.2 -0.4 --bias 0";
    CHECK(runDsm("lookup '" + set + "' --image 1" + point).out == runDsm("lookup '" + b + "'" + point).out);
    CHECK(runDsm("lookup '" + set + "'" + point).out == runDsm("lookup '" + a + "'" + point).out);
    r = runDsm("lookup '" + set + "' --image fill" + point);
    CHECK(r.code == 1);
    CHECK(r.err.find("has no image 'fill'; it has 2 images: 0 'key', 1 'rim'") != std::string::npos);
    r = runDsm("pack '" + a + "' '" + b + "' -o '" + set + "' --names key");
    CHECK(r.code == 2);
}

TEST_CASE("dsm mipmap and \"mipmap\": true write the levels; lookups with a footprint read them", "[apps][mipmap]")
{
    const std::string plainScene = tmpPath("mip-plain.json"), mipScene = tmpPath("mip-levels.json");
    writeText(plainScene, sceneWith(SURFACES));
    std::string withLevels = sceneWith(SURFACES);
    withLevels.replace(withLevels.find("\"map\": {"), 8, "\"map\": {\"mipmap\": true, ");
    writeText(mipScene, withLevels);
    const std::string plain = tmpPath("mip-plain.dtex"), baked = tmpPath("mip-baked.dtex"),
                      made = tmpPath("mip-made.dtex");
    REQUIRE(runDsm("bake '" + plainScene + "' -o '" + plain + "' -q").code == 0);
    RunResult r = runDsm("bake '" + mipScene + "' -o '" + baked + "'");
    INFO(r.err);
    REQUIRE(r.code == 0);
    CHECK(r.out.find("mip-mapped: 6 levels") != std::string::npos); // 32, 16, 8, 4, 2, 1
    r = runDsm("mipmap '" + plain + "' -o '" + made + "'");
    REQUIRE(r.code == 0);
    const nlohmann::json info = nlohmann::json::parse(runDsm("info '" + baked + "' --json").out);
    REQUIRE(info["images"].size() == 6);
    CHECK(info["images"][0]["name"] == "level 0");
    CHECK(info["images"][5]["name"] == "level 5");
    // Level 0 is the map: without a footprint, the same lookups.
    const std::string point = " --world 0.3 1.0 0.2 --bias 0";
    CHECK(runDsm("lookup '" + baked + "'" + point).out == runDsm("lookup '" + plain + "'" + point).out);
    // A footprint of a quarter of the map averages over the quad's edge: not the point's own value.
    CHECK(runDsm("lookup '" + baked + "'" + point + " --footprint 1").out !=
          runDsm("lookup '" + plain + "'" + point).out);
    CHECK(runDsm("lookup '" + plain + "'" + point + " --footprint 1").out == runDsm("lookup '" + plain + "'" + point).out);
    // The same levels either way (the files differ only in the names they record).
    for (const char* footprint : {" --footprint 0.3", " --footprint 1", " --footprint 3"}) {
        CHECK(runDsm("lookup '" + baked + "'" + point + footprint).out ==
              runDsm("lookup '" + made + "'" + point + footprint).out);
    }
}

namespace {

// A linear RGB EXR as written by dsm render, row-major.
std::vector<float> readRgbExr(const std::string& path, int& width, int& height)
{
    Imf::RgbaInputFile file(path.c_str());
    const Imath::Box2i window = file.dataWindow();
    width = window.max.x - window.min.x + 1;
    height = window.max.y - window.min.y + 1;
    std::vector<Imf::Rgba> pixels(static_cast<std::size_t>(width) * static_cast<std::size_t>(height));
    file.setFrameBuffer(pixels.data() - window.min.x - window.min.y * width, 1, static_cast<std::size_t>(width));
    file.readPixels(window.min.y, window.max.y);
    std::vector<float> rgb;
    for (const Imf::Rgba& p : pixels) {
        rgb.insert(rgb.end(), {float(p.r), float(p.g), float(p.b)});
    }
    return rgb;
}

} // namespace

TEST_CASE("dsm render of a distant furball's shadow with a mip-mapped map is less noisy against a supersampled "
          "reference than with the base level alone",
          "[apps][mipmap]")
{
    // The built-in example's furball on a large ground, seen from below the ground from far
    // (an opaque ground hides the furball itself, so the image is its shadow alone): each
    // camera pixel covers about 4 map pixels.
    const std::string scene = tmpPath("mip-furball.json"), map = tmpPath("mip-furball.dtex");
    writeText(scene, R"({"light": {"type": "directional", "from": [3, 9, 3], "to": [0, 1, 0], "up": [0, 1, 0],
                                   "size": [6, 6], "near": 0.1, "far": 30},
        "camera": {"from": [-1.9, -40, 0.6], "to": [-1.9, 0, 0.6], "up": [0, 0, 1], "fov": 3.5, "resolution": [64, 48]},
        "map": {"resolution": [512, 512], "samples": 3, "epsilon": 0.02, "mipmap": true},
        "objects": [{"type": "quad", "center": [0, 0, 0], "normal": [0, 1, 0], "size": [40, 40]},
                    {"type": "curves", "file": "/usr/share/doc/embree3/models/furBall_A.xml", "opacity": 0.35,
                     "transform": {"scale": 0.6, "translate": [-1.6, 0.75, 0.9]}}]})");
    const RunResult baked = runDsm("bake '" + scene + "' -o '" + map + "' -q");
    INFO(baked.err);
    REQUIRE(baked.code == 0);
    auto render = [&](const std::string& name, const std::string& extra) {
        const std::string out = tmpPath(name);
        const RunResult r = runDsm("render '" + scene + "' --map '" + map + "' -o '" + out + "' --json " + extra);
        INFO(r.err);
        REQUIRE(r.code == 0);
        return nlohmann::json::parse(r.out);
    };
    const nlohmann::json mip = render("mip-furball-mip.exr", ""), base = render("mip-furball-base.exr", "--no-mip");
    CHECK(mip["mip_footprints"] == true);
    CHECK(base["mip_footprints"] == false);
    // The reference: 8 x 8 camera rays a pixel on the base level, averaged.
    render("mip-furball-ref.exr", "--no-mip --resolution 512 384");
    int w = 0, h = 0, rw = 0, rh = 0;
    const std::vector<float> withLevels = readRgbExr(tmpPath("mip-furball-mip.exr"), w, h);
    const std::vector<float> baseOnly = readRgbExr(tmpPath("mip-furball-base.exr"), w, h);
    const std::vector<float> reference = readRgbExr(tmpPath("mip-furball-ref.exr"), rw, rh);
    REQUIRE((w == 64 && h == 48 && rw == 512 && rh == 384));
    double errorLevels = 0.0, errorBase = 0.0, shadowed = 0.0;
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            double ref = 0.0;
            for (int v = 0; v < 8; ++v) {
                for (int u = 0; u < 8; ++u) {
                    ref += reference[3 * static_cast<std::size_t>((8 * y + v) * rw + 8 * x + u)] / 64.0;
                }
            }
            const std::size_t k = 3 * static_cast<std::size_t>(y * w + x);
            errorLevels += (withLevels[k] - ref) * (withLevels[k] - ref);
            errorBase += (baseOnly[k] - ref) * (baseOnly[k] - ref);
            shadowed += ref < 0.5 ? 1.0 : 0.0;
        }
    }
    const double rmsLevels = std::sqrt(errorLevels / (w * h)), rmsBase = std::sqrt(errorBase / (w * h));
    INFO("rms against the reference: with levels " << rmsLevels << ", base level " << rmsBase << "; "
                                                   << shadowed << " pixels in shadow");
    CHECK(shadowed > 100);          // the shadow is in the picture
    CHECK(rmsLevels < 0.7 * rmsBase); // less noisy
}

TEST_CASE("dsm merge refuses a map given twice, by its path or as a copy, and writes nothing", "[apps][merge][errors]")
{
    const std::string scene = tmpPath("merge-twice.json"), map = tmpPath("merge-twice.dtex");
    writeText(scene, sceneWith(SURFACES));
    REQUIRE(runDsm("bake '" + scene + "' -o '" + map + "' -q").code == 0);
    const std::string copy = tmpPath("merge-twice-copy.dtex"), out = tmpPath("merge-twice-out.dtex");
    std::filesystem::copy_file(map, copy, std::filesystem::copy_options::overwrite_existing);
    std::filesystem::remove(out);
    const RunResult same = runDsm("merge '" + map + "' '" + map + "' -o '" + out + "'");
    CHECK(same.code == 1);
    CHECK(same.err == "dsm: cannot merge: merge-twice.dtex is given twice (inputs 1 and 2): a map merged with itself "
                      "squares its shadow\n");
    const RunResult copied = runDsm("merge '" + map + "' '" + copy + "' -o '" + out + "'");
    CHECK(copied.code == 1);
    CHECK(copied.err == "dsm: cannot merge: merge-twice-copy.dtex is a copy of merge-twice.dtex (the same bytes): a "
                        "map merged with itself squares its shadow\n");
    CHECK_FALSE(std::filesystem::exists(out));
}

TEST_CASE("dsm merge: an image set needs --image, which picks the image merged", "[apps][merge][imageset]")
{
    const std::string surfaces = tmpPath("merge-set-surfaces.dtex"), slab = tmpPath("merge-set-slab.dtex");
    const std::string other = tmpPath("merge-set-other.dtex"), set = tmpPath("merge-set.dtex");
    for (const auto& [path, objects] : {std::pair<std::string, std::string>{surfaces, SURFACES}, {slab, SLAB}}) {
        writeText(path + ".json", sceneWith(objects));
        REQUIRE(runDsm("bake '" + path + ".json' -o '" + path + "' -q").code == 0);
    }
    writeText(other + ".json", sceneWith(std::string(SURFACES) + ", " + SLAB));
    REQUIRE(runDsm("bake '" + other + ".json' -o '" + other + "' -q").code == 0);
    REQUIRE(runDsm("pack '" + surfaces + "' '" + other + "' -o '" + set + "' --names surfaces other").code == 0);
    const std::string out = tmpPath("merge-set-out.dtex"), direct = tmpPath("merge-set-direct.dtex");
    std::filesystem::remove(out);
    const RunResult refused = runDsm("merge '" + set + "' '" + slab + "' -o '" + out + "'");
    CHECK(refused.code == 1);
    CHECK(refused.err == "dsm: cannot merge merge-set.dtex: it is an image set of 2 images (surfaces, other): name "
                         "the one to merge with --image\n");
    CHECK_FALSE(std::filesystem::exists(out));
    // --image surfaces merges the set's first image: the same pixels as merging its own file.
    REQUIRE(runDsm("merge '" + set + "' '" + slab + "' -o '" + out + "' --image surfaces -q").code == 0);
    REQUIRE(runDsm("merge '" + surfaces + "' '" + slab + "' -o '" + direct + "' -q").code == 0);
    const dsm::DeepShadowMap a(out), b(direct);
    for (int j = 0; j < a.height(); ++j) {
        for (int i = 0; i < a.width(); ++i) {
            INFO("pixel " << i << ", " << j);
            REQUIRE(a.pixelFunction(i, j) == b.pixelFunction(i, j));
        }
    }
}

TEST_CASE("dsm merge of a mip-mapped map builds the merged map's levels again", "[apps][merge][mipmap]")
{
    const std::string surfaces = tmpPath("merge-mip-surfaces.dtex"), slab = tmpPath("merge-mip-slab.dtex");
    const std::string levelled = tmpPath("merge-mip-levelled.dtex");
    for (const auto& [path, objects] : {std::pair<std::string, std::string>{surfaces, SURFACES}, {slab, SLAB}}) {
        writeText(path + ".json", sceneWith(objects));
        REQUIRE(runDsm("bake '" + path + ".json' -o '" + path + "' -q").code == 0);
    }
    REQUIRE(runDsm("mipmap '" + surfaces + "' -o '" + levelled + "'").code == 0);
    const std::string out = tmpPath("merge-mip-out.dtex");
    const RunResult r = runDsm("merge '" + levelled + "' '" + slab + "' -o '" + out + "' --json");
    INFO(r.err);
    REQUIRE(r.code == 0);
    CHECK(nlohmann::json::parse(r.out)["mipmap_levels"] == 5); // 32 x 32 down to 1 x 1
    // --image names an image of a set: said to be unused for a mip-mapped map.
    const RunResult named = runDsm("merge '" + levelled + "' '" + slab + "' -o '" + out + "' -q --image 1");
    CHECK(named.code == 0);
    CHECK(named.err == "dsm: warning: --image 1 is not used for merge-mip-levelled.dtex (a mip-mapped map, merged "
                       "whole)\n");
    const dsm::DeepShadowMap merged(out);
    CHECK(merged.mipLevels() == 5);
    CHECK(merged.width() == 32);
    dsm::DeepShadowMapOptions level;
    level.image = "level 1";
    CHECK(dsm::DeepShadowMap(out, level).header().metadataValue("mipmap_level", "") == "1 of merge-mip-out.dtex");
    for (const auto& e : std::filesystem::directory_iterator(tmpPath(""))) {
        INFO(e.path().string());
        CHECK(e.path().filename().string().rfind("merge-mip-out.dtex.partial", 0) != 0); // no temporary left
    }
}

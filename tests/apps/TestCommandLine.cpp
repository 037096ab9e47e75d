// End-to-end tests of the dsm command line: every command on small scenes, bad scenes, bad
// maps and bad arguments, checking exit codes, outputs and messages.

#include "CliTestUtil.h"
#include "core/Math.h"
#include "io/DtexWriter.h"

#include <ImfCheckFile.h>
#include <ImfDeepFrameBuffer.h>
#include <ImfDeepImageStateAttribute.h>
#include <ImfDeepScanLineInputFile.h>
#include <ImfDoubleAttribute.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfStandardAttributes.h>
#include <ImfStringAttribute.h>
#include <ImfRgbaFile.h>
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>

using namespace dsm::test;
using nlohmann::json;

namespace {

// A semi-transparent quad (opacity 0.5) at depth 5 over a homogeneous slab of extinction 0.5
// between depths 7 and 9, under a directional light 10 units up: behind both, V is
// 0.5 exp(-0.5 * 2).
const char* SLAB_SCENE = R"({
  "light": {"type": "directional", "from": [0, 10, 0], "to": [0, 0, 0], "up": [0, 0, 1],
            "size": [4, 4], "near": 0.1, "far": 20},
  "camera": {"from": [6, 4, 6], "to": [0, 1, 0], "fov": 40, "resolution": [48, 32]},
  "map": {"resolution": [16, 16], "samples": 2, "filter": {"type": "box", "width": 1},
          "epsilon": 0, "volume_step": 0.01, "tile_size": 8},
  "objects": [
    {"type": "quad", "center": [0, 5, 0], "normal": [0, 1, 0], "size": [8, 8], "opacity": 0.5},
    {"type": "box_volume", "min": [-3, 1, -3], "max": [3, 3, 3], "density": 0.5},
    {"type": "quad", "center": [0, -0.5, 0], "normal": [0, 1, 0], "size": [12, 12]}
  ]
})";

const double BEHIND_BOTH = 0.5 * std::exp(-1.0);

// An RGB image read back from an .exr that `dsm render` wrote (half floats, linear).
struct RgbImage
{
    int width = 0, height = 0;
    std::vector<float> rgb;
    float at(int x, int y, int c) const { return rgb[3 * (static_cast<std::size_t>(y) * width + x) + c]; }
};

RgbImage readExr(const std::string& path)
{
    Imf::RgbaInputFile in(path.c_str());
    const Imath::Box2i dw = in.dataWindow();
    RgbImage image;
    image.width = dw.max.x - dw.min.x + 1;
    image.height = dw.max.y - dw.min.y + 1;
    std::vector<Imf::Rgba> pixels(static_cast<std::size_t>(image.width) * image.height);
    in.setFrameBuffer(pixels.data() - dw.min.x - static_cast<std::ptrdiff_t>(dw.min.y) * image.width, 1,
                      static_cast<std::size_t>(image.width));
    in.readPixels(dw.min.y, dw.max.y);
    for (const Imf::Rgba& p : pixels) {
        image.rgb.push_back(p.r);
        image.rgb.push_back(p.g);
        image.rgb.push_back(p.b);
    }
    return image;
}

// A grey deep scanline EXR read back: per pixel, its samples' Z, ZBack and A.
struct DeepExr
{
    int width = 0, height = 0;
    std::vector<unsigned int> counts;
    std::vector<std::vector<float>> z, zBack, alpha;
};

DeepExr readDeepExr(const std::string& path)
{
    Imf::DeepScanLineInputFile file(path.c_str());
    const Imath::Box2i dw = file.header().dataWindow();
    DeepExr d;
    d.width = dw.max.x - dw.min.x + 1;
    d.height = dw.max.y - dw.min.y + 1;
    const int w = d.width, h = d.height;
    d.counts.resize(static_cast<std::size_t>(w) * h);
    Imf::DeepFrameBuffer fb;
    fb.insertSampleCountSlice(
        Imf::Slice(Imf::UINT, reinterpret_cast<char*>(d.counts.data()), sizeof(unsigned), sizeof(unsigned) * w));
    file.setFrameBuffer(fb);
    file.readPixelSampleCounts(0, h - 1);
    d.z.resize(d.counts.size());
    d.zBack.resize(d.counts.size());
    d.alpha.resize(d.counts.size());
    std::vector<float*> zp(d.counts.size()), zbp(d.counts.size()), ap(d.counts.size());
    for (std::size_t i = 0; i < d.counts.size(); ++i) {
        d.z[i].resize(d.counts[i]);
        d.zBack[i].resize(d.counts[i]);
        d.alpha[i].resize(d.counts[i]);
        zp[i] = d.z[i].data();
        zbp[i] = d.zBack[i].data();
        ap[i] = d.alpha[i].data();
    }
    auto slice = [&](std::vector<float*>& pointers) {
        return Imf::DeepSlice(Imf::FLOAT, reinterpret_cast<char*>(pointers.data()), sizeof(float*),
                              sizeof(float*) * w, sizeof(float));
    };
    fb.insert("Z", slice(zp));
    fb.insert("ZBack", slice(zbp));
    fb.insert("A", slice(ap));
    file.setFrameBuffer(fb);
    file.readPixelSampleCounts(0, h - 1); // a new frame buffer forgets them
    file.readPixels(0, h - 1);
    return d;
}

std::string bakedSlabMap()
{
    static std::string map;
    if (map.empty()) {
        const std::string scene = tmpPath("slab.json");
        writeText(scene, SLAB_SCENE);
        map = tmpPath("slab.dtex");
        const RunResult r = runDsm("bake '" + scene + "' -o '" + map + "' --quiet");
        REQUIRE(r.code == 0);
        REQUIRE(std::filesystem::exists(map));
    }
    return map;
}

} // namespace

TEST_CASE("dsm bake prints a summary and writes the map", "[apps][bake]")
{
    const std::string scene = tmpPath("slab-bake.json");
    writeText(scene, SLAB_SCENE);
    const RunResult r = runDsm("bake '" + scene + "' -o '" + tmpPath("bake.dtex") + "' --threads 2 --seed 3");
    INFO(r.err);
    REQUIRE(r.code == 0);
    CHECK(r.out.find("rays 1024") != std::string::npos); // 16 x 16 pixels x 2 x 2 samples
    CHECK(r.out.find("nodes") != std::string::npos);
    CHECK(r.out.find("largest compression error") != std::string::npos);
    CHECK(r.out.find("file ") != std::string::npos);
    CHECK(r.err.find("100%") != std::string::npos); // progress lines when stderr is not a terminal
    // --json: the summary as one object, nothing else on standard output, no progress.
    const RunResult asJson = runDsm("bake '" + scene + "' -o '" + tmpPath("bake.dtex") + "' --json");
    REQUIRE(asJson.code == 0);
    CHECK(lineCount(asJson.out) == 1);
    CHECK(asJson.err.find("baking") == std::string::npos);
    const json summary = json::parse(asJson.out);
    CHECK(summary["rays"] == 1024);
    CHECK(summary["resolution"] == json::array({16, 16}));
    CHECK(summary["file_bytes"].get<double>() > 0);
    CHECK(summary["volume_step"].get<double>() == 0.01);
    CHECK(summary["min_samples"].is_null());
    CHECK(r.err.find("dsm: estimate: 0.00102 M rays") != std::string::npos); // 1024 rays, before the bake
    // --estimate: the estimate, and no bake.
    std::filesystem::remove(tmpPath("estimate-only.dtex"));
    const RunResult estimate = runDsm("bake '" + scene + "' -o '" + tmpPath("estimate-only.dtex") + "' --estimate --json");
    REQUIRE(estimate.code == 0);
    CHECK(json::parse(estimate.out)["rays"] == 1024);
    CHECK(json::parse(estimate.out)["file_bytes"].get<double>() > 0);
    CHECK(!std::filesystem::exists(tmpPath("estimate-only.dtex")));
    const RunResult quiet = runDsm("bake '" + scene + "' -o '" + tmpPath("bake.dtex") + "' -q");
    CHECK(quiet.code == 0);
    CHECK(quiet.out.empty());
    // Only warnings: the slab's objects are wider than the window on purpose, and say so; the
    // ground quad does not (nothing partly outside the window lies behind it).
    CHECK(quiet.err.find("baking") == std::string::npos);
    CHECK(lineCount(quiet.err) == 2);
    CHECK(quiet.err.find("dsm: warning: objects[1] (box_volume) reaches outside") != std::string::npos);
    CHECK(quiet.err.find("dsm: warning: objects[0] (quad) reaches outside the light's 4 x 4 window (it needs 8 x 8") !=
          std::string::npos);
}

TEST_CASE("dsm bake --step auto: each volume's own step, said and recorded", "[apps][bake][step]")
{
    const std::string scene = tmpPath("slab-auto.json");
    writeText(scene, SLAB_SCENE);
    const std::string map = tmpPath("slab-auto.dtex");
    RunResult r = runDsm("bake '" + scene + "' -o '" + map + "' --step auto");
    INFO(r.err);
    REQUIRE(r.code == 0);
    // The slab is a box: constant extinction, integrated exactly between its faces.
    CHECK(r.err.find("volume step auto: box") != std::string::npos);
    CHECK(r.err.find("exact at any step") != std::string::npos);
    r = runDsm("lookup '" + map + "' --world 0.3 0 0.2");
    REQUIRE(r.code == 0);
    CHECK(std::stod(r.out) == Approx(BEHIND_BOTH).margin(1e-4));
    r = runDsm("info '" + map + "' --json");
    REQUIRE(r.code == 0);
    CHECK(r.out.find("volume steps auto (error 0.0005)") != std::string::npos); // epsilon 0: the floor

    std::filesystem::remove(tmpPath("slab-bad-step.dtex"));
    for (const char* bad : {"fine", "-1", "0", "1e999", ""}) {
        r = runDsm("bake '" + scene + "' -o '" + tmpPath("slab-bad-step.dtex") + "' --step '" + bad + "'");
        INFO("--step '" << bad << "': " << r.err);
        CHECK(r.code != 0);
        CHECK(lineCount(r.err) == 1);
        CHECK(r.err.find("--step") != std::string::npos);
        CHECK(!std::filesystem::exists(tmpPath("slab-bad-step.dtex")));
    }
}

TEST_CASE("dsm bake --min-samples: adaptive sampling, said in the summary", "[apps][bake][adaptive]")
{
    const std::string scene = tmpPath("slab-adaptive.json");
    writeText(scene, SLAB_SCENE);
    const std::string map = tmpPath("slab-adaptive.dtex");
    RunResult r = runDsm("bake '" + scene + "' -o '" + map + "' --samples 4 --min-samples 1");
    INFO(r.err);
    REQUIRE(r.code == 0);
    // Quads and a slab that cover every sample alike: nothing to refine, and the map exact.
    CHECK(r.out.find("adaptive samples 1x1 to 4x4: 0 of 256 pixels refined") != std::string::npos);
    r = runDsm("lookup '" + map + "' --world 0.3 0 0.2");
    REQUIRE(r.code == 0);
    CHECK(std::stod(r.out) == Approx(BEHIND_BOTH).margin(1e-4));
    r = runDsm("bake '" + scene + "' -o '" + tmpPath("slab-adaptive-bad.dtex") + "' --samples 4 --min-samples 4");
    CHECK(r.code == 2);
    CHECK(lineCount(r.err) == 1);
    CHECK(r.err.find("--min-samples") != std::string::npos);
    CHECK(!std::filesystem::exists(tmpPath("slab-adaptive-bad.dtex")));
}

TEST_CASE("dsm bake warns, even with --quiet, when the light misses everything or its fov looks like radians",
          "[apps][bake][warnings]")
{
    const std::string missing = tmpPath("miss.json");
    writeText(missing, R"({"light": {"type": "directional", "from": [50, 10, 0], "to": [50, 0, 0], "up": [0, 0, 1],
                                     "size": [2, 2]},
                          "map": {"resolution": [8, 8]},
                          "objects": [{"type": "quad", "center": [0, 0, 0], "size": [1, 1]}]})");
    RunResult r = runDsm("bake '" + missing + "' -o '" + tmpPath("miss.dtex") + "' -q");
    CHECK(r.code == 0);
    CHECK(lineCount(r.err) == 2);
    CHECK(r.err.rfind("dsm: warning: objects[0] (quad) is outside the light's window: it casts no shadow in the map\n",
                      0) == 0);
    CHECK(r.err.find("dsm: warning: no light ray met a surface or a volume") != std::string::npos);
    const std::string radians = tmpPath("radians.json");
    writeText(radians, R"({"light": {"type": "spot", "from": [0, 5, 0], "to": [0, 0, 0], "up": [0, 0, 1], "fov": 0.8},
                          "map": {"resolution": [8, 8]},
                          "objects": [{"type": "quad", "center": [0, 0, 0], "size": [1, 1]}]})");
    r = runDsm("bake '" + radians + "' -o '" + tmpPath("radians.dtex") + "' -q");
    CHECK(r.code == 0);
    CHECK(r.err.find("dsm: warning: the spot light's fov is 0.8 degrees") != std::string::npos);
    // A light that sees its scene warns of nothing.
    const std::string scene = tmpPath("fits-quiet.json");
    writeText(scene, R"({"light": {"type": "spot", "from": [0, 5, 0], "to": [0, 0, 0], "up": [0, 0, 1], "fov": 40,
                                   "near": 1, "far": 10},
                         "map": {"resolution": [8, 8]},
                         "objects": [{"type": "quad", "center": [0, 0, 0], "size": [1, 1]},
                                     {"type": "box_volume", "min": [-1, 1, -1], "max": [1, 2, 1], "density": 1}]})");
    r = runDsm("bake '" + scene + "' -o '" + tmpPath("fits-quiet.dtex") + "' -q");
    CHECK(r.code == 0);
    CHECK(r.err.empty());
}

TEST_CASE("dsm bake fits an omitted size, fov, near and far to the objects", "[apps][bake][fit]")
{
    // A quad of opacity 0.5 at height 1 (depth 9) over a slab of extinction 1 from height 0
    // to 0.5 (depths 9.5 to 10), both 2 x 2 around the axis: fitted with the 5% margins of
    // docs/SCENE.md, size 2.1 x 2.1 and depths 8.9 to 10.1.
    const std::string objects = R"("map": {"resolution": [16, 16], "samples": 2, "epsilon": 0, "volume_step": 0.01},
        "camera": {"from": [4, 3, 4], "to": [0, 0, 0], "resolution": [32, 24]},
        "objects": [{"type": "quad", "center": [0, 1, 0], "size": [2, 2], "opacity": 0.5},
                    {"type": "box_volume", "min": [-1, 0, -1], "max": [1, 0.5, 1], "density": 1}]})";
    const std::string scene = tmpPath("fit.json"), map = tmpPath("fit.dtex");
    writeText(scene, R"({"light": {"from": [0, 10, 0], "to": [0, 0, 0], "up": [0, 0, 1]}, )" + objects);
    RunResult r = runDsm("bake '" + scene + "' -o '" + map + "' --json");
    INFO(r.err);
    REQUIRE(r.code == 0);
    CHECK(r.err.find("warning") == std::string::npos);
    CHECK(json::parse(r.out)["light_fit"] == "size 2.1 x 2.1, near 8.9, far 10.1");
    r = runDsm("info '" + map + "' --json");
    CHECK(json::parse(r.out)["metadata"]["light_fit"] == "size 2.1 x 2.1, near 8.9, far 10.1");
    // The whole of both objects is in the map: V behind both is 0.5 exp(-0.5), up to the
    // objects' edges (0.95 of the half-size here, a pixel inside).
    const double expected = 0.5 * std::exp(-0.5);
    for (const double x : {0.0, 0.9, -0.9}) {
        r = runDsm("lookup '" + map + "' --world " + std::to_string(x) + " -0.5 " + std::to_string(-x) +
                   " --filter box --width 1");
        CHECK(std::stod(r.out) == Approx(expected).margin(1e-3));
    }
    // "auto" says the same; the render fits the same light (no "baked for another light").
    writeText(scene, R"({"light": {"from": [0, 10, 0], "to": [0, 0, 0], "up": [0, 0, 1], "size": "auto",
                                   "near": "auto", "far": "auto"}, )" + objects);
    r = runDsm("bake '" + scene + "' -o '" + map + "' --json");
    CHECK(json::parse(r.out)["light_fit"] == "size 2.1 x 2.1, near 8.9, far 10.1");
    r = runDsm("render '" + scene + "' --map '" + map + "' -o '" + tmpPath("fit.png") + "'");
    CHECK(r.code == 0);
    CHECK(r.err.empty());
    // A spot light: the fov across the shorter side, tan(fov / 2) = 1.05 / 9 for the quad's
    // corners at depth 9 (1 off the axis both ways); an explicit far is kept.
    writeText(scene, R"({"light": {"type": "spot", "from": [0, 10, 0], "to": [0, 0, 0], "up": [0, 0, 1],
                                   "far": 50}, )" + objects);
    r = runDsm("bake '" + scene + "' -o '" + map + "' --json");
    INFO(r.err);
    REQUIRE(r.code == 0);
    const std::string fit = json::parse(r.out)["light_fit"];
    REQUIRE(fit.rfind("fov ", 0) == 0);
    CHECK(std::stod(fit.substr(4)) == Approx(2 * std::atan(1.05 / 9) * 180 / M_PI).epsilon(1e-4));
    CHECK(fit.find("far") == std::string::npos);
    r = runDsm("lookup '" + map + "' --world 0.9 -0.5 0.9 --filter box --width 1");
    CHECK(std::stod(r.out) == Approx(expected).margin(1e-3));
    // Nothing to fit to: refused, naming the key.
    writeText(scene, R"({"light": {"from": [0, 10, 0], "to": [0, 0, 0]}, "objects": []})");
    r = runDsm("bake '" + scene + "' -o '" + map + "'");
    CHECK(r.code == 1);
    CHECK(r.err.find("light.size: omitted or \"auto\", so fitted to the objects, but the scene has no objects") !=
          std::string::npos);
}

TEST_CASE("dsm bake warns of objects the light leaves out and of volume steps far above the voxels",
          "[apps][bake][warnings]")
{
    // far ends inside the slab, and the second quad is outside the window: one line each,
    // naming the object.
    const std::string scene = tmpPath("cut.json");
    writeText(scene, R"({"light": {"from": [0, 10, 0], "to": [0, 0, 0], "up": [0, 0, 1], "size": [4, 4],
                                   "near": 1, "far": 9.75},
                         "map": {"resolution": [8, 8], "volume_step": 0.01},
                         "objects": [{"type": "box_volume", "min": [-1, 0, -1], "max": [1, 0.5, 1], "density": 1,
                                      "name": "slab"},
                                     {"type": "quad", "center": [5, 1, 0], "size": [1, 1]},
                                     {"type": "quad", "center": [0, 1, 0], "size": [1, 1], "opacity": 0.5}]})");
    RunResult r = runDsm("bake '" + scene + "' -o '" + tmpPath("cut.dtex") + "' -q");
    INFO(r.err);
    CHECK(r.code == 0);
    CHECK(lineCount(r.err) == 2);
    CHECK(r.err.find("dsm: warning: objects[0] \"slab\" ends 0.25 beyond far (9.75)\n") != std::string::npos);
    CHECK(r.err.find("dsm: warning: objects[1] (quad) is outside the light's window") != std::string::npos);
    // A step of 4 voxels through the built-in example's smoke.
    const std::string dir = tmpPath("coarse-example");
    std::filesystem::remove_all(dir);
    REQUIRE(runDsm("example -o '" + dir + "'").code == 0);
    r = runDsm("bake '" + dir + "/scene.json' -o '" + tmpPath("coarse.dtex") +
               "' -q --resolution 8 8 --samples 1 --step 1");
    CHECK(r.code == 0);
    CHECK(r.err.find("dsm: warning: the volume step 1 is") != std::string::npos);
    CHECK(r.err.find("use --step auto") != std::string::npos);
    r = runDsm("bake '" + dir + "/scene.json' -o '" + tmpPath("coarse.dtex") + "' -q --resolution 8 8 --samples 1");
    CHECK(r.err.find("volume step") == std::string::npos);
}

TEST_CASE("A vdb's shadow_tint is the colour of its shadow", "[apps][bake][color]")
{
    // The built-in example's smoke under a light from above, one ray a pixel, no compression:
    // per ray, channel c's transmittance is T^(m_c) with m_c = 1 - ln(tint_c / max tint) and
    // T the grey one, so V_r = V_grey, V_g = V_grey^(1 - ln 0.5), V_b = V_grey^(1 - ln 0.1).
    const std::string dir = tmpPath("tint-example");
    std::filesystem::remove_all(dir);
    REQUIRE(runDsm("example -o '" + dir + "'").code == 0);
    auto sceneWith = [&](const std::string& colour) {
        const std::string path = dir + "/tint.json";
        writeText(path, R"({"light": {"from": [0, 10, 0], "to": [0, 0, 0], "size": [2, 2]},
            "map": {"resolution": [8, 8], "samples": 1, "epsilon": 0, "volume_step": 0.02,
                    "filter": {"type": "box", "width": 1}},
            "objects": [{"type": "vdb", "file": "smoke.vdb", "density_scale": 3)" + colour + "}]}");
        return path;
    };
    auto bakeAndLook = [&](const std::string& colour) {
        const std::string map = dir + "/tint.dtex";
        const RunResult b = runDsm("bake '" + sceneWith(colour) + "' -o '" + map + "' -q");
        INFO(b.err);
        REQUIRE(b.code == 0);
        // A pixel centre under the smoke's core (pixels are 0.25 wide), with the one-pixel box.
        const RunResult r = runDsm("lookup '" + map + "' --world 0.125 -1 0.125 --filter box --width 1 --bias 0");
        REQUIRE(r.code == 0);
        std::istringstream in(r.out);
        std::vector<double> v;
        for (double x; in >> x;) {
            v.push_back(x);
        }
        return v;
    };
    const std::vector<double> grey = bakeAndLook("");
    REQUIRE(grey.size() == 1);
    INFO("grey V " << grey[0]);
    REQUIRE(grey[0] > 0.05);
    REQUIRE(grey[0] < 0.9);
    const std::vector<double> tinted = bakeAndLook(R"(, "shadow_tint": [1, 0.5, 0.1])");
    REQUIRE(tinted.size() == 3);
    CHECK(tinted[0] == Approx(grey[0]).epsilon(1e-5));
    CHECK(tinted[1] == Approx(std::pow(grey[0], 1 - std::log(0.5))).epsilon(1e-4));
    CHECK(tinted[2] == Approx(std::pow(grey[0], 1 - std::log(0.1))).epsilon(1e-4));
    CHECK(tinted[0] > tinted[1]); // an orange shadow: red passes most
    CHECK(tinted[1] > tinted[2]);
    // color is the extinction: [1, 0.5, 0.1] passes blue most.
    const std::vector<double> extinction = bakeAndLook(R"(, "color": [1, 0.5, 0.1])");
    REQUIRE(extinction.size() == 3);
    CHECK(extinction[2] > extinction[0]);
    CHECK(extinction[1] == Approx(std::pow(grey[0], 0.5)).epsilon(1e-4));
    // Both at once, or a tint of 0, are refused.
    RunResult r = runDsm("bake '" + sceneWith(R"(, "color": 1, "shadow_tint": [1, 0.5, 0.1])") + "' -o '" + dir +
                         "/bad.dtex'");
    CHECK(r.code == 1);
    CHECK(r.err.find("objects[0].shadow_tint: give \"color\"") != std::string::npos);
    r = runDsm("bake '" + sceneWith(R"(, "shadow_tint": [1, 0, 0.1])") + "' -o '" + dir + "/bad.dtex'");
    CHECK(r.code == 1);
    CHECK(r.err.find("shadow_tint") != std::string::npos);
}

TEST_CASE("dsm info and dump describe the map", "[apps][info]")
{
    const std::string map = bakedSlabMap();
    RunResult r = runDsm("info '" + map + "'");
    REQUIRE(r.code == 0);
    CHECK(r.out.find("16 x 16 pixels, 1 channel") != std::string::npos);
    CHECK(r.out.find("tiles: 4") != std::string::npos);
    r = runDsm("info '" + map + "' --json");
    REQUIRE(r.code == 0);
    const json info = json::parse(r.out);
    CHECK(info["resolution"] == json::array({16, 16}));
    CHECK(info["channels"] == 1);
    CHECK(info["epsilon"] == 0.0);
    {
        // Clean numbers: the float epsilon 0.01 prints as 0.01, not 0.009999999776482582.
        const std::string scene = tmpPath("slab-eps.json"), epsMap = tmpPath("slab-eps.dtex");
        writeText(scene, SLAB_SCENE);
        REQUIRE(runDsm("bake '" + scene + "' -o '" + epsMap + "' --epsilon 0.01 -q").code == 0);
        const RunResult e = runDsm("info '" + epsMap + "' --json");
        REQUIRE(e.code == 0);
        CHECK(json::parse(e.out)["epsilon"].get<double>() == 0.01);
        CHECK(e.out.find("0.00999999") == std::string::npos);
    }
    CHECK(info["nodes_per_pixel"]["max"].get<int>() > 0);
    // The slab map: the card at depth 5 is the nearest stored node, the ground at depth 10.5
    // the farthest; tiles are not compressed at the default; the recorded lookup filter.
    CHECK(info["depth_range"][0].get<double>() == Approx(5.0));
    CHECK(info["depth_range"][1].get<double>() == Approx(10.5));
    CHECK(info["compression"]["tiles"] == json{{"none", 4}});
    CHECK(info["lookup_defaults"]["filter"] == "triangle 2");
    CHECK(info["metadata"]["filter"] == "box 1");
    {
        // Pixels with nodes but V = 1 at every depth (a card of opacity 1e-4 rounds to 1 in
        // float16) are fully lit, not empty: info counts them as the deep EXR export does.
        // The faint card covers raster x < 8; the Gaussian (radius 1 pixel) reaches it from
        // the opacity-0.5 card in columns 7 and up, so columns 0-6 are fully lit: 7 x 16.
        const std::string scene = tmpPath("faint.json"), faint = tmpPath("faint.dtex");
        writeText(scene, R"({"light": {"from": [0, 10, 0], "to": [0, 0, 0], "size": [4, 4], "up": [0, 0, 1]},
            "map": {"resolution": [16, 16], "samples": 2, "epsilon": 0.001, "encoding": "float16"},
            "objects": [{"type": "quad", "center": [-1, 2, 0], "size": [2, 4], "opacity": 0.0001},
                        {"type": "quad", "center": [1, 2, 0], "size": [2, 4], "opacity": 0.5}]})");
        REQUIRE(runDsm("bake '" + scene + "' -o '" + faint + "' -q").code == 0);
        const json f = json::parse(runDsm("info '" + faint + "' --json").out);
        CHECK(f["empty_pixels"] == 0);
        CHECK(f["fully_lit_pixels"] == 112);
        const RunResult e = runDsm("export '" + faint + "' -o '" + tmpPath("faint.exr") + "'");
        CHECK(e.out.find("in 144 pixels") != std::string::npos);
        const RunResult text = runDsm("info '" + faint + "'");
        CHECK(text.out.find("pixels: 0 empty (no nodes), 112 fully lit") != std::string::npos);
        CHECK(text.out.find("depths: 8 to 8") != std::string::npos);
        CHECK(text.out.find("alpha") == std::string::npos);
    }

    r = runDsm("dump '" + map + "' --pixel 8 8");
    REQUIRE(r.code == 0);
    CHECK(r.out.find("pixel (8, 8)") != std::string::npos);
    CHECK(r.out.find("z 5:") != std::string::npos); // the quad's step
    r = runDsm("dump '" + map + "' --pixel 8 8 --json");
    REQUIRE(r.code == 0);
    const json dump = json::parse(r.out);
    REQUIRE(dump["nodes"].size() >= 4);
    CHECK(dump["nodes"][0]["z"].get<double>() == Approx(5.0));
    CHECK(dump["nodes"][1]["v"][0].get<double>() == Approx(0.5));

    r = runDsm("dump '" + map + "' --pixel 99 0");
    CHECK(r.code == 1);
    CHECK(r.err.find("outside the 16 x 16 map") != std::string::npos);

    // The pixel a world point falls in: its raster position, its depth (10 - y under this
    // light), and the same nodes as dumping that pixel.
    r = runDsm("dump '" + map + "' --world 0.6 -0.5 -0.9 --json");
    REQUIRE(r.code == 0);
    const json byPoint = json::parse(r.out);
    CHECK(byPoint["point"]["depth"].get<double>() == Approx(10.5));
    const double rx = byPoint["point"]["raster"][0], ry = byPoint["point"]["raster"][1];
    CHECK(byPoint["pixel"][0].get<int>() == static_cast<int>(std::floor(rx)));
    CHECK(byPoint["pixel"][1].get<int>() == static_cast<int>(std::floor(ry)));
    r = runDsm("dump '" + map + "' --pixel " + std::to_string(int(std::floor(rx))) + " " +
               std::to_string(int(std::floor(ry))) + " --json");
    REQUIRE(r.code == 0);
    CHECK(json::parse(r.out)["nodes"] == byPoint["nodes"]);
    r = runDsm("dump '" + map + "' --world 0.6 -0.5 -0.9");
    CHECK(r.out.find("depth 10.5") != std::string::npos);
    r = runDsm("dump '" + map + "' --world 50 0 0");
    CHECK(r.code == 1);
    CHECK(r.err.find("outside the 16 x 16 map") != std::string::npos);
    r = runDsm("dump '" + map + "'");
    CHECK(r.code == 2);
    CHECK(lineCount(r.err) == 1);
}

TEST_CASE("dsm lookup gives the analytic visibility at world points", "[apps][lookup]")
{
    const std::string map = bakedSlabMap();
    RunResult r = runDsm("lookup '" + map + "' --world 0.3 0 0.2");
    REQUIRE(r.code == 0);
    CHECK(std::stod(r.out) == Approx(BEHIND_BOTH).margin(1e-4));
    CHECK(lineCount(r.out) == 1);

    // On the opaque ground (y = -0.5, facing the light): the default bias, the map's own for a
    // surface there, reads the light that reaches it, not the ground's own step; with no bias
    // the ground shadows itself. Along the ground's normal the bias is a few float ulps only.
    r = runDsm("lookup '" + map + "' --world 0.3 -0.5 0.2");
    REQUIRE(r.code == 0);
    CHECK(std::stod(r.out) == Approx(BEHIND_BOTH).margin(1e-4));
    r = runDsm("lookup '" + map + "' --world 0.3 -0.5 0.2 --normal 0 1 0");
    REQUIRE(r.code == 0);
    CHECK(std::stod(r.out) == Approx(BEHIND_BOTH).margin(1e-4));
    r = runDsm("lookup '" + map + "' --world 0.3 -0.5 0.2 --bias 0");
    REQUIRE(r.code == 0);
    CHECK(std::stod(r.out) == Approx(0.0).margin(1e-4));
    for (const char* bad : {"--bias -1", "--bias nan", "--normal 0 0 0", "--normal nan 1 0"}) {
        r = runDsm("lookup '" + map + "' --world 0.3 -0.5 0.2 " + bad);
        INFO(bad);
        CHECK(r.code != 0);
        CHECK(lineCount(r.err) == 1);
    }

    // Between the quad and the slab, and in the middle of the slab: points in a volume, where
    // no surface can shadow itself, take no bias.
    writeText(tmpPath("points.txt"), "0.3 4 0.2\n# a comment\n\n-1 2 1\n1.5 0 -1.5\n");
    r = runDsm("lookup '" + map + "' --points '" + tmpPath("points.txt") + "' --bias 0");
    REQUIRE(r.code == 0);
    REQUIRE(lineCount(r.out) == 3);
    double a, b, c;
    REQUIRE(std::sscanf(r.out.c_str(), "%lf\n%lf\n%lf", &a, &b, &c) == 3);
    CHECK(a == Approx(0.5).margin(1e-4));
    CHECK(b == Approx(0.5 * std::exp(-0.5)).margin(1e-4));
    CHECK(c == Approx(BEHIND_BOTH).margin(1e-4));

    r = runDsm("lookup '" + map + "' --points - --filter gaussian --width 3 --json", "0.3 0 0.2\n");
    REQUIRE(r.code == 0);
    CHECK(json::parse(r.out)["visibility"].get<double>() == Approx(BEHIND_BOTH).margin(1e-3));

    r = runDsm("lookup '" + map + "' --points -", "1 2\n");
    CHECK(r.code == 1);
    CHECK(lineCount(r.err) == 1);
    CHECK(r.err.find("line 1") != std::string::npos);
    // Bad arguments exit 2, as the README says; bad input (the points line above) exits 1.
    r = runDsm("lookup '" + map + "'");
    CHECK(r.code == 2);
    CHECK(r.err.find("--world") != std::string::npos);
    r = runDsm("lookup '" + map + "' --world 0 0 0 --filter gauss");
    CHECK(r.code == 2);
    CHECK(lineCount(r.err) == 1);
    CHECK(r.err.find("gauss") != std::string::npos);
}

TEST_CASE("dsm slice writes a PNG and dsm export a deep EXR that OpenEXR reads back", "[apps][export]")
{
    const std::string map = bakedSlabMap();
    RunResult r = runDsm("slice '" + map + "' --depth 8 -o '" + tmpPath("slice.png") + "'");
    REQUIRE(r.code == 0);
    CHECK(readText(tmpPath("slice.png")).substr(1, 3) == "PNG");

    const std::string exr = tmpPath("deep.exr");
    r = runDsm("export '" + map + "' -o '" + exr + "'");
    INFO(r.err);
    REQUIRE(r.code == 0);
    const DeepExr deep = readDeepExr(exr);
    REQUIRE(deep.width == 16);
    const int w = deep.width;
    const auto& counts = deep.counts;
    const auto &z = deep.z, &zBack = deep.zBack, &alpha = deep.alpha;
    // Compositing the samples of a pixel gives back its visibility: the first sample is the
    // quad (a point sample at depth 5, A = 0.5), then volume samples, then the ground.
    const int p = 8 * w + 8;
    REQUIRE(counts[p] >= 3);
    CHECK(z[p][0] == Approx(5.0));
    CHECK(zBack[p][0] == z[p][0]);
    CHECK(alpha[p][0] == Approx(0.5));
    double transmitted = 1.0;
    for (unsigned k = 0; k < counts[p]; ++k) {
        CHECK(zBack[p][k] >= z[p][k]);
        if (zBack[p][k] <= 9.0f + 1e-4f) {
            transmitted *= 1.0 - alpha[p][k];
        }
    }
    CHECK(transmitted == Approx(BEHIND_BOTH).margin(1e-4)); // the ground at depth 10.5 blocks the rest

    // OpenEXR's own checker finds nothing wrong; the header says what a consumer needs.
    CHECK_FALSE(Imf::checkOpenEXRFile(exr.c_str()));
    Imf::DeepScanLineInputFile file(exr.c_str());
    const Imf::Header& header = file.header();
    const auto* state = header.findTypedAttribute<Imf::DeepImageStateAttribute>("deepImageState");
    REQUIRE(state);
    CHECK(state->value() == Imf::DIS_TIDY);
    REQUIRE(Imf::hasWorldToCamera(header));
    REQUIRE(Imf::hasWorldToNDC(header));
    CHECK(header.findTypedAttribute<Imf::StringAttribute>("dsmInterpretation")->value() == "continuous");
    // The light looks down -y from (0, 10, 0) over a 4 x 4 window: world (0.6, -0.5, -0.9)
    // is at depth 10.5 (camera z), and worldToNDC (row vectors, p' = p M) puts it at its
    // raster position over 16 pixels, as dsm dump --world says.
    const Imath::V3f world(0.6f, -0.5f, -0.9f);
    Imath::V3f camera;
    Imf::worldToCamera(header).multVecMatrix(world, camera);
    CHECK(camera.z == Approx(10.5).margin(1e-5));
    Imath::V3f ndc;
    Imf::worldToNDC(header).multVecMatrix(world, ndc); // divides by w
    const json point = json::parse(runDsm("dump '" + map + "' --world 0.6 -0.5 -0.9 --json").out)["point"];
    CHECK(ndc.x * 16 == Approx(point["raster"][0].get<double>()).margin(1e-4));
    CHECK(ndc.y * 16 == Approx(point["raster"][1].get<double>()).margin(1e-4));

    // An independent reader: OpenImageIO reads it, and its flattening gives A = 1 - V behind
    // everything, which dsm's own slice at an infinite depth gives as V.
    if (std::system("command -v oiiotool > /dev/null 2>&1") != 0) {
        WARN("oiiotool not found (Debian's openimageio-tools): the OpenImageIO check is skipped");
        return;
    }
    const std::string flat = tmpPath("deep-flat.exr"), behind = tmpPath("deep-behind.exr");
    REQUIRE(std::system(("oiiotool --info -v '" + exr + "' > '" + tmpPath("oiio-info.txt") + "' 2>&1").c_str()) == 0);
    const std::string info = readText(tmpPath("oiio-info.txt"));
    CHECK(info.find("deep") != std::string::npos);
    REQUIRE(std::system(("oiiotool '" + exr + "' --flatten -o '" + flat + "' > /dev/null 2>&1").c_str()) == 0);
    REQUIRE(runDsm("slice '" + map + "' --depth 1e20 -o '" + behind + "'").code == 0);
    Imf::InputFile flatFile(flat.c_str()), behindFile(behind.c_str());
    std::vector<float> flatAlpha(16 * 16), v(16 * 16);
    Imf::FrameBuffer fa, fv;
    fa.insert("A",
              Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(flatAlpha.data()), sizeof(float), sizeof(float) * 16));
    fv.insert("Y", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(v.data()), sizeof(float), sizeof(float) * 16));
    flatFile.setFrameBuffer(fa);
    flatFile.readPixels(0, 15);
    behindFile.setFrameBuffer(fv);
    behindFile.readPixels(0, 15);
    for (int i = 0; i < 16 * 16; ++i) {
        INFO("pixel " << i);
        CHECK(flatAlpha[i] == Approx(1.0 - v[i]).margin(1e-4));
    }
}

TEST_CASE("dsm export keeps the light lost before a pixel's first node", "[apps][export]")
{
    // V is constant before the first node (docs/CORE.md): a first value of 0.6 is light lost
    // at that depth already, which the deep EXR must show as a sample of A = 0.4, as much as
    // a step from 1 to 0.5 is a sample of A = 0.5. A hand-made map of 3 x 1 pixels.
    const std::string map = tmpPath("first-node.dtex"), exr = tmpPath("first-node.exr");
    {
        dsm::DtexWriterSettings s;
        s.width = 3;
        s.height = 1;
        s.tileWidth = s.tileHeight = 4;
        s.durable = false;
        dsm::DtexWriter writer(map, s);
        dsm::VisibilityFunction soft(1), step(1), lit(1);
        soft.appendUniform(3.0f, 0.6f);
        step.appendUniform(2.0f, 1.0f);
        step.appendUniform(2.0f, 0.5f);
        lit.appendUniform(4.0f, 1.0f);
        lit.appendUniform(6.0f, 1.0f);
        writer.writePixel(0, 0, soft);
        writer.writePixel(1, 0, step);
        writer.writePixel(2, 0, lit);
        writer.finish();
    }
    const RunResult r = runDsm("export '" + map + "' -o '" + exr + "'");
    INFO(r.err);
    REQUIRE(r.code == 0);
    CHECK(r.out.find("2 deep samples in 2 pixels") != std::string::npos);
    const DeepExr d = readDeepExr(exr);
    REQUIRE(d.counts == std::vector<unsigned>{1, 1, 0});
    CHECK(d.z[0][0] == 3.0f);
    CHECK(d.zBack[0][0] == 3.0f);
    CHECK(d.alpha[0][0] == Approx(0.4));
    CHECK(d.z[1][0] == 2.0f);
    CHECK(d.alpha[1][0] == Approx(0.5));
    // info agrees: one fully lit pixel, none empty.
    const json info = json::parse(runDsm("info '" + map + "' --json").out);
    CHECK(info["fully_lit_pixels"] == 1);
    CHECK(info["empty_pixels"] == 0);
}

TEST_CASE("dsm plot draws a pixel's V(z) with matplotlib", "[apps][plot]")
{
    const std::string map = bakedSlabMap();
    const std::string png = tmpPath("vz.png");
    std::filesystem::remove(png);
    RunResult r = runDsm("plot '" + map + "' --pixel 8 8 -o '" + png + "'");
    INFO(r.err);
    REQUIRE(r.code == 0);
    CHECK(r.out.find("plotted") != std::string::npos);
    CHECK(readText(png).substr(1, 3) == "PNG");
    CHECK(std::filesystem::file_size(png) > 5000); // a drawn figure, not an empty file
    r = runDsm("plot '" + map + "' --world 0.6 -0.5 -0.9 -o '" + tmpPath("vz.svg") + "'");
    CHECK(r.code == 0);
    CHECK(readText(tmpPath("vz.svg")).find("<svg") != std::string::npos);
    // Without Python: one line saying so, and no picture.
    const std::string none = tmpPath("vz-none.png");
    r = runDsm("plot '" + map + "' --pixel 8 8 -o '" + none + "'");
    REQUIRE(r.code == 0);
    std::filesystem::remove(none);
    const RunResult noPython =
        runDsm("plot '" + map + "' --pixel 8 8 -o '" + none + "'", "", "DSM_PYTHON=/nonexistent/python3");
    CHECK(noPython.code == 1);
    CHECK(lineCount(noPython.err) == 1);
    CHECK(noPython.err.find("Python 3 did not start") != std::string::npos);
    CHECK(!std::filesystem::exists(none));
    CHECK(runDsm("plot '" + map + "' --pixel 8 8 -o '" + tmpPath("vz.jpg") + "'").code == 2);
    CHECK(runDsm("plot '" + map + "' -o '" + png + "'").code == 2);
}

TEST_CASE("dsm slice writes 16-bit PNGs and float EXRs of V", "[apps][export]")
{
    // Behind the card and the slab (depth 9.5) V is 0.5 exp(-1) everywhere in the window.
    const std::string map = bakedSlabMap();
    RunResult r = runDsm("slice '" + map + "' --depth 9.5 -o '" + tmpPath("slice.exr") + "'");
    INFO(r.err);
    REQUIRE(r.code == 0);
    Imf::RgbaInputFile in(tmpPath("slice.exr").c_str()); // a Y channel reads as grey
    const Imath::Box2i dw = in.dataWindow();
    CHECK(dw.max.x == 15);
    std::vector<Imf::Rgba> pixels(16 * 16);
    in.setFrameBuffer(pixels.data(), 1, 16);
    in.readPixels(dw.min.y, dw.max.y);
    CHECK(float(pixels[8 * 16 + 8].g) == Approx(BEHIND_BOTH).epsilon(1e-3)); // half precision
    r = runDsm("slice '" + map + "' --depth 9.5 --bits 16 -o '" + tmpPath("slice16.png") + "'");
    REQUIRE(r.code == 0);
    const std::string png = readText(tmpPath("slice16.png"));
    // IHDR: width, height, then bit depth 16, colour type 0 (grey).
    REQUIRE(png.size() > 26);
    CHECK(int(static_cast<unsigned char>(png[24])) == 16);
    CHECK(int(static_cast<unsigned char>(png[25])) == 0);
    CHECK(runDsm("slice '" + map + "' --depth 9.5 --bits 12 -o '" + tmpPath("slice12.png") + "'").code == 2);
    CHECK(runDsm("slice '" + map + "' --depth 9.5 -o '" + tmpPath("slice.tif") + "'").code == 2);
    // export --json
    r = runDsm("export '" + map + "' -o '" + tmpPath("slice-deep.exr") + "' --json");
    REQUIRE(r.code == 0);
    const json e = json::parse(r.out);
    CHECK(e["pixels_with_samples"].get<int>() + e["pixels_without_samples"].get<int>() == 256);
    CHECK(e["samples"].get<int>() > 0);
}

TEST_CASE("dsm render draws the camera view with map or traced shadows", "[apps][render]")
{
    const std::string map = bakedSlabMap();
    const std::string scene = tmpPath("slab.json");
    RunResult r = runDsm("render '" + scene + "' --map '" + map + "' -o '" + tmpPath("render.png") + "' --compare");
    INFO(r.err);
    REQUIRE(r.code == 0);
    CHECK(r.out.find("rendered") != std::string::npos);
    CHECK(r.out.find("compare: dsm") != std::string::npos);
    // Map lookups and traced shadows agree up to the map's resolution (16 x 16 pixels here):
    // wrong shadows either way (or shading) would differ by far more.
    const auto at = r.out.find("difference rms ");
    REQUIRE(at != std::string::npos);
    CHECK(std::stod(r.out.substr(at + 15)) < 0.05);
    CHECK(readText(tmpPath("render.png")).substr(1, 3) == "PNG");
    CHECK(r.err.find("warning") == std::string::npos); // the map is this scene's light's
    r = runDsm("render '" + scene + "' --shadows raytrace -o '" + tmpPath("render.exr") + "'");
    REQUIRE(r.code == 0);
    CHECK(std::filesystem::file_size(tmpPath("render.exr")) > 100);
    {
        // --resolution, --json, and --save-diff: the traced render and the difference kept.
        const std::string dir = tmpPath("render-diff");
        std::filesystem::remove_all(dir);
        std::filesystem::create_directories(dir);
        r = runDsm("render '" + scene + "' --map '" + map + "' -o '" + dir + "/dsm.exr' --resolution 24 16 --json " +
                   "--compare --save-diff '" + dir + "'");
        INFO(r.err);
        REQUIRE(r.code == 0);
        CHECK(lineCount(r.out) == 1);
        const json j = json::parse(r.out);
        CHECK(j["resolution"] == json::array({24, 16}));
        CHECK(j["compare"]["difference_rms"].get<double>() < 0.05);
        const RgbImage dsmImage = readExr(dir + "/dsm.exr"), traced = readExr(dir + "/raytrace.exr"),
                       difference = readExr(dir + "/difference.exr");
        REQUIRE(traced.width == 24);
        REQUIRE(difference.height == 16);
        // The saved difference is dsm - raytrace, pixel by pixel (half floats).
        double rms = 0;
        for (int y = 0; y < 16; ++y) {
            for (int x = 0; x < 24; ++x) {
                const double d = dsmImage.at(x, y, 1) - traced.at(x, y, 1);
                CHECK(difference.at(x, y, 1) == Approx(d).margin(2e-3));
                rms += d * d;
            }
        }
        CHECK(std::sqrt(rms / (24 * 16)) < 0.05);
        CHECK(readText(dir + "/difference.png").substr(1, 3) == "PNG");
        r = runDsm("render '" + scene + "' --map '" + map + "' -o '" + dir + "/x.png' --save-diff '" + dir + "'");
        CHECK(r.code == 2); // --save-diff needs --compare
    }
    {
        // The light moved after the bake: the render warns, in one line, and still renders.
        std::string moved = SLAB_SCENE;
        const std::string from = R"("from": [0, 10, 0])";
        moved.replace(moved.find(from), from.size(), R"("from": [0.5, 10, 0])");
        writeText(tmpPath("slab-moved.json"), moved);
        const RunResult m = runDsm("render '" + tmpPath("slab-moved.json") + "' --map '" + map + "' -o '" +
                                   tmpPath("render-moved.png") + "'");
        CHECK(m.code == 0);
        CHECK(lineCount(m.err) == 1);
        CHECK(m.err.rfind("dsm: warning: ", 0) == 0);
        CHECK(m.err.find("another light") != std::string::npos);
    }
    r = runDsm("render '" + scene + "' -o '" + tmpPath("render.png") + "'");
    CHECK(r.code == 2); // a missing argument
    CHECK(r.err.find("--map") != std::string::npos);
    for (const char* bad : {"--shadows ray", "--filter gauss", "--bias -0.1"}) {
        r = runDsm("render '" + scene + "' --map '" + map + "' -o '" + tmpPath("render.png") + "' " + bad);
        INFO(bad);
        CHECK(r.code == 2);
        CHECK(lineCount(r.err) == 1);
    }
    // Outputs are checked before any work: a wrong extension is a bad argument, a missing
    // folder bad input, each one line, nothing written.
    r = runDsm("render '" + scene + "' --map '" + map + "' -o '" + tmpPath("render.tif") + "'");
    CHECK(r.code == 2);
    CHECK(r.err.find(".png or .exr") != std::string::npos);
    r = runDsm("render '" + scene + "' --map '" + map + "' -o '" + tmpPath("no/such/folder/render.png") + "'");
    CHECK(r.code == 1);
    CHECK(lineCount(r.err) == 1);
    CHECK(r.err.find("does not exist") != std::string::npos);
    CHECK(r.out.empty()); // refused before rendering
    r = runDsm("bake '" + scene + "' -o '" + tmpPath("map.exr") + "'");
    CHECK(r.code == 2);
    CHECK(r.err.find(".dtex") != std::string::npos);
    CHECK(!std::filesystem::exists(tmpPath("map.exr")));
    r = runDsm("slice '" + map + "' --depth 5 -o '" + tmpPath("slice-bad.tif") + "'");
    CHECK(r.code == 2);
    CHECK(!std::filesystem::exists(tmpPath("slice-bad.tif")));
    r = runDsm("export '" + map + "' -o '" + tmpPath("deep.png") + "'");
    CHECK(r.code == 2);
}

TEST_CASE("dsm render: map shadows match traced shadows away from shadow edges", "[apps][render]")
{
    // --compare reports only image-wide numbers, which the edges dominate (the map is 16 x 16
    // pixels and lookups filter over two of them). So both images are rendered here and
    // compared where the traced image is flat: at a pixel whose 5 x 5 neighbourhood in the
    // traced image is uniform, no shadow edge is within two camera pixels, and the map's
    // lookups must give the traced visibility there (up to the map's own error: lossless
    // compression, 2 x 2 samples of a uniform occluder, half-float output).
    // The slab scene's map, rendered from its camera at 144 x 96 instead of 48 x 32 (the
    // camera does not change the map), so the shadowed ground is several pixels wide.
    const std::string map = bakedSlabMap();
    const std::string scene = tmpPath("slab-large.json");
    std::string text = SLAB_SCENE;
    const std::string small = "\"resolution\": [48, 32]";
    REQUIRE(text.find(small) != std::string::npos);
    text.replace(text.find(small), small.size(), "\"resolution\": [144, 96]");
    writeText(scene, text);
    const int W = 144, H = 96;
    RunResult r = runDsm("render '" + scene + "' --shadows raytrace -o '" + tmpPath("traced.exr") + "'");
    REQUIRE(r.code == 0);
    r = runDsm("render '" + scene + "' --map '" + map + "' -o '" + tmpPath("mapped.exr") + "'");
    REQUIRE(r.code == 0);
    const RgbImage traced = readExr(tmpPath("traced.exr"));
    const RgbImage mapped = readExr(tmpPath("mapped.exr"));
    REQUIRE(traced.width == W);
    REQUIRE(traced.height == H);
    REQUIRE(mapped.width == traced.width);
    REQUIRE(mapped.height == traced.height);
    // Flat in the traced image: every pixel of the 5 x 5 neighbourhood within 1e-3 of the
    // centre in every channel, so no shadow edge, surface edge or volume gradient is within
    // two camera pixels. (One pixel is not enough: along the light window's edge the map's
    // lookups, a width-2 triangle over map pixels of 0.25 units, blend with the lit outside
    // over a band wider than a camera pixel of about 0.08 units there.) On flat pixels the
    // map must agree to 0.005: far below the 0.65 between the lit and the shadowed ground,
    // and above half-float rounding (5e-4 at 0.85).
    const int R = 2;
    auto flat = [&](int x, int y) {
        if (x < R || y < R || x + R >= W || y + R >= H) {
            return false;
        }
        for (int dy = -R; dy <= R; ++dy) {
            for (int dx = -R; dx <= R; ++dx) {
                for (int c = 0; c < 3; ++c) {
                    if (std::abs(traced.at(x + dx, y + dy, c) - traced.at(x, y, c)) > 1e-3f) {
                        return false;
                    }
                }
            }
        }
        return true;
    };
    int flatPixels = 0;
    double worst = 0;
    for (int y = 1; y + 1 < traced.height; ++y) {
        for (int x = 1; x + 1 < traced.width; ++x) {
            if (!flat(x, y)) {
                continue;
            }
            ++flatPixels;
            for (int c = 0; c < 3; ++c) {
                INFO("pixel (" << x << ", " << y << ") channel " << c);
                const double d = std::abs(mapped.at(x, y, c) - traced.at(x, y, c));
                worst = std::max(worst, d);
                CHECK(d <= 0.005);
            }
        }
    }
    INFO("largest difference on flat pixels " << worst);
    CHECK(flatPixels >= W * H / 3); // much of the image: the test looks at something
    // Flat pixels must include the shadow, not only the lit ground and the background. The
    // camera (SCENE.md: a pinhole at from looking at to, fov 40 degrees vertical, up +y) sees
    // the ground point (1.7, -0.5, 1.7) directly: on its ray x = 6 - 4.3 s, y = 4 - 4.5 s,
    // so x < 3 only for y < 0.86, below the slab (y in [1, 3]). It lies under the light's
    // 4 x 4 window, 0.3 units (1.2 map pixels) inside its edge, behind the quad and the
    // slab: V = BEHIND_BOTH. The point (-1, -0.5, 3) lies outside the window (z > 2),
    // lit, and is seen directly too (its ray keeps z >= 3, outside the slab).
    const dsm::Vec3 from{6, 4, 6};
    const dsm::Vec3 forward = dsm::normalize(dsm::Vec3(0, 1, 0) - from);
    const dsm::Vec3 right = dsm::normalize(dsm::cross(forward, dsm::Vec3(0, 1, 0)));
    const dsm::Vec3 up = dsm::cross(right, forward);
    const double tanHalf = std::tan(20.0 * 3.14159265358979323846 / 180.0);
    auto pixelOf = [&](const dsm::Vec3& p, int& x, int& y) {
        const dsm::Vec3 d = p - from;
        const double u = dsm::dot(d, right) / dsm::dot(d, forward), v = dsm::dot(d, up) / dsm::dot(d, forward);
        x = static_cast<int>(std::floor((u / (tanHalf * W / H) + 1.0) * 0.5 * W));
        y = static_cast<int>(std::floor((1.0 - v / tanHalf) * 0.5 * H));
    };
    int sx, sy, lx, ly;
    pixelOf(dsm::Vec3(1.7, -0.5, 1.7), sx, sy);
    pixelOf(dsm::Vec3(-1, -0.5, 3), lx, ly);
    INFO("shadowed ground at pixel (" << sx << ", " << sy << "), lit ground at (" << lx << ", " << ly << ")");
    REQUIRE((sx >= 1 && sx + 1 < W && sy >= 1 && sy + 1 < H && lx >= 1 && lx + 1 < W && ly >= 1 && ly + 1 < H));
    CHECK(flat(sx, sy));
    CHECK(flat(lx, ly));
    // Both shaded as the same white ground facing the light, so their ratio is
    // (ambient + V) / (ambient + 1) for the renderer's small ambient term: far below 1/2 for
    // V = 0.18. The map agrees at both (checked above, as they are flat).
    CHECK(traced.at(sx, sy, 0) < 0.5 * traced.at(lx, ly, 0));
    CHECK(mapped.at(sx, sy, 0) < 0.5 * mapped.at(lx, ly, 0));
}

namespace {

// A ground tilted 10 degrees and a ball under a light 42 degrees off vertical, a 128^2 map
// over 6 units, every bake and lookup setting at its default: the scene of issue 13's acne.
const char* ACNE_SCENE = R"({
  "light": {"type": "directional", "from": [6, 7, 2], "to": [0, 0, 0], "up": [0, 0, 1], "size": [6, 6],
            "near": 0.1, "far": 30},
  "camera": {"from": [5, 4, 6], "to": [0, 0.5, 0], "fov": 45, "resolution": [160, 120]},
  "map": {"resolution": [128, 128]},
  "objects": [
    {"type": "quad", "center": [0, 0, 0], "normal": [0, 1, 0], "size": [8, 8],
     "transform": {"rotate": [10, 1, 0, 0]}},
    {"type": "sphere", "center": [0, 1, 0], "radius": 0.8}
  ]
})";

// Over the pixels where the traced image is flat (its 5 x 5 neighbourhood within 0.05, so no
// shadow edge, silhouette or terminator), the rms and the standard deviation of map minus
// traced: speckle shows in the second even where the first is small.
void flatDifference(const RgbImage& map, const RgbImage& traced, double& rms, double& deviation, int& count)
{
    double sum = 0, sum2 = 0;
    count = 0;
    for (int y = 2; y + 2 < traced.height; ++y) {
        for (int x = 2; x + 2 < traced.width; ++x) {
            float lo = 1e30f, hi = -1e30f;
            for (int dy = -2; dy <= 2; ++dy) {
                for (int dx = -2; dx <= 2; ++dx) {
                    lo = std::min(lo, traced.at(x + dx, y + dy, 1));
                    hi = std::max(hi, traced.at(x + dx, y + dy, 1));
                }
            }
            if (hi - lo > 0.05f) {
                continue;
            }
            const double d = double(map.at(x, y, 1)) - traced.at(x, y, 1);
            sum += d;
            sum2 += d * d;
            ++count;
        }
    }
    rms = std::sqrt(sum2 / std::max(count, 1));
    const double mean = sum / std::max(count, 1);
    deviation = std::sqrt(std::max(0.0, sum2 / std::max(count, 1) - mean * mean));
}

} // namespace

TEST_CASE("dsm render at its defaults: no shadow acne on a slanted ground and a ball", "[apps][render][acne]")
{
    // And the same under a spot light, whose pixels grow with depth (moire rings, before).
    const bool spot = GENERATE(false, true);
    std::string text = ACNE_SCENE;
    if (spot) {
        const std::string from = R"("type": "directional")", size = R"("size": [6, 6],)";
        text.replace(text.find(from), from.size(), R"("type": "spot", "fov": 70)");
        text.erase(text.find(size), size.size());
    }
    const std::string scene = tmpPath(spot ? "acne_spot.json" : "acne.json"), map = tmpPath("acne.dtex");
    writeText(scene, text);
    INFO((spot ? "spot light" : "directional light"));
    REQUIRE(runDsm("bake '" + scene + "' -o '" + map + "' -q").code == 0);
    REQUIRE(runDsm("render '" + scene + "' --map '" + map + "' -o '" + tmpPath("acne_dsm.exr") + "'").code == 0);
    REQUIRE(runDsm("render '" + scene + "' --shadows raytrace -o '" + tmpPath("acne_traced.exr") + "'").code == 0);
    REQUIRE(runDsm("render '" + scene + "' --map '" + map + "' -o '" + tmpPath("acne_fixed.exr") + "' --bias 0.02")
                .code == 0);
    const RgbImage dsmImage = readExr(tmpPath("acne_dsm.exr")), traced = readExr(tmpPath("acne_traced.exr")),
                   fixedBias = readExr(tmpPath("acne_fixed.exr"));
    double rms, deviation, fixedRms, fixedDeviation;
    int count, fixedCount;
    flatDifference(dsmImage, traced, rms, deviation, count);
    flatDifference(fixedBias, traced, fixedRms, fixedDeviation, fixedCount);
    INFO("defaults: rms " << rms << ", deviation " << deviation << " over " << count << " flat pixels; bias 0.02: rms "
                          << fixedRms << ", deviation " << fixedDeviation);
    CHECK(count > 5000);
    CHECK(rms <= 0.015);
    CHECK(deviation <= 0.01);
    // The old fixed bias of 0.02 world units speckled here: the test can tell.
    CHECK(fixedRms > 0.03);
}

TEST_CASE("dsm refuses bad scenes with one line naming the file and the JSON path", "[apps][errors]")
{
    const std::string base = R"({"light": {"type": "directional", "from": [0, 10, 0], "to": [0, 0, 0],
        "up": [0, 0, 1], "size": [4, 4]}, "map": {"resolution": [4, 4]}, "objects": [OBJ]})";
    auto scene = [&](const std::string& objects) {
        std::string s = base;
        s.replace(s.find("OBJ"), 3, objects);
        return s;
    };
    struct Case
    {
        const char* name;
        std::string text;
        const char* expected;
    };
    const std::vector<Case> cases = {
        {"syntax", "{\"light\": {", "invalid JSON"},
        {"unknown key", scene(R"({"type": "quad", "center": [0, 1, 0], "size": [1, 1], "opactiy": 0.5})"),
         "objects[0].opactiy: unknown key"},
        {"unknown type", scene(R"({"type": "teapot"})"), "objects[0].type: unknown object type"},
        {"wrong type", scene(R"({"type": "quad", "center": "here", "size": [1, 1]})"), "objects[0].center: expected"},
        {"missing file", scene(R"({"type": "mesh", "file": "nowhere.ply"})"), "objects[0].file: file \"nowhere.ply\""},
        {"infinite", scene(R"({"type": "box_volume", "min": [0, 0, 0], "max": [1, 1, 1], "density": 1e999})"),
         "number overflow parsing '1e999'"},
        {"NaN", scene(R"({"type": "box_volume", "min": [0, 0, 0], "max": [1, 1, 1], "density": NaN})"),
         "invalid JSON"},
        {"negative density", scene(R"({"type": "box_volume", "min": [0, 0, 0], "max": [1, 1, 1], "density": -1})"),
         "objects[0].density: expected a finite number >= 0"},
        {"opacity", scene(R"({"type": "quad", "center": [0, 1, 0], "size": [1, 1], "opacity": 1.5})"),
         "objects[0].opacity"},
        {"rgb opacity", scene(R"({"type": "quad", "center": [0, 1, 0], "size": [1, 1], "opacity": [0.5, 2, 0]})"),
         "objects[0].opacity[1]"},
        {"zero resolution",
         R"({"light": {"from": [0, 10, 0], "to": [0, 0, 0], "up": [0, 0, 1], "size": [4, 4]}, "map": {"resolution": [0, 4]}})",
         "map.resolution[0]"},
        {"no extent", R"({"light": {"from": [0, 10, 0], "to": [0, 0, 0], "up": [0, 0, 1], "size": [0, 4]}})",
         "light.size: the light has no extent"},
        {"spot fov", R"({"light": {"type": "spot", "from": [0, 10, 0], "to": [0, 0, 0], "fov": 0}})", "light.fov"},
        {"parallel up", R"({"light": {"from": [0, 10, 0], "to": [0, 0, 0], "up": [0, 1, 0], "size": [4, 4]}})",
         "parallel"},
        {"no light", R"({"objects": []})", "missing key \"light\""},
        // Files that are not files: named before any loader opens them (a pipe or a device
        // would hang assimp or OpenVDB, a directory would give a parser's riddle).
        {"mesh is a directory", scene(R"({"type": "mesh", "file": "."})"),
         "objects[0]: cannot open mesh"},
        {"volume on a device", scene(R"({"type": "vdb", "file": "/dev/zero"})"),
         "objects[0]: cannot open volume file '/dev/zero': not a regular file"},
    };
    for (const Case& c : cases) {
        INFO(c.name);
        const std::string path = tmpPath("bad.json");
        writeText(path, c.text);
        const RunResult r = runDsm("bake '" + path + "' -o '" + tmpPath("bad.dtex") + "'");
        INFO(r.err);
        CHECK(r.code == 1);
        CHECK(lineCount(r.err) == 1);
        CHECK(r.err.find("bad.json") != std::string::npos);
        CHECK(r.err.find(c.expected) != std::string::npos);
        CHECK_FALSE(std::filesystem::exists(tmpPath("bad.dtex")));
    }
    // The exact line for two messages: one "file: JSON path:" prefix, and none but the file
    // for a key missing at the top level.
    {
        const std::string path = tmpPath("bad.json");
        writeText(path, scene(R"({"type": "quad", "center": [0, 1, 0], "size": [1, 1], "opacity": 1.5})"));
        RunResult r = runDsm("bake '" + path + "' -o '" + tmpPath("bad.dtex") + "'");
        CHECK(r.code == 1);
        CHECK(r.err == "dsm: " + path + ": objects[0].opacity: expected a finite number in [0, 1], got 1.5\n");
        writeText(path, R"({"objects": []})");
        r = runDsm("bake '" + path + "' -o '" + tmpPath("bad.dtex") + "'");
        CHECK(r.code == 1);
        CHECK(r.err == "dsm: " + path + ": missing key \"light\"\n");
    }
    const RunResult missing = runDsm("bake '" + tmpPath("no-such-scene.json") + "' -o x.dtex");
    CHECK(missing.code == 1);
    CHECK(missing.err.find("cannot open scene file") != std::string::npos);
    // A format error in a file the scene names is also placed in the scene.
    writeText(tmpPath("not-a-volume.vdb"), "this is text\n");
    writeText(tmpPath("bad.json"), scene(R"({"type": "vdb", "file": "not-a-volume.vdb"})"));
    const RunResult notVdb = runDsm("bake '" + tmpPath("bad.json") + "' -o '" + tmpPath("bad.dtex") + "'");
    CHECK(notVdb.code == 1);
    CHECK(lineCount(notVdb.err) == 1);
    CHECK(notVdb.err.find("bad.json: objects[0]: '") != std::string::npos);
    CHECK(notVdb.err.find("not-a-volume.vdb' is not a readable OpenVDB file") != std::string::npos);
    // A scene that is a directory or an endless device: one line, no hang, no huge read.
    for (const std::string& notAScene : {std::string(DSM_TEST_TMP_DIR), std::string("/dev/zero")}) {
        const RunResult r = runDsm("bake '" + notAScene + "' -o '" + tmpPath("bad.dtex") + "'");
        INFO(r.err);
        CHECK(r.code == 1);
        CHECK(lineCount(r.err) == 1);
        CHECK(r.err.find("cannot open scene file '" + notAScene + "'") != std::string::npos);
        CHECK_FALSE(std::filesystem::exists(tmpPath("bad.dtex")));
    }
}

TEST_CASE("dsm refuses bad maps and bad arguments with one line", "[apps][errors]")
{
    writeText(tmpPath("garbage.dtex"), "this is not a deep shadow map, just text\n");
    RunResult r = runDsm("info '" + tmpPath("garbage.dtex") + "'");
    CHECK(r.code == 1);
    CHECK(lineCount(r.err) == 1);
    CHECK(r.err.find("garbage.dtex") != std::string::npos);

    // A valid map cut short.
    const std::string map = bakedSlabMap();
    const std::string bytes = readText(map);
    writeText(tmpPath("cut.dtex"), bytes.substr(0, bytes.size() / 2));
    for (const char* command : {"info", "export"}) {
        r = runDsm(std::string(command) + " '" + tmpPath("cut.dtex") + "'" +
                   (std::string(command) == "export" ? " -o '" + tmpPath("cut.exr") + "'" : ""));
        CHECK(r.code == 1);
        CHECK(lineCount(r.err) == 1);
        CHECK(r.err.find("cut.dtex") != std::string::npos);
    }
    r = runDsm("lookup '" + tmpPath("missing.dtex") + "' --world 0 0 0");
    CHECK(r.code == 1);
    CHECK(r.err.find("missing.dtex") != std::string::npos);

    r = runDsm("bake");
    CHECK(r.code == 2);
    CHECK(lineCount(r.err) == 1);
    r = runDsm("frobnicate");
    CHECK(r.code == 2);
    CHECK(r.err == "dsm: unknown command 'frobnicate' (see dsm --help)\n");
    // A typo names the command it looks like.
    r = runDsm("bak scene.json -o m.dtex");
    CHECK(r.code == 2);
    CHECK(r.err == "dsm: unknown command 'bak'; did you mean 'bake'? (see dsm --help)\n");
    r = runDsm("rendr");
    CHECK(r.err.find("did you mean 'render'?") != std::string::npos);
    r = runDsm("bake x.json -o y.dtex --samples 0");
    CHECK(r.code == 2);
    CHECK(r.err.find("samples") != std::string::npos);
    CHECK(r.err.find("(see dsm bake --help)") != std::string::npos); // the command's own help
    r = runDsm("bake x.json");
    CHECK(r.err == "dsm: --output is required (see dsm bake --help)\n");
    // Not-a-number and infinite arguments are refused, never used or silently ignored.
    for (const std::string& args : std::vector<std::string>{
             "lookup '" + map + "' --world nan 0 0", "lookup '" + map + "' --world 0 0 inf",
          "lookup '" + map + "' --world 0 0 0 --width nan", "lookup '" + map + "' --world 0 0 0 --bias nan",
          "lookup '" + map + "' --world 0 0 0 --bias -1", "dump '" + map + "' --world 0 nan 0",
          "slice '" + map + "' --depth nan -o '" + tmpPath("nan.png") + "'",
          "bake x.json -o y.dtex --epsilon nan", "bake x.json -o y.dtex --max-error inf",
          "render x.json -o y.png --width nan"}) {
        INFO(args);
        r = runDsm(args);
        CHECK(r.code == 2);
        CHECK(lineCount(r.err) == 1);
        CHECK(r.out.empty());
    }
    CHECK(!std::filesystem::exists(tmpPath("nan.png")));
    r = runDsm("--help");
    CHECK(r.code == 0);
    CHECK(r.out.find("bake") != std::string::npos);
}

TEST_CASE("The built-in example bakes and renders", "[apps][example]")
{
    const std::string folder = tmpPath("example");
    std::filesystem::remove_all(folder);
    RunResult r = runDsm("example -o '" + folder + "'");
    REQUIRE(r.code == 0);
    REQUIRE(std::filesystem::exists(folder + "/smoke.vdb"));
    r = runDsm("bake '" + folder + "/scene.json' -o '" + folder + "/map.dtex' --resolution 48 48 --samples 2 -q");
    INFO(r.err);
    REQUIRE(r.code == 0);
    r = runDsm("render '" + folder + "/scene.json' --map '" + folder + "/map.dtex' -o '" + folder + "/render.png'");
    INFO(r.err);
    REQUIRE(r.code == 0);
    r = runDsm("info '" + folder + "/map.dtex' --json");
    REQUIRE(r.code == 0);
    // The smoke and the ground shadow part of the map: some pixel ends below 1.
    CHECK(json::parse(r.out)["nodes"].get<long long>() > 0);

    // A scene from standard input ("-", or a pipe's /dev/stdin) has no folder: its relative
    // paths are the working folder's, as the shell's are.
    std::string text = readText(folder + "/scene.json");
    const std::string relative =
        std::filesystem::relative(folder + "/smoke.vdb", std::filesystem::current_path()).string();
    text.replace(text.find("\"smoke.vdb\""), std::string("\"smoke.vdb\"").size(), "\"" + relative + "\"");
    for (const char* source : {"/dev/stdin", "-"}) {
        INFO(source);
        r = runDsm(std::string("bake ") + source + " -o '" + folder + "/stdin.dtex' --resolution 16 16 --samples 1 -q",
                   text);
        INFO(r.err);
        CHECK(r.code == 0);
    }
    CHECK(json::parse(runDsm("info '" + folder + "/stdin.dtex' --json").out)["metadata"]["scene"] == "standard input");
    r = runDsm("bake - -o '" + folder + "/stdin.dtex'", readText(folder + "/scene.json"));
    CHECK(r.code == 1);
    CHECK(r.err.find("dsm: standard input: objects[1].file: file \"smoke.vdb\" does not exist (looked for ./smoke.vdb)") !=
          std::string::npos);
}

TEST_CASE("dsm export: a map under a far light exports its depth origin beside the stored Z", "[apps][export]")
{
    // The slab scene with the light a million units up: the map measures depth from just
    // before the scene, Z keeps float precision, and Z + dsmDepthOrigin is the light's depth.
    std::string text = SLAB_SCENE;
    text.replace(text.find("\"from\": [0, 10, 0]"), std::string("\"from\": [0, 10, 0]").size(), "\"from\": [0, 1000000, 0]");
    text.replace(text.find("\"far\": 20"), std::string("\"far\": 20").size(), "\"far\": 2000000");
    const std::string scene = tmpPath("far-slab.json"), map = tmpPath("far-slab.dtex"), exr = tmpPath("far-deep.exr");
    writeText(scene, text);
    REQUIRE(runDsm("bake '" + scene + "' -o '" + map + "' --quiet").code == 0);
    const RunResult info = runDsm("info '" + map + "'");
    CHECK(info.out.find("depth_origin") != std::string::npos);
    REQUIRE(runDsm("export '" + map + "' -o '" + exr + "'").code == 0);
    Imf::DeepScanLineInputFile file(exr.c_str());
    const auto* origin = file.header().findTypedAttribute<Imf::DoubleAttribute>("dsmDepthOrigin");
    REQUIRE(origin != nullptr);
    const int w = 16, h = 16, p = 8 * w + 8;
    std::vector<unsigned int> counts(w * h);
    Imf::DeepFrameBuffer fb;
    fb.insertSampleCountSlice(Imf::Slice(Imf::UINT, reinterpret_cast<char*>(counts.data()), sizeof(unsigned), sizeof(unsigned) * w));
    file.setFrameBuffer(fb);
    file.readPixelSampleCounts(0, h - 1);
    std::vector<std::vector<float>> z(w * h);
    std::vector<float*> zp(w * h);
    for (int i = 0; i < w * h; ++i) {
        z[i].resize(counts[i]);
        zp[i] = z[i].data();
    }
    fb.insert("Z", Imf::DeepSlice(Imf::FLOAT, reinterpret_cast<char*>(zp.data()), sizeof(float*), sizeof(float*) * w, sizeof(float)));
    file.setFrameBuffer(fb);
    file.readPixelSampleCounts(0, h - 1);
    file.readPixels(0, h - 1);
    REQUIRE(counts[p] >= 3);
    // The quad at height 5 is 999995 from the light.
    CHECK(origin->value() + z[p][0] == Approx(999995.0).margin(1e-3));
}

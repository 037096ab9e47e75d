// dsm render end to end: the camera view lit through the map or by traced shadows, its
// summary and --json, --compare and --save-diff, the warnings and refusals, and images that
// must agree with traced shadows (away from edges, and without acne at the defaults).

#include "CliFixtures.h"
#include "CliTestUtil.h"
#include "core/Math.h"

#include <ImfRgbaFile.h>
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <regex>

using namespace dsm::test;
using nlohmann::json;

namespace {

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

// The compare line's speed-up and difference, measured on this run: the speed-up masked as
// "N" and the difference's rms and max returned, masked as "R" and "M".
std::string maskCompare(const std::string& text, double& rms, double& max)
{
    static const std::regex difference("difference rms ([0-9.e-]+), max ([0-9.e-]+)");
    static const std::regex speedUp("\\([0-9.]+x\\)");
    std::smatch m;
    rms = max = -1;
    if (std::regex_search(text, m, difference)) {
        rms = std::stod(m[1]);
        max = std::stod(m[2]);
    }
    return std::regex_replace(std::regex_replace(text, difference, "difference rms R, max M"), speedUp, "(Nx)");
}

// What dsm render prints for the slab scene's camera view lit through its map.
std::string slabMapRender(const std::string& image)
{
    return "rendered " + image + ": 48 x 32, dsm shadows, T s (215992 shading points)\n"
           "map tiles: 4 decodes of 4 tiles, 0 evictions, cache 0.4 of 256.0 MiB\n";
}

RunResult renderSlab(const std::string& args)
{
    return runDsm("render '" + slabScene() + "' " + args);
}

} // namespace

TEST_CASE("dsm render --compare prints both renders' times and their difference", "[apps][render]")
{
    const std::string png = tmpPath("render.png");
    const RunResult r = renderSlab("--map '" + bakedSlabMap() + "' -o '" + png + "' --compare");
    INFO(r.err);
    REQUIRE(r.code == 0);
    CHECK(r.err.empty()); // the map is this scene's light's: no warning
    double rms, max;
    CHECK(maskCompare(maskTimes(r.out), rms, max) ==
          slabMapRender(png) + "compare: dsm T s, raytrace T s (Nx), difference rms R, max M\n");
    // Map lookups and traced shadows agree up to the map's resolution (16 x 16 pixels here):
    // wrong shadows either way (or shading) would differ by far more.
    CHECK(rms >= 0);
    CHECK(rms < 0.05);
    CHECK(max >= rms);
    CHECK(max <= 1);
    CHECK(readText(png).substr(1, 3) == "PNG");
}

TEST_CASE("dsm render --shadows raytrace traces every shadow ray into an EXR", "[apps][render]")
{
    const std::string exr = tmpPath("render.exr");
    const RunResult r = renderSlab("--shadows raytrace -o '" + exr + "'");
    REQUIRE(r.code == 0);
    CHECK(maskTimes(r.out) == "rendered " + exr + ": 48 x 32, raytrace shadows, T s (215992 shading points)\n");
    CHECK(std::filesystem::file_size(exr) > 100);
}

namespace {

// --resolution, --json, --compare and --save-diff: the traced render and the difference kept.
const RunResult& savedDiffRender()
{
    static RunResult r;
    if (r.code < 0) {
        const std::string dir = tmpPath("render-diff");
        std::filesystem::remove_all(dir);
        std::filesystem::create_directories(dir);
        r = renderSlab("--map '" + bakedSlabMap() + "' -o '" + dir + "/dsm.exr' --resolution 24 16 --json " +
                       "--compare --save-diff '" + dir + "'");
        INFO(r.err);
        REQUIRE(r.code == 0);
    }
    return r;
}

} // namespace

TEST_CASE("dsm render --json prints the render, its map tiles and the comparison as one object",
          "[apps][render][json]")
{
    const RunResult& r = savedDiffRender();
    const std::string dir = tmpPath("render-diff");
    CHECK(lineCount(r.out) == 1);
    json j = json::parse(r.out);
    CHECK(j["seconds"].get<double>() >= 0);
    json& compare = j["compare"];
    CHECK(compare["dsm_seconds"].get<double>() >= 0);
    CHECK(compare["raytrace_seconds"].get<double>() >= 0);
    const double rms = compare["difference_rms"], max = compare["difference_max"];
    CHECK(rms < 0.05);
    CHECK(max >= rms);
    CHECK(max <= 1);
    compare = withoutKeys(compare, {"dsm_seconds", "raytrace_seconds", "difference_rms", "difference_max"});
    const json expected = {
        {"compare", {{"saved", {dir + "/raytrace.exr", dir + "/difference.exr", dir + "/difference.png"}}}},
        {"map_tiles",
         {{"cache_budget", 268435456}, {"cache_bytes", 421296}, {"decodes", 4}, {"evictions", 0}, {"tiles", 4}}},
        {"output", dir + "/dsm.exr"},
        {"resolution", {24, 16}},
        {"shading_points", 53910},
        {"shadows", "dsm"}};
    CHECK(withoutKeys(j, {"seconds"}) == expected);
}

TEST_CASE("dsm render --save-diff keeps the traced render and dsm minus traced", "[apps][render]")
{
    savedDiffRender();
    const std::string dir = tmpPath("render-diff");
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
}

TEST_CASE("dsm render refuses --save-diff without --compare", "[apps][render][errors]")
{
    const std::string dir = tmpPath("render-diff-alone");
    std::filesystem::create_directories(dir);
    const RunResult r = renderSlab("--map '" + bakedSlabMap() + "' -o '" + dir + "/x.png' --save-diff '" + dir + "'");
    CHECK(r.code == 2);
    CHECK(r.err == "dsm: --save-diff keeps what --compare renders; add --compare (see dsm render --help)\n");
}

TEST_CASE("dsm render warns in one line when the map was baked for another light, and still renders",
          "[apps][render][warnings]")
{
    std::string moved = SLAB_SCENE;
    const std::string from = R"("from": [0, 10, 0])";
    moved.replace(moved.find(from), from.size(), R"("from": [0.5, 10, 0])");
    const std::string scene = tmpPath("slab-moved.json"), map = bakedSlabMap(), png = tmpPath("render-moved.png");
    writeText(scene, moved);
    const RunResult r = runDsm("render '" + scene + "' --map '" + map + "' -o '" + png + "'");
    CHECK(r.code == 0);
    CHECK(maskTimes(r.out) == slabMapRender(png));
    CHECK(r.err == "dsm: warning: " + map + " was baked for another light than " + scene +
                       "'s (moved, turned or resized since): its shadows will not line up; bake it again\n");
}

TEST_CASE("dsm render fits the scene's light as the bake did: no warning of another light", "[apps][render][fit]")
{
    // The light of TestBakeCommand's fitted scenes, "auto" everywhere.
    const std::string scene = tmpPath("render-fit.json"), map = tmpPath("render-fit.dtex"),
                      png = tmpPath("render-fit.png");
    writeText(scene, R"({"light": {"from": [0, 10, 0], "to": [0, 0, 0], "up": [0, 0, 1], "size": "auto",
                                   "near": "auto", "far": "auto"},
        "map": {"resolution": [16, 16], "samples": 2, "epsilon": 0, "volume_step": 0.01},
        "camera": {"from": [4, 3, 4], "to": [0, 0, 0], "resolution": [32, 24]},
        "objects": [{"type": "quad", "center": [0, 1, 0], "size": [2, 2], "opacity": 0.5},
                    {"type": "box_volume", "min": [-1, 0, -1], "max": [1, 0.5, 1], "density": 1}]})");
    REQUIRE(runDsm("bake '" + scene + "' -o '" + map + "' -q").code == 0);
    const RunResult r = runDsm("render '" + scene + "' --map '" + map + "' -o '" + png + "'");
    CHECK(r.code == 0);
    CHECK(r.err.empty());
    CHECK(maskTimes(r.out) == "rendered " + png + ": 32 x 24, dsm shadows, T s (5758 shading points)\n"
                              "map tiles: 1 decodes of 1 tiles, 0 evictions, cache 0.1 of 256.0 MiB\n");
}

TEST_CASE("dsm render with the map's shadows needs --map", "[apps][render][errors]")
{
    const RunResult r = renderSlab("-o '" + tmpPath("render.png") + "'");
    CHECK(r.code == 2);
    CHECK(r.err == "dsm: rendering with deep shadow map shadows needs --map MAP.dtex (see dsm render --help)\n");
}

TEST_CASE("dsm render refuses an unknown shadow method or filter and a negative bias", "[apps][render][errors]")
{
    struct Case
    {
        const char* args;
        const char* message;
    };
    for (const Case& c : {Case{"--shadows ray", "--shadows: ray not in {dsm,raytrace}"},
                          Case{"--filter gauss", "--filter: gauss not in {box,triangle,gaussian}"},
                          Case{"--bias -0.1", "--bias is -0.1; expected a finite depth >= 0"}}) {
        INFO(c.args);
        const RunResult r = renderSlab("--map '" + bakedSlabMap() + "' -o '" + tmpPath("render.png") + "' " + c.args);
        CHECK(r.code == 2);
        CHECK(r.err == std::string("dsm: ") + c.message + " (see dsm render --help)\n");
    }
}

// Outputs are checked before any work: a wrong extension is a bad argument, a missing folder
// bad input, each one line, nothing written.
TEST_CASE("dsm render refuses an image that is not .png or .exr", "[apps][render][errors]")
{
    const std::string tif = tmpPath("render.tif");
    const RunResult r = renderSlab("--map '" + bakedSlabMap() + "' -o '" + tif + "'");
    CHECK(r.code == 2);
    CHECK(r.err == "dsm: -o " + tif + ": images are written as .png or .exr files (see dsm render --help)\n");
    CHECK(r.out.empty());
}

TEST_CASE("dsm render refuses an image in a folder that does not exist, before rendering", "[apps][render][errors]")
{
    const std::string folder = tmpPath("no/such/folder");
    const RunResult r = renderSlab("--map '" + bakedSlabMap() + "' -o '" + folder + "/render.png'");
    CHECK(r.code == 1);
    CHECK(r.err == "dsm: cannot write '" + folder + "/render.png': the folder '" + folder + "' does not exist\n");
    CHECK(r.out.empty()); // refused before rendering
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


TEST_CASE("dsm render --save-diff makes its folder when there is none, and refuses a file", "[apps][render]")
{
    const std::string dir = tmpPath("render-new-diff/deeper");
    std::filesystem::remove_all(tmpPath("render-new-diff"));
    const RunResult r = renderSlab("--map '" + bakedSlabMap() + "' -o '" + tmpPath("render-new-diff.exr") +
                                   "' --resolution 12 8 --compare --save-diff '" + dir + "'");
    INFO(r.err);
    CHECK(r.code == 0);
    for (const char* name : {"/raytrace.exr", "/difference.exr", "/difference.png"}) {
        CHECK(std::filesystem::exists(dir + name));
    }
    const std::string file = tmpPath("render-diff-file");
    writeText(file, "not a folder");
    const RunResult refused = renderSlab("--map '" + bakedSlabMap() + "' -o '" + tmpPath("render-new-diff.exr") +
                                         "' --resolution 12 8 --compare --save-diff '" + file + "'");
    CHECK(refused.code == 1);
    CHECK(refused.err == "dsm: cannot save the difference into '" + file + "': it is a file, not a folder\n");
}

namespace {

// Issue 32's scene: a 200 x 200 ground and a ball of radius 0.5 under a fitted directional
// light, tilted. Fitted to both, the map's 256 pixels span 200 units and the ball's shadow
// falls in about one of them; with the ground a receiver only, the light is fitted to the
// ball.
std::string groundAndBall(bool groundCasts)
{
    return std::string(R"({"light": {"from": [3, 10, 2], "to": [0, 0, 0]},
        "camera": {"from": [4, 3, 4], "to": [0, 0.5, 0], "fov": 40, "resolution": [80, 60]},
        "map": {"resolution": 256},
        "objects": [{"type": "quad", "center": [0, 0, 0], "size": [200, 200])") +
           (groundCasts ? "" : R"(, "casts_shadows": false)") + R"(},
                    {"type": "sphere", "center": [0, 1, 0], "radius": 0.5}]})";
}

} // namespace

TEST_CASE("dsm render: a ground that only receives keeps the ball's shadow, and the camera still sees it",
          "[apps][render][receivers]")
{
    for (const bool groundCasts : {true, false}) {
        INFO("ground casts shadows: " << groundCasts);
        const std::string name = groundCasts ? "ground-casts" : "ground-receives";
        const std::string scene = tmpPath(name + ".json"), map = tmpPath(name + ".dtex");
        const std::string image = tmpPath(name + ".exr");
        writeText(scene, groundAndBall(groundCasts));
        REQUIRE(runDsm("bake '" + scene + "' -o '" + map + "' -q").code == 0);
        const RunResult r = runDsm("render '" + scene + "' --map '" + map + "' -o '" + image + "' --compare --json");
        INFO(r.err);
        REQUIRE(r.code == 0);
        const double rms = json::parse(r.out)["compare"]["difference_rms"].get<double>();
        if (groundCasts) {
            CHECK(rms > 0.04); // the shadow lost in the map (issue 32: rms 0.0875)
            continue;
        }
        CHECK(rms < 0.02);
        // The camera sees the ground that the light passes: nearly every pixel of the view
        // below the horizon is lit ground, not the background (0.03, 0.035, 0.045).
        const RgbImage rendered = readExr(image);
        int ground = 0;
        for (int y = rendered.height / 2; y < rendered.height; ++y) {
            for (int x = 0; x < rendered.width; ++x) {
                ground += std::abs(rendered.at(x, y, 0) - 0.03f) > 0.02f;
            }
        }
        CHECK(ground > rendered.width * (rendered.height / 2) * 9 / 10);
    }
}

// pipeline/BakePipeline.h through the library, as Python and a C++ pipeline call it: the
// request applied over the scene, refused when it contradicts itself (nothing written), the
// events in order, mip levels replacing the map whole, frames, and the summary's JSON.

#include "core/Error.h"
#include "io/DeepShadowMap.h"
#include "pipeline/BakePipeline.h"
#include "scene/SceneFile.h"

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

using namespace dsm;
namespace fs = std::filesystem;

namespace {

// A slab of extinction 0.7 between y = 1 and 2 over an opaque ground, lit straight down.
const char* SLAB = R"({
  "light": {"from": [0, 10, 0], "to": [0, 0, 0], "size": [4, 4], "near": 1, "far": 20},
  "map": {"resolution": [16, 16], "samples": 2, "epsilon": 0.001},
  "objects": [{"type": "box_volume", "min": [-1.9, 1, -1.9], "max": [1.9, 2, 1.9], "density": 0.7},
              {"type": "quad", "center": [0, 0, 0], "normal": [0, 1, 0], "size": [3, 3]}]})";

std::string folder(const std::string& name)
{
    const fs::path dir = fs::path(DSM_TEST_TMP_DIR) / name;
    fs::remove_all(dir);
    fs::create_directories(dir);
    return dir.string();
}

BakeRequest requestFor(const std::string& output)
{
    BakeRequest r;
    r.output = output;
    r.sceneName = "slab.json";
    r.threads = 2;
    return r;
}

std::string withMap(const std::string& mapBlock)
{
    std::string s = SLAB;
    const std::size_t a = s.find("\"map\": {"), b = s.find('}', a);
    return s.substr(0, a) + "\"map\": {" + mapBlock + s.substr(b);
}

// The message of what @a f throws as ArgumentError ("" if it throws nothing).
template <class F>
std::string argumentError(F f)
{
    try {
        f();
    } catch (const ArgumentError& e) {
        return e.what();
    }
    return "";
}

} // namespace

TEST_CASE("bakeScene applies the request over the scene's settings and bakes what it says", "[pipeline]")
{
    const std::string dir = folder("request");
    Scene scene = parseScene(SLAB, "slab.json", dir);
    BakeRequest r = requestFor(dir + "/slab.dtex");
    r.resolution = std::array<int, 2>{24, 20};
    r.samples = 3;
    r.epsilon = 0.02f;
    r.seed = 7;
    const BakeOutcome o = bakeScene(scene, r, {});
    CHECK(o.baked);
    CHECK(o.settings.width == 24);
    CHECK(o.settings.height == 20);
    CHECK(o.settings.samples == 3);
    CHECK(o.settings.minSamples == 0); // samples given: uniform
    CHECK(o.settings.epsilon == 0.02f);
    CHECK(o.settings.seed == 7u);
    // The estimate counts rays exactly for a uniform bake; the bake counts what it traced.
    CHECK(o.summary.rays == o.estimate.rays);
    CHECK(o.summary.fileBytes == fs::file_size(r.output));

    const DeepShadowMap map(r.output);
    CHECK(map.width() == 24);
    CHECK(map.height() == 20);
    CHECK(map.header().metadataValue("scene", "") == "slab.json");
    // Under the slab: exp(-sigma d) of a homogeneous slab of depth 1, within the epsilon.
    LookupOptions lookup;
    lookup.bias = 0.0;
    CHECK(std::abs(map.visibility(Vec3(0.2, 0.5, -0.3), lookup) - std::exp(-0.7)) < 0.021);
    CHECK(map.visibility(Vec3(0.2, 2.5, -0.3), lookup) == Approx(1.0).margin(1e-6));
}

TEST_CASE("A request that contradicts itself or the scene is an ArgumentError and writes nothing", "[pipeline]")
{
    const std::string dir = folder("refused");
    const std::string out = dir + "/refused.dtex";
    auto bakeWith = [&](const std::string& text, auto change) {
        return argumentError([&] {
            Scene scene = parseScene(text, "slab.json", dir);
            BakeRequest r = requestFor(out);
            change(r);
            bakeScene(scene, r, {});
        });
    };
    CHECK(bakeWith(SLAB, [](BakeRequest& r) { r.minSamples = 2; }) ==
          "--min-samples is 2 but samples is 2; adaptive sampling refines from fewer samples to more");
    CHECK(bakeWith(SLAB, [](BakeRequest& r) { r.volumeStep = "fine"; }) ==
          "--step is 'fine'; expected auto or a number of world units > 0");
    CHECK(bakeWith(SLAB, [](BakeRequest& r) { r.volumeStep = "-0.1"; }) ==
          "--step is '-0.1'; expected auto or a number of world units > 0");
    CHECK(bakeWith(SLAB, [](BakeRequest& r) {
              r.part = "1/2";
              r.region = {0, 0, 4, 4};
          }) == "give --part or --region, not both");
    CHECK(bakeWith(SLAB, [](BakeRequest& r) { r.part = "3/2"; }) ==
          "--part 3/2: expected K/N, part K of N (1 <= K <= N <= 65536)");
    CHECK(bakeWith(SLAB, [](BakeRequest& r) { r.region = {0, 0, 17, 4}; }) ==
          "--region 0 0 17 4 is not a non-empty rectangle X0 Y0 X1 Y1 (X0 < X1, Y0 < Y1) inside the 16 x 16 map");
    const std::string point = R"({"light": {"type": "point", "from": [0, 2, 0]}, "map": {"resolution": [32, 32]},
        "objects": [{"type": "quad", "center": [0, 0, 0], "normal": [0, 1, 0], "size": [4, 4]}]})";
    CHECK(bakeWith(point, [](BakeRequest& r) { r.region = {0, 0, 4, 4}; }) ==
          "--region is a rectangle of one image; a point light's map has six cube faces: bake it whole");
    CHECK(!fs::exists(out));
    CHECK(fs::is_empty(dir)); // no temporary either
}

TEST_CASE("The pipeline reports through its events, in order, and estimateOnly bakes nothing", "[pipeline]")
{
    const std::string dir = folder("events");
    // An automatic step on a box volume 5 wide under the 4 x 4 window.
    std::string text = withMap(R"("resolution": [16, 16], "samples": 2, "volume_step": "auto")");
    text.replace(text.find("[-1.9, 1, -1.9], \"max\": [1.9, 2, 1.9]"), 37, "[-2.5, 1, -2.5], \"max\": [2.5, 2, 2.5]");
    Scene scene = parseScene(text, "slab.json", dir);
    std::vector<std::string> log;
    BakeEvents events;
    events.note = [&](const std::string& s) { log.push_back("note: " + s); };
    events.warning = [&](const std::string& s) { log.push_back("warning: " + s); };
    events.detail = [&](const std::string& s) { log.push_back("detail: " + s); };
    int estimates = 0;
    events.estimated = [&](const BakeEstimate& e) {
        ++estimates;
        CHECK(e.pixels == 256);
        log.push_back("estimate");
    };
    BakeRequest r = requestFor(dir + "/estimate.dtex");
    r.estimateOnly = true;
    const BakeOutcome o = bakeScene(scene, r, events);
    CHECK_FALSE(o.baked);
    CHECK(estimates == 1);
    CHECK(!fs::exists(r.output));
    REQUIRE(log.size() == 4);
    // A box's extinction is constant: any step is exact, and the line says so.
    CHECK(log[0].rfind("detail: volume step auto: box 0 ", 0) == 0);
    CHECK(log[0].substr(log[0].size() - 40) == "(constant extinction, exact at any step)");
    CHECK(log[1].rfind("detail: volume steps chosen in ", 0) == 0);
    CHECK(log[2] == "warning: objects[0] (box_volume) reaches outside the light's 4 x 4 window (it needs 5 x 5 "
                    "around the light's axis)");
    CHECK(log[3] == "estimate");
}

TEST_CASE("Mip levels are written by the pipeline and replace the map whole", "[pipeline]")
{
    const std::string dir = folder("mip");
    Scene scene = parseScene(withMap(R"("resolution": [16, 16], "samples": 2, "mipmap": true,
        "compression": "zlib", "compression_level": 9)"),
                             "slab.json", dir);
    const BakeRequest r = requestFor(dir + "/mip.dtex");
    const BakeOutcome o = bakeScene(scene, r, {});
    REQUIRE(o.levels);
    // The base and each level halving it, down to 1 x 1.
    CHECK(o.levels->sizes == std::vector<std::pair<int, int>>{{16, 16}, {8, 8}, {4, 4}, {2, 2}, {1, 1}});
    CHECK(o.summary.fileBytes == fs::file_size(r.output));
    CHECK(DeepShadowMap(r.output).mipLevels() == 4);
    std::vector<std::string> files;
    for (const auto& e : fs::directory_iterator(dir)) {
        files.push_back(e.path().filename().string());
    }
    CHECK(files == std::vector<std::string>{"mip.dtex"}); // no temporary left
}

TEST_CASE("bakeSummaryJson is the outcome, key by key", "[pipeline]")
{
    const std::string dir = folder("json");
    Scene scene = parseScene(SLAB, "slab.json", dir);
    const BakeOutcome o = bakeScene(scene, requestFor(dir + "/slab.dtex"), {});
    const nlohmann::json j = nlohmann::json::parse(bakeSummaryJson(o));
    CHECK(j["output"] == dir + "/slab.dtex");
    CHECK(j["resolution"] == nlohmann::json::array({16, 16}));
    CHECK(j["samples"] == 2);
    CHECK(j["min_samples"].is_null());
    CHECK(j["rays"] == o.summary.rays);
    CHECK(j["volume_samples"] == o.summary.volume.samples);
    CHECK(j["file_bytes"] == fs::file_size(dir + "/slab.dtex"));
    CHECK(j["volume_step"] == o.settings.volumeStep); // the scene has a volume
    CHECK_FALSE(j.contains("max_error"));
    CHECK_FALSE(j.contains("mipmap_levels"));
    CHECK_FALSE(j.contains("cube_faces"));
    CHECK_FALSE(j.contains("frame"));
}

TEST_CASE("bakeSceneFile bakes each frame to its own path, checking every output first", "[pipeline]")
{
    const std::string dir = folder("frames");
    const std::string scenePath = dir + "/slab.json";
    std::ofstream(scenePath) << SLAB;
    std::vector<std::string> heard;
    std::vector<int> baked;
    const auto onFrame = [&](const FrameStart& f) {
        heard.push_back(std::to_string(f.frame) + (f.reusedSurfaces ? " kept" : "") + " " +
                        fs::path(f.output).filename().string());
    };
    const auto onBaked = [&](const BakeOutcome& o) { baked.push_back(o.frame.value_or(-1)); };
    bakeSceneFile(scenePath, "2-6:2", requestFor(dir + "/slab.$F2.dtex"), {}, onFrame, onBaked);
    CHECK(heard == std::vector<std::string>{"2 slab.02.dtex", "4 slab.04.dtex", "4 kept slab.04.dtex",
                                            "6 slab.06.dtex", "6 kept slab.06.dtex"});
    CHECK(baked == std::vector<int>{2, 4, 6});
    CHECK(DeepShadowMap(dir + "/slab.04.dtex").header().metadataValue("scene", "") == "slab.json");

    CHECK(argumentError([&] { bakeSceneFile(scenePath, "1-2", requestFor(dir + "/one.dtex"), {}, {}, {}); }) ==
          "-o " + dir + "/one.dtex is one file for 2 frames; name each frame's map with $F or $F4 (map.$F4.dtex)");
    CHECK(argumentError([&] { bakeSceneFile(scenePath, "", requestFor(dir + "/m.$F.dtex"), {}, {}, {}); }) ==
          "-o " + dir + "/m.$F.dtex names a frame ($F); give the frames with --frames A-B");
    CHECK(argumentError([&] { bakeSceneFile(scenePath, "", requestFor(dir + "/m.txt"), {}, {}, {}); }) ==
          "-o " + dir + "/m.txt: maps are written as .dtex files");
    CHECK_THROWS_AS(bakeSceneFile(scenePath, "", requestFor(dir + "/missing/m.dtex"), {}, {}, {}), IoError);
}

TEST_CASE("A sequence with max_error chooses once, on its first frame, and every frame bakes with that choice",
          "[pipeline]")
{
    const std::string dir = folder("frames-max-error");
    const std::string scenePath = dir + "/slab.json";
    std::ofstream(scenePath) << withMap(R"("resolution": [24, 24])");
    BakeRequest r = requestFor(dir + "/slab.$F.dtex");
    r.maxError = 0.05;
    std::vector<std::string> pilotLines;
    BakeEvents events;
    events.detail = [&](const std::string& line) {
        if (line.rfind("  1x1 samples: ", 0) == 0) {
            pilotLines.push_back(line); // the pilot's first knob, once per pilot
        }
    };
    std::vector<BakeOutcome> outcomes;
    bakeSceneFile(scenePath, "1-3", r, events, {}, [&](const BakeOutcome& o) { outcomes.push_back(o); });
    REQUIRE(outcomes.size() == 3);
    CHECK(pilotLines.size() == 1);
    CHECK(outcomes[0].choiceFrames.empty());
    for (const BakeOutcome& o : outcomes) {
        REQUIRE(o.choice);
        CHECK(o.settings.samples == outcomes[0].settings.samples);
        CHECK(o.settings.epsilon == outcomes[0].settings.epsilon);
        CHECK(o.settings.volumeStep == outcomes[0].settings.volumeStep);
        CHECK(o.summary.nodesAfterCompression == outcomes[0].summary.nodesAfterCompression);
    }
    CHECK(outcomes[1].choiceFrames == std::vector<int>{1});
    CHECK(outcomes[2].choiceFrames == std::vector<int>{1});
    const std::string recorded = DeepShadowMap(dir + "/slab.3.dtex").header().metadataValue("max_error", "");
    CHECK(recorded == outcomes[0].choice->describe() + "; chosen on frame 1");
    CHECK(nlohmann::json::parse(bakeSummaryJson(outcomes[2]))["max_error"]["chosen_on_frames"] ==
          nlohmann::json::array({1}));
    CHECK_FALSE(nlohmann::json::parse(bakeSummaryJson(outcomes[0]))["max_error"].contains("chosen_on_frames"));
}

namespace {

// An ASCII PLY of unit-high quads in the plane y = 1: @a strips of them, each @a width wide
// along x, evenly spread over [-0.8, 0.8], 1.6 long in z.
void writeStrips(const std::string& path, int strips, double width)
{
    std::ofstream out(path);
    out << "ply\nformat ascii 1.0\nelement vertex " << 4 * strips
        << "\nproperty float x\nproperty float y\nproperty float z\nelement face " << strips
        << "\nproperty list uchar int vertex_indices\nend_header\n";
    for (int i = 0; i < strips; ++i) {
        const double x = strips == 1 ? -0.5 * width : -0.8 + 1.6 * (i + 0.5) / strips - 0.5 * width;
        out << x << " 1 -0.8\n" << x + width << " 1 -0.8\n" << x + width << " 1 0.8\n" << x << " 1 0.8\n";
    }
    for (int i = 0; i < strips; ++i) {
        out << "4 " << 4 * i << " " << 4 * i + 1 << " " << 4 * i + 2 << " " << 4 * i + 3 << "\n";
    }
}

} // namespace

TEST_CASE("An animated sequence with max_error measures its first, middle and last frames and bakes every frame with "
          "knobs that meet E on all three",
          "[pipeline]")
{
    // Frames 1 to 5 of a mesh per frame: a wide card, then ever more and thinner strips
    // (frame 5: 24 strips a third of a map pixel wide), whose coverage needs more samples.
    const std::string dir = folder("frames-max-error-animated");
    for (int f = 1; f <= 5; ++f) {
        writeStrips(dir + "/strips." + std::to_string(f) + ".ply", f == 1 ? 1 : 6 * (f - 1), f == 1 ? 1.0 : 0.08 / f);
    }
    const std::string scenePath = dir + "/strips.json";
    std::ofstream(scenePath) << R"({"light": {"from": [0, 5, 0], "to": [0, 0, 0], "up": [0, 0, 1], "size": [2, 2],
                                              "near": 1, "far": 10},
                                    "map": {"resolution": [48, 48], "tile_size": 8},
                                    "objects": [{"type": "mesh", "file": "strips.$F.ply", "opacity": 0.8},
                                                {"type": "quad", "center": [0, 0, 0], "normal": [0, 1, 0],
                                                 "size": [3, 3]}]})";
    // Each sampled frame alone, as a one-frame sequence: its own choice.
    std::map<int, MaxErrorChoice> alone;
    for (const int f : {1, 3, 5}) {
        BakeRequest r = requestFor(dir + "/alone." + std::to_string(f) + ".dtex");
        r.maxError = 0.05;
        bakeSceneFile(scenePath, std::to_string(f), r, {}, {}, [&](const BakeOutcome& o) { alone[f] = *o.choice; });
    }
    REQUIRE(alone.size() == 3);
    // The choices those runs kept beside their maps would be read instead of measured.
    for (const auto& entry : fs::directory_iterator(dir)) {
        if (entry.path().filename().string().rfind(".dsm-max-error-", 0) == 0) {
            fs::remove(entry.path());
        }
    }
    BakeRequest r = requestFor(dir + "/strips.$F.dtex");
    r.maxError = 0.05;
    std::vector<std::string> pilots;
    BakeEvents events;
    events.detail = [&](const std::string& line) {
        if (line.find("1x1 samples: noise") != std::string::npos) {
            pilots.push_back(line.substr(0, line.find(':'))); // "frame 3"
        }
    };
    std::vector<BakeOutcome> outcomes;
    bakeSceneFile(scenePath, "1-5", r, events, {}, [&](const BakeOutcome& o) { outcomes.push_back(o); });
    REQUIRE(outcomes.size() == 5);
    CHECK(pilots == std::vector<std::string>{"frame 1", "frame 3", "frame 5"});
    int samples = 0;
    float epsilon = 1.0f;
    for (const auto& [f, c] : alone) {
        samples = std::max(samples, c.settings.samples);
        epsilon = std::min(epsilon, c.settings.epsilon);
    }
    CHECK(samples > alone[1].settings.samples); // the strips ask for more than the card
    for (const BakeOutcome& o : outcomes) {
        INFO("frame " << *o.frame);
        REQUIRE(o.choice);
        CHECK(o.settings.samples == samples);
        CHECK(o.settings.epsilon == epsilon);
        CHECK(o.choiceFrames == std::vector<int>{1, 3, 5});
        CHECK(o.choice->met == (alone[1].met && alone[3].met && alone[5].met));
    }
    const std::string recorded = DeepShadowMap(dir + "/strips.2.dtex").header().metadataValue("max_error", "");
    CHECK(recorded.size() > std::string("; chosen on frames 1, 3 and 5").size());
    CHECK(recorded.substr(recorded.size() - std::string("; chosen on frames 1, 3 and 5").size()) ==
          "; chosen on frames 1, 3 and 5");
}

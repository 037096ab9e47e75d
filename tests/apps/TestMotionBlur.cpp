// Motion blur through the real command line: a scene file's "shutter" and "motion".

#include "CliTestUtil.h"

#include "io/DeepShadowMap.h"

#include <catch2/catch.hpp>

#include <filesystem>
#include <string>

using namespace dsm;
using namespace dsm::test;

namespace {

// A 1-unit, 1-pixel map under a light at y = 10 looking down; an opaque quad at height 3
// whose edge sweeps from x = 0.5 (the pixel's edge) to x = 0 over the shutter, as @a motion.
std::string sweepScene(const std::string& map, const std::string& object)
{
    return R"({"light": {"type": "directional", "from": [0, 10, 0], "to": [0, 0, 0], "up": [0, 0, 1],
                         "size": [1, 1], "near": 0, "far": 20},
               "map": {"resolution": [1, 1], "samples": 32, "filter": {"type": "box", "width": 1},
                       "epsilon": 0)" + map + R"(},
               "objects": [)" + object + "]}";
}

const std::string SWEEPING_QUAD = R"({"type": "quad", "center": [5.5, 3, 0], "size": [10, 10],
    "motion": [{"translate": [0, 0, 0]}, {"translate": [-0.5, 0, 0]}]})";

} // namespace

TEST_CASE("dsm bake: a quad sweeping over the shutter shadows a quarter of its pixel, the same file for any thread "
          "count",
          "[apps][motion]")
{
    writeText(tmpPath("sweep.json"), sweepScene(R"(, "shutter": [-0.25, 0.25])", SWEEPING_QUAD));
    for (const char* threads : {"1", "2"}) {
        const RunResult r = runDsm("bake '" + tmpPath("sweep.json") + "' -o '" + tmpPath(std::string("sweep") + threads +
                                                                                        ".dtex") + "' --threads " + threads);
        INFO(r.err);
        REQUIRE(r.code == 0);
    }
    CHECK(readText(tmpPath("sweep1.dtex")) == readText(tmpPath("sweep2.dtex")));
    const DeepShadowMap map(tmpPath("sweep1.dtex"));
    CHECK(map.pixelVisibility(0, 0, 7.5) == Approx(0.75).margin(0.01));
    std::string shutter;
    for (const auto& [key, value] : map.metadata()) {
        shutter = key == "shutter" ? value : shutter;
    }
    CHECK(shutter == "-0.25 0.25");
}

TEST_CASE("dsm bake: motion blur's mistakes are refused with one line naming the key", "[apps][motion][errors]")
{
    auto refusal = [](const std::string& scene) {
        writeText(tmpPath("badmotion.json"), scene);
        const RunResult r = runDsm("bake '" + tmpPath("badmotion.json") + "' -o '" + tmpPath("badmotion.dtex") + "'");
        CHECK(r.code != 0);
        CHECK(lineCount(r.err) == 1);
        CHECK(!std::filesystem::exists(tmpPath("badmotion.dtex")));
        return r.err;
    };
    CHECK_THAT(refusal(sweepScene("", SWEEPING_QUAD)),
               Catch::Contains("objects[0].motion") && Catch::Contains("needs the map's \"shutter\""));
    CHECK_THAT(refusal(sweepScene(R"(, "shutter": [1, 1])", SWEEPING_QUAD)),
               Catch::Contains("map.shutter") && Catch::Contains("close > open"));
    CHECK_THAT(refusal(sweepScene(R"(, "shutter": [0, 1])",
                                  R"({"type": "quad", "center": [0, 3, 0], "size": [1, 1], "transform": {"translate": [1, 0, 0]},
                                      "motion": [{"translate": [0, 0, 0]}, {"translate": [1, 0, 0]}]})")),
               Catch::Contains("replaces \"transform\""));
    CHECK_THAT(refusal(sweepScene(R"(, "shutter": [0, 1])",
                                  R"({"type": "quad", "center": [0, 3, 0], "size": [1, 1], "motion": [{"translate": [0, 0, 0]}]})")),
               Catch::Contains("2 to 129 transforms"));
    CHECK_THAT(refusal(sweepScene(R"(, "shutter": [0, 1])",
                                  R"({"type": "box_volume", "min": [0, 0, 0], "max": [1, 1, 1], "density": 1,
                                      "motion": [{"translate": [0, 0, 0]}, {"translate": [1, 0, 0]}]})")),
               Catch::Contains("volumes are not motion-blurred"));
}

TEST_CASE("dsm bake: an Embree XML TransformAnimation blurs as it moves, and a TimeRange shows it only then",
          "[apps][motion]")
{
    auto visibility = [](const std::string& animation) {
        writeText(tmpPath("animated.xml"),
                  R"(<scene><assign type="scene"><QuadMesh id="q"><positions>0 3 -5 10 3 -5 10 3 5 0 3 5</positions>
                     <indices>0 1 2 3</indices></QuadMesh></assign>)" + animation + "</scene>");
        writeText(tmpPath("animated.json"), sweepScene("", R"({"type": "mesh", "file": ")" + tmpPath("animated.xml") + R"("})"));
        const RunResult r = runDsm("bake '" + tmpPath("animated.json") + "' -o '" + tmpPath("animated.dtex") + "' -q");
        INFO(r.err);
        REQUIRE(r.code == 0);
        return double(DeepShadowMap(tmpPath("animated.dtex")).pixelVisibility(0, 0, 7.5));
    };
    // The quad's edge from x = 0.5 to x = 0 over the shutter: a quarter of the pixel on average.
    CHECK(visibility(R"(<TransformAnimation><AffineSpace translate="0.5 0 0"/><AffineSpace translate="0 0 0"/>
                        <ref id="q"/></TransformAnimation>)") == Approx(0.75).margin(0.01));
    // Standing over the whole pixel (x from -1), but only in the first half of the shutter.
    CHECK(visibility(R"(<TimeRange time="0 0.5"><TransformAnimation><AffineSpace translate="-1 0 0"/>
                        <AffineSpace translate="-1 0 0"/><ref id="q"/></TransformAnimation></TimeRange>)") ==
          Approx(0.5).margin(0.01));
}

// dsm info end to end: the description of a map, in lines and as JSON.

#include "CliFixtures.h"
#include "CliTestUtil.h"

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <filesystem>

using namespace dsm::test;
using nlohmann::json;

namespace {

// The slab scene's light: looking down -y from (0, 10, 0) over a 4 x 4 window of 16 x 16
// pixels, its up +z; light x is world -x.
const json SLAB_LIGHT_TO_RASTER = {{4.0, 0.0, 0.0, 8.0}, {0.0, -4.0, 0.0, 8.0}, {0.0, 0.0, 1.0, 0.0}, {0.0, 0.0, 0.0, 1.0}};
const json SLAB_WORLD_TO_LIGHT = {
    {-1.0, 0.0, 0.0, 0.0}, {0.0, 0.0, 1.0, 0.0}, {0.0, -1.0, 0.0, 10.0}, {0.0, 0.0, 0.0, 1.0}};

} // namespace

TEST_CASE("dsm info describes the map in lines", "[apps][info]")
{
    const std::string map = bakedSlabMap();
    const RunResult r = runDsm("info '" + map + "'");
    REQUIRE(r.code == 0);
    CHECK(r.err.empty());
    // 4 tiles of 8 x 8; 205 nodes in every pixel (the quad's step, 200 volume steps, the
    // ground); the card at depth 5 is the nearest node, the ground at 10.5 the farthest.
    CHECK(r.out == map + ": DTEX 1.0, 16 x 16 pixels, 1 channel, float32 values, continuous interpretation, epsilon 0\n"
                         "tiles: 4 (2 x 2 of 8 x 8 pixels), 0 empty; compression zstd (4 tiles)\n"
                         "nodes: 52480, 205.00 per pixel on average, 205 at most\n"
                         "pixels: 0 empty (no nodes), 0 fully lit (V = 1 at every depth, as in the deep EXR export)\n"
                         "depths: 5 to 10.5\n"
                         "lookup defaults: triangle 2 filter, self-shadowing bias 0.375 (a surface at 45 degrees; a "
                         "surface normal scales it)\n"
                         "size: 7.5 KiB (deep data 6.67 KiB, 413 KiB decoded)\n"
                         "scene: slab.json\n"
                         "bake: samples 2x2, filter box 1, epsilon 0, volume step 0.01, cutoff 0, seed 0\n"
                         "filter: box 1\n"
                         "lookup_filter: triangle 2\n"
                         "light: LightProjection(directional, from [0, 10, 0] to [0, 0, 0], 16 x 16, window 4 x 4, "
                         "depth 0.1 to 20)\n"
                         "software: dsm 0.1.0\n");
}

TEST_CASE("dsm info --json describes the map as one object", "[apps][info][json]")
{
    const std::string map = bakedSlabMap();
    const RunResult r = runDsm("info '" + map + "' --json");
    REQUIRE(r.code == 0);
    CHECK(r.err.empty());
    // As the lines say; tiles are not compressed at the default; the recorded lookup filter
    // (triangle 2) beside the bake's (box 1). The bias at 45 degrees: the two filters' radii
    // (1 pixel and half a pixel of 0.25 units) for a slope of 1, one value per axis.
    const json expected = {
        {"channels", 1},
        {"compression", {{"decoded_bytes", 422976}, {"stored_bytes", 6832}, {"tiles", {{"zstd", 4}}}}},
        {"data_size", 6832},
        {"depth_origin", 0.0},
        {"depth_range", {5.0, 10.5}},
        {"empty_pixels", 0},
        {"empty_tiles", 0},
        {"encoding", "float32"},
        {"epsilon", 0.0},
        {"file", map},
        {"file_size", std::filesystem::file_size(map)},
        {"fully_lit_pixels", 0},
        {"interpretation", "continuous"},
        {"light_to_raster", SLAB_LIGHT_TO_RASTER},
        {"lookup_defaults", {{"bias_45_degrees", {0.37500476837158203, 0.3750100135804808}}, {"filter", "triangle 2"}}},
        {"metadata",
         {{"bake", "samples 2x2, filter box 1, epsilon 0, volume step 0.01, cutoff 0, seed 0"},
          {"filter", "box 1"},
          {"light", "LightProjection(directional, from [0, 10, 0] to [0, 0, 0], 16 x 16, window 4 x 4, depth 0.1 to 20)"},
          {"lookup_filter", "triangle 2"},
          {"scene", "slab.json"},
          {"software", "dsm 0.1.0"}}},
        {"nodes", 52480},
        {"nodes_per_pixel", {{"max", 205}, {"mean", 205.0}}},
        {"resolution", {16, 16}},
        {"tile_size", {8, 8}},
        {"tiles", 4},
        {"version", "1.0"},
        {"world_to_light", SLAB_WORLD_TO_LIGHT}};
    CHECK(json::parse(r.out) == expected);
}

TEST_CASE("dsm info --json prints a float epsilon as its decimal", "[apps][info][json]")
{
    // Clean numbers: the float epsilon 0.01 prints as 0.01, not 0.009999999776482582.
    const std::string scene = tmpPath("slab-eps.json"), map = tmpPath("slab-eps.dtex");
    writeText(scene, SLAB_SCENE);
    REQUIRE(runDsm("bake '" + scene + "' -o '" + map + "' --epsilon 0.01 -q").code == 0);
    const RunResult r = runDsm("info '" + map + "' --json");
    REQUIRE(r.code == 0);
    CHECK(json::parse(r.out)["epsilon"].get<double>() == 0.01);
    const std::vector<std::string> text = lines(r.out);
    CHECK(std::count(text.begin(), text.end(), "  \"epsilon\": 0.01,") == 1);
}

TEST_CASE("dsm info --json counts pixels whose nodes are all V = 1 as fully lit, not empty", "[apps][info][json]")
{
    // Pixels with nodes but V = 1 at every depth (a card of opacity 1e-4 rounds to 1 in
    // float16) are fully lit, not empty: info counts them as the deep EXR export does. The
    // faint card covers raster x < 8; the Gaussian (radius 1 pixel) reaches it from the
    // opacity-0.5 card in columns 7 and up, so columns 0-6 are fully lit: 7 x 16.
    const json info = json::parse(runDsm("info '" + bakedFaintMap() + "' --json").out);
    CHECK(info["empty_pixels"] == 0);
    CHECK(info["fully_lit_pixels"] == 112);
}

TEST_CASE("dsm info says a map's fully lit pixels and its depths in lines, without alpha", "[apps][info]")
{
    const std::string map = bakedFaintMap();
    const RunResult r = runDsm("info '" + map + "'");
    REQUIRE(r.code == 0);
    CHECK(r.out ==
          map + ": DTEX 1.0, 16 x 16 pixels, 1 channel, float16 values, continuous interpretation, epsilon 0.001\n"
                "tiles: 1 (1 x 1 of 32 x 32 pixels), 0 empty; compression zstd (1 tiles)\n"
                "nodes: 400, 1.56 per pixel on average, 2 at most\n"
                "pixels: 0 empty (no nodes), 112 fully lit (V = 1 at every depth, as in the deep EXR export)\n"
                "depths: 8 to 8\n"
                "lookup defaults: triangle 2 filter, self-shadowing bias 0.5 (a surface at 45 degrees; a surface "
                "normal scales it)\n"
                "size: 1.23 KiB (deep data 504 bytes, 5.36 KiB decoded)\n"
                "scene: faint.json\n"
                "light_fit: near 7.8, far 8.2\n"
                "bake: samples 2x2, filter gaussian 2, epsilon 0.001, volume step 0.05, cutoff 0, seed 0\n"
                "filter: gaussian 2\n"
                "lookup_filter: triangle 2\n"
                "light: LightProjection(directional, from [0, 10, 0] to [0, 0, 0], 16 x 16, window 4 x 4, depth "
                "7.79999 to 8.20001)\n"
                "software: dsm 0.1.0\n");
}

TEST_CASE("dsm info counts a hand-made map's pixel of V = 1 as fully lit and none as empty", "[apps][info][json]")
{
    // Of the 3 x 1 pixels, the third holds V = 1 at depths 4 and 6.
    const json info = json::parse(runDsm("info '" + firstNodeMap() + "' --json").out);
    CHECK(info["fully_lit_pixels"] == 1);
    CHECK(info["empty_pixels"] == 0);
}

TEST_CASE("dsm info gives a far light's map's depths from its depth origin", "[apps][info]")
{
    // The light a million units up: depths are stored from just before the scene, the quad
    // at 999995 from the light, and the metadata records the origin.
    const std::string map = bakedFarSlabMap();
    const RunResult r = runDsm("info '" + map + "'");
    REQUIRE(r.code == 0);
    CHECK(r.out == map + ": DTEX 1.0, 16 x 16 pixels, 1 channel, float32 values, continuous interpretation, epsilon 0\n"
                         "tiles: 4 (2 x 2 of 8 x 8 pixels), 0 empty; compression zstd (4 tiles)\n"
                         "nodes: 52480, 205.00 per pixel on average, 205 at most\n"
                         "pixels: 0 empty (no nodes), 0 fully lit (V = 1 at every depth, as in the deep EXR export)\n"
                         "depths: 1.019624 to 6.519624 from the depth origin 999993.9803755756\n"
                         "lookup defaults: triangle 2 filter, self-shadowing bias 0.375 (a surface at 45 degrees; a "
                         "surface normal scales it)\n"
                         "size: 7.63 KiB (deep data 6.74 KiB, 413 KiB decoded)\n"
                         "scene: far-slab.json\n"
                         "bake: samples 2x2, filter box 1, epsilon 0, volume step 0.01, cutoff 0, seed 0\n"
                         "filter: box 1\n"
                         "lookup_filter: triangle 2\n"
                         "light: LightProjection(directional, from [0, 1000000, 0] to [0, 0, 0], 16 x 16, window 4 x "
                         "4, depth 0.1 to 2e+06, depth origin 999994)\n"
                         "depth_origin: 999993.9803755756\n"
                         "software: dsm 0.1.0\n");
}

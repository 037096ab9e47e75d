// dsm dump and dsm plot end to end: one pixel's nodes, as text, as JSON and drawn.

#include "CliFixtures.h"
#include "CliTestUtil.h"

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>

using namespace dsm::test;
using nlohmann::json;

namespace {

// A stored float as dump prints it: nine significant digits, enough to read it back.
std::string float9(double value)
{
    char text[32];
    std::snprintf(text, sizeof text, "%.9g", value);
    return text;
}

json dumpJson(const std::string& args)
{
    const RunResult r = runDsm("dump '" + bakedSlabMap() + "' " + args + " --json");
    INFO(r.err);
    REQUIRE(r.code == 0);
    return json::parse(r.out);
}

} // namespace

TEST_CASE("dsm dump prints a pixel's nodes, one line each", "[apps][dump]")
{
    const RunResult r = runDsm("dump '" + bakedSlabMap() + "' --pixel 8 8");
    REQUIRE(r.code == 0);
    CHECK(r.err.empty());
    // The quad's step at depth 5 first; every node as the JSON dump gives it.
    const json nodes = dumpJson("--pixel 8 8")["nodes"];
    REQUIRE(nodes.size() == 205);
    std::string expected = "pixel (8, 8): 205 nodes\n";
    for (const json& node : nodes) {
        expected += "  z " + float9(node["z"].get<double>()) + ": " + float9(node["v"][0].get<double>()) + "\n";
    }
    CHECK(r.out == expected);
    const std::vector<std::string> text = lines(r.out);
    CHECK(text[1] == "  z 5: 1");
    CHECK(text[2] == "  z 5: 0.5");
}

TEST_CASE("dsm dump --json gives a pixel's nodes: the quad's step, the slab's falloff, the ground", "[apps][dump][json]")
{
    json dump = dumpJson("--pixel 8 8");
    const json nodes = dump["nodes"];
    CHECK(withoutKeys(dump, {"nodes"}) == json{{"channels", 1}, {"pixel", {8, 8}}});
    // The card steps from 1 to 0.5 at depth 5; V stays 0.5 to the slab at depth 7, falls as
    // 0.5 exp(-0.5 (z - 7)) through it in steps of 0.01 to depth 9, and stays there to the
    // ground at depth 10.5, which stops the rest.
    REQUIRE(nodes.size() == 205);
    CHECK(nodes[0] == json{{"v", {1.0}}, {"z", 5.0}});
    CHECK(nodes[1] == json{{"v", {0.5}}, {"z", 5.0}});
    CHECK(nodes[2] == json{{"v", {0.5}}, {"z", 7.0}});
    for (std::size_t k = 2; k < 203; ++k) {
        const double z = nodes[k]["z"];
        INFO("node " << k << " at depth " << z);
        CHECK(z == Approx(7 + 0.01 * double(k - 2)).margin(1e-5));
        CHECK(nodes[k]["v"][0].get<double>() == Approx(0.5 * std::exp(-0.5 * (z - 7))).margin(1e-6));
    }
    CHECK(nodes[203]["z"] == 10.5);
    CHECK(nodes[203]["v"][0].get<double>() == Approx(BEHIND_BOTH).margin(1e-6));
    CHECK(nodes[204] == json{{"v", {0.0}}, {"z", 10.5}});
}

TEST_CASE("dsm dump refuses a pixel outside the map", "[apps][dump][errors]")
{
    const RunResult r = runDsm("dump '" + bakedSlabMap() + "' --pixel 99 0");
    CHECK(r.code == 1);
    CHECK(r.err == "dsm: pixel (99, 0) is outside the 16 x 16 map\n");
}

TEST_CASE("dsm dump --world gives the pixel a world point falls in, its raster position and depth",
          "[apps][dump][json]")
{
    // Under this light (4 pixels a unit, light x = world -x, raster y = 8 - 4 z) the point
    // (0.6, -0.5, -0.9) is at raster (5.6, 11.6), depth 10 - y, in pixel (5, 11).
    const json byPoint = dumpJson("--world 0.6 -0.5 -0.9");
    CHECK(byPoint["point"] == json{{"depth", 10.5}, {"raster", {5.6, 11.6}}, {"world", {0.6, -0.5, -0.9}}});
    const double rx = byPoint["point"]["raster"][0], ry = byPoint["point"]["raster"][1];
    CHECK(byPoint["pixel"] == json{static_cast<int>(std::floor(rx)), static_cast<int>(std::floor(ry))});
    CHECK(withoutKeys(byPoint, {"nodes", "point"}) == json{{"channels", 1}, {"pixel", {5, 11}}});
}

TEST_CASE("dsm dump --world gives the nodes of the pixel the point falls in", "[apps][dump][json]")
{
    CHECK(dumpJson("--world 0.6 -0.5 -0.9")["nodes"] == dumpJson("--pixel 5 11")["nodes"]);
}

TEST_CASE("dsm dump --world prints the point's raster position and depth before the pixel's nodes", "[apps][dump]")
{
    const RunResult r = runDsm("dump '" + bakedSlabMap() + "' --world 0.6 -0.5 -0.9");
    REQUIRE(r.code == 0);
    const RunResult pixel = runDsm("dump '" + bakedSlabMap() + "' --pixel 5 11");
    CHECK(r.out == "point (0.6, -0.5, -0.9): raster (5.6, 11.6), depth 10.5\n" + pixel.out);
}

TEST_CASE("dsm dump refuses a world point outside the map", "[apps][dump][errors]")
{
    const RunResult r = runDsm("dump '" + bakedSlabMap() + "' --world 50 0 0");
    CHECK(r.code == 1);
    CHECK(r.err == "dsm: the point (50, 0, 0) is outside the 16 x 16 map (raster -192, 8)\n");
}

TEST_CASE("dsm dump needs --pixel or --world", "[apps][dump][errors]")
{
    const RunResult r = runDsm("dump '" + bakedSlabMap() + "'");
    CHECK(r.code == 2);
    CHECK(r.err == "dsm: dump needs --pixel I J or --world X Y Z (one of them) (see dsm dump --help)\n");
}

TEST_CASE("dsm plot draws a pixel's V(z) into a PNG with matplotlib", "[apps][plot]")
{
    const std::string png = tmpPath("vz.png");
    std::filesystem::remove(png);
    const RunResult r = runDsm("plot '" + bakedSlabMap() + "' --pixel 8 8 -o '" + png + "'");
    INFO(r.err);
    REQUIRE(r.code == 0);
    CHECK(r.out == "plotted " + png + ": pixel (8, 8), 205 nodes\n");
    CHECK(readText(png).substr(1, 3) == "PNG");
    CHECK(std::filesystem::file_size(png) > 5000); // a drawn figure, not an empty file
}

TEST_CASE("dsm plot --world draws the pixel the point falls in, as an SVG", "[apps][plot]")
{
    const std::string svg = tmpPath("vz.svg");
    const RunResult r = runDsm("plot '" + bakedSlabMap() + "' --world 0.6 -0.5 -0.9 -o '" + svg + "'");
    INFO(r.err);
    REQUIRE(r.code == 0);
    CHECK(r.out == "plotted " + svg + ": pixel (5, 11), 205 nodes\n");
    // matplotlib's SVG: the XML declaration, the SVG 1.1 doctype, then the svg element.
    const std::vector<std::string> text = lines(readText(svg));
    REQUIRE(text.size() > 3);
    CHECK(text[0] == R"(<?xml version="1.0" encoding="utf-8" standalone="no"?>)");
    CHECK(text[1] == R"(<!DOCTYPE svg PUBLIC "-//W3C//DTD SVG 1.1//EN")");
    CHECK(text[3].rfind("<svg ", 0) == 0);
}

TEST_CASE("dsm plot without Python says so in one line and draws nothing", "[apps][plot][errors]")
{
    const std::string map = bakedSlabMap(), none = tmpPath("vz-none.png");
    REQUIRE(runDsm("plot '" + map + "' --pixel 8 8 -o '" + none + "'").code == 0); // it draws with Python
    std::filesystem::remove(none);
    const RunResult r = runDsm("plot '" + map + "' --pixel 8 8 -o '" + none + "'", "", "DSM_PYTHON=/nonexistent/python3");
    CHECK(r.code == 1);
    CHECK(r.err == "dsm: cannot draw " + none + ": " + std::string(DSM_SOURCE_DIR) +
                       "/scripts/plot_vz.py exited with status 127 (Python 3 did not start; set DSM_PYTHON)\n");
    CHECK(!std::filesystem::exists(none));
}

TEST_CASE("dsm plot refuses an image type matplotlib is not asked to write", "[apps][plot][errors]")
{
    const std::string jpg = tmpPath("vz.jpg");
    const RunResult r = runDsm("plot '" + bakedSlabMap() + "' --pixel 8 8 -o '" + jpg + "'");
    CHECK(r.code == 2);
    CHECK(r.err == "dsm: -o " + jpg + ": plots are written as .png or .pdf or .svg files (see dsm plot --help)\n");
}

TEST_CASE("dsm plot needs --pixel or --world", "[apps][plot][errors]")
{
    const RunResult r = runDsm("plot '" + bakedSlabMap() + "' -o '" + tmpPath("vz.png") + "'");
    CHECK(r.code == 2);
    CHECK(r.err == "dsm: plot needs --pixel I J or --world X Y Z (one of them) (see dsm plot --help)\n");
}

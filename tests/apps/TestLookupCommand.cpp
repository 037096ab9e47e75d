// dsm lookup end to end: filtered visibility at world points on the slab scene's map, whose
// values are known analytically, and the arguments it refuses.

#include "CliFixtures.h"
#include "CliTestUtil.h"

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>

using namespace dsm::test;
using nlohmann::json;

namespace {

RunResult lookup(const std::string& args, const std::string& input = "")
{
    return runDsm("lookup '" + bakedSlabMap() + "' " + args, input);
}

} // namespace

TEST_CASE("dsm lookup gives the analytic visibility behind the card and the slab", "[apps][lookup]")
{
    const RunResult r = lookup("--world 0.3 0 0.2");
    REQUIRE(r.code == 0);
    CHECK(r.out == "0.18394\n");
    CHECK(std::stod(r.out) == Approx(BEHIND_BOTH).margin(1e-4));
}

// On the opaque ground (y = -0.5, facing the light): the default bias, the map's own for a
// surface there, reads the light that reaches it, not the ground's own step; with no bias the
// ground shadows itself.
TEST_CASE("dsm lookup's default bias reads the light that reaches an opaque surface", "[apps][lookup][bias]")
{
    const RunResult r = lookup("--world 0.3 -0.5 0.2");
    REQUIRE(r.code == 0);
    CHECK(r.out == "0.18394\n");
    CHECK(std::stod(r.out) == Approx(BEHIND_BOTH).margin(1e-4));
}

TEST_CASE("dsm lookup --normal: the default bias along a surface's normal still reads the light reaching it",
          "[apps][lookup][bias]")
{
    // Along the ground's normal the slope-scaled bias is a few float ulps only.
    const RunResult r = lookup("--world 0.3 -0.5 0.2 --normal 0 1 0");
    REQUIRE(r.code == 0);
    CHECK(r.out == "0.18394\n");
    CHECK(std::stod(r.out) == Approx(BEHIND_BOTH).margin(1e-4));
}

TEST_CASE("dsm lookup --bias 0 on an opaque surface: the surface shadows itself", "[apps][lookup][bias]")
{
    const RunResult r = lookup("--world 0.3 -0.5 0.2 --bias 0");
    REQUIRE(r.code == 0);
    CHECK(r.out == "0\n");
}

TEST_CASE("dsm lookup refuses a negative or NaN bias and a zero or NaN normal", "[apps][lookup][errors]")
{
    struct Case
    {
        const char* args;
        const char* message;
    };
    for (const Case& c : {Case{"--bias -1", "--bias is -1; expected a finite depth >= 0"},
                          Case{"--bias nan", "--bias is nan; expected a finite depth >= 0"},
                          Case{"--normal 0 0 0", "--normal is 0 0 0; expected a finite non-zero vector"},
                          Case{"--normal nan 1 0", "--normal is nan 1 0; expected a finite non-zero vector"}}) {
        INFO(c.args);
        const RunResult r = lookup(std::string("--world 0.3 -0.5 0.2 ") + c.args);
        CHECK(r.code == 2);
        CHECK(r.err == std::string("dsm: ") + c.message + " (see dsm lookup --help)\n");
        CHECK(r.out.empty());
    }
}

TEST_CASE("dsm lookup --points reads x y z lines, printing comments and blank lines back", "[apps][lookup]")
{
    // Between the quad and the slab, and in the middle of the slab: points in a volume, where
    // no surface can shadow itself, take no bias.
    writeText(tmpPath("points.txt"), "0.3 4 0.2\n# a comment\n\n-1 2 1\n1.5 0 -1.5\n");
    const RunResult r = lookup("--points '" + tmpPath("points.txt") + "' --bias 0");
    REQUIRE(r.code == 0);
    CHECK(r.out == "0.5\n# a comment\n\n0.303265\n0.18394\n"); // a line out for each line in
    double a, b, c;
    REQUIRE(std::sscanf(r.out.c_str(), "%lf\n# a comment\n\n%lf\n%lf", &a, &b, &c) == 3);
    CHECK(a == Approx(0.5).margin(1e-4));
    CHECK(b == Approx(0.5 * std::exp(-0.5)).margin(1e-4));
    CHECK(c == Approx(BEHIND_BOTH).margin(1e-4));
}

TEST_CASE("dsm lookup --points - --json reads standard input and prints an object a point", "[apps][lookup][json]")
{
    // A width-3 Gaussian over a region where V is the same everywhere gives that V.
    const RunResult r = lookup("--points - --filter gaussian --width 3 --json", "0.3 0 0.2\n");
    REQUIRE(r.code == 0);
    const json j = json::parse(r.out);
    CHECK(j == json{{"point", {0.3, 0.0, 0.2}}, {"visibility", 0.18393972516059875}});
    CHECK(j["visibility"].get<double>() == Approx(BEHIND_BOTH).margin(1e-3));
}

TEST_CASE("dsm lookup refuses a points line that is not three numbers, naming the line", "[apps][lookup][errors]")
{
    // Bad input exits 1, as the README says.
    const RunResult r = lookup("--points -", "1 2\n");
    CHECK(r.code == 1);
    CHECK(r.err == "dsm: standard input: line 1: expected \"x y z\" or \"x y z nx ny nz\" (finite numbers, "
                   "separated by spaces or commas; a non-zero normal), got \"1 2\"\n");
}

TEST_CASE("dsm lookup needs --world or --points", "[apps][lookup][errors]")
{
    // Bad arguments exit 2, as the README says.
    const RunResult r = lookup("");
    CHECK(r.code == 2);
    CHECK(r.err == "dsm: lookup needs --world X Y Z or --points FILE (see dsm lookup --help)\n");
}

TEST_CASE("dsm lookup refuses an unknown filter, naming the ones it knows", "[apps][lookup][errors]")
{
    const RunResult r = lookup("--world 0 0 0 --filter gauss");
    CHECK(r.code == 2);
    CHECK(r.err == "dsm: --filter: gauss not in {box,triangle,gaussian} (see dsm lookup --help)\n");
}

TEST_CASE("dsm lookup warns of what it ignores: --footprint without mip levels, --normal beside --bias",
          "[apps][lookup]")
{
    const std::string map = bakedSlabMap();
    const RunResult footprint = runDsm("lookup '" + map + "' --world 0 0 0 --footprint 0.5");
    CHECK(footprint.code == 0);
    CHECK(footprint.err == "dsm: warning: --footprint is ignored: " + map + " has no mip levels (dsm mipmap adds "
                                                                            "them)\n");
    const RunResult normal = runDsm("lookup '" + map + "' --world 0 0 0 --bias 0.01 --normal 0 1 0");
    CHECK(normal.code == 0);
    CHECK(normal.err == "dsm: warning: --normal is ignored with --bias: a normal scales the map's own bias, which "
                        "--bias replaces\n");
    CHECK(runDsm("lookup '" + map + "' --world 0 0 0 --normal 0 1 0").err.empty());
}

TEST_CASE("dsm lookup --points reads CSV and per-point normals, as --normal does for each", "[apps][lookup]")
{
    const std::string map = bakedSlabMap();
    auto run = [&](const std::string& args, const std::string& input) {
        const RunResult r = runDsm("lookup '" + map + "' --points - " + args, input);
        INFO(r.err);
        REQUIRE(r.code == 0);
        return r.out;
    };
    // Points just under the quad (depth 5): the 45-degree bias of no normal pulls them in front
    // of it (lit); a normal facing the light needs almost none (behind its 0.5).
    CHECK(run("", "0.2 4.99 0.1\n-1 0 1.2\n") == "1\n0.18394\n");
    CHECK(run("", "0.2, 4.99, 0.1\n-1,0,1.2\n") == "1\n0.18394\n");
    CHECK(run("--normal 0 1 0", "0.2 4.99 0.1\n") == "0.5\n");
    CHECK(run("", "0.2 4.99 0.1 0 1 0\n-1,0,1.2,0,1,0\n") == "0.5\n0.18394\n");
    const RunResult asJson = runDsm("lookup '" + map + "' --points - --json", "# header\n0.2 -0.5 0.1\n");
    CHECK(lines(asJson.out)[0] == R"({"line":1,"text":"# header"})");
    const RunResult nan = runDsm("lookup '" + map + "' --points -", "0.2 nan 0.1\n");
    CHECK(nan.code == 1);
    CHECK(nan.err == "dsm: standard input: line 1: expected \"x y z\" or \"x y z nx ny nz\" (finite numbers, "
                     "separated by spaces or commas; a non-zero normal), got \"0.2 nan 0.1\"\n");
    // An overflowing field, an empty one and a zero normal are refused too, not dropped.
    for (const char* bad : {"1 2 3 1e999 0 1\n", "1,,2,3\n", "1 2 3 0 0 0\n", "1,2,3,\n"}) {
        INFO(bad);
        CHECK(runDsm("lookup '" + map + "' --points -", bad).code == 1);
    }
}

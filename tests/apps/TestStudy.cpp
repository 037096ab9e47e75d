// dsm study and dsm bake --max-error end to end on analytic scenes (the real binary, a real
// VDB file); their statistics alone are tests/tune.

#include "CliTestUtil.h"
#include "StudySlab.h"
#include "tune/MaxError.h"
#include "tune/Study.h"

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <map>
#include <sstream>
#include <algorithm>

using namespace dsm;
using namespace dsm::test;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

// A quad of opacity 0.5 above the slab, an opaque ground below, the light straight down.
std::string slabScene(const std::string& vdb)
{
    json scene = {
        {"light", {{"type", "directional"}, {"from", {0, 5, 0}}, {"to", {0, 0, 0}}, {"up", {0, 0, 1}},
                   {"size", {1, 1}}, {"near", 0.1}, {"far", 20}}},
        {"map", {{"resolution", {16, 16}}, {"samples", 2}, {"filter", {{"type", "box"}, {"width", 1}}},
                 {"epsilon", 0.0001}, {"volume_step", 0.1}}},
        {"objects",
         {{{"type", "quad"}, {"center", {0, 1.5, 0}}, {"normal", {0, 1, 0}}, {"size", {2, 2}}, {"opacity", 0.5}},
          {{"type", "quad"}, {"center", {0, -0.5, 0}}, {"normal", {0, 1, 0}}, {"size", {2, 2}}, {"opacity", 1.0}},
          {{"type", "vdb"}, {"file", vdb}, {"grid", "density"}}}}};
    const std::string path = tmpPath("study_slab.json");
    writeText(path, scene.dump(2));
    return path;
}

// The slow obvious reference for the slab's map at volume step h, straight down: V below the
// quad is 0.5 exp(-tau(y)), tau(y) the optical depth from the top down to y of the grid's
// interpolant (linear between voxel centres). The march samples the world lattice y = k h
// (k integer) inside the active voxels, plus where it enters and leaves them (y = 1.0375 and
// -0.0375: the outer voxels' faces), sums tau by the trapezoid rule, and readers interpolate
// V linearly between those nodes. Returns the largest |V_h - V| over y, on a fine grid.
double slabSigma(double y) { return y > 0.0 && y < 1.0 ? 4.0 * (y - y * y * y) : 0.0; }

// The grid's interpolant of sigma: linear between voxel centres.
double slabInterpolant(double y)
{
    const double v = STUDY_SLAB_VOXEL;
    const double j = std::floor(y / v + 1e-9), a = std::max(0.0, y / v - j);
    return (1.0 - a) * slabSigma(j * v) + a * slabSigma((j + 1.0) * v);
}

// The optical depth from the slab's top down to y of the interpolant, exactly (voxel by voxel).
double slabTau(double y)
{
    const double v = STUDY_SLAB_VOXEL;
    double tau = 0.0, top = 1.0;
    while (top - v >= y - 1e-12) {
        tau += 0.5 * v * (slabSigma(top) + slabSigma(top - v));
        top -= v;
    }
    return y >= 1.0 ? 0.0 : tau + 0.5 * (top - y) * (slabSigma(top) + slabInterpolant(y));
}

double slabStepError(double h)
{
    const double v = STUDY_SLAB_VOXEL;
    const double entry = 1.0 + 1.5 * v, exit = -1.5 * v;
    std::vector<double> nodes{entry};
    for (double k = std::ceil(entry / h - 1e-9) - 1.0; k * h > exit + 1e-9; k -= 1.0) {
        nodes.push_back(k * h);
    }
    nodes.push_back(exit);
    std::vector<double> tauNodes{0.0};
    for (std::size_t i = 1; i < nodes.size(); ++i) {
        tauNodes.push_back(tauNodes.back() + 0.5 * (nodes[i - 1] - nodes[i]) *
                                                 (slabInterpolant(nodes[i - 1]) + slabInterpolant(nodes[i])));
    }
    double worst = 0.0;
    std::size_t k = 0;
    for (int i = 0; i <= 20000; ++i) {
        const double y = 1.0 - i / 20000.0;
        while (nodes[k + 1] > y) {
            ++k;
        }
        const double a = (nodes[k] - y) / (nodes[k] - nodes[k + 1]);
        const double vh = (1.0 - a) * 0.5 * std::exp(-tauNodes[k]) + a * 0.5 * std::exp(-tauNodes[k + 1]);
        worst = std::max(worst, std::abs(vh - 0.5 * std::exp(-slabTau(y))));
    }
    return worst;
}

} // namespace

TEST_CASE("dsm study on a smooth slab: the step's error follows the trapezoid rule's h^2, epsilon adds at most "
          "epsilon, and the outputs have every key",
          "[apps][study]")
{
    const std::string scene = slabScene(writeStudySlab());
    const std::string dir = tmpPath("study_slab");
    std::filesystem::remove_all(dir);
    const RunResult r = runDsm("study '" + scene + "' -o '" + dir +
                               "' --quick --probes 300 --reference-samples 2 --threads 2 --keep-maps");
    INFO(r.err);
    REQUIRE(r.code == 0);
    CHECK(r.err.find("run 1/") != std::string::npos); // a progress line per run
    CHECK(r.out.find("pareto") != std::string::npos); // the table

    const json study = json::parse(readText(dir + "/study.json"));
    for (const char* key : {"scene", "base", "reference", "lookup", "probes", "runs", "pareto"}) {
        CHECK(study.contains(key));
    }
    // --reference-samples 2 is cheaper than the 8x8 runs: raised, and said.
    CHECK(study["reference"]["samples"] == 8);
    CHECK(lines(r.err)[0] == "study: reference raised to 8x8 samples: a run has 8x8");
    CHECK(study["reference"]["epsilon"].get<double>() == Approx(1e-4));
    CHECK(study["reference"]["compression_error"].get<double>() <= 1e-4);
    CHECK(study["reference"]["volume_step"].get<double>() == Approx(0.1 / 8));
    CHECK(study["reference"]["self_error"].contains("half_samples"));
    CHECK(study["reference"]["self_error"].contains("double_step"));
    CHECK(study["probes"]["light"].get<int>() >= 200); // no camera: all from the light's view

    // Measured again against the kept reference, the scene's own run alone: the same probes
    // (the same map and seed), the same bake, so the same errors.
    {
        const std::string again = tmpPath("study_slab_again");
        std::filesystem::remove_all(again);
        const RunResult g = runDsm("study '" + scene + "' -o '" + again + "' --probes 300 --threads 2 --scene-only" +
                                   " --reference '" + dir + "/maps/reference.dtex'");
        INFO(g.err);
        REQUIRE(g.code == 0);
        const json second = json::parse(readText(again + "/study.json"));
        REQUIRE(second["runs"].size() == 1);
        CHECK(second["reference"]["self_error"].is_null());
        CHECK(second["reference"]["own_error"].is_null());
        CHECK(second["runs"][0]["below_reference_error"] == false); // an unknown error resolves nothing
        // Without --keep-maps no map is left, and the given reference stays where it was.
        CHECK_FALSE(std::filesystem::exists(again + "/maps"));
        CHECK(std::filesystem::exists(dir + "/maps/reference.dtex"));
        CHECK(second["reference"]["file"].get<std::string>().find("reference.dtex") != std::string::npos);
        const json& firstScene = study["runs"][0];
        REQUIRE(firstScene["knob"] == "scene");
        for (const char* stat : {"max", "mean", "p99"}) {
            CHECK(second["runs"][0]["map_error"][stat].get<double>() == firstScene["map_error"][stat].get<double>());
        }
        // A map of another resolution is no reference for this scene.
        const std::string other = tmpPath("study_slab_other.dtex");
        REQUIRE(runDsm("bake '" + scene + "' -o '" + other + "' --resolution 8 8 -q").code == 0);
        const RunResult bad =
            runDsm("study '" + scene + "' -o '" + again + "' --scene-only --reference '" + other + "'");
        CHECK(bad.code == 1);
        CHECK(bad.err.find("same light") != std::string::npos);
    }

    std::map<double, double> byStep;    // map_error max of the step runs
    std::map<float, double> byEpsilon; // and of the epsilon runs
    double sceneError = -1;
    int adaptiveRuns = 0;
    for (const json& run : study["runs"]) {
        for (const char* key : {"knob", "samples", "volume_step", "epsilon", "resolution", "filter", "bake_seconds",
                                "file_bytes", "nodes", "lookup_ns", "map_error", "shadow_error", "min_samples",
                                "refined_pixels"}) {
            CHECK(run.contains(key));
        }
        if (run["knob"] == "adaptive") {
            ++adaptiveRuns;
            CHECK(run["min_samples"].get<int>() < run["samples"].get<int>());
            CHECK(run["refined_pixels"].is_number());
        } else {
            CHECK(run["min_samples"].is_null());
        }
        for (const char* stat : {"max", "mean", "p99"}) {
            CHECK(run["map_error"].contains(stat));
            CHECK(run["shadow_error"].contains(stat));
        }
        CHECK(run["file_bytes"].get<double>() > 0);
        CHECK(run["lookup_ns"].get<double>() > 0);
        const std::string knob = run["knob"];
        if (knob == "scene" || (knob == "volume_step")) {
            byStep[run["volume_step"].get<double>()] = run["map_error"]["max"].get<double>();
        }
        if (knob == "scene") {
            sceneError = run["map_error"]["max"].get<double>();
        }
        if (knob == "epsilon") {
            byEpsilon[run["epsilon"].get<float>()] = run["map_error"]["max"].get<double>();
        }
    }
    REQUIRE(byStep.size() == 4); // 0.05, 0.1 (the scene's), 0.2, 0.4
    CHECK(adaptiveRuns == 3);    // 1-4, 2-8, 1-8

    // Each step's error against the slow reference of the same step (the reference map's own
    // step error and the runs' epsilon of 1e-4 on top); the probes, about 150 depths inside
    // the slab, find nearly the largest.
    const double referenceError = slabStepError(0.1 / 8);
    // Steps up to a leaf node (8 voxels, 0.2): at 0.4 the intersector's spans, a leaf node
    // at a time, add boundary nodes this model does not have.
    for (const auto& [h, error] : byStep) {
        if (h > 0.2 + 1e-9) {
            continue;
        }
        const double expected = slabStepError(h);
        INFO("step " << h << ": map error " << error << ", slow reference " << expected << " (its own "
                     << referenceError << ")");
        CHECK(error <= expected + referenceError + 1e-4 + 1e-6);
        CHECK(error >= 0.8 * expected - referenceError - 1e-4);
    }
    // Halving the step divides its error by about 4: the trapezoid rule and the linear
    // interpolation between nodes both err by O(h^2).
    CHECK(byStep[0.4] / byStep[0.2] == Approx(4.0).epsilon(0.25));
    CHECK(byStep[0.2] / byStep[0.1] == Approx(4.0).epsilon(0.25));
    // Compression adds at most epsilon to what the other knobs leave.
    REQUIRE(byEpsilon.size() == 6);
    for (const auto& [eps, error] : byEpsilon) {
        INFO("epsilon " << eps << ": map error " << error << ", the scene's (epsilon 1e-4) " << sceneError);
        CHECK(error <= double(eps) + sceneError + 1e-4 + 1e-6);
    }
    // The largest epsilons do cost accuracy: the measure sees compression.
    CHECK(byEpsilon[0.1f] > byEpsilon[0.002f]);

    const std::string csv = readText(dir + "/study.csv");
    CHECK(csv.rfind("run,knob,samples,volume_step,epsilon,", 0) == 0);
    CHECK(lineCount(csv) == 1 + static_cast<int>(study["runs"].size()));
    if (std::system("/usr/bin/python3 -c 'import matplotlib' 2> /dev/null") == 0) {
        CHECK(std::filesystem::file_size(dir + "/pareto.png") > 1000);
    }
    // --keep-maps keeps the reference and every run's map.
    CHECK(std::filesystem::exists(dir + "/maps/reference.dtex"));
    CHECK(std::filesystem::exists(dir + "/maps/run_000.dtex"));
    // A run measured below the reference's own error is marked (tests/tune: and ranked at it).
    const double own = study["reference"]["own_error"].get<double>();
    CHECK(own == Approx(std::max(study["reference"]["self_error"]["half_samples"]["p99"].get<double>(),
                                 study["reference"]["self_error"]["double_step"]["p99"].get<double>())));
    for (const json& run : study["runs"]) {
        CHECK(run["below_reference_error"] == (run["map_error"]["p99"].get<double>() < own));
    }
}

namespace {

// Visibility of @a map at world points, read back through `dsm lookup` (triangle width 2, as
// the study looks up).
std::vector<double> lookUpPoints(const std::string& map, const std::vector<Vec3>& points)
{
    std::ostringstream input;
    input.precision(17);
    for (const Vec3& p : points) {
        input << p.x << " " << p.y << " " << p.z << "\n";
    }
    const RunResult r = runDsm("lookup '" + map + "' --points - --filter triangle --width 2 --bias 0", input.str());
    REQUIRE(r.code == 0);
    std::istringstream in(r.out);
    std::vector<double> v;
    for (double x; in >> x;) {
        v.push_back(x);
    }
    REQUIRE(v.size() == points.size());
    return v;
}

double p99(std::vector<double> e)
{
    std::sort(e.begin(), e.end());
    return e[static_cast<std::size_t>(std::ceil(0.99 * double(e.size()))) - 1];
}

std::string metadataOf(const std::string& map)
{
    const RunResult r = runDsm("info '" + map + "' --json");
    REQUIRE(r.code == 0);
    const json j = json::parse(r.out);
    return j["metadata"].contains("max_error") ? j["metadata"]["max_error"].get<std::string>() : "";
}

} // namespace

TEST_CASE("dsm bake --max-error on the smooth slab: the map is within E of the analytic visibility", "[apps][study]")
{
    const std::string scene = slabScene(writeStudySlab());
    for (const double e : {0.02, 0.005}) {
        const std::string map = tmpPath("slab_max_error.dtex");
        const RunResult r = runDsm("bake '" + scene + "' -o '" + map + "' --max-error " + std::to_string(e));
        INFO(r.err << r.out);
        REQUIRE(r.code == 0);
        CHECK(r.out.find("met") != std::string::npos);
        CHECK(metadataOf(map).find("requested map error") != std::string::npos);
        // Points through the slab and below it, against 0.5 exp(-tau) of the grid.
        std::vector<Vec3> points;
        std::vector<double> exact;
        for (int i = 0; i < 300; ++i) {
            const double y = -0.4 + 1.8 * (i + 0.5) / 300.0; // -0.4 .. 1.4
            points.push_back({0.3 * std::sin(i), y, 0.3 * std::cos(i)});
            exact.push_back(0.5 * std::exp(-slabTau(y)));
        }
        const std::vector<double> got = lookUpPoints(map, points);
        std::vector<double> errors;
        for (std::size_t i = 0; i < got.size(); ++i) {
            errors.push_back(std::abs(got[i] - exact[i]));
        }
        INFO("max error " << e << ": p99 " << p99(errors));
        CHECK(p99(errors) <= e);
    }
}

TEST_CASE("dsm bake --max-error removes the pilot folders of runs that are gone, and no other", "[apps][study]")
{
    const fs::path dir = tmpPath("stale_scratch");
    fs::remove_all(dir);
    // 999999999 is above any pid_max; this test's own process is alive; "abc" is no pid.
    for (const std::string& name : std::vector<std::string>{"dsm-max-error-999999999",
                                                            "dsm-max-error-" + std::to_string(::getpid()),
                                                            "dsm-max-error-abc"}) {
        fs::create_directories(dir / name);
        writeText((dir / name / "pilot_0.dtex").string(), "x");
    }
    const std::string scene = slabScene(writeStudySlab());
    const RunResult r = runDsm("bake '" + scene + "' -o '" + tmpPath("stale_scratch.dtex") + "' --max-error 0.05", "",
                               "TMPDIR='" + dir.string() + "'");
    INFO(r.err << r.out);
    REQUIRE(r.code == 0);
    CHECK_FALSE(fs::exists(dir / "dsm-max-error-999999999"));
    CHECK(fs::exists(dir / ("dsm-max-error-" + std::to_string(::getpid())) / "pilot_0.dtex"));
    CHECK(fs::exists(dir / "dsm-max-error-abc" / "pilot_0.dtex"));
    // Its own folder is gone when it is done.
    CHECK(std::distance(fs::directory_iterator(dir), fs::directory_iterator()) == 2);
    fs::remove_all(dir);
}

TEST_CASE("dsm bake --max-error on thin strands: within E of a 64x64-sample map", "[apps][study]")
{
    // Twenty strands 0.01 wide (a fifth of a map pixel), opacity 0.6, slanted across the
    // light's window: their coverage is what samples must resolve.
    json objects = json::array();
    for (int i = 0; i < 20; ++i) {
        objects.push_back({{"type", "quad"},
                           {"center", {-0.45 + 0.047 * i, 1.0 + 0.01 * i, 0.0}},
                           {"normal", {0, 1, 0}},
                           {"size", {0.01, 1.2}},
                           {"opacity", 0.6},
                           {"transform", {{"rotate", {25, 0, 1, 0}}}}});
    }
    objects.push_back({{"type", "quad"}, {"center", {0, 0, 0}}, {"normal", {0, 1, 0}}, {"size", {3, 3}}, {"opacity", 1.0}});
    // A camera looking down at the ground: the pilot's probes include points it sees.
    json scene = {{"light", {{"type", "directional"}, {"from", {0, 5, 0}}, {"to", {0, 0, 0}}, {"up", {0, 0, 1}},
                             {"size", {1, 1}}, {"near", 0.1}, {"far", 20}}},
                  {"camera", {{"from", {0.3, 3, 1.2}}, {"to", {0, 0, 0}}, {"fov", 30}, {"resolution", {64, 48}}}},
                  {"map", {{"resolution", {48, 48}}, {"tile_size", 16}}},
                  {"objects", objects}};
    const std::string path = tmpPath("strands.json");
    writeText(path, scene.dump(2));
    const std::string reference = tmpPath("strands_reference.dtex"), half = tmpPath("strands_half.dtex");
    REQUIRE(runDsm("bake '" + path + "' -o '" + reference + "' --samples 64 --epsilon 0.0001 --seed 7 -q").code == 0);
    REQUIRE(runDsm("bake '" + path + "' -o '" + half + "' --samples 45 --epsilon 0.0001 --seed 8 -q").code == 0);
    // Points just above the ground, where the strands' shadows fall.
    std::vector<Vec3> points;
    for (int i = 0; i < 400; ++i) {
        points.push_back({-0.48 + 0.96 * std::fmod(i * 0.618034, 1.0), 0.05, -0.48 + 0.96 * (i + 0.5) / 400.0});
    }
    const std::vector<double> truth = lookUpPoints(reference, points);
    // The 64x64 map's own noise, from one of half its rays: the tolerance of the comparison.
    const std::vector<double> halfTruth = lookUpPoints(half, points);
    std::vector<double> own;
    for (std::size_t i = 0; i < truth.size(); ++i) {
        own.push_back(std::abs(truth[i] - halfTruth[i]));
    }
    const double truthError = p99(own);
    CHECK(truthError < 0.003);
    for (const double e : {0.02, 0.005}) {
        const std::string map = tmpPath("strands_max_error.dtex");
        const RunResult r = runDsm("bake '" + path + "' -o '" + map + "' --max-error " + std::to_string(e) + " --json");
        INFO(r.err << r.out);
        REQUIRE(r.code == 0);
        const json choice = json::parse(r.out)["max_error"];
        CHECK(choice["camera_probes"].get<int>() > 0); // points the camera sees were measured too
        CHECK(choice["met"] == true);
        const std::vector<double> got = lookUpPoints(map, points);
        std::vector<double> errors;
        int partial = 0;
        for (std::size_t i = 0; i < got.size(); ++i) {
            errors.push_back(std::abs(got[i] - truth[i]));
            partial += truth[i] > 0.01 && truth[i] < 0.99;
        }
        CHECK(partial > 100); // the points do see the strands' edges
        INFO("max error " << e << ": p99 " << p99(errors) << " against the 64x64-sample map (its own error "
                           << truthError << ")");
        CHECK(p99(errors) <= e + truthError);
        CHECK(metadataOf(map).find("seen by the camera") != std::string::npos);
    }
}

TEST_CASE("dsm study refuses a scene with nothing to measure, and bad options", "[apps][study]")
{
    json scene = {{"light", {{"type", "directional"}, {"from", {0, 5, 0}}, {"to", {0, 0, 0}}, {"up", {0, 0, 1}},
                             {"size", {1, 1}}}},
                  {"map", {{"resolution", {8, 8}}, {"samples", 1}}},
                  {"objects", {{{"type", "quad"}, {"center", {0, 0, 0}}, {"normal", {0, 1, 0}}, {"size", {4, 4}},
                                {"opacity", 0.0}}}}}; // nothing casts a shadow
    const std::string path = tmpPath("study_opaque.json");
    writeText(path, scene.dump());
    const RunResult r = runDsm("study '" + path + "' -o '" + tmpPath("study_opaque") + "' --quick --probes 50");
    CHECK(r.code == 1);
    CHECK(r.err.find("probe points") != std::string::npos);
    CHECK(lineCount(r.err) == 2); // the reference's progress line and the message

    const RunResult bad = runDsm("study '" + path + "' -o '" + tmpPath("study_opaque") + "' --reference-samples 0");
    CHECK(bad.code == 2);
}

TEST_CASE("dsm bake --max-error chooses by counted work: the same bytes on every run and for any thread count",
          "[apps][study]")
{
    // A spot light over a ground, a sphere of opacity 0.7 and a box volume whose error does not
    // depend on the step (the steps tie on error; the coarser costs less work).
    const std::string scene = tmpPath("maxerror-repeat.json");
    writeText(scene, R"({"light": {"type": "spot", "from": [0, 6, 0], "to": [0, 0, 0], "up": [0, 0, 1], "fov": 50,
                                   "near": 1, "far": 20},
                         "map": {"resolution": [64, 64]},
                         "objects": [{"type": "quad", "center": [0, 0, 0], "normal": [0, 1, 0], "size": [8, 8]},
                                     {"type": "sphere", "center": [0, 1, 0], "radius": 0.6, "opacity": 0.7},
                                     {"type": "box_volume", "min": [-1, 1.8, -1], "max": [1, 2.4, 1],
                                      "density": 0.8}]})");
    // Each run measures again: the choice an earlier run kept beside the output is removed
    // (the maps have a folder of their own, so no other test's choice is).
    const std::string dir = tmpPath("maxerror-repeat");
    fs::remove_all(dir);
    fs::create_directories(dir);
    auto removeCachedChoices = [&dir] {
        for (const auto& entry : fs::directory_iterator(dir)) {
            if (entry.path().filename().string().rfind(".dsm-max-error-", 0) == 0) {
                fs::remove(entry.path());
            }
        }
    };
    std::vector<std::string> maps, summaries;
    for (const std::string threads : {"2", "2", "2", "1"}) {
        removeCachedChoices();
        const std::string map = dir + "/repeat-" + std::to_string(maps.size()) + ".dtex";
        const RunResult r = runDsm("bake '" + scene + "' -o '" + map + "' --max-error 0.05 --json --threads " + threads);
        INFO(r.err);
        REQUIRE(r.code == 0);
        json j = json::parse(r.out);
        for (const char* timed : {"seconds", "cpu_seconds", "output"}) {
            j.erase(timed);
        }
        summaries.push_back(j.dump());
        maps.push_back(readText(map));
    }
    for (std::size_t k = 1; k < maps.size(); ++k) {
        CHECK(maps[k] == maps[0]);
        CHECK(summaries[k] == summaries[0]);
    }
    CHECK(json::parse(summaries[0])["volume_step"] == 0.2); // the coarsest step tried: 4 x the scene's 0.05
    // With the last run's choice kept: no pilot, the same bytes, and the summary says so.
    const std::string map = dir + "/repeat-cached.dtex";
    const RunResult r = runDsm("bake '" + scene + "' -o '" + map + "' --max-error 0.05 --json");
    REQUIRE(r.code == 0);
    CHECK(readText(map) == maps[0]);
    CHECK(json::parse(r.out)["max_error"]["cached"] == true);
    CHECK(r.err.find("noise p99") == std::string::npos); // no pilot bake said its measure
    // A damaged kept choice is measured again and replaced, never trusted or an error.
    std::string kept;
    for (const auto& entry : fs::directory_iterator(dir)) {
        if (entry.path().filename().string().rfind(".dsm-max-error-", 0) == 0) {
            kept = entry.path().string();
        }
    }
    REQUIRE(!kept.empty());
    writeText(kept, "{\"key\": \"0123\", \"samples\": 9999");
    const RunResult damaged = runDsm("bake '" + scene + "' -o '" + map + "' --max-error 0.05 --json");
    REQUIRE(damaged.code == 0);
    CHECK_FALSE(json::parse(damaged.out)["max_error"].contains("cached"));
    CHECK(readText(map) == maps[0]);
    CHECK(json::parse(readText(kept))["samples"] == json::parse(summaries[0])["samples"]);
}

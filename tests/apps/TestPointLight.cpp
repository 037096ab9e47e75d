// Point lights end to end: scenes baked by the real binary into six cube faces, looked up
// through DeepShadowMap's cube map, against analytic shells and slabs, across face edges and
// corners, merged, rendered.

#include "CliTestUtil.h"
#include "core/LightProjection.h"
#include "io/DeepShadowMap.h"

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

using namespace dsm;
using namespace dsm::test;

namespace {

std::string bake(const std::string& name, const std::string& sceneText, const std::string& extra = "")
{
    const std::string scene = tmpPath(name + ".json"), map = tmpPath(name + ".dtex");
    writeText(scene, sceneText);
    const RunResult r = runDsm("bake '" + scene + "' -o '" + map + "' -q " + extra);
    INFO(r.err);
    REQUIRE(r.code == 0);
    return map;
}

// A shell of opacity 0.35 and radius 1 around a light off the origin.
const Vec3 SHELL_LIGHT(0.3, 0.2, -0.1);
constexpr double SHELL_OPACITY = 0.35;
std::string shellScene(int resolution = 48)
{
    return R"({"light": {"type": "point", "from": [0.3, 0.2, -0.1]},
               "map": {"resolution": )" +
           std::to_string(resolution) + R"(, "samples": 2, "epsilon": 0.005},
               "objects": [{"type": "sphere", "center": [0.3, 0.2, -0.1], "radius": 1, "opacity": 0.35}]})";
}

// A homogeneous slab of extinction 0.5 between y = 0 and 1, wider than anything looked at,
// under a light at (0, 3, 0): below it, V = exp(-0.5 x the slanted path, 1 / cos).
constexpr double SLAB_SIGMA = 0.5;
const Vec3 SLAB_LIGHT(0, 3, 0);
std::string slabScene(const std::string& extraLight = "", const std::string& objectsAfter = "")
{
    return R"({"light": {"type": "point", "from": [0, 3, 0], "near": 0.5, "far": 60)" + extraLight + R"(},
               "map": {"resolution": 96, "samples": 3, "epsilon": 0.002},
               "objects": [{"type": "box_volume", "min": [-40, 0, -40], "max": [40, 1, 40], "density": 0.5})" +
           objectsAfter + "]}";
}

double slabTransmittance(const Vec3& p)
{
    const Vec3 d = p - SLAB_LIGHT;
    return std::exp(-SLAB_SIGMA * length(d) / std::abs(d.y)); // a unit-thick slab crossed at a slant
}

// The 26 directions of the cube's faces, edges and corners, and random ones.
std::vector<Vec3> directions(int random)
{
    std::vector<Vec3> dirs;
    for (int x = -1; x <= 1; ++x) {
        for (int y = -1; y <= 1; ++y) {
            for (int z = -1; z <= 1; ++z) {
                if (x || y || z) {
                    dirs.push_back(normalize(Vec3(x, y, z)));
                }
            }
        }
    }
    std::mt19937 rng(7);
    std::normal_distribution<double> n;
    for (int k = 0; k < random; ++k) {
        dirs.push_back(normalize(Vec3(n(rng), n(rng), n(rng))));
    }
    return dirs;
}

} // namespace

TEST_CASE("Point light in a spherical shell of opacity a: V = 1 - a beyond it in every direction, on face edges and "
          "corners too, and 1 inside",
          "[apps][point]")
{
    const DeepShadowMap map(bake("point-shell", shellScene()));
    REQUIRE(map.isCubeMap());
    for (int f = 0; f < CUBE_FACES; ++f) {
        CHECK(map.cubeFace(f).width() == 48);
        CHECK(map.cubeFace(f).metadata().size() > 0);
    }
    for (const Vec3& d : directions(300)) {
        INFO("direction " << d);
        for (const double r : {1.5, 2.0, 10.0}) {
            CHECK(std::abs(map.visibility(SHELL_LIGHT + d * r) - (1.0 - SHELL_OPACITY)) <= 0.005 + 1e-4);
        }
        CHECK(map.visibility(SHELL_LIGHT + d * 0.5) == 1.0f);
        // A wide filter, narrowed near the edges, still reads the shell alone.
        LookupOptions wide;
        wide.filter = PixelFilter(FilterType::Box, 30.0);
        CHECK(std::abs(map.visibility(SHELL_LIGHT + d * 3.0, wide) - (1.0 - SHELL_OPACITY)) <= 0.005 + 1e-4);
    }
}

TEST_CASE("Point light above a homogeneous slab: exp(-sigma x slanted path) on every face that sees the slab",
          "[apps][point]")
{
    const DeepShadowMap map(bake("point-slab", slabScene()));
    REQUIRE(map.isCubeMap());
    // Points just under the slab, in each face that sees it: -y straight down, and the four
    // side faces at slants up to 2.3x the thickness.
    const std::vector<std::pair<Vec3, int>> points = {
        {{0, -0.05, 0}, 3},      {{1.5, -0.05, -2}, 3}, {{5, -0.05, 1}, 0},   {{-5.5, -0.05, 2}, 1},
        {{1, -0.05, 4.5}, 4},    {{-2, -0.05, -6}, 5},  {{6, -0.05, -6.5}, 5}, {{3.3, -0.05, 3.1}, 0}};
    LookupOptions lookup; // the default lookup filter, bilinear
    lookup.filter = map.recommendedLookupFilter();
    for (const auto& [p, face] : points) {
        INFO("point " << p << ", expected " << slabTransmittance(p));
        CHECK(map.cubeFaceOf(p) == face);
        CHECK(map.worldToRaster(p).face == face);
        // The bake's Gaussian and the lookup's tent average exp over about two pixels of slant
        // (exp is convex: a little above), and the map is within 0.002.
        CHECK(std::abs(map.visibility(p, lookup) - slabTransmittance(p)) <= 0.002 + 0.006);
    }
    // The face looking up sees nothing: every pixel empty. The others hold the slab.
    const DeepShadowMap& up = map.cubeFace(2);
    for (int j = 0; j < up.height(); j += 7) {
        for (int i = 0; i < up.width(); i += 7) {
            CHECK(up.depthRange(i, j).empty());
        }
    }
    CHECK_FALSE(map.cubeFace(0).depthRange(48, 90).empty());
}

TEST_CASE("Point light: lookups along paths across face edges and a corner change no more than the filter's own "
          "variation; both faces agree in their overlap",
          "[apps][point]")
{
    const DeepShadowMap map(bake("point-seam", slabScene()));
    const float epsilon = map.epsilon();
    struct Path
    {
        Vec3 from, to;
    };
    // Along z under the slab (faces -z, -y, +z: two edges), and the diagonal x = z through the
    // corner of -y, +x and +z.
    for (const Path& path : {Path{{1, -0.05, -8}, {1, -0.05, 8}}, Path{{0.2, -0.05, 0}, {7, -0.05, 7.2}}}) {
        // The default tent, a wide Gaussian and a box as wide as the overlap (radius 8), and
        // along the edges a box wider than the overlap, narrowed near them.
        for (const PixelFilter& filter :
             {PixelFilter(FilterType::Triangle, 2.0), PixelFilter(FilterType::Gaussian, 12.0),
              PixelFilter(FilterType::Box, 16.0), PixelFilter(FilterType::Box, 30.0)}) {
            INFO("path " << path.from << " to " << path.to << ", filter " << filter.name());
            LookupOptions lookup;
            lookup.filter = filter;
            const int steps = 2000;
            std::vector<float> v(steps + 1);
            std::vector<int> face(steps + 1);
            for (int k = 0; k <= steps; ++k) {
                const Vec3 p = path.from + (path.to - path.from) * (double(k) / steps);
                v[k] = map.visibility(p, lookup);
                face[k] = map.cubeFaceOf(p);
            }
            int crossings = 0;
            for (int k = 0; k < steps; ++k) {
                if (face[k] == face[k + 1]) {
                    continue;
                }
                ++crossings;
                // The largest step within 30 steps either side that stays on one face.
                double around = 0.0;
                for (int m = std::max(0, k - 30); m < std::min(steps, k + 31); ++m) {
                    if (face[m] == face[m + 1]) {
                        around = std::max(around, double(std::abs(v[m + 1] - v[m])));
                    }
                }
                // The filter's own variation: how much its value changes as it moves by its
                // radius along the path (steps per pixel from the face's own raster).
                const Vec3 p = path.from + (path.to - path.from) * (double(k) / steps);
                const Vec3 q = path.from + (path.to - path.from) * (double(k + 1) / steps);
                const RasterPoint rp = map.cubeFace(face[k]).worldToRaster(p), rq = map.cubeFace(face[k]).worldToRaster(q);
                const double pixelsPerStep = std::hypot(rq.x - rp.x, rq.y - rp.y);
                const int reach = std::max(1, int(std::lround(filter.radius() / pixelsPerStep)));
                const double ownVariation = std::max(std::abs(v[std::min(steps, k + 1 + reach)] - v[k + 1]),
                                                     std::abs(v[k] - v[std::max(0, k - reach)]));
                INFO("crossing from face " << face[k] << " to " << face[k + 1] << " at step " << k << ": " << v[k]
                                           << " -> " << v[k + 1] << ", steps around up to " << around
                                           << ", over the filter's radius (" << reach << " steps) " << ownVariation);
                // Each face is compressed on its own: the two may differ by both epsilons. Across
                // an edge a footprint is read on the sphere through the point in both faces: the
                // step is like its neighbours. Near a corner a wide footprint covers the sphere
                // in a shape that differs a little between faces (squares in different tangent
                // planes): the step stays within part of the filter's own variation.
                const bool nearCorner = std::abs(std::abs(p.x) - std::abs(p.z)) < 0.5;
                if (!nearCorner || filter.width() <= 2.0) {
                    CHECK(std::abs(v[k + 1] - v[k]) <= 2.0 * around + 2.0 * epsilon + 1e-4);
                }
                CHECK(std::abs(v[k + 1] - v[k]) <= 0.6 * ownVariation + 2.0 * epsilon + 1e-4);
            }
            CHECK(crossings >= 2);
        }
    }
    // Points within two pixels past an edge are in both faces' images: the two agree.
    DeepShadowMapOptions minusY, plusZ;
    minusY.image = "-y";
    plusZ.image = "+z";
    const std::string path = map.path();
    const DeepShadowMap faceA(path, minusY), faceB(path, plusZ);
    CHECK_FALSE(faceA.isCubeMap());
    LookupOptions lookup;
    lookup.filter = PixelFilter(FilterType::Triangle, 2.0);
    for (double z = 2.6; z < 3.9; z += 0.05) {
        const Vec3 p(1, -0.05, z);
        INFO("point " << p);
        const RasterPoint a = faceA.worldToRaster(p), b = faceB.worldToRaster(p);
        REQUIRE((a.valid && b.valid));
        if (a.y < 1 || a.y > 95 || b.y < 1 || b.y > 95) {
            continue; // not in both images with the filter's room
        }
        CHECK(std::abs(faceA.visibility(p, lookup) - faceB.visibility(p, lookup)) <= 2.0 * epsilon + 0.005);
    }
}

TEST_CASE("Point light: the bake is byte-identical for 1 and 2 threads; the bake's summary names the faces",
          "[apps][point]")
{
    const std::string scene = tmpPath("point-threads.json");
    writeText(scene, shellScene(40));
    for (const int threads : {1, 2}) {
        const std::string map = tmpPath("point-threads-" + std::to_string(threads) + ".dtex");
        REQUIRE(runDsm("bake '" + scene + "' -o '" + map + "' -q --threads " + std::to_string(threads)).code == 0);
    }
    CHECK(readText(tmpPath("point-threads-1.dtex")) == readText(tmpPath("point-threads-2.dtex")));
    writeText(tmpPath("point-json.json"), shellScene(40));
    const RunResult r = runDsm("bake '" + tmpPath("point-json.json") + "' -o '" + tmpPath("point-json.dtex") + "' --json");
    REQUIRE(r.code == 0);
    const nlohmann::json j = nlohmann::json::parse(r.out);
    CHECK(j["cube_faces"] == 6);
    CHECK(j["resolution"][0] == 40);
    const RunResult info = runDsm("info '" + tmpPath("point-json.dtex") + "'");
    REQUIRE(info.code == 0);
    for (const char* name : {"'+x'", "'-x'", "'+y'", "'-y'", "'+z'", "'-z'"}) {
        CHECK(info.out.find(name) != std::string::npos);
    }
}

TEST_CASE("Point light: dsm merge multiplies the faces: a shell map times a slab map is the joint bake", "[apps][point]")
{
    const std::string shell = R"(, {"type": "sphere", "center": [0, 3, 0], "radius": 1, "opacity": 0.35})";
    const std::string slab = bake("point-merge-slab", slabScene());
    const std::string joint = bake("point-merge-joint", slabScene("", shell));
    // The shell alone, for the same light (near and far given, so not fitted to the shell).
    std::string shellOnly = slabScene("", shell);
    const auto at = shellOnly.find(R"({"type": "box_volume")");
    const auto end = shellOnly.find("}", at);
    shellOnly.erase(at, end - at + 3); // the slab and its ", "
    const std::string shellMap = bake("point-merge-shell", shellOnly);
    const std::string merged = tmpPath("point-merged.dtex");
    const RunResult r = runDsm("merge '" + shellMap + "' '" + slab + "' -o '" + merged + "'");
    INFO(r.err);
    REQUIRE(r.code == 0);
    const DeepShadowMap m(merged), j(joint);
    REQUIRE(m.isCubeMap());
    for (const Vec3& d : directions(100)) {
        const Vec3 p = SLAB_LIGHT + d * 6.0;
        INFO("point " << p);
        // Exact here: the shell is constant across every pixel's footprint where the slab is.
        CHECK(std::abs(m.visibility(p) - j.visibility(p)) <= 0.002 * 3 + 0.002 + 1e-4);
    }
    // A point light's map and a directional one's cannot be merged.
    const std::string directional = bake("point-merge-directional", R"({"light": {"from": [0, 10, 0], "to": [0, 0, 0],
        "size": [4, 4], "near": 1, "far": 20}, "map": {"resolution": [96, 96]},
        "objects": [{"type": "sphere", "center": [0, 0, 0], "radius": 1, "opacity": 0.5}]})");
    const RunResult refused = runDsm("merge '" + directional + "' '" + slab + "' -o '" + tmpPath("point-mixed.dtex") + "'");
    CHECK(refused.code != 0);
    CHECK(refused.err.find("point light") != std::string::npos);
    CHECK(lineCount(refused.err) == 1);
    CHECK_FALSE(std::filesystem::exists(tmpPath("point-mixed.dtex")));
}

TEST_CASE("Point light: bad scenes are refused with one line naming the key", "[apps][point][errors]")
{
    const std::vector<std::pair<std::string, std::string>> cases = {
        {R"({"light": {"type": "point", "from": [0, 1, 0]}, "map": {"resolution": [64, 32]}})", "map.resolution"},
        {R"({"light": {"type": "point", "from": [0, 1, 0], "overlap": 20}, "map": {"resolution": 40}})", "light.overlap"},
        {R"({"light": {"type": "point", "from": [0, 1, 0], "to": [0, 0, 0]}})", "light.to"},
        {R"({"light": {"type": "point", "from": [0, 1, 0], "fov": 90}})", "light.fov"},
        {R"({"light": {"type": "point", "from": [0, 1, 0]}, "map": {"mipmap": true}})", "map.mipmap"},
        {R"({"light": {"type": "point", "from": [0, 1, 0], "near": 2, "far": 1}})", "light"},
        {R"({"light": {"type": "point"}})", "light: missing key \"from\""},
    };
    for (const auto& [text, key] : cases) {
        INFO(text);
        writeText(tmpPath("point-bad.json"), text);
        const RunResult r = runDsm("bake '" + tmpPath("point-bad.json") + "' -o '" + tmpPath("point-bad.dtex") + "'");
        CHECK(r.code != 0);
        CHECK(lineCount(r.err) == 1);
        CHECK(r.err.find("point-bad.json: " + key) != std::string::npos);
        CHECK_FALSE(std::filesystem::exists(tmpPath("point-bad.dtex")));
    }
    writeText(tmpPath("point-study.json"), shellScene(24));
    const RunResult study = runDsm("study '" + tmpPath("point-study.json") + "' -o '" + tmpPath("point-study") + "' --quick");
    CHECK(study.code != 0);
    CHECK(study.err.find("not available for point lights") != std::string::npos);
}

TEST_CASE("Point light: dsm render of the built-in smoke example lit by a point light, map against traced shadows",
          "[apps][point]")
{
    const std::string dir = tmpPath("point-example");
    std::filesystem::remove_all(dir);
    REQUIRE(runDsm("example -o '" + dir + "'").code == 0);
    nlohmann::json scene = nlohmann::json::parse(readText(dir + "/scene.json"));
    scene["light"] = {{"type", "point"}, {"from", {1.5, 4.0, 1.0}}};
    scene["map"]["resolution"] = 96;
    scene["map"]["samples"] = 2;
    writeText(dir + "/point.json", scene.dump());
    const RunResult baked = runDsm("bake '" + dir + "/point.json' -o '" + dir + "/point.dtex' -q");
    INFO(baked.err);
    REQUIRE(baked.code == 0);
    const RunResult r = runDsm("render '" + dir + "/point.json' --map '" + dir + "/point.dtex' -o '" + dir +
                               "/point.exr' --resolution 160 120 --compare --json");
    INFO(r.err);
    REQUIRE(r.code == 0);
    const nlohmann::json j = nlohmann::json::parse(r.out);
    INFO(j.dump());
    // The map's shadows against traced ones: the difference is the filters' blur at shadow
    // edges (the directional example's is about 0.013 rms at 512^2).
    CHECK(j["compare"]["difference_rms"].get<double>() < 0.05);
    CHECK(j["map_tiles"]["tiles"].get<int>() == 6 * 9);
    CHECK(std::filesystem::file_size(dir + "/point.exr") > 10000);
}

TEST_CASE("Point light: dump --world reads the face the lookup reads, and says which", "[apps][point]")
{
    const std::string map = bake("point-dump-world", slabScene());
    // Below the slab, off the light's axis: the -y face sees it.
    const Vec3 p(1.6, -0.5, 0.6);
    const RunResult r = runDsm("dump '" + map + "' --world 1.6 -0.5 0.6 --json");
    INFO(r.err);
    REQUIRE(r.code == 0);
    const nlohmann::json j = nlohmann::json::parse(r.out);
    CHECK(j["point"]["face"] == "-y");
    // The pixel's function at the point's depth is the slab's transmittance along the slanted
    // path (linear between nodes, the map's interpretation; the pixel's spread is below 0.01).
    const double depth = j["point"]["depth"].get<double>();
    const nlohmann::json& nodes = j["nodes"];
    REQUIRE(nodes.size() >= 2);
    double v = nodes.back()["v"][0].get<double>();
    for (std::size_t k = 1; k < nodes.size(); ++k) {
        const double z0 = nodes[k - 1]["z"].get<double>(), z1 = nodes[k]["z"].get<double>();
        if (depth >= z0 && depth <= z1) {
            const double v0 = nodes[k - 1]["v"][0].get<double>(), v1 = nodes[k]["v"][0].get<double>();
            v = z1 > z0 ? v0 + (v1 - v0) * (depth - z0) / (z1 - z0) : v1;
            break;
        }
    }
    CHECK(std::abs(v - slabTransmittance(p)) < 0.01);
    // The same pixel of that face by name.
    const auto& pixel = j["pixel"];
    const RunResult named = runDsm("dump '" + map + "' --image -y --pixel " + std::to_string(pixel[0].get<int>()) +
                                   " " + std::to_string(pixel[1].get<int>()) + " --json");
    REQUIRE(named.code == 0);
    CHECK(nlohmann::json::parse(named.out)["nodes"] == nodes);
    const RunResult text = runDsm("dump '" + map + "' --world 1.6 -0.5 0.6");
    CHECK(lines(text.out)[0].rfind("point (1.6, -0.5, 0.6): face -y, raster (", 0) == 0);
}

TEST_CASE("Point light: a pixel, a slice or an export of the whole cube is refused, naming --image",
          "[apps][point][errors]")
{
    const std::string map = bake("point-whole-cube", shellScene(24));
    const RunResult dump = runDsm("dump '" + map + "' --pixel 3 4");
    CHECK(dump.code == 2);
    CHECK(dump.err == "dsm: " + map + " is a point light's six cube faces: name the face of --pixel with --image "
                                      "(+x, -x, +y, -y, +z or -z), or give --world X Y Z (see dsm dump --help)\n");
    const std::string png = tmpPath("point-whole-cube.png"), exr = tmpPath("point-whole-cube.exr");
    std::filesystem::remove(png);
    std::filesystem::remove(exr);
    const RunResult slice = runDsm("slice '" + map + "' --depth 1 -o '" + png + "'");
    CHECK(slice.code == 2);
    CHECK(slice.err == "dsm: " + map + " is a point light's six cube faces: slice one face with --image (+x, -x, +y, "
                                       "-y, +z or -z) (see dsm slice --help)\n");
    const RunResult exported = runDsm("export '" + map + "' -o '" + exr + "'");
    CHECK(exported.code == 2);
    CHECK(exported.err == "dsm: " + map + " is a point light's six cube faces: export one face with --image (+x, -x, "
                                          "+y, -y, +z or -z) (see dsm export --help)\n");
    CHECK_FALSE(std::filesystem::exists(png));
    CHECK_FALSE(std::filesystem::exists(exr));
    // One face by name is a plain perspective map.
    CHECK(runDsm("dump '" + map + "' --image +z --pixel 3 4").code == 0);
    CHECK(runDsm("slice '" + map + "' --image -x --depth 1 -o '" + png + "'").code == 0);
    CHECK(runDsm("export '" + map + "' --image +y -o '" + exr + "'").code == 0);
}

#include "scene/SceneFile.h"
#include "core/LightProjection.h"
#include "core/Error.h"
#include "io/DeepShadowMap.h"
#include "surface/Shapes.h"

#include <unistd.h>

#include <cstdio>
#include <fstream>

#include <catch2/catch.hpp>

#include <cmath>

using namespace dsm;

TEST_CASE("Scene files: defaults, overrides and transforms", "[scene]")
{
    const Scene s = parseScene(R"({
      "light": {"type": "spot", "from": [0, 5, 0], "to": [0, 0, 0], "up": [0, 0, 1], "fov": 60},
      "map": {"resolution": [64, 32], "samples": 3, "filter": {"type": "triangle", "width": 2},
              "epsilon": 0.02, "volume_step": 0.1, "encoding": "float16", "compression": "zstd"},
      "objects": [
        {"type": "quad", "center": [0, 0, 0], "size": [2, 2], "opacity": [0.5, 0.25, 0.125],
         "transform": {"translate": [0, 1, 0], "rotate": [90, 1, 0, 0], "scale": 2}},
        {"type": "box_volume", "min": [0, 0, 0], "max": [1, 1, 1], "density": 2}
      ]})",
                               "/tmp/inline.json");
    CHECK(s.light.type == LightType::Spot);
    CHECK(s.light.fov == 60);
    CHECK(s.settings.width == 64);
    CHECK(s.settings.height == 32);
    CHECK(s.settings.samples == 3);
    CHECK(s.settings.filter == PixelFilter(FilterType::Triangle, 2));
    CHECK(s.settings.valueEncoding == ValueEncoding::Float16);
    CHECK(s.settings.compression == TileCompression::Zstd);
    REQUIRE(s.surfaces);
    REQUIRE(s.volumes);
    CHECK(s.surfaces->channels() == 3); // a coloured opacity makes the map RGB
    CHECK(s.volumes->channels() == 1);
    Vec3 lo, hi;
    s.surfaces->bounds(lo, hi);
    // The 2 x 2 quad in the xz plane, scaled by 2 and turned upright about x, then lifted by 1.
    CHECK(hi.y - lo.y == Approx(4.0));
    CHECK(lo.y == Approx(-1.0));
    CHECK(!s.camera);

    const Scene bare = parseScene(R"({"light": {"from": [0, 5, 0], "to": [0, 0, 0], "up": [0, 0, 1], "size": [1, 1]}})",
                                  "/tmp/bare.json");
    CHECK(!bare.surfaces); // nothing to trace
    CHECK(!bare.volumes);  // no volume work at all
    CHECK(bare.settings.samples == 4);
}

TEST_CASE("Scene files: a singular transform and a bad matrix are refused", "[scene][errors]")
{
    const std::string head = R"({"light": {"from": [0, 5, 0], "to": [0, 0, 0], "up": [0, 0, 1], "size": [1, 1]},
        "objects": [{"type": "quad", "center": [0, 0, 0], "size": [1, 1], "transform": )";
    CHECK_THROWS_WITH(parseScene(head + R"({"scale": [1, 0, 1]}}]})", "s.json"),
                      Catch::Contains("objects[0].transform.scale"));
    CHECK_THROWS_WITH(parseScene(head + R"([1, 2, 3]}]})", "s.json"), Catch::Contains("4x4 matrix"));
    CHECK_THROWS_WITH(parseScene(head + R"([0,0,0,0, 0,0,0,0, 0,0,0,0, 0,0,0,1]}]})", "s.json"),
                      Catch::Contains("singular"));
    CHECK_THROWS_AS(parseScene(head + R"({"spin": 3}}]})", "s.json"), SceneError);
}

TEST_CASE("Scene files: a message names the file and the JSON path once", "[scene][errors]")
{
    // The whole message, exactly: the file, then the JSON path, then what is wrong. A bad
    // value inside an object the loader builds (a quad's opacity, a sphere's radius) must not
    // be prefixed a second time with the object's path and the file again.
    const std::string light = R"("light": {"from": [0, 5, 0], "to": [0, 0, 0], "up": [0, 0, 1], "size": [1, 1]})";
    CHECK_THROWS_WITH(
        parseScene("{" + light + R"(, "objects": [{"type": "quad", "center": [0, 0, 0], "size": [1, 1], "opacity": 1.5}]})",
                   "/tmp/dir/scene.json"),
        "/tmp/dir/scene.json: objects[0].opacity: expected a finite number in [0, 1], got 1.5");
    CHECK_THROWS_WITH(parseScene("{" + light + R"(, "objects": [{"type": "quad", "center": [0, 0, 0], "size": [1, 1]},
                                     {"type": "sphere", "center": [0, 0, 0], "radius": 1, "opacity": [0.5, 2, 0]}]})",
                                 "s.json"),
                      "s.json: objects[1].opacity[1]: expected a finite number in [0, 1], got 2");
    CHECK_THROWS_WITH(parseScene("{" + light + R"(, "objects": [{"type": "sphere", "center": [0, 0], "radius": 1}]})",
                                 "s.json"),
                      "s.json: objects[0].center: expected an array of 3 numbers, got [0,0]");
    // A key missing at the top level has no JSON path: the file alone.
    CHECK_THROWS_WITH(parseScene(R"({"objects": []})", "scene.json"), "scene.json: missing key \"light\"");
    CHECK_THROWS_WITH(parseScene(R"([1, 2])", "scene.json"), "scene.json: expected an object {...}, got [1,2]");
    // Below the top level the path stays.
    CHECK_THROWS_WITH(parseScene(R"({"light": {"from": [0, 5, 0], "up": [0, 0, 1], "size": [1, 1]}})", "scene.json"),
                      "scene.json: light: missing key \"to\"");
}

TEST_CASE("Scene files: volume_step is a number or \"auto\"", "[scene]")
{
    const std::string head = R"({"light": {"from": [0, 5, 0], "to": [0, 0, 0], "up": [0, 0, 1], "size": [1, 1]},
        "map": {"volume_step": )";
    const Scene a = parseScene(head + R"("auto"}})", "s.json");
    CHECK(a.settings.autoVolumeStep);
    CHECK(a.explicitKnobs.volumeStep); // an explicit choice: --max-error keeps it
    const Scene n = parseScene(head + R"(0.25}})", "s.json");
    CHECK(!n.settings.autoVolumeStep);
    CHECK(n.settings.volumeStep == 0.25);
    CHECK_THROWS_WITH(parseScene(head + R"("fine"}})", "s.json"),
                      "s.json: map.volume_step: expected a number of world units > 0 or \"auto\", got \"fine\"");
    CHECK_THROWS_WITH(parseScene(head + R"(-1}})", "s.json"), Catch::Contains("map.volume_step"));
}

TEST_CASE("Scene files: samples is a number or {\"min\", \"max\"} for adaptive sampling", "[scene]")
{
    const std::string head = R"({"light": {"from": [0, 5, 0], "to": [0, 0, 0], "up": [0, 0, 1], "size": [1, 1]},
        "map": {"samples": )";
    const Scene a = parseScene(head + R"({"min": 2, "max": 8, "threshold": 0.005}}})", "s.json");
    CHECK(a.settings.samples == 8);
    CHECK(a.settings.minSamples == 2);
    CHECK(a.settings.refineThreshold == 0.005f);
    const Scene u = parseScene(head + R"(6}})", "s.json");
    CHECK(u.settings.samples == 6);
    CHECK(u.settings.minSamples == 0);
    CHECK_THROWS_WITH(parseScene(head + R"({"min": 4, "max": 4}}})", "s.json"),
                      Catch::Contains("map.samples.min") && Catch::Contains("3"));
    CHECK_THROWS_WITH(parseScene(head + R"({"max": 4}}})", "s.json"), Catch::Contains("both \"min\" and \"max\""));
    CHECK_THROWS_WITH(parseScene(head + R"({"min": 1, "max": 4, "level": 2}}})", "s.json"),
                      Catch::Contains("level"));
}

TEST_CASE("Scene files: the default up turns the map smoothly as the light moves near the zenith",
          "[scene]")
{
    // Two lights a few degrees apart near the zenith, and two either side of it: their maps'
    // right axes (light camera x in world space) stay within a few degrees of each other.
    auto rightAxis = [](const char* from) {
        const Scene s = parseScene(std::string(R"({"light": {"from": )") + from +
                                       R"(, "to": [0, 0, 0], "size": [4, 2]}})",
                                   "s.json");
        const LightProjection p(s.light, 64, 32);
        const Matrix4& m = p.worldToLight();
        return normalize(Vec3(m.m[0][0], m.m[0][1], m.m[0][2]));
    };
    CHECK(dot(rightAxis("[0.5, 10, 0]"), rightAxis("[0.1, 10, 0]")) > std::cos(5.0 * M_PI / 180.0));
    CHECK(dot(rightAxis("[0.3, 10, 0.2]"), rightAxis("[-0.3, 10, -0.2]")) > std::cos(5.0 * M_PI / 180.0));
    CHECK(dot(rightAxis("[0, 10, 0.001]"), rightAxis("[0.001, 10, 0]")) > std::cos(5.0 * M_PI / 180.0));
    // An explicit up still wins.
    const Scene given = parseScene(R"({"light": {"from": [0, 10, 0], "to": [0, 0, 0], "up": [1, 0, 0], "size": [1, 1]}})",
                                   "s.json");
    CHECK(given.light.up.x == 1.0);
}

TEST_CASE("Scene files: a file name the file system refuses is a scene error, not a filesystem exception",
          "[scene][errors]")
{
    // Found by dsm_fuzz_scene: std::filesystem::exists threw filesystem_error (File name too
    // long) out of the loader. fuzz/corpus/scene/crash-name-too-long.json is the reproducer.
    const std::string longName(5000, 'x');
    const std::string text = R"({"light": {"from": [0, 10, 0], "to": [0, 0, 0], "size": [1, 1]},
        "objects": [{"type": "mesh", "file": ")" + longName + R"(.ply"}]})";
    CHECK_THROWS_WITH(parseScene(text, "long.json"), Catch::Contains("objects[0].file") &&
                                                       Catch::Contains("cannot be looked up: File name too long"));
    CHECK_THROWS_AS(parseScene(text, "long.json"), SceneError);
}

TEST_CASE("Scene files: points objects, a random cloud or an Embree XML file's, and their errors", "[scene]")
{
    const std::string light = R"("light": {"from": [0, 10, 0], "to": [0, 0, 0], "size": [4, 4], "near": 1, "far": 20})";
    const Scene cloud = parseScene("{" + light + R"(, "objects": [{"type": "points", "radius": 0.05, "opacity": 0.5,
        "shape": "sphere", "random": {"count": 1000, "min": [-1, 1, -1], "max": [1, 2, 1], "seed": 3}}]})",
                                   "s.json");
    REQUIRE(cloud.surfaces);
    CHECK(cloud.surfaces->primitiveCount() == 1000);
    CHECK(cloud.objectExtents.size() == 1);
    CHECK(cloud.objectExtents[0].extent.maxDepth() <= 9.0 + 0.05 + 1e-6); // the cloud's top at y = 1
    const std::vector<std::pair<std::string, std::string>> bad = {
        {R"({"type": "points", "random": {"count": 10, "min": [0, 0, 0], "max": [1, 1, 1]}, "file": "x.xml"})",
         "objects[0]: a points object takes a \"file\""},
        {R"({"type": "points"})", "one of the two"},
        {R"({"type": "points", "random": {"count": 10, "min": [1, 0, 0], "max": [0, 1, 1]}})", "min < max"},
        {R"({"type": "points", "random": {"count": 10, "min": [0, 0, 0], "max": [1, 1, 1]}, "shape": "cube"})",
         "objects[0].shape: unknown point shape \"cube\""},
        {R"({"type": "points", "random": {"count": 10, "min": [0, 0, 0], "max": [1, 1, 1]}, "radius": -1})",
         "objects[0].radius"},
        {R"({"type": "points", "random": {"count": 0, "min": [0, 0, 0], "max": [1, 1, 1]}})", "objects[0].random.count"},
    };
    for (const auto& [object, message] : bad) {
        INFO(object);
        CHECK_THROWS_WITH(parseScene("{" + light + ", \"objects\": [" + object + "]}", "s.json"),
                          Catch::Contains(message));
    }
}

TEST_CASE("Scene files: compression_level per compression, and its bounds", "[scene]")
{
    auto scene = [](const std::string& map) {
        return parseScene(R"({"light": {"from": [0, 5, 0], "to": [0, 0, 0], "up": [0, 0, 1], "size": [1, 1]},
                             "map": )" + map + "}",
                          "/tmp/level.json");
    };
    CHECK(scene(R"({"compression": "zstd"})").settings.compressionLevel == 0); // the writer's default
    CHECK(scene(R"({"compression": "zstd", "compression_level": 19})").settings.compressionLevel == 19);
    CHECK(scene(R"({"compression": "zlib", "compression_level": 9})").settings.compressionLevel == 9);
    CHECK_THROWS_WITH(scene(R"({"compression": "zlib", "compression_level": 12})"),
                      Catch::Contains("map.compression_level: expected a whole number from 1 to 9, got 12"));
    const Scene byDefault = scene(R"({"compression_level": 3})"); // zstd, the default
    CHECK(byDefault.settings.compression == TileCompression::Zstd);
    CHECK(byDefault.settings.compressionLevel == 3);
    CHECK_THROWS_WITH(scene(R"({"compression": "none", "compression_level": 3})"),
                      Catch::Contains("map.compression_level: a level needs \"zlib\" or \"zstd\" compression, not \"none\""));
}

TEST_CASE("Scene files: a PLY point cloud's pscale and opacity multiply the object's, and bake to the Poisson answer",
          "[scene][points]")
{
    // The cloud of tests/bake's Poisson test (50,930 points in an 8 x 1 x 8 slab, n pi r^2 d =
    // 1 at radius 0.02), written as a binary PLY with pscale 0.01 (times the object's radius 2)
    // and a uchar opacity of 128 (0.502, times the object's 1): the mean V beneath is
    // exp(-0.502) = 0.605, within the cloud's own variation (0.03, as there).
    const PointSet cloud = makeRandomPoints(50930, {-4, 1, -4}, {4, 2, 4}, 0.02f, 11, PointShape::Disc);
    const std::string ply = "/tmp/dsm-test-cloud-" + std::to_string(::getpid()) + ".ply";
    {
        std::ofstream out(ply, std::ios::binary);
        out << "ply\nformat binary_little_endian 1.0\nelement vertex " << cloud.count()
            << "\nproperty float x\nproperty float y\nproperty float z\nproperty float pscale\nproperty uchar opacity\n"
               "end_header\n";
        for (std::size_t i = 0; i < cloud.count(); ++i) {
            const float values[4] = {cloud.points[4 * i], cloud.points[4 * i + 1], cloud.points[4 * i + 2], 0.01f};
            out.write(reinterpret_cast<const char*>(values), sizeof values); // this machine is little-endian
            out.put(char(128));
        }
    }
    const Scene s = parseScene(R"({"light": {"type": "directional", "from": [0, 10, 0], "to": [0, 0, 0], "up": [0, 0, 1],
                                             "size": [2, 2], "near": 1, "far": 20},
                                   "map": {"resolution": [32, 32], "samples": 2, "epsilon": 0,
                                           "filter": {"type": "box", "width": 1}},
                                   "objects": [{"type": "points", "file": ")" + ply + R"(", "radius": 2,
                                                "shape": "disc"}]})",
                               "/tmp/cloud.json");
    std::remove(ply.c_str());
    const std::string map = "/tmp/dsm-test-cloud-" + std::to_string(::getpid()) + ".dtex";
    bake(s.bakeScene(), s.settings, map);
    const DeepShadowMap read(map);
    double mean = 0.0;
    for (int j = 0; j < 32; ++j) {
        for (int i = 0; i < 32; ++i) {
            mean += read.pixelVisibility(i, j, 9.5) / 1024.0; // beneath the slab (depth 8 to 9)
        }
    }
    std::remove(map.c_str());
    CHECK(mean == Approx(std::exp(-128.0 / 255.0)).margin(0.03));
}

TEST_CASE("Scene files: a .hair file's polylines in the basis the object names", "[scene]")
{
    // One strand of 4 points along z at (0, 3), z = -4, -2, 2, 4, thickness 0.1: as a polyline
    // it spans z in [-4, 4], as a Catmull-Rom curve only its middle segment, [-2, 2].
    std::string hair = "HAIR";
    auto u32 = [&](std::uint32_t v) { hair.append(reinterpret_cast<const char*>(&v), 4); };
    auto f32 = [&](float v) { hair.append(reinterpret_cast<const char*>(&v), 4); };
    u32(1), u32(4), u32(2), u32(3); // strands, points, flags (points only), default segments
    f32(0.1f), f32(0.0f), f32(1), f32(1), f32(1); // thickness, transparency, colour
    hair.append(88, '\0');
    for (const float z : {-4.0f, -2.0f, 2.0f, 4.0f}) {
        f32(0), f32(3), f32(z);
    }
    const std::string path = std::string(DSM_TEST_TMP_DIR) + "/strand.hair";
    std::ofstream(path, std::ios::binary) << hair;
    auto zExtent = [&](const std::string& basis) {
        const Scene s = parseScene(R"({"light": {"from": [0, 10, 0], "to": [0, 0, 0], "size": [10, 10]},
            "objects": [{"type": "curves", "file": ")" + path + "\"" + basis + "}]}",
                                   "s.json");
        Vec3 lo, hi;
        s.surfaces->bounds(lo, hi);
        return hi.z;
    };
    CHECK(zExtent("") == Approx(4.0).margin(0.2));
    CHECK(zExtent(R"(, "basis": "linear")") == Approx(4.0).margin(0.2));
    CHECK(zExtent(R"(, "basis": "catmull_rom")") == Approx(2.0).margin(0.2));
    CHECK_THROWS_WITH(zExtent(R"(, "basis": "hermite")"), Catch::Contains("objects[0].basis: unknown basis \"hermite\""));
    const std::string xml = std::string(DSM_TEST_TMP_DIR) + "/strand.xml";
    std::ofstream(xml) << "<scene><LineSegments><positions>0 0 0 1 0 1 0 1</positions><indices>0</indices>"
                          "</LineSegments></scene>";
    CHECK_THROWS_WITH(parseScene(R"({"light": {"from": [0, 10, 0], "to": [0, 0, 0], "size": [10, 10]},
        "objects": [{"type": "curves", "file": ")" + xml + R"(", "basis": "linear"}]})", "s.json"),
                      Catch::Contains("gives each curve's basis itself"));
}

TEST_CASE("Scene files: a key given twice in one object is refused, naming its path and both lines",
          "[scene][errors]")
{
    auto message = [](const std::string& text) {
        try {
            parseScene(text, "dup.json");
        } catch (const SceneError& e) {
            return std::string(e.what());
        }
        return std::string();
    };
    CHECK(message("{\"light\": {\"from\": [0, 10, 0], \"to\": [0, 0, 0]},\n"
                  " \"map\": {\"resolution\": 64,\n"
                  "   \"samples\": 2, \"resolution\": 128}}") ==
          "dup.json: map.resolution is given twice, at lines 2 and 3: a JSON object's keys must be unique");
    CHECK(message("{\"light\": {\"from\": [0, 10, 0], \"to\": [0, 0, 0]}, \"objects\": [\n"
                  " {\"type\": \"quad\", \"center\": [0, 0, 0], \"size\": [2, 2]},\n"
                  " {\"type\": \"sphere\", \"center\": [0, 1, 0], \"note\": \"a, b: \\\"radius\\\"\",\n"
                  "  \"radius\": 1, \"radius\": 2}]}") ==
          "dup.json: objects[1].radius is given twice on line 4: a JSON object's keys must be unique");
    // The same key in two objects, or a key's name inside a string, is no repetition.
    CHECK(message("{\"light\": {\"from\": [0, 10, 0], \"to\": [0, 0, 0], \"size\": [4, 4]},\n"
                  " \"map\": {\"resolution\": 8},\n"
                  " \"objects\": [{\"type\": \"sphere\", \"center\": [0, 1, 0], \"radius\": 1},\n"
                  "             {\"type\": \"sphere\", \"center\": [1, 1, 0], \"radius\": 0.5}]}")
              .empty());
}

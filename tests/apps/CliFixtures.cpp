#include "CliFixtures.h"

#include "CliTestUtil.h"
#include "io/DtexWriter.h"

#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>

namespace dsm::test {

const char* const SLAB_SCENE = R"({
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

namespace {

// Bakes @a scene (its text) written to tmp/NAME.json into tmp/NAME.dtex, quietly, once.
std::string bakeOnce(std::string& cached, const std::string& name, const std::string& scene)
{
    if (cached.empty()) {
        writeText(tmpPath(name + ".json"), scene);
        const std::string map = tmpPath(name + ".dtex");
        const RunResult r = runDsm("bake '" + tmpPath(name + ".json") + "' -o '" + map + "' --quiet");
        INFO(r.err);
        REQUIRE(r.code == 0);
        REQUIRE(std::filesystem::exists(map));
        cached = map;
    }
    return cached;
}

} // namespace

std::string slabScene()
{
    const std::string path = tmpPath("slab.json");
    writeText(path, SLAB_SCENE);
    return path;
}

std::string bakedSlabMap()
{
    static std::string map;
    return bakeOnce(map, "slab", SLAB_SCENE);
}

std::string bakedFaintMap()
{
    static std::string map;
    return bakeOnce(map, "faint", R"({"light": {"from": [0, 10, 0], "to": [0, 0, 0], "size": [4, 4], "up": [0, 0, 1]},
        "map": {"resolution": [16, 16], "samples": 2, "epsilon": 0.001, "encoding": "float16"},
        "objects": [{"type": "quad", "center": [-1, 2, 0], "size": [2, 4], "opacity": 0.0001},
                    {"type": "quad", "center": [1, 2, 0], "size": [2, 4], "opacity": 0.5}]})");
}

std::string bakedFarSlabMap()
{
    static std::string map;
    std::string text = SLAB_SCENE;
    const std::string from = "\"from\": [0, 10, 0]", far = "\"far\": 20";
    text.replace(text.find(from), from.size(), "\"from\": [0, 1000000, 0]");
    text.replace(text.find(far), far.size(), "\"far\": 2000000");
    return bakeOnce(map, "far-slab", text);
}

std::string firstNodeMap()
{
    static std::string map;
    if (map.empty()) {
        const std::string path = tmpPath("first-node.dtex");
        dsm::DtexWriterSettings s;
        s.width = 3;
        s.height = 1;
        s.tileWidth = s.tileHeight = 4;
        s.durable = false;
        dsm::DtexWriter writer(path, s);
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
        map = path;
    }
    return map;
}

std::string exampleFolder()
{
    static std::string folder;
    if (folder.empty()) {
        const std::string dir = tmpPath("example-fixture");
        std::filesystem::remove_all(dir);
        const RunResult r = runDsm("example -o '" + dir + "'");
        INFO(r.err);
        REQUIRE(r.code == 0);
        folder = dir;
    }
    return folder;
}

} // namespace dsm::test

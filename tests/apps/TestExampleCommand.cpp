// dsm example end to end: the built-in example scene, baked and rendered, and read from
// standard input.

#include "CliFixtures.h"
#include "CliTestUtil.h"

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <filesystem>

using namespace dsm::test;
using nlohmann::json;

TEST_CASE("dsm example writes the scene and its smoke", "[apps][example]")
{
    const std::string folder = tmpPath("example");
    std::filesystem::remove_all(folder);
    const RunResult r = runDsm("example -o '" + folder + "'");
    REQUIRE(r.code == 0);
    CHECK(r.err.empty());
    CHECK(r.out == "wrote the example scene " + folder + "/scene.json\n");
    CHECK(std::filesystem::is_regular_file(folder + "/scene.json"));
    CHECK(std::filesystem::is_regular_file(folder + "/smoke.vdb"));
}

namespace {

// The example baked at 48 x 48 pixels of 2 x 2 samples, once.
std::string exampleMap()
{
    static std::string map;
    if (map.empty()) {
        const std::string path = exampleFolder() + "/map.dtex";
        const RunResult r = runDsm("bake '" + exampleFolder() + "/scene.json' -o '" + path +
                                   "' --resolution 48 48 --samples 2 -q");
        INFO(r.err);
        REQUIRE(r.code == 0);
        map = path;
    }
    return map;
}

} // namespace

TEST_CASE("The built-in example renders through its map", "[apps][example]")
{
    const std::string png = exampleFolder() + "/render.png";
    const RunResult r =
        runDsm("render '" + exampleFolder() + "/scene.json' --map '" + exampleMap() + "' -o '" + png + "'");
    INFO(r.err);
    REQUIRE(r.code == 0);
    CHECK(maskTimes(r.out) == "rendered " + png + ": 640 x 480, dsm shadows, T s (1450181 shading points)\n"
                              "map tiles: 4 decodes of 4 tiles, 0 evictions, cache 0.4 of 256.0 MiB\n");
}

TEST_CASE("The built-in example's map holds its shadows", "[apps][example]")
{
    // The smoke and the ground shadow part of the map: some pixel ends below 1.
    const RunResult r = runDsm("info '" + exampleMap() + "' --json");
    REQUIRE(r.code == 0);
    CHECK(json::parse(r.out)["nodes"].get<long long>() > 0);
}

TEST_CASE("A scene from standard input takes its relative paths from the working folder", "[apps][example]")
{
    // "-", or a pipe's /dev/stdin, has no folder: its relative paths are the working
    // folder's, as the shell's are.
    const std::string folder = exampleFolder();
    std::string text = readText(folder + "/scene.json");
    const std::string relative =
        std::filesystem::relative(folder + "/smoke.vdb", std::filesystem::current_path()).string();
    const std::string smoke = "\"smoke.vdb\"";
    text.replace(text.find(smoke), smoke.size(), "\"" + relative + "\"");
    // The map records "-" as standard input, and /dev/stdin by its file name.
    struct Source
    {
        const char* path;
        const char* recorded;
    };
    for (const Source& source : {Source{"/dev/stdin", "stdin"}, Source{"-", "standard input"}}) {
        INFO(source.path);
        const std::string map = folder + "/stdin.dtex";
        std::filesystem::remove(map);
        const RunResult r =
            runDsm(std::string("bake ") + source.path + " -o '" + map + "' --resolution 32 32 --samples 1 -q", text);
        INFO(r.err);
        CHECK(r.code == 0);
        CHECK(r.err.empty());
        CHECK(json::parse(runDsm("info '" + map + "' --json").out)["metadata"]["scene"] == source.recorded);
    }
}

TEST_CASE("A scene from standard input names standard input and the working folder in its errors",
          "[apps][example][errors]")
{
    const RunResult r = runDsm("bake - -o '" + exampleFolder() + "/stdin.dtex'", readText(exampleFolder() + "/scene.json"));
    CHECK(r.code == 1);
    CHECK(r.err ==
          "dsm: standard input: objects[1].file: file \"smoke.vdb\" does not exist (looked for ./smoke.vdb)\n");
}

TEST_CASE("dsm example keeps an edited scene unless --force, and writes the same example again freely",
          "[apps][example]")
{
    const std::string dir = tmpPath("example-edited");
    std::filesystem::remove_all(dir);
    REQUIRE(runDsm("example -o '" + dir + "'").code == 0);
    CHECK(runDsm("example -o '" + dir + "'").code == 0); // unchanged files: written again
    const std::string scene = dir + "/scene.json";
    const std::string edited = readText(scene) + "\n";
    writeText(scene, edited);
    const RunResult refused = runDsm("example -o '" + dir + "'");
    CHECK(refused.code == 1);
    CHECK(refused.err == "dsm: " + scene + " exists and differs from the example's (edited?): keep it and write the "
                                           "example elsewhere, or pass --force to replace it\n");
    CHECK(readText(scene) == edited);
    const RunResult forced = runDsm("example -o '" + dir + "' --force");
    CHECK(forced.code == 0);
    CHECK(readText(scene) != edited);
}

// What every dsm command refuses, end to end: bad scenes, bad maps and bad arguments, each
// one whole line on standard error and the exit code the README gives (1 for bad input, 2 for
// bad arguments, naming the command's --help).

#include "CliFixtures.h"
#include "CliTestUtil.h"

#include <catch2/catch.hpp>

#include <algorithm>

#include <filesystem>

using namespace dsm::test;

namespace {

// A valid scene around @a objects (the text of the objects array's items).
std::string sceneWith(const std::string& objects)
{
    std::string s = R"({"light": {"type": "directional", "from": [0, 10, 0], "to": [0, 0, 0],
        "up": [0, 0, 1], "size": [4, 4]}, "map": {"resolution": [4, 4]}, "objects": [OBJ]})";
    s.replace(s.find("OBJ"), 3, objects);
    return s;
}

RunResult bakeBad(const std::string& scene)
{
    return runDsm("bake '" + scene + "' -o '" + tmpPath("bad.dtex") + "'");
}

} // namespace

TEST_CASE("dsm refuses bad scenes with one line naming the file and the JSON path", "[apps][errors][scene]")
{
    const std::string path = tmpPath("bad.json"), dir = std::string(DSM_TEST_TMP_DIR);
    struct Case
    {
        const char* name;
        std::string text;
        std::string message; // after "dsm: PATH: "
    };
    const std::vector<Case> cases = {
        {"syntax", "{\"light\": {",
         "invalid JSON: parse error at line 1, column 12: syntax error while parsing object key - unexpected end of "
         "input; expected string literal"},
        {"unknown key", sceneWith(R"({"type": "quad", "center": [0, 1, 0], "size": [1, 1], "opactiy": 0.5})"),
         "objects[0].opactiy: unknown key; expected one of: type, center, normal, size, opacity, transform, motion, "
         "name, casts_shadows"},
        {"unknown type", sceneWith(R"({"type": "teapot"})"),
         "objects[0].type: unknown object type \"teapot\"; expected quad, sphere, box, mesh, curves, points, "
         "box_volume or vdb"},
        {"wrong type", sceneWith(R"({"type": "quad", "center": "here", "size": [1, 1]})"),
         "objects[0].center: expected an array of 3 numbers, got \"here\""},
        {"missing file", sceneWith(R"({"type": "mesh", "file": "nowhere.ply"})"),
         "objects[0].file: file \"nowhere.ply\" does not exist (looked for " + dir + "/nowhere.ply)"},
        {"infinite", sceneWith(R"({"type": "box_volume", "min": [0, 0, 0], "max": [1, 1, 1], "density": 1e999})"),
         "invalid JSON: number overflow parsing '1e999'"},
        {"NaN", sceneWith(R"({"type": "box_volume", "min": [0, 0, 0], "max": [1, 1, 1], "density": NaN})"),
         "invalid JSON: parse error at line 2, column 156: syntax error while parsing value - invalid literal; last "
         "read: '\"density\": N'"},
        {"negative density",
         sceneWith(R"({"type": "box_volume", "min": [0, 0, 0], "max": [1, 1, 1], "density": -1})"),
         "objects[0].density: expected a finite number >= 0, got -1"},
        {"opacity", sceneWith(R"({"type": "quad", "center": [0, 1, 0], "size": [1, 1], "opacity": 1.5})"),
         "objects[0].opacity: expected a finite number in [0, 1], got 1.5"},
        {"rgb opacity",
         sceneWith(R"({"type": "quad", "center": [0, 1, 0], "size": [1, 1], "opacity": [0.5, 2, 0]})"),
         "objects[0].opacity[1]: expected a finite number in [0, 1], got 2"},
        {"zero resolution",
         R"({"light": {"from": [0, 10, 0], "to": [0, 0, 0], "up": [0, 0, 1], "size": [4, 4]}, "map": {"resolution": [0, 4]}})",
         "map.resolution[0]: expected a whole number from 1 to 65536, got 0"},
        {"no extent", R"({"light": {"from": [0, 10, 0], "to": [0, 0, 0], "up": [0, 0, 1], "size": [0, 4]}})",
         "light.size: the light has no extent: expected both sizes > 0"},
        {"spot fov", R"({"light": {"type": "spot", "from": [0, 10, 0], "to": [0, 0, 0], "fov": 0}})",
         "light.fov: expected a finite number in (0, 180) degrees, got 0"},
        {"parallel up", R"({"light": {"from": [0, 10, 0], "to": [0, 0, 0], "up": [0, 1, 0], "size": [4, 4]}})",
         "light: the light's up vector [0, 1, 0] is parallel to its view direction [0, -1, 0]; choose another up "
         "vector"},
        // A key missing at the top level has no JSON path: the file alone.
        {"no light", R"({"objects": []})", "missing key \"light\""},
        // Files that are not files: named before any loader opens them (a pipe or a device
        // would hang assimp or OpenVDB, a directory would give a parser's riddle).
        {"mesh is a directory", sceneWith(R"({"type": "mesh", "file": "."})"),
         "objects[0]: cannot open mesh '" + dir + "/.': it is a directory, expected a file"},
        {"volume on a device", sceneWith(R"({"type": "vdb", "file": "/dev/zero"})"),
         "objects[0]: cannot open volume file '/dev/zero': not a regular file (a device, pipe or socket), expected "
         "a file"},
    };
    for (const Case& c : cases) {
        INFO(c.name);
        writeText(path, c.text);
        const RunResult r = bakeBad(path);
        CHECK(r.code == 1);
        CHECK(r.err == "dsm: " + path + ": " + c.message + "\n");
        CHECK_FALSE(std::filesystem::exists(tmpPath("bad.dtex")));
    }
}

TEST_CASE("dsm refuses a scene file that does not exist", "[apps][errors][scene]")
{
    const std::string scene = tmpPath("no-such-scene.json");
    const RunResult r = runDsm("bake '" + scene + "' -o x.dtex");
    CHECK(r.code == 1);
    CHECK(r.err == "dsm: cannot open scene file '" + scene + "': No such file or directory\n");
}

TEST_CASE("dsm places a format error in a file the scene names in the scene", "[apps][errors][scene]")
{
    const std::string scene = tmpPath("bad-vdb.json");
    writeText(tmpPath("not-a-volume.vdb"), "this is text\n");
    writeText(scene, sceneWith(R"({"type": "vdb", "file": "not-a-volume.vdb"})"));
    const RunResult r = bakeBad(scene);
    CHECK(r.code == 1);
    CHECK(r.err == "dsm: " + scene + ": objects[0]: '" + tmpPath("not-a-volume.vdb") +
                       "' is not a readable OpenVDB file (IoError: not a VDB file); expected a .vdb written by OpenVDB "
                       "3 or later\n");
}

TEST_CASE("dsm refuses a scene that is a directory or an endless device without reading it", "[apps][errors][scene]")
{
    struct Case
    {
        std::string scene, why;
    };
    for (const Case& c : {Case{DSM_TEST_TMP_DIR, "it is a directory, expected a file"},
                          Case{"/dev/zero", "not a regular file or pipe (a device or socket), expected a file"}}) {
        INFO(c.scene);
        const RunResult r = bakeBad(c.scene);
        CHECK(r.code == 1);
        CHECK(r.err == "dsm: cannot open scene file '" + c.scene + "': " + c.why + "\n");
        CHECK_FALSE(std::filesystem::exists(tmpPath("bad.dtex")));
    }
}

TEST_CASE("dsm refuses a file that is not a map, naming it and its first bytes", "[apps][errors][map]")
{
    const std::string garbage = tmpPath("garbage.dtex");
    writeText(garbage, "this is not a deep shadow map, just text\n");
    const RunResult r = runDsm("info '" + garbage + "'");
    CHECK(r.code == 1);
    CHECK(r.err == "dsm: " + garbage +
                       ": not a DTEX deep shadow map: expected the magic bytes 89 44 53 4d 0d 0a 1a 0a at byte 0, "
                       "found 74 68 69 73 20 69 73 20\n");
}

TEST_CASE("dsm refuses a map cut short, naming it", "[apps][errors][map]")
{
    const std::string bytes = readText(bakedSlabMap()), cut = tmpPath("truncated.dtex");
    writeText(cut, bytes.substr(0, bytes.size() / 2));
    const std::string message = "dsm: " + cut + ": the header (byte 24) says the file has " +
                                std::to_string(bytes.size()) + " bytes but it has " +
                                std::to_string(bytes.size() / 2) + "; the file is truncated or corrupt; re-bake it\n";
    for (const std::string& command : {"info '" + cut + "'", "export '" + cut + "' -o '" + tmpPath("cut.exr") + "'"}) {
        INFO(command);
        const RunResult r = runDsm(command);
        CHECK(r.code == 1);
        CHECK(r.err == message);
    }
}

TEST_CASE("dsm refuses a map that does not exist, naming it", "[apps][errors][map]")
{
    const std::string missing = tmpPath("missing.dtex");
    const RunResult r = runDsm("lookup '" + missing + "' --world 0 0 0");
    CHECK(r.code == 1);
    CHECK(r.err == "dsm: " + missing + ": cannot open the deep shadow map: No such file or directory\n");
}

TEST_CASE("dsm bake without a scene is a bad argument", "[apps][errors][arguments]")
{
    const RunResult r = runDsm("bake");
    CHECK(r.code == 2);
    CHECK(r.err == "dsm: scene is required (see dsm bake --help)\n");
}

TEST_CASE("dsm bake without --output is a bad argument", "[apps][errors][arguments]")
{
    const RunResult r = runDsm("bake x.json");
    CHECK(r.code == 2);
    CHECK(r.err == "dsm: --output is required (see dsm bake --help)\n");
}

TEST_CASE("dsm names an unknown command and, for a typo, the command it looks like", "[apps][errors][arguments]")
{
    struct Case
    {
        const char* args;
        const char* message;
    };
    for (const Case& c :
         {Case{"frobnicate", "dsm: unknown command 'frobnicate' (see dsm --help)\n"},
          Case{"bak scene.json -o m.dtex", "dsm: unknown command 'bak'; did you mean 'bake'? (see dsm --help)\n"},
          Case{"rendr", "dsm: unknown command 'rendr'; did you mean 'render'? (see dsm --help)\n"}}) {
        INFO(c.args);
        const RunResult r = runDsm(c.args);
        CHECK(r.code == 2);
        CHECK(r.err == c.message);
    }
}

TEST_CASE("An argument out of its range names the command's own help", "[apps][errors][arguments]")
{
    const RunResult r = runDsm("bake x.json -o y.dtex --samples 0");
    CHECK(r.code == 2);
    CHECK(r.err == "dsm: --samples: Value 0 not in range 1 to 64 (see dsm bake --help)\n");
}

TEST_CASE("Not-a-number and infinite arguments are refused, never used or silently ignored",
          "[apps][errors][arguments]")
{
    const std::string map = bakedSlabMap(), png = tmpPath("nan.png");
    struct Case
    {
        std::string args, message;
    };
    const std::vector<Case> cases = {
        {"lookup '" + map + "' --world nan 0 0", "--world is nan 0 0; expected three finite numbers (see dsm lookup --help)"},
        {"lookup '" + map + "' --world 0 0 inf", "--world is 0 0 inf; expected three finite numbers (see dsm lookup --help)"},
        {"lookup '" + map + "' --world 0 0 0 --width nan",
         "--width: expected a finite number in [0.001, 1024], got nan (see dsm lookup --help)"},
        {"lookup '" + map + "' --world 0 0 0 --bias nan", "--bias is nan; expected a finite depth >= 0 (see dsm lookup --help)"},
        {"lookup '" + map + "' --world 0 0 0 --bias -1", "--bias is -1; expected a finite depth >= 0 (see dsm lookup --help)"},
        {"dump '" + map + "' --world 0 nan 0", "--world is 0 nan 0; expected three finite numbers (see dsm dump --help)"},
        {"slice '" + map + "' --depth nan -o '" + png + "'",
         "--depth: expected a finite number in [-1e+30, 1e+30], got nan (see dsm slice --help)"},
        {"bake x.json -o y.dtex --epsilon nan", "--epsilon: expected a finite number in [0, 1], got nan (see dsm bake --help)"},
        {"bake x.json -o y.dtex --max-error inf",
         "--max-error: expected a finite number in [0.0001, 0.5], got inf (see dsm bake --help)"},
        {"render x.json -o y.png --width nan", "--width: expected a finite number in [0.001, 64], got nan (see dsm render --help)"},
    };
    for (const Case& c : cases) {
        INFO(c.args);
        const RunResult r = runDsm(c.args);
        CHECK(r.code == 2);
        CHECK(r.err == "dsm: " + c.message + "\n");
        CHECK(r.out.empty());
    }
    CHECK(!std::filesystem::exists(png));
}

TEST_CASE("dsm --help lists the commands", "[apps][help]")
{
    const RunResult r = runDsm("--help");
    CHECK(r.code == 0);
    CHECK(r.err.empty());
    CHECK(r.out == "dsm: bake, inspect and look up deep shadow maps\n"
                   "Usage: dsm [OPTIONS] SUBCOMMAND\n" // the program's name, not its path
                   "\n"
                   "Options:\n"
                   "  -h,--help                   Print this help message and exit\n"
                   "  --version                   Display program version information and exit\n"
                   "\n"
                   "Subcommands:\n"
                   "  demo                        Print one pixel's visibility before and after compression\n"
                   "  bake                        Bake a scene's deep shadow map\n"
                   "  info                        Describe a map: header, tiles, nodes per pixel, size\n"
                   "  dump                        Print one pixel's nodes\n"
                   "  plot                        Draw one pixel's V(z), like RenderMan's dsview (matplotlib)\n"
                   "  lookup                      Filtered visibility at world points\n"
                   "  render                      Render the scene's camera view with its shadows\n"
                   "  slice                       A picture of V at one depth\n"
                   "  export                      Write a map as a deep scanline OpenEXR\n"
                   "  mipmap                      Add prefiltered levels to a map, for lookups with a footprint\n"
                   "  pack                        Put several maps into one file, an image set (DTEX 1.1)\n"
                   "  merge                       Multiply maps of one light baked separately into one map (like "
                   "dsmmerge)\n"
                   "  stitch                      Assemble region bakes (dsm bake --region) into the whole map, byte "
                   "for byte one bake's\n"
                   "  farm                        Cut a bake into jobs for a farm: Slurm job arrays, or shell commands "
                   "(docs/FARM.md)\n"
                   "  study                       Measure what samples, volume step and epsilon cost and buy on a "
                   "scene\n"
                   "  example                     Write the built-in example scene (procedural smoke)\n"
                   "  completion                  Print a shell completion script: dsm completion bash\n"
                   "\n");
}

TEST_CASE("dsm bake refuses a scene that gives a key twice, naming it and both lines", "[apps][errors]")
{
    const std::string scene = tmpPath("duplicate-key.json");
    writeText(scene, "{\"light\": {\"from\": [0, 10, 0], \"to\": [0, 0, 0]},\n"
                     " \"map\": {\"resolution\": 64,\n"
                     "         \"resolution\": 128}}\n");
    const RunResult r = runDsm("bake '" + scene + "' -o '" + tmpPath("duplicate-key.dtex") + "'");
    CHECK(r.code == 1);
    CHECK(r.err == "dsm: " + scene + ": map.resolution is given twice, at lines 2 and 3: a JSON object's keys must be "
                                     "unique\n");
}

TEST_CASE("dsm help and dsm help COMMAND are --help", "[apps][help]")
{
    const RunResult help = runDsm("help");
    CHECK(help.code == 0);
    CHECK(help.out == runDsm("--help").out);
    const RunResult bake = runDsm("help bake");
    CHECK(bake.code == 0);
    CHECK(bake.out == runDsm("bake --help").out);
    CHECK(lines(bake.out)[1] == "Usage: dsm bake [OPTIONS] scene");
    for (const char* flag : {"-h", "--help", "--nope"}) { // not a command: refused, never a crash
        const RunResult r = runDsm(std::string("help ") + flag);
        CHECK(r.code == 2);
        CHECK(r.err == std::string("dsm: unknown command '") + flag + "' (see dsm --help)\n");
    }
    const RunResult typo = runDsm("help bak");
    CHECK(typo.code == 2);
    CHECK(typo.err == "dsm: unknown command 'bak'; did you mean 'bake'? (see dsm --help)\n");
}

TEST_CASE("Every command's help words its values: metavariables, ranges and counts, not CLI11's notation",
          "[apps][help]")
{
    // Whole lines of a few commands' help, then no CLI11 notation in any command's.
    const std::string merge = runDsm("merge --help").out;
    CHECK(lines(merge)[1] == "Usage: dsm merge [OPTIONS] maps...");
    CHECK(lines(merge)[4] == "  maps TEXT ... (two or more, required)");
    const std::vector<std::string> bake = lines(runDsm("bake --help").out);
    for (const char* line :
         {"  --resolution W H (1 to 65536)", "  --samples N (1 to 64)       N x N samples per pixel (default: the "
                                             "scene's, or 4)",
          "  --epsilon FLOAT (0 to 1)    compression tolerance (default: the scene's, or 0.01)",
          "  scene TEXT (required)       scene file (JSON, see docs/SCENE.md), or - for standard input"}) {
        INFO(line);
        CHECK(std::count(bake.begin(), bake.end(), std::string(line)) == 1);
    }
    const std::vector<std::string> dump = lines(runDsm("dump --help").out);
    CHECK(std::count(dump.begin(), dump.end(), "  --pixel I J (not with --world)") == 1);
    CHECK(std::count(dump.begin(), dump.end(), "  --world X Y Z (not with --pixel)") == 1);
    const std::vector<std::string> render = lines(runDsm("render --help").out);
    CHECK(std::count(render.begin(), render.end(), "  --shadows (dsm or raytrace) dsm (map lookups, the default) or "
                                                   "raytrace (trace every shadow ray)") == 1);
    for (const char* command : {"demo", "bake", "info", "dump", "plot", "lookup", "render", "slice", "export",
                                "mipmap", "pack", "merge", "stitch", "farm", "study", "example", "completion"}) {
        INFO(command);
        const std::string help = runDsm(std::string(command) + " --help").out;
        for (const char* notation : {"REQUIRED", "Excludes", " x 2", " x 3", " x 4", "(2x)", "INT:", "FLOAT:",
                                     "TEXT:", ":NUMBER", "Needs:"}) {
            INFO(notation);
            CHECK(help.find(notation) == std::string::npos);
        }
    }
}

TEST_CASE("An unknown option names the nearest one, and an option before any command says a command comes first",
          "[apps][help][errors]")
{
    const RunResult typo = runDsm("bake x.json -o y.dtex --sample 2");
    CHECK(typo.code == 2);
    CHECK(typo.err == "dsm: unknown option '--sample' for dsm bake; did you mean '--samples'? (see dsm bake --help)\n");
    const RunResult far = runDsm("lookup m.dtex --world 0 0 0 --frobnicate");
    CHECK(far.code == 2);
    CHECK(far.err == "dsm: unknown option '--frobnicate' for dsm lookup (see dsm lookup --help)\n");
    const RunResult first = runDsm("--nope");
    CHECK(first.code == 2);
    CHECK(first.err == "dsm: unknown option '--nope'; a command comes first: dsm COMMAND [OPTIONS] (see dsm --help)\n");
}

// The whole bake against its floor: in one process, on the same scene and rays, (a) the full
// bake (trace, merge, compress, write) and (b) BakeSettings::traceOnly (the same Embree
// packets and OpenVDB marches, results discarded). Alternating rounds, medians, ratios; then
// the cost of the default Gaussian width 2 against a width-1 box, and 2 threads against 1.
//
//   build/bench/dsm_bench_bake [--resolution N] [--rounds R] [--folder DIR]
//
// Scenes: the built-in example (`dsm example`: procedural smoke, furball hair, ground, ball),
// its hair and surfaces alone, and its smoke alone.

#include "apps/Example.h"
#include "apps/SceneFile.h"
#include "bake/Bake.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

using namespace dsm;

namespace {

double median(std::vector<double> v)
{
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

double secondsOf(const Scene& scene, BakeSettings settings, const std::string& out)
{
    const auto t0 = std::chrono::steady_clock::now();
    bake(scene.bakeScene(), settings, out);
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The example's scene file with only the objects whose type passes @a keep.
std::string filteredScene(const std::string& folder, const std::string& name, bool (*keep)(const std::string&))
{
    std::ifstream in(folder + "/scene.json");
    nlohmann::json j = nlohmann::json::parse(in);
    nlohmann::json objects = nlohmann::json::array();
    for (const auto& o : j["objects"]) {
        if (keep(o["type"].get<std::string>())) {
            objects.push_back(o);
        }
    }
    j["objects"] = objects;
    const std::string path = folder + "/" + name + ".json";
    std::ofstream(path) << j.dump(2);
    return path;
}

} // namespace

int main(int argc, char** argv)
{
    int resolution = 256, rounds = 3;
    std::string folder = (std::filesystem::temp_directory_path() / "dsm_bench_bake").string();
    for (int i = 1; i + 1 < argc; i += 2) {
        const std::string a = argv[i];
        if (a == "--resolution") {
            resolution = std::atoi(argv[i + 1]);
        } else if (a == "--rounds") {
            rounds = std::atoi(argv[i + 1]);
        } else if (a == "--folder") {
            folder = argv[i + 1];
        }
    }
    std::filesystem::create_directories(folder);
    writeExample(folder);
    const std::string out = folder + "/map.dtex";
    struct Named
    {
        const char* name;
        std::string path;
    };
    const std::vector<Named> scenes = {
        {"example", folder + "/scene.json"},
        {"surfaces and hair", filteredScene(folder, "surfaces", [](const std::string& t) { return t != "vdb"; })},
        {"smoke alone", filteredScene(folder, "smoke", [](const std::string& t) { return t == "vdb"; })},
    };
    const unsigned hardware = std::max(1u, std::thread::hardware_concurrency());
    std::printf("bake vs its trace-only floor, %d x %d, %d rounds (medians), %u threads\n", resolution, resolution,
                rounds, hardware);
    std::printf("%-18s %-22s %9s %9s %7s\n", "scene", "settings", "bake s", "floor s", "ratio");
    for (const Named& n : scenes) {
        const Scene scene = loadScene(n.path);
        BakeSettings base = scene.settings;
        base.width = base.height = resolution;
        struct Variant
        {
            const char* name;
            PixelFilter filter;
        };
        for (const Variant& v : {Variant{"gaussian 2 (default)", PixelFilter(FilterType::Gaussian, 2.0)},
                                 Variant{"box 1", PixelFilter(FilterType::Box, 1.0)}}) {
            BakeSettings s = base;
            s.filter = v.filter;
            BakeSettings floor = s;
            floor.traceOnly = true;
            std::vector<double> full, trace;
            for (int r = 0; r < rounds; ++r) {
                full.push_back(secondsOf(scene, s, out));
                trace.push_back(secondsOf(scene, floor, out));
            }
            std::printf("%-18s %-22s %9.3f %9.3f %7.2f\n", n.name, v.name, median(full), median(trace),
                        median(full) / median(trace));
        }
    }
    // The Gaussian's cost over the box, and the thread speedup, on the example.
    const Scene example = loadScene(scenes[0].path);
    BakeSettings s = example.settings;
    s.width = s.height = resolution;
    BakeSettings box = s;
    box.filter = PixelFilter(FilterType::Box, 1.0);
    BakeSettings one = s;
    one.threads = 1;
    std::vector<double> gauss, boxed, single;
    for (int r = 0; r < rounds; ++r) {
        gauss.push_back(secondsOf(example, s, out));
        boxed.push_back(secondsOf(example, box, out));
        single.push_back(secondsOf(example, one, out));
    }
    std::printf("example: gaussian 2 / box 1 = %.2f (%.3f s / %.3f s)\n", median(gauss) / median(boxed), median(gauss),
                median(boxed));
    std::printf("example: 1 thread / %u threads = %.2f (%.3f s / %.3f s)\n", hardware, median(single) / median(gauss),
                median(single), median(gauss));
    return 0;
}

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

#include <sys/resource.h>

using namespace dsm;

namespace {

double median(std::vector<double> v)
{
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

// The process's CPU seconds so far, all threads (user and system).
double cpuSeconds()
{
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

struct Timing
{
    double wall, cpu;
};

Timing timeOf(const Scene& scene, BakeSettings settings, const std::string& out)
{
    const double c0 = cpuSeconds();
    const auto t0 = std::chrono::steady_clock::now();
    bake(scene.bakeScene(), settings, out);
    return {std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), cpuSeconds() - c0};
}

// Paired rounds of two measurements: the medians of each and of the per-round ratios, which
// a noisy neighbour slowing one whole round does not move.
struct Paired
{
    std::vector<double> a, b, ratio;
    void add(double x, double y)
    {
        a.push_back(x);
        b.push_back(y);
        ratio.push_back(x / y);
    }
};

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
    std::printf("CPU seconds (all threads) of the bake and of its floor; ratio: median of the rounds' ratios;\n"
                "wall: the same ratio in wall-clock time\n");
    std::printf("%-18s %-22s %9s %9s %7s %7s\n", "scene", "settings", "bake s", "floor s", "ratio", "wall");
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
            Paired cpu, wall;
            for (int r = 0; r < rounds; ++r) {
                const Timing full = timeOf(scene, s, out), trace = timeOf(scene, floor, out);
                cpu.add(full.cpu, trace.cpu);
                wall.add(full.wall, trace.wall);
            }
            std::printf("%-18s %-22s %9.3f %9.3f %7.2f %7.2f\n", n.name, v.name, median(cpu.a), median(cpu.b),
                        median(cpu.ratio), median(wall.ratio));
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
    Paired filterCpu, threadsWall;
    for (int r = 0; r < rounds; ++r) {
        const Timing gauss = timeOf(example, s, out), boxed = timeOf(example, box, out),
                     single = timeOf(example, one, out);
        filterCpu.add(gauss.cpu, boxed.cpu);
        threadsWall.add(single.wall, gauss.wall);
    }
    std::printf("example: gaussian 2 / box 1 = %.2f in CPU time (%.3f s / %.3f s)\n", median(filterCpu.ratio),
                median(filterCpu.a), median(filterCpu.b));
    std::printf("example: 1 thread / %u threads = %.2f in wall-clock time (%.3f s / %.3f s)\n", hardware,
                median(threadsWall.ratio), median(threadsWall.a), median(threadsWall.b));
    return 0;
}

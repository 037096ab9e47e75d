// The whole bake against its floor: in one process, on the same scene and rays, (a) the full
// bake (trace, merge, compress, write) and (b) BakeSettings::traceOnly (the same Embree
// packets and OpenVDB marches, results discarded). Alternating rounds, medians, ratios; then
// the cost of the default Gaussian width 2 against a width-1 box, and 2 threads against 1.
//
//   build/bench/dsm_bench_bake [--resolution N] [--rounds R] [--folder DIR] [--scene NAME]
//   build/bench/dsm_bench_bake --memory [--folder DIR]
//
// Scenes: the built-in example (`dsm example`: procedural smoke, furball hair, ground, ball),
// its hair and surfaces alone, and its smoke alone.
//
// --memory instead bakes in child processes and prints each one's peak resident memory: the
// example at 1024^2 and 4096^2 (one sample per pixel, so the large map takes a minute; the
// buckets stream, so the two should differ little), and a generated scene of 100k random
// semi-transparent triangles (an ASCII PLY, as a user would bring) at 1x1 (loading and the
// BVH alone) and 1024^2 with 4x4 samples, beside a one-quad scene (the process's own floor:
// the libraries).

#include "scene/Example.h"
#include "scene/SceneFile.h"
#include "bake/Bake.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <random>
#include <utility>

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
#include <sys/wait.h>
#include <unistd.h>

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

// Peak resident memory (MiB) and seconds of `dsm bake` (the real command line, in its own
// process) of @a scenePath at w x h with n x n samples (n = 0: the scene's own).
std::pair<double, double> peakOfBake(const std::string& scenePath, int w, int h, int n, const std::string& out)
{
    const std::string ws = std::to_string(w), hs = std::to_string(h), ns = std::to_string(n);
    std::vector<const char*> args = {DSM_BINARY, "bake", scenePath.c_str(), "-o", out.c_str(), "--resolution",
                                     ws.c_str(), hs.c_str(), "-q"};
    if (n > 0) {
        args.push_back("--samples");
        args.push_back(ns.c_str());
    }
    args.push_back(nullptr);
    const auto t0 = std::chrono::steady_clock::now();
    const pid_t pid = fork();
    if (pid == 0) {
        execv(DSM_BINARY, const_cast<char* const*>(args.data()));
        _exit(127);
    }
    int status = 0;
    rusage u{};
    wait4(pid, &status, 0, &u);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
        std::fprintf(stderr, "%s bake %s failed\n", DSM_BINARY, scenePath.c_str());
        std::exit(1);
    }
    return {double(u.ru_maxrss) / 1024.0, seconds};
}

// 100k triangles of about 0.2 units, centres uniform in x, z in [-5.5, 5.5], y in [0, 8],
// opacity uniform in [0.2, 0.6] as vertex alpha, under an orthographic light down -y over
// 12 x 12 units; 1024^2, 4x4 samples, box filter width 1, epsilon 0.1.
std::string writeTriangleScene(const std::string& folder)
{
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> across(-5.5, 5.5), up(0.0, 8.0), jitter(-0.1, 0.1), opacity(0.2, 0.6);
    const int n = 100000;
    std::ofstream ply(folder + "/triangles.ply");
    ply << "ply\nformat ascii 1.0\nelement vertex " << 3 * n
        << "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\n"
           "property uchar blue\nproperty uchar alpha\nelement face "
        << n << "\nproperty list uchar int vertex_indices\nend_header\n";
    char line[128];
    for (int i = 0; i < n; ++i) {
        const double x = across(rng), y = up(rng), z = across(rng);
        const int alpha = static_cast<int>(std::lround(opacity(rng) * 255.0));
        for (int k = 0; k < 3; ++k) {
            std::snprintf(line, sizeof line, "%.5f %.5f %.5f 255 255 255 %d\n", x + jitter(rng), y + jitter(rng),
                          z + jitter(rng), alpha);
            ply << line;
        }
    }
    for (int i = 0; i < n; ++i) {
        ply << "3 " << 3 * i << ' ' << 3 * i + 1 << ' ' << 3 * i + 2 << '\n';
    }
    const std::string light = R"("light": {"type": "directional", "from": [0, 20, 0], "to": [0, 0, 0], "up": [0, 0, 1], "size": [12, 12]})";
    const std::string map = R"("map": {"resolution": [1024, 1024], "samples": 4, "filter": {"type": "box", "width": 1}, "epsilon": 0.1})";
    std::ofstream(folder + "/triangles.json")
        << "{" << light << ",\n " << map << ",\n \"objects\": [{\"type\": \"mesh\", \"file\": \"triangles.ply\"}]}\n";
    std::ofstream(folder + "/quad.json")
        << "{" << light << ",\n " << map
        << ",\n \"objects\": [{\"type\": \"quad\", \"center\": [0, 3, 0], \"size\": [8, 8], \"opacity\": 0.5}]}\n";
    return folder + "/triangles.json";
}

int memoryReport(const std::string& folder)
{
    writeExample(folder);
    const std::string example = folder + "/scene.json", out = folder + "/memory.dtex";
    std::printf("peak resident memory of a bake, each in its own process (MiB, seconds)\n");
    const auto small = peakOfBake(example, 1024, 1024, 1, out);
    const auto large = peakOfBake(example, 4096, 4096, 1, out);
    std::printf("example 1024^2, 1 sample      %8.1f MiB %7.2f s\n", small.first, small.second);
    std::printf("example 4096^2, 1 sample      %8.1f MiB %7.2f s\n", large.first, large.second);
    std::printf("example: 4096^2 / 1024^2 peak = %.2f\n", large.first / small.first);
    const std::string triangles = writeTriangleScene(folder);
    const auto floor = peakOfBake(folder + "/quad.json", 1, 1, 0, out);
    const auto loaded = peakOfBake(triangles, 1, 1, 0, out);
    const auto baked = peakOfBake(triangles, 1024, 1024, 0, out);
    std::printf("one quad, 1x1 (the floor)     %8.1f MiB %7.2f s\n", floor.first, floor.second);
    std::printf("100k triangles, 1x1 (load)    %8.1f MiB %7.2f s\n", loaded.first, loaded.second);
    std::printf("100k triangles, 1024^2, 4x4   %8.1f MiB %7.2f s\n", baked.first, baked.second);
    std::printf("100k triangles: bake peak - load peak = %.1f MiB; load peak - floor = %.1f MiB\n",
                baked.first - loaded.first, loaded.first - floor.first);
    return 0;
}

} // namespace

int main(int argc, char** argv)
{
    int resolution = 256, rounds = 3;
    bool memory = false;
    std::string folder = (std::filesystem::temp_directory_path() / "dsm_bench_bake").string();
    std::string only; // --scene: the scenes whose name contains it, and no filter or thread comparison
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--memory") {
            memory = true;
        } else if (i + 1 < argc && a == "--resolution") {
            resolution = std::atoi(argv[++i]);
        } else if (i + 1 < argc && a == "--rounds") {
            rounds = std::atoi(argv[++i]);
        } else if (i + 1 < argc && a == "--folder") {
            folder = argv[++i];
        } else if (i + 1 < argc && a == "--scene") {
            only = argv[++i];
        }
    }
    std::filesystem::create_directories(folder);
    if (memory) {
        return memoryReport(folder);
    }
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
        if (std::string(n.name).find(only) == std::string::npos) {
            continue;
        }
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
    if (!only.empty()) {
        return 0;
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

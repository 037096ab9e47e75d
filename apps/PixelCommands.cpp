// dsm dump and dsm plot: one pixel's nodes, printed or drawn (like RenderMan's dsview), given
// by --pixel I J or by the world point --world X Y Z that falls in it.

#include "apps/Command.h"
#include "apps/Console.h"
#include "core/Strings.h"
#include "io/DeepShadowMap.h"
#include "pipeline/OutputPath.h"
#include "tune/PlotScripts.h"

#include <nlohmann/json.hpp>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>

namespace dsm::cli {

namespace {

using nlohmann::json;

struct PixelArgs
{
    std::string map, image, output;
    std::vector<int> pixel;
    std::vector<double> world;
    bool json = false;
};

// The pixel --pixel I J names, or the one world point --world X Y Z falls in (with its
// raster position and depth in @a at); for dump and plot.
std::array<int, 2> choosePixel(const DeepShadowMap& map, const char* command, const std::vector<int>& pixel,
                               const std::vector<double>& world, RasterPoint& at)
{
    if (pixel.empty() == world.empty()) {
        DSM_USAGE(command << " needs --pixel I J or --world X Y Z (one of them)");
    }
    std::array<int, 2> ij{};
    if (!world.empty()) {
        if (!std::isfinite(world[0] + world[1] + world[2])) {
            DSM_USAGE("--world is " << world[0] << " " << world[1] << " " << world[2]
                                    << "; expected three finite numbers");
        }
        at = map.worldToRaster(Vec3(world[0], world[1], world[2]));
        if (!at.valid || !(at.x >= 0 && at.y >= 0 && at.x < map.width() && at.y < map.height())) {
            DSM_THROW(ValueError, "the point (" << world[0] << ", " << world[1] << ", " << world[2]
                                                << ") is outside the " << map.width() << " x " << map.height()
                                                << " map (raster " << at.x << ", " << at.y << ")");
        }
        ij = {static_cast<int>(std::floor(at.x)), static_cast<int>(std::floor(at.y))};
    } else {
        ij = {pixel[0], pixel[1]};
    }
    if (ij[0] < 0 || ij[1] < 0 || ij[0] >= map.width() || ij[1] >= map.height()) {
        DSM_THROW(ValueError, "pixel (" << ij[0] << ", " << ij[1] << ") is outside the " << map.width() << " x "
                                        << map.height() << " map");
    }
    return ij;
}

// dsm plot: the pixel's V(z) drawn by scripts/plot_vz.py (tune/PlotScripts.h).
int runPlot(const std::string& path, const std::string& image, const std::vector<int>& pixel,
            const std::vector<double>& world, const std::string& output)
{
    checkOutputPath(output, {".png", ".pdf", ".svg"}, "plots");
    const DeepShadowMap map(path, imageOptions(image));
    RasterPoint at;
    const std::array<int, 2> ij = choosePixel(map, "plot", pixel, world, at);
    const std::size_t nodes = map.pixelFunction(ij[0], ij[1]).size();
    drawPixelPlot(map, std::filesystem::path(path).filename().string(), ij[0], ij[1],
                  world.empty() ? std::nullopt : std::optional<double>(at.depth), output);
    std::printf("plotted %s: pixel (%d, %d), %zu node%s\n", output.c_str(), ij[0], ij[1], nodes,
                nodes == 1 ? "" : "s");
    return 0;
}

int runDump(const std::string& path, const std::string& image, const std::vector<int>& pixel,
            const std::vector<double>& world, bool asJson)
{
    const DeepShadowMap map(path, imageOptions(image));
    RasterPoint at;
    const std::array<int, 2> ij = choosePixel(map, "dump", pixel, world, at);
    const int i = ij[0], j = ij[1];
    const VisibilityFunction f = map.pixelFunction(i, j);
    if (asJson) {
        json nodes = json::array();
        for (std::size_t k = 0; k < f.size(); ++k) {
            json v = json::array();
            for (int c = 0; c < f.channels(); ++c) {
                v.push_back(f.value(k, c));
            }
            nodes.push_back({{"z", f.depth(k)}, {"v", v}});
        }
        json j2 = {{"pixel", {i, j}}, {"channels", f.channels()}, {"nodes", nodes}};
        if (!world.empty()) {
            j2["point"] = {{"world", world}, {"raster", {at.x, at.y}}, {"depth", at.depth}};
        }
        std::cout << j2.dump(2) << "\n";
        return 0;
    }
    if (!world.empty()) {
        std::printf("point (%g, %g, %g): raster (%.6g, %.6g), depth %.9g\n", world[0], world[1], world[2], at.x, at.y,
                    at.depth);
    }
    std::printf("pixel (%d, %d): %zu node%s%s\n", i, j, f.size(), f.size() == 1 ? "" : "s",
                f.empty() ? " (fully lit)" : "");
    for (std::size_t k = 0; k < f.size(); ++k) {
        std::printf("  z %.9g:", double(f.depth(k)));
        for (int c = 0; c < f.channels(); ++c) {
            std::printf(" %.9g", double(f.value(k, c)));
        }
        std::printf("\n");
    }
    return 0;
}

} // namespace

Command addDumpCommand(CLI::App& app)
{
    auto a = std::make_shared<PixelArgs>();
    CLI::App* cmd = app.add_subcommand("dump", "Print one pixel's nodes");
    cmd->add_option("map", a->map, "a .dtex map")->required();
    auto* pixel = cmd->add_option("--pixel", a->pixel, "I J: the pixel")->expected(2);
    cmd->add_option("--world", a->world, "X Y Z: the pixel this world point falls in")->expected(3)->excludes(pixel);
    cmd->add_flag("--json", a->json, "print JSON");
    addImageOption(cmd, a->image);
    return {cmd, [a] { return runDump(a->map, a->image, a->pixel, a->world, a->json); }};
}

Command addPlotCommand(CLI::App& app)
{
    auto a = std::make_shared<PixelArgs>();
    CLI::App* cmd = app.add_subcommand("plot", "Draw one pixel's V(z), like RenderMan's dsview (matplotlib)");
    cmd->add_option("map", a->map, "a .dtex map")->required();
    auto* pixel = cmd->add_option("--pixel", a->pixel, "I J: the pixel")->expected(2);
    cmd->add_option("--world", a->world, "X Y Z: the pixel this world point falls in (marked at its depth)")
        ->expected(3)
        ->excludes(pixel);
    cmd->add_option("-o,--output", a->output, "picture to write (.png, .pdf or .svg)")->required();
    addImageOption(cmd, a->image);
    return {cmd, [a] { return runPlot(a->map, a->image, a->pixel, a->world, a->output); }};
}

} // namespace dsm::cli

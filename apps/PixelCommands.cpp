// dsm dump and dsm plot: one pixel's nodes, printed or drawn (like RenderMan's dsview), given
// by --pixel I J or by the world point --world X Y Z that falls in it.

#include "apps/Command.h"
#include "apps/Console.h"
#include "core/LightProjection.h"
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

// A pixel and the image it is in: a point light's cube map's face for a world point.
struct ChosenPixel
{
    const DeepShadowMap* image = nullptr;
    int i = 0, j = 0;
    RasterPoint at; ///< a world point's raster position and depth (in its face)
};

// The pixel --pixel I J names, or the one world point --world X Y Z falls in (in the face
// its lookup reads, for a point light's map); for dump and plot.
ChosenPixel choosePixel(const DeepShadowMap& map, const std::string& path, const char* command,
                        const std::vector<int>& pixel, const std::vector<double>& world)
{
    if (pixel.empty() == world.empty()) {
        DSM_USAGE(command << " needs --pixel I J or --world X Y Z (one of them)");
    }
    ChosenPixel c;
    c.image = &map;
    if (!world.empty()) {
        if (!std::isfinite(world[0] + world[1] + world[2])) {
            DSM_USAGE("--world is " << world[0] << " " << world[1] << " " << world[2]
                                    << "; expected three finite numbers");
        }
        c.at = map.worldToRaster(Vec3(world[0], world[1], world[2]));
        c.image = &map.cubeFace(c.at.face);
        const DeepShadowMap& image = *c.image;
        if (!c.at.valid || !(c.at.x >= 0 && c.at.y >= 0 && c.at.x < image.width() && c.at.y < image.height())) {
            DSM_THROW(ValueError, "the point (" << world[0] << ", " << world[1] << ", " << world[2]
                                                << ") is outside the " << image.width() << " x " << image.height()
                                                << " map (raster " << c.at.x << ", " << c.at.y << ")");
        }
        c.i = static_cast<int>(std::floor(c.at.x));
        c.j = static_cast<int>(std::floor(c.at.y));
    } else {
        if (map.isCubeMap()) {
            DSM_USAGE(path << " is a point light's six cube faces: name the face of --pixel with --image (+x, -x, "
                              "+y, -y, +z or -z), or give --world X Y Z");
        }
        c.i = pixel[0];
        c.j = pixel[1];
    }
    if (c.i < 0 || c.j < 0 || c.i >= map.width() || c.j >= map.height()) {
        DSM_THROW(ValueError, "pixel (" << c.i << ", " << c.j << ") is outside the " << map.width() << " x "
                                        << map.height() << " map");
    }
    return c;
}

// dsm plot: the pixel's V(z) drawn by scripts/plot_vz.py (tune/PlotScripts.h).
int runPlot(const std::string& path, const std::string& image, const std::vector<int>& pixel,
            const std::vector<double>& world, const std::string& output)
{
    checkOutputPath(output, {".png", ".pdf", ".svg"}, "plots");
    const DeepShadowMap map(path, imageOptions(image));
    const ChosenPixel c = choosePixel(map, path, "plot", pixel, world);
    const std::size_t nodes = c.image->pixelFunction(c.i, c.j).size();
    std::string name = std::filesystem::path(path).filename().string();
    if (map.isCubeMap()) {
        name += std::string(" face ") + cubeFaceName(c.at.face);
    }
    drawPixelPlot(*c.image, name, c.i, c.j, world.empty() ? std::nullopt : std::optional<double>(c.at.depth),
                  output);
    const std::array<int, 2> ij{c.i, c.j};
    std::printf("plotted %s: pixel (%d, %d), %zu node%s\n", output.c_str(), ij[0], ij[1], nodes,
                nodes == 1 ? "" : "s");
    return 0;
}

int runDump(const std::string& path, const std::string& image, const std::vector<int>& pixel,
            const std::vector<double>& world, bool asJson)
{
    const DeepShadowMap map(path, imageOptions(image));
    const ChosenPixel chosen = choosePixel(map, path, "dump", pixel, world);
    const RasterPoint& at = chosen.at;
    const int i = chosen.i, j = chosen.j;
    const VisibilityFunction f = chosen.image->pixelFunction(i, j);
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
            if (map.isCubeMap()) {
                j2["point"]["face"] = cubeFaceName(at.face); // the raster is this face's
            }
        }
        std::cout << j2.dump(2) << "\n";
        return 0;
    }
    if (!world.empty()) {
        const std::string face = map.isCubeMap() ? std::string("face ") + cubeFaceName(at.face) + ", " : "";
        std::printf("point (%g, %g, %g): %sraster (%.6g, %.6g), depth %.9g\n", world[0], world[1], world[2],
                    face.c_str(), at.x, at.y, at.depth);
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

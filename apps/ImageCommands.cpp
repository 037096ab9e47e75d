// dsm slice and dsm export: a map as pictures other tools read (a depth slice as PNG or EXR,
// the whole map as a deep scanline OpenEXR).

#include "apps/Command.h"
#include "apps/Console.h"
#include "io/DeepShadowMap.h"
#include "pipeline/OutputPath.h"
#include "render/MapExport.h"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <iostream>
#include <memory>

namespace dsm::cli {

namespace {

// A whole-map picture of a point light's map would be of face +x alone: refused, naming the way.
void refuseCubeMap(const DeepShadowMap& map, const std::string& path, const char* what)
{
    if (map.isCubeMap()) {
        DSM_USAGE(path << " is a point light's six cube faces: " << what
                       << " one face with --image (+x, -x, +y, -y, +z or -z)");
    }
}

} // namespace

Command addSliceCommand(CLI::App& app)
{
    struct Args
    {
        std::string map, image, output;
        double depth = 0;
        int bits = 8;
    };
    auto a = std::make_shared<Args>();
    CLI::App* cmd = app.add_subcommand("slice", "A picture of V at one depth");
    cmd->add_option("map", a->map, "a .dtex map")->required();
    cmd->add_option("--depth", a->depth, "light-space depth")->required()->check(finiteRange(-1e30, 1e30));
    cmd->add_option("-o,--output", a->output, "picture to write: .png (linear V) or .exr (float V)")->required();
    cmd->add_option("--bits", a->bits, "bits per channel of a PNG: 8 or 16")
        ->capture_default_str()
        ->check(CLI::IsMember({8, 16}));
    addImageOption(cmd, a->image);
    return {cmd, [a] {
                checkOutputPath(a->output, {".png", ".exr"}, "slices");
                const DeepShadowMap map(a->map, imageOptions(a->image));
                refuseCubeMap(map, a->map, "slice");
                writeSlice(map, a->depth, a->output, a->bits);
                return 0;
            }};
}

Command addExportCommand(CLI::App& app)
{
    struct Args
    {
        std::string map, image, output;
        bool json = false;
    };
    auto a = std::make_shared<Args>();
    CLI::App* cmd = app.add_subcommand("export", "Write a map as a deep scanline OpenEXR");
    cmd->add_option("map", a->map, "a .dtex map")->required();
    cmd->add_option("-o,--output", a->output, "deep EXR to write")->required();
    cmd->add_flag("--json", a->json, "print the summary as one JSON object");
    addImageOption(cmd, a->image);
    return {cmd, [a] {
                checkOutputPath(a->output, {".exr"}, "deep images");
                const DeepShadowMap map(a->map, imageOptions(a->image));
                refuseCubeMap(map, a->map, "export");
                const DeepExrStats stats = exportDeepExr(map, a->output);
                if (a->json) {
                    const std::uint64_t pixels = std::uint64_t(map.width()) * std::uint64_t(map.height());
                    std::cout << nlohmann::json{{"output", a->output},
                                                {"samples", stats.samples},
                                                {"pixels_with_samples", stats.pixels},
                                                {"pixels_without_samples", pixels - stats.pixels}}
                                     .dump()
                              << "\n";
                } else {
                    std::printf("exported %s: %llu deep samples in %llu pixels\n", a->output.c_str(),
                                static_cast<unsigned long long>(stats.samples),
                                static_cast<unsigned long long>(stats.pixels));
                }
                return 0;
            }};
}

} // namespace dsm::cli

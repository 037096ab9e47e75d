// dsm mipmap, pack, merge and stitch: maps made from other maps (prefiltered levels, image
// sets, products of maps of one light, region bakes assembled).

#include "apps/Command.h"
#include "apps/Console.h"
#include "io/DtexImageSet.h"
#include "io/MapMerge.h"
#include "io/MapStitch.h"
#include "io/MipMap.h"
#include "pipeline/OutputPath.h"

#include <nlohmann/json.hpp>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <memory>

namespace dsm::cli {

namespace {

using nlohmann::json;

int runStitch(const std::vector<std::string>& parts, const std::string& output, int threads, bool quiet, bool asJson,
              bool removeParts)
{
    checkOutputPath(output, {".dtex"}, "maps");
    MapStitchOptions options;
    options.threads = threads;
    options.cancel = interruptFlag();
    options.removeParts = removeParts;
    const MapStitchSummary s = stitchMaps(parts, output, options);
    for (const std::string& w : s.warnings) {
        warn(w);
    }
    if (asJson) {
        std::cout << json{{"output", output},
                          {"parts", parts},
                          {"resolution", {s.width, s.height}},
                          {"channels", s.channels},
                          {"tiles_copied", s.tilesCopied},
                          {"tiles_encoded", s.tilesEncoded},
                          {"nodes", s.nodes},
                          {"mipmapped", s.mipmapped},
                          {"file_bytes", s.fileBytes},
                          {"seconds", s.seconds}}
                         .dump()
                  << "\n";
    } else if (!quiet) {
        std::printf("stitched %zu parts into %s: %d x %d, %d %s%s\n", s.parts, output.c_str(), s.width, s.height,
                    s.channels, s.channels == 1 ? "channel" : "channels", s.mipmapped ? ", with mip levels" : "");
        std::printf("tiles %llu copied whole, %llu shared by parts and encoded again; nodes %llu; file %llu bytes, "
                    "%.2f s\n",
                    static_cast<unsigned long long>(s.tilesCopied), static_cast<unsigned long long>(s.tilesEncoded),
                    static_cast<unsigned long long>(s.nodes), static_cast<unsigned long long>(s.fileBytes), s.seconds);
    }
    return 0;
}

struct MergeArgs
{
    std::vector<std::string> inputs;
    std::string output;
    float epsilon = -1.0f;
    int threads = 0;
    std::string compression = "zstd";
    std::string image; ///< of an input that is an image set
    bool quiet = false;
    bool asJson = false;
};

int runMerge(const MergeArgs& a)
{
    checkOutputPath(a.output, {".dtex"}, "maps");
    MapMergeOptions options;
    options.epsilon = a.epsilon;
    options.threads = a.threads;
    options.compression = a.compression == "none"   ? TileCompression::None
                          : a.compression == "zlib" ? TileCompression::Zlib
                                                    : TileCompression::Zstd;
    options.cancel = interruptFlag();
    options.image = a.image;
    const MapMergeSummary s = mergeMaps(a.inputs, a.output, options);
    for (const std::string& w : s.warnings) {
        warn(w);
    }
    if (a.asJson) {
        std::cout << json{{"output", a.output},
                          {"inputs", a.inputs},
                          {"resolution", {s.width, s.height}},
                          {"channels", s.channels},
                          {"interpretation", toString(s.interpretation)},
                          {"epsilon", s.epsilon},
                          {"error_bound", s.errorBound},
                          {"max_error", s.maxError},
                          {"input_nodes", s.inputNodes},
                          {"product_nodes", s.productNodes},
                          {"nodes", s.nodes},
                          {"file_bytes", s.fileBytes},
                          {"seconds", s.seconds},
                          {"warnings", s.warnings},
                          {"mipmap_levels", s.mipLevels > 0 ? json(s.mipLevels) : json(nullptr)}}
                         .dump()
                  << "\n";
    } else if (!a.quiet) {
        std::printf("merged %zu maps into %s: %d x %d, %d %s, %s\n", a.inputs.size(), a.output.c_str(), s.width,
                    s.height, s.channels, s.channels == 1 ? "channel" : "channels", toString(s.interpretation));
        std::printf("nodes %llu in the inputs, %llu in their products, %llu after compression within %g "
                    "(largest error %.3g)\n",
                    static_cast<unsigned long long>(s.inputNodes), static_cast<unsigned long long>(s.productNodes),
                    static_cast<unsigned long long>(s.nodes), s.epsilon, s.maxError);
        std::printf("within %g of the product of the inputs' exact visibilities (its epsilon plus theirs)\n",
                    s.errorBound);
        if (s.mipLevels > 0) {
            std::printf("mip-mapped: %d levels built again, as an input had them\n", s.mipLevels);
        }
        std::printf("file %llu bytes, %.2f s\n", static_cast<unsigned long long>(s.fileBytes), s.seconds);
    }
    return 0;
}

} // namespace

Command addMipmapCommand(CLI::App& app)
{
    struct Args
    {
        std::string input, output;
        MipMapOptions options;
    };
    auto a = std::make_shared<Args>();
    CLI::App* cmd = app.add_subcommand("mipmap", "Add prefiltered levels to a map, for lookups with a footprint");
    cmd->add_option("map", a->input, "a .dtex map")->required();
    cmd->add_option("-o,--output", a->output, "mip-mapped map to write (.dtex, an image set)")->required();
    cmd->add_option("--epsilon", a->options.epsilon, "compression tolerance of the levels (default: the map's)")
        ->check(finiteRange(0.0, 1.0));
    cmd->add_option("--threads", a->options.threads, "threads (0: all)")->check(CLI::Range(0, 1024));
    return {cmd,
            [a] {
                checkOutputPath(a->output, {".dtex"}, "maps");
                a->options.cancel = interruptFlag();
                const MipMapSummary m = writeMipMap(a->input, a->output, a->options);
                std::printf("wrote %s: %zu levels (", a->output.c_str(), m.sizes.size());
                for (std::size_t l = 0; l < m.sizes.size(); ++l) {
                    std::printf("%s%d x %d", l ? ", " : "", m.sizes[l].first, m.sizes[l].second);
                }
                std::printf("), %llu nodes above level 0, largest error %.3g, %llu bytes, %.2f s\n",
                            static_cast<unsigned long long>(m.nodes), m.maxError,
                            static_cast<unsigned long long>(m.fileBytes), m.seconds);
                return 0;
            },
            true};
}

Command addPackCommand(CLI::App& app)
{
    struct Args
    {
        std::vector<std::string> inputs, names;
        std::string output;
    };
    auto a = std::make_shared<Args>();
    CLI::App* cmd = app.add_subcommand("pack", "Put several maps into one file, an image set (DTEX 1.1)");
    cmd->add_option("maps", a->inputs, "the .dtex maps, one image each")->required()->expected(1, 4096);
    cmd->add_option("-o,--output", a->output, "image set to write (.dtex)")->required();
    cmd->add_option("--names", a->names, "one name per map (default: the file names without .dtex)");
    return {cmd, [a] {
                checkOutputPath(a->output, {".dtex"}, "maps");
                if (!a->names.empty() && a->names.size() != a->inputs.size()) {
                    DSM_USAGE("--names gives " << a->names.size() << " names for " << a->inputs.size() << " maps");
                }
                std::vector<std::pair<std::string, std::string>> images;
                for (std::size_t k = 0; k < a->inputs.size(); ++k) {
                    images.emplace_back(a->names.empty() ? std::filesystem::path(a->inputs[k]).stem().string()
                                                         : a->names[k],
                                        a->inputs[k]);
                }
                writeDtexImageSet(a->output, images);
                std::printf("wrote %s: %zu images\n", a->output.c_str(), images.size());
                return 0;
            }};
}

Command addMergeCommand(CLI::App& app)
{
    auto a = std::make_shared<MergeArgs>();
    CLI::App* cmd =
        app.add_subcommand("merge", "Multiply maps of one light baked separately into one map (like dsmmerge)");
    cmd->add_option("maps", a->inputs, "two or more .dtex maps of the same light and resolution")
        ->required()
        ->expected(2, 1 << 16);
    cmd->add_option("-o,--output", a->output, "merged map to write (.dtex)")->required();
    cmd->add_option("--epsilon", a->epsilon,
                    "compression tolerance of the merged map (default: the largest of the inputs')")
        ->check(finiteRange(0.0, 1.0));
    cmd->add_option("--threads", a->threads, "threads (0: all)")->check(CLI::Range(0, 1024));
    cmd->add_option("--compression", a->compression, "tile compression: zstd, zlib or none")
        ->capture_default_str()
        ->check(CLI::IsMember({"zstd", "zlib", "none"}));
    cmd->add_flag("-q,--quiet", a->quiet, "print nothing but errors and warnings");
    cmd->add_flag("--json", a->asJson, "print the summary as one JSON object");
    cmd->add_option("--image", a->image,
                    "which image of an input that is an image set (dsm pack): its name or index");
    return {cmd, [a] { return runMerge(*a); }, true};
}

Command addStitchCommand(CLI::App& app)
{
    struct Args
    {
        std::vector<std::string> parts;
        std::string output;
        int threads = 0;
        bool quiet = false, json = false, removeParts = false;
    };
    auto a = std::make_shared<Args>();
    CLI::App* cmd = app.add_subcommand(
        "stitch", "Assemble region bakes (dsm bake --region) into the whole map, byte for byte one bake's");
    cmd->add_option("parts", a->parts, "the parts' .dtex files, in any order")->required()->expected(1, 1 << 20);
    cmd->add_option("-o,--output", a->output, "the map to write (.dtex)")->required();
    cmd->add_option("--threads", a->threads, "threads for mip levels (0: all)")->check(CLI::Range(0, 1024));
    cmd->add_flag("-q,--quiet", a->quiet, "print nothing but errors and warnings");
    cmd->add_flag("--json", a->json, "print the summary as one JSON object");
    cmd->add_flag("--remove-parts", a->removeParts, "remove the parts once the map is written");
    return {cmd, [a] { return runStitch(a->parts, a->output, a->threads, a->quiet, a->json, a->removeParts); },
            true};
}

} // namespace dsm::cli

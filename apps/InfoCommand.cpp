// dsm info: what a map is (header, light, tiles and their compression, nodes per pixel, empty
// and fully lit pixels, the stored depth range, the lookup defaults, size, bake settings).

#include "apps/Command.h"
#include "apps/Console.h"
#include "core/Strings.h"
#include "io/DeepShadowMap.h"
#include "io/DtexImageSet.h"
#include "io/MapStatistics.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <map>
#include <memory>

namespace dsm::cli {

namespace {

using nlohmann::json;

json headerJson(const DeepShadowMap& map)
{
    const DtexHeader& h = map.header();
    json j;
    j["file"] = map.path();
    j["version"] = std::to_string(h.versionMajor) + "." + std::to_string(h.versionMinor);
    j["resolution"] = {h.width, h.height};
    j["tile_size"] = {h.tileWidth, h.tileHeight};
    j["tiles"] = h.tileCount;
    j["channels"] = h.channels;
    j["encoding"] = h.valueEncoding == ValueEncoding::Float16 ? "float16" : "float32";
    j["interpretation"] = toString(h.interpretation);
    j["epsilon"] = shortestDecimal(h.epsilon);
    j["file_size"] = h.fileSize;
    j["data_size"] = h.dataSize;
    json m = json::array();
    for (int r = 0; r < 4; ++r) {
        m.push_back({h.worldToLight.m[r][0], h.worldToLight.m[r][1], h.worldToLight.m[r][2], h.worldToLight.m[r][3]});
    }
    j["world_to_light"] = m;
    m = json::array();
    for (int r = 0; r < 4; ++r) {
        m.push_back(
            {h.lightToRaster.m[r][0], h.lightToRaster.m[r][1], h.lightToRaster.m[r][2], h.lightToRaster.m[r][3]});
    }
    j["light_to_raster"] = m;
    json meta = json::object();
    for (const auto& [k, v] : h.metadata) {
        meta[k] = v;
    }
    j["metadata"] = meta;
    return j;
}

int runInfo(const std::string& path, const std::string& image, bool asJson)
{
    const std::vector<DtexImageEntry> images = readDtexImages(path);
    const bool imageSet = !(images.size() == 1 && images[0].offset == 0 && images[0].name.empty());
    const DeepShadowMap map(path, imageOptions(image));
    map.validateAllTiles(); // info promises the whole file is sound
    const DtexHeader& h = map.header();
    const MapStatistics st = mapStatistics(map);
    const std::uint64_t emptyTiles = st.emptyTiles, nodes = st.nodes, emptyPixels = st.emptyPixels;
    const std::uint64_t litPixels = st.fullyLitPixels, maxNodes = st.maxNodes;
    const std::uint64_t decodedBytes = st.decodedBytes, storedBytes = st.storedBytes;
    const std::map<std::string, std::uint32_t>& compressions = st.tilesByCompression;
    const double minDepth = st.nearestDepth, maxDepth = st.farthestDepth;
    const double pixels = double(h.width) * h.height;
    const PixelFilter lookupFilter = map.recommendedLookupFilter();
    const bool anyNodes = st.anyNodes();
    const double biasNear = st.biasNearest, biasFar = st.biasFarthest;
    const std::string depthOrigin = h.metadataValue("depth_origin", "0");
    std::string compression;
    for (const auto& [name, count] : compressions) {
        compression += (compression.empty() ? "" : ", ") + name + " (" + std::to_string(count) + " tiles)";
    }
    if (compression.empty()) {
        compression = "no stored tiles";
    }
    if (asJson) {
        json j = headerJson(map);
        j["empty_tiles"] = emptyTiles;
        j["nodes"] = nodes;
        j["empty_pixels"] = emptyPixels;
        j["fully_lit_pixels"] = litPixels;
        j["nodes_per_pixel"] = {{"mean", double(nodes) / pixels}, {"max", maxNodes}};
        json codecs = json::object();
        for (const auto& [name, count] : compressions) {
            codecs[name] = count;
        }
        j["compression"] = {{"tiles", codecs}, {"stored_bytes", storedBytes}, {"decoded_bytes", decodedBytes}};
        j["depth_range"] = anyNodes ? json{minDepth, maxDepth} : json(nullptr);
        j["depth_origin"] = std::strtod(depthOrigin.c_str(), nullptr);
        j["lookup_defaults"] = {{"filter", lookupFilter.name()},
                                {"bias_45_degrees", anyNodes ? json{biasNear, biasFar} : json(nullptr)}};
        if (imageSet) {
            json list = json::array();
            for (const DtexImageEntry& e : images) {
                list.push_back({{"name", e.name}, {"offset", e.offset}, {"bytes", e.size}});
            }
            j["images"] = list;
            j["image"] = images[findDtexImage(images, image, path)].name;
        }
        std::cout << j.dump(2) << "\n";
        return 0;
    }
    if (imageSet) {
        std::printf("%s: an image set (DTEX 1.1) of %zu images:\n", path.c_str(), images.size());
        for (std::size_t k = 0; k < images.size(); ++k) {
            std::printf("  %zu '%s': %llu bytes at byte %llu\n", k, images[k].name.c_str(),
                        static_cast<unsigned long long>(images[k].size),
                        static_cast<unsigned long long>(images[k].offset));
        }
        std::printf("image %zu '%s' (--image picks another):\n", findDtexImage(images, image, path),
                    images[findDtexImage(images, image, path)].name.c_str());
    }
    std::printf("%s: DTEX %u.%u, %u x %u pixels, %u channel%s, %s values, %s interpretation, epsilon %g\n",
                path.c_str(), h.versionMajor, h.versionMinor, h.width, h.height, unsigned(h.channels),
                h.channels > 1 ? "s" : "", h.valueEncoding == ValueEncoding::Float16 ? "float16" : "float32",
                toString(h.interpretation), shortestDecimal(h.epsilon));
    std::printf("tiles: %u (%u x %u of %u x %u pixels), %llu empty; compression %s\n", h.tileCount, h.tilesX,
                h.tilesY, h.tileWidth, h.tileHeight, static_cast<unsigned long long>(emptyTiles), compression.c_str());
    std::printf("nodes: %llu, %.2f per pixel on average, %llu at most\n", static_cast<unsigned long long>(nodes),
                double(nodes) / pixels, static_cast<unsigned long long>(maxNodes));
    std::printf("pixels: %llu empty (no nodes), %llu fully lit (V = 1 at every depth, as in the deep EXR export)\n",
                static_cast<unsigned long long>(emptyPixels), static_cast<unsigned long long>(litPixels));
    if (anyNodes) {
        std::printf("depths: %.7g to %.7g%s\n", minDepth, maxDepth,
                    depthOrigin == "0" ? "" : (" from the depth origin " + depthOrigin).c_str());
        char bias[64];
        if (std::abs(biasFar - biasNear) <= 1e-3 * std::max(biasNear, biasFar)) {
            std::snprintf(bias, sizeof bias, "%.3g", biasNear); // a directional light's is constant
        } else {
            std::snprintf(bias, sizeof bias, "%.3g to %.3g", biasNear, biasFar);
        }
        std::printf("lookup defaults: %s filter, self-shadowing bias %s (a surface at 45 degrees; a surface "
                    "normal scales it)\n",
                    lookupFilter.name().c_str(), bias);
    } else {
        std::printf("depths: none (every pixel is fully lit)\n");
    }
    std::printf("size: %s (deep data %s, %s decoded)\n", formatBytes(h.fileSize).c_str(),
                formatBytes(h.dataSize).c_str(), formatBytes(decodedBytes).c_str());
    for (const auto& [k, v] : h.metadata) {
        std::printf("%s: %s\n", k.c_str(), v.c_str());
    }
    return 0;
}

} // namespace

Command addInfoCommand(CLI::App& app)
{
    struct Args
    {
        std::string map, image;
        bool json = false;
    };
    auto a = std::make_shared<Args>();
    CLI::App* cmd = app.add_subcommand("info", "Describe a map: header, tiles, nodes per pixel, size");
    cmd->add_option("map", a->map, "a .dtex map")->required();
    cmd->add_flag("--json", a->json, "print JSON");
    addImageOption(cmd, a->image);
    return {cmd, [a] { return runInfo(a->map, a->image, a->json); }};
}

} // namespace dsm::cli

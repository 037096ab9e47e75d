#include "scene/Example.h"

#include "core/Compressor.h"
#include "core/Error.h"
#include "core/InputFile.h"
#include "io/TemporaryFile.h"
#include "core/ProductMerge.h"
#include "core/SurfaceTransmittance.h"
#include "core/VisibilityMerge.h"
#include "core/VolumeTransmittance.h"
#include "volume/ProceduralSmoke.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <cstdio>
#include <fstream>

namespace dsm {

namespace {

// The example's own files are small; anything far larger is not one of them.
std::string fileText(const std::string& path) { return readInputFile(path, "example file", 64u << 20); }

// The same VDB but for the UUID OpenVDB writes into every file's header (36 characters after
// the 8-byte magic, the 4-byte file version, the 8-byte library version and a flag byte).
bool sameVdb(const std::string& a, const std::string& b)
{
    constexpr std::size_t UUID_BEGIN = 21, UUID_END = 57;
    return a.size() == b.size() && a.size() > UUID_END && a.compare(0, UUID_BEGIN, b, 0, UUID_BEGIN) == 0 &&
           a.compare(UUID_END, std::string::npos, b, UUID_END, std::string::npos) == 0;
}

} // namespace

std::string writeExample(const std::string& folder, bool withHair, int resolution, bool overwrite)
{
    namespace fs = std::filesystem;
    std::error_code ec;
    fs::create_directories(folder, ec);
    if (ec) {
        DSM_THROW(IoError, "cannot create the folder '" << folder << "': " << ec.message());
    }
    // Written beside their names first: a file there that differs (an edited scene) is kept
    // unless overwrite says otherwise, and then nothing is written.
    ProceduralSmokeDesc smoke;
    smoke.base = {0, 0, 0};
    smoke.height = 3.0;
    smoke.radius = 0.4;
    const std::string smokePath = (fs::path(folder) / "smoke.vdb").string();
    const std::string smokeNew = temporaryPathFor(smokePath) + ".vdb";
    struct Remove
    {
        std::string path;
        ~Remove() { std::remove(path.c_str()); }
    } removeSmoke{smokeNew};
    writeProceduralSmoke(smokeNew, smoke);

    using nlohmann::json;
    json objects = json::array();
    objects.push_back({{"type", "quad"}, {"center", {0, 0, 0}}, {"normal", {0, 1, 0}}, {"size", {12, 12}}});
    objects.push_back({{"type", "vdb"}, {"file", "smoke.vdb"}, {"grid", "density"}, {"density_scale", 3.0}});
    objects.push_back({{"type", "sphere"}, {"center", {1.5, 0.5, 1.0}}, {"radius", 0.5}, {"opacity", 0.6}});
    if (withHair && fs::exists(FURBALL_PATH)) {
        objects.push_back({{"type", "curves"},
                           {"file", FURBALL_PATH},
                           {"opacity", 0.35},
                           {"transform", {{"translate", {-1.6, 0.75, 0.9}}, {"scale", 0.6}}}});
    }
    const json scene = {
        {"light",
         {{"type", "directional"}, {"from", {3, 9, 3}}, {"to", {0, 1, 0}}, {"up", {0, 1, 0}}, {"size", {6, 6}},
          {"near", 0.1}, {"far", 30}}},
        {"camera",
         {{"from", {5.5, 3.2, 6.5}}, {"to", {0, 1.2, 0}}, {"up", {0, 1, 0}}, {"fov", 40}, {"resolution", {640, 480}}}},
        {"map",
         {{"resolution", {resolution, resolution}},
          {"samples", 4},
          {"filter", {{"type", "gaussian"}, {"width", 2}}},
          {"epsilon", 0.02}, // 3Delight's default tolerance
          {"volume_step", 0.02},
          {"tile_size", 32},
          {"compression", "zstd"}}},
        {"objects", objects}};
    const std::string path = (fs::path(folder) / "scene.json").string();
    const std::string text = scene.dump(2) + "\n";
    if (!overwrite) {
        const bool sceneDiffers = fs::exists(path, ec) && fileText(path) != text;
        const bool smokeDiffers = fs::exists(smokePath, ec) && !sameVdb(fileText(smokePath), fileText(smokeNew));
        if (sceneDiffers || smokeDiffers) {
            DSM_THROW(IoError, (sceneDiffers ? path : smokePath)
                                   << " exists and differs from the example's (edited?): keep it and write the "
                                      "example elsewhere, or pass --force to replace it");
        }
    }
    renameIntoPlace(smokeNew, smokePath);
    const std::string sceneNew = temporaryPathFor(path);
    {
        std::ofstream out(sceneNew);
        out << text;
        if (!out.flush()) {
            std::remove(sceneNew.c_str());
            DSM_THROW(IoError, "cannot write '" << path << "'");
        }
    }
    renameIntoPlace(sceneNew, path);
    return path;
}

DemoPixel demoPixel(int samples, float epsilon, float step)
{
    std::vector<TransmittanceFunction> rays;
    std::vector<float> weights;
    for (int sy = 0; sy < samples; ++sy) {
        for (int sx = 0; sx < samples; ++sx) {
            const float u = (static_cast<float>(sx) + 0.5f) / static_cast<float>(samples);
            const float v = (static_cast<float>(sy) + 0.5f) / static_cast<float>(samples);
            std::vector<SurfaceHit> hits;
            if (u < 0.5f) {
                hits.push_back({2.0f, {0.6f, 0.6f, 0.6f}});
            }
            if (sy == 0) {
                hits.push_back({8.0f, {1.0f, 1.0f, 1.0f}});
            }
            const TransmittanceFunction surface = surfaceTransmittance(hits, 1);
            VolumeTransmittanceBuilder volume(1);
            volume.beginSegment();
            const float sigma = 0.2f + 0.6f * v;
            const int steps = static_cast<int>(std::ceil(2.0f / step));
            for (int i = 0; i <= steps; ++i) {
                volume.addSample(std::min(3.0 + i * static_cast<double>(step), 5.0), &sigma);
            }
            rays.push_back(multiply(surface, volume.finish()));
            weights.push_back(1.0f);
        }
    }
    DemoPixel pixel;
    pixel.visibility = mergeVisibility(rays, weights);
    pixel.compressed = compress(pixel.visibility, epsilon);
    return pixel;
}

} // namespace dsm

// dsm render: the scene's camera view lit through a map (or by traced shadow rays), and with
// --compare both, their times and their difference.

#include "apps/Command.h"
#include "apps/Console.h"
#include "io/DeepShadowMap.h"
#include "io/LookupRequest.h"
#include "pipeline/OutputPath.h"
#include "render/Renderer.h"
#include "render/TracedLight.h"
#include "scene/SceneFile.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>

namespace dsm::cli {

namespace {

using nlohmann::json;

struct RenderArgs
{
    std::string scene, map, output, shadows = "dsm", filter; ///< filter empty: the map's lookup_filter
    double width = -1, step = -1, cacheMb = -1;
    std::optional<double> bias; ///< unset: each surface point's own (DeepShadowMap::selfShadowBias)
    std::vector<int> resolution; ///< empty: the camera's
    std::string saveDiff;        ///< --compare: a folder for the other image and the difference
    std::string image;           ///< --image
    int threads = 0;
    bool compare = false, json = false, noMip = false;
};

// The difference of two renders: signed (first - second) per channel as a float EXR, and
// |first - second| x 10 as a PNG to look at.
void writeDifference(const Image& first, const Image& second, const std::string& folder)
{
    Image signedDiff = first, shown = first;
    for (std::size_t i = 0; i < first.rgb.size(); ++i) {
        signedDiff.rgb[i] = first.rgb[i] - second.rgb[i];
        shown.rgb[i] = std::min(1.0f, 10.0f * std::abs(signedDiff.rgb[i]));
    }
    writeImage(signedDiff, folder + "/difference.exr");
    writeImage(shown, folder + "/difference.png");
}

int runRender(const RenderArgs& a)
{
    checkOutputPath(a.output, {".png", ".exr"}, "images");
    if (!a.saveDiff.empty()) {
        if (!a.compare) {
            DSM_USAGE("--save-diff keeps what --compare renders; add --compare");
        }
        std::error_code ec;
        if (!std::filesystem::is_directory(a.saveDiff, ec)) {
            DSM_THROW(IoError, "cannot save the difference into '" << a.saveDiff << "': not a folder");
        }
    }
    Scene scene = loadScene(a.scene);
    if (!a.resolution.empty()) {
        if (!scene.camera) {
            DSM_THROW(SceneError, a.scene << ": has no camera to render from (docs/SCENE.md, camera)");
        }
        scene.camera->width = a.resolution[0];
        scene.camera->height = a.resolution[1];
    }
    RenderSettings settings;
    settings.threads = a.threads;
    settings.mipFootprints = !a.noMip;
    settings.volumeStep = scene.settings.volumeStep;
    if (a.step > 0) {
        settings.volumeStep = a.step;
    } else if (scene.settings.autoVolumeStep && scene.volumes) {
        // The camera's and traced shadow rays march at the finest of the volumes' own steps.
        BakeSettings steps = scene.settings;
        resolveAutoVolumeSteps(scene.bakeScene(), steps);
        settings.volumeStep = steps.volumeStep;
    }
    LookupRequest lookup; // per surface point, the map's bias slope-scaled by its normal, unless --bias
    lookup.filter = a.filter;
    lookup.width = a.width;
    lookup.bias = a.bias;
    if (a.bias) {
        lookupOptionsFor(nullptr, lookup, "--"); // a bad --bias is refused before the map is read
        settings.raytraceBias = *a.bias;
    }
    if (a.shadows != "dsm" && a.shadows != "raytrace") {
        DSM_USAGE("--shadows is '" << a.shadows << "'; expected dsm or raytrace");
    }
    const bool needMap = a.shadows == "dsm" || a.compare;
    std::unique_ptr<DeepShadowMap> map;
    if (needMap) {
        if (a.map.empty()) {
            DSM_USAGE("rendering with deep shadow map shadows needs --map MAP.dtex");
        }
        DeepShadowMapOptions options = imageOptions(a.image);
        if (a.cacheMb >= 0) {
            options.cacheBytes = static_cast<std::size_t>(a.cacheMb * 1048576.0);
        }
        map = std::make_unique<DeepShadowMap>(a.map, options);
    }
    settings.lookup = lookupOptionsFor(map.get(), lookup, "--");
    if (map) {
        // A map baked for another light (moved, turned, resized since) renders without error
        // but its shadows do not line up: say so. The scene's light as the bake would place
        // it, compared matrix entry by matrix entry (relative to each matrix's largest).
        const TracedLight sceneLight(scene, map->width(), map->height());
        auto differs = [](const Matrix4& x, const Matrix4& y) {
            double scale = 0.0, diff = 0.0;
            for (int r = 0; r < 4; ++r) {
                for (int c = 0; c < 4; ++c) {
                    scale = std::max(scale, std::abs(x.m[r][c]));
                    diff = std::max(diff, std::abs(x.m[r][c] - y.m[r][c]));
                }
            }
            return diff > 1e-6 * std::max(scale, 1.0);
        };
        if (differs(sceneLight.light().worldToLight(), map->worldToLight()) ||
            differs(sceneLight.light().lightToRaster(), map->lightToRaster())) {
            std::fprintf(stderr, "dsm: warning: %s was baked for another light than %s's (moved, turned or resized "
                                 "since): its shadows will not line up; bake it again\n",
                         a.map.c_str(), a.scene.c_str());
        }
    }
    auto one = [&](ShadowMode mode, RenderStats& stats) {
        settings.shadows = mode;
        return render(scene, map.get(), settings, stats);
    };
    RenderStats stats;
    const ShadowMode mode = a.shadows == "dsm" ? ShadowMode::Dsm : ShadowMode::Raytrace;
    const Image image = one(mode, stats);
    writeImage(image, a.output);
    json summary = {{"output", a.output},
                    {"resolution", {image.width, image.height}},
                    {"shadows", a.shadows},
                    {"seconds", stats.seconds},
                    {"shading_points", stats.shadingPoints}};
    if (map && map->mipLevels() > 0) {
        summary["mip_footprints"] = settings.mipFootprints;
    }
    if (!a.json) {
        std::printf("rendered %s: %d x %d, %s shadows, %.2f s (%llu shading points)\n", a.output.c_str(),
                    image.width, image.height, a.shadows.c_str(), stats.seconds,
                    static_cast<unsigned long long>(stats.shadingPoints));
    }
    if (map) {
        // A point light's map: all six faces' caches together.
        TileCache::Stats cs;
        int tiles = 0;
        std::size_t budget = 0;
        for (int f = 0; f < (map->isCubeMap() ? CUBE_FACES : 1); ++f) {
            const DeepShadowMap& face = map->cubeFace(f);
            const TileCache::Stats fs = face.cache().stats();
            cs.loads += fs.loads;
            cs.evictions += fs.evictions;
            cs.bytes += fs.bytes;
            tiles += face.source().tileCount();
            budget += face.cache().budget();
        }
        summary["map_tiles"] = {{"decodes", cs.loads},
                                {"tiles", tiles},
                                {"evictions", cs.evictions},
                                {"cache_bytes", cs.bytes},
                                {"cache_budget", budget}};
        if (!a.json) {
            std::printf("map tiles: %llu decodes of %d tiles, %llu evictions, cache %.1f of %.1f MiB\n",
                        static_cast<unsigned long long>(cs.loads), tiles,
                        static_cast<unsigned long long>(cs.evictions), static_cast<double>(cs.bytes) / 1048576.0,
                        static_cast<double>(budget) / 1048576.0);
        }
    }
    if (a.compare) {
        RenderStats other;
        const ShadowMode otherMode = mode == ShadowMode::Dsm ? ShadowMode::Raytrace : ShadowMode::Dsm;
        const Image second = one(otherMode, other);
        double rms, maxAbs;
        compareImages(image, second, rms, maxAbs);
        const RenderStats& dsmStats = mode == ShadowMode::Dsm ? stats : other;
        const RenderStats& rayStats = mode == ShadowMode::Dsm ? other : stats;
        summary["compare"] = {{"dsm_seconds", dsmStats.seconds},
                              {"raytrace_seconds", rayStats.seconds},
                              {"difference_rms", rms},
                              {"difference_max", maxAbs}};
        const char* otherName = otherMode == ShadowMode::Dsm ? "/dsm.exr" : "/raytrace.exr";
        if (!a.saveDiff.empty()) {
            // The other render, and the map's difference from the traced one.
            writeImage(second, a.saveDiff + otherName);
            writeDifference(mode == ShadowMode::Dsm ? image : second, mode == ShadowMode::Dsm ? second : image,
                            a.saveDiff);
            summary["compare"]["saved"] = {a.saveDiff + otherName, a.saveDiff + "/difference.exr",
                                           a.saveDiff + "/difference.png"};
        }
        if (!a.json) {
            std::printf("compare: dsm %.2f s, raytrace %.2f s (%.1fx), difference rms %.4g, max %.4g\n",
                        dsmStats.seconds, rayStats.seconds, rayStats.seconds / std::max(1e-9, dsmStats.seconds), rms,
                        maxAbs);
            if (!a.saveDiff.empty()) {
                std::printf("saved %s%s and %s/difference.exr, difference.png (dsm - raytrace; the PNG 10x)\n",
                            a.saveDiff.c_str(), otherName, a.saveDiff.c_str());
            }
        }
    }
    if (a.json) {
        std::cout << summary.dump() << "\n";
    }
    return 0;
}

} // namespace

Command addRenderCommand(CLI::App& app)
{
    auto a = std::make_shared<RenderArgs>();
    CLI::App* cmd = app.add_subcommand("render", "Render the scene's camera view with its shadows");
    cmd->add_option("scene", a->scene, "scene file")->required();
    cmd->add_option("--map", a->map, "the baked map (.dtex)");
    cmd->add_option("-o,--output", a->output, "image to write (.exr or .png)")->required();
    cmd->add_option("--shadows", a->shadows, "dsm (map lookups, the default) or raytrace (trace every shadow ray)")
        ->check(CLI::IsMember({"dsm", "raytrace"}));
    cmd->add_flag("--compare", a->compare, "render both ways; print times and the difference");
    cmd->add_option("--save-diff", a->saveDiff,
                    "DIR: with --compare, keep the other render and the difference (EXR, and a 10x PNG)");
    cmd->add_option("--resolution", a->resolution, "W H: image size (default: the camera's)")
        ->expected(2)
        ->check(CLI::Range(1, 16384));
    cmd->add_flag("--json", a->json, "print the summary as one JSON object");
    cmd->add_flag("--no-mip", a->noMip,
                  "a mip-mapped map: read its base level only (default: the levels that fit each camera "
                  "pixel's footprint)");
    cmd->add_option("--filter", a->filter,
                    "lookup filter: box, triangle or gaussian (default: the map's lookup_filter, triangle 2)")
        ->check(filterNames());
    cmd->add_option("--width", a->width, "lookup filter width in pixels (default: the map's, or 2)")
        ->check(finiteRange(1e-3, 64.0));
    cmd->add_option("--bias", a->bias,
                    "shadow depth bias (default: each surface point's own from the map, slope-scaled by its "
                    "normal; traced shadows 0.001)");
    cmd->add_option("--step", a->step, "volume step for camera and shadow rays")->check(finiteRange(1e-9, 1e9));
    cmd->add_option("--threads", a->threads, "worker threads (0: all)")->check(CLI::Range(0, 1024));
    cmd->add_option("--cache-mb", a->cacheMb, "tile cache budget in MiB (default: the decoded map, 256 MiB to 1 GiB)")
        ->check(finiteRange(0.0, 1e7));
    addImageOption(cmd, a->image);
    return {cmd, [a] { return runRender(*a); }};
}

} // namespace dsm::cli

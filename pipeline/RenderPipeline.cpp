#include "pipeline/RenderPipeline.h"

#include "core/Error.h"
#include "pipeline/OutputPath.h"
#include "render/TracedLight.h"
#include "scene/SceneFile.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <memory>

namespace dsm {

namespace {

const char* shadowName(ShadowMode mode) { return mode == ShadowMode::Dsm ? "dsm" : "raytrace"; }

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

// A map baked for another light (moved, turned, resized since) renders without error but its
// shadows do not line up. The scene's light as the bake would place it, compared matrix entry
// by matrix entry (relative to each matrix's largest).
bool bakedForAnotherLight(const Scene& scene, const DeepShadowMap& map)
{
    const TracedLight sceneLight(scene, map.width(), map.height());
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
    return differs(sceneLight.light().worldToLight(), map.worldToLight()) ||
           differs(sceneLight.light().lightToRaster(), map.lightToRaster());
}

TileCacheReport cacheReport(const DeepShadowMap& map)
{
    TileCacheReport r;
    for (int f = 0; f < (map.isCubeMap() ? CUBE_FACES : 1); ++f) {
        const DeepShadowMap& face = map.cubeFace(f);
        const TileCache::Stats s = face.cache().stats();
        r.decodes += s.loads;
        r.evictions += s.evictions;
        r.bytes += s.bytes;
        r.tiles += face.source().tileCount();
        r.budget += face.cache().budget();
    }
    return r;
}

} // namespace

RenderOutcome renderScene(const RenderRequest& a, const std::function<void(const std::string&)>& warn)
{
    checkOutputPath(a.output, {".png", ".exr"}, "images");
    if (!a.saveDiff.empty()) {
        if (!a.compare) {
            DSM_THROW(ArgumentError, "--save-diff keeps what --compare renders; add --compare");
        }
        std::error_code ec;
        if (std::filesystem::exists(a.saveDiff, ec) && !std::filesystem::is_directory(a.saveDiff, ec)) {
            DSM_THROW(IoError, "cannot save the difference into '" << a.saveDiff << "': it is a file, not a folder");
        }

    }
    Scene scene = loadScene(a.scene);
    if (a.resolution) {
        if (!scene.camera) {
            DSM_THROW(SceneError, a.scene << ": has no camera to render from (docs/SCENE.md, camera)");
        }
        scene.camera->width = (*a.resolution)[0];
        scene.camera->height = (*a.resolution)[1];
    }
    RenderSettings settings;
    settings.threads = a.threads;
    settings.mipFootprints = a.mipFootprints;
    settings.volumeStep = scene.settings.volumeStep;
    if (a.volumeStep > 0) {
        settings.volumeStep = a.volumeStep;
    } else if (scene.settings.autoVolumeStep && scene.volumes) {
        // The camera's and traced shadow rays march at the finest of the volumes' own steps.
        BakeSettings steps = scene.settings;
        resolveAutoVolumeSteps(scene.bakeScene(), steps);
        settings.volumeStep = steps.volumeStep;
    }
    if (a.lookup.bias) {
        lookupOptionsFor(nullptr, a.lookup, "--"); // a bad --bias is refused before the map is read
        settings.raytraceBias = *a.lookup.bias;
    }
    std::unique_ptr<DeepShadowMap> map;
    if (a.shadows == ShadowMode::Dsm || a.compare) {
        if (a.map.empty()) {
            DSM_THROW(ArgumentError, "rendering with deep shadow map shadows needs --map MAP.dtex");
        }
        DeepShadowMapOptions options;
        options.image = a.image;
        if (a.cacheMb >= 0) {
            options.cacheBytes = static_cast<std::size_t>(a.cacheMb * 1048576.0);
        }
        map = std::make_unique<DeepShadowMap>(a.map, options);
    }
    // Per surface point, the map's bias slope-scaled by its normal, unless a bias is given.
    settings.lookup = lookupOptionsFor(map.get(), a.lookup, "--");
    if (map && bakedForAnotherLight(scene, *map) && warn) {
        warn(a.map + " was baked for another light than " + a.scene +
             "'s (moved, turned or resized since): its shadows will not line up; bake it again");
    }
    auto one = [&](ShadowMode mode, RenderStats& stats) {
        settings.shadows = mode;
        return render(scene, map.get(), settings, stats);
    };
    RenderOutcome o;
    o.output = a.output;
    o.shadows = a.shadows;
    const Image image = one(a.shadows, o.stats);
    writeImage(image, a.output);
    o.width = image.width;
    o.height = image.height;
    o.mapHasLevels = map && map->mipLevels() > 0;
    o.mipFootprints = settings.mipFootprints;
    if (map) {
        o.cache = cacheReport(*map);
    }
    if (a.compare) {
        RenderStats other;
        const ShadowMode otherMode = a.shadows == ShadowMode::Dsm ? ShadowMode::Raytrace : ShadowMode::Dsm;
        const Image second = one(otherMode, other);
        RenderComparison c;
        compareImages(image, second, c.rms, c.maxAbs);
        c.dsmSeconds = (a.shadows == ShadowMode::Dsm ? o.stats : other).seconds;
        c.raytraceSeconds = (a.shadows == ShadowMode::Dsm ? other : o.stats).seconds;
        if (!a.saveDiff.empty()) {
            // The other render, and the map's difference from the traced one, into a folder made
            // for them if there is none (as mkdir -p), once there is something to write.
            std::error_code ec;
            std::filesystem::create_directories(a.saveDiff, ec);
            if (ec) {
                DSM_THROW(IoError, "cannot create the folder '" << a.saveDiff << "' for the difference: "
                                                                << ec.message());
            }
            const std::string otherPath = a.saveDiff + "/" + shadowName(otherMode) + ".exr";
            writeImage(second, otherPath);
            const bool dsmFirst = a.shadows == ShadowMode::Dsm;
            writeDifference(dsmFirst ? image : second, dsmFirst ? second : image, a.saveDiff);
            c.saved = {otherPath, a.saveDiff + "/difference.exr", a.saveDiff + "/difference.png"};
        }
        o.comparison = c;
    }
    return o;
}

std::string renderSummaryJson(const RenderOutcome& o)
{
    nlohmann::json summary = {{"output", o.output},
                              {"resolution", {o.width, o.height}},
                              {"shadows", shadowName(o.shadows)},
                              {"seconds", o.stats.seconds},
                              {"shading_points", o.stats.shadingPoints}};
    if (o.mapHasLevels) {
        summary["mip_footprints"] = o.mipFootprints;
    }
    if (o.cache) {
        summary["map_tiles"] = {{"decodes", o.cache->decodes},
                                {"tiles", o.cache->tiles},
                                {"evictions", o.cache->evictions},
                                {"cache_bytes", o.cache->bytes},
                                {"cache_budget", o.cache->budget}};
    }
    if (o.comparison) {
        const RenderComparison& c = *o.comparison;
        summary["compare"] = {{"dsm_seconds", c.dsmSeconds},
                              {"raytrace_seconds", c.raytraceSeconds},
                              {"difference_rms", c.rms},
                              {"difference_max", c.maxAbs}};
        if (!c.saved.empty()) {
            summary["compare"]["saved"] = c.saved;
        }
    }
    return summary.dump();
}

} // namespace dsm

// dsm render: the scene's camera view lit through a map (or by traced shadow rays), and with
// --compare both, their times and their difference (pipeline/RenderPipeline.h), printed.

#include "apps/Command.h"
#include "apps/Console.h"
#include "pipeline/RenderPipeline.h"

#include <algorithm>
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>

namespace dsm::cli {

namespace {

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

int runRender(const RenderArgs& a)
{
    RenderRequest r;
    r.scene = a.scene;
    r.map = a.map;
    r.image = a.image;
    r.output = a.output;
    if (a.shadows != "dsm" && a.shadows != "raytrace") {
        DSM_USAGE("--shadows is '" << a.shadows << "'; expected dsm or raytrace");
    }
    r.shadows = a.shadows == "dsm" ? ShadowMode::Dsm : ShadowMode::Raytrace;
    r.compare = a.compare;
    r.saveDiff = a.saveDiff;
    if (!a.resolution.empty()) {
        r.resolution = std::array<int, 2>{a.resolution[0], a.resolution[1]};
    }
    r.lookup.filter = a.filter;
    r.lookup.width = a.width;
    r.lookup.bias = a.bias;
    r.volumeStep = a.step;
    r.mipFootprints = !a.noMip;
    r.cacheMb = a.cacheMb;
    r.threads = a.threads;
    const RenderOutcome o = renderScene(r, warn);
    if (a.json) {
        std::cout << renderSummaryJson(o) << "\n";
        return 0;
    }
    std::printf("rendered %s: %d x %d, %s shadows, %.2f s (%llu shading points)\n", o.output.c_str(), o.width,
                o.height, a.shadows.c_str(), o.stats.seconds, static_cast<unsigned long long>(o.stats.shadingPoints));
    if (o.cache) {
        const TileCacheReport& c = *o.cache;
        std::printf("map tiles: %llu decodes of %d tiles, %llu evictions, cache %.1f of %.1f MiB\n",
                    static_cast<unsigned long long>(c.decodes), c.tiles, static_cast<unsigned long long>(c.evictions),
                    static_cast<double>(c.bytes) / 1048576.0, static_cast<double>(c.budget) / 1048576.0);
    }
    if (o.comparison) {
        const RenderComparison& c = *o.comparison;
        std::printf("compare: dsm %.2f s, raytrace %.2f s (%.1fx), difference rms %.4g, max %.4g\n", c.dsmSeconds,
                    c.raytraceSeconds, c.raytraceSeconds / std::max(1e-9, c.dsmSeconds), c.rms, c.maxAbs);
        if (!c.saved.empty()) {
            std::printf("saved %s and %s/difference.exr, difference.png (dsm - raytrace; the PNG 10x)\n",
                        c.saved[0].c_str(), a.saveDiff.c_str());
        }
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

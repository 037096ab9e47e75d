// dsm bake: a scene file's map through the bake pipeline (pipeline/BakePipeline.h), with a
// progress bar, the pipeline's notes and warnings on standard error, and its summary as lines
// or one JSON object.

#include "apps/Command.h"
#include "apps/Console.h"
#include "core/Strings.h"
#include "pipeline/BakePipeline.h"

#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>

namespace dsm::cli {

namespace {

struct BakeArgs
{
    std::string scene, output, frames, part;
    std::vector<int> resolution, region;
    int samples = 0, minSamples = -1, threads = -1;
    double epsilon = -1, maxError = 0;
    std::optional<std::string> step;
    long long seed = -1;
    bool quiet = false, json = false, estimateOnly = false;
};

void printSummary(const BakeOutcome& o)
{
    const BakeSettings& s = o.settings;
    const BakeSummary& summary = o.summary;
    std::printf("baked %s: %s%d x %d, %d channel%s\n", o.output.c_str(),
                o.light.type == LightType::Point ? "a point light's 6 cube faces of " : "", summary.width,
                summary.height, summary.channels, summary.channels > 1 ? "s" : "");
    if (!s.region.empty()) {
        std::printf("region [%d, %d) x [%d, %d) only (%llu pixels), a part for dsm stitch\n", s.region.x0, s.region.x1,
                    s.region.y0, s.region.y1, static_cast<unsigned long long>(summary.pixels));
    }
    if (!o.lightFit.empty()) {
        std::printf("light fitted to the objects: %s\n", o.lightFit.c_str());
    }
    for (const std::string& line : o.volumeDescription) {
        std::printf("volume %s\n", line.c_str());
    }
    std::printf("rays %llu, surface hits %llu, volume samples %llu\n", static_cast<unsigned long long>(summary.rays),
                static_cast<unsigned long long>(summary.surface.hits),
                static_cast<unsigned long long>(summary.volume.samples));
    if (s.minSamples > 0 && s.minSamples < s.samples) {
        std::printf("adaptive samples %dx%d to %dx%d: %llu of %llu pixels refined (%.1f%%)\n", s.minSamples,
                    s.minSamples, s.samples, s.samples, static_cast<unsigned long long>(summary.refinedPixels),
                    static_cast<unsigned long long>(summary.pixels),
                    summary.pixels ? 100.0 * double(summary.refinedPixels) / double(summary.pixels) : 0.0);
    }
    std::printf("nodes %llu before compression, %llu after (%.1f%%), largest compression error %.3g (epsilon %g)\n",
                static_cast<unsigned long long>(summary.nodesBeforeCompression),
                static_cast<unsigned long long>(summary.nodesAfterCompression),
                summary.nodesBeforeCompression
                    ? 100.0 * double(summary.nodesAfterCompression) / double(summary.nodesBeforeCompression)
                    : 100.0,
                summary.maxCompressionError, double(s.epsilon));
    if (o.levels) {
        std::printf("mip-mapped: %zu levels down to 1 x 1, largest level error %.3g, %.2f s\n", o.levels->sizes.size(),
                    o.levels->maxError, o.levels->seconds);
    }
    std::printf("file %s, time %.2f s\n", formatBytes(summary.fileBytes).c_str(), summary.seconds);
    if (o.choice) {
        std::printf("max error %g: map error p99 %.4g (max %.4g) on the pilot tiles, %s\n", o.maxError,
                    o.choice->achievedP99, o.choice->achievedMax, o.choice->met ? "met" : "NOT met");
    }
}

int runBake(const BakeArgs& a)
{
    if (a.output.empty() && !a.estimateOnly) {
        DSM_USAGE("--output is required");
    }
    BakeRequest request;
    request.output = a.output;
    if (!a.resolution.empty()) {
        request.resolution = std::array<int, 2>{a.resolution[0], a.resolution[1]};
    }
    if (a.samples > 0) {
        request.samples = a.samples;
    }
    if (a.minSamples >= 0) {
        request.minSamples = a.minSamples;
    }
    if (a.epsilon >= 0) {
        request.epsilon = static_cast<float>(a.epsilon);
    }
    request.volumeStep = a.step;
    if (a.threads >= 0) {
        request.threads = a.threads;
    }
    if (a.seed >= 0) {
        request.seed = static_cast<std::uint32_t>(a.seed);
    }
    request.maxError = a.maxError;
    request.region = a.region;
    request.part = a.part;
    request.estimateOnly = a.estimateOnly;
    request.cancel = interruptFlag();

    // Warnings are printed with --quiet too (it silences progress and the summary only).
    auto progress = std::make_shared<ProgressBar>(a.quiet || a.json);
    BakeEvents events;
    events.note = note;
    events.warning = warn;
    if (!a.quiet) {
        events.detail = say;
    }
    events.estimated = [&](const BakeEstimate& e) {
        if (!a.quiet && !a.json) {
            std::fprintf(stderr,
                         "dsm: estimate: %.3g M rays, %.3g M sample nodes, %.3g M stored nodes, file about %s, "
                         "bake memory about %s\n",
                         double(e.rays) / 1e6, e.sampleNodes / 1e6, e.storedNodes / 1e6,
                         formatBytes(e.fileBytes).c_str(), formatBytes(e.memoryBytes).c_str());
        }
    };
    events.progress = [progress](const BakeProgress& p) { (*progress)(p); };
    const auto onFrame = [&](const FrameStart& f) {
        if (a.quiet || a.json) {
            return;
        }
        if (f.reusedSurfaces || f.reusedVolumes) {
            std::printf("kept from the frame before: %s\n", f.reusedSurfaces && f.reusedVolumes ? "surfaces and volumes"
                                                            : f.reusedSurfaces                   ? "surfaces"
                                                                                                 : "volumes");
            return;
        }
        std::printf("frame %d (%zu of %zu)%s%s\n", f.frame, f.index + 1, f.count, f.output.empty() ? "" : ": ",
                    f.output.c_str());
        std::fflush(stdout);
    };
    const auto onBaked = [&](const BakeOutcome& o) {
        if (!o.baked) {
            if (a.json) {
                std::cout << bakeEstimateJson(o.estimate) << "\n";
            }
            return;
        }
        if (a.json) {
            std::cout << bakeSummaryJson(o) << "\n";
        } else if (!a.quiet) {
            printSummary(o);
        }
    };
    bakeSceneFile(a.scene, a.frames, request, events, onFrame, onBaked);
    return 0;
}

} // namespace

Command addBakeCommand(CLI::App& app)
{
    auto a = std::make_shared<BakeArgs>();
    CLI::App* cmd = app.add_subcommand("bake", "Bake a scene's deep shadow map");
    cmd->add_option("scene", a->scene, "scene file (JSON, see docs/SCENE.md), or - for standard input")->required();
    cmd->add_option("-o,--output", a->output, "the map to write (.dtex; not needed with --estimate)");
    cmd->add_option("--resolution", a->resolution, "W H: map resolution (default: the scene's, or 512 512)")
        ->expected(2)
        ->check(CLI::Range(1, 65536));
    cmd->add_option("--frames", a->frames,
                    "A-B[:STEP] or A: bake each frame, $F (and $F4, zero-padded) in the scene's paths and in -o "
                    "replaced by its number");
    cmd->add_option("--part", a->part,
                    "K/N: bake part K of N, the map cut along tile edges into N nearly square regions (dsm farm)");
    cmd->add_option("--region", a->region,
                    "X0 Y0 X1 Y1: bake only the pixels [X0, X1) x [Y0, Y1), a part of the map for dsm stitch")
        ->expected(4)
        ->check(CLI::Range(0, 1 << 20));
    cmd->add_option("--samples", a->samples, "N: N x N samples per pixel (default: the scene's, or 4)")
        ->check(CLI::Range(1, 64));
    cmd->add_option("--min-samples", a->minSamples,
                    "M: adaptive, M x M per pixel, N x N where samples disagree (0: uniform)")
        ->check(CLI::Range(0, 63));
    cmd->add_option("--epsilon", a->epsilon, "compression tolerance (default: the scene's, or 0.01)")
        ->check(finiteRange(0.0, 1.0));
    cmd->add_option("--step", a->step,
                    "volume step, world units, or auto: each volume's own (default: the scene's, or 0.05; "
                    "docs/ACCURACY.md)");
    cmd->add_option("--threads", a->threads, "worker threads (0: all)")->check(CLI::Range(0, 1024));
    cmd->add_option("--seed", a->seed, "sample jitter seed (default: the scene's, or 0)")
        ->check(CLI::Range(0LL, 2147483647LL));
    cmd->add_option("--max-error", a->maxError,
                    "choose samples, step and epsilon for this map error (p99; docs/ACCURACY.md)")
        ->check(finiteRange(1e-4, 0.5));
    cmd->add_flag("-q,--quiet", a->quiet, "print nothing but errors and warnings");
    cmd->add_flag("--json", a->json, "print the summary as one JSON object (no progress)");
    cmd->add_flag("--estimate", a->estimateOnly,
                  "print the estimate of rays, nodes, file size and memory, and bake nothing");
    return {cmd, [a] { return runBake(*a); }, true};
}

} // namespace dsm::cli

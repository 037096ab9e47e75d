#include "pipeline/BakePipeline.h"

#include "core/Error.h"
#include "core/Strings.h"
#include "pipeline/OutputPath.h"
#include "tune/MaxErrorCache.h"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sys/resource.h>
#include <unistd.h>

namespace dsm {

using nlohmann::json;

namespace {

void tell(const BakeEvents::Line& line, const std::string& text)
{
    if (line) {
        line(text);
    }
}

// The volume step: "auto" or a finite number of world units > 0; false for auto.
bool parseVolumeStep(const std::string& text, double& step)
{
    if (text == "auto") {
        return false;
    }
    char* end = nullptr;
    step = std::strtod(text.c_str(), &end);
    if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(step) || !(step > 0.0)) {
        DSM_THROW(ArgumentError, "--step is '" << text << "'; expected auto or a number of world units > 0");
    }
    return true;
}

void reportVolumeStepChoices(const std::vector<VolumeStepChoice>& choices, double budget, const BakeEvents& events)
{
    for (const VolumeStepChoice& c : choices) {
        if (c.rays == 0) {
            tell(events.detail,
                 formatted("volume step auto: %s %.4g (%s)", c.label.c_str(), c.step,
                         c.voxelSize > 0 ? "no test ray met its density" : "constant extinction, exact at any step"));
            continue;
        }
        tell(events.detail,
             formatted("volume step auto: %s %.4g (%.3g voxels), error p99 %.3g on %d rays (budget %g)%s",
                       c.label.c_str(), c.step, c.step / c.voxelSize, c.error, c.rays, budget,
                       c.withinBudget ? "" : ": NOT within budget even at 1/16 voxel"));
    }
}

// A volume step of more than two voxels skips the grid's detail (docs/ACCURACY.md: the
// Houdini smoke's error is 0.12 at two voxels, whatever the epsilon).
void warnCoarseVolumeSteps(const Scene& scene, const BakeSettings& s, const BakeEvents& events)
{
    if (!scene.volumes) {
        return;
    }
    for (std::size_t i = 0; i < scene.volumes->size(); ++i) {
        const double voxel = scene.volumes->voxelSize(i);
        const double step = i < s.volumeSteps.size() ? s.volumeSteps[i] : s.volumeStep;
        if (voxel > 0.0 && step > 2.0 * voxel) {
            tell(events.warning, formatted("the volume step %g is %.3g voxels of %s (voxel %g): the map misses the "
                                         "grid's detail; use --step auto or a step <= %g (docs/ACCURACY.md)",
                                         step, step / voxel, scene.volumes->label(i).c_str(), voxel, 0.5 * voxel));
        }
    }
}

// Before any work: the map's smallest possible file (12 bytes a pixel and 64 a tile,
// docs/FORMAT.md) against the output's disk, so that a hostile resolution is refused at once.
void checkSmallestFileFits(const BakeSettings& s, const std::string& output)
{
    if (output.empty()) { // an estimate only
        return;
    }
    const std::filesystem::path folder = outputFolder(output);
    std::error_code spaceError;
    const std::filesystem::space_info space = std::filesystem::space(folder, spaceError);
    const double pixels = double(s.width) * double(s.height);
    const double tiles = std::ceil(double(s.width) / s.tileSize) * std::ceil(double(s.height) / s.tileSize);
    const double smallest = pixels * 12.0 + tiles * 64.0;
    if (!spaceError && smallest > double(space.available)) {
        DSM_THROW(IoError, "cannot bake " << output << ": a " << s.width << " x " << s.height << " map takes at least "
                                          << formatBytes(std::uint64_t(smallest)) << " and " << folder.string()
                                          << " has " << formatBytes(space.available) << " free");
    }
}

// What the bake will take, from probe rays: refused when even half the estimated file cannot
// fit on the output's disk, or its working memory in 80% of this machine's.
BakeEstimate estimateAndCheck(const Scene& scene, const BakeSettings& s, const std::string& output,
                              const BakeEvents& events)
{
    const std::filesystem::path folder = outputFolder(output.empty() ? std::string(".") : output);
    std::error_code spaceError;
    std::filesystem::space_info space = std::filesystem::space(folder, spaceError);
    if (output.empty()) { // an estimate with no output: no disk to check
        spaceError = std::make_error_code(std::errc::no_such_file_or_directory);
    }
    const std::string name = output.empty() ? std::string("the map") : output;
    BakeEstimate estimate = estimateBake(scene.bakeScene(), s);
    if (scene.mipmap && s.region.empty()) {
        // The levels hold a quarter of the pixels each, with about as many nodes per pixel:
        // a third more in all (measured 1.15 to 1.5 times the base map), and a header each.
        int levels = 0;
        for (int w = std::max(s.width, s.height); w > 1; w = (w + 1) / 2) {
            ++levels;
        }
        estimate.fileBytes = estimate.fileBytes * 4 / 3 + std::uint64_t(levels) * 1024;
    }
    const double memory = double(::sysconf(_SC_PHYS_PAGES)) * double(::sysconf(_SC_PAGE_SIZE));
    if (memory > 0 && double(estimate.memoryBytes) > 0.8 * memory) {
        DSM_THROW(ValueError, "cannot bake " << name << ": its working memory is estimated at "
                                             << formatBytes(estimate.memoryBytes) << ", more than 80% of this "
                                             << "machine's " << formatBytes(std::uint64_t(memory))
                                             << "; lower the samples, the filter width or the threads");
    }
    if (!spaceError && double(estimate.fileBytes) / 2.0 > double(space.available)) {
        DSM_THROW(IoError, "cannot bake " << output << ": the map is estimated at " << formatBytes(estimate.fileBytes)
                                          << " and " << folder.string() << " has " << formatBytes(space.available)
                                          << " free");
    }
    if (!spaceError && double(estimate.fileBytes) > double(space.available)) {
        tell(events.warning, "the map is estimated at " + formatBytes(estimate.fileBytes) + " and " + folder.string() +
                                 " has " + formatBytes(space.available) + " free");
    }
    if (events.estimated) {
        events.estimated(estimate);
    }
    return estimate;
}

// The request's overrides on the scene's settings; the region of a --region or --part.
void applyOverrides(const BakeRequest& r, const Scene& scene, BakeSettings& s)
{
    if (r.resolution) {
        s.width = (*r.resolution)[0];
        s.height = (*r.resolution)[1];
    }
    if (r.samples) {
        s.samples = *r.samples;
        s.minSamples = 0; // uniform unless --min-samples says otherwise
    }
    if (r.minSamples) {
        if (*r.minSamples > 0 && *r.minSamples >= s.samples) {
            DSM_THROW(ArgumentError, "--min-samples is " << *r.minSamples << " but samples is " << s.samples
                                                         << "; adaptive sampling refines from fewer samples to more");
        }
        s.minSamples = *r.minSamples;
    }
    if (r.epsilon) {
        s.epsilon = *r.epsilon;
    }
    if (r.volumeStep) {
        double step = 0;
        if (parseVolumeStep(*r.volumeStep, step)) {
            s.volumeStep = step;
            s.autoVolumeStep = false;
        } else {
            s.autoVolumeStep = true;
        }
        s.volumeSteps.clear();
    }
    if (r.threads) {
        s.threads = *r.threads;
    }
    if (r.seed) {
        s.seed = *r.seed;
    }
    checkSmallestFileFits(s, r.output);
    s.metadata.emplace_back("scene", r.sceneName);
    std::vector<int> region = r.region;
    if (!r.part.empty()) {
        int k = 0, n = 0;
        char rest = 0;
        if (!r.region.empty()) {
            DSM_THROW(ArgumentError, "give --part or --region, not both");
        }
        if (std::sscanf(r.part.c_str(), "%d/%d%c", &k, &n, &rest) != 2 || n < 1 || n > 65536 || k < 1 || k > n) {
            DSM_THROW(ArgumentError, "--part " << r.part << ": expected K/N, part K of N (1 <= K <= N <= 65536)");
        }
        try {
            const PixelRect rect = mapPart(s.width, s.height, s.tileSize, k - 1, n);
            region = {rect.x0, rect.y0, rect.x1, rect.y1};
        } catch (const ValueError& e) {
            DSM_THROW(ArgumentError, "--part " << r.part << ": " << e.what());
        }
    }
    if (!region.empty()) {
        const PixelRect rect{region[0], region[1], region[2], region[3]};
        if (rect.empty() || rect.x0 < 0 || rect.y0 < 0 || rect.x1 > s.width || rect.y1 > s.height) {
            DSM_THROW(ArgumentError, "--region " << rect.x0 << " " << rect.y0 << " " << rect.x1 << " " << rect.y1
                                                 << " is not a non-empty rectangle X0 Y0 X1 Y1 (X0 < X1, Y0 < Y1) "
                                                 << "inside the " << s.width << " x " << s.height << " map");
        }
        if (scene.light.type == LightType::Point) {
            DSM_THROW(ArgumentError, "--region is a rectangle of one image; a point light's map has six cube faces: "
                                     "bake it whole");
        }
        s.region = rect;
        if (scene.mipmap) {
            s.metadata.emplace_back("region_mipmap", "yes"); // dsm stitch builds the levels
        }
    }
}

// The knobs a max_error choice set.
void applyChoice(const MaxErrorChoice& choice, BakeSettings& s)
{
    s.samples = choice.settings.samples;
    s.volumeStep = choice.settings.volumeStep;
    s.volumeSteps = choice.settings.volumeSteps;
    s.epsilon = choice.settings.epsilon;
    useFloat32IfEpsilonIsBelowHalfRounding(s);
}

} // namespace

double processCpuSeconds()
{
    rusage usage{};
    ::getrusage(RUSAGE_SELF, &usage);
    auto seconds = [](const timeval& t) { return double(t.tv_sec) + 1e-6 * double(t.tv_usec); };
    return seconds(usage.ru_utime) + seconds(usage.ru_stime);
}

BakeOutcome bakeScene(Scene& scene, const BakeRequest& request, const BakeEvents& events)
{
    for (const std::string& note : scene.notes) {
        tell(events.note, note);
    }
    BakeOutcome outcome;
    outcome.output = request.output;
    outcome.frame = scene.frame;
    outcome.reusedSurfaces = scene.reusedSurfaces;
    outcome.reusedVolumes = scene.reusedVolumes;
    outcome.hasSurfaces = scene.surfaces != nullptr;
    outcome.hasVolumes = scene.volumes != nullptr;
    BakeSettings& s = scene.settings;
    s.cancel = request.cancel;
    const double maxError = request.maxError > 0 ? request.maxError : scene.maxError;
    outcome.maxError = maxError;
    applyOverrides(request, scene, s);
    const bool carriedChoice = maxError > 0 && request.choice; // its steps are the choice's
    if (s.autoVolumeStep && scene.volumes && !carriedChoice) {
        if (maxError > 0 && !(s.autoVolumeStepError > 0)) {
            s.autoVolumeStepError = maxError / 3; // the step's share, as max_error splits it
        }
        const auto start = std::chrono::steady_clock::now();
        const std::vector<VolumeStepChoice> steps = resolveAutoVolumeSteps(scene.bakeScene(), s);
        reportVolumeStepChoices(steps, autoVolumeStepBudget(s), events);
        tell(events.detail, formatted("volume steps chosen in %.2f s",
                                    std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()));
    }
    if (carriedChoice) {
        outcome.choice = request.choice;
        outcome.choiceFrames = request.choiceFrames;
        applyChoice(*outcome.choice, s);
        std::string made = outcome.choice->describe();
        if (!request.choiceFrames.empty()) {
            made += "; chosen on frame" + std::string(request.choiceFrames.size() > 1 ? "s" : "");
            for (std::size_t i = 0; i < request.choiceFrames.size(); ++i) {
                made += (i == 0 ? " " : i + 1 == request.choiceFrames.size() ? " and " : ", ") +
                        std::to_string(request.choiceFrames[i]);
            }
        }
        s.metadata.emplace_back("max_error", made);
        tell(events.detail, made);
    } else if (maxError > 0) {
        // Knobs the caller set keep their values; so do the scene file's when the scene file
        // itself asks for max_error (a request's maxError overrides the file's knobs).
        ExplicitKnobs fixed = request.maxError > 0 ? ExplicitKnobs{} : scene.explicitKnobs;
        fixed.samples = fixed.samples || request.fixedKnobs.samples || request.samples.has_value();
        fixed.volumeStep = fixed.volumeStep || request.fixedKnobs.volumeStep || request.volumeStep.has_value();
        fixed.epsilon = fixed.epsilon || request.fixedKnobs.epsilon || request.epsilon.has_value();
        const MaxErrorLog log = [&](const std::string& line) { tell(events.detail, line); };
        // A run with the same key made this choice before (a rerun, another part of the map):
        // the same choice a pilot would make, read beside the output instead.
        const std::string cacheFolder = request.output.empty() ? "" : outputFolder(request.output).string();
        const std::string key = maxErrorKey(scene, maxError, fixed);
        std::optional<MaxErrorChoice> cached;
        if (!request.output.empty()) {
            cached = readCachedChoice(cacheFolder, key, s);
        }
        if (cached) {
            outcome.choice = *cached;
            outcome.choiceCached = true;
            tell(events.detail, formatted("max error %g", maxError) + ": the choice of an earlier run of this scene "
                                "and binary (" + maxErrorCachePath(cacheFolder, key) + ")");
        } else {
            outcome.choice = chooseForMaxError(scene, maxError, fixed, s.threads, log);
            if (!request.output.empty()) {
                writeCachedChoice(cacheFolder, key, *outcome.choice);
            }
        }
        applyChoice(*outcome.choice, s);
        s.metadata.emplace_back("max_error", outcome.choice->describe());
        tell(events.detail, outcome.choice->describe());
    }
    if (scene.light.type == LightType::Spot && !scene.lightFit.extent && scene.light.fov < 2.0) {
        tell(events.warning, formatted("the spot light's fov is %g degrees: fov is in degrees, not radians",
                                     scene.light.fov));
    }
    outcome.light = scene.lightFor(s.width, s.height);
    if (scene.lightFit.any()) {
        outcome.lightFit = describeFit(outcome.light, scene.lightFit, scene.light);
        s.metadata.emplace_back("light_fit", outcome.lightFit);
    }
    for (const std::string& line : scene.objectsOutsideLight(s.width, s.height)) {
        tell(events.warning, line);
    }
    for (const std::string& line : scene.objectsTooSmall(s.width, s.height)) {
        tell(events.warning, line);
    }
    warnCoarseVolumeSteps(scene, s, events);
    outcome.estimate = estimateAndCheck(scene, s, request.output, events);
    if (scene.volumes) {
        outcome.volumeDescription = scene.volumes->describe();
    }
    if (request.estimateOnly) {
        outcome.settings = s;
        return outcome;
    }
    outcome.cpuBeforeBake = processCpuSeconds();
    outcome.summary = bake(scene.bakeScene(), s, request.output, events.progress);
    outcome.cpuOfBake = processCpuSeconds() - outcome.cpuBeforeBake;
    outcome.baked = true;
    if (scene.mipmap && s.region.empty()) {
        // The levels replace the map whole (io/MipMap.h): a kill in between leaves it without them.
        MipMapOptions mip;
        mip.threads = s.threads;
        mip.compression = s.compression;
        mip.compressionLevel = s.compressionLevel;
        mip.cancel = request.cancel;
        outcome.levels = addMipLevels(request.output, mip);
        outcome.summary.fileBytes = outcome.levels->fileBytes;
    }
    if (outcome.summary.surface.hits == 0 && outcome.summary.volume.samples == 0 && (scene.surfaces || scene.volumes)) {
        tell(events.warning, std::string("no light ray met a surface or a volume: the map is empty; check the "
                                         "light's from, to and ") +
                                 (scene.light.type == LightType::Spot ? "fov" : "size"));
    }
    for (const std::string& stale : outcome.summary.removedStaleFiles) {
        tell(events.note, "removed " + stale + ", left by a bake that was killed");
    }
    if (outcome.summary.surface.cappedRays > 0) {
        tell(events.warning, formatted("%llu rays reached the cap of %zu hits; raise map.max_hits",
                                     static_cast<unsigned long long>(outcome.summary.surface.cappedRays),
                                     s.trace.maxHitsPerRay));
    }
    if (outcome.choice && !outcome.choice->met) {
        tell(events.warning, formatted("the map error %.4g is above the requested %g even at %dx%d samples",
                                     outcome.choice->achievedP99, maxError, s.samples, s.samples));
    }
    outcome.settings = s;
    return outcome;
}

void bakeSceneFile(const std::string& scenePath, const std::string& frames, const BakeRequest& request,
                   const BakeEvents& events, const std::function<void(const FrameStart&)>& onFrame,
                   const std::function<void(const BakeOutcome&)>& onBaked)
{
    BakeRequest r = request;
    if (r.sceneName.empty()) {
        r.sceneName = scenePath == "-" ? "standard input" : std::filesystem::path(scenePath).filename().string();
    }
    if (r.output.empty() && !r.estimateOnly) {
        DSM_THROW(ArgumentError, "no output map given");
    }
    const bool checkOutput = !r.output.empty(); // an estimate may go without
    if (frames.empty()) {
        if (namesFrame(r.output)) {
            DSM_THROW(ArgumentError, "-o " << r.output << " names a frame ($F); give the frames with --frames A-B");
        }
        if (checkOutput) {
            checkOutputPath(r.output, {".dtex"}, "maps");
        }
        Scene scene = loadScene(scenePath);
        const BakeOutcome outcome = bakeScene(scene, r, events);
        if (onBaked) {
            onBaked(outcome);
        }
        return;
    }
    FrameRange range;
    try {
        range = parseFrameRange(frames);
    } catch (const ValueError& e) {
        throw ArgumentError(e.what());
    }
    const std::vector<int> list = range.frames();
    if (checkOutput && list.size() > 1 && !namesFrame(r.output)) {
        DSM_THROW(ArgumentError, "-o " << r.output << " is one file for " << list.size()
                                       << " frames; name each frame's map with $F or $F4 (map.$F4.dtex)");
    }
    for (const int f : list) { // every frame's output checked before the first is baked
        if (checkOutput) {
            checkOutputPath(substituteFrame(r.output, f), {".dtex"}, "maps");
        }
    }
    SceneSequence sequence(scenePath);
    if (list.size() > 1 && !sequence.animated() && events.warning) {
        events.warning(formatted("the scene names no frame ($F) in its data paths: the %zu frames are the same map",
                                 list.size()));
    }
    // An animated sequence with a max_error chooses once, from its first, middle and last
    // frames: each one's pilot (an estimate pass of bakeScene, which is where the choice is
    // made), combined into knobs that meet E on all three (combineChoices). Every frame then
    // bakes with them: an animation's knobs do not change from frame to frame.
    if (list.size() > 2 && sequence.animated() && !r.choice && (r.maxError > 0 || sequence.asksForMaxError())) {
        const std::vector<int> sampled = {list.front(), list[list.size() / 2], list.back()};
        std::vector<MaxErrorChoice> choices;
        for (const int f : sampled) {
            BakeRequest pass = r;
            pass.estimateOnly = true;
            pass.output = substituteFrame(r.output, f);
            BakeEvents said;
            if (events.detail) {
                said.detail = [&events, f](const std::string& line) {
                    events.detail(formatted("frame %d: ", f) + line);
                };
            }
            const BakeOutcome o = bakeScene(sequence.load(f), pass, said);
            if (!o.choice) {
                break; // no max_error: nothing to choose
            }
            choices.push_back(*o.choice);
        }
        if (choices.size() == sampled.size()) {
            r.choice = combineChoices(choices);
            r.choiceFrames = sampled;
        }
        sequence.forget(); // the first frame loads as if nothing came before
    }
    for (std::size_t k = 0; k < list.size(); ++k) {
        BakeRequest frame = r;
        frame.output = substituteFrame(r.output, list[k]);
        if (onFrame) {
            FrameStart start;
            start.frame = list[k];
            start.index = k;
            start.count = list.size();
            start.output = frame.output;
            onFrame(start);
        }
        Scene& scene = sequence.load(list[k]);
        if (onFrame && (scene.reusedSurfaces || scene.reusedVolumes)) {
            FrameStart kept;
            kept.frame = list[k];
            kept.index = k;
            kept.count = list.size();
            kept.output = frame.output;
            kept.reusedSurfaces = scene.reusedSurfaces;
            kept.reusedVolumes = scene.reusedVolumes;
            onFrame(kept);
        }
        if (r.choice) {
            frame.choice = r.choice;
            frame.choiceFrames = r.choiceFrames;
        }
        const BakeOutcome outcome = bakeScene(scene, frame, events);
        if (outcome.choice && !r.choice) { // a still sequence: the first frame's choice is every frame's
            r.choice = outcome.choice;
            r.choiceFrames = {list[k]};
        }
        if (onBaked) {
            onBaked(outcome);
        }
    }
}

std::string bakeEstimateJson(const BakeEstimate& estimate)
{
    return json{{"rays", estimate.rays},
                {"pixels", estimate.pixels},
                {"sample_nodes", estimate.sampleNodes},
                {"stored_nodes", estimate.storedNodes},
                {"file_bytes", estimate.fileBytes},
                {"memory_bytes", estimate.memoryBytes}}
        .dump();
}

std::string bakeSummaryJson(const BakeOutcome& o)
{
    const BakeSettings& s = o.settings;
    const BakeSummary& summary = o.summary;
    json j = {{"output", o.output},
              {"resolution", {summary.width, summary.height}},
              {"channels", summary.channels},
              {"samples", s.samples},
              {"min_samples", s.minSamples > 0 && s.minSamples < s.samples ? json(s.minSamples) : json(nullptr)},
              {"refined_pixels", summary.refinedPixels},
              {"epsilon", s.epsilon},
              {"rays", summary.rays},
              {"surface_hits", summary.surface.hits},
              {"volume_samples", summary.volume.samples},
              {"nodes_before_compression", summary.nodesBeforeCompression},
              {"nodes_after_compression", summary.nodesAfterCompression},
              {"max_compression_error", summary.maxCompressionError},
              {"file_bytes", summary.fileBytes},
              {"seconds", summary.seconds},
              {"cpu_seconds", {{"bake", o.cpuOfBake}, {"before_bake", o.cpuBeforeBake}}}};
    if (o.frame) {
        j["frame"] = *o.frame;
        j["reused"] = {{"surfaces", o.reusedSurfaces}, {"volumes", o.reusedVolumes}};
    }
    if (!o.lightFit.empty()) {
        j["light_fit"] = o.lightFit;
    }
    if (o.levels) {
        j["mipmap_levels"] = o.levels->sizes.size();
    }
    if (o.light.type == LightType::Point) {
        j["cube_faces"] = CUBE_FACES; // the resolution is each face's
    }
    if (o.hasVolumes) {
        j["volume_step"] = s.volumeStep;
        j["volume_steps"] = s.volumeSteps.empty() ? json(nullptr) : json(s.volumeSteps);
    }
    if (o.choice) {
        j["max_error"] = {{"requested", o.maxError},
                          {"predicted", o.choice->predicted},
                          {"achieved_p99", o.choice->achievedP99},
                          {"achieved_max", o.choice->achievedMax},
                          {"met", o.choice->met},
                          {"pilot_tiles", o.choice->pilotTiles.size()},
                          {"probes", o.choice->probes},
                          {"camera_probes", o.choice->cameraProbes}};
        if (!o.choiceFrames.empty()) {
            j["max_error"]["chosen_on_frames"] = o.choiceFrames; // a sequence's sampled frames
        }
        if (o.choiceCached) {
            j["max_error"]["cached"] = true; // an earlier run's choice, read beside the output
        }
    }
    return j.dump();
}

} // namespace dsm

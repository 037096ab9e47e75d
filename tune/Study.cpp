#include "tune/Study.h"

#include "tune/PlotScripts.h"

#include "core/Error.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <sys/wait.h>
#include <unistd.h>

namespace dsm {

namespace fs = std::filesystem;
using nlohmann::json;


std::vector<std::size_t> paretoFront(const std::vector<double>& x, const std::vector<double>& y)
{
    std::vector<std::size_t> front;
    for (std::size_t i = 0; i < x.size(); ++i) {
        bool beaten = false;
        for (std::size_t j = 0; j < x.size() && !beaten; ++j) {
            const bool noWorse = x[j] <= x[i] && y[j] <= y[i];
            const bool better = x[j] < x[i] || y[j] < y[i];
            beaten = j != i && noWorse && (better || j < i);
        }
        if (!beaten) {
            front.push_back(i);
        }
    }
    return front;
}

namespace {

std::string describe(int samples, double step, float epsilon, bool hasVolumes, int minSamples = 0)
{
    std::ostringstream os;
    if (minSamples > 0) {
        os << minSamples << "x" << minSamples << " to ";
    }
    os << samples << "x" << samples << " samples";
    if (hasVolumes) {
        os << ", step " << step;
    }
    os << ", epsilon " << epsilon;
    return os.str();
}

json statsJson(const ErrorStats& s) { return {{"max", s.max}, {"mean", s.mean}, {"p99", s.p99}}; }

json filterJson(const PixelFilter& f) { return {{"type", toString(f.type())}, {"width", f.width()}}; }

json settingsJson(const BakeSettings& s, bool hasVolumes)
{
    json j = {{"samples", s.samples}, {"epsilon", s.epsilon}, {"resolution", {s.width, s.height}},
              {"filter", filterJson(s.filter)}, {"seed", s.seed}};
    if (hasVolumes) {
        j["volume_step"] = s.volumeStep;
        if (!s.volumeSteps.empty()) {
            j["volume_steps"] = s.volumeSteps; // per volume; volume_step is the finest
            j["volume_step_auto"] = s.autoVolumeStep;
        }
    }
    return j;
}

std::string findPlotScript(const StudyOptions& options)
{
    if (!options.plotScript.empty()) {
        return options.plotScript;
    }
    return findScript("plot_study.py", "DSM_PLOT_SCRIPT");
}

} // namespace

StudyResult runStudy(const Scene& scene, const StudyOptions& options, const StudyLog& log)
{
    if (options.outputDir.empty()) {
        DSM_THROW(ValueError, "the study needs an output folder (-o DIR)");
    }
    if (scene.light.type == LightType::Point) {
        // Its probes and pilot tiles are of one image; a point light's map has six.
        DSM_THROW(SceneError, scene.path << ": dsm study is not available for point lights yet");
    }
    if (options.referenceSamples < 1 || options.referenceSamples > 64 || options.referenceStepDivisor < 1 ||
        options.probes < 10) {
        DSM_THROW(ValueError, "study options out of range: reference samples " << options.referenceSamples
                                                                                << " (1 to 64), step divisor "
                                                                                << options.referenceStepDivisor
                                                                                << " (>= 1), probes " << options.probes
                                                                                << " (>= 10)");
    }
    const fs::path maps = fs::path(options.outputDir) / "maps";
    std::error_code ec;
    fs::create_directories(maps, ec);
    if (ec) {
        DSM_THROW(IoError, "cannot create the study folder '" << maps.string() << "': " << ec.message());
    }

    StudyResult result;
    result.scene = scene.path;
    result.base = scene.settings;
    result.base.threads = options.threads;
    result.base.metadata.clear();
    result.hasVolumes = scene.volumes != nullptr;
    // Auto volume steps are chosen once; the runs scale them all together (setVolumeStep),
    // and h, the step reported, is the finest of them.
    resolveAutoVolumeSteps(scene.bakeScene(), result.base);
    const BakeSettings& base = result.base;
    const double h = base.volumeStep;

    // Bakes into DIR/maps; a long bake (the references) reports each quarter it finishes.
    auto bakeTo = [&](const BakeSettings& s, const std::string& name, BakeSummary& summary, bool progress = false) {
        const std::string path = (maps / name).string();
        int quarter = 0;
        const BakeProgressCallback report = [&](const BakeProgress& p) {
            const int q = static_cast<int>(4 * p.bucketsDone / std::max<std::size_t>(p.bucketsTotal, 1));
            if (q > quarter && q < 4) {
                quarter = q;
                std::ostringstream os;
                os << "  " << name << ": " << 25 * q << "% after " << std::fixed << std::setprecision(1) << p.seconds
                   << " s";
                log(os.str());
            }
        };
        summary = bake(scene.bakeScene(), s, path, progress ? report : BakeProgressCallback());
        return path;
    };

    // 1. The reference: many more samples, a much finer step, a tiny epsilon, float32 values.
    // Never cheaper than a run it measures: at least the most samples a run has, and a step no
    // coarser than the finest a run takes (what it still cannot resolve, the runs' marks say).
    const int mostRunSamples = options.sceneOnly ? base.samples : std::max(base.samples, 8);
    const int leastDivisor = result.hasVolumes && !options.sceneOnly ? 2 : 1;
    BakeSettings ref = base;
    ref.samples = options.referenceSamples;
    int divisor = options.referenceStepDivisor;
    if (options.referenceMap.empty() && ref.samples < mostRunSamples) {
        ref.samples = std::min(64, mostRunSamples);
        log("reference raised to " + std::to_string(ref.samples) + "x" + std::to_string(ref.samples) +
            " samples: a run has " + std::to_string(mostRunSamples) + "x" + std::to_string(mostRunSamples));
    }
    if (options.referenceMap.empty() && result.hasVolumes && divisor < leastDivisor) {
        divisor = leastDivisor;
        log("reference step made the scene's / " + std::to_string(divisor) + ": a run takes half the scene's step");
    }
    setVolumeStep(ref, h / divisor);
    ref.epsilon = options.referenceEpsilon;
    ref.valueEncoding = ValueEncoding::Float32;
    // Its own jitter, so that a run with as many samples still shows its sampling noise.
    ref.seed = base.seed + 1;
    result.reference = ref;
    BakeSummary summary;
    std::string refPath = options.referenceMap;
    if (refPath.empty()) {
        log("reference: " + describe(ref.samples, ref.volumeStep, ref.epsilon, result.hasVolumes) + " ...");
        refPath = bakeTo(ref, "reference.dtex", summary, true);
        result.referenceSeconds = summary.seconds;
        result.referenceCompressionError = summary.maxCompressionError;
    } else {
        const DeepShadowMap given(refPath);
        if (given.width() != base.width || given.height() != base.height) {
            DSM_THROW(ValueError, "reference " << refPath << " is " << given.width() << " x " << given.height()
                                               << " pixels but the scene's map is " << base.width << " x "
                                               << base.height << ": a reference must be a map of the same light");
        }
        result.referenceMap = refPath;
        log("reference: " + refPath + " (given; its own error is not measured)");
    }

    // 2. Probe points. They keep the reference's values, so the reference is closed after
    // (decoded, a hairy scene's is hundreds of MB).
    const std::size_t wanted = static_cast<std::size_t>(options.probes);
    ProbeRequest request;
    request.lookupFilter = options.lookupFilter;
    request.seed = options.probeSeed;
    request.fineStep = ref.volumeStep;
    request.cameraWanted = scene.camera ? wanted / 2 : 0;
    request.lightWanted = wanted - request.cameraWanted;
    const std::vector<Probe> probes = [&] {
        const DeepShadowMap reference(refPath);
        return makeProbes(scene, reference, request, result.cameraProbes);
    }();
    result.lightProbes = probes.size() - result.cameraProbes;
    if (probes.size() < 10) {
        DSM_THROW(ValueError, scene.path << ": found only " << probes.size()
                                         << " probe points (points the camera sees, or where the light is partly "
                                            "blocked): nothing casts a measurable shadow in the light's view");
    }
    {
        std::ostringstream os;
        if (result.referenceMap.empty()) {
            os << "reference baked in " << std::fixed << std::setprecision(2) << summary.seconds << " s; ";
        }
        os << result.cameraProbes << " probe points from the camera, " << result.lightProbes << " in the light's view";
        log(os.str());
    }
    LookupOptions lookup;
    lookup.filter = options.lookupFilter;

    // 3. The reference's own error: against references of about half its cost.
    auto selfError = [&](BakeSettings s, const std::string& name) {
        BakeSummary half;
        const std::string path = bakeTo(s, name, half, true);
        const DeepShadowMap map(path);
        const ErrorStats e = errorsAgainst(lookUp(map, probes, lookup, nullptr), probes, false);
        if (!options.keepMaps) {
            fs::remove(path, ec);
        }
        return e;
    };
    BakeSettings halfSamples = ref;
    halfSamples.samples = std::max(1, static_cast<int>(std::lround(ref.samples / std::sqrt(2.0))));
    if (result.referenceMap.empty()) {
        result.selfErrorSamples = selfError(halfSamples, "reference_half_samples.dtex");
        result.halfSamples = halfSamples.samples;
        if (result.hasVolumes) {
            BakeSettings doubleStep = ref;
            setVolumeStep(doubleStep, 2.0 * ref.volumeStep);
            result.selfErrorStep = selfError(doubleStep, "reference_double_step.dtex");
        }
    }
    if (result.referenceMap.empty()) {
        std::ostringstream os;
        os << "reference self-check: p99 " << result.selfErrorSamples.p99 << " against " << halfSamples.samples << "x"
           << halfSamples.samples << " samples";
        if (result.hasVolumes) {
            os << ", p99 " << result.selfErrorStep.p99 << " against twice its step";
        }
        log(os.str());
    }

    // 4. The runs: each knob alone around the scene's settings, then a coarse joint grid.
    std::vector<StudyRun> plan;
    // The scene's own adaptive sampling, if it has it, is its "scene" run; other runs are uniform.
    const int sceneMin = base.minSamples > 0 && base.minSamples < base.samples ? base.minSamples : 0;
    auto add = [&](const char* knob, int samples, double step, float epsilon, int minSamples = 0) {
        for (const StudyRun& r : plan) {
            if (r.samples == samples && r.volumeStep == step && r.epsilon == epsilon && r.minSamples == minSamples) {
                return;
            }
        }
        StudyRun r;
        r.knob = knob;
        r.samples = samples;
        r.minSamples = minSamples;
        r.volumeStep = step;
        r.epsilon = epsilon;
        plan.push_back(r);
    };
    add("scene", base.samples, h, base.epsilon, sceneMin);
    for (const int n : {1, 2, 4, 8}) {
        if (options.sceneOnly) {
            break;
        }
        add("samples", n, h, base.epsilon);
    }
    if (result.hasVolumes && !options.sceneOnly) { // the step means nothing without volumes
        for (const double f : {4.0, 2.0, 1.0, 0.5}) {
            add("volume_step", base.samples, f * h, base.epsilon);
        }
    }
    for (const float e : {0.1f, 0.05f, 0.02f, 0.01f, 0.005f, 0.002f}) {
        if (options.sceneOnly) {
            break;
        }
        add("epsilon", base.samples, h, e);
    }
    // Adaptive sampling against the uniform 4x4 and 8x8 runs above, at the scene's epsilon
    // (which is also the spread that refines a pixel).
    for (const auto& [from, to] : {std::pair<int, int>{1, 4}, {2, 8}, {1, 8}}) {
        if (options.sceneOnly) {
            break;
        }
        add("adaptive", to, h, base.epsilon, from);
    }
    if (!options.quick && !options.sceneOnly) {
        const std::vector<double> steps =
            result.hasVolumes ? std::vector<double>{2.0, 1.0, 0.5} : std::vector<double>{1.0};
        for (const int n : {2, 4, 8}) {
            for (const double f : steps) {
                for (const float e : {0.02f, 0.005f}) {
                    add("grid", n, f * h, e);
                }
            }
        }
    }

    for (std::size_t i = 0; i < plan.size(); ++i) {
        StudyRun& run = plan[i];
        BakeSettings s = base;
        s.samples = run.samples;
        s.minSamples = run.minSamples;
        setVolumeStep(s, run.volumeStep);
        s.epsilon = run.epsilon;
        useFloat32IfEpsilonIsBelowHalfRounding(s);
        char name[32];
        std::snprintf(name, sizeof name, "run_%03zu.dtex", i);
        if (i == 0) {
            bakeTo(s, name, summary); // untimed: the first bake after the references pays for warming up
        }
        const std::string path = bakeTo(s, name, summary);
        run.bakeSeconds = summary.seconds;
        run.fileBytes = summary.fileBytes;
        run.nodes = summary.nodesAfterCompression;
        run.refinedPixels = summary.refinedPixels;
        {
            const DeepShadowMap map(path);
            const auto values = lookUp(map, probes, lookup, &run.lookupNs);
            run.mapError = errorsAgainst(values, probes, false);
            run.shadowError = errorsAgainst(values, probes, true);
        }
        if (!options.keepMaps) {
            fs::remove(path, ec);
        }
        std::ostringstream os;
        os << "run " << i + 1 << "/" << plan.size() << " (" << run.knob << "): "
           << describe(run.samples, run.volumeStep, run.epsilon, result.hasVolumes, run.minSamples) << ": "
           << std::fixed
           << std::setprecision(2) << run.bakeSeconds << " s, " << std::setprecision(1)
           << double(run.fileBytes) / 1048576.0 << " MiB; map error p99 " << std::setprecision(4) << run.mapError.p99
           << " (max " << run.mapError.max << "), shadow error p99 " << run.shadowError.p99;
        log(os.str());
    }
    result.runs = std::move(plan);
    if (result.referenceMap.empty()) {
        result.referenceOwnError =
            std::max(result.selfErrorSamples.p99, result.hasVolumes ? result.selfErrorStep.p99 : 0.0);
    }
    result.pareto = rankRuns(result.runs, result.referenceOwnError);
    if (!options.keepMaps) { // the runs' maps went as they were measured
        if (result.referenceMap.empty()) {
            fs::remove(refPath, ec);
        }
        fs::remove(maps, ec); // only if empty: a folder the user filled stays
    }
    return result;
}

std::vector<std::size_t> rankRuns(std::vector<StudyRun>& runs, double referenceOwnError)
{
    std::vector<double> seconds, errors;
    for (StudyRun& r : runs) {
        r.belowReferenceError = r.mapError.p99 < referenceOwnError;
        seconds.push_back(r.bakeSeconds);
        errors.push_back(std::max(r.mapError.p99, referenceOwnError));
    }
    return paretoFront(seconds, errors);
}

void writeStudy(const StudyResult& result, const StudyOptions& options, const StudyLog& log)
{
    const fs::path dir(options.outputDir);
    json j;
    j["scene"] = result.scene;
    j["base"] = settingsJson(result.base, result.hasVolumes);
    json ref;
    if (result.referenceMap.empty()) {
        ref = settingsJson(result.reference, result.hasVolumes);
        ref["bake_seconds"] = result.referenceSeconds;
        ref["compression_error"] = result.referenceCompressionError;
        ref["own_error"] = result.referenceOwnError;
        ref["self_error"] = {{"half_samples", statsJson(result.selfErrorSamples)}};
        ref["self_error"]["half_samples"]["samples"] = result.halfSamples;
        if (result.hasVolumes) {
            ref["self_error"]["double_step"] = statsJson(result.selfErrorStep);
        }
    } else {
        ref = {{"file", result.referenceMap}, {"self_error", nullptr}, {"own_error", nullptr}};
    }
    j["reference"] = ref;
    j["lookup"] = {{"filter", filterJson(options.lookupFilter)}, {"bias", 0.0}};
    j["probes"] = {{"camera", result.cameraProbes}, {"light", result.lightProbes}};
    json runs = json::array();
    for (const StudyRun& r : result.runs) {
        json run = {{"knob", r.knob},
                    {"samples", r.samples},
                    {"epsilon", r.epsilon},
                    {"resolution", {result.base.width, result.base.height}},
                    {"filter", filterJson(result.base.filter)},
                    {"bake_seconds", r.bakeSeconds},
                    {"file_bytes", r.fileBytes},
                    {"nodes", r.nodes},
                    {"lookup_ns", r.lookupNs},
                    {"map_error", statsJson(r.mapError)},
                    {"shadow_error", statsJson(r.shadowError)}};
        run["volume_step"] = result.hasVolumes ? json(r.volumeStep) : json(nullptr);
        run["min_samples"] = r.minSamples > 0 ? json(r.minSamples) : json(nullptr);
        run["refined_pixels"] = r.minSamples > 0 ? json(r.refinedPixels) : json(nullptr);
        run["below_reference_error"] = r.belowReferenceError;
        runs.push_back(run);
    }
    j["runs"] = runs;
    j["pareto"] = result.pareto;
    auto writeText = [&](const fs::path& path, const std::string& text) {
        const fs::path tmp = path.string() + ".tmp";
        {
            std::ofstream out(tmp);
            out << text;
            if (!out.flush()) {
                std::error_code ignored;
                fs::remove(tmp, ignored);
                DSM_THROW(IoError, "cannot write '" << tmp.string() << "'");
            }
        }
        std::error_code ec;
        fs::rename(tmp, path, ec);
        if (ec) {
            std::error_code ignored;
            fs::remove(tmp, ignored);
            DSM_THROW(IoError, "cannot write '" << path.string() << "': " << ec.message());
        }
    };
    writeText(dir / "study.json", j.dump(2) + "\n");

    std::ostringstream csv;
    csv << "run,knob,samples,volume_step,epsilon,width,height,filter,filter_width,bake_seconds,file_bytes,nodes,"
           "lookup_ns,map_error_max,map_error_mean,map_error_p99,shadow_error_max,shadow_error_mean,"
           "shadow_error_p99,pareto,min_samples,refined_pixels,below_reference_error\n";
    csv << std::setprecision(9);
    for (std::size_t i = 0; i < result.runs.size(); ++i) {
        const StudyRun& r = result.runs[i];
        const bool front = std::find(result.pareto.begin(), result.pareto.end(), i) != result.pareto.end();
        csv << i << "," << r.knob << "," << r.samples << ",";
        if (result.hasVolumes) {
            csv << r.volumeStep;
        }
        csv << "," << r.epsilon << "," << result.base.width << "," << result.base.height << ","
            << toString(result.base.filter.type()) << "," << result.base.filter.width() << "," << r.bakeSeconds << ","
            << r.fileBytes << "," << r.nodes << "," << r.lookupNs << "," << r.mapError.max << "," << r.mapError.mean
            << "," << r.mapError.p99 << "," << r.shadowError.max << "," << r.shadowError.mean << ","
            << r.shadowError.p99 << "," << (front ? 1 : 0) << ",";
        if (r.minSamples > 0) {
            csv << r.minSamples << "," << r.refinedPixels;
        } else {
            csv << ",";
        }
        csv << "," << (r.belowReferenceError ? 1 : 0) << "\n";
    }
    writeText(dir / "study.csv", csv.str());

    const std::string script = findPlotScript(options);
    if (script.empty()) {
        log("note: pareto.png not drawn: scripts/plot_study.py not found (set DSM_PLOT_SCRIPT)");
        return;
    }
    const int status = runPython(script, {(dir / "study.json").string(), (dir / "pareto.png").string()});
    if (status != 0) {
        log("note: pareto.png not drawn: " + script + " exited with status " + std::to_string(status) +
            (status == 3 ? " (matplotlib is missing: on Debian, apt-get install python3-matplotlib)" : ""));
    }
}

std::string studyTable(const StudyResult& r)
{
    std::ostringstream os;
    char line[256];
    std::snprintf(line, sizeof line, "%3s %-12s %7s %9s %8s %8s %9s %10s %8s %9s %9s %9s %s\n", "#", "knob", "samples",
                  "step", "epsilon", "bake s", "MiB", "nodes", "ns/look", "map p99", "map max", "shdw mean", "");
    os << line;
    for (std::size_t i = 0; i < r.runs.size(); ++i) {
        const StudyRun& run = r.runs[i];
        const bool front = std::find(r.pareto.begin(), r.pareto.end(), i) != r.pareto.end();
        char step[32] = "-";
        if (r.hasVolumes) {
            std::snprintf(step, sizeof step, "%.4g", run.volumeStep);
        }
        char samples[16];
        if (run.minSamples > 0) {
            std::snprintf(samples, sizeof samples, "%d-%d", run.minSamples, run.samples);
        } else {
            std::snprintf(samples, sizeof samples, "%d", run.samples);
        }
        std::snprintf(line, sizeof line, "%3zu %-12s %7s %9s %8.4g %8.2f %9.2f %10llu %8.0f %9.5f %9.5f %9.5f %s\n", i,
                      run.knob.c_str(), samples, step, double(run.epsilon), run.bakeSeconds,
                      double(run.fileBytes) / 1048576.0, static_cast<unsigned long long>(run.nodes), run.lookupNs,
                      run.mapError.p99, run.mapError.max, run.shadowError.mean,
                      front && run.belowReferenceError ? "pareto, below the reference's error"
                      : front                          ? "pareto"
                      : run.belowReferenceError        ? "below the reference's error"
                                                       : "");
        os << line;
    }
    if (!r.referenceMap.empty()) {
        os << "reference: " << r.referenceMap << " (given; its own error not measured)\n";
        return os.str();
    }
    std::snprintf(line, sizeof line,
                  "reference: %dx%d samples%s, epsilon %g, %.2f s; its own error (p99) %.5f against %dx%d samples",
                  r.reference.samples, r.reference.samples,
                  r.hasVolumes ? (", step " + std::to_string(r.reference.volumeStep)).c_str() : "",
                  double(r.reference.epsilon), r.referenceSeconds, r.selfErrorSamples.p99, r.halfSamples,
                  r.halfSamples);
    os << line;
    if (r.hasVolumes) {
        std::snprintf(line, sizeof line, ", %.5f against twice the step", r.selfErrorStep.p99);
        os << line;
    }
    os << "\n";
    return os.str();
}

} // namespace dsm

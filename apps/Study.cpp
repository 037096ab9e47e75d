#include "apps/Study.h"

#include "apps/Renderer.h"
#include "apps/TracedLight.h"
#include "core/Error.h"
#include "core/ProductMerge.h"
#include "core/SceneBounds.h"
#include "core/SurfaceTransmittance.h"
#include "io/Half.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <random>
#include <sstream>
#include <sys/wait.h>
#include <unistd.h>

namespace dsm {

namespace fs = std::filesystem;
using nlohmann::json;

ErrorStats ErrorStats::of(std::vector<double> errors)
{
    ErrorStats s;
    if (errors.empty()) {
        return s;
    }
    double sum = 0.0;
    for (const double e : errors) {
        sum += e;
        s.max = std::max(s.max, e);
    }
    s.mean = sum / double(errors.size());
    // The nearest-rank 99th percentile: the smallest error at least 99% of the points reach.
    const std::size_t rank = static_cast<std::size_t>(std::ceil(0.99 * double(errors.size())));
    const std::size_t k = std::max<std::size_t>(rank, 1) - 1;
    std::nth_element(errors.begin(), errors.begin() + static_cast<std::ptrdiff_t>(k), errors.end());
    s.p99 = errors[k];
    return s;
}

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

// A point where shadows matter, what the light's own ray gives there (traced, at the
// reference's volume step) and what the reference map gives.
struct Probe
{
    Vec3 point;
    bool fromCamera = false;
    float traced[3] = {1, 1, 1};
    std::array<float, 3> reference{};
};

double largestDifference(const std::array<float, 3>& a, const float* b)
{
    double d = 0.0;
    for (int c = 0; c < 3; ++c) {
        d = std::max(d, std::abs(double(a[c]) - double(b[c])));
    }
    return d;
}

double grey(const TransmittanceFunction& f, std::size_t i)
{
    double sum = 0.0;
    for (int c = 0; c < f.channels(); ++c) {
        sum += f.value(i, c);
    }
    return sum / f.channels();
}

// Finds the probe points. Candidates are gathered first and looked up in the reference in
// tile order: a reference of a hairy scene is hundreds of MB, and random lookups would
// decode a tile each.
class ProbeMaker
{
public:
    ProbeMaker(const Scene& scene, const DeepShadowMap& reference, const StudyOptions& options, double fineStep)
        : mScene(scene), mReference(reference), mTraced(scene, reference.width(), reference.height()),
          mRng(options.probeSeed)
    {
        mLookup.filter = options.lookupFilter;
        if (scene.surfaces) {
            mTracer = scene.surfaces->makeSurfaceTracer();
        }
        if (scene.volumes) {
            mMarcher = scene.volumes->makeMarcher(fineStep);
        }
        mClip = rayStartBounds(scene.surfaces.get(), scene.volumes.get(), mClipLo, mClipHi);
    }

    // @a cameraWanted points the camera sees and up to @a lightWanted in the light's view
    // where the reference is partly shadowed, in tile order.
    std::vector<Probe> make(std::size_t cameraWanted, std::size_t lightWanted, std::size_t& cameraCount)
    {
        std::vector<Candidate> candidates;
        cameraPoints(cameraWanted, candidates);
        lightPoints(20 * lightWanted, candidates);
        const LightProjection& light = mTraced.light();
        const int tw = static_cast<int>(mReference.header().tileWidth);
        const int th = static_cast<int>(mReference.header().tileHeight);
        for (Candidate& c : candidates) {
            const auto r = light.project(c.point);
            c.inside = r.valid && r.x >= 0 && r.y >= 0 && r.x < light.width() && r.y < light.height();
            c.tile = c.inside ? (static_cast<std::uint64_t>(r.y) / th) << 32 | (static_cast<std::uint64_t>(r.x) / tw) : 0;
        }
        std::stable_sort(candidates.begin(), candidates.end(),
                         [](const Candidate& a, const Candidate& b) { return a.tile < b.tile; });
        for (Candidate& c : candidates) {
            if (c.inside) {
                c.reference = mReference.visibilityRgb(c.point, mLookup, mContext);
            }
        }
        // The first lightWanted partly shadowed light points in the order they were drawn.
        std::vector<Candidate*> partial;
        for (Candidate& c : candidates) {
            const double v = (c.reference[0] + c.reference[1] + c.reference[2]) / 3.0;
            if (c.inside && !c.fromCamera && v >= 0.01 && v <= 0.99) {
                partial.push_back(&c);
            }
        }
        std::sort(partial.begin(), partial.end(), [](const Candidate* a, const Candidate* b) { return a->order < b->order; });
        for (std::size_t i = 0; i < partial.size() && i < lightWanted; ++i) {
            partial[i]->keep = true;
        }
        std::vector<Probe> probes;
        cameraCount = 0;
        for (Candidate& c : candidates) {
            if (!(c.inside && (c.fromCamera || c.keep))) {
                continue;
            }
            Probe p;
            p.point = c.point;
            p.fromCamera = c.fromCamera;
            p.reference = c.reference;
            const auto r = light.project(c.point);
            mTraced.visibility(r.x, r.y, r.depth, 0.0, mTracer.get(), mMarcher.get(), mBuilder, mScratch, p.traced);
            cameraCount += c.fromCamera;
            probes.push_back(p);
        }
        return probes;
    }

private:
    struct Candidate
    {
        Vec3 point;
        bool fromCamera = false, inside = false, keep = false;
        std::size_t order = 0;
        std::uint64_t tile = 0;
        std::array<float, 3> reference{};
    };

    // Points the camera sees, drawn in proportion to what they add to its image: a depth
    // where the camera ray's transmittance crosses a uniform level between 1 and its end
    // value, on a surface (moved two map pixels towards the light, off the surface's own
    // step) or inside a volume.
    void cameraPoints(std::size_t wanted, std::vector<Candidate>& out)
    {
        if (!mScene.camera || wanted == 0) {
            return;
        }
        const PinholeCamera camera(*mScene.camera);
        std::uniform_real_distribution<double> unit(0.0, 1.0);
        std::vector<SurfaceHit> hits;
        std::size_t found = 0;
        for (std::size_t attempt = 0; attempt < 50 * wanted && found < wanted; ++attempt) {
            const Ray ray = camera.ray(unit(mRng) * camera.width, unit(mRng) * camera.height);
            TransmittanceFunction seen(3);
            if (mTracer) {
                mTracer->trace(&ray, 1, &hits);
                seen = surfaceTransmittance(hits, 3);
            }
            if (mMarcher) {
                mMarcher->march(ray, mBuilder);
                seen = multiply(seen, mBuilder.finish());
            }
            const double level = unit(mRng);
            if (seen.empty() || 1.0 - grey(seen, seen.size() - 1) < 1e-3) {
                continue; // the ray sees (almost) nothing
            }
            const double end = grey(seen, seen.size() - 1);
            const double u = end + (1.0 - end) * level;
            for (std::size_t i = 1; i < seen.size(); ++i) {
                const double g0 = grey(seen, i - 1), g1 = grey(seen, i);
                if (g1 > u) {
                    continue;
                }
                const double z0 = seen.depth(i - 1), z1 = seen.depth(i);
                Candidate c;
                c.fromCamera = true;
                c.order = out.size();
                if (z0 == z1) {
                    c.point = offTheSurface(ray.at(z1));
                } else {
                    const double f = g0 > g1 ? (g0 - u) / (g0 - g1) : 0.0;
                    c.point = ray.at(z0 + f * (z1 - z0));
                }
                out.push_back(c);
                ++found;
                break;
            }
        }
    }

    // Candidates in the light's view: uniform along random light rays through the scene's
    // bounds (make() keeps those the reference shows partly shadowed).
    void lightPoints(std::size_t count, std::vector<Candidate>& out)
    {
        const LightProjection& light = mTraced.light();
        std::uniform_real_distribution<double> unit(0.0, 1.0);
        for (std::size_t attempt = 0, found = 0; attempt < 10 * count && found < count; ++attempt) {
            Ray ray = light.ray(unit(mRng) * light.width(), unit(mRng) * light.height());
            if (mClip && !ray.clipToBox(mClipLo, mClipHi)) {
                continue;
            }
            if (!(ray.tMax > ray.tMin) || !std::isfinite(ray.tMax - ray.tMin)) {
                continue;
            }
            Candidate c;
            c.point = ray.at(ray.tMin + unit(mRng) * (ray.tMax - ray.tMin));
            c.order = out.size();
            out.push_back(c);
            ++found;
        }
    }

    Vec3 offTheSurface(const Vec3& p) const
    {
        const LightProjection& light = mTraced.light();
        const auto r = light.project(p);
        if (!r.valid) {
            return p;
        }
        const Ray a = light.ray(r.x, r.y), b = light.ray(r.x + 1.0, r.y);
        const double pixel = length(a.at(a.tAtDepth(r.depth)) - b.at(b.tAtDepth(r.depth)));
        return p - normalize(a.direction) * (2.0 * pixel);
    }

    const Scene& mScene;
    const DeepShadowMap& mReference;
    TracedLight mTraced;
    std::mt19937_64 mRng;
    LookupOptions mLookup;
    LookupContext mContext;
    std::unique_ptr<SurfaceTracer> mTracer;
    std::unique_ptr<VolumeMarcher> mMarcher;
    VolumeTransmittanceBuilder mBuilder{3};
    TransmittanceFunction mScratch{3};
    Vec3 mClipLo, mClipHi;
    bool mClip = false;
};

// A map's lookups at every probe, with the study's filter.
std::vector<std::array<float, 3>> lookUp(const DeepShadowMap& map, const std::vector<Probe>& probes,
                                         const LookupOptions& lookup, double* nsPerLookup)
{
    LookupContext context;
    std::vector<std::array<float, 3>> values(probes.size());
    for (std::size_t i = 0; i < probes.size(); ++i) {
        values[i] = map.visibilityRgb(probes[i].point, lookup, context);
    }
    if (nsPerLookup && !probes.empty()) {
        // Warm: the pass above loaded the tiles. Passes until 50 ms have gone by.
        const auto start = std::chrono::steady_clock::now();
        std::size_t passes = 0;
        double seconds = 0.0;
        float sink = 0.0f;
        do {
            for (const Probe& p : probes) {
                sink += map.visibilityRgb(p.point, lookup, context)[0];
            }
            ++passes;
            seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        } while (seconds < 0.05);
        *nsPerLookup = 1e9 * seconds / double(passes * probes.size());
        volatile float keep = sink; // the lookups are not dead code
        (void)keep;
    }
    return values;
}

ErrorStats errorsAgainst(const std::vector<std::array<float, 3>>& values, const std::vector<Probe>& probes,
                         bool againstTraced)
{
    std::vector<double> e(values.size());
    for (std::size_t i = 0; i < values.size(); ++i) {
        e[i] = largestDifference(values[i], againstTraced ? probes[i].traced : probes[i].reference.data());
    }
    return ErrorStats::of(std::move(e));
}

std::string describe(int samples, double step, float epsilon, bool hasVolumes)
{
    std::ostringstream os;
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
    }
    return j;
}

std::string findPlotScript(const StudyOptions& options)
{
    if (!options.plotScript.empty()) {
        return options.plotScript;
    }
    if (const char* env = std::getenv("DSM_PLOT_SCRIPT")) {
        return env;
    }
    std::error_code ec;
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    if (!ec) {
        const fs::path installed = exe.parent_path().parent_path() / "share" / "dsm" / "plot_study.py";
        if (fs::exists(installed, ec)) {
            return installed.string();
        }
    }
#ifdef DSM_SOURCE_DIR
    const fs::path source = fs::path(DSM_SOURCE_DIR) / "scripts" / "plot_study.py";
    if (fs::exists(source, ec)) {
        return source.string();
    }
#endif
    return {};
}

// Runs `python script args...` and returns its exit status (127 if it could not start).
int runPython(const std::string& script, const std::vector<std::string>& args)
{
    std::string python = "python3";
    if (const char* env = std::getenv("DSM_PYTHON")) {
        python = env;
    } else if (::access("/usr/bin/python3", X_OK) == 0) {
        python = "/usr/bin/python3"; // Debian's, with Debian's matplotlib
    }
    std::vector<std::string> all{python, script};
    all.insert(all.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (std::string& a : all) {
        argv.push_back(a.data());
    }
    argv.push_back(nullptr);
    std::fflush(nullptr);
    const pid_t pid = ::fork();
    if (pid < 0) {
        return 127;
    }
    if (pid == 0) {
        ::execvp(argv[0], argv.data());
        std::fprintf(stderr, "dsm: cannot run %s: %s\n", argv[0], std::strerror(errno));
        ::_exit(127);
    }
    int status = 0;
    while (::waitpid(pid, &status, 0) < 0) {
        if (errno != EINTR) {
            return 127;
        }
    }
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
}

} // namespace

StudyResult runStudy(const Scene& scene, const StudyOptions& options, const StudyLog& log)
{
    if (options.outputDir.empty()) {
        DSM_THROW(ValueError, "the study needs an output folder (-o DIR)");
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
    BakeSettings ref = base;
    ref.samples = options.referenceSamples;
    ref.volumeStep = h / options.referenceStepDivisor;
    ref.epsilon = options.referenceEpsilon;
    ref.valueEncoding = ValueEncoding::Float32;
    // Its own jitter, so that a run with as many samples still shows its sampling noise.
    ref.seed = base.seed + 1;
    result.reference = ref;
    log("reference: " + describe(ref.samples, ref.volumeStep, ref.epsilon, result.hasVolumes) + " ...");
    BakeSummary summary;
    const std::string refPath = bakeTo(ref, "reference.dtex", summary, true);
    result.referenceSeconds = summary.seconds;
    result.referenceCompressionError = summary.maxCompressionError;
    const DeepShadowMap reference(refPath);

    // 2. Probe points.
    ProbeMaker maker(scene, reference, options, ref.volumeStep);
    const std::size_t wanted = static_cast<std::size_t>(options.probes);
    const std::size_t cameraWanted = scene.camera ? wanted / 2 : 0;
    const std::vector<Probe> probes = maker.make(cameraWanted, wanted - cameraWanted, result.cameraProbes);
    result.lightProbes = probes.size() - result.cameraProbes;
    if (probes.size() < 10) {
        DSM_THROW(ValueError, scene.path << ": found only " << probes.size()
                                         << " probe points (points the camera sees, or where the light is partly "
                                            "blocked): nothing casts a measurable shadow in the light's view");
    }
    {
        std::ostringstream os;
        os << "reference baked in " << std::fixed << std::setprecision(2) << summary.seconds << " s; "
           << result.cameraProbes << " probe points from the camera, " << result.lightProbes << " in the light's view";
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
    result.selfErrorSamples = selfError(halfSamples, "reference_half_samples.dtex");
    result.halfSamples = halfSamples.samples;
    if (result.hasVolumes) {
        BakeSettings doubleStep = ref;
        doubleStep.volumeStep = 2.0 * ref.volumeStep;
        result.selfErrorStep = selfError(doubleStep, "reference_double_step.dtex");
    }
    {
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
    auto add = [&](const char* knob, int samples, double step, float epsilon) {
        for (const StudyRun& r : plan) {
            if (r.samples == samples && r.volumeStep == step && r.epsilon == epsilon) {
                return;
            }
        }
        StudyRun r;
        r.knob = knob;
        r.samples = samples;
        r.volumeStep = step;
        r.epsilon = epsilon;
        plan.push_back(r);
    };
    add("scene", base.samples, h, base.epsilon);
    for (const int n : {1, 2, 4, 8}) {
        add("samples", n, h, base.epsilon);
    }
    if (result.hasVolumes) { // the step means nothing without volumes
        for (const double f : {4.0, 2.0, 1.0, 0.5}) {
            add("volume_step", base.samples, f * h, base.epsilon);
        }
    }
    for (const float e : {0.1f, 0.05f, 0.02f, 0.01f, 0.005f, 0.002f}) {
        add("epsilon", base.samples, h, e);
    }
    if (!options.quick) {
        const std::vector<double> steps = result.hasVolumes ? std::vector<double>{2.0, 1.0, 0.5} : std::vector<double>{1.0};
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
        s.volumeStep = run.volumeStep;
        s.epsilon = run.epsilon;
        if (s.valueEncoding == ValueEncoding::Float16 && run.epsilon < HALF_ROUNDING_IN_UNIT_INTERVAL) {
            s.valueEncoding = ValueEncoding::Float32; // float16 cannot keep within this epsilon
        }
        char name[32];
        std::snprintf(name, sizeof name, "run_%03zu.dtex", i);
        const std::string path = bakeTo(s, name, summary);
        run.bakeSeconds = summary.seconds;
        run.fileBytes = summary.fileBytes;
        run.nodes = summary.nodesAfterCompression;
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
           << describe(run.samples, run.volumeStep, run.epsilon, result.hasVolumes) << ": " << std::fixed
           << std::setprecision(2) << run.bakeSeconds << " s, " << std::setprecision(1)
           << double(run.fileBytes) / 1048576.0 << " MiB; map error p99 " << std::setprecision(4) << run.mapError.p99
           << " (max " << run.mapError.max << "), shadow error p99 " << run.shadowError.p99;
        log(os.str());
    }
    result.runs = std::move(plan);
    std::vector<double> seconds, errors;
    for (const StudyRun& r : result.runs) {
        seconds.push_back(r.bakeSeconds);
        errors.push_back(r.mapError.p99);
    }
    result.pareto = paretoFront(seconds, errors);
    return result;
}

void writeStudy(const StudyResult& result, const StudyOptions& options, const StudyLog& log)
{
    const fs::path dir(options.outputDir);
    json j;
    j["scene"] = result.scene;
    j["base"] = settingsJson(result.base, result.hasVolumes);
    json ref = settingsJson(result.reference, result.hasVolumes);
    ref["bake_seconds"] = result.referenceSeconds;
    ref["compression_error"] = result.referenceCompressionError;
    ref["self_error"] = {{"half_samples", statsJson(result.selfErrorSamples)}};
    ref["self_error"]["half_samples"]["samples"] = result.halfSamples;
    if (result.hasVolumes) {
        ref["self_error"]["double_step"] = statsJson(result.selfErrorStep);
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
                DSM_THROW(IoError, "cannot write '" << tmp.string() << "'");
            }
        }
        std::error_code ec;
        fs::rename(tmp, path, ec);
        if (ec) {
            DSM_THROW(IoError, "cannot write '" << path.string() << "': " << ec.message());
        }
    };
    writeText(dir / "study.json", j.dump(2) + "\n");

    std::ostringstream csv;
    csv << "run,knob,samples,volume_step,epsilon,width,height,filter,filter_width,bake_seconds,file_bytes,nodes,"
           "lookup_ns,map_error_max,map_error_mean,map_error_p99,shadow_error_max,shadow_error_mean,"
           "shadow_error_p99,pareto\n";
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
            << r.shadowError.p99 << "," << (front ? 1 : 0) << "\n";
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
        std::snprintf(line, sizeof line, "%3zu %-12s %7d %9s %8.4g %8.2f %9.2f %10llu %8.0f %9.5f %9.5f %9.5f %s\n", i,
                      run.knob.c_str(), run.samples, step, double(run.epsilon), run.bakeSeconds,
                      double(run.fileBytes) / 1048576.0, static_cast<unsigned long long>(run.nodes), run.lookupNs,
                      run.mapError.p99, run.mapError.max, run.shadowError.mean, front ? "pareto" : "");
        os << line;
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

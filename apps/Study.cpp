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
#include <map>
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
    /// Probes inside the raster rectangles @a rects only (equally many in each, for rects of
    /// one size), or anywhere in the map when there are none.
    ProbeMaker(const Scene& scene, const DeepShadowMap& reference, const StudyOptions& options, double fineStep,
               std::vector<BakeSettings::Region> rects = {})
        : mScene(scene), mReference(reference), mTraced(scene, reference.width(), reference.height()),
          mRng(options.probeSeed), mRects(std::move(rects))
    {
        if (mRects.empty()) {
            mRects.push_back({0, 0, reference.width(), reference.height()});
        }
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
            c.inside = false;
            for (const BakeSettings::Region& rect : mRects) {
                c.inside = c.inside || (r.valid && r.x >= rect.x0 && r.y >= rect.y0 && r.x < rect.x1 && r.y < rect.y1);
            }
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
            const BakeSettings::Region& rect = mRects[attempt % mRects.size()];
            Ray ray = light.ray(rect.x0 + unit(mRng) * (rect.x1 - rect.x0), rect.y0 + unit(mRng) * (rect.y1 - rect.y0));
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
    std::vector<BakeSettings::Region> mRects;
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
    std::vector<char*> argv; // built before fork: the child must not allocate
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
        // Only async-signal-safe calls between fork and exec: the bake's threads exist.
        ::execvp(argv[0], argv.data());
        static const char message[] = "dsm: cannot start Python for the Pareto picture\n";
        [[maybe_unused]] const ssize_t written = ::write(2, message, sizeof message - 1);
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
        if (i == 0) {
            bakeTo(s, name, summary); // untimed: the first bake after the references pays for warming up
        }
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

// ---- dsm bake --max-error ---------------------------------------------------------------

namespace dsm {

namespace {

// Up to PILOT_TILES tiles drawn without replacement in proportion to how many random points
// of the light's view in them are partly shadowed (traced transmittance between 0.01 and
// 0.99): probes uniform in them then follow the distribution `dsm study`'s light probes have
// over the whole map. Empty if no point is partly shadowed.
constexpr int PILOT_TILES = 8;

std::vector<int> pilotTiles(const Scene& scene, const BakeSettings& base)
{
    const TracedLight traced(scene, base.width, base.height);
    const LightProjection& light = traced.light();
    std::unique_ptr<SurfaceTracer> tracer = scene.surfaces ? scene.surfaces->makeSurfaceTracer() : nullptr;
    std::unique_ptr<VolumeMarcher> marcher = scene.volumes ? scene.volumes->makeMarcher(base.volumeStep / 2) : nullptr;
    VolumeTransmittanceBuilder builder(3);
    TransmittanceFunction scratch(3);
    Vec3 lo, hi;
    const bool clip = rayStartBounds(scene.surfaces.get(), scene.volumes.get(), lo, hi);
    const int t = base.tileSize;
    const int tilesX = (base.width + t - 1) / t, tilesY = (base.height + t - 1) / t;
    std::vector<double> partial(static_cast<std::size_t>(tilesX) * tilesY, 0.0);
    std::mt19937_64 rng(12345);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    const std::size_t points = std::min<std::size_t>(20000, 16 * partial.size());
    for (std::size_t i = 0; i < points; ++i) {
        const double x = unit(rng) * base.width, y = unit(rng) * base.height;
        Ray ray = light.ray(x, y);
        if (clip && !ray.clipToBox(lo, hi)) {
            continue;
        }
        if (!(ray.tMax > ray.tMin) || !std::isfinite(ray.tMax - ray.tMin)) {
            continue;
        }
        const double depth = ray.depth(ray.tMin + unit(rng) * (ray.tMax - ray.tMin));
        float v[3];
        traced.visibility(x, y, depth, 0.0, tracer.get(), marcher.get(), builder, scratch, v);
        const double g = (v[0] + v[1] + v[2]) / 3.0;
        if (g >= 0.01 && g <= 0.99) {
            partial[static_cast<std::size_t>(int(y) / t) * tilesX + static_cast<std::size_t>(int(x) / t)] += 1.0;
        }
    }
    std::vector<int> tiles;
    for (int k = 0; k < PILOT_TILES; ++k) {
        double total = 0.0;
        for (const double p : partial) {
            total += p;
        }
        if (!(total > 0.0)) {
            break;
        }
        double u = unit(rng) * total;
        std::size_t pick = 0;
        while (pick + 1 < partial.size() && (u -= partial[pick]) >= 0.0) {
            ++pick;
        }
        tiles.push_back(static_cast<int>(pick));
        partial[pick] = 0.0;
    }
    std::sort(tiles.begin(), tiles.end());
    return tiles;
}

// e(n) between measured sample counts: linear in log-log (errors fall as a power of n);
// beyond the largest, the power of the last two (at least 1/2, at most 2), never below 0.
double interpolateLogLog(const std::map<int, double>& measured, int n)
{
    auto hi = measured.lower_bound(n);
    if (hi != measured.end() && hi->first == n) {
        return hi->second;
    }
    if (hi == measured.begin()) {
        return hi->second;
    }
    if (hi == measured.end()) {
        const auto last = std::prev(hi);
        if (last == measured.begin()) {
            return last->second;
        }
        const auto before = std::prev(last);
        double power = std::log(std::max(before->second, 1e-9) / std::max(last->second, 1e-9)) /
                       std::log(double(last->first) / double(before->first));
        power = std::clamp(power, 0.5, 2.0);
        return last->second * std::pow(double(last->first) / double(n), power);
    }
    const auto lo = std::prev(hi);
    const double a = std::log(double(lo->first)), b = std::log(double(hi->first));
    const double ea = std::log(std::max(lo->second, 1e-9)), eb = std::log(std::max(hi->second, 1e-9));
    return std::exp(ea + (std::log(double(n)) - a) / (b - a) * (eb - ea));
}

// Removes a folder and what is in it when it goes out of scope.
struct ScratchFolder
{
    fs::path path;
    ~ScratchFolder()
    {
        std::error_code ec;
        fs::remove_all(path, ec);
    }
};

} // namespace

std::string MaxErrorChoice::describe() const
{
    std::ostringstream os;
    os << "requested map error " << requested << "; chose " << settings.samples << "x" << settings.samples
       << " samples, ";
    if (hasVolumes) {
        os << "volume step " << settings.volumeStep << ", ";
    }
    os << "epsilon " << settings.epsilon;
    if (pilotTiles.empty()) {
        os << " (nothing in the light's view casts a partial shadow: nothing to measure)";
        return os.str();
    }
    os << "; predicted " << predicted << ", achieved p99 " << achievedP99 << " (max " << achievedMax << ") over "
       << probes << " probe points in " << pilotTiles.size() << " tiles against a " << referenceSamples << "x" << referenceSamples
       << "-sample reference (its own error p99 " << referenceSelfError << ")" << (met ? "" : ": NOT MET");
    return os.str();
}

MaxErrorChoice chooseForMaxError(const Scene& scene, double maxError, const ExplicitKnobs& fixed, int threads,
                                 const StudyLog& log)
{
    if (!(maxError > 0.0 && maxError <= 0.5)) {
        DSM_THROW(ValueError, "max error is " << maxError << "; expected a value in (0, 0.5]");
    }
    MaxErrorChoice choice;
    choice.requested = maxError;
    BakeSettings base = scene.settings;
    base.threads = threads;
    base.metadata.clear();
    base.region = {};
    choice.settings = base;
    const bool volumes = choice.hasVolumes = scene.volumes != nullptr;
    const double h0 = base.volumeStep;

    choice.pilotTiles = pilotTiles(scene, base);
    std::vector<BakeSettings::Region> rects;
    const int t = base.tileSize, tilesX = (base.width + t - 1) / t;
    for (const int tile : choice.pilotTiles) {
        const int x0 = tile % tilesX * t, y0 = tile / tilesX * t;
        rects.push_back({x0, y0, std::min(base.width, x0 + t), std::min(base.height, y0 + t)});
    }
    if (choice.pilotTiles.empty()) {
        if (!fixed.epsilon) {
            choice.settings.epsilon = static_cast<float>(maxError);
        }
        choice.met = true;
        return choice;
    }
    ScratchFolder scratch{fs::temp_directory_path() / ("dsm-max-error-" + std::to_string(::getpid()))};
    std::error_code ec;
    fs::create_directories(scratch.path, ec);
    if (ec) {
        DSM_THROW(IoError, "cannot create '" << scratch.path.string() << "': " << ec.message());
    }
    int count = 0;
    auto pilotBake = [&](BakeSettings s, double* seconds) {
        s.tiles = choice.pilotTiles;
        if (s.valueEncoding == ValueEncoding::Float16 && s.epsilon < HALF_ROUNDING_IN_UNIT_INTERVAL) {
            s.valueEncoding = ValueEncoding::Float32;
        }
        const std::string path = (scratch.path / ("pilot_" + std::to_string(count++) + ".dtex")).string();
        const BakeSummary summary = bake(scene.bakeScene(), s, path);
        if (seconds) {
            *seconds = summary.seconds;
        }
        return std::make_unique<DeepShadowMap>(path);
    };

    // The pilot's reference and probe points. The reference's own noise (against one of
    // about half its rays) must stay below a third of the target, so that what is measured is
    // the run's error: 16x16 samples, then 32x32 and 64x64 while it does not.
    StudyOptions options;
    LookupOptions lookup;
    lookup.filter = options.lookupFilter;
    std::unique_ptr<DeepShadowMap> reference;
    std::vector<Probe> probes;
    for (const int r : {16, 32, 64}) {
        BakeSettings ref = base;
        ref.samples = choice.referenceSamples = r;
        ref.volumeStep = h0 / 4;
        ref.epsilon = 1e-4f;
        ref.valueEncoding = ValueEncoding::Float32;
        ref.seed = base.seed + 1;
        reference = pilotBake(ref, nullptr);
        ProbeMaker maker(scene, *reference, options, ref.volumeStep, rects);
        std::size_t unusedCamera = 0;
        probes = maker.make(0, 600, unusedCamera);
        BakeSettings half = ref;
        half.samples = static_cast<int>(std::lround(r / std::sqrt(2.0))); // about half the rays
        const auto halfMap = pilotBake(half, nullptr);
        choice.referenceSelfError = errorsAgainst(lookUp(*halfMap, probes, lookup, nullptr), probes, false).p99;
        std::ostringstream line;
        line << "max error " << maxError << ": a " << r << "x" << r << "-sample reference on "
             << choice.pilotTiles.size() << " tiles, " << probes.size() << " probe points: its own error p99 "
             << choice.referenceSelfError;
        log(line.str());
        if (choice.referenceSelfError <= maxError / 3) {
            break;
        }
    }
    choice.probes = probes.size();
    auto errorOf = [&](const BakeSettings& s, double* seconds) {
        const auto map = pilotBake(s, seconds);
        return errorsAgainst(lookUp(*map, probes, lookup, nullptr), probes, false);
    };

    // The knobs one at a time: samples at a fine step, the step at 4x4 samples (or the
    // scene's), both with a negligible epsilon.
    const double fineStep = volumes && !fixed.volumeStep ? h0 / 2 : h0;
    std::vector<int> measuredSamples{1, 2, 4, 8};
    for (int n = 16; n <= choice.referenceSamples / 2; n *= 2) {
        measuredSamples.push_back(n); // up to half the reference's
    }
    if (fixed.samples) {
        measuredSamples = {base.samples};
    }
    std::map<int, double> samplesError;
    std::vector<double> perSampleCost; // seconds / n^2 at the fine step
    for (const int n : measuredSamples) {
        BakeSettings s = base;
        s.samples = n;
        s.volumeStep = fineStep;
        s.epsilon = 1e-4f;
        double seconds = 0;
        samplesError[n] = errorOf(s, &seconds).p99;
        perSampleCost.push_back(seconds / (double(n) * n));
        std::ostringstream line;
        line << "  " << n << "x" << n << " samples: error p99 " << samplesError[n] << " (" << seconds << " s)";
        log(line.str());
    }
    const int stepSamples = fixed.samples ? base.samples : 4;
    // Added to the samples' error (measured at the fine step, so 0 there).
    std::map<double, double> stepError{{fineStep, 0.0}};
    double alpha = 0.0, beta = 0.0; // pilot seconds per sample ray: alpha + beta / h
    if (volumes && !fixed.volumeStep) {
        std::vector<double> invH, cost;
        for (const double f : {4.0, 2.0, 1.0}) {
            BakeSettings s = base;
            s.samples = stepSamples;
            s.volumeStep = f * h0;
            s.epsilon = 1e-4f;
            double seconds = 0;
            const double e = errorOf(s, &seconds).p99;
            stepError[f * h0] = std::max(0.0, e - samplesError[stepSamples]);
            invH.push_back(1.0 / (f * h0));
            cost.push_back(seconds / (double(stepSamples) * stepSamples));
            std::ostringstream line;
            line << "  step " << f * h0 << ": error p99 " << e << " (" << seconds << " s)";
            log(line.str());
        }
        // Least squares of cost = alpha + beta / h.
        double sx = 0, sy = 0, sxx = 0, sxy = 0;
        const double m = double(invH.size());
        for (std::size_t i = 0; i < invH.size(); ++i) {
            sx += invH[i], sy += cost[i], sxx += invH[i] * invH[i], sxy += invH[i] * cost[i];
        }
        beta = std::max(0.0, (m * sxy - sx * sy) / std::max(1e-300, m * sxx - sx * sx));
        alpha = std::max(1e-12, (sy - beta * sx) / m);
    } else {
        std::sort(perSampleCost.begin(), perSampleCost.end());
        alpha = std::max(1e-12, perSampleCost[perSampleCost.size() / 2]);
    }

    // The cheapest combination predicted within 0.9 of the target.
    std::vector<int> sampleCandidates;
    for (const int n : {1, 2, 3, 4, 5, 6, 8, 10, 12, 16, 20, 24, 32}) {
        if (n <= std::max(16, choice.referenceSamples / 2)) {
            sampleCandidates.push_back(n);
        }
    }
    if (fixed.samples) {
        sampleCandidates = {base.samples};
    }
    std::vector<float> epsilonCandidates;
    if (fixed.epsilon) {
        epsilonCandidates = {base.epsilon};
    } else {
        for (const double d : {2.0, 3.0, 4.0, 6.0, 8.0}) {
            epsilonCandidates.push_back(static_cast<float>(maxError / d));
        }
    }
    double bestCost = INFINITY;
    bool found = false;
    for (const int n : sampleCandidates) {
        for (const auto& [h, eh] : stepError) {
            for (const float eps : epsilonCandidates) {
                const double predicted = interpolateLogLog(samplesError, n) + eh + double(eps);
                const double cost = double(n) * n * (alpha + beta / h);
                if (predicted <= 0.9 * maxError && cost < bestCost * (1.0 - 1e-9)) {
                    bestCost = cost;
                    found = true;
                    choice.settings.samples = n;
                    choice.settings.volumeStep = h;
                    choice.settings.epsilon = eps;
                    choice.predicted = predicted;
                }
            }
        }
    }
    if (!found) { // the most accurate the candidates allow
        choice.settings.samples = sampleCandidates.back();
        choice.settings.volumeStep = stepError.begin()->first;
        choice.settings.epsilon = epsilonCandidates.back();
        choice.predicted = interpolateLogLog(samplesError, choice.settings.samples) + stepError.begin()->second +
                           double(choice.settings.epsilon);
    }

    // Verify on the pilot, which the full map will have bit for bit; raise the samples if missed.
    for (int attempt = 0;; ++attempt) {
        const ErrorStats e = errorOf(choice.settings, nullptr);
        choice.achievedP99 = e.p99;
        choice.achievedMax = e.max;
        choice.met = e.p99 <= maxError;
        const auto next = std::upper_bound(sampleCandidates.begin(), sampleCandidates.end(), choice.settings.samples);
        if (choice.met || attempt == 2 || next == sampleCandidates.end()) {
            break;
        }
        std::ostringstream line;
        line << "  " << choice.settings.samples << "x" << choice.settings.samples << " samples gave p99 " << e.p99
             << ", more than " << maxError << ": trying " << *next << "x" << *next;
        log(line.str());
        choice.settings.samples = *next;
    }
    return choice;
}

} // namespace dsm

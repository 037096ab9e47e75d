#include "tune/MaxError.h"

#include "tune/Probes.h"
#include "render/TracedLight.h"
#include "core/Error.h"
#include "core/SceneBounds.h"

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <map>
#include <optional>
#include <random>
#include <sstream>
#include <unistd.h>

namespace dsm {

namespace fs = std::filesystem;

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

// Removes the scratch folders of --max-error runs that are gone: a run killed outright (a
// second Ctrl-C, SIGKILL, a long pilot bake past the interrupt's grace second) leaves its
// pilot maps behind, hundreds of MB for a hairy scene. A folder is another run's while its
// process lives (kill(pid, 0) succeeds, or fails with EPERM: another user's).
void removeStaleScratchFolders(const fs::path& dir)
{
    std::error_code ec;
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
        const std::string name = it->path().filename().string();
        const std::string prefix = "dsm-max-error-";
        if (name.rfind(prefix, 0) != 0 || name.size() == prefix.size() ||
            name.find_first_not_of("0123456789", prefix.size()) != std::string::npos || name.size() > prefix.size() + 9) {
            continue;
        }
        const long pid = std::stol(name.substr(prefix.size()));
        if (pid > 0 && pid != long(::getpid()) && ::kill(pid_t(pid), 0) != 0 && errno == ESRCH) {
            std::error_code removeError;
            fs::remove_all(it->path(), removeError);
        }
    }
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
    if (hasVolumes && settings.volumeSteps.empty()) {
        os << "volume step " << settings.volumeStep << ", ";
    } else if (hasVolumes) {
        os << "volume steps";
        for (const double h : settings.volumeSteps) {
            os << " " << h;
        }
        os << ", ";
    }
    os << "epsilon " << settings.epsilon;
    if (pilotTiles.empty()) {
        os << " (nothing in the light's view casts a partial shadow: nothing to measure)";
        return os.str();
    }
    os << "; predicted " << predicted << ", achieved p99 " << achievedP99 << " (max " << achievedMax << ") over "
       << probes << " probe points in " << pilotTiles.size() << " tiles against a " << referenceSamples << "x"
       << referenceSamples
       << "-sample reference (its own error p99 " << referenceSelfError << ")" << (met ? "" : ": NOT MET");
    return os.str();
}

namespace {

// Bakes and measures on the pilot tiles, in a scratch folder removed at the end.
class Pilot
{
public:
    Pilot(const Scene& scene, const BakeSettings& base, std::vector<int> tiles)
        : mScene(scene), mBase(base), mTiles(std::move(tiles)),
          mScratch{fs::temp_directory_path() / ("dsm-max-error-" + std::to_string(::getpid()))}
    {
        removeStaleScratchFolders(mScratch.path.parent_path());
        std::error_code ec;
        fs::create_directories(mScratch.path, ec);
        if (ec) {
            DSM_THROW(IoError, "cannot create '" << mScratch.path.string() << "': " << ec.message());
        }
        mLookup.filter = PixelFilter(FilterType::Triangle, 2.0); // as `dsm study` and `dsm render` look up
    }

    // The pilot's reference and probe points. The reference's own noise (against one of about
    // half its rays) must stay below a third of the target, so that what is measured is the
    // runs' error: 16x16 samples, then 32x32 and 64x64 while it does not.
    void makeReference(double maxError, const MaxErrorLog& log, MaxErrorChoice& choice)
    {
        const int t = mBase.tileSize, tilesX = (mBase.width + t - 1) / t;
        ProbeRequest request;
        request.lookupFilter = mLookup.filter;
        request.lightWanted = 600;
        for (const int tile : mTiles) {
            const int x0 = tile % tilesX * t, y0 = tile / tilesX * t;
            request.rects.push_back({x0, y0, std::min(mBase.width, x0 + t), std::min(mBase.height, y0 + t)});
        }
        // The rungs below the last and each rung's half-ray check, as files: a reference of
        // a hairy scene decodes to hundreds of MB, so one map is open at a time.
        std::vector<std::pair<int, std::string>> lower;
        std::string referencePath;
        for (const int r : {16, 32, 64}) {
            if (!referencePath.empty()) {
                lower.emplace_back(choice.referenceSamples, referencePath);
            }
            BakeSettings ref = mBase;
            ref.samples = choice.referenceSamples = r;
            setVolumeStep(ref, mBase.volumeStep / 4);
            ref.epsilon = 1e-4f;
            ref.valueEncoding = ValueEncoding::Float32;
            ref.seed = mBase.seed + 1;
            referencePath = bake(ref, nullptr);
            request.fineStep = ref.volumeStep;
            std::size_t unusedCamera = 0;
            mProbes = makeProbes(mScene, open(referencePath), request, unusedCamera); // they keep its values
            BakeSettings half = ref;
            half.samples = static_cast<int>(std::lround(r / std::sqrt(2.0))); // about half the rays
            lower.emplace_back(half.samples, bake(half, nullptr));
            choice.referenceSelfError = errorOf(lower.back().second).p99;
            std::ostringstream line;
            line << "max error " << maxError << ": a " << r << "x" << r << "-sample reference on " << mTiles.size()
                 << " tiles, " << mProbes.size() << " probe points: its own error p99 " << choice.referenceSelfError;
            log(line.str());
            if (choice.referenceSelfError <= maxError / 3) {
                break;
            }
        }
        choice.probes = mProbes.size();
        // Those bakes are sample runs too (at a quarter of the step, a negligible epsilon):
        // their errors against the last reference cost no more bakes.
        for (const auto& [samples, path] : lower) {
            mKnownSamples[samples] = errorOf(path).p99;
            remove(path);
        }
        remove(referencePath);
    }

    /// Errors of the reference ladder's other bakes, by their samples.
    const std::map<int, double>& knownSamples() const { return mKnownSamples; }

    // The map error of settings @a s on the pilot (p99 and max over its probes), the pilot
    // bake's summary and, with @a values, the map's values at the probes.
    ErrorStats error(const BakeSettings& s, BakeSummary* summary,
                     std::vector<std::array<float, 3>>* values = nullptr)
    {
        const std::string path = bake(s, summary);
        std::vector<std::array<float, 3>> v = valuesOf(path);
        remove(path);
        const ErrorStats e = errorsAgainst(v, mProbes, false);
        if (values) {
            *values = std::move(v);
        }
        return e;
    }

private:
    // Probes are looked up in tile order, once: a small cache decodes each tile once.
    static DeepShadowMap open(const std::string& path)
    {
        DeepShadowMapOptions options;
        options.cacheBytes = std::size_t(64) << 20;
        return DeepShadowMap(path, options);
    }

    static void remove(const std::string& path)
    {
        std::error_code ec;
        fs::remove(path, ec); // the scratch folder goes at the end anyway
    }

    std::vector<std::array<float, 3>> valuesOf(const std::string& path) const
    {
        return lookUp(open(path), mProbes, mLookup, nullptr);
    }

    ErrorStats errorOf(const std::string& path) const { return errorsAgainst(valuesOf(path), mProbes, false); }

    // Bakes @a s on the pilot tiles into the scratch folder; returns the map's path.
    std::string bake(BakeSettings s, BakeSummary* summary)
    {
        s.tiles = mTiles;
        useFloat32IfEpsilonIsBelowHalfRounding(s);
        const std::string path = (mScratch.path / ("pilot_" + std::to_string(mCount++) + ".dtex")).string();
        const BakeSummary baked = dsm::bake(mScene.bakeScene(), s, path);
        if (summary) {
            *summary = baked;
        }
        return path;
    }

    const Scene& mScene;
    const BakeSettings& mBase;
    std::vector<int> mTiles;
    ScratchFolder mScratch;
    int mCount = 0;
    LookupOptions mLookup;
    std::vector<Probe> mProbes;
    std::map<int, double> mKnownSamples;
};

// Each knob's error on the pilot, one at a time, and the cost model.
struct KnobErrors
{
    std::map<int, double> samples;    ///< p99 at n x n samples, the reference's step, epsilon 1e-4
    std::map<double, double> step;    ///< added to the samples' error at volume step h
    double alpha = 0.0, beta = 0.0;   ///< counted cost per sample ray on the pilot: alpha + beta / h
};

// Samples at the reference's step (a quarter of the scene's), the step at 4x4 samples (or
// the fixed samples), both with a negligible epsilon.
KnobErrors measureKnobs(Pilot& pilot, const BakeSettings& base, const ExplicitKnobs& fixed, bool volumes,
                        int referenceSamples, const MaxErrorLog& log)
{
    KnobErrors k;
    const double h0 = base.volumeStep;
    // The reference's step, so that the reference ladder's bakes are sample runs like these.
    const double fineStep = volumes && !fixed.volumeStep ? h0 / 4 : h0;
    const bool ladderCounts = !volumes || !fixed.volumeStep;
    std::vector<int> measured{1, 2, 4, 8};
    if (!fixed.samples && ladderCounts) {
        // The reference ladder's bakes (16x16, 11x11, 23x23...) count as measured; 16x16 and
        // above are baked only if the ladder did not give them.
        k.samples = pilot.knownSamples();
        for (int n = 16; n <= referenceSamples / 2; n *= 2) {
            if (!k.samples.count(n)) {
                measured.push_back(n);
            }
        }
    } else if (fixed.samples) {
        measured = {base.samples};
    } else {
        for (int n = 16; n <= referenceSamples / 2; n *= 2) {
            measured.push_back(n);
        }
    }
    const int stepSamples = fixed.samples ? base.samples : 4;
    std::vector<std::array<float, 3>> atFineStep; // the stepSamples run's values at the probes
    std::vector<double> perSampleCost;            // counted cost / n^2 at the fine step
    for (const int n : measured) {
        BakeSettings s = base;
        s.samples = n;
        setVolumeStep(s, fineStep);
        s.epsilon = 1e-4f;
        BakeSummary baked;
        k.samples[n] = pilot.error(s, &baked, n == stepSamples ? &atFineStep : nullptr).p99;
        perSampleCost.push_back(countedCost(baked) / (double(n) * n));
        std::ostringstream line;
        line << "  " << n << "x" << n << " samples: error p99 " << k.samples[n] << " (cost " << countedCost(baked)
             << ", " << baked.seconds << " s)";
        log(line.str());
    }
    k.step[fineStep] = 0.0; // the samples' error was measured there
    if (!volumes || fixed.volumeStep) {
        std::sort(perSampleCost.begin(), perSampleCost.end());
        k.alpha = std::max(1e-12, perSampleCost[perSampleCost.size() / 2]);
        return k;
    }
    for (const auto& [n, e] : k.samples) {
        if (std::find(measured.begin(), measured.end(), n) == measured.end()) {
            std::ostringstream line;
            line << "  " << n << "x" << n << " samples: error p99 " << e << " (a bake of the reference's)";
            log(line.str());
        }
    }
    // The step's error is measured against the same samples at the fine step, probe by probe:
    // the same rays, so their coverage noise cancels. The difference of the two runs' p99s
    // would not do: at 4x4 the hair's noise sets the p99 and the step's error, on other
    // probes, hides under it (the example: 0.039 at every step, while at 20x20 step 0.08
    // measured 0.009 for a model of 0.004).
    std::vector<double> invH, cost;
    for (const double f : {4.0, 2.0, 1.0}) {
        BakeSettings s = base;
        s.samples = stepSamples;
        setVolumeStep(s, f * h0);
        s.epsilon = 1e-4f;
        BakeSummary baked;
        std::vector<std::array<float, 3>> values;
        const double e = pilot.error(s, &baked, &values).p99;
        const double paired = errorsBetween(values, atFineStep).p99;
        // The difference of p99s stays as a floor: where the step's error does set the p99,
        // the two agree.
        k.step[f * h0] = std::max({0.0, e - k.samples[stepSamples], paired});
        invH.push_back(1.0 / (f * h0));
        cost.push_back(countedCost(baked) / (double(stepSamples) * stepSamples));
        std::ostringstream line;
        line << "  step " << f * h0 << ": error p99 " << e << ", against the same samples at step " << fineStep
             << " " << paired << " (cost " << countedCost(baked) << ", " << baked.seconds << " s)";
        log(line.str());
    }
    // Least squares of cost = alpha + beta / h.
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    const double m = double(invH.size());
    for (std::size_t i = 0; i < invH.size(); ++i) {
        sx += invH[i], sy += cost[i], sxx += invH[i] * invH[i], sxy += invH[i] * cost[i];
    }
    k.beta = std::max(0.0, (m * sxy - sx * sy) / std::max(1e-300, m * sxx - sx * sx));
    k.alpha = std::max(1e-12, (sy - k.beta * sx) / m);
    return k;
}

// At equal cost (within rounding) the coarser step, then the fewer samples: a fixed rule, so
// that a tie never falls to the order of a loop.
bool cheaperThan(const KnobCombination& a, const KnobCombination& b)
{
    if (a.cost < b.cost * (1.0 - 1e-9)) {
        return true;
    }
    if (a.cost > b.cost * (1.0 + 1e-9)) {
        return false;
    }
    return a.h > b.h || (a.h == b.h && a.n < b.n);
}

std::vector<KnobCombination> combinations(const KnobErrors& k, const std::vector<int>& sampleCandidates,
                                          const std::vector<float>& epsilonCandidates)
{
    std::vector<KnobCombination> all;
    for (const int n : sampleCandidates) {
        for (const auto& [h, eh] : k.step) {
            for (const float eps : epsilonCandidates) {
                all.push_back({n, h, eps, eh, interpolateLogLog(k.samples, n) + eh + double(eps),
                               double(n) * n * (k.alpha + k.beta / h)});
            }
        }
    }
    return all;
}

void apply(const KnobCombination& c, MaxErrorChoice& choice)
{
    choice.settings.samples = c.n;
    setVolumeStep(choice.settings, c.h);
    choice.settings.epsilon = c.eps;
    choice.predicted = c.predicted;
}

// The cheapest combination predicted within 0.9 of the target, or the most accurate the
// candidates allow when none is.
void pickCheapest(const KnobErrors& k, const std::vector<int>& sampleCandidates,
                  const std::vector<float>& epsilonCandidates, double maxError, MaxErrorChoice& choice)
{
    std::optional<KnobCombination> best;
    for (const KnobCombination& c : combinations(k, sampleCandidates, epsilonCandidates)) {
        if (c.predicted <= 0.9 * maxError && (!best || cheaperThan(c, *best))) {
            best = c;
        }
    }
    const bool found = best.has_value();
    if (found) {
        apply(*best, choice);
    }
    if (!found) {
        const auto& finest = *k.step.begin();
        apply({sampleCandidates.back(), finest.first, epsilonCandidates.back(), finest.second,
               interpolateLogLog(k.samples, sampleCandidates.back()) + finest.second +
                   double(epsilonCandidates.back()),
               0.0},
              choice);
    }
}

// The model adds the knobs' p99s, which peak at different probes, so a choice it makes can
// measure far below E. Then cheaper combinations are baked on the pilot (searchCheaper) and
// the first that measures within 0.9 E replaces the choice: measured, not modelled.
void tryCheaper(Pilot& pilot, const KnobErrors& k, const std::vector<int>& sampleCandidates,
                const std::vector<float>& epsilonCandidates, double maxError, const MaxErrorLog& log,
                MaxErrorChoice& choice)
{
    const double chosenCost =
        double(choice.settings.samples) * choice.settings.samples * (k.alpha + k.beta / choice.settings.volumeStep);
    // The search stops at the try it takes: the last one baked.
    MaxErrorChoice last;
    ErrorStats lastError;
    const CheaperSearch search = searchCheaper(
        combinations(k, sampleCandidates, epsilonCandidates), chosenCost, maxError, [&](const KnobCombination& c) {
            last = choice;
            apply(c, last);
            BakeSettings& s = last.settings;
            useFloat32IfEpsilonIsBelowHalfRounding(s);
            lastError = pilot.error(s, nullptr);
            std::ostringstream line;
            line << "  cheaper: " << s.samples << "x" << s.samples << " samples";
            if (choice.hasVolumes) {
                line << ", step " << s.volumeStep;
            }
            line << ", epsilon " << s.epsilon << " measures p99 " << lastError.p99 << " on the pilot";
            log(line.str());
            return lastError.p99;
        });
    if (search.accepted >= 0) {
        choice = last;
        choice.achievedP99 = lastError.p99;
        choice.achievedMax = lastError.max;
    }
}

} // namespace

MaxErrorChoice chooseForMaxError(const Scene& scene, double maxError, const ExplicitKnobs& fixed, int threads,
                                 const MaxErrorLog& log)
{
    if (!(maxError > 0.0 && maxError <= 0.5)) {
        DSM_THROW(ValueError, "max error is " << maxError << "; expected a value in (0, 0.5]");
    }
    if (scene.light.type == LightType::Point) {
        // Its probes and pilot tiles are of one image; a point light's map has six.
        DSM_THROW(SceneError, scene.path << ": max_error (choosing the knobs from pilot tiles) is not available for point lights yet");
    }
    MaxErrorChoice choice;
    choice.requested = maxError;
    BakeSettings base = scene.settings;
    base.threads = threads;
    base.metadata.clear();
    base.region = {};
    base.tiles.clear();
    choice.settings = base;
    choice.hasVolumes = scene.volumes != nullptr;

    choice.pilotTiles = pilotTiles(scene, base);
    if (choice.pilotTiles.empty()) { // nothing to measure: only epsilon matters
        if (!fixed.epsilon) {
            choice.settings.epsilon = static_cast<float>(maxError);
        }
        choice.met = true;
        return choice;
    }
    Pilot pilot(scene, base, choice.pilotTiles);
    pilot.makeReference(maxError, log, choice);
    const KnobErrors knobs = measureKnobs(pilot, base, fixed, choice.hasVolumes, choice.referenceSamples, log);

    std::vector<int> sampleCandidates;
    for (const int n : {1, 2, 3, 4, 5, 6, 7, 8, 10, 12, 14, 16, 20, 24, 32}) {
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
    pickCheapest(knobs, sampleCandidates, epsilonCandidates, maxError, choice);

    // Verify on the pilot, which the full map will have bit for bit; raise the samples if it
    // measures above 0.9 E, the margin the model and the cheaper tries keep too: the pilot's
    // probes stand for the whole map's only roughly (the example at E = 0.01, 12x12 at step
    // 0.08: 0.0092 on the pilot, 0.0101 over the map).
    for (int attempt = 0;; ++attempt) {
        const ErrorStats e = pilot.error(choice.settings, nullptr);
        choice.achievedP99 = e.p99;
        choice.achievedMax = e.max;
        choice.met = e.p99 <= maxError;
        const auto next = std::upper_bound(sampleCandidates.begin(), sampleCandidates.end(), choice.settings.samples);
        if (e.p99 <= 0.9 * maxError || attempt == 2 || next == sampleCandidates.end()) {
            break;
        }
        std::ostringstream line;
        line << "  " << choice.settings.samples << "x" << choice.settings.samples << " samples gave p99 " << e.p99
             << ", more than 0.9 x " << maxError << ": trying " << *next << "x" << *next;
        log(line.str());
        choice.settings.samples = *next;
    }
    if (choice.met && choice.achievedP99 <= 0.75 * maxError) {
        tryCheaper(pilot, knobs, sampleCandidates, epsilonCandidates, maxError, log, choice);
    }
    return choice;
}

double countedCost(const BakeSummary& s)
{
    return 1e-9 * (RAY_NS * double(s.rays) + VOLUME_SAMPLE_NS * double(s.volume.samples) +
                   NODE_NS * double(s.nodesBeforeCompression));
}

CheaperSearch searchCheaper(std::vector<KnobCombination> all, double chosenCost, double maxError,
                            const std::function<double(const KnobCombination&)>& measureP99)
{
    std::vector<KnobCombination> cheaper;
    for (const KnobCombination& c : all) {
        if (c.predicted <= 2.0 * 0.9 * maxError && c.cost < 0.9 * chosenCost) {
            cheaper.push_back(c);
        }
    }
    // Cheapest first; at equal cost the smaller epsilon, the likelier to meet E.
    std::stable_sort(cheaper.begin(), cheaper.end(), [](const KnobCombination& a, const KnobCombination& b) {
        return a.cost < b.cost || (a.cost == b.cost && a.eps < b.eps);
    });
    CheaperSearch search;
    for (const KnobCombination& c : cheaper) {
        if (search.tried.size() == 3) {
            break;
        }
        // No more accurate, by the model, than a cheaper one tried: of each (n, h) only its
        // smallest epsilon (epsilon costs little time).
        const bool noMoreAccurate = std::any_of(search.tried.begin(), search.tried.end(), [&](const KnobCombination& t) {
            return c.predicted >= t.predicted * (1.0 - 1e-9);
        });
        // Ruled out by a try of the same samples that missed: its step's error taken out of
        // what it measured and this one's put in (in quadrature: the two are independent)
        // still misses. A finer step does not cure the samples' noise.
        bool ruledOut = false;
        for (std::size_t i = 0; i < search.tried.size(); ++i) {
            const KnobCombination& t = search.tried[i];
            const double m = search.measured[i];
            const double withThisStep =
                std::sqrt(std::max(0.0, m * m - t.stepError * t.stepError) + c.stepError * c.stepError);
            ruledOut = ruledOut || (t.n == c.n && withThisStep > 0.9 * maxError);
        }
        if (noMoreAccurate || ruledOut) {
            continue;
        }
        search.tried.push_back(c);
        search.measured.push_back(measureP99(c));
        if (search.measured.back() <= 0.9 * maxError) {
            search.accepted = static_cast<int>(search.tried.size()) - 1;
            break;
        }
    }
    return search;
}

} // namespace dsm

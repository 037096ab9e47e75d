#include "tune/MaxError.h"

#include "tune/Probes.h"
#include "render/TracedLight.h"
#include "core/Error.h"
#include "core/SceneBounds.h"
#include "core/Strings.h"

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
// over the whole map. Empty if no point is partly shadowed. A sixteenth of the map's tiles at
// most (at least 2), so that the pilot stays a small part of a small map's bake too.
constexpr int PILOT_TILES = 16;

std::vector<int> pilotTiles(const Scene& scene, const BakeSettings& base)
{
    const TracedLight traced(scene, base.width, base.height);
    const LightProjection& light = traced.light();
    std::unique_ptr<SurfaceTracer> tracer = scene.surfaces ? scene.surfaces->makeSurfaceTracer() : nullptr;
    // Twice the scene's step: the points are only sorted into partly shadowed or not.
    std::unique_ptr<VolumeMarcher> marcher =
        scene.volumes ? scene.volumes->makeMarcher(2.0 * base.volumeStep) : nullptr;
    VolumeTransmittanceBuilder builder(3);
    TransmittanceFunction scratch(3);
    Vec3 lo, hi;
    const bool clip = rayStartBounds(scene.surfaces.get(), scene.volumes.get(), lo, hi);
    const int t = base.tileSize;
    const int tilesX = (base.width + t - 1) / t, tilesY = (base.height + t - 1) / t;
    std::vector<double> partial(static_cast<std::size_t>(tilesX) * tilesY, 0.0);
    std::mt19937_64 rng(12345);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    const std::size_t points = std::min<std::size_t>(8192, 8 * partial.size());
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
    const int wanted = std::clamp(static_cast<int>(partial.size() / 16), 2, PILOT_TILES);
    for (int k = 0; k < wanted; ++k) {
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
// beyond the largest, the power of the last two (at least 1/2, at most 3/2), or 1 when only
// one count was measured; never below 0.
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
        if (last == measured.begin()) { // one count measured: coverage noise's 1/n (measured 1/n^1.3 to 1/n^1.7)
            return last->second * double(last->first) / double(n);
        }
        const auto before = std::prev(last);
        double power = std::log(std::max(before->second, 1e-9) / std::max(last->second, 1e-9)) /
                       std::log(double(last->first) / double(before->first));
        power = std::clamp(power, 0.5, 1.5); // coverage noise falls as 1/n^1.3 to 1/n^1.7: no faster than this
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
       << probes << " probe points (" << cameraProbes << " seen by the camera) in " << pilotTiles.size()
       << " pilot tiles: noise from two seeds, the step against half steps, plus epsilon"
       << (met ? "" : ": NOT MET");
    return os.str();
}

namespace {

// Bakes and measures on the pilot tiles, in a scratch folder removed at the end. Nothing is
// measured against a reference: every error is a difference of two cheap bakes (docs/
// ACCURACY.md, "How --max-error measures").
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

    // The probe points: where a bake of @a s shows the light partly blocked, in the pilot
    // tiles (light points), and points the scene's camera sees there (camera points, as
    // `dsm study` has). The map only places them; no error is measured against it.
    void makeProbePoints(const BakeSettings& s)
    {
        const int t = mBase.tileSize, tilesX = (mBase.width + t - 1) / t;
        ProbeRequest request;
        request.lookupFilter = mLookup.filter;
        request.lightWanted = 600;
        request.cameraWanted = mScene.camera ? 300 : 0;
        request.fineStep = s.volumeStep;
        for (const int tile : mTiles) {
            const int x0 = tile % tilesX * t, y0 = tile / tilesX * t;
            request.rects.push_back({x0, y0, std::min(mBase.width, x0 + t), std::min(mBase.height, y0 + t)});
        }
        Known placed;
        const std::string path = bake(s, &placed.summary);
        {
            const DeepShadowMap map = open(path);
            mProbes = makeProbes(mScene, map, request, mCameraProbes);
            placed.values = lookUp(map, mProbes, mLookup, nullptr);
        }
        remove(path);
        mKnown.emplace(knobs(s), std::move(placed));
    }

    std::size_t probes() const { return mProbes.size(); }
    std::size_t cameraProbes() const { return mCameraProbes; }

    // The map's values at the probes for settings @a s, and its bake's summary.
    // A bake the pilot made before with the same knobs and seed is not made again (the
    // step ladder's 2x2 at the scene's step is a noise pair's first bake; the placing bake is
    // the ladder's 2x2 at twice the step).
    std::vector<std::array<float, 3>> values(const BakeSettings& s, BakeSummary* summary)
    {
        const std::string key = knobs(s);
        auto known = mKnown.find(key);
        if (known == mKnown.end()) {
            Known k;
            const std::string path = bake(s, &k.summary);
            k.values = lookUp(open(path), mProbes, mLookup, nullptr);
            remove(path);
            known = mKnown.emplace(key, std::move(k)).first;
        }
        if (summary) {
            *summary = known->second.summary;
        }
        return known->second.values;
    }

    // The coverage noise of @a s: two bakes with other seeds, independent draws of the same
    // pixels' samples; their difference has sqrt(2) times the noise of either. p99 and max
    // over the probes; @a summary receives the first bake's.
    ErrorStats noise(BakeSettings s, BakeSummary* summary)
    {
        s.seed = mBase.seed + 1;
        const std::vector<std::array<float, 3>> a = values(s, summary);
        s.seed = mBase.seed + 2;
        const std::vector<std::array<float, 3>> b = values(s, nullptr);
        ErrorStats e = errorsBetween(a, b);
        e.p99 /= std::sqrt(2.0);
        e.max /= std::sqrt(2.0);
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

    // What makes two pilot bakes the same: the knobs the pilot varies.
    static std::string knobs(const BakeSettings& s)
    {
        std::ostringstream os;
        os.precision(17);
        os << s.samples << " " << s.seed << " " << s.epsilon << " " << s.volumeStep;
        for (const double h : s.volumeSteps) {
            os << " " << h;
        }
        return os.str();
    }

    struct Known
    {
        BakeSummary summary;
        std::vector<std::array<float, 3>> values;
    };

    const Scene& mScene;
    const BakeSettings& mBase;
    std::vector<int> mTiles;
    std::map<std::string, Known> mKnown;
    ScratchFolder mScratch;
    int mCount = 0;
    LookupOptions mLookup;
    std::vector<Probe> mProbes;
    std::size_t mCameraProbes = 0;
};

// Each knob's error on the pilot, one at a time, and the cost model.
struct KnobErrors
{
    std::map<int, double> samples;  ///< coverage noise (p99) at n x n samples
    std::map<double, double> step;  ///< the step's error (p99) at volume step h
    double alpha = 0.0, beta = 0.0; ///< counted cost per sample ray on the pilot: alpha + beta / h
};

// The knobs one at a time, each from differences of cheap bakes:
// - samples: two seeds at n x n (n = 1, 2, 4, ... until the noise, or its extrapolation to
//   the next rung, is under 0.6 E; at most 32), at the scene's step (at 4h the smoke is
//   smoother than at h, and its noise read 2x low on the Houdini smoke);
// - step: one seed at 2x2 samples (or the fixed samples) and steps 4h, 2h, h (and h/2 when
//   h's error is above a third of E): the same rays, so the noise cancels and V_h - V_h/2 is
//   the step's alone. The error at a step is the sum of the differences below it, the one
//   past the finest extrapolated from the last two's ratio (at most 3/4: the h^2 law gives
//   1/4, a first-order march 1/2).
KnobErrors measureKnobs(Pilot& pilot, const BakeSettings& base, const ExplicitKnobs& fixed, bool volumes,
                        double maxError, const MaxErrorLog& log)
{
    KnobErrors k;
    const double h0 = base.volumeStep;
    const bool steps = volumes && !fixed.volumeStep;
    std::vector<double> perSampleCost; // counted cost / n^2 at the scene's step
    std::vector<int> ladder;
    if (fixed.samples) {
        ladder = {base.samples};
    } else {
        for (int n = 1; n <= 32; n *= 2) {
            ladder.push_back(n);
        }
    }
    for (const int n : ladder) {
        BakeSettings s = base;
        s.samples = n;
        setVolumeStep(s, h0);
        s.epsilon = 1e-4f;
        BakeSummary baked;
        k.samples[n] = pilot.noise(s, &baked).p99;
        perSampleCost.push_back(countedCost(baked) / (double(n) * n));
        std::ostringstream line;
        line << "  " << n << "x" << n << " samples: noise p99 " << k.samples[n] << " (two seeds; cost "
             << countedCost(baked) << " each)";
        log(line.str());
        // Beyond the last rung e(n) is extrapolated, and the choice is measured after: the
        // ladder stops once the next rung's extrapolation is under 0.6 E, so that its most
        // expensive bakes are made only where the choice needs them.
        if (k.samples[n] <= 0.6 * maxError || interpolateLogLog(k.samples, 2 * n) <= 0.6 * maxError) {
            break;
        }
    }
    if (!steps) {
        k.step[h0] = 0.0;
        std::sort(perSampleCost.begin(), perSampleCost.end());
        k.alpha = std::max(1e-12, perSampleCost[perSampleCost.size() / 2]);
        return k;
    }
    const int stepSamples = fixed.samples ? base.samples : 2;
    std::vector<double> hs = {4.0 * h0, 2.0 * h0, h0};
    std::vector<std::vector<std::array<float, 3>>> atStep;
    std::vector<double> invH, cost;
    auto bakeStep = [&](double h) {
        BakeSettings s = base;
        s.samples = stepSamples;
        s.seed = base.seed + 1;
        setVolumeStep(s, h);
        s.epsilon = 1e-4f;
        BakeSummary baked;
        atStep.push_back(pilot.values(s, &baked));
        invH.push_back(1.0 / h);
        cost.push_back(countedCost(baked) / (double(stepSamples) * stepSamples));
    };
    for (const double h : hs) {
        bakeStep(h);
    }
    // d[i] = p99 |V_h - V_h/2| for h = hs[i]; the error at the finest rung is extrapolated
    // from the last two's ratio (at most 3/4). Half the scene's step is baked only when that
    // leaves h0 above a third of E: the finer rung's cost is paid where it can be chosen.
    std::vector<double> d;
    auto sumDown = [&]() {
        d.clear();
        for (std::size_t i = 0; i + 1 < atStep.size(); ++i) {
            d.push_back(errorsBetween(atStep[i], atStep[i + 1]).p99);
        }
        const std::size_t last = d.size() - 1;
        const double ratio = last > 0 && d[last - 1] > 0.0 ? std::clamp(d[last] / d[last - 1], 0.0, 0.75) : 0.25;
        double below = d[last] * ratio / (1.0 - ratio); // past the finest rung
        k.step.clear();
        k.step[hs.back()] = below;
        for (std::size_t i = d.size(); i-- > 0;) {
            below += d[i];
            k.step[hs[i]] = below;
        }
    };
    sumDown();
    if (k.step[h0] > maxError / 3) {
        hs.push_back(0.5 * h0);
        bakeStep(0.5 * h0);
        sumDown();
    }
    for (const double h : hs) {
        std::ostringstream line;
        line << "  step " << h << ": error p99 " << k.step[h] << " (" << stepSamples << "x" << stepSamples
             << " samples, one seed, "
             << (h == hs.back() ? std::string("extrapolated from the steps above")
                                : formatted("against step %g and finer", h / 2))
             << ")";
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

// What the pilot measures of settings @a s: its coverage noise from two seeds (with a
// negligible epsilon), plus the step's error the ladder measured at its step, plus epsilon
// (the compression's bound: every stored V is within it).
ErrorStats measured(Pilot& pilot, const KnobErrors& k, BakeSettings s)
{
    const float epsilon = s.epsilon;
    s.epsilon = 1e-4f;
    ErrorStats e = pilot.noise(s, nullptr);
    const auto step = k.step.find(s.volumeStep);
    const double added = (step == k.step.end() ? 0.0 : step->second) + double(epsilon);
    e.p99 += added;
    e.max += added;
    return e;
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
            lastError = measured(pilot, k, s);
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
    {
        BakeSettings placing = base; // 2x2 at twice the scene's step: where the shadows are partial
        placing.samples = 2;
        placing.seed = base.seed + 1;
        placing.epsilon = 1e-4f; // the step ladder's bake at that step: measured once
        if (choice.hasVolumes && !fixed.volumeStep) {
            setVolumeStep(placing, 2.0 * base.volumeStep);
        }
        pilot.makeProbePoints(placing);
    }
    choice.probes = pilot.probes();
    choice.cameraProbes = pilot.cameraProbes();
    {
        std::ostringstream line;
        line << "max error " << maxError << ": " << choice.pilotTiles.size() << " pilot tiles, " << choice.probes
             << " probe points (" << choice.cameraProbes << " the camera sees)";
        log(line.str());
    }
    const KnobErrors knobs = measureKnobs(pilot, base, fixed, choice.hasVolumes, maxError, log);

    std::vector<int> sampleCandidates;
    for (const int n : {1, 2, 3, 4, 5, 6, 7, 8, 10, 12, 14, 16, 20, 24, 32}) {
        sampleCandidates.push_back(n);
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
        const ErrorStats e = measured(pilot, knobs, choice.settings);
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

MaxErrorChoice combineChoices(const std::vector<MaxErrorChoice>& choices)
{
    if (choices.empty()) {
        DSM_THROW(ValueError, "no max_error choices to combine");
    }
    MaxErrorChoice c = choices.front();
    for (std::size_t k = 1; k < choices.size(); ++k) {
        const MaxErrorChoice& o = choices[k];
        c.settings.samples = std::max(c.settings.samples, o.settings.samples);
        c.settings.epsilon = std::min(c.settings.epsilon, o.settings.epsilon);
        c.settings.volumeStep = std::min(c.settings.volumeStep, o.settings.volumeStep);
        if (c.settings.volumeSteps.size() == o.settings.volumeSteps.size()) {
            for (std::size_t i = 0; i < c.settings.volumeSteps.size(); ++i) {
                c.settings.volumeSteps[i] = std::min(c.settings.volumeSteps[i], o.settings.volumeSteps[i]);
            }
        } else {
            c.settings.volumeSteps.clear(); // different volumes: one step, the finest
        }
        c.predicted = std::max(c.predicted, o.predicted);
        c.achievedP99 = std::max(c.achievedP99, o.achievedP99);
        c.achievedMax = std::max(c.achievedMax, o.achievedMax);
        c.met = c.met && o.met;
        c.hasVolumes = c.hasVolumes || o.hasVolumes;
    }
    return c;
}

double countedCost(const BakeSummary& s)
{
    return 1e-9 * (RAY_NS * double(s.rays) + VOLUME_SAMPLE_NS * double(s.volume.samples) +
                   NODE_NS * double(s.nodesBeforeCompression));
}

CheaperSearch searchCheaper(std::vector<KnobCombination> all, double chosenCost, double maxError,
                            const std::function<double(const KnobCombination&)>& measureP99, double window)
{
    std::vector<KnobCombination> cheaper;
    for (const KnobCombination& c : all) {
        if (c.predicted <= window * 0.9 * maxError && c.cost < 0.9 * chosenCost) {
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

// The settings' checks, and the helpers that adjust settings (Bake.h).

#include "bake/detail/Baker.h"

#include "core/Error.h"
#include "core/SceneBounds.h"
#include "core/Threads.h"
#include "io/Half.h"

#include <algorithm>
#include <cmath>
#include <unistd.h>

namespace dsm {

namespace {

// Below this (after float16 rounding), a discrete map's staircase through smoke would take
// more than 5,000 nodes per pixel and channel.
constexpr double MIN_DISCRETE_EPSILON = 1e-4;

void checkSettings(const BakeSettings& s)
{
    if (s.width < 1 || s.height < 1 || s.width > (1 << 20) || s.height > (1 << 20)) {
        DSM_THROW(ValueError, "map resolution is " << s.width << " x " << s.height << "; expected 1 to 1048576 per side");
    }
    if (s.samples < 1 || s.samples > 64) {
        DSM_THROW(ValueError, "samples is " << s.samples << "; expected 1 to 64 (n x n samples per pixel)");
    }
    if (s.minSamples < 0) {
        DSM_THROW(ValueError, "minimum samples is " << s.minSamples << "; expected 0 (not adaptive) or more");
    }
    if (!(s.refineThreshold >= 0.0f && s.refineThreshold < 1.0f)) {
        DSM_THROW(ValueError, "refine threshold is " << s.refineThreshold << "; expected a value in [0, 1)");
    }
    if (!(s.epsilon >= 0.0f && s.epsilon <= 1.0f)) {
        DSM_THROW(ValueError, "epsilon is " << s.epsilon << "; expected a value in [0, 1]");
    }
    if (!(s.volumeStep > 0.0) || !std::isfinite(s.volumeStep)) {
        DSM_THROW(ValueError, "volume step is " << s.volumeStep << "; expected a finite value > 0");
    }
    for (const double step : s.volumeSteps) {
        if (!(step > 0.0) || !std::isfinite(step)) {
            DSM_THROW(ValueError, "a volume's step is " << step << "; expected a finite value > 0");
        }
    }
    if (!(s.autoVolumeStepError >= 0.0 && s.autoVolumeStepError < 1.0)) {
        DSM_THROW(ValueError, "volume step error budget is " << s.autoVolumeStepError << "; expected a value in [0, 1)");
    }
    if (!(s.cutoff >= 0.0f && s.cutoff < 1.0f)) {
        DSM_THROW(ValueError, "cutoff is " << s.cutoff << "; expected a value in [0, 1)");
    }
    if (s.tileSize < 1 || s.tileSize > 1024) {
        DSM_THROW(ValueError, "tile size is " << s.tileSize << "; expected 1 to 1024");
    }
    if (s.filter.width() < 1.0) {
        DSM_THROW(ValueError, "filter width is " << s.filter.width() << " pixels; expected at least 1, so every "
                                                 "pixel's own samples count");
    }
    // Every pixel merges the samples its filter reaches: (1 + 2 margin)^2 pixels of them.
    const std::uint64_t reach = 1 + 2 * static_cast<std::uint64_t>(std::ceil(std::max(0.0, s.filter.radius() - 0.5)));
    const std::uint64_t perPixel = reach * reach * static_cast<std::uint64_t>(s.samples) * s.samples;
    if (perPixel > (1u << 20)) {
        DSM_THROW(ValueError, "a filter " << s.filter.width() << " pixels wide with " << s.samples << " x " << s.samples
                                          << " samples merges " << perPixel
                                          << " sample functions into every pixel; expected at most 1048576: "
                                             "use a narrower filter or fewer samples");
    }
    const BakeSettings::Region& r = s.region;
    if (!r.empty() && (r.x0 < 0 || r.y0 < 0 || r.x1 > s.width || r.y1 > s.height)) {
        DSM_THROW(ValueError, "bake region [" << r.x0 << ", " << r.x1 << ") x [" << r.y0 << ", " << r.y1
                                              << ") is not inside the " << s.width << " x " << s.height << " map");
    }
    if (s.valueEncoding == ValueEncoding::Float16 && s.epsilon < HALF_ROUNDING_IN_UNIT_INTERVAL) {
        DSM_THROW(ValueError, "epsilon is " << s.epsilon << " but float16 values round by up to "
                                            << HALF_ROUNDING_IN_UNIT_INTERVAL
                                            << " (2^-12), so the map could not be within epsilon: use encoding "
                                               "float32, or epsilon >= 0.000244");
    }
    if (s.interpretation == Interpretation::Discrete) {
        // A staircase within e of smoke needs a stair per 2 e of drop: bound the node count.
        const double rounding = s.valueEncoding == ValueEncoding::Float16 ? HALF_ROUNDING_IN_UNIT_INTERVAL : 0.0;
        const double e = static_cast<double>(s.epsilon) - rounding;
        if (e > 0.0 && e < MIN_DISCRETE_EPSILON) {
            DSM_THROW(ValueError, "epsilon is " << s.epsilon << ": a discrete map keeps its stairs within "
                                                << e << ", which takes up to " << static_cast<long long>(0.5 / e)
                                                << " nodes per pixel and channel through smoke; use epsilon >= "
                                                << rounding + MIN_DISCRETE_EPSILON
                                                << ", epsilon " << rounding
                                                << " (every node kept), or the continuous interpretation");
        }
    }
    if (s.threads < 0) {
        DSM_THROW(ValueError, "threads is " << s.threads << "; expected 0 (all) or more");
    }
}

} // namespace

namespace detail {

// Refuses, before anything is allocated or traced, a bake that cannot fit: more buckets
// than a vector of them should hold, or workers whose sample functions alone (a bucket and
// its filter margin, times the samples per pixel, 64 bytes each when empty) exceed 80% of
// this machine's memory (a 1-pixel bucket under a 64 x 64-sample, 64-pixel-wide filter is 17
// million samples).
void checkBakeFits(const BakeSettings& settings, const Baker& baker)
{
    const int bucket = baker.bucketSize(settings.tileSize, !settings.tiles.empty());
    const double buckets = std::ceil(double(settings.width) / bucket) * std::ceil(double(settings.height) / bucket);
    if (buckets > 1e8) {
        DSM_THROW(ValueError, "a " << settings.width << " x " << settings.height << " map at " << settings.samples << " x "
                                   << settings.samples << " samples is cut into " << buckets
                                   << " buckets, more than 10^8: lower the samples or the resolution");
    }
    const double side = double(bucket) + 2.0 * baker.margin();
    const int threads = threadsFor(settings.threads);
    const double floor = double(threads) * side * side * baker.samplesPerPixel() * 64.0 + buckets * 16.0;
    const double memory = double(::sysconf(_SC_PHYS_PAGES)) * double(::sysconf(_SC_PAGE_SIZE));
    if (memory > 0.0 && floor > 0.8 * memory) {
        DSM_THROW(ValueError, "the bake needs at least " << floor / double(1ull << 30) << " GiB for its "
                                                         << threads << " workers' samples (a filter "
                                                         << settings.filter.width() << " pixels wide at "
                                                         << settings.samples << " x " << settings.samples
                                                         << " samples), more than 80% of this machine's "
                                                         << memory / double(1ull << 30)
                                                         << " GiB: lower the samples, the filter width or the threads");
    }
}

// The settings a bake runs with: checked, automatic volume steps resolved.
BakeSettings resolvedSettings(const BakeScene& scene, const BakeSettings& requested)
{
    checkSettings(requested);
    BakeSettings settings = requested;
    resolveAutoVolumeSteps(scene, settings);
    if (scene.volumes && !settings.volumeSteps.empty() && settings.volumeSteps.size() != scene.volumes->volumeCount()) {
        DSM_THROW(ValueError, settings.volumeSteps.size() << " volume steps for a scene of "
                                                          << scene.volumes->volumeCount() << " volumes");
    }
    return settings;
}

} // namespace detail

void useFloat32IfEpsilonIsBelowHalfRounding(BakeSettings& s)
{
    if (s.valueEncoding == ValueEncoding::Float16 && s.epsilon < HALF_ROUNDING_IN_UNIT_INTERVAL) {
        s.valueEncoding = ValueEncoding::Float32;
    }
}

void setVolumeStep(BakeSettings& s, double step)
{
    const double ratio = step / s.volumeStep;
    for (double& h : s.volumeSteps) {
        h *= ratio;
    }
    s.volumeStep = step;
}

double autoVolumeStepBudget(const BakeSettings& s)
{
    if (s.autoVolumeStepError > 0.0) {
        return s.autoVolumeStepError;
    }
    return std::clamp(0.5 * static_cast<double>(s.epsilon), 5e-4, 0.05);
}

std::vector<VolumeStepChoice> resolveAutoVolumeSteps(const BakeScene& scene, BakeSettings& s)
{
    if (!s.autoVolumeStep || !s.volumeSteps.empty() || !scene.volumes || scene.volumes->volumeCount() == 0) {
        return {};
    }
    LightDesc light = scene.light;
    if (light.type == LightType::Point) {
        // One choice for all six faces (so that they agree where they overlap): the face's
        // that looks at the middle of the scene.
        Vec3 lo, hi;
        int face = 0;
        if (rayStartBounds(scene.surfaces, scene.volumes, lo, hi)) {
            face = cubeFaceOf((lo + hi) * 0.5 - light.from);
        }
        light = cubeFaceLight(light, face, s.width);
    }
    std::vector<VolumeStepChoice> choices = scene.volumes->chooseSteps(autoVolumeStepBudget(s), light);
    s.volumeSteps.clear();
    double finest = INFINITY;
    for (const VolumeStepChoice& c : choices) {
        s.volumeSteps.push_back(c.step);
        finest = std::min(finest, c.step);
    }
    s.volumeStep = finest;
    return choices;
}

} // namespace dsm

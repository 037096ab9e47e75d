#pragma once
/// @file Study.h
/// @brief `dsm study`: what each bake knob (samples, volume step, epsilon) costs a scene in
/// time and size and buys in accuracy, measured against a high-quality reference bake at
/// probe points where shadows matter (docs/ACCURACY.md).

#include "apps/SceneFile.h"
#include "io/DeepShadowMap.h"

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace dsm {

struct StudyOptions
{
    std::string outputDir;
    bool quick = false;        ///< the knobs one at a time only, no joint grid
    int threads = 0;           ///< bake threads (0: all)
    int probes = 2000;         ///< probe points (half from the camera when the scene has one)
    int referenceSamples = 16; ///< the reference's n x n samples per pixel
    int referenceStepDivisor = 8; ///< the reference's volume step: the scene's / this
    /// The reference's compression tolerance: 0 keeps every node (an epsilon-0 reference of
    /// the example at 256^2 is 650 MB); 1e-4 is 10 to 100 times below the errors worth reporting.
    float referenceEpsilon = 1e-4f;
    PixelFilter lookupFilter{FilterType::Triangle, 2.0}; ///< how runs and reference are looked up
    bool keepMaps = false;     ///< keep every run's map in DIR/maps (else only the reference)
    std::string plotScript;    ///< scripts/plot_study.py; empty: found next to the binary or in the source tree
    std::uint32_t probeSeed = 1;
};

/// Max, mean and 99th percentile of absolute errors over the probe points.
struct ErrorStats
{
    double max = 0, mean = 0, p99 = 0;
    static ErrorStats of(std::vector<double> errors);
};

struct StudyRun
{
    std::string knob; ///< "scene", "samples", "volume_step", "epsilon" or "grid"
    int samples = 0;
    double volumeStep = 0;
    float epsilon = 0;
    double bakeSeconds = 0;
    std::uint64_t fileBytes = 0, nodes = 0;
    double lookupNs = 0;     ///< per filtered lookup, one thread, warm cache
    ErrorStats mapError;     ///< |V_run - V_reference|, same lookup
    ErrorStats shadowError;  ///< |V_run - T_traced|
};

struct StudyResult
{
    std::string scene;
    BakeSettings base;      ///< the scene's own settings (threads from the options)
    BakeSettings reference; ///< what the reference was baked with
    double referenceSeconds = 0;
    double referenceCompressionError = 0; ///< measured by its bake, at most referenceEpsilon
    /// The reference against two of half its cost (about half the rays; twice the step when
    /// the scene has volumes): an upper estimate of the reference's own error.
    ErrorStats selfErrorSamples, selfErrorStep;
    int halfSamples = 0; ///< the samples of the first of those
    bool hasVolumes = false;
    std::size_t cameraProbes = 0, lightProbes = 0;
    std::vector<StudyRun> runs;
    std::vector<std::size_t> pareto; ///< runs on the front of map_error p99 against bake seconds
};

/// One line per step, for the user (progress).
using StudyLog = std::function<void(const std::string&)>;

/// @brief Bakes the reference and every run of @a scene into options.outputDir/maps and
/// measures them. @throw ValueError, SceneError, IoError
StudyResult runStudy(const Scene& scene, const StudyOptions& options, const StudyLog& log);

/// Writes study.json and study.csv into options.outputDir, then draws pareto.png with the
/// plotting script when Python and matplotlib are there (else says why, in @a log).
void writeStudy(const StudyResult& result, const StudyOptions& options, const StudyLog& log);

/// The printed table: one row per run.
std::string studyTable(const StudyResult& result);

/// What `dsm bake --max-error E` chose, and what it measured.
struct MaxErrorChoice
{
    double requested = 0;
    BakeSettings settings;         ///< the scene's, with the chosen samples, step and epsilon
    std::vector<int> pilotTiles;   ///< the tiles measured (none: nothing to measure)
    std::size_t probes = 0;
    int referenceSamples = 0;
    double referenceSelfError = 0; ///< the pilot reference against one of half its rays (p99)
    double predicted = 0;          ///< samples' + step's + epsilon, as measured on the pilot
    double achievedP99 = 0, achievedMax = 0; ///< the chosen settings' own pilot bake
    bool met = false;
    bool hasVolumes = false;
    /// One line for the map's metadata and the summary.
    std::string describe() const;
};

/// @brief Picks the cheapest samples, volume step and epsilon whose map error (p99 of
/// |V - V_reference| over probe points, as `dsm study` measures it) is predicted to stay
/// within @a maxError: on 8 pilot tiles drawn in proportion to how often the light is
/// partly blocked in them (so their probes follow `dsm study`'s), it bakes a 16x16-sample reference at a quarter of the step and the knobs
/// one at a time (samples 1, 2, 4, 8 at half the step; steps 4h, 2h, h at 4x4), models
/// the error as samples' + step's + epsilon, and the cost as n^2 (a + b / h) from the pilot
/// times; then bakes the choice on the pilot (the same pixels the full map will have) and
/// measures it, raising the samples if it missed. Knobs in @a fixed keep the scene's
/// values. docs/ACCURACY.md.
/// @throw as bake
MaxErrorChoice chooseForMaxError(const Scene& scene, double maxError, const ExplicitKnobs& fixed, int threads,
                                 const StudyLog& log);

/// Indices of the points (x[i], y[i]) no other point beats in both (ties: the first kept).
std::vector<std::size_t> paretoFront(const std::vector<double>& x, const std::vector<double>& y);

} // namespace dsm

#pragma once
/// @file Study.h
/// @brief `dsm study`: what each bake knob (samples, volume step, epsilon) costs a scene in
/// time and size and buys in accuracy, measured against a high-quality reference bake at
/// probe points where shadows matter (docs/ACCURACY.md).

#include "tune/Probes.h"
#include "scene/SceneFile.h"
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
    bool keepMaps = false;     ///< keep the reference's and every run's map in DIR/maps (else none stays)
    /// A map of the same scene, light and resolution to measure against instead of baking a
    /// reference (a kept study reference, a production gold map): its own error is not known
    /// to the study, and is reported as such.
    std::string referenceMap;
    bool sceneOnly = false;    ///< one run: the scene's own settings (to measure a choice)
    std::string plotScript;    ///< scripts/plot_study.py; empty: found next to the binary or in the source tree
    std::uint32_t probeSeed = 1;
};

struct StudyRun
{
    std::string knob; ///< "scene", "samples", "volume_step", "epsilon", "adaptive" or "grid"
    int samples = 0;
    int minSamples = 0; ///< adaptive runs: from minSamples^2 per pixel to samples^2 (0: uniform)
    std::uint64_t refinedPixels = 0; ///< adaptive runs: the pixels baked at samples^2
    double volumeStep = 0;
    float epsilon = 0;
    double bakeSeconds = 0;
    std::uint64_t fileBytes = 0, nodes = 0;
    double lookupNs = 0;     ///< per filtered lookup, one thread, warm cache
    ErrorStats mapError;     ///< |V_run - V_reference|, same lookup
    ErrorStats shadowError;  ///< |V_run - T_traced|
    /// Its map error measured below the reference's own: the study cannot resolve it, and ranks
    /// it at the reference's error instead.
    bool belowReferenceError = false;
};

struct StudyResult
{
    std::string scene;
    BakeSettings base;      ///< the scene's own settings (threads from the options)
    BakeSettings reference; ///< what the reference was baked with (unknown if given)
    std::string referenceMap; ///< the given reference, or empty: baked by the study
    double referenceSeconds = 0;
    double referenceCompressionError = 0; ///< measured by its bake, at most referenceEpsilon
    /// The reference against two of half its cost (about half the rays; twice the step when
    /// the scene has volumes): an upper estimate of the reference's own error.
    ErrorStats selfErrorSamples, selfErrorStep;
    int halfSamples = 0; ///< the samples of the first of those
    bool hasVolumes = false;
    std::size_t cameraProbes = 0, lightProbes = 0;
    std::vector<StudyRun> runs;
    /// The reference's own error (p99; the larger of its two self-checks), what the study
    /// resolves; 0 for a given reference, whose error is not known.
    double referenceOwnError = 0;
    /// Runs on the front of map error p99 (ranked at referenceOwnError when below it) against
    /// bake seconds.
    std::vector<std::size_t> pareto;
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

/// @brief Marks each run measured below @a referenceOwnError (belowReferenceError) and
/// returns the Pareto front of map error p99 against bake seconds, each run ranked at the
/// larger of its error and the reference's: the study cannot tell apart what its reference
/// does not resolve.
std::vector<std::size_t> rankRuns(std::vector<StudyRun>& runs, double referenceOwnError);

/// Indices of the points (x[i], y[i]) no other point beats in both (ties: the first kept).
std::vector<std::size_t> paretoFront(const std::vector<double>& x, const std::vector<double>& y);

} // namespace dsm

#pragma once
/// @file MaxError.h
/// @brief `dsm bake --max-error E`: the cheapest samples, volume step and epsilon for a map
/// error, measured on pilot tiles (docs/ACCURACY.md).

#include "scene/SceneFile.h"

#include <functional>
#include <string>
#include <vector>

namespace dsm {

/// One line per step, for the user.
using MaxErrorLog = std::function<void(const std::string&)>;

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
/// within @a maxError. On 8 pilot tiles drawn in proportion to how often the light is partly
/// blocked in them (so their probes follow `dsm study`'s), it bakes a reference at a quarter
/// of the step (16x16 samples, 32x32 or 64x64 while its own noise exceeds maxError / 3) and
/// the knobs one at a time (samples 1, 2, 4, 8 and the ladder's other bakes at the
/// reference's step; steps 4h, 2h, h at 4x4), models the error as samples' + step's +
/// epsilon and the cost as n^2 (a + b / h) from the pilot times, then bakes the choice on the
/// pilot (the same pixels the full map will have) and measures it, raising the samples if it
/// missed, or trying up to three cheaper combinations if it measured under 0.75 maxError
/// (the first within 0.9 maxError wins). Knobs in @a fixed keep the scene's values.
/// docs/ACCURACY.md.
/// @throw as bake
MaxErrorChoice chooseForMaxError(const Scene& scene, double maxError, const ExplicitKnobs& fixed, int threads,
                                 const MaxErrorLog& log);

/// @brief A bake's cost in counted work, never read from a clock, so that the same scene gives
/// the same choice on any machine, at any load and for any thread count: modelled core-seconds,
/// RAY_NS per sample ray plus VOLUME_SAMPLE_NS per marched volume sample plus NODE_NS per node
/// of the pixels' functions before compression (surface hits cost through the nodes they make).
/// The weights were fitted to 14 single-thread bakes of a quad, the furball, a box volume and
/// procedural smoke, within 20% of their CPU time but for two fine-step boxes (docs/ACCURACY.md).
double countedCost(const BakeSummary& summary);
constexpr double RAY_NS = 150.0, VOLUME_SAMPLE_NS = 40.0, NODE_NS = 40.0;

/// One combination of the knobs the model can predict: its error (samples' + step's +
/// epsilon, as measured on the pilot) and its cost, n^2 (a + b / h) from the pilot bakes'
/// counted cost (countedCost).
struct KnobCombination
{
    int n;            ///< n x n samples
    double h;         ///< volume step
    float eps;        ///< epsilon
    double stepError; ///< the step's part of predicted
    double predicted, cost;
};

/// What searchCheaper baked, what each measured, and which it took (-1: none).
struct CheaperSearch
{
    std::vector<KnobCombination> tried;
    std::vector<double> measured;
    int accepted = -1;
};

/// @brief When the model's choice (of cost @a chosenCost) measured far below @a maxError:
/// measures (@a measureP99, a pilot bake) up to three cheaper combinations of @a all,
/// predicted within twice 0.9 maxError and cheaper than 0.9 chosenCost, cheapest first, and
/// takes the first that measures within 0.9 maxError. Skipped: a combination the model
/// predicts no more accurate than one tried, and one whose samples were tried and missed by
/// more than the step's error can make up (a finer step does not cure coverage noise).
CheaperSearch searchCheaper(std::vector<KnobCombination> all, double chosenCost, double maxError,
                            const std::function<double(const KnobCombination&)>& measureP99);

} // namespace dsm

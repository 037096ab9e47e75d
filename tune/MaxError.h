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
    std::size_t cameraProbes = 0;  ///< of the probes, those the scene's camera sees
    double predicted = 0;          ///< samples' + step's + epsilon, as measured on the pilot
    /// The chosen settings on the pilot: their noise (two seeds), the step's error and epsilon.
    double achievedP99 = 0, achievedMax = 0;
    bool met = false;
    bool hasVolumes = false;
    /// One line for the map's metadata and the summary.
    std::string describe() const;
};

/// @brief Picks the cheapest samples, volume step and epsilon whose map error (p99 of
/// |V - V_exact| over probe points, as `dsm study` measures it) is predicted to stay within
/// @a maxError, from differences of cheap bakes on pilot tiles, never a high-sample reference.
/// - The tiles (16, at most a sixteenth of the map's) are drawn in proportion to how often
///   the light is partly blocked in them; the probes are the light points a 2x2 bake shows
///   partly shadowed there and the points the scene's camera sees there.
/// - Coverage noise at n x n: two seeds' difference (sqrt(2) times either's noise), for n = 1,
///   2, 4, ... until it, or its extrapolation to the next count, is under 0.6 maxError.
/// - The step's error: one seed at steps 4h, 2h, h (and h/2 when h's is above maxError / 3;
///   the same rays, so the noise cancels), summed down the ladder.
/// - Epsilon: the compression's exact bound.
/// The model adds the three; the cost is n^2 (a + b / h) in counted work. The choice is then
/// measured on the pilot (its own noise from two seeds), its samples raised if it missed, or
/// up to three cheaper combinations tried if it measured under 0.75 maxError (the first
/// within 0.9 maxError wins). Knobs in @a fixed keep the scene's values. docs/ACCURACY.md.
/// @throw as bake
MaxErrorChoice chooseForMaxError(const Scene& scene, double maxError, const ExplicitKnobs& fixed, int threads,
                                 const MaxErrorLog& log);

/// @brief Knobs that meet the error on every frame @a choices was made on (a sequence's
/// sampled frames): the most samples, the finest step (per volume where the choices have the
/// same volumes) and the smallest epsilon of them; predicted and achieved are the largest,
/// met only if every frame's was. The first choice's pilot is described.
/// @throw ValueError if @a choices is empty
MaxErrorChoice combineChoices(const std::vector<MaxErrorChoice>& choices);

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
/// predicted within @a window x 0.9 maxError and cheaper than 0.9 chosenCost, cheapest first,
/// and takes the first that measures within 0.9 maxError. Skipped: a combination the model
/// predicts no more accurate than one tried, and one whose samples were tried and missed by
/// more than the step's error can make up (a finer step does not cure coverage noise). The
/// window is CHEAPER_WINDOW: the model's terms are measured directly (noise from two seeds),
/// so a combination it predicts far above E does not meet it.
constexpr double CHEAPER_WINDOW = 1.25;
CheaperSearch searchCheaper(std::vector<KnobCombination> all, double chosenCost, double maxError,
                            const std::function<double(const KnobCombination&)>& measureP99,
                            double window = CHEAPER_WINDOW);

} // namespace dsm

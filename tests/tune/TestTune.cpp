// tune/: the statistics the study and max_error measure with, the study's Pareto front and
// max_error's search for cheaper knobs, against hand-computed values (no bake).

#include "tune/MaxError.h"
#include "tune/Probes.h"
#include "tune/Study.h"

#include <catch2/catch.hpp>

#include <cmath>
#include <map>
#include <sstream>

using namespace dsm;

TEST_CASE("ErrorStats: max, mean and the nearest-rank 99th percentile", "[tune]")
{
    std::vector<double> e;
    for (int i = 1; i <= 200; ++i) {
        e.push_back(i * 0.01); // 0.01 .. 2.00
    }
    const ErrorStats s = ErrorStats::of(e);
    CHECK(s.max == Approx(2.0));
    CHECK(s.mean == Approx(1.005));
    CHECK(s.p99 == Approx(1.98)); // rank ceil(0.99 * 200) = 198
    CHECK(ErrorStats::of({}).max == 0.0);
    CHECK(ErrorStats::of({0.5}).p99 == 0.5);
}

TEST_CASE("errorsBetween: per probe the largest channel difference of two maps' values", "[tune]")
{
    const std::vector<std::array<float, 3>> a{{0.5f, 0.5f, 0.5f}, {1.0f, 0.2f, 1.0f}};
    const std::vector<std::array<float, 3>> b{{0.25f, 0.5f, 0.5f}, {1.0f, 1.0f, 0.5f}};
    const ErrorStats e = errorsBetween(a, b);
    CHECK(e.max == Approx(0.8));
    CHECK(e.mean == Approx((0.25 + 0.8) / 2));
    CHECK_THROWS(errorsBetween(a, {b[0]}));
}

TEST_CASE("paretoFront keeps the points nothing beats in both time and error", "[tune]")
{
    //                        0    1    2    3    4    5
    const std::vector<double> t{1.0, 2.0, 3.0, 2.5, 1.0, 4.0};
    const std::vector<double> e{0.5, 0.2, 0.1, 0.3, 0.5, 0.1};
    // 3 is beaten by 1; 4 ties 0 exactly (the first kept); 5 is beaten by 2.
    CHECK(paretoFront(t, e) == std::vector<std::size_t>{0, 1, 2});
}

TEST_CASE("searchCheaper: cheapest first, never a try the model or an earlier try rules out, at most three",
          "[tune]")
{
    // The example's pilot at E = 0.05: cost n^2 (0.01 + 0.001 / h), epsilon E/2 .. E/8; the
    // model chose 5x5 at step 0.08 and it measured far below E. A pilot bake "measures" its
    // samples' noise and its step's error in quadrature.
    const std::vector<float> eps{0.025f, 0.0167f, 0.0125f, 0.0083f, 0.00625f};
    auto all = [&](const std::map<int, double>& en, const std::map<double, double>& eh) {
        std::vector<KnobCombination> c;
        for (const auto& [n, e] : en) {
            for (const auto& [h, stepError] : eh) {
                for (const float x : eps) {
                    c.push_back({n, h, x, stepError, e + stepError + double(x), double(n) * n * (0.01 + 0.001 / h)});
                }
            }
        }
        return c;
    };
    // The rules below with a window of 2 (the model's prediction up to twice 0.9 E); the
    // default window, last.
    auto search = [&](const std::map<int, double>& en, const std::map<double, double>& eh, double chosenCost,
                      const std::map<int, double>& noise, double window = 2.0) {
        const CheaperSearch s = searchCheaper(
            all(en, eh), chosenCost, 0.05,
            [&](const KnobCombination& c) { return std::hypot(noise.at(c.n), c.stepError); }, window);
        std::ostringstream os;
        for (std::size_t i = 0; i < s.tried.size(); ++i) {
            os << s.tried[i].n << "@" << s.tried[i].h << "/" << s.tried[i].eps << (int(i) == s.accepted ? "*" : "") << " ";
        }
        return os.str();
    };
    const std::map<int, double> en{{2, 0.0719}, {3, 0.053}, {4, 0.0398}, {5, 0.030}}; // the model's
    const std::map<int, double> noise{{2, 0.07}, {3, 0.0517}, {4, 0.037}, {5, 0.025}};  // the bakes'
    const double fiveAt008 = 25 * (0.01 + 0.001 / 0.08);

    // The step changes nothing: 2x2 at a finer step is no try (the model predicts it no more
    // accurate); 3x3 and 4x4 are, and 4x4 measures within 0.9 E.
    const std::map<double, double> flat{{0.02, 0.0}, {0.04, 0.0}, {0.08, 0.0}};
    CHECK(search(en, flat, fiveAt008, noise) == "2@0.08/0.00625 3@0.08/0.00625 4@0.08/0.00625* ");

    // The example's steps (0.0091 at 0.08, 0.0015 at 0.04): a finer step is predicted a little
    // more accurate, but 2x2 and 3x3 at 0.08 missed by more than the step can make up (3x3:
    // 0.0525 measured, 0.0517 at step 0.04), so 4x4 gets the third try.
    const std::map<double, double> example{{0.02, 0.0004}, {0.04, 0.0015}, {0.08, 0.0091}};
    CHECK(search(en, example, fiveAt008, noise) == "2@0.08/0.00625 3@0.08/0.00625 4@0.08/0.00625* ");

    // A step that matters (0.05 at 0.08: ruled out by the model, 0.106 > 2 x 0.9 E): 2x2 at
    // 0.04 misses (0.0465) by less than its step's error (0.02) makes up, so 2x2 at 0.02 is
    // tried and meets; 3x3 at 0.08, cheaper than that, is ruled out by the model.
    const std::map<int, double> en2{{2, 0.05}, {3, 0.04}, {4, 0.03}, {5, 0.025}};
    const std::map<int, double> noise2{{2, 0.042}, {3, 0.03}, {4, 0.02}, {5, 0.015}};
    const std::map<double, double> rough{{0.02, 0.0}, {0.04, 0.02}, {0.08, 0.05}};
    CHECK(search(en2, rough, 25 * (0.01 + 0.001 / 0.04), noise2) == "2@0.04/0.00625 2@0.02/0.00625* ");

    // Nothing cheaper than 0.9 of the choice's cost: no try.
    CHECK(search(en, flat, 4 * (0.01 + 0.001 / 0.08), noise).empty());
    // At most three tries, none taken when all miss.
    const std::map<int, double> loud{{2, 0.08}, {3, 0.07}, {4, 0.06}, {5, 0.05}};
    CHECK(search(en, flat, fiveAt008, loud) == "2@0.08/0.00625 3@0.08/0.00625 4@0.08/0.00625 ");
    // The default window, 1.25 x 0.9 E = 0.05625: 2x2 (0.0719 + epsilon) and 3x3 (0.053 +
    // 0.00625 = 0.0593) are predicted too far above E to try; 4x4 is tried and meets.
    CHECK(CHEAPER_WINDOW == 1.25);
    CHECK(search(en, flat, fiveAt008, noise, CHEAPER_WINDOW) == "4@0.08/0.00625* ");
}

TEST_CASE("countedCost is the documented weighted count of the bake's work, and reads no clock", "[tune]")
{
    BakeSummary s;
    s.rays = 1000000;
    s.volume.samples = 2000000;
    s.nodesBeforeCompression = 3000000;
    s.surface.hits = 7000000; // hits cost through the nodes they make
    // 150 ns a ray, 40 a volume sample, 40 a node: 0.15 + 0.08 + 0.12 modelled core-seconds.
    CHECK(countedCost(s) == Approx(0.35).epsilon(1e-12));
    for (const double seconds : {0.0, 0.001, 3.7, 1e6}) {
        s.seconds = seconds;
        CHECK(countedCost(s) == Approx(0.35).epsilon(1e-12));
    }
}

TEST_CASE("rankRuns marks the runs below the reference's own error and ranks them at it", "[tune]")
{
    auto run = [](double seconds, double p99) {
        StudyRun r;
        r.bakeSeconds = seconds;
        r.mapError.p99 = p99;
        return r;
    };
    // Each slower run more accurate: all four on the front, measured as they are.
    std::vector<StudyRun> runs{run(1, 0.05), run(2, 0.01), run(4, 0.002), run(8, 0.001)};
    CHECK(rankRuns(runs, 0.0) == std::vector<std::size_t>{0, 1, 2, 3});
    CHECK_FALSE(runs[3].belowReferenceError);
    // A reference of error 0.005 cannot tell the last two apart: both rank at 0.005, and the
    // slower is beaten.
    CHECK(rankRuns(runs, 0.005) == std::vector<std::size_t>{0, 1, 2});
    CHECK_FALSE(runs[0].belowReferenceError);
    CHECK_FALSE(runs[1].belowReferenceError);
    CHECK(runs[2].belowReferenceError);
    CHECK(runs[3].belowReferenceError);
}

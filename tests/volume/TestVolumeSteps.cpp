// A step per volume, and "volume_step": "auto": each volume's lattice, the finest where they
// overlap, and chosen steps checked on rays the choice never saw, against fine marches.

#include "TestGrids.h"
#include "VolumeTestUtil.h"

#include "core/Error.h"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>

using namespace dsm;
using namespace dsm::test;

namespace {

TransmittanceFunction marchSteps(const VolumeScene& scene, const Ray& ray, const std::vector<double>& steps,
                                 VolumeMarchStats* stats = nullptr)
{
    auto marcher = scene.makeMarcher(steps);
    VolumeTransmittanceBuilder builder(scene.channels());
    marcher->march(ray, builder);
    if (stats) {
        *stats = marcher->stats();
    }
    return builder.finish();
}

// Smooth swirls plus per-voxel noise: density a grid resolves but that is not linear, so the
// trapezoid rule's error depends on the step. In index space, so a finer grid of the same
// spec is the same smoke at a finer resolution.
float roughSmoke(const Vec3& p)
{
    const auto ix = static_cast<std::uint32_t>(p.x), iy = static_cast<std::uint32_t>(p.y),
               iz = static_cast<std::uint32_t>(p.z);
    std::uint32_t h = ix * 73856093u ^ iy * 19349663u ^ iz * 83492791u;
    h ^= h >> 13;
    h *= 0x5bd1e995u;
    h ^= h >> 15;
    const double noise = double(h & 0xffff) / 65535.0;
    const double swirl = 0.5 + 0.5 * std::sin(0.45 * p.x + 0.8 * p.y) * std::cos(0.6 * p.z);
    return static_cast<float>(0.2 + 1.5 * swirl + 0.6 * noise);
}

GridSpec roughGrid(double voxel, const Vec3& origin)
{
    GridSpec g;
    g.voxelSize = voxel;
    g.origin = origin;
    g.hi[0] = g.hi[1] = g.hi[2] = 39;
    g.density = roughSmoke;
    return g;
}

LightDesc skewLight()
{
    LightDesc l;
    l.type = LightType::Directional;
    l.from = Vec3(10, 30, 7);
    l.to = Vec3(2, 2, 2);
    l.up = Vec3(0, 0, 1);
    return l;
}

// p99 over fresh rays (another generator than the choice's) through [lo, hi] along the
// light of max |T_step - T_fine|, T_fine marched at voxel / 64.
double independentP99(const VolumeScene& scene, const Vec3& lo, const Vec3& hi, const LightDesc& light,
                      const std::vector<double>& steps, double voxel)
{
    const Vec3 d = normalize(light.to - light.from);
    const double diagonal = length(hi - lo);
    std::mt19937 rng(99);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    std::vector<double> errors;
    std::vector<double> fine(steps.size(), voxel / 64);
    for (int i = 0; errors.size() < 400 && i < 4000; ++i) {
        const Vec3 p(lo.x + unit(rng) * (hi.x - lo.x), lo.y + unit(rng) * (hi.y - lo.y),
                     lo.z + unit(rng) * (hi.z - lo.z));
        const Ray ray = makeRay(p - d * diagonal, d, 0.0, 2.0 * diagonal);
        const TransmittanceFunction reference = marchSteps(scene, ray, fine);
        if (reference.size() == 0 || reference.value(reference.size() - 1) > 0.99f) {
            continue; // the choice measures rays through density, as probes sit in shadows
        }
        errors.push_back(maxAbsDifference(marchSteps(scene, ray, steps), reference));
    }
    REQUIRE(errors.size() >= 200);
    std::sort(errors.begin(), errors.end());
    return errors[static_cast<std::size_t>(0.99 * double(errors.size() - 1))];
}

} // namespace

TEST_CASE("Volume steps: each volume is sampled on its own lattice, and overlaps on the finest", "[volume][step]")
{
    VolumeScene scene;
    scene.addBox(box(Vec3(0, 0, 0), Vec3(1, 1, 1), 0.5f));
    scene.addBox(box(Vec3(2, 0, 0), Vec3(3, 1, 1), 0.25f));
    const Ray ray = makeRay(Vec3(-1, 0.5, 0.5), Vec3(1, 0, 0), 0.0, 10.0);
    VolumeMarchStats stats;
    const TransmittanceFunction t = marchSteps(scene, ray, {0.1, 0.01}, &stats);
    // Lattice x = k h (the ray starts at x = -1 with t = x + 1); the faces are sampled
    // exactly and lattice points on them dropped: 9 + 2 in the first box, 99 + 2 in the second.
    CHECK(stats.samples == 9 + 2 + 99 + 2);
    CHECK(t.value(t.size() - 1) == Approx(std::exp(-0.5 - 0.25)).epsilon(1e-6));

    // Swapped, the counts swap.
    marchSteps(scene, ray, {0.01, 0.1}, &stats);
    CHECK(stats.samples == 99 + 2 + 9 + 2);

    // Overlapping: [0, 2] at 0.1 and [1, 3] at 0.01. Pieces [0, 1] (box 1 alone), [1, 2]
    // (both: the finer step), [2, 3] (box 2 alone); each piece samples its two ends (where
    // the set of volumes changes, both limits of the jump).
    VolumeScene overlap;
    overlap.addBox(box(Vec3(0, 0, 0), Vec3(2, 1, 1), 0.5f));
    overlap.addBox(box(Vec3(1, 0, 0), Vec3(3, 1, 1), 0.25f));
    const TransmittanceFunction u = marchSteps(overlap, ray, {0.1, 0.01}, &stats);
    CHECK(stats.samples == (1 + 9 + 1) + (1 + 99 + 1) + (1 + 99 + 1));
    CHECK(u.value(u.size() - 1) == Approx(std::exp(-1.0 - 0.5)).epsilon(1e-6));
}

TEST_CASE("Volume steps: one step per volume, each finite and positive", "[volume][step]")
{
    VolumeScene scene;
    scene.addBox(box(Vec3(0, 0, 0), Vec3(1, 1, 1), 0.5f));
    scene.addBox(box(Vec3(2, 0, 0), Vec3(3, 1, 1), 0.25f));
    CHECK(scene.volumeCount() == 2);
    CHECK_THROWS_AS(scene.makeMarcher(std::vector<double>{0.1}), ValueError);
    CHECK_THROWS_AS(scene.makeMarcher(std::vector<double>{0.1, 0.0}), ValueError);
    CHECK_THROWS_AS(scene.makeMarcher(std::vector<double>{0.1, NAN}), ValueError);
    CHECK_THROWS_AS(scene.chooseSteps(0.0, skewLight()), ValueError);
    CHECK_THROWS_AS(scene.chooseSteps(1.0, skewLight()), ValueError);
}

TEST_CASE("Volume steps auto: a box is exact at any step, so it gets one as long as itself", "[volume][step]")
{
    VolumeScene scene;
    scene.addBox(box(Vec3(0, 0, 0), Vec3(3, 4, 12), 0.2f));
    const std::vector<VolumeStepChoice> c = scene.chooseSteps(0.001, skewLight());
    REQUIRE(c.size() == 1);
    CHECK(c[0].step == Approx(13.0));
    CHECK(c[0].rays == 0);
    CHECK(c[0].withinBudget);
    // And marching it at that step is still exact.
    const Ray ray = makeRay(Vec3(1, 2, -1), Vec3(0, 0, 1), 0.0, 20.0);
    const TransmittanceFunction t = marchSteps(scene, ray, {c[0].step});
    CHECK(t.value(t.size() - 1) == Approx(std::exp(-2.4)).epsilon(1e-6));
}

TEST_CASE("Volume steps auto: the chosen step keeps the error within budget on rays it never saw",
          "[volume][step]")
{
    const double voxel = 0.1;
    VolumeScene scene;
    VdbVolumeDesc g;
    g.file = writeGrids("steps_rough.vdb", {roughGrid(voxel, Vec3(0, 0, 0))});
    g.densityScale = 2.0f;
    scene.addVdb(g);
    const LightDesc light = skewLight();
    double previous = INFINITY;
    for (const double budget : {0.02, 0.005, 0.001}) {
        const std::vector<VolumeStepChoice> c = scene.chooseSteps(budget, light);
        REQUIRE(c.size() == 1);
        INFO("budget " << budget << ": step " << c[0].step << " (" << c[0].step / voxel << " voxels), measured "
                       << c[0].error);
        CHECK(c[0].voxelSize == Approx(voxel));
        CHECK(c[0].rays == 256);
        CHECK(c[0].withinBudget);
        CHECK(c[0].error <= budget);
        CHECK(c[0].step <= previous); // a smaller budget never gets a coarser step
        previous = c[0].step;
        const double achieved = independentP99(scene, Vec3(0, 0, 0), Vec3(3.9, 3.9, 3.9), light, {c[0].step}, voxel);
        INFO("independent p99 " << achieved);
        CHECK(achieved <= 1.2 * budget);
        // Not wastefully fine: the error is within a small factor of the budget (the ladder
        // halves the step, the h^2 law then grows it back towards the budget).
        CHECK(achieved >= budget / 3);
    }
    // Deterministic.
    const std::vector<VolumeStepChoice> a = scene.chooseSteps(0.005, light), b = scene.chooseSteps(0.005, light);
    CHECK(a[0].step == b[0].step);
    CHECK(a[0].error == b[0].error);
}

TEST_CASE("Volume steps auto: a coarse and a fine smoke in one scene each get their own step", "[volume][step]")
{
    // The same smoke at voxel 0.1 and 0.02 (40^3 voxels each), side by side: the step follows
    // the voxel, about 5x apart, where one world step would over-sample the coarse smoke by 5x
    // or under-sample the fine one.
    VolumeScene scene;
    VdbVolumeDesc coarse, fine;
    coarse.file = writeGrids("steps_coarse.vdb", {roughGrid(0.1, Vec3(0, 0, 0))});
    fine.file = writeGrids("steps_fine.vdb", {roughGrid(0.02, Vec3(6, 0, 0))});
    coarse.densityScale = 2.0f;
    fine.densityScale = 10.0f; // the same optical depth per voxel
    scene.addVdb(coarse);
    scene.addVdb(fine);
    const std::vector<VolumeStepChoice> c = scene.chooseSteps(0.005, skewLight());
    REQUIRE(c.size() == 2);
    CHECK(c[0].voxelSize == Approx(0.1));
    CHECK(c[1].voxelSize == Approx(0.02));
    CHECK(c[0].step / c[1].step == Approx(5.0).epsilon(0.3));
    // Each within budget on its own fresh rays, with both volumes' steps in the marcher.
    const std::vector<double> steps{c[0].step, c[1].step};
    CHECK(independentP99(scene, Vec3(0, 0, 0), Vec3(3.9, 3.9, 3.9), skewLight(), steps, 0.1) <= 1.2 * 0.005);
    CHECK(independentP99(scene, Vec3(6, 0, 0), Vec3(6.78, 0.78, 0.78), skewLight(), steps, 0.02) <= 1.2 * 0.005);
}


// "volume_step": "auto": each volume's step from its own voxels and densities, measured along
// the light's rays. docs/ACCURACY.md derives the ladder and the h^2 refinement used here.

#include "core/Error.h"
#include "volume/detail/VolumeData.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>

namespace dsm {
namespace detail {
namespace {

constexpr int TEST_RAYS = 256;          // rays through density each volume is measured on
constexpr int MAX_CANDIDATE_RAYS = 16 * TEST_RAYS; // rays tried to find them (sparse smoke)
constexpr double FINE_DIVISOR = 32.0;   // the fine march: voxel / 32
// The steps tried, in voxels, coarsest first. Above 4 voxels a march skips features the
// grid resolves, and the error stops following the step's square (docs/ACCURACY.md).
constexpr double LADDER[] = {4.0, 2.0, 1.0, 0.5, 0.25, 0.125};
constexpr double FINEST_STEP_IN_VOXELS = 1.0 / 16.0; // below this, the fine march is no reference

double worldDiagonal(const VolumeData& v)
{
    return length(v.localToWorld.transformVector(v.localMax - v.localMin));
}

double p99(std::vector<double> errors)
{
    if (errors.empty()) {
        return 0.0;
    }
    std::sort(errors.begin(), errors.end());
    return errors[static_cast<std::size_t>(0.99 * double(errors.size() - 1))];
}

// One grid's test rays, their fine transmittance, and the error of a step against it.
class StepProbe
{
public:
    StepProbe(const std::shared_ptr<const VolumeData>& v, std::uint32_t index, int channels, const LightDesc& light,
              double voxel)
        : mVolume{v}, mChannels(channels), mBuilder(channels)
    {
        const double diagonal = worldDiagonal(*v);
        worldBox(*v, mLo, mHi);
        const Vec3 axis = normalize(light.to - light.from);
        std::unique_ptr<VolumeMarcher> fine = marcher(voxel / FINE_DIVISOR);
        std::mt19937_64 rng(0x5eedULL + index); // the same rays on every run
        std::uniform_real_distribution<double> unit(0.0, 1.0);
        for (int tries = 0; tries < MAX_CANDIDATE_RAYS && static_cast<int>(mRays.size()) < TEST_RAYS; ++tries) {
            const Vec3 local(v->localMin.x + unit(rng) * (v->localMax.x - v->localMin.x),
                             v->localMin.y + unit(rng) * (v->localMax.y - v->localMin.y),
                             v->localMin.z + unit(rng) * (v->localMax.z - v->localMin.z));
            const Vec3 p = v->localToWorld.transformPoint(local);
            Ray ray;
            if (light.type == LightType::Spot) {
                const Vec3 toPoint = p - light.from;
                const double distance = length(toPoint);
                if (!(distance > 0.0)) {
                    continue;
                }
                ray.direction = toPoint / distance;
                ray.origin = light.from;
                ray.tMax = distance + diagonal;
            } else {
                ray.direction = axis;
                ray.origin = p - axis * diagonal;
                ray.tMax = 2.0 * diagonal;
            }
            // Not started at the volume's box: the bake's rays start at the scene's bounds,
            // and a sample on the box face would sit exactly on the kink where density
            // starts, hiding the error a step makes there. Depth counts from the ray's
            // origin, near the volume: small numbers in float, wherever the world is.
            if (!ray.clipToBox(mLo, mHi)) {
                continue;
            }
            const double before = 0.5 * diagonal; // the ray starts this far before the box
            ray.origin = ray.origin - ray.direction * before;
            ray.tMax += before;
            ray.depthOffset = 0.0;
            TransmittanceFunction t = march(*fine, ray);
            bool shadowed = false; // the ray meets density worth measuring
            for (int c = 0; c < t.channels() && t.size() > 0; ++c) {
                shadowed = shadowed || t.value(t.size() - 1, c) < 0.99f;
            }
            if (shadowed) {
                mRays.push_back(ray);
                mFine.push_back(std::move(t));
            }
        }
    }

    int rays() const { return static_cast<int>(mRays.size()); }

    // p99 over the rays of max |T_step - T_fine|.
    double error(double step)
    {
        std::unique_ptr<VolumeMarcher> m = marcher(step);
        std::vector<double> errors;
        errors.reserve(mRays.size());
        for (std::size_t i = 0; i < mRays.size(); ++i) {
            errors.push_back(maxAbsDifference(march(*m, mRays[i]), mFine[i]));
        }
        return p99(std::move(errors));
    }

private:
    std::unique_ptr<VolumeMarcher> marcher(double step) const
    {
        return makeSceneMarcher(mVolume, mChannels, {step}, VolumeMarchOptions());
    }
    TransmittanceFunction march(VolumeMarcher& m, const Ray& ray)
    {
        m.march(ray, mBuilder);
        return mBuilder.finish();
    }

    VolumeList mVolume;
    Vec3 mLo, mHi; // the volume's world box
    int mChannels;
    VolumeTransmittanceBuilder mBuilder;
    std::vector<Ray> mRays;
    std::vector<TransmittanceFunction> mFine;
};

VolumeStepChoice chooseGridStep(const std::shared_ptr<const VolumeData>& v, std::uint32_t index, int channels,
                                double budget, const LightDesc& light)
{
    VolumeStepChoice c;
    c.label = v->label;
    c.voxelSize = smallestVoxelSide(*v);
    StepProbe probe(v, index, channels, light, c.voxelSize);
    c.rays = probe.rays();
    if (c.rays == 0) { // no ray found density: the grid is too thin to matter
        c.step = LADDER[0] * c.voxelSize;
        return c;
    }
    // The coarsest rung within budget; when one is, and the next coarser missed, the step's
    // square law (trapezoid error ~ h^2) places the step between them, checked.
    double failed = 0.0; // the rung above the one chosen
    for (const double rung : LADDER) {
        const double h = rung * c.voxelSize;
        const double e = probe.error(h);
        if (e <= budget) {
            c.step = h;
            c.error = e;
            if (failed > 0.0 && e > 0.0) {
                const double grown = std::min(h * std::sqrt(0.8 * budget / e), 0.999 * failed); // 0.8: a margin for the law
                if (grown > h * 1.05) {
                    const double eg = probe.error(grown);
                    if (eg <= budget) {
                        c.step = grown;
                        c.error = eg;
                    }
                }
            }
            return c;
        }
        failed = h;
        c.step = h;
        c.error = e;
    }
    // Even the finest rung missed: shrink by the square law (with the same margin), no finer
    // than the fine march can check, until the error is within budget.
    for (int attempt = 0; attempt < 3 && c.error > budget; ++attempt) {
        const double finest = FINEST_STEP_IN_VOXELS * c.voxelSize;
        if (c.step <= finest) {
            break;
        }
        c.step = std::max(finest, c.step * std::sqrt(0.8 * budget / c.error));
        c.error = probe.error(c.step);
    }
    c.withinBudget = c.error <= budget;
    return c;
}

} // namespace

std::vector<VolumeStepChoice> chooseVolumeSteps(const VolumeList& volumes, int channels, double budget,
                                                const LightDesc& light)
{
    if (!(budget > 0.0 && budget < 1.0)) {
        DSM_THROW(ValueError, "volume step error budget is " << budget << "; expected a value in (0, 1)");
    }
    std::vector<VolumeStepChoice> choices;
    for (std::size_t i = 0; i < volumes.size(); ++i) {
        const VolumeData& v = *volumes[i];
        if (v.kind == VolumeData::Kind::Box || !v.hasDensity) {
            // Constant extinction is integrated exactly between the entry and exit samples;
            // an empty grid is never sampled. Any step does: the box's size.
            VolumeStepChoice c;
            c.label = v.label;
            c.step = std::max(worldDiagonal(v), 1e-6);
            choices.push_back(c);
            continue;
        }
        choices.push_back(chooseGridStep(volumes[i], static_cast<std::uint32_t>(i), channels, budget, light));
    }
    return choices;
}

} // namespace detail
} // namespace dsm

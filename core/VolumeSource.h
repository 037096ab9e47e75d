#pragma once
/// @file VolumeSource.h
/// @brief The interface through which volumes add transmittance to the bake.
///
/// The bake knows volumes only through this interface, so `core` and the surface bake never
/// include OpenVDB; `volume/` implements it. A scene without volumes has no VolumeSource and
/// does no volume work at all.

#include "core/LightProjection.h"
#include "core/Math.h"
#include "core/Ray.h"
#include "core/VolumeTransmittance.h"

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace dsm {

/// Counters a marcher accumulates; summed over threads for the bake's summary.
struct VolumeMarchStats
{
    std::uint64_t rays = 0;      ///< rays that entered some volume
    std::uint64_t samples = 0;   ///< density lookups
    std::uint64_t earlyExits = 0; ///< rays stopped because T fell to the cutoff
};

/// @brief Per-thread marching state (accessors, intersectors). Never shared between threads.
class VolumeMarcher
{
public:
    virtual ~VolumeMarcher() = default;

    /// @brief Marches @a ray between ray.tMin and ray.tMax, adding extinction samples (at the
    /// depths ray.depth(t)) into @a builder, which the caller has reset and will finish.
    /// Samples only inside volumes, on a lattice of the step fixed in world space along the
    /// ray's line (t_k = k step - dot(origin, direction), so where a ray or a span starts
    /// moves no sample), plus the exact entry and exit of each span; stops when
    /// builder.addSample returns false.
    virtual void march(const Ray& ray, VolumeTransmittanceBuilder& builder) = 0;

    virtual const VolumeMarchStats& stats() const = 0;
};

/// @brief One volume's step as chooseSteps found it: the largest whose quadrature error
/// stays within the budget along the light's rays (docs/ACCURACY.md, "volume_step auto").
struct VolumeStepChoice
{
    std::string label;       ///< the volume, for messages ("smoke.vdb:density", "box 2")
    double step = 0;         ///< world units
    double voxelSize = 0;    ///< the grid's smallest voxel side in world units (0 for a box)
    double error = 0;        ///< measured at step: p99 over the test rays of max |T_step - T_fine|
    int rays = 0;            ///< test rays through density it was measured on (0: exact, a box)
    bool withinBudget = true; ///< false if even the finest step tried missed the budget
};

/// @brief All the volumes of a scene, ready to be marched from many threads.
class VolumeSource
{
public:
    virtual ~VolumeSource() = default;

    /// 3 if some volume has an RGB extinction colour, else 1.
    virtual int channels() const = 0;

    /// A marcher for one thread, sampling every @a step world units along a ray (> 0).
    virtual std::unique_ptr<VolumeMarcher> makeMarcher(double step) const = 0;

    /// The number of volumes, the length of the step lists below.
    virtual std::size_t volumeCount() const = 0;

    /// @brief A marcher for one thread with a step per volume (@a steps[i] for volume i, each
    /// finite and > 0). Where volumes overlap, the finest of their steps is used.
    virtual std::unique_ptr<VolumeMarcher> makeMarcher(const std::vector<double>& steps) const = 0;

    /// @brief Per volume, the largest step whose quadrature error in transmittance (p99 over
    /// test rays through its density, parallel to @a light's rays, of the largest |T_step -
    /// T_fine| along each) is at most @a budget: what `"volume_step": "auto"` bakes with.
    /// Deterministic. A box (constant extinction) is integrated exactly at any step.
    virtual std::vector<VolumeStepChoice> chooseSteps(double budget, const LightDesc& light) const = 0;

    /// World-space bounds of everything with density; empty (lo > hi) if none.
    virtual void bounds(Vec3& lo, Vec3& hi) const = 0;
};

} // namespace dsm

#pragma once
/// @file VolumeSource.h
/// @brief The interface through which volumes add transmittance to the bake.
///
/// The bake knows volumes only through this interface, so `core` and the surface bake never
/// include OpenVDB; `volume/` implements it. A scene without volumes has no VolumeSource and
/// does no volume work at all.

#include "core/Math.h"
#include "core/Ray.h"
#include "core/VolumeTransmittance.h"

#include <cstdint>
#include <memory>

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

/// @brief All the volumes of a scene, ready to be marched from many threads.
class VolumeSource
{
public:
    virtual ~VolumeSource() = default;

    /// 3 if some volume has an RGB extinction colour, else 1.
    virtual int channels() const = 0;

    /// A marcher for one thread, sampling every @a step world units along a ray (> 0).
    virtual std::unique_ptr<VolumeMarcher> makeMarcher(double step) const = 0;

    /// World-space bounds of everything with density; empty (lo > hi) if none.
    virtual void bounds(Vec3& lo, Vec3& hi) const = 0;
};

} // namespace dsm

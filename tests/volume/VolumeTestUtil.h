#pragma once
// Small helpers shared by the volume tests (no OpenVDB here).

#include "core/Ray.h"
#include "core/TransmittanceFunction.h"
#include "core/VolumeTransmittance.h"
#include "volume/VdbVolumes.h"

#include <cmath>
#include <limits>

namespace dsm::test {

inline Ray makeRay(const Vec3& origin, const Vec3& direction, double tMin = 0.0,
                   double tMax = std::numeric_limits<double>::infinity(), double depthScale = 1.0)
{
    Ray r;
    r.origin = origin;
    r.direction = normalize(direction);
    r.tMin = tMin;
    r.tMax = tMax;
    r.depthScale = depthScale;
    return r;
}

inline TransmittanceFunction marchRay(const VolumeScene& scene, const Ray& ray, double step, float cutoff = 0.0f,
                                      const VolumeMarchOptions& options = VolumeMarchOptions(),
                                      VolumeMarchStats* stats = nullptr)
{
    auto marcher = scene.makeMarcher(step, options);
    VolumeTransmittanceBuilder builder(scene.channels(), cutoff);
    marcher->march(ray, builder);
    if (stats) {
        *stats = marcher->stats();
    }
    return builder.finish();
}

/// A box of constant density between two corners, world-aligned.
inline BoxVolumeDesc box(const Vec3& lo, const Vec3& hi, float density)
{
    BoxVolumeDesc d;
    d.min = lo;
    d.max = hi;
    d.density = {density, density, density};
    return d;
}

/// True if every value is finite and in [0, 1].
inline bool valuesInUnitRange(const TransmittanceFunction& f)
{
    for (float v : f.valueData()) {
        if (!(v >= 0.0f && v <= 1.0f)) {
            return false;
        }
    }
    return true;
}

} // namespace dsm::test

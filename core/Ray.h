#pragma once
/// @file Ray.h
/// @brief A light sample ray, and how its parameter maps to the depth a map stores.

#include "core/Math.h"

#include <algorithm>
#include <limits>
#include <utility>

namespace dsm {

/// @brief A ray from the light through one subpixel sample.
///
/// Points are origin + t * direction with unit direction. A deep shadow map stores depth as the
/// light camera's z (distance along the light's viewing axis), not as distance along the ray:
/// depth = depthOffset + t * depthScale, where depthScale is the cosine between the ray and the
/// light's axis (1 for a directional light, less off-axis for a spot light) and depthOffset is
/// the depth at t = 0 (0 at the light, minus the map's depth origin; more once the ray starts
/// where it enters the scene). Producers of transmittance functions (surface hits, volume
/// marching) report depths, computed in double, not t.
struct Ray
{
    Vec3 origin;
    Vec3 direction{0, 0, 1};
    double tMin = 0.0;
    double tMax = std::numeric_limits<double>::infinity();
    double depthScale = 1.0;
    double depthOffset = 0.0;
    /// When in the shutter the ray is traced, in [0, 1] (0: open, 1: close): moving surfaces
    /// (motion blur) are where they are at that time; others ignore it.
    float time = 0.0f;

    Vec3 at(double t) const { return origin + direction * t; }
    double depth(double t) const { return depthOffset + t * depthScale; }
    /// The t at which the ray reaches @a depth.
    double tAtDepth(double depth) const { return (depth - depthOffset) / depthScale; }

    /// @brief Starts the ray where it enters the box [lo, hi] and ends it where it leaves
    /// (within [tMin, tMax]), keeping its depths: the origin moves to that point, in double,
    /// and depthOffset takes up the distance. Tracers that round origins to float then see
    /// small t and an origin next to the geometry, however far the light is. A ray that
    /// misses the box gets an empty range (tMax = tMin): nothing in the box lies on it.
    /// @return false if the ray misses the box (or the box is empty)
    bool clipToBox(const Vec3& lo, const Vec3& hi)
    {
        double enter = tMin, exit = tMax;
        for (int axis = 0; axis < 3; ++axis) {
            const double o = origin[axis], d = direction[axis];
            if (d == 0.0) {
                if (o < lo[axis] || o > hi[axis]) {
                    enter = 1.0, exit = 0.0;
                }
                continue;
            }
            double t0 = (lo[axis] - o) / d, t1 = (hi[axis] - o) / d;
            if (t0 > t1) {
                std::swap(t0, t1);
            }
            enter = std::max(enter, t0);
            exit = std::min(exit, t1);
        }
        if (!(enter <= exit)) {
            tMax = tMin;
            return false;
        }
        origin = at(enter);
        depthOffset += enter * depthScale;
        tMin = 0.0;
        tMax = exit - enter;
        return true;
    }
};

} // namespace dsm

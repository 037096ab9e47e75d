#pragma once
/// @file Ray.h
/// @brief A light sample ray, and how its parameter maps to the depth a map stores.

#include "core/Math.h"

#include <limits>

namespace dsm {

/// @brief A ray from the light through one subpixel sample.
///
/// Points are origin + t * direction with unit direction. A deep shadow map stores depth as the
/// light camera's z (distance along the light's viewing axis), not as distance along the ray:
/// depth = t * depthScale, where depthScale is the cosine between the ray and the light's axis
/// (1 for a directional light, less off-axis for a spot light). Producers of transmittance
/// functions (surface hits, volume marching) report depths, not t.
struct Ray
{
    Vec3 origin;
    Vec3 direction{0, 0, 1};
    double tMin = 0.0;
    double tMax = std::numeric_limits<double>::infinity();
    double depthScale = 1.0;

    Vec3 at(double t) const { return origin + direction * t; }
    double depth(double t) const { return t * depthScale; }
};

} // namespace dsm

#pragma once
/// @file SceneBounds.h
/// @brief Where a light ray may start: the box around everything a scene's rays can meet.

#include "core/Math.h"

namespace dsm {

class SurfaceSource;
class VolumeSource;

/// @brief The union of the surfaces' and volumes' bounds (either may be null), padded by 1e-4
/// of its diagonal and 1e-9 of its coordinates, so that no geometry lies exactly where a ray
/// clipped to it starts (Ray::clipToBox).
/// @return false, with an empty box (lo > hi), if there is nothing to bound or some bound is
///         not finite: rays must then not be clipped
bool rayStartBounds(const SurfaceSource* surfaces, const VolumeSource* volumes, Vec3& lo, Vec3& hi);

} // namespace dsm

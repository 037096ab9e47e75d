#pragma once
/// @file CyHairReader.h
/// @brief Reads Cem Yuksel's binary .hair format (cyHair) into a CurveSet.
///
/// The set gets the file's path as `name`, the caller's transform (radii scale by the cube root
/// of |det|) and is validated; the reader throws rather than returning a partial set.

#include "core/Math.h"
#include "surface/Geometry.h"

#include <string>

namespace dsm {

/// @brief Loads a Cem Yuksel .hair file (http://www.cemyuksel.com/research/hairmodels/).
///
/// Layout (little-endian): a 128-byte header ("HAIR", uint32 strand count, uint32 point count,
/// uint32 flags, uint32 default segments, float default thickness, float default transparency,
/// float[3] default colour, char[88] info), then the arrays the flags announce, in this order:
/// bit 0 uint16 segments per strand, bit 1 float3 points (required), bit 2 float thickness per
/// point, bit 3 float transparency per point, bit 4 float3 colour per point (ignored).
///
/// A strand of n segments uses n + 1 consecutive points, which become its control vertices;
/// radius = thickness / 2 (thickness is a diameter). With a transparency array, vertexOpacity =
/// 1 - transparency; without one, the object opacity is 1 - default transparency. Strands with
/// too few points for @a basis (fewer than 2 linear, 4 B-spline) are dropped. With
/// CurveBasis::BSpline the points are used as B-spline control points (the curve then does not
/// pass through them). Every count is checked against the file size before anything is
/// allocated.
///
/// @param shape, basis what the set is drawn as (the format does not say; fine hair is flat).
///        Linear, B-spline or Catmull-Rom: Bezier and Hermite curves need more than a polyline
///        (ValueError). A scene's curves object picks it with "basis".
/// @throw IoError    if the file cannot be opened or read
/// @throw SceneError if it is not a .hair file, is truncated, its counts disagree, or the
///                   result fails validate()
CurveSet loadCyHair(const std::string& path, const Matrix4& transform = Matrix4::identity(),
                    CurveShape shape = CurveShape::Flat, CurveBasis basis = CurveBasis::Linear);

} // namespace dsm

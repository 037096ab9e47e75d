#pragma once
/// @file CurveLoader.h
/// @brief Loads hair and fur by file type: Embree XML through EmbreeXmlReader.h, cyHair .hair
/// through CyHairReader.h. Only dispatches; the readers hold the formats.

#include "core/Math.h"
#include "surface/Geometry.h"

#include <string>
#include <vector>

namespace dsm {

/// @brief Loads curves by extension: `.xml` through loadEmbreeXmlCurves(), `.hair` through
/// loadCyHair() (flat linear). The shape can be changed afterwards by setting `shape`.
/// @throw SceneError for another extension, else what the chosen loader throws
///
/// @code
/// CurveSet fur = loadCurves("furBall_A.xml", Matrix4::scale({0.1, 0.1, 0.1}));
/// fur.opacity = {0.3f, 0.3f, 0.3f};
/// @endcode
CurveSet loadCurves(const std::string& path, const Matrix4& transform = Matrix4::identity());
/// loadCurves for files with several kinds of curves: one set per kind.
std::vector<CurveSet> loadCurveSets(const std::string& path, const Matrix4& transform = Matrix4::identity());

} // namespace dsm

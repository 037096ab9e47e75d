#pragma once
/// @file EmbreeXmlReader.h
/// @brief Reads Embree's XML scene format (the format of Embree's tutorial models, such as
/// `furBall_A.xml`) through its scene graph: curves of every kind into CurveSets, triangle,
/// quad, grid and subdivision meshes into TriangleMeshes, points into PointSets.
///
/// Every loader gives the set its file's path as `name`, applies the caller's transform (radii
/// scale by the cube root of |det|), validates the result, and throws rather than returning a
/// partial set.

#include "core/Math.h"
#include "surface/Geometry.h"

#include <string>
#include <vector>

namespace dsm {

/// @brief Loads the curves of an Embree XML scene (the format of Embree's tutorial models, such
/// as `furBall_A.xml`).
///
/// Supported elements, anywhere below the root through `Group`, `Flatten`, `Transform` (its
/// `AffineSpace`: 12 numbers, row-major 3x4) and `ref id` to an `assign id`:
///   - `RoundLineSegments` (round, linear); `LineSegments`, `FlatLineSegments` (flat, linear)
///   - `BSplineCurves`, `RoundBSplineCurves` (round, B-spline); `BSplineHair`, `FlatBSplineCurves`
///     (flat, B-spline)
///   - `BezierCurves`, `RoundBezierCurves` (round, Bezier); `BezierHair`, `FlatBezierCurves`
///     (flat, Bezier); the same names with `CatmullRom` (Catmull-Rom)
///   - `Curves type="round|flat" basis="linear|bspline|bezier|catmull_rom"` (type defaults to round)
///
/// Each needs `<positions>` (x y z radius per control vertex) and `<indices>` (the first
/// control vertex of each segment), either inline as numbers or as `<positions ofs="bytes"
/// size="count"/>` into the binary file beside the XML: the first of `X.xml.bin`, `X.bin`,
/// `X.xml.bin.gz`, `X.bin.gz` that exists (gzipped or not, read through zlib; little-endian
/// uint32 indices and float4 positions). All curve elements are merged into one set and must
/// agree on shape and basis (loadEmbreeXmlCurveSets takes files that mix them). Meshes,
/// lights, cameras and materials in the file are ignored.
///
/// A segment with a non-finite control vertex is skipped, as Embree skips it (Embree's own
/// hair0.xml has such segments on purpose).
///
/// Strands: consecutive segments whose first vertices follow each other (index[k+1] ==
/// index[k] + curveStride: 1, or 3 for Bezier) belong to one strand; any other step starts a
/// new strand.
///
/// A <TransformAnimation> (evenly spaced <AffineSpace> placements of what follows them) inside
/// an optional <TimeRange time="start end"> makes the curves it holds a set of their own with
/// that Motion. Not supported (SceneError): `extern`, `MultiTransform`, nested animations,
/// motion-blurred positions (<animated_positions>, several <positions>).
///
/// @throw IoError    if the XML or its binary file cannot be opened or read
/// @throw SceneError if the XML is malformed, uses an unsupported element, points outside the
///                   binary file, has no curves, or fails validate()
CurveSet loadEmbreeXmlCurves(const std::string& xmlPath, const Matrix4& transform = Matrix4::identity());

/// @brief The triangle and quad meshes of an Embree XML scene (`TriangleMesh`: `<positions>`
/// x y z per vertex and `<triangles>`; `QuadMesh`: `<quads>`; inline or in the binary file as
/// float3 and uint32), through the same scene graph as the curves, merged into one mesh.
/// A `SubdivisionMesh` (`<positions>`, `<position_indices subdiv_mode=...>`, `<faces>`, `<holes>`,
/// creases) becomes the mesh's SubdivisionFaces. Materials, normals and texture coordinates are
/// ignored; `GridMesh` is not supported.
/// @throw IoError, SceneError as loadEmbreeXmlCurves; SceneError if the file has no mesh
/// @throw SceneError too if a mesh moves (a <TransformAnimation>), or subdivision meshes differ
/// in subdiv_mode: load it with loadEmbreeXmlMeshes
TriangleMesh loadEmbreeXmlMesh(const std::string& xmlPath, const Matrix4& transform = Matrix4::identity());
/// @brief As loadEmbreeXmlMesh, with the meshes a <TransformAnimation> moves kept apart: the
/// still ones merged into the first (subdivision meshes of another subdiv_mode than the
/// first's into one mesh per mode), then each moving one with its Motion and <TimeRange>.
std::vector<TriangleMesh> loadEmbreeXmlMeshes(const std::string& xmlPath, const Matrix4& transform = Matrix4::identity());

/// @brief The points of an Embree XML scene (`<Points type="sphere|disc|oriented">`,
/// `<positions>` x y z radius per point, inline or float4 in the binary file; oriented discs
/// their `<normals>` inline), one set per shape.
/// @throw IoError, SceneError as loadEmbreeXmlCurves; SceneError if the file has no points
std::vector<PointSet> loadEmbreeXmlPoints(const std::string& xmlPath, const Matrix4& transform = Matrix4::identity());

/// @brief As loadEmbreeXmlCurves, for files that hold several kinds of curves (hair0.xml:
/// Bezier and B-spline hair): one set per kind (shape and basis), in the order they appear.
std::vector<CurveSet> loadEmbreeXmlCurveSets(const std::string& xmlPath,
                                             const Matrix4& transform = Matrix4::identity());

/// Whether @a path names an Embree XML file: `.xml`, or `.xml.gz` (read through zlib, at most
/// 1 GiB uncompressed).
bool isEmbreeXmlPath(const std::string& path);

} // namespace dsm

#pragma once
/// @file Geometry.h
/// @brief Surfaces a light sees: triangle/quad meshes and hair curves, with their opacity.
///
/// Plain data with no Embree types, so loaders and tests need not include Embree. World-space
/// positions; transforms are applied when an object is loaded or built.

#include "core/Math.h"

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace dsm {

/// Opacity per channel; grey when all three are equal.
using Rgb = std::array<float, 3>;

/// @brief Motion blur (each object's `motion`): the object's placement at evenly spaced times
/// over the shutter, from its open (the first) to its close (the last), each a transform of
/// the object's arrays, which then hold it in its own space. Empty: the object stands still
/// where its arrays put it. Between two placements every vertex moves in a straight line (as
/// Embree interpolates time steps); at least 2 and at most MAX_MOTION_STEPS placements.
using Motion = std::vector<Matrix4>;
/// Embree's limit on time steps.
constexpr std::size_t MAX_MOTION_STEPS = 129;
// Each geometry below also takes motionStart and motionEnd: the shutter times (0: open, 1:
// close) its first and last placements are at (Embree's geometry time range, an Embree XML
// <TimeRange>); a narrower range than [0, 1] makes the object appear or vanish during the
// shutter, as in Embree.

inline bool isGrey(const Rgb& c) { return c[0] == c[1] && c[1] == c[2]; }

/// How a subdivision surface treats its boundary (Embree's RTCSubdivisionMode).
enum class SubdivisionBoundary {
    None,         ///< boundary faces are not drawn
    Smooth,       ///< smooth boundary curves, corners of two edges pinned (the default)
    PinCorners,   ///< every corner vertex pinned
    PinBoundary,  ///< boundary edges stay the control polygon's
    PinAll,       ///< every vertex pinned: the control mesh itself
};

/// @brief Catmull-Clark faces of a mesh: Embree traces their limit surface (its subdivision
/// geometry, tessellated SubdivisionFaces::TESSELLATION_RATE segments per edge), with
/// creases and holes as Embree has them. Vertices are the mesh's positions.
struct SubdivisionFaces
{
    /// Segments per face edge Embree tessellates the limit surface into (Embree's
    /// tessellation rate): the traced surface is within a few percent of a face's size of the
    /// limit surface between them.
    static constexpr float TESSELLATION_RATE = 8.0f;
    std::vector<std::uint32_t> faceSizes;   ///< vertices of each face (3 or more)
    std::vector<std::uint32_t> indices;     ///< the faces' vertices, face after face
    std::vector<std::uint32_t> holes;       ///< faces left out (they still shape their neighbours)
    std::vector<std::uint32_t> edgeCreases; ///< 2 vertex indices per creased edge
    std::vector<float> edgeCreaseWeights;   ///< one per creased edge, >= 0 (inf: sharp)
    std::vector<std::uint32_t> vertexCreases; ///< creased vertices
    std::vector<float> vertexCreaseWeights;   ///< one per creased vertex, >= 0 (inf: a corner)
    SubdivisionBoundary boundary = SubdivisionBoundary::Smooth;

    bool empty() const { return faceSizes.empty(); }
};

/// @brief A mesh of triangles and/or quads, and/or subdivision faces.
struct TriangleMesh
{
    std::string name;                     ///< for messages: the file or the scene object
    std::vector<float> positions;         ///< x y z per vertex
    std::vector<std::uint32_t> triangles; ///< 3 vertex indices per triangle
    std::vector<std::uint32_t> quads;     ///< 4 vertex indices per quad (planar or not)
    Rgb opacity{1.0f, 1.0f, 1.0f};        ///< the object's opacity
    /// false: the object only receives shadows. Light rays pass it (it is in no map and no
    /// shadow); camera rays (SurfaceTraceSettings::receivers) still see it.
    bool castsShadows = true;
    /// Optional, one value per vertex in [0, 1], multiplying the object's opacity
    /// (interpolated across each face with its barycentric coordinates).
    std::vector<float> vertexOpacity;
    Motion motion; ///< motion blur: see Motion
    float motionStart = 0.0f, motionEnd = 1.0f; ///< the times motion spans (see MAX_MOTION_STEPS)

    std::size_t vertexCount() const { return positions.size() / 3; }
    SubdivisionFaces subdivision; ///< Catmull-Clark faces over the same positions

    std::size_t faceCount() const { return triangles.size() / 3 + quads.size() / 4 + subdivision.faceSizes.size(); }
};

enum class CurveShape {
    Flat,  ///< a ribbon always facing the ray: one hit per crossing (fast, for fine hair)
    Round, ///< a tube: Embree reports entry and exit, merged into one crossing
    /// A ribbon turned by per-vertex normals (CurveSet::normals): grass blades, feathers,
    /// flat strips; seen edge-on it covers nothing. One hit per crossing.
    NormalOriented,
};

enum class CurveBasis {
    Linear,     ///< straight segments between consecutive control vertices
    BSpline,    ///< uniform cubic B-spline: each segment uses 4 consecutive control vertices
    Bezier,     ///< cubic Bezier: each segment its 4 control vertices, strands share the ends (3k + 1 vertices)
    CatmullRom, ///< Catmull-Rom spline: a segment runs between the middle two of its 4 vertices
    /// Cubic Hermite: a segment runs between 2 consecutive control vertices, with the
    /// derivatives CurveSet::tangents gives there (Embree's Hermite curves)
    Hermite,
};

/// Control vertices a segment of @a basis reads: 2 (linear, Hermite) or 4.
inline unsigned curveSpan(CurveBasis basis)
{
    return basis == CurveBasis::Linear || basis == CurveBasis::Hermite ? 2u : 4u;
}
/// How far a strand's next segment starts from the last: 3 for Bezier (segments share their
/// end vertices), 1 for the others.
inline unsigned curveStride(CurveBasis basis) { return basis == CurveBasis::Bezier ? 3u : 1u; }
/// "linear", "B-spline", "Bezier", "Catmull-Rom", "Hermite".
const char* toString(CurveBasis basis);
/// "flat", "round", "normal-oriented".
const char* toString(CurveShape shape);

/// @brief Hair or fur: strands of control vertices with a radius each.
///
/// Embree's layout: `vertices` holds x y z radius per control vertex; `segments` holds the
/// first control vertex of each segment (a linear segment uses 2 vertices, a cubic one 4:
/// curveSpan). `segmentStrand` says which strand each segment belongs to, so hits at a joint
/// between two segments of one strand count as one crossing.
struct CurveSet
{
    std::string name;
    CurveShape shape = CurveShape::Flat;
    CurveBasis basis = CurveBasis::Linear;
    std::vector<float> vertices;              ///< x y z radius per control vertex
    std::vector<std::uint32_t> segments;      ///< first control vertex of each segment
    std::vector<std::uint32_t> segmentStrand; ///< strand index of each segment
    Rgb opacity{1.0f, 1.0f, 1.0f};            ///< the object's opacity
    /// false: the object only receives shadows. Light rays pass it (it is in no map and no
    /// shadow); camera rays (SurfaceTraceSettings::receivers) still see it.
    bool castsShadows = true;
    /// Optional, one value per strand in [0, 1], multiplying the object's opacity.
    std::vector<float> strandOpacity;
    /// Optional, one value per control vertex in [0, 1], multiplying the object's opacity
    /// (interpolated along each segment).
    std::vector<float> vertexOpacity;
    /// NormalOriented: x y z per control vertex, the ribbon's normal, interpolated along a
    /// segment in the curve's basis (Embree's normal buffer; need not be unit length).
    std::vector<float> normals;
    /// Hermite: x y z dr per control vertex, the derivative of the centre and of the radius
    /// along a segment's parameter (Embree's tangent buffer).
    std::vector<float> tangents;
    /// NormalOriented Hermite: x y z per control vertex, the derivative of the normal.
    std::vector<float> normalDerivatives;
    Motion motion; ///< motion blur: see Motion
    float motionStart = 0.0f, motionEnd = 1.0f; ///< the times motion spans (see MAX_MOTION_STEPS)

    std::size_t vertexCount() const { return vertices.size() / 4; }
    std::size_t segmentCount() const { return segments.size(); }
    std::size_t strandCount() const;

    /// @brief Appends one strand of control vertices (x y z radius each, at least 2 for linear,
    /// 4 for the cubic bases, 3k + 1 for Bezier), making its segments (curveStride apart).
    void addStrand(const std::vector<float>& strandVertices, float strandOpacityValue = 1.0f);
};

enum class PointShape {
    Sphere, ///< a ball: Embree reports entry and exit, merged into one crossing
    Disc,   ///< a disc always facing the ray: one hit per crossing (sprites, dust)
    OrientedDisc, ///< a disc of its own normal (`normals`): flakes, leaves
};

/// @brief Particles: dust, sparks, sprite smoke. `points` holds x y z radius per point, as
/// Embree's sphere and disc points take them.
struct PointSet
{
    std::string name;
    PointShape shape = PointShape::Sphere;
    std::vector<float> points;     ///< x y z radius per point
    Rgb opacity{1.0f, 1.0f, 1.0f}; ///< the object's opacity
    /// false: the object only receives shadows. Light rays pass it (it is in no map and no
    /// shadow); camera rays (SurfaceTraceSettings::receivers) still see it.
    bool castsShadows = true;
    /// Optional, one value per point in [0, 1], multiplying the object's opacity.
    std::vector<float> pointOpacity;
    /// OrientedDisc: x y z per point, each disc's normal (non-zero).
    std::vector<float> normals;
    Motion motion; ///< motion blur: see Motion
    float motionStart = 0.0f, motionEnd = 1.0f; ///< the times motion spans (see MAX_MOTION_STEPS)

    std::size_t count() const { return points.size() / 4; }
};

/// Applies @a m to every position; curve and point radii scale by the cube root of |det| of
/// m's linear part (exact for uniform scale).
void transformMesh(TriangleMesh& mesh, const Matrix4& m);
void transformCurves(CurveSet& curves, const Matrix4& m);
void transformPoints(PointSet& points, const Matrix4& m);

/// @brief The object as placed at motion step @a step (its arrays transformed by
/// motion[step]), with no motion of its own; without motion, the object itself.
TriangleMesh placedAt(const TriangleMesh& mesh, std::size_t step);
CurveSet placedAt(const CurveSet& curves, std::size_t step);
PointSet placedAt(const PointSet& points, std::size_t step);

/// @brief Checks sizes, indices in range, finite coordinates, radii >= 0, opacities in [0, 1],
/// and the motion (2 to MAX_MOTION_STEPS finite placements, or none).
/// @throw SceneError naming the object (its name) and the first problem
void validate(const TriangleMesh& mesh);
void validate(const CurveSet& curves);
void validate(const PointSet& points);

/// World-space bounds (lo > hi when empty); curves include their radius; a moving object's
/// cover it at every placement.
void bounds(const TriangleMesh& mesh, Vec3& lo, Vec3& hi);
void bounds(const CurveSet& curves, Vec3& lo, Vec3& hi);
void bounds(const PointSet& points, Vec3& lo, Vec3& hi);

} // namespace dsm

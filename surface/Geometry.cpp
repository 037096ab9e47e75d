#include "surface/Geometry.h"

#include "core/Error.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace dsm {

namespace {

std::string meshLabel(const TriangleMesh& mesh) { return mesh.name.empty() ? std::string("unnamed mesh") : mesh.name; }

std::string curveLabel(const CurveSet& curves)
{
    return curves.name.empty() ? std::string("unnamed curve set") : curves.name;
}

bool inUnitInterval(float v) { return v >= 0.0f && v <= 1.0f; } // false for NaN

void checkObjectOpacity(const std::string& label, const Rgb& opacity)
{
    for (int c = 0; c < 3; ++c) {
        if (!inUnitInterval(opacity[c])) {
            DSM_THROW(SceneError, label << ": opacity channel " << c << " is " << opacity[c]
                                        << ", expected a value in [0, 1]");
        }
    }
}

void checkOpacityArray(const std::string& label, const std::vector<float>& values, std::size_t expected,
                       const char* what, const char* element)
{
    if (values.empty()) {
        return;
    }
    if (values.size() != expected) {
        DSM_THROW(SceneError, label << ": " << what << " has " << values.size() << " values but there are "
                                    << expected << " " << element << "s; give one per " << element
                                    << " or none");
    }
    for (std::size_t i = 0; i < values.size(); ++i) {
        if (!inUnitInterval(values[i])) {
            DSM_THROW(SceneError, label << ": " << what << " of " << element << " " << i << " is " << values[i]
                                        << ", expected a value in [0, 1]");
        }
    }
}

/// The factor curve radii scale by under @a m: the cube root of |det| of its linear part.
double radiusScale(const Matrix4& m)
{
    const auto& a = m.m;
    const double det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) -
                       a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
                       a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
    return std::cbrt(std::abs(det));
}

// x y z radius per element (curve control vertices, points): positions by @a m, radii by its
// radiusScale.
void transformCentresAndRadii(std::vector<float>& xyzr, const Matrix4& m)
{
    const double s = radiusScale(m);
    for (std::size_t i = 0; i + 3 < xyzr.size(); i += 4) {
        const Vec3 p = m.transformPoint({xyzr[i], xyzr[i + 1], xyzr[i + 2]});
        xyzr[i] = static_cast<float>(p.x);
        xyzr[i + 1] = static_cast<float>(p.y);
        xyzr[i + 2] = static_cast<float>(p.z);
        xyzr[i + 3] = static_cast<float>(xyzr[i + 3] * s);
    }
}

// x y z per element: by the inverse transpose of @a m's linear part (its scale is irrelevant
// to a direction, and linear, so a normal's derivative goes the same way).
void transformNormals(std::vector<float>& xyz, const Matrix4& m)
{
    if (xyz.empty()) {
        return;
    }
    const Matrix4 inv = m.inverse();
    for (std::size_t i = 0; i + 2 < xyz.size(); i += 3) {
        const double x = xyz[i], y = xyz[i + 1], z = xyz[i + 2];
        for (int r = 0; r < 3; ++r) {
            xyz[i + std::size_t(r)] = static_cast<float>(inv.m[0][r] * x + inv.m[1][r] * y + inv.m[2][r] * z);
        }
    }
}

void checkTransform(const Matrix4& m, const std::string& label)
{
    if (!m.isFinite()) {
        DSM_THROW(ValueError, label << ": transform " << m << " has a non-finite entry");
    }
}

void emptyBounds(Vec3& lo, Vec3& hi)
{
    const double inf = std::numeric_limits<double>::infinity();
    lo = Vec3(inf, inf, inf);
    hi = Vec3(-inf, -inf, -inf);
}

void grow(Vec3& lo, Vec3& hi, double x, double y, double z, double r)
{
    lo = Vec3(std::min(lo.x, x - r), std::min(lo.y, y - r), std::min(lo.z, z - r));
    hi = Vec3(std::max(hi.x, x + r), std::max(hi.y, y + r), std::max(hi.z, z + r));
}

void checkMotion(const Motion& motion, float start, float end, const std::string& label)
{
    if (motion.empty()) {
        return;
    }
    if (!std::isfinite(start) || !std::isfinite(end) || !(start < end)) {
        DSM_THROW(SceneError, label << ": motion spans the times [" << start << ", " << end
                                    << "]; expected finite times, start < end");
    }
    if (!(start < 1.0f && end > 0.0f)) { // (Embree's builder asserts on it)
        DSM_THROW(SceneError, label << ": motion spans the times [" << start << ", " << end
                                    << "], outside the shutter [0, 1]: the object would never be seen");
    }
    if (motion.size() < 2 || motion.size() > MAX_MOTION_STEPS) {
        DSM_THROW(SceneError, label << ": motion has " << motion.size() << " placements; expected 2 to "
                                    << MAX_MOTION_STEPS << " (the shutter's open, its close, and evenly spaced "
                                                           "times between)");
    }
    for (std::size_t k = 0; k < motion.size(); ++k) {
        if (!motion[k].isFinite()) {
            DSM_THROW(SceneError, label << ": motion placement " << k << " " << motion[k] << " has a non-finite entry");
        }
    }
}

// Bounds of a moving object: the union of its bounds at every placement.
template <class Geometry> bool motionBounds(const Geometry& g, Vec3& lo, Vec3& hi)
{
    if (g.motion.empty()) {
        return false;
    }
    emptyBounds(lo, hi);
    for (std::size_t k = 0; k < g.motion.size(); ++k) {
        Vec3 a, b;
        bounds(placedAt(g, k), a, b);
        lo = Vec3(std::min(lo.x, a.x), std::min(lo.y, a.y), std::min(lo.z, a.z));
        hi = Vec3(std::max(hi.x, b.x), std::max(hi.y, b.y), std::max(hi.z, b.z));
    }
    return true;
}

} // namespace

// Strand indices are non-decreasing from 0 in steps of 0 or 1 (validate() checks it), so the
// last segment's strand is the highest one; this keeps addStrand() O(strand length).
std::size_t CurveSet::strandCount() const { return segmentStrand.empty() ? 0 : std::size_t(segmentStrand.back()) + 1; }

const char* toString(CurveBasis basis)
{
    switch (basis) {
    case CurveBasis::Linear: return "linear";
    case CurveBasis::BSpline: return "B-spline";
    case CurveBasis::Bezier: return "Bezier";
    case CurveBasis::CatmullRom: return "Catmull-Rom";
    case CurveBasis::Hermite: return "Hermite";
    }
    return "?";
}

const char* toString(CurveShape shape)
{
    switch (shape) {
    case CurveShape::Flat: return "flat";
    case CurveShape::Round: return "round";
    case CurveShape::NormalOriented: return "normal-oriented";
    }
    return "?";
}

void CurveSet::addStrand(const std::vector<float>& strandVertices, float strandOpacityValue)
{
    const std::size_t minVertices = curveSpan(basis), stride = curveStride(basis);
    if (strandVertices.size() % 4 != 0) {
        DSM_THROW(ValueError, curveLabel(*this) << ": a strand needs x y z radius per control vertex, got "
                                                << strandVertices.size() << " floats (not a multiple of 4)");
    }
    const std::size_t n = strandVertices.size() / 4;
    if (n < minVertices) {
        DSM_THROW(ValueError, curveLabel(*this) << ": a " << toString(basis) << " strand needs at least "
                                                << minVertices << " control vertices, got " << n);
    }
    if ((n - 1) % stride != 0) {
        DSM_THROW(ValueError, curveLabel(*this) << ": a Bezier strand needs 3k + 1 control vertices (segments share "
                                                << "their ends), got " << n);
    }
    const std::size_t base = vertexCount();
    if (base + n > std::numeric_limits<std::uint32_t>::max()) {
        DSM_THROW(ValueError, curveLabel(*this) << ": more than 2^32 - 1 control vertices");
    }
    const std::size_t strand = strandCount();
    if (strandOpacityValue != 1.0f || !strandOpacity.empty()) {
        strandOpacity.resize(strand, 1.0f); // earlier strands were fully opaque
        strandOpacity.push_back(strandOpacityValue);
    }
    if (!vertexOpacity.empty()) {
        vertexOpacity.resize(base + n, 1.0f); // keep one value per vertex
    }
    vertices.insert(vertices.end(), strandVertices.begin(), strandVertices.end());
    const std::size_t segs = (n - minVertices) / stride + 1;
    for (std::size_t k = 0; k < segs; ++k) {
        segments.push_back(static_cast<std::uint32_t>(base + k * stride));
        segmentStrand.push_back(static_cast<std::uint32_t>(strand));
    }
}

void transformMesh(TriangleMesh& mesh, const Matrix4& m)
{
    if (m == Matrix4::identity()) {
        return;
    }
    checkTransform(m, meshLabel(mesh));
    for (std::size_t i = 0; i + 2 < mesh.positions.size(); i += 3) {
        const Vec3 p = m.transformPoint({mesh.positions[i], mesh.positions[i + 1], mesh.positions[i + 2]});
        mesh.positions[i] = static_cast<float>(p.x);
        mesh.positions[i + 1] = static_cast<float>(p.y);
        mesh.positions[i + 2] = static_cast<float>(p.z);
    }
}

void transformCurves(CurveSet& curves, const Matrix4& m)
{
    if (m == Matrix4::identity()) {
        return;
    }
    checkTransform(m, curveLabel(curves));
    transformCentresAndRadii(curves.vertices, m);
    // Tangents are derivatives of the centre (by the linear part) and of the radius (by the
    // radii's scale); normals and their derivatives go by the inverse transpose.
    const double s = radiusScale(m);
    for (std::size_t i = 0; i + 3 < curves.tangents.size(); i += 4) {
        const Vec3 t = m.transformVector({curves.tangents[i], curves.tangents[i + 1], curves.tangents[i + 2]});
        curves.tangents[i] = static_cast<float>(t.x);
        curves.tangents[i + 1] = static_cast<float>(t.y);
        curves.tangents[i + 2] = static_cast<float>(t.z);
        curves.tangents[i + 3] = static_cast<float>(curves.tangents[i + 3] * s);
    }
    transformNormals(curves.normals, m);
    transformNormals(curves.normalDerivatives, m);
}

void validate(const TriangleMesh& mesh)
{
    const std::string label = meshLabel(mesh);
    // 1. Array sizes.
    if (mesh.positions.size() % 3 != 0) {
        DSM_THROW(SceneError, label << ": " << mesh.positions.size()
                                    << " position floats is not a multiple of 3 (x y z per vertex)");
    }
    if (mesh.triangles.size() % 3 != 0) {
        DSM_THROW(SceneError, label << ": " << mesh.triangles.size()
                                    << " triangle indices is not a multiple of 3");
    }
    if (mesh.quads.size() % 4 != 0) {
        DSM_THROW(SceneError, label << ": " << mesh.quads.size() << " quad indices is not a multiple of 4");
    }
    // 2. Finite coordinates.
    const std::size_t nv = mesh.vertexCount();
    for (std::size_t v = 0; v < nv; ++v) {
        const float* p = &mesh.positions[3 * v];
        if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) {
            DSM_THROW(SceneError, label << ": vertex " << v << " is (" << p[0] << ", " << p[1] << ", " << p[2]
                                        << "), expected finite coordinates");
        }
    }
    // 3. Indices in range.
    for (std::size_t i = 0; i < mesh.triangles.size(); ++i) {
        if (mesh.triangles[i] >= nv) {
            DSM_THROW(SceneError, label << ": triangle " << i / 3 << " uses vertex " << mesh.triangles[i]
                                        << " but the mesh has " << nv << " vertices");
        }
    }
    for (std::size_t i = 0; i < mesh.quads.size(); ++i) {
        if (mesh.quads[i] >= nv) {
            DSM_THROW(SceneError, label << ": quad " << i / 4 << " uses vertex " << mesh.quads[i]
                                        << " but the mesh has " << nv << " vertices");
        }
    }
    // 4. Subdivision faces: sizes that add up, indices, holes and creases in range.
    const SubdivisionFaces& sd = mesh.subdivision;
    std::uint64_t corners = 0;
    for (std::size_t f = 0; f < sd.faceSizes.size(); ++f) {
        if (sd.faceSizes[f] < 3) {
            DSM_THROW(SceneError, label << ": subdivision face " << f << " has " << sd.faceSizes[f]
                                        << " vertices; expected 3 or more");
        }
        corners += sd.faceSizes[f];
    }
    if (corners != sd.indices.size()) {
        DSM_THROW(SceneError, label << ": the subdivision faces have " << corners << " corners but there are "
                                    << sd.indices.size() << " indices");
    }
    for (std::size_t i = 0; i < sd.indices.size(); ++i) {
        if (sd.indices[i] >= nv) {
            DSM_THROW(SceneError, label << ": subdivision index " << i << " is vertex " << sd.indices[i]
                                        << " but the mesh has " << nv << " vertices");
        }
    }
    // A face through one vertex twice has no Catmull-Clark patch (Embree's builder asserts).
    std::uint64_t first = 0;
    for (std::size_t f = 0; f < sd.faceSizes.size(); ++f) {
        const std::uint32_t* face = &sd.indices[first];
        for (std::uint32_t a = 0; a < sd.faceSizes[f]; ++a) {
            for (std::uint32_t b = a + 1; b < sd.faceSizes[f]; ++b) {
                if (face[a] == face[b]) {
                    DSM_THROW(SceneError, label << ": subdivision face " << f << " goes through vertex " << face[a]
                                                << " twice; a face needs distinct vertices");
                }
            }
        }
        first += sd.faceSizes[f];
    }
    for (const std::uint32_t h : sd.holes) {
        if (h >= sd.faceSizes.size()) {
            DSM_THROW(SceneError, label << ": hole " << h << " but there are " << sd.faceSizes.size()
                                        << " subdivision faces");
        }
    }
    if (sd.edgeCreases.size() != 2 * sd.edgeCreaseWeights.size() || sd.vertexCreases.size() != sd.vertexCreaseWeights.size()) {
        DSM_THROW(SceneError, label << ": " << sd.edgeCreases.size() / 2 << " creased edges with "
                                    << sd.edgeCreaseWeights.size() << " weights and " << sd.vertexCreases.size()
                                    << " creased vertices with " << sd.vertexCreaseWeights.size()
                                    << "; give one weight each");
    }
    for (std::size_t e = 0; e + 1 < sd.edgeCreases.size(); e += 2) {
        for (const std::uint32_t v : {sd.edgeCreases[e], sd.edgeCreases[e + 1]}) {
            if (v >= nv) {
                DSM_THROW(SceneError, label << ": a creased edge uses vertex " << v << " but the mesh has " << nv);
            }
        }
        if (sd.edgeCreases[e] == sd.edgeCreases[e + 1]) {
            DSM_THROW(SceneError, label << ": creased edge " << e / 2 << " runs from vertex " << sd.edgeCreases[e]
                                        << " to itself");
        }
    }
    for (const std::uint32_t v : sd.vertexCreases) {
        if (v >= nv) {
            DSM_THROW(SceneError, label << ": creased vertex " << v << " but the mesh has " << nv);
        }
    }
    for (const std::vector<float>* weights : {&sd.edgeCreaseWeights, &sd.vertexCreaseWeights}) {
        for (const float w : *weights) {
            if (!(w >= 0.0f)) { // +inf is allowed: infinitely sharp
                DSM_THROW(SceneError, label << ": crease weight " << w << ", expected a value >= 0 (inf: sharp)");
            }
        }
    }
    if (!sd.empty() && !mesh.vertexOpacity.empty()) {
        DSM_THROW(SceneError, label << ": per-vertex opacity on subdivision faces is not supported");
    }
    // 5. Opacities.
    checkObjectOpacity(label, mesh.opacity);
    checkOpacityArray(label, mesh.vertexOpacity, nv, "vertex opacity", "vertex");
    checkMotion(mesh.motion, mesh.motionStart, mesh.motionEnd, label);
}

void validate(const CurveSet& curves)
{
    const std::string label = curveLabel(curves);
    // 1. Array sizes.
    if (curves.vertices.size() % 4 != 0) {
        DSM_THROW(SceneError, label << ": " << curves.vertices.size()
                                    << " vertex floats is not a multiple of 4 (x y z radius per control vertex)");
    }
    if (curves.segmentStrand.size() != curves.segments.size()) {
        DSM_THROW(SceneError, label << ": " << curves.segments.size() << " segments but "
                                    << curves.segmentStrand.size() << " strand indices; give one per segment");
    }
    // 2. Finite control vertices with radius >= 0.
    const std::size_t nv = curves.vertexCount();
    for (std::size_t v = 0; v < nv; ++v) {
        const float* p = &curves.vertices[4 * v];
        if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) {
            DSM_THROW(SceneError, label << ": control vertex " << v << " is (" << p[0] << ", " << p[1] << ", "
                                        << p[2] << "), expected finite coordinates");
        }
        if (!(p[3] >= 0.0f) || !std::isfinite(p[3])) {
            DSM_THROW(SceneError, label << ": control vertex " << v << " has radius " << p[3]
                                        << ", expected a finite value >= 0");
        }
    }
    // 3. Segments in range: a linear segment reads 2 control vertices, a cubic one 4.
    const std::size_t span = curveSpan(curves.basis);
    for (std::size_t s = 0; s < curves.segments.size(); ++s) {
        const std::uint64_t first = curves.segments[s];
        if (first + span > nv) {
            DSM_THROW(SceneError, label << ": segment " << s << " uses control vertices " << first << ".."
                                        << first + span - 1 << " but the set has " << nv << " vertices");
        }
    }
    // 4. Strand indices: start at 0 and grow by 0 or 1 per segment (strands are contiguous).
    for (std::size_t s = 0; s < curves.segmentStrand.size(); ++s) {
        const std::uint64_t cur = curves.segmentStrand[s];
        if (s == 0 && cur != 0) {
            DSM_THROW(SceneError, label << ": segment 0 belongs to strand " << cur
                                        << "; strand indices must start at 0 and grow by 0 or 1 per segment");
        }
        const std::uint64_t prev = s == 0 ? 0 : curves.segmentStrand[s - 1];
        if (cur != prev && cur != prev + 1) {
            DSM_THROW(SceneError, label << ": segment " << s << " belongs to strand " << cur
                                        << " but the previous segment to strand " << prev
                                        << "; strand indices must start at 0 and grow by 0 or 1 per segment");
        }
    }
    // 5. What the shape and the basis need besides the control vertices.
    auto checkPerVertex = [&](const std::vector<float>& a, std::size_t width, bool needed, const char* what,
                              const char* needer) {
        if (a.empty() && !needed) {
            return;
        }
        if (a.size() != width * nv) {
            DSM_THROW(SceneError, label << ": " << needer << " need " << width << " " << what
                                        << " floats per control vertex (" << width * nv << "), got " << a.size());
        }
        for (std::size_t i = 0; i < a.size(); ++i) {
            if (!std::isfinite(a[i])) {
                DSM_THROW(SceneError, label << ": " << what << " of control vertex " << i / width << " has "
                                            << a[i] << ", expected finite values");
            }
        }
    };
    const bool oriented = curves.shape == CurveShape::NormalOriented;
    const bool hermite = curves.basis == CurveBasis::Hermite;
    if (oriented && curves.basis == CurveBasis::Linear) {
        DSM_THROW(SceneError, label << ": normal-oriented curves need a cubic basis (Bezier, B-spline, Catmull-Rom "
                                       "or Hermite); Embree has no normal-oriented linear curves");
    }
    checkPerVertex(curves.normals, 3, oriented, "normal", "normal-oriented curves");
    checkPerVertex(curves.tangents, 4, hermite, "tangent (x y z dr)", "Hermite curves");
    checkPerVertex(curves.normalDerivatives, 3, oriented && hermite, "normal derivative",
                   "normal-oriented Hermite curves");
    // 6. Opacities.
    checkObjectOpacity(label, curves.opacity);
    checkOpacityArray(label, curves.strandOpacity, curves.strandCount(), "strand opacity", "strand");
    checkOpacityArray(label, curves.vertexOpacity, nv, "vertex opacity", "control vertex");
    checkMotion(curves.motion, curves.motionStart, curves.motionEnd, label);
}

void bounds(const TriangleMesh& mesh, Vec3& lo, Vec3& hi)
{
    if (motionBounds(mesh, lo, hi)) {
        return;
    }
    emptyBounds(lo, hi);
    for (std::size_t i = 0; i + 2 < mesh.positions.size(); i += 3) {
        grow(lo, hi, mesh.positions[i], mesh.positions[i + 1], mesh.positions[i + 2], 0.0);
    }
}

void bounds(const CurveSet& curves, Vec3& lo, Vec3& hi)
{
    // A linear, B-spline or Bezier curve point is an affine combination with weights in [0, 1]
    // of its control vertices and its radius the same combination of their radii, so the
    // boxes around the control vertices, each grown by its radius, bound the swept curve.
    if (motionBounds(curves, lo, hi)) {
        return;
    }
    emptyBounds(lo, hi);
    if (curves.basis == CurveBasis::Hermite) {
        // A Hermite segment is the Bezier segment P0, P0 + T0 / 3, P1 - T1 / 3, P1 (radius
        // and centre alike), whose control points bound it.
        for (const std::uint32_t first : curves.segments) {
            if (std::size_t(first) + 2 > curves.vertexCount() || curves.tangents.size() < 4 * (std::size_t(first) + 2)) {
                continue; // validate() names it
            }
            const float* c = &curves.vertices[4 * std::size_t(first)];
            const float* t = &curves.tangents[4 * std::size_t(first)];
            for (int k = 0; k < 4; ++k) {
                double p[4];
                for (int a = 0; a < 4; ++a) {
                    p[a] = k == 0 ? c[a] : k == 1 ? c[a] + t[a] / 3.0 : k == 2 ? c[4 + a] - t[4 + a] / 3.0 : c[4 + a];
                }
                grow(lo, hi, p[0], p[1], p[2], std::abs(p[3]));
            }
        }
        return;
    }
    if (curves.basis != CurveBasis::CatmullRom) {
        for (std::size_t i = 0; i + 3 < curves.vertices.size(); i += 4) {
            grow(lo, hi, curves.vertices[i], curves.vertices[i + 1], curves.vertices[i + 2],
                 std::abs(double(curves.vertices[i + 3])));
        }
        return;
    }
    // Catmull-Rom weights go negative (the curve overshoots its control polygon): bound each
    // segment by its Bezier control points C1, C1 + (C2 - C0) / 6, C2 - (C3 - C1) / 6, C2.
    for (const std::uint32_t first : curves.segments) {
        if (std::size_t(first) + 4 > curves.vertexCount()) {
            continue; // validate() names it
        }
        const float* c = &curves.vertices[4 * std::size_t(first)];
        for (int k = 0; k < 4; ++k) {
            double p[4];
            for (int a = 0; a < 4; ++a) {
                const double c0 = c[a], c1 = c[4 + a], c2 = c[8 + a], c3 = c[12 + a];
                p[a] = k == 0 ? c1 : k == 1 ? c1 + (c2 - c0) / 6 : k == 2 ? c2 - (c3 - c1) / 6 : c2;
            }
            grow(lo, hi, static_cast<float>(p[0]), static_cast<float>(p[1]), static_cast<float>(p[2]), std::abs(p[3]));
        }
    }
}

void bounds(const PointSet& points, Vec3& lo, Vec3& hi)
{
    if (motionBounds(points, lo, hi)) {
        return;
    }
    emptyBounds(lo, hi);
    for (std::size_t i = 0; i + 3 < points.points.size(); i += 4) {
        grow(lo, hi, points.points[i], points.points[i + 1], points.points[i + 2], std::abs(double(points.points[i + 3])));
    }
}

void transformPoints(PointSet& points, const Matrix4& m)
{
    if (m == Matrix4::identity()) {
        return;
    }
    checkTransform(m, "points '" + points.name + "'");
    transformCentresAndRadii(points.points, m);
    transformNormals(points.normals, m);
}

void validate(const PointSet& points)
{
    const std::string label = "points '" + points.name + "'";
    if (points.points.size() % 4 != 0) {
        DSM_THROW(SceneError, label << ": " << points.points.size()
                                    << " floats is not a multiple of 4 (x y z radius per point)");
    }
    if (points.count() > std::numeric_limits<std::uint32_t>::max()) {
        DSM_THROW(SceneError, label << ": more than 2^32 - 1 points");
    }
    for (std::size_t v = 0; v < points.count(); ++v) {
        const float* p = &points.points[4 * v];
        if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) {
            DSM_THROW(SceneError, label << ": point " << v << " is (" << p[0] << ", " << p[1] << ", " << p[2]
                                        << "), expected finite coordinates");
        }
        if (!(p[3] >= 0.0f) || !std::isfinite(p[3])) {
            DSM_THROW(SceneError, label << ": point " << v << " has radius " << p[3] << ", expected a finite value >= 0");
        }
    }
    for (int c = 0; c < 3; ++c) {
        if (!(points.opacity[c] >= 0.0f && points.opacity[c] <= 1.0f)) {
            DSM_THROW(SceneError, label << ": opacity " << points.opacity[c] << " is outside [0, 1]");
        }
    }
    if (points.shape == PointShape::OrientedDisc) {
        if (points.normals.size() != 3 * points.count()) {
            DSM_THROW(SceneError, label << ": oriented discs need a normal each: " << points.normals.size() / 3
                                        << " normals for " << points.count() << " points");
        }
        for (std::size_t v = 0; v < points.count(); ++v) {
            const float* n = &points.normals[3 * v];
            if (!std::isfinite(n[0]) || !std::isfinite(n[1]) || !std::isfinite(n[2]) ||
                !(n[0] * n[0] + n[1] * n[1] + n[2] * n[2] > 0.0f)) {
                DSM_THROW(SceneError, label << ": point " << v << " has normal (" << n[0] << ", " << n[1] << ", "
                                            << n[2] << "), expected a finite non-zero vector");
            }
        }
    }
    if (!points.pointOpacity.empty() && points.pointOpacity.size() != points.count()) {
        DSM_THROW(SceneError, label << ": " << points.pointOpacity.size() << " point opacities for " << points.count()
                                    << " points; give one per point");
    }
    for (std::size_t v = 0; v < points.pointOpacity.size(); ++v) {
        if (!(points.pointOpacity[v] >= 0.0f && points.pointOpacity[v] <= 1.0f)) {
            DSM_THROW(SceneError, label << ": point " << v << " has opacity " << points.pointOpacity[v]
                                        << ", expected a value in [0, 1]");
        }
    }
    checkMotion(points.motion, points.motionStart, points.motionEnd, label);
}

namespace {

template <class Geometry, class Transform> Geometry placed(const Geometry& g, std::size_t step, Transform transform)
{
    Geometry out = g;
    out.motion.clear();
    if (step < g.motion.size()) {
        transform(out, g.motion[step]);
    }
    return out;
}

} // namespace

TriangleMesh placedAt(const TriangleMesh& mesh, std::size_t step) { return placed(mesh, step, transformMesh); }
CurveSet placedAt(const CurveSet& curves, std::size_t step) { return placed(curves, step, transformCurves); }
PointSet placedAt(const PointSet& points, std::size_t step) { return placed(points, step, transformPoints); }

} // namespace dsm

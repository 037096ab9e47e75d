#include "surface/EmbreeXmlReader.h"

#include "core/ByteOrder.h"
#include "core/Error.h"
#include "core/InputFile.h"
#include "core/Strings.h"
#include "surface/MeshLoader.h"

#include <tinyxml2.h>
#include <zlib.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <limits>
#include <map>
#include <sstream>
#include <type_traits>

namespace dsm {

namespace {

/// Where the scene graph puts an element: a transform, or a motion (a <TransformAnimation>'s
/// placements, each times the transforms around it) over a time range (<TimeRange>).
struct Placement
{
    Matrix4 toWorld; // the caller's transform times the enclosing Transform nodes
    Motion motion;   // moving: the placements, toWorld unused
    float start = 0.0f, end = 1.0f;
    bool moving() const { return !motion.empty(); }
    // Another transform inside this placement.
    Placement then(const Matrix4& m) const
    {
        Placement p = *this;
        p.toWorld = toWorld * m;
        for (Matrix4& step : p.motion) {
            step = step * m;
        }
        return p;
    }
};

/// What one curve element of the XML becomes, before merging.
struct CurveElement
{
    const tinyxml2::XMLElement* element;
    Placement placement;
    CurveShape shape;
    CurveBasis basis;
};

/// A triangle or quad mesh element of the XML, and where it is placed.
struct MeshElement
{
    const tinyxml2::XMLElement* element;
    Placement placement;
    bool quads;
    PointShape points = PointShape::Sphere; // a Points element's shape
    bool subdivision = false;               // a SubdivisionMesh
    bool grid = false;                      // a GridMesh (quads: true)
    bool external = false;                  // an <extern src="..."> mesh file
};

/// A data child (<positions> or <indices>) that lives in the binary file.
struct BinaryRange
{
    std::uint64_t offset = 0;
    std::uint64_t count = 0;
};

/// One Embree XML file: its document, its scene graph walked once (parse()), and the binary
/// data beside it; read() gives its curves, readMeshes() its meshes, readPoints() its points.
class XmlSceneReader
{
public:
    XmlSceneReader(const std::string& xmlPath, const Matrix4& transform) : mPath(xmlPath), mTransform(transform) {}

    /// Parses the file and walks its scene graph (curves and meshes both collected).
    void parse()
    {
        // 1. Parse the document.
        checkInputFile(mPath, "curves");
        tinyxml2::XMLError status;
        if (hasExtension(mPath, ".gz")) {
            const std::string text = readGzipped(mPath, MAX_XML_BYTES, "Embree XML");
            status = mDoc.Parse(text.data(), text.size());
        } else {
            std::FILE* f = std::fopen(mPath.c_str(), "rb");
            if (!f) {
                const int err = errno;
                DSM_THROW(IoError, "cannot open curves '" << mPath << "': " << std::strerror(err));
            }
            status = mDoc.LoadFile(f);
            std::fclose(f);
        }
        if (status != tinyxml2::XML_SUCCESS) {
            DSM_THROW(SceneError, "cannot parse Embree XML '" << mPath << "': " << mDoc.ErrorStr());
        }
        const tinyxml2::XMLElement* root = mDoc.RootElement();
        if (!root) {
            DSM_THROW(SceneError, "Embree XML '" << mPath << "' has no root element");
        }

        // 2. Collect assign ids, then walk the scene graph for curve and mesh elements.
        collectAssigns(root, 0);
        Placement top;
        top.toWorld = mTransform;
        walk(root, top, 0);
    }

    std::vector<CurveSet> read()
    {
        parse();
        if (mCurves.empty()) {
            DSM_THROW(SceneError, "Embree XML '" << mPath
                                                 << "' contains no supported curves (RoundLineSegments, "
                                                    "LineSegments, BSplineCurves, BSplineHair, Curves ...)");
        }

        // 3. Load the binary file once, as far as the largest range needs.
        std::uint64_t needed = 0;
        for (const CurveElement& c : mCurves) {
            for (const char* child : {"positions", "indices", "normals", "tangents", "normal_derivatives"}) {
                BinaryRange r;
                if (binaryRange(c, child, r)) {
                    needed = std::max(needed, r.offset + r.count * stride(child));
                }
            }
        }
        if (needed > 0) {
            loadBinary(needed);
        }

        // 4. Convert and merge: one set per kind (shape and basis), in the order they appear.
        std::vector<CurveSet> sets;
        std::size_t staticSets = 0; // sets[0 .. staticSets) merge still elements; moving ones follow alone
        for (const CurveElement& c : mCurves) {
            CurveSet* out = nullptr;
            for (std::size_t k = 0; k < staticSets && !c.placement.moving(); ++k) {
                out = sets[k].shape == c.shape && sets[k].basis == c.basis ? &sets[k] : out;
            }
            if (c.placement.moving()) {
                sets.emplace_back();
                out = &sets.back();
                out->name = mPath;
                out->shape = c.shape;
                out->basis = c.basis;
                out->motion = c.placement.motion;
                out->motionStart = c.placement.start;
                out->motionEnd = c.placement.end;
            } else if (!out) {
                sets.insert(sets.begin() + static_cast<std::ptrdiff_t>(staticSets), CurveSet());
                out = &sets[staticSets++];
                out->name = mPath;
                out->shape = c.shape;
                out->basis = c.basis;
            }
            append(*out, c);
        }
        for (CurveSet& set : sets) {
            validate(set);
        }
        return sets;
    }

    /// The triangle and quad meshes of the file: the still ones merged into one (each with
    /// its transforms), first, then each moving one by itself, with its motion.
    std::vector<TriangleMesh> readMeshes()
    {
        parse();
        if (mMeshes.empty()) {
            DSM_THROW(SceneError, "Embree XML '" << mPath << "' contains no TriangleMesh, QuadMesh, GridMesh or SubdivisionMesh"
                                                 );
        }
        std::uint64_t needed = 0;
        for (const MeshElement& m : mMeshes) {
            const std::pair<const char*, unsigned> children[] = {
                {"positions", 12}, {quadFaces(m), m.quads ? 16u : 12u}, {"position_indices", 4}, {"faces", 4},
                {"holes", 4}, {"edge_creases", 8}, {"edge_crease_weights", 4}, {"vertex_creases", 4},
                {"vertex_crease_weights", 4}};
            for (const auto& [child, bytes] : children) {
                BinaryRange r;
                if ((m.subdivision || std::strcmp(child, "positions") == 0 || child == quadFaces(m)) &&
                    binaryRange(m.element, child, r)) {
                    needed = std::max(needed, r.offset + r.count * bytes);
                }
            }
        }
        if (needed > 0) {
            loadBinary(needed);
        }
        // A mesh has one subdivision boundary mode: still SubdivisionMesh elements of another
        // mode than the first one's go into a mesh of their own (one per mode).
        std::vector<TriangleMesh> meshes(1);
        meshes[0].name = mPath;
        for (const MeshElement& m : mMeshes) {
            if (m.placement.moving()) {
                continue;
            }
            TriangleMesh* out = &meshes[0];
            if (m.subdivision) {
                const SubdivisionBoundary boundary = subdivisionBoundary(m);
                for (TriangleMesh& mesh : meshes) {
                    if (mesh.subdivision.empty() || mesh.subdivision.boundary == boundary) {
                        out = &mesh;
                        break;
                    }
                    out = nullptr;
                }
                if (!out) {
                    meshes.emplace_back();
                    meshes.back().name = mPath;
                    out = &meshes.back();
                }
            }
            appendMesh(*out, m);
        }
        meshes.erase(std::remove_if(meshes.begin(), meshes.end(),
                                    [](const TriangleMesh& mesh) { return mesh.faceCount() == 0; }),
                     meshes.end());
        for (const MeshElement& m : mMeshes) {
            if (m.placement.moving()) {
                meshes.emplace_back();
                meshes.back().name = mPath;
                appendMesh(meshes.back(), m);
                meshes.back().motion = m.placement.motion;
                meshes.back().motionStart = m.placement.start;
                meshes.back().motionEnd = m.placement.end;
            }
        }
        for (const TriangleMesh& mesh : meshes) {
            validate(mesh);
        }
        if (meshes.empty()) { // elements without faces
            meshes.emplace_back();
            meshes.back().name = mPath;
        }
        return meshes;
    }

    /// The points of the file, one set per shape (sphere, disc) in the order they appear.
    std::vector<PointSet> readPoints()
    {
        parse();
        if (mPointElements.empty()) {
            DSM_THROW(SceneError, "Embree XML '" << mPath << "' contains no Points");
        }
        std::uint64_t needed = 0;
        for (const MeshElement& m : mPointElements) {
            BinaryRange r;
            if (binaryRange(m.element, "positions", r)) {
                needed = std::max(needed, r.offset + r.count * 16);
            }
            if (binaryRange(m.element, "normals", r)) {
                needed = std::max(needed, r.offset + r.count * 12);
            }
        }
        if (needed > 0) {
            loadBinary(needed);
        }
        std::vector<PointSet> sets;
        for (const MeshElement& m : mPointElements) {
            const PointShape shape = m.points;
            PointSet* out = nullptr;
            for (PointSet& set : sets) {
                out = set.shape == shape ? &set : out;
            }
            if (!out) {
                sets.emplace_back();
                out = &sets.back();
                out->name = mPath;
                out->shape = shape;
            }
            const tinyxml2::XMLElement* pos = m.element->FirstChildElement("positions");
            if (!pos) {
                DSM_THROW(SceneError, where(m.element) << ": needs <positions>");
            }
            PointSet part;
            part.name = mPath;
            part.points = dataArray<float>(m.element, "positions", 4, " (x y z radius per point)");
            part.shape = shape;
            if (shape == PointShape::OrientedDisc) {
                const tinyxml2::XMLElement* normals = m.element->FirstChildElement("normals");
                if (!normals) {
                    DSM_THROW(SceneError, where(m.element) << ": oriented points need <normals>");
                }
                part.normals = floats(m.element, "normals", 3); // float3 in the binary file
            }
            validate(part);
            if (m.placement.moving()) {
                DSM_THROW(SceneError, where(m.element) << ": moving points (a <TransformAnimation>) are not supported "
                                                          "from Embree XML yet; give the points object a \"motion\"");
            }
            transformPoints(part, m.placement.toWorld);
            out->points.insert(out->points.end(), part.points.begin(), part.points.end());
            out->normals.insert(out->normals.end(), part.normals.begin(), part.normals.end());
        }
        for (PointSet& set : sets) {
            validate(set);
        }
        return sets;
    }

    /// The first element of another kind than the first element's, for messages.
    std::string mixedKinds() const
    {
        for (const CurveElement& c : mCurves) {
            if (c.shape != mCurves.front().shape || c.basis != mCurves.front().basis) {
                std::ostringstream os;
                os << "<" << mCurves.front().element->Name() << "> at line " << mCurves.front().element->GetLineNum()
                   << " and <" << c.element->Name() << "> at line " << c.element->GetLineNum();
                return os.str();
            }
        }
        return "";
    }

private:
    // Bytes per element of a data child in the binary file (normals are 3 floats there).
    static std::uint64_t stride(const std::string& child)
    {
        return child == "positions" || child == "tangents"                ? 16
               : child == "normals" || child == "normal_derivatives"     ? 12
                                                                         : 4;
    }

    std::string where(const tinyxml2::XMLElement* e) const
    {
        std::ostringstream os;
        os << "Embree XML '" << mPath << "', <" << e->Name() << "> at line " << e->GetLineNum();
        return os.str();
    }

    void collectAssigns(const tinyxml2::XMLElement* e, int depth)
    {
        if (depth > 256) {
            DSM_THROW(SceneError, where(e) << ": elements nested more than 256 deep");
        }
        // Ids may be assigned again (cornell_box_instanced.xml grows its id four times): a <ref>
        // means the definition last completed before it in the file. Elements are numbered in
        // document order, an <assign> after its own contents.
        for (const tinyxml2::XMLElement* c = e->FirstChildElement(); c; c = c->NextSiblingElement()) {
            if (std::strcmp(c->Name(), "assign") == 0) {
                // Embree's <assign type="scene"> may go without an id when what it holds has
                // its own (mblur_time_range_*.xml: <TriangleMesh id="cube">).
                const char* id = c->Attribute("id");
                collectAssigns(c, depth + 1);
                mOrder[c] = mNextOrder++;
                if (id) {
                    mAssigns[id].emplace_back(mOrder[c], c);
                }
            } else {
                collectAssigns(c, depth + 1);
                mOrder[c] = mNextOrder++;
                // Any other element with an id is one too (materials have ids, but no <ref>
                // names them).
                if (const char* id = c->Attribute("id")) {
                    mAssigns[id].emplace_back(mOrder[c], c);
                }
            }
        }
    }

    /// The definition of @a id that a <ref> at @a ref means, or null.
    const tinyxml2::XMLElement* definition(const char* id, const tinyxml2::XMLElement* ref) const
    {
        const auto it = id ? mAssigns.find(id) : mAssigns.end();
        const auto at = mOrder.find(ref);
        if (it == mAssigns.end() || at == mOrder.end()) {
            return nullptr;
        }
        const tinyxml2::XMLElement* found = nullptr;
        for (const auto& [order, element] : it->second) {
            found = order < at->second ? element : found;
        }
        return found;
    }

    void walk(const tinyxml2::XMLElement* e, const Placement& placement, int depth)
    {
        // A level of instancing is three (<ref>, its <Transform>, its <Group>): 256 is 85 levels.
        if (depth > 256) {
            DSM_THROW(SceneError, where(e) << ": scene graph deeper than 256 levels (a <ref> cycle?)");
        }
        for (const tinyxml2::XMLElement* c = e->FirstChildElement(); c; c = c->NextSiblingElement()) {
            // Instances of instances multiply (4 of 4 of 4 ...): a file of a few lines can name
            // billions of copies. Each element reached counts once per path that reaches it.
            if (++mVisits > MAX_VISITS) {
                DSM_THROW(SceneError, where(c) << ": the scene graph's instances expand to more than " << MAX_VISITS
                                               << " elements; flatten it, or load fewer copies");
            }
            visit(c, placement, depth);
        }
    }

    void visit(const tinyxml2::XMLElement* c, const Placement& placement, int depth)
    {
        const std::string tag = c->Name();
        if (tag == "assign") {
            return; // reached through <ref>
        }
        if (tag == "ref") {
            const char* id = c->Attribute("id");
            const tinyxml2::XMLElement* target = definition(id, c);
            if (!target) {
                DSM_THROW(SceneError, where(c) << ": refers to id '" << (id ? id : "")
                                               << "' that nothing before it defines (an <assign> or an element "
                                                  "with that id)");
            }
            if (std::strcmp(target->Name(), "assign") == 0) {
                walk(target, placement, depth + 1); // an <assign>'s contents
            } else {
                visit(target, placement, depth + 1); // an element named by its own id
            }
            return;
        }
        if (tag == "Group" || tag == "Flatten" || tag == "scene") {
            walk(c, placement, depth + 1);
            return;
        }
        if (tag == "Transform") {
            const tinyxml2::XMLElement* space = c->FirstChildElement("AffineSpace");
            if (!space) {
                DSM_THROW(SceneError, where(c) << ": <Transform> without an <AffineSpace>");
            }
            walk(c, placement.then(affineSpace(space)), depth + 1);
            return;
        }
        if (tag == "TransformAnimation") {
            // Placements at evenly spaced times: its <AffineSpace> children, then what they move.
            if (placement.moving()) {
                DSM_THROW(SceneError, where(c) << ": a <TransformAnimation> inside another is not supported");
            }
            Placement moving = placement;
            for (const tinyxml2::XMLElement* a = c->FirstChildElement("AffineSpace"); a;
                 a = a->NextSiblingElement("AffineSpace")) {
                moving.motion.push_back(placement.toWorld * affineSpace(a));
            }
            if (moving.motion.size() < 2 || moving.motion.size() > MAX_MOTION_STEPS) {
                DSM_THROW(SceneError, where(c) << ": " << moving.motion.size() << " <AffineSpace> placements; expected 2 to "
                                               << MAX_MOTION_STEPS);
            }
            for (const tinyxml2::XMLElement* n = c->FirstChildElement(); n; n = n->NextSiblingElement()) {
                if (std::strcmp(n->Name(), "AffineSpace") != 0) {
                    visit(n, moving, depth + 1);
                }
            }
            return;
        }
        if (tag == "TimeRange") {
            // The part of the shutter a motion inside spans (Embree's geometry time range).
            std::istringstream in(c->Attribute("time") ? c->Attribute("time") : "");
            Placement ranged = placement;
            std::string rest;
            if (!(in >> ranged.start >> ranged.end) || (in >> rest) || !std::isfinite(ranged.start) ||
                !std::isfinite(ranged.end) || !(ranged.start < ranged.end)) {
                DSM_THROW(SceneError, where(c) << ": time=\"" << (c->Attribute("time") ? c->Attribute("time") : "")
                                               << "\" is not two finite times, start < end");
            }
            walk(c, ranged, depth + 1);
            return;
        }
        if (tag == "extern") {
            // Another file's meshes by reference (cornell_box_instanced.xml: an OBJ, instanced):
            // read once, through loadMesh, and placed as any mesh element.
            const char* src = c->Attribute("src");
            if (!src || !*src) {
                DSM_THROW(SceneError, where(c) << ": <extern> without a src file");
            }
            if (isEmbreeXmlPath(src)) {
                DSM_THROW(SceneError, where(c) << ": <extern src=\"" << src
                                               << "\">: an Embree XML file by reference is not supported");
            }
            MeshElement e{c, placement, false};
            e.external = true;
            mMeshes.push_back(e);
            return;
        }
        if (tag == "MultiTransform") {
            DSM_THROW(SceneError, where(c) << ": <MultiTransform> (instancing) is not supported by the Embree XML loader");
        }
        // Motion blur: one <positions> per time step. The first alone would be a still frame
        // the file did not ask for.
        for (const char* animated : {"animated_positions", "positions2"}) {
            if (c->FirstChildElement(animated)) {
                DSM_THROW(SceneError, where(c) << ": <" << animated << "> (motion blur) is not supported yet");
            }
        }
        if (const tinyxml2::XMLElement* first = c->FirstChildElement("positions")) {
            if (first->NextSiblingElement("positions")) {
                DSM_THROW(SceneError, where(c) << ": several <positions> (motion blur) are not supported yet");
            }
        }
        if (tag == "TriangleMesh" || tag == "QuadMesh") {
            mMeshes.push_back({c, placement, tag == "QuadMesh"});
            return;
        }
        if (tag == "SubdivisionMesh") {
            mMeshes.push_back({c, placement, false, PointShape::Sphere, true});
            return;
        }
        if (tag == "GridMesh") { // quads, as Embree's grid geometry's bilinear patches
            mMeshes.push_back({c, placement, true, PointShape::Sphere, false, true});
            return;
        }
        if (tag == "Points") {
            const char* type = c->Attribute("type");
            const std::string name = type ? type : "sphere";
            if (name != "sphere" && name != "disc" && name != "oriented") {
                DSM_THROW(SceneError, where(c) << ": points of type '" << name
                                               << "' are not supported; expected sphere, disc or oriented");
            }
            mPointElements.push_back({c, placement, false,
                                      name == "sphere" ? PointShape::Sphere
                                      : name == "disc" ? PointShape::Disc
                                                       : PointShape::OrientedDisc});
            return;
        }
        CurveShape shape;
        CurveBasis basis;
        if (curveKind(c, shape, basis)) {
            mCurves.push_back({c, placement, shape, basis});
        }
        // Anything else (points, lights, cameras, materials) is neither: ignored.
    }

    /// Whether @a c is a curve element, and which kind; throws for curves we cannot represent.
    bool curveKind(const tinyxml2::XMLElement* c, CurveShape& shape, CurveBasis& basis) const
    {
        const std::string tag = c->Name();
        struct Kind
        {
            const char* tag;
            CurveShape shape;
            CurveBasis basis;
        };
        static const Kind kinds[] = {
            {"RoundLineSegments", CurveShape::Round, CurveBasis::Linear},
            {"LineSegments", CurveShape::Flat, CurveBasis::Linear},
            {"FlatLineSegments", CurveShape::Flat, CurveBasis::Linear},
            {"BSplineCurves", CurveShape::Round, CurveBasis::BSpline},
            {"RoundBSplineCurves", CurveShape::Round, CurveBasis::BSpline},
            {"BSplineHair", CurveShape::Flat, CurveBasis::BSpline},
            {"FlatBSplineCurves", CurveShape::Flat, CurveBasis::BSpline},
            {"BezierCurves", CurveShape::Round, CurveBasis::Bezier},
            {"RoundBezierCurves", CurveShape::Round, CurveBasis::Bezier},
            {"BezierHair", CurveShape::Flat, CurveBasis::Bezier},
            {"FlatBezierCurves", CurveShape::Flat, CurveBasis::Bezier},
            {"CatmullRomCurves", CurveShape::Round, CurveBasis::CatmullRom},
            {"RoundCatmullRomCurves", CurveShape::Round, CurveBasis::CatmullRom},
            {"CatmullRomHair", CurveShape::Flat, CurveBasis::CatmullRom},
            {"FlatCatmullRomCurves", CurveShape::Flat, CurveBasis::CatmullRom},
        };
        for (const Kind& k : kinds) {
            if (tag == k.tag) {
                shape = k.shape;
                basis = k.basis;
                return true;
            }
        }
        if (tag == "Curves") {
            const char* type = c->Attribute("type");
            const char* b = c->Attribute("basis");
            const std::string typeName = type ? type : "round";
            const std::string basisName = b ? b : "";
            // Embree's loader takes "ribbon" for flat and "surface" for round too.
            if (typeName == "round" || typeName == "surface") {
                shape = CurveShape::Round;
            } else if (typeName == "flat" || typeName == "ribbon") {
                shape = CurveShape::Flat;
            } else if (typeName == "normal_oriented") {
                shape = CurveShape::NormalOriented;
            } else {
                DSM_THROW(SceneError, where(c) << ": curve type '" << typeName
                                               << "' is not supported; expected round, flat or normal_oriented");
            }
            if (basisName == "linear") {
                basis = CurveBasis::Linear;
            } else if (basisName == "bspline") {
                basis = CurveBasis::BSpline;
            } else if (basisName == "bezier") {
                basis = CurveBasis::Bezier;
            } else if (basisName == "catmull_rom" || basisName == "catmullrom") {
                basis = CurveBasis::CatmullRom;
            } else if (basisName == "hermite") {
                basis = CurveBasis::Hermite;
            } else {
                DSM_THROW(SceneError, where(c) << ": curve basis '" << basisName
                                               << "' is not supported; expected linear, bspline, bezier, catmull_rom "
                                                  "or hermite");
            }
            if (shape == CurveShape::NormalOriented && basis == CurveBasis::Linear) {
                DSM_THROW(SceneError, where(c) << ": normal-oriented linear curves do not exist in Embree; use "
                                                  "flat or round, or a cubic basis");
            }
            return true;
        }
        return false;
    }

    /// An <AffineSpace>, in the forms Embree's XML loader reads: one attribute, `translate="x y
    /// z"`, `scale="x y z"`, `rotate_x` / `rotate_y` / `rotate_z="degrees"`, `angle="degrees"
    /// axis="x y z"` (about `point="x y z"` if given; Embree 3.13's older files write `rotate`
    /// for `angle`), or else 12 numbers, a row-major 3 x 4 matrix.
    Matrix4 affineSpace(const tinyxml2::XMLElement* space) const
    {
        auto vector = [&](const char* name) {
            std::istringstream in(space->Attribute(name));
            Vec3 v;
            std::string rest;
            if (!(in >> v.x >> v.y >> v.z) || (in >> rest) || !std::isfinite(v.x) || !std::isfinite(v.y) ||
                !std::isfinite(v.z)) {
                DSM_THROW(SceneError, where(space) << ": " << name << "=\"" << space->Attribute(name)
                                                   << "\" is not three finite numbers");
            }
            return v;
        };
        auto degrees = [&](const char* name) {
            std::istringstream in(space->Attribute(name));
            double d = 0;
            std::string rest;
            if (!(in >> d) || (in >> rest) || !std::isfinite(d)) {
                DSM_THROW(SceneError, where(space) << ": " << name << "=\"" << space->Attribute(name)
                                                   << "\" is not an angle in degrees");
            }
            return d;
        };
        if (space->Attribute("translate")) {
            return Matrix4::translate(vector("translate"));
        }
        if (space->Attribute("scale")) {
            return Matrix4::scale(vector("scale"));
        }
        const char* axes[3] = {"rotate_x", "rotate_y", "rotate_z"};
        for (int a = 0; a < 3; ++a) {
            if (space->Attribute(axes[a])) {
                return Matrix4::rotate(degrees(axes[a]), Vec3(a == 0, a == 1, a == 2));
            }
        }
        const char* angle = space->Attribute("angle") ? "angle" : space->Attribute("rotate") ? "rotate" : nullptr;
        if (angle && space->Attribute("axis")) {
            const Vec3 axis = vector("axis");
            if (!(length(axis) > 0.0)) {
                DSM_THROW(SceneError, where(space) << ": the rotation axis is zero");
            }
            const Matrix4 r = Matrix4::rotate(degrees(angle), axis);
            if (!space->Attribute("point")) {
                return r;
            }
            const Vec3 p = vector("point");
            return Matrix4::translate(p) * r * Matrix4::translate(Vec3(-p.x, -p.y, -p.z));
        }
        const std::vector<double> v = numbers(space);
        if (v.size() != 12) {
            DSM_THROW(SceneError, where(space) << ": expected 12 numbers (a row-major 3x4 matrix) or a translate, "
                                                  "scale, rotate_x/y/z or angle and axis attribute, found "
                                               << v.size() << " numbers");
        }
        Matrix4 m;
        for (int r = 0; r < 3; ++r) {
            for (int k = 0; k < 4; ++k) {
                m.m[r][k] = v[std::size_t(4 * r + k)];
            }
        }
        return m;
    }

    /// The numbers in an element's text (comments skipped).
    std::vector<double> numbers(const tinyxml2::XMLElement* e) const
    {
        std::string text;
        for (const tinyxml2::XMLNode* n = e->FirstChild(); n; n = n->NextSibling()) {
            if (const tinyxml2::XMLText* t = n->ToText()) {
                text += t->Value();
                text += ' ';
            }
        }
        std::vector<double> out;
        const char* p = text.c_str();
        for (;;) {
            while (*p && std::isspace(static_cast<unsigned char>(*p))) {
                ++p;
            }
            if (!*p) {
                break;
            }
            char* end = nullptr;
            const double v = std::strtod(p, &end);
            if (end == p) {
                const char* q = p;
                while (*q && !std::isspace(static_cast<unsigned char>(*q)) && q - p < 20) {
                    ++q;
                }
                DSM_THROW(SceneError, where(e) << ": '" << std::string(p, q) << "' is not a number");
            }
            out.push_back(v);
            p = end;
        }
        return out;
    }

    /// Whether the child @a name of @a c refers to the binary file, and where.
    bool binaryRange(const CurveElement& c, const char* name, BinaryRange& r) const
    {
        return binaryRange(c.element, name, r);
    }

    bool binaryRange(const tinyxml2::XMLElement* e, const char* name, BinaryRange& r) const
    {
        const tinyxml2::XMLElement* d = e->FirstChildElement(name);
        if (!d || !d->Attribute("ofs")) {
            return false;
        }
        if (d->QueryUnsigned64Attribute("ofs", &r.offset) != tinyxml2::XML_SUCCESS ||
            d->QueryUnsigned64Attribute("size", &r.count) != tinyxml2::XML_SUCCESS) {
            DSM_THROW(SceneError, where(d) << ": expected unsigned integer attributes ofs (bytes) and size (count)");
        }
        // Bound both so the end offset cannot overflow (2^48 bytes is far beyond any real file).
        if (r.offset > (std::uint64_t(1) << 48) || r.count > (std::uint64_t(1) << 40)) {
            DSM_THROW(SceneError, where(d) << ": ofs " << r.offset << " / size " << r.count << " is implausibly large");
        }
        return true;
    }

    void loadBinary(std::uint64_t needed)
    {
        // Embree writes X.xml.bin; Debian's tutorial models come as X.bin.gz. gzread reads
        // plain files unchanged, so one path serves all four names.
        std::string xml = mPath; // X.xml of X.xml.gz
        if (hasExtension(xml, ".gz")) {
            xml.resize(xml.size() - 3);
        }
        std::string stem = xml;
        if (hasExtension(stem, ".xml")) {
            stem.resize(stem.size() - 4);
        }
        const std::string candidates[] = {xml + ".bin", stem + ".bin", xml + ".bin.gz", stem + ".bin.gz"};
        for (const std::string& c : candidates) {
            std::error_code ec; // exists(), not fopen(): opening a pipe would block
            if (std::filesystem::exists(c, ec)) {
                mBinPath = c;
                break;
            }
        }
        if (mBinPath.empty()) {
            DSM_THROW(IoError, "cannot open the binary data of Embree XML '"
                                   << mPath << "': none of " << candidates[0] << ", " << candidates[1] << ", "
                                   << candidates[2] << ", " << candidates[3] << " exists");
        }
        checkInputFile(mBinPath, "binary curve data");
        gzFile gz = gzopen(mBinPath.c_str(), "rb");
        if (!gz) {
            DSM_THROW(IoError, "cannot open '" << mBinPath << "': " << std::strerror(errno));
        }
        // Grow the buffer only as data actually arrives, so a hostile size attribute cannot make
        // us allocate more than the file holds.
        const unsigned chunk = 1u << 20;
        while (mBin.size() < needed) {
            const std::size_t want = std::size_t(std::min<std::uint64_t>(chunk, needed - mBin.size()));
            const std::size_t old = mBin.size();
            mBin.resize(old + want);
            const int got = gzread(gz, mBin.data() + old, static_cast<unsigned>(want));
            if (got < 0) {
                int code = 0;
                const std::string msg = gzerror(gz, &code);
                gzclose(gz);
                DSM_THROW(IoError, "cannot read '" << mBinPath << "': " << msg);
            }
            mBin.resize(old + std::size_t(got));
            if (got == 0) {
                break; // end of data
            }
        }
        gzclose(gz);
    }

    void append(CurveSet& out, const CurveElement& c) const
    {
        const tinyxml2::XMLElement* pos = c.element->FirstChildElement("positions");
        const tinyxml2::XMLElement* idx = c.element->FirstChildElement("indices");
        if (!pos || !idx) {
            DSM_THROW(SceneError, where(c.element) << ": needs <positions> and <indices>");
        }

        // 1. Control vertices: x y z radius.
        CurveSet part;
        part.name = mPath;
        part.basis = c.basis;
        part.vertices = dataArray<float>(c.element, "positions", 4, " (x y z radius per vertex)");

        // What the shape and basis need per control vertex: normals, tangents (x y z dr), normal
        // derivatives; other children are ignored, as Embree's loader does.
        auto perVertex = [&](const char* child, unsigned width, std::vector<float>& into) {
            const tinyxml2::XMLElement* d = c.element->FirstChildElement(child);
            if (!d) {
                DSM_THROW(SceneError, where(c.element) << ": " << toString(c.shape) << " " << toString(c.basis)
                                                       << " curves need <" << child << ">");
            }
            into = floats(c.element, child, width);
            if (into.size() != std::size_t(width) * part.vertexCount()) {
                DSM_THROW(SceneError, where(d) << ": " << into.size() / width << " entries for "
                                               << part.vertexCount() << " control vertices; give one per vertex");
            }
        };
        part.shape = c.shape;
        if (c.shape == CurveShape::NormalOriented) {
            perVertex("normals", 3, part.normals);
        }
        if (c.basis == CurveBasis::Hermite) {
            perVertex("tangents", 4, part.tangents);
            if (c.shape == CurveShape::NormalOriented) {
                perVertex("normal_derivatives", 3, part.normalDerivatives);
            }
        }

        // 2. Segments: the first control vertex of each.
        part.segments = uints(c.element, "indices", 1);

        // The per-vertex arrays beside the control vertices, with their floats per vertex.
        const std::pair<std::vector<float>*, unsigned> directions[] = {
            {&part.normals, 3u}, {&part.tangents, 4u}, {&part.normalDerivatives, 3u}};
        // 3. Like Embree, skip the segments with a non-finite control vertex (Embree's own
        // hair0.xml has them on purpose), and zero such vertices once no segment uses them.
        const unsigned span = curveSpan(c.basis);
        std::vector<bool> used(part.vertexCount(), false);
        std::size_t kept = 0;
        for (std::size_t k = 0; k < part.segments.size(); ++k) {
            const std::uint64_t first = part.segments[k];
            bool finite = first + span <= part.vertexCount();
            for (unsigned i = 0; finite && i < span; ++i) {
                for (int a = 0; a < 4; ++a) {
                    finite = finite && std::isfinite(part.vertices[4 * (first + i) + a]);
                }
                for (const auto& [array, width] : directions) {
                    for (unsigned a = 0; a < width && !array->empty(); ++a) {
                        finite = finite && std::isfinite((*array)[width * (first + i) + a]);
                    }
                }
            }
            if (!finite && first + span <= part.vertexCount()) {
                continue; // out-of-range indices stay, for validate() to name
            }
            for (unsigned i = 0; i < span && first + i < used.size(); ++i) {
                used[first + i] = true;
            }
            part.segments[kept++] = part.segments[k];
        }
        part.segments.resize(kept);
        for (std::size_t v = 0; v < used.size(); ++v) {
            for (int a = 0; a < 4 && !used[v]; ++a) {
                float& x = part.vertices[4 * v + a];
                x = std::isfinite(x) ? x : 0.0f;
            }
            for (const auto& [array, width] : directions) {
                for (unsigned a = 0; a < width && !used[v] && !array->empty(); ++a) {
                    float& x = (*array)[width * v + a];
                    x = std::isfinite(x) ? x : 0.0f;
                }
            }
        }

        // 4. Strands: a segment continues the previous one's strand when it starts where the
        // basis's next segment would (one vertex later; three for Bezier, which shares its ends).
        part.segmentStrand.resize(part.segments.size());
        std::uint32_t strand = 0;
        const std::uint32_t step = curveStride(c.basis);
        for (std::size_t k = 0; k < part.segments.size(); ++k) {
            if (k > 0 && part.segments[k] != part.segments[k - 1] + step) {
                ++strand;
            }
            part.segmentStrand[k] = strand;
        }
        validate(part); // indices in range of this element's own vertices
        if (!c.placement.moving()) {
            transformCurves(part, c.placement.toWorld); // a moving set keeps its own space
        }

        // 5. Merge, renumbering vertices and strands.
        const std::uint64_t vertexBase = out.vertexCount();
        const std::uint64_t strandBase = out.strandCount();
        if (vertexBase + part.vertexCount() > std::numeric_limits<std::uint32_t>::max()) {
            DSM_THROW(SceneError, "Embree XML '" << mPath << "' has more than 2^32 - 1 control vertices");
        }
        out.vertices.insert(out.vertices.end(), part.vertices.begin(), part.vertices.end());
        out.normals.insert(out.normals.end(), part.normals.begin(), part.normals.end());
        out.tangents.insert(out.tangents.end(), part.tangents.begin(), part.tangents.end());
        out.normalDerivatives.insert(out.normalDerivatives.end(), part.normalDerivatives.begin(),
                                     part.normalDerivatives.end());
        for (std::size_t k = 0; k < part.segments.size(); ++k) {
            out.segments.push_back(static_cast<std::uint32_t>(vertexBase + part.segments[k]));
            out.segmentStrand.push_back(static_cast<std::uint32_t>(strandBase + part.segmentStrand[k]));
        }
    }

    // A mesh element's faces child: <triangles>; a QuadMesh's <indices> (as Embree's loader
    // reads it), or <quads>.
    static const char* quadFaces(const MeshElement& m)
    {
        if (!m.quads) {
            return "triangles";
        }
        if (m.grid) {
            return "grids";
        }
        return m.element->FirstChildElement("indices") ? "indices" : "quads";
    }

    // A GridMesh: each grid (first vertex, stride, width, height: its vertex (x, y) is first +
    // y stride + x) becomes (width - 1) (height - 1) quads, Embree's bilinear patches.
    void appendGrids(TriangleMesh& out, const MeshElement& m, const std::vector<double>& xyz) const
    {
        const std::vector<std::uint32_t> grids = uints(m.element, "grids", 4);
        const std::uint64_t base = out.vertexCount(), n = xyz.size() / 3;
        if (base + n > std::numeric_limits<std::uint32_t>::max()) {
            DSM_THROW(SceneError, "Embree XML '" << mPath << "' has more than 2^32 - 1 mesh vertices");
        }
        const tinyxml2::XMLElement* d = m.element->FirstChildElement("grids");
        std::uint64_t quads = out.quads.size() / 4;
        for (std::size_t g = 0; g + 3 < grids.size(); g += 4) {
            const std::uint64_t first = grids[g], stride = grids[g + 1], width = grids[g + 2], height = grids[g + 3];
            // Embree's limits on a grid's size; the last vertex must exist.
            if (width < 2 || height < 2 || width > 32767 || height > 32767 || stride < width ||
                first + (height - 1) * stride + (width - 1) >= n) {
                DSM_THROW(SceneError, where(d) << ": grid " << g / 4 << " (first vertex " << first << ", stride " << stride
                                               << ", " << width << " x " << height << ") does not fit the " << n
                                               << " vertices, or is not 2 to 32767 vertices a side with stride >= width");
            }
            quads += (width - 1) * (height - 1);
            if (quads > MAX_GRID_QUADS) {
                DSM_THROW(SceneError, where(d) << ": the grids make more than " << MAX_GRID_QUADS << " quads");
            }
            for (std::uint64_t y = 0; y + 1 < height; ++y) {
                for (std::uint64_t x = 0; x + 1 < width; ++x) {
                    const std::uint64_t v = base + first + y * stride + x;
                    out.quads.insert(out.quads.end(), {static_cast<std::uint32_t>(v), static_cast<std::uint32_t>(v + 1),
                                                       static_cast<std::uint32_t>(v + 1 + stride),
                                                       static_cast<std::uint32_t>(v + stride)});
                }
            }
        }
        appendPositions(out, m, xyz);
    }
    static constexpr std::uint64_t MAX_GRID_QUADS = std::uint64_t(1) << 28;

    // An <extern>'s mesh file (relative to the XML's folder), read once however often the
    // scene graph places it.
    void appendExternal(TriangleMesh& out, const MeshElement& m) const
    {
        const std::string src = m.element->Attribute("src");
        const std::filesystem::path path = std::filesystem::path(src).is_absolute()
                                               ? std::filesystem::path(src)
                                               : std::filesystem::path(mPath).parent_path() / src;
        auto cached = mExterns.find(path.string());
        if (cached == mExterns.end()) {
            TriangleMesh loaded;
            try {
                loaded = loadMesh(path.string());
            } catch (const Error& e) {
                DSM_THROW(SceneError, where(m.element) << ": <extern src=\"" << src << "\">: " << e.what());
            }
            cached = mExterns.emplace(path.string(), std::move(loaded)).first;
        }
        const TriangleMesh& e = cached->second;
        const std::uint64_t base = out.vertexCount();
        if (base + e.vertexCount() > std::numeric_limits<std::uint32_t>::max()) {
            DSM_THROW(SceneError, "Embree XML '" << mPath << "' has more than 2^32 - 1 mesh vertices");
        }
        appendPositions(out, m, std::vector<double>(e.positions.begin(), e.positions.end()));
        for (const std::uint32_t v : e.triangles) {
            out.triangles.push_back(static_cast<std::uint32_t>(base + v));
        }
        for (const std::uint32_t v : e.quads) {
            out.quads.push_back(static_cast<std::uint32_t>(base + v));
        }
    }

    // An element's positions into @a out, placed (a moving element's stay in its own space).
    static void appendPositions(TriangleMesh& out, const MeshElement& m, const std::vector<double>& xyz)
    {
        for (std::size_t v = 0; v + 2 < xyz.size(); v += 3) {
            const Vec3 p = m.placement.moving() ? Vec3(xyz[v], xyz[v + 1], xyz[v + 2])
                                                : m.placement.toWorld.transformPoint({xyz[v], xyz[v + 1], xyz[v + 2]});
            out.positions.insert(out.positions.end(),
                                 {static_cast<float>(p.x), static_cast<float>(p.y), static_cast<float>(p.z)});
        }
    }

    // A data child of @a parent, @a perElement values an element, or none: inline numbers, or
    // uint32 / float32 values in the binary file. Unsigned values must be whole 32-bit
    // numbers; floats may be inf (crease weights). @a layout names the layout in messages.
    template <class T>
    std::vector<T> dataArray(const tinyxml2::XMLElement* parent, const char* child, unsigned perElement,
                             const char* layout = "") const
    {
        std::vector<T> out;
        const tinyxml2::XMLElement* d = parent->FirstChildElement(child);
        if (!d) {
            return out;
        }
        BinaryRange r;
        if (binaryRange(parent, child, r)) {
            const unsigned char* p = binaryData(d, r, 4u * perElement);
            out.resize(std::size_t(r.count) * perElement);
            for (std::size_t i = 0; i < out.size(); ++i) {
                if constexpr (std::is_same_v<T, float>) {
                    out[i] = detail::getF32(p + 4 * i);
                } else {
                    out[i] = detail::getU32(p + 4 * i);
                }
            }
            return out;
        }
        for (const double v : numbers(d)) {
            if constexpr (!std::is_same_v<T, float>) {
                if (!(v >= 0 && v <= double(std::numeric_limits<std::uint32_t>::max())) || v != std::floor(v)) {
                    DSM_THROW(SceneError, where(d) << ": index " << v << " is not an unsigned 32-bit integer");
                }
            }
            out.push_back(static_cast<T>(v));
        }
        if (out.size() % perElement != 0) {
            DSM_THROW(SceneError, where(d) << ": " << out.size() << " numbers is not a multiple of " << perElement
                                           << layout);
        }
        return out;
    }
    std::vector<std::uint32_t> uints(const tinyxml2::XMLElement* parent, const char* child, unsigned perElement) const
    {
        return dataArray<std::uint32_t>(parent, child, perElement);
    }
    std::vector<float> floats(const tinyxml2::XMLElement* parent, const char* child, unsigned perElement = 1) const
    {
        return dataArray<float>(parent, child, perElement);
    }

    // A SubdivisionMesh's boundary mode (its <position_indices subdiv_mode="...">).
    SubdivisionBoundary subdivisionBoundary(const MeshElement& m) const
    {
        const tinyxml2::XMLElement* indices = m.element->FirstChildElement("position_indices");
        const char* attribute = indices ? indices->Attribute("subdiv_mode") : nullptr;
        const std::string mode = attribute ? attribute : "";
        static const std::pair<const char*, SubdivisionBoundary> modes[] = {
            {"", SubdivisionBoundary::Smooth},          {"smooth", SubdivisionBoundary::Smooth},
            {"no_boundary", SubdivisionBoundary::None}, {"pin_corners", SubdivisionBoundary::PinCorners},
            {"pin_boundary", SubdivisionBoundary::PinBoundary}, {"pin_all", SubdivisionBoundary::PinAll}};
        for (const auto& [name, boundary] : modes) {
            if (mode == name) {
                return boundary;
            }
        }
        DSM_THROW(SceneError, where(m.element) << ": subdiv_mode \"" << mode
                                               << "\" is not no_boundary, smooth, pin_corners, pin_boundary or pin_all");
    }

    // A SubdivisionMesh's faces into @a out (its positions appended as any mesh's).
    void appendSubdivision(TriangleMesh& out, const MeshElement& m, std::uint64_t base) const
    {
        SubdivisionFaces& sd = out.subdivision;
        const std::vector<std::uint32_t> faces = uints(m.element, "faces", 1);
        const std::vector<std::uint32_t> indices = uints(m.element, "position_indices", 1);
        const std::uint64_t faceBase = sd.faceSizes.size();
        if (faces.empty() || indices.empty()) {
            DSM_THROW(SceneError, where(m.element) << ": needs <faces> and <position_indices>");
        }
        const SubdivisionBoundary boundary = subdivisionBoundary(m);
        if (faceBase > 0 && sd.boundary != boundary) { // readMeshes keeps the modes apart
            DSM_THROW(SceneError, where(m.element) << ": subdiv_mode differs from an earlier SubdivisionMesh's in "
                                                      "the same mesh");
        }
        sd.boundary = boundary;
        auto offset = [&](std::vector<std::uint32_t> v, std::uint64_t by, std::vector<std::uint32_t>& into) {
            for (const std::uint32_t x : v) {
                into.push_back(static_cast<std::uint32_t>(x + by));
            }
        };
        sd.faceSizes.insert(sd.faceSizes.end(), faces.begin(), faces.end());
        offset(indices, base, sd.indices);
        offset(uints(m.element, "holes", 1), faceBase, sd.holes);
        offset(uints(m.element, "edge_creases", 2), base, sd.edgeCreases);
        offset(uints(m.element, "vertex_creases", 1), base, sd.vertexCreases);
        const std::vector<float> ew = floats(m.element, "edge_crease_weights"), vw = floats(m.element, "vertex_crease_weights");
        sd.edgeCreaseWeights.insert(sd.edgeCreaseWeights.end(), ew.begin(), ew.end());
        sd.vertexCreaseWeights.insert(sd.vertexCreaseWeights.end(), vw.begin(), vw.end());
        // Indices in range of this element's own vertices (validate() checks the merged mesh).
        const std::uint64_t n = out.vertexCount() - base;
        for (std::size_t k = sd.indices.size() - indices.size(); k < sd.indices.size(); ++k) {
            if (sd.indices[k] - base >= n) {
                DSM_THROW(SceneError, where(m.element) << ": position index " << sd.indices[k] - base << " but the mesh has "
                                                       << n << " vertices");
            }
        }
    }

    void appendMesh(TriangleMesh& out, const MeshElement& m) const
    {
        if (m.external) {
            appendExternal(out, m);
            return;
        }
        const char* facesName = m.subdivision ? "position_indices" : quadFaces(m);
        const unsigned corners = m.quads ? 4u : 3u;
        const tinyxml2::XMLElement* pos = m.element->FirstChildElement("positions");
        const tinyxml2::XMLElement* faces = m.element->FirstChildElement(facesName);
        if (!pos || !faces) {
            DSM_THROW(SceneError, where(m.element) << ": needs <positions> and <" << facesName << ">");
        }
        // Positions: x y z per vertex (float3 in the binary file).
        std::vector<double> xyz;
        BinaryRange r;
        if (binaryRange(m.element, "positions", r)) {
            const unsigned char* p = binaryData(pos, r, 12);
            xyz.resize(std::size_t(r.count) * 3);
            for (std::size_t i = 0; i < xyz.size(); ++i) {
                xyz[i] = detail::getF32(p + 4 * i);
            }
        } else {
            xyz = numbers(pos);
            if (xyz.size() % 3 != 0) {
                DSM_THROW(SceneError, where(pos) << ": " << xyz.size()
                                                 << " numbers is not a multiple of 3 (x y z per vertex)");
            }
        }
        if (m.subdivision) {
            const std::uint64_t base = out.vertexCount();
            if (base + xyz.size() / 3 > std::numeric_limits<std::uint32_t>::max()) {
                DSM_THROW(SceneError, "Embree XML '" << mPath << "' has more than 2^32 - 1 mesh vertices");
            }
            appendPositions(out, m, xyz);
            appendSubdivision(out, m, base);
            return;
        }
        if (m.grid) {
            appendGrids(out, m, xyz);
            return;
        }
        // Faces: vertex indices, 3 or 4 a face (uint32 in the binary file).
        std::vector<std::uint64_t> idx;
        if (binaryRange(m.element, facesName, r)) {
            const unsigned char* p = binaryData(faces, r, 4 * corners);
            idx.resize(std::size_t(r.count) * corners);
            for (std::size_t i = 0; i < idx.size(); ++i) {
                idx[i] = detail::getU32(p + 4 * i);
            }
        } else {
            for (const double v : numbers(faces)) {
                if (!(v >= 0 && v <= double(std::numeric_limits<std::uint32_t>::max())) || v != std::floor(v)) {
                    DSM_THROW(SceneError, where(faces) << ": index " << v << " is not an unsigned 32-bit integer");
                }
                idx.push_back(static_cast<std::uint64_t>(v));
            }
            if (idx.size() % corners != 0) {
                DSM_THROW(SceneError, where(faces) << ": " << idx.size() << " indices is not a multiple of "
                                                   << corners);
            }
        }
        const std::uint64_t base = out.vertexCount(), n = xyz.size() / 3;
        if (base + n > std::numeric_limits<std::uint32_t>::max()) {
            DSM_THROW(SceneError, "Embree XML '" << mPath << "' has more than 2^32 - 1 mesh vertices");
        }
        for (const std::uint64_t i : idx) {
            if (i >= n) {
                DSM_THROW(SceneError, where(faces) << ": vertex index " << i << " but the mesh has " << n
                                                   << " vertices");
            }
        }
        appendPositions(out, m, xyz);
        std::vector<std::uint32_t>& dst = m.quads ? out.quads : out.triangles;
        for (const std::uint64_t i : idx) {
            dst.push_back(static_cast<std::uint32_t>(base + i));
        }
    }

    const unsigned char* binaryData(const tinyxml2::XMLElement* d, const BinaryRange& r, std::uint64_t elementSize) const
    {
        const std::uint64_t end = r.offset + r.count * elementSize;
        if (end > mBin.size()) {
            DSM_THROW(SceneError, where(d) << ": needs bytes " << r.offset << ".." << end << " of '" << mBinPath
                                           << "' but it holds only " << mBin.size()
                                           << " bytes (uncompressed); the binary file is truncated or belongs to "
                                              "another XML");
        }
        return mBin.data() + r.offset;
    }

    static constexpr std::uint64_t MAX_VISITS = 1000000;
    static constexpr std::uint64_t MAX_XML_BYTES = std::uint64_t(1) << 30; // a gzipped XML, uncompressed

    // The whole of a gzipped file, refused past @a limit bytes uncompressed (a small file can
    // claim to inflate without end).
    static std::string readGzipped(const std::string& path, std::uint64_t limit, const char* what)
    {
        gzFile gz = gzopen(path.c_str(), "rb");
        if (!gz) {
            DSM_THROW(IoError, "cannot open " << what << " '" << path << "': " << std::strerror(errno));
        }
        std::string text;
        char buffer[1 << 16];
        for (;;) {
            const int n = gzread(gz, buffer, sizeof buffer);
            if (n < 0) {
                int code = 0;
                const std::string message = gzerror(gz, &code);
                gzclose(gz);
                DSM_THROW(SceneError, what << " '" << path << "' is not valid gzip data: " << message);
            }
            if (n == 0) {
                break;
            }
            text.append(buffer, static_cast<std::size_t>(n));
            if (text.size() > limit) {
                gzclose(gz);
                DSM_THROW(SceneError, what << " '" << path << "' inflates to more than " << (limit >> 20) << " MiB");
            }
        }
        gzclose(gz);
        return text;
    }
    mutable std::map<std::string, TriangleMesh> mExterns; // <extern> files, by path, read once
    std::uint64_t mVisits = 0;
    std::string mPath;
    Matrix4 mTransform;
    tinyxml2::XMLDocument mDoc;
    std::map<std::string, std::vector<std::pair<std::uint64_t, const tinyxml2::XMLElement*>>> mAssigns;
    std::map<const tinyxml2::XMLElement*, std::uint64_t> mOrder; // document order (collectAssigns)
    std::uint64_t mNextOrder = 0;
    std::vector<CurveElement> mCurves;
    std::vector<MeshElement> mMeshes;
    std::vector<MeshElement> mPointElements;
    std::string mBinPath;
    std::vector<unsigned char> mBin;
};

} // namespace

std::vector<PointSet> loadEmbreeXmlPoints(const std::string& xmlPath, const Matrix4& transform)
{
    return XmlSceneReader(xmlPath, transform).readPoints();
}

TriangleMesh loadEmbreeXmlMesh(const std::string& xmlPath, const Matrix4& transform)
{
    std::vector<TriangleMesh> meshes = XmlSceneReader(xmlPath, transform).readMeshes();
    if (meshes.size() > 1 || !meshes.front().motion.empty()) {
        DSM_THROW(SceneError, "Embree XML '" << xmlPath << "' has moving meshes (a <TransformAnimation>) or "
                                                "subdivision meshes of several subdiv_modes; load it with "
                                                "loadEmbreeXmlMeshes");
    }
    return std::move(meshes.front());
}

std::vector<TriangleMesh> loadEmbreeXmlMeshes(const std::string& xmlPath, const Matrix4& transform)
{
    return XmlSceneReader(xmlPath, transform).readMeshes();
}

std::vector<CurveSet> loadEmbreeXmlCurveSets(const std::string& xmlPath, const Matrix4& transform)
{
    return XmlSceneReader(xmlPath, transform).read();
}

CurveSet loadEmbreeXmlCurves(const std::string& xmlPath, const Matrix4& transform)
{
    XmlSceneReader reader(xmlPath, transform);
    std::vector<CurveSet> sets = reader.read();
    if (sets.size() > 1) {
        DSM_THROW(SceneError, "Embree XML '" << xmlPath << "' mixes curve kinds (" << reader.mixedKinds()
                                             << "); a CurveSet has one shape and basis: load it with "
                                                "loadEmbreeXmlCurveSets");
    }
    return std::move(sets.front());
}

bool isEmbreeXmlPath(const std::string& path)
{
    return hasExtension(path, ".xml") || hasExtension(path, ".xml.gz");
}

} // namespace dsm
